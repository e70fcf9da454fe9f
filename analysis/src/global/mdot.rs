//! Mass accretion rates: the radial profile Mdot(R) (Sect. 3.1 (iii b),
//! Sect. 4.3.2, Fig. 6) and the central rate Mdot_0(t) (Sect. 4.3.1).

use polars::prelude::col;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::global::frame_in;
use crate::global::sigma::annulus_density;
use crate::global::table::{Diagnostic, Table};
use crate::grid::{Centre, Frame, Particles, RSpec, Weight, Whole};
use crate::meta::{Meta, Units};
use crate::snapshot::Snapshot;

/// Solar mass in g, as Phantom defines it (so a Phantom mass unit of one
/// solar mass converts to exactly 1 Msun).
pub const MSUN_G: f64 = 1.9891e33;

/// Conversion factor from a code-unit mass rate to Msun/yr.
pub fn msun_per_year(units: &Units) -> f64 {
    units.umass / MSUN_G / units.utime_years()
}

/// Parameters of [`mdot`].
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Radial bins.
    pub r: RSpec,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            r: RSpec::over_disc(40, false),
        }
    }
}

/// One annulus of the Mdot(R) profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct MdotBin {
    /// Radius (bin centre).
    pub R: f64,
    /// Mdot(R), code units (positive: accretion, inflow).
    pub mdot: f64,
    /// Its error.
    pub mdot_err: f64,
    /// Surface density (Eq. 14).
    pub sigma: f64,
    /// Mass-weighted <v_R>_theta z.
    pub vR: f64,
    /// Its standard error.
    pub vR_err: f64,
    /// Number of particles.
    pub n: u64,
}

/// Mdot(R) and the radius R_t where it changes sign.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MdotProfile {
    /// Annuli, inside out.
    pub bins: Vec<MdotBin>,
    /// First radius where the flow turns from accretion (inside) to
    /// decretion (outside), linearly interpolated ([`turnover`]); `None`
    /// if it does not, or only within the errors.
    pub r_t: Option<f64>,
    /// Code-unit rate -> Msun/yr, when the snapshot has units.
    pub msun_per_yr: Option<f64>,
}

/// Local mass accretion rate Mdot(R) = -2 pi R Sigma <v_R>_theta z
/// (Sect. 3.1 (iii b)); its error propagates those of Sigma and <v_R>.
pub fn accretion_rate(r: f64, sigma: f64, vr: f64) -> f64 {
    -2.0 * std::f64::consts::PI * r * sigma * vr
}

/// How many standard errors an annulus's Mdot must lie off zero for its
/// sign to count in [`turnover`]: at three, an annulus of a disc without
/// net flow passes with probability 0.3 %, so a profile of 40 annuli of
/// noise rarely shows a turnover, while the annuli of a real flow away from
/// R_t pass easily.
pub const SIGNIFICANT: f64 = 3.0;

/// The radius R_t where the flow turns from accretion (inside) to decretion
/// (outside), Sect. 4.3.2: the first change of sign from `> 0` to `<= 0`
/// of the profile, linearly interpolated, between the first annulus of
/// significant decretion (Mdot below -[`SIGNIFICANT`] standard errors)
/// that lies outside one of significant accretion and the last annulus of
/// significant accretion inside it. `None` when no significant
/// accretion is followed by significant decretion: a change of sign within
/// the errors is noise, not a turnover.
pub fn turnover(bins: &[MdotBin]) -> Option<f64> {
    let sign = |b: &MdotBin| {
        if b.mdot > SIGNIFICANT * b.mdot_err {
            1
        } else if b.mdot < -SIGNIFICANT * b.mdot_err {
            -1
        } else {
            0
        }
    };
    let mut inflow = None;
    for (k, b) in bins.iter().enumerate() {
        match (sign(b), inflow) {
            (1, _) => inflow = Some(k),
            (-1, Some(i)) => {
                return bins[i..=k].windows(2).find_map(|w| {
                    (w[0].mdot > 0.0 && w[1].mdot <= 0.0)
                        .then(|| w[0].R + (w[1].R - w[0].R) * w[0].mdot / (w[0].mdot - w[1].mdot))
                });
            }
            _ => {}
        }
    }
    None
}

/// The radial profile Mdot(R). Every annulus needs at least 2 particles.
pub fn mdot(snap: &Snapshot, params: &Params) -> Result<MdotProfile> {
    mdot_in(&Whole, snap, params)
}

/// [`mdot`] of the snapshot whose particles `parts` holds, `snap` being
/// this process's part of them.
pub fn mdot_in(parts: &dyn Particles, snap: &Snapshot, params: &Params) -> Result<MdotProfile> {
    mdot_on(
        parts,
        &snap.meta,
        &frame_in(parts, snap, params.centre, &["vR"])?,
        params,
    )
}

/// [`mdot_in`] of the particles of `frame` (which gives the centre:
/// `params.centre` is not used), `meta` the snapshot's header: for
/// diagnostics of one snapshot that share a held [`Frame`].
pub fn mdot_on(
    parts: &dyn Particles,
    meta: &Meta,
    frame: &Frame,
    params: &Params,
) -> Result<MdotProfile> {
    let lf = frame.select(&["vR"])?;
    let axis = parts.axis(&params.r, &lf)?;
    let b = parts.bin(lf, axis, None, &[("vR", col("vR"))], Weight::Mass)?;
    let bins: Vec<MdotBin> = b
        .require(2)?
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let (lo, hi) = (axis.edge(i), axis.edge(i + 1));
            let r = axis.centre(i);
            let sigma = annulus_density(c.mass, lo, hi);
            let sigma_err = annulus_density(c.mass2.sqrt(), lo, hi);
            let (vr, vr_err) = (c.mean[0], c.err[0]);
            MdotBin {
                R: r,
                mdot: accretion_rate(r, sigma, vr),
                mdot_err: accretion_rate(r, 1.0, 1.0).abs()
                    * ((sigma * vr_err).powi(2) + (vr * sigma_err).powi(2)).sqrt(),
                sigma,
                vR: vr,
                vR_err: vr_err,
                n: c.n,
            }
        })
        .collect();
    Ok(MdotProfile {
        r_t: turnover(&bins),
        bins,
        msun_per_yr: meta.units.as_ref().map(msun_per_year),
    })
}

impl Diagnostic for MdotProfile {
    fn table(&self) -> Table {
        let col = |f: fn(&MdotBin) -> f64| self.bins.iter().map(f).collect::<Vec<_>>();
        let t = Table::default()
            .f64("R", col(|b| b.R))
            .f64("mdot", col(|b| b.mdot))
            .f64("mdot_err", col(|b| b.mdot_err));
        let t = match self.msun_per_yr {
            Some(k) => t
                .f64(
                    "mdot_msun_yr",
                    col(|b| b.mdot).iter().map(|m| m * k).collect(),
                )
                .f64(
                    "mdot_err_msun_yr",
                    col(|b| b.mdot_err).iter().map(|m| m * k).collect(),
                ),
            None => t,
        };
        t.f64("sigma", col(|b| b.sigma))
            .f64("vR", col(|b| b.vR))
            .f64("vR_err", col(|b| b.vR_err))
            .u64("n", self.bins.iter().map(|b| b.n).collect())
    }
}

/// One interval of the central accretion rate.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CentralRate {
    /// Mid-time of the interval, code units.
    pub t: f64,
    /// Mdot_0 = Delta M_accreted / Delta t, code units.
    pub mdot0: f64,
}

/// Mdot_0(t) in code units and, when known, Msun/yr.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CentralProfile {
    /// One rate per pair of successive snapshots.
    pub rates: Vec<CentralRate>,
    /// Code-unit rate -> Msun/yr, when the snapshots have units.
    pub msun_per_yr: Option<f64>,
}

/// The mass the star has taken in by the time of `m`: the growth of the
/// first sink's mass when the snapshot has sinks (Phantom adds the mass of
/// the particles a sink accretes to the sink, and also keeps those particles
/// with h < 0, so counting both would count it twice), else the accreted
/// total (Phantom's h < 0 particles with a fixed external star; the native
/// accreted totals of the simulator).
fn central_mass(m: &Meta) -> f64 {
    m.sinks.first().map_or(m.accreted.mass, |s| s.m)
}

/// The central accretion rate Mdot_0(t) (Sect. 4.3.1) from the mass the star
/// has taken in (`central_mass`): finite differences between successive
/// snapshots, sorted by time.
pub fn central(metas: &[Meta]) -> Result<CentralProfile> {
    let mut pts: Vec<(f64, f64)> = metas.iter().map(|m| (m.time, central_mass(m))).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    if pts.len() < 2 {
        return Err(Error::Diagnostic(format!(
            "the central accretion rate needs at least 2 snapshots, got {}",
            pts.len()
        )));
    }
    let rates = pts
        .windows(2)
        .map(|w| {
            let dt = w[1].0 - w[0].0;
            if dt <= 0.0 {
                return Err(Error::Diagnostic(format!(
                    "two snapshots have the same time {}: cannot difference the accreted mass",
                    w[0].0
                )));
            }
            Ok(CentralRate {
                t: 0.5 * (w[0].0 + w[1].0),
                mdot0: (w[1].1 - w[0].1) / dt,
            })
        })
        .collect::<Result<_>>()?;
    Ok(CentralProfile {
        rates,
        msun_per_yr: metas
            .first()
            .and_then(|m| m.units.as_ref())
            .map(msun_per_year),
    })
}

impl Diagnostic for CentralProfile {
    fn table(&self) -> Table {
        let t = Table::default()
            .f64("t", self.rates.iter().map(|r| r.t).collect())
            .f64("mdot0", self.rates.iter().map(|r| r.mdot0).collect());
        match self.msun_per_yr {
            Some(k) => t.f64(
                "mdot0_msun_yr",
                self.rates.iter().map(|r| r.mdot0 * k).collect(),
            ),
            None => t,
        }
    }
}
