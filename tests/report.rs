//! End-to-end tests of `discdiag demo` and `discdiag report`: every file the
//! summary lists exists, every PNG decodes and is not blank, every number
//! of summary.json is finite, index.html loads in headless Chromium with
//! every figure decoded; a corrupt snapshot stops the report (or is skipped
//! with --skip-bad) and leaves no partial output.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use common::{assert_clear_error, discdiag, json, ok};
use discdiag_analysis::Meta;
use discdiag_analysis::io::{self, ReadOptions, WriteOptions};
use serde_json::Value;

/// A CI-sized demo (N = 2000, half an orbit, 5 snapshots, from the sampled
/// disc without relaxation, whose noise the fits must flag), run once for
/// the whole file; its directory lives as long as the test process.
fn demo() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let out = dir.join("demo");
        let o = out.to_str().unwrap();
        let stdout = ok(&discdiag(&[
            "demo",
            "-o",
            o,
            "--n",
            "2000",
            "--orbits",
            "0.5",
            "--per-orbit",
            "8",
            "--relax",
            "0",
        ]));
        assert!(stdout.contains("index.html"), "{stdout}");
        out
    })
}

/// Every number in a JSON value.
fn numbers(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Number(n) => out.push(n.as_f64().unwrap()),
        Value::Array(a) => a.iter().for_each(|x| numbers(x, out)),
        Value::Object(o) => o.values().for_each(|x| numbers(x, out)),
        _ => {}
    }
}

/// The number of distinct pixel colours of a PNG (it must decode).
fn distinct_colours(path: &Path) -> usize {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    let mut seen: Vec<&[u8]> = buf[..info.buffer_size()].chunks(px).collect();
    seen.sort_unstable();
    seen.dedup();
    seen.len()
}

#[test]
fn demo_writes_every_listed_file_with_decodable_figures_and_finite_numbers() {
    let report = demo().join("report");
    let s = json(&report.join("summary.json"));
    let outputs = s["outputs"].as_array().unwrap();
    assert!(outputs.len() >= 40, "{} outputs", outputs.len());
    let mut pngs = 0;
    for o in outputs {
        let path = report.join(o["path"].as_str().unwrap());
        let len = std::fs::metadata(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .len();
        assert!(len > 0, "{} is empty", path.display());
        if path.extension().is_some_and(|e| e == "png") {
            pngs += 1;
            let c = distinct_colours(&path);
            assert!(c > 2, "{} is blank ({c} colours)", path.display());
        }
    }
    assert!(pngs >= 12, "{pngs} figures");
    let mut all = Vec::new();
    numbers(&s, &mut all);
    assert!(all.len() > 20);
    assert!(all.iter().all(|x| x.is_finite()));
    assert_eq!(s["run"]["snapshots"], 5);
    assert_eq!(s["run"]["av"], "mg83");
    assert_eq!(s["run"]["alpha"], 1.0);
    // The run's N is the initial conditions' (accretion removes some later).
    assert_eq!(s["run"]["n"], 2000);
    // At N = 2000 the R = 2 annulus is sparse: its fit is flagged (or not
    // made) and says why; R = 1 is fitted all the same.
    assert!(s["alpha_2d"][0]["value"].is_number(), "{}", s["alpha_2d"]);
    let why = s["alpha_2d"][1]["note"].as_str().unwrap();
    assert!(
        why.contains("z bins") || why.contains("relative error"),
        "{why}"
    );
    // The fluctuation diagnostics say which mean field they took; Re_T is
    // Ma / |alpha_RS|, or null with the reason in the notes.
    assert_eq!(s["mean_field"], "linear");
    let notes: Vec<&str> = s["notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    match s["re_t"]["value"].as_f64() {
        Some(re) => assert!(re > 0.0, "Re_T = {re}"),
        None => assert!(notes.iter().any(|n| n.starts_with("Re_T: ")), "{notes:?}"),
    }
    // alpha_2D is one fit of the v_R profile averaged over the snapshots of
    // the time averages (the 4 after the initial conditions), with jackknife
    // errors; each figure and table says so.
    for o in outputs.iter().filter(|o| {
        o["path"]
            .as_str()
            .is_some_and(|p| p.contains("fit_alpha") || p.contains("reynolds"))
    }) {
        let caption = o["caption"].as_str().unwrap();
        assert!(
            caption.contains("averaged over 4 snapshots") && caption.contains("jackknife"),
            "{caption}"
        );
    }
    // The table of Mdot_0 has one rate per pair of successive snapshots.
    let (_, rows) = common::csv(&report.join("tables/mdot_central.csv"));
    assert_eq!(rows.len(), 4);
}

#[test]
fn the_demo_relaxes_its_disc_before_t0_and_refuses_a_relaxation_out_of_bounds() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    let o = out.to_str().unwrap();
    let demo = |relax: &str| {
        discdiag(&[
            "demo",
            "-o",
            o,
            "--n",
            "1000",
            "--orbits",
            "0.125",
            "--per-orbit",
            "8",
            &format!("--relax={relax}"),
        ])
    };
    for bad in ["-1", "101", "inf"] {
        let err = assert_clear_error(
            &demo(bad),
            &format!("the relaxation of {bad} orbits must be within 0 .. "),
        );
        assert!(err.trim_end().ends_with(" (--relax)"), "{err}");
        assert!(!out.exists(), "--relax {bad} wrote {}", out.display());
    }
    ok(&demo("0.25"));
    // The run starts from the relaxed disc: its first snapshot is at t = 0
    // and records the relaxation, and the run's N is that snapshot's (the
    // particles the star took while relaxing are not part of the run).
    let first = io::read(&out.join("run/snap_00000.h5"), &ReadOptions::default()).unwrap();
    assert_eq!(first.meta.time, 0.0);
    assert_eq!(first.meta.parameters["relax_orbits"], "0.25");
    assert_eq!(first.meta.accreted.count, 0);
    let s = json(&out.join("report/summary.json"));
    assert_eq!(s["run"]["n"], first.len() as u64);
    assert!(first.len() <= 1000);
}

/// A headless Chromium that can load local files.
fn chromium(args: &[&str], profile: &Path) -> std::process::Output {
    Command::new("chromium")
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--virtual-time-budget=10000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .output()
        .expect("chromium runs (scripts/deps.sh --test installs Debian's chromium)")
}

#[test]
fn index_html_loads_in_headless_chromium_with_every_figure_decoded() {
    let report = demo().join("report");
    let index = report.join("index.html");
    let html = std::fs::read_to_string(&index).unwrap();
    let srcs: Vec<&str> = html
        .split("<img src=\"")
        .skip(1)
        .map(|s| &s[..s.find('"').unwrap()])
        .collect();
    assert!(srcs.len() >= 12, "{} images", srcs.len());
    for s in &srcs {
        assert!(report.join(s).is_file(), "{s} is referenced but missing");
    }
    let profile = tempfile::tempdir().unwrap();
    let out = chromium(
        &["--dump-dom", &format!("file://{}", index.display())],
        profile.path(),
    );
    let dom = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let want = format!(
        "data-images-loaded=\"{}\" data-images-broken=\"0\"",
        srcs.len()
    );
    assert!(
        dom.contains(&want),
        "{want} not in the page: {}",
        &dom[..dom.len().min(600)]
    );
    assert!(dom.contains("Summary") && dom.contains("alpha_2D"));
}

/// The demo's snapshots copied to a fresh directory, one of them cut short.
fn series_with_corrupt(dir: &Path) -> (Vec<PathBuf>, PathBuf) {
    let src = demo().join("run");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&src)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "h5"))
        .collect();
    files.sort();
    let copies: Vec<PathBuf> = files
        .iter()
        .map(|f| {
            let to = dir.join(f.file_name().unwrap());
            std::fs::copy(f, &to).unwrap();
            to
        })
        .collect();
    let bad = copies[2].clone();
    let bytes = std::fs::read(&bad).unwrap();
    std::fs::write(&bad, &bytes[..bytes.len() / 3]).unwrap();
    (copies, bad)
}

#[test]
fn a_corrupt_snapshot_stops_the_report_and_leaves_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let (files, bad) = series_with_corrupt(tmp.path());
    let out = tmp.path().join("rep");
    let mut args = vec!["report".to_string(), "-o".into(), out.display().to_string()];
    args.extend(files.iter().map(|f| f.display().to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let r = discdiag(&args);
    assert_clear_error(&r, bad.to_str().unwrap());
    assert!(!out.exists(), "a partial report was left behind");
    let left: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "staging left behind: {left:?}");

    let mut skip = args.clone();
    skip.push("--skip-bad");
    let r = discdiag(&skip);
    ok(&r);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("skipping") && err.contains(bad.to_str().unwrap()),
        "{err}"
    );
    let s = json(&out.join("summary.json"));
    assert_eq!(s["run"]["snapshots"], files.len() as u64 - 1);
    assert_eq!(s["run"]["skipped"].as_array().unwrap().len(), 1);
}

#[test]
fn a_radius_outside_the_disc_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rep");
    let run = demo().join("run");
    let r = discdiag(&[
        "report",
        run.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--ring-R",
        "50",
    ]);
    assert_clear_error(
        &r,
        "the ring's radius R = 50 is outside the disc, whose particles span",
    );
    assert_clear_error(&r, " (--ring-R)");
    assert!(!out.exists());
    // Counts beyond what a diagnostic takes, a radius twice and an empty
    // name are refused before any work, not turned into notes.
    let fixture = common::fixture("phantom/disc20k_00000");
    for (flag, why) in [
        (
            "--ring-points=65537",
            "65537 points on the ring: 8 to 65536 allowed (--ring-points)",
        ),
        (
            "--fit-nz=1000000000",
            "z bins of the alpha_2D fit: 3 to 1048576 allowed (--fit-nz)",
        ),
        (
            "--bins=1000000000",
            "1000000000 radial bins: 2 to 1048576 allowed (--bins)",
        ),
        ("--name=", "the run's name is empty"),
    ] {
        let r = discdiag(&[
            "report",
            fixture.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            flag,
        ]);
        assert_clear_error(&r, why);
    }
    let r = discdiag(&[
        "report",
        fixture.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--R",
        "1",
        "--R",
        "1",
    ]);
    assert_clear_error(&r, "the alpha_2D fit radius R = 1 is given twice (--R)");
    assert!(!out.exists());
}

#[test]
fn accuracy_table_reference_rows_reproduce_the_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rep");
    // The last snapshot alone: its time averages are its own values, which
    // the reference rows of the accuracy table must reproduce.
    let last = demo().join("run/snap_00004.h5");
    ok(&discdiag(&[
        "report",
        last.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--accuracy",
    ]));
    let s = json(&out.join("summary.json"));
    let text = std::fs::read_to_string(out.join("tables/accuracy.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "group,setting,reference,wall_s,quantity,value,reference_value,change"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    for points in ["256", "512", "1024", "2048"] {
        assert!(rows.iter().any(|r| r[0] == "ring points" && r[1] == points));
    }
    let mut checked = 0;
    for r in &rows {
        let (value, reference, change): (f64, f64, f64) = (
            r[5].parse().unwrap(),
            r[6].parse().unwrap(),
            r[7].parse().unwrap(),
        );
        assert!(r[3].parse::<f64>().unwrap() > 0.0);
        assert!((change - (value - reference) / reference.abs()).abs() < 1e-12);
        if r[2] == "1" {
            assert_eq!(value, reference);
            // The reference setting is the report's own: its numbers are
            // the summary's, computed once more by the accuracy pass.
            let summary = match r[4] {
                "ma_f_mean" => &s["ma_f_mean"]["value"],
                "alpha_rs_mean" => &s["alpha_rs_mean"]["value"],
                "S_lnrho" => &s["pdf_lnrho"]["S"]["value"],
                "K_a_theta" => &s["pdf_a_theta"]["K"]["value"],
                _ => continue,
            };
            assert_eq!(value, summary.as_f64().unwrap(), "{}", r[4]);
            checked += 1;
        }
    }
    assert_eq!(checked, 4);
}

#[test]
fn each_writes_every_snapshots_global_tables_and_the_last_matches_the_top_level() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rep");
    let run = demo().join("run");
    ok(&discdiag(&[
        "report",
        run.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--each",
        "--dt-R",
        "0.5",
    ]));
    // Snapshots every 1/8 orbit at R = 1 are Omega dt = 2.2 at R = 0.5: the
    // cadence does not resolve the vertical oscillation there.
    let s = json(&out.join("summary.json"));
    let notes = s["notes"].as_array().unwrap();
    assert!(
        notes.iter().any(|n| n
            .as_str()
            .unwrap()
            .starts_with("D_T at R = 0.5: the snapshot spacing")),
        "{notes:?}"
    );
    for k in 0..5 {
        let dir = out.join(format!("each/snap_{k:05}"));
        for f in [
            "tables/sigma.csv",
            "tables/vr_map.parquet",
            "figures/sigma.png",
        ] {
            assert!(dir.join(f).is_file(), "{}/{f}", dir.display());
        }
    }
    let last = std::fs::read(out.join("each/snap_00004/tables/sigma.csv")).unwrap();
    assert_eq!(last, std::fs::read(out.join("tables/sigma.csv")).unwrap());
    // alpha_2D of each snapshot is its own (jackknife over its sectors), the
    // top level's that of the series.
    let s = json(&out.join("summary.json"));
    let caption = |path: &str| {
        s["outputs"]
            .as_array()
            .unwrap()
            .iter()
            .find(|o| o["path"] == path)
            .map(|o| o["caption"].as_str().unwrap().to_string())
            .unwrap()
    };
    let each = caption("each/snap_00004/tables/fit_alpha.csv");
    assert!(
        each.contains("(t = ") && each.contains("jackknife over azimuthal sectors)"),
        "{each}"
    );
    assert!(caption("tables/fit_alpha.csv").contains("averaged over 4 snapshots"));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("each/snap_00002/figures/vr_map.png"));
}

#[test]
fn the_output_never_replaces_inputs_or_foreign_directories() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    std::fs::create_dir(&run).unwrap();
    for f in ["snap_00003.h5", "snap_00004.h5"] {
        std::fs::copy(demo().join("run").join(f), run.join(f)).unwrap();
    }
    let r = run.to_str().unwrap();
    // -o the input directory itself: refused, the snapshots stay.
    assert_clear_error(&discdiag(&["report", r, "-o", r]), "holds the input");
    assert!(run.join("snap_00003.h5").is_file());
    // -o a directory of other files: refused, untouched.
    let other = tmp.path().join("notes");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("keep.txt"), "mine").unwrap();
    let o = other.to_str().unwrap();
    assert_clear_error(&discdiag(&["report", r, "-o", o]), "not an earlier output");
    assert_eq!(
        std::fs::read_to_string(other.join("keep.txt")).unwrap(),
        "mine"
    );
    // An earlier report is replaced, unless it holds a file it did not
    // write (a snapshot kept in it, a note): refused, the file kept.
    let out = tmp.path().join("rep");
    let o = out.to_str().unwrap();
    ok(&discdiag(&["report", r, "-o", o]));
    let before = std::fs::read(out.join("summary.json")).unwrap();
    std::fs::create_dir(out.join("sim")).unwrap();
    std::fs::copy(run.join("snap_00003.h5"), out.join("sim/snap_00003.h5")).unwrap();
    let e = assert_clear_error(
        &discdiag(&["report", r, "-o", o]),
        "sim/snap_00003.h5, which the earlier output there did not write",
    );
    assert!(e.contains("choose another output directory"), "{e}");
    assert!(out.join("sim/snap_00003.h5").is_file());
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    std::fs::remove_dir_all(out.join("sim")).unwrap();
    ok(&discdiag(&["report", r, "-o", o]));
    assert!(out.join("summary.json").is_file());
}

#[test]
fn snapshots_out_of_time_order_or_repeated_are_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rep");
    let (a, b) = (
        demo().join("run/snap_00003.h5"),
        demo().join("run/snap_00002.h5"),
    );
    let r = discdiag(&[
        "report",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_clear_error(&r, "does not come after");
    let r = discdiag(&[
        "report",
        a.to_str().unwrap(),
        a.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_clear_error(&r, "does not come after");
    assert!(!out.exists());
}

#[test]
fn a_bad_first_snapshot_is_skipped_with_skip_bad() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("snap_00000.h5");
    std::fs::write(&bad, b"\x89HDF\r\n\x1a\nnot really").unwrap();
    let good = demo().join("run/snap_00004.h5");
    let out = tmp.path().join("rep");
    let args = [
        "report",
        bad.to_str().unwrap(),
        good.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    assert_clear_error(&discdiag(&args), bad.to_str().unwrap());
    let mut skip = args.to_vec();
    skip.push("--skip-bad");
    ok(&discdiag(&skip));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["run"]["snapshots"], 1);
    assert_eq!(s["run"]["format"], "native");
    assert!(
        s["run"]["skipped"][0]
            .as_str()
            .unwrap()
            .contains("snap_00000.h5")
    );
}

#[test]
fn a_real_phantom_dump_and_its_hdf5_conversion_report_the_same_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let truth = json(&common::fixture("phantom/truth.json"));
    let mut summaries = Vec::new();
    for (name, file) in [
        ("dump", "phantom/disc20k_00000"),
        ("h5", "phantom/disc20k_00000.h5"),
    ] {
        let out = tmp.path().join(name);
        ok(&discdiag(&[
            "report",
            common::fixture(file).to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--av",
            "mg83",
            "--alpha",
            "1",
            "--beta",
            "2",
        ]));
        summaries.push(json(&out.join("summary.json")));
    }
    let (a, b) = (&summaries[0], &summaries[1]);
    assert_eq!(a["run"]["n"], truth["n"]);
    assert_eq!(a["run"]["format"], "phantom");
    assert_eq!(b["run"]["format"], "phantom-hdf5");
    assert_eq!(a["run"]["av"], "mg83");
    assert!(
        a["alpha_cont"][0]["value"].is_number(),
        "{}",
        a["alpha_cont"]
    );
    for key in [
        "alpha_2d",
        "alpha_cont",
        "re_eff",
        "alpha_rs_mean",
        "ma_f_mean",
        "pdf_lnrho",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
}

/// The demo's snapshot `name` copied to `to` with its header changed by
/// `edit`.
fn edited(name: &str, to: &Path, edit: impl FnOnce(&mut Meta)) -> String {
    let mut s = io::read(&demo().join("run").join(name), &ReadOptions::default()).unwrap();
    edit(&mut s.meta);
    io::write(to, &s, &WriteOptions::default()).unwrap();
    to.to_string_lossy().into_owned()
}

#[test]
fn snapshots_of_different_runs_are_refused_unless_asked() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rep");
    let o = out.to_str().unwrap();
    let a = demo().join("run/snap_00003.h5");
    let a = a.to_str().unwrap();
    let report = |files: [&str; 2], extra: &[&str]| {
        let mut args = vec!["report", files[0], files[1], "-o", o];
        args.extend(extra);
        discdiag(&args)
    };
    // The next snapshot under another run id: refused by the id alone (N
    // and seed agree), naming both files.
    let b = edited("snap_00004.h5", &tmp.path().join("b.h5"), |m| {
        m.parameters.insert(Meta::RUN_ID.into(), "another".into());
    });
    let err = assert_clear_error(&report([a, &b], &[]), "run id another, not ");
    assert!(err.contains(a) && err.contains(&b), "{err}");
    assert!(!out.exists());
    // Headers without a run id (files of other codes): told apart by N
    // with the accreted particles, and by the seed.
    let no_id = |m: &mut Meta| {
        m.parameters.remove(Meta::RUN_ID);
    };
    let a0 = edited("snap_00003.h5", &tmp.path().join("a0.h5"), no_id);
    let more = edited("snap_00004.h5", &tmp.path().join("more.h5"), |m| {
        no_id(m);
        m.accreted.count += 5;
    });
    assert_clear_error(
        &report([&a0, &more], &[]),
        "N = 2005 (gas and accreted), not 2000",
    );
    let seed = edited("snap_00004.h5", &tmp.path().join("seed.h5"), |m| {
        no_id(m);
        m.parameters.insert(Meta::SEED.into(), "99".into());
    });
    assert_clear_error(&report([&a0, &seed], &[]), "seed 99, not ");
    assert!(!out.exists());
    // Asked to, the report takes the mixture; one run without ids passes.
    // (An empty --tmin window stops either after the pass over the
    // snapshots, saving the diagnostics and figures.)
    let past = ["--tmin", "1e9"];
    let b0 = edited("snap_00004.h5", &tmp.path().join("b0.h5"), no_id);
    for (files, extra) in [
        ([a, b.as_str()], vec!["--mixed-runs"]),
        ([&a0, &b0], vec![]),
    ] {
        let r = report(files, &[extra.as_slice(), &past].concat());
        assert_clear_error(&r, "no snapshot at t >= 1000000000");
    }
    assert!(!out.exists());
}

#[test]
fn an_empty_or_invalid_tmin_window_is_an_error() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rep");
    let run = demo().join("run");
    let (a, b) = (run.join("snap_00003.h5"), run.join("snap_00004.h5"));
    for (tmin, needle) in [
        (
            "1e9",
            "no snapshot at t >= 1000000000, where the time averages start",
        ),
        (
            "nan",
            "the start time NaN of the time averages must be finite (--tmin)",
        ),
        (
            "inf",
            "the start time inf of the time averages must be finite (--tmin)",
        ),
    ] {
        let r = discdiag(&[
            "report",
            a.to_str().unwrap(),
            b.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--tmin",
            tmin,
        ]);
        assert_clear_error(&r, needle);
        assert!(!out.exists(), "--tmin {tmin}: wrote a report");
    }
}

/// A ring height that is not a number is refused before any snapshot is
/// read, as the ring diagnostics' own `--z NaN` is, rather than a report
/// whose spectra and PDFs all fail into notes.
#[test]
fn a_ring_height_that_is_not_a_number_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("rep");
    let snap = common::fixture("phantom/disc20k_00000");
    let r = discdiag(&[
        "report",
        snap.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--ring-z",
        "NaN",
    ]);
    assert_clear_error(
        &r,
        "the height z = NaN of the ring must be finite (--ring-z)",
    );
    assert!(!out.exists());
}
