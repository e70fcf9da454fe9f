//! End-to-end tests of the global-flow commands: tables (CSV, JSON,
//! Parquet), figures (PNG, SVG), summaries and one-line errors, on the
//! Phantom fixture and on snapshots sampled in the test from a known disc.

mod common;

use discdiag_sim::rng::Rng;

use common::{assert_clear_error, discdiag, fixture, ok};

use std::path::Path;

use discdiag_analysis::io::{self, WriteOptions};
use discdiag_analysis::meta::{LocallyIsothermal, Meta, RadiusGeometry, Units};
use discdiag_analysis::{Columns, Snapshot};
use serde_json::Value;

/// A disc with Sigma ∝ R^-1.5 on [0.2, 4], Gaussian columns of
/// H = 0.05 R^1.125 (c_s0 = 0.05, q = 0.75), Keplerian rotation and the TL02
/// v_R field of `alpha` plus noise, written as Parquet (meta in the schema;
/// Parquet rather than HDF5 because libhdf5 locks files per process).
fn tl02_disc(path: &Path, n: usize, alpha: f64, noise: f64, accreted: f64, time: f64) {
    let (p, q, cs0) = (1.5, 0.75, 0.05);
    let mut rng = Rng::new(n as u64 ^ alpha.to_bits());
    let mut c = Columns {
        m: vec![0.01 / n as f64; n],
        h: vec![0.05; n],
        ..Columns::default()
    };
    let (mut vx, mut vy, mut vz) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        let r = (0.2f64.sqrt() + rng.uniform() * (2.0 - 0.2f64.sqrt())).powi(2);
        let th = std::f64::consts::TAU * rng.uniform();
        let h = cs0 * r.powf((3.0 - q) / 2.0);
        let z = h * rng.normal();
        let cs = cs0 * r.powf(-q / 2.0);
        let u = z / h;
        let v_r = 0.5 * alpha * cs * h / r * ((6.0 * p + q - 3.0) - (9.0 - 5.0 * q) * u * u)
            + noise * rng.normal();
        let v_t = r.powf(-0.5);
        c.x.push(r * th.cos());
        c.y.push(r * th.sin());
        c.z.push(z);
        vx.push(v_r * th.cos() - v_t * th.sin());
        vy.push(v_r * th.sin() + v_t * th.cos());
        vz.push(noise * rng.normal());
    }
    c.v = Some([vx, vy, vz]);
    let mut meta = Meta {
        time,
        m_star: Some(1.0),
        eos: Some(LocallyIsothermal::unfloored(cs0, q, RadiusGeometry::Cylindrical).unwrap()),
        units: Some(Units {
            udist: 1.496e15,
            umass: 1.9891e33,
            utime: 5.022728790082334e9,
        }),
        ..Meta::default()
    };
    meta.accreted.mass = accreted;
    let s = Snapshot::from_columns(c, meta).unwrap();
    io::write(path, &s, &WriteOptions::default()).unwrap();
}

#[test]
fn sigma_of_the_phantom_fixture_matches_its_truth() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("s.csv");
    let snap = fixture("phantom/disc20k_00000");
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("phantom/truth.json")).unwrap())
            .unwrap();
    // One annulus per truth annulus [0.5, 1) and [1, 2): Eq. 14 exactly.
    for (k, (lo, hi)) in [(1, ("0.5", "1.0")), (2, ("1.0", "2.0"))] {
        let out = discdiag(&[
            "sigma",
            snap.to_str().unwrap(),
            "--rmin",
            lo,
            "--rmax",
            hi,
            "--bins",
            "1",
            "-o",
            csv.to_str().unwrap(),
        ]);
        assert!(ok(&out).starts_with("Sigma(R): 1 annuli"));
        let (head, rows) = common::csv(&csv);
        assert_eq!(head.join(","), "R_lo,R_hi,R,sigma,sigma_err,n");
        let row = &rows[0];
        let want = truth["annulus_sigma"][k].as_f64().unwrap();
        assert!((row[3] / want - 1.0).abs() < 1e-12, "{} vs {want}", row[3]);
        let n = truth["annulus_mass"][k].as_f64().unwrap() / truth["massoftype"].as_f64().unwrap();
        assert!((row[5] - n).abs() < 0.5, "n = {}", row[5]);
        // Poisson error of equal masses: sigma / sqrt(n).
        assert!((row[4] / (row[3] / n.sqrt()) - 1.0).abs() < 1e-9);
    }
}

#[test]
fn fit_alpha_json_figure_and_paper_form() {
    let dir = tempfile::tempdir().unwrap();
    let snap = dir.path().join("tl02.parquet");
    tl02_disc(&snap, 200_000, 0.02, 1e-4, 0.0, 0.0);
    let s = snap.to_str().unwrap();
    let json = dir.path().join("fit.json");
    let png = dir.path().join("fit.png");
    let out = ok(&discdiag(&[
        "fit-alpha",
        s,
        "--R",
        "1",
        "--R",
        "2",
        "-o",
        json.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]));
    assert!(out.contains("mean alpha_2D"), "{out}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["form"], "derived");
    for r in v["radii"].as_array().unwrap() {
        for key in [
            "R",
            "alpha_2d",
            "alpha_2d_err",
            "chi2_red",
            "chi2_p",
            "p",
            "H",
            "n",
            "snapshots",
            "sectors",
        ] {
            assert!(r.get(key).is_some(), "missing {key}");
        }
        let (a, e) = (
            r["alpha_2d"].as_f64().unwrap(),
            r["alpha_2d_err"].as_f64().unwrap(),
        );
        assert!((a - 0.02).abs() < 3.0 * e, "{a} ± {e}");
    }
    let mean = v["alpha_2d_mean"].as_f64().unwrap();
    assert!((mean - 0.02).abs() < 3.0 * v["alpha_2d_mean_err"].as_f64().unwrap());
    assert_eq!(&std::fs::read(&png).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    // The printed Eq. 15 gives alpha / sqrt(2) at R = 2.
    let csv = dir.path().join("paper.csv");
    ok(&discdiag(&[
        "fit-alpha",
        s,
        "--R",
        "2",
        "--form",
        "paper",
        "-o",
        csv.to_str().unwrap(),
    ]));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("R,alpha_2d,alpha_2d_err,chi2_red,chi2_p,p,H,n,meaningful\n"));
    let a: f64 = text
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert!((a * 2f64.sqrt() / 0.02 - 1.0).abs() < 0.1, "{a}");
}

#[test]
fn fit_alpha_averages_several_snapshots() {
    // Three snapshots of one disc (their own particles and noise, t = 1, 2,
    // 3): one fit of the averaged profile, with an error about 1/sqrt(3) of
    // one snapshot's (within the noise of the jackknife estimates, 3 sigma
    // about 0.26 on the ratio).
    let dir = tempfile::tempdir().unwrap();
    let paths: Vec<String> = (0..3)
        .map(|k| {
            let p = dir.path().join(format!("s{k}.parquet"));
            tl02_disc(&p, 60_000 + k, 0.02, 1e-4, 0.0, 1.0 + k as f64);
            p.to_str().unwrap().to_string()
        })
        .collect();
    let fit = |files: &[&str], json: &str| -> Value {
        let out = dir.path().join(json);
        let mut args = vec!["fit-alpha"];
        args.extend(files);
        args.extend(["--R", "1", "-o", out.to_str().unwrap()]);
        let text = ok(&discdiag(&args));
        assert!(text.contains("mean alpha_2D"), "{text}");
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
    };
    let files: Vec<&str> = paths.iter().map(String::as_str).collect();
    let all = fit(&files, "all.json");
    let one = fit(&files[..1], "one.json");
    let r = &all["radii"][0];
    assert_eq!(r["snapshots"], 3);
    assert_eq!(
        (r["t_first"].as_f64(), r["t_last"].as_f64()),
        (Some(1.0), Some(3.0))
    );
    let (a, e) = (
        r["alpha_2d"].as_f64().unwrap(),
        r["alpha_2d_err"].as_f64().unwrap(),
    );
    assert!((a - 0.02).abs() < 3.0 * e, "{a} ± {e}");
    let ratio = r["alpha_2d_err_fit"].as_f64().unwrap()
        / one["radii"][0]["alpha_2d_err_fit"].as_f64().unwrap();
    assert!((ratio - 0.577).abs() < 0.3, "error ratio {ratio}");
    // One file given twice would count its noise twice.
    assert_clear_error(
        &discdiag(&["fit-alpha", files[0], files[1], files[0]]),
        "are the same snapshot",
    );
}

#[test]
fn every_command_writes_table_and_figure() {
    let dir = tempfile::tempdir().unwrap();
    let snap = dir.path().join("disc.parquet");
    tl02_disc(&snap, 50_000, 0.05, 1e-4, 0.0, 0.0);
    let s = snap.to_str().unwrap();
    let runs: [(&str, &[&str]); 9] = [
        ("sigma", &["--log", "--fit-p", "2"]),
        ("vertical", &[]),
        ("vr-map", &["--nr", "12", "--nz", "10"]),
        ("mach", &[]),
        ("mdot", &["--bins", "15"]),
        ("fit-alpha", &[]),
        (
            "alpha-cont",
            &["--av", "mu96", "--alpha", "1", "--bins", "5"],
        ),
        ("reynolds", &[]),
        ("profile", &["--quantity", "vtheta - vK", "--bins", "10"]),
    ];
    for (cmd, extra) in runs {
        for (table, fig) in [("csv", "png"), ("json", "svg"), ("parquet", "png")] {
            let t = dir.path().join(format!("{cmd}.{table}"));
            let f = dir.path().join(format!("{cmd}.{fig}"));
            let mut args = vec![
                cmd,
                s,
                "-o",
                t.to_str().unwrap(),
                "--plot",
                f.to_str().unwrap(),
            ];
            args.extend_from_slice(extra);
            let out = discdiag(&args);
            assert!(!ok(&out).is_empty(), "{cmd}: no summary");
            let bytes = std::fs::read(&t).unwrap();
            match table {
                "csv" => assert!(!String::from_utf8_lossy(&bytes).contains("NaN")),
                "json" => {
                    serde_json::from_slice::<Value>(&bytes).unwrap();
                }
                _ => assert_eq!(&bytes[..4], b"PAR1"),
            }
            let fig_bytes = std::fs::read(&f).unwrap();
            if fig == "svg" {
                assert!(String::from_utf8_lossy(&fig_bytes).contains("<svg"));
            } else {
                assert_eq!(&fig_bytes[..4], b"\x89PNG");
            }
        }
    }
    // No temporary files are left beside the outputs.
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.starts_with('.'), "left behind: {name}");
    }
}

#[test]
fn vertical_json_layout_and_analytic_h() {
    let dir = tempfile::tempdir().unwrap();
    let snap = dir.path().join("disc.parquet");
    tl02_disc(&snap, 50_000, 0.0, 0.0, 0.0, 0.0);
    let json = dir.path().join("v.json");
    let out = ok(&discdiag(&[
        "vertical",
        snap.to_str().unwrap(),
        "--R",
        "1",
        "-o",
        json.to_str().unwrap(),
    ]));
    assert!(out.contains("analytic H (Eq. 13) = 0.05000"), "{out}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["R"], 1.0);
    assert_eq!(v["H_analytic"], 0.05);
    let h = v["H"].as_f64().unwrap();
    assert!((h / 0.05 - 1.0).abs() < 0.03, "H = {h}");
    assert!(v["H_err"].as_f64().unwrap() > 0.0);
    let bins = v["bins"].as_array().unwrap();
    assert_eq!(bins.len(), 30);
    for key in ["z", "rho", "n"] {
        assert!(bins[0].get(key).is_some());
    }
}

#[test]
fn central_accretion_rate_over_snapshots() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.parquet");
    let b = dir.path().join("b.parquet");
    tl02_disc(&a, 2_000, 0.0, 0.0, 1e-5, 10.0);
    tl02_disc(&b, 2_000, 0.0, 0.0, 3e-5, 20.0);
    let csv = dir.path().join("c.csv");
    let out = ok(&discdiag(&[
        "mdot",
        "--central",
        b.to_str().unwrap(),
        a.to_str().unwrap(),
        "-o",
        csv.to_str().unwrap(),
    ]));
    assert!(out.contains("t = 15.0000"), "{out}");
    let (head, rows) = common::csv(&csv);
    assert_eq!(head.join(","), "t,mdot0,mdot0_msun_yr");
    let row = &rows[0];
    assert_eq!(row[0], 15.0);
    assert!((row[1] - 2e-6).abs() < 1e-18);
    // The paper's time unit is 1e3 / (2 pi) yr.
    let k = 1.9891e33 / 1.9891e33 / (5.022728790082334e9 / 3.15576e7);
    assert!((row[2] / (2e-6 * k) - 1.0).abs() < 1e-12);
}

#[test]
fn bad_input_is_one_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let snap = fixture("phantom/disc20k_00000");
    let s = snap.to_str().unwrap();
    let novel = dir.path().join("nov.parquet");
    ok(&discdiag(&[
        "convert",
        s,
        "-o",
        novel.to_str().unwrap(),
        "--columns",
        "id",
    ]));
    let out_csv = dir.path().join("out.csv");
    let o = out_csv.to_str().unwrap();
    for cmd in ["vr-map", "mdot", "fit-alpha", "mach"] {
        assert_clear_error(
            &discdiag(&[cmd, novel.to_str().unwrap(), "-o", o]),
            "no column `vx`",
        );
    }
    // Empty annuli are measured as Sigma = 0 (a gap is no error).
    let table = dir.path().join("empty.csv");
    ok(&discdiag(&[
        "sigma",
        s,
        "--log",
        "--rmin",
        "0.01",
        "--bins",
        "60",
        "-o",
        table.to_str().unwrap(),
    ]));
    let (head, rows) = common::csv(&table);
    let col = |n: &str| head.iter().position(|h| h == n).unwrap();
    assert_eq!((rows[0][col("n")], rows[0][col("sigma")]), (0.0, 0.0));
    // A radius outside the disc.
    assert_clear_error(
        &discdiag(&["vertical", s, "--R", "8", "-o", o]),
        "the disc spans R = ",
    );
    assert_clear_error(
        &discdiag(&["fit-alpha", s, "--R", "8", "-o", o]),
        "the disc spans R = ",
    );
    // Bad flags and expressions.
    // (A flag clap rejects: exit 2 with clap's usage hint after the line.)
    let bad = discdiag(&["sigma", s, "--centre", "1,2"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("bad centre `1,2`: expected X,Y,Z"));
    assert_clear_error(
        &discdiag(&["sigma", s, "--centre", "sink"]),
        "the snapshot has no sink particle (--centre)",
    );
    assert_clear_error(
        &discdiag(&["profile", s, "--quantity", "vR +", "-o", o]),
        "quantity `vR +`",
    );
    assert_clear_error(
        &discdiag(&["profile", s, "--quantity", "1e200*R", "-o", o]),
        "the error of the mean of `1e200*R` overflows at R = 0.2506",
    );
    assert_clear_error(
        &discdiag(&["sigma", s, "-o", dir.path().join("x.txt").to_str().unwrap()]),
        "use .csv, .json or .parquet",
    );
    assert_clear_error(
        &discdiag(&["alpha-cont", s, "-o", o]),
        "(the header says `phantom`): give mg83 or mu96 (--av)",
    );
    // D_T's annulus must not reach through the centre, as a fit's must not.
    assert_clear_error(
        &discdiag(&[
            "diffusion",
            s,
            fixture("phantom/disc20k_00000.h5").to_str().unwrap(),
            "--R",
            "2",
            "--dR",
            "10",
            "-o",
            o,
        ]),
        "annulus R = 2 ± 5: need 0 < dR < 2R",
    );
    // Sectors times bins past usize: refused, no overflow.
    assert_clear_error(
        &discdiag(&["fit-alpha", s, "--sectors", "9223372036854775807", "-o", o]),
        "9223372036854775807 sectors of 20 bins for 20000 particles",
    );
    // A profile whose bins are wider than the Gaussian cannot fit it.
    assert_clear_error(
        &discdiag(&["vertical", s, "--R", "1", "--zmax-in-H=1e12", "-o", o]),
        "H wide: a Gaussian of width H needs bins at most H wide",
    );
    assert!(!out_csv.exists());
}

/// A parameter that the snapshot's header lacks or the user gave out of
/// range is named in the library's words, and the command line ends the
/// line with the flags that give it (the same library errors reach Python
/// users, who are told their keywords instead: python/tests).
#[test]
fn errors_naming_a_parameter_end_with_its_flags() {
    let phantom = fixture("phantom/disc20k_00000");
    let ascii = fixture("ascii/disc2k.txt");
    let (p, a) = (phantom.to_str().unwrap(), ascii.to_str().unwrap());
    let cases: [(&[&str], &str); 5] = [
        // The ASCII file records no EOS, which the Mach number needs.
        (
            &["mach", a],
            "the Mach number needs the sound speed, but the snapshot records no equation \
             of state: give the sound speed c_s0 at R = 1 and its exponent q (--cs0, --q)",
        ),
        // Nor an artificial viscosity, which alpha_cont and a_theta need.
        (
            &["alpha-cont", a],
            "alpha_cont needs the scheme of the artificial viscosity (the header says \
             nothing): give mg83 or mu96 (--av)",
        ),
        (
            &["pdf", a, "--quantity", "a_theta"],
            "the header records no artificial viscosity: give its scheme (mg83 or mu96), \
             alpha and beta (--av, --alpha, --beta)",
        ),
        // A bound of the alpha_2D fit's test outside its range.
        (
            &["fit-alpha", p, "--min-chi2-p", "1.5"],
            "the bound 1.5 on the chi^2 p-value of a meaningful fit must be within [0, 1] \
             (--min-chi2-p)",
        ),
        // The spectral slope's k_1 beyond the kernel's resolution.
        (
            &["spectrum", p, "--fit-slope", "1000"],
            "the slope fit's k_1 = 1000 must be positive and below k_W = 0.8480, where the \
             kernel transfer |W~(2 pi k h)|^2 falls to 0.9 (--fit-slope)",
        ),
    ];
    for (args, message) in cases {
        let err = assert_clear_error(&discdiag(args), message);
        assert!(err.trim_end().ends_with(message), "{err}");
    }
}

#[test]
fn physical_axes_need_units() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("s.svg");
    let snap = fixture("phantom/disc20k_00000");
    ok(&discdiag(&[
        "sigma",
        snap.to_str().unwrap(),
        "--physical",
        "--plot",
        svg.to_str().unwrap(),
    ]));
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.contains("R [au]") && text.contains("g/cm²"),
        "axes not in au, g/cm²"
    );
    let ascii = fixture("ascii/disc2k.txt");
    assert_clear_error(
        &discdiag(&[
            "sigma",
            ascii.to_str().unwrap(),
            "--physical",
            "--plot",
            svg.to_str().unwrap(),
        ]),
        "--physical: the snapshot records no units",
    );
}

/// A disc with stragglers (two particles inside its inner edge, one far
/// beyond its outer edge, as an evolved disc or a sink leaves): every
/// command's default radial range spans the bulk of the disc and none stops
/// on the empty bins the stragglers would open.
#[test]
fn default_ranges_adapt_to_a_disc_with_stragglers() {
    let dir = tempfile::tempdir().unwrap();
    let snap = discdiag_analysis::synthetic::disc(20_000, 3, 1.0).unwrap();
    let col = |c: &str| snap.f64s(c).unwrap().to_vec();
    let mut c = Columns {
        id: Some((0..20_003).collect()),
        x: col("x"),
        y: col("y"),
        z: col("z"),
        v: Some([col("vx"), col("vy"), col("vz")]),
        m: col("m"),
        h: col("h"),
        ..Columns::default()
    };
    for r in [0.11, 0.113, 9.5] {
        c.x.push(r);
        c.y.push(0.0);
        c.z.push(0.0);
        c.m.push(c.m[0]);
        c.h.push(0.05);
        if let Some(v) = c.v.as_mut() {
            v[0].push(0.0);
            v[1].push(r.powf(-0.5));
            v[2].push(0.0);
        }
    }
    let path = dir.path().join("stragglers.parquet");
    let s = Snapshot::from_columns(c, snap.meta.clone()).unwrap();
    io::write(&path, &s, &WriteOptions::default()).unwrap();
    let p = path.to_str().unwrap();
    for args in [
        vec!["sigma", p],
        vec!["vr-map", p],
        vec!["mach", p],
        vec!["mdot", p],
        vec!["fit-alpha", p, "--R", "1"],
        vec!["reynolds", p],
        vec!["alpha-cont", p],
        vec!["profile", p, "--quantity", "vz^2"],
    ] {
        let out = dir.path().join(format!("{}.csv", args[0]));
        let mut a = args.clone();
        a.extend(["-o", out.to_str().unwrap()]);
        ok(&discdiag(&a));
    }
    let (head, rows) = common::csv(&dir.path().join("sigma.csv"));
    let i = |n: &str| head.iter().position(|h| h == n).unwrap();
    assert!(
        rows[0][i("R_lo")] > 0.49,
        "inner edge {}",
        rows[0][i("R_lo")]
    );
    let last = rows.last().unwrap();
    assert!(last[i("R_hi")] < 4.01, "outer edge {}", last[i("R_hi")]);
}

/// A default count of annuli over the bulk of a small disc is bounded (one
/// per 40 particles), a count given is kept as asked: the 2000-particle
/// fixture gets 40 annuli by default, 50 at most for a default count, and
/// the 80 and 30 asked (vr-map and alpha-rs the same with `--nr`), with
/// every particle of the range counted once.
#[test]
fn a_count_of_bins_given_is_kept_over_a_small_disc() {
    let dir = tempfile::tempdir().unwrap();
    let snap = fixture("ascii/disc2k.txt");
    let s = snap.to_str().unwrap();
    let rows = |args: &[&str], name: &str| {
        let out = dir.path().join(name);
        let mut a = args.to_vec();
        a.extend(["-o", out.to_str().unwrap()]);
        ok(&discdiag(&a));
        common::csv(&out)
    };
    let (_, default) = rows(&["sigma", s], "default.csv");
    assert_eq!(default.len(), 40);
    for bins in [80, 30] {
        let b = bins.to_string();
        let (head, got) = rows(&["sigma", s, "--bins", &b], &format!("s{b}.csv"));
        assert_eq!(got.len(), bins);
        let i = |n: &str| head.iter().position(|h| h == n).unwrap();
        let n: f64 = got.iter().map(|r| r[i("n")]).sum();
        let n40: f64 = default.iter().map(|r| r[i("n")]).sum();
        assert_eq!(n, n40, "{bins} annuli over the same range");
    }
    let (head, map) = rows(&["vr-map", s, "--nr", "60", "--nz", "4"], "vr.csv");
    let r = head.iter().position(|h| h == "R").unwrap();
    let mut radii: Vec<f64> = map.iter().map(|row| row[r]).collect();
    radii.dedup();
    assert_eq!(radii.len(), 60);
    let eos = ["--cs0", "0.05", "--q", "0.5"];
    let (head, cells) = rows(
        &[&["alpha-rs", s, "--nr", "60", "--min-n", "1"], &eos[..]].concat(),
        "a.csv",
    );
    let r = head.iter().position(|h| h == "R").unwrap();
    let mut radii: Vec<f64> = cells.iter().map(|row| row[r]).collect();
    radii.dedup();
    assert!(radii.len() > 50, "{} radii of 60", radii.len());
}

/// The annuli of `vertical --all-R --log` are labelled at the geometric
/// centres of their bins (and H_analytic taken there), as sigma labels the
/// same bins: R = sqrt(R_lo R_hi).
#[test]
fn vertical_annuli_sit_at_the_centres_of_log_bins() {
    let dir = tempfile::tempdir().unwrap();
    let snap = fixture("phantom/disc20k_00000");
    let s = snap.to_str().unwrap();
    let bins = ["--rmin", "0.3", "--rmax", "3.8", "--bins", "6", "--log"];
    let (sig, vert) = (dir.path().join("s.csv"), dir.path().join("v.csv"));
    ok(&discdiag(
        &[&["sigma", s][..], &bins, &["-o", sig.to_str().unwrap()]].concat(),
    ));
    let args = [
        &["vertical", s, "--all-R"][..],
        &bins,
        &["-o", vert.to_str().unwrap()],
    ];
    ok(&discdiag(&args.concat()));
    let (sh, srows) = common::csv(&sig);
    let (vh, vrows) = common::csv(&vert);
    let at = |h: &[String], n: &str| h.iter().position(|c| c == n).unwrap();
    assert_eq!(srows.len(), 6);
    assert_eq!(vrows.len(), 6);
    for (a, b) in srows.iter().zip(&vrows) {
        let geometric = (a[at(&sh, "R_lo")] * a[at(&sh, "R_hi")]).sqrt();
        let r = b[at(&vh, "R")];
        assert!(
            (r - geometric).abs() < 1e-12 * geometric,
            "{r} vs {geometric}"
        );
        // Eq. 13 with the fixture's H = 0.05 R^1.125 at that radius.
        let h = b[at(&vh, "H_analytic")];
        assert!(
            (h - 0.05 * r.powf(1.125)).abs() < 1e-9 * h,
            "{h} at R = {r}"
        );
    }
}

/// Every output is checked before any work: a figure name of an unknown
/// format stops the command before the table is written, and so does a
/// table name of an unknown format before the figure.
#[test]
fn a_bad_output_extension_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let snap = fixture("phantom/disc20k_00000");
    let (csv, jpg) = (dir.path().join("s.csv"), dir.path().join("s.jpg"));
    let (txt, png) = (dir.path().join("s.txt"), dir.path().join("s.png"));
    let run = |o: &Path, p: &Path| {
        discdiag(&[
            "sigma",
            snap.to_str().unwrap(),
            "-o",
            o.to_str().unwrap(),
            "--plot",
            p.to_str().unwrap(),
        ])
    };
    assert_clear_error(&run(&csv, &jpg), "cannot tell the figure format");
    assert_clear_error(&run(&txt, &png), "cannot tell the table format");
    let out = dir.path().join("c.txt");
    let r = discdiag(&[
        "convert",
        snap.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_box_centred_gadget_disc_needs_its_centre() {
    // The GADGET and SWIFT fixtures hold the ASCII fixture's disc about
    // their box's centre (5, 5, 5), in single precision: measured about
    // the origin it would be a ring of radii 3.4 to 10.9, so the default
    // centre is refused; about (5, 5, 5) Sigma is the ASCII disc's to
    // single precision (over edges no particle lies within 1e-6 of; the
    // default range ends at a particle's radius).
    let dir = tempfile::tempdir().unwrap();
    for f in ["gadget/disc2k_gadget.hdf5", "swift/disc2k_swift.hdf5"] {
        let p = fixture(f);
        assert_clear_error(
            &discdiag(&["sigma", p.to_str().unwrap()]),
            "the gas's centre of mass is at (5.0000, 5.0000, 5.0000), 8.6603 from the origin",
        );
    }
    let table = |f: &str, extra: &[&str]| {
        let out = dir.path().join("s.csv");
        let mut args = vec!["sigma", f, "--rmin", "0.3", "--rmax", "3.5", "--bins", "10"];
        args.extend(["-o", out.to_str().unwrap()]);
        args.extend(extra);
        ok(&discdiag(&args));
        common::csv(&out).1
    };
    let ascii = table(fixture("ascii/disc2k.txt").to_str().unwrap(), &[]);
    let gadget = table(
        fixture("gadget/disc2k_gadget.hdf5").to_str().unwrap(),
        &["--centre", "5,5,5"],
    );
    assert_eq!(ascii.len(), gadget.len());
    for (a, g) in ascii.iter().zip(&gadget) {
        for (x, y) in a.iter().zip(g) {
            assert!((x - y).abs() <= 1e-5 * x.abs().max(1e-12), "{a:?} {g:?}");
        }
    }
}
