//! The effective viscosity alpha_2D (Sect. 3.1 (iii c), Sect. 4.4, App. B):
//! a fit of the vertical profile of the radial velocity with the meridional
//! flow of a viscous alpha disc (Takeuchi & Lin 2002, TL02).
//!
//! **The model.** TL02's Eq. 11, written in the paper's convention, is
//!
//! v_R(R, z) = (alpha / 2) c_s(R) H(R) / R [(6p + q - 3) - (9 - 5q) (z/H)^2]
//!
//! with the local c_s(R) and H(R). This is the default ([`Form::Derived`]).
//! The paper's printed Eq. 15,
//!
//! v_R / c_s0 = (alpha / 2) (H(R)/R0) (R/R0)^(-(1+q)/2) [...],
//!
//! does not follow from it: with c_s = c_s0 (R/R0)^(-q/2) (Eq. 12) and
//! H ∝ R^((3-q)/2) (Eq. 13) its radial factor exceeds the derived one by
//! (R/R0)^(1/2), so the two agree at R = R0 only, and a fit with the printed
//! form returns alpha (R/R0)^(-1/2) at other radii. It is available as
//! [`Form::Paper`] (`--form paper`) to reproduce the paper's numbers.
//!
//! **The procedure** (App. B): (i) Sigma(R), rho(z) and v_R(z) at R from the
//! snapshot; (ii) p at R from a fit of Sigma(R), H at R (and at R0 for the
//! printed form, whose c_s0 = H(R0) Omega(R0)) from Gaussian fits of rho(z),
//! q from the equation of state; (iii) alpha_2D by weighted least squares of
//! the v_R(z) profile (sigma_i the standard error of the mean in each z bin,
//! chi^2 of Eq. B1). The model is linear in alpha, so (iii) is solved in
//! closed form; `joint` fits alpha and ln H together by Gauss-Newton.
//! The error of alpha combines the fit's own (scaled by chi^2_red when
//! above 1) with those of p and H propagated through the model.

use polars::prelude::col;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::global::disc::Disc;
use crate::global::fit;
use crate::global::sigma::{self, SigmaProfile};
use crate::global::table::{Diagnostic, Table};
use crate::global::vertical::profile_at;
use crate::grid::{self, Axis, Centre, Origin, RSpec, Weight};
use crate::meta::Eos;
use crate::snapshot::Snapshot;

/// Which radial factor the TL02 profile carries (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// (alpha/2) c_s(R) H(R)/R [...]: TL02 Eq. 11, the default.
    #[default]
    Derived,
    /// (alpha/2) c_s0 H(R)/R0 (R/R0)^(-(1+q)/2) [...]: the paper's Eq. 15 as
    /// printed.
    Paper,
}

/// Parameters of [`fit_alpha`].
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Radii at which alpha_2D is fitted (the paper uses 1 and 2).
    pub radii: Vec<f64>,
    /// Radial width of each annulus.
    pub dr: f64,
    /// Number of z bins of the v_R and rho profiles.
    pub nz: usize,
    /// Half-height of the v_R profile in units of the fitted H.
    pub zmax_in_h: f64,
    /// Model form.
    pub form: Form,
    /// Fit alpha and ln H jointly to the v_R profile.
    pub joint: bool,
    /// Radial bins of the Sigma(R) profile used for p.
    pub sigma_bins: RSpec,
    /// p is fitted over the Sigma bins within this factor of R.
    pub p_window: f64,
    /// z bins of v_R with fewer particles are left out of the fit.
    pub min_n: u64,
    /// A fit whose relative error exceeds this is flagged meaningless.
    pub max_rel_err: f64,
    /// A fit whose chi^2_red exceeds this is flagged meaningless.
    pub max_chi2_red: f64,
    /// Equation of state replacing the snapshot's.
    pub eos: Option<Eos>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            radii: vec![1.0, 2.0],
            dr: 0.2,
            nz: 20,
            zmax_in_h: 2.0,
            form: Form::Derived,
            joint: false,
            sigma_bins: RSpec::over_disc(40, true),
            p_window: 1.5,
            min_n: 10,
            max_rel_err: 1.0 / 3.0,
            max_chi2_red: 3.0,
            eos: None,
        }
    }
}

/// One z bin of the v_R profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct VzBin {
    /// Bin centre.
    pub z: f64,
    /// Mass-weighted mean z^2 of the bin's particles: the model is
    /// evaluated there, which is its average over the bin with the weights
    /// of `vR` (the bracket of Eq. 15 is linear in z^2). At the bin centre
    /// instead it would be off by about (9 - 5q) dz^2 / (12 H^2).
    pub z2: f64,
    /// Mass-weighted <v_R>_theta.
    pub vR: f64,
    /// Its standard error (the sigma_i of Eq. B1).
    pub vR_err: f64,
    /// Number of particles.
    pub n: u64,
}

/// The fit at one radius.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct RadiusFit {
    /// Radius.
    pub R: f64,
    /// Fitted alpha_2D.
    pub alpha_2d: f64,
    /// Its total error (fit, p and H).
    pub alpha_2d_err: f64,
    /// The fit's own error.
    pub alpha_2d_err_fit: f64,
    /// chi^2 per degree of freedom of the v_R fit.
    pub chi2_red: f64,
    /// Surface-density slope at R.
    pub p: f64,
    /// Its error.
    pub p_err: f64,
    /// Temperature slope (from the EOS).
    pub q: f64,
    /// Scale height at R (from rho(z), or from the joint fit).
    pub H: f64,
    /// Its error.
    pub H_err: f64,
    /// Sound speed at R used by the derived form.
    pub cs: f64,
    /// c_s0 = H(R0) Omega(R0) used by the printed form.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cs0: Option<f64>,
    /// Particles in the fitted z bins.
    pub n: u64,
    /// Whether the fit determines alpha (see `note` when not).
    pub meaningful: bool,
    /// Why the fit is meaningless, when it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// The v_R(z) profile that was fitted.
    pub bins: Vec<VzBin>,
}

impl RadiusFit {
    /// The fitted model v_R(z) at this radius, at height z.
    pub fn model(&self, form: Form, z: f64) -> f64 {
        self.alpha_2d
            * shape(
                form,
                self.R,
                z * z,
                self.p,
                self.q,
                self.H,
                self.cs,
                self.cs0,
            )
    }
}

/// alpha_2D at every radius asked, and their mean.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlphaFit {
    /// Per radius.
    pub radii: Vec<RadiusFit>,
    /// Inverse-variance weighted mean over the meaningful radii.
    pub alpha_2d_mean: Option<f64>,
    /// Its error.
    pub alpha_2d_mean_err: Option<f64>,
    /// Model form used.
    pub form: Form,
    /// Whether alpha and H were fitted jointly.
    pub joint: bool,
}

/// The vertical bracket of TL02 Eq. 11 / Eq. 15:
/// (6p + q - 3) - (9 - 5q) (z/H)^2, as a function of z^2 (`z2`): it is
/// linear in z^2, so its average over particles is its value at their mean
/// z^2.
pub fn vertical_bracket(z2: f64, p: f64, q: f64, h: f64) -> f64 {
    (6.0 * p + q - 3.0) - (9.0 - 5.0 * q) * z2 / (h * h)
}

/// The radial amplitude of v_R per unit alpha: (1/2) c_s(R) H(R) / R for
/// the derived form (TL02 Eq. 11), (1/2) c_s0 H(R)/R0 (R/R0)^(-(1+q)/2) for
/// the printed Eq. 15 (R0 = 1).
pub fn radial_amplitude(form: Form, r: f64, q: f64, h: f64, cs: f64, cs0: Option<f64>) -> f64 {
    match form {
        Form::Derived => 0.5 * cs * h / r,
        Form::Paper => 0.5 * cs0.unwrap_or(f64::NAN) * h * r.powf(-0.5 * (1.0 + q)),
    }
}

/// v_R per unit alpha_2D at R, averaged over particles whose mean z^2 is
/// `z2`.
#[allow(clippy::too_many_arguments)]
fn shape(form: Form, r: f64, z2: f64, p: f64, q: f64, h: f64, cs: f64, cs0: Option<f64>) -> f64 {
    radial_amplitude(form, r, q, h, cs, cs0) * vertical_bracket(z2, p, q, h)
}

/// The v_R(z) profile at R in `zmax` bins, leaving out bins with fewer than
/// `min_n` particles.
fn vr_profile(
    snap: &Snapshot,
    origin: Origin,
    r: f64,
    dr: f64,
    zmax: f64,
    nz: usize,
    min_n: u64,
) -> Result<Vec<VzBin>> {
    let lf = grid::frame(snap, origin, &["vR"])?;
    let za = Axis::new(-zmax, zmax, nz, false)?;
    let b = grid::bin(
        lf,
        Axis::around(r, dr)?,
        Some(za),
        &[("vR", col("vR")), ("z2", col("zc") * col("zc"))],
        Weight::Mass,
    )?;
    let bins: Vec<VzBin> = (0..nz)
        .filter_map(|iz| {
            b.cell(0, iz)
                .filter(|c| c.n >= min_n.max(2))
                .map(|c| VzBin {
                    z: za.centre(iz),
                    z2: c.mean[1],
                    vR: c.mean[0],
                    vR_err: c.err[0],
                    n: c.n,
                })
        })
        .filter(|b| b.vR_err > 0.0)
        .collect();
    if bins.len() < 3 {
        return Err(Error::Diagnostic(format!(
            "the v_R profile at R = {r} has {} z bins with at least {min_n} particles, 3 needed: use fewer z bins or a wider annulus",
            bins.len()
        )));
    }
    Ok(bins)
}

/// alpha_2D at each radius of `params.radii` (App. B) and their mean.
pub fn fit_alpha(snap: &Snapshot, params: &Params) -> Result<AlphaFit> {
    if params.radii.is_empty() {
        return Err(Error::Diagnostic("give at least one radius".into()));
    }
    let origin = params.centre.resolve(snap)?;
    let disc = Disc::from_meta(&snap.meta, params.eos);
    let eos = disc.require_eos("alpha_2D")?;
    let sig = sigma::sigma(
        snap,
        &sigma::Params {
            centre: Centre::Point(origin.pos),
            r: params.sigma_bins,
            fit_p: None,
        },
    )?;
    let cs0 = match params.form {
        Form::Derived => None,
        Form::Paper => {
            let v = profile_at(snap, origin, &disc, 1.0, params.dr, params.nz, 3.0)
                .map_err(|e| Error::Diagnostic(format!("H(R0 = 1) for the printed form: {e}")))?;
            Some(v.H * disc.omega(1.0))
        }
    };
    let radii = params
        .radii
        .iter()
        .map(|&r| fit_radius(snap, origin, &disc, eos, &sig, cs0, r, params))
        .collect::<Result<Vec<_>>>()?;
    Ok(AlphaFit::from_radii(radii, params.form, params.joint))
}

impl AlphaFit {
    /// The fits of several radii and their inverse-variance weighted mean
    /// over the meaningful ones.
    pub fn from_radii(radii: Vec<RadiusFit>, form: Form, joint: bool) -> AlphaFit {
        let (mut sw, mut swa) = (0.0, 0.0);
        for f in radii.iter().filter(|f| f.meaningful) {
            let w = 1.0 / (f.alpha_2d_err * f.alpha_2d_err);
            sw += w;
            swa += w * f.alpha_2d;
        }
        let (mean, mean_err) = if sw > 0.0 {
            (Some(swa / sw), Some(1.0 / sw.sqrt()))
        } else {
            (None, None)
        };
        AlphaFit {
            radii,
            alpha_2d_mean: mean,
            alpha_2d_mean_err: mean_err,
            form,
            joint,
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn fit_radius(
    snap: &Snapshot,
    origin: Origin,
    disc: &Disc,
    eos: Eos,
    sig: &SigmaProfile,
    cs0: Option<f64>,
    r: f64,
    params: &Params,
) -> Result<RadiusFit> {
    let vert = profile_at(snap, origin, disc, r, params.dr, params.nz, 3.0)?;
    let slope = sig.slope_at(r, params.p_window)?;
    let q = eos.q;
    let cs = eos.cs(r);
    let bins = vr_profile(
        snap,
        origin,
        r,
        params.dr,
        params.zmax_in_h * vert.H,
        params.nz,
        params.min_n,
    )?;
    let z2: Vec<f64> = bins.iter().map(|b| b.z2).collect();
    let y: Vec<f64> = bins.iter().map(|b| b.vR).collect();
    let s: Vec<f64> = bins.iter().map(|b| b.vR_err).collect();
    let solve = |p: f64, h: f64| -> Result<fit::ScaleFit> {
        let g: Vec<f64> = z2
            .iter()
            .map(|&z2i| shape(params.form, r, z2i, p, q, h, cs, cs0))
            .collect();
        fit::scale(&g, &y, &s)
    };
    let (alpha, fit_err, chi2_red, h, h_err) = if params.joint {
        let model = |pv: &[f64], z2i: f64| {
            let h = pv[1].exp();
            let amp = radial_amplitude(params.form, r, q, h, cs, cs0);
            let br = vertical_bracket(z2i, slope.p, q, h);
            let f = pv[0] * amp * br;
            // d amp / d ln H = amp (both forms are linear in H);
            // d bracket / d ln H = 2 (9 - 5q) z^2 / H^2.
            let d_ln_h = pv[0] * amp * (br + 2.0 * (9.0 - 5.0 * q) * z2i / (h * h));
            (f, vec![amp * br, d_ln_h])
        };
        let start = solve(slope.p, vert.H)?;
        let f = fit::gauss_newton(&model, &z2, &y, &s, &[start.a, vert.H.ln()])?;
        let h = f.params[1].exp();
        (f.params[0], f.err(0), f.chi2_red, h, h * f.err(1))
    } else {
        let f = solve(slope.p, vert.H)?;
        (f.a, f.a_err, f.chi2_red, vert.H, vert.H_err)
    };
    // Propagate the errors of p (and of H, when H is not a fit parameter)
    // by re-solving at p ± sigma_p and H ± sigma_H.
    let dp = (solve(slope.p + slope.p_err, h)?.a - solve(slope.p - slope.p_err, h)?.a) / 2.0;
    let dh = if params.joint {
        0.0
    } else {
        (solve(slope.p, h + h_err)?.a - solve(slope.p, h - h_err)?.a) / 2.0
    };
    let err = (fit_err * fit_err + dp * dp + dh * dh).sqrt();
    let note = meaningless(alpha, err, chi2_red, params);
    Ok(RadiusFit {
        R: r,
        alpha_2d: alpha,
        alpha_2d_err: err,
        alpha_2d_err_fit: fit_err,
        chi2_red,
        p: slope.p,
        p_err: slope.p_err,
        q,
        H: h,
        H_err: h_err,
        cs,
        cs0,
        n: bins.iter().map(|b| b.n).sum(),
        meaningful: note.is_none(),
        note,
        bins,
    })
}

/// Why a fit does not determine alpha_2D (the paper could not fit its
/// alpha = 0.1 runs), or `None` when it does.
fn meaningless(alpha: f64, err: f64, chi2_red: f64, params: &Params) -> Option<String> {
    if alpha <= 0.0 {
        Some(format!(
            "alpha_2D = {alpha:.3e} is not positive: the v_R profile is not the TL02 flow"
        ))
    } else if err > params.max_rel_err * alpha {
        Some(format!(
            "relative error {:.2} exceeds {:.2}: the noise swamps the meridional flow",
            err / alpha,
            params.max_rel_err
        ))
    } else if chi2_red > params.max_chi2_red {
        Some(format!(
            "chi2_red = {chi2_red:.2} exceeds {:.2}: the model does not describe the profile",
            params.max_chi2_red
        ))
    } else {
        None
    }
}

impl Diagnostic for AlphaFit {
    fn table(&self) -> Table {
        let col = |f: fn(&RadiusFit) -> f64| self.radii.iter().map(f).collect::<Vec<_>>();
        Table::default()
            .f64("R", col(|f| f.R))
            .f64("alpha_2d", col(|f| f.alpha_2d))
            .f64("alpha_2d_err", col(|f| f.alpha_2d_err))
            .f64("chi2_red", col(|f| f.chi2_red))
            .f64("p", col(|f| f.p))
            .f64("H", col(|f| f.H))
            .u64("n", self.radii.iter().map(|f| f.n).collect())
            .u64(
                "meaningful",
                self.radii.iter().map(|f| u64::from(f.meaningful)).collect(),
            )
    }
}
