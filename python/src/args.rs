//! Arguments shared by the diagnostics, as the command line takes them:
//! the centre, the EOS override, radial bins, the artificial viscosity.

use discdiag_analysis::grid::{Centre, RSpec};
use discdiag_analysis::meta::{LocallyIsothermal, RadiusGeometry};
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::error;

/// `centre`: `None` or "auto" (the sink when the file has one, else the
/// origin), "com", "sink", a string "X,Y,Z" or three numbers.
pub fn centre(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Centre> {
    let Some(obj) = obj else {
        return Ok(Centre::Auto);
    };
    if obj.cast::<PyString>().is_ok() {
        return obj
            .extract::<String>()?
            .parse()
            .map_err(|e: discdiag_analysis::Error| error::arg(e.to_string()));
    }
    let [x, y, z]: [f64; 3] = obj.extract().map_err(|_| {
        error::arg("centre: expected \"auto\", \"com\", \"sink\" or three numbers (x, y, z)")
    })?;
    format!("{x},{y},{z}")
        .parse()
        .map_err(|e: discdiag_analysis::Error| error::arg(e.to_string()))
}

/// The EOS override `cs0`, `q` (c_s = cs0 R^(-q/2), Eq. 12), given
/// together or not at all.
pub fn eos(cs0: Option<f64>, q: Option<f64>) -> PyResult<Option<LocallyIsothermal>> {
    match (cs0, q) {
        (Some(cs0), Some(q)) => LocallyIsothermal::unfloored(cs0, q, RadiusGeometry::Cylindrical)
            .map(Some)
            .map_err(|e| error::arg(format!("cs0, q: {e}"))),
        (None, None) => Ok(None),
        _ => Err(error::arg(
            "cs0 and q replace the header's EOS together: give both",
        )),
    }
}

/// Radial bins.
pub fn rspec(rmin: Option<f64>, rmax: Option<f64>, bins: usize, log: bool) -> RSpec {
    RSpec {
        rmin,
        rmax,
        bins,
        log,
    }
}

/// The artificial viscosity `av` ("mg83" or "mu96") with `alpha` and
/// `beta`, given together with `alpha` or not at all.
pub fn viscosity(
    av: Option<&str>,
    alpha: Option<f64>,
    beta: f64,
) -> PyResult<Option<ArtificialViscosity>> {
    match (av, alpha) {
        (None, None) => Ok(None),
        (Some(kind), Some(alpha)) => {
            let kind: AvKind = kind.parse().map_err(|e| error::arg(format!("av: {e}")))?;
            ArtificialViscosity::new(kind, alpha, beta)
                .map(Some)
                .map_err(|e| error::arg(format!("av: {e}")))
        }
        _ => Err(error::arg("av and alpha go together: give both")),
    }
}
