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
//! **The procedure** (App. B), per snapshot ([`sample`]): (i) Sigma(R),
//! rho(z) and v_R(z) at R; (ii) p at R from a fit of Sigma(R), H at R (and
//! at R0 for the printed form, whose c_s0 = H(R0) Omega(R0)) from fits of
//! rho(z), q from the equation of state. Then over the snapshots given
//! ([`fit_samples`]): (iii) alpha_2D by weighted least squares of the
//! time-averaged v_R(z) profile (the chi^2 of Eq. B1) with the means of p
//! and H. The model is linear in alpha, so (iii) is solved in closed form;
//! `joint` fits alpha and ln H together by Gauss-Newton.
//!
//! **Averaging and errors from the data.** One snapshot is one noisy sample
//! of the flow, and its particles are not independent: the SPH kernel
//! (2h, about 1-2 H) correlates the velocities of neighbours, so the z bins
//! of the profile share noise and the standard error of each bin mean,
//! which treats every particle as independent, understates it. So each
//! snapshot contributes, per azimuthal sector of the annulus and per z bin,
//! additive sums (mass, mass v_R, mass z^2 and the mass^2 sums of the
//! per-particle errors); the fit pools them into one averaged profile and
//! takes the error of alpha from the scatter of the data themselves by a
//! delete-one jackknife of the fitted alpha: alpha is fitted again with
//! each group of particles left out, which counts the correlation of
//! neighbouring particles and of neighbouring z bins without a model of it.
//! The groups are of two kinds:
//!
//! - the (snapshot, sector) cells. A sector (default 12 of them, 0.52 wide
//!   at R = 1) must be several kernel widths 2h wide, so that the noise of
//!   neighbouring cells is nearly independent (the correlated strip along
//!   their common edge is a small part of each);
//! - with several snapshots, the snapshots themselves. Their groups count
//!   what all the sectors of a snapshot share and a cell cannot see: a
//!   change of the flow of the whole annulus from one snapshot to the next
//!   (time variability).
//!
//! The variance of alpha is the larger of the two jackknife variances: the
//! cells' has many degrees of freedom, the snapshots' counts axisymmetric
//! changes (when the snapshots differ only by local noise the two estimate
//! one variance, and the larger is on average somewhat above it: a
//! conservative error). Both take the snapshots as independent samples, so
//! they must be further apart than the time over which the flow's
//! fluctuations stay correlated; closer snapshots give too small an error.
//! p and H are measured per snapshot on the whole annulus (a sector holds
//! too few particles for the fits), so the groups do not re-fit them: the
//! fit takes their means over the snapshots, and the error of those (the
//! mean of the snapshots' errors: successive snapshots hold the same
//! particles, so averaging does not reduce it) is propagated by re-solving
//! at p ± sigma_p and H ± sigma_H and added to the jackknife's.
//!
//! The weights of the fit are the per-particle standard errors of the bins
//! (stable relative weights; the correlations change the error of alpha,
//! which the jackknife gives, not the estimate). `alpha_2d_err_indep` is
//! the error those standard errors give by themselves (formal, scaled by
//! chi^2_red when above 1), for comparison: it is too small when the
//! kernel correlates the bins. The z bins span ±`zmax_in_h` H(R) of the
//! equation of state (Eq. 13), which is the same in every snapshot, so
//! that the bins of every snapshot coincide.
//!
//! **Fit quality.** chi^2 is judged against the jackknife covariance of the
//! profile's bins over the cells plus what the errors of p and H do to the
//! model, with the effective degrees of freedom of correlated bins
//! ([`fit::chi2_correlated`]); its p-value below
//! `min_chi2_p` (default 10^-3) means the model does not describe the
//! profile. A relative error above `max_rel_err` means the noise swamps the
//! flow.

use nalgebra::{DMatrix, DVector};
use polars::prelude::col;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, shown};
use crate::global::disc::Disc;
use crate::global::fit;
use crate::global::sigma::{self, SigmaProfile};
use crate::global::table::{Diagnostic, Table};
use crate::global::vertical::profile_at;
use crate::grid::{Axis, Cell, Centre, Frame, Particles, RSpec, Weight, Whole};
use crate::meta::{LocallyIsothermal, Meta};
use crate::param::Param;
use crate::snapshot::Snapshot;

/// Which radial factor the TL02 profile carries (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Form {
    /// (alpha/2) c_s(R) H(R)/R [...]: TL02 Eq. 11, the default.
    #[default]
    Derived,
    /// (alpha/2) c_s0 H(R)/R0 (R/R0)^(-(1+q)/2) [...]: the paper's Eq. 15 as
    /// printed.
    Paper,
}

impl std::fmt::Display for Form {
    /// `derived` or `paper`, as [`Form`] is parsed and serialised.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Form::Derived => "derived",
            Form::Paper => "paper",
        })
    }
}

impl std::str::FromStr for Form {
    type Err = Error;

    /// Parses `derived` or `paper`.
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "derived" => Ok(Form::Derived),
            "paper" => Ok(Form::Paper),
            _ => Err(Error::Diagnostic(format!(
                "form `{s}`: expected \"derived\" (TL02 Eq. 11) or \"paper\" (Eq. 15 as printed)"
            ))),
        }
    }
}

/// Parameters of [`fit_alpha`], [`sample`] and [`fit_samples`].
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
    /// Half-height of the v_R profile in units of the H(R) of the equation
    /// of state (Eq. 13).
    pub zmax_in_h: f64,
    /// Model form.
    pub form: Form,
    /// Fit alpha and ln H jointly to the v_R profile.
    pub joint: bool,
    /// Radial bins of the Sigma(R) profile used for p.
    pub sigma_bins: RSpec,
    /// p is fitted over the Sigma bins within this factor of R.
    pub p_window: f64,
    /// z bins of v_R with fewer particles (over all snapshots) are left out
    /// of the fit.
    pub min_n: u64,
    /// A fit whose relative error exceeds this is flagged meaningless.
    pub max_rel_err: f64,
    /// A fit whose chi^2 p-value is below this is flagged meaningless.
    pub min_chi2_p: f64,
    /// Azimuthal sectors of each annulus (the jackknife's groups with the
    /// snapshots); each should be several kernel widths 2h wide.
    pub sectors: usize,
    /// Equation of state replacing the snapshot's.
    pub eos: Option<LocallyIsothermal>,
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
            min_chi2_p: 1e-3,
            sectors: 12,
            eos: None,
        }
    }
}

/// Fewest sectors a jackknife over them is taken with.
pub const MIN_SECTORS: usize = 4;

impl Params {
    /// An error when a threshold of the meaningless-fit test cannot be
    /// one: a relative error bound that is not positive and finite, or a
    /// chi^2 p-value bound outside [0, 1] (a NaN would pass every fit).
    fn check_thresholds(&self) -> Result<()> {
        if !(self.max_rel_err.is_finite() && self.max_rel_err > 0.0) {
            return Err(Error::param(
                Param::MaxRelErr,
                format!(
                    "the bound {} on the relative error of a meaningful fit must be a positive number",
                    shown(self.max_rel_err)
                ),
            ));
        }
        if !(0.0..=1.0).contains(&self.min_chi2_p) {
            return Err(Error::param(
                Param::MinChi2P,
                format!(
                    "the bound {} on the chi^2 p-value of a meaningful fit must be within [0, 1]",
                    shown(self.min_chi2_p)
                ),
            ));
        }
        Ok(())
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
    /// Mass-weighted <v_R>_theta over the snapshots.
    pub vR: f64,
    /// Its error from the jackknife over the (snapshot, sector) cells (the
    /// sigma_i of Eq. B1 with the correlation of the particles counted).
    pub vR_err: f64,
    /// Its standard error treating the particles as independent (the
    /// fit's weights).
    pub vR_err_indep: f64,
    /// Number of particles over the snapshots.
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
    /// Its total error (the jackknife's and those of p and H).
    pub alpha_2d_err: f64,
    /// The jackknife's part of it (the noise of the v_R profile).
    pub alpha_2d_err_fit: f64,
    /// The error the per-particle standard errors give (independent
    /// particles; formal, scaled by their chi^2_red when above 1), with
    /// those of p and H: too small when the kernel correlates the bins.
    pub alpha_2d_err_indep: f64,
    /// chi^2 of the v_R fit over its expectation with the correlations of
    /// the bins and the errors of p and H (about 1 when the model holds).
    pub chi2_red: f64,
    /// The p-value of chi^2 (see [`fit::chi2_correlated`]).
    pub chi2_p: f64,
    /// The effective degrees of freedom of chi^2.
    pub chi2_dof: f64,
    /// Surface-density slope at R (mean over the snapshots).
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
    /// Particles in the fitted z bins, over the snapshots.
    pub n: u64,
    /// Snapshots averaged.
    pub snapshots: usize,
    /// Time of the first of them.
    pub t_first: f64,
    /// Time of the last of them.
    pub t_last: f64,
    /// Azimuthal sectors per snapshot (the jackknife's cells).
    pub sectors: usize,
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

/// Sums over the particles of one (sector, z bin) cell of one snapshot,
/// additive over cells and snapshots: the mass-weighted mean v_R and z^2 of
/// any union of cells, and its per-particle standard error, are made from
/// them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Sums {
    n: u64,
    m: f64,
    m2: f64,
    mv: f64,
    mz2: f64,
    m2v: f64,
    m2v2: f64,
}

/// The quantities [`Sums::of`] reads from a mass-weighted cell, in order.
fn sum_quantities() -> [(&'static str, polars::prelude::Expr); 4] {
    [
        ("vR", col("vR")),
        ("z2", col("zc") * col("zc")),
        ("m vR", col("m") * col("vR")),
        ("m vR^2", col("m") * col("vR") * col("vR")),
    ]
}

impl Sums {
    /// The sums of a mass-weighted cell of [`sum_quantities`]: each mean
    /// times the cell's mass is the sum it averages.
    fn of(c: &Cell) -> Sums {
        Sums {
            n: c.n,
            m: c.mass,
            m2: c.mass2,
            mv: c.mean[0] * c.mass,
            mz2: c.mean[1] * c.mass,
            m2v: c.mean[2] * c.mass,
            m2v2: c.mean[3] * c.mass,
        }
    }

    /// Mass-weighted mean v_R.
    fn v(&self) -> f64 {
        self.mv / self.m
    }

    /// Mass-weighted mean z^2.
    fn z2(&self) -> f64 {
        self.mz2 / self.m
    }

    /// The standard error of [`Sums::v`] treating the particles as
    /// independent: sqrt(n/(n-1) sum m^2 (v - <v>)^2) / sum m, the
    /// estimate of [`grid::bin`].
    fn sem(&self) -> f64 {
        let v = self.v();
        let s = (self.m2v2 - 2.0 * v * self.m2v + v * v * self.m2).max(0.0);
        let n = self.n as f64;
        (n / (n - 1.0) * s).sqrt() / self.m
    }
}

impl std::ops::Add for Sums {
    type Output = Sums;
    fn add(self, o: Sums) -> Sums {
        Sums {
            n: self.n + o.n,
            m: self.m + o.m,
            m2: self.m2 + o.m2,
            mv: self.mv + o.mv,
            mz2: self.mz2 + o.mz2,
            m2v: self.m2v + o.m2v,
            m2v2: self.m2v2 + o.m2v2,
        }
    }
}

impl std::ops::Sub for Sums {
    type Output = Sums;
    /// The sums of the particles of `self` without those of `o` (a part of
    /// it).
    fn sub(self, o: Sums) -> Sums {
        Sums {
            n: self.n - o.n,
            m: self.m - o.m,
            m2: self.m2 - o.m2,
            mv: self.mv - o.mv,
            mz2: self.mz2 - o.mz2,
            m2v: self.m2v - o.m2v,
            m2v2: self.m2v2 - o.m2v2,
        }
    }
}

/// The per-bin sums of several cells.
fn total<'a>(cells: impl IntoIterator<Item = &'a Vec<Sums>>, nz: usize) -> Vec<Sums> {
    cells.into_iter().fold(vec![Sums::default(); nz], |acc, c| {
        acc.iter().zip(c).map(|(a, b)| *a + *b).collect()
    })
}

/// What one snapshot contributes to alpha_2D at one radius: per azimuthal
/// sector the sums of each z bin of the v_R(z) profile, and the snapshot's
/// p, H (and c_s0 for the printed form) with the EOS's q and c_s(R).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RadiusSample {
    r: f64,
    time: f64,
    z: Axis,
    /// Sums per sector, then per z bin.
    cells: Vec<Vec<Sums>>,
    p: f64,
    p_err: f64,
    h: f64,
    h_err: f64,
    q: f64,
    cs: f64,
    cs0: Option<f64>,
}

impl RadiusSample {
    /// The radius.
    pub fn radius(&self) -> f64 {
        self.r
    }

    /// The snapshot's time.
    pub fn time(&self) -> f64 {
        self.time
    }
}

/// The samples of `snap` at each radius of `params.radii`: the per-snapshot
/// half of App. B, steps (i) and (ii). The outer error is common to every
/// radius (no EOS, no Sigma(R), no H(R0) for the printed form); each inner
/// one is its radius's, so that a radius the fit cannot do leaves the
/// others.
pub fn sample(snap: &Snapshot, params: &Params) -> Result<Vec<Result<RadiusSample>>> {
    sample_in(&Whole, snap, params)
}

/// [`sample`] of the snapshot whose particles `parts` holds, `snap` being
/// this process's part of them.
pub fn sample_in(
    parts: &dyn Particles,
    snap: &Snapshot,
    params: &Params,
) -> Result<Vec<Result<RadiusSample>>> {
    let origin = parts.origin(snap, params.centre)?;
    let frame = Frame::available(snap, origin, &["vR", "theta"])?;
    sample_on(parts, &snap.meta, &frame, params)
}

/// [`sample_in`] of the particles of `frame` (which gives the centre:
/// `params.centre` is not used), `meta` the snapshot's header: for
/// diagnostics of one snapshot that share a held [`Frame`].
pub fn sample_on(
    parts: &dyn Particles,
    meta: &Meta,
    frame: &Frame,
    params: &Params,
) -> Result<Vec<Result<RadiusSample>>> {
    if params.radii.is_empty() {
        return Err(Error::Diagnostic("give at least one radius".into()));
    }
    params.check_thresholds()?;
    if params.sectors < MIN_SECTORS {
        return Err(Error::Diagnostic(format!(
            "{} azimuthal sectors: the jackknife needs at least {MIN_SECTORS}",
            params.sectors
        )));
    }
    let disc = Disc::from_meta(meta, params.eos);
    let eos = disc.require_eos("alpha_2D")?;
    let sig = sigma::sigma_on(
        parts,
        frame,
        meta.time,
        &sigma::Params {
            centre: Centre::Point(frame.origin().pos),
            r: params.sigma_bins,
            fit_p: None,
        },
    )?;
    let cs0 = match params.form {
        Form::Derived => None,
        Form::Paper => {
            let annulus = (Axis::annulus(1.0, params.dr)?, 1.0, Param::AnnulusWidth);
            let v = profile_at(parts, frame, &disc, annulus, params.nz, 3.0)
                .map_err(|e| e.within("H(R0 = 1) for the printed form"))?;
            Some(v.H * disc.omega(1.0))
        }
    };
    let at = At {
        parts,
        time: meta.time,
        frame,
        disc: &disc,
        eos,
        sig: &sig,
        cs0,
        params,
    };
    Ok(params.radii.iter().map(|&r| at.sample(r)).collect())
}

/// What the samples of one snapshot at every radius share.
struct At<'a> {
    parts: &'a dyn Particles,
    time: f64,
    frame: &'a Frame,
    disc: &'a Disc,
    eos: LocallyIsothermal,
    sig: &'a SigmaProfile,
    cs0: Option<f64>,
    params: &'a Params,
}

impl At<'_> {
    /// The sample at radius `r`.
    fn sample(&self, r: f64) -> Result<RadiusSample> {
        let params = self.params;
        let ring = Axis::annulus(r, params.dr)?;
        let annulus = (ring, r, Param::AnnulusWidth);
        let vert = profile_at(self.parts, self.frame, self.disc, annulus, params.nz, 3.0)?;
        let slope = self.sig.slope_at(r, params.p_window)?;
        let zmax = params.zmax_in_h * self.eos.sound_speed_at_radius(r) / self.disc.omega(r);
        let z = Axis::new(-zmax, zmax, params.nz, false)?;
        let per = self.parts.bin_sectors(
            self.frame.select(&["vR", "theta"])?,
            ring,
            z,
            params.sectors,
            &sum_quantities(),
            Weight::Mass,
        )?;
        Ok(RadiusSample {
            r,
            time: self.time,
            z,
            cells: per
                .iter()
                .map(|b| {
                    (0..z.n)
                        .map(|iz| b.cell(0, iz).map_or(Sums::default(), Sums::of))
                        .collect()
                })
                .collect(),
            p: slope.p,
            p_err: slope.p_err,
            h: vert.H,
            h_err: vert.H_err,
            q: self.eos.q(),
            cs: self.eos.sound_speed_at_radius(r),
            cs0: self.cs0,
        })
    }
}

/// alpha_2D at each radius of `params.radii` of one snapshot (App. B), with
/// errors from the jackknife over its sectors, and their mean.
pub fn fit_alpha(snap: &Snapshot, params: &Params) -> Result<AlphaFit> {
    let mut series = SeriesFit::new(params);
    series.push(snap)?;
    series.finish()
}

/// alpha_2D of a series (App. B): the snapshots' samples at each radius of
/// `params.radii`, pushed one snapshot at a time, fitted together (the
/// v_R(z) profile averaged over the snapshots, errors from the jackknife
/// over sectors and snapshots). The snapshots are taken as independent
/// samples: push each once.
#[derive(Clone, Debug)]
pub struct SeriesFit {
    params: Params,
    per_radius: Vec<Vec<RadiusSample>>,
}

impl SeriesFit {
    /// An empty series fitted with `params`.
    pub fn new(params: &Params) -> SeriesFit {
        SeriesFit {
            params: params.clone(),
            per_radius: vec![Vec::new(); params.radii.len()],
        }
    }

    /// Adds the samples of `snap`; an error when a radius cannot be
    /// sampled (no EOS, an empty annulus).
    pub fn push(&mut self, snap: &Snapshot) -> Result<()> {
        self.push_in(&Whole, snap)
    }

    /// [`SeriesFit::push`] of the snapshot whose particles `parts` holds,
    /// `snap` being this process's part of them.
    pub fn push_in(&mut self, parts: &dyn Particles, snap: &Snapshot) -> Result<()> {
        let samples = sample_in(parts, snap, &self.params)?;
        for (all, s) in self.per_radius.iter_mut().zip(samples) {
            all.push(s?);
        }
        Ok(())
    }

    /// The fit at every radius and their mean.
    pub fn finish(self) -> Result<AlphaFit> {
        let radii = self
            .per_radius
            .iter()
            .map(|s| fit_samples(s, &self.params))
            .collect::<Result<Vec<_>>>()?;
        Ok(AlphaFit::from_radii(
            radii,
            self.params.form,
            self.params.joint,
        ))
    }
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

    /// The snapshots the fits average and their first and last times (those
    /// of the first radius), `None` without radii.
    pub fn window(&self) -> Option<(usize, f64, f64)> {
        self.radii
            .first()
            .map(|f| (f.snapshots, f.t_first, f.t_last))
    }
}

/// The radial constants of the model over a set of snapshots: the means of
/// their p, H, q, c_s and c_s0, and of the errors of p and H (not reduced
/// by averaging: successive snapshots hold the same particles).
#[derive(Clone, Copy, Debug)]
struct Constants {
    p: f64,
    p_err: f64,
    h: f64,
    h_err: f64,
    q: f64,
    cs: f64,
    cs0: Option<f64>,
}

impl Constants {
    fn of(samples: &[RadiusSample]) -> Constants {
        let n = samples.len() as f64;
        let mean = |f: fn(&RadiusSample) -> f64| samples.iter().map(f).sum::<f64>() / n;
        Constants {
            p: mean(|s| s.p),
            p_err: mean(|s| s.p_err),
            h: mean(|s| s.h),
            h_err: mean(|s| s.h_err),
            q: mean(|s| s.q),
            cs: mean(|s| s.cs),
            cs0: samples
                .iter()
                .map(|s| s.cs0)
                .sum::<Option<f64>>()
                .map(|c| c / n),
        }
    }
}

/// One solution of the fit.
struct Solution {
    alpha: f64,
    h: f64,
    /// The formal error of alpha from the weights (scaled by chi^2_red
    /// when above 1).
    err_indep: f64,
    /// Residuals at the kept bins.
    resid: Vec<f64>,
    /// The model's Jacobian at the kept bins (alpha, and ln H when joint).
    jac: DMatrix<f64>,
}

/// The weighted least-squares problem at one radius: the kept z bins and
/// their weights, fixed for every group set so that the jackknife varies
/// only the data.
struct Problem<'a> {
    r: f64,
    params: &'a Params,
    /// Per-particle standard errors of the kept bins (all snapshots).
    sigma: Vec<f64>,
    /// The kept z bins.
    keep: Vec<usize>,
}

impl Problem<'_> {
    /// The profile of `sums` at the kept bins, `None` for a bin without
    /// particles there.
    fn profile(&self, sums: &[Sums]) -> Vec<Option<(f64, f64)>> {
        self.keep
            .iter()
            .map(|&i| (sums[i].m > 0.0).then(|| (sums[i].z2(), sums[i].v())))
            .collect()
    }

    /// alpha (and H) fitted to `prof` with the constants `c`.
    fn solve(&self, prof: &[Option<(f64, f64)>], c: &Constants) -> Result<Solution> {
        let (mut z2, mut y, mut s) = (Vec::new(), Vec::new(), Vec::new());
        for (pt, sigma) in prof.iter().zip(&self.sigma) {
            if let Some((a, b)) = pt {
                z2.push(*a);
                y.push(*b);
                s.push(*sigma);
            }
        }
        let (form, r, q, cs, cs0) = (self.params.form, self.r, c.q, c.cs, c.cs0);
        let g = |p: f64, h: f64| -> Vec<f64> {
            z2.iter()
                .map(|&z2i| shape(form, r, z2i, p, q, h, cs, cs0))
                .collect()
        };
        let lin = fit::scale(&g(c.p, c.h), &y, &s)?;
        if !self.params.joint {
            let g = g(c.p, c.h);
            return Ok(Solution {
                alpha: lin.a,
                h: c.h,
                err_indep: lin.a_err,
                resid: y.iter().zip(&g).map(|(y, g)| y - lin.a * g).collect(),
                jac: DMatrix::from_column_slice(g.len(), 1, &g),
            });
        }
        let model = |pv: &[f64], z2i: f64| {
            let h = pv[1].exp();
            let amp = radial_amplitude(form, r, q, h, cs, cs0);
            let br = vertical_bracket(z2i, c.p, q, h);
            let f = pv[0] * amp * br;
            // d amp / d ln H = amp (both forms are linear in H);
            // d bracket / d ln H = 2 (9 - 5q) z^2 / H^2.
            let d_ln_h = pv[0] * amp * (br + 2.0 * (9.0 - 5.0 * q) * z2i / (h * h));
            (f, vec![amp * br, d_ln_h])
        };
        let f = fit::gauss_newton(&model, &z2, &y, &s, &[lin.a, c.h.ln()])?;
        let mut jac = DMatrix::zeros(z2.len(), 2);
        let mut resid = Vec::with_capacity(z2.len());
        for (i, &z2i) in z2.iter().enumerate() {
            let (v, d) = model(&f.params, z2i);
            resid.push(y[i] - v);
            jac[(i, 0)] = d[0];
            jac[(i, 1)] = d[1];
        }
        Ok(Solution {
            alpha: f.params[0],
            h: f.params[1].exp(),
            err_indep: f.err(0),
            resid,
            jac,
        })
    }
}

/// The delete-one jackknife variance of the values `v` of G replicates:
/// (G - 1)/G sum (v_g - mean)^2.
fn jackknife_var(v: &[f64]) -> f64 {
    let g = v.len() as f64;
    let mean = v.iter().sum::<f64>() / g;
    (g - 1.0) / g * v.iter().map(|x| (x - mean).powi(2)).sum::<f64>()
}

/// alpha_2D at one radius from the samples of one or more snapshots (App.
/// B step (iii)): the fit of their pooled v_R(z) profile, with the error of
/// the jackknife over the (snapshot, sector) cells and over the snapshots
/// (see the module docs).
pub fn fit_samples(samples: &[RadiusSample], params: &Params) -> Result<RadiusFit> {
    params.check_thresholds()?;
    let first = samples
        .first()
        .ok_or_else(|| Error::Diagnostic("alpha_2D: no snapshot to fit".into()))?;
    let (r, nz) = (first.r, first.z.n);
    if samples.iter().any(|s| {
        s.r != r
            || s.z != first.z
            || s.cells.len() != first.cells.len()
            || s.cs0.is_some() != first.cs0.is_some()
    }) {
        return Err(Error::Diagnostic(format!(
            "alpha_2D at R = {r}: the snapshots were sampled with different bins, sectors or forms; sample them all with the same parameters"
        )));
    }
    let per_snap: Vec<Vec<Sums>> = samples.iter().map(|s| total(&s.cells, nz)).collect();
    let all = total(&per_snap, nz);
    let keep: Vec<usize> = (0..nz)
        .filter(|&i| all[i].n >= params.min_n.max(2) && all[i].sem() > 0.0)
        .collect();
    if keep.len() < 3 {
        return Err(Error::Diagnostic(format!(
            "the v_R profile at R = {r} has {} z bins with at least {} particles, 3 needed: use fewer z bins or a wider annulus",
            keep.len(),
            params.min_n
        )));
    }
    let prob = Problem {
        r,
        params,
        sigma: keep.iter().map(|&i| all[i].sem()).collect(),
        keep,
    };
    let c = Constants::of(samples);
    let full = prob.solve(&prob.profile(&all), &c)?;
    // Left out one (snapshot, sector) cell at a time.
    let (mut alphas, mut hs, mut profiles) = (Vec::new(), Vec::new(), Vec::new());
    for s in samples {
        for cell in &s.cells {
            let rest: Vec<Sums> = all.iter().zip(cell).map(|(a, b)| *a - *b).collect();
            let prof = prob.profile(&rest);
            let f = prob.solve(&prof, &c)?;
            alphas.push(f.alpha);
            hs.push(f.h);
            profiles.push(prof);
        }
    }
    let groups = alphas.len();
    let (mut var_a, mut var_h) = (jackknife_var(&alphas), jackknife_var(&hs));
    // Left out one snapshot at a time.
    if samples.len() > 1 {
        let (mut a, mut h) = (Vec::new(), Vec::new());
        for own in &per_snap {
            let rest: Vec<Sums> = all.iter().zip(own).map(|(a, b)| *a - *b).collect();
            let f = prob.solve(&prob.profile(&rest), &c)?;
            a.push(f.alpha);
            h.push(f.h);
        }
        var_a = var_a.max(jackknife_var(&a));
        var_h = var_h.max(jackknife_var(&h));
    }
    let cov = profile_covariance(&prob.profile(&all), &profiles)
        + model_covariance(&prob, &all, &c, &full);
    let chi2 = fit::chi2_correlated(
        &full.resid,
        &prob.sigma,
        &full.jac,
        &cov,
        (groups - 1) as f64,
    )?;
    // The errors of p (and of H, when H is not a fit parameter), by
    // re-solving at p ± sigma_p and H ± sigma_H.
    let at = |p: f64, h: f64| -> Result<f64> {
        Ok(prob
            .solve(&prob.profile(&all), &Constants { p, h, ..c })?
            .alpha)
    };
    let dp = (at(c.p + c.p_err, c.h)? - at(c.p - c.p_err, c.h)?) / 2.0;
    let dh = if params.joint {
        0.0
    } else {
        (at(c.p, c.h + c.h_err)? - at(c.p, c.h - c.h_err)?) / 2.0
    };
    let fit_err = var_a.sqrt();
    let err = (var_a + dp * dp + dh * dh).sqrt();
    let note = meaningless(full.alpha, err, chi2.p, params);
    let bins = prob
        .keep
        .iter()
        .zip(&prob.sigma)
        .enumerate()
        .map(|(k, (&i, &sem))| VzBin {
            z: first.z.centre(i),
            z2: all[i].z2(),
            vR: all[i].v(),
            vR_err: cov[(k, k)].sqrt(),
            vR_err_indep: sem,
            n: all[i].n,
        })
        .collect::<Vec<_>>();
    let times = samples.iter().map(|s| s.time);
    Ok(RadiusFit {
        R: r,
        alpha_2d: full.alpha,
        alpha_2d_err: err,
        alpha_2d_err_fit: fit_err,
        alpha_2d_err_indep: (full.err_indep.powi(2) + dp * dp + dh * dh).sqrt(),
        chi2_red: chi2.reduced(),
        chi2_p: chi2.p,
        chi2_dof: chi2.dof,
        p: c.p,
        p_err: c.p_err,
        q: c.q,
        H: full.h,
        H_err: if params.joint { var_h.sqrt() } else { c.h_err },
        cs: c.cs,
        cs0: c.cs0,
        n: bins.iter().map(|b| b.n).sum(),
        snapshots: samples.len(),
        t_first: times.clone().fold(f64::INFINITY, f64::min),
        t_last: times.fold(f64::NEG_INFINITY, f64::max),
        sectors: first.cells.len(),
        meaningful: note.is_none(),
        note,
        bins,
    })
}

/// The delete-one jackknife covariance of the profile's bins from the
/// profiles of its replicates (a bin without particles in a replicate
/// counts as its full value there).
fn profile_covariance(
    full: &[Option<(f64, f64)>],
    reps: &[Vec<Option<(f64, f64)>>],
) -> DMatrix<f64> {
    let n = full.len();
    let g = reps.len() as f64;
    let value = |rep: &[Option<(f64, f64)>], i: usize| rep[i].or(full[i]).map_or(0.0, |(_, v)| v);
    let mean: Vec<f64> = (0..n)
        .map(|i| reps.iter().map(|r| value(r, i)).sum::<f64>() / g)
        .collect();
    let mut cov = DMatrix::zeros(n, n);
    for rep in reps {
        let d: Vec<f64> = (0..n).map(|i| value(rep, i) - mean[i]).collect();
        for a in 0..n {
            for b in 0..n {
                cov[(a, b)] += d[a] * d[b];
            }
        }
    }
    cov * ((g - 1.0) / g)
}

/// The covariance of the fitted model at the kept bins from the errors of p
/// and (when not a fit parameter) H: with a long time average the noise of
/// the profile falls below what a p or H off by its error does to the
/// model's shape, and chi^2 would then reject a right model.
fn model_covariance(prob: &Problem, all: &[Sums], c: &Constants, full: &Solution) -> DMatrix<f64> {
    let values = |p: f64, h: f64| -> Vec<f64> {
        prob.keep
            .iter()
            .map(|&i| {
                full.alpha
                    * shape(
                        prob.params.form,
                        prob.r,
                        all[i].z2(),
                        p,
                        c.q,
                        h,
                        c.cs,
                        c.cs0,
                    )
            })
            .collect()
    };
    let mut cols = vec![(values(c.p + c.p_err, full.h), values(c.p - c.p_err, full.h))];
    if !prob.params.joint {
        cols.push((values(c.p, full.h + c.h_err), values(c.p, full.h - c.h_err)));
    }
    let n = prob.keep.len();
    cols.iter().fold(DMatrix::zeros(n, n), |acc, (hi, lo)| {
        let d = DVector::from_iterator(n, hi.iter().zip(lo).map(|(a, b)| (a - b) / 2.0));
        acc + &d * d.transpose()
    })
}

/// Why a fit does not determine alpha_2D (the paper could not fit its
/// alpha = 0.1 runs), or `None` when it does.
fn meaningless(alpha: f64, err: f64, chi2_p: f64, params: &Params) -> Option<String> {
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
    } else if chi2_p < params.min_chi2_p {
        Some(format!(
            "chi^2 p-value {chi2_p:.1e} is below {:.0e}: the model does not describe the profile",
            params.min_chi2_p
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
            .f64("chi2_p", col(|f| f.chi2_p))
            .f64("p", col(|f| f.p))
            .f64("H", col(|f| f.H))
            .u64("n", self.radii.iter().map(|f| f.n).collect())
            .u64(
                "meaningful",
                self.radii.iter().map(|f| u64::from(f.meaningful)).collect(),
            )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::NoiseField;
    use discdiag_sim::rng::Rng;

    const P: f64 = 1.5;
    const Q: f64 = 0.75;
    const CS: f64 = 0.05;
    /// H at R = 1 (c_s / Omega with G = M = 1).
    const H: f64 = 0.05;
    const SECTORS: usize = 12;
    const NZ: usize = 20;
    const ALPHA: f64 = 0.05;

    /// The errors of p and H of a synthetic series: drawn once per series
    /// (its snapshots hold the same particles) and quoted as `p_err`,
    /// `h_err`.
    #[derive(Clone, Copy)]
    struct Measured {
        dp: f64,
        p_err: f64,
        dh: f64,
        h_err: f64,
    }

    impl Measured {
        fn draw(rng: &mut Rng) -> Measured {
            let (p_err, h_err) = (0.03, 0.01 * H);
            Measured {
                dp: p_err * rng.normal(),
                p_err,
                dh: h_err * rng.normal(),
                h_err,
            }
        }
    }

    /// One snapshot of the annulus R = 1 ± 0.1, 5000 particles: Gaussian
    /// columns of H and the TL02 flow of `alpha` at R = 1 (so that `alpha`
    /// is the exact truth of the fit) plus noise of 3e-4 per particle and
    /// 1e-3 times a [`NoiseField`] of lattice spacing 1.5 H (its support,
    /// the distance over which particles share noise, is that of a kernel
    /// 2h of 1.5 H), binned by hand into the sectors and z bins of the fit.
    fn annulus(rng: &mut Rng, alpha: f64, m: Measured, time: f64) -> RadiusSample {
        let n = 5000;
        let field = NoiseField::new(
            rng.next_u64(),
            1.5 * H,
            [-1.1, -1.1, -2.0 * H],
            [1.1, 1.1, 2.0 * H],
        );
        let z = Axis::new(-2.0 * H, 2.0 * H, NZ, false).unwrap();
        let mut cells = vec![vec![Sums::default(); NZ]; SECTORS];
        let w = 1.0 / n as f64;
        let amp = radial_amplitude(Form::Derived, 1.0, Q, H, CS, None);
        let tau = std::f64::consts::TAU;
        for _ in 0..n {
            let r = 0.9 + 0.2 * rng.uniform();
            let th = tau * rng.uniform();
            let zc = H * rng.normal();
            let white = rng.normal();
            if zc.abs() >= 2.0 * H {
                continue;
            }
            let v = alpha * amp * vertical_bracket(zc * zc, P, Q, H)
                + 3e-4 * white
                + 1e-3 * field.at([r * th.cos(), r * th.sin(), zc]);
            let iz = (((zc - z.lo) / (z.hi - z.lo) * NZ as f64) as usize).min(NZ - 1);
            let k = ((th / tau * SECTORS as f64) as usize).min(SECTORS - 1);
            cells[k][iz] = cells[k][iz]
                + Sums {
                    n: 1,
                    m: w,
                    m2: w * w,
                    mv: w * v,
                    mz2: w * zc * zc,
                    m2v: w * w * v,
                    m2v2: w * w * v * v,
                };
        }
        RadiusSample {
            r: 1.0,
            time,
            z,
            cells,
            p: P + m.dp,
            p_err: m.p_err,
            h: H + m.dh,
            h_err: m.h_err,
            q: Q,
            cs: CS,
            cs0: None,
        }
    }

    /// Mean, standard deviation and the fraction within ±1 of `pulls`.
    fn stats(pulls: &[f64]) -> (f64, f64, f64) {
        let n = pulls.len() as f64;
        let mean = pulls.iter().sum::<f64>() / n;
        let var = pulls.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let inside = pulls.iter().filter(|p| p.abs() < 1.0).count() as f64 / n;
        (mean, var.sqrt(), inside)
    }

    /// The pulls (alpha - truth) / err of `runs` synthetic series of
    /// `snapshots` snapshots whose flow amplitude changes by `wobble`
    /// (relative, one normal draw per snapshot, the same in every sector),
    /// with the error of the fit and with the one that treats particles as
    /// independent; and the fits' chi^2 p-values.
    fn pulls(runs: usize, snapshots: usize, wobble: f64, seed: u64) -> [Vec<f64>; 3] {
        let mut rng = Rng::new(seed);
        let params = Params {
            radii: vec![1.0],
            ..Params::default()
        };
        let mut out = [Vec::new(), Vec::new(), Vec::new()];
        for _ in 0..runs {
            let m = Measured::draw(&mut rng);
            let samples: Vec<RadiusSample> = (0..snapshots)
                .map(|j| {
                    let a = ALPHA * (1.0 + wobble * rng.normal());
                    annulus(&mut rng, a, m, j as f64)
                })
                .collect();
            let f = fit_samples(&samples, &params).unwrap();
            assert_eq!((f.snapshots, f.sectors), (snapshots, SECTORS));
            out[0].push((f.alpha_2d - ALPHA) / f.alpha_2d_err);
            out[1].push((f.alpha_2d - ALPHA) / f.alpha_2d_err_indep);
            out[2].push(f.chi2_p);
        }
        out
    }

    #[test]
    fn jackknife_errors_cover_kernel_correlated_noise() {
        // 200 single snapshots, the jackknife over their 12 sectors (11
        // degrees of freedom): the pulls follow Student's t_11, of standard
        // deviation sqrt(11/9) = 1.105 and 66.1 % within ±1 (measured over
        // 1000: 1.077 and 66.3 %). Tolerances, 3 sigma for 200 draws: the
        // mean 0 ± 3 (1.1/sqrt(200)) = ± 0.23; the standard deviation
        // ± 3 x 1.105 sqrt((kurtosis - 1)/(4 n)) = ± 0.2 (t_11 has kurtosis
        // 3.86); the fraction within ±1 ± 3 sqrt(0.66 x 0.34/200) = ± 0.10.
        let [jack, indep, p] = pulls(200, 1, 0.0, 2);
        let (mean, std, inside) = stats(&jack);
        assert!(mean.abs() < 0.23, "mean pull {mean}");
        assert!((std - 1.105).abs() < 0.2, "pull std {std}");
        assert!((inside - 0.661).abs() < 0.1, "within ±1: {inside}");
        // The per-particle error on the same data is too small (measured
        // over 1000: pull std 2.02, 37 % within ±1): the noise is correlated
        // enough for the test to tell.
        let (_, std_indep, inside_indep) = stats(&indep);
        assert!(
            std_indep > 1.6 && inside_indep < 0.45,
            "{std_indep} {inside_indep}"
        );
        // The chi^2 p-values of the true model: 10 % below 0.1 within the
        // binomial 3 sigma (± 0.064), and at most 2 % below 10^-3 (the
        // approximation's tail; measured over 1000: 7.9 % and none).
        let below = |q: f64| p.iter().filter(|&&p| p < q).count() as f64 / p.len() as f64;
        assert!((below(0.1) - 0.1).abs() < 0.064, "p < 0.1: {}", below(0.1));
        assert!(below(1e-3) <= 0.02, "p < 1e-3: {}", below(1e-3));
    }

    #[test]
    fn jackknife_errors_of_a_series_count_its_time_variability() {
        // 100 series of 4 snapshots whose flow amplitude changes by 10 % from
        // one snapshot to the next, as much as the noise of one snapshot: the
        // change is shared by every sector of a snapshot, so the cells alone
        // would miss most of it (the per-particle error gives a pull std of
        // 2.5, measured). The variance is the larger of the cells' (47
        // degrees of freedom) and the snapshots' (3): pulls between a normal
        // and t_3 (std 1.73), conservative where the snapshots agree
        // (measured over 300 series: std 0.99 without the change, 1.08 and
        // 66 % within ±1 with it). Tolerances, 3 sigma for 100 draws: the
        // mean ± 0.33; the std 1.0 ± 0.3 (the kurtosis of a t_5-like mixture);
        // within ±1 0.66 ± 0.14.
        let [jack, indep, _] = pulls(100, 4, 0.1, 2);
        let (mean, std, inside) = stats(&jack);
        assert!(mean.abs() < 0.33, "mean pull {mean}");
        assert!((std - 1.0).abs() < 0.3, "pull std {std}");
        assert!((inside - 0.66).abs() < 0.14, "within ±1: {inside}");
        assert!(stats(&indep).1 > 1.8, "{:?}", stats(&indep));
    }
}
