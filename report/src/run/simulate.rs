//! A run of the SPH simulator: a scene to a given time, its snapshots
//! (native HDF5), `timeseries.csv` and `run.json`, continued exactly from
//! any of its snapshots; every request checked before the output directory
//! is touched.

use std::hash::{BuildHasher, Hasher};
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use discdiag_analysis::Param;
use discdiag_analysis::error::shown;
use discdiag_analysis::io::{self, ReadOptions, WriteOptions, same_file};
use discdiag_sim::scene::SceneError;
use discdiag_sim::scene::SceneKind;
use discdiag_sim::scene::disc::DiscParams;
use discdiag_sim::scene::ring::RingParams;
use discdiag_sim::scene::sod::SodParams;
use discdiag_sim::state::StepMode;
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};
use discdiag_sim::{Record, Simulation, State};

use discdiag_sim::relax::{MAX_ORBITS, relax};

use super::convergence::{self, Known};
use super::from::{self, AvFlags, Physics};
use super::snapshot::{RunHeader, from_snapshot, to_snapshot};
use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::staging::Staging;

/// What a run is asked to do.
#[derive(Clone, Debug, PartialEq)]
pub enum Job {
    /// A new run of the scene.
    New,
    /// The run of this snapshot (written by a run), continued.
    Restart(PathBuf),
    /// A new run from the particles of the snapshot at `path` (any format
    /// read, as `read` says), with the physics of its header where the
    /// request does not set it ([`super::from`]).
    From {
        /// The snapshot.
        path: PathBuf,
        /// How to read it (its format, or the columns of an ASCII file);
        /// its `columns` are ignored: a run reads every column.
        read: ReadOptions,
    },
    /// The error against run time of a scene with a known answer, over
    /// several resolutions (`convergence.csv` and its figure).
    Convergence,
}

/// A run request: every choice that was not given is the scene's.
#[derive(Clone, Debug)]
pub struct Request {
    /// What to do.
    pub job: Job,
    /// The scene (default: disc; a restart's is its snapshot's).
    pub scene: Option<SceneKind>,
    /// Number of particles.
    pub n: Option<usize>,
    /// End time, code units.
    pub tmax: Option<f64>,
    /// Time between snapshots.
    pub dt_out: Option<f64>,
    /// Artificial viscosity scheme.
    pub av: Option<AvKind>,
    /// AV alpha.
    pub alpha: Option<f64>,
    /// AV beta.
    pub beta: Option<f64>,
    /// Seed of the initial sampling.
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Block or global time steps.
    pub mode: StepMode,
    /// Star, accretion radius and equation of state of a run from a
    /// snapshot, over its header's.
    pub physics: Physics,
    /// Orbits at `R_0` of relaxation before `t = 0` ([`relax`]), if any.
    pub relax: Option<f64>,
    /// Files the request was read from (a config file), which the output
    /// directory may hold and must not replace.
    pub inputs: Vec<PathBuf>,
    /// Output directory: new or empty, unless `replace`.
    pub output: PathBuf,
    /// Replace an earlier run (or convergence test) in `output`: the new
    /// one is built beside it and renamed over it when complete.
    pub replace: bool,
}

impl Request {
    /// A new run of the scene into `output`, everything else the scene's.
    pub fn new(output: PathBuf) -> Request {
        Request {
            job: Job::New,
            scene: None,
            n: None,
            tmax: None,
            dt_out: None,
            av: None,
            alpha: None,
            beta: None,
            seed: None,
            threads: None,
            mode: StepMode::Block,
            physics: Physics::default(),
            relax: None,
            inputs: Vec::new(),
            output,
            replace: false,
        }
    }

    /// A run of the paper's reference disc (Sect. 2.2) with `n` particles
    /// to `tmax`, a snapshot every `dt_out`, the artificial viscosity `av`
    /// (default: the scene's), relaxed for `relax` orbits first (if any),
    /// into `output` (replacing an earlier run there).
    pub fn disc(
        n: usize,
        tmax: f64,
        dt_out: f64,
        av: Option<ArtificialViscosity>,
        relax: Option<f64>,
        threads: Option<usize>,
        output: PathBuf,
    ) -> Request {
        Request {
            scene: Some(SceneKind::Disc),
            n: Some(n),
            tmax: Some(tmax),
            dt_out: Some(dt_out),
            av: av.map(|a| a.kind()),
            alpha: av.map(|a| a.alpha()),
            beta: av.map(|a| a.beta()),
            relax,
            threads,
            replace: true,
            ..Request::new(output)
        }
    }

    /// The scene asked for, else the disc.
    pub(super) fn scene(&self) -> SceneKind {
        self.scene.unwrap_or(SceneKind::Disc)
    }

    /// Refuses, before any work, a request out of range ([`run`] calls
    /// it first).
    pub fn check(&self) -> Result<()> {
        let bad = |param: Param, msg: String| Err(Error::param(param, msg));
        if let Some(t) = self.tmax.filter(|t| !(*t > 0.0 && t.is_finite())) {
            return bad(
                Param::Tmax,
                format!("the end time {t} must be a positive time"),
            );
        }
        if let Some(d) = self.dt_out.filter(|d| !(d.is_finite() && *d > 0.0)) {
            return bad(
                Param::DtOut,
                format!("the time {d} between snapshots must be positive"),
            );
        }
        if self.threads == Some(0) {
            return bad(Param::Threads, "a run needs at least 1 thread".into());
        }
        if let Some(t) = self.threads.filter(|t| *t > MAX_THREADS) {
            return bad(
                Param::Threads,
                format!(
                    "{t} threads: at most {MAX_THREADS}, since more threads than cores only slow a run, and starting 10^5 of them takes minutes"
                ),
            );
        }
        if let Some(a) = self.alpha.filter(|a| !(0.0..=MAX_ALPHA).contains(a)) {
            return bad(
                Param::Alpha,
                format!(
                    "the viscosity's alpha = {a} must be within 0 .. {MAX_ALPHA}: the paper's runs use up to 1, and beyond, the viscous time step collapses"
                ),
            );
        }
        if let Some(b) = self.beta.filter(|b| !(0.0..=MAX_BETA).contains(b)) {
            return bad(
                Param::Beta,
                format!(
                    "the viscosity's beta = {b} must be within 0 .. {MAX_BETA}: the paper's runs use up to 2, and beyond, the viscous time step collapses"
                ),
            );
        }
        if let Some(n) = self.n {
            if n < MIN_PARTICLES {
                return bad(
                    Param::N,
                    format!("a run needs at least {MIN_PARTICLES} particles, {n} given"),
                );
            }
            check_memory(n)?;
        }
        if let Some(q) = self.physics.q.filter(|q| !(0.0..=MAX_Q).contains(q)) {
            return bad(
                Param::Q,
                format!(
                    "the temperature exponent q = {} must be within 0 .. {MAX_Q}: discs are modelled with q of 0 to 1 (the paper's 3/4), and beyond {MAX_Q} c_s(R) spans more than ten decades over a disc from R = 0.1 to 10",
                    shown(q)
                ),
            );
        }
        if self.job == Job::Convergence && self.relax.is_some() {
            return bad(
                Param::Relax,
                "the convergence study starts each resolution from the scene's exact initial state: no relaxation".into(),
            );
        }
        if self.job == Job::New {
            check_outputs(0.0, self.tmax(), self.dt_out(), Param::DtOut)?;
        }
        if let Some(o) = self.relax.filter(|o| !(0.0..=MAX_ORBITS).contains(o)) {
            return bad(
                Param::Relax,
                format!("the relaxation of {o} orbits must be within 0 .. {MAX_ORBITS}"),
            );
        }
        if !matches!(self.job, Job::From { .. })
            && let Some((param, what)) = self.physics.given()
        {
            return bad(
                param,
                format!("{what} is for a run from a snapshot's particles; a scene sets its own"),
            );
        }
        Ok(())
    }

    /// The end time asked for, else the scene's.
    pub(super) fn tmax(&self) -> f64 {
        self.tmax.unwrap_or(cadence(self.scene()).0)
    }

    /// The time between outputs asked for, else the scene's.
    pub(super) fn dt_out(&self) -> f64 {
        self.dt_out.unwrap_or(cadence(self.scene()).1)
    }

    /// The last snapshot in `output` of this very run, made there by an
    /// earlier call: the latest snapshot has the scene, seed, particles
    /// (those left plus those accreted), every parameter of the state,
    /// cadence, end time and relaxation that this new run's request gives.
    /// [`Request::resumed`] from it continues bit for bit as the
    /// uninterrupted run would have; at the end time
    /// ([`Interrupted::complete`]) there is nothing left to simulate.
    /// Anything else in `output` (another run, an unreadable file) is no
    /// such run.
    pub fn interrupted(&self) -> Result<Option<Interrupted>> {
        if self.job != Job::New {
            return Ok(None);
        }
        let Ok(entries) = std::fs::read_dir(&self.output) else {
            return Ok(None);
        };
        let latest = entries
            .flatten()
            .filter_map(|e| {
                let name = e.file_name().into_string().ok()?;
                Some((snapshot_index(&name)?, e.path()))
            })
            .max_by_key(|(k, _)| *k);
        let Some((_, path)) = latest else {
            return Ok(None);
        };
        let Ok(rs) = io::read(&path, &ReadOptions::default())
            .map_err(Error::from)
            .and_then(|snap| from_snapshot(&path, &snap))
        else {
            return Ok(None);
        };
        let (initial, seed) = self.build()?;
        let had = rs.state.particles.len() as u64 + rs.state.accreted.count;
        let same = rs.scene == self.scene().to_string()
            && rs.seed == seed
            && had == initial.particles.len() as u64
            && rs.state.params == initial.params
            && rs.dt_out == Some(self.dt_out())
            && rs.tmax == Some(self.tmax())
            && rs.relax_orbits == self.relax;
        Ok(same.then_some(Interrupted {
            t: rs.state.time,
            complete: ended(rs.state.time, self.tmax()),
            snapshot: path,
        }))
    }

    /// This run continued from `at` (of [`Request::interrupted`]) to its
    /// end, in the same directory.
    pub fn resumed(&self, at: &Interrupted) -> Request {
        Request {
            job: Job::Restart(at.snapshot.clone()),
            tmax: self.tmax,
            threads: self.threads,
            ..Request::new(self.output.clone())
        }
    }

    /// The viscosity asked for, with the scene's `default` supplying what
    /// was not given ([`ArtificialViscosity::with_defaults`]).
    fn viscosity(&self, default: ArtificialViscosity) -> Result<ArtificialViscosity> {
        let kind = self.av.unwrap_or(default.kind());
        ArtificialViscosity::with_defaults(kind, self.alpha, self.beta, Some(&default))
            .map_err(|e| SceneError::from(e).into())
    }

    /// The initial state of the scene, and the seed it was drawn with (for
    /// the scenes that draw one).
    fn build(&self) -> Result<(State, Option<u64>)> {
        Ok(match self.scene() {
            SceneKind::Disc => {
                let d = DiscParams::default();
                let mut p = DiscParams {
                    n: self.n.unwrap_or(d.n),
                    seed: self.seed.unwrap_or(d.seed),
                    viscosity: self.viscosity(d.viscosity)?,
                    ..d
                };
                p.timestep.mode = self.mode;
                (p.build()?, Some(p.seed))
            }
            SceneKind::Sod => (self.sod(self.n)?.build()?, None),
            SceneKind::Ring => {
                let p = self.ring(self.n)?;
                (p.build()?, Some(p.seed))
            }
        })
    }

    /// The sod tube with about `n` particles (its lattice spacing scaled).
    pub(super) fn sod(&self, n: Option<usize>) -> Result<SodParams> {
        let d = SodParams::default();
        let mut p = SodParams {
            viscosity: self.viscosity(d.viscosity)?,
            ..d
        };
        p.timestep.mode = self.mode;
        if let Some(n) = n {
            p.dx_left *= p.particle_count() as f64 / n.max(1) as f64;
        }
        Ok(p)
    }

    /// The ring; its viscosity is Mu96 by definition.
    pub(super) fn ring(&self, n: Option<usize>) -> Result<RingParams> {
        let other = if self.av.is_some_and(|k| k != AvKind::Mu96) {
            Some(Param::Av)
        } else {
            self.beta.is_some_and(|b| b != 0.0).then_some(Param::Beta)
        };
        if let Some(param) = other {
            return Err(Error::param(
                param,
                "the ring scene uses the Mu96 viscosity (beta = 0): only its alpha can be set",
            ));
        }
        let d = RingParams::default();
        let mut p = RingParams {
            n: n.unwrap_or(d.n),
            seed: self.seed.unwrap_or(d.seed),
            alpha: self.alpha.unwrap_or(d.alpha),
            ..d
        };
        p.timestep.mode = self.mode;
        Ok(p)
    }
}

/// Where an earlier call left a run ([`Request::interrupted`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Interrupted {
    /// Its last snapshot.
    pub snapshot: PathBuf,
    /// The snapshot's time.
    pub t: f64,
    /// Whether the snapshot is the run's last (at its end time): the
    /// simulation is done, what came after it (a report) was not.
    pub complete: bool,
}

/// The wall time of the simulation of the run in `dir` up to its last
/// output, over all the calls that made it (the last row of its
/// `timeseries.csv`, which a restart carries on).
pub fn wall_reached(dir: &Path) -> Option<f64> {
    let (rows, wall) = earlier_rows(&dir.join(TIMESERIES), f64::INFINITY);
    (!rows.is_empty()).then_some(wall)
}

/// Whether a run at time `t` has reached its end time `tmax` (to within
/// the round-off of the step that lands on it).
fn ended(t: f64, tmax: f64) -> bool {
    t >= tmax * (1.0 - 1e-12)
}

/// The end time and the time between outputs of `scene` when not given.
fn cadence(scene: SceneKind) -> (f64, f64) {
    match scene {
        SceneKind::Disc => (std::f64::consts::TAU, std::f64::consts::FRAC_PI_2),
        SceneKind::Sod => (0.15, 0.05),
        SceneKind::Ring => (20.0, 5.0),
    }
}

/// What a run did, for its summary line.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// The scene.
    pub scene: String,
    /// Particles at the end.
    pub n: usize,
    /// Time reached.
    pub t: f64,
    /// Steps taken (by this call, not by the run it continued).
    pub steps: u64,
    /// Wall time, seconds.
    pub wall_s: f64,
    /// Particle-updates per second.
    pub updates_per_s: f64,
    /// Worker threads.
    pub threads: usize,
}

/// What [`run`] did.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// A run, new or continued.
    Run(RunSummary),
    /// A convergence study: the path of its table.
    Convergence(PathBuf),
}

/// Runs `request`, showing its progress on `progress`.
pub fn run(request: &Request, progress: &dyn Progress) -> Result<Outcome> {
    request.check()?;
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(t) = request.threads {
        pool = pool.num_threads(t);
    }
    let pool = pool
        .build()
        .map_err(|e| Error::Request(format!("thread pool: {e}")))?;
    pool.install(|| {
        // Everything is checked before the output directory is touched.
        let plan = match &request.job {
            Job::Convergence => Plan::Convergence(Known::of(request.scene())?),
            Job::New | Job::Restart(_) | Job::From { .. } => Plan::Run(Box::new(start(request)?)),
        };
        let marker = match plan {
            Plan::Convergence(_) => convergence::FILE,
            Plan::Run(_) => TIMESERIES,
        };
        let fresh = !request.output.exists();
        let restarted_at = match &plan {
            Plan::Run(s) if matches!(request.job, Job::Restart(_)) => Some(s.output),
            _ => None,
        };
        let (dir, staging) = out_dir(request, marker, restarted_at)?;
        let outcome = match plan {
            Plan::Run(start) => {
                simulate(*start, request, &dir, pool.current_num_threads(), progress)
                    .map(Outcome::Run)
            }
            Plan::Convergence(known) => convergence::study(request, known, &dir, progress)
                .map(|()| Outcome::Convergence(request.output.join(convergence::FILE))),
        };
        let outcome = outcome.inspect_err(|_| {
            // A run that fails before its first output (a density pass
            // that does not converge) leaves no empty directory it made,
            // nor one holding only the initial state (a first step that
            // cannot be taken): the same command makes that state again,
            // and resuming from it would fail the same way. A run with
            // later outputs keeps them, to be resumed from.
            if fresh && first_output_after(&dir, 0).is_none() {
                remove_run_files(&dir);
                let _ = std::fs::remove_dir(&dir);
            }
        })?;
        if let Some(s) = staging {
            s.commit()?;
        }
        Ok(outcome)
    })
}

/// What a request comes to once checked.
enum Plan {
    /// A run, new or continued.
    Run(Box<Start>),
    /// The error against run time of a scene with a known answer.
    Convergence(Known),
}

/// The file every run writes first into its directory, and by which
/// `replace` knows an earlier run.
pub const TIMESERIES: &str = "timeseries.csv";

/// The summary of a finished run.
pub const RUN_JSON: &str = "run.json";

/// Whether `dir` holds any entry besides `inputs`.
fn holds_other_files(dir: &Path, inputs: &[&Path]) -> Result<bool> {
    let entries = std::fs::read_dir(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    Ok(entries
        .flatten()
        .any(|e| !inputs.iter().any(|i| same_file(i, &e.path()))))
}

/// The directory the run writes into: `output` itself when it is new or
/// holds nothing but the run's inputs, or when a restart continues the run
/// in the directory of its snapshot; with `replace`, a directory built
/// beside the earlier output of the same kind (holding `marker`) and
/// renamed over it by [`Staging::commit`]. Any other existing directory is
/// refused, so that two runs never mix in one directory; so is a restart
/// from output `restarted_at` in a directory holding later outputs, which
/// it would overwrite.
fn out_dir(
    r: &Request,
    marker: &str,
    restarted_at: Option<u64>,
) -> Result<(PathBuf, Option<Staging>)> {
    let out = &r.output;
    let restart = match &r.job {
        Job::Restart(p) => Some(p.as_path()),
        _ => None,
    };
    let from = match &r.job {
        Job::From { path, .. } => Some(path.as_path()),
        _ => None,
    };
    let inputs: Vec<&Path> = r
        .inputs
        .iter()
        .map(PathBuf::as_path)
        .chain(restart)
        .chain(from)
        .collect();
    let continued = restart.is_some_and(|snap| {
        let run_dir = snap.parent().filter(|d| !d.as_os_str().is_empty());
        same_file(run_dir.unwrap_or(Path::new(".")), out)
    });
    if continued {
        if r.replace {
            return Err(Error::param(
                Param::Replace,
                format!(
                    "a restart continues the run in {}: nothing there is replaced",
                    out.display()
                ),
            ));
        }
        if let Some(later) = restarted_at.and_then(|k| first_output_after(out, k)) {
            return Err(Error::Request(format!(
                "{}: holds {later}, written after the snapshot restarted from; a restart there would overwrite it: restart from the run's last snapshot, or write the continued run elsewhere (-o)",
                out.display()
            )));
        }
        return Ok((out.clone(), None));
    }
    if !out.exists() || (out.is_dir() && !holds_other_files(out, &inputs)?) {
        std::fs::create_dir_all(out).map_err(|source| Error::Io {
            path: out.clone(),
            source,
        })?;
        return Ok((out.clone(), None));
    }
    if !r.replace {
        return Err(Error::param(
            Param::Replace,
            format!(
                "{}: exists and is not empty; replace an earlier run there, or write the run elsewhere",
                out.display()
            ),
        ));
    }
    let inputs: Vec<PathBuf> = inputs.iter().map(|p| p.to_path_buf()).collect();
    let staging = Staging::new(out, marker, &inputs, &run_file)?;
    Ok((staging.dir.clone(), Some(staging)))
}

/// The index of a snapshot named as a run names them (`snap_KKKKK.h5`).
fn snapshot_index(name: &str) -> Option<u64> {
    name.strip_prefix("snap_")
        .and_then(|n| n.strip_suffix(".h5"))
        .filter(|k| k.len() >= 5 && k.bytes().all(|b| b.is_ascii_digit()))
        .and_then(|k| k.parse().ok())
}

/// The name of the first snapshot of `dir` whose index is above `k`.
fn first_output_after(dir: &Path, k: u64) -> Option<String> {
    std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            snapshot_index(&name).filter(|&j| j > k).map(|j| (j, name))
        })
        .min()
        .map(|(_, name)| name)
}

/// Whether `rel`, a file of an earlier run's directory, is one a run (or
/// a convergence test) writes: its snapshots, time series and summary, or
/// the convergence table and figures.
fn run_file(rel: &Path) -> bool {
    let Some(name) = rel.to_str().filter(|_| rel.components().count() == 1) else {
        return false;
    };
    snapshot_index(name).is_some()
        || [TIMESERIES, RUN_JSON, convergence::FILE].contains(&name)
        || ["png", "svg"]
            .iter()
            .any(|ext| name == format!("convergence.{ext}"))
}

/// Removes the files of `dir` that a run writes ([`run_file`]), leaving
/// any other.
fn remove_run_files(dir: &Path) {
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        if run_file(Path::new(&entry.file_name())) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

/// A new run id: 16 hex digits hashed from the clock and the process with
/// the standard library's randomly keyed hasher, so that runs never share
/// one.
fn new_run_id() -> String {
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    h.write_u32(std::process::id());
    format!("{:016x}", h.finish())
}

/// Where a run starts: its header, its state, the index of the output that
/// state is, and whether it is a new run.
struct Start {
    header: RunHeader,
    state: State,
    output: u64,
    fresh: bool,
}

/// The most worker threads a run starts: a thousand took 15 s to start
/// and stop for a run of one step, and 10^5 did not start within a minute.
const MAX_THREADS: usize = 1024;
/// The largest AV alpha a run accepts: 10 times the paper's largest.
const MAX_ALPHA: f64 = 10.0;
/// The largest AV beta a run accepts: 10 times the paper's largest.
const MAX_BETA: f64 = 20.0;
/// The most snapshots one run may write (10^4 snapshots of a 1e5-particle
/// disc are 140 GB).
pub(crate) const MAX_SNAPSHOTS: f64 = 10_000.0;
/// The largest temperature exponent q (Eq. 11) a run from a snapshot
/// takes.
const MAX_Q: f64 = 10.0;
/// The fewest particles of a run (a scene's neighbour search needs a
/// pair).
const MIN_PARTICLES: usize = 2;
/// Memory a particle of a run takes at its peak, with its neighbour tree
/// and the lists and pair records of a step with every particle active,
/// kept for reuse: peak RSS measured 5.3 kB a particle at N = 2e4, 6.6 kB
/// at 1e5 and 8.8 kB at 2e5 over a run to t = 100 (docs/performance.md),
/// rounded up.
const BYTES_PER_PARTICLE: f64 = 9000.0;

/// Refuses a run of `n` particles that would need more memory than the
/// machine has available (`MemAvailable` of /proc/meminfo), before any is
/// allocated.
fn check_memory(n: usize) -> Result<()> {
    let need = n as f64 * BYTES_PER_PARTICLE;
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|m| {
            m.lines()
                .find_map(|l| l.strip_prefix("MemAvailable:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map(|kb| kb * 1024.0);
    match available {
        Some(avail) if need > avail => Err(Error::param(
            Param::N,
            format!(
                "{n} particles would need about {:.1} GB ({BYTES_PER_PARTICLE} bytes a particle), {:.1} GB are available",
                need / 1e9,
                avail / 1e9
            ),
        )),
        _ => Ok(()),
    }
}

/// Refuses a run from `t` to `tmax` that would write more than
/// [`MAX_SNAPSHOTS`] snapshots at `dt_out`, blaming the time between
/// snapshots, or (`Param::Tmax`, for a restart, which keeps its run's
/// cadence) the end time.
fn check_outputs(t: f64, tmax: f64, dt_out: f64, blame: Param) -> Result<()> {
    let count = ((tmax - t) / dt_out).ceil();
    if count > MAX_SNAPSHOTS {
        let advice = match blame {
            Param::Tmax => "give an earlier end time",
            _ => "give a longer time between them",
        };
        return Err(Error::param(
            blame,
            format!(
                "a snapshot every {} from t = {} to {} would be {} snapshots, at most {MAX_SNAPSHOTS} allowed: {advice}",
                shown(dt_out),
                shown(t),
                shown(tmax),
                shown(count)
            ),
        ));
    }
    Ok(())
}

/// The start of a new run, or of a run continued from a restart.
fn start(r: &Request) -> Result<Start> {
    if let Job::From { path, read } = &r.job {
        return start_from(r, path, read);
    }
    let Job::Restart(path) = &r.job else {
        let (state, seed) = r.build()?;
        check_relax(r, &state)?;
        if state.particles.is_empty() {
            return Err(Error::param(
                Param::N,
                format!(
                    "the {} scene has no particles{}: give more",
                    r.scene(),
                    r.n.map_or(String::new(), |n| format!(" at N = {n}"))
                ),
            ));
        }
        return Ok(Start {
            header: RunHeader {
                scene: r.scene().to_string(),
                run_id: new_run_id(),
                seed,
                dt_out: r.dt_out(),
                tmax: r.tmax(),
                units: from::units(r.scene(), None),
                from: None,
                relax_orbits: r.relax,
            },
            state,
            output: 0,
            fresh: true,
        });
    };
    refuse_given(
        &[
            (r.n.is_some(), Param::N, "the number of particles"),
            (r.av.is_some(), Param::Av, "the viscosity's scheme"),
            (r.alpha.is_some(), Param::Alpha, "the viscosity's alpha"),
            (r.beta.is_some(), Param::Beta, "the viscosity's beta"),
            (r.seed.is_some(), Param::Seed, "the seed"),
            (r.relax.is_some(), Param::Relax, "the relaxation"),
        ],
        |what| format!("a restart continues the run of its snapshot: {what} cannot change"),
    )?;
    let refuse = |param: Param, what: String| Err(Error::param_at(path, param, what));
    let snap = io::read(path, &ReadOptions::default())?;
    let rs = from_snapshot(path, &snap)?;
    let dt_out = match (rs.dt_out, r.dt_out) {
        (Some(h), Some(given)) if given != h => return refuse(Param::DtOut, format!(
            "a snapshot every {given} contradicts the run's dt_out {h} (from the snapshot's header): a restart keeps the run's cadence; leave it out"
        )),
        (Some(h), _) => h,
        (None, Some(given)) => given,
        (None, None) => return refuse(
            Param::DtOut,
            "the header records no dt_out (a snapshot of an older discdiag): give the run's time between snapshots".into(),
        ),
    };
    if r.mode == StepMode::Global && rs.state.params.timestep.mode != StepMode::Global {
        return refuse(
            Param::GlobalDt,
            "the run takes block time steps, which a restart continues: leave out the one global time step".into(),
        );
    }
    let scene: SceneKind = rs.scene.parse()?;
    if let Some(asked) = r.scene.filter(|s| *s != scene) {
        return refuse(
            Param::Scene,
            format!(
                "the scene {asked} is not the snapshot's: it is of a {} run, which a restart continues; leave the scene out",
                rs.scene
            ),
        );
    }
    let tmax = r.tmax.or(rs.tmax).unwrap_or(cadence(scene).0);
    if tmax <= rs.state.time {
        return refuse(
            Param::Tmax,
            format!(
                "the end time {tmax} is not after the snapshot's time {}: nothing to continue",
                rs.state.time
            ),
        );
    }
    check_outputs(rs.state.time, tmax, dt_out, Param::Tmax)?;
    Ok(Start {
        output: rs
            .output
            .unwrap_or_else(|| (rs.state.time / dt_out).round() as u64),
        header: RunHeader {
            run_id: rs.run_id.unwrap_or_else(new_run_id),
            seed: rs.seed,
            dt_out,
            tmax,
            scene: rs.scene,
            units: rs.units,
            from: rs.from,
            relax_orbits: rs.relax_orbits,
        },
        state: rs.state,
        fresh: false,
    })
}

/// Refuses the first of `requests` `(given, param, what)` that was given,
/// naming it in `message(what)`: parameters that this kind of start takes
/// from elsewhere.
fn refuse_given(requests: &[(bool, Param, &str)], message: impl Fn(&str) -> String) -> Result<()> {
    match requests.iter().find(|(given, _, _)| *given) {
        Some(&(_, param, what)) => Err(Error::param(param, message(what))),
        None => Ok(()),
    }
}

/// Refuses a relaxation of a state without a star, whose orbits set the
/// relaxation's drag and length.
fn check_relax(r: &Request, state: &State) -> Result<()> {
    if r.relax.is_some_and(|o| o > 0.0) && state.params.star.is_none() {
        return Err(Error::param(
            Param::Relax,
            "the relaxation damps the orbits about the star, and this run has none",
        ));
    }
    Ok(())
}

/// The start of a new run from the particles of the snapshot `path`.
fn start_from(r: &Request, path: &Path, read: &ReadOptions) -> Result<Start> {
    refuse_given(
        &[
            (r.n.is_some(), Param::N, "the number of particles"),
            (r.seed.is_some(), Param::Seed, "the seed of a sampling"),
        ],
        |what| format!("a run from a snapshot takes its particles: {what} cannot be given"),
    )?;
    let read = ReadOptions {
        columns: None,
        ..read.clone()
    };
    let snap = io::read(path, &read)?;
    let av = AvFlags {
        kind: r.av,
        alpha: r.alpha,
        beta: r.beta,
    };
    let origin = from::origin(path, &snap, &r.physics, av, r.mode)?;
    if let Some(r_acc) = origin.state.params.accretion_radius {
        let p = &origin.state.particles;
        if p.pos
            .iter()
            .all(|x| x.iter().map(|c| c * c).sum::<f64>() < r_acc * r_acc)
        {
            return Err(Error::param_at(
                path,
                Param::AccretionRadius,
                format!(
                    "every particle lies inside the accretion radius {}: the run would accrete them all in its first step",
                    shown(r_acc)
                ),
            ));
        }
    }
    check_relax(r, &origin.state)?;
    let scene = match (origin.scene, r.scene) {
        (_, Some(s)) => s,
        (Some(s), None) => s,
        (None, None) if origin.state.params.star.is_some() => SceneKind::Disc,
        (None, None) => {
            return Err(Error::param_at(
                path,
                Param::Scene,
                "no star and no scene recorded: give the scene, disc, sod or ring, whose output cadence and units the run takes",
            ));
        }
    };
    let (tmax, dt_out) = (
        r.tmax.unwrap_or(cadence(scene).0),
        r.dt_out.unwrap_or(cadence(scene).1),
    );
    check_outputs(0.0, tmax, dt_out, Param::DtOut)?;
    Ok(Start {
        header: RunHeader {
            scene: scene.to_string(),
            run_id: new_run_id(),
            seed: None,
            dt_out,
            tmax,
            units: from::units(scene, origin.units),
            from: Some(path.display().to_string()),
            relax_orbits: r.relax,
        },
        state: origin.state,
        output: 0,
        fresh: true,
    })
}

/// `timeseries.csv` header.
const TIMESERIES_HEADER: &str = "t,ekin,epot,lx,ly,lz,m_accreted,n,dt_min,dt_max,wall_s";

/// A number in its shortest round-trip form, with an exponent when that is
/// shorter to read (very small or very large magnitudes).
fn num(v: f64) -> String {
    if v != 0.0 && !(1e-4..1e15).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn timeseries_row(r: &Record, wall_s: f64) -> String {
    let f = [r.t, r.ekin, r.epot, r.lx, r.ly, r.lz, r.m_accreted].map(num);
    format!(
        "{},{},{},{},{wall_s:.3}",
        f.join(","),
        r.n,
        num(r.dt_min),
        num(r.dt_max)
    )
}

/// Writes `text` to `path` atomically.
pub(super) fn write_text(path: &Path, text: &str) -> Result<()> {
    io::write_atomic(path, |tmp| {
        std::fs::write(tmp, text).map_err(|source| discdiag_analysis::Error::Io {
            path: tmp.to_path_buf(),
            source,
        })
    })?;
    Ok(())
}

/// Rows of an earlier `timeseries.csv` up to time `t` (for a restart), and
/// the wall time they had reached.
fn earlier_rows(path: &Path, t: f64) -> (Vec<String>, f64) {
    let Ok(text) = std::fs::read_to_string(path) else {
        return (Vec::new(), 0.0);
    };
    let rows: Vec<String> = text
        .lines()
        .skip(1)
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|v| v.parse::<f64>().ok())
                .is_some_and(|rt| rt <= t)
        })
        .map(str::to_string)
        .collect();
    let wall = rows
        .last()
        .and_then(|l| l.rsplit(',').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    (rows, wall)
}

/// The index of the first output time k dt_out after `t` (output times are
/// computed as k dt_out, so the run continued from an output at k dt_out
/// meets the same times as the uninterrupted one).
fn next_output_time(t: f64, dt_out: f64) -> u64 {
    let k = (t / dt_out).round() as u64;
    if k as f64 * dt_out > t { k } else { k + 1 }
}

/// Steps of the progress of a run: its time in thousandths of `tmax`.
const PROGRESS_STEPS: u64 = 1000;

fn simulate(
    start: Start,
    r: &Request,
    dir: &Path,
    threads: usize,
    progress: &dyn Progress,
) -> Result<RunSummary> {
    let Start {
        header,
        state,
        output,
        fresh,
    } = start;
    let series = dir.join(TIMESERIES);
    // A restart keeps the rows of the run up to its snapshot.
    let (mut rows, wall0) = match &r.job {
        Job::Restart(path) => earlier_rows(&path.with_file_name(TIMESERIES), state.time),
        _ => (Vec::new(), 0.0),
    };
    // The relaxation is preparation, not part of the run's wall time.
    let state = match header.relax_orbits.filter(|o| fresh && *o > 0.0) {
        Some(orbits) => {
            progress.stage("relaxing", PROGRESS_STEPS);
            let t_relax = orbits
                * discdiag_sim::relax::orbital_period(
                    state.params.star.map_or(1.0, |s| s.mass()),
                    1.0,
                );
            relax(state, orbits, |s| {
                progress.status(
                    (PROGRESS_STEPS as f64 * s.time / t_relax) as u64,
                    &format!("relaxing: t = {:.4} / {t_relax:.4}", s.time),
                );
            })?
        }
        None => state,
    };
    // After the relaxation: the particles it accreted are not the run's.
    let scene = &header.scene;
    let provenance = format!(
        "discdiag {} simulate: scene {scene}, N = {}{}{}{}",
        env!("CARGO_PKG_VERSION"),
        state.particles.len(),
        header.seed.map_or(String::new(), |s| format!(", seed {s}")),
        header
            .from
            .as_ref()
            .map_or(String::new(), |f| format!(", from {f}")),
        header
            .relax_orbits
            .map_or(String::new(), |o| format!(", relaxed {o} orbits"))
    );
    let start = Instant::now();
    let mut sim = Simulation::new(state)?;
    let write_snapshot = |sim: &Simulation, k: u64| -> Result<()> {
        let snap = to_snapshot(sim.state(), &header, k, &provenance)?;
        let path = dir.join(format!("snap_{k:05}.h5"));
        io::write(&path, &snap, &WriteOptions::default())?;
        Ok(())
    };
    let write_series = |rows: &[String]| {
        write_text(
            &series,
            &format!("{TIMESERIES_HEADER}\n{}\n", rows.join("\n")),
        )
    };
    let (tmax, dt_out) = (header.tmax, header.dt_out);
    // k numbers the outputs, which are at the times j dt_out (or tmax):
    // j = k in a run and in its restarts from outputs on the cadence; a
    // restart from a last output at tmax, off the cadence, goes on to the
    // next j dt_out as output k + 1.
    let mut k = output;
    let mut j = next_output_time(sim.state().time, dt_out);
    if fresh {
        sim.refresh()?;
        write_snapshot(&sim, k)?;
        rows.push(timeseries_row(&sim.record(), 0.0));
        write_series(&rows)?;
    }
    progress.stage("", PROGRESS_STEPS);
    progress.status(0, &format!("t = 0 / {tmax}"));
    let (steps0, updates0) = (sim.steps(), sim.updates());
    while !ended(sim.state().time, tmax) {
        k += 1;
        let target = (j as f64 * dt_out).min(tmax);
        j += 1;
        sim.advance_to(target, |s| {
            let wall = start.elapsed().as_secs_f64().max(1e-9);
            progress.status(
                (PROGRESS_STEPS as f64 * s.time / tmax) as u64,
                &format!(
                    "t = {:.4} / {tmax}, step {}, {:.3e} particle-updates/s",
                    s.time,
                    s.step,
                    (s.updates - updates0) as f64 / wall
                ),
            );
        })?;
        write_snapshot(&sim, k)?;
        rows.push(timeseries_row(
            &sim.record(),
            wall0 + start.elapsed().as_secs_f64(),
        ));
        write_series(&rows)?;
    }
    let wall = start.elapsed().as_secs_f64();
    let updates = sim.updates() - updates0;
    let summary = RunSummary {
        scene: scene.clone(),
        n: sim.state().particles.len(),
        t: sim.state().time,
        steps: sim.steps() - steps0,
        wall_s: wall,
        threads,
        updates_per_s: updates as f64 / wall,
    };
    let json = serde_json::json!({
        "scene": scene,
        "n": summary.n,
        "t": summary.t,
        "steps": summary.steps,
        "particle_updates": updates,
        "wall_s": wall,
        "threads": threads,
        "updates_per_s": summary.updates_per_s,
        "updates_per_s_per_core": summary.updates_per_s / threads as f64,
        "accreted": sim.state().accreted.count,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| Error::Request(e.to_string()))?;
    write_text(&dir.join(RUN_JSON), &text)?;
    Ok(summary)
}
