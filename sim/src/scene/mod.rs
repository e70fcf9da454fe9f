//! Initial conditions. Each scene is a parameter struct (every field
//! overridable, `Default` giving the reference values) whose `build` method
//! returns a [`State`](crate::state::State) ready for
//! [`Simulation::new`](crate::integrate::Simulation::new).

use std::fmt;
use std::str::FromStr;

use thiserror::Error;

use crate::eos::EosError;
use crate::forces::StarError;
use crate::invalid::InvalidParameter;
use crate::neighbours::NeighbourError;
use crate::state::StateError;
use crate::viscosity::ViscosityError;

pub mod disc;
pub mod ring;
pub mod sod;

/// Errors building a scene or evaluating its reference solution.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SceneError {
    /// A scene parameter out of range.
    #[error(transparent)]
    Invalid(#[from] InvalidParameter),
    /// An unknown scene name.
    #[error("unknown scene {0:?} (expected \"disc\", \"sod\" or \"ring\")")]
    UnknownScene(String),
    /// Invalid equation of state.
    #[error(transparent)]
    Eos(#[from] EosError),
    /// Invalid artificial viscosity.
    #[error(transparent)]
    Viscosity(#[from] ViscosityError),
    /// Invalid star.
    #[error(transparent)]
    Star(#[from] StarError),
    /// Invalid periodic box.
    #[error(transparent)]
    Boundary(#[from] NeighbourError),
    /// Invalid state.
    #[error(transparent)]
    State(#[from] StateError),
}

/// Checks that `value` satisfies `ok`, naming it otherwise.
pub(crate) fn require(
    name: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), SceneError> {
    Ok(InvalidParameter::require(
        "scene parameter",
        name,
        value,
        ok,
        reason,
    )?)
}

/// The scenes, selected by name (`disc`, `sod`, `ring`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SceneKind {
    /// The reference disc of Sect. 2.2.
    Disc,
    /// The 3D isothermal shock tube.
    Sod,
    /// The narrow viscous ring.
    Ring,
}

impl FromStr for SceneKind {
    type Err = SceneError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "disc" => Ok(SceneKind::Disc),
            "sod" => Ok(SceneKind::Sod),
            "ring" => Ok(SceneKind::Ring),
            _ => Err(SceneError::UnknownScene(s.to_owned())),
        }
    }
}

impl fmt::Display for SceneKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            SceneKind::Disc => "disc",
            SceneKind::Sod => "sod",
            SceneKind::Ring => "ring",
        })
    }
}
