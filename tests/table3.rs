//! End-to-end test of `discdiag reproduce --set table3` at the CI scale
//! (N = 2000, half an orbit): the six runs of Table 3 with N = 2e5 run,
//! report and are compared with the paper's Table 3 and Fig. 11. The
//! numbers of so small and short runs mean nothing; what is checked is
//! what can be against an independent truth: the runs and their AV as
//! Table 1 gives them, the paper's columns holding the paper's Table 3 as
//! printed, and each run's alpha_cont against Eqs. 7-8 evaluated here from
//! the particles of its own snapshots.

mod common;

use std::path::Path;

use common::{Csv, assert_clear_error, csv, discdiag, json, labelled_csv, ok};

/// Table 1 of the paper for the runs of Table 3 with N = 2e5: name, AV
/// kind, alpha, beta.
const RUNS: [(&str, &str, f64, f64); 6] = [
    ("S6", "mg83", 1.0, 0.0),
    ("S10", "mg83", 2.0, 0.0),
    ("S13", "mg83", 5.0, 0.0),
    ("S17", "mu96", 1.0, 0.0),
    ("S18", "mu96", 2.0, 0.0),
    ("S27", "mu96", 5.0, 0.0),
];

/// Table 3 of the paper as printed: alpha_cont, alpha_2D and its error.
const PAPER: [(&str, f64, f64, f64); 8] = [
    ("S6", 0.0301, 0.0490, 0.0063),
    ("S10", 0.0597, 0.0668, 0.0040),
    ("S13", 0.1476, 0.1453, 0.0023),
    ("S17", 0.0601, 0.0759, 0.0043),
    ("S18", 0.1204, 0.1249, 0.0033),
    ("S27", 0.3009, 0.2949, 0.0075),
    ("S25", 0.0372, 0.0500, 0.0013),
    ("S26", 0.1852, 0.1776, 0.0009),
];

/// The mass-weighted mean of `quantity` over the annulus R = 0.9 .. 1.1
/// of the snapshot `snap` (one radial bin of `discdiag profile`).
fn annulus_mean(snap: &Path, quantity: &str, dir: &Path) -> f64 {
    let out = dir.join("annulus.csv");
    ok(&discdiag(&[
        "profile",
        snap.to_str().unwrap(),
        "--quantity",
        quantity,
        "--rmin",
        "0.9",
        "--rmax",
        "1.1",
        "--bins",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]));
    let (head, rows) = csv(&out);
    let i = head.iter().position(|c| c == "mean").unwrap();
    assert_eq!(rows.len(), 1);
    rows[0][i]
}

#[test]
fn table3_set_runs_reports_and_compares_with_the_papers_table_3() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t3");
    let reproduce_with = |extra: &[&str]| {
        let mut args = vec![
            "reproduce",
            "--set",
            "table3",
            "--scale",
            "ci",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        discdiag(&args)
    };
    let reproduce = || ok(&reproduce_with(&[]));

    // A name outside the set is refused before anything runs.
    let refused = reproduce_with(&["--runs", "S6,S99"]);
    assert_clear_error(&refused, "--runs S99: not a run of set table3");
    assert!(!out.exists());

    // A part of the set: only the runs asked for are simulated and compared.
    let part = ok(&reproduce_with(&["--runs", "S27,S6"]));
    let listing = json(&out.join("compare").join("comparison.json"));
    let names: Vec<&str> = listing["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["S6", "S27"], "{part}");
    for (name, ..) in RUNS {
        let wanted = name == "S6" || name == "S27";
        assert_eq!(out.join("runs").join(name).exists(), wanted, "{name}");
    }

    // The whole set then simulates the other four and keeps the two.
    let stdout = reproduce();
    assert_eq!(
        stdout.matches(": skipped (earlier report)").count(),
        2,
        "{stdout}"
    );
    let cmp = out.join("compare");
    let listing = json(&cmp.join("comparison.json"));
    let runs = listing["runs"].as_array().unwrap();
    assert_eq!(runs.len(), RUNS.len());
    for (r, (name, av, alpha, beta)) in runs.iter().zip(RUNS) {
        assert_eq!(r["name"], name);
        assert_eq!(r["av"], av, "{name}");
        assert_eq!(r["alpha"], alpha, "{name}");
        assert_eq!(r["beta"], beta, "{name}");
        // Table 1's N = 2e5 over the CI scale's 100.
        assert_eq!(r["N"], 2000, "{name}");
        let ran = format!("{name}: N = 2000, ");
        assert!(part.contains(&ran) || stdout.contains(&ran), "{stdout}");
    }
    for f in [
        "table3_paper.csv",
        "table3_paper.json",
        "table3_paper.md",
        "fig11_paper.png",
        "fig11_paper.svg",
    ] {
        assert!(cmp.join(f).is_file(), "{f} missing");
        assert!(
            listing["outputs"]
                .as_array()
                .unwrap()
                .iter()
                .any(|o| o["path"] == f),
            "{f} not listed"
        );
    }
    let png = std::fs::File::open(cmp.join("fig11_paper.png")).unwrap();
    let info = png::Decoder::new(std::io::BufReader::new(png))
        .read_info()
        .unwrap();
    assert!(info.info().width > 0);
    let svg = std::fs::read_to_string(cmp.join("fig11_paper.svg")).unwrap();
    assert!(svg.contains("paper (Table 3), MG83") && svg.contains("paper (Table 3), Mu96"));

    // The paper's columns are the paper's Table 3.
    let t = json(&cmp.join("table3_paper.json"));
    let names: Vec<&str> = t["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(names, RUNS.map(|r| r.0));
    let column = |name: &str| -> Vec<Option<f64>> {
        t["columns"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == name)
            .unwrap_or_else(|| panic!("no column {name}"))["values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64())
            .collect()
    };
    for (i, name) in names.iter().enumerate() {
        let (_, cont, a2, e2) = PAPER.iter().find(|p| p.0 == *name).unwrap();
        assert_eq!(column("paper_alpha_cont")[i], Some(*cont), "{name}");
        assert_eq!(column("paper_alpha_2d")[i], Some(*a2), "{name}");
        assert_eq!(column("paper_alpha_2d_err")[i], Some(*e2), "{name}");
    }
    let Csv { head, rows, .. } = labelled_csv(&cmp.join("table3_paper.csv"));
    assert_eq!(rows.len(), RUNS.len());
    assert!(head.iter().any(|c| c == "paper_alpha_2d_err"), "{head:?}");
    // The Markdown table has every row of the paper's, the N = 1e6 runs
    // marked as not run.
    let md = std::fs::read_to_string(cmp.join("table3_paper.md")).unwrap();
    assert_eq!(md.lines().count(), 2 + PAPER.len());
    for (name, cont, a2, e2) in PAPER {
        let line = md
            .lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("{name} missing: {md}"));
        assert!(line.contains(&format!("{cont:.4}")), "{line}");
        assert!(line.contains(&format!("{a2:.4} ± {e2:.4}")), "{line}");
        assert_eq!(
            line.contains("not run"),
            name == "S25" || name == "S26",
            "{line}"
        );
    }

    // alpha_cont of each run against Eqs. 7-8 evaluated here: k alpha <h>
    // / H with k = 1/20 (MG83, Eq. 8) or 1/10 (Mu96, Eq. 7), <h> the
    // mass-weighted mean smoothing length of the annulus about R = 1 and H
    // the semi-thickness of Sect. 2.2, c_s / Omega_K = H/R R = 0.05 at
    // R = 1 for the reference disc (Eq. 10); `profile` and the report bin
    // the same particles, so the two agree to round-off.
    let alpha_cont = column("alpha_cont");
    for (i, (name, av, alpha, _)) in RUNS.iter().enumerate() {
        let k = if *av == "mu96" { 0.1 } else { 0.05 };
        let w = json(&out.join("reports").join(name).join("window.json"));
        let snaps = w["snapshots"].as_array().unwrap();
        // Half an orbit, a snapshot every quarter: t = pi/2 and pi.
        assert_eq!(snaps.len(), 2, "{name}");
        let mut sum = 0.0;
        for s in snaps {
            let snap = Path::new(s["path"].as_str().unwrap());
            let h = annulus_mean(snap, "h", dir.path());
            let expect = k * alpha * h / 0.05;
            let got = s["alpha_cont"].as_f64().unwrap();
            assert!(
                (got / expect - 1.0).abs() < 1e-9,
                "{name} t = {}: alpha_cont {got} against {expect}",
                s["t"]
            );
            sum += got;
        }
        let mean = alpha_cont[i].unwrap();
        assert!((mean - sum / 2.0).abs() <= 1e-12 * mean, "{name}");
        // alpha_2D as the paper fitted it: Eq. 15 with c_s0 = H(R0) (App. B).
        assert_eq!(w["form"], "paper", "{name}");
        assert!(w["wall"]["simulate_s"].as_f64().unwrap() > 0.0, "{name}");
    }

    // A window lost is measured again from the run's snapshots, with the
    // same numbers and the wall time of the run; nothing is simulated.
    let window = out.join("reports/S17/window.json");
    let before = json(&window);
    std::fs::remove_file(&window).unwrap();
    let again = reproduce();
    assert_eq!(
        again.matches(": skipped (earlier report)").count(),
        RUNS.len(),
        "{again}"
    );
    assert_eq!(json(&window), before);
    // So is a window fitted with another model (one written before windows
    // recorded their model was fitted with TL02's Eq. 11).
    let mut stale = before.clone();
    stale.as_object_mut().unwrap().remove("form");
    stale["alpha_2d"] = serde_json::Value::Null;
    std::fs::write(&window, stale.to_string()).unwrap();
    let again = reproduce_with(&[]);
    ok(&again);
    let said = String::from_utf8_lossy(&again.stderr);
    assert!(
        said.contains(
            "S17 (Mu96, alpha = 1, beta = 0, N = 2000): measuring the window of Table 3 again"
        ),
        "{said}"
    );
    assert_eq!(json(&window), before);
    let md = std::fs::read_to_string(cmp.join("table3_paper.md")).unwrap();
    let line = md.lines().find(|l| l.starts_with("| S6 |")).unwrap();
    assert!(line.contains("Eq. 15 with c_s0 = H(R0)"), "{line}");

    // A run stopped after its first output resumes from its last snapshot
    // and ends as the uninterrupted run did, bit for bit: the same
    // energies and angular momenta at every output (every column of
    // timeseries.csv but the wall time) and the same Table 3 window.
    let run = out.join("runs/S13");
    let series = |text: String| -> Vec<String> {
        text.lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect()
    };
    let read = |p: &Path| std::fs::read_to_string(p).unwrap();
    let whole = series(read(&run.join("timeseries.csv")));
    let window = out.join("reports/S13/window.json");
    let measured = json(&window);
    for f in ["snap_00002.h5", "run.json", "reproduce.json"] {
        std::fs::remove_file(run.join(f)).unwrap();
    }
    let resumed = reproduce();
    assert!(resumed.contains("(resumed at t = 1.5708)"), "{resumed}");
    assert_eq!(series(read(&run.join("timeseries.csv"))), whole);
    let again = json(&window);
    assert_eq!(again["wall"]["resumed_at"], std::f64::consts::FRAC_PI_2);
    for key in ["alpha_2d", "alpha_cont", "snapshots"] {
        assert_eq!(again[key], measured[key], "{key}");
    }

    // Stopped after its simulation (before its report was recorded), the
    // run is only reported on: nothing is simulated again.
    std::fs::remove_file(run.join("reproduce.json")).unwrap();
    let reported = reproduce();
    assert!(reported.contains("(resumed at t = 3.1416)"), "{reported}");
    assert_eq!(series(read(&run.join("timeseries.csv"))), whole);
    let last = json(&window);
    assert_eq!(last["wall"]["resumed_at"], std::f64::consts::PI);
    for key in ["alpha_2d", "alpha_cont", "snapshots"] {
        assert_eq!(last[key], measured[key], "{key}");
    }
}
