//! `discdiag demo`: the embedded default that needs no input. Simulates the
//! paper's reference disc (Sect. 2.2) at a small N, then runs `report` on
//! its snapshots and says where the figures and index.html are.

use anyhow::Result;
use discdiag_report::run::reproduce::{DiscRun, simulate_then_report};
use std::f64::consts::PI;
use std::path::PathBuf;

use crate::progress::Bars;
use crate::summary::print;

/// Arguments of `discdiag demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Output directory: the run in DIR/run, the report in DIR/report.
    #[arg(short, long, default_value = "out/demo")]
    output: PathBuf,
    /// Number of SPH particles of the disc.
    #[arg(long, default_value_t = 60_000)]
    n: usize,
    /// Length of the run in orbits at R = 1 (2 pi code units each).
    #[arg(long, default_value_t = 3.0)]
    orbits: f64,
    /// Orbits at R = 1 of relaxation to pressure equilibrium before t = 0
    /// (the meridional motions of the sampled disc damped, see `simulate
    /// --relax`); 0 starts from the sampled disc.
    #[arg(long, default_value_t = 1.0)]
    relax: f64,
    /// Snapshots per orbit.
    #[arg(long = "per-orbit", default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..))]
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
    let dt_out = 2.0 * PI / f64::from(a.per_orbit);
    let disc = DiscRun {
        name: format!("demo disc, N = {}", a.n),
        n: a.n,
        tmax,
        dt_out,
        av: None,
        relax: (a.relax != 0.0).then_some(a.relax),
        threads: a.threads,
    };
    disc.check()?;
    eprintln!(
        "demo: simulating the reference disc of Arena & Gonzalez 2013 (Sect. 2.2: Sigma ∝ R^-3/2, \
         T ∝ R^-3/4, H/R = 0.05 at R = 1, M_disc = 0.01, MG83 alpha = 1, beta = 2) with N = {}, relaxed for {} orbit(s), for {} orbit(s) at R = 1, \
         a snapshot every {:.4} code units, into {}; then every diagnostic of the paper on its snapshots \
         (report) into {}",
        a.n,
        a.relax,
        a.orbits,
        dt_out,
        run_dir.display(),
        report_dir.display()
    );
    let bars = Bars::default();
    let (s, t) = simulate_then_report(&disc, &run_dir, &report_dir, &bars)?;
    drop(bars);
    print(&s, &report_dir);
    let fig = |name: &str| report_dir.join("figures").join(format!("{name}.png"));
    eprintln!(
        "demo done in {:.1} s (simulation {:.1} s, report {:.1} s). Figures: {} and {} among {} others; \
         the page with every figure and the summary: {}",
        t.simulate + t.report,
        t.simulate,
        t.report,
        fig("vr_map").display(),
        fig("alpha_rs").display(),
        s.outputs
            .iter()
            .filter(|o| o.kind == "figure" && o.path.ends_with(".png"))
            .count()
            .saturating_sub(2),
        report_dir.join("index.html").display()
    );
    Ok(())
}
