//! `discdiag fit-alpha`: the effective viscosity alpha_2D from the v_R(z)
//! profile (App. B, Fig. 8), averaged over the snapshots given, with errors
//! from a jackknife over azimuthal sectors and snapshots.

use std::path::PathBuf;

use anyhow::{Result, anyhow, bail};
use discdiag_analysis::global::alpha::{self, AlphaFit, RadiusSample};
use discdiag_analysis::plot::figures;

use crate::fit_args::FitArgs;
use crate::global_args::Common;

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

/// Runs `discdiag fit-alpha`.
pub fn run(a: Args) -> Result<()> {
    let c = &a.common;
    c.check_outputs(&a.more)?;
    let params = a.fit.params(c)?;
    let files: Vec<&PathBuf> = std::iter::once(&c.snapshot).chain(&a.more).collect();
    // The jackknife takes the snapshots as independent samples: one file
    // given twice would count its noise as two samples'.
    let mut seen = std::collections::HashMap::new();
    for path in &files {
        let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if let Some(first) = seen.insert(key, path) {
            bail!(
                "{} and {} are the same snapshot: give each snapshot once",
                first.display(),
                path.display()
            );
        }
    }
    let bar = crate::progress::bar(files.len() as u64, "snapshots");
    let mut per_radius: Vec<Vec<RadiusSample>> = vec![Vec::new(); params.radii.len()];
    let mut units = None;
    for path in &files {
        let snap = c.input.read(path, Some(vec!["vx".into()]))?;
        units = units.or(snap.meta.units);
        let fail = |e| anyhow!("{}: {e}", path.display());
        let samples = alpha::sample(&snap, &params).map_err(fail)?;
        for (all, s) in per_radius.iter_mut().zip(samples) {
            all.push(s.map_err(fail)?);
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let radii = per_radius
        .iter()
        .map(|s| alpha::fit_samples(s, &params))
        .collect::<discdiag_analysis::Result<Vec<_>>>()
        .map_err(|e| anyhow!(e))?;
    let f = AlphaFit::from_radii(radii, params.form, params.joint);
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
