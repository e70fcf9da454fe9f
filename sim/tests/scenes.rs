//! End-to-end runs of the scenes against independent truths: the exact
//! isothermal Riemann solution, conservation laws, and the equilibrium of
//! the initial disc.

use std::f64::consts::TAU;

use discdiag_sim::integrate::{SimError, Simulation};
use discdiag_sim::scene::disc::DiscParams;
use discdiag_sim::scene::sod::{SodParams, l1_density_error};
use discdiag_sim::state::{Particles, State, StateError, StepMode};
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};

fn relative(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    d / (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt()
}

fn angular_momentum(sim: &Simulation) -> [f64; 3] {
    sim.state().totals().angular_momentum
}

/// A small disc with one extra pair of particles at `r = 0.05`, inside the
/// accretion radius, plus a pair of coincident particles.
fn disc_with_extremes(n: usize, av: ArtificialViscosity, mode: StepMode) -> State {
    let mut params = DiscParams {
        n,
        viscosity: av,
        ..DiscParams::default()
    };
    params.timestep.mode = mode;
    let s = params.build().unwrap();
    let mut p = s.particles;
    let m = p.mass[0];
    let v = (1.0f64 / 0.05).sqrt();
    let n = p.len() as u64;
    let extra = [
        ([0.05, 0.0, 0.0], [0.0, v, 0.0]),
        ([-0.05, 0.0, 0.0], [0.0, -v, 0.0]),
        (p.pos[10], p.vel[10]),
    ];
    let mut columns = (
        p.id.clone(),
        p.pos.clone(),
        p.vel.clone(),
        p.mass.clone(),
        p.h.clone(),
    );
    for (k, (x, u)) in extra.into_iter().enumerate() {
        columns.0.push(n + k as u64);
        columns.1.push(x);
        columns.2.push(u);
        columns.3.push(m);
        columns.4.push(p.h[10]);
    }
    p = Particles::new(columns.0, columns.1, columns.2, columns.3, columns.4).unwrap();
    State::new(p, 0.0, s.params).unwrap()
}

#[test]
fn sod_l1_error_decreases_with_resolution() {
    // First-order convergence is expected at the shock; measured errors are
    // 0.051 (dx = 0.04) and 0.033 (dx = 0.02) at t = 0.15.
    let mut errors = Vec::new();
    for dx in [0.04, 0.02] {
        let p = SodParams {
            dx_left: dx,
            ..SodParams::default()
        };
        let mut sim = Simulation::new(p.build().unwrap()).unwrap();
        sim.advance_to(0.15, |_| {}).unwrap();
        // Away from the free ends of the tube, whose disturbances travel at c_s.
        errors.push(l1_density_error(sim.state(), &p.exact().unwrap(), -0.3, 0.4).unwrap());
    }
    assert!(errors[0] < 0.06, "L1(dx = 0.04) = {}", errors[0]);
    assert!(errors[1] < 0.04, "L1(dx = 0.02) = {}", errors[1]);
    assert!(errors[1] < 0.75 * errors[0], "no convergence: {errors:?}");
}

#[test]
fn global_steps_conserve_angular_momentum_with_accretion_to_round_off() {
    // Star gravity is central, pair forces are central and antisymmetric,
    // and leapfrog kicks and drifts each conserve r x v: with one global step
    // the total including accreted particles is conserved to round-off.
    let av = ArtificialViscosity::new(AvKind::Mg83, 1.0, 2.0).unwrap();
    let state = disc_with_extremes(600, av, StepMode::Global);
    let l0 = state.totals().angular_momentum;
    let m0 = state.totals().mass;
    let mut sim = Simulation::new(state).unwrap();
    sim.advance_to(0.1, |_| {}).unwrap();
    let s = sim.state();
    assert!(
        s.accreted.count >= 2,
        "the particles at r = 0.05 are accreted"
    );
    assert!(relative(angular_momentum(&sim), l0) < 1e-12);
    assert!((s.totals().mass - m0).abs() < 1e-15);
    assert_eq!(sim.record().m_accreted, s.accreted.mass);
}

#[test]
fn block_steps_conserve_angular_momentum_with_accretion_to_round_off() {
    // Each pair force acts on both members at the same time with the same
    // weight and the star's pull is central, so block steps conserve the
    // total including accreted particles as a global step does. Kicking
    // each particle with its own pair sum gives |dL|/L = 6.8e-5 for the
    // N = 2e4 disc by t = 2 with these (alpha, beta) = (1, 2), against
    // 1.3e-15 with this scheme, and 2.8e-5 for this case, against 1.4e-16.
    let av = ArtificialViscosity::new(AvKind::Mg83, 1.0, 2.0).unwrap();
    let state = disc_with_extremes(600, av, StepMode::Block);
    let l0 = state.totals().angular_momentum;
    let mut sim = Simulation::new(state).unwrap();
    sim.advance_to(0.25, |_| {}).unwrap();
    assert!(sim.state().accreted.count >= 2);
    let err = relative(angular_momentum(&sim), l0);
    assert!(err < 1e-12, "relative L error {err:e}");
    let r = sim.record();
    assert!(
        r.dt_max >= 8.0 * r.dt_min,
        "block steps in use: {} {}",
        r.dt_min,
        r.dt_max
    );
}

#[test]
fn stiff_viscosity_stays_finite_and_conservative() {
    for (kind, alpha, beta) in [(AvKind::Mg83, 5.0, 10.0), (AvKind::Mu96, 5.0, 0.0)] {
        let av = ArtificialViscosity::new(kind, alpha, beta).unwrap();
        let state = disc_with_extremes(500, av, StepMode::Global);
        let l0 = state.totals().angular_momentum;
        let mut sim = Simulation::new(state).unwrap();
        sim.advance_to(0.05, |_| {}).unwrap();
        let p = &sim.state().particles;
        assert!(
            p.pos
                .iter()
                .chain(&p.vel)
                .chain(&p.acc)
                .flatten()
                .all(|c| c.is_finite())
        );
        assert!(p.rho.iter().chain(&p.h).all(|c| c.is_finite() && *c > 0.0));
        assert!(
            relative(angular_momentum(&sim), l0) < 1e-12,
            "{kind} ({alpha}, {beta})"
        );
    }
}

#[test]
fn disc_starts_in_radial_and_vertical_equilibrium() {
    // The criterion: mean |v_R| and |v_z| near R = 1 stay a fraction
    // of c_s over one orbit there. Checked at every quarter orbit, because
    // epicyclic and vertical oscillations (kappa = Omega_z = Omega) are back
    // in phase after a full orbit. Measured maxima at N = 1000: 0.58 c_s and
    // 0.35 c_s (at t = pi/2). At this N, h is about 3H at R = 1, so the bound
    // is dominated by sampling noise and the unresolved vertical structure;
    // the resolved disc (N = 1e5, h = 0.8 H) stays below 0.18 c_s and
    // 0.16 c_s, with a mean signed v_R below 0.06 c_s and rms z/H in 1.0-1.13.
    let params = DiscParams {
        n: 1000,
        ..DiscParams::default()
    };
    let cs = params.cs0();
    let mut sim = Simulation::new(params.build().unwrap()).unwrap();
    for quarter in 1..=4 {
        sim.advance_to(quarter as f64 * TAU / 4.0, |_| {}).unwrap();
        let p = &sim.state().particles;
        let (mut vr, mut vz, mut count) = (0.0, 0.0, 0);
        for (x, v) in p.pos.iter().zip(&p.vel) {
            let r = x[0].hypot(x[1]);
            if (0.8..1.2).contains(&r) {
                vr += ((x[0] * v[0] + x[1] * v[1]) / r).abs();
                vz += v[2].abs();
                count += 1;
            }
        }
        let (vr, vz) = (vr / count as f64 / cs, vz / count as f64 / cs);
        assert!(count > 100);
        assert!(vr < 0.8, "t = {quarter}/4 orbit: <|v_R|> = {vr} c_s");
        assert!(vz < 0.4, "t = {quarter}/4 orbit: <|v_z|> = {vz} c_s");
    }
}

#[test]
fn restart_from_an_output_is_bit_identical() {
    let params = DiscParams {
        n: 400,
        ..DiscParams::default()
    };
    let mut a = Simulation::new(params.build().unwrap()).unwrap();
    a.advance_to(0.05, |_| {}).unwrap();
    // What the binary writes (id, x, v, m, h, time, accreted, parameters) is
    // enough to continue.
    let s = a.state();
    let p = &s.particles;
    let mut written = State::new(
        Particles::new(
            p.id.clone(),
            p.pos.clone(),
            p.vel.clone(),
            p.mass.clone(),
            p.h.clone(),
        )
        .unwrap(),
        s.time,
        s.params,
    )
    .unwrap();
    written.accreted = s.accreted;
    let mut b = Simulation::new(written).unwrap();
    a.advance_to(0.1, |_| {}).unwrap();
    b.advance_to(0.1, |_| {}).unwrap();
    assert_eq!(a.state(), b.state());
}

#[test]
fn bad_input_is_an_error_naming_the_particle() {
    let params = DiscParams {
        n: 100,
        ..DiscParams::default()
    };
    let mut s = params.build().unwrap();
    s.particles.vel[7][2] = f64::INFINITY;
    let id = s.particles.id[7];
    assert_eq!(
        Simulation::new(s).unwrap_err(),
        SimError::State(StateError::NonFinite { id, column: "vel" })
    );
    // A particle flung far from everything cannot find its density.
    let mut s = params.build().unwrap();
    s.particles.pos[3] = [1e40, 0.0, 0.0];
    let id = s.particles.id[3];
    let mut sim = Simulation::new(s).unwrap();
    match sim.advance_to(0.01, |_| {}) {
        Err(SimError::Density {
            id: bad, step: 0, ..
        }) => assert_eq!(bad, id),
        other => panic!("expected a density error, got {other:?}"),
    }
    let mut sim = Simulation::new(params.build().unwrap()).unwrap();
    assert!(matches!(
        sim.advance_to(0.0, |_| {}),
        Err(SimError::BadTarget { .. })
    ));
}
