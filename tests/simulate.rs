//! End-to-end tests of `discdiag simulate`: outputs, restart, convergence,
//! config file and bad input.

mod common;

use common::{csv, discdiag, ok};

use std::path::Path;

use discdiag_analysis::io::{self, ReadOptions};

#[test]
fn sod_run_writes_snapshots_timeseries_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    ok(&discdiag(&[
        "simulate", "--scene", "sod", "--n", "400", "--tmax", "0.1", "--dt-out", "0.05", "-o", d,
    ]));
    let (header, rows) = csv(&dir.path().join("timeseries.csv"));
    assert_eq!(
        header,
        [
            "t",
            "ekin",
            "epot",
            "lx",
            "ly",
            "lz",
            "m_accreted",
            "n",
            "dt_min",
            "dt_max",
            "wall_s"
        ]
    );
    let times: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(times, [0.0, 0.05, 0.1]);
    // The shock tube starts at rest and gains kinetic energy from the pressure jump.
    assert_eq!(rows[0][1], 0.0);
    assert!(rows[2][1] > rows[1][1] && rows[1][1] > 0.0);
    let snap = io::read(&dir.path().join("snap_00002.h5"), &ReadOptions::default()).unwrap();
    assert_eq!(snap.meta.time, 0.1);
    assert_eq!(snap.len() as f64, rows[2][7]);
    assert_eq!(
        snap.column_names(),
        [
            "id", "x", "y", "z", "vx", "vy", "vz", "m", "h", "rho", "ax", "ay", "az"
        ]
    );
    assert_eq!(snap.meta.av.as_ref().unwrap().kind, "mg83");
    assert_eq!(snap.meta.hfact, Some(1.14));
    // Particles stay in the tube and keep their mass.
    let m: f64 = snap.f64s("m").unwrap().iter().sum();
    let m0: f64 = io::read(&dir.path().join("snap_00000.h5"), &ReadOptions::default())
        .unwrap()
        .f64s("m")
        .unwrap()
        .iter()
        .sum();
    assert_eq!(m, m0);
    let run: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("run.json")).unwrap())
            .unwrap();
    assert!(run["updates_per_s"].as_f64().unwrap() > 0.0);
    assert_eq!(run["t"], 0.1);
}

#[test]
fn restart_continues_the_run_exactly() {
    let full = tempfile::tempdir().unwrap();
    let part = tempfile::tempdir().unwrap();
    let common = [
        "simulate",
        "--scene",
        "disc",
        "--n",
        "400",
        "--seed",
        "3",
        "--dt-out",
        "0.05",
        "--threads",
        "1",
    ];
    let run = |dir: &Path, extra: &[&str]| {
        let mut args = common.to_vec();
        args.extend(["-o", dir.to_str().unwrap()]);
        args.extend(extra);
        ok(&discdiag(&args));
    };
    run(full.path(), &["--tmax", "0.1"]);
    run(part.path(), &["--tmax", "0.05"]);
    let restart = part.path().join("snap_00001.h5");
    ok(&discdiag(&[
        "simulate",
        "--restart",
        restart.to_str().unwrap(),
        "--tmax",
        "0.1",
        "--dt-out",
        "0.05",
        "--threads",
        "1",
        "-o",
        part.path().to_str().unwrap(),
    ]));
    let a = io::read(&full.path().join("snap_00002.h5"), &ReadOptions::default()).unwrap();
    let b = io::read(&part.path().join("snap_00002.h5"), &ReadOptions::default()).unwrap();
    assert_eq!(a.meta.time, b.meta.time);
    assert_eq!(a.ids().unwrap(), b.ids().unwrap());
    for c in ["x", "y", "z", "vx", "vy", "vz", "h", "rho"] {
        assert_eq!(a.f64s(c).unwrap(), b.f64s(c).unwrap(), "column {c}");
    }
    assert_eq!(a.meta.accreted, b.meta.accreted);
    let (_, rows_a) = csv(&full.path().join("timeseries.csv"));
    let (_, rows_b) = csv(&part.path().join("timeseries.csv"));
    assert_eq!(rows_a.len(), rows_b.len());
    for (ra, rb) in rows_a.iter().zip(&rows_b) {
        assert_eq!(ra[..10], rb[..10]);
    }
}

#[test]
fn sod_convergence_error_falls_with_resolution() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    ok(&discdiag(&[
        "simulate",
        "--scene",
        "sod",
        "--convergence",
        "--n",
        "1680",
        "-o",
        d,
    ]));
    let (header, rows) = csv(&dir.path().join("convergence.csv"));
    assert_eq!(header, ["n", "wall_s", "l1"]);
    assert_eq!(rows.len(), 3);
    // About first order at the shock: measured 0.051, 0.033, 0.020 for
    // dx = 0.04, 0.02, 0.01 (the simulator crate's own test has the bounds).
    for w in rows.windows(2) {
        assert!(w[1][0] > w[0][0], "N grows");
        assert!(w[1][2] < 0.8 * w[0][2], "L1 falls: {rows:?}");
    }
    assert!(rows[2][2] < 0.03, "{rows:?}");
    for ext in ["png", "svg"] {
        let len = std::fs::metadata(dir.path().join(format!("convergence.{ext}")))
            .unwrap()
            .len();
        assert!(len > 1000, "convergence.{ext} is {len} bytes");
    }
}

#[test]
fn config_file_and_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("run.toml");
    std::fs::write(
        &cfg,
        "scene = \"sod\"\nn = 300\ntmax = 0.05\ndt-out = 0.05\nav = \"mu96\"\nalpha = 0.5\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    ok(&discdiag(&[
        "simulate",
        "--config",
        cfg.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]));
    let snap = io::read(&out.join("snap_00001.h5"), &ReadOptions::default()).unwrap();
    let av = snap.meta.av.unwrap();
    assert_eq!(
        (av.kind.as_str(), av.alpha, av.beta),
        ("mu96", 0.5, Some(0.0))
    );

    let bad = |args: &[&str], needle: &str| {
        let o = discdiag(args);
        assert_eq!(o.status.code(), Some(2));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{err}");
    };
    let o = out.to_str().unwrap();
    bad(&["simulate", "--scene", "cube", "-o", o], "unknown scene");
    bad(
        &["simulate", "--scene", "disc", "--convergence", "-o", o],
        "sod and ring",
    );
    bad(
        &["simulate", "--scene", "sod", "--av", "sph", "-o", o],
        "sph",
    );
    bad(
        &["simulate", "--scene", "ring", "--av", "mg83", "-o", o],
        "Mu96",
    );
    std::fs::write(&cfg, "scene = \"sod\"\nspeed = 3\n").unwrap();
    bad(
        &["simulate", "--config", cfg.to_str().unwrap(), "-o", o],
        "speed",
    );
}
