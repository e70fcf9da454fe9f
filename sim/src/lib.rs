//! SPH numerics for discdiag.

pub mod density;
pub mod kernel;
pub mod neighbours;
pub mod rng;
