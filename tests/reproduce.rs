//! End-to-end tests of `discdiag reproduce`: set E of the paper (Table 2)
//! at a CI size makes one report per run with Table 1's parameters and a
//! comparison over them; a second call skips the runs already reported;
//! an unknown set is one clear error.

mod common;

use std::path::Path;
use std::time::SystemTime;

use common::{Csv, assert_clear_error, discdiag, json, labelled_csv, ok};

/// Set E (S10, S25, S26, S27) with N / 200 (1000 and 5000 particles) for a
/// quarter orbit at R = 1 (snapshots at t = 0 and pi/2).
fn reproduce_e(out: &Path) -> (String, String) {
    let o = discdiag(&[
        "reproduce",
        "--set",
        "E",
        "--n-divisor",
        "200",
        "--orbits",
        "0.25",
        "-o",
        out.to_str().unwrap(),
    ]);
    let stdout = ok(&o);
    (stdout, String::from_utf8_lossy(&o.stderr).into_owned())
}

/// Set E as Table 1 has it: name, AV kind, alpha, beta, N / 200.
const SET_E: [(&str, &str, f64, f64, u64); 4] = [
    ("S10", "mg83", 2.0, 0.0, 1000),
    ("S25", "mu96", 1.0, 0.0, 5000),
    ("S26", "mu96", 5.0, 0.0, 5000),
    ("S27", "mu96", 5.0, 0.0, 1000),
];

fn modified(path: &Path) -> SystemTime {
    std::fs::metadata(path).unwrap().modified().unwrap()
}

#[test]
fn set_e_reports_every_run_with_table_1_parameters_compares_them_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("e");
    let (stdout, stderr) = reproduce_e(&out);
    assert!(
        stderr.contains("S25 (Mu96, alpha = 1, beta = 0, N = 5000): simulating"),
        "{stderr}"
    );
    let mut with_table3 = Vec::new();
    for (name, av, alpha, beta, n) in SET_E {
        let report = out.join("reports").join(name);
        let s = json(&report.join("summary.json"));
        let run = &s["run"];
        assert_eq!(run["name"], name);
        assert_eq!(run["av"], av, "{name}");
        assert_eq!(run["alpha"], alpha, "{name}");
        assert_eq!(run["beta"], beta, "{name}");
        // The run's N is its initial conditions' (Table 1's N / 200).
        assert_eq!(run["n"], n, "{name}");
        assert!(out.join("runs").join(name).join("run.json").is_file());
        assert!(stdout.contains(&format!("{name}: N = {n}, ")), "{stdout}");
        let at_1 = |key: &str| {
            s[key]
                .as_array()
                .unwrap()
                .iter()
                .any(|a| a["R"] == 1.0 && a["value"].is_number())
        };
        if at_1("alpha_2d") && at_1("alpha_cont") {
            with_table3.push((name, alpha, beta));
        }
    }
    let cmp = out.join("compare");
    let listing = json(&cmp.join("comparison.json"));
    let names: Vec<&str> = listing["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, SET_E.map(|r| r.0));
    let Csv { head, rows, labels } = labelled_csv(&cmp.join("headlines.csv"));
    assert_eq!(&head[..2], ["run", "N"]);
    assert_eq!(rows.len(), 4);
    assert_eq!(labels["name"], SET_E.map(|r| r.0));
    // Table 3 has a row for each run with both viscosities at R = 1; the
    // 5000-particle runs have them.
    let Csv { head, rows, labels } = labelled_csv(&cmp.join("table3.csv"));
    assert_eq!(&head[..5], ["run", "N", "alpha", "beta", "R"]);
    assert!(!with_table3.is_empty());
    assert_eq!(rows.len(), with_table3.len());
    for (i, (row, (name, alpha, beta))) in rows.iter().zip(&with_table3).enumerate() {
        assert_eq!(names[row[0] as usize], *name);
        assert_eq!(labels["name"][i], *name);
        assert_eq!((row[2], row[3], row[4]), (*alpha, *beta, 1.0));
    }
    assert!(
        stdout.contains(&cmp.join("table3.csv").display().to_string()),
        "{stdout}"
    );
    assert!(stdout.contains("fig05_mdot0.png"), "{stdout}");

    // As if S27 had been interrupted: it runs again, the others are skipped.
    let summary = |name: &str| out.join("reports").join(name).join("summary.json");
    let before = SET_E.map(|r| modified(&summary(r.0)));
    std::fs::remove_file(out.join("runs/S27/reproduce.json")).unwrap();
    let (stdout, stderr) = reproduce_e(&out);
    assert!(
        stderr.contains("S27 (Mu96, alpha = 5, beta = 0, N = 1000): simulating"),
        "{stderr}"
    );
    for (i, (name, ..)) in SET_E.iter().enumerate() {
        let skipped = stdout.contains(&format!("{name}: skipped"));
        assert_eq!(skipped, *name != "S27", "{name}: {stdout}");
        assert_eq!(
            modified(&summary(name)) == before[i],
            *name != "S27",
            "{name}"
        );
    }
    assert_eq!(
        json(&cmp.join("comparison.json"))["runs"]
            .as_array()
            .unwrap()
            .len(),
        4
    );
}

#[test]
fn bad_requests_are_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = dir.path().join("x");
    let o = o.to_str().unwrap();
    let e = assert_clear_error(
        &discdiag(&["reproduce", "--set", "F", "-o", o]),
        "unknown simulation set 'F'",
    );
    assert!(e.contains("A, B, C, D and E"), "{e}");
    assert_clear_error(
        &discdiag(&["reproduce", "--set", "A", "--orbits", "0", "-o", o]),
        "--orbits must be positive",
    );
    assert_clear_error(
        &discdiag(&["reproduce", "--set", "A", "--n-divisor", "0", "-o", o]),
        "--n-divisor must be at least 1",
    );
    // Checked for every run before the first is simulated: S1's Table 1
    // N = 2e5 over 1e6 is no particle, and 1e4 orbits at the paper's
    // cadence of 4 snapshots an orbit are 4e4 snapshots.
    let e = assert_clear_error(
        &discdiag(&["reproduce", "--set", "A", "--n-divisor", "1000000", "-o", o]),
        "run S1: a run needs at least 2 particles, 0 given (N = 200000 / 1000000: give another --n-divisor or --scale)",
    );
    assert!(!e.contains("(--n)"), "{e}");
    assert_clear_error(
        &discdiag(&["reproduce", "--set", "A", "--orbits", "10000", "-o", o]),
        "--orbits 10000 would make every run write 40000 snapshots (one every 1.5708), at most 10000 allowed",
    );
    assert!(!dir.path().join("x").exists());
    let file = dir.path().join("file");
    std::fs::write(&file, "mine").unwrap();
    assert_clear_error(
        &discdiag(&["reproduce", "--set", "A", "-o", file.to_str().unwrap()]),
        "exists and is not a directory; give the set's directory (-o)",
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
}
