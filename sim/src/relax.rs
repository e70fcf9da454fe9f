//! Relaxation of a disc to pressure equilibrium before a run starts.
//!
//! The paper measures its discs "after pressure equilibrium has been
//! reached" (Sect. 2.2): particles drawn from the analytic profile of
//! Eq. 9 start with SPH densities and pressure gradients that differ from
//! the analytic ones by the sampling noise, so they oscillate radially
//! (epicycles, at the frequency `kappa = Omega_K` of a Keplerian disc) and
//! vertically (breathing, at `Omega_z = Omega_K`) about their equilibrium.
//! Those motions are not turbulence, yet they enter every diagnostic of
//! the velocity fluctuations (Eqs. 18, 22, 23).
//!
//! The relaxation integrates the disc for a given time with a drag on the
//! meridional velocity, `dv_R/dt = -Omega_K(R) v_R` and
//! `dv_z/dt = -Omega_K(R) v_z` ([`damp_meridional`]): a friction that
//! removes the kinetic energy of the epicyclic and vertical oscillations
//! at the rate of their own frequency (one e-folding per radian of orbit,
//! an underdamped oscillator with damping ratio 1/2), while the rotation
//! `v_phi` that holds the disc against the star is untouched, so the
//! angular momentum about the axis, `m R v_phi`, is kept exactly. The
//! drag acts between integration intervals of [`INTERVALS_PER_ORBIT`] per
//! orbit at `R_0`, as the exact solution `v -> v exp(-Omega_K dt)` of the
//! drag over each interval. After the relaxation the clock is set back to
//! the start, so the run's `t = 0` is the relaxed disc.

use crate::integrate::{SimError, Simulation, StepInfo};
use crate::invalid::InvalidParameter;
use crate::state::State;

/// Integration intervals per orbit at `R_0` between two applications of
/// the drag.
pub const INTERVALS_PER_ORBIT: usize = 32;

/// The longest relaxation, in orbits at `R_0`: the drag e-folds the
/// meridional motions once per radian, so after a few orbits they are
/// gone, and a longer drag only spends time (and lets the inner edge
/// drain onto the star) before the run starts.
pub const MAX_ORBITS: f64 = 100.0;

/// The Keplerian orbital period `2 pi sqrt(R^3 / (G M))` at radius `r`
/// about a star of mass `m_star`.
pub fn orbital_period(m_star: f64, r: f64) -> f64 {
    std::f64::consts::TAU * (r * r * r / m_star).sqrt()
}

/// The drag on the meridional velocity over a time `dt`: `v_R` and `v_z`
/// of the particle at `x` multiplied by `exp(-Omega_K(R) dt)`, with
/// `Omega_K = sqrt(G M_* / R^3)` the Keplerian frequency at its
/// cylindrical radius `R` (the exact solution of `dv/dt = -Omega_K v` for
/// those components); `v_phi` is unchanged.
pub fn damp_meridional(x: [f64; 3], v: [f64; 3], m_star: f64, dt: f64) -> [f64; 3] {
    let r = x[0].hypot(x[1]);
    if r == 0.0 {
        return v;
    }
    let (cos, sin) = (x[0] / r, x[1] / r);
    let v_r = cos * v[0] + sin * v[1];
    let v_phi = cos * v[1] - sin * v[0];
    let f = (-(m_star / (r * r * r)).sqrt() * dt).exp();
    let v_r = f * v_r;
    [cos * v_r - sin * v_phi, sin * v_r + cos * v_phi, f * v[2]]
}

/// The state relaxed by integrating it for `orbits` orbital periods at
/// `R_0 = 1` with the drag of [`damp_meridional`] (module docs), its time
/// and accreted totals set back to those of `state`, so that the run
/// starts from the relaxed particles (those accreted while relaxing are
/// left out). `on_step` sees every step of the relaxation, at times from
/// `state.time` on. Refused for a state without a star, whose orbits the
/// drag is defined by.
pub fn relax(
    state: State,
    orbits: f64,
    mut on_step: impl FnMut(&StepInfo),
) -> Result<State, SimError> {
    InvalidParameter::require(
        "relaxation",
        "orbits",
        orbits,
        (0.0..=MAX_ORBITS).contains(&orbits),
        "must be within 0 .. 100 orbits",
    )
    .map_err(|e| SimError::State(e.into()))?;
    let Some(star) = state.params.star else {
        return Err(SimError::State(
            InvalidParameter {
                owner: "relaxation",
                name: "star mass",
                value: 0.0,
                reason: "the drag is set by the orbits about a star, and the run has none",
            }
            .into(),
        ));
    };
    let (t0, accreted) = (state.time, state.accreted);
    let intervals = (orbits * INTERVALS_PER_ORBIT as f64).ceil() as usize;
    let dt = orbits * orbital_period(star.mass(), 1.0) / intervals.max(1) as f64;
    let mut state = state;
    for k in 1..=intervals {
        let mut sim = Simulation::new(state)?;
        sim.advance_to(t0 + k as f64 * dt, &mut on_step)?;
        state = sim.into_state();
        let p = &mut state.particles;
        for (v, x) in p.vel.iter_mut().zip(&p.pos) {
            *v = damp_meridional(*x, *v, star.mass(), dt);
        }
    }
    state.time = t0;
    state.accreted = accreted;
    Ok(state)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_drag_decays_v_r_and_v_z_and_keeps_v_phi() {
        // At R = 4 (Omega_K = 1/8) over dt = 8: one e-folding.
        let x = [0.0, 4.0, 0.3];
        let v = [-0.5, 0.2, 0.1]; // v_phi = 0.5, v_R = 0.2, v_z = 0.1
        let d = damp_meridional(x, v, 1.0, 8.0);
        let e = (-1.0f64).exp();
        assert!((d[0] + 0.5).abs() < 1e-15);
        assert!((d[1] - 0.2 * e).abs() < 1e-15);
        assert!((d[2] - 0.1 * e).abs() < 1e-15);
        assert_eq!(damp_meridional([0.0, 0.0, 1.0], v, 1.0, 8.0), v);
    }

    #[test]
    fn the_period_is_keplers() {
        assert!((orbital_period(1.0, 1.0) - std::f64::consts::TAU).abs() < 1e-15);
        assert!((orbital_period(4.0, 4.0) - std::f64::consts::TAU * 4.0).abs() < 1e-14);
    }
}
