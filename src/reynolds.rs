//! `discdiag reynolds`: Re_eff = Ma / alpha_2D (Eq. 16) at the fitted radii.

use anyhow::Result;
use discdiag_analysis::global::reynolds;
use discdiag_analysis::plot::figures;

use crate::fit_args::FitArgs;
use crate::global_args::Common;
use crate::ranks::Ranks;

/// Arguments of `discdiag reynolds`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    #[command(flatten)]
    fit: FitArgs,
    /// The midplane slab of the Mach number is |z| < this many H(R).
    #[arg(long = "zmid-in-H", default_value_t = 0.5)]
    zmid_in_h: f64,
}

/// Runs `discdiag reynolds`.
pub fn run(a: Args) -> Result<()> {
    let c = &a.common;
    let snap = c.open(&Ranks::One, &["vx"])?;
    let p = reynolds::Params {
        alpha: a.fit.params(c)?,
        zmid_in_h: a.zmid_in_h,
    };
    let re = reynolds::reynolds(&snap, &p).map_err(|e| c.fail(e))?;
    for r in &re.radii {
        let flag = if r.meaningful {
            ""
        } else {
            " (alpha_2D fit meaningless)"
        };
        println!(
            "R = {}: Ma = {:.3}, alpha_2D = {:.4e}, Re_eff = {:.4e} ± {:.1e}{flag}",
            r.R, r.mach, r.alpha_2d, r.re, r.re_err
        );
    }
    c.emit(snap.meta.units.as_ref(), &re, |u| figures::reynolds(&re, u))
}
