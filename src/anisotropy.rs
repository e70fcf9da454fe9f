//! `discdiag anisotropy`: the anisotropy vector delta (Eq. 23) averaged
//! vertically, azimuthally and over a radial range (Fig. 19).

use anyhow::{Result, anyhow};
use discdiag_analysis::fluct::turbulence::{self, MEAN_RANGE};
use discdiag_analysis::plot;

use crate::ranks::Ranks;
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
    println!(
        "delta = ({:.3} ± {:.2}, {:.3} ± {:.2}, {:.3} ± {:.2}); sigma = ({:.3e}, {:.3e}, {:.3e}) over {} snapshot(s)",
        d.delta_R.mean,
        d.delta_R.std,
        d.delta_theta.mean,
        d.delta_theta.std,
        d.delta_z.mean,
        d.delta_z.std,
        d.sigma_R.mean,
        d.sigma_theta.mean,
        d.sigma_z.mean,
        fields.len()
    );
    a.grid
        .common
        .emit(None, &d, |_| plot::turbulence::anisotropy(&d))
}
