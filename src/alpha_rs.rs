//! `discdiag alpha-rs`: the Reynolds-stress viscosity alpha_RS(R, z)
//! (Eq. 18) and Re_T = Ma / |alpha_RS| (Eq. 19) over R in [1, 2.5],
//! Figs. 12-14.

use anyhow::{Result, anyhow};
use discdiag_analysis::fluct::turbulence::{self, MEAN_RANGE};
use discdiag_analysis::plot;

use crate::ranks::Ranks;
use crate::scatter;
use crate::turbulence_args::TurbulenceArgs;

/// Arguments of `discdiag alpha-rs`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    grid: TurbulenceArgs,
}

/// Runs `discdiag alpha-rs` (each snapshot split between the ranks of an MPI
/// job when started by an MPI launcher, with the feature `mpi`).
///
/// Measures the mean fields and, on rank 0, prints and writes the result.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let p = a.grid.params((None, None))?;
    let fields = a.grid.fields(&p, ranks)?;
    let r = turbulence::alpha_rs(&fields).map_err(|e| anyhow!(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    let (m, n) = (r.alpha_rs.mean, fields.len());
    println!(
        "alpha_RS ({} mean field) over {} cells, {n} snapshot(s): mean {}{}",
        r.mean_field,
        r.alpha_rs.cells.len(),
        scatter::pm(
            format!("{:.4e}", m.mean),
            format!("{:.1e} (time std)", m.std),
            n
        ),
        scatter::note(n)
    );
    let range = format!("R in [{}, {}]", MEAN_RANGE.0, MEAN_RANGE.1);
    if let Some(a) = r.alpha_rs_range {
        println!(
            "  over {range}: alpha_RS = {:.4e} ± {:.1e} (standard error)",
            a.mean, a.err
        );
    }
    match (r.re_t_mean.value, r.re_t_mean.err, &r.re_t_mean.note) {
        (Some(v), Some(e), _) => {
            println!("  over {range}: Re_T = Ma / |alpha_RS| = {v:.4e} ± {e:.1e}")
        }
        (_, _, note) => println!(
            "  over {range}: Re_T undetermined: {}",
            note.as_deref().unwrap_or("")
        ),
    }
    for q in r
        .alpha_rs
        .radial
        .iter()
        .step_by((r.alpha_rs.radial.len() / 6).max(1))
    {
        println!(
            "  R = {:.3}: alpha_RS = {}",
            q.x,
            scatter::pm(format!("{:.4e}", q.value), format!("{:.1e}", q.std), n)
        );
    }
    a.grid
        .common
        .emit(None, &r, |_| plot::turbulence::alpha_rs(&r))
}
