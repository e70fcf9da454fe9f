//! Surface density Sigma(R) (Sect. 3.1 (i a), Eq. 14) and its local
//! power-law slope p(R).

use serde::Serialize;

use crate::error::{Error, Result};
use crate::global::fit;
use crate::global::frame_in;
use crate::global::table::{Diagnostic, Table};
use crate::grid::{Binned, Centre, Frame, Particles, RSpec, Weight, Whole};
use crate::snapshot::Snapshot;

/// Parameters of [`sigma`].
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Radial bins.
    pub r: RSpec,
    /// Fit the local slope p(R) over the bins within a factor `fit_p` of each
    /// bin's radius (`None`: no slope).
    pub fit_p: Option<f64>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            r: RSpec::over_disc(40, true),
            fit_p: None,
        }
    }
}

/// One annulus.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct Annulus {
    /// Inner edge.
    pub R_lo: f64,
    /// Outer edge.
    pub R_hi: f64,
    /// Centre (arithmetic for linear bins, geometric for log bins).
    pub R: f64,
    /// Surface density (Eq. 14).
    pub sigma: f64,
    /// Its Poisson error.
    pub sigma_err: f64,
    /// Number of particles.
    pub n: u64,
    /// Local slope p = -d ln Sigma / d ln R, when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p: Option<f64>,
    /// Error of p.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p_err: Option<f64>,
}

/// Sigma(R) of a snapshot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SigmaProfile {
    /// Snapshot time, code units.
    pub time: f64,
    /// Annuli, inside out.
    pub bins: Vec<Annulus>,
}

/// Surface density of an annulus, Sigma = M / (pi (R_hi^2 - R_lo^2)) (the
/// estimator of Eq. 14's Sigma(R)).
pub fn annulus_density(mass: f64, r_lo: f64, r_hi: f64) -> f64 {
    mass / (std::f64::consts::PI * (r_hi * r_hi - r_lo * r_lo))
}

/// The local slope of Sigma ∝ R^-p (Eq. 14).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct Slope {
    /// Radius.
    pub R: f64,
    /// Power-law index p.
    pub p: f64,
    /// Its error.
    pub p_err: f64,
    /// Number of annuli in the fit.
    pub n: usize,
}

impl SigmaProfile {
    /// The slope p at `r` from a weighted straight-line fit of ln Sigma
    /// against ln R over the annuli with r/window <= R <= r window that
    /// hold particles.
    pub fn slope_at(&self, r: f64, window: f64) -> Result<Slope> {
        if window <= 1.0 {
            return Err(Error::Diagnostic(format!(
                "the slope window must be a factor above 1, got {window}"
            )));
        }
        let sel: Vec<&Annulus> = self
            .bins
            .iter()
            .filter(|b| b.R >= r / window && b.R <= r * window && b.n > 0)
            .collect();
        if sel.len() < 3 {
            return Err(Error::Diagnostic(format!(
                "the slope p at R = {r} needs at least 3 annuli within a factor {window}, found {}: use more bins or a wider window",
                sel.len()
            )));
        }
        let x: Vec<f64> = sel.iter().map(|b| b.R.ln()).collect();
        let y: Vec<f64> = sel.iter().map(|b| b.sigma.ln()).collect();
        let s: Vec<f64> = sel.iter().map(|b| b.sigma_err / b.sigma).collect();
        let f = fit::line(&x, &y, &s)?;
        Ok(Slope {
            R: r,
            p: -f.slope,
            p_err: f.slope_err,
            n: f.n,
        })
    }
}

/// Sigma(R) in annuli (Eq. 14) with Poisson errors sqrt(sum m^2) / area, and
/// optionally the local slope p(R). An annulus without particles has
/// Sigma = 0 (a gap, or the stragglers' range of an evolved disc): it is no
/// error, and the slope fits leave it out.
pub fn sigma(snap: &Snapshot, params: &Params) -> Result<SigmaProfile> {
    sigma_in(&Whole, snap, params)
}

/// [`sigma`] of the snapshot whose particles `parts` holds, `snap` being
/// this process's part of them.
pub fn sigma_in(parts: &dyn Particles, snap: &Snapshot, params: &Params) -> Result<SigmaProfile> {
    sigma_on(
        parts,
        &frame_in(parts, snap, params.centre, &[])?,
        snap.meta.time,
        params,
    )
}

/// [`sigma_in`] of the particles of `frame` (which gives the centre:
/// `params.centre` is not used) at `time`, for diagnostics of one
/// snapshot that share a held [`Frame`].
pub fn sigma_on(
    parts: &dyn Particles,
    frame: &Frame,
    time: f64,
    params: &Params,
) -> Result<SigmaProfile> {
    let lf = frame.select(&[])?;
    let axis = parts.axis(&params.r, &lf)?;
    let binned = parts.bin(lf, axis, None, &[], Weight::Mass)?;
    profile(time, &binned, params.fit_p)
}

/// Sigma(R) at `time` from the particles binned in R (Eq. 14), with the
/// local slope p(R) over a window of a factor `fit_p` when asked.
fn profile(time: f64, binned: &Binned, fit_p: Option<f64>) -> Result<SigmaProfile> {
    let axis = binned.r;
    let mut bins: Vec<Annulus> = binned
        .cells
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (lo, hi) = (axis.edge(i), axis.edge(i + 1));
            let (mass, mass2, n) = c.as_ref().map_or((0.0, 0.0, 0), |c| (c.mass, c.mass2, c.n));
            Annulus {
                R_lo: lo,
                R_hi: hi,
                R: axis.centre(i),
                sigma: annulus_density(mass, lo, hi),
                sigma_err: annulus_density(mass2.sqrt(), lo, hi),
                n,
                p: None,
                p_err: None,
            }
        })
        .collect();
    let mut prof = SigmaProfile {
        time,
        bins: Vec::new(),
    };
    if let Some(w) = fit_p {
        prof.bins.clone_from(&bins);
        for b in &mut bins {
            let s = prof.slope_at(b.R, w)?;
            b.p = Some(s.p);
            b.p_err = Some(s.p_err);
        }
    }
    prof.bins = bins;
    Ok(prof)
}

impl Diagnostic for SigmaProfile {
    fn table(&self) -> Table {
        let col = |f: fn(&Annulus) -> f64| self.bins.iter().map(f).collect::<Vec<_>>();
        let t = Table::default()
            .f64("R_lo", col(|b| b.R_lo))
            .f64("R_hi", col(|b| b.R_hi))
            .f64("R", col(|b| b.R))
            .f64("sigma", col(|b| b.sigma))
            .f64("sigma_err", col(|b| b.sigma_err))
            .u64("n", self.bins.iter().map(|b| b.n).collect());
        if self.bins.iter().all(|b| b.p.is_some()) && !self.bins.is_empty() {
            t.f64("p", col(|b| b.p.unwrap_or(f64::NAN)))
                .f64("p_err", col(|b| b.p_err.unwrap_or(f64::NAN)))
        } else {
            t
        }
    }
}
