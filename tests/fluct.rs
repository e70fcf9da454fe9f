//! End-to-end tests of the ring and particle-tracking commands (spectrum,
//! pdf, diffusion): tables, JSON summaries, figures, time averages and
//! one-line errors, on the Phantom fixture's particles (with velocity fields
//! laid on them) and on particle sequences made in the test.

mod common;

use discdiag_sim::rng::Rng;

use common::{assert_clear_error, csv, discdiag, json, ok};

use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use discdiag_analysis::fluct::spectrum;
use discdiag_analysis::io::{self, ReadOptions, WriteOptions};
use discdiag_analysis::meta::{LocallyIsothermal, Meta, RadiusGeometry};
use discdiag_analysis::{Columns, Snapshot};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/phantom/disc20k_00000")
}

/// The fixture's particles at time `t` with Keplerian rotation plus
/// `v_R = a cos(m0 theta)` and `v_z = a sin(m0 theta)`, written as Parquet.
fn mode_on_fixture(path: &Path, t: f64, a: f64, m0: f64) {
    let s = io::read(&fixture(), &ReadOptions::default()).unwrap();
    let col = |n: &str| s.f64s(n).unwrap().to_vec();
    let (x, y) = (col("x"), col("y"));
    let (mut vx, mut vy, mut vz) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..x.len() {
        let (r, th) = (x[i].hypot(y[i]), y[i].atan2(x[i]));
        let (sn, cs) = th.sin_cos();
        let (ur, vt) = (a * (m0 * th).cos(), r.powf(-0.5));
        vx.push(ur * cs - vt * sn);
        vy.push(ur * sn + vt * cs);
        vz.push(a * (m0 * th).sin());
    }
    let c = Columns {
        id: Some(s.ids().unwrap().to_vec()),
        x,
        y,
        z: col("z"),
        v: Some([vx, vy, vz]),
        m: col("m"),
        h: col("h"),
        rho: Some(col("rho")),
        ..Columns::default()
    };
    let meta = Meta {
        time: t,
        ..s.meta.clone()
    };
    let snap = Snapshot::from_columns(c, meta).unwrap();
    io::write(path, &snap, &WriteOptions::default()).unwrap();
}

#[test]
fn spectrum_of_a_mode_on_the_fixture_table_json_figure_and_time_average() {
    let dir = tempfile::tempdir().unwrap();
    let (a0, a1, m0, r_s) = (0.01, 0.02, 4.0, 1.5);
    let (f0, f1) = (dir.path().join("s0.parquet"), dir.path().join("s1.parquet"));
    mode_on_fixture(&f0, 0.0, a0, m0);
    mode_on_fixture(&f1, 1.0, a1, m0);
    let (out, js, png) = (
        dir.path().join("p.csv"),
        dir.path().join("p.json"),
        dir.path().join("p.png"),
    );
    let (f0s, f1s) = (f0.to_str().unwrap(), f1.to_str().unwrap());
    let args = ["spectrum", f0s, "--R", "1.5", "--points", "256"];
    let text = ok(&discdiag(
        &[
            &args[..],
            &["-o", out.to_str().unwrap(), "--plot", png.to_str().unwrap()],
        ]
        .concat(),
    ));
    assert!(text.contains("k_2 = 1/h"), "{text}");
    assert!(png.metadata().unwrap().len() > 10_000);
    let (head, rows) = csv(&out);
    assert_eq!(
        head,
        [
            "k",
            "P_R",
            "P_theta",
            "P_z",
            "P_R_std",
            "P_theta_std",
            "P_z_std",
            "transfer"
        ]
    );
    assert_eq!(rows.len(), 127);
    let peak = rows.iter().max_by(|a, b| a[1].total_cmp(&b[1])).unwrap();
    assert!((peak[0] - m0 / (2.0 * PI * r_s)).abs() < 1e-12);
    // The kernel smooths the mode (k h = 0.22) by 1.5 % in power (its
    // Fourier transform); the irregular particles move a little of the
    // power to other wavenumbers: within 5 %.
    assert!(
        (peak[1] / (a0 * a0 / 2.0) - 1.0).abs() < 0.05,
        "P_R = {}",
        peak[1]
    );
    let pz = rows.iter().max_by(|a, b| a[3].total_cmp(&b[3])).unwrap();
    assert!(
        (pz[3] / (a0 * a0 / 2.0) - 1.0).abs() < 0.05,
        "P_z = {}",
        pz[3]
    );
    // Two snapshots: the mean and the standard deviation over time.
    ok(&discdiag(
        &[
            &[
                "spectrum",
                f0s,
                f1s,
                "--R",
                "1.5",
                "--points",
                "256",
                "--fit-slope",
                "0.5",
            ][..],
            &["-o", js.to_str().unwrap()],
        ]
        .concat(),
    ));
    let j = json(&js);
    assert_eq!(j["times"], serde_json::json!([0.0, 1.0]));
    let k2 = j["k2"]["mean"].as_f64().unwrap();
    let h = j["h"]["mean"].as_f64().unwrap();
    assert!((k2 - 1.0 / h).abs() < 0.05 * k2 && h > 0.03 && h < 0.2);
    let i = (m0 - 1.0) as usize;
    let p = &j["P"][0][i];
    let (p0, p1) = (a0 * a0 / 2.0, a1 * a1 / 2.0);
    assert!((p["mean"].as_f64().unwrap() / (0.5 * (p0 + p1)) - 1.0).abs() < 0.1);
    assert!((p["std"].as_f64().unwrap() / ((p1 - p0) / 2f64.sqrt()) - 1.0).abs() < 0.1);
    assert_eq!(j["slopes"].as_array().unwrap().len(), 3);
    // The fit window ends where the kernel transfer falls to 0.9.
    let k_w = j["fit_k_max"].as_f64().unwrap();
    assert!((k_w / k2 - spectrum::window_top()).abs() < 1e-12);
    assert_eq!(j["fit_method"], spectrum::FIT_METHOD);
    let i_w = j["k"]
        .as_array()
        .unwrap()
        .iter()
        .position(|k| k.as_f64().unwrap() > k_w)
        .unwrap();
    let t = |i: usize| j["transfer"][i].as_f64().unwrap();
    assert!(t(i_w - 1) >= spectrum::TRANSFER_MIN && t(i_w) < spectrum::TRANSFER_MIN);
    // --fit-slope without a value: k_1 = k_W / 4, and the window is said.
    let js1 = dir.path().join("p1.json");
    let text = ok(&discdiag(&[
        "spectrum",
        f0s,
        "--R",
        "1.5",
        "--points",
        "256",
        "--fit-slope",
        "-o",
        js1.to_str().unwrap(),
    ]));
    assert!(text.contains(spectrum::FIT_METHOD), "{text}");
    let j1 = json(&js1);
    let (k1, k_w) = (
        j1["fit_k1"].as_f64().unwrap(),
        j1["fit_k_max"].as_f64().unwrap(),
    );
    assert!((k1 - 0.25 * k_w).abs() < 1e-12 * k_w);
    assert!(text.contains(&format!("k = {k1:.4} .. {k_w:.4}")), "{text}");
}

#[test]
fn pdf_of_the_density_with_the_log_normal_model() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("s.parquet");
    mode_on_fixture(&f, 0.0, 0.01, 4.0);
    let (out, js, svg) = (
        dir.path().join("pdf.csv"),
        dir.path().join("pdf.json"),
        dir.path().join("pdf.svg"),
    );
    let fs = f.to_str().unwrap();
    let base = ["pdf", fs, "--R", "1.5", "--points", "512", "--bins", "20"];
    let text = ok(&discdiag(
        &[
            &base[..],
            &["-o", out.to_str().unwrap(), "--plot", svg.to_str().unwrap()],
        ]
        .concat(),
    ));
    assert!(
        text.contains("S = ") && text.contains("Eq. 27 predicts"),
        "{text}"
    );
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
    let (head, rows) = csv(&out);
    assert_eq!(head, ["x", "pdf", "pdf_std", "pdf_lognormal"]);
    assert_eq!(rows.len(), 20);
    let dx = rows[1][0] - rows[0][0];
    let total: f64 = rows.iter().map(|r| r[1] * dx).sum();
    assert!((total - 1.0).abs() < 1e-9);
    ok(&discdiag(
        &[&base[..], &["-o", js.to_str().unwrap()]].concat(),
    ));
    let j = json(&js);
    assert_eq!(j["quantity"], "ln_rho");
    let l = &j["lognormal"];
    // Ma of the imposed field: sqrt(<u_R^2 + u_z^2>) = 0.01 over c_s(1.5)
    // (the fixture's EOS is spherical; at z = 0 that is c_s(R)).
    let cs = 0.05 * 1.5f64.powf(-0.375);
    let ma = l["mach"]["mean"].as_f64().unwrap();
    assert!((ma / (0.01 / cs) - 1.0).abs() < 0.15, "Ma = {ma}");
    let s2 = l["sigma_p2"].as_f64().unwrap();
    assert!((s2 - (0.25 * ma * ma).ln_1p()).abs() < 1e-15);
    // No ax ay az: the header's `phantom` AV is not the simulator's.
    assert_clear_error(
        &discdiag(&["pdf", fs, "--R", "1.5", "--quantity", "a_theta"]),
        "no column `ax`; computing a_theta with the force routine: the header's artificial viscosity `phantom`",
    );
    let text = ok(&discdiag(&[
        "pdf",
        fs,
        "--R",
        "1.5",
        "--points",
        "128",
        "--quantity",
        "a_theta",
        "--av",
        "mg83",
        "--alpha",
        "1",
        "--beta",
        "2",
        "-o",
        js.to_str().unwrap(),
    ]));
    assert!(text.contains("accelerations computed with the simulator's force routine (Eq. 1, mg83 alpha = 1, beta = 2)"), "{text}");
    assert!(
        json(&js)["accelerations"]
            .as_str()
            .unwrap()
            .contains("force routine")
    );
}

/// `n` particles in the annulus R in [1.9, 2.1] with Ornstein-Uhlenbeck
/// vertical velocities (variance 1e-4, correlation time 2), written every
/// 0.4 to t = 16 as Parquet files; after snapshot `drop_after` the last
/// tenth of them is gone. Returns the paths.
fn ou_files(dir: &Path, n: usize, drop_after: usize) -> Vec<String> {
    let (s2, tau, dt): (f64, f64, f64) = (1e-4, 2.0, 0.4);
    let mut rng = Rng::new(17);
    let mut pos: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            let (r, th) = (1.9 + 0.2 * rng.uniform(), TAU * rng.uniform());
            [r * th.cos(), r * th.sin(), 0.0]
        })
        .collect();
    let mut vz: Vec<f64> = (0..n).map(|_| s2.sqrt() * rng.normal()).collect();
    let decay = (-dt / tau).exp();
    let eos = LocallyIsothermal::unfloored(0.05, 0.75, RadiusGeometry::Cylindrical).unwrap();
    (0..=40)
        .map(|k| {
            let keep = if k > drop_after { n - n / 10 } else { n };
            let c = Columns {
                id: Some((100..100 + keep as u64).collect()),
                x: pos[..keep].iter().map(|p| p[0]).collect(),
                y: pos[..keep].iter().map(|p| p[1]).collect(),
                z: pos[..keep].iter().map(|p| p[2]).collect(),
                v: Some([vec![0.0; keep], vec![0.0; keep], vz[..keep].to_vec()]),
                m: vec![1e-7; keep],
                h: vec![0.05; keep],
                ..Columns::default()
            };
            let meta = Meta {
                time: k as f64 * dt,
                eos: Some(eos),
                ..Meta::default()
            };
            let path = dir.join(format!("ou_{k:03}.parquet"));
            let snap = Snapshot::from_columns(c, meta).unwrap();
            io::write(&path, &snap, &WriteOptions::default()).unwrap();
            for (p, v) in pos.iter_mut().zip(vz.iter_mut()) {
                p[2] += *v * dt;
                *v = *v * decay + (s2 * (1.0 - decay * decay)).sqrt() * rng.normal();
            }
            path.to_str().unwrap().to_string()
        })
        .collect()
}

#[test]
fn diffusion_of_a_random_walk_table_json_figure_and_accretion() {
    let dir = tempfile::tempdir().unwrap();
    let files = ou_files(dir.path(), 5000, 30);
    let (out, js, png) = (
        dir.path().join("d.csv"),
        dir.path().join("d.json"),
        dir.path().join("d.png"),
    );
    let mut args: Vec<&str> = vec!["diffusion"];
    args.extend(files.iter().map(String::as_str));
    args.extend(["--R", "2", "--dR", "0.4"]);
    let text = ok(&discdiag(
        &[
            &args[..],
            &["-o", out.to_str().unwrap(), "--plot", png.to_str().unwrap()],
        ]
        .concat(),
    ));
    assert!(text.contains("500 dropped"), "{text}");
    let (head, rows) = csv(&out);
    assert_eq!(head, ["t", "szz", "D_T", "D_T_over_csH", "n"]);
    assert_eq!(rows.len(), 41);
    assert_eq!(rows[0][2], 0.0);
    assert_eq!(rows[40][4], 4500.0);
    ok(&discdiag(
        &[&args[..], &["-o", js.to_str().unwrap()]].concat(),
    ));
    let j = json(&js);
    // D = s2 tau = 2e-4; 5000 particles: about 6 % statistical error.
    let d = j["d_t_asymptotic"].as_f64().unwrap();
    assert!((d / 2e-4 - 1.0).abs() < 0.2, "D_T = {d}");
    assert_eq!(j["selected"], 5000);
    assert_eq!(j["dropped"], 500);
    // The jackknife error over the particles: about 6 % of D_T here.
    let err = j["d_t_asymptotic_err"].as_f64().unwrap();
    assert!(err > 0.01 * d && err < 0.2 * d, "± {err}");
    assert_eq!(j["warnings"].as_array().unwrap().len(), 0);
    assert!(png.metadata().unwrap().len() > 10_000);
    // Every tenth snapshot: dt = 4 is 1.41 / Omega(2), a warning on stderr.
    let coarse: Vec<&str> = files.iter().step_by(10).map(String::as_str).collect();
    let r = discdiag(&[&["diffusion"], &coarse[..], &["--R", "2", "--dR", "0.4"]].concat());
    ok(&r);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("warning: D_T at R = 2") && err.contains("1.41 / Omega(R)"),
        "{err}"
    );
}

#[test]
fn bad_input_is_one_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let fx = fixture();
    let s = fx.to_str().unwrap();
    let out = dir.path().join("out.csv");
    let o = out.to_str().unwrap();
    assert_clear_error(
        &discdiag(&["spectrum", s, "--R", "9", "-o", o]),
        "the ring lies outside the disc",
    );
    assert_clear_error(
        &discdiag(&["spectrum", s, "--R", "1.5", "--z", "0.6", "-o", o]),
        "beyond the disc surface",
    );
    assert_clear_error(
        &discdiag(&["pdf", s, "--R", "1.5", "--points", "4", "-o", o]),
        "the ring needs 8 to 65536 points, got 4",
    );
    assert_clear_error(
        &discdiag(&["spectrum", s, "--R", "1.5", "--points", "10000000", "-o", o]),
        "the ring needs 8 to 65536 points, got 10000000: 256 to 4096 resolve",
    );
    // An eta that would make the density iteration search the disc.
    for eta in ["1e12", "nan"] {
        assert_clear_error(
            &discdiag(&["spectrum", s, "--R", "1.5", "--eta", eta, "-o", o]),
            "of h = eta (m/rho)^(1/3) must be within 0 .. 4",
        );
    }
    // No ids, then a repeated id.
    let noid = dir.path().join("noid.parquet");
    let snap = io::read(&fx, &ReadOptions::default()).unwrap();
    io::write(
        &noid,
        &snap.project(&["vz"]).unwrap(),
        &WriteOptions::default(),
    )
    .unwrap();
    let n = noid.to_str().unwrap();
    let files = ou_files(dir.path(), 20, 100);
    assert_clear_error(
        &discdiag(&["diffusion", &files[0], n, "-o", o]),
        "has no particle ids",
    );
    // The fixture's initial conditions have v_z = 0.
    assert_clear_error(
        &discdiag(&["diffusion", s, s, "--R", "1.5", "-o", o]),
        "so S_zz vanishes",
    );
    let dup = dir.path().join("dup.parquet");
    let mut c = Columns {
        id: Some(vec![5, 5]),
        x: vec![2.0, 2.0],
        y: vec![0.0, 0.1],
        z: vec![0.0; 2],
        v: Some([vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]]),
        m: vec![1e-7; 2],
        h: vec![0.05; 2],
        ..Columns::default()
    };
    let meta = Meta {
        time: 100.0,
        ..Meta::default()
    };
    io::write(
        &dup,
        &Snapshot::from_columns(c.clone(), meta.clone()).unwrap(),
        &WriteOptions::default(),
    )
    .unwrap();
    assert_clear_error(
        &discdiag(&["diffusion", &files[0], dup.to_str().unwrap(), "-o", o]),
        "holds the id 5 twice",
    );
    assert_clear_error(
        &discdiag(&["diffusion", &files[1], &files[0], "-o", o]),
        "snapshot times must increase",
    );
    c.id = Some(vec![1, 2]);
    let lone = dir.path().join("lone.parquet");
    io::write(
        &lone,
        &Snapshot::from_columns(c, meta).unwrap(),
        &WriteOptions::default(),
    )
    .unwrap();
    assert_clear_error(
        &discdiag(&["diffusion", lone.to_str().unwrap(), "-o", o]),
        "equation of state",
    );
    assert!(!out.exists());
}
