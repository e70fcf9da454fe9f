//! `discdiag sigma`: surface density Sigma(R) (Eq. 14) and its slope p(R).

use anyhow::Result;
use discdiag_analysis::global::{sigma, vertical};
use discdiag_analysis::plot::figures;

use crate::global_args::{Common, RArgs};

/// Arguments of `discdiag sigma`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    #[command(flatten)]
    r: RArgs,
    /// Fit the local slope p(R) over the bins within this factor of each R.
    #[arg(long)]
    fit_p: Option<f64>,
    /// Radius of the vertical-profile panel of the figure (Fig. 2).
    #[arg(long, default_value_t = 1.0)]
    panel_r: f64,
}

/// Runs `discdiag sigma`.
pub fn run(a: Args) -> Result<()> {
    let c = &a.common;
    c.check_outputs(&[])?;
    let snap = c.read(&[])?;
    let params = sigma::Params {
        centre: c.frame.centre,
        r: a.r.spec(),
        fit_p: a.fit_p,
    };
    let s = sigma::sigma(&snap, &params).map_err(|e| c.fail(e))?;
    let (first, last) = (&s.bins[0], &s.bins[s.bins.len() - 1]);
    println!(
        "Sigma(R): {} annuli, R = {:.4} .. {:.4}, Sigma = {:.4e} .. {:.4e}",
        s.bins.len(),
        first.R_lo,
        last.R_hi,
        first.sigma,
        last.sigma
    );
    if let Some(w) = a.fit_p {
        let mid = &s.bins[s.bins.len() / 2];
        let sl = s.slope_at(mid.R, w).map_err(|e| c.fail(e))?;
        println!("p(R = {:.4}) = {:.4} ± {:.4}", sl.R, sl.p, sl.p_err);
    }
    let panel = if c.plot.is_some() {
        let vp = vertical::Params {
            centre: c.frame.centre,
            r: a.panel_r,
            eos: c.eos()?,
            ..vertical::Params::default()
        };
        match vertical::vertical(&snap, &vp) {
            Ok(v) => Some(v),
            Err(e) => {
                eprintln!("figure without the vertical panel: {e}");
                None
            }
        }
    } else {
        None
    };
    c.emit(snap.meta.units.as_ref(), &s, |u| {
        figures::sigma(&s, panel.as_ref(), u)
    })
}
