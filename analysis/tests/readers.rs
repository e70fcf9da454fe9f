//! Every reader against real files written by other codes (Phantom, and
//! h5py / numpy / pyarrow via `fixtures/make_fixtures.py`), with truth values
//! computed independently by numpy in `fixtures/phantom/truth.json`.

use std::path::{Path, PathBuf};

use discdiag_analysis::io::{self, ReadOptions, WriteOptions};
use discdiag_analysis::meta::{RadiusGeometry, SourceFormat};
use discdiag_analysis::{Columns, Error, Meta, Snapshot};
use serde_json::Value;

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fixtures")
        .join(rel)
}

fn truth() -> Value {
    let text = std::fs::read_to_string(fixture("phantom/truth.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn read(rel: &str) -> Snapshot {
    io::read(&fixture(rel), &ReadOptions::default()).unwrap()
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// Relative difference.
fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn phantom_dump_header_and_particles() {
    let s = read("phantom/disc20k_00000");
    let t = truth();
    let m = &s.meta;
    assert_eq!(m.source_format, SourceFormat::Phantom);
    assert_eq!(s.len(), 20000);
    assert_eq!(m.time, 0.0);
    assert_eq!(m.hfact, Some(1.14));
    assert_eq!(s.common_mass(), Some(num(&t["massoftype"])));
    assert!(rel(num(&t["massoftype"]), 5e-7) < 1e-12);
    let u = m.units.unwrap();
    assert_eq!(
        (u.udist, u.umass, u.utime),
        (1.496e15, 1.9891e33, 5.022728790082334e9)
    );
    let eos = m.eos.unwrap();
    assert!(rel(eos.cs0(), 0.05) < 1e-12, "cs0 {}", eos.cs0());
    assert_eq!(eos.q(), 0.75);
    assert_eq!(eos.geometry(), RadiusGeometry::Spherical);
    assert_eq!(m.m_star, Some(1.0));
    assert_eq!(m.accreted.count, 0);
    assert!(
        m.provenance.starts_with("FT:Phantom:2026.0.1"),
        "{}",
        m.provenance
    );
    let ids = s.ids().unwrap();
    assert!(ids.iter().copied().eq(1..=20000));
    for (end, i) in [("first", 0), ("last", 19999)] {
        for c in ["x", "y", "z", "vx", "h"] {
            assert_eq!(s.f64s(c).unwrap()[i], num(&t[end][c]), "{end} {c}");
        }
    }
}

#[test]
fn phantom_native_and_hdf5_are_identical() {
    let a = read("phantom/disc20k_00000");
    let b = read("phantom/disc20k_00000.h5");
    assert_eq!(b.meta.source_format, SourceFormat::PhantomHdf5);
    assert_eq!(a.column_names(), b.column_names());
    for c in ["x", "y", "z", "vx", "vy", "vz", "m", "h", "rho"] {
        assert_eq!(a.f64s(c).unwrap(), b.f64s(c).unwrap(), "column {c}");
    }
    assert_eq!(a.ids().unwrap(), b.ids().unwrap());
    let (ma, mb) = (&a.meta, &b.meta);
    assert_eq!(
        (ma.time, ma.units, ma.eos, ma.hfact, ma.m_star, &ma.av),
        (mb.time, mb.units, mb.eos, mb.hfact, mb.m_star, &mb.av)
    );
}

#[test]
fn sums_over_particles_match_numpy() {
    let t = truth();
    for file in ["phantom/disc20k_00000", "phantom/disc20k_00000.h5"] {
        let s = read(file);
        let (x, y) = (s.f64s("x").unwrap(), s.f64s("y").unwrap());
        let m = s.f64s("m").unwrap();
        let edges: Vec<f64> = t["annulus_edges"]
            .as_array()
            .unwrap()
            .iter()
            .map(num)
            .collect();
        for (k, w) in edges.windows(2).enumerate() {
            let mass: f64 = (0..s.len())
                .filter(|&i| {
                    let r = x[i].hypot(y[i]);
                    r >= w[0] && r < w[1]
                })
                .map(|i| m[i])
                .sum();
            let sigma = mass / (std::f64::consts::PI * (w[1] * w[1] - w[0] * w[0]));
            assert!(
                rel(mass, num(&t["annulus_mass"][k])) < 1e-12,
                "{file} annulus {k}"
            );
            assert!(
                rel(sigma, num(&t["annulus_sigma"][k])) < 1e-12,
                "{file} sigma {k}"
            );
        }
        let sum = |c: &str| s.f64s(c).unwrap().iter().sum::<f64>();
        assert!(rel(m.iter().sum(), num(&t["total_mass"])) < 1e-12);
        assert!((sum("x") - num(&t["sum_x"])).abs() < 1e-9);
        assert!(rel(sum("h"), num(&t["sum_h"])) < 1e-12);
        assert!(rel(sum("rho"), num(&t["sum_rho"])) < 1e-10);
        let (vx, vy) = (s.f64s("vx").unwrap(), s.f64s("vy").unwrap());
        let lz: f64 = (0..s.len())
            .map(|i| m[i] * (x[i] * vy[i] - y[i] * vx[i]))
            .sum();
        assert!(rel(lz, num(&t["lz"])) < 1e-10, "{file} lz {lz}");
    }
}

#[test]
fn gadget_and_swift_smoothing_lengths_become_cubic_spline_h() {
    let phantom = read("phantom/disc20k_00000");
    let h_true = &phantom.f64s("h").unwrap()[..2000];
    for (file, format) in [
        ("gadget/disc2k_gadget.hdf5", SourceFormat::Gadget),
        ("swift/disc2k_swift.hdf5", SourceFormat::Swift),
    ] {
        let s = read(file);
        assert_eq!(s.meta.source_format, format);
        assert_eq!(s.len(), 2000);
        assert_eq!(s.meta.time, 0.25);
        let h = s.f64s("h").unwrap();
        let worst = h
            .iter()
            .zip(h_true)
            .map(|(a, b)| rel(*a, *b))
            .fold(0.0, f64::max);
        // float32 storage (and float32 kernel gamma for SWIFT): ~1e-7.
        assert!(worst < 3e-7, "{file}: h differs by {worst}");
        assert!(s.meta.provenance.contains("h = "), "{}", s.meta.provenance);
        // Coordinates sit at the middle of the box (+5).
        let x = s.f64s("x").unwrap();
        assert!((x[0] - 5.0 - phantom.f64s("x").unwrap()[0]).abs() < 1e-6);
        assert_eq!(s.ids().unwrap()[1999], 2000);
        assert!(rel(s.common_mass().unwrap(), 5e-7) < 1e-6);
        // G in code units from the cgs units: 1 for Phantom's units.
        assert!(rel(s.meta.g, 1.0) < 1e-3, "G = {}", s.meta.g);
    }
}

#[test]
fn ascii_and_pyarrow_files() {
    let phantom = read("phantom/disc20k_00000");
    for file in [
        "ascii/disc2k.txt",
        "arrow/disc2k_pyarrow.parquet",
        "arrow/disc2k_pyarrow.arrow",
        // As pandas (Feather: lz4) and polars (Parquet: zstd) write them.
        "arrow/disc2k_lz4.feather",
        "arrow/disc2k_zstd.parquet",
        "arrow/disc2k_zstd.arrow",
    ] {
        let s = read(file);
        assert_eq!(s.len(), 2000, "{file}");
        assert_eq!(s.ids().unwrap()[0], 1);
        assert_eq!(
            s.f64s("x").unwrap(),
            &phantom.f64s("x").unwrap()[..2000],
            "{file}"
        );
        let h = s.f64s("h").unwrap();
        assert!(
            h.iter()
                .zip(phantom.f64s("h").unwrap())
                .all(|(a, b)| rel(*a, *b) < 1e-7)
        );
        assert!(rel(s.f64s("vy").unwrap()[7], phantom.f64s("vy").unwrap()[7]) < 1e-6);
        assert!(!s.column_names().contains(&"u".to_string()));
    }
}

#[test]
fn column_projection_reads_only_what_is_asked() {
    let opts = ReadOptions {
        columns: Some(vec!["vx".into()]),
        ..ReadOptions::default()
    };
    for file in [
        "phantom/disc20k_00000",
        "phantom/disc20k_00000.h5",
        "arrow/disc2k_pyarrow.parquet",
    ] {
        let s = io::read(&fixture(file), &opts).unwrap();
        assert_eq!(
            s.column_names(),
            ["x", "y", "z", "vx", "vy", "vz", "m", "h"],
            "{file}"
        );
    }
}

#[test]
fn every_output_format_round_trips_bit_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let src = read("phantom/disc20k_00000");
    for (name, compression) in [
        ("a.h5", None),
        ("b.h5", Some(4)),
        ("c.parquet", None),
        ("d.arrow", None),
    ] {
        let out = dir.path().join(name);
        io::write(&out, &src, &WriteOptions { compression }).unwrap();
        let back = io::read(&out, &ReadOptions::default()).unwrap();
        assert_eq!(back.column_names(), src.column_names(), "{name}");
        for c in ["x", "y", "z", "vx", "vy", "vz", "m", "h", "rho"] {
            assert_eq!(back.f64s(c).unwrap(), src.f64s(c).unwrap(), "{name} {c}");
        }
        assert_eq!(back.ids().unwrap(), src.ids().unwrap());
        assert_eq!(back.meta, src.meta, "{name}");
    }
}

#[test]
fn truncated_files_give_a_clear_error_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    for file in [
        "phantom/disc20k_00000",
        "phantom/disc20k_00000.h5",
        "gadget/disc2k_gadget.hdf5",
        "swift/disc2k_swift.hdf5",
        "arrow/disc2k_pyarrow.parquet",
        "arrow/disc2k_pyarrow.arrow",
    ] {
        let bytes = std::fs::read(fixture(file)).unwrap();
        let cut = dir.path().join("cut");
        let step = bytes.len() / 37 + 1;
        let offsets = (0..bytes.len())
            .step_by(step)
            .chain([bytes.len() - 1, 7, 100, 1000]);
        for at in offsets {
            std::fs::write(&cut, &bytes[..at]).unwrap();
            let r = std::panic::catch_unwind(|| io::read(&cut, &ReadOptions::default()));
            let r = r.unwrap_or_else(|_| panic!("{file} cut at {at} panicked"));
            let e: Error = match r {
                Ok(s) => panic!("{file} cut at {at} read {} particles", s.len()),
                Err(e) => e,
            };
            let msg = e.to_string();
            assert!(
                msg.contains("cut"),
                "{file} at {at}: message does not name the file: {msg}"
            );
            assert!(!msg.contains('\n'), "{file} at {at}: not one line: {msg}");
        }
    }
}

/// The fuzz target's seed corpus (truncations and byte flips of small
/// dumps, `fuzz/seeds/`) through the whole reader: none panics, every cut
/// one is an error, the whole dumps read.
#[test]
fn the_fuzz_seeds_never_make_the_phantom_reader_panic() {
    let seeds = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/seeds/phantom");
    let mut n = 0;
    for e in std::fs::read_dir(&seeds).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let opts = ReadOptions {
            format: Some(discdiag_analysis::meta::SourceFormat::Phantom),
            ..ReadOptions::default()
        };
        let r = std::panic::catch_unwind(|| io::read(&path, &opts))
            .unwrap_or_else(|_| panic!("{name} panicked"));
        if name.ends_with("-whole") {
            assert!(r.is_ok(), "{name}: {}", r.unwrap_err());
        } else if name.contains("-cut-") {
            assert!(r.is_err(), "{name} was accepted");
        }
        n += 1;
    }
    assert_eq!(n, 32);
}

#[test]
fn damaged_native_files_name_the_dataset() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.h5");
    io::write(&good, &read("ascii/disc2k.txt"), &WriteOptions::default()).unwrap();
    let damage = |name: &str, edit: &dyn Fn(&hdf5::Group)| {
        let path = dir.path().join(name);
        std::fs::copy(&good, &path).unwrap();
        let f = hdf5::File::open_rw(&path).unwrap();
        edit(&f.group("particles").unwrap());
        drop(f);
        io::read(&path, &ReadOptions::default())
            .unwrap_err()
            .to_string()
    };
    let short = damage("short.h5", &|g| {
        g.unlink("h").unwrap();
        g.new_dataset_builder()
            .with_data(&[0.1f64; 1999][..])
            .create("h")
            .unwrap();
    });
    assert!(
        short.contains("/particles/h") && short.contains("[1999]"),
        "{short}"
    );
    let missing = damage("missing.h5", &|g| g.unlink("m").unwrap());
    assert!(
        missing.contains("missing dataset `/particles/m`"),
        "{missing}"
    );
    let nan = damage("nan.h5", &|g| {
        let ds = g.dataset("z").unwrap();
        let mut z: Vec<f64> = ds.read_raw().unwrap();
        z[17] = f64::NAN;
        ds.write_raw(&z).unwrap();
    });
    assert!(nan.contains("column `z`: particle 17"), "{nan}");
    assert!(
        nan.starts_with(&dir.path().join("nan.h5").display().to_string()),
        "{nan}"
    );
    let zero_h = damage("zero_h.h5", &|g| {
        let ds = g.dataset("h").unwrap();
        let mut h: Vec<f64> = ds.read_raw().unwrap();
        h[3] = 0.0;
        ds.write_raw(&h).unwrap();
    });
    assert!(
        zero_h.contains("particle 3 has the non-positive smoothing length"),
        "{zero_h}"
    );
}

/// A snapshot of `n` particles whose every value is its own: x = i, h and m
/// positive, ids from 1, types alternating.
fn numbered(n: usize) -> Snapshot {
    let f = |scale: f64, offset: f64| (0..n).map(|i| offset + scale * i as f64).collect();
    let c = Columns {
        id: Some((1..=n as u64).collect()),
        x: f(1.0, 0.0),
        y: f(-0.5, 3.0),
        z: f(1e-3, -1.0),
        v: Some([f(0.25, 0.0), f(-0.25, 1.0), f(0.0, 0.0)]),
        m: vec![1e-6; n],
        h: f(1e-7, 0.01),
        rho: Some(f(2.0, 1.0)),
        itype: Some((0..n).map(|i| (i % 2) as i8 + 1).collect()),
        ..Columns::default()
    };
    Snapshot::from_columns(c, Meta::default()).unwrap()
}

/// Native files laid out as earlier versions wrote them (chunks of 65 536
/// values), contiguous, and deflated read back as the same values, over
/// more particles than one piece of a read holds.
#[test]
fn native_files_of_every_layout_read_the_same_values() {
    let dir = tempfile::tempdir().unwrap();
    let n = 300_001;
    let src = numbered(n);
    let good = dir.path().join("good.h5");
    io::write(&good, &src, &WriteOptions::default()).unwrap();
    let relayout = |name: &str, chunk: Option<usize>| {
        let path = dir.path().join(name);
        std::fs::copy(&good, &path).unwrap();
        let f = hdf5::File::open_rw(&path).unwrap();
        let g = f.group("particles").unwrap();
        for c in src.column_names() {
            let ds = g.dataset(&c).unwrap();
            let builder = g.new_dataset_builder();
            let copy = |b: hdf5::DatasetBuilder| {
                let b = match chunk {
                    Some(k) => b.chunk(k),
                    None => b,
                };
                match c.as_str() {
                    "id" => b.with_data(&ds.read_raw::<u64>().unwrap()).create("new"),
                    "itype" => b.with_data(&ds.read_raw::<i8>().unwrap()).create("new"),
                    _ => b.with_data(&ds.read_raw::<f64>().unwrap()).create("new"),
                }
            };
            copy(builder).unwrap();
            g.unlink(&c).unwrap();
            g.link_hard("new", &c).unwrap();
            g.unlink("new").unwrap();
        }
        drop(f);
        path
    };
    let deflated = dir.path().join("deflated.h5");
    io::write(
        &deflated,
        &src,
        &WriteOptions {
            compression: Some(1),
        },
    )
    .unwrap();
    for path in [
        good.clone(),
        relayout("chunks65536.h5", Some(65_536)),
        relayout("contiguous.h5", None),
        deflated,
    ] {
        let back = io::read(&path, &ReadOptions::default()).unwrap();
        assert_eq!(back.column_names(), src.column_names(), "{path:?}");
        for c in ["x", "y", "z", "vx", "vy", "vz", "m", "h", "rho"] {
            assert_eq!(back.f64s(c).unwrap(), src.f64s(c).unwrap(), "{path:?} {c}");
        }
        assert_eq!(back.ids().unwrap(), src.ids().unwrap(), "{path:?}");
        assert_eq!(
            back.batch().column_by_name("itype"),
            src.batch().column_by_name("itype")
        );
    }
}

/// The parts of a native file read as the processes of a split snapshot
/// read them join into the whole file, compressed or not.
#[test]
fn native_parts_join_into_the_whole() {
    let dir = tempfile::tempdir().unwrap();
    let n = 300_001;
    let src = numbered(n);
    for compression in [None, Some(1)] {
        let path = dir.path().join("parts.h5");
        io::write(&path, &src, &WriteOptions { compression }).unwrap();
        let mut x = Vec::new();
        let mut h = Vec::new();
        for part in 0..3 {
            let (snap, first, total) = io::read_part(
                &path,
                &ReadOptions::default(),
                SourceFormat::Native,
                part,
                3,
            )
            .unwrap()
            .unwrap();
            assert_eq!((first, total), (x.len(), n));
            x.extend_from_slice(snap.f64s("x").unwrap());
            h.extend_from_slice(snap.f64s("h").unwrap());
        }
        assert_eq!(x, src.f64s("x").unwrap(), "{compression:?}");
        assert_eq!(h, src.f64s("h").unwrap(), "{compression:?}");
    }
}

/// A bad value anywhere in a native file, also in a later piece of a
/// read, is named by its particle index in the file.
#[test]
fn a_bad_native_value_is_named_by_its_particle_wherever_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let n = 300_001;
    let src = numbered(n);
    for (column, particle, value, says) in [
        ("x", 0, f64::NAN, "non-finite value NaN"),
        ("vy", 131_071, f64::INFINITY, "non-finite value inf"),
        ("h", 131_072, -1.0, "non-positive smoothing length -1"),
        ("rho", 250_001, f64::NEG_INFINITY, "non-finite value -inf"),
        ("m", n - 1, 0.0, "non-positive mass 0"),
    ] {
        let path = dir.path().join(format!("{column}.h5"));
        io::write(&path, &src, &WriteOptions::default()).unwrap();
        {
            let f = hdf5::File::open_rw(&path).unwrap();
            let ds = f.group("particles").unwrap().dataset(column).unwrap();
            let mut v: Vec<f64> = ds.read_raw().unwrap();
            v[particle] = value;
            ds.write_raw(&v).unwrap();
        }
        let e = io::read(&path, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        let want = format!("column `{column}`: particle {particle} has the {says}");
        assert!(e.ends_with(&want), "{e}");
        assert!(e.starts_with(&path.display().to_string()), "{e}");
    }
}

#[test]
fn files_with_no_particles_are_refused_and_never_written() {
    let dir = tempfile::tempdir().unwrap();
    let empty = Snapshot::from_columns(Columns::default(), Meta::default()).unwrap();
    type Writer = fn(&Path, &Snapshot) -> discdiag_analysis::Result<()>;
    let formats: [(&str, Writer); 3] = [
        ("h5", |p, s| {
            io::native::write(p, s, &WriteOptions::default())
        }),
        ("parquet", io::arrow::write_parquet),
        ("arrow", io::arrow::write_ipc),
    ];
    for (ext, format_writer) in formats {
        // The format's own writer makes the file a foreign code could write.
        let path = dir.path().join(format!("empty.{ext}"));
        format_writer(&path, &empty).unwrap();
        let e = io::read(&path, &ReadOptions::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("{}: the file holds no particles", path.display())
        );
        let out = dir.path().join(format!("out.{ext}"));
        let e = io::write(&out, &empty, &WriteOptions::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{}: the snapshot holds no particles: nothing to write",
                out.display()
            )
        );
        assert!(!out.exists(), "{ext}: wrote an empty file");
    }
    // Every particle accreted: the header's accreted mass is still data.
    let mut meta = Meta::default();
    meta.accreted.count = 3;
    meta.accreted.mass = 3e-3;
    let accreted = Snapshot::from_columns(Columns::default(), meta).unwrap();
    let out = dir.path().join("accreted.h5");
    io::write(&out, &accreted, &WriteOptions::default()).unwrap();
    let back = io::read(&out, &ReadOptions::default()).unwrap();
    assert_eq!(
        (back.len(), back.meta.accreted),
        (0, accreted.meta.accreted)
    );
}
