//! `discdiag diffusion`: the turbulent diffusion coefficient D_T(t) of
//! Eqs. 20-21 (Fig. 15) by particle id over a snapshot sequence, read one
//! snapshot at a time.

use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use discdiag_analysis::fluct::diffusion::{self, Tracker};
use discdiag_analysis::plot;
use discdiag_analysis::snapshot::OneRun;

use crate::global_args::Common;

/// Arguments of `discdiag diffusion`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// The later snapshots of the sequence, in time order.
    more: Vec<PathBuf>,
    /// Radius R_s of the annulus of particles followed.
    #[arg(long = "R", default_value_t = 2.0)]
    r: f64,
    /// Radial width of the annulus.
    #[arg(long = "dR", default_value_t = 0.2)]
    dr: f64,
}

/// Runs `discdiag diffusion`.
pub fn run(a: Args) -> Result<()> {
    let c = &a.common;
    c.check_outputs(&a.more)?;
    if c.physical {
        bail!("--physical: the D_T figure is in code units");
    }
    let params = diffusion::Params {
        centre: c.frame.centre,
        r: a.r,
        dr: a.dr,
        eos: c.eos()?,
    };
    let columns = Some(vec!["id".to_string(), "vz".to_string()]);
    let mut run = OneRun::default();
    let first = c.input.read(&c.snapshot, columns.clone())?;
    run.check(&c.snapshot, &first).map_err(|e| anyhow!(e))?;
    let mut tracker = Tracker::new(&first, &params).map_err(|e| c.fail(e))?;
    drop(first);
    let bar = crate::progress::bar(a.more.len() as u64 + 1, "snapshots");
    bar.inc(1);
    for path in &a.more {
        let snap = c.input.read(path, columns.clone())?;
        run.check(path, &snap).map_err(|e| anyhow!(e))?;
        tracker
            .push(&snap)
            .map_err(|e| crate::flags::in_file(path, e))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let d = tracker.finish().map_err(|e| anyhow!(e))?;
    let last = d.points.last().map_or(0.0, |p| p.t);
    println!(
        "D_T at R = {} ± {}: {} particles followed to t = {last:.4} ({} dropped as accreted); \
         asymptotic D_T = {:.4e} ± {:.1e} (jackknife over particles) = {:.4e} c_s H",
        d.R,
        0.5 * d.dR,
        d.selected,
        d.dropped,
        d.d_t_asymptotic,
        d.d_t_asymptotic_err,
        d.d_t_asymptotic_over_csh
    );
    for w in &d.warnings {
        eprintln!("warning: {w}");
    }
    c.emit(None, &d, |_| plot::fluct::diffusion(&d))
}
