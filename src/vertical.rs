//! `discdiag vertical`: rho(R_s, z) and the Gaussian scale height H(R_s)
//! (Eq. 9) against the analytic H (Eq. 13).

use anyhow::Result;
use discdiag_analysis::global::vertical;
use discdiag_analysis::plot::figures;

use crate::global_args::{Common, RArgs};
use crate::ranks::Ranks;

/// Arguments of `discdiag vertical`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// Radius R_s of the annulus.
    #[arg(long = "R", default_value_t = 1.0)]
    r: f64,
    /// Radial width of the annulus.
    #[arg(long = "dR", default_value_t = 0.2)]
    dr: f64,
    /// Number of z bins.
    #[arg(long, default_value_t = 30)]
    nz: usize,
    /// Half-height of the z range in units of the first-guess H.
    #[arg(long = "zmax-in-H", default_value_t = 3.0)]
    zmax_in_h: f64,
    /// H(R) in every annulus of the radial bins instead of one profile.
    #[arg(long = "all-R")]
    all_r: bool,
    #[command(flatten)]
    rbins: RArgs,
}

/// Runs `discdiag vertical` (split between the ranks of an MPI job when
/// started by an MPI launcher, with the feature `mpi`).
///
/// Fits the profile(s) and, on rank 0, prints and writes them.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let c = &a.common;
    let snap = c.open(ranks, &[])?;
    if a.all_r {
        let p = vertical::AllParams {
            centre: c.frame.centre,
            r: a.rbins.spec(),
            nz: a.nz,
            zmax_in_h: a.zmax_in_h,
            eos: c.eos()?,
        };
        let all =
            vertical::scale_heights_in(ranks.particles(), &snap, &p).map_err(|e| c.fail(e))?;
        if !ranks.is_root() {
            return Ok(());
        }
        for v in &all.radii {
            println!(
                "R = {:.4}: H = {:.5} ± {:.5}{}",
                v.R,
                v.H,
                v.H_err,
                analytic(v)
            );
        }
        return c.emit(snap.meta.units.as_ref(), &all, |u| {
            figures::scale_heights(&all, u)
        });
    }
    let p = vertical::Params {
        centre: c.frame.centre,
        r: a.r,
        dr: a.dr,
        nz: a.nz,
        zmax_in_h: a.zmax_in_h,
        eos: c.eos()?,
    };
    let v = vertical::vertical_in(ranks.particles(), &snap, &p).map_err(|e| c.fail(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    println!(
        "H(R = {}) = {:.5} ± {:.5} (chi2_red {:.2}, {} particles){}",
        v.R,
        v.H,
        v.H_err,
        v.chi2_red,
        v.n,
        analytic(&v)
    );
    c.emit(snap.meta.units.as_ref(), &v, |u| figures::vertical(&v, u))
}

fn analytic(v: &vertical::VerticalProfile) -> String {
    v.H_analytic
        .map_or(String::new(), |h| format!(", analytic H (Eq. 13) = {h:.5}"))
}
