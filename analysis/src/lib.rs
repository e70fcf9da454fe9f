//! discdiag-analysis: snapshots in, diagnostics out.
//!
//! A [`Snapshot`] is an Arrow [`RecordBatch`](arrow_array::RecordBatch) of SPH
//! particles in the canonical schema (see [`snapshot`]) plus a [`Meta`] record
//! (time, units, equation of state, viscosity, accreted totals, sinks,
//! provenance). Readers for every supported file format live in [`io`]; the
//! conversion to a polars `LazyFrame` with cylindrical columns is in [`frame`].
//!
//! Equation numbers cited in this crate refer to Arena & Gonzalez 2013,
//! MNRAS 433, 98.

pub mod cleanup;
pub mod error;
pub mod fluct;
pub mod frame;
pub mod global;
pub mod grid;
pub mod io;
pub mod meta;
pub mod param;
pub mod plot;
pub mod render;
pub mod snapshot;
pub mod synthetic;

pub use error::{Error, Result};
pub use meta::Meta;
pub use param::Param;
pub use snapshot::{Columns, Snapshot};
