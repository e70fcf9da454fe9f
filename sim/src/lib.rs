//! SPH numerics for discdiag.

pub mod density;
pub mod eos;
pub mod forces;
pub mod kernel;
pub mod neighbours;
pub mod rng;
pub mod viscosity;
