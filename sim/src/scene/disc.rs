//! The paper's reference disc (Sect. 2.2): `M_* = 1`, `M_disc = 0.01`,
//! `R_in = 0.2`, `R_out = 4`, `Sigma ∝ R^-p` with `p = 3/2` (Eq. 14),
//! `c_s ∝ R^(-q/2)` with `q = 3/4` (Eq. 12), `H_0 / R_0 = 0.05` (Eq. 13) and a
//! Gaussian vertical profile (Eq. 9).
//!
//! Every particle is drawn independently and reproducibly from the seed,
//! on its own circular orbit about the star, which is fixed at the origin,
//! so neither the centre of mass nor the momentum of the disc needs
//! correcting (shifting the disc by its sampled centre of mass, about
//! `R / sqrt(N)`, would put every particle off its orbit). Mirrored pairs
//! `(x, v)`, `(-x, -v)` are avoided on purpose: the inversion symmetry would
//! survive the evolution, so every snapshot would hold each state twice,
//! error bars from counts would come out about sqrt(2) too small, and the
//! odd azimuthal Fourier modes of every ring would vanish.
//!
//! The azimuthal velocity includes the pressure correction of a locally
//! isothermal power-law disc,
//! `v_phi^2 = v_K^2 - (p + q/2 + 3/2) c_s^2(R)`, which is the paper's
//! `v_K^2 [1 - (p + q/2 + 3/2)(H/R)^2]` with `H = c_s / Omega_K`; `v_K` is the
//! circular speed of the star softened over `epsilon h` of the particle
//! itself ([`Star::circular_speed2`](crate::forces::Star::circular_speed2),
//! Eq. 1), with the `h` the particle starts with, that of the analytic
//! density of Eq. 9. The integrator's first density solve changes `h` by
//! tens of per cent at most, and `v_K^2` depends on it only through
//! `(epsilon h / R)^2` (about 2e-5 in the mid-plane at `R_in` for
//! `N = 1e5`), so the disc starts in radial equilibrium with the pull it
//! feels. The same pull is Keplerian to that order in the mid-plane, which
//! is why the positions use the unsoftened `H = c_s / Omega_K` of Eq. 13.

use std::f64::consts::{PI, TAU};

use super::{SceneError, require};
use crate::density::DensityParams;
use crate::eos::{LocallyIsothermal, RadiusGeometry};
use crate::forces::{STAR_EPSILON, Star};
use crate::neighbours::PeriodicBox;
use crate::rng::Rng;
use crate::state::{Params, Particles, State, TimestepParams};
use crate::viscosity::ArtificialViscosity;

/// Parameters of the disc scene; `Default` gives the paper's reference disc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscParams {
    /// Number of particles.
    pub n: usize,
    /// Seed of the position sampling.
    pub seed: u64,
    /// Star mass `M_*` (1).
    pub star_mass: f64,
    /// Softening parameter `epsilon` of the star: the softening length is
    /// `epsilon h` ([`STAR_EPSILON`] = 0.1, Eq. 1).
    pub star_epsilon: f64,
    /// Disc mass `M_disc` (0.01).
    pub disc_mass: f64,
    /// Inner radius `R_in` (0.2).
    pub r_in: f64,
    /// Outer radius `R_out` (4).
    pub r_out: f64,
    /// Reference radius `R_0` (1).
    pub r0: f64,
    /// Surface-density exponent `p` (3/2, Eq. 14).
    pub p: f64,
    /// Temperature exponent `q` (3/4, Eq. 11).
    pub q: f64,
    /// Aspect ratio `H_0 / R_0` at `R_0` (0.05, Eq. 13).
    pub aspect_ratio: f64,
    /// Accretion radius (0.1).
    pub accretion_radius: f64,
    /// Radius below which `c_s` is held constant (0.1).
    pub cs_floor_radius: f64,
    /// Cylindrical (paper) or spherical radius in `c_s`.
    pub geometry: RadiusGeometry,
    /// Artificial viscosity (MG83, alpha = 1, beta = 2: the paper's standard).
    pub viscosity: ArtificialViscosity,
    /// Density iteration parameters.
    pub density: DensityParams,
    /// Time-step parameters.
    pub timestep: TimestepParams,
}

impl Default for DiscParams {
    fn default() -> Self {
        DiscParams {
            n: 100_000,
            seed: 1,
            star_mass: 1.0,
            star_epsilon: STAR_EPSILON,
            disc_mass: 0.01,
            r_in: 0.2,
            r_out: 4.0,
            r0: 1.0,
            p: 1.5,
            q: 0.75,
            aspect_ratio: 0.05,
            accretion_radius: 0.1,
            cs_floor_radius: 0.1,
            geometry: RadiusGeometry::Cylindrical,
            viscosity: ArtificialViscosity::Mg83 {
                alpha: 1.0,
                beta: 2.0,
            },
            density: DensityParams::default(),
            timestep: TimestepParams::default(),
        }
    }
}

impl DiscParams {
    /// `H_0 = (H_0/R_0) R_0`.
    pub fn h0(&self) -> f64 {
        self.aspect_ratio * self.r0
    }

    /// `c_s0 = H_0 sqrt(G M_*) / R_0^(3/2)` (Eq. 13).
    pub fn cs0(&self) -> f64 {
        self.h0() * self.star_mass.sqrt() / self.r0.powf(1.5)
    }

    /// `H(R) = H_0 (R / R_0)^((3 - q)/2)` (Eq. 13).
    pub fn scale_height(&self, r: f64) -> f64 {
        self.h0() * (r / self.r0).powf(0.5 * (3.0 - self.q))
    }

    /// `Sigma_0` such that `Sigma = Sigma_0 (R/R_0)^-p` (Eq. 14) holds
    /// `M_disc` between `R_in` and `R_out`.
    pub fn sigma0(&self) -> f64 {
        let k = 2.0 - self.p;
        let integral = if k.abs() < 1e-12 {
            (self.r_out / self.r_in).ln()
        } else {
            (self.r_out.powf(k) - self.r_in.powf(k)) / k
        };
        self.disc_mass / (2.0 * PI * self.r0.powf(self.p) * integral)
    }

    /// `Sigma(R)` of Eq. 14.
    pub fn surface_density(&self, r: f64) -> f64 {
        self.sigma0() * (r / self.r0).powf(-self.p)
    }

    /// `rho(R, z)` of Eq. 9, `Sigma / (sqrt(2 pi) H) exp(-z^2 / 2H^2)`.
    pub fn density(&self, r: f64, z: f64) -> f64 {
        let h = self.scale_height(r);
        self.surface_density(r) / ((2.0 * PI).sqrt() * h) * (-0.5 * z * z / (h * h)).exp()
    }

    /// The radius enclosing a fraction `u` of the disc mass (inverse of the
    /// cumulative mass of Eq. 14).
    pub fn radius_at_mass_fraction(&self, u: f64) -> f64 {
        let k = 2.0 - self.p;
        if k.abs() < 1e-12 {
            self.r_in * (self.r_out / self.r_in).powf(u)
        } else {
            let (a, b) = (self.r_in.powf(k), self.r_out.powf(k));
            (a + u * (b - a)).powf(1.0 / k)
        }
    }

    /// The star of the scene.
    pub fn star(&self) -> Result<Star, SceneError> {
        Ok(Star::new(self.star_mass, self.star_epsilon)?)
    }

    /// The equation of state of the scene (Eq. 12).
    pub fn eos(&self) -> Result<LocallyIsothermal, SceneError> {
        Ok(LocallyIsothermal::new(
            self.cs0(),
            self.q,
            self.r0,
            self.geometry,
            self.cs_floor_radius,
        )?)
    }

    /// `v_phi(R)` of a particle with smoothing length `h`, with the pressure
    /// correction (see the module docs), in the scene's equation of state
    /// `eos` and star `star` ([`DiscParams::eos`], [`DiscParams::star`]),
    /// which are built and checked once for all particles.
    pub fn azimuthal_velocity(
        &self,
        eos: &LocallyIsothermal,
        star: &Star,
        r: f64,
        h: f64,
    ) -> Result<f64, SceneError> {
        let cs = eos.sound_speed_at_radius(r);
        let v2 = star.circular_speed2(r, h) - (self.p + 0.5 * self.q + 1.5) * cs * cs;
        require("v_phi^2", v2, v2 >= 0.0, "pressure exceeds gravity")?;
        Ok(v2.sqrt())
    }

    fn check(&self) -> Result<(), SceneError> {
        require("n", self.n as f64, self.n >= 2, "must be at least 2")?;
        require(
            "disc_mass",
            self.disc_mass,
            self.disc_mass > 0.0,
            "must be positive",
        )?;
        require("r_in", self.r_in, self.r_in > 0.0, "must be positive")?;
        require(
            "r_out",
            self.r_out,
            self.r_out > self.r_in,
            "must exceed r_in",
        )?;
        require("r0", self.r0, self.r0 > 0.0, "must be positive")?;
        require("p", self.p, true, "must be finite")?;
        require("q", self.q, self.q >= 0.0, "must be non-negative")?;
        require(
            "aspect_ratio",
            self.aspect_ratio,
            self.aspect_ratio > 0.0,
            "must be positive",
        )?;
        require(
            "accretion_radius",
            self.accretion_radius,
            self.accretion_radius > 0.0,
            "must be positive",
        )
    }

    /// Samples the disc: `n` particles of mass `M_disc / n`.
    pub fn build(&self) -> Result<State, SceneError> {
        self.check()?;
        let eos = self.eos()?;
        let star = self.star()?;
        let mut rng = Rng::new(self.seed);
        let n = self.n;
        let m = self.disc_mass / n as f64;
        let (mut pos, mut vel, mut h) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for _ in 0..n {
            let r = self.radius_at_mass_fraction(rng.uniform());
            let phi = TAU * rng.uniform();
            let z = self.scale_height(r) * rng.normal();
            let hi = (self.density.eta * (m / self.density(r, z)).cbrt()).min(self.r_out);
            let vphi = self.azimuthal_velocity(&eos, &star, r, hi)?;
            let (s, c) = phi.sin_cos();
            pos.push([r * c, r * s, z]);
            vel.push([-vphi * s, vphi * c, 0.0]);
            h.push(hi);
        }
        let particles = Particles::new((0..n as u64).collect(), pos, vel, vec![m; n], h)?;
        let params = Params {
            eos,
            viscosity: ArtificialViscosity::new(
                self.viscosity.kind(),
                self.viscosity.alpha(),
                self.viscosity.beta(),
            )?,
            star: Some(star),
            accretion_radius: Some(self.accretion_radius),
            density: self.density,
            timestep: self.timestep,
            boundary: PeriodicBox::open(),
        };
        Ok(State::new(particles, 0.0, params)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sampling_follows_eq14_is_centred_and_not_mirrored() {
        let params = DiscParams {
            n: 4001,
            ..DiscParams::default()
        };
        let s = params.build().unwrap();
        let p = &s.particles;
        // Independent draws: the centre of mass is a mean of 4001 random
        // positions, within 4 standard errors of the origin (the rms radius
        // of Eq. 14's disc is below 2.3).
        let t = s.totals();
        let com: [f64; 3] =
            std::array::from_fn(|a| p.pos.iter().map(|x| x[a]).sum::<f64>() / p.len() as f64);
        assert!(
            com.iter()
                .all(|c| c.abs() < 4.0 * 2.3 / (p.len() as f64).sqrt()),
            "{com:?}"
        );
        assert!((t.mass - 0.01).abs() < 1e-15);
        // No particle has its mirror image in the disc.
        let key = |x: [f64; 3]| x.map(|a| (a * 1e9).round() as i64);
        let seen: std::collections::HashSet<_> = p.pos.iter().map(|&x| key(x)).collect();
        assert!(p.pos.iter().all(|&x| !seen.contains(&key(x.map(|a| -a)))));
        // Cumulative mass within R against the analytic Eq. 14 fraction:
        // Kolmogorov-Smirnov distance below 1.63/sqrt(n) (99% level).
        let mut radii: Vec<f64> = p.pos.iter().map(|x| x[0].hypot(x[1])).collect();
        radii.sort_by(f64::total_cmp);
        let k = 2.0 - params.p;
        let cdf = |r: f64| (r.powf(k) - 0.2f64.powf(k)) / (4f64.powf(k) - 0.2f64.powf(k));
        let ks = radii
            .iter()
            .enumerate()
            .map(|(i, &r)| (cdf(r) - (i as f64 + 0.5) / radii.len() as f64).abs())
            .fold(0.0, f64::max);
        assert!(ks < 1.63 / (radii.len() as f64).sqrt(), "KS distance {ks}");
        // Vertical dispersion z / H(R) is a unit normal.
        let var: f64 = p
            .pos
            .iter()
            .map(|x| (x[2] / params.scale_height(x[0].hypot(x[1]))).powi(2))
            .sum::<f64>()
            / p.len() as f64;
        assert!((var - 1.0).abs() < 0.05, "var(z/H) = {var}");
        // Same seed, same particles.
        assert_eq!(params.build().unwrap(), s);
    }

    #[test]
    fn inner_disc_starts_on_pressure_corrected_keplerian_orbits() {
        // Truth: v_phi^2 R / (G M) = 1 - (p + q/2 + 3/2) (H/R)^2 with
        // (H/R)^2 = 0.0025 R^(1/4) (Eq. 13 with q = 3/4), the unsoftened
        // star. A softening length of 0.1 code units would make it 28 % low
        // at R = 0.2; epsilon h leaves a few 1e-5 in the mid-plane.
        let params = DiscParams {
            n: 20_000,
            ..DiscParams::default()
        };
        let s = params.build().unwrap();
        let p = &s.particles;
        let (mut sum, mut count, mut worst) = (0.0, 0, 0.0f64);
        for (x, v) in p.pos.iter().zip(&p.vel) {
            let r = x[0].hypot(x[1]);
            if !(0.2..0.3).contains(&r) {
                continue;
            }
            let vphi = (x[0] * v[1] - x[1] * v[0]) / r;
            let ratio = vphi * vphi * r / (1.0 - 3.375 * 0.0025 * r.powf(0.25));
            sum += ratio;
            count += 1;
            if x[2].abs() < 2.0 * 0.05 * r.powf(1.125) {
                worst = worst.max((ratio - 1.0).abs());
            }
        }
        let mean = sum / count as f64;
        assert!(count > 1000, "{count} particles");
        assert!((mean - 1.0).abs() < 0.01, "mean ratio {mean}");
        assert!(worst < 0.01, "worst |z| < 2H ratio off by {worst}");
    }

    #[test]
    fn reference_values() {
        let d = DiscParams::default();
        assert!((d.cs0() - 0.05).abs() < 1e-15);
        assert!((d.scale_height(4.0) - 0.05 * 4f64.powf(1.125)).abs() < 1e-15);
        // Sigma integrates to M_disc (trapezoid in log R).
        let (a, b, m) = (0.2f64.ln(), 4f64.ln(), 20000);
        let mass: f64 = (0..=m)
            .map(|k| {
                let r = (a + (b - a) * k as f64 / m as f64).exp();
                let w = if k == 0 || k == m { 0.5 } else { 1.0 };
                w * 2.0 * PI * r * r * d.surface_density(r)
            })
            .sum::<f64>()
            * (b - a)
            / m as f64;
        assert!((mass - 0.01).abs() < 1e-8, "mass {mass}");
        // v_phi^2 is the softened circular speed minus 3.375 c_s^2.
        let v = d
            .azimuthal_velocity(&d.eos().unwrap(), &d.star().unwrap(), 2.0, 1.0)
            .unwrap();
        let cs2 = 0.0025 * 2f64.powf(-0.75);
        assert!((v * v - (4.0 / 4.01f64.powf(1.5) - 3.375 * cs2)).abs() < 1e-14);
        assert!(DiscParams { n: 1, ..d }.build().is_err());
        assert!(DiscParams { r_out: 0.1, ..d }.build().is_err());
    }
}
