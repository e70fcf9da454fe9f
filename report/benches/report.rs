//! `discdiag report` on 20 snapshots of 1e6 particles (native HDF5 files of
//! the synthetic disc, [`discdiag_analysis::synthetic`], written once into
//! `target/bench-report/` and kept, so the binary can be timed on them too):
//! reading, every per-snapshot diagnostic, the time averages, D_T, the
//! global diagnostics of the last snapshot, every table and figure.

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use discdiag_analysis::io::{self, WriteOptions};
use discdiag_analysis::synthetic;
use discdiag_report::{Params, Quiet, report};

const N: usize = 1_000_000;
const SNAPSHOTS: usize = 20;

/// The snapshot files, written when missing.
fn series() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/bench-report/snaps");
    std::fs::create_dir_all(&dir).expect("bench directory");
    (0..SNAPSHOTS)
        .map(|k| {
            let path = dir.join(format!("snap_{k:05}.h5"));
            if !path.exists() {
                let snap = synthetic::disc(N, k as u64 + 1, 1.0 + k as f64).expect("disc");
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
    c.bench_function("report_20_snapshots_1e6", |b| {
        b.iter(|| report(&files, &out, &p, &Quiet).expect("report"))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
