//! `compare` on synthetic summaries with known numbers: the files it lists
//! exist, its PNGs decode and are not blank, Table 3 holds the input
//! numbers, and runs with missing numbers are left out with a note.

use std::collections::BTreeMap;
use std::collections::HashSet;
use std::path::Path;

use discdiag_analysis::fluct::spectrum;
use discdiag_analysis::global::Diagnostic;
use discdiag_analysis::global::table::Values;
use discdiag_analysis::plot::Panel;
use discdiag_report::compare::{self, Options, Report};
use discdiag_report::summary::{
    AtRadius, Delta, Run, Shape, SpectralSlope, Summary, VERSION, Value,
};

fn v(value: f64, err: f64) -> Value {
    Value { value, err }
}

fn at(r: f64, value: Option<f64>, err: Option<f64>) -> AtRadius {
    AtRadius {
        R: r,
        value,
        err,
        note: None,
    }
}

/// A run with every number present, derived from `k` so that runs differ.
fn summary(name: &str, av: &str, alpha: f64, beta: f64, n: u64, k: f64) -> Summary {
    Summary {
        version: VERSION,
        run: Run {
            name: name.into(),
            n,
            av: Some(av.into()),
            alpha: Some(alpha),
            beta: Some(beta),
            snapshots: 3,
            t_first: 10.0,
            t_last: 12.5,
            format: "native".into(),
            skipped: Vec::new(),
        },
        alpha_2d: vec![
            at(1.0, Some(0.05 * k), Some(0.004 * k)),
            at(2.0, Some(0.06 * k), Some(0.005 * k)),
        ],
        alpha_2d_form: Default::default(),
        alpha_2d_mean: Some(v(0.055 * k, 0.003 * k)),
        alpha_cont: vec![at(1.0, Some(0.03 * k), None), at(2.0, Some(0.04 * k), None)],
        re_eff: vec![
            at(1.0, Some(400.0 / k), Some(30.0)),
            at(2.0, Some(300.0 / k), Some(20.0)),
        ],
        alpha_rs_mean: Some(v(-0.002 * k, 0.001)),
        re_t: Some(v(1e4 / k, 500.0)),
        mdot0: Some(v(1e-6 * k, 1e-7)),
        mdot0_msun_yr: Some(v(3e-8 * k, 3e-9)),
        d_t_over_csh: Some(v(5e-3 / k, 1e-3)),
        ma_f_mean: Some(v(0.15 / k, 0.02)),
        mean_field: Some("linear".into()),
        delta: Some(Delta {
            R: v(0.5 / k, 0.1),
            theta: v(-0.3 * k, 0.1),
            z: v(-0.2, 0.05),
        }),
        spectral_slope: ["R", "theta", "z"]
            .into_iter()
            .map(|c| SpectralSlope {
                component: c.into(),
                slope: Some(v(-1.6 - 0.1 * k, 0.2)),
            })
            .collect(),
        spectral_k1: Some(4.0),
        spectral_k_max: Some(16.0),
        spectral_fit: Some(spectrum::FIT_METHOD.into()),
        pdf_lnrho: Some(Shape {
            S: v(-0.5 / k, 0.1),
            K: v(3.0 + 1.0 / k, 0.3),
        }),
        pdf_a_theta: Some(Shape {
            S: v(0.01 * k, 0.02),
            K: v(3.1, 0.2),
        }),
        notes: Vec::new(),
        outputs: Vec::new(),
    }
}

/// Four runs in the paper's spirit: MG83 at two alpha and two beta, Mu96,
/// and a higher-resolution MG83 run.
fn runs() -> Vec<Summary> {
    vec![
        summary("S6", "mg83", 1.0, 0.0, 200_000, 1.0),
        summary("S10", "mg83", 2.0, 0.0, 200_000, 2.0),
        summary("S8", "mg83", 1.0, 5.0, 200_000, 3.0),
        summary("S17", "mu96", 1.0, 0.0, 200_000, 2.5),
        summary("S24", "mg83", 1.0, 5.0, 1_000_000, 3.5),
    ]
}

fn reports(runs: Vec<Summary>) -> Vec<Report> {
    runs.into_iter()
        .map(|s| Report {
            dir: format!("reports/{}", s.run.name).into(),
            summary: s,
        })
        .collect()
}

fn distinct_colours(path: &Path) -> usize {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let px = info.color_type.samples();
    buf[..info.buffer_size()]
        .chunks(px)
        .map(|c| c.to_vec())
        .collect::<HashSet<_>>()
        .len()
}

/// A CSV file split into its numeric columns (header and rows) and its
/// label columns (the run names and AV kinds of the compare tables), by
/// name.
/// A table split as its CSV is read: numeric columns (names and rows) and
/// label columns by name.
struct Csv {
    head: Vec<String>,
    rows: Vec<Vec<f64>>,
    labels: BTreeMap<String, Vec<String>>,
}

/// The flat table of a compare table (what its CSV and Parquet hold).
fn split(d: &impl Diagnostic) -> Csv {
    let t = d.table();
    let mut out = Csv {
        head: Vec::new(),
        rows: vec![Vec::new(); t.height()],
        labels: BTreeMap::new(),
    };
    for (name, v) in &t.columns {
        let nums: Vec<f64> = match v {
            Values::F64(v) => v.clone(),
            Values::U64(v) => v.iter().map(|&x| x as f64).collect(),
            Values::Str(v) => {
                out.labels.insert(name.clone(), v.clone());
                continue;
            }
        };
        out.head.push(name.clone());
        for (row, x) in out.rows.iter_mut().zip(nums) {
            row.push(x);
        }
    }
    out
}

#[test]
fn every_listed_file_exists_and_every_png_is_a_picture() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let c = compare::compare(&reports(runs()), &out, &Options::default()).unwrap();
    let stems = [
        "fig05_mdot0",
        "fig09_alpha_2d",
        "fig10_re_eff",
        "fig11_alpha_2d_alpha_cont",
        "fig16_d_t",
        "fig18_ma_f",
        "fig19_delta",
        "fig25_s_k",
    ];
    for stem in stems {
        for ext in ["png", "svg"] {
            let name = format!("{stem}.{ext}");
            assert!(
                c.outputs.iter().any(|o| o.path == name),
                "{name} not listed"
            );
        }
    }
    for t in ["table3", "headlines"] {
        for ext in ["csv", "parquet", "json"] {
            let name = format!("{t}.{ext}");
            assert!(
                c.outputs.iter().any(|o| o.path == name),
                "{name} not listed"
            );
        }
    }
    assert!(c.notes.is_empty(), "{:?}", c.notes);
    for o in &c.outputs {
        let path = out.join(&o.path);
        assert!(path.is_file(), "{} missing", o.path);
        assert!(!o.caption.is_empty());
        match path.extension().and_then(|e| e.to_str()) {
            Some("png") => assert!(distinct_colours(&path) > 1, "{} is blank", o.path),
            Some("svg") => {
                let text = std::fs::read_to_string(&path).unwrap();
                assert!(
                    text.contains("<svg") && text.contains("<circle"),
                    "{}",
                    o.path
                );
            }
            Some("parquet") => {
                let b = std::fs::read(&path).unwrap();
                assert!(b.starts_with(b"PAR1") && b.ends_with(b"PAR1"), "{}", o.path);
            }
            _ => {}
        }
    }
    // The listing on disk is the returned one, and nothing else was left.
    let listing: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join(compare::FILE)).unwrap()).unwrap();
    assert_eq!(listing["runs"].as_array().unwrap().len(), 5);
    assert_eq!(listing["runs"][3]["name"], "S17");
    assert_eq!(
        listing["outputs"].as_array().unwrap().len(),
        c.outputs.len()
    );
    let on_disk = std::fs::read_dir(&out).unwrap().count();
    assert_eq!(on_disk, c.outputs.len() + 1);
}

#[test]
fn table3_holds_the_input_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let input = runs();
    compare::compare(&reports(input.clone()), dir.path(), &Options::default()).unwrap();
    assert!(dir.path().join("table3.csv").is_file());
    let plan = compare::plan(&input, &Options::default()).unwrap();
    let Csv { head, rows, labels } = split(&plan.table3.unwrap().1);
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
    assert_eq!(rows.len(), input.len());
    let names: Vec<String> = input.iter().map(|s| s.run.name.clone()).collect();
    assert_eq!(labels["name"], names);
    let kinds: Vec<String> = input.iter().map(|s| s.run.av.clone().unwrap()).collect();
    assert_eq!(labels["av"], kinds);
    for (i, (row, s)) in rows.iter().zip(&input).enumerate() {
        let (a2, e2) = (s.alpha_2d[0].value.unwrap(), s.alpha_2d[0].err.unwrap());
        let expect = [
            i as f64,
            s.run.n as f64,
            s.run.alpha.unwrap(),
            s.run.beta.unwrap(),
            1.0,
            s.alpha_cont[0].value.unwrap(),
            a2,
            e2,
        ];
        assert_eq!(row.as_slice(), expect.as_slice(), "row {i}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("table3.json")).unwrap())
            .unwrap();
    assert_eq!(json["runs"][3], "S17");
    assert_eq!(json["av"][3], "mu96");
}

#[test]
fn an_explicit_radius_picks_table3_and_fig11_there() {
    let plan = compare::plan(&runs(), &Options { radius: Some(2.0) }).unwrap();
    let (r, t) = plan.table3.unwrap();
    assert_eq!(r, 2.0);
    let col = |name: &str| {
        t.columns
            .iter()
            .find(|c| c.name == name)
            .unwrap()
            .values
            .clone()
    };
    let k = [1.0, 2.0, 3.0, 2.5, 3.5];
    assert_eq!(
        col("alpha_cont"),
        k.iter().map(|k| Some(0.04 * k)).collect::<Vec<_>>()
    );
    assert_eq!(
        col("alpha_2d"),
        k.iter().map(|k| Some(0.06 * k)).collect::<Vec<_>>()
    );
}

#[test]
fn runs_fitted_with_different_models_are_compared_with_a_note() {
    let mut input = runs();
    input[2].alpha_2d_form = discdiag_analysis::global::alpha::Form::Paper;
    let dir = tempfile::tempdir().unwrap();
    let c = compare::compare(&reports(input), dir.path(), &Options::default()).unwrap();
    let note = "run S6: derived, run S8: paper";
    assert!(
        c.notes
            .iter()
            .any(|n| n.contains("different models") && n.contains(note)),
        "{:?}",
        c.notes
    );
}

#[test]
fn a_run_with_nulls_is_left_out_with_a_note() {
    let mut input = runs();
    let noisy = &mut input[1];
    noisy.alpha_2d[0] = AtRadius {
        R: 1.0,
        value: None,
        err: None,
        note: Some("too noisy to fit".into()),
    };
    noisy.d_t_over_csh = None;
    let dir = tempfile::tempdir().unwrap();
    let c = compare::compare(&reports(input.clone()), dir.path(), &Options::default()).unwrap();
    let has = |needle: &[&str]| c.notes.iter().any(|n| needle.iter().all(|w| n.contains(w)));
    assert!(
        has(&["Table 3", "S10", "too noisy to fit"]),
        "{:?}",
        c.notes
    );
    assert!(has(&["Fig. 11", "S10"]), "{:?}", c.notes);
    assert!(has(&["Fig. 16", "S10"]), "{:?}", c.notes);
    assert!(has(&["Fig. 9", "S10", "R = 1"]), "{:?}", c.notes);
    assert!(
        has(&["headlines.csv", "d_t_over_csh", "S10"]),
        "{:?}",
        c.notes
    );
    // Table 3 has every run but S10 (index 1).
    let plan = compare::plan(&input, &Options::default()).unwrap();
    let Csv { rows, .. } = split(&plan.table3.as_ref().unwrap().1);
    let idx: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(idx, [0.0, 2.0, 3.0, 4.0]);
    // The wide table keeps every run but not the incomplete column in CSV;
    // its JSON keeps the null.
    let Csv { head, rows, labels } = split(&plan.headlines);
    assert_eq!(rows.len(), 5);
    assert_eq!(labels["name"][1], "S10");
    assert!(!head.iter().any(|h| h == "d_t_over_csh"));
    assert!(head.iter().any(|h| h == "ma_f_mean"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("headlines.json")).unwrap())
            .unwrap();
    let dt = json["columns"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "d_t_over_csh")
        .unwrap();
    assert!(dt["values"][1].is_null());
    assert_eq!(dt["values"][0], input[0].d_t_over_csh.unwrap().value);
    // Fig. 16 still has the other four runs.
    let fig16 = plan.figures.iter().find(|p| p.stem == "fig16_d_t").unwrap();
    let Panel::Xy(against_n) = &fig16.figure.panels[1] else {
        panic!("not an xy panel")
    };
    let plotted: usize = against_n
        .series
        .iter()
        .filter(|s| !s.line)
        .map(|s| s.points.len())
        .sum();
    assert_eq!(plotted, 4);
}

#[test]
fn a_figure_without_data_is_skipped_with_a_note() {
    let mut input = runs();
    for s in &mut input {
        s.pdf_lnrho = None;
        s.pdf_a_theta = None;
    }
    let dir = tempfile::tempdir().unwrap();
    let c = compare::compare(&reports(input), dir.path(), &Options::default()).unwrap();
    assert!(!c.outputs.iter().any(|o| o.path.starts_with("fig25")));
    assert!(!dir.path().join("fig25_s_k.png").exists());
    assert!(
        c.notes.iter().any(|n| n.contains("Fig. 25 skipped")),
        "{:?}",
        c.notes
    );
}

#[test]
fn series_are_one_per_kind_and_beta_against_alpha_and_per_parameters_against_n() {
    let plan = compare::plan(&runs(), &Options::default()).unwrap();
    let fig5 = &plan.figures[0];
    assert_eq!(fig5.stem, "fig05_mdot0");
    let labels = |p: &Panel| -> Vec<String> {
        let Panel::Xy(p) = p else {
            panic!("not an xy panel")
        };
        p.series
            .iter()
            .filter(|s| !s.label.is_empty())
            .map(|s| s.label.clone())
            .collect()
    };
    // Against alpha at the N most runs have (S24 at N = 1e6 is only
    // against N).
    assert_eq!(
        labels(&fig5.figure.panels[0]),
        ["MG83, β = 0", "MG83, β = 5", "Mu96, β = 0"]
    );
    assert_eq!(
        labels(&fig5.figure.panels[1]),
        [
            "MG83, α = 1, β = 0",
            "MG83, α = 1, β = 5",
            "MG83, α = 2, β = 0",
            "Mu96, α = 1, β = 0",
        ]
    );
    let Panel::Xy(p) = &fig5.figure.panels[0] else {
        panic!()
    };
    assert_eq!(p.y_desc, "Ṁ₀ [M☉/yr]");
    // MG83 beta = 0: S6 (alpha 1) and S10 (alpha 2), sorted by alpha, with
    // the Msun/yr values and their time std.
    let s = p
        .series
        .iter()
        .find(|s| s.label.starts_with("MG83, β = 0"))
        .unwrap();
    assert_eq!(s.points, [(1.0, 3e-8, 3e-9), (2.0, 3e-8 * 2.0, 3e-9)]);
    let Panel::Xy(n) = &fig5.figure.panels[1] else {
        panic!()
    };
    assert!(n.log_x);
}

#[test]
fn mdot_falls_back_to_code_units_when_a_run_has_no_msun_per_year() {
    let mut input = runs();
    input[2].mdot0_msun_yr = None;
    let plan = compare::plan(&input, &Options::default()).unwrap();
    let Panel::Xy(p) = &plan.figures[0].figure.panels[0] else {
        panic!()
    };
    assert_eq!(p.y_desc, "Ṁ₀ [code units]");
    assert!(
        plan.notes
            .iter()
            .any(|n| n.contains("Fig. 5") && n.contains("S8"))
    );
}

#[test]
fn a_failed_write_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    // A directory where the listing, written last, should go.
    std::fs::create_dir(dir.path().join(compare::FILE)).unwrap();
    let err = compare::compare(&reports(runs()), dir.path(), &Options::default()).unwrap_err();
    assert!(err.to_string().contains(compare::FILE), "{err}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, [compare::FILE]);
}

#[test]
fn no_reports_is_an_error() {
    assert!(compare::plan(&[], &Options::default()).is_err());
}
