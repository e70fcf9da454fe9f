//! Library errors as Python exceptions, with the command line's one-line
//! message: a file that cannot be opened, read or parsed is an `OSError`
//! (`FileNotFoundError` and `PermissionError` where the system says so),
//! bad data or arguments are a `ValueError`. Where the library error names
//! a parameter, the message ends with the keyword arguments that give it
//! (where the command line names its flags).

use std::path::Path;

use discdiag_analysis::{Error, Param};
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

/// The keyword arguments that set `param`.
fn keywords(param: Param) -> &'static [&'static str] {
    match param {
        Param::Format => &["format"],
        Param::AsciiColumns => &["ascii_columns"],
        Param::Centre => &["centre"],
        Param::Eos => &["cs0", "q"],
        Param::Cs0 => &["cs0"],
        Param::Q => &["q"],
        Param::EosRadius => &["eos_radius"],
        Param::Av => &["av"],
        Param::Alpha => &["alpha"],
        Param::Beta => &["beta"],
        Param::Viscosity => &["av", "alpha", "beta"],
        Param::AnnulusWidth => &["dR"],
        Param::Bins => &["bins"],
        Param::Cells => &["nr", "nz", "min_n"],
        Param::ZmidInH => &["zmid_in_H"],
        Param::MaxRelErr => &["max_rel_err"],
        Param::MinChi2P => &["min_chi2_p"],
        Param::FitSlope => &["fit_slope"],
        Param::FitRadii => &["R"],
        Param::FitNz => &["fit_nz"],
        Param::RingR => &["ring_R"],
        Param::RingZ => &["ring_z"],
        Param::RingPoints => &["ring_points"],
        Param::K1 => &["k1"],
        Param::GridNr => &["grid_nr"],
        Param::GridNz => &["grid_nz"],
        Param::DtR => &["dt_R"],
        Param::Tmin => &["tmin"],
        Param::Each => &["each"],
        Param::MixedRuns => &["mixed_runs"],
        Param::Physical => &["physical"],
        Param::Scene => &["scene"],
        Param::N => &["n"],
        Param::Seed => &["seed"],
        Param::Tmax => &["tmax"],
        Param::DtOut => &["dt_out"],
        Param::Threads => &["threads"],
        Param::Relax => &["relax"],
        Param::StarMass => &["star_mass"],
        Param::AccretionRadius => &["accretion_radius"],
        Param::Replace => &["replace"],
        Param::GlobalDt => &["global_dt"],
        Param::Name => &["name"],
    }
}

/// `msg` followed by the keyword arguments of the parameter `param`
/// names, if any, in parentheses: e.g. `... (cs0=, q=)`.
fn with_keywords(msg: String, param: Option<Param>) -> String {
    match param {
        Some(p) => {
            let names: Vec<String> = keywords(p).iter().map(|k| format!("{k}=")).collect();
            format!("{msg} ({})", names.join(", "))
        }
        None => msg,
    }
}

/// The exception of an analysis error, its message prefixed with `what`
/// (the snapshot's file, as the command line names it) when given.
pub fn analysis(e: Error, what: Option<&Path>) -> PyErr {
    let msg = match what {
        Some(p) => format!("{}: {e}", p.display()),
        None => e.to_string(),
    };
    let msg = with_keywords(msg, e.named_param());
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
        | Error::Param { .. }
        | Error::OutputIsInput { .. }
        | Error::OutputName { .. } => PyValueError::new_err(msg),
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
        R::Param { param, .. } => PyValueError::new_err(with_keywords(e.to_string(), Some(param))),
        R::Request(_) | R::Scene(_) => PyValueError::new_err(e.to_string()),
        R::Simulation(_) => PyRuntimeError::new_err(e.to_string()),
    }
}

/// A `ValueError` naming a bad argument.
pub fn arg(msg: impl Into<String>) -> PyErr {
    PyValueError::new_err(msg.into())
}
