//! A 3D isothermal shock tube: gas at rest with `rho_L = 1` for `x < 0` and
//! `rho_R = 0.125` for `x > 0`, isothermal sound speed `c_s = 1`, periodic in
//! `y` and `z`, with the exact solution of the isothermal Riemann problem
//! (a rarefaction to the left, a shock to the right:
//! `rho* = 0.34578`, `u* = 1.06195`, shock speed `1.66320`).
//!
//! Both sides are lattices of equal-mass particles (see [`SodParams`]).

use super::{SceneError, require};
use crate::density::DensityParams;
use crate::eos::LocallyIsothermal;
use crate::neighbours::PeriodicBox;
use crate::state::{Params, Particles, State, TimestepParams};
use crate::viscosity::ArtificialViscosity;

/// The exact solution of the isothermal Riemann problem with both states at
/// rest and `rho_L > rho_R`: a left rarefaction and a right shock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsothermalRiemann {
    rho_l: f64,
    rho_r: f64,
    cs: f64,
    rho_star: f64,
    u_star: f64,
    shock_speed: f64,
}

impl IsothermalRiemann {
    /// Solves the Riemann problem. The star density solves
    /// `c ln(rho_L / rho*) = c (rho* - rho_R) / sqrt(rho* rho_R)` (velocity
    /// behind the rarefaction = velocity behind the shock), by Newton's
    /// method on `ln rho*`.
    pub fn new(rho_l: f64, rho_r: f64, cs: f64) -> Result<Self, SceneError> {
        require("rho_right", rho_r, rho_r > 0.0, "must be positive")?;
        require("rho_left", rho_l, rho_l > rho_r, "must exceed rho_right")?;
        require("cs", cs, cs > 0.0, "must be positive")?;
        // g(y) with y = ln rho*: ln rho_L - y - (e^y - rho_R) / sqrt(e^y rho_R).
        let g = |y: f64| {
            let r = y.exp();
            (rho_l.ln() - y) - (r - rho_r) / (r * rho_r).sqrt()
        };
        let dg = |y: f64| {
            let r = y.exp();
            -1.0 - 0.5 * (r + rho_r) / (r * rho_r).sqrt()
        };
        let mut y = 0.5 * (rho_l.ln() + rho_r.ln());
        for _ in 0..100 {
            let step = g(y) / dg(y);
            y -= step;
            if step.abs() < 1e-15 {
                break;
            }
        }
        let rho_star = y.exp();
        let u_star = cs * (rho_l / rho_star).ln();
        Ok(IsothermalRiemann {
            rho_l,
            rho_r,
            cs,
            rho_star,
            u_star,
            shock_speed: rho_star * u_star / (rho_star - rho_r),
        })
    }

    /// Density between the rarefaction and the shock.
    pub fn rho_star(&self) -> f64 {
        self.rho_star
    }

    /// Velocity between the rarefaction and the shock.
    pub fn u_star(&self) -> f64 {
        self.u_star
    }

    /// Shock speed, `rho* u* / (rho* - rho_R)` (mass conservation across it).
    pub fn shock_speed(&self) -> f64 {
        self.shock_speed
    }

    /// `(rho, u)` at `x` and time `t > 0`, the interface starting at `x = 0`.
    pub fn solution(&self, x: f64, t: f64) -> (f64, f64) {
        let s = x / t;
        if s < -self.cs {
            (self.rho_l, 0.0)
        } else if s < self.u_star - self.cs {
            // Isothermal rarefaction: u = c + x/t, rho = rho_L exp(-u/c).
            let u = self.cs + s;
            (self.rho_l * (-u / self.cs).exp(), u)
        } else if s < self.shock_speed {
            (self.rho_star, self.u_star)
        } else {
            (self.rho_r, 0.0)
        }
    }
}

/// Parameters of the shock tube; `Default` gives `c_s = 1`, `rho_L = 1`,
/// `rho_R = 0.125` on `x` in `[-0.6, 0.6]`.
///
/// Both sides are lattices of equal-mass particles, periodic across `y` and
/// `z`. A perfect lattice keeps its `y`-`z` symmetry, so a 1D flow stretches
/// it in `x` only; a kernel sum on a lattice stretched by `s` overestimates
/// the density (by 40 % at `s = 2.9` with `eta = 1.14`, the stretch of this
/// rarefaction). The left lattice therefore starts compressed in `x`
/// (`aspect_left = 0.5` of its cross spacing) and the right one with fewer,
/// wider-spaced particles across, so that the rarefied and the shocked gas
/// both stay close to isotropic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SodParams {
    /// Spacing along `x` of the left (dense) lattice.
    pub dx_left: f64,
    /// Left lattice `x` spacing over its `y`-`z` spacing.
    pub aspect_left: f64,
    /// Left-lattice particles across each of `y` and `z`.
    pub cross_left: usize,
    /// Right-lattice particles across each of `y` and `z`.
    pub cross_right: usize,
    /// Left end of the tube.
    pub x_min: f64,
    /// Right end of the tube.
    pub x_max: f64,
    /// Left density.
    pub rho_left: f64,
    /// Right density.
    pub rho_right: f64,
    /// Isothermal sound speed.
    pub cs: f64,
    /// Artificial viscosity (MG83, alpha = 1, beta = 2).
    pub viscosity: ArtificialViscosity,
    /// Density iteration parameters.
    pub density: DensityParams,
    /// Time-step parameters.
    pub timestep: TimestepParams,
}

/// One side of the tube: a cubic lattice of `layers` planes along `x`, each
/// of `ncross` x `ncross` particles.
struct Lattice {
    /// -1 on the left of the interface, +1 on the right.
    side: f64,
    /// Spacing along `x`.
    dx: f64,
    /// Particles across the tube in `y` and in `z`.
    ncross: usize,
    /// Planes along `x`.
    layers: usize,
    /// Density.
    rho: f64,
}

impl Default for SodParams {
    fn default() -> Self {
        SodParams {
            dx_left: 0.01,
            aspect_left: 0.5,
            cross_left: 5,
            cross_right: 3,
            x_min: -0.6,
            x_max: 0.6,
            rho_left: 1.0,
            rho_right: 0.125,
            cs: 1.0,
            viscosity: ArtificialViscosity::Mg83 {
                alpha: 1.0,
                beta: 2.0,
            },
            density: DensityParams::default(),
            timestep: TimestepParams::default(),
        }
    }
}

impl SodParams {
    /// The exact solution of this tube.
    pub fn exact(&self) -> Result<IsothermalRiemann, SceneError> {
        IsothermalRiemann::new(self.rho_left, self.rho_right, self.cs)
    }

    /// Width of the periodic cross-section.
    pub fn width(&self) -> f64 {
        self.cross_left as f64 * self.dx_left / self.aspect_left
    }

    /// Spacing along `x` of the right lattice, making the masses equal:
    /// `rho_R dx_R dy_R^2 = rho_L dx_L dy_L^2`.
    pub fn dx_right(&self) -> f64 {
        let dy_l = self.dx_left / self.aspect_left;
        let dy_r = self.width() / self.cross_right as f64;
        self.rho_left / self.rho_right * self.dx_left * (dy_l / dy_r).powi(2)
    }

    /// The left and right lattices.
    fn lattices(&self) -> [Lattice; 2] {
        let lattice = |side, dx: f64, ncross, length: f64, rho| Lattice {
            side,
            dx,
            ncross,
            layers: (length / dx + 1e-9).floor() as usize,
            rho,
        };
        [
            lattice(
                -1.0,
                self.dx_left,
                self.cross_left,
                -self.x_min,
                self.rho_left,
            ),
            lattice(
                1.0,
                self.dx_right(),
                self.cross_right,
                self.x_max,
                self.rho_right,
            ),
        ]
    }

    /// The number of particles [`SodParams::build`] makes, without making
    /// them (to scale `dx_left` to a requested N).
    pub fn particle_count(&self) -> usize {
        self.lattices()
            .iter()
            .map(|l| l.layers * l.ncross * l.ncross)
            .sum()
    }

    /// Builds the two lattices, with particles at half-spacing offsets from
    /// the interface `x = 0` and from the box walls.
    pub fn build(&self) -> Result<State, SceneError> {
        require(
            "dx_left",
            self.dx_left,
            self.dx_left > 0.0,
            "must be positive",
        )?;
        require(
            "aspect_left",
            self.aspect_left,
            self.aspect_left > 0.0,
            "must be positive",
        )?;
        require("x_min", self.x_min, self.x_min < 0.0, "must be negative")?;
        require("x_max", self.x_max, self.x_max > 0.0, "must be positive")?;
        for (name, c) in [
            ("cross_left", self.cross_left),
            ("cross_right", self.cross_right),
        ] {
            require(name, c as f64, c >= 1, "must be at least 1")?;
        }
        self.exact()?;
        let width = self.width();
        let m = self.rho_left * self.dx_left * (width / self.cross_left as f64).powi(2);
        let mut pos = Vec::new();
        let mut h = Vec::new();
        let eta = self.density.eta;
        for Lattice {
            side,
            dx,
            ncross,
            layers,
            rho,
        } in self.lattices()
        {
            let dy = width / ncross as f64;
            for i in 0..layers {
                for j in 0..ncross {
                    for k in 0..ncross {
                        pos.push([
                            side * (i as f64 + 0.5) * dx,
                            (j as f64 + 0.5) * dy,
                            (k as f64 + 0.5) * dy,
                        ]);
                        h.push(eta * (m / rho).cbrt());
                    }
                }
            }
        }
        let n = pos.len();
        let particles = Particles::new(
            (0..n as u64).collect(),
            pos,
            vec![[0.0; 3]; n],
            vec![m; n],
            h,
        )?;
        let params = Params {
            eos: LocallyIsothermal::isothermal(self.cs)?,
            viscosity: ArtificialViscosity::new(
                self.viscosity.kind(),
                self.viscosity.alpha(),
                self.viscosity.beta(),
            )?,
            star: None,
            accretion_radius: None,
            density: self.density,
            timestep: self.timestep,
            boundary: PeriodicBox::new([None, Some((0.0, width)), Some((0.0, width))])?,
        };
        Ok(State::new(particles, 0.0, params)?)
    }
}

/// Mean `|rho_i - rho_exact(x_i, t)|` over the particles with `x` in
/// `[x_lo, x_hi]` (the L1 density error), at the state's time.
pub fn l1_density_error(
    state: &State,
    exact: &IsothermalRiemann,
    x_lo: f64,
    x_hi: f64,
) -> Result<f64, SceneError> {
    require("time", state.time, state.time > 0.0, "must be positive")?;
    let p = &state.particles;
    let (sum, count) = (0..p.len())
        .filter(|&i| (x_lo..=x_hi).contains(&p.pos[i][0]))
        .fold((0.0, 0usize), |(s, c), i| {
            (
                s + (p.rho[i] - exact.solution(p.pos[i][0], state.time).0).abs(),
                c + 1,
            )
        });
    require(
        "particles in range",
        count as f64,
        count > 0,
        "none in [x_lo, x_hi]",
    )?;
    Ok(sum / count as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_solution_matches_the_published_numbers() {
        let r = IsothermalRiemann::new(1.0, 0.125, 1.0).unwrap();
        assert!((r.rho_star() - 0.34578).abs() < 1e-5);
        assert!((r.u_star() - 1.06195).abs() < 1e-5);
        assert!((r.shock_speed() - 1.66320).abs() < 1e-5);
        // Continuity at the rarefaction tail and the profile's limits.
        let t = 0.2;
        let tail = (r.u_star() - 1.0) * t;
        assert!((r.solution(tail - 1e-12, t).0 - r.rho_star()).abs() < 1e-9);
        assert_eq!(r.solution(-0.3, t), (1.0, 0.0));
        assert_eq!(r.solution(0.34, t), (0.125, 0.0));
        assert!(IsothermalRiemann::new(0.1, 0.125, 1.0).is_err());
    }

    #[test]
    fn lattice_has_the_right_densities_and_equal_masses() {
        let p = SodParams::default();
        let s = p.build().unwrap();
        let parts = &s.particles;
        // Mass per particle over the volume per particle gives each density.
        let dy_l = p.width() / 5.0;
        let dy_r = p.width() / 3.0;
        assert!((parts.mass[0] / (p.dx_left * dy_l * dy_l) - 1.0).abs() < 1e-12);
        assert!((parts.mass[0] / (p.dx_right() * dy_r * dy_r) - 0.125).abs() < 1e-12);
        assert!(parts.mass.iter().all(|&m| m == parts.mass[0]));
        let left = parts.pos.iter().filter(|x| x[0] < 0.0).count();
        let right_layers = (0.6 / p.dx_right() + 1e-9).floor() as usize;
        assert_eq!((left, parts.len() - left), (60 * 25, right_layers * 9));
    }

    #[test]
    fn particle_count_is_what_build_makes() {
        for dx_left in [0.01, 0.0137, 0.02, 0.05] {
            let p = SodParams {
                dx_left,
                ..SodParams::default()
            };
            assert_eq!(p.particle_count(), p.build().unwrap().particles.len());
        }
    }
}
