//! `discdiag mdot`: the accretion-rate profile Mdot(R) and R_t (Sect. 4.3.2,
//! Fig. 6), or with `--central` the central rate Mdot_0(t) (Sect. 4.3.1).

use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use discdiag_analysis::global::mdot;
use discdiag_analysis::plot::figures;
use discdiag_analysis::snapshot::OneRun;

use crate::global_args::{Common, RArgs};
use crate::ranks::Ranks;

/// Arguments of `discdiag mdot`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// More snapshots (with `--central`).
    more: Vec<PathBuf>,
    #[command(flatten)]
    r: RArgs,
    /// The central accretion rate Mdot_0(t) from the accreted mass of
    /// successive snapshots instead of the profile.
    #[arg(long)]
    central: bool,
}

/// Runs `discdiag mdot` (each snapshot split between the ranks of an MPI
/// job when started by an MPI launcher, with the feature `mpi`).
///
/// Measures the profile (or the central rate) and, on rank 0, prints and
/// writes it.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let c = &a.common;
    let files = c.series(&a.more)?;
    if a.central {
        let bar = crate::progress::bar(files.len() as u64, "reading");
        let mut metas = Vec::with_capacity(files.len());
        let mut run = OneRun::default();
        for f in &files {
            metas.push(ranks.read_in(&c.input, f, &[], &mut run)?.meta);
            bar.inc(1);
        }
        bar.finish_and_clear();
        let cp = mdot::central(&metas).map_err(|e| anyhow!(e))?;
        if !ranks.is_root() {
            return Ok(());
        }
        for r in &cp.rates {
            match cp.msun_per_yr {
                Some(k) => println!(
                    "t = {:.4}: Mdot_0 = {:.4e} ({:.4e} Msun/yr)",
                    r.t,
                    r.mdot0,
                    r.mdot0 * k
                ),
                None => println!("t = {:.4}: Mdot_0 = {:.4e} (code units)", r.t, r.mdot0),
            }
        }
        return c.emit(metas[0].units.as_ref(), &cp, |u| figures::central(&cp, u));
    }
    if !a.more.is_empty() {
        bail!("several snapshots are only read with --central");
    }
    let snap = ranks.read(&c.input, &c.snapshot, &["vx"])?;
    let p = mdot::Params {
        centre: c.frame.centre,
        r: a.r.spec(),
    };
    let m = mdot::mdot_in(ranks.particles(), &snap, &p).map_err(|e| c.fail(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    let inner = &m.bins[0];
    let unit = |v: f64| {
        m.msun_per_yr
            .map_or(String::new(), |k| format!(" ({:.3e} Msun/yr)", v * k))
    };
    println!(
        "Mdot(R): {} annuli; at R = {:.4}: {:.4e}{} (> 0: accretion); R_t = {}",
        m.bins.len(),
        inner.R,
        inner.mdot,
        unit(inner.mdot),
        m.r_t.map_or(
            "none (no significant accretion inside significant decretion)".into(),
            |r| format!("{r:.4}")
        )
    );
    c.emit(snap.meta.units.as_ref(), &m, |u| figures::sigma_mdot(&m, u))
}
