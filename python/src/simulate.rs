//! `discdiag.simulate`: a run of the SPH simulator, as `discdiag
//! simulate` makes it.

use std::path::PathBuf;

use discdiag_analysis::io::ReadOptions;
use discdiag_report::Quiet;
use discdiag_report::run::from::Physics;
use discdiag_report::run::simulate::{Job, Request};
use discdiag_sim::eos::RadiusGeometry;
use discdiag_sim::scene::SceneKind;
use discdiag_sim::state::StepMode;
use discdiag_sim::viscosity::AvKind;
use pyo3::prelude::*;

use crate::snapshot::parse_format;
use crate::{args, error, run};

/// Runs the SPH simulator (the paper's Sect. 2 numerics) and writes its
/// snapshots `snap_KKKKK.h5` (native HDF5, code units G = M_star = R0 = 1),
/// `timeseries.csv` and `run.json` into `out`, as `discdiag simulate -o
/// OUT` does; returns `out` as a `pathlib.Path`.
///
/// Keywords as the command line's flags: `scene` ("disc", the paper's
/// reference disc of Sect. 2.2; "sod"; "ring"), `n` particles, `tmax`
/// the end time and `dt_out` the time between snapshots (code units; one
/// orbit at R = 1 is 2 pi), the viscosity `av` ("mg83", Eqs. 4-5, or
/// "mu96", Eq. 6) with `alpha` and `beta`, `seed`, `threads`,
/// `global_dt`, `relax` (orbits at R = 1 of relaxation with a drag on v_R
/// and v_z before t = 0), `replace` (an earlier run in `out`).
/// `from_` starts from the particles of any snapshot read (a Phantom
/// dump, GADGET, a discdiag snapshot) with its header's physics, which
/// `star_mass`, `accretion_radius`, `cs0`, `q` (Eqs. 11-12) and
/// `eos_radius` override, read as `format` and `ascii_columns` say (as
/// `read` takes them); `restart` continues the run of one of its
/// snapshots.
#[pyfunction]
#[pyo3(signature = (out, *, scene=None, n=None, tmax=None, dt_out=None, av=None, alpha=None, beta=None, seed=None, threads=None, global_dt=false, relax=None, from_=None, restart=None, star_mass=None, accretion_radius=None, cs0=None, q=None, eos_radius=None, replace=false, format=None, ascii_columns=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    out: PathBuf,
    scene: Option<&str>,
    n: Option<usize>,
    tmax: Option<f64>,
    dt_out: Option<f64>,
    av: Option<&str>,
    alpha: Option<f64>,
    beta: Option<f64>,
    seed: Option<u64>,
    threads: Option<usize>,
    global_dt: bool,
    relax: Option<f64>,
    from_: Option<PathBuf>,
    restart: Option<PathBuf>,
    star_mass: Option<f64>,
    accretion_radius: Option<f64>,
    cs0: Option<f64>,
    q: Option<f64>,
    eos_radius: Option<&str>,
    replace: bool,
    format: Option<&str>,
    ascii_columns: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let ascii_columns = args::names(ascii_columns, "ascii_columns")?;
    let bad = |e: &dyn std::fmt::Display| error::arg(e.to_string());
    if from_.is_none() && (format.is_some() || ascii_columns.is_some()) {
        return Err(error::arg(
            "format and ascii_columns name how to read the from_ snapshot; give from_",
        ));
    }
    let job = match (from_, restart) {
        (Some(_), Some(_)) => return Err(error::arg("from_ and restart exclude each other")),
        (Some(path), None) => Job::From {
            path,
            read: ReadOptions {
                format: format.map(parse_format).transpose()?,
                columns: None,
                ascii_columns,
            },
        },
        (None, Some(p)) => Job::Restart(p),
        (None, None) => Job::New,
    };
    let request = Request {
        job,
        scene: scene
            .map(str::parse::<SceneKind>)
            .transpose()
            .map_err(|e| bad(&e))?,
        n,
        tmax,
        dt_out,
        av: av
            .map(str::parse::<AvKind>)
            .transpose()
            .map_err(|e| bad(&e))?,
        alpha,
        beta,
        seed,
        threads,
        mode: if global_dt {
            StepMode::Global
        } else {
            StepMode::Block
        },
        physics: Physics {
            star_mass,
            accretion_radius,
            cs0,
            q,
            eos_radius: eos_radius
                .map(str::parse::<RadiusGeometry>)
                .transpose()
                .map_err(|e| bad(&e))?,
        },
        relax,
        replace,
        ..Request::new(out.clone())
    };
    run::compute(py, move || {
        discdiag_report::run::simulate::run(&request, &Quiet)
            .map(drop)
            .map_err(error::report)
    })?;
    py.import("pathlib")?.call_method1("Path", (out,))
}
