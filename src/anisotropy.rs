//! `discdiag anisotropy`: the anisotropy vector delta (Eq. 23) averaged
//! vertically, azimuthally and over a radial range (Fig. 19).

use anyhow::{Result, anyhow};
use discdiag_analysis::fluct::turbulence::{self, MEAN_RANGE};
use discdiag_analysis::plot;

use crate::ranks::Ranks;
use crate::scatter;
use crate::turbulence_args::TurbulenceArgs;

/// Arguments of `discdiag anisotropy` (`--rmin`/`--rmax` default to the
/// paper's [1, 2.5]).
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    grid: TurbulenceArgs,
}

/// Runs `discdiag anisotropy` (each snapshot split between the ranks of an MPI
/// job when started by an MPI launcher, with the feature `mpi`).
///
/// Measures the mean fields and, on rank 0, prints and writes the result.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let p = a.grid.params((Some(MEAN_RANGE.0), Some(MEAN_RANGE.1)))?;
    let fields = a.grid.fields(&p, ranks)?;
    let d = turbulence::anisotropy(&fields).map_err(|e| anyhow!(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    let n = fields.len();
    let delta = [d.delta_R, d.delta_theta, d.delta_z]
        .map(|t| scatter::pm(format!("{:.3}", t.mean), format!("{:.2}", t.std), n));
    println!(
        "delta = ({}); sigma = ({:.3e}, {:.3e}, {:.3e}) over {n} snapshot(s){}",
        delta.join(", "),
        d.sigma_R.mean,
        d.sigma_theta.mean,
        d.sigma_z.mean,
        scatter::note(n)
    );
    a.grid
        .common
        .emit(None, &d, |_| plot::turbulence::anisotropy(&d))
}
