//! The one error type of the analysis crate.
//!
//! Every error that concerns a file names the file; every message is a single
//! line that says what is wrong and where (record, dataset or column).

use std::path::{Path, PathBuf};

use crate::io::phantom_dump::PhantomError;
use crate::param::Param;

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
        /// The parameter that would let the file be read (its format,
        /// its column names), when one would.
        param: Option<Param>,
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
    /// A parameter is missing (neither given nor in the header) or has a
    /// value that cannot be used. The message says so in the domain's
    /// words; `param` names the parameter, so that each front end can say
    /// how to give it (a flag, a keyword).
    #[error("{what}")]
    Param {
        /// The parameter.
        param: Param,
        /// What is missing or wrong, with the value that was bad.
        what: String,
    },
    /// An output that is one of the inputs: writing it would destroy the
    /// data being read.
    #[error("{}: the output is the input {}; choose another output", output.display(), input.display())]
    OutputIsInput {
        /// The output asked for.
        output: PathBuf,
        /// The input it would overwrite.
        input: PathBuf,
    },
    /// An output name whose extension names no format that output can be
    /// written in: an argument to change, not a file to repair.
    #[error("{}: cannot tell the {what} format from the extension (use {known})", path.display())]
    OutputName {
        /// The output asked for.
        path: PathBuf,
        /// What the output is (table, image, snapshot).
        what: &'static str,
        /// The extensions it may have.
        known: &'static str,
    },
    /// An error from polars.
    #[error("polars: {0}")]
    Polars(#[from] polars::error::PolarsError),
}

/// `x` for a message: as Rust prints it, or in exponent form when it is
/// huge or tiny (`1e300`, not three hundred digits).
pub fn shown(x: f64) -> String {
    if plain(x) {
        x.to_string()
    } else {
        format!("{x:e}")
    }
}

/// [`shown`] with `places` digits after the point (of the mantissa in
/// exponent form).
pub fn shown_to(x: f64, places: usize) -> String {
    if plain(x) {
        format!("{x:.places$}")
    } else {
        format!("{x:.places$e}")
    }
}

/// Whether `x` reads well in positional form.
fn plain(x: f64) -> bool {
    x == 0.0 || (1e-4..1e16).contains(&x.abs()) || !x.is_finite()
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
            Error::Invalid(what) => Error::format(path, what),
            Error::MissingColumn(c) => Error::format(path, format!("no column `{c}`")),
            other => other,
        }
    }

    /// Shorthand for a [`Error::Format`] error.
    pub fn format(path: &Path, what: impl Into<String>) -> Self {
        Error::Format {
            path: path.to_path_buf(),
            what: what.into(),
            param: None,
        }
    }

    /// A [`Error::Format`] error of a file that `param` would let be read.
    pub fn format_needing(path: &Path, param: Param, what: impl Into<String>) -> Self {
        Error::Format {
            path: path.to_path_buf(),
            what: what.into(),
            param: Some(param),
        }
    }

    /// Shorthand for a [`Error::Param`] error.
    pub fn param(param: Param, what: impl Into<String>) -> Self {
        Error::Param {
            param,
            what: what.into(),
        }
    }

    /// The error of a diagnostic that needs the equation of state, which
    /// neither the call nor the snapshot's header gives: `what` is what
    /// needs it.
    pub fn no_eos(what: &str) -> Self {
        Error::param(
            Param::Eos,
            format!(
                "{what} needs the sound speed, but the snapshot records no equation of state: \
                 give the sound speed c_s0 at R = 1 and its exponent q"
            ),
        )
    }

    /// This error of a computation with `context` (what was being
    /// computed) before its message: a [`Error::Param`] error stays one,
    /// naming its parameter; any other becomes a [`Error::Diagnostic`].
    pub fn within(self, context: &str) -> Self {
        match self {
            Error::Param { param, what } => Error::param(param, format!("{context}: {what}")),
            other => Error::Diagnostic(format!("{context}: {other}")),
        }
    }

    /// The parameter this error names, whose value would avoid it (see
    /// [`Error::Param`]); front ends add how to give it to the message.
    pub fn named_param(&self) -> Option<Param> {
        match self {
            Error::Param { param, .. } => Some(*param),
            Error::Format { param, .. } => *param,
            _ => None,
        }
    }
}
