//! End-to-end tests of `alpha-rs`, `mach-fluct` and `anisotropy` on a
//! simulated disc: outputs, JSON layout, time averages, one-line errors.

mod common;

use common::{discdiag, ok};

#[test]
fn fluctuation_commands_on_a_simulated_disc() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = d.join("run");
    ok(&discdiag(&[
        "simulate",
        "--scene",
        "disc",
        "--n",
        "4000",
        "--tmax",
        "0.1",
        "--dt-out",
        "0.05",
        "-o",
        run.to_str().unwrap(),
    ]));
    let snaps: Vec<String> = (1..=2)
        .map(|k| {
            run.join(format!("snap_{k:05}.h5"))
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let out = |name: &str| d.join(name).to_string_lossy().into_owned();
    let args = |cmd: &str, o: &str, p: &str| {
        let mut a = vec![cmd.to_string()];
        a.extend(snaps.iter().cloned());
        a.extend(["--nr", "8", "--nz", "4", "-o", &out(o), "--plot", &out(p)].map(String::from));
        a
    };
    for (cmd, o, p) in [
        ("alpha-rs", "ars.csv", "ars.png"),
        ("mach-fluct", "mf.json", "mf.svg"),
        ("anisotropy", "an.json", "an.png"),
    ] {
        let a = args(cmd, o, p);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let text = ok(&discdiag(&a));
        // Two snapshots: the scatter over time is printed.
        let first = text.lines().next().unwrap();
        assert!(
            first.contains(" ± ") && !first.contains("no scatter"),
            "{text}"
        );
        for f in [o, p] {
            assert!(
                std::fs::metadata(d.join(f)).unwrap().len() > 100,
                "{cmd}: {f}"
            );
        }
    }
    let csv = std::fs::read_to_string(d.join("ars.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "R,z,z_over_H,alpha_rs,alpha_rs_std,n"
    );
    let mf: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("mf.json")).unwrap()).unwrap();
    let mean = mf["ma_f_mean"]["mean"].as_f64().unwrap();
    assert!(mean > 0.0 && mean.is_finite(), "{mean}");
    assert_eq!(mf["estimator"], "modulus");
    assert_eq!(mf["mean_field"], "linear");
    assert_eq!(mf["ma_f"]["quantity"], "Ma_f");
    // The rms and the paper's plain cell mean, named as such.
    let a = args("mach-fluct", "mf_rms.csv", "mf_rms.png");
    let mut a: Vec<&str> = a.iter().map(String::as_str).collect();
    a.extend(["--ma-f", "rms", "--mean-field", "cell"]);
    let text = ok(&discdiag(&a));
    assert!(text.starts_with("Ma_f_rms (cell mean field)"), "{text}");
    let csv = std::fs::read_to_string(d.join("mf_rms.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "R,z,z_over_H,ma_f_rms,ma_f_rms_std,n,ma_R_rms,ma_theta_rms,ma_z_rms"
    );
    let r = discdiag(&["mach-fluct", &snaps[0], "--mean-field", "mean"]);
    assert_ne!(r.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&r.stderr).contains("expected linear or cell"));
    let an: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("an.json")).unwrap()).unwrap();
    assert_eq!(an["mean_field"], "linear");
    for k in [
        "delta_R",
        "delta_theta",
        "delta_z",
        "sigma_R",
        "sigma_theta",
        "sigma_z",
    ] {
        let v = an[k]["mean"].as_f64().unwrap();
        assert!(v.is_finite(), "{k}");
        assert!(an[k]["std"].as_f64().unwrap() >= 0.0, "{k}");
    }
    // Eq. 23: the components are not independent: sum_i delta_i sigma_i^2 = 0
    // for one snapshot (time means of delta and sigma need not keep it).
    let one = ok(&discdiag(&[
        "anisotropy",
        &snaps[0],
        "--nr",
        "8",
        "--nz",
        "4",
        "-o",
        &out("an1.json"),
    ]));
    // One snapshot has no scatter over time: none printed, and said so.
    assert!(
        one.contains("one snapshot: no scatter over time") && !one.contains('±'),
        "{one}"
    );
    let an: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("an1.json")).unwrap()).unwrap();
    let s = |k: &str| an[k]["mean"].as_f64().unwrap();
    let sum = s("delta_R") * s("sigma_R").powi(2)
        + s("delta_theta") * s("sigma_theta").powi(2)
        + s("delta_z") * s("sigma_z").powi(2);
    assert!(sum.abs() < 1e-9 * s("sigma_R").powi(2), "{sum}");
}

#[test]
fn a_snapshot_without_an_eos_is_a_clear_error() {
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/gadget/disc2k_gadget.hdf5"
    );
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("a.csv");
    let r = discdiag(&[
        "alpha-rs",
        fixture,
        "--centre",
        "5,5,5",
        "-o",
        o.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("equation of state") && err.contains("disc2k_gadget"),
        "{err}"
    );
    assert!(!o.exists());
}

/// Phantom's initial disc has v_z = 0 exactly: no vertical dispersion, so
/// no anisotropy, and the error says which dispersion and why.
#[test]
fn a_disc_without_fluctuations_has_no_anisotropy() {
    let r = discdiag(&[
        "anisotropy",
        &common::fixture("phantom/disc20k_00000").to_string_lossy(),
    ]);
    common::assert_clear_error(
        &r,
        "dispersion of u_z over the radial range is 0e0, not positive",
    );
}
