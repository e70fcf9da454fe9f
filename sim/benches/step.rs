//! Throughput of the disc scene's steps.
//!
//! `disc_full_step`: one full SPH step with all particles active
//! ([`Simulation::refresh`]: tree order and build, density iteration
//! (Eq. 3), forces (Eq. 1)), in particle updates per second. `eta = 1.14`
//! is the paper's (about 50 neighbours); `eta = 1.2` gives Phantom's
//! default of about 58.
//!
//! `disc_block_steps`: the block time steps of the N = 2e4 reference disc
//! over `t = 1 -> 1.05` (about 20 steps with a few per cent to all of the
//! particles active), from a copy of the run at `t = 1`, as the run
//! `discdiag simulate --scene disc --n 20000` takes them.
//!
//! Run with `RAYON_NUM_THREADS=1` for the per-core figures.

use std::hint::black_box;

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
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

fn bench_block_steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("disc_block_steps");
    group.sample_size(10);
    let state = DiscParams {
        n: 20_000,
        ..DiscParams::default()
    }
    .build()
    .expect("disc scene");
    let mut sim = Simulation::new(state).expect("simulation");
    sim.refresh().expect("first step");
    sim.advance_to(1.0, |_| {}).expect("run to t = 1");
    let mut probe = sim.clone();
    let before = probe.updates();
    probe.advance_to(1.05, |_| {}).expect("probe");
    group.throughput(Throughput::Elements(probe.updates() - before));
    group.bench_function("n=20000,t=1..1.05", |b| {
        b.iter_batched(
            || sim.clone(),
            |mut s| {
                s.advance_to(1.05, |_| {}).expect("steps");
                black_box(s.state().time)
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, bench_step, bench_block_steps);
criterion_main!(benches);
