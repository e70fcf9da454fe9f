//! Reading and writing speed, against the cost of reading the same bytes
//! (`cat FILE > /dev/null` on a page-cached file).
//!
//! `cargo bench -p discdiag-analysis --bench io` runs N = 1e6; set
//! `DISCDIAG_BENCH_BIG=1` to add N = 1e7 (about 1 GB of columns).
//!
//! Groups `io_n{N}`: write and read of the native HDF5, Parquet and Arrow
//! files, `cat` of each, and `fresh`: the file read into new vectors of one
//! column's size (8 N bytes), the floor of a reader that makes new columns. Groups `phantom_n{N}`: reading a Phantom native
//! dump laid out like Phantom's full dumps, through `io::read` (parse and
//! build the snapshot) and through the parser alone, against `cat`. Each
//! read allocates its columns afresh, as the reads of a series do.
//! `cargo bench -p discdiag-analysis --bench io -- 'read|cat|fresh'` leaves
//! out the writes.

use std::hint::black_box;
use std::io::Read;
use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use discdiag_analysis::io::phantom_dump::{
    self, ArrayData, ByteOrder, DataType, HeaderEntry, HeaderValues,
};
use discdiag_analysis::io::phantom_write::{
    ArraySpec, BlockSpec, DumpSpec, GFORTRAN_MAX_SUBRECORD, write_dump,
};
use discdiag_analysis::io::{self, ReadOptions, WriteOptions};
use discdiag_analysis::{Columns, Meta, Snapshot};

/// A deterministic disc-like snapshot of `n` particles with velocities and
/// densities (10 f64 columns and the ids).
fn synthetic(n: usize) -> Snapshot {
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut c = Columns {
        id: Some((1..=n as u64).collect()),
        ..Columns::default()
    };
    let (mut vx, mut vy, mut vz) = (Vec::new(), Vec::new(), Vec::new());
    let mut rho = Vec::new();
    for _ in 0..n {
        let r = 0.2 + 3.8 * next();
        let phi = std::f64::consts::TAU * next();
        c.x.push(r * phi.cos());
        c.y.push(r * phi.sin());
        c.z.push(0.05 * r * (next() - 0.5));
        vx.push(-phi.sin() / r.sqrt());
        vy.push(phi.cos() / r.sqrt());
        vz.push(0.0);
        c.m.push(1e-8);
        c.h.push(0.01 + 0.1 * next());
        rho.push(next());
    }
    c.v = Some([vx, vy, vz]);
    c.rho = Some(rho);
    Snapshot::from_columns(c, Meta::default()).unwrap()
}

/// Reads a file in 1 MiB pieces into one buffer, as `cat > /dev/null` does.
fn cat(path: &Path, buf: &mut [u8]) -> usize {
    let mut f = std::fs::File::open(path).unwrap();
    let mut total = 0;
    loop {
        match f.read(buf).unwrap() {
            0 => return total,
            k => total += k,
        }
    }
}

/// Reads a file into new vectors of `piece` bytes each, as a reader that
/// makes fresh columns must at the least: the kernel copies the file into
/// memory it first has to fault in and zero, with no parsing and no check.
fn fresh(path: &Path, piece: usize) -> Vec<Vec<u8>> {
    let mut f = std::fs::File::open(path).unwrap();
    let mut out = Vec::new();
    loop {
        let mut v = Vec::with_capacity(piece);
        match (&mut f).take(piece as u64).read_to_end(&mut v).unwrap() {
            0 => return out,
            _ => out.push(v),
        }
    }
}

fn sizes() -> Vec<usize> {
    let mut n = vec![1_000_000];
    if std::env::var_os("DISCDIAG_BENCH_BIG").is_some() {
        n.push(10_000_000);
    }
    n
}

fn bench_formats(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let mut buf = vec![0u8; 1 << 20];
    for n in sizes() {
        let snap = synthetic(n);
        let mut g = c.benchmark_group(format!("io_n{n}"));
        g.sample_size(10);
        g.throughput(Throughput::Bytes(snap.column_bytes() as u64));
        for ext in ["h5", "parquet", "arrow"] {
            let path = dir.path().join(format!("s.{ext}"));
            io::write(&path, &snap, &WriteOptions::default()).unwrap();
            g.bench_function(BenchmarkId::new("write", ext), |b| {
                b.iter(|| io::write(&path, &snap, &WriteOptions::default()).unwrap())
            });
            g.bench_function(BenchmarkId::new("read", ext), |b| {
                b.iter(|| black_box(io::read(&path, &ReadOptions::default()).unwrap()))
            });
            g.bench_function(BenchmarkId::new("cat", ext), |b| {
                b.iter(|| black_box(cat(&path, &mut buf)))
            });
            g.bench_function(BenchmarkId::new("fresh", ext), |b| {
                b.iter(|| black_box(fresh(&path, 8 * n)))
            });
        }
        g.finish();
    }
}

/// The particles of `snap` as a Phantom full dump of a double-precision build:
/// the header tags the readers use (with Phantom's values for the reference
/// disc) and the gas block of Phantom's dumps, `iorig` (int8), `x y z vx vy
/// vz` (default real, 8 bytes) and `h alpha divv dt` (real4), with an empty
/// sink block.
fn phantom_spec(snap: &Snapshot) -> DumpSpec {
    use DataType::*;
    let n = snap.len();
    let int = |data_type, tag: &str, v: Vec<i64>| HeaderEntry {
        data_type,
        tag: tag.to_owned(),
        values: HeaderValues::Int(v),
    };
    let real = |data_type, tag: &str, v: Vec<f64>| HeaderEntry {
        data_type,
        tag: tag.to_owned(),
        values: HeaderValues::Real(v),
    };
    let ntot = n as i64;
    let mut npartoftype = vec![0; 8];
    npartoftype[0] = ntot;
    let mut massoftype = vec![0.0; 8];
    massoftype[0] = 0.01 / n as f64;
    let header = vec![
        int(DefaultInt, "nparttot", vec![ntot]),
        int(DefaultInt, "ntypes", vec![8]),
        int(DefaultInt, "npartoftype", npartoftype.clone()),
        int(DefaultInt, "nblocks", vec![1]),
        int(DefaultInt, "nptmass", vec![0]),
        int(Int4, "iexternalforce", vec![1]),
        int(Int4, "ieos", vec![3]),
        int(Int8, "nparttot", vec![ntot]),
        int(Int8, "ntypes", vec![8]),
        int(Int8, "npartoftype", npartoftype),
        real(DefaultReal, "gamma", vec![1.0]),
        real(DefaultReal, "RK2", vec![0.00375]),
        real(DefaultReal, "qfacdisc", vec![0.375]),
        real(DefaultReal, "time", vec![0.0]),
        real(DefaultReal, "hfact", vec![1.14]),
        real(DefaultReal, "alpha", vec![1.0]),
        real(DefaultReal, "massoftype", massoftype),
        real(Real8, "udist", vec![1.496e15]),
        real(Real8, "umass", vec![1.9891e33]),
        real(Real8, "utime", vec![5.022728790082334e9]),
    ];
    let f8 = |c: &str| ArrayData::F8(snap.f64s(c).unwrap().to_vec());
    let h: Vec<f32> = snap.f64s("h").unwrap().iter().map(|&h| h as f32).collect();
    let divv = snap.f64s("rho").unwrap().iter().map(|&r| (r - 0.5) as f32);
    let gas = vec![
        ArraySpec::new("iorig", Int8, ArrayData::I8((1..=ntot).collect())),
        ArraySpec::new("x", DefaultReal, f8("x")),
        ArraySpec::new("y", DefaultReal, f8("y")),
        ArraySpec::new("z", DefaultReal, f8("z")),
        ArraySpec::new("vx", DefaultReal, f8("vx")),
        ArraySpec::new("vy", DefaultReal, f8("vy")),
        ArraySpec::new("vz", DefaultReal, f8("vz")),
        ArraySpec::new("h", Real4, ArrayData::F4(h)),
        ArraySpec::new("alpha", Real4, ArrayData::F4(vec![1.0; n])),
        ArraySpec::new("divv", Real4, ArrayData::F4(divv.collect())),
        ArraySpec::new("dt", Real4, ArrayData::F4(vec![0.125; n])),
    ];
    DumpSpec {
        byte_order: ByteOrder::Little,
        real_bytes: 8,
        int_bytes: 4,
        version: 1,
        file_id: "FT:Phantom:2026.0.1: (hydro): discdiag bench".to_owned(),
        header,
        domains: vec![vec![BlockSpec { n, arrays: gas }, BlockSpec::default()]],
        max_subrecord: GFORTRAN_MAX_SUBRECORD,
    }
}

/// Reads a Phantom dump of N particles; the throughput is the file size.
fn bench_phantom(c: &mut Criterion) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("disc_00000");
    let mut buf = vec![0u8; 1 << 20];
    for n in sizes() {
        let mut file = std::fs::File::create(&path).unwrap();
        write_dump(&phantom_spec(&synthetic(n)), &mut file).unwrap();
        drop(file);
        let size = std::fs::metadata(&path).unwrap().len();
        let mut g = c.benchmark_group(format!("phantom_n{n}"));
        g.sample_size(10);
        g.throughput(Throughput::Bytes(size));
        g.bench_function("io_read", |b| {
            b.iter(|| black_box(io::read(&path, &ReadOptions::default()).unwrap()))
        });
        g.bench_function("read_dump", |b| {
            b.iter(|| black_box(phantom_dump::read_dump(&path, &|_, _| true).unwrap()))
        });
        g.bench_function("cat", |b| b.iter(|| black_box(cat(&path, &mut buf))));
        g.finish();
    }
}

criterion_group!(benches, bench_formats, bench_phantom);
criterion_main!(benches);
