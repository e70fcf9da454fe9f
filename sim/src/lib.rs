//! SPH numerics for discdiag.

pub mod density;
pub mod eos;
pub mod forces;
pub mod integrate;
pub mod kernel;
pub mod neighbours;
pub mod rng;
pub mod scene;
pub mod state;
pub mod viscosity;
