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
//! Its error is the sampling error of the particles followed: a
//! delete-one-group jackknife over [`GROUPS`] groups of them (every
//! [`GROUPS`]-th particle of the first snapshot). Each particle's whole
//! history stays in one group, so the error holds the correlation of D_T
//! over time, which the scatter of D_T(t) over the last third of the times
//! does not measure (a D_T(t) that has converged has no scatter whatever the
//! number of particles). A motion that every particle shares (a global
//! vertical mode) is part of D_T itself, not of this error.
//!
//! The integral needs the cadence to resolve the vertical oscillation of a
//! particle at Omega(R_s) (the vertical frequency of a Keplerian orbit). For
//! an oscillation v_z ~ cos(Omega t), the trapezoidal rule over spacings dt
//! gives D_T times (Omega dt / 2) / tan(Omega dt / 2): 0.92 at
//! Omega dt = 1, 0 at the Nyquist limit Omega dt = pi, beyond which the
//! sampled oscillation aliases to a false lower frequency. A sequence with
//! a spacing of Omega dt > [`MAX_OMEGA_DT`] (fewer than 2 pi samples per
//! vertical period) gets a warning in [`Diffusion::warnings`]. So does a
//! correlation that decays within the first spacing (turbulence with a
//! correlation time shorter than the cadence): for S_zz ~ exp(-t / tau) the
//! trapezoidal rule gives D_T times (x / 2) / tanh(x / 2), x = dt / tau,
//! which is read off the measured first lag, S_zz(dt) / S_zz(0) = exp(-x)
//! ([`decay_bias`]); below [`MIN_FIRST_LAG`] the bias exceeds 10 %.
//!
//! The computation streams: [`Tracker::new`] keeps only the selected
//! particles' ids and initial `v_z` from the first snapshot, and
//! [`Tracker::push`] reads each later snapshot once, so only one snapshot
//! is in memory at a time. A selected particle missing from a later snapshot
//! (accreted) is dropped from then on and counted; snapshots without ids, or
//! with an id held twice, are errors.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::global::disc::Disc;
use crate::global::table::{Diagnostic, Table};
use crate::grid::{Axis, Centre};
use crate::meta::LocallyIsothermal;
use crate::snapshot::Snapshot;

/// Parameters of the diffusion diagnostic.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Radius `R_s` of the annulus.
    pub r: f64,
    /// Radial width of the annulus.
    pub dr: f64,
    /// Equation of state for `c_s H` (default: the first snapshot's).
    pub eos: Option<LocallyIsothermal>,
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

/// Particle groups of the jackknife error of the asymptotic `D_T`.
pub const GROUPS: usize = 32;

/// The largest snapshot spacing, in units of 1 / Omega(R_s), without a
/// warning that the cadence does not resolve the vertical oscillation.
pub const MAX_OMEGA_DT: f64 = 1.0;

/// The smallest first-lag correlation S_zz(dt) / S_zz(0) without a warning
/// that the cadence does not resolve the correlation's decay: exp(-x) with
/// (x / 2) / tanh(x / 2) = 1.1, a 10 % bias of the trapezoidal D_T.
pub const MIN_FIRST_LAG: f64 = 0.33;

/// The factor by which the trapezoidal rule overestimates the integral of
/// a correlation decaying as exp(-t / tau) sampled at spacing dt, from its
/// first lag `r1` = exp(-dt / tau): (x / 2) / tanh(x / 2), x = -ln r1;
/// `None` for a lag of at least [`MIN_FIRST_LAG`] (bias under 10 %) or not
/// positive (an oscillation, for the cadence warning to judge).
pub fn decay_bias(r1: f64) -> Option<f64> {
    (r1 > 0.0 && r1 < MIN_FIRST_LAG).then(|| {
        let x = -r1.ln();
        0.5 * x / (0.5 * x).tanh()
    })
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
    /// Omega(R_s), the vertical oscillation frequency of an orbit at R_s.
    pub omega: f64,
    /// The largest spacing of the snapshot times.
    pub dt_max: f64,
    /// Particles selected in the first snapshot.
    pub selected: u64,
    /// Selected particles that disappeared (accreted) before the last snapshot.
    pub dropped: u64,
    /// The correlation and its integral at each snapshot time.
    pub points: Vec<Point>,
    /// Mean of `D_T` over the last third of the times.
    pub d_t_asymptotic: f64,
    /// Its standard error, the jackknife over [`GROUPS`] particle groups
    /// (NaN for fewer than two particles).
    pub d_t_asymptotic_err: f64,
    /// The asymptotic value in units of `c_s H`.
    pub d_t_asymptotic_over_csh: f64,
    /// What makes `D_T` doubtful: a cadence that does not resolve the
    /// vertical oscillation ([`MAX_OMEGA_DT`]).
    pub warnings: Vec<String>,
}

/// The sums of `v_z(t) v_z(0)` over the particles of each jackknife group
/// at one time, and their counts.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Sample {
    t: f64,
    sum: Vec<f64>,
    n: Vec<u64>,
}

impl Sample {
    /// `S_zz` over every group but `skip` (none when `None`), NaN when no
    /// particle is left.
    fn szz(&self, skip: Option<usize>) -> f64 {
        let (mut s, mut n) = (0.0, 0u64);
        for g in (0..self.sum.len()).filter(|&g| Some(g) != skip) {
            s += self.sum[g];
            n += self.n[g];
        }
        if n == 0 { f64::NAN } else { s / n as f64 }
    }
}

/// The selected particles one snapshot holds, made by
/// [`Tracker::observe`] and added by [`Tracker::absorb`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Observation {
    /// Snapshot time.
    pub t: f64,
    /// Slot of each selected particle present, in the snapshot's order, and
    /// its `v_z` relative to the centre.
    hits: Vec<(usize, f64)>,
}

/// The running state of the streaming computation.
#[derive(Debug, Serialize, Deserialize)]
pub struct Tracker {
    params: Params,
    cs_h: f64,
    omega: f64,
    centre: Centre,
    /// Selected id -> slot; slot k is in jackknife group k % groups.
    slot: HashMap<u64, usize>,
    /// `v_z(0)` of each slot.
    vz0: Vec<f64>,
    /// Whether each slot is still followed.
    alive: Vec<bool>,
    /// Jackknife groups: [`GROUPS`], or fewer for fewer particles.
    groups: usize,
    samples: Vec<Sample>,
}

/// `D_T(t_k)` (Eq. 20) by the trapezoidal rule over `(t, S_zz)`.
fn integrate(t: &[f64], szz: &[f64]) -> Vec<f64> {
    let mut d = 0.0;
    std::iter::once(0.0)
        .chain((1..t.len()).map(|k| {
            d += 0.5 * (szz[k] + szz[k - 1]) * (t[k] - t[k - 1]);
            d
        }))
        .collect()
}

/// The asymptotic value of `D_T(t)`: its mean over the last third of the
/// times.
fn asymptotic(d_t: &[f64]) -> f64 {
    let tail = &d_t[(2 * d_t.len()) / 3..];
    tail.iter().sum::<f64>() / tail.len() as f64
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
        Axis::annulus(params.r, params.dr)?;
        let disc = Disc::from_meta(&first.meta, params.eos);
        let eos = disc.require_eos("D_T / (c_s H)")?;
        let cs = eos.sound_speed_at_radius(params.r);
        let omega = disc.omega(params.r);
        let cs_h = cs * cs / omega;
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
        let groups = GROUPS.min(vz0.len());
        let mut sample = Sample {
            t: first.meta.time,
            sum: vec![0.0; groups],
            n: vec![0; groups],
        };
        for (k, v) in vz0.iter().enumerate() {
            sample.sum[k % groups] += v * v;
            sample.n[k % groups] += 1;
        }
        Ok(Tracker {
            params: *params,
            cs_h,
            omega,
            centre: params.centre,
            alive: vec![true; vz0.len()],
            groups,
            samples: vec![sample],
            slot,
            vz0,
        })
    }

    /// The time of the last snapshot added.
    fn last_time(&self) -> f64 {
        self.samples.last().map_or(f64::NAN, |s| s.t)
    }

    /// Adds the next snapshot (later than the previous one).
    pub fn push(&mut self, snap: &Snapshot) -> Result<()> {
        let seen = self.observe(snap)?;
        self.absorb(&seen)
    }

    /// What [`Tracker::push`] takes from `snap`: the selected particles it
    /// holds, in its order, with their `v_z` relative to the centre. It
    /// leaves the tracker as it is, so that the snapshots of a series can
    /// be observed apart (on other processes) and absorbed in time order.
    pub fn observe(&self, snap: &Snapshot) -> Result<Observation> {
        let ids = unique_ids(snap)?;
        let vz = snap.f64s("vz")?;
        let vc = self.centre.resolve(snap)?.vel[2];
        let hits = ids
            .iter()
            .enumerate()
            .filter_map(|(i, id)| self.slot.get(id).map(|&k| (k, vz[i] - vc)))
            .collect();
        Ok(Observation {
            t: snap.meta.time,
            hits,
        })
    }

    /// Adds the observation of the next snapshot (later than the previous
    /// one): the particles it lacks are dropped from then on.
    pub fn absorb(&mut self, seen: &Observation) -> Result<()> {
        let t = seen.t;
        if t.is_nan() || t <= self.last_time() {
            return Err(Error::Diagnostic(format!(
                "snapshot times must increase: t = {t} follows t = {}",
                self.last_time()
            )));
        }
        let mut present = vec![false; self.vz0.len()];
        let mut sample = Sample {
            t,
            sum: vec![0.0; self.groups],
            n: vec![0; self.groups],
        };
        for &(k, vz) in &seen.hits {
            if self.alive[k] {
                present[k] = true;
                sample.sum[k % self.groups] += vz * self.vz0[k];
                sample.n[k % self.groups] += 1;
            }
        }
        for (a, p) in self.alive.iter_mut().zip(&present) {
            *a &= *p;
        }
        if sample.n.iter().all(|&n| n == 0) {
            return Err(Error::Diagnostic(format!(
                "none of the particles selected at R = {} is left at t = {t}",
                self.params.r
            )));
        }
        self.samples.push(sample);
        Ok(())
    }

    /// The asymptotic `D_T` without jackknife group `skip` (all groups for
    /// `None`).
    fn asymptotic_without(&self, skip: Option<usize>) -> f64 {
        let t: Vec<f64> = self.samples.iter().map(|s| s.t).collect();
        let szz: Vec<f64> = self.samples.iter().map(|s| s.szz(skip)).collect();
        asymptotic(&integrate(&t, &szz))
    }

    /// The delete-one-group jackknife standard error of the asymptotic
    /// `D_T`, sqrt((G - 1)/G sum_g (D_(g) - mean D_(g))^2), NaN for one
    /// group.
    fn jackknife_err(&self) -> f64 {
        let g = self.groups;
        if g < 2 {
            return f64::NAN;
        }
        let d: Vec<f64> = (0..g).map(|k| self.asymptotic_without(Some(k))).collect();
        let mean = d.iter().sum::<f64>() / g as f64;
        let ss: f64 = d.iter().map(|x| (x - mean).powi(2)).sum();
        ((g - 1) as f64 / g as f64 * ss).sqrt()
    }

    /// The warning when the largest snapshot spacing `dt_max` does not
    /// resolve the vertical oscillation at R_s ([`MAX_OMEGA_DT`]).
    fn cadence_warning(&self, dt_max: f64) -> Option<String> {
        let x = self.omega * dt_max;
        (x > MAX_OMEGA_DT).then(|| {
            let bias = if x < std::f64::consts::PI {
                format!(
                    "the trapezoidal D_T of an oscillation at Omega is {:.2} times the true one",
                    0.5 * x / (0.5 * x).tan()
                )
            } else {
                "beyond the Nyquist limit Omega dt = pi the vertical oscillation aliases".into()
            };
            format!(
                "D_T at R = {}: the snapshot spacing dt = {dt_max:.4} is {x:.2} / Omega(R) \
                 ({:.1} snapshots per vertical period 2 pi / Omega, Omega dt > {MAX_OMEGA_DT}): \
                 {bias}; write snapshots more often",
                self.params.r,
                std::f64::consts::TAU / x
            )
        })
    }

    /// The warning when the correlation `szz` (at times `t`) falls below
    /// [`MIN_FIRST_LAG`] of its start within the first spacing.
    fn decay_warning(&self, t: &[f64], szz: &[f64]) -> Option<String> {
        let r1 = szz[1] / szz[0];
        decay_bias(r1).map(|bias| {
            format!(
                "D_T at R = {}: S_zz falls to {r1:.2} of S_zz(0) within the first snapshot \
                 spacing dt = {:.4}: for a correlation decaying as exp(-t/tau) the trapezoidal \
                 D_T is then {bias:.2} times the true one; write snapshots more often",
                self.params.r,
                t[1] - t[0]
            )
        })
    }

    /// The result (needs at least two snapshots).
    pub fn finish(self) -> Result<Diffusion> {
        if self.samples.len() < 2 {
            return Err(Error::Diagnostic(
                "D_T needs at least two snapshots (a time sequence)".into(),
            ));
        }
        let t: Vec<f64> = self.samples.iter().map(|s| s.t).collect();
        let szz: Vec<f64> = self.samples.iter().map(|s| s.szz(None)).collect();
        let d_t = integrate(&t, &szz);
        let dt_max = t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        let d_t_asymptotic = asymptotic(&d_t);
        let points = self
            .samples
            .iter()
            .zip(szz.iter().zip(&d_t))
            .map(|(s, (&szz, &d_t))| Point {
                t: s.t,
                szz,
                d_t,
                d_t_over_csh: d_t / self.cs_h,
                n: s.n.iter().sum(),
            })
            .collect();
        Ok(Diffusion {
            R: self.params.r,
            dR: self.params.dr,
            cs_H: self.cs_h,
            omega: self.omega,
            dt_max,
            selected: self.vz0.len() as u64,
            dropped: self.alive.iter().filter(|a| !**a).count() as u64,
            points,
            d_t_asymptotic,
            d_t_asymptotic_err: self.jackknife_err(),
            d_t_asymptotic_over_csh: d_t_asymptotic / self.cs_h,
            warnings: self
                .cadence_warning(dt_max)
                .into_iter()
                .chain(self.decay_warning(&t, &szz))
                .collect(),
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
