//! The global-flow diagnostics (Arena & Gonzalez 2013, Sect. 3.1, 4,
//! App. B), one function each, with the command line's flags as keyword
//! arguments. Each takes a `Snapshot` or a path; code units throughout
//! (G = M_star = R0 = 1).

use discdiag_analysis::global::alpha;
use discdiag_analysis::global::alpha_cont as alpha_cont_;
use discdiag_analysis::global::vrmap;
use discdiag_analysis::global::{mach as mach_, mdot as mdot_, profile as profile_};
use discdiag_analysis::global::{reynolds as reynolds_, sigma as sigma_, vertical as vertical_};
use discdiag_analysis::grid::Weight;
use discdiag_analysis::snapshot::OneRun;
use discdiag_sim::viscosity::AvKind;
use pyo3::prelude::*;

use crate::args::{diagnostic, diagnostic_with};
use crate::output::{Frame, emit};
use crate::snapshot::{distinct, input, inputs};
use crate::{args, error, run};

diagnostic! {
    /// Surface density Sigma(R) = M_annulus / (pi (R_hi^2 - R_lo^2)) (Eq. 14)
    /// in radial annuli, with its Poisson error, and with `fit_p` the local
    /// slope p(R) of Sigma ∝ R^-p fitted over the annuli within that factor of
    /// each R.
    ///
    /// Bins: `bins` annuli from `rmin` to `rmax` (default: the bulk of the
    /// disc, the 0.2 % of particles at either end left out), logarithmic with
    /// `log`. `bins` given is kept as asked; by default 40 (`nr` of the
    /// fluctuation grids 30), at most one per 40 particles when both edges
    /// are defaulted. The other radial diagnostics bin the same way. Returns the table of `discdiag sigma -o sigma.csv`: columns
    /// `R_lo, R_hi, R, sigma, sigma_err, n` (and `p, p_err`), Sigma in code
    /// units of mass per area.
    fn sigma(
        py,
        snap,
        rmin: Option<f64> = None,
        rmax: Option<f64> = None,
        bins: Option<usize> = None,
        log: bool = false,
        fit_p: Option<f64> = None,
    ) -> Frame::Pyarrow, c {
        let p = sigma_::Params {
            centre: c.centre,
            r: args::rspec(rmin, rmax, bins, 40, log),
            fit_p,
        };
        run::diagnose(py, input(snap)?, Some(&[]), c.frame, move |snap| sigma_::sigma(snap, &p))
    }
}

diagnostic! {
    /// The vertical density profile rho(R_s, z) in the annulus R = `R` ± `dR`/2
    /// and its Gaussian scale height H (Eq. 9; Poisson maximum-likelihood fit
    /// over |z| < `zmax_in_H` first-guess H in `nz` bins, Fisher error),
    /// against the analytic H = c_s / Omega (Eq. 13) when the EOS is known.
    ///
    /// With `all_R`, H(R) in every annulus of the radial bins (`rmin`, `rmax`,
    /// `bins`, `log`) instead. Returns by default the dict of
    /// `discdiag vertical -o v.json` (R, H, H_err, chi2_red, H_analytic, n and
    /// the z bins with rho, rho_err, n); `frame="pyarrow"` or `"polars"` gives
    /// its flat table. Lengths in code units (R0 = 1).
    fn vertical(
        py,
        snap,
        R: f64 = 1.0,
        dR: f64 = 0.2,
        nz: usize = 30,
        zmax_in_H: f64 = 3.0,
        all_R: bool = false,
        rmin: Option<f64> = None,
        rmax: Option<f64> = None,
        bins: Option<usize> = None,
        log: bool = false,
    ) -> Frame::Dict, c {
        let input = input(snap)?;
        let (centre, eos) = (c.centre, c.eos);
        if all_R {
            let p = vertical_::AllParams {
                centre,
                r: args::rspec(rmin, rmax, bins, 40, log),
                nz,
                zmax_in_h: zmax_in_H,
                eos,
            };
            return run::diagnose(py, input, Some(&[]), c.frame, move |snap| {
                vertical_::scale_heights(snap, &p)
            });
        }
        let p = vertical_::Params {
            centre,
            r: R,
            dr: dR,
            nz,
            zmax_in_h: zmax_in_H,
            eos,
        };
        run::diagnose(py, input, Some(&[]), c.frame, move |snap| {
            vertical_::vertical(snap, &p)
        })
    }
}

diagnostic! {
    /// The azimuthally averaged radial velocity <v_R>_theta(R, z) of the
    /// meridional flow (Sect. 3.1 (ii a), Fig. 3) on `nr` x `nz` cells from
    /// `rmin` to `rmax` and |z| < `zmax` (default: `zmax_in_H` times H at the
    /// outer edge); cells with fewer than `min_n` particles are left out.
    /// Needs `vx vy vz`. Returns the table of `discdiag vr-map -o vr.csv`:
    /// columns `R, z, vR, vR_err, n`, velocities in code units (v_K(R0) = 1).
    fn vr_map(
        py,
        snap,
        rmin: Option<f64> = None,
        rmax: Option<f64> = None,
        nr: Option<usize> = None,
        nz: usize = 30,
        zmax: Option<f64> = None,
        zmax_in_H: f64 = 3.0,
        min_n: u64 = 2,
    ) -> Frame::Pyarrow, c {
        let input = input(snap)?;
        let p = vrmap::Params {
            centre: c.centre,
            r: args::rspec(rmin, rmax, nr, 40, false),
            nz,
            zmax,
            zmax_in_h: zmax_in_H,
            min_n,
            eos: c.eos,
        };
        run::diagnose(py, input, Some(&["vx"]), c.frame, move |snap| {
            vrmap::vr_map(snap, &p)
        })
    }
}

diagnostic! {
    /// The midplane Mach number Ma(R) = <|v|> / c_s (Sect. 4.2.2) of the
    /// particles with |z| < `zmid_in_H` analytic H(R), in radial bins, with
    /// the Keplerian estimate v_K / c_s. Needs `vx vy vz` and an EOS (the
    /// header's, or `cs0` and `q`). Returns the table of
    /// `discdiag mach -o mach.csv`: columns `R, mach, mach_err, mach_kepler, n`.
    fn mach(
        py,
        snap,
        rmin: Option<f64> = None,
        rmax: Option<f64> = None,
        bins: Option<usize> = None,
        log: bool = false,
        zmid_in_H: f64 = 0.5,
    ) -> Frame::Pyarrow, c {
        let input = input(snap)?;
        let p = mach_::Params {
            centre: c.centre,
            r: args::rspec(rmin, rmax, bins, 40, log),
            zmid_in_h: zmid_in_H,
            eos: c.eos,
        };
        run::diagnose(py, input, Some(&["vx"]), c.frame, move |snap| {
            mach_::mach(snap, &p)
        })
    }
}

diagnostic! {
    /// The accretion rate Mdot(R) = -2 pi R Sigma <v_R> (Sect. 4.3.2, Fig. 6;
    /// > 0 is accretion) in radial bins, and the radius R_t where it changes
    /// sign; with `central`, the central rate Mdot_0(t) (Sect. 4.3.1) from the
    /// accreted mass of successive snapshots (`snaps` a sequence in time
    /// order). Returns the table of `discdiag mdot -o mdot.csv`: columns
    /// `R, mdot, mdot_err, sigma, vR, vR_err, n` (with `central`: `t, mdot0`),
    /// code units of mass per time (`frame="dict"` adds the Msun/yr factor and
    /// R_t).
    fn mdot(
        py,
        snaps,
        rmin: Option<f64> = None,
        rmax: Option<f64> = None,
        bins: Option<usize> = None,
        log: bool = false,
        central: bool = false,
    ) -> Frame::Pyarrow, c {
        let list = inputs(snaps)?;
        if central {
            let profile = run::compute(py, move || {
                let mut run = OneRun::default();
                let metas = list
                    .iter()
                    .enumerate()
                    .map(|(k, i)| i.load_in(k, Some(&[]), &mut run).map(|s| s.meta.clone()))
                    .collect::<PyResult<Vec<_>>>()?;
                mdot_::central(&metas).map_err(|e| error::analysis(e, None))
            })?;
            return emit(py, &profile, c.frame);
        }
        let [input] = <[_; 1]>::try_from(list)
            .map_err(|_| error::arg("several snapshots are only read with central=True"))?;
        let p = mdot_::Params {
            centre: c.centre,
            r: args::rspec(rmin, rmax, bins, 40, log),
        };
        run::diagnose(py, input, Some(&["vx"]), c.frame, move |snap| {
            mdot_::mdot(snap, &p)
        })
    }
}

/// The one snapshot of a diagnostic that takes one.
fn one(snaps: &Bound<'_, PyAny>, what: &str) -> PyResult<crate::snapshot::Input> {
    let list = inputs(snaps)?;
    let n = list.len();
    <[_; 1]>::try_from(list)
        .map(|[i]| i)
        .map_err(|_| error::arg(format!("{what} takes one snapshot ({n} given)")))
}

diagnostic_with! { fit;
    /// The effective viscosity alpha_2D (App. B, Fig. 8): the TL02 meridional
    /// flow v_R(z) = (alpha/2) c_s H/R [(6p + q - 3) - (9 - 5q) z^2/H^2]
    /// (Eq. 15 with the derived radial factor; `form="paper"` takes Eq. 15 as
    /// printed) fitted to the v_R(z) profile of the annulus `R` ± `dR`/2 in
    /// `nz` bins over |z| < `zmax_in_H` H, with p from Sigma(R) (Eq. 14) and H
    /// from Eq. 9; `joint` fits alpha and ln H together. A fit whose relative
    /// error exceeds `max_rel_err` or whose chi-squared p-value (against the jackknife covariance) is below `min_chi2_p` is
    /// flagged meaningless, with the reason in its `note`.
    ///
    /// `R` is one radius or a list (default [1, 2], the paper's). `snaps` is
    /// one snapshot or path, or a sequence of them (each once): the fit is of
    /// the v_R(z) profile averaged over all of them, its error from the
    /// jackknife over `sectors` azimuthal sectors and the snapshots, as
    /// `discdiag fit-alpha SNAP...`. Needs `vx vy vz` and an EOS.
    /// Returns by default the dict of `discdiag fit-alpha -o fit.json`
    /// (radii with alpha_2d, alpha_2d_err, chi2_red, p, q, H, cs, n,
    /// meaningful, note and the v_R bins; alpha_2d_mean and its error);
    /// `frame="pyarrow"` or `"polars"` gives its flat table.
    fn fit_alpha(py, snaps) -> Frame::Dict, c, fit {
        let list = inputs(snaps)?;
        distinct(&list)?;
        let p = fit()?;
        let f = run::compute(py, move || {
            let mut series = alpha::SeriesFit::new(&p);
            let mut run = OneRun::default();
            for (k, i) in list.iter().enumerate() {
                series
                    .push(&*i.load_in(k, Some(&["vx"]), &mut run)?)
                    .map_err(|e| i.fail(e))?;
            }
            series.finish().map_err(|e| error::analysis(e, None))
        })?;
        emit(py, &f, c.frame)
    }
}

diagnostic_with! { fit;
    /// The effective Reynolds number Re_eff = Ma / alpha_2D (Eq. 16) at the
    /// radii of the alpha_2D fit (same arguments as `fit_alpha`), Ma the
    /// midplane Mach number over |z| < `zmid_in_H` H. Returns the table of
    /// `discdiag reynolds -o re.csv`: columns
    /// `R, mach, mach_err, alpha_2d, alpha_2d_err, re, re_err, meaningful`.
    fn reynolds(py, snaps, zmid_in_H: f64 = 0.5) -> Frame::Pyarrow, c, fit {
        let input = one(snaps, "reynolds")?;
        let p = reynolds_::Params {
            alpha: fit()?,
            zmid_in_h: zmid_in_H,
        };
        run::diagnose(py, input, Some(&["vx"]), c.frame, move |snap| {
            reynolds_::reynolds(snap, &p)
        })
    }
}

diagnostic! {
    /// The continuum viscosity of the artificial viscosity,
    /// alpha_cont(R) = k alpha <h> / H with k = 1/10 for Mu96 (Eq. 7) and 1/20
    /// for MG83 (Eq. 8), <h> the mean smoothing length of each annulus and H
    /// the semi-thickness c_s / Omega_K of Eq. 10 (without an EOS, the
    /// scale height fitted to rho(z), Eq. 9, `nz` z bins). `av` ("mg83" or "mu96") and
    /// `alpha` default to the header's. Returns the table of
    /// `discdiag alpha-cont -o ac.csv`: columns
    /// `R, h_mean, h_mean_err, H, H_err, alpha_cont, alpha_cont_err, n`.
    fn alpha_cont(
        py,
        snap,
        rmin: Option<f64> = None,
        rmax: Option<f64> = None,
        bins: Option<usize> = None,
        log: bool = false,
        av: Option<&str> = None,
        alpha: Option<f64> = None,
        nz: usize = 30,
    ) -> Frame::Pyarrow, c {
        let input = input(snap)?;
        let av = av
            .map(|s| {
                s.parse::<AvKind>()
                    .map_err(|e| error::arg(format!("av: {e}")))
            })
            .transpose()?;
        let p = alpha_cont_::Params {
            centre: c.centre,
            r: args::rspec(rmin, rmax, bins, 40, log),
            av,
            alpha,
            nz,
            eos: c.eos,
        };
        run::diagnose(py, input, Some(&[]), c.frame, move |snap| {
            alpha_cont_::alpha_cont(snap, &p)
        })
    }
}

diagnostic! {
    /// The radial profile (or with `map` the R-z map on `bins` x `nz` cells,
    /// |z| < `zmax` or `zmax_in_H` H at the outer edge) of any column or
    /// expression, azimuthally averaged (mass-weighted, or `weight="none"`)
    /// with its standard error. `quantity` is a column or an expression over
    /// columns, e.g. "rho", "h/H", "vz^2", "vtheta - vK" (columns:
    /// x y z vx vy vz m h rho ax ay az R theta zc vR vtheta r v cs H vK Omega;
    /// functions: sqrt abs ln log10 exp). Returns the table of
    /// `discdiag profile -o p.csv`: columns `R, mean, err, n` (`R, z, mean,
    /// err, n` for a map).
    fn profile(
        py,
        snap,
        [quantity: String],
        map: bool = false,
        weight: &str = "mass",
        rmin: Option<f64> = None,
        rmax: Option<f64> = None,
        bins: Option<usize> = None,
        log: bool = false,
        nz: usize = 30,
        zmax: Option<f64> = None,
        zmax_in_H: f64 = 3.0,
    ) -> Frame::Pyarrow, c {
        let input = input(snap)?;
        let weight = args::choice(
            "weight",
            weight,
            &[("mass", Weight::Mass), ("none", Weight::None)],
        )?;
        let p = profile_::Params {
            centre: c.centre,
            quantity,
            map,
            weight,
            r: args::rspec(rmin, rmax, bins, 40, log),
            nz,
            zmax,
            zmax_in_h: zmax_in_H,
            eos: c.eos,
        };
        // The expression may read any column: load all the file holds.
        run::diagnose(py, input, None, c.frame, move |snap| {
            profile_::profile(snap, &p)
        })
    }
}
