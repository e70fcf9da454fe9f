//! Library errors as Python exceptions, with the command line's one-line
//! message: a file that cannot be opened, read or parsed is an `OSError`
//! (`FileNotFoundError` and `PermissionError` where the system says so),
//! bad data or arguments are a `ValueError`.

use std::path::Path;

use discdiag_analysis::Error;
use pyo3::PyErr;
use pyo3::exceptions::{
    PyFileNotFoundError, PyOSError, PyPermissionError, PyRuntimeError, PyValueError,
};

/// The exception of an I/O error of the operating system, carrying `msg`.
fn os_error(e: &std::io::Error, msg: String) -> PyErr {
    match e.kind() {
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
        std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
        _ => PyOSError::new_err(msg),
    }
}

/// The exception of an analysis error, its message prefixed with `what`
/// (the snapshot's file, as the command line names it) when given.
pub fn analysis(e: Error, what: Option<&Path>) -> PyErr {
    let msg = match what {
        Some(p) => format!("{}: {e}", p.display()),
        None => e.to_string(),
    };
    match &e {
        Error::Io { source, .. } => os_error(source, msg),
        Error::Format { .. }
        | Error::Phantom { .. }
        | Error::Hdf5 { .. }
        | Error::Arrow { .. }
        | Error::Parquet { .. } => PyOSError::new_err(msg),
        Error::Invalid(_)
        | Error::MissingColumn(_)
        | Error::Diagnostic(_)
        | Error::OutputIsInput { .. } => PyValueError::new_err(msg),
        Error::Polars(_) => PyRuntimeError::new_err(msg),
    }
}

/// The exception of a report error.
pub fn report(e: discdiag_report::Error) -> PyErr {
    use discdiag_report::Error as R;
    match e {
        R::Analysis(e) => analysis(e, None),
        R::Snapshot { path, source } => analysis(source, Some(&path)),
        R::Io { ref source, .. } => os_error(source, e.to_string()),
        R::Input { .. } => PyOSError::new_err(e.to_string()),
        R::Request(_) | R::Scene(_) => PyValueError::new_err(e.to_string()),
        R::Simulation(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

/// A `ValueError` naming a bad argument.
pub fn arg(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}
