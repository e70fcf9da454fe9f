//! The run layer: the simulator driven to make snapshot series, for
//! `discdiag simulate`, `demo` and `reproduce`.
//!
//! - [`simulate`]: a run [`Request`](simulate::Request) in, snapshots,
//!   `timeseries.csv` and `run.json` out, new or continued from a snapshot;
//! - [`from`]: the initial state of a run from any snapshot read, with
//!   the physics of its header and the request's flags;
//! - [`convergence`]: the error against run time of the scenes with a
//!   known answer;
//! - [`snapshot`]: simulator states as snapshots and back, with the run's
//!   parameters in the header;
//! - [`reproduce`]: a run simulated then reported on, and a whole set of
//!   the paper's runs compared;
//! - [`window`]: the numbers of Table 3 over the last snapshots of a run.

pub mod convergence;
pub mod from;
pub mod reproduce;
pub mod simulate;
pub mod snapshot;
pub mod window;
