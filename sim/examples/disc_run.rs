//! Runs the reference disc as `discdiag simulate --scene disc` does
//! (`refresh`, then `advance_to` every pi/2 and to `tmax`), without writing
//! snapshots, and prints the work, the CPU time and the conserved totals:
//! the figures of docs/performance.md without the I/O crates. As there,
//! the run goes inside a thread pool, so that the serial parts of a step
//! run on one of its workers.
//!
//! `cargo run --release -p discdiag-sim --example disc_run -- N TMAX BETA`
//! (defaults 20000, 2, 2: MG83 with alpha = 1); `RAYON_NUM_THREADS` sets
//! the threads.

use std::error::Error;
use std::time::Instant;

use discdiag_sim::Simulation;
use discdiag_sim::scene::disc::DiscParams;
use discdiag_sim::viscosity::{ArtificialViscosity, AvKind};

/// CPU seconds of this process (user + system), from /proc/self/stat.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let fields: Vec<&str> = stat.rsplit(')').next()?.split_whitespace().collect();
    let ticks = |k: usize| fields.get(k)?.parse::<f64>().ok();
    Some((ticks(11)? + ticks(12)?) / 100.0)
}

fn main() -> Result<(), Box<dyn Error + Send + Sync>> {
    rayon::ThreadPoolBuilder::new().build()?.install(run)
}

fn run() -> Result<(), Box<dyn Error + Send + Sync>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args.first().map_or(Ok(20_000), |s| s.parse())?;
    let tmax: f64 = args.get(1).map_or(Ok(2.0), |s| s.parse())?;
    let beta: f64 = args.get(2).map_or(Ok(2.0), |s| s.parse())?;
    let params = DiscParams {
        n,
        viscosity: ArtificialViscosity::new(AvKind::Mg83, 1.0, beta)?,
        ..DiscParams::default()
    };
    let start = Instant::now();
    let mut sim = Simulation::new(params.build()?)?;
    sim.refresh()?;
    let l0 = sim.state().totals().angular_momentum;
    let dt_out = std::f64::consts::FRAC_PI_2;
    let mut k = 1;
    while sim.state().time < tmax * (1.0 - 1e-12) {
        sim.advance_to((k as f64 * dt_out).min(tmax), |_| {})?;
        k += 1;
    }
    let wall = start.elapsed().as_secs_f64();
    let totals = sim.state().totals();
    let dl: f64 = (0..3)
        .map(|a| (totals.angular_momentum[a] - l0[a]).powi(2))
        .sum::<f64>()
        .sqrt()
        / l0.iter().map(|c| c * c).sum::<f64>().sqrt();
    println!(
        "N = {n}, t = {}: {} steps, {} particle updates, {wall:.2} s wall, {:.2} s CPU, \
         {} accreted, ekin = {:.15e}, |dL|/L = {dl:.2e}",
        sim.state().time,
        sim.steps(),
        sim.updates(),
        cpu_seconds().unwrap_or(f64::NAN),
        sim.state().accreted.count,
        totals.ekin
    );
    Ok(())
}
