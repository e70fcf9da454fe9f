//! `discdiag fit-alpha`: the effective viscosity alpha_2D from the v_R(z)
//! profile (App. B, Fig. 8), averaged over the snapshots given, with errors
//! from a jackknife over azimuthal sectors and snapshots.

use std::path::PathBuf;

use anyhow::{Result, anyhow};
use discdiag_analysis::global::alpha::SeriesFit;
use discdiag_analysis::plot::figures;
use discdiag_analysis::snapshot::OneRun;

use crate::fit_args::FitArgs;
use crate::global_args::Common;
use crate::ranks::Ranks;

/// Arguments of `discdiag fit-alpha`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// More snapshots: the fit is of the v_R(z) profile averaged over all
    /// of them.
    more: Vec<PathBuf>,
    #[command(flatten)]
    fit: FitArgs,
}

/// Runs `discdiag fit-alpha` (each snapshot split between the ranks of an MPI
/// job when started by an MPI launcher, with the feature `mpi`).
///
/// Fits alpha_2D and, on rank 0, prints and writes it.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let c = &a.common;
    let files = c.series(&a.more)?;
    let params = a.fit.params(c)?;
    // The jackknife takes the snapshots as independent samples.
    discdiag_analysis::io::distinct(files.iter().map(|p| p.as_path())).map_err(|e| anyhow!(e))?;
    let bar = crate::progress::bar(files.len() as u64, "snapshots");
    let mut series = SeriesFit::new(&params);
    let mut units = None;
    let mut run = OneRun::default();
    for path in &files {
        let snap = ranks.read_in(&c.input, path, &["vx"], &mut run)?;
        units = units.or(snap.meta.units);
        series
            .push_in(ranks.particles(), &snap)
            .map_err(|e| crate::flags::in_file(path, e))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let f = series.finish().map_err(|e| anyhow!(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    for r in &f.radii {
        if r.meaningful {
            println!(
                "R = {}: alpha_2D = {:.4e} ± {:.4e} (chi2_red {:.2}, chi2 p-value {:.2e}, p {:.3}, H {:.4}, {} particles)",
                r.R, r.alpha_2d, r.alpha_2d_err, r.chi2_red, r.chi2_p, r.p, r.H, r.n
            );
        } else {
            println!(
                "R = {}: fit meaningless: {}",
                r.R,
                r.note.as_deref().unwrap_or("")
            );
        }
    }
    let window = f.window().map_or(String::new(), |(n, t0, t1)| {
        let sectors = params.sectors;
        if n > 1 {
            format!("; {n} snapshots, t = {t0} .. {t1}, jackknife over {sectors} sectors x {n} snapshots")
        } else {
            format!("; t = {t0}, jackknife over {sectors} sectors")
        }
    });
    match (f.alpha_2d_mean, f.alpha_2d_mean_err) {
        (Some(m), Some(e)) => println!(
            "mean alpha_2D = {m:.4e} ± {e:.4e} ({:?} form{window})",
            f.form
        ),
        _ => println!("no meaningful fit: alpha_2D is not determined{window}"),
    }
    c.emit(units.as_ref(), &f, |u| figures::alpha_fit(&f, u))
}
