//! End-to-end tests of `discdiag compare` on hand-written summary.json files.

mod common;

use std::path::Path;

use common::{Csv, assert_clear_error, discdiag, json, labelled_csv, ok};
use serde_json::json;

/// A report directory `dir/name` holding a summary.json with the given
/// run parameters and alpha_cont, alpha_2D at R = 1.
fn report(dir: &Path, name: &str, av: &str, alpha: f64, n: u64, a_cont: f64, a2d: [f64; 2]) {
    let v = |x: f64| json!({"value": x, "err": x / 10.0});
    let s = json!({
        "version": 1,
        "run": {"name": name, "n": n, "av": av, "alpha": alpha, "beta": 0.0,
                "snapshots": 2, "t_first": 1.0, "t_last": 2.0, "format": "native"},
        "alpha_2d": [{"R": 1.0, "value": a2d[0], "err": a2d[1]}],
        "alpha_2d_mean": {"value": a2d[0], "err": a2d[1]},
        "alpha_cont": [{"R": 1.0, "value": a_cont, "err": null}],
        "re_eff": [{"R": 1.0, "value": 20.0 / a2d[0], "err": 1.0}],
        "alpha_rs_mean": v(-0.001),
        "re_t": v(2e4),
        "mdot0": v(1e-6 * alpha),
        "mdot0_msun_yr": null,
        "d_t_over_csh": v(5e-3 / alpha),
        "ma_f_mean": v(0.1 / alpha),
        "delta": {"R": v(0.4), "theta": v(-0.2), "z": v(-0.1)},
        "spectral_slope": [{"component": "R", "slope": v(-1.7)}],
        "spectral_k1": 3.0,
        "pdf_lnrho": {"S": v(-0.3), "K": v(3.4)},
        "pdf_a_theta": {"S": v(0.02), "K": v(3.0)},
        "notes": ["mdot0_msun_yr: the files have no units"],
        "outputs": []
    });
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("summary.json"), s.to_string()).unwrap();
}

#[test]
fn compare_two_reports() {
    let dir = tempfile::tempdir().unwrap();
    report(
        dir.path(),
        "S6",
        "mg83",
        1.0,
        200_000,
        0.0301,
        [0.049, 0.0063],
    );
    report(
        dir.path(),
        "S17",
        "mu96",
        1.0,
        1_000_000,
        0.0601,
        [0.0759, 0.0043],
    );
    let out = dir.path().join("cmp");
    let (a, b, o) = (
        dir.path().join("S6"),
        dir.path().join("S17"),
        out.to_str().unwrap(),
    );
    let stdout = ok(&discdiag(&[
        "compare",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        o,
    ]));
    let listing = json(&out.join("comparison.json"));
    let outputs = listing["outputs"].as_array().unwrap();
    // One line per file written: every listed file, then the listing.
    assert_eq!(stdout.lines().count(), outputs.len() + 1);
    for o in outputs {
        let p = out.join(o["path"].as_str().unwrap());
        assert!(p.is_file(), "{}", p.display());
        assert!(stdout.contains(p.to_str().unwrap()));
    }
    assert!(out.join("fig11_alpha_2d_alpha_cont.png").is_file());
    assert_eq!(listing["runs"][1]["name"], "S17");
    // No Msun/yr anywhere: Fig. 5 in code units, and the headline table
    // leaves that column out.
    let notes: Vec<&str> = listing["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert!(
        notes.iter().any(|n| n.contains("mdot0_msun_yr")),
        "{notes:?}"
    );
    let Csv { head, rows, labels } = labelled_csv(&out.join("table3.csv"));
    assert_eq!(
        head,
        [
            "run",
            "N",
            "alpha",
            "beta",
            "R",
            "alpha_cont",
            "alpha_2d",
            "alpha_2d_err"
        ]
    );
    assert_eq!(
        rows,
        [
            [0.0, 2e5, 1.0, 0.0, 1.0, 0.0301, 0.049, 0.0063],
            [1.0, 1e6, 1.0, 0.0, 1.0, 0.0601, 0.0759, 0.0043],
        ]
    );
    assert_eq!(labels["name"], ["S6", "S17"]);
}

#[test]
fn a_malformed_summary_is_one_error_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    report(dir.path(), "S6", "mg83", 1.0, 200_000, 0.03, [0.05, 0.006]);
    let bad = dir.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    std::fs::write(bad.join("summary.json"), "{\"version\": 1, \"run\": ").unwrap();
    let out = dir.path().join("cmp");
    let res = discdiag(&[
        "compare",
        dir.path().join("S6").to_str().unwrap(),
        bad.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let line = assert_clear_error(&res, "bad/summary.json");
    assert!(line.contains("not a discdiag summary"), "{line}");
    assert!(!out.exists());
    // A device is not read into memory; one report twice (its directory
    // and its summary) is not two runs.
    let o = out.to_str().unwrap();
    let s6 = dir.path().join("S6");
    assert_clear_error(
        &discdiag(&["compare", "/dev/zero", "-o", o]),
        "/dev/zero: is a device, not a text file",
    );
    let twice = [s6.clone(), s6.join("summary.json")].map(|p| p.to_str().unwrap().to_string());
    assert_clear_error(
        &discdiag(&["compare", &twice[0], &twice[1], "-o", o]),
        "are the same report: give each run once",
    );
    assert!(!out.exists());
    // A missing summary names the file too.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let res = discdiag(&[
        "compare",
        empty.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_clear_error(&res, "empty/summary.json");
    assert!(!out.exists());
}

/// A `--radius` at which no run was fitted (or not a number) is refused
/// with the runs' fit radii, and nothing is written, rather than a
/// comparison whose Table 3 and Fig. 11 are silently left out.
#[test]
fn a_radius_no_run_was_fitted_at_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    report(dir.path(), "S6", "mg83", 1.0, 200_000, 0.03, [0.05, 0.006]);
    let out = dir.path().join("cmp");
    let run = dir.path().join("S6");
    for r in ["NaN", "100", "0", "inf"] {
        let res = discdiag(&[
            "compare",
            run.to_str().unwrap(),
            "--radius",
            r,
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_clear_error(
            &res,
            &format!("--radius {r}: no run was fitted there (their fit radii: 1)"),
        );
        assert!(!out.exists());
    }
    ok(&discdiag(&[
        "compare",
        run.to_str().unwrap(),
        "--radius",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]));
    assert!(out.join("table3.csv").exists());
}
