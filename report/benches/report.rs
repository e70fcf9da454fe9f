//! `discdiag report` on 20 snapshots of 1e6 particles (native HDF5 files of
//! the synthetic disc, [`discdiag_analysis::synthetic`], written once into
//! `target/bench-report/` and kept, so the binary can be timed on them too):
//! reading, every per-snapshot diagnostic, the time averages, D_T, the
//! global diagnostics of the last snapshot, every table and figure.
//! `DISCDIAG_BENCH_BIG=1` makes it 4 snapshots of 1e7 particles instead
//! (`target/bench-report/snaps-1e7`, 3.0 GB; the MPI figures of
//! docs/scaling.md are measured on them).

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use discdiag_analysis::io::{self, WriteOptions};
use discdiag_analysis::synthetic;
use discdiag_report::{Params, Quiet, report};

/// Particles per snapshot, snapshots and the directory of the files:
/// 1e6 x 20 in `snaps`, or with `DISCDIAG_BENCH_BIG` 1e7 x 4 in
/// `snaps-1e7`.
fn size() -> (usize, usize, &'static str) {
    if std::env::var_os("DISCDIAG_BENCH_BIG").is_some() {
        (10_000_000, 4, "snaps-1e7")
    } else {
        (1_000_000, 20, "snaps")
    }
}

/// The snapshot files, written when missing.
fn series() -> Vec<PathBuf> {
    let (n, snapshots, name) = size();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../target/bench-report")
        .join(name);
    std::fs::create_dir_all(&dir).expect("bench directory");
    (0..snapshots)
        .map(|k| {
            let path = dir.join(format!("snap_{k:05}.h5"));
            if !path.exists() {
                let snap = synthetic::disc(n, k as u64 + 1, 1.0 + k as f64).expect("disc");
                io::write(&path, &snap, &WriteOptions::default()).expect("write");
            }
            path
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let files = series();
    let out = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/bench-report/report");
    let p = Params::default();
    let (n, snapshots, _) = size();
    c.bench_function(&format!("report_{snapshots}_snapshots_{n:.0e}"), |b| {
        b.iter(|| report(&files, &out, &p, &Quiet).expect("report"))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
