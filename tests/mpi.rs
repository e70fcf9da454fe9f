//! `discdiag report` under MPI (feature `mpi`; needs `mpirun` on PATH):
//! the report of K ranks equals the single-process report on the same
//! snapshots. The single process is the independent truth here: it makes
//! every number in one pass, where the ranks make them from blocks of the
//! series sent to rank 0. Tolerance: every number of summary.json within
//! 1e-12 relative (the reduction takes the same values in the same order,
//! so they are in fact identical), every table byte for byte. For one
//! snapshot split between the ranks (`sigma` and the other binned
//! diagnostics, the mean fields of the fluctuation diagnostics), every
//! number of the table within the same 1e-12: the ranks' sums are added in
//! another order.
#![cfg(feature = "mpi")]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use common::{discdiag, json, ok};
use serde_json::Value;

/// The relative tolerance of a number of the MPI report against the
/// single-process one.
const TOL: f64 = 1e-12;

/// A CI-sized run (N = 2000, one orbit, 9 snapshots), made once for the
/// whole file.
fn run() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let out = dir.join("demo");
        ok(&discdiag(&[
            "demo",
            "-o",
            out.to_str().unwrap(),
            "--n",
            "2000",
            "--orbits",
            "1",
            "--per-orbit",
            "8",
            "--relax",
            "0",
        ]));
        out.join("run")
    })
}

/// `discdiag ARGS` on `ranks` MPI ranks.
fn mpirun(ranks: usize, args: &[&str]) -> Output {
    Command::new("mpirun")
        .args(["--allow-run-as-root", "--oversubscribe", "-np"])
        .arg(ranks.to_string())
        .arg(env!("CARGO_BIN_EXE_discdiag"))
        .args(args)
        .output()
        .expect("mpirun runs (install OpenMPI: scripts/deps.sh --mpi)")
}

/// The snapshot files of `dir`, in name order.
fn snapshots(dir: &Path) -> Vec<String> {
    let mut f: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "h5"))
        .map(|p| p.display().to_string())
        .collect();
    f.sort();
    f
}

/// The arguments of a report on `files` into `out`, with `extra` flags.
fn report_args(out: &Path, files: &[String], extra: &[&str]) -> Vec<String> {
    let mut a = vec![
        "report".to_string(),
        "-o".into(),
        out.display().to_string(),
        "--name".into(),
        "series".into(),
    ];
    a.extend(extra.iter().map(|s| s.to_string()));
    a.extend(files.iter().cloned());
    a
}

/// Asserts that `got` equals `want` to [`TOL`], naming the path of a
/// difference.
fn assert_same_json(got: &Value, want: &Value, at: &str) {
    assert_close_json(got, want, at, TOL)
}

/// Asserts that `got` equals `want` to `tol` relative, naming the path of a
/// difference.
fn assert_close_json(got: &Value, want: &Value, at: &str, tol: f64) {
    match (got, want) {
        (Value::Number(a), Value::Number(b)) => {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            assert!(
                (a - b).abs() <= tol * a.abs().max(b.abs()),
                "{at}: {a} against {b}"
            );
        }
        (Value::Array(a), Value::Array(b)) => {
            assert_eq!(a.len(), b.len(), "{at}: lengths");
            for (i, (x, y)) in a.iter().zip(b).enumerate() {
                assert_close_json(x, y, &format!("{at}[{i}]"), tol);
            }
        }
        (Value::Object(a), Value::Object(b)) => {
            let keys = |o: &serde_json::Map<String, Value>| o.keys().cloned().collect::<Vec<_>>();
            assert_eq!(keys(a), keys(b), "{at}: keys");
            for (k, x) in a {
                assert_close_json(x, &b[k], &format!("{at}.{k}"), tol);
            }
        }
        _ => assert_eq!(got, want, "{at}"),
    }
}

/// Asserts that the report at `got` equals the one at `want`: the summary
/// to [`TOL`], every table byte for byte, the same files.
fn assert_same_report(got: &Path, want: &Path) {
    assert_same_json(
        &json(&got.join("summary.json")),
        &json(&want.join("summary.json")),
        "summary",
    );
    let tables = |d: &Path| {
        let mut t: Vec<_> = std::fs::read_dir(d.join("tables"))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        t.sort();
        t
    };
    let names = tables(want);
    assert!(names.len() > 10, "{names:?}");
    assert_eq!(tables(got), names);
    for n in names
        .iter()
        .filter(|n| n.to_string_lossy().ends_with(".csv"))
    {
        let read = |d: &Path| std::fs::read(d.join("tables").join(n)).unwrap();
        assert!(read(got) == read(want), "tables/{n:?} differs");
    }
}

#[test]
fn the_report_of_two_and_three_ranks_equals_the_single_process_report() {
    let files = snapshots(run());
    assert_eq!(files.len(), 9);
    let tmp = tempfile::tempdir().unwrap();
    // The default window (2 and 3 ranks: blocks of 4 + 3 and 3 + 2 + 2 of
    // the 7 files after the first averaged one), and one with --tmin past
    // the middle, so that rank 0 takes in 6 files alone before the split.
    for (case, extra, ranks) in [
        ("default", &[][..], &[2, 3][..]),
        ("tmin", &["--tmin", "3.5"][..], &[2][..]),
    ] {
        let want = tmp.path().join(format!("{case}-single"));
        let a = report_args(&want, &files, extra);
        ok(&discdiag(&a.iter().map(String::as_str).collect::<Vec<_>>()));
        for &ranks in ranks {
            let got = tmp.path().join(format!("{case}-{ranks}"));
            let a = report_args(&got, &files, extra);
            let r = mpirun(ranks, &a.iter().map(String::as_str).collect::<Vec<_>>());
            let stdout = ok(&r);
            assert_eq!(
                stdout.matches("wrote ").count(),
                1,
                "only rank 0 prints: {stdout}"
            );
            assert_same_report(&got, &want);
        }
    }
}

#[test]
fn a_corrupt_snapshot_on_another_rank_stops_every_rank_with_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let files: Vec<String> = snapshots(run())
        .iter()
        .map(|f| {
            let to = tmp.path().join(Path::new(f).file_name().unwrap());
            std::fs::copy(f, &to).unwrap();
            to.display().to_string()
        })
        .collect();
    // With two ranks, rank 1 measures the files after the first averaged
    // one up to the middle of the rest.
    let bad = &files[3];
    let bytes = std::fs::read(bad).unwrap();
    std::fs::write(bad, &bytes[..bytes.len() / 3]).unwrap();
    let out = tmp.path().join("rep");
    let a = report_args(&out, &files, &[]);
    let r = mpirun(2, &a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    let ours: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(ours.len(), 1, "{err}");
    assert!(ours[0].contains(bad.as_str()), "{err}");
    assert!(!out.exists(), "a partial report was left behind");

    // Skipped, it leaves the same report as the single process's.
    let want = tmp.path().join("single");
    let a = report_args(&want, &files, &["--skip-bad"]);
    ok(&discdiag(&a.iter().map(String::as_str).collect::<Vec<_>>()));
    let a = report_args(&out, &files, &["--skip-bad"]);
    ok(&mpirun(
        2,
        &a.iter().map(String::as_str).collect::<Vec<_>>(),
    ));
    assert_same_report(&out, &want);
}

/// Every number of two CSV tables, row by row.
fn numbers(path: &Path) -> Vec<Vec<f64>> {
    common::csv(path).1
}

#[test]
fn sigma_of_a_snapshot_split_between_ranks_equals_one_process() {
    // 6e5 particles: three binning slices of 2^18, so that two and three
    // ranks each read and bin a part (the single process is the truth).
    let tmp = tempfile::tempdir().unwrap();
    let snap = tmp.path().join("disc.h5");
    let disc = discdiag_analysis::synthetic::disc(600_000, 7, 1.0).unwrap();
    discdiag_analysis::io::write(&snap, &disc, &Default::default()).unwrap();
    let s = snap.to_str().unwrap();
    for extra in [&[][..], &["--rmin", "0.5", "--rmax", "3", "--log"][..]] {
        let table = |name: &str| tmp.path().join(format!("{name}.csv"));
        let mut a = vec!["sigma", s, "-o"];
        let want = table("single");
        let w = want.to_str().unwrap().to_string();
        a.push(&w);
        a.extend(extra);
        ok(&discdiag(&a));
        for ranks in [2, 3] {
            let got = table(&format!("ranks{ranks}"));
            let g = got.to_str().unwrap().to_string();
            let mut a = vec!["sigma", s, "-o", &g];
            a.extend(extra);
            let stdout = ok(&mpirun(ranks, &a));
            assert_eq!(stdout.matches("Sigma(R):").count(), 1, "{stdout}");
            let (g, w) = (numbers(&got), numbers(&want));
            assert_eq!(g.len(), w.len());
            for (rg, rw) in g.iter().zip(&w) {
                for (x, y) in rg.iter().zip(rw) {
                    assert!((x - y).abs() <= TOL * y.abs(), "{x} against {y}");
                }
            }
        }
    }
    // Parquet is split too (the row groups of each rank's range, and the
    // range inside them): the single process on the same file is the truth.
    let pq = tmp.path().join("disc.parquet");
    discdiag_analysis::io::write(&pq, &disc, &Default::default()).unwrap();
    let p = pq.to_str().unwrap();
    let (want, got) = (tmp.path().join("pq1.csv"), tmp.path().join("pq2.csv"));
    ok(&discdiag(&["sigma", p, "-o", want.to_str().unwrap()]));
    ok(&mpirun(2, &["sigma", p, "-o", got.to_str().unwrap()]));
    let (g, w) = (numbers(&got), numbers(&want));
    assert_eq!(g.len(), w.len());
    for (rg, rw) in g.iter().zip(&w) {
        for (x, y) in rg.iter().zip(rw) {
            assert!((x - y).abs() <= TOL * y.abs(), "{x} against {y}");
        }
    }
    // Arrow IPC too (the rows of each rank's range, cut out of the
    // memory-mapped batch).
    let ipc = tmp.path().join("disc.arrow");
    discdiag_analysis::io::write(&ipc, &disc, &Default::default()).unwrap();
    let i = ipc.to_str().unwrap();
    let (want, got) = (tmp.path().join("ipc1.csv"), tmp.path().join("ipc2.csv"));
    ok(&discdiag(&[
        "sigma",
        i,
        "-o",
        want.to_str().unwrap(),
        "--log",
    ]));
    ok(&mpirun(
        2,
        &["sigma", i, "-o", got.to_str().unwrap(), "--log"],
    ));
    let (g, w) = (numbers(&got), numbers(&want));
    assert_eq!(g.len(), w.len());
    for (rg, rw) in g.iter().zip(&w) {
        for (x, y) in rg.iter().zip(rw) {
            assert!((x - y).abs() <= TOL * y.abs(), "{x} against {y}");
        }
    }
    // A format that cannot be split (ASCII: no index to seek to a row by)
    // is one clear error from every rank.
    let ascii = common::fixture("ascii/disc2k.txt");
    let r = mpirun(2, &["sigma", ascii.to_str().unwrap()]);
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    let ours: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(ours.len(), 1, "{err}");
    assert!(
        ours[0].contains("Arrow IPC and Phantom snapshots are split"),
        "{err}"
    );
}

/// Two synthetic discs of 3e5 particles in `dir` (two binning slices of
/// 2^18, one per rank), for the diagnostics of a split snapshot.
fn discs(dir: &Path) -> [String; 2] {
    [(11, 1.0), (12, 1.5)].map(|(seed, t)| {
        let path = dir.join(format!("disc{seed}.h5"));
        let disc = discdiag_analysis::synthetic::disc(300_000, seed, t).unwrap();
        discdiag_analysis::io::write(&path, &disc, &Default::default()).unwrap();
        path.display().to_string()
    })
}

/// Asserts that each `(command, args)` writes with `-o` on 2 ranks the
/// JSON table it writes alone, every number within `tol` relative, and
/// prints once (rank 0).
fn split_equals_single(dir: &Path, tol: f64, cases: &[(&str, Vec<&str>)]) {
    for (k, (command, args)) in cases.iter().enumerate() {
        let out = |who: &str| dir.join(format!("{k}-{command}-{who}.json"));
        let (want, got) = (out("single"), out("ranks"));
        let with = |o: &Path| {
            let mut a = vec![command.to_string(), "-o".into(), o.display().to_string()];
            a.extend(args.iter().map(|s| s.to_string()));
            a
        };
        let a = with(&want);
        let single = ok(&discdiag(&a.iter().map(String::as_str).collect::<Vec<_>>()));
        let a = with(&got);
        let stdout = ok(&mpirun(
            2,
            &a.iter().map(String::as_str).collect::<Vec<_>>(),
        ));
        assert_eq!(
            stdout.lines().count(),
            single.lines().count(),
            "{command}: only rank 0 prints: {stdout}"
        );
        assert_close_json(&json(&got), &json(&want), command, tol);
    }
}

#[test]
fn the_binned_diagnostics_of_a_split_snapshot_equal_one_process() {
    // The single process on the same files is the truth, every number of
    // the table within TOL (the ranks' sums are added in another order).
    let tmp = tempfile::tempdir().unwrap();
    let [one, two] = discs(tmp.path());
    let (one, two) = (one.as_str(), two.as_str());
    split_equals_single(
        tmp.path(),
        TOL,
        &[
            ("sigma", vec![one, "--centre", "com"]),
            ("vertical", vec![one, "--R", "1.5"]),
            (
                "vertical",
                vec![one, "--all-R", "--bins", "5", "--centre", "com"],
            ),
            ("vr-map", vec![one, "--centre", "com"]),
            ("mach", vec![one]),
            ("mdot", vec![one, "--log"]),
            ("mdot", vec![one, two, "--central"]),
            ("alpha-cont", vec![one]),
            ("fit-alpha", vec![one, two, "--R", "1", "--R", "2"]),
            ("alpha-rs", vec![one, two]),
            ("mach-fluct", vec![one, two, "--mean-field", "cell"]),
            ("anisotropy", vec![one, two, "--centre", "com"]),
        ],
    );
}

#[test]
fn the_ring_spectrum_of_a_split_snapshot_equals_one_process() {
    // Each rank sums its particles' kernel terms at the ring points, at
    // every iteration of h; the single process is the truth. Tolerance
    // 1e-10 relative: the fluctuations are 1e-3 to 1e-4 of the orbital
    // velocity they are taken from, so the sums' round-off grows by as much
    // in them (3e-12 measured on a power). One snapshot per case, so that
    // no standard deviation over snapshots (of nearly equal powers, which
    // cancels further) stands between the ring's sums and the table.
    let tmp = tempfile::tempdir().unwrap();
    let [one, two] = discs(tmp.path());
    let (one, two) = (one.as_str(), two.as_str());
    split_equals_single(
        tmp.path(),
        1e-10,
        &[
            ("spectrum", vec![one, "--R", "2", "--points", "256"]),
            (
                "spectrum",
                vec![
                    two,
                    "--R",
                    "1.5",
                    "--z",
                    "0.05",
                    "--centre",
                    "com",
                    "--fit-slope",
                ],
            ),
        ],
    );
}

/// `snap` as a Phantom full dump of a double-precision build, written by
/// the repository's Phantom writer (checked byte for byte against a dump
/// Phantom wrote, in the analysis crate's tests): its particles cut into
/// MPI blocks of `blocks` particles each (their sum), the particles for
/// which `accreted(i)` accreted (h < 0, as Phantom marks them), records
/// longer than 1 MiB + 3 bytes split into gfortran subrecords (as gfortran
/// splits those over 2 GiB), so that the ranks' ranges start inside MPI
/// blocks and subrecords.
fn phantom_dump(
    path: &Path,
    snap: &discdiag_analysis::Snapshot,
    blocks: &[usize],
    accreted: &dyn Fn(usize) -> bool,
) {
    use discdiag_analysis::io::phantom_write::{snapshot_dump, write_dump};
    let spec = snapshot_dump(snap, blocks, accreted, (1 << 20) + 3).unwrap();
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    write_dump(&spec, &mut out).unwrap();
}

/// The first binning slice of 2^18 particles: rank 0's range of 2.
const SLICE: usize = 1 << 18;

/// The synthetic discs of [`discs`] as Phantom dumps of three MPI blocks
/// (the ranks' ranges, two binning slices of 2^18, cut the second), every
/// 97th particle of the first and every 53rd of the second accreted (so
/// that the central accretion rate between them is not 0) past the first
/// slice: rank 1 holds them all, and rank 0's part is exactly one slice.
/// (Accreted particles in rank 0's range shift the binning slices of the
/// rest, which regroups the sums: the fitted H of `vertical` then moves by
/// 1e-11 relative, the round-off of the sums grown by the fit.)
fn phantom_discs(dir: &Path) -> [String; 2] {
    [(11, 1.0, 97), (12, 1.5, 53)].map(|(seed, t, every)| {
        let path = dir.join(format!("disc{seed}_00000"));
        let disc = discdiag_analysis::synthetic::disc(300_000, seed, t).unwrap();
        let accreted = |i: usize| i >= SLICE && i.is_multiple_of(every);
        phantom_dump(&path, &disc, &[100_000, 190_000, 10_000], &accreted);
        path.display().to_string()
    })
}

#[test]
fn the_diagnostics_of_a_split_phantom_dump_equal_one_process() {
    // Each rank seeks into every array of every MPI block to its range; the
    // accreted particles are summed over the ranks. The single process on
    // the same files is the truth, to the tolerances of the native tests.
    let tmp = tempfile::tempdir().unwrap();
    let [one, two] = phantom_discs(tmp.path());
    let (one, two) = (one.as_str(), two.as_str());
    let fixture = common::fixture("phantom/disc20k_00000");
    let real = fixture.to_str().unwrap();
    split_equals_single(
        tmp.path(),
        TOL,
        &[
            ("sigma", vec![one, "--centre", "com"]),
            ("sigma", vec![real, "--log"]),
            ("vertical", vec![one, "--R", "1.5"]),
            (
                "vertical",
                vec![one, "--all-R", "--bins", "5", "--centre", "com"],
            ),
            ("vr-map", vec![one, "--centre", "com"]),
            ("mach", vec![one]),
            ("mach", vec![real]),
            ("mdot", vec![one, "--log"]),
            ("mdot", vec![one, two, "--central"]),
            ("alpha-cont", vec![one, "--av", "mg83"]),
            ("fit-alpha", vec![one, two, "--R", "1", "--R", "2"]),
            ("alpha-rs", vec![one, two]),
            ("mach-fluct", vec![one, two, "--mean-field", "cell"]),
            ("anisotropy", vec![one, two, "--centre", "com"]),
        ],
    );
    split_equals_single(
        tmp.path(),
        1e-10,
        &[("spectrum", vec![one, "--R", "2", "--points", "256"])],
    );
    // The central rate differences the accreted masses, which each rank
    // counts only in its range: the reduced totals make it the whole's.
    let mdot = |o: &Path| -> f64 { json(o)["rates"][0]["mdot0"].as_f64().unwrap() };
    let got = mdot(&tmp.path().join("8-mdot-ranks.json"));
    let count = |every: usize| (SLICE..300_000).filter(|i| i.is_multiple_of(every)).count();
    let want = (count(53) - count(97)) as f64 * (0.01 / 300_000.0) / 0.5;
    assert!((got - want).abs() <= 1e-9 * want, "{got} against {want}");
}

#[test]
fn a_truncated_phantom_dump_stops_every_rank_with_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("disc_00000");
    let disc = discdiag_analysis::synthetic::disc(300_000, 3, 1.0).unwrap();
    phantom_dump(&path, &disc, &[200_000, 100_000], &|i| {
        i.is_multiple_of(997)
    });
    // Cut inside the second MPI block, past both ranks' ranges' starts.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 1000]).unwrap();
    let out = tmp.path().join("sigma.csv");
    let r = mpirun(
        2,
        &["sigma", path.to_str().unwrap(), "-o", out.to_str().unwrap()],
    );
    assert!(!r.status.success());
    let err = String::from_utf8_lossy(&r.stderr);
    let ours: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(ours.len(), 1, "{err}");
    assert!(ours[0].contains(path.to_str().unwrap()), "{err}");
    assert!(ours[0].contains("truncated"), "{err}");
    assert!(!out.exists(), "a partial table was left behind");
}

/// A scalar dataset `name` of `file`.
fn h5_scalar<T: hdf5::H5Type>(file: &hdf5::File, name: &str, v: T) {
    file.new_dataset::<T>()
        .create(name)
        .unwrap()
        .write_scalar(&v)
        .unwrap();
}

/// A dataset `name` of `file` of `shape` holding `v` (row-major).
fn h5_array<T: hdf5::H5Type>(file: &hdf5::File, name: &str, shape: &[usize], v: &[T]) {
    file.new_dataset::<T>()
        .shape(shape)
        .create(name)
        .unwrap()
        .write_raw(v)
        .unwrap();
}

/// The N x 3 rows of the columns `c` of `snap`, row-major, as `T`.
fn nx3<T>(snap: &discdiag_analysis::Snapshot, c: [&str; 3], to: fn(f64) -> T) -> Vec<T> {
    let [a, b, d] = c.map(|c| snap.f64s(c).unwrap());
    (0..snap.len())
        .flat_map(|i| [to(a[i]), to(b[i]), to(d[i])])
        .collect()
}

/// `snap` in the layout Phantom's `phantom2hdf5` writes (a `header` group
/// of one dataset per tag, `particles/{xyz, vxyz}` N x 3 f64, `h` float32,
/// `iorig` int64), written here through the hdf5 crate, not by discdiag:
/// the particles for which `accreted(i)` accreted (h < 0).
fn phantom_h5(path: &Path, snap: &discdiag_analysis::Snapshot, accreted: &dyn Fn(usize) -> bool) {
    let n = snap.len();
    let file = hdf5::File::create(path).unwrap();
    let eos = snap.meta.eos.unwrap();
    let mut npartoftype = vec![0i64; 8];
    npartoftype[0] = n as i64;
    let mut massoftype = vec![0.0; 8];
    massoftype[0] = snap.common_mass().unwrap();
    h5_array(&file, "header/npartoftype", &[8], &npartoftype);
    h5_array(&file, "header/massoftype", &[8], &massoftype);
    h5_scalar(&file, "header/iexternalforce", 1i32);
    h5_scalar(&file, "header/ieos", 3i32);
    h5_scalar(&file, "header/RK2", 1.5 * eos.cs0().powi(2));
    h5_scalar(&file, "header/qfacdisc", eos.q() / 2.0);
    h5_scalar(&file, "header/time", snap.meta.time);
    h5_scalar(&file, "header/hfact", 1.14);
    h5_scalar(&file, "header/alpha", 1.0);
    h5_array(
        &file,
        "particles/xyz",
        &[n, 3],
        &nx3(snap, ["x", "y", "z"], |v| v),
    );
    h5_array(
        &file,
        "particles/vxyz",
        &[n, 3],
        &nx3(snap, ["vx", "vy", "vz"], |v| v),
    );
    let h: Vec<f32> = snap
        .f64s("h")
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, &h)| if accreted(i) { -(h as f32) } else { h as f32 })
        .collect();
    h5_array(&file, "particles/h", &[n], &h);
    let iorig: Vec<i64> = (1..=n as i64).collect();
    h5_array(&file, "particles/iorig", &[n], &iorig);
}

/// `snap` as a GADGET (`swift` false) or SWIFT HDF5 snapshot of its gas,
/// written here through the hdf5 crate, not by discdiag, in the codes'
/// conventions: single-precision `PartType0` datasets; GADGET's mass in
/// `MassTable`, its `SmoothingLength` the kernel support 2h and its units
/// in `Parameters`; SWIFT's `Masses`, its `SmoothingLengths` 2h / gamma
/// (`HydroScheme/Kernel gamma`) and its `Units` group.
fn gadget_h5(path: &Path, snap: &discdiag_analysis::Snapshot, swift: bool) {
    const GAMMA: f64 = 1.825742;
    let n = snap.len();
    let m0 = snap.common_mass().unwrap();
    let file = hdf5::File::create(path).unwrap();
    let header = file.create_group("Header").unwrap();
    let attr = |g: &hdf5::Group, name: &str, v: &[f64]| {
        g.new_attr_builder().with_data(v).create(name).unwrap();
    };
    header
        .new_attr_builder()
        .with_data(&[n as u32, 0, 0, 0, 0, 0])
        .create("NumPart_ThisFile")
        .unwrap();
    attr(
        &header,
        "MassTable",
        &[if swift { 0.0 } else { m0 }, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    attr(&header, "Time", &[snap.meta.time]);
    let (udist, umass, utime) = (1.496e15, 1.9891e33, 5.022728790082334e9);
    let h = snap.f64s("h").unwrap();
    let f32s = |v: &[f64], k: f64| -> Vec<f32> { v.iter().map(|&x| (k * x) as f32).collect() };
    let gas = |name: &str| format!("PartType0/{name}");
    h5_array(
        &file,
        &gas("Coordinates"),
        &[n, 3],
        &nx3(snap, ["x", "y", "z"], |v| v as f32),
    );
    h5_array(
        &file,
        &gas("Velocities"),
        &[n, 3],
        &nx3(snap, ["vx", "vy", "vz"], |v| v as f32),
    );
    let ids: Vec<u32> = (1..=n as u32).collect();
    h5_array(&file, &gas("ParticleIDs"), &[n], &ids);
    if swift {
        let units = file.create_group("Units").unwrap();
        attr(&units, "Unit length in cgs (U_L)", &[udist]);
        attr(&units, "Unit mass in cgs (U_M)", &[umass]);
        attr(&units, "Unit time in cgs (U_t)", &[utime]);
        attr(
            &file.create_group("HydroScheme").unwrap(),
            "Kernel gamma",
            &[GAMMA],
        );
        h5_array(&file, &gas("Masses"), &[n], &vec![m0 as f32; n]);
        h5_array(&file, &gas("SmoothingLengths"), &[n], &f32s(h, 2.0 / GAMMA));
    } else {
        let p = file.create_group("Parameters").unwrap();
        attr(&p, "UnitLength_in_cm", &[udist]);
        attr(&p, "UnitMass_in_g", &[umass]);
        attr(&p, "UnitVelocity_in_cm_per_s", &[udist / utime]);
        h5_array(&file, &gas("SmoothingLength"), &[n], &f32s(h, 2.0));
    }
}

#[test]
fn the_diagnostics_of_split_phantom_hdf5_gadget_and_swift_files_equal_one_process() {
    // Each rank reads a hyperslab of its range of every dataset; the
    // accreted particles of the phantom2hdf5 files (past rank 0's slice,
    // see `phantom_discs`) are summed over the ranks. The single process
    // on the same files is the truth, to the tolerance of the native tests.
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let [one, two] = [(11, 1.0, 97), (12, 1.5, 53)].map(|(seed, t, every)| {
        let path = dir.join(format!("disc{seed}.h5"));
        let disc = discdiag_analysis::synthetic::disc(300_000, seed, t).unwrap();
        phantom_h5(&path, &disc, &|i| i >= SLICE && i.is_multiple_of(every));
        path.display().to_string()
    });
    let disc = discdiag_analysis::synthetic::disc(300_000, 13, 1.0).unwrap();
    let [gadget, swift] = [false, true].map(|swift| {
        let path = dir.join(format!("disc-{swift}.hdf5"));
        gadget_h5(&path, &disc, swift);
        path.display().to_string()
    });
    let fixture = common::fixture("phantom/disc20k_00000.h5");
    let real = fixture.to_str().unwrap();
    let (one, two, gadget, swift) = (one.as_str(), two.as_str(), gadget.as_str(), swift.as_str());
    split_equals_single(
        dir,
        TOL,
        &[
            ("sigma", vec![one, "--centre", "com"]),
            ("sigma", vec![real, "--log"]),
            ("vertical", vec![one, "--R", "1.5"]),
            ("mach", vec![one]),
            ("mdot", vec![one, two, "--central"]),
            ("sigma", vec![gadget, "--centre", "com"]),
            ("vr-map", vec![gadget]),
            ("sigma", vec![swift, "--log"]),
            ("vertical", vec![swift, "--all-R", "--bins", "5"]),
        ],
    );
    // The central rate differences the accreted masses, which each rank
    // counts only in its range: the reduced totals make it the whole's.
    let got = json(&dir.join("4-mdot-ranks.json"))["rates"][0]["mdot0"]
        .as_f64()
        .unwrap();
    let count = |every: usize| (SLICE..300_000).filter(|i| i.is_multiple_of(every)).count();
    let want = (count(53) - count(97)) as f64 * (0.01 / 300_000.0) / 0.5;
    assert!((got - want).abs() <= 1e-9 * want, "{got} against {want}");
}

#[test]
fn a_dump_whose_particles_were_all_accreted_reads_on_every_rank_as_alone() {
    // A single process keeps a dump whose particles were all accreted (its
    // header still holds the accreted mass); the ranks, which each hold
    // none of its particles, read it too.
    let tmp = tempfile::tempdir().unwrap();
    let n = 300_000;
    let path = |name: &str| tmp.path().join(name).display().to_string();
    let (one, all) = (path("one_00000"), path("all_00001"));
    let disc = discdiag_analysis::synthetic::disc(n, 11, 1.0).unwrap();
    phantom_dump(Path::new(&one), &disc, &[n], &|i| i.is_multiple_of(97));
    let disc = discdiag_analysis::synthetic::disc(n, 12, 1.5).unwrap();
    phantom_dump(Path::new(&all), &disc, &[200_000, 100_000], &|_| true);
    split_equals_single(
        tmp.path(),
        TOL,
        &[("mdot", vec![one.as_str(), all.as_str(), "--central"])],
    );
    // Every particle accreted between the two: the rate is exact.
    let got = json(&tmp.path().join("0-mdot-ranks.json"))["rates"][0]["mdot0"]
        .as_f64()
        .unwrap();
    let kept = (0..n).filter(|i| !i.is_multiple_of(97)).count();
    let want = kept as f64 * (0.01 / n as f64) / 0.5;
    assert!((got - want).abs() <= 1e-9 * want, "{got} against {want}");
    // A diagnostic of its (absent) disc fails alike, with one line.
    let single = discdiag(&["sigma", &all]);
    let ranks = mpirun(2, &["sigma", &all]);
    assert!(!single.status.success() && !ranks.status.success());
    let line = |o: &Output| -> Vec<String> {
        String::from_utf8_lossy(&o.stderr)
            .lines()
            .filter(|l| l.starts_with("error: "))
            .map(String::from)
            .collect()
    };
    assert_eq!(line(&ranks), line(&single));
}
