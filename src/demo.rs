//! `discdiag demo`: the embedded default that needs no input. Simulates the
//! paper's reference disc (Sect. 2.2) at a small N, then runs `report` on
//! its snapshots and says where the figures and index.html are.

use std::f64::consts::PI;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, anyhow};

use crate::report::{Bars, expand, print};
use crate::simulate;

/// Arguments of `discdiag demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Output directory: the run in DIR/run, the report in DIR/report.
    #[arg(short, long, default_value = "out/demo")]
    output: PathBuf,
    /// Number of SPH particles of the disc.
    #[arg(long, default_value_t = 20_000)]
    n: usize,
    /// Length of the run in orbits at R = 1 (2 pi code units each).
    #[arg(long, default_value_t = 3.0)]
    orbits: f64,
    /// Snapshots per orbit.
    #[arg(long = "per-orbit", default_value_t = 4)]
    per_orbit: u32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
}

/// Runs `discdiag demo`.
pub fn run(a: Args) -> Result<()> {
    let run_dir = a.output.join("run");
    let report_dir = a.output.join("report");
    let tmax = 2.0 * PI * a.orbits;
    let dt_out = 2.0 * PI / f64::from(a.per_orbit.max(1));
    eprintln!(
        "demo 1/2: simulating the reference disc of Arena & Gonzalez 2013 (Sect. 2.2: Sigma ∝ R^-1, \
         T ∝ R^-1/2, H/R = 0.05 at R = 1, MG83 alpha = 1, beta = 2) with N = {} for {} orbit(s) at R = 1, \
         a snapshot every {:.4} code units, into {}",
        a.n,
        a.orbits,
        dt_out,
        run_dir.display()
    );
    let t0 = Instant::now();
    simulate::run(simulate::Args::disc(
        a.n,
        tmax,
        dt_out,
        None,
        a.threads,
        run_dir.clone(),
    ))?;
    let t_sim = t0.elapsed().as_secs_f64();
    eprintln!(
        "demo 2/2: every diagnostic of the paper on the {} snapshots (report), into {}",
        expand(std::slice::from_ref(&run_dir))?.len(),
        report_dir.display()
    );
    let t1 = Instant::now();
    let files = expand(&[run_dir])?;
    let p = discdiag_report::Params {
        name: Some(format!("demo disc, N = {}", a.n)),
        ..discdiag_report::Params::default()
    };
    let bars = Bars::default();
    let s = discdiag_report::report(&files, &report_dir, &p, &bars).map_err(|e| anyhow!(e))?;
    drop(bars);
    let t_report = t1.elapsed().as_secs_f64();
    print(&s, &report_dir);
    let fig = |name: &str| report_dir.join("figures").join(format!("{name}.png"));
    eprintln!(
        "demo done in {:.1} s (simulation {t_sim:.1} s, report {t_report:.1} s). Figures: {} and {} among {} others; \
         the page with every figure and the summary: {}",
        t_sim + t_report,
        fig("vr_map").display(),
        fig("alpha_rs").display(),
        s.outputs.iter().filter(|o| o.kind == "figure").count(),
        report_dir.join("index.html").display()
    );
    Ok(())
}
