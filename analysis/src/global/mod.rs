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
