//! The turbulent diffusion coefficient of Eqs. 20-21 (Sect. 3.2 M2, Fig. 15),
//! following particles by id through a sequence of snapshots:
//!
//! ```text
//! S_zz(t) = < v_z(t) v_z(0) >,      D_T(t) = integral_0^t S_zz(t') dt',
//! ```
//!
//! the average over the particles that are in the annulus `|R - R_s| < dR/2`
//! of the first snapshot, `v_z` relative to the centre's velocity, the
//! integral by the trapezoidal rule over the snapshot times. `D_T` is also
//! given in units of `c_s H` at `R_s` (Eqs. 10, 12), and its asymptotic value
//! is the mean over the last third of the times.
//!
//! The computation streams: [`Tracker::new`] keeps only the selected
//! particles' ids and initial `v_z` from the first snapshot, and
//! [`Tracker::push`] reads each later snapshot once, so only one snapshot
//! is in memory at a time. A selected particle missing from a later snapshot
//! (accreted) is dropped from then on and counted; snapshots without ids, or
//! with an id held twice, are errors.

use std::collections::HashMap;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::global::disc::Disc;
use crate::global::table::{Diagnostic, Table};
use crate::grid::Centre;
use crate::meta::Eos;
use crate::snapshot::Snapshot;

/// Parameters of the diffusion diagnostic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Radius `R_s` of the annulus.
    pub r: f64,
    /// Radial width of the annulus.
    pub dr: f64,
    /// Equation of state for `c_s H` (default: the first snapshot's).
    pub eos: Option<Eos>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            r: 2.0,
            dr: 0.2,
            eos: None,
        }
    }
}

/// One time of the correlation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Point {
    /// Snapshot time.
    pub t: f64,
    /// `S_zz(t)` (Eq. 21).
    pub szz: f64,
    /// `D_T(t)` (Eq. 20).
    pub d_t: f64,
    /// `D_T(t) / (c_s H)`.
    pub d_t_over_csh: f64,
    /// Particles still followed at `t`.
    pub n: u64,
}

/// `D_T(t)` at `R_s` and its asymptotic value.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct Diffusion {
    /// Radius `R_s`.
    pub R: f64,
    /// Radial width of the annulus.
    pub dR: f64,
    /// `c_s H` at `R_s`.
    pub cs_H: f64,
    /// Particles selected in the first snapshot.
    pub selected: u64,
    /// Selected particles that disappeared (accreted) before the last snapshot.
    pub dropped: u64,
    /// The correlation and its integral at each snapshot time.
    pub points: Vec<Point>,
    /// Mean of `D_T` over the last third of the times.
    pub d_t_asymptotic: f64,
    /// Standard deviation of `D_T` over the last third of the times.
    pub d_t_asymptotic_std: f64,
    /// The asymptotic value in units of `c_s H`.
    pub d_t_asymptotic_over_csh: f64,
}

/// The running state of the streaming computation.
#[derive(Debug)]
pub struct Tracker {
    params: Params,
    cs_h: f64,
    centre: Centre,
    /// Selected id -> slot.
    slot: HashMap<u64, usize>,
    /// `v_z(0)` of each slot.
    vz0: Vec<f64>,
    /// Whether each slot is still followed.
    alive: Vec<bool>,
    points: Vec<Point>,
    /// `(t, S_zz)` of the last snapshot.
    last: (f64, f64),
    d_t: f64,
}

/// The ids of `snap`, checked unique.
fn unique_ids(snap: &Snapshot) -> Result<&[u64]> {
    let ids = snap.ids().map_err(|_| {
        Error::Diagnostic(format!(
            "the snapshot at t = {} has no particle ids: D_T follows particles by id",
            snap.meta.time
        ))
    })?;
    let mut seen = std::collections::HashSet::with_capacity(ids.len());
    if let Some(dup) = ids.iter().find(|&&id| !seen.insert(id)) {
        return Err(Error::Diagnostic(format!(
            "the snapshot at t = {} holds the id {dup} twice: ids must be unique",
            snap.meta.time
        )));
    }
    Ok(ids)
}

impl Tracker {
    /// Selects the particles of the annulus in the first snapshot (needs
    /// `id`, `vz` and an equation of state).
    pub fn new(first: &Snapshot, params: &Params) -> Result<Tracker> {
        if !(params.r.is_finite() && params.r > 0.0 && params.dr.is_finite() && params.dr > 0.0) {
            return Err(Error::Diagnostic(format!(
                "the annulus needs a positive R and dR, got R = {}, dR = {}",
                params.r, params.dr
            )));
        }
        let disc = Disc::from_meta(&first.meta, params.eos);
        let eos = disc.require_eos("D_T / (c_s H)")?;
        let cs = eos.cs(params.r);
        let cs_h = cs * cs / disc.omega(params.r);
        let ids = unique_ids(first)?;
        let origin = params.centre.resolve(first)?;
        let (x, y, vz) = (first.f64s("x")?, first.f64s("y")?, first.f64s("vz")?);
        let mut slot = HashMap::new();
        let mut vz0 = Vec::new();
        for i in 0..first.len() {
            let r = (x[i] - origin.pos[0]).hypot(y[i] - origin.pos[1]);
            if (r - params.r).abs() < 0.5 * params.dr {
                slot.insert(ids[i], vz0.len());
                vz0.push(vz[i] - origin.vel[2]);
            }
        }
        if vz0.is_empty() {
            return Err(Error::Diagnostic(format!(
                "no particle in the annulus R = {} ± {} of the first snapshot",
                params.r,
                0.5 * params.dr
            )));
        }
        let szz = vz0.iter().map(|v| v * v).sum::<f64>() / vz0.len() as f64;
        if szz == 0.0 {
            return Err(Error::Diagnostic(format!(
                "the {} particles of the annulus have v_z = 0 in the first snapshot (t = {}), \
                 so S_zz vanishes: start the sequence after the initial conditions",
                vz0.len(),
                first.meta.time
            )));
        }
        let t = first.meta.time;
        Ok(Tracker {
            params: *params,
            cs_h,
            centre: params.centre,
            alive: vec![true; vz0.len()],
            points: vec![Point {
                t,
                szz,
                d_t: 0.0,
                d_t_over_csh: 0.0,
                n: vz0.len() as u64,
            }],
            slot,
            vz0,
            last: (t, szz),
            d_t: 0.0,
        })
    }

    /// Adds the next snapshot (later than the previous one).
    pub fn push(&mut self, snap: &Snapshot) -> Result<()> {
        let ids = unique_ids(snap)?;
        let t = snap.meta.time;
        if t.is_nan() || t <= self.last.0 {
            return Err(Error::Diagnostic(format!(
                "snapshot times must increase: t = {t} follows t = {}",
                self.last.0
            )));
        }
        let vz = snap.f64s("vz")?;
        let vc = self.centre.resolve(snap)?.vel[2];
        let mut present = vec![false; self.vz0.len()];
        let (mut sum, mut n) = (0.0, 0u64);
        for (i, id) in ids.iter().enumerate() {
            if let Some(&k) = self.slot.get(id)
                && self.alive[k]
            {
                present[k] = true;
                sum += (vz[i] - vc) * self.vz0[k];
                n += 1;
            }
        }
        for (a, p) in self.alive.iter_mut().zip(&present) {
            *a &= *p;
        }
        if n == 0 {
            return Err(Error::Diagnostic(format!(
                "none of the particles selected at R = {} is left at t = {t}",
                self.params.r
            )));
        }
        let szz = sum / n as f64;
        self.d_t += 0.5 * (szz + self.last.1) * (t - self.last.0);
        self.points.push(Point {
            t,
            szz,
            d_t: self.d_t,
            d_t_over_csh: self.d_t / self.cs_h,
            n,
        });
        self.last = (t, szz);
        Ok(())
    }

    /// The result (needs at least two snapshots).
    pub fn finish(self) -> Result<Diffusion> {
        let n = self.points.len();
        if n < 2 {
            return Err(Error::Diagnostic(
                "D_T needs at least two snapshots (a time sequence)".into(),
            ));
        }
        let tail: Vec<f64> = self.points[(2 * n) / 3..].iter().map(|p| p.d_t).collect();
        let stat = super::TimeStat::of(&tail);
        Ok(Diffusion {
            R: self.params.r,
            dR: self.params.dr,
            cs_H: self.cs_h,
            selected: self.vz0.len() as u64,
            dropped: self.alive.iter().filter(|a| !**a).count() as u64,
            points: self.points,
            d_t_asymptotic: stat.mean,
            d_t_asymptotic_std: stat.std,
            d_t_asymptotic_over_csh: stat.mean / self.cs_h,
        })
    }
}

/// `D_T(t)` over a sequence of snapshots, read one at a time from `snaps`.
pub fn diffusion(
    snaps: impl IntoIterator<Item = Result<Snapshot>>,
    params: &Params,
) -> Result<Diffusion> {
    let mut it = snaps.into_iter();
    let first = it
        .next()
        .ok_or_else(|| Error::Diagnostic("D_T needs a sequence of snapshots".into()))??;
    let mut tracker = Tracker::new(&first, params)?;
    drop(first);
    for snap in it {
        tracker.push(&snap?)?;
    }
    tracker.finish()
}

impl Diagnostic for Diffusion {
    /// Columns `t, szz, D_T, D_T_over_csH, n`.
    fn table(&self) -> Table {
        let col = |f: fn(&Point) -> f64| self.points.iter().map(f).collect();
        Table::default()
            .f64("t", col(|p| p.t))
            .f64("szz", col(|p| p.szz))
            .f64("D_T", col(|p| p.d_t))
            .f64("D_T_over_csH", col(|p| p.d_t_over_csh))
            .u64("n", self.points.iter().map(|p| p.n).collect())
    }
}
