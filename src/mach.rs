//! `discdiag mach`: the midplane Mach number Ma(R) = |v|/c_s (Sect. 4.2.2).

use anyhow::Result;
use discdiag_analysis::global::mach;
use discdiag_analysis::plot::figures;

use crate::global_args::{Common, RArgs};
use crate::ranks::Ranks;

/// Arguments of `discdiag mach`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    #[command(flatten)]
    r: RArgs,
    /// The midplane slab is |z| < this many analytic H(R).
    #[arg(long = "zmid-in-H", default_value_t = 0.5)]
    zmid_in_h: f64,
}

/// Runs `discdiag mach` (split between the ranks of an MPI job when
/// started by an MPI launcher, with the feature `mpi`).
///
/// Measures Ma(R) and, on rank 0, prints and writes it.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let c = &a.common;
    let snap = c.open(ranks, &["vx"])?;
    let p = mach::Params {
        centre: c.frame.centre,
        r: a.r.spec(),
        zmid_in_h: a.zmid_in_h,
        eos: c.eos()?,
    };
    let m = mach::mach_in(ranks.particles(), &snap, &p).map_err(|e| c.fail(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    let (lo, hi) = m
        .bins
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x.mach), b.max(x.mach))
        });
    println!(
        "Ma(R): {} annuli, Ma = {lo:.2} .. {hi:.2} (Keplerian estimate at R = {:.3}: {:.2})",
        m.bins.len(),
        m.bins[0].R,
        m.bins[0].mach_kepler
    );
    c.emit(snap.meta.units.as_ref(), &m, |u| figures::mach(&m, u))
}
