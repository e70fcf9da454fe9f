//! A small, complete SPH integrator for protoplanetary discs: the numerics of
//! Arena & Gonzalez 2013 (MNRAS 433, 98), Sect. 2. Equation numbers in the
//! documentation are that paper's.
//!
//! Code units: `G = 1`, `M_* = 1`, `R_0 = 1`.
//!
//! # Modules
//!
//! The SPH core, also used by the analysis crate to interpolate at arbitrary
//! points:
//!
//! - [`kernel`]: the M4 cubic spline truncated at `2h` (Eq. 2), its
//!   derivatives and its normalisation in 1, 2 and 3 dimensions;
//! - [`neighbours`]: a k-d tree with per-node bounding box and maximum `h`,
//!   answering gather queries (`|x - x_j| < r`, any point) and symmetric
//!   queries (`|x_i - x_j| < 2 max(h_i, h_j)`), in an optionally periodic box;
//! - [`density`]: the coupled `h`-`rho` iteration (Eq. 3, Eq. A8) with the
//!   grad-h term, on particles or on arbitrary points, and SPH interpolation.
//!
//! The physics, one documented function or type per term:
//!
//! - [`eos`]: the locally isothermal `P = c_s(R)^2 rho` (Eq. 12);
//! - [`viscosity`]: the MG83 (Eq. 4-5) and Mu96 (Eq. 6) artificial viscosities;
//! - [`forces`]: the symmetric grad-h momentum equation (Eq. 1) and the
//!   star, Plummer-softened over `epsilon h` of each particle.
//!
//! The run:
//!
//! - [`state`]: [`State`] (particles, time, accreted totals, parameters), the
//!   conserved totals and the per-output time-series [`Record`];
//! - [`integrate`]: [`Simulation`], kick-drift-kick leapfrog with block or
//!   global time steps and accretion;
//! - [`relax`]: a disc brought to pressure equilibrium before `t = 0` by a
//!   drag on its meridional velocity;
//! - [`scene`]: initial conditions, `disc` (Sect. 2.2), `sod` (isothermal
//!   shock tube with its exact solution) and `ring` (viscous ring against the
//!   Pringle Green's function);
//! - [`numeric`]: Gamma, the scaled Bessel function `I_nu` and a
//!   golden-section search, for the scenes' reference solutions;
//! - [`rng`]: the seeded generator behind reproducible scenes;
//! - [`invalid`]: the one error of a parameter out of range.
//!
//! Each physical scheme has one type here that owns its parameters and
//! formulas (the viscosity kind with its defaults and continuum
//! coefficient, the equation of state, the accreted totals); with the
//! `serde` feature they serialise, so that snapshot headers and the
//! diagnostics use them rather than copies.
//!
//! # Running a scene
//!
//! ```no_run
//! use discdiag_sim::integrate::Simulation;
//! use discdiag_sim::scene::disc::DiscParams;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let state = DiscParams { n: 10_000, seed: 7, ..DiscParams::default() }.build()?;
//! let mut sim = Simulation::new(state)?;
//! let dt_out = 1.0;
//! for k in 1..=10 {
//!     sim.advance_to(k as f64 * dt_out, |step| {
//!         // progress: step.time, step.step, step.updates
//!         let _ = step;
//!     })?;
//!     let record = sim.record(); // one line of timeseries.csv
//!     let snapshot = sim.state(); // particles + time + accreted + parameters
//!     let _ = (record, snapshot);
//! }
//! # Ok(())
//! # }
//! ```
//!
//! A run restarted from a written state (`id`, positions, velocities,
//! masses, `h`, time, accreted totals and parameters) with
//! [`Simulation::new`] continues exactly as the uninterrupted run.

#![warn(missing_docs)]

pub mod density;
pub mod eos;
pub mod forces;
pub mod integrate;
pub mod invalid;
pub mod kernel;
mod kick;
pub mod lanes;
pub mod neighbours;
pub mod numeric;
pub mod relax;
pub mod rng;
pub mod scene;
pub mod state;
pub mod viscosity;

pub use integrate::{SimError, Simulation, StepInfo};
pub use invalid::InvalidParameter;
pub use state::{Params, Particles, Record, State};
