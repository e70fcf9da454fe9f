//! `discdiag.render`: an image of a snapshot as a NumPy array, with the
//! keyword arguments of `discdiag render`.

use std::path::PathBuf;

use discdiag_analysis::io;
use discdiag_analysis::plot::figures::{self, Scales};
use discdiag_analysis::render::{self as render_, Mode, View};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::output::{Frame, emit};
use crate::snapshot::input;
use crate::{args, error, run};

/// `view`: "face", "edge", a string "AX,AY,AZ" or three angles in degrees.
fn view(obj: Option<&Bound<'_, PyAny>>) -> PyResult<View> {
    let Some(obj) = obj else {
        return Ok(View::Face);
    };
    let text = if obj.cast::<PyString>().is_ok() {
        obj.extract::<String>()?
    } else {
        let [a, b, c]: [f64; 3] = obj.extract().map_err(|_| {
            error::arg("view: expected \"face\", \"edge\" or three angles in degrees")
        })?;
        format!("{a},{b},{c}")
    };
    text.parse()
        .map_err(|e: discdiag_analysis::Error| error::arg(e.to_string()))
}

/// `slice`: a depth (a number) or a string "z=Z".
fn slice(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
    match obj.extract::<f64>() {
        Ok(z) if z.is_finite() => Ok(z),
        Ok(z) => Err(error::arg(format!(
            "bad slice `{z}`: expected a finite number"
        ))),
        Err(_) => {
            render_::parse_slice(&obj.extract::<String>()?).map_err(|e| error::arg(e.to_string()))
        }
    }
}

/// `extent`: one number W, two A, B or four X0, X1, Y0, Y1.
fn extent(obj: &Bound<'_, PyAny>) -> PyResult<[f64; 4]> {
    let v = match obj.extract::<f64>() {
        Ok(w) => vec![w],
        Err(_) => obj
            .extract::<Vec<f64>>()
            .map_err(|_| error::arg("extent: expected 1, 2 or 4 numbers"))?,
    };
    render_::extent(&v).map_err(|e| error::arg(e.to_string()))
}

/// An image of the snapshot `snap`, as `discdiag render SNAP -o map.npy`
/// makes it: a float64 array of shape `(ny, nx)`, row 0 at the bottom of
/// the image (`plt.imshow(a, origin="lower")`), in code units (G =
/// M_star = R0 = 1).
///
/// - Column (the default, `column=True`): for `quantity="rho"` the surface
///   density Σ(x, y) = Σ_j m_j F(|x - x_j| / h_j) / h_j², with F the exact
///   line-of-sight integral of the cubic spline (Eq. 2), code units of
///   mass per area; for any other quantity its mass-weighted mean along the
///   line of sight.
/// - `slice=Z` (or "z=Z"): the SPH interpolant Σ_j (m_j / rho_j) A_j W at
///   the plane z′ = Z of the view (for rho, Σ_j m_j W), unnormalised, or
///   with `normalise=True` divided by Σ_j (m_j / rho_j) W.
///
/// Each pixel holds the average of the field over its area: a particle
/// smaller than a pixel puts its whole weight into the pixels it overlaps,
/// so a column-density image times the pixel area adds up to the mass of
/// the particles inside it.
///
/// `quantity`: "rho" or an expression over columns as for `profile`
/// (e.g. "vR", "vphi", "vz", "h/H"). `view`: "face" (x-y), "edge" (x-z)
/// or three rotation angles in degrees about x, then y, then z. `pixels`
/// along the longer side (square pixels). `extent` about the centre in
/// image coordinates: W for [-W, W]², (A, B) for [-A, A] x [-B, B] or
/// (X0, X1, Y0, Y1) (default: every particle's kernel). `output`: paths
/// (or one) to write as well, by extension (.png, .svg, .npy, .csv,
/// .parquet, .json); `log` (colours on a log10 scale) and `physical`
/// (axes and colorbar in au, yr, g/cm², g/cm³, km/s) apply to figures.
/// `frame="pyarrow"` or `"polars"` returns the table of pixels (their
/// centres and values) instead, `frame="dict"` the JSON layout (time, x0,
/// y0, dx, nx, ny, values).
#[pyfunction]
#[pyo3(signature = (snap, *, quantity="rho", view=None, slice=None, column=false, normalise=false, pixels=512, extent=None, log=false, physical=false, output=None, centre=None, cs0=None, q=None, frame=None))]
#[allow(clippy::too_many_arguments)]
pub fn render<'py>(
    py: Python<'py>,
    snap: &Bound<'py, PyAny>,
    quantity: &str,
    view: Option<&Bound<'py, PyAny>>,
    slice: Option<&Bound<'py, PyAny>>,
    column: bool,
    normalise: bool,
    pixels: usize,
    extent: Option<&Bound<'py, PyAny>>,
    log: bool,
    physical: bool,
    output: Option<&Bound<'py, PyAny>>,
    centre: Option<&Bound<'py, PyAny>>,
    cs0: Option<f64>,
    q: Option<f64>,
    frame: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    let frame = frame
        .map(|f| Frame::parse(Some(f), Frame::Pyarrow))
        .transpose()?;
    let input = input(snap)?;
    let mode = match (slice, column, normalise) {
        (Some(_), true, _) => {
            return Err(error::arg("slice and column exclude each other: give one"));
        }
        (None, _, true) => return Err(error::arg("normalise applies to a slice: give slice=")),
        (Some(z), false, normalised) => Mode::Slice {
            z: self::slice(z)?,
            normalised,
        },
        (None, _, false) => Mode::Column,
    };
    let outputs = output
        .map(|o| args::paths(o, "output"))
        .transpose()?
        .unwrap_or_default();
    for out in &outputs {
        render_::check_output(out).map_err(|e| error::analysis(e, None))?;
    }
    io::refuse_missing_dirs(outputs.iter().map(PathBuf::as_path))
        .map_err(|e| error::analysis(e, None))?;
    io::refuse_inputs(input.path(), outputs.iter().map(PathBuf::as_path))
        .map_err(|e| error::analysis(e, None))?;
    let p = render_::Params {
        centre: args::centre(centre)?,
        quantity: quantity.to_string(),
        view: self::view(view)?,
        mode,
        pixels,
        extent: extent.map(self::extent).transpose()?,
        eos: args::eos(cs0, q)?,
    };
    let img = run::compute(py, move || {
        let columns = p.columns();
        let columns: Option<Vec<&str>> = columns
            .as_ref()
            .map(|c| c.iter().map(String::as_str).collect());
        let snap = input.load(columns.as_deref())?;
        let img = render_::render(&snap, &p).map_err(|e| input.fail(e))?;
        if !outputs.is_empty() {
            let scales =
                Scales::select(snap.meta.units.as_ref(), physical).map_err(|e| input.fail(e))?;
            for out in &outputs {
                render_::write(out, &img, || figures::image(&img, &scales, log))
                    .map_err(|e| error::analysis(e, None))?;
            }
        }
        Ok(img)
    })?;
    match frame {
        Some(f) => emit(py, &img, f),
        None => {
            let (nx, ny) = (img.nx, img.ny);
            Ok(PyArray1::from_vec(py, img.values)
                .reshape([ny, nx])?
                .into_any())
        }
    }
}
