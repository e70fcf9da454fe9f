//! `discdiag alpha-cont`: the continuum viscosity of the artificial viscosity,
//! alpha_cont(R) (Eqs. 7, 8).

use anyhow::{Result, bail};
use discdiag_analysis::global::alpha_cont;
use discdiag_analysis::plot::figures;

use crate::global_args::{AvArgs, Common, RArgs};
use crate::ranks::Ranks;

/// Arguments of `discdiag alpha-cont`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    #[command(flatten)]
    r: RArgs,
    // The viscosity of Eqs. 7-8: mg83, alpha_cont = alpha <h>/(20 H);
    // mu96, alpha_cont = alpha <h>/(10 H).
    #[command(flatten)]
    av: AvArgs,
    /// z bins of the density profile fitted for H, when the snapshot has
    /// no equation of state (else H = c_s / Omega_K, Eq. 10).
    #[arg(long, default_value_t = 30)]
    nz: usize,
}

/// Runs `discdiag alpha-cont` (each snapshot split between the ranks of an MPI
/// job when started by an MPI launcher, with the feature `mpi`).
///
/// Measures alpha_cont(R) and, on rank 0, prints and writes it.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let c = &a.common;
    if a.av.beta.is_some() {
        bail!("--beta: alpha_cont (Eqs. 7-8) does not depend on beta");
    }
    let av = a.av.kind()?;
    let snap = c.open(ranks, &[])?;
    let p = alpha_cont::Params {
        centre: c.frame.centre,
        r: a.r.spec(),
        av,
        alpha: a.av.alpha,
        nz: a.nz,
        eos: c.eos()?,
    };
    let ac = alpha_cont::alpha_cont_in(ranks.particles(), &snap, &p).map_err(|e| c.fail(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    println!(
        "alpha_cont ({:?}, alpha = {}): {} annuli",
        ac.av,
        ac.alpha,
        ac.bins.len()
    );
    for b in &ac.bins {
        println!(
            "  R = {:.4}: <h> = {:.4e}, H = {:.4e}, alpha_cont = {:.4e} ± {:.1e}",
            b.R, b.h_mean, b.H, b.alpha_cont, b.alpha_cont_err
        );
    }
    c.emit(snap.meta.units.as_ref(), &ac, |u| {
        figures::alpha_cont(&ac, u)
    })
}
