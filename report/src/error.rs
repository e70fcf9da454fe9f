//! Errors of the report crate: one line naming the file and what is wrong.

use std::path::{Path, PathBuf};

use discdiag_analysis::Param;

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
    /// The request cannot be carried out (no snapshots, a contradiction).
    #[error("{0}")]
    Request(String),
    /// A parameter of the request is missing or has a value that cannot
    /// be used (as [`discdiag_analysis::Error::Param`]): the message says
    /// so in the domain's words, `param` names the parameter for the
    /// front end to say how to give it.
    #[error("{what}")]
    Param {
        /// The parameter.
        param: Param,
        /// What is missing or wrong, with the value that was bad (and the
        /// file it concerns, if any).
        what: String,
    },
}

impl Error {
    /// Shorthand for a [`Error::Param`] error.
    pub fn param(param: Param, what: impl Into<String>) -> Self {
        Error::Param {
            param,
            what: what.into(),
        }
    }

    /// A [`Error::Param`] error about the file `path`, which its message
    /// names first.
    pub fn param_at(path: &Path, param: Param, what: impl std::fmt::Display) -> Self {
        Error::param(param, format!("{}: {what}", path.display()))
    }

    /// The parameter this error names, here or in the analysis error it
    /// carries ([`discdiag_analysis::Error::named_param`]).
    pub fn named_param(&self) -> Option<Param> {
        match self {
            Error::Param { param, .. } => Some(*param),
            Error::Analysis(e) | Error::Snapshot { source: e, .. } => e.named_param(),
            _ => None,
        }
    }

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
