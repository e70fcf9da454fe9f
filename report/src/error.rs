//! Errors of the report crate: one line naming the file and what is wrong.

use std::path::{Path, PathBuf};

/// A report, comparison or accuracy error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A snapshot or diagnostic error from the analysis crate.
    #[error(transparent)]
    Analysis(#[from] discdiag_analysis::Error),
    /// A diagnostic of one snapshot failed.
    #[error("{path}: {source}")]
    Snapshot {
        /// The snapshot.
        path: PathBuf,
        /// What failed.
        source: discdiag_analysis::Error,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// An input file is not what it should be.
    #[error("{path}: {what}")]
    Input {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A scene (or a simulator parameter) that cannot be built.
    #[error(transparent)]
    Scene(#[from] discdiag_sim::scene::SceneError),
    /// The simulation stopped.
    #[error(transparent)]
    Simulation(#[from] discdiag_sim::SimError),
    /// The request cannot be carried out (no snapshots, bad parameters).
    #[error("{0}")]
    Request(String),
}

impl Error {
    /// This error with a file path that is `from` or lies under it named
    /// under `to` instead (a report's staging directory as its `-o`).
    pub fn moved(mut self, from: &Path, to: &Path) -> Error {
        if let Error::Io { path, .. } | Error::Input { path, .. } = &mut self {
            *path = discdiag_analysis::error::moved_path(std::mem::take(path), from, to);
            return self;
        }
        match self {
            Error::Analysis(e) => Error::Analysis(e.moved(from, to)),
            Error::Snapshot { path, source } => Error::Snapshot {
                path,
                source: source.moved(from, to),
            },
            other => other,
        }
    }
}

/// Result with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
