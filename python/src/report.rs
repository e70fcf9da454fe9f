//! `discdiag.report`: every diagnostic of the paper on a snapshot series,
//! one directory of tables, figures, summary.json and index.html.

use std::path::PathBuf;

use discdiag_analysis::fluct::ring::RingParams;
use discdiag_analysis::io::ReadOptions;
use discdiag_report::{Params, Quiet};
use pyo3::prelude::*;

use crate::snapshot::parse_format;
use crate::{args, error, run};

/// Runs every diagnostic of the paper on the snapshot files `paths` (one
/// path or a sequence, in time order; a directory stands for its snapshot files in name order,
/// its text, table and figure files left out) and writes the report
/// directory `out`, as
/// `discdiag report PATHS -o OUT` does: `tables/` (CSV and Parquet),
/// `figures/` (PNG and SVG), `summary.json` (the headline numbers:
/// alpha_2D at each fit radius, alpha_cont, Re_eff, alpha_RS, Re_T,
/// Mdot_0, D_T/(c_s H), Ma_f, delta, the spectral slopes, S and K) and
/// `index.html`. An earlier report in `out` is replaced; any other
/// existing directory is refused. Returns `out` as a `pathlib.Path`.
///
/// Keywords as the command line's flags: `R` the fit radii (default
/// [1, 2]), `dR`, `fit_nz`, `fit_form` ("derived", TL02 Eq. 11, or
/// "paper", Eq. 15 as printed); the ring `ring_R`, `ring_z`, `ring_points`
/// and `k1` of the slope fit; the R-(z/H) grid `grid_nr`, `grid_nz` and
/// its `mean_field` ("linear" in R across a cell, or "cell", the paper's
/// plain cell mean);
/// `dt_R` the D_T annulus; `bins` the radial bins of Sigma, Mdot, the v_R
/// map; `tmin` where time averages start (default: after t = 0); `each`,
/// `skip_bad`, `mixed_runs`, `accuracy`, `name`, `physical`; the viscosity `av`, `alpha`,
/// `beta`; the EOS `cs0`, `q`; `centre`; `format` and `ascii_columns` for
/// reading.
#[pyfunction]
#[pyo3(signature = (paths, out, *, R=None, dR=0.2, fit_nz=20, fit_form="derived", ring_R=2.0, ring_z=0.0, ring_points=1024, k1=None, grid_nr=30, grid_nz=12, mean_field="linear", dt_R=2.0, bins=40, tmin=None, each=false, skip_bad=false, mixed_runs=false, av=None, alpha=None, beta=None, name=None, accuracy=false, centre=None, cs0=None, q=None, physical=false, format=None, ascii_columns=None))]
#[allow(non_snake_case, clippy::too_many_arguments)]
pub fn report<'py>(
    py: Python<'py>,
    paths: &Bound<'py, PyAny>,
    out: PathBuf,
    R: Option<&Bound<'py, PyAny>>,
    dR: f64,
    fit_nz: usize,
    fit_form: &str,
    ring_R: f64,
    ring_z: f64,
    ring_points: usize,
    k1: Option<f64>,
    grid_nr: usize,
    grid_nz: usize,
    mean_field: &str,
    dt_R: f64,
    bins: usize,
    tmin: Option<f64>,
    each: bool,
    skip_bad: bool,
    mixed_runs: bool,
    av: Option<&str>,
    alpha: Option<f64>,
    beta: Option<f64>,
    name: Option<String>,
    accuracy: bool,
    centre: Option<&Bound<'py, PyAny>>,
    cs0: Option<f64>,
    q: Option<f64>,
    physical: bool,
    format: Option<&str>,
    ascii_columns: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let ascii_columns = args::names(ascii_columns, "ascii_columns")?;
    let paths = args::paths(paths, "paths")?;
    let d = Params::default();
    let p = Params {
        av: args::viscosity(av, alpha, beta)?,
        read: ReadOptions {
            format: format.map(parse_format).transpose()?,
            columns: None,
            ascii_columns,
        },
        centre: args::centre(centre)?,
        eos: args::eos(cs0, q)?,
        name,
        fit_radii: args::radii(R, &d.fit_radii)?,
        fit_dr: dR,
        fit_nz,
        fit_form: args::form("fit_form", fit_form)?,
        r_bins: bins,
        ring: RingParams {
            r: ring_R,
            z: ring_z,
            points: ring_points,
            ..d.ring
        },
        k1,
        grid_nr,
        grid_nz,
        mean_field: args::mean_field(mean_field)?,
        d_t_r: dt_R,
        tmin,
        each,
        skip_bad,
        mixed_runs,
        physical,
        accuracy,
        ..d
    };
    p.check().map_err(error::report)?;
    let dir = out.clone();
    run::compute(py, move || {
        let files = discdiag_report::inputs::expand(&paths).map_err(error::report)?;
        discdiag_report::report(&files, &dir, &p, &Quiet)
            .map(drop)
            .map_err(error::report)
    })?;
    py.import("pathlib")?.call_method1("Path", (out,))
}
