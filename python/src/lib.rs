//! The Python package `discdiag`: snapshots as Arrow tables shared with
//! pyarrow, polars and pandas without a copy, and every diagnostic of
//! Arena & Gonzalez 2013 (MNRAS 433, 98) as a function whose keyword
//! arguments are the command line's flags. Equation numbers are the
//! paper's.
//!
//! The bindings are thin: each function turns its arguments into the
//! library's parameters, runs the library on a worker thread with the GIL
//! released (`run::compute`), and hands the result back as a
//! `pyarrow.Table`, a polars `DataFrame` or a dict (`output`).

mod args;
mod arrow;
mod error;
mod fluct;
mod global;
mod output;
mod render;
mod report;
mod run;
mod simulate;
mod snapshot;

use pyo3::prelude::*;

/// The native module, re-exported by `discdiag/__init__.py`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<snapshot::PySnapshot>()?;
    m.add_function(wrap_pyfunction!(snapshot::read, m)?)?;
    m.add_function(wrap_pyfunction!(snapshot::from_arrow, m)?)?;
    m.add_function(wrap_pyfunction!(global::sigma, m)?)?;
    m.add_function(wrap_pyfunction!(global::vertical, m)?)?;
    m.add_function(wrap_pyfunction!(global::vr_map, m)?)?;
    m.add_function(wrap_pyfunction!(global::mach, m)?)?;
    m.add_function(wrap_pyfunction!(global::mdot, m)?)?;
    m.add_function(wrap_pyfunction!(global::fit_alpha, m)?)?;
    m.add_function(wrap_pyfunction!(global::reynolds, m)?)?;
    m.add_function(wrap_pyfunction!(global::alpha_cont, m)?)?;
    m.add_function(wrap_pyfunction!(global::profile, m)?)?;
    m.add_function(wrap_pyfunction!(fluct::alpha_rs, m)?)?;
    m.add_function(wrap_pyfunction!(fluct::mach_fluct, m)?)?;
    m.add_function(wrap_pyfunction!(fluct::anisotropy, m)?)?;
    m.add_function(wrap_pyfunction!(fluct::spectrum, m)?)?;
    m.add_function(wrap_pyfunction!(fluct::pdf, m)?)?;
    m.add_function(wrap_pyfunction!(fluct::diffusion, m)?)?;
    m.add_function(wrap_pyfunction!(render::render, m)?)?;
    m.add_function(wrap_pyfunction!(report::report, m)?)?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
