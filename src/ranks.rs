//! Where a command's snapshots are measured: whole, in this process, or
//! (feature `mpi`, when an MPI launcher started the process) split between
//! the ranks of an MPI job, each reading and binning its own part of every
//! snapshot, rank 0 printing and writing.

use std::path::Path;

use anyhow::Result;
use discdiag_analysis::Snapshot;
use discdiag_analysis::grid::{Particles, Whole};
use discdiag_analysis::snapshot::OneRun;
#[cfg(feature = "mpi")]
use discdiag_report::mpi::Mpi;

use crate::input::InputArgs;

/// This process alone, or one rank of an MPI job.
pub enum Ranks {
    /// One process reading whole snapshots.
    One,
    /// One rank of an MPI job, reading its part of each snapshot.
    #[cfg(feature = "mpi")]
    Mpi(Mpi),
}

impl Ranks {
    /// Runs a command: `measure` on every rank of the MPI job this process
    /// was started in (with the feature `mpi`), else on this process alone,
    /// then the outcome of [`Ranks::finish`]. MPI starts before anything
    /// else, so that only rank 0 names an error.
    pub fn run(measure: impl FnOnce(&Ranks) -> Result<()>) -> Result<()> {
        let ranks = Ranks::start();
        let outcome = measure(&ranks);
        ranks.finish(outcome)
    }

    /// The ranks of the MPI job this process was started in (with the
    /// feature `mpi`), else this process alone.
    fn start() -> Ranks {
        #[cfg(feature = "mpi")]
        if let Some(mpi) = Mpi::init() {
            return Ranks::Mpi(mpi);
        }
        Ranks::One
    }

    /// This process's particles of the snapshot at `path` (all of them,
    /// or this rank's part), with only `columns` besides x, y, z, m, h,
    /// and the whole header.
    pub fn read(&self, input: &InputArgs, path: &Path, columns: &[&str]) -> Result<Snapshot> {
        let columns: Vec<String> = columns.iter().map(|c| c.to_string()).collect();
        match self {
            Ranks::One => input.read(path, Some(columns)),
            #[cfg(feature = "mpi")]
            Ranks::Mpi(mpi) => {
                let opts = input.options(Some(columns));
                Ok(mpi
                    .read_part(path, &opts)
                    .map_err(|e| anyhow::anyhow!(e))?
                    .snap)
            }
        }
    }

    /// [`Ranks::read`] of a snapshot of a series, refused when its header
    /// records another run than the series' first (`run` holds that run).
    pub fn read_in(
        &self,
        input: &InputArgs,
        path: &Path,
        columns: &[&str],
        run: &mut OneRun,
    ) -> Result<Snapshot> {
        let snap = self.read(input, path, columns)?;
        run.check(path, &snap).map_err(|e| anyhow::anyhow!(e))?;
        Ok(snap)
    }

    /// Where the particles that [`Ranks::read`] gives are: what the
    /// diagnostics reduce their sums over.
    pub fn particles(&self) -> &dyn Particles {
        match self {
            Ranks::One => &Whole,
            #[cfg(feature = "mpi")]
            Ranks::Mpi(mpi) => mpi,
        }
    }

    /// Whether this process prints and writes the results (rank 0).
    pub fn is_root(&self) -> bool {
        match self {
            Ranks::One => true,
            #[cfg(feature = "mpi")]
            Ranks::Mpi(mpi) => mpi.is_root(),
        }
    }

    /// The command's outcome once every rank is done: rank 0's (the
    /// caller names its error and exits non-zero); see `finish`.
    fn finish(self, outcome: Result<()>) -> Result<()> {
        match self {
            Ranks::One => outcome,
            #[cfg(feature = "mpi")]
            Ranks::Mpi(mpi) => finish(mpi, outcome),
        }
    }
}

/// The end of a command run as one rank of an MPI job: finalises MPI and
/// returns rank 0's outcome. A rank other than 0 that failed ends quietly
/// and successfully: the ranks agree on every error, so rank 0 holds the
/// same one, names it and gives the job its non-zero exit. (A rank that
/// exited non-zero first would have the launcher abort the job, and could
/// kill rank 0 before it had named the error.)
#[cfg(feature = "mpi")]
pub fn finish(mpi: Mpi, outcome: Result<()>) -> Result<()> {
    let root = mpi.is_root();
    drop(mpi);
    match outcome {
        Err(_) if !root => Ok(()),
        r => r,
    }
}
