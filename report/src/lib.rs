//! discdiag-report: a snapshot series in, a report directory out.
//!
//! - [`inputs`]: the snapshot files of a series (files or run
//!   directories);
//! - [`params`]: the choices of a report, from which every diagnostic's
//!   parameters are made;
//! - [`series`]: one streaming, parallel pass over the snapshots;
//! - [`report`](mod@report): the report directory, written atomically: the time
//!   averages of the series (`averages`), the tables and figures listed as
//!   data (`outputs`), the headline numbers (`headlines`), `summary.json`
//!   and `index.html` ([`html`]);
//! - [`accuracy`]: how the headline numbers move with the analysis
//!   resolution (`report --accuracy`);
//! - [`staging`]: output directories written under a temporary name and
//!   renamed into place; [`writer`]: the tables and figures written into
//!   them, listed with captions;
//! - [`summary`]: the schema of `summary.json`;
//! - [`compare`]: the paper's comparison figures and Table 3 from several
//!   reports;
//! - `mpi` (feature `mpi`): the report with the snapshots split between
//!   the ranks of an MPI job, and diagnostics of one snapshot whose
//!   particles are split between them;
//! - [`table1`]: the paper's simulations (Tables 1 and 2) and the scales
//!   at which `discdiag reproduce` runs them;
//! - [`run`]: the run layer, the simulator driven to make the series
//!   (`simulate`, restarts, convergence studies, `demo` and `reproduce`).
//!
//! Every number comes from the diagnostics of `discdiag-analysis`; this
//! crate only runs them over a series (and the simulator to make one),
//! collects and lays out the results.

pub mod accuracy;
mod averages;
pub mod compare;
pub mod error;
mod headlines;
pub mod html;
pub mod inputs;
#[cfg(feature = "mpi")]
pub mod mpi;
mod outputs;
pub mod params;
pub mod progress;
pub mod report;
pub mod run;
pub mod series;
pub mod staging;
pub mod summary;
pub mod table1;
pub mod writer;

pub use error::{Error, Result};
pub use params::Params;
pub use progress::{Progress, Quiet};
pub use report::report;
pub use summary::Summary;
