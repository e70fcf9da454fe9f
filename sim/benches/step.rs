//! Particle updates per second for one full SPH step of the disc scene with
//! all particles active ([`Simulation::refresh`]: tree order and build,
//! density iteration (Eq. 3), forces (Eq. 1)). Run with
//! `RAYON_NUM_THREADS=1` for the per-core figure.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use discdiag_sim::Simulation;
use discdiag_sim::scene::disc::DiscParams;

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("disc_full_step");
    group.sample_size(10);
    for n in [10_000usize, 100_000] {
        let state = DiscParams {
            n,
            ..DiscParams::default()
        }
        .build()
        .expect("disc scene");
        let mut sim = Simulation::new(state).expect("simulation");
        // Converge h once so that every timed step starts from the previous h.
        sim.refresh().expect("first step");
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("n={n}"), |b| {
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
