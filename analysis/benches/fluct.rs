//! The ring power spectrum (App. A3) on a synthetic disc
//! ([`discdiag_analysis::synthetic`]) held in memory (built before
//! timing, as if just read): 1e6 particles, 1024 ring points at R = 2,
//! z = 0, every step from the particle selection and the Eq. A8 iteration
//! to the FFT of the three velocity components. And D_T (Eqs. 20-21) over
//! 100 snapshots of 1e5 particles, streamed through the tracker one at a
//! time (the snapshots share their columns, so reading is not timed). And
//! alpha_RS + Ma_f + the anisotropy vector on the 1e6-particle disc (one
//! mean-field pass, three reductions).

use criterion::{Criterion, criterion_group, criterion_main};
use discdiag_analysis::fluct::diffusion::{self, Tracker};
use discdiag_analysis::fluct::ring::RingParams;
use discdiag_analysis::fluct::{spectrum, turbulence};
use discdiag_analysis::{Snapshot, synthetic};

fn disc(n: usize) -> Snapshot {
    synthetic::disc(n, 5, 0.0).expect("a valid disc")
}

fn bench(c: &mut Criterion) {
    let snap = disc(1_000_000);
    let ring = RingParams {
        r: 2.0,
        z: 0.0,
        points: 1024,
        ..RingParams::default()
    };
    c.bench_function("spectrum_1e6_1024_points", |b| {
        b.iter(|| spectrum::snapshot_spectrum(&snap, &ring).expect("spectrum"))
    });
    let grid = turbulence::Params::default();
    c.bench_function("alpha_rs_mach_fluct_anisotropy_1e6", |b| {
        b.iter(|| {
            let fields = [turbulence::mean_field(&snap, &grid, None).expect("mean field")];
            (
                turbulence::alpha_rs(&fields).expect("alpha_RS"),
                turbulence::mach_fluct(&fields, turbulence::MachKind::Modulus).expect("Ma_f"),
                turbulence::anisotropy(&fields).expect("delta"),
            )
        })
    });
    let small = disc(100_000);
    let params = diffusion::Params::default();
    c.bench_function("diffusion_100_snapshots_1e5", |b| {
        b.iter(|| {
            let mut t = Tracker::new(&small, &params).expect("selection");
            for k in 1..100 {
                let mut s = small.clone();
                s.meta.time = k as f64;
                t.push(&s).expect("push");
            }
            t.finish().expect("D_T")
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench
}
criterion_main!(benches);
