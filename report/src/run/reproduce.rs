//! One simulation set of the paper (Table 2, or the runs of Table 3) end
//! to end: every run of the set (Table 1) is simulated, reported on, and
//! the reports are compared, so that the paper's comparison figures and
//! Table 3 can be made again from nothing.
//!
//! Each report averages over the last snapshots of its run, the window of
//! [`window`]: the last [`window::WINDOW_ORBITS`] orbits at R = 1 (the
//! whole run after t = 0 when it is shorter), the paper measuring at
//! t = 100 (Sect. 2.2). Beside the report, `window.json` holds alpha_2D
//! and alpha_cont at R = 1 fitted on each snapshot of the window alone,
//! their mean and scatter (Table 3), and the run's wall time.
//!
//! Layout of the output directory: `runs/<name>` (snapshots,
//! timeseries.csv, run.json), `reports/<name>` (the report of the run and
//! its `window.json`) and `compare` (the figures, Table 3, the comparison
//! with the paper's Table 3 when the runs are the paper's, and
//! comparison.json). A run whose `runs/<name>` records (in
//! `reproduce.json`, written after its report) the same parameters is not
//! run again, so an interrupted set resumes where it stopped (a run
//! stopped part-way resumes from its last snapshot, bit for bit as if it
//! had not stopped, and a run stopped after its simulation is only
//! reported on: [`Request::interrupted`]); a missing
//! `window.json` is measured again from the run's snapshots. A set can be
//! run a part at a time ([`SetRequest::only`]): the comparison takes every
//! run of the set whose report is in the output directory.

use std::f64::consts::TAU;
use std::path::{Path, PathBuf};
use std::time::Instant;

use discdiag_analysis::Param;
use discdiag_sim::viscosity::ArtificialViscosity;
use serde::{Deserialize, Serialize};

use super::simulate::{self, RUN_JSON, Request};
use super::window::{self, TABLE3_FORM, TABLE3_R, Wall, Window};
use crate::compare::{self, Comparison, Options, Report};
use crate::error::{Error, Result};
use crate::inputs::expand;
use crate::progress::Progress;
use crate::table1::{self, PaperRun, Scale, SetName};
use crate::{Params, Summary};

/// A disc run (the reference disc of Sect. 2.2) to simulate, then report on.
pub struct DiscRun {
    /// Run name in the summary.
    pub name: String,
    /// SPH particles.
    pub n: usize,
    /// End time, code units.
    pub tmax: f64,
    /// Time between snapshots.
    pub dt_out: f64,
    /// Artificial viscosity (default: the disc scene's).
    pub av: Option<ArtificialViscosity>,
    /// Orbits at `R_0` of relaxation before `t = 0`, if any.
    pub relax: Option<f64>,
    /// Worker threads of the simulation (default: all cores).
    pub threads: Option<usize>,
}

impl DiscRun {
    /// The simulation of this run into `run_dir`.
    fn request(&self, run_dir: &Path) -> Request {
        Request::disc(
            self.n,
            self.tmax,
            self.dt_out,
            self.av,
            self.relax,
            self.threads,
            run_dir.to_path_buf(),
        )
    }

    /// Refuses, before any work, a run out of range.
    pub fn check(&self) -> Result<()> {
        self.request(Path::new("")).check()
    }
}

/// Wall times of the two stages of a run, seconds.
pub struct Timing {
    /// The simulation (of every call that made it, when resumed).
    pub simulate: f64,
    /// The report.
    pub report: f64,
    /// The time of the snapshot an interrupted simulation was resumed from
    /// (its end time when only the report was left).
    pub resumed_at: Option<f64>,
}

/// Simulates `run` into `run_dir` (replacing an earlier run there whole,
/// so that no snapshot of it is left; any other directory is refused), then
/// reports on its snapshots into `report_dir`.
pub fn simulate_then_report(
    run: &DiscRun,
    run_dir: &Path,
    report_dir: &Path,
    progress: &dyn Progress,
) -> Result<(Summary, Timing)> {
    let p = Params {
        name: Some(run.name.clone()),
        ..Params::default()
    };
    simulate_then_report_with(run, run_dir, report_dir, &p, false, progress)
}

/// [`simulate_then_report`] with the report's parameters `p`; with
/// `resume`, a run of the same request left in `run_dir` by an earlier
/// call ([`Request::interrupted`]) is continued from its last snapshot
/// instead, or only reported on when its simulation is complete.
fn simulate_then_report_with(
    run: &DiscRun,
    run_dir: &Path,
    report_dir: &Path,
    p: &Params,
    resume: bool,
    progress: &dyn Progress,
) -> Result<(Summary, Timing)> {
    let t0 = Instant::now();
    let request = run.request(run_dir);
    let interrupted = match resume {
        true => request.interrupted()?,
        false => None,
    };
    match &interrupted {
        Some(at) if at.complete => {
            progress.note(&format!(
                "{}: the simulation in {} is complete; reporting on it",
                run.name,
                run_dir.display()
            ));
        }
        Some(at) => {
            progress.note(&format!(
                "{}: resuming the interrupted run from {} (t = {:.4})",
                run.name,
                at.snapshot.display(),
                at.t
            ));
            simulate::run(&request.resumed(at), progress)?;
        }
        None => {
            simulate::run(&request, progress)?;
        }
    }
    let simulate = match interrupted {
        Some(_) => simulate::wall_reached(run_dir).unwrap_or_else(|| t0.elapsed().as_secs_f64()),
        None => t0.elapsed().as_secs_f64(),
    };
    let t1 = Instant::now();
    let files = expand(&[run_dir.to_path_buf()])?;
    let s = crate::report(&files, report_dir, p, progress)?;
    let report = t1.elapsed().as_secs_f64();
    Ok((
        s,
        Timing {
            simulate,
            report,
            resumed_at: interrupted.map(|at| at.t),
        },
    ))
}

/// The file in a run directory recording what the run was made with.
const MADE: &str = "reproduce.json";

/// What a run of a set was made with, written to [`MADE`] after its report:
/// the next call skips the run when it would make the same. It also keeps
/// the run's wall time, so that a window measured again still has it.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct Made {
    discdiag: String,
    name: String,
    av: String,
    alpha: f64,
    beta: f64,
    n: usize,
    tmax: f64,
    dt_out: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    wall: Option<Wall>,
}

impl Made {
    fn new(r: &PaperRun, n: usize, tmax: f64, dt_out: f64) -> Made {
        Made {
            discdiag: env!("CARGO_PKG_VERSION").into(),
            name: r.name.into(),
            av: r.av.to_string(),
            alpha: r.alpha,
            beta: r.beta,
            n,
            tmax,
            dt_out,
            wall: None,
        }
    }

    /// The report of an earlier call that made the same run, and that
    /// run's wall time, if any.
    fn earlier(&self, run_dir: &Path, report_dir: &Path) -> Option<(Report, Option<Wall>)> {
        let text = std::fs::read_to_string(run_dir.join(MADE)).ok()?;
        let mut made: Made = serde_json::from_str(&text).ok()?;
        let wall = made.wall.take();
        if made != *self {
            return None;
        }
        Some((Report::read(report_dir).ok()?, wall))
    }

    fn write(&self, run_dir: &Path) -> Result<()> {
        let path = run_dir.join(MADE);
        let text = serde_json::to_string_pretty(self).map_err(|e| Error::Request(e.to_string()))?;
        std::fs::write(&path, text + "\n").map_err(|source| Error::Io { path, source })
    }
}

/// `e`, the refusal of run `r`'s request, in the terms of the set's
/// flags: its N is Table 1's over `divisor` (`--n-divisor`, or the
/// scale's).
fn in_set_terms(r: &PaperRun, divisor: usize, e: Error) -> Error {
    let name = r.name;
    match e {
        Error::Param {
            param: Param::N,
            what,
        } => Error::Request(format!(
            "run {name}: {what} (N = {} / {divisor}: give another --n-divisor or --scale)",
            r.n
        )),
        e => e,
    }
}

/// Particle-updates of a finished simulation, from its run.json.
fn particle_updates(run_dir: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(run_dir.join(RUN_JSON)).ok()?;
    serde_json::from_str::<serde_json::Value>(&text).ok()?["particle_updates"].as_u64()
}

/// A set of the paper to reproduce.
#[derive(Clone, Debug)]
pub struct SetRequest {
    /// Simulation set of Table 2 (A, B, C, D or E) or the runs of Table 3.
    pub set: SetName,
    /// The scale of the runs (N and length).
    pub scale: Scale,
    /// Output directory (default: `out/reproduce/set_<SET>`).
    pub output: Option<PathBuf>,
    /// Worker threads (default: all cores).
    pub threads: Option<usize>,
    /// Divide every run's N by this instead of by the scale's divisor.
    pub n_divisor: Option<usize>,
    /// Length of every run in orbits at R = 1, instead of the scale's.
    pub orbits: Option<f64>,
    /// Only these runs of the set are simulated (default: every run); the
    /// set's other runs enter the comparison when an earlier call made
    /// their reports in the same directory, so that a set can be run a
    /// part at a time, across sessions or machines.
    pub only: Option<Vec<String>>,
}

/// A reproduced set.
pub struct SetOutcome {
    /// The set.
    pub set: SetName,
    /// The runs compared.
    pub runs: usize,
    /// The comparison directory.
    pub compare_dir: PathBuf,
    /// What the comparison wrote.
    pub comparison: Comparison,
    /// One line per run: N, particle-updates and the wall time of each stage.
    pub walls: Vec<String>,
    /// Wall time of the whole set, seconds.
    pub total_s: f64,
}

/// Reproduces a set: each run's progress on `progress`, and each run's
/// report summary and directory to `on_report` when it is done.
pub fn reproduce(
    a: &SetRequest,
    progress: &dyn Progress,
    on_report: &mut dyn FnMut(&Summary, &Path),
) -> Result<SetOutcome> {
    let set = a.set;
    let runs = set.runs();
    let asked = |name: &str| a.only.as_ref().is_none_or(|o| o.iter().any(|n| n == name));
    if let Some(o) = &a.only {
        if o.is_empty() {
            return Err(Error::Request("--runs names no run".into()));
        }
        if let Some(bad) = o
            .iter()
            .find(|n| !runs.iter().any(|r| r.name == n.as_str()))
        {
            let names: Vec<&str> = runs.iter().map(|r| r.name).collect();
            return Err(Error::Request(format!(
                "--runs {bad}: not a run of set {set} (its runs: {})",
                names.join(", ")
            )));
        }
    }
    if a.n_divisor == Some(0) {
        return Err(Error::Request("--n-divisor must be at least 1".into()));
    }
    if a.threads == Some(0) {
        return Err(Error::Request("--threads must be at least 1".into()));
    }
    if let Some(o) = a.orbits
        && !(o > 0.0 && o.is_finite())
    {
        return Err(Error::Request(format!(
            "--orbits must be positive (got {o})"
        )));
    }
    let divisor = a.n_divisor.unwrap_or(a.scale.divisor());
    let tmax = a.orbits.map_or(a.scale.tmax(), |o| TAU * o);
    let dt_out = table1::dt_out();
    let snapshots = (tmax / dt_out).ceil();
    if let Some(o) = a.orbits
        && snapshots > simulate::MAX_SNAPSHOTS
    {
        return Err(Error::Request(format!(
            "--orbits {o} would make every run write {snapshots:.0} snapshots (one every {dt_out:.4}), at most {} allowed: give fewer",
            simulate::MAX_SNAPSHOTS
        )));
    }
    let disc = |r: &PaperRun| -> Result<DiscRun> {
        let av = ArtificialViscosity::new(r.av, r.alpha, r.beta)
            .map_err(|e| Error::Request(format!("{}: {e}", r.name)))?;
        Ok(DiscRun {
            name: r.name.into(),
            n: r.n_over(divisor),
            tmax,
            dt_out,
            av: Some(av),
            relax: None,
            threads: a.threads,
        })
    };
    for r in &runs {
        disc(r)?.check().map_err(|e| in_set_terms(r, divisor, e))?;
    }
    let out = a
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from("out/reproduce").join(set.dir_name()));
    if out.exists() && !out.is_dir() {
        return Err(Error::Request(format!(
            "{}: exists and is not a directory; give the set's directory (-o)",
            out.display()
        )));
    }
    let t_min = window::start(tmax);
    progress.note(&format!(
        "reproduce set {set} of Arena & Gonzalez 2013 ({}): {} runs of Table 1 at the {} scale, \
         N / {divisor}, to t = {tmax:.4} ({:.3} orbits at R = 1), a snapshot every {dt_out:.4}, \
         averaged over {}, into {}",
        set.describe(),
        runs.len(),
        a.scale,
        tmax / TAU,
        t_min.map_or("every snapshot after t = 0".into(), |t| format!(
            "t >= {t:.4}"
        )),
        out.display()
    ));
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(t) = a.threads {
        pool = pool.num_threads(t);
    }
    let pool = pool
        .build()
        .map_err(|e| Error::Request(format!("thread pool: {e}")))?;
    let start = Instant::now();
    let mut reports = Vec::new();
    let mut walls = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        let n = r.n_over(divisor);
        let run_dir = out.join("runs").join(r.name);
        let report_dir = out.join("reports").join(r.name);
        let mut made = Made::new(r, n, tmax, dt_out);
        let label = format!(
            "[{}/{}] {} ({}, alpha = {}, beta = {}, N = {n})",
            i + 1,
            runs.len(),
            r.name,
            r.av_name(),
            r.alpha,
            r.beta
        );
        let p = Params {
            name: Some(r.name.into()),
            tmin: t_min,
            ..Params::default()
        };
        let measure_window = || -> Result<Window> {
            let files = expand(std::slice::from_ref(&run_dir))?;
            let p = Params {
                fit_form: TABLE3_FORM,
                ..p.clone()
            };
            pool.install(|| window::measure(&files, &p, TABLE3_R, t_min, 0.5 * dt_out))
        };
        if let Some((report, wall)) = made.earlier(&run_dir, &report_dir) {
            progress.note(&format!(
                "{label}: skipped, {} has its report from an earlier call (remove {} to run it again)",
                report_dir.display(),
                run_dir.display()
            ));
            let old = Window::read(&report_dir)?;
            if old.as_ref().is_none_or(|w| w.form != TABLE3_FORM) {
                progress.note(&format!(
                    "{label}: measuring the window of Table 3 again into {}",
                    report_dir.join(window::FILE).display()
                ));
                Window {
                    wall: wall.or(old.and_then(|w| w.wall)),
                    ..measure_window()?
                }
                .write(&report_dir)?;
            }
            walls.push(format!("{}: skipped (earlier report)", r.name));
            reports.push(report);
            continue;
        }
        if !asked(r.name) {
            progress.note(&format!(
                "{label}: not in --runs and without an earlier report in {}: left out",
                report_dir.display()
            ));
            walls.push(format!("{}: left out (not in --runs)", r.name));
            continue;
        }
        progress.note(&format!(
            "{label}: simulating {:.3} orbits at R = 1 into {}, then reporting into {}",
            tmax / TAU,
            run_dir.display(),
            report_dir.display()
        ));
        let disc = disc(r)?;
        let (s, t) = pool.install(|| {
            simulate_then_report_with(&disc, &run_dir, &report_dir, &p, true, progress)
        })?;
        let t1 = Instant::now();
        let updates = particle_updates(&run_dir).filter(|_| t.resumed_at.is_none());
        let mut w = measure_window()?;
        w.wall = Some(Wall {
            simulate_s: t.simulate,
            report_s: t.report + t1.elapsed().as_secs_f64(),
            particle_updates: updates,
            threads: pool.current_num_threads(),
            resumed_at: t.resumed_at,
        });
        w.write(&report_dir)?;
        on_report(&s, &report_dir);
        made.wall = w.wall.clone();
        made.write(&run_dir)?;
        walls.push(format!(
            "{}: N = {n}, {} particle-updates, simulation {:.1} s{}, report {:.1} s",
            r.name,
            updates.map_or("?".into(), |u| format!("{:.3e}", u as f64)),
            t.simulate,
            t.resumed_at
                .map_or(String::new(), |t| format!(" (resumed at t = {t:.4})")),
            t.report
        ));
        reports.push(Report {
            dir: report_dir,
            summary: s,
        });
    }
    let compare_dir = out.join("compare");
    let comparison = compare::compare(&reports, &compare_dir, &Options::default())?;
    Ok(SetOutcome {
        set,
        runs: reports.len(),
        compare_dir,
        comparison,
        walls,
        total_s: start.elapsed().as_secs_f64(),
    })
}
