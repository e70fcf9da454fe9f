//! Arguments shared by the diagnostics, as the command line takes them:
//! the centre, the EOS override, radial bins, the artificial viscosity.

use std::path::PathBuf;

use discdiag_analysis::fluct::turbulence::MeanFieldKind;
use discdiag_analysis::global::alpha::Form;
use discdiag_analysis::grid::{Centre, RSpec};
use discdiag_analysis::meta::{LocallyIsothermal, RadiusGeometry};
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind, ViscosityError};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::error;
use crate::output::Frame;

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

/// The mean velocity of a grid cell: "linear" in R across the cell or
/// "cell", the paper's plain cell mean.
pub fn mean_field(s: &str) -> PyResult<MeanFieldKind> {
    s.parse()
        .map_err(|e: discdiag_analysis::Error| error::arg(e.to_string()))
}

/// The value of the keyword `key` named `s` among `choices`; another name
/// is an error that lists theirs.
pub fn choice<T: Clone>(key: &str, s: &str, choices: &[(&str, T)]) -> PyResult<T> {
    if let Some((_, v)) = choices.iter().find(|(name, _)| *name == s) {
        return Ok(v.clone());
    }
    let names: Vec<String> = choices.iter().map(|(n, _)| format!("\"{n}\"")).collect();
    let listed = match names.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => String::new(),
    };
    Err(error::arg(format!("{key} `{s}`: expected {listed}")))
}

/// The model of the alpha_2D fit given as keyword `key`: "derived" (TL02
/// Eq. 11) or "paper" (Eq. 15 as printed).
pub fn form(key: &str, s: &str) -> PyResult<Form> {
    s.parse()
        .map_err(|e: discdiag_analysis::Error| error::arg(format!("{key}: {e}")))
}

/// One `T` or a sequence of them, `None` when `obj` is neither: the form
/// of every keyword that takes one value or a list.
fn one_or_list<'py, T>(obj: &Bound<'py, PyAny>) -> Option<Vec<T>>
where
    T: for<'a> FromPyObject<'a, 'py>,
    Vec<T>: for<'a> FromPyObject<'a, 'py>,
{
    match obj.extract::<T>() {
        Ok(one) => Some(vec![one]),
        Err(_) => obj.extract::<Vec<T>>().ok(),
    }
}

/// One path or a sequence of them, for the keyword `keyword`.
pub fn paths(obj: &Bound<'_, PyAny>, keyword: &str) -> PyResult<Vec<PathBuf>> {
    one_or_list(obj).ok_or_else(|| {
        PyTypeError::new_err(format!(
            "{keyword}: expected a path or a list of paths, not {}",
            obj.get_type().name().map_or("?".into(), |n| n.to_string())
        ))
    })
}

/// Radial bins: `bins` as given (kept as asked), else `default` (over the
/// bulk of the disc, at most one per 40 particles).
pub fn rspec(
    rmin: Option<f64>,
    rmax: Option<f64>,
    bins: Option<usize>,
    default: usize,
    log: bool,
) -> RSpec {
    RSpec {
        rmin,
        rmax,
        bins: bins.unwrap_or(default),
        log,
        exact: bins.is_some(),
    }
}

/// The artificial viscosity replacing the headers': `av` ("mg83" or
/// "mu96") with `alpha` and `beta` where given (else the scheme's
/// defaults, as on the command line); without `av`, none, and then no
/// `alpha` or `beta` either.
pub fn viscosity(
    av: Option<&str>,
    alpha: Option<f64>,
    beta: Option<f64>,
) -> PyResult<Option<ArtificialViscosity>> {
    let kind = av
        .map(str::parse::<AvKind>)
        .transpose()
        .map_err(|e| error::arg(format!("av: {e}")))?;
    ArtificialViscosity::replacing_headers(kind, alpha, beta).map_err(|e| match e {
        ViscosityError::WithoutScheme => error::arg(
            "alpha and beta replace the headers' viscosity with av: give av=\"mg83\" or \"mu96\"",
        ),
        e => error::arg(format!("av: {e}")),
    })
}

/// The radii `R` of the alpha_2D fit: one radius or a list, `None` for
/// `default`.
#[allow(non_snake_case)]
pub fn radii(R: Option<&Bound<'_, PyAny>>, default: &[f64]) -> PyResult<Vec<f64>> {
    match R {
        None => Ok(default.to_vec()),
        Some(r) => {
            one_or_list(r).ok_or_else(|| error::arg("R: expected a radius or a list of radii"))
        }
    }
}

/// The names `obj` gives for the keyword `keyword`: one name or a list of
/// them.
pub fn names(obj: Option<&Bound<'_, PyAny>>, keyword: &str) -> PyResult<Option<Vec<String>>> {
    obj.map(|obj| {
        one_or_list(obj)
            .ok_or_else(|| error::arg(format!("{keyword}: expected a name or a list of names")))
    })
    .transpose()
}

/// The keyword arguments every diagnostic shares, parsed: the centre
/// (`centre`), the EOS override (`cs0`, `q`) and the form of the result
/// (`frame`).
pub struct Common {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// EOS replacing the header's.
    pub eos: Option<LocallyIsothermal>,
    /// What the function returns.
    pub frame: Frame,
}

impl Common {
    /// Parses the shared keywords, `default` the frame when not given.
    pub fn new(
        centre: Option<&Bound<'_, PyAny>>,
        cs0: Option<f64>,
        q: Option<f64>,
        frame: Option<&str>,
        default: Frame,
    ) -> PyResult<Common> {
        Ok(Common {
            centre: self::centre(centre)?,
            eos: eos(cs0, q)?,
            frame: Frame::parse(frame, default)?,
        })
    }
}

/// Defines a diagnostic: a `#[pyfunction]` taking `py`, the snapshot
/// argument, the further positional arguments listed (`[name: type]`) and
/// the keyword arguments listed (`name: type = default`),
/// followed by the shared `centre`, `cs0`, `q` and `frame` (the frame
/// defaulting to `$default`), which the body sees parsed as `$common`
/// ([`Common`]).
macro_rules! diagnostic {
    (
        $(#[$doc:meta])*
        fn $name:ident($py:ident, $snap:ident $(, [$pos:ident : $pty:ty])* $(, $arg:ident : $ty:ty = $value:tt)* $(,)?)
            -> $default:expr, $common:ident $body:block
    ) => {
        $(#[$doc])*
        #[pyfunction]
        #[pyo3(signature = ($snap, $($pos,)* *, $($arg = $value,)* centre=None, cs0=None, q=None, frame=None))]
        #[allow(non_snake_case, clippy::too_many_arguments)]
        pub fn $name<'py>(
            $py: Python<'py>,
            $snap: &Bound<'py, PyAny>,
            $($pos: $pty,)*
            $($arg: $ty,)*
            centre: Option<&Bound<'py, PyAny>>,
            cs0: Option<f64>,
            q: Option<f64>,
            frame: Option<&str>,
        ) -> PyResult<Bound<'py, PyAny>> {
            let $common = $crate::args::Common::new(centre, cs0, q, frame, $default)?;
            $body
        }
    };
}
pub(crate) use diagnostic;

/// Defines a diagnostic (as [`diagnostic!`]) whose first keyword arguments
/// are a group it shares with others, followed by its own keyword
/// arguments listed. The body parses the group by calling `$bound()`,
/// where it needs it, so that its arguments are checked in its order:
/// - `fit`: the alpha_2D fit's `R` to `sectors` (of `fit_alpha` and
///   `reynolds`, whose docs say what each means), as `alpha::Params`;
/// - `ring`: the ring of App. A3, `R`, `z`, `points` and `eta` (of
///   `spectrum` and `pdf`), as a `RingParams` about the centre.
macro_rules! diagnostic_with {
    (fit; $($rest:tt)*) => {
        $crate::args::diagnostic_with! {
            @group [
                R: Option<&Bound<'py, PyAny>> = None,
                dR: f64 = 0.2,
                nz: usize = 20,
                zmax_in_H: f64 = 2.0,
                form: &str = "derived",
                joint: bool = false,
                min_n: u64 = 10,
                max_rel_err: f64 = 0.3333333333333333,
                min_chi2_p: f64 = 1e-3,
                sectors: usize = 12
            ] |c| -> PyResult<discdiag_analysis::global::alpha::Params> {
                let d = discdiag_analysis::global::alpha::Params::default();
                Ok(discdiag_analysis::global::alpha::Params {
                    centre: c.centre,
                    radii: $crate::args::radii(R, &d.radii)?,
                    dr: dR,
                    nz,
                    zmax_in_h: zmax_in_H,
                    form: $crate::args::form("form", form)?,
                    joint,
                    min_n,
                    max_rel_err,
                    min_chi2_p,
                    sectors,
                    eos: c.eos,
                    ..d
                })
            }
            $($rest)*
        }
    };
    (ring; $($rest:tt)*) => {
        $crate::args::diagnostic_with! {
            @group [
                R: f64 = 2.0,
                z: f64 = 0.0,
                points: usize = 1024,
                eta: Option<f64> = None
            ] |c| -> discdiag_analysis::fluct::ring::RingParams {
                discdiag_analysis::fluct::ring::RingParams {
                    centre: c.centre,
                    r: R,
                    z,
                    points,
                    eta,
                }
            }
            $($rest)*
        }
    };
    (
        @group [$($garg:ident : $gty:ty = $gvalue:tt),*] |$gc:ident| -> $ret:ty $parse:block
        $(#[$doc:meta])*
        fn $name:ident($py:ident, $snap:ident $(, $arg:ident : $ty:ty = $value:tt)* $(,)?)
            -> $default:expr, $common:ident, $bound:ident $body:block
    ) => {
        $crate::args::diagnostic! {
            $(#[$doc])*
            fn $name($py, $snap $(, $garg: $gty = $gvalue)* $(, $arg: $ty = $value)*)
                -> $default, $common {
                let $bound = || -> $ret {
                    let $gc = &$common;
                    $parse
                };
                $body
            }
        }
    };
}
pub(crate) use diagnostic_with;
