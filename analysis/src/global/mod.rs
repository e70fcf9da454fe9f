//! Global-flow diagnostics of Arena & Gonzalez 2013 (Sect. 3.1, 4, App. B).
//!
//! Each diagnostic is a pure function `(&Snapshot, &Params) -> Result<T>`
//! where `T` implements [`table::Diagnostic`] (a flat table for CSV and
//! Parquet, a `to_frame()`, and its own JSON layout through `Serialize`).
//! All binning goes through [`crate::grid`]; each physical term is its own
//! function citing the paper's equation.

pub mod alpha;
pub mod alpha_cont;
pub mod disc;
pub mod fit;
pub mod mach;
pub mod mdot;
pub mod profile;
pub mod reynolds;
pub mod sigma;
pub mod table;
pub mod vertical;
pub mod vrmap;

pub use table::{Diagnostic, Table, write};

use crate::error::Result;
use crate::grid::{Centre, Frame, Particles};
use crate::snapshot::Snapshot;

/// The [`Frame`] of `snap` with the columns `needs`, about `centre` as
/// resolved over all the particles `parts` holds (so that every process's
/// part is measured about the same point): what the `_in` form of a
/// diagnostic hands to its `_on` form.
pub(crate) fn frame_in(
    parts: &dyn Particles,
    snap: &Snapshot,
    centre: Centre,
    needs: &[&str],
) -> Result<Frame> {
    Frame::new(snap, parts.origin(snap, centre)?, needs)
}
