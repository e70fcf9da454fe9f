//! Reading and writing speed, against the cost of reading the same bytes
//! (`cat FILE > /dev/null` on a page-cached file).
//!
//! `cargo bench -p discdiag-analysis --bench io` runs N = 1e6; set
//! `DISCDIAG_BENCH_BIG=1` to add N = 1e7 (about 1 GB of columns).

use std::hint::black_box;
use std::io::Read;
use std::path::Path;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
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
        }
        g.finish();
    }
}

criterion_group!(benches, bench_formats);
criterion_main!(benches);
