//! The effective Reynolds number Re_eff = Ma / alpha_eff (Eq. 16, Sect.
//! 4.4.1), with alpha_eff = alpha_2D from [`crate::global::alpha`] and Ma the
//! midplane Mach number of [`crate::global::mach`], at the fitted radii.

use serde::Serialize;

use crate::error::Result;
use crate::global::alpha::{self, AlphaFit, fit_alpha};
use crate::global::disc::Disc;
use crate::global::mach::{VELOCITIES, midplane_mach};
use crate::global::table::{Diagnostic, Table};
use crate::grid::{Axis, Frame, Particles, Whole};
use crate::meta::Meta;
use crate::snapshot::Snapshot;

/// Parameters of [`reynolds`].
#[derive(Clone, Debug)]
pub struct Params {
    /// The alpha_2D fit (radii, annulus width, bins, form).
    pub alpha: alpha::Params,
    /// The midplane slab of the Mach number is |z| < `zmid_in_h` H(R).
    pub zmid_in_h: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            alpha: alpha::Params::default(),
            zmid_in_h: 0.5,
        }
    }
}

/// Re_eff at one radius.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct ReRadius {
    /// Radius.
    pub R: f64,
    /// Midplane Mach number.
    pub mach: f64,
    /// Its standard error.
    pub mach_err: f64,
    /// alpha_2D.
    pub alpha_2d: f64,
    /// Its error.
    pub alpha_2d_err: f64,
    /// Re_eff = Ma / alpha_2D (Eq. 16).
    pub re: f64,
    /// Its error.
    pub re_err: f64,
    /// Whether the alpha_2D fit is meaningful.
    pub meaningful: bool,
}

/// Re_eff at the fitted radii.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Reynolds {
    /// Per radius.
    pub radii: Vec<ReRadius>,
}

/// Re_eff = Ma / alpha_eff (Eq. 16).
pub fn reynolds_number(mach: f64, alpha_eff: f64) -> f64 {
    mach / alpha_eff
}

/// Re_eff at each radius of the alpha_2D fit.
pub fn reynolds(snap: &Snapshot, params: &Params) -> Result<Reynolds> {
    of_fit(snap, &fit_alpha(snap, &params.alpha)?, params)
}

/// Re_eff at each radius of an alpha_2D fit already made on `snap` with
/// `params.alpha`.
pub fn of_fit(snap: &Snapshot, fit: &AlphaFit, params: &Params) -> Result<Reynolds> {
    let radii: Vec<f64> = fit.radii.iter().map(|f| f.R).collect();
    Ok(Reynolds::of(&mach_at(snap, &radii, params)?, fit))
}

/// The midplane Mach number of one fit annulus.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct MachAt {
    /// Radius.
    pub R: f64,
    /// Midplane Mach number.
    pub mach: f64,
    /// Its standard error.
    pub mach_err: f64,
}

/// The midplane Mach number (|z| < `params.zmid_in_h` H) of the fit annulus
/// about each of `radii`: what Re_eff takes from a snapshot besides
/// alpha_2D.
pub fn mach_at(snap: &Snapshot, radii: &[f64], params: &Params) -> Result<Vec<MachAt>> {
    let origin = params.alpha.centre.resolve(snap)?;
    mach_at_on(
        &Whole,
        &snap.meta,
        &Frame::new(snap, origin, &VELOCITIES)?,
        radii,
        params,
    )
}

/// [`mach_at`] of the particles of `frame` (which gives the centre:
/// `params.alpha.centre` is not used), `meta` the snapshot's header: for
/// diagnostics of one snapshot that share a held [`Frame`].
pub fn mach_at_on(
    parts: &dyn Particles,
    meta: &Meta,
    frame: &Frame,
    radii: &[f64],
    params: &Params,
) -> Result<Vec<MachAt>> {
    let disc = Disc::from_meta(meta, params.alpha.eos);
    radii
        .iter()
        .map(|&r| {
            let b = midplane_mach(
                parts,
                frame,
                &disc,
                Axis::annulus(r, params.alpha.dr)?,
                params.zmid_in_h,
            )?;
            let c = b.require(2)?[0];
            Ok(MachAt {
                R: r,
                mach: c.mean[0],
                mach_err: c.err[0],
            })
        })
        .collect()
}

impl Reynolds {
    /// Re_eff = Ma / alpha_2D (Eq. 16) at the radii both `mach` and `fit`
    /// hold (`fit` may be of other snapshots, a series say), with the
    /// relative errors in quadrature.
    pub fn of(mach: &[MachAt], fit: &AlphaFit) -> Reynolds {
        let radii = mach
            .iter()
            .filter_map(|m| {
                let f = fit.radii.iter().find(|f| f.R == m.R)?;
                let re = reynolds_number(m.mach, f.alpha_2d);
                Some(ReRadius {
                    R: f.R,
                    mach: m.mach,
                    mach_err: m.mach_err,
                    alpha_2d: f.alpha_2d,
                    alpha_2d_err: f.alpha_2d_err,
                    re,
                    re_err: re.abs()
                        * ((m.mach_err / m.mach).powi(2) + (f.alpha_2d_err / f.alpha_2d).powi(2))
                            .sqrt(),
                    meaningful: f.meaningful,
                })
            })
            .collect();
        Reynolds { radii }
    }
}

impl Diagnostic for Reynolds {
    fn table(&self) -> Table {
        let col = |f: fn(&ReRadius) -> f64| self.radii.iter().map(f).collect::<Vec<_>>();
        Table::default()
            .f64("R", col(|r| r.R))
            .f64("mach", col(|r| r.mach))
            .f64("mach_err", col(|r| r.mach_err))
            .f64("alpha_2d", col(|r| r.alpha_2d))
            .f64("alpha_2d_err", col(|r| r.alpha_2d_err))
            .f64("re", col(|r| r.re))
            .f64("re_err", col(|r| r.re_err))
            .u64(
                "meaningful",
                self.radii.iter().map(|r| u64::from(r.meaningful)).collect(),
            )
    }
}
