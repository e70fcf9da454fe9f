//! The numbers of Table 3 of the paper over the last snapshots of a run:
//! alpha_2D (App. B) and alpha_cont (Eqs. 7-8) at one radius, each fitted
//! on every snapshot of the window alone, then their mean with the
//! scatter of the single-snapshot values as its error.
//!
//! The paper measures its diagnostics at t = 100 (Sect. 2.2: "all figures
//! are plotted for that time"), and App. B fits alpha_2D on "a given
//! snapshot", so its Table 3 is one snapshot's fit with that fit's error.
//! One snapshot is one noisy sample of a flow that changes on the viscous
//! time (hundreds of orbits), so the window takes the last
//! [`WINDOW_ORBITS`] orbits at R = 1 as samples of the same state: 7
//! snapshots at the paper's t = 100 with 4 per orbit (t = 91.1 to 100),
//! at least half an output interval apart.
//! The standard deviation of the single-snapshot values is the error of
//! one of them, the number to set beside the paper's single fit; the
//! standard error of their mean (smaller by sqrt(n) when the snapshots
//! are independent, which a quarter orbit apart they need not be) is
//! recorded too.

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

use discdiag_analysis::fluct::TimeStat;
use discdiag_analysis::global::alpha::Form;
use discdiag_analysis::global::alpha_cont;
use discdiag_analysis::io::{self, ReadOptions};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::params::Params;
use crate::progress::Quiet;
use crate::series;
use crate::summary::Value;

/// Length of the window, in orbits at R = 1 (period 2 pi).
pub const WINDOW_ORBITS: f64 = 1.5;

/// The radius of Table 3 and Fig. 11 (Sect. 4.4.2).
pub const TABLE3_R: f64 = 1.0;

/// The model of Table 3's alpha_2D fits: the paper's procedure (App. B
/// step ii), Eq. 15 as printed with c_s0 = H(R0) Omega(R0) from the fit of
/// rho(z) at R0. At R = R0 it differs from TL02's Eq. 11 with the EOS's
/// c_s only by that c_s0, which is larger than the EOS's by how much
/// thicker than c_s/Omega the simulated disc is.
pub const TABLE3_FORM: Form = Form::Paper;

/// The file of a report directory that holds the window's numbers.
pub const FILE: &str = "window.json";

/// The start of the window of a run that ends at `t_last`, or `None` when
/// the window holds the whole run.
pub fn start(t_last: f64) -> Option<f64> {
    let t = t_last - TAU * WINDOW_ORBITS;
    (t > 0.0).then_some(t)
}

/// The single-snapshot numbers of one snapshot of the window.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotFit {
    /// The snapshot file.
    pub path: PathBuf,
    /// Its time.
    pub t: f64,
    /// alpha_2D fitted on it alone, when the fit succeeds.
    pub alpha_2d: Option<f64>,
    /// The error of that fit.
    pub alpha_2d_err: Option<f64>,
    /// Why the fit is missing or meaningless, when it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// alpha_cont in the fit annulus of this snapshot.
    pub alpha_cont: Option<f64>,
}

/// How long the run took, as `discdiag reproduce` measured it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Wall {
    /// Wall time of the simulation, seconds (up to its last snapshot in
    /// each call, when it was resumed).
    pub simulate_s: f64,
    /// Wall time of the report and the window's fits, seconds.
    pub report_s: f64,
    /// Particle-updates of the simulation, from its run.json (unknown for
    /// a resumed simulation, whose run.json counts its last call's only).
    pub particle_updates: Option<u64>,
    /// Worker threads of the simulation.
    pub threads: usize,
    /// The time of the snapshot an interrupted simulation was resumed
    /// from, if it was (its end time when only the report was left).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resumed_at: Option<f64>,
}

/// The numbers of Table 3 over the window.
#[allow(non_snake_case)]
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Window {
    /// The radius, code units.
    pub R: f64,
    /// The model of the fits (the window files written before this field
    /// were fitted with the default model).
    #[serde(default)]
    pub form: Form,
    /// The window's start asked for (`None`: the whole run after t = 0).
    pub t_min: Option<f64>,
    /// Every snapshot of the window, in time order.
    pub snapshots: Vec<SnapshotFit>,
    /// Mean of the single-snapshot alpha_2D with their standard deviation
    /// (with one snapshot, its fit's error).
    pub alpha_2d: Option<Value>,
    /// The standard error of that mean (standard deviation / sqrt(n)).
    pub alpha_2d_sem: Option<f64>,
    /// Mean of the single-snapshot alpha_cont with their standard
    /// deviation.
    pub alpha_cont: Option<Value>,
    /// The run's wall time, when `discdiag reproduce` made it.
    pub wall: Option<Wall>,
}

impl Window {
    /// Reads `DIR/window.json`; `None` when there is none.
    pub fn read(dir: &Path) -> Result<Option<Window>> {
        let path = dir.join(FILE);
        if !path.is_file() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path).map_err(|source| Error::Io {
            path: path.clone(),
            source,
        })?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| Error::Input {
                path,
                what: format!("not a discdiag window: {e}"),
            })
    }

    /// Writes `DIR/window.json` (under a temporary name, then renamed).
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(FILE);
        let tmp = dir.join(format!(".{FILE}.tmp"));
        let text = serde_json::to_string_pretty(self).map_err(|e| Error::Request(e.to_string()))?;
        std::fs::write(&tmp, text + "\n").map_err(|source| Error::Io {
            path: tmp.clone(),
            source,
        })?;
        std::fs::rename(&tmp, &path).map_err(|source| Error::Io { path, source })
    }
}

/// The mean of `values` with their standard deviation (n - 1), or with
/// `single_err` when there is one value.
fn mean_scatter(values: &[f64], single_err: Option<f64>) -> Option<Value> {
    match values {
        [] => None,
        [v] => single_err.map(|e| Value { value: *v, err: e }),
        _ => {
            let s = TimeStat::of(values);
            Some(Value {
                value: s.mean,
                err: s.std,
            })
        }
    }
}

/// alpha_2D and alpha_cont at `r` of the snapshot at `path`, each on it
/// alone.
fn single(path: &Path, p: &Params, r: f64) -> Result<SnapshotFit> {
    let snap = series::read(path, p)?;
    let samples = series::alpha_samples(&snap, p);
    let (fit, failures) = series::fits(p, &samples);
    let found = fit
        .as_ref()
        .ok()
        .and_then(|f| f.radii.iter().find(|x| x.R == r));
    let (alpha_2d, alpha_2d_err, note) = match found {
        Some(x) => (
            x.alpha_2d.is_finite().then_some(x.alpha_2d),
            x.alpha_2d_err.is_finite().then_some(x.alpha_2d_err),
            x.note.clone(),
        ),
        None => {
            let why = failures
                .iter()
                .find(|f| f.0 == r)
                .map(|f| f.1.clone())
                .or_else(|| fit.err());
            (None, None, why.or(Some("not fitted".into())))
        }
    };
    let alpha_cont = alpha_cont::alpha_cont(&snap, &p.alpha_cont_at(r))
        .ok()
        .and_then(|a| a.bins.first().map(|b| b.alpha_cont))
        .filter(|a| a.is_finite());
    Ok(SnapshotFit {
        path: path.to_path_buf(),
        t: snap.meta.time,
        alpha_2d,
        alpha_2d_err,
        note,
        alpha_cont,
    })
}

/// The snapshots (file, time; in time order) at least `min_spacing` apart,
/// walking back from the last: a snapshot closer than that to the later
/// one kept (the end of a run that is not a whole number of output
/// intervals) is nearly the same sample of the flow, and is left out.
fn spaced(times: Vec<(PathBuf, f64)>, min_spacing: f64) -> Vec<(PathBuf, f64)> {
    let mut kept: Vec<(PathBuf, f64)> = Vec::new();
    for (f, t) in times.into_iter().rev() {
        if kept
            .last()
            .is_none_or(|(_, later)| later - t >= min_spacing)
        {
            kept.push((f, t));
        }
    }
    kept.reverse();
    kept
}

/// The window's numbers at radius `r` over the snapshots `files` (in time
/// order) of one run: those at t >= `t_min` (every one when `None`), the
/// initial conditions at t = 0 left out, at least `min_spacing` apart
/// (`spaced`), each measured alone with the report's parameters `p`
/// (radial bins fitted to the first snapshot, as the report's are).
pub fn measure(
    files: &[PathBuf],
    p: &Params,
    r: f64,
    t_min: Option<f64>,
    min_spacing: f64,
) -> Result<Window> {
    let p = Params {
        fit_radii: vec![r],
        ..p.clone()
    };
    let first = series::start(files, &p, &Quiet)?;
    let p = &first.p;
    let header_only = ReadOptions {
        columns: Some(Vec::new()),
        ..p.read.clone()
    };
    let mut times = vec![(files[first.i0].clone(), first.snap.meta.time)];
    for f in &files[first.i0 + 1..] {
        times.push((f.clone(), io::read(f, &header_only)?.meta.time));
    }
    let chosen = spaced(
        times
            .into_iter()
            .filter(|(_, t)| *t > 0.0 && t_min.is_none_or(|m| *t >= m))
            .collect(),
        min_spacing,
    );
    if chosen.is_empty() {
        return Err(Error::Request(format!(
            "the window of Table 3 holds no snapshot after t = 0 (from t = {})",
            t_min.unwrap_or(0.0)
        )));
    }
    let snapshots: Vec<SnapshotFit> = chosen
        .par_iter()
        .map(|(f, _)| single(f, p, r))
        .collect::<Result<_>>()?;
    let a2: Vec<f64> = snapshots.iter().filter_map(|s| s.alpha_2d).collect();
    let ac: Vec<f64> = snapshots.iter().filter_map(|s| s.alpha_cont).collect();
    let single_err = |pick: fn(&SnapshotFit) -> Option<f64>| {
        snapshots
            .iter()
            .find(|s| s.alpha_2d.is_some())
            .and_then(pick)
    };
    let alpha_2d = mean_scatter(&a2, single_err(|s| s.alpha_2d_err));
    let alpha_cont = mean_scatter(&ac, Some(0.0));
    Ok(Window {
        R: r,
        form: p.fit_form,
        t_min,
        alpha_2d_sem: alpha_2d
            .filter(|_| a2.len() > 1)
            .map(|v| v.err / (a2.len() as f64).sqrt()),
        snapshots,
        alpha_2d,
        alpha_cont,
        wall: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_is_the_last_one_and_a_half_orbits() {
        // At the paper's t = 100 with a snapshot every pi/2: t = 91.1 .. 100.
        let t = start(100.0).unwrap();
        assert!((t - (100.0 - 3.0 * std::f64::consts::PI)).abs() < 1e-12);
        let k: Vec<u32> = (0..=63)
            .filter(|k| f64::from(*k) * std::f64::consts::FRAC_PI_2 >= t)
            .collect();
        assert_eq!(k, [58, 59, 60, 61, 62, 63]);
        assert_eq!(start(5.0), None);
    }

    #[test]
    fn a_snapshot_close_to_the_next_one_kept_is_left_out() {
        let at = |t: &[f64]| -> Vec<(PathBuf, f64)> {
            t.iter()
                .map(|&t| (PathBuf::from(format!("{t}")), t))
                .collect()
        };
        let times = |v: Vec<(PathBuf, f64)>| -> Vec<f64> { v.into_iter().map(|x| x.1).collect() };
        // t = 30 ends a run written every pi/2: 29.85 is 0.15 before it.
        let k = std::f64::consts::FRAC_PI_2;
        let run = at(&[14.0 * k, 18.0 * k, 19.0 * k, 30.0]);
        assert_eq!(times(spaced(run, 0.5 * k)), [14.0 * k, 18.0 * k, 30.0]);
        // The paper's t = 100 is 1.04 after 63 pi/2: both kept.
        let paper = at(&[62.0 * k, 63.0 * k, 100.0]);
        assert_eq!(times(spaced(paper, 0.5 * k)), [62.0 * k, 63.0 * k, 100.0]);
    }

    #[test]
    fn mean_and_sample_standard_deviation() {
        // 1, 2, 3, 4: mean 2.5, sample variance 5/3.
        let v = mean_scatter(&[1.0, 2.0, 3.0, 4.0], None).unwrap();
        assert!((v.value - 2.5).abs() < 1e-15);
        assert!((v.err - (5.0f64 / 3.0).sqrt()).abs() < 1e-14);
        assert_eq!(
            mean_scatter(&[0.3], Some(0.01)),
            Some(Value {
                value: 0.3,
                err: 0.01
            })
        );
        assert_eq!(mean_scatter(&[], Some(1.0)), None);
    }
}
