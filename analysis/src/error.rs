//! The one error type of the analysis crate.
//!
//! Every error that concerns a file names the file; every message is a single
//! line that says what is wrong and where (record, dataset or column).

use std::path::{Path, PathBuf};

use crate::io::phantom_dump::PhantomError;

/// Result alias used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong while reading, validating or writing snapshots.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The contents of a file are not what its format requires.
    #[error("{}: {what}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the record, dataset or column.
        what: String,
    },
    /// An operating-system I/O error on a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A Phantom native dump that does not parse.
    #[error("{}: {source}", path.display())]
    Phantom {
        /// The file.
        path: PathBuf,
        /// What the dump parser found.
        source: PhantomError,
    },
    /// An error from the HDF5 library while accessing an object of a file.
    #[error("{}: {object}: {source}", path.display())]
    Hdf5 {
        /// The file.
        path: PathBuf,
        /// The group, dataset or attribute being accessed.
        object: String,
        /// The library's error.
        source: hdf5::Error,
    },
    /// An error from arrow-rs (IPC or record-batch construction).
    #[error("{}: {source}", path.display())]
    Arrow {
        /// The file.
        path: PathBuf,
        /// The library's error.
        source: arrow_schema::ArrowError,
    },
    /// An error from the parquet reader or writer.
    #[error("{}: {source}", path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// The library's error.
        source: parquet::errors::ParquetError,
    },
    /// A snapshot whose particle data break the canonical schema or hold
    /// non-finite values (not yet tied to a file).
    #[error("{0}")]
    Invalid(String),
    /// A diagnostic or conversion needs a column the snapshot does not hold.
    #[error("the snapshot has no column `{0}`")]
    MissingColumn(String),
    /// A diagnostic cannot be computed from the data or parameters given
    /// (an empty bin, a radius outside the disc, a fit that cannot run).
    #[error("{0}")]
    Diagnostic(String),
    /// An output that is one of the inputs: writing it would destroy the
    /// data being read.
    #[error("{}: the output is the input {}; choose another output", output.display(), input.display())]
    OutputIsInput {
        /// The output asked for.
        output: PathBuf,
        /// The input it would overwrite.
        input: PathBuf,
    },
    /// An error from polars.
    #[error("polars: {0}")]
    Polars(#[from] polars::error::PolarsError),
}

/// `path` named under `to` when it is `from` or lies under it (a partial
/// output's path as the user knows it: the final place).
pub fn moved_path(path: PathBuf, from: &Path, to: &Path) -> PathBuf {
    match path.strip_prefix(from) {
        Ok(rest) if rest.as_os_str().is_empty() => to.to_path_buf(),
        Ok(rest) => to.join(rest),
        Err(_) => path,
    }
}

impl Error {
    /// This error with a file path that is `from` or lies under it named
    /// under `to` instead: errors raised while an output is written under
    /// its temporary name name the output the user asked for.
    pub fn moved(mut self, from: &Path, to: &Path) -> Error {
        if let Error::Format { path, .. }
        | Error::Io { path, .. }
        | Error::Phantom { path, .. }
        | Error::Hdf5 { path, .. }
        | Error::Arrow { path, .. }
        | Error::Parquet { path, .. } = &mut self
        {
            *path = moved_path(std::mem::take(path), from, to);
        }
        self
    }

    /// Attaches a file name to an error that was raised without one
    /// ([`Error::Invalid`], [`Error::MissingColumn`]); other errors already
    /// name their file and are returned unchanged.
    pub fn in_file(self, path: &Path) -> Self {
        match self {
            Error::Invalid(what) => Error::Format {
                path: path.to_path_buf(),
                what,
            },
            Error::MissingColumn(c) => Error::Format {
                path: path.to_path_buf(),
                what: format!("no column `{c}`"),
            },
            other => other,
        }
    }

    /// Shorthand for a [`Error::Format`] error.
    pub fn format(path: &Path, what: impl Into<String>) -> Self {
        Error::Format {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }
}
