//! The fluctuation diagnostics (Arena & Gonzalez 2013, Sect. 3.2, 5, 6,
//! App. A) over a snapshot series: `snaps` is one snapshot or path, or a
//! sequence of them in time order; several make a time average, each value
//! with its standard deviation over time. Paths are read one at a time.

use discdiag_analysis::fluct::diffusion::{self as diffusion_, Tracker};
use discdiag_analysis::fluct::pdf::{self as pdf_, Quantity};
use discdiag_analysis::fluct::spectrum as spectrum_;
use discdiag_analysis::fluct::turbulence::{self, MEAN_RANGE, MeanField};
use discdiag_analysis::snapshot::OneRun;
use pyo3::prelude::*;
use pyo3::types::PyBool;

use crate::args::{diagnostic, diagnostic_with};
use crate::output::{Frame, emit};
use crate::snapshot::{Input, inputs};
use crate::{args, error, run};

/// Reads (when paths) each snapshot of `list` in turn with `columns` and
/// applies `f`, one snapshot in memory at a time; errors name the file.
fn each<T>(
    list: &[Input],
    columns: &[&str],
    mut f: impl FnMut(&discdiag_analysis::Snapshot) -> discdiag_analysis::Result<T>,
) -> PyResult<Vec<T>> {
    let mut run = OneRun::default();
    list.iter()
        .enumerate()
        .map(|(k, i)| f(&*i.load_in(k, Some(columns), &mut run)?).map_err(|e| i.fail(e)))
        .collect()
}

/// The mean fields of a series on the radial axis of the first snapshot.
fn fields(list: &[Input], p: &turbulence::Params) -> PyResult<Vec<MeanField>> {
    let mut out: Vec<MeanField> = Vec::with_capacity(list.len());
    let mut run = OneRun::default();
    for (k, i) in list.iter().enumerate() {
        let snap = i.load_in(k, Some(&["vx"]), &mut run)?;
        let r = out.first().map(MeanField::radial_axis);
        out.push(turbulence::mean_field(&snap, p, r).map_err(|e| i.fail(e))?);
    }
    Ok(out)
}

/// Ma_f of the paper, the mean modulus <|u|> / c_s (Eq. 22).
fn mach_fluct_modulus(grids: &[MeanField]) -> discdiag_analysis::Result<turbulence::MachFluct> {
    turbulence::mach_fluct(grids, turbulence::MachKind::Modulus)
}

/// Generates a function for a reduction of the mean fields (`alpha_rs`,
/// `mach_fluct`, `anisotropy`), which share their arguments.
macro_rules! turbulence_fn {
    ($(#[$doc:meta])* $name:ident, $reduce:path, $frame:expr, $range:expr) => {
        diagnostic! {
            $(#[$doc])*
            fn $name(py, snaps, rmin: Option<f64> = None, rmax: Option<f64> = None, nr: Option<usize> = None, nz: usize = 12, zmax_in_H: f64 = 3.0, min_n: u64 = 10, mean_field: &str = "linear") -> $frame, c {
                let list = inputs(snaps)?;
                let range: (Option<f64>, Option<f64>) = $range;
                let p = turbulence::Params {
                    centre: c.centre,
                    r: args::rspec(rmin.or(range.0), rmax.or(range.1), nr, 30, false),
                    nz,
                    zmax_in_h: zmax_in_H,
                    min_n,
                    mean_field: args::mean_field(mean_field)?,
                    eos: c.eos,
                };
                let r = run::compute(py, move || {
                    $reduce(&fields(&list, &p)?).map_err(|e| error::analysis(e, None))
                })?;
                emit(py, &r, c.frame)
            }
        }
    };
}

turbulence_fn!(
    /// The Reynolds-stress viscosity alpha_RS(R, z) = <u_R u_theta> / c_s^2
    /// (Eq. 18) and the turbulent Reynolds number Re_T = Ma / alpha_RS
    /// (Eq. 19; Figs. 12-14), the fluctuations u about the azimuthal mean
    /// in `nr` x `nz` cells of R (from `rmin` to `rmax`) and z/H (|z/H| <
    /// `zmax_in_H`), cells with fewer than `min_n` particles left out, the
    /// mean velocity of a cell `mean_field="linear"` in R across it or
    /// `"cell"`, the paper's plain cell mean.
    /// Needs `vx vy vz` and an EOS. Returns the table of
    /// `discdiag alpha-rs -o alpha_rs.csv` (one row per cell: R, z, z/H,
    /// the time mean, its std, n); `frame="dict"` gives the JSON layout
    /// with the radial and vertical profiles and Re_T.
    alpha_rs,
    turbulence::alpha_rs,
    Frame::Pyarrow,
    (None, None)
);

turbulence_fn!(
    /// The Mach number of the velocity fluctuations Ma_f = <|u|> / c_s
    /// (Eq. 22; Figs. 17-18) and its components <|u_i|> / c_s on the grid
    /// of `alpha_rs`, with the mass-weighted mean Ma_f over R in [1, 2.5].
    /// Returns by default the dict of `discdiag mach-fluct -o ma_f.json`;
    /// `frame="pyarrow"` or `"polars"` gives its flat table.
    mach_fluct,
    mach_fluct_modulus,
    Frame::Dict,
    (None, None)
);

turbulence_fn!(
    /// The anisotropy vector delta_i = sigma_i^2 / sum_j sigma_j^2 - 1/3
    /// (Eq. 23; Fig. 19) of the fluctuation dispersions averaged
    /// vertically, azimuthally and over R in [`rmin`, `rmax`] (default the
    /// paper's [1, 2.5]), on the grid of `alpha_rs`. Returns by default the
    /// dict of `discdiag anisotropy -o delta.json` (delta_R, delta_theta,
    /// delta_z, sigma_R, sigma_theta, sigma_z, each a time mean and std);
    /// `frame="pyarrow"` or `"polars"` gives its flat table.
    anisotropy,
    turbulence::anisotropy,
    Frame::Dict,
    (Some(MEAN_RANGE.0), Some(MEAN_RANGE.1))
);

diagnostic_with! { ring;
    /// Power spectra P(k) of the velocity fluctuations u_R, u_theta, u_z along
    /// a ring of `points` points at radius `R` and height `z` (Eq. 24, App. A3,
    /// Figs. 20-22): each fluctuation about the mean flow is interpolated by
    /// SPH (h and rho from Eq. A8 with `eta`, default the file's hfact, else
    /// 1.14), Fourier transformed, P(k_m) = 2 |u_m|^2 with k = m / (2 pi R)
    /// (k = 1/lambda). The resolution wavenumber is k_2 = 1/h. `fit_slope`
    /// fits the slope a_2 of P ∝ k^a between k_1 and k_W = 0.094/h (where the
    /// kernel transfer falls to 0.9): `True` with k_1 = k_W/4, or a number for
    /// k_1. Needs `vx vy vz`. Returns the table of
    /// `discdiag spectrum -o p.csv`: columns `k, P_R, P_theta, P_z`, their
    /// stds over time and the kernel's `transfer`; `frame="dict"` gives the
    /// JSON layout with h, k_2, the variances and the slopes.
    fn spectrum(
        py,
        snaps,
        fit_slope: Option<&Bound<'py, PyAny>> = None,
    ) -> Frame::Pyarrow, c, ring {
        let list = inputs(snaps)?;
        let ring = ring();
        // None or False: no fit; True: the default k_1; a number: that k_1.
        let fit: Option<Option<f64>> = match fit_slope {
            None => None,
            Some(f) => match f.cast::<PyBool>() {
                Ok(b) => b.is_true().then_some(None),
                Err(_) => Some(Some(f.extract::<f64>().map_err(|_| {
                    error::arg("fit_slope: expected True or k_1 (a number)")
                })?)),
            },
        };
        let s = run::compute(py, move || {
            let per = each(&list, &["vx", "rho"], |s| {
                spectrum_::snapshot_spectrum(s, &ring)
            })?;
            let fit_k1 = match fit {
                Some(None) => Some(spectrum_::default_k1(&per).map_err(|e| error::analysis(e, None))?),
                Some(k1) => k1,
                None => None,
            };
            let params = spectrum_::Params { ring, fit_k1 };
            spectrum_::average(&per, &params).map_err(|e| error::analysis(e, None))
        })?;
        emit(py, &s, c.frame)
    }
}

diagnostic_with! { ring;
    /// The PDF on the ring of `spectrum` of ln(rho/<rho>) (`quantity="lnrho"`,
    /// rho from Eq. A8 at the ring points) or a_theta/<|a_theta|>
    /// (`quantity="a_theta"`, from `ax ay az`, or computed by the simulator's
    /// force routine, Eq. 1, with the artificial viscosity `av` ("mg83" or
    /// "mu96"), `alpha`, `beta`, default the header's), in `bins` bins, with
    /// its skewness S and kurtosis K (Sect. 3.2; Figs. 23-25) and for lnrho
    /// the log-normal model of Eqs. 25-27 with sigma_p^2 = ln(1 + b^2 Ma^2).
    /// Returns the table of `discdiag pdf -o pdf.csv`: columns
    /// `x, pdf, pdf_std` (and `pdf_lognormal`, Eq. 25); `frame="dict"` gives
    /// the JSON layout with S, K and the model.
    fn pdf(
        py,
        snaps,
        quantity: &str = "lnrho",
        bins: usize = 40,
        b: f64 = 0.5,
        av: Option<&str> = None,
        alpha: Option<f64> = None,
        beta: Option<f64> = None,
    ) -> Frame::Pyarrow, c, ring {
        let list = inputs(snaps)?;
        let quantity = args::choice(
            "quantity",
            quantity,
            &[("lnrho", Quantity::LnRho), ("a_theta", Quantity::ATheta)],
        )?;
        let params = pdf_::Params {
            ring: ring(),
            quantity,
            bins,
            b,
            eos: c.eos,
            av: args::viscosity(av, alpha, beta)?,
        };
        let columns: &'static [&'static str] = match quantity {
            Quantity::LnRho => &["vx", "rho"],
            Quantity::ATheta => &["ax", "vx", "rho"],
        };
        let p = run::compute(py, move || {
            let samples = each(&list, columns, |s| pdf_::sample(s, &params))?;
            pdf_::pdf(&samples, &params).map_err(|e| error::analysis(e, None))
        })?;
        emit(py, &p, c.frame)
    }
}

diagnostic! {
    /// The turbulent diffusion coefficient D_T(t) = ∫_0^t S_zz dt' with
    /// S_zz(t) = <v_z(t) v_z(0)> (Eqs. 20-21, Fig. 15), following by id the
    /// particles of the annulus `R` ± `dR`/2 of the first snapshot through the
    /// sequence `snaps` (time order), also in units of c_s H at `R`; the
    /// asymptotic D_T is the mean over the last third of the times. Needs `id`
    /// and `vx vy vz`. Returns the table of `discdiag diffusion -o dt.csv`:
    /// columns `t, szz, D_T, D_T_over_csH, n`; `frame="dict"` gives the JSON
    /// layout with the asymptotic value.
    fn diffusion(py, snaps, R: f64 = 2.0, dR: f64 = 0.2) -> Frame::Pyarrow, c {
        let list = inputs(snaps)?;
        let params = diffusion_::Params {
            centre: c.centre,
            r: R,
            dr: dR,
            eos: c.eos,
        };
        let d = run::compute(py, move || {
            let columns: &[&str] = &["id", "vz"];
            let Some((first, rest)) = list.split_first() else {
                return Err(error::arg("no snapshots given"));
            };
            let mut run = OneRun::default();
            let mut tracker = Tracker::new(&*first.load_in(0, Some(columns), &mut run)?, &params)
                .map_err(|e| first.fail(e))?;
            for (k, i) in rest.iter().enumerate() {
                tracker
                    .push(&*i.load_in(k + 1, Some(columns), &mut run)?)
                    .map_err(|e| i.fail(e))?;
            }
            tracker.finish().map_err(|e| error::analysis(e, None))
        })?;
        emit(py, &d, c.frame)
    }
}
