//! discdiag-report: a snapshot series in, a report directory out.
//!
//! - [`summary`]: `summary.json`, the headline numbers of a report and the
//!   run they belong to;
//! - [`compare`]: the paper's comparison figures and Table 3 from several
//!   reports.
//!
//! Every number comes from the diagnostics of `discdiag-analysis`; this
//! crate only runs them over a series, collects and lays out the results.

pub mod compare;
pub mod error;
pub mod summary;

pub use error::{Error, Result};
