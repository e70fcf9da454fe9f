//! `discdiag simulate`: run a scene of the SPH simulator and write its
//! snapshots (native HDF5), `timeseries.csv` and a run summary; with
//! `--convergence`, the error against run time of the sod and ring scenes.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, anyhow, bail};
use discdiag_analysis::io::{self, ReadOptions, WriteOptions};
use discdiag_analysis::plot::{self, Figure, Panel, Series, XyPanel};
use discdiag_sim::scene::SceneKind;
use discdiag_sim::scene::disc::DiscParams;
use discdiag_sim::scene::ring::{RingParams, measure_viscosity};
use discdiag_sim::scene::sod::{SodParams, l1_density_error};
use discdiag_sim::state::StepMode;
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};
use discdiag_sim::{Record, Simulation, State};
use indicatif::{ProgressBar, ProgressStyle};
use serde::Deserialize;

use crate::sim_snapshot::{from_snapshot, to_snapshot};

/// Arguments of `discdiag simulate` (every key also in the `--config` TOML).
#[derive(clap::Args)]
pub struct Args {
    /// Scene: disc (the paper's reference disc, Sect. 2.2), sod (isothermal
    /// shock tube) or ring (viscous ring, Mu96).
    #[arg(long)]
    scene: Option<String>,
    /// Number of particles (disc: 1e5; ring: 2e4; sod: about 1700).
    #[arg(long)]
    n: Option<usize>,
    /// End time, code units (disc: one orbit at R = 1, 2 pi; sod: 0.15; ring: 20).
    #[arg(long)]
    tmax: Option<f64>,
    /// Time between snapshots (disc: pi/2; sod: 0.05; ring: 5).
    #[arg(long)]
    dt_out: Option<f64>,
    /// Artificial viscosity: mg83 (Eq. 4-5) or mu96 (Eq. 6).
    #[arg(long)]
    av: Option<String>,
    /// AV alpha (default 1).
    #[arg(long)]
    alpha: Option<f64>,
    /// AV beta (default 2 for mg83, 0 for mu96).
    #[arg(long)]
    beta: Option<f64>,
    /// Seed of the initial sampling.
    #[arg(long)]
    seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// One global time step instead of individual block steps.
    #[arg(long)]
    global_dt: bool,
    /// A TOML file with any of the keys above (scene, n, tmax, dt-out, av,
    /// alpha, beta, seed, threads, global-dt); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Continue the run of a snapshot written by `discdiag simulate`.
    #[arg(long)]
    restart: Option<PathBuf>,
    /// Run the scene at several resolutions and write `convergence.csv`
    /// (error against run time; sod and ring).
    #[arg(long)]
    convergence: bool,
    /// Output directory.
    #[arg(short, long)]
    output: PathBuf,
}

impl Args {
    /// A run of the paper's reference disc (Sect. 2.2) with `n` particles to
    /// `tmax`, a snapshot every `dt_out`, the artificial viscosity `av`
    /// (kind, alpha, beta; default: the scene's), into `output`.
    pub fn disc(
        n: usize,
        tmax: f64,
        dt_out: f64,
        av: Option<(AvKind, f64, f64)>,
        threads: Option<usize>,
        output: PathBuf,
    ) -> Args {
        Args {
            scene: Some("disc".into()),
            n: Some(n),
            tmax: Some(tmax),
            dt_out: Some(dt_out),
            av: av.map(|a| a.0.to_string()),
            alpha: av.map(|a| a.1),
            beta: av.map(|a| a.2),
            seed: None,
            threads,
            global_dt: false,
            config: None,
            restart: None,
            convergence: false,
            output,
        }
    }
}

/// The `--config` file.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
struct Config {
    scene: Option<String>,
    n: Option<usize>,
    tmax: Option<f64>,
    #[serde(alias = "dt_out")]
    dt_out: Option<f64>,
    av: Option<String>,
    alpha: Option<f64>,
    beta: Option<f64>,
    seed: Option<u64>,
    threads: Option<usize>,
    #[serde(alias = "global_dt")]
    global_dt: Option<bool>,
}

/// Flags merged over the config file.
struct Run {
    scene: SceneKind,
    n: Option<usize>,
    tmax: f64,
    dt_out: f64,
    av: Option<AvKind>,
    alpha: Option<f64>,
    beta: Option<f64>,
    seed: Option<u64>,
    threads: Option<usize>,
    global: bool,
}

impl Run {
    fn new(a: &Args) -> Result<Run> {
        let c: Config = match &a.config {
            Some(path) => {
                let text =
                    std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
                toml::from_str(&text).map_err(|e| {
                    anyhow!("{}: {}", path.display(), e.to_string().replace('\n', " "))
                })?
            }
            None => Config::default(),
        };
        let scene: SceneKind = a
            .scene
            .clone()
            .or(c.scene)
            .unwrap_or_else(|| "disc".into())
            .parse()?;
        let (tmax, dt_out) = match scene {
            SceneKind::Disc => (std::f64::consts::TAU, std::f64::consts::FRAC_PI_2),
            SceneKind::Sod => (0.15, 0.05),
            SceneKind::Ring => (20.0, 5.0),
        };
        let av = match a.av.clone().or(c.av) {
            Some(s) => Some(s.parse::<AvKind>()?),
            None => None,
        };
        let run = Run {
            scene,
            n: a.n.or(c.n),
            tmax: a.tmax.or(c.tmax).unwrap_or(tmax),
            dt_out: a.dt_out.or(c.dt_out).unwrap_or(dt_out),
            av,
            alpha: a.alpha.or(c.alpha),
            beta: a.beta.or(c.beta),
            seed: a.seed.or(c.seed),
            threads: a.threads.or(c.threads),
            global: a.global_dt || c.global_dt.unwrap_or(false),
        };
        if !(run.tmax > 0.0 && run.dt_out > 0.0 && run.tmax.is_finite()) {
            bail!(
                "--tmax and --dt-out must be positive (got {} and {})",
                run.tmax,
                run.dt_out
            );
        }
        if run.threads == Some(0) {
            bail!("--threads must be at least 1");
        }
        Ok(run)
    }

    /// The viscosity asked for, with `default` supplying what was not given.
    fn viscosity(&self, default: ArtificialViscosity) -> Result<ArtificialViscosity> {
        let kind = self.av.unwrap_or(default.kind());
        let beta_default = if kind == AvKind::Mu96 {
            0.0
        } else {
            default.beta()
        };
        Ok(ArtificialViscosity::new(
            kind,
            self.alpha.unwrap_or(default.alpha()),
            self.beta.unwrap_or(beta_default),
        )?)
    }

    fn mode(&self) -> StepMode {
        if self.global {
            StepMode::Global
        } else {
            StepMode::Block
        }
    }

    /// The initial state of the scene.
    fn build(&self) -> Result<State> {
        Ok(match self.scene {
            SceneKind::Disc => {
                let d = DiscParams::default();
                let mut p = DiscParams {
                    n: self.n.unwrap_or(d.n),
                    seed: self.seed.unwrap_or(d.seed),
                    viscosity: self.viscosity(d.viscosity)?,
                    ..d
                };
                p.timestep.mode = self.mode();
                p.build()?
            }
            SceneKind::Sod => self.sod(self.n)?.build()?,
            SceneKind::Ring => self.ring(self.n)?.build()?,
        })
    }

    /// The sod tube with about `n` particles (its lattice spacing scaled).
    fn sod(&self, n: Option<usize>) -> Result<SodParams> {
        let d = SodParams::default();
        let mut p = SodParams {
            viscosity: self.viscosity(d.viscosity)?,
            ..d
        };
        p.timestep.mode = self.mode();
        if let Some(n) = n {
            let n0 = p.build()?.particles.len();
            p.dx_left *= n0 as f64 / n.max(1) as f64;
        }
        Ok(p)
    }

    /// The ring; its viscosity is Mu96 by definition.
    fn ring(&self, n: Option<usize>) -> Result<RingParams> {
        if self.av.is_some_and(|k| k != AvKind::Mu96) || self.beta.is_some_and(|b| b != 0.0) {
            bail!("the ring scene uses the Mu96 viscosity (beta = 0); only --alpha can be set");
        }
        let d = RingParams::default();
        let mut p = RingParams {
            n: n.unwrap_or(d.n),
            seed: self.seed.unwrap_or(d.seed),
            alpha: self.alpha.unwrap_or(d.alpha),
            ..d
        };
        p.timestep.mode = self.mode();
        Ok(p)
    }
}

/// Runs `discdiag simulate`.
pub fn run(a: Args) -> Result<()> {
    let run = Run::new(&a)?;
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(t) = run.threads {
        pool = pool.num_threads(t);
    }
    let pool = pool.build()?;
    std::fs::create_dir_all(&a.output).with_context(|| format!("{}", a.output.display()))?;
    pool.install(|| {
        if a.convergence {
            convergence(&run, &a.output)
        } else {
            simulate(&run, &a, pool.current_num_threads())
        }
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
fn write_text(path: &Path, text: &str) -> Result<()> {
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

fn progress(tmax: f64) -> ProgressBar {
    let bar = ProgressBar::new(1000);
    if let Ok(style) = ProgressStyle::with_template("{bar:30} {msg} [{elapsed}]") {
        bar.set_style(style);
    }
    bar.set_message(format!("t = 0 / {tmax}"));
    bar
}

fn simulate(run: &Run, a: &Args, threads: usize) -> Result<()> {
    let (scene, state, fresh) = match &a.restart {
        Some(path) => {
            if a.n.is_some() || a.av.is_some() || a.alpha.is_some() || a.beta.is_some() {
                bail!(
                    "--restart continues the run of the snapshot: --n, --av, --alpha and --beta cannot change"
                );
            }
            let snap = io::read(path, &ReadOptions::default())?;
            let (scene, state) =
                from_snapshot(&snap).with_context(|| format!("{}", path.display()))?;
            (scene, state, false)
        }
        None => (run.scene.to_string(), run.build()?, true),
    };
    let provenance = format!(
        "discdiag {} simulate: scene {scene}, N = {}{}",
        env!("CARGO_PKG_VERSION"),
        state.particles.len(),
        run.seed.map_or(String::new(), |s| format!(", seed {s}"))
    );
    let series = a.output.join("timeseries.csv");
    let (mut rows, wall0) = if fresh {
        (Vec::new(), 0.0)
    } else {
        earlier_rows(&series, state.time)
    };
    let start = Instant::now();
    let mut sim = Simulation::new(state)?;
    let write_snapshot = |sim: &Simulation, k: u64| -> Result<()> {
        let snap = to_snapshot(sim.state(), &scene, &provenance)?;
        let path = a.output.join(format!("snap_{k:05}.h5"));
        io::write(&path, &snap, &WriteOptions::default())?;
        Ok(())
    };
    let write_series = |rows: &[String]| {
        write_text(
            &series,
            &format!("{TIMESERIES_HEADER}\n{}\n", rows.join("\n")),
        )
    };
    let mut k = (sim.state().time / run.dt_out).round() as u64;
    if fresh {
        sim.refresh()?;
        write_snapshot(&sim, k)?;
        rows.push(timeseries_row(&sim.record(), 0.0));
        write_series(&rows)?;
    }
    let bar = progress(run.tmax);
    let (steps0, updates0) = (sim.steps(), sim.updates());
    while sim.state().time < run.tmax * (1.0 - 1e-12) {
        k += 1;
        let target = (k as f64 * run.dt_out).min(run.tmax);
        sim.advance_to(target, |s| {
            let wall = start.elapsed().as_secs_f64().max(1e-9);
            bar.set_position((1000.0 * s.time / run.tmax) as u64);
            bar.set_message(format!(
                "t = {:.4} / {}, step {}, {:.3e} particle-updates/s",
                s.time,
                run.tmax,
                s.step,
                (s.updates - updates0) as f64 / wall
            ));
        })?;
        write_snapshot(&sim, k)?;
        rows.push(timeseries_row(
            &sim.record(),
            wall0 + start.elapsed().as_secs_f64(),
        ));
        write_series(&rows)?;
    }
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let updates = sim.updates() - updates0;
    let summary = serde_json::json!({
        "scene": scene,
        "n": sim.state().particles.len(),
        "t": sim.state().time,
        "steps": sim.steps() - steps0,
        "particle_updates": updates,
        "wall_s": wall,
        "threads": threads,
        "updates_per_s": updates as f64 / wall,
        "updates_per_s_per_core": updates as f64 / wall / threads as f64,
        "accreted": sim.state().accreted.count,
    });
    write_text(
        &a.output.join("run.json"),
        &serde_json::to_string_pretty(&summary)?,
    )?;
    eprintln!(
        "{scene}: N = {}, t = {} in {} steps, {wall:.1} s wall, {:.3e} particle-updates/s ({:.3e} per core, {threads} threads); wrote {}",
        sim.state().particles.len(),
        sim.state().time,
        sim.steps() - steps0,
        updates as f64 / wall,
        updates as f64 / wall / threads as f64,
        a.output.display()
    );
    Ok(())
}

/// Error against run time over several resolutions.
fn convergence(run: &Run, dir: &Path) -> Result<()> {
    let mut lines = Vec::new();
    let mut points = Vec::new();
    let (header, y_desc) = match run.scene {
        SceneKind::Sod => {
            for n in run
                .n
                .map_or(vec![420, 840, 1680, 3360], |n| vec![n / 4, n / 2, n])
            {
                let p = run.sod(Some(n))?;
                let start = Instant::now();
                let mut sim = Simulation::new(p.build()?)?;
                sim.advance_to(run.tmax, |_| {})?;
                let wall = start.elapsed().as_secs_f64();
                // Away from the free ends of the tube, whose disturbances travel at c_s.
                let l1 = l1_density_error(sim.state(), &p.exact()?, -0.3, 0.4)?;
                eprintln!(
                    "sod: N = {:6}  {wall:8.2} s  L1 = {l1:.4}",
                    sim.state().particles.len()
                );
                lines.push(format!("{},{wall:.3},{l1}", sim.state().particles.len()));
                points.push((wall, l1, 0.0));
            }
            ("n,wall_s,l1", "L1 density error")
        }
        SceneKind::Ring => {
            for n in run
                .n
                .map_or(vec![4000, 8000, 16000], |n| vec![n / 4, n / 2, n])
            {
                let p = run.ring(Some(n))?;
                let start = Instant::now();
                let mut sim = Simulation::new(p.build()?)?;
                sim.advance_to(run.dt_out, |_| {})?;
                let first = sim.state().clone();
                sim.advance_to(run.tmax, |_| {})?;
                let wall = start.elapsed().as_secs_f64();
                let m = measure_viscosity(&first, sim.state(), p.r0)?;
                let err = (m.nu_measured / m.nu_predicted - 1.0).abs();
                eprintln!(
                    "ring: N = {n:6}  {wall:8.2} s  nu = {:.3e}  nu_pred = {:.3e}  |nu/nu_pred - 1| = {err:.3}",
                    m.nu_measured, m.nu_predicted
                );
                lines.push(format!(
                    "{n},{wall:.3},{},{},{err}",
                    m.nu_measured, m.nu_predicted
                ));
                points.push((wall, err, 0.0));
            }
            ("n,wall_s,nu,nu_pred,nu_err", "|nu / nu_pred - 1|")
        }
        SceneKind::Disc => {
            bail!("--convergence is for the sod and ring scenes, which have a known answer")
        }
    };
    let path = dir.join("convergence.csv");
    write_text(&path, &format!("{header}\n{}\n", lines.join("\n")))?;
    let figure = Figure {
        panels: vec![Panel::Xy(XyPanel {
            title: format!("{}: error against run time", run.scene),
            x_desc: "wall time [s]".into(),
            y_desc: y_desc.into(),
            log_x: true,
            log_y: true,
            zero_line: false,
            x_marks: Vec::new(),
            series: vec![Series {
                label: "increasing N".into(),
                points,
                line: true,
                colour: 0,
            }],
        })],
        rows: 1,
        cols: 1,
        size: (800, 600),
    };
    for ext in ["png", "svg"] {
        plot::save(&dir.join(format!("convergence.{ext}")), &figure)?;
    }
    eprintln!("wrote {} and convergence.png/.svg", path.display());
    Ok(())
}
