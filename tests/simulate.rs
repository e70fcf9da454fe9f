//! End-to-end tests of `discdiag simulate`: outputs, restart, convergence,
//! config file and bad input.

mod common;

use common::{assert_clear_error, csv, discdiag, json, ok};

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

/// The names of the files in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn restart_takes_the_cadence_from_the_header_and_continues_the_run_exactly() {
    let full = tempfile::tempdir().unwrap();
    let part = tempfile::tempdir().unwrap();
    // dt-out 0.025 is not the disc's default (pi/2): a restart that took
    // the default would number its outputs and place them otherwise.
    let common = [
        "simulate",
        "--scene",
        "disc",
        "--n",
        "400",
        "--seed",
        "3",
        "--dt-out",
        "0.025",
        "--threads",
        "1",
    ];
    let run = |dir: &Path, extra: &[&str]| {
        let mut args = common.to_vec();
        args.extend(["-o", dir.to_str().unwrap()]);
        args.extend(extra);
        ok(&discdiag(&args));
    };
    let steps = |dir: &Path| json(&dir.join("run.json"))["steps"].as_u64().unwrap();
    run(full.path(), &["--tmax", "0.1"]);
    run(part.path(), &["--tmax", "0.05"]);
    let steps_before = steps(part.path());
    let earlier: Vec<Vec<u8>> = (0..3)
        .map(|k| std::fs::read(part.path().join(format!("snap_{k:05}.h5"))).unwrap())
        .collect();
    let restart = part.path().join("snap_00002.h5");
    let p = part.path().to_str().unwrap();
    let again = |extra: &[&str]| {
        let mut args = vec!["simulate", "--restart", restart.to_str().unwrap()];
        args.extend(extra);
        args.extend(["--threads", "1", "-o", p]);
        discdiag(&args)
    };
    // A cadence that contradicts the header is refused.
    assert_clear_error(
        &again(&["--tmax", "0.1", "--dt-out", "0.05"]),
        "contradicts the run's dt_out 0.025",
    );
    assert_clear_error(&again(&["--tmax", "0.1", "--replace"]), "--replace");
    // A restart that cannot continue the run is refused, writing nothing.
    assert_clear_error(
        &again(&["--tmax", "0.04"]),
        "the end time 0.04 is not after the snapshot's time 0.05: nothing to continue (--tmax)",
    );
    assert_clear_error(
        &again(&["--tmax", "0.1", "--scene", "sod"]),
        "the scene sod is not the snapshot's: it is of a disc run",
    );
    // What a restart cannot change, or would do other than asked.
    assert_clear_error(
        &again(&["--tmax", "0.1", "--global-dt"]),
        "the run takes block time steps, which a restart continues: leave out the one global time step (--global-dt)",
    );
    assert_clear_error(
        &again(&["--tmax", "1e9"]),
        "at most 10000 allowed: give an earlier end time (--tmax)",
    );
    assert_clear_error(
        &again(&["--tmax", "0.1", "--convergence"]),
        "cannot be used with '--convergence'",
    );
    assert_eq!(names(part.path()).len(), 3 + 2, "{:?}", names(part.path()));
    ok(&again(&["--tmax", "0.1"]));
    assert_eq!(names(part.path()), names(full.path()));
    for (k, bytes) in earlier.iter().enumerate() {
        let f = part.path().join(format!("snap_{k:05}.h5"));
        assert!(
            std::fs::read(&f).unwrap() == *bytes,
            "{} was rewritten",
            f.display()
        );
    }
    for k in 0..=4 {
        let f = format!("snap_{k:05}.h5");
        let a = io::read(&full.path().join(&f), &ReadOptions::default()).unwrap();
        let b = io::read(&part.path().join(&f), &ReadOptions::default()).unwrap();
        assert_eq!(a.meta.time, b.meta.time, "{f}");
        assert_eq!(a.ids().unwrap(), b.ids().unwrap(), "{f}");
        for c in [
            "x", "y", "z", "vx", "vy", "vz", "m", "h", "rho", "ax", "ay", "az",
        ] {
            assert_eq!(a.f64s(c).unwrap(), b.f64s(c).unwrap(), "{f}: column {c}");
        }
        assert_eq!(a.meta.accreted, b.meta.accreted, "{f}");
        // One run: the restart kept the run's id and its numbering.
        let id = |s: &discdiag_analysis::Snapshot, k: &str| s.meta.parameters[k].clone();
        assert_eq!(id(&b, "output"), k.to_string());
        assert_eq!(
            id(&b, "run_id"),
            id(
                &io::read(&restart, &ReadOptions::default()).unwrap(),
                "run_id"
            )
        );
    }
    // The same time steps as the uninterrupted run.
    assert_eq!(steps_before + steps(part.path()), steps(full.path()));
    // Restarted again from snapshot 2 in its directory, the run would
    // overwrite snapshots 3 and 4: refused, naming the first, touching
    // nothing.
    let later = std::fs::read(part.path().join("snap_00003.h5")).unwrap();
    assert_clear_error(
        &again(&["--tmax", "0.2"]),
        "holds snap_00003.h5, written after the snapshot restarted from",
    );
    assert!(std::fs::read(part.path().join("snap_00003.h5")).unwrap() == later);
    assert_eq!(names(part.path()), names(full.path()));
    let (_, rows_a) = csv(&full.path().join("timeseries.csv"));
    let (_, rows_b) = csv(&part.path().join("timeseries.csv"));
    assert_eq!(rows_a.len(), rows_b.len());
    for (ra, rb) in rows_a.iter().zip(&rows_b) {
        assert_eq!(ra[..10], rb[..10]);
    }
}

#[test]
fn a_run_never_mixes_with_another_in_its_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let o = out.to_str().unwrap();
    let sod = |n: &str, tmax: &str, extra: &[&str]| {
        let mut args = vec![
            "simulate", "--scene", "sod", "--n", n, "--tmax", tmax, "--dt-out", "0.025", "-o", o,
        ];
        args.extend(extra);
        discdiag(&args)
    };
    ok(&sod("400", "0.1", &[]));
    let first = names(&out);
    assert_eq!(first.iter().filter(|f| f.ends_with(".h5")).count(), 5);
    let before = std::fs::read(out.join("snap_00004.h5")).unwrap();
    // A second run into the same directory is refused, touching nothing.
    assert_clear_error(&sod("200", "0.05", &[]), "--replace");
    assert_eq!(names(&out), first);
    assert!(std::fs::read(out.join("snap_00004.h5")).unwrap() == before);
    // --replace does not replace a directory holding a file no run wrote.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    assert_clear_error(
        &sod("200", "0.05", &["--replace"]),
        "notes.txt, which the earlier output there did not write",
    );
    assert!(std::fs::read(out.join("snap_00004.h5")).unwrap() == before);
    std::fs::remove_file(out.join("notes.txt")).unwrap();
    // --replace replaces the directory whole: no snapshot of the first run
    // is left, and nothing is left beside it.
    ok(&sod("200", "0.05", &["--replace"]));
    assert_eq!(
        names(&out),
        [
            "run.json",
            "snap_00000.h5",
            "snap_00001.h5",
            "snap_00002.h5",
            "timeseries.csv"
        ]
    );
    let n = |f: &str| {
        io::read(&out.join(f), &ReadOptions::default())
            .unwrap()
            .len()
    };
    assert_eq!(n("snap_00000.h5"), n("snap_00002.h5"));
    assert!(n("snap_00000.h5") < 300);
    assert_eq!(names(tmp.path()), ["run"]);
    // A directory of other files is never replaced.
    let notes = tmp.path().join("notes");
    std::fs::create_dir(&notes).unwrap();
    std::fs::write(notes.join("keep.txt"), "mine").unwrap();
    let r = discdiag(&[
        "simulate",
        "--scene",
        "sod",
        "--n",
        "200",
        "--tmax",
        "0.05",
        "--replace",
        "-o",
        notes.to_str().unwrap(),
    ]);
    assert_clear_error(&r, "not an earlier output");
    assert_eq!(names(&notes), ["keep.txt"]);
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
    // Requests the run could not carry out are refused before any work.
    bad(
        &[
            "simulate", "--scene", "sod", "--dt-out", "1e-12", "--tmax", "0.01", "-o", o,
        ],
        "would be 10000000000 snapshots, at most 10000 allowed",
    );
    bad(
        &["simulate", "--scene", "sod", "--alpha", "1e6", "-o", o],
        "the viscosity's alpha = 1000000 must be within 0 .. 10",
    );
    bad(
        &["simulate", "--scene", "sod", "--beta", "1e6", "-o", o],
        "the viscosity's beta = 1000000 must be within 0 .. 20",
    );
    bad(
        &["simulate", "--scene", "disc", "--n", "1000000000", "-o", o],
        "1000000000 particles would need about 9000.0 GB",
    );
    bad(
        &["simulate", "--scene", "ring", "--n", "1", "-o", o],
        "a run needs at least 2 particles, 1 given (--n)",
    );
    bad(
        &[
            "simulate",
            "--scene",
            "sod",
            "--convergence",
            "--relax",
            "1",
            "-o",
            o,
        ],
        "no relaxation (--relax)",
    );
    // A device never ends: refused, not read into memory.
    bad(
        &["simulate", "--config", "/dev/zero", "-o", o],
        "/dev/zero: is a device, not a text file",
    );
    std::fs::write(&cfg, "scene = \"sod\"\nspeed = 3\n").unwrap();
    bad(
        &["simulate", "--config", cfg.to_str().unwrap(), "-o", o],
        "speed",
    );
}

/// A run that fails before its first output leaves no directory behind,
/// and requests that could not start in reasonable time are refused
/// before any work: 10^5 threads, a demo with no snapshot per orbit.
#[test]
fn failed_or_impossible_runs_leave_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let o = out.to_str().unwrap();
    // Two particles: the first density pass cannot converge.
    assert_clear_error(
        &discdiag(&["simulate", "--n", "2", "-o", o]),
        "density iteration did not converge",
    );
    assert!(!out.exists(), "left {}", out.display());
    let start = std::time::Instant::now();
    assert_clear_error(
        &discdiag(&["simulate", "--n", "100", "--threads", "100000", "-o", o]),
        "100000 threads: at most 1024",
    );
    assert!(start.elapsed().as_secs() < 20, "{:?}", start.elapsed());
    let demo = discdiag(&["demo", "--per-orbit", "0", "-o", o]);
    assert_eq!(demo.status.code(), Some(2));
    let err = String::from_utf8_lossy(&demo.stderr);
    assert!(
        err.starts_with("error: invalid value '0' for '--per-orbit <PER_ORBIT>'"),
        "{err}"
    );
    assert!(!out.exists(), "left {}", out.display());
}

#[test]
fn a_restart_of_a_run_relaxed_with_accretion_writes_the_same_bytes() {
    // The relaxation of this disc accretes two of its 500 particles; the
    // snapshots say N = 498, and a restart from the first output writes
    // the second byte for byte.
    let tmp = tempfile::tempdir().unwrap();
    let (run, again) = (tmp.path().join("run"), tmp.path().join("again"));
    ok(&discdiag(&[
        "simulate",
        "--scene",
        "disc",
        "--n",
        "500",
        "--tmax",
        "0.02",
        "--dt-out",
        "0.01",
        "--relax",
        "0.05",
        "-o",
        run.to_str().unwrap(),
    ]));
    let first = io::read(&run.join("snap_00001.h5"), &ReadOptions::default()).unwrap();
    assert!(first.len() < 500, "no particle accreted: {}", first.len());
    ok(&discdiag(&[
        "simulate",
        "--restart",
        run.join("snap_00001.h5").to_str().unwrap(),
        "-o",
        again.to_str().unwrap(),
    ]));
    assert!(
        std::fs::read(run.join("snap_00002.h5")).unwrap()
            == std::fs::read(again.join("snap_00002.h5")).unwrap()
    );
}
