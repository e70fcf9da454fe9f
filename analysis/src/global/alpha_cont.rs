//! The continuum-limit viscosity of SPH artificial viscosity,
//! alpha_cont(R) = k alpha ⟨h⟩_theta z(R) / H(R), with k = 1/10 for Mu96
//! (Eq. 7) and 1/20 for MG83 (Eq. 8).
//!
//! H is "the semi-thickness H of the disc defined in Sect. 2.2", that is
//! H = c_s / Omega_K of Eq. 10 with the run's sound speed (Eq. 12) and the
//! star's Keplerian frequency, not the thickness the particles happen to
//! have: a disc sampled with few particles is thinner or thicker than
//! c_s / Omega_K by its resolution and its viscous heating of the vertical
//! motions, and the paper's Table 3 is made with Eq. 10 (its ⟨h⟩/H is 0.59
//! to 0.60 in every run). Only when the snapshot records no equation of
//! state is H the Gaussian scale height fitted to rho(z) in the annulus
//! (Eq. 9), and [`AlphaCont::thickness`] says so.

use polars::prelude::col;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::global::disc::Disc;
use crate::global::frame_in;
use crate::global::table::{Diagnostic, Table};
use crate::global::vertical::annulus_profile;
use crate::grid::{Centre, Frame, Particles, RSpec, Weight, Whole};
use crate::meta::{LocallyIsothermal, Meta};
use crate::param::Param;
use crate::snapshot::Snapshot;
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};

/// Parameters of [`alpha_cont`].
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Annuli.
    pub r: RSpec,
    /// AV implementation (default: the snapshot header's, when it is one of
    /// the two).
    pub av: Option<AvKind>,
    /// AV alpha (default: the snapshot header's).
    pub alpha: Option<f64>,
    /// z bins of the density profile fitted for H (without an EOS).
    pub nz: usize,
    /// Equation of state replacing the snapshot's.
    pub eos: Option<LocallyIsothermal>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            r: RSpec::over_disc(15, false),
            av: None,
            alpha: None,
            nz: 30,
            eos: None,
        }
    }
}

/// One annulus.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct ContBin {
    /// Radius.
    pub R: f64,
    /// Mass-weighted ⟨h⟩_theta z.
    pub h_mean: f64,
    /// Its standard error.
    pub h_mean_err: f64,
    /// Semi-thickness H ([`AlphaCont::thickness`] says which).
    pub H: f64,
    /// Its error (0 for Eq. 10's).
    pub H_err: f64,
    /// alpha_cont (Eq. 7 or 8).
    pub alpha_cont: f64,
    /// Its error.
    pub alpha_cont_err: f64,
    /// Particles in the annulus.
    pub n: u64,
}

/// Where the semi-thickness H of Eqs. 7-8 comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Thickness {
    /// H = c_s / Omega_K (Eq. 10) of the equation of state and the star,
    /// as the paper defines it (Sect. 2.2).
    #[serde(rename = "c_s/Omega_K (Eq. 10)")]
    Eq10,
    /// The Gaussian scale height fitted to rho(z) in the annulus (Eq. 9),
    /// for a snapshot without an equation of state.
    #[serde(rename = "Gaussian fit of rho(z) (Eq. 9)")]
    Fitted,
}

/// alpha_cont(R).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlphaCont {
    /// AV implementation used.
    pub av: AvKind,
    /// AV alpha used.
    pub alpha: f64,
    /// Where H comes from.
    pub thickness: Thickness,
    /// Annuli, inside out.
    pub bins: Vec<ContBin>,
}

/// alpha_cont = k alpha ⟨h⟩ / H (Eqs. 7, 8), k the scheme's
/// [`AvKind::continuum_coefficient`].
pub fn continuum_alpha(av: AvKind, alpha: f64, h_mean: f64, h: f64) -> f64 {
    av.continuum_coefficient() * alpha * h_mean / h
}

/// The AV kind and alpha: the parameters, else the header.
fn av_of(meta: &Meta, params: &Params) -> Result<(AvKind, f64)> {
    let header = meta.av.as_ref();
    let kind = params
        .av
        .or_else(|| header.and_then(|a| a.scheme()))
        .ok_or_else(|| {
            Error::param(
                Param::Av,
                format!(
                    "alpha_cont needs the scheme of the artificial viscosity (the header says {}): \
                     give mg83 or mu96",
                    header.map_or("nothing".to_string(), |a| format!("`{}`", a.kind))
                ),
            )
        })?;
    let alpha = params
        .alpha
        .or_else(|| header.map(|a| a.alpha))
        .ok_or_else(|| {
            Error::param(
                Param::Alpha,
                "alpha_cont needs the alpha of the artificial viscosity, which the header does not record",
            )
        })?;
    // The scheme's own constructor checks alpha (Eqs. 7-8 have no beta).
    ArtificialViscosity::new(kind, alpha, 0.0)
        .map_err(|e| Error::param(Param::Alpha, format!("alpha_cont: {e}")))?;
    Ok((kind, alpha))
}

/// alpha_cont(R) in each annulus, with ⟨h⟩ averaged over azimuth and height
/// and H of Eq. 10 at the annulus' radius (module docs), or, without an
/// equation of state, from a Gaussian fit of rho(z) in the same annulus.
pub fn alpha_cont(snap: &Snapshot, params: &Params) -> Result<AlphaCont> {
    alpha_cont_in(&Whole, snap, params)
}

/// [`alpha_cont`] of the snapshot whose particles `parts` holds, `snap`
/// being this process's part of them.
pub fn alpha_cont_in(parts: &dyn Particles, snap: &Snapshot, params: &Params) -> Result<AlphaCont> {
    alpha_cont_on(
        parts,
        &snap.meta,
        &frame_in(parts, snap, params.centre, &["h"])?,
        params,
    )
}

/// [`alpha_cont_in`] of the particles of `frame` (which gives the centre:
/// `params.centre` is not used), `meta` the snapshot's header: for
/// diagnostics of one snapshot that share a held [`Frame`].
pub fn alpha_cont_on(
    parts: &dyn Particles,
    meta: &Meta,
    frame: &Frame,
    params: &Params,
) -> Result<AlphaCont> {
    let (av, alpha) = av_of(meta, params)?;
    let disc = Disc::from_meta(meta, params.eos);
    let lf = frame.select(&["h"])?;
    let axis = parts.axis(&params.r, &lf)?;
    let b = parts.bin(lf, axis, None, &[("h", col("h"))], Weight::Mass)?;
    let thickness = if disc.eos.is_some() {
        Thickness::Eq10
    } else {
        Thickness::Fitted
    };
    let bins = b
        .require(2)?
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let r = axis.centre(i);
            let (h, h_err) = match disc.h_analytic(r) {
                Some(h) => (h, 0.0),
                None => {
                    let v = annulus_profile(parts, frame, &disc, axis, i, params.nz, 3.0)?;
                    (v.H, v.H_err)
                }
            };
            let (hm, hm_err) = (c.mean[0], c.err[0]);
            let a = continuum_alpha(av, alpha, hm, h);
            Ok(ContBin {
                R: r,
                h_mean: hm,
                h_mean_err: hm_err,
                H: h,
                H_err: h_err,
                alpha_cont: a,
                alpha_cont_err: a * ((hm_err / hm).powi(2) + (h_err / h).powi(2)).sqrt(),
                n: c.n,
            })
        })
        .collect::<Result<_>>()?;
    Ok(AlphaCont {
        av,
        alpha,
        thickness,
        bins,
    })
}

impl Diagnostic for AlphaCont {
    fn table(&self) -> Table {
        let col = |f: fn(&ContBin) -> f64| self.bins.iter().map(f).collect::<Vec<_>>();
        Table::default()
            .f64("R", col(|b| b.R))
            .f64("h_mean", col(|b| b.h_mean))
            .f64("h_mean_err", col(|b| b.h_mean_err))
            .f64("H", col(|b| b.H))
            .f64("H_err", col(|b| b.H_err))
            .f64("alpha_cont", col(|b| b.alpha_cont))
            .f64("alpha_cont_err", col(|b| b.alpha_cont_err))
            .u64("n", self.bins.iter().map(|b| b.n).collect())
    }
}
