//! End-to-end tests of the `discdiag` binary: `info`, `convert`, and the
//! one-line errors with exit code 2 on bad input.

mod common;

use common::{assert_clear_error, discdiag, fixture};

use std::path::Path;
use std::process::Output;

use discdiag_analysis::io::{self, WriteOptions};
use discdiag_analysis::{Columns, Meta, Snapshot};
use serde_json::Value;

fn json_of(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn info_json_of_the_phantom_fixture() {
    let path = fixture("phantom/disc20k_00000");
    let v = json_of(&discdiag(&["info", "--json", path.to_str().unwrap()]));
    assert_eq!(v["format"], "phantom");
    assert_eq!(v["n_gas"], 20000);
    assert_eq!(v["n_sink"], 0);
    assert_eq!(v["n_accreted"], 0);
    assert_eq!(v["time"], 0.0);
    assert_eq!(v["mass_accreted"], 0.0);
    assert_eq!(v["udist"], 1.496e15);
    assert_eq!(v["umass"], 1.9891e33);
    assert_eq!(v["utime"], 5.022728790082334e9);
    assert!((v["particle_mass"].as_f64().unwrap() - 5e-7).abs() < 1e-18);
    let truth: Value =
        serde_json::from_str(&std::fs::read_to_string(fixture("phantom/truth.json")).unwrap())
            .unwrap();
    assert_eq!(v["h_min"], truth["h_min"]);
    assert_eq!(v["h_max"], truth["h_max"]);
    let cols: Vec<&str> = v["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(
        cols,
        ["id", "x", "y", "z", "vx", "vy", "vz", "m", "h", "rho"]
    );
    assert!(v["file"].as_str().unwrap().ends_with("disc20k_00000"));
}

#[test]
fn info_of_several_files_is_an_array_and_formats_are_named() {
    let files = [
        ("phantom/disc20k_00000.h5", "phantom-hdf5"),
        ("gadget/disc2k_gadget.hdf5", "gadget"),
        ("swift/disc2k_swift.hdf5", "swift"),
        ("ascii/disc2k.txt", "ascii"),
        ("arrow/disc2k_pyarrow.parquet", "parquet"),
        ("arrow/disc2k_pyarrow.arrow", "arrow"),
    ];
    let paths: Vec<String> = files
        .iter()
        .map(|(f, _)| fixture(f).to_string_lossy().into_owned())
        .collect();
    let mut args = vec!["info", "--json"];
    args.extend(paths.iter().map(String::as_str));
    let v = json_of(&discdiag(&args));
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), files.len());
    for (entry, (_, format)) in arr.iter().zip(files) {
        assert_eq!(entry["format"], format);
    }
}

#[test]
fn convert_to_every_format_keeps_the_particles() {
    let dir = tempfile::tempdir().unwrap();
    let src = fixture("phantom/disc20k_00000");
    let src = src.to_str().unwrap();
    let base = json_of(&discdiag(&["info", "--json", src]));
    for ext in ["h5", "parquet", "arrow"] {
        let out = dir.path().join(format!("snap.{ext}"));
        let out = out.to_str().unwrap();
        let run = discdiag(&["convert", src, "-o", out]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let v = json_of(&discdiag(&["info", "--json", out]));
        for key in [
            "n_gas",
            "time",
            "columns",
            "particle_mass",
            "h_min",
            "h_max",
            "udist",
        ] {
            assert_eq!(v[key], base[key], "{ext}: {key}");
        }
    }
    let out = dir.path().join("few.parquet");
    let run = discdiag(&[
        "convert",
        src,
        "-o",
        out.to_str().unwrap(),
        "--columns",
        "id,vz",
    ]);
    assert!(run.status.success());
    let v = json_of(&discdiag(&["info", "--json", out.to_str().unwrap()]));
    assert_eq!(
        v["columns"],
        serde_json::json!(["id", "x", "y", "z", "vx", "vy", "vz", "m", "h"])
    );
    // A column the file lacks (the dump has no accelerations) and a deflate
    // level for a format without it are refused, writing nothing.
    let out = dir.path().join("none.parquet");
    let o = out.to_str().unwrap();
    let run = discdiag(&["convert", src, "-o", o, "--columns", "x,ax"]);
    assert_clear_error(&run, "has no column `ax`");
    let run = discdiag(&["convert", src, "-o", o, "--compress", "4"]);
    assert_clear_error(&run, "--compress 4: deflate applies to HDF5 output");
    assert!(!out.exists());
}

#[test]
fn bad_input_gives_one_line_exit_2_and_no_output_file() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        p.to_string_lossy().into_owned()
    };
    let dump = std::fs::read(fixture("phantom/disc20k_00000")).unwrap();
    let cases = [
        (write("truncated", &dump[..dump.len() / 2]), "truncated"),
        (
            write("garbage.bin", &[0u8, 159, 146, 150, 255, 0, 1, 2]),
            "unknown format",
        ),
        (
            write("nan.txt", b"x y z m h\n0 0 0 1 0.1\nnan 0 0 1 0.1\n"),
            "non-finite",
        ),
        (write("empty.txt", b""), "empty"),
        (
            dir.path().join("missing").to_string_lossy().into_owned(),
            "No such file",
        ),
    ];
    for (path, why) in &cases {
        let out = dir.path().join("out.h5");
        let run = discdiag(&["convert", path, "-o", out.to_str().unwrap()]);
        let err = assert_clear_error(&run, why);
        assert!(err.contains(path.as_str()), "{err}");
        assert!(!out.exists(), "{path}: left an output file");
        assert_clear_error(&discdiag(&["info", path]), why);
    }
    let run = discdiag(&[
        "convert",
        &fixture("ascii/disc2k.txt").to_string_lossy(),
        "-o",
        "x.csv",
    ]);
    assert_clear_error(&run, "extension");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        cases.len() - 1
    );
}

/// An interrupted `convert` leaves no temporary file: SIGTERM while the
/// output is being written (its `.NAME.tmp-PID` exists) removes it, and the
/// process ends by the signal, with no output.
#[test]
fn sigterm_during_convert_removes_the_temporary_file() {
    use std::os::unix::process::ExitStatusExt;
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("big.h5");
    let snap = discdiag_analysis::synthetic::disc(600_000, 1, 0.0).unwrap();
    discdiag_analysis::io::write(&input, &snap, &Default::default()).unwrap();
    let out = dir.path().join("out.h5");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_discdiag"))
        .args(["convert", input.to_str().unwrap(), "--compress", "9", "-o"])
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let tmp = dir.path().join(format!(".out.h5.tmp-{}", child.id()));
    let start = std::time::Instant::now();
    while !tmp.exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "convert ended before its write began"
        );
        assert!(start.elapsed().as_secs() < 60, "no temporary file appeared");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.signal(), Some(15), "{status:?}");
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, ["big.h5"], "left behind: {left:?}");
}

/// A stream's copy has no name while it is made: a read of an endless
/// FIFO killed mid-copy (SIGKILL, which no handler sees) leaves nothing in
/// the temporary directory, where `.discdiag-stream-PID-N` was left before.
#[test]
fn a_killed_read_of_a_stream_leaves_no_copy() {
    use std::io::Write;
    use std::sync::atomic::{AtomicUsize, Ordering};
    let dir = tempfile::tempdir().unwrap();
    let tmp = dir.path().join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    let fifo = dir.path().join("pipe");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.unwrap().success());
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_discdiag"))
        .arg("info")
        .arg(&fifo)
        .env("TMPDIR", &tmp)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let sent = std::sync::Arc::new(AtomicUsize::new(0));
    let writer = {
        let (fifo, sent) = (fifo.clone(), sent.clone());
        std::thread::spawn(move || {
            let mut f = std::fs::OpenOptions::new().write(true).open(fifo).unwrap();
            let block = vec![0u8; 1 << 20];
            while f.write_all(&block).is_ok() {
                sent.fetch_add(1, Ordering::Relaxed);
            }
        })
    };
    let start = std::time::Instant::now();
    while sent.load(Ordering::Relaxed) < 100 {
        assert!(child.try_wait().unwrap().is_none(), "the read ended");
        assert!(start.elapsed().as_secs() < 60, "the copy did not go on");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    // The copy is an open file in TMPDIR without a name.
    let fds = std::fs::read_dir(format!("/proc/{}/fd", child.id())).unwrap();
    let open: Vec<String> = fds
        .filter_map(|e| std::fs::read_link(e.unwrap().path()).ok())
        .map(|l| l.to_string_lossy().into_owned())
        .filter(|l| l.starts_with(tmp.to_str().unwrap()))
        .collect();
    assert!(
        open.len() == 1 && open[0].ends_with("(deleted)"),
        "{open:?}"
    );
    assert_eq!(std::fs::read_dir(&tmp).unwrap().count(), 0);
    child.kill().unwrap();
    child.wait().unwrap();
    writer.join().unwrap();
    let left: Vec<_> = std::fs::read_dir(&tmp).unwrap().collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// A reader gone before the output (`| head -0`, a pager quit early) ends
/// the command by SIGPIPE at its first print, as it ends any Unix tool,
/// without a panic. (The pipe is closed at once, while the command still
/// reads its snapshot; a pipe closed after some lines might find the rest
/// already in its buffer.)
#[test]
fn a_closed_stdout_ends_the_command_quietly() {
    use std::os::unix::process::ExitStatusExt;
    let snap = fixture("phantom/disc20k_00000");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_discdiag"))
        .args(["alpha-cont", snap.to_str().unwrap(), "--av", "mg83"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let done = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&done.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        done.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}",
        done.status
    );
}

#[test]
fn no_command_writes_over_one_of_its_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let at = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let (snap, link, hard) = (at("snap.parquet"), at("link.parquet"), at("hard.parquet"));
    std::fs::copy(fixture("arrow/disc2k_pyarrow.parquet"), &snap).unwrap();
    std::os::unix::fs::symlink(&snap, &link).unwrap();
    std::fs::hard_link(&snap, &hard).unwrap();
    // An ASCII snapshot named like a table, and a native one through a
    // link named like a figure (formats are sniffed from the bytes).
    let ascii = at("snap.csv");
    std::fs::copy(fixture("ascii/disc2k.txt"), &ascii).unwrap();
    let native = at("n.h5");
    assert!(
        discdiag(&["convert", &snap, "-o", &native])
            .status
            .success()
    );
    let png = at("n.png");
    std::os::unix::fs::symlink(&native, &png).unwrap();
    let inputs = [&snap, &ascii, &native];
    let before: Vec<Vec<u8>> = inputs.iter().map(|p| std::fs::read(p).unwrap()).collect();
    let other = fixture("arrow/disc2k_pyarrow.parquet");
    let other = other.to_str().unwrap();

    let refused = |args: &[&str]| {
        let err = assert_clear_error(&discdiag(args), "the output is the input");
        assert!(err.contains(args[args.len() - 1]), "{err}");
    };
    let one: [&[&str]; 8] = [
        &["sigma"],
        &["vertical"],
        &["vr-map"],
        &["mach"],
        &["fit-alpha"],
        &["alpha-cont"],
        &["reynolds"],
        &["profile", "--quantity", "vz"],
    ];
    let several: [&[&str]; 7] = [
        &["mdot", "--central"],
        &["alpha-rs"],
        &["mach-fluct"],
        &["anisotropy"],
        &["spectrum"],
        &["pdf"],
        &["diffusion"],
    ];
    for &cmd in one.iter().chain(&several) {
        for out in [&snap, &link, &hard] {
            refused(&[cmd, &[snap.as_str(), "-o", out]].concat());
        }
        refused(&[cmd, &[native.as_str(), "--plot", &png]].concat());
        refused(&[cmd, &[png.as_str(), "--plot", &png]].concat());
    }
    for cmd in several {
        // A later snapshot of the series is an input too.
        refused(&[cmd, &[other, snap.as_str(), "-o", &link]].concat());
    }
    for out in [&snap, &link, &hard] {
        refused(&["render", &snap, "-o", out]);
    }
    refused(&["render", &native, "-o", &png]);
    refused(&["sigma", &ascii, "-o", &ascii]);
    refused(&["convert", &native, "--columns", "x,y,z,m,h", "-o", &native]);
    refused(&["convert", &snap, "-o", &snap]);
    refused(&["convert", &link, "-o", &hard]);
    for (p, b) in inputs.iter().zip(&before) {
        assert!(std::fs::read(p).unwrap() == *b, "{p} was changed");
    }
}

#[test]
fn files_with_no_particles_are_refused_and_never_written() {
    let dir = tempfile::tempdir().unwrap();
    let empty = Snapshot::from_columns(Columns::default(), Meta::default()).unwrap();
    let native = dir.path().join("empty.h5");
    io::native::write(&native, &empty, &WriteOptions::default()).unwrap();
    let parquet = dir.path().join("empty.parquet");
    io::arrow::write_parquet(&parquet, &empty).unwrap();
    let arrow = dir.path().join("empty.arrow");
    io::arrow::write_ipc(&arrow, &empty).unwrap();
    let out = dir.path().join("out.h5");
    for f in [&native, &parquet, &arrow] {
        let f = f.to_str().unwrap();
        let err = assert_clear_error(&discdiag(&["info", f]), "holds no particles");
        assert!(err.contains(f), "{err}");
        assert_clear_error(
            &discdiag(&["convert", f, "-o", out.to_str().unwrap()]),
            "holds no particles",
        );
        assert!(!out.exists(), "{f}: converted to an empty file");
    }
    // A sod tube too coarse to hold a particle writes no empty snapshots.
    let run = dir.path().join("sod");
    for n in ["1", "10", "20"] {
        let r = discdiag(&[
            "simulate",
            "--scene",
            "sod",
            "--n",
            n,
            "-o",
            run.to_str().unwrap(),
        ]);
        let why = match n {
            "1" => "a run needs at least 2 particles, 1 given (--n)",
            _ => "no particles",
        };
        assert_clear_error(&r, why);
        assert!(!run.exists(), "--n {n}: wrote {}", run.display());
    }
}

#[test]
fn av_flags_are_one_set_refused_alike_before_any_work() {
    let snap = fixture("phantom/disc20k_00000");
    let s = snap.to_str().unwrap();
    let out = tempfile::tempdir().unwrap();
    let o = out.path().join("out");
    // --alpha and --beta replace the headers' viscosity only with a scheme.
    assert_clear_error(
        &discdiag(&["report", s, "-o", o.to_str().unwrap(), "--alpha", "1"]),
        "give --av mg83|mu96",
    );
    assert_clear_error(&discdiag(&["pdf", s, "--beta", "2"]), "give --av mg83|mu96");
    // One parser of the scheme's name for every command.
    for cmd in ["report", "pdf", "alpha-cont"] {
        let mut args = vec![cmd, s, "--av", "sph"];
        if cmd == "report" {
            args.extend(["-o", o.to_str().unwrap()]);
        }
        assert_clear_error(
            &discdiag(&args),
            "--av: unknown artificial viscosity \"sph\"",
        );
    }
    // Eqs. 7-8 have no beta.
    assert_clear_error(
        &discdiag(&["alpha-cont", s, "--av", "mg83", "--beta", "2"]),
        "--beta: alpha_cont (Eqs. 7-8) does not depend on beta",
    );
    assert!(!o.exists());
}

/// A flag value no measurement can have (a zero count, a negative radius,
/// a NaN or an out-of-range bound) stops the command with one line naming
/// it, before any output is written, rather than being replaced by another
/// value or passed through to a result.
#[test]
fn impossible_flag_values_are_refused_and_nothing_is_written() {
    let snap = fixture("phantom/disc20k_00000");
    let s = snap.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (csv, png) = (dir.path().join("o.csv"), dir.path().join("o.png"));
    let outs = ["-o", csv.to_str().unwrap(), "--plot", png.to_str().unwrap()];
    let cases: [(&[&str], &str); 14] = [
        (
            &["sigma", "--bins", "0"],
            "the number of bins must be at least 1",
        ),
        (
            &["mach", "--bins", "0"],
            "the number of bins must be at least 1",
        ),
        (
            &["profile", "--quantity", "vz", "--bins", "0"],
            "the number of bins must be at least 1",
        ),
        (
            &["sigma", "--rmin=-1"],
            "radial range from R = -1: a cylindrical radius is never negative",
        ),
        (
            &["mach", "--zmid-in-H", "NaN"],
            "|z| < NaN H needs a positive, finite half-height (--zmid-in-H)",
        ),
        (
            &["reynolds", "--zmid-in-H=-1"],
            "|z| < -1 H needs a positive, finite half-height",
        ),
        (
            &["fit-alpha", "--max-rel-err", "NaN"],
            "the bound NaN on the relative error of a meaningful fit must be a positive number (--max-rel-err)",
        ),
        (
            &["fit-alpha", "--min-chi2-p", "2"],
            "the bound 2 on the chi^2 p-value of a meaningful fit must be within [0, 1] (--min-chi2-p)",
        ),
        (
            &["pdf", "--b", "0"],
            "b = 0 of Eq. 26 (sigma_p^2 = ln(1 + b^2 Ma^2)) must be a positive number",
        ),
        (&["pdf", "--b", "NaN"], "b = NaN of Eq. 26"),
        (
            &["alpha-cont", "--av", "mg83", "--alpha=-1"],
            "alpha_cont: artificial viscosity: alpha = -1 is invalid (must be finite and non-negative) (--alpha)",
        ),
        (
            &["vr-map", "--min-n", "99999999"],
            "no R-z cell of the v_R map holds at least 99999999 particles (all 1200 left out): \
             use fewer cells or a lower minimum of particles per cell (--nr, --nz, --min-n)",
        ),
        // The panel's radius, when given, must be one its profile is fitted at.
        (
            &["sigma", "--panel-r", "NaN"],
            "--panel-r: annulus R = NaN ± 0.1: need 0 < dR < 2R",
        ),
        (
            &["sigma", "--panel-r", "100"],
            "--panel-r: no particles at R in [99.9000, 100.1000)",
        ),
    ];
    for (args, why) in cases {
        let run = discdiag(&[&args[..1], &[s], &args[1..], &outs].concat());
        assert_clear_error(&run, why);
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "{args:?} left {left:?}");
    }
    // A count the user gives is kept, not raised to the four-bin floor of
    // the default range.
    let run = discdiag(&["sigma", s, "--bins", "2", "-o", csv.to_str().unwrap()]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(common::csv(&csv).1.len(), 2);
}

/// A device never ends like a file: it is refused at once, not copied to a
/// temporary file until the disk (or a tmpfs' memory) is full.
#[test]
fn a_device_given_as_a_snapshot_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.h5");
    for dev in ["/dev/zero", "/dev/urandom"] {
        let start = std::time::Instant::now();
        let err = assert_clear_error(
            &discdiag(&["info", dev]),
            "is a device, not a snapshot file",
        );
        assert!(err.starts_with(&format!("error: {dev}: ")), "{err}");
        assert_clear_error(
            &discdiag(&["convert", dev, "-o", out.to_str().unwrap()]),
            "is a device",
        );
        assert!(
            start.elapsed().as_secs() < 20,
            "{dev}: took {:?}",
            start.elapsed()
        );
        assert!(!out.exists());
    }
}

/// A command with several outputs checks every one before writing any: an
/// output in a missing directory, or a figure in physical units of a
/// snapshot without units, fails with nothing written (not the table
/// first and then the error).
#[test]
fn an_output_that_cannot_be_written_stops_the_command_before_any_output() {
    let snap = fixture("phantom/disc20k_00000");
    let s = snap.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let at = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let (csv, png, missing) = (at("o.csv"), at("o.png"), at("missing/o.png"));
    let file = at("file");
    std::fs::write(&file, b"").unwrap();
    let under_file = format!("{file}/o.npy");
    let npy = at("missing/o.npy");
    let h5 = at("missing/o.h5");
    let parquet = fixture("arrow/disc2k_pyarrow.parquet");
    let cases: [(Vec<&str>, String); 5] = [
        (
            vec!["sigma", s, "-o", &csv, "--plot", &missing],
            format!("{missing}: no directory {} to write it in", at("missing")),
        ),
        (
            vec!["render", s, "--pixels", "8", "-o", &png, "-o", &npy],
            format!("{npy}: no directory {} to write it in", at("missing")),
        ),
        (
            vec!["render", s, "--pixels", "8", "-o", &png, "-o", &under_file],
            format!("{under_file}: {file} is not a directory"),
        ),
        (
            vec!["convert", s, "-o", &h5],
            format!("{h5}: no directory {} to write it in", at("missing")),
        ),
        (
            vec![
                "sigma",
                parquet.to_str().unwrap(),
                "-o",
                &csv,
                "--plot",
                &png,
                "--physical",
            ],
            "--physical: the snapshot records no units".into(),
        ),
    ];
    for (args, why) in &cases {
        assert_clear_error(&discdiag(args), why);
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, ["file"], "{args:?} left {left:?}");
    }
}

/// A series of two runs' snapshots (their headers record two run ids) is
/// refused by every command that combines snapshots, naming both files,
/// as `report` refuses it: D_T would follow particle ids across runs and
/// Mdot_0 difference their accreted masses. Snapshots of one run pass.
#[test]
fn a_series_of_two_runs_is_refused_by_every_series_command() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, run: &str, t: f64| {
        let mut snap = discdiag_analysis::synthetic::disc(3000, 5, t).unwrap();
        snap.meta.parameters.insert(Meta::RUN_ID.into(), run.into());
        let p = dir.path().join(name);
        io::write(&p, &snap, &WriteOptions::default()).unwrap();
        p.to_string_lossy().into_owned()
    };
    let (a1, a2, b2) = (
        write("a1.h5", "aaaa", 1.0),
        write("a2.h5", "aaaa", 2.0),
        write("b2.h5", "bbbb", 2.0),
    );
    let out = dir.path().join("o.csv");
    let o = out.to_str().unwrap();
    let series: [&[&str]; 9] = [
        &["mdot", "--central"],
        &["diffusion", "--R", "2"],
        &["fit-alpha"],
        &["alpha-rs"],
        &["mach-fluct"],
        &["anisotropy"],
        &["spectrum"],
        &["pdf"],
        &["report"],
    ];
    for cmd in series {
        let o = if cmd[0] == "report" {
            dir.path().join("rep").to_string_lossy().into_owned()
        } else {
            o.to_string()
        };
        let err = assert_clear_error(
            &discdiag(
                &[
                    &cmd[..1],
                    &[a1.as_str(), b2.as_str()],
                    &cmd[1..],
                    &["-o", &o],
                ]
                .concat(),
            ),
            &format!(
                "error: {b2}: from another run than {a1} (run id bbbb, not aaaa); give the snapshots of one run"
            ),
        );
        assert!(!Path::new(&o).exists(), "{cmd:?}: {err}");
    }
    let run = discdiag(&["mdot", "--central", &a1, &a2, "-o", o]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

/// An output whose name fits the file system (250 bytes and an extension)
/// is written: its temporary name, longer by a dot, a kind and a process
/// id, used to exceed the 255-byte limit and refuse it.
#[test]
fn an_output_with_a_name_near_the_limit_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let snap = fixture("phantom/disc20k_00000");
    let s = snap.to_str().unwrap();
    let name = "a".repeat(250);
    for (cmd, ext) in [("sigma", "csv"), ("convert", "h5")] {
        let out = dir.path().join(format!("{name}.{ext}"));
        let run = discdiag(&[cmd, s, "-o", out.to_str().unwrap()]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        assert!(out.exists());
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

#[test]
fn a_command_line_that_does_not_parse_is_one_error_line() {
    let snap = fixture("phantom/disc20k_00000");
    let s = snap.to_str().unwrap();
    assert_clear_error(
        &discdiag(&["sigma", s, "--bins=-1"]),
        "invalid value '-1' for '--bins <BINS>'",
    );
    assert_clear_error(
        &discdiag(&["vertical", s, "--cs0", "0.05"]),
        "the following required arguments were not provided: --q <Q> (see --help)",
    );
    assert_clear_error(
        &discdiag(&["simulate", "--bogus"]),
        "unexpected argument '--bogus' found",
    );
    assert_clear_error(&discdiag(&["sigma"]), "<SNAPSHOT>");
    // Help is still help.
    let help = discdiag(&["sigma", "--help"]);
    assert_eq!(help.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&help.stdout).lines().count() > 5);
}

#[test]
fn a_table_and_its_figure_are_written_together_or_not_at_all() {
    let snap = fixture("phantom/disc20k_00000");
    let dir = tempfile::tempdir().unwrap();
    let (table, fig) = (dir.path().join("s.csv"), dir.path().join("s.png"));
    std::fs::write(&table, "earlier").unwrap();
    // The figure's path is a directory: nothing is written, the earlier
    // table is kept, and nothing is left beside it.
    std::fs::create_dir(&fig).unwrap();
    let args = |t: &Path, f: &Path| {
        discdiag(&[
            "sigma",
            snap.to_str().unwrap(),
            "-o",
            t.to_str().unwrap(),
            "--plot",
            f.to_str().unwrap(),
        ])
    };
    assert_clear_error(
        &args(&table, &fig),
        "s.png: exists and is not a regular file",
    );
    assert_eq!(std::fs::read_to_string(&table).unwrap(), "earlier");
    let fresh = dir.path().join("new.csv");
    assert_clear_error(&args(&fresh, &fig), "s.png");
    assert!(!fresh.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    // A FIFO as the table is refused, not replaced by a file.
    let fifo = dir.path().join("f.csv");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let out = discdiag(&[
        "sigma",
        snap.to_str().unwrap(),
        "-o",
        fifo.to_str().unwrap(),
    ]);
    assert_clear_error(&out, "f.csv: exists and is not a regular file");
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
}
