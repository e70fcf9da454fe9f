//! The pass over a snapshot series: each snapshot is read once, every
//! per-snapshot product is taken from it (the fluctuation mean fields, the
//! ring spectra and PDF samples, the sector sums of the alpha_2D fit, the
//! header for Mdot_0, the D_T tracker's positions, and the single-snapshot
//! diagnostics on the last snapshot or on each), and it is dropped.
//! Snapshots are processed in parallel in windows of one per rayon thread
//! (at most four), in order, so that memory holds a window of snapshots and
//! the small products, never the series.

use std::path::{Path, PathBuf};

use discdiag_analysis::error::shown;
#[cfg(feature = "mpi")]
use discdiag_analysis::fluct::diffusion::Observation;
use discdiag_analysis::fluct::diffusion::Tracker;
use discdiag_analysis::fluct::pdf::{self, Quantity, Sample};
use discdiag_analysis::fluct::ring::Ring;
use discdiag_analysis::fluct::spectrum::{self, SnapshotSpectrum};
use discdiag_analysis::fluct::turbulence::{self, MeanField};
use discdiag_analysis::global::alpha::{self, AlphaFit, RadiusSample};
use discdiag_analysis::global::alpha_cont::{self, AlphaCont};
use discdiag_analysis::global::mach::{self, MachProfile};
use discdiag_analysis::global::mdot::{self, MdotProfile};
use discdiag_analysis::global::reynolds::{self, MachAt, Reynolds};
use discdiag_analysis::global::sigma::{self, SigmaProfile};
use discdiag_analysis::global::vertical::{self, ScaleHeights, VerticalProfile};
use discdiag_analysis::global::vrmap::{self, VrMap};
use discdiag_analysis::io::{self, ReadOptions};
use discdiag_analysis::meta::Units;
use discdiag_analysis::render::{self, Image, View};
use discdiag_analysis::snapshot::range_of;
use discdiag_analysis::{Meta, Param, Snapshot};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::params::Params;
use crate::progress::Progress;
use discdiag_analysis::grid::{DiscExtent, Frame, Whole};

/// A diagnostic's result, or why it could not be made on this snapshot.
pub type Outcome<T> = std::result::Result<T, String>;

fn outcome<T>(r: discdiag_analysis::Result<T>) -> Outcome<T> {
    r.map_err(|e| e.to_string())
}

/// The single-snapshot diagnostics of the global flow (Sect. 4).
#[derive(Debug)]
pub struct Global {
    /// The snapshot.
    pub path: PathBuf,
    /// Its time.
    pub time: f64,
    /// Its units.
    pub units: Option<Units>,
    /// Sigma(R) (Eq. 14).
    pub sigma: Outcome<SigmaProfile>,
    /// rho(z) at the first fit radius (Fig. 2).
    pub vertical: Outcome<VerticalProfile>,
    /// H(R).
    pub heights: Outcome<ScaleHeights>,
    /// <v_R>(R, z) (Fig. 3).
    pub vr_map: Outcome<VrMap>,
    /// Midplane Mach number.
    pub mach: Outcome<MachProfile>,
    /// Mdot(R) (Fig. 6).
    pub mdot: Outcome<MdotProfile>,
    /// alpha_2D (App. B).
    pub alpha: Outcome<AlphaFit>,
    /// alpha_cont(R) (Eqs. 7-8).
    pub alpha_cont: Outcome<AlphaCont>,
    /// alpha_cont in each fit annulus.
    pub alpha_cont_at: Vec<Outcome<AlphaCont>>,
    /// The midplane Mach number in each fit annulus (for Re_eff).
    pub fit_mach: Outcome<Vec<MachAt>>,
    /// Re_eff (Eq. 16).
    pub reynolds: Outcome<Reynolds>,
    /// Fit radii at which alpha_2D could not be fitted, with why.
    pub fit_failures: Vec<(f64, String)>,
    /// Face-on column density.
    pub face_on: Outcome<Image>,
    /// Edge-on column density.
    pub edge_on: Outcome<Image>,
}

impl Global {
    /// The record of a snapshot on which nothing was measured yet (the
    /// analysis-accuracy runs fill in what they measure).
    pub fn unmeasured(snap: &Snapshot, path: &Path) -> Global {
        fn not<T>() -> Outcome<T> {
            Err("not measured".into())
        }
        Global {
            path: path.to_path_buf(),
            time: snap.meta.time,
            units: snap.meta.units,
            sigma: not(),
            vertical: not(),
            heights: not(),
            vr_map: not(),
            mach: not(),
            mdot: not(),
            alpha: not(),
            alpha_cont: not(),
            alpha_cont_at: Vec::new(),
            fit_mach: not(),
            reynolds: not(),
            fit_failures: Vec::new(),
            face_on: not(),
            edge_on: not(),
        }
    }
}

/// The cylindrical columns that the mean fields and the alpha_2D samples
/// of a step read (with `m`, `R` and `zc`).
const STEP_COLUMNS: [&str; 4] = ["vR", "vtheta", "vz", "theta"];

/// The particles of `snap` about the report's centre with the cylindrical
/// columns of a step, computed once and held while the step's products
/// read them (those the snapshot cannot make are left out, and a product
/// that needs one says so).
pub fn step_frame(snap: &Snapshot, p: &Params) -> Outcome<Frame> {
    held_frame(snap, p, &STEP_COLUMNS)
}

/// The particles of `snap` about the report's centre with `columns` (and
/// `m`, `R`, `zc`), computed once and held; those the snapshot cannot make
/// are left out, and a diagnostic that needs one says so.
fn held_frame(snap: &Snapshot, p: &Params, columns: &[&str]) -> Outcome<Frame> {
    outcome(
        p.centre
            .resolve(snap)
            .and_then(|origin| Frame::available(snap, origin, columns)?.held()),
    )
}

/// The alpha_2D samples of `snap` at every fit radius (App. B (i)-(ii)),
/// each its own outcome, so that a radius the fit cannot do (too few
/// particles in its z bins, say) leaves the others.
pub fn alpha_samples(snap: &Snapshot, p: &Params) -> Vec<Outcome<RadiusSample>> {
    per_radius(outcome(alpha::sample(snap, &p.alpha())), p)
}

/// [`alpha_samples`] from the step `frame` of `snap`.
pub fn alpha_samples_on(
    snap: &Snapshot,
    frame: &Outcome<Frame>,
    p: &Params,
) -> Vec<Outcome<RadiusSample>> {
    let samples = on(frame, |f| {
        alpha::sample_on(&Whole, &snap.meta, f, &p.alpha())
    });
    per_radius(samples, p)
}

/// The outcome of each fit radius: its own, or the error common to all.
fn per_radius(
    samples: Outcome<Vec<discdiag_analysis::Result<RadiusSample>>>,
    p: &Params,
) -> Vec<Outcome<RadiusSample>> {
    match samples {
        Ok(v) => v.into_iter().map(outcome).collect(),
        Err(e) => vec![Err(e); p.fit_radii.len()],
    }
}

/// alpha_2D at every fit radius from the samples of one or more snapshots
/// (`per_radius`, in the order of the fit radii; a time average needs
/// every snapshot's), and the radii that could not be fitted, with why.
pub fn alpha_fit(
    per_radius: Vec<Outcome<Vec<RadiusSample>>>,
    p: &Params,
) -> (Outcome<AlphaFit>, Vec<(f64, String)>) {
    let a = p.alpha();
    let (mut done, mut failed) = (Vec::new(), Vec::new());
    for (&r, samples) in a.radii.iter().zip(per_radius) {
        match samples.and_then(|s| outcome(alpha::fit_samples(&s, &a))) {
            Ok(f) => done.push(f),
            Err(e) => failed.push((r, e)),
        }
    }
    let fit = if done.is_empty() {
        Err(failed
            .iter()
            .map(|(r, e)| format!("R = {r}: {e}"))
            .collect::<Vec<_>>()
            .join("; "))
    } else {
        Ok(AlphaFit::from_radii(done, a.form, a.joint))
    };
    (fit, failed)
}

/// alpha_2D at every fit radius of one snapshot from its `samples` (App.
/// B); the radii that failed, with why.
pub fn fits(
    p: &Params,
    samples: &[Outcome<RadiusSample>],
) -> (Outcome<AlphaFit>, Vec<(f64, String)>) {
    alpha_fit(
        samples.iter().map(|s| s.clone().map(|s| vec![s])).collect(),
        p,
    )
}

/// Re_eff (Eq. 16) from the Mach numbers of the fit annuli and an alpha_2D
/// fit.
pub fn reynolds_of(mach: &Outcome<Vec<MachAt>>, fit: &Outcome<AlphaFit>) -> Outcome<Reynolds> {
    match (mach, fit) {
        (Ok(m), Ok(f)) => Ok(Reynolds::of(m, f)),
        (Err(e), _) | (_, Err(e)) => Err(e.clone()),
    }
}

/// The cylindrical columns that the global diagnostics read (with `m`,
/// `R` and `zc`): v_R for the v_R map and Mdot, the velocities about the
/// centre for the Mach numbers, h for alpha_cont.
const GLOBAL_COLUMNS: [&str; 5] = ["vR", "vx", "vy", "vz", "h"];

/// The outcome of the diagnostic `f` of the particles of `frame`, or the
/// error that left no frame.
fn on<T>(
    frame: &Outcome<Frame>,
    f: impl FnOnce(&Frame) -> discdiag_analysis::Result<T>,
) -> Outcome<T> {
    match frame {
        Ok(frame) => outcome(f(frame)),
        Err(e) => Err(e.clone()),
    }
}

/// The global diagnostics of one snapshot, each computed independently
/// (in parallel) so that one failing leaves the others, all from one held
/// frame of the snapshot; the alpha_2D fit from the snapshot's `samples`
/// ([`alpha_samples`]).
pub fn global(
    snap: &Snapshot,
    path: &Path,
    p: &Params,
    samples: &[Outcome<RadiusSample>],
) -> Global {
    global_on(
        snap,
        path,
        p,
        samples,
        &held_frame(snap, p, &GLOBAL_COLUMNS),
    )
}

/// [`global`] from `frame`, a held frame of `snap` about the report's
/// centre with the columns of [`GLOBAL_COLUMNS`].
fn global_on(
    snap: &Snapshot,
    path: &Path,
    p: &Params,
    samples: &[Outcome<RadiusSample>],
    frame: &Outcome<Frame>,
) -> Global {
    let mut g = Global::unmeasured(snap, path);
    let meta = &snap.meta;
    {
        let Global {
            sigma,
            vertical,
            heights,
            vr_map,
            mach,
            mdot,
            alpha,
            alpha_cont,
            alpha_cont_at,
            fit_mach,
            fit_failures,
            face_on,
            edge_on,
            ..
        } = &mut g;
        rayon::scope(|s| {
            s.spawn(|_| {
                *sigma = on(frame, |f| sigma::sigma_on(&Whole, f, meta.time, &p.sigma()));
            });
            s.spawn(|_| {
                *vertical = on(frame, |f| {
                    vertical::vertical_on(&Whole, meta, f, &p.vertical())
                });
            });
            s.spawn(|_| {
                *heights = on(frame, |f| {
                    vertical::scale_heights_on(&Whole, meta, f, &p.scale_heights())
                });
            });
            s.spawn(|_| *vr_map = on(frame, |f| vrmap::vr_map_on(&Whole, meta, f, &p.vr_map())));
            s.spawn(|_| *mach = on(frame, |f| mach::mach_on(&Whole, meta, f, &p.mach())));
            s.spawn(|_| *mdot = on(frame, |f| mdot::mdot_on(&Whole, meta, f, &p.mdot())));
            s.spawn(|_| (*alpha, *fit_failures) = fits(p, samples));
            s.spawn(|_| {
                *fit_mach = on(frame, |f| {
                    reynolds::mach_at_on(&Whole, meta, f, &p.fit_radii, &p.reynolds())
                });
            });
            s.spawn(|_| *face_on = outcome(render::render(snap, &p.render(View::Face))));
            s.spawn(|_| *edge_on = outcome(render::render(snap, &p.render(View::Edge))));
            s.spawn(|_| {
                let cont = |q: alpha_cont::Params| {
                    on(frame, |f| alpha_cont::alpha_cont_on(&Whole, meta, f, &q))
                };
                *alpha_cont = cont(p.alpha_cont());
                *alpha_cont_at = p
                    .fit_radii
                    .iter()
                    .map(|&r| cont(p.alpha_cont_at(r)))
                    .collect();
            });
        });
    }
    g.reynolds = reynolds_of(&g.fit_mach, &g.alpha);
    g
}

/// What one snapshot contributes to the time averages.
#[derive(Debug, Serialize, Deserialize)]
pub struct Step {
    /// The snapshot.
    pub path: PathBuf,
    /// Its header (time, accreted mass, sinks, AV).
    pub meta: Meta,
    /// Gas particles.
    pub n: u64,
    /// Mean field over the disc (alpha_RS, Ma_f).
    pub field: Outcome<MeanField>,
    /// Mean field over R in [1, 2.5] (delta).
    pub field_range: Outcome<MeanField>,
    /// Ring spectra.
    pub spectrum: Outcome<SnapshotSpectrum>,
    /// ln(rho/⟨rho⟩) on the ring.
    pub lnrho: Outcome<Sample>,
    /// a_theta on the ring.
    pub a_theta: Outcome<Sample>,
    /// The alpha_2D samples at every fit radius.
    pub alpha: Vec<Outcome<RadiusSample>>,
}

/// The mean fields of `snap` over the disc and over R in [1, 2.5], from
/// its step `frame`. Their radial bins span the disc extent of `p` (fixed
/// by the first snapshot), so that the cells of every snapshot line up.
pub fn mean_fields(
    snap: &Snapshot,
    frame: &Outcome<Frame>,
    p: &Params,
) -> (Outcome<MeanField>, Outcome<MeanField>) {
    let field = |tp: turbulence::Params| {
        on(frame, |f| {
            turbulence::mean_field_on(&Whole, &snap.meta, f, &tp, None)
        })
    };
    rayon::join(|| field(p.turbulence()), || field(p.anisotropy()))
}

/// The ring spectra and both PDF samples of `snap`, from one ring.
pub fn ring_products(
    snap: &Snapshot,
    p: &Params,
) -> (Outcome<SnapshotSpectrum>, Outcome<Sample>, Outcome<Sample>) {
    match Ring::build(snap, &p.ring()) {
        Ok(ring) => (
            outcome(spectrum::on_ring(snap, &ring)),
            outcome(pdf::sample_on(snap, &ring, &p.pdf(Quantity::LnRho))),
            outcome(pdf::sample_on(snap, &ring, &p.pdf(Quantity::ATheta))),
        ),
        Err(e) => {
            let e = e.to_string();
            (Err(e.clone()), Err(e.clone()), Err(e))
        }
    }
}

/// The products of one snapshot from its step `frame`, with its alpha_2D
/// `samples`.
fn step(
    snap: &Snapshot,
    frame: &Outcome<Frame>,
    path: &Path,
    p: &Params,
    samples: Vec<Outcome<RadiusSample>>,
) -> Step {
    let ((field, field_range), (spectrum, lnrho, a_theta)) =
        rayon::join(|| mean_fields(snap, frame, p), || ring_products(snap, p));
    Step {
        path: path.to_path_buf(),
        meta: snap.meta.clone(),
        n: snap.len() as u64,
        field,
        field_range,
        spectrum,
        lnrho,
        a_theta,
        alpha: samples,
    }
}

/// Everything the pass over the series collected.
#[derive(Debug)]
pub struct Series {
    /// One step per snapshot read, in order.
    pub steps: Vec<Step>,
    /// The global diagnostics of the last snapshot (alpha_2D and Re_eff
    /// of it alone: the report puts the series fit in their place).
    pub last: Global,
    /// The D_T tracker, or why D_T cannot be followed.
    pub tracker: Outcome<Tracker>,
    /// Snapshots skipped with `skip_bad`, with the reason.
    pub skipped: Vec<String>,
    /// Time of the first snapshot read.
    pub t_first: f64,
    /// The parameters with the radial bins fitted to the first snapshot.
    pub params: Params,
}

/// Reads one snapshot with the report's columns.
pub fn read(path: &Path, p: &Params) -> Result<Snapshot> {
    let opts = ReadOptions {
        columns: Some(Params::columns()),
        ..p.read.clone()
    };
    Ok(io::read(path, &opts)?)
}

/// Checks that every radius asked about lies inside `(lo, hi)`, the
/// radial span of the particles of the first snapshot (`path`).
fn check_radii(lo: f64, hi: f64, path: &Path, p: &Params) -> Result<()> {
    for (param, what, r) in p.radii() {
        if !(r > lo && r < hi) {
            return Err(Error::param_at(
                path,
                param,
                format!(
                    "{what} R = {r} is outside the disc, whose particles span R = {lo:.4} .. {hi:.4}"
                ),
            ));
        }
    }
    Ok(())
}

pub(crate) use discdiag_analysis::snapshot::RunIdentity;

/// Refuses (unless `p.mixed_runs`) the snapshot `snap` at `path` when its
/// header says it comes from another run than `first`, the identity of the
/// series' first snapshot at `first_path`: one clear line naming both.
pub(crate) fn same_run(
    first: &RunIdentity,
    first_path: &Path,
    snap: &Snapshot,
    path: &Path,
    p: &Params,
) -> Result<()> {
    match first.conflict(&RunIdentity::of(snap)) {
        Some(why) if !p.mixed_runs => Err(Error::param_at(
            path,
            Param::MixedRuns,
            format!(
                "from another run than {} ({why}); give the snapshots of one run, or accept several runs",
                first_path.display()
            ),
        )),
        _ => Ok(()),
    }
}

/// The D_T tracker through the series: it starts at the first averaged
/// snapshot that can start it (the initial conditions of a simulation have
/// no vertical motion to follow).
#[derive(Serialize, Deserialize)]
pub(crate) enum Track {
    /// Not started, with why the last attempt failed.
    Waiting(Option<String>),
    /// Following the particles.
    Running(Box<Tracker>),
    /// Stopped by an error.
    Failed(String),
    #[cfg(feature = "mpi")]
    /// It can start at this snapshot, which another process measured while
    /// this one's tracker was still waiting: it is followed again from
    /// there ([`retrack`]).
    StartsAt(PathBuf),
}

/// What the D_T tracker takes from a snapshot measured by another
/// process, which had the tracker as it stood after the first averaged
/// snapshot.
#[cfg(feature = "mpi")]
#[derive(Debug, Serialize, Deserialize)]
pub(crate) enum Sighting {
    /// Nothing: the snapshot is not averaged, or the tracker has stopped.
    Nothing,
    /// The tracker was waiting: whether it can start on this snapshot.
    Start(Outcome<()>),
    /// The tracker was running: the tracked particles the snapshot holds.
    Seen(Outcome<Observation>),
}

#[cfg(feature = "mpi")]
impl Sighting {
    /// What `tracker` (as the measuring process has it) takes from `snap`.
    pub(crate) fn of(tracker: &Track, snap: &Snapshot, p: &Params, t_first: f64) -> Sighting {
        if !p.averaged(snap.meta.time, t_first) {
            return Sighting::Nothing;
        }
        match tracker {
            Track::Waiting(_) | Track::StartsAt(_) => Sighting::Start(
                Tracker::new(snap, &p.diffusion())
                    .map(drop)
                    .map_err(|e| e.to_string()),
            ),
            Track::Running(t) => Sighting::Seen(outcome(t.observe(snap))),
            Track::Failed(_) => Sighting::Nothing,
        }
    }
}

/// Where the tracker takes a snapshot from.
pub(crate) enum Source {
    /// The snapshot itself, read by this process.
    Here(Box<Snapshot>),
    /// What another process saw of it.
    #[cfg(feature = "mpi")]
    There(Sighting),
}

impl Track {
    /// The tracker after the snapshot at `path` (averaged) from `source`.
    fn next(self, path: &Path, source: &Source, p: &Params) -> Track {
        let at = |e: String| format!("{}: {e}", path.display());
        match (self, source) {
            (Track::Waiting(_), Source::Here(snap)) => match Tracker::new(snap, &p.diffusion()) {
                Ok(t) => Track::Running(Box::new(t)),
                Err(e) => Track::Waiting(Some(at(e.to_string()))),
            },
            (Track::Running(mut tr), Source::Here(snap)) => match tr.push(snap) {
                Ok(()) => Track::Running(tr),
                Err(e) => Track::Failed(at(e.to_string())),
            },
            #[cfg(feature = "mpi")]
            (Track::Waiting(_), Source::There(Sighting::Start(Ok(())))) => {
                Track::StartsAt(path.to_path_buf())
            }
            #[cfg(feature = "mpi")]
            (Track::Waiting(_), Source::There(Sighting::Start(Err(e)))) => {
                Track::Waiting(Some(at(e.clone())))
            }
            #[cfg(feature = "mpi")]
            (Track::Running(mut tr), Source::There(Sighting::Seen(seen))) => {
                match seen
                    .clone()
                    .and_then(|o| tr.absorb(&o).map_err(|e| e.to_string()))
                {
                    Ok(()) => Track::Running(tr),
                    Err(e) => Track::Failed(at(e)),
                }
            }
            (t, _) => t,
        }
    }
}

/// The tracker followed from the snapshot at `from` through the later
/// `steps` (each read again), as the single pass would have followed it.
#[cfg(feature = "mpi")]
pub(crate) fn retrack(from: &Path, steps: &[Step], p: &Params, t_first: f64) -> Track {
    let later = steps
        .iter()
        .skip_while(|s| s.path != from)
        .filter(|s| p.averaged(s.meta.time, t_first));
    let mut track = Track::Waiting(None);
    for s in later {
        let snap = match read(&s.path, p) {
            Ok(snap) => snap,
            Err(e) => return Track::Failed(e.to_string()),
        };
        track = track.next(&s.path, &Source::Here(Box::new(snap)), p);
    }
    track
}

/// The cylindrical radii of the particles of `snap` about the report's
/// centre.
fn radii(snap: &Snapshot, p: &Params) -> Result<Vec<f64>> {
    let origin = p.centre.resolve(snap)?;
    let (x, y) = (snap.f64s("x")?, snap.f64s("y")?);
    Ok(x.iter()
        .zip(y)
        .map(|(x, y)| (x - origin.pos[0]).hypot(y - origin.pos[1]))
        .collect())
}

/// What the pass made of one file.
pub(crate) enum Done {
    /// Where the tracker takes the snapshot from (the snapshot itself is
    /// kept until the D_T tracker has seen it), its step and, with `each`,
    /// its global diagnostics.
    Read(Source, Box<Step>, Option<Box<Global>>),
    /// Skipped with `skip_bad`, with the reason.
    Skipped(String),
}

/// Reads `path`, or says why it is skipped (`skip_bad`).
pub(crate) fn read_or_skip(
    path: &Path,
    p: &Params,
    progress: &dyn Progress,
) -> Result<std::result::Result<Snapshot, String>> {
    match read(path, p) {
        Ok(s) => Ok(Ok(s)),
        Err(e) if p.skip_bad => {
            let why = e.to_string();
            progress.note(&format!("skipping {why}"));
            Ok(Err(why))
        }
        Err(e) => Err(e),
    }
}

/// Measures one snapshot: its step and, with `each`, its global
/// diagnostics, both from one held frame (with the columns of both when
/// `each`).
pub(crate) fn measure(snap: &Snapshot, path: &Path, p: &Params) -> (Step, Option<Box<Global>>) {
    let frame = if p.each {
        let mut columns = STEP_COLUMNS.to_vec();
        columns.extend(GLOBAL_COLUMNS.iter().filter(|c| !STEP_COLUMNS.contains(c)));
        held_frame(snap, p, &columns)
    } else {
        step_frame(snap, p)
    };
    let samples = alpha_samples_on(snap, &frame, p);
    rayon::join(
        || step(snap, &frame, path, p, samples.clone()),
        || {
            p.each
                .then(|| Box::new(global_on(snap, path, p, &samples, &frame)))
        },
    )
}

/// Measures one snapshot read by this process.
fn measure_here(snap: Snapshot, path: &Path, p: &Params) -> Done {
    let (s, g) = measure(&snap, path, p);
    Done::Read(Source::Here(Box::new(snap)), Box::new(s), g)
}

/// Snapshots in flight at once: one per thread, at most this many, so that
/// memory stays a few snapshots on any machine (each snapshot's own work
/// is parallel too).
pub(crate) const MAX_WINDOW: usize = 4;

/// The sequential side of the pass: what is kept of each snapshot, in
/// order.
pub(crate) struct Pass<'a> {
    p: &'a Params,
    each: &'a dyn Fn(&Global) -> Result<()>,
    pub(crate) steps: Vec<Step>,
    skipped: Vec<String>,
    pub(crate) tracker: Track,
    pub(crate) t_first: Option<f64>,
    previous: Option<(f64, PathBuf)>,
    last_snap: Option<(Box<Snapshot>, PathBuf)>,
    last_global: Option<Box<Global>>,
}

impl Pass<'_> {
    /// Takes in one file's result: times must increase; the tracker follows
    /// the averaged snapshots; the last snapshot (or its global
    /// diagnostics) is kept.
    pub(crate) fn absorb(&mut self, path: &Path, done: Done) -> Result<()> {
        let (source, step, g) = match done {
            Done::Read(source, step, g) => (source, step, g),
            Done::Skipped(why) => {
                self.skipped.push(why);
                return Ok(());
            }
        };
        let t = step.meta.time;
        if let Some((t0, prev)) = &self.previous
            && t <= *t0
        {
            return Err(Error::Input {
                path: path.to_path_buf(),
                what: format!(
                    "time {t} does not come after {t0} of {}: give the snapshots once each, in time order",
                    prev.display()
                ),
            });
        }
        self.previous = Some((t, path.to_path_buf()));
        let t_first = *self.t_first.get_or_insert(t);
        if self.p.averaged(t, t_first) {
            let old = std::mem::replace(&mut self.tracker, Track::Waiting(None));
            self.tracker = old.next(path, &source, self.p);
        }
        self.steps.push(*step);
        match (g, source) {
            (Some(g), _) => {
                (self.each)(&g)?;
                self.last_global = Some(g);
            }
            (None, Source::Here(snap)) => self.last_snap = Some((snap, path.to_path_buf())),
            #[cfg(feature = "mpi")]
            (None, Source::There(_)) => self.last_snap = None,
        }
        Ok(())
    }
}

/// The first readable snapshot of a series, which fixes the radial bins of
/// the whole pass and the run that every other snapshot must come from.
pub(crate) struct Start {
    /// Its index in the files.
    pub(crate) i0: usize,
    /// The snapshot.
    pub(crate) snap: Snapshot,
    /// The files before it, skipped as unreadable (`skip_bad`).
    pub(crate) skipped: Vec<String>,
    /// Its run.
    pub(crate) run: RunIdentity,
    /// The parameters fitted to the bulk of its disc ([`Params::fit_to`]).
    pub(crate) p: Params,
}

/// Checks the request, reads the first readable snapshot of `files` and
/// fits the parameters to its disc.
pub(crate) fn start(files: &[PathBuf], p: &Params, progress: &dyn Progress) -> Result<Start> {
    if files.is_empty() {
        return Err(Error::Request("no snapshots given".into()));
    }
    if let Some(t) = p.tmin.filter(|t| !t.is_finite()) {
        return Err(Error::param(
            Param::Tmin,
            format!("the start time {t} of the time averages must be finite"),
        ));
    }
    progress.stage("snapshots", files.len() as u64);
    let mut skipped = Vec::new();
    for (i, path) in files.iter().enumerate() {
        let got = read_or_skip(path, p, progress);
        progress.step();
        match got? {
            Ok(snap) => {
                let r = radii(&snap, p)?;
                let (lo, hi) = range_of(&r);
                if r.is_empty() {
                    return Err(Error::Input {
                        path: path.clone(),
                        what: "no gas particles".into(),
                    });
                }
                check_radii(lo, hi, path, p)?;
                return Ok(Start {
                    i0: i,
                    run: RunIdentity::of(&snap),
                    snap,
                    skipped,
                    p: p.fit_to(DiscExtent::of(r)),
                });
            }
            Err(why) => skipped.push(why),
        }
    }
    Err(Error::Request(format!(
        "every one of the {} snapshots was skipped as unreadable",
        files.len()
    )))
}

/// Reads and measures the snapshot at `path` (or skips it, `skip_bad`),
/// refusing one of another run than `run0`, that of the series' first
/// snapshot at `first`.
pub(crate) fn read_and_measure(
    path: &Path,
    p: &Params,
    run0: &RunIdentity,
    first: &Path,
    progress: &dyn Progress,
) -> Result<std::result::Result<Snapshot, String>> {
    let got = read_or_skip(path, p, progress)?;
    if let Ok(snap) = &got {
        same_run(run0, first, snap, path, p)?;
    }
    Ok(got)
}

impl<'a> Pass<'a> {
    /// An empty pass with `p` fitted to the first snapshot; `skipped`, the
    /// files before it that were skipped.
    pub(crate) fn new(
        p: &'a Params,
        each: &'a dyn Fn(&Global) -> Result<()>,
        skipped: Vec<String>,
        files: usize,
    ) -> Pass<'a> {
        Pass {
            p,
            each,
            steps: Vec::with_capacity(files),
            skipped,
            tracker: Track::Waiting(None),
            t_first: None,
            previous: None,
            last_snap: None,
            last_global: None,
        }
    }

    /// The parameters, fitted to the first snapshot.
    #[cfg(feature = "mpi")]
    pub(crate) fn params(&self) -> &'a Params {
        self.p
    }

    /// Keeps `snap`, read by this process, for the global diagnostics when
    /// it is the last snapshot of the pass.
    #[cfg(feature = "mpi")]
    pub(crate) fn keep_last(&mut self, snap: Snapshot, path: &Path) {
        if self.last_global.is_none() && self.steps.last().is_some_and(|s| s.path == path) {
            self.last_snap = Some((Box::new(snap), path.to_path_buf()));
        }
    }

    /// Whether an averaged snapshot has been taken in (so that the tracker
    /// has tried to start).
    #[cfg(feature = "mpi")]
    pub(crate) fn averaged_any(&self) -> bool {
        let t_first = self.t_first.unwrap_or_default();
        self.steps
            .iter()
            .any(|s| self.p.averaged(s.meta.time, t_first))
    }

    /// The series: the tracker followed again where it starts on a
    /// snapshot another process measured, the global diagnostics of the
    /// last snapshot (read again when this process does not hold it).
    pub(crate) fn finish(self, progress: &dyn Progress) -> Result<Series> {
        let p = self.p;
        let t_first = self.t_first.unwrap_or_default();
        if let Some(tmin) = p.tmin
            && !self.steps.iter().any(|s| p.averaged(s.meta.time, t_first))
        {
            let t_last = self.previous.as_ref().map_or(t_first, |(t, _)| *t);
            return Err(Error::param(
                Param::Tmin,
                format!(
                    "no snapshot at t >= {}, where the time averages start: the series spans t = {} .. {}",
                    shown(tmin),
                    shown(t_first),
                    shown(t_last)
                ),
            ));
        }
        let tracker = match self.tracker {
            #[cfg(feature = "mpi")]
            Track::StartsAt(from) => retrack(&from, &self.steps, p, t_first),
            t => t,
        };
        let last = match (self.last_global, self.last_snap) {
            (Some(g), _) => *g,
            (None, held) => {
                let Some(step) = self.steps.last() else {
                    return Err(Error::Request("no snapshot was read".into()));
                };
                let snap = match held {
                    Some((snap, _)) => *snap,
                    None => read(&step.path, p)?,
                };
                progress.stage("global diagnostics", 1);
                let g = global(&snap, &step.path, p, &step.alpha);
                progress.step();
                g
            }
        };
        Ok(Series {
            steps: self.steps,
            last,
            tracker: match tracker {
                Track::Running(t) => Ok(*t),
                Track::Waiting(why) => Err(why.unwrap_or_else(|| {
                    "no snapshot after the initial conditions (see the start time tmin of the averages)".into()
                })),
                Track::Failed(why) => Err(why),
                #[cfg(feature = "mpi")]
                Track::StartsAt(from) => Err(format!("{}: not followed", from.display())),
            },
            t_first,
            skipped: self.skipped,
            params: p.clone(),
        })
    }
}

/// One pass over `files` in order. With `p.each`, `each` receives the
/// global diagnostics of every snapshot as soon as they are made, so that
/// they can be written and dropped. A snapshot whose header says it comes
/// from another run than the first (its run id, else its particle count
/// with the accreted ones or its seed) stops the pass unless
/// `p.mixed_runs`; so does a `p.tmin` that is not a finite time or that
/// leaves no snapshot to average over.
pub fn run(
    files: &[PathBuf],
    p: &Params,
    progress: &dyn Progress,
    each: &dyn Fn(&Global) -> Result<()>,
) -> Result<Series> {
    let first = start(files, p, progress)?;
    let (i0, run, p) = (first.i0, &first.run, &first.p);
    let mut pass = Pass::new(p, each, first.skipped, files.len());
    pass.absorb(&files[i0], measure_here(first.snap, &files[i0], p))?;
    let window = rayon::current_num_threads().clamp(1, MAX_WINDOW);
    for chunk in files[i0 + 1..].chunks(window) {
        let done: Vec<Result<Done>> = chunk
            .par_iter()
            .map(|path| {
                Ok(
                    match read_and_measure(path, p, run, &files[i0], progress)? {
                        Ok(snap) => measure_here(snap, path, p),
                        Err(why) => Done::Skipped(why),
                    },
                )
            })
            .collect();
        for (path, d) in chunk.iter().zip(done) {
            progress.step();
            pass.absorb(path, d?)?;
        }
    }
    pass.finish(progress)
}

/// The values of one product over the series, or `None` with a note naming
/// the first snapshot that lacks it (a time average needs every snapshot).
pub fn all<T>(
    what: &str,
    items: impl IntoIterator<Item = (PathBuf, Outcome<T>)>,
    notes: &mut Vec<String>,
) -> Option<Vec<T>> {
    let mut out = Vec::new();
    for (path, v) in items {
        match v {
            Ok(v) => out.push(v),
            Err(e) => {
                notes.push(format!("{what}: {}: {e}", path.display()));
                return None;
            }
        }
    }
    Some(out)
}
