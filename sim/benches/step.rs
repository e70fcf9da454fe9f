//! Particle updates per second for one full SPH step of the disc scene with
//! all particles active ([`Simulation::refresh`]: tree order and build,
//! density iteration (Eq. 3), forces (Eq. 1)). Run with
//! `RAYON_NUM_THREADS=1` for the per-core figure. `eta = 1.14` is the
//! paper's (about 50 neighbours); `eta = 1.2` gives Phantom's default of
//! about 58.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use discdiag_sim::Simulation;
use discdiag_sim::scene::disc::DiscParams;

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("disc_full_step");
    group.sample_size(10);
    for (n, eta) in [(10_000usize, 1.14), (100_000, 1.14), (100_000, 1.2)] {
        let mut params = DiscParams {
            n,
            ..DiscParams::default()
        };
        params.density.eta = eta;
        let state = params.build().expect("disc scene");
        let mut sim = Simulation::new(state).expect("simulation");
        // Converge h once so that every timed step starts from the previous h.
        sim.refresh().expect("first step");
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("n={n},eta={eta}"), |b| {
            b.iter(|| {
                sim.refresh().expect("step");
                black_box(sim.state().particles.acc[0])
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
