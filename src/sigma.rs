//! `discdiag sigma`: surface density Sigma(R) (Eq. 14) and its slope p(R).

use anyhow::Result;
use discdiag_analysis::global::{sigma, vertical};
use discdiag_analysis::plot::figures;

use crate::global_args::{Common, RArgs};
use crate::ranks::Ranks;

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
    /// Radius of the vertical-profile panel of the figure (Fig. 2)
    /// [default: 1, and the figure goes without the panel where the
    /// profile cannot be fitted there; a radius given must be fitted].
    #[arg(long)]
    panel_r: Option<f64>,
}

impl Args {
    fn params(&self) -> sigma::Params {
        sigma::Params {
            centre: self.common.frame.centre,
            r: self.r.spec(),
            fit_p: self.fit_p,
        }
    }
}

/// Runs `discdiag sigma` (with the particles split between the ranks of
/// an MPI job when started by an MPI launcher, with the feature `mpi`).
///
/// Measures Sigma(R) (and the panel's profile) and, on rank 0, prints and
/// writes them.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let c = &a.common;
    let snap = c.open(ranks, &[])?;
    let parts = ranks.particles();
    let s = sigma::sigma_in(parts, &snap, &a.params()).map_err(|e| c.fail(e))?;
    let panel = if c.plot.is_some() {
        let vp = vertical::Params {
            centre: c.frame.centre,
            r: a.panel_r.unwrap_or(1.0),
            eos: c.eos()?,
            ..vertical::Params::default()
        };
        match vertical::vertical_in(parts, &snap, &vp) {
            Ok(v) => Some(v),
            Err(e) if a.panel_r.is_some() => {
                return Err(anyhow::anyhow!("{}: --panel-r: {e}", c.snapshot.display()));
            }
            Err(e) => {
                if ranks.is_root() {
                    eprintln!("figure without the vertical panel: {e}");
                }
                None
            }
        }
    } else {
        None
    };
    if !ranks.is_root() {
        return Ok(());
    }
    show(a, &s, snap.meta.units.as_ref(), panel.as_ref())
}

/// Prints the profile's range (and slope) and writes the table and figure.
fn show(
    a: &Args,
    s: &sigma::SigmaProfile,
    units: Option<&discdiag_analysis::meta::Units>,
    panel: Option<&vertical::VerticalProfile>,
) -> Result<()> {
    let c = &a.common;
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
    c.emit(units, s, |u| figures::sigma(s, panel, u))
}
