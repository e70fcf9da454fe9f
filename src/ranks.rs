//! The end of a command run as one rank of an MPI job (feature `mpi`).

use anyhow::Result;
use discdiag_report::mpi::Mpi;

/// Finalises MPI and returns rank 0's outcome (the caller names an error);
/// another rank that failed exits with code 2 without a word, since rank 0
/// names the error for every rank.
pub fn finish(mpi: Mpi, outcome: Result<()>) -> Result<()> {
    let root = mpi.is_root();
    drop(mpi);
    match outcome {
        Err(_) if !root => std::process::exit(2),
        r => r,
    }
}
