//! `discdiag simulate`: run a scene of the SPH simulator and write its
//! snapshots (native HDF5), `timeseries.csv` and a run summary; with
//! `--convergence`, the error against run time of the sod and ring scenes.
//! The run itself is `discdiag_report::run::simulate`.

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use discdiag_report::run::from::Physics;
use discdiag_report::run::simulate::{self, Job, Outcome, Request};
use discdiag_sim::eos::RadiusGeometry;
use discdiag_sim::scene::SceneKind;
use discdiag_sim::state::StepMode;
use serde::Deserialize;

use crate::global_args::AvArgs;
use crate::input::InputArgs;
use crate::progress::Bars;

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
    #[command(flatten)]
    av: AvArgs,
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
    /// alpha, beta, seed, threads, global-dt, relax, star-mass,
    /// accretion-radius, cs0, q, eos-radius); flags override it, and it
    /// overrides a --from snapshot's header.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Start a new run from the particles of SNAP, any snapshot discdiag
    /// reads (a Phantom dump, GADGET/SWIFT, a discdiag snapshot): its
    /// positions, velocities, masses and smoothing lengths at t = 0, with
    /// the physics (AV kind, alpha, beta, EOS, star, accretion radius) of
    /// its header; the flags override the header, and what neither gives
    /// is an error naming the flag.
    #[arg(long, value_name = "SNAP", conflicts_with_all = ["restart", "convergence"])]
    from: Option<PathBuf>,
    /// With --from: how to read SNAP.
    #[command(flatten)]
    input: InputArgs,
    /// With --from: the star's mass G M_* (0: no star; default: the
    /// header's M_* or its sink at the origin).
    #[arg(long)]
    star_mass: Option<f64>,
    /// With --from: particles inside this radius are accreted (0: none;
    /// default: the header's, or its sink's accretion radius).
    #[arg(long)]
    accretion_radius: Option<f64>,
    /// With --from: the sound speed at R = 1 of the locally isothermal
    /// EOS (Eq. 12; default: the header's).
    #[arg(long)]
    cs0: Option<f64>,
    /// With --from: the temperature exponent q, c_s ∝ R^(-q/2) (Eq. 11;
    /// default: the header's).
    #[arg(long)]
    q: Option<f64>,
    /// With --from: the radius in c_s(R), cylindrical (the paper's) or
    /// spherical (Phantom's; default: the header's).
    #[arg(long, value_name = "cylindrical|spherical")]
    eos_radius: Option<String>,
    /// Relax the disc for ORBITS orbits at R = 1 before t = 0: integrate
    /// with a drag dv/dt = -Omega_K(R) v on v_R and v_z only, which damps
    /// the epicyclic and vertical oscillations of the sampled disc and
    /// keeps its rotation, so that t = 0 is in pressure equilibrium (the
    /// paper's Sect. 2.2); recorded as relax_orbits in the headers.
    #[arg(long, value_name = "ORBITS")]
    relax: Option<f64>,
    /// Continue the run of a snapshot written by `discdiag simulate`, with
    /// the run's id, output cadence (dt-out) and numbering from the
    /// snapshot's header, into the snapshot's own directory (or a new one).
    #[arg(long, conflicts_with = "convergence")]
    restart: Option<PathBuf>,
    /// Run the scene at several resolutions and write `convergence.csv`
    /// (error against run time; sod and ring).
    #[arg(long)]
    convergence: bool,
    /// Output directory: new or empty, unless --replace.
    #[arg(short, long)]
    output: PathBuf,
    /// Replace an earlier run (or convergence test) in the output directory:
    /// the new one is built beside it and renamed over it when complete.
    #[arg(long)]
    replace: bool,
}

/// The longest `--config` file read, bytes.
const CONFIG_LIMIT: u64 = 1 << 20;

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
    relax: Option<f64>,
    #[serde(alias = "star_mass")]
    star_mass: Option<f64>,
    #[serde(alias = "accretion_radius")]
    accretion_radius: Option<f64>,
    cs0: Option<f64>,
    q: Option<f64>,
    #[serde(alias = "eos_radius")]
    eos_radius: Option<String>,
}

impl Config {
    /// The config file at `path`, or none.
    fn read(path: Option<&PathBuf>) -> Result<Config> {
        let Some(path) = path else {
            return Ok(Config::default());
        };
        let text = discdiag_analysis::io::read_text(path, CONFIG_LIMIT)
            .with_context(|| format!("{}", path.display()))?;
        toml::from_str(&text)
            .map_err(|e| anyhow!("{}: {}", path.display(), e.to_string().replace('\n', " ")))
    }
}

impl Args {
    /// The run request: the flags over the config file.
    fn request(self) -> Result<Request> {
        let c = Config::read(self.config.as_ref())?;
        let scene = match self.scene.or(c.scene) {
            Some(s) => Some(s.parse::<SceneKind>()?),
            None => None,
        };
        let av = AvArgs {
            av: self.av.av.or(c.av),
            alpha: self.av.alpha.or(c.alpha),
            beta: self.av.beta.or(c.beta),
        };
        if self.from.is_none() && self.input.given() {
            bail!("--format and --ascii-columns name how to read the --from snapshot; give --from");
        }
        let job = match (self.from, self.restart, self.convergence) {
            (Some(path), _, _) => Job::From {
                path,
                read: self.input.options(None),
            },
            (None, Some(path), _) => Job::Restart(path),
            (None, None, true) => Job::Convergence,
            (None, None, false) => Job::New,
        };
        let eos_radius = match self.eos_radius.or(c.eos_radius) {
            Some(r) => Some(
                r.parse::<RadiusGeometry>()
                    .map_err(|e| anyhow!("--eos-radius {r}: {e}"))?,
            ),
            None => None,
        };
        Ok(Request {
            job,
            scene,
            n: self.n.or(c.n),
            tmax: self.tmax.or(c.tmax),
            dt_out: self.dt_out.or(c.dt_out),
            av: av.kind()?,
            alpha: av.alpha,
            beta: av.beta,
            seed: self.seed.or(c.seed),
            threads: self.threads.or(c.threads),
            mode: if self.global_dt || c.global_dt.unwrap_or(false) {
                StepMode::Global
            } else {
                StepMode::Block
            },
            physics: Physics {
                star_mass: self.star_mass.or(c.star_mass),
                accretion_radius: self.accretion_radius.or(c.accretion_radius),
                cs0: self.cs0.or(c.cs0),
                q: self.q.or(c.q),
                eos_radius,
            },
            relax: self.relax.or(c.relax),
            inputs: self.config.into_iter().collect(),
            output: self.output,
            replace: self.replace,
        })
    }
}

/// Runs `discdiag simulate`.
pub fn run(a: Args) -> Result<()> {
    let request = a.request()?;
    let bars = Bars::default();
    let outcome = simulate::run(&request, &bars)?;
    drop(bars);
    match outcome {
        Outcome::Run(s) => eprintln!(
            "{}: N = {}, t = {} in {} steps, {:.1} s wall, {:.3e} particle-updates/s ({:.3e} per core, {} threads); wrote {}",
            s.scene,
            s.n,
            s.t,
            s.steps,
            s.wall_s,
            s.updates_per_s,
            s.updates_per_s / s.threads as f64,
            s.threads,
            request.output.display()
        ),
        Outcome::Convergence(table) => {
            eprintln!("wrote {} and convergence.png/.svg", table.display())
        }
    }
    Ok(())
}
