//! Particle updates per second for one full SPH step of the disc scene
//! (all particles active): tree build, density iteration (Eq. 3) and forces
//! (Eq. 1). Run with `RAYON_NUM_THREADS=1` for the per-core figure.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use discdiag_sim::density::solve_particles;
use discdiag_sim::forces::{FluidParticle, hydro_forces};
use discdiag_sim::neighbours::KdTree;
use discdiag_sim::scene::disc::DiscParams;
use discdiag_sim::state::State;

/// A disc of `n` particles with converged smoothing lengths, sorted into
/// tree order as the integrator keeps it.
fn converged_disc(n: usize) -> State {
    let mut s = DiscParams {
        n,
        ..DiscParams::default()
    }
    .build()
    .expect("disc scene");
    let p = &mut s.particles;
    let tree = KdTree::build(&p.pos, &p.h, s.params.boundary).expect("tree");
    let order = tree.order().to_vec();
    let sorted = |v: &Vec<[f64; 3]>| order.iter().map(|&i| v[i]).collect::<Vec<_>>();
    p.pos = sorted(&p.pos);
    p.vel = sorted(&p.vel);
    p.h = order.iter().map(|&i| p.h[i]).collect();
    let tree = KdTree::build(&p.pos, &p.h, s.params.boundary).expect("tree");
    let all: Vec<usize> = (0..p.len()).collect();
    let sol =
        solve_particles(&tree, &p.pos, &p.mass, &p.h, &all, &s.params.density).expect("density");
    p.h = sol.iter().map(|x| x.h).collect();
    s
}

/// One full step: tree, density for all, forces for all.
fn full_step(s: &State, all: &[usize]) -> f64 {
    let p = &s.particles;
    let tree = KdTree::build(&p.pos, &p.h, s.params.boundary).expect("tree");
    let sol =
        solve_particles(&tree, &p.pos, &p.mass, &p.h, all, &s.params.density).expect("density");
    let h: Vec<f64> = sol.iter().map(|x| x.h).collect();
    let tree = KdTree::build(&p.pos, &h, s.params.boundary).expect("tree");
    let fluid: Vec<FluidParticle> = (0..p.len())
        .map(|i| {
            let c = s.params.eos.sound_speed(p.pos[i]);
            FluidParticle::new(
                p.pos[i],
                p.vel[i],
                p.mass[i],
                h[i],
                sol[i].rho,
                sol[i].omega,
                c,
            )
        })
        .collect();
    let f = hydro_forces(&tree, &fluid, &s.params.viscosity, all);
    f.iter().map(|x| x.acc[0]).sum()
}

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("disc_full_step");
    group.sample_size(10);
    for n in [10_000usize, 100_000] {
        let s = converged_disc(n);
        let all: Vec<usize> = (0..n).collect();
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("n={n}"), |b| {
            b.iter(|| black_box(full_step(&s, &all)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
