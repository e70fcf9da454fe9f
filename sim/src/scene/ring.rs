//! A narrow viscous ring at `R0 = 1` spreading under the Mu96 artificial
//! viscosity (Eq. 6), compared with the Green's-function solution of the
//! viscous disc equation for constant `nu` (Lynden-Bell & Pringle 1974;
//! Pringle 1981, eq. 2.13):
//!
//! ```text
//! Sigma(x, tau) = M / (pi R0^2) tau^-1 x^(-1/4) exp(-(1 + x^2)/tau) I_{1/4}(2x/tau),
//! x = R / R0,  tau = 12 nu t / R0^2.
//! ```
//!
//! The measured viscosity comes from maximum-likelihood fits of `tau` to the
//! particle radii at two times, `nu = R0^2 (tau_2 - tau_1) / (12 (t_2 - t_1))`,
//! to be compared with the continuum-limit prediction of the Mu96 viscosity
//! `nu_pred = alpha <h> c_s / 10` (Eq. 7 with `alpha_SS = nu / (c_s H)`);
//! see [`measure_viscosity`].

use std::f64::consts::{PI, TAU};

use super::{SceneError, require};
use crate::density::DensityParams;
use crate::eos::LocallyIsothermal;
use crate::forces::{STAR_EPSILON, Star};
use crate::neighbours::PeriodicBox;
use crate::numeric::{bessel_i_scaled, golden_section_max};
use crate::rng::Rng;
use crate::state::{Params, Particles, State, TimestepParams};
use crate::viscosity::{ArtificialViscosity, AvKind};

/// The Green's function `Sigma(R, tau)` of a ring of mass `mass` at `r0`
/// (module docs), evaluated without overflow as
/// `M/(pi R0^2) tau^-1 x^(-1/4) exp(-(1-x)^2/tau) [e^-z I_{1/4}(z)]`, `z = 2x/tau`.
pub fn green_surface_density(r: f64, tau: f64, mass: f64, r0: f64) -> f64 {
    let x = r / r0;
    if x <= 0.0 {
        return 0.0;
    }
    let z = 2.0 * x / tau;
    mass / (PI * r0 * r0) / tau
        * x.powf(-0.25)
        * (-(1.0 - x) * (1.0 - x) / tau).exp()
        * bessel_i_scaled(0.25, z)
}

/// Maximum-likelihood `tau` of the Green's function for the particle radii
/// `radii` (equal masses): maximises `sum ln(2 pi R Sigma(R, tau))`, by
/// golden-section search on `ln tau` in `[1e-6, 10]`.
pub fn fit_tau(radii: &[f64], r0: f64) -> Result<f64, SceneError> {
    require(
        "particles",
        radii.len() as f64,
        radii.len() >= 2,
        "need at least two",
    )?;
    require("r0", r0, r0 > 0.0, "must be positive")?;
    let log_likelihood = |ln_tau: f64| -> f64 {
        let tau = ln_tau.exp();
        radii
            .iter()
            .map(|&r| {
                (TAU * r * green_surface_density(r, tau, 1.0, r0))
                    .max(1e-300)
                    .ln()
            })
            .sum()
    };
    Ok(golden_section_max(log_likelihood, 1e-6f64.ln(), 10f64.ln(), 1e-7).exp())
}

/// `nu = R0^2 (tau_2 - tau_1) / (12 (t_2 - t_1))` from two fitted `tau`.
pub fn viscosity_from_taus(tau1: f64, t1: f64, tau2: f64, t2: f64, r0: f64) -> f64 {
    r0 * r0 * (tau2 - tau1) / (12.0 * (t2 - t1))
}

/// The continuum-limit viscosity of the artificial viscosity, `nu =
/// alpha_cont c_s H`: `alpha <h> c_s / 10` for Mu96 (Eq. 7) and
/// `alpha <h> c_s / 20` for MG83 (Eq. 8, the `alpha` term only).
pub fn predicted_viscosity(av: &ArtificialViscosity, mean_h: f64, cs: f64) -> f64 {
    av.kind().continuum_coefficient() * av.alpha() * mean_h * cs
}

/// The spreading of a ring between two states against the prediction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViscosityMeasurement {
    /// Fitted `tau` at the first state.
    pub tau1: f64,
    /// Fitted `tau` at the second state.
    pub tau2: f64,
    /// `nu` from the two fits ([`viscosity_from_taus`]).
    pub nu_measured: f64,
    /// `nu` predicted by [`predicted_viscosity`] with the mean `h` of both states.
    pub nu_predicted: f64,
    /// Mean smoothing length over both states.
    pub mean_h: f64,
}

/// Measures `nu` between two states of an isothermal ring run (the second
/// later), fitting the Green's function at each (ring radius `r0`).
pub fn measure_viscosity(
    a: &State,
    b: &State,
    r0: f64,
) -> Result<ViscosityMeasurement, SceneError> {
    require(
        "time",
        b.time,
        b.time > a.time,
        "second state must be later",
    )?;
    let tau1 = fit_tau(&radii(a), r0)?;
    let tau2 = fit_tau(&radii(b), r0)?;
    let mean = |s: &State| s.particles.h.iter().sum::<f64>() / s.particles.len() as f64;
    let mean_h = 0.5 * (mean(a) + mean(b));
    Ok(ViscosityMeasurement {
        tau1,
        tau2,
        nu_measured: viscosity_from_taus(tau1, a.time, tau2, b.time, r0),
        nu_predicted: predicted_viscosity(&b.params.viscosity, mean_h, b.params.eos.cs0()),
        mean_h,
    })
}

/// Parameters of the ring; `Default` gives a ring of width 0.05 at `R0 = 1`
/// with `c_s = 0.05` (so `H / R = 0.05`) and Mu96 `alpha = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingParams {
    /// Number of particles.
    pub n: usize,
    /// Seed of the sampling.
    pub seed: u64,
    /// Ring radius `R0`.
    pub r0: f64,
    /// Gaussian radial width of the initial ring.
    pub width: f64,
    /// Ring mass.
    pub mass: f64,
    /// Uniform isothermal sound speed.
    pub cs: f64,
    /// Star mass.
    pub star_mass: f64,
    /// Softening parameter `epsilon` of the star: the softening length is
    /// `epsilon h` ([`STAR_EPSILON`] = 0.1, Eq. 1).
    pub star_epsilon: f64,
    /// Accretion radius.
    pub accretion_radius: f64,
    /// Mu96 `alpha`.
    pub alpha: f64,
    /// Density iteration parameters.
    pub density: DensityParams,
    /// Time-step parameters.
    pub timestep: TimestepParams,
}

impl Default for RingParams {
    fn default() -> Self {
        RingParams {
            n: 20_000,
            seed: 1,
            r0: 1.0,
            width: 0.05,
            mass: 1e-3,
            cs: 0.05,
            star_mass: 1.0,
            star_epsilon: STAR_EPSILON,
            accretion_radius: 0.1,
            alpha: 1.0,
            density: DensityParams::default(),
            timestep: TimestepParams::default(),
        }
    }
}

impl RingParams {
    /// The Green's function `tau` whose small-`tau` Gaussian limit,
    /// `exp(-(R - R0)^2 / (tau R0^2))`, has the ring's width: `2 (w / R0)^2`.
    pub fn initial_tau(&self) -> f64 {
        2.0 * (self.width / self.r0).powi(2)
    }

    /// Samples the ring: Gaussian in `R` (width `width`) and in `z` (scale
    /// height `c_s / Omega`), with `v_phi^2 = v_c^2 + R (1/rho) dP/dR =
    /// v_c^2 - c_s^2 R (R - R0) / w^2` for radial balance, `v_c` the star's
    /// circular speed softened over `epsilon h` (Eq. 1). Every particle is
    /// drawn independently, as in the disc scene
    /// ([`crate::scene::disc`]): mirrored pairs would hold every state
    /// twice and make error bars from counts sqrt(2) too small. The star
    /// is fixed at the origin, so the sampled momentum needs no correcting.
    pub fn build(&self) -> Result<State, SceneError> {
        require("n", self.n as f64, self.n >= 2, "must be at least 2")?;
        require("r0", self.r0, self.r0 > 0.0, "must be positive")?;
        require(
            "width",
            self.width,
            self.width > 0.0 && self.width < 0.5 * self.r0,
            "must be in (0, r0/2)",
        )?;
        require("mass", self.mass, self.mass > 0.0, "must be positive")?;
        let star = Star::new(self.star_mass, self.star_epsilon)?;
        let eos = LocallyIsothermal::isothermal(self.cs)?;
        let mut rng = Rng::new(self.seed);
        let m = self.mass / self.n as f64;
        let n = self.n;
        let (mut pos, mut vel, mut h) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        let w = self.width;
        while pos.len() < n {
            let r = self.r0 + w * rng.normal();
            if r <= self.accretion_radius {
                continue;
            }
            // Keplerian: the softening over epsilon h changes the pull by
            // (epsilon h / R)^2, below 1e-4 here.
            let omega = (star.mass() / (r * r * r)).sqrt();
            let z = self.cs / omega * rng.normal();
            let rho = self.mass / (TAU * self.r0 * w * TAU * self.cs / omega);
            let hg = self.density.eta * (m / rho).cbrt();
            let v2 = star.circular_speed2(r, hg) - self.cs * self.cs * r * (r - self.r0) / (w * w);
            require("v_phi^2", v2, v2 >= 0.0, "pressure exceeds gravity")?;
            let (s, c) = (TAU * rng.uniform()).sin_cos();
            pos.push([r * c, r * s, z]);
            vel.push([-v2.sqrt() * s, v2.sqrt() * c, 0.0]);
            h.push(hg);
        }
        let particles = Particles::new((0..n as u64).collect(), pos, vel, vec![m; n], h)?;
        let params = Params {
            eos,
            viscosity: ArtificialViscosity::new(AvKind::Mu96, self.alpha, 0.0)?,
            star: Some(star),
            accretion_radius: Some(self.accretion_radius),
            density: self.density,
            timestep: self.timestep,
            boundary: PeriodicBox::open(),
        };
        Ok(State::new(particles, 0.0, params)?)
    }
}

/// Cylindrical radii of the particles of a state.
pub fn radii(state: &State) -> Vec<f64> {
    state
        .particles
        .pos
        .iter()
        .map(|x| x[0].hypot(x[1]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn green_function_holds_the_ring_mass_and_spreads() {
        for tau in [0.005, 0.02, 0.1] {
            // Mass within R < 4 by the trapezoid rule: 1 up to what has
            // drained into the centre (2e-6 at tau = 0.1).
            let n = 40_000;
            let dr = 4.0 / n as f64;
            let mass: f64 = (1..n)
                .map(|k| {
                    let r = k as f64 * dr;
                    TAU * r * green_surface_density(r, tau, 1.0, 1.0)
                })
                .sum::<f64>()
                * dr;
            assert!((mass - 1.0).abs() < 1e-5, "tau = {tau}: mass {mass}");
        }
        // Small tau: a Gaussian in R of variance tau/2 around R0.
        let tau = 1e-4;
        let peak = green_surface_density(1.0, tau, 1.0, 1.0);
        let off = green_surface_density(1.0 + (0.5 * tau).sqrt(), tau, 1.0, 1.0);
        assert!((off / peak - (-0.5f64).exp()).abs() < 0.01);
    }

    #[test]
    fn fit_recovers_tau_from_samples_of_the_green_function() {
        let tau = 0.02;
        // Inverse-CDF sampling on a fine grid.
        let n = 20_000;
        let dr = 3.0 / n as f64;
        let mut cdf = vec![0.0];
        for k in 1..=n {
            let r = k as f64 * dr;
            let last = *cdf.last().unwrap_or(&0.0);
            cdf.push(last + TAU * r * green_surface_density(r, tau, 1.0, 1.0) * dr);
        }
        let total = cdf[n];
        let mut rng = Rng::new(4);
        let radii: Vec<f64> = (0..4000)
            .map(|_| {
                let u = rng.uniform() * total;
                cdf.partition_point(|&c| c < u) as f64 * dr
            })
            .collect();
        let fitted = fit_tau(&radii, 1.0).unwrap();
        // Standard error of the ML estimate ~ tau sqrt(2/N) ~ 2 %.
        assert!((fitted / tau - 1.0).abs() < 0.06, "fitted {fitted}");
        assert!(fit_tau(&[1.0], 1.0).is_err());
    }

    #[test]
    fn ring_scene_is_narrow_and_balanced() {
        let p = RingParams {
            n: 2000,
            ..RingParams::default()
        };
        let s = p.build().unwrap();
        // Independent draws on orbits of random phase: each in-plane
        // component of the total momentum is a sum of n terms of mean zero,
        // within 4 standard deviations, sqrt(sum (m v)^2 / 2), of zero;
        // v_z = 0, so the vertical one is zero.
        let momentum = s.totals().momentum;
        let m = &s.particles.mass;
        let sd = (s
            .particles
            .vel
            .iter()
            .zip(m)
            .map(|(v, m)| m * m * (v[0] * v[0] + v[1] * v[1]))
            .sum::<f64>()
            / 2.0)
            .sqrt();
        assert!(
            momentum[..2].iter().all(|c| c.abs() < 4.0 * sd),
            "{momentum:?} against {sd}"
        );
        assert_eq!(momentum[2], 0.0);
        // No particle has its mirror image in the ring.
        let key = |x: [f64; 3]| x.map(|a| (a * 1e9).round() as i64);
        let seen: std::collections::HashSet<_> = s.particles.pos.iter().map(|&x| key(x)).collect();
        assert!(
            s.particles
                .pos
                .iter()
                .all(|&x| !seen.contains(&key(x.map(|a| -a))))
        );
        assert_eq!(RingParams { n: 3, ..p }.build().unwrap().particles.len(), 3);
        let fitted = fit_tau(&radii(&s), p.r0).unwrap();
        assert!(
            (fitted / p.initial_tau() - 1.0).abs() < 0.15,
            "tau0 {fitted}"
        );
        assert_eq!(s.params.viscosity.kind(), AvKind::Mu96);
        let av = s.params.viscosity;
        assert!((predicted_viscosity(&av, 0.05, 0.05) - 2.5e-4).abs() < 1e-18);
        let mg = ArtificialViscosity::new(AvKind::Mg83, 1.0, 2.0).unwrap();
        assert!((predicted_viscosity(&mg, 0.05, 0.05) - 1.25e-4).abs() < 1e-18);
        // Two copies of the ring at different times: no spreading measured.
        let later = State {
            time: 1.0,
            ..s.clone()
        };
        let m = measure_viscosity(&s, &later, p.r0).unwrap();
        assert_eq!(m.nu_measured, 0.0);
        assert!(measure_viscosity(&later, &s, p.r0).is_err());
        assert!((viscosity_from_taus(0.01, 1.0, 0.022, 2.0, 1.0) - 1e-3).abs() < 1e-15);
    }
}
