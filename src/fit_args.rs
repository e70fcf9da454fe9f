//! The alpha_2D fit flags (App. B), shared by `discdiag fit-alpha` and
//! `discdiag reynolds`.

use anyhow::Result;
use discdiag_analysis::global::alpha::{self, Form};

use crate::global_args::Common;

/// Model form of the fit.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum FormArg {
    /// (alpha/2) c_s(R) H(R)/R [...]: TL02 Eq. 11 (default).
    Derived,
    /// The paper's printed Eq. 15, whose radial factor is larger by (R/R0)^(1/2).
    Paper,
}

impl From<FormArg> for Form {
    fn from(f: FormArg) -> Form {
        match f {
            FormArg::Derived => Form::Derived,
            FormArg::Paper => Form::Paper,
        }
    }
}

/// The alpha_2D fit flags.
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
    pub fn params(&self, common: &Common) -> Result<alpha::Params> {
        let d = alpha::Params::default();
        Ok(alpha::Params {
            centre: common.frame.centre,
            radii: if self.radii.is_empty() {
                d.radii.clone()
            } else {
                self.radii.clone()
            },
            dr: self.dr,
            nz: self.nz,
            zmax_in_h: self.zmax_in_h,
            form: self.form.into(),
            joint: self.joint,
            min_n: self.min_n,
            max_rel_err: self.max_rel_err,
            min_chi2_p: self.min_chi2_p,
            sectors: self.sectors,
            eos: common.eos()?,
            ..d
        })
    }
}
