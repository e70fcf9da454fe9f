//! `discdiag fit-alpha`: the effective viscosity alpha_2D from the v_R(z)
//! profile (App. B, Fig. 8), averaged over the snapshots given, with errors
//! from a jackknife over azimuthal sectors and snapshots.

use std::path::PathBuf;

use anyhow::{Result, anyhow};
use discdiag_analysis::global::alpha::{self, Form, SeriesFit};
use discdiag_analysis::plot::figures;

use crate::global_args::Common;

/// Model form of the fit.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum FormArg {
    /// (alpha/2) c_s(R) H(R)/R [...]: TL02 Eq. 11 (default).
    Derived,
    /// The paper's printed Eq. 15, whose radial factor is larger by (R/R0)^(1/2).
    Paper,
}

/// The alpha_2D fit flags, shared with `discdiag reynolds`.
#[derive(clap::Args, Clone, Debug)]
pub struct FitArgs {
    /// Radius of a fit (repeat for several; default 1 and 2, as the paper).
    #[arg(long = "R")]
    radii: Vec<f64>,
    /// Radial width of each annulus.
    #[arg(long = "dR", default_value_t = 0.2)]
    dr: f64,
    /// Number of z bins.
    #[arg(long, default_value_t = 20)]
    nz: usize,
    /// Half-height of the v_R profile in units of the fitted H.
    #[arg(long = "zmax-in-H", default_value_t = 2.0)]
    zmax_in_h: f64,
    /// Model form: derived (TL02 Eq. 11) or paper (Eq. 15 as printed).
    #[arg(long, value_enum, default_value = "derived")]
    form: FormArg,
    /// Fit alpha and ln H jointly to the v_R profile.
    #[arg(long)]
    joint: bool,
    /// z bins with fewer particles are left out of the fit.
    #[arg(long, default_value_t = 10)]
    min_n: u64,
    /// Flag fits whose relative error exceeds this as meaningless.
    #[arg(long, default_value_t = 1.0 / 3.0)]
    max_rel_err: f64,
    /// Flag fits whose chi^2 p-value is below this as meaningless (the
    /// model does not describe the profile).
    #[arg(long, default_value_t = 1e-3)]
    min_chi2_p: f64,
    /// Azimuthal sectors of each annulus, the jackknife's groups (each
    /// should be several kernel widths 2h wide).
    #[arg(long, default_value_t = 12)]
    sectors: usize,
}

impl FitArgs {
    /// The parameters of the fit about `common`'s centre and EOS.
    pub fn params(&self, common: &Common) -> alpha::Params {
        let d = alpha::Params::default();
        alpha::Params {
            centre: common.frame.centre,
            radii: if self.radii.is_empty() {
                d.radii.clone()
            } else {
                self.radii.clone()
            },
            dr: self.dr,
            nz: self.nz,
            zmax_in_h: self.zmax_in_h,
            form: match self.form {
                FormArg::Derived => Form::Derived,
                FormArg::Paper => Form::Paper,
            },
            joint: self.joint,
            min_n: self.min_n,
            max_rel_err: self.max_rel_err,
            min_chi2_p: self.min_chi2_p,
            sectors: self.sectors,
            eos: common.eos(),
            ..d
        }
    }
}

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
    let params = a.fit.params(c);
    let files: Vec<&PathBuf> = std::iter::once(&c.snapshot).chain(&a.more).collect();
    // The jackknife takes the snapshots as independent samples.
    discdiag_analysis::io::distinct(files.iter().map(|p| p.as_path())).map_err(|e| anyhow!(e))?;
    let bar = crate::progress::bar(files.len() as u64, "snapshots");
    let mut series = SeriesFit::new(&params);
    let mut units = None;
    for path in &files {
        let snap = c.input.read(path, Some(vec!["vx".into()]))?;
        units = units.or(snap.meta.units);
        series
            .push(&snap)
            .map_err(|e| anyhow!("{}: {e}", path.display()))?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let f = series.finish().map_err(|e| anyhow!(e))?;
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
