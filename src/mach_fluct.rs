//! `discdiag mach-fluct`: the Mach number of the velocity fluctuations
//! Ma_f = |u| / c_s (Eq. 22) and its components, Figs. 17-18.

use anyhow::{Result, anyhow};
use discdiag_analysis::fluct::turbulence::{self, MEAN_RANGE};
use discdiag_analysis::plot;

use crate::turbulence_args::TurbulenceArgs;

/// Arguments of `discdiag mach-fluct`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    grid: TurbulenceArgs,
}

/// Runs `discdiag mach-fluct`.
pub fn run(a: Args) -> Result<()> {
    let p = a.grid.params((None, None));
    let fields = a.grid.fields(&p)?;
    let m = turbulence::mach_fluct(&fields).map_err(|e| anyhow!(e))?;
    println!(
        "Ma_f over {} cells, {} snapshot(s); mean over R in [{}, {}]: {:.4} ± {:.1e}; whole grid: Ma_f {:.4}, Ma_R {:.4}, Ma_theta {:.4}, Ma_z {:.4}",
        m.ma_f.cells.len(),
        fields.len(),
        MEAN_RANGE.0,
        MEAN_RANGE.1,
        m.ma_f_mean.mean,
        m.ma_f_mean.std,
        m.ma_f.mean.mean,
        m.ma_r.mean.mean,
        m.ma_theta.mean.mean,
        m.ma_z.mean.mean
    );
    a.grid
        .common
        .emit(None, &m, |_| plot::turbulence::mach_fluct(&m))
}
