//! `discdiag profile`: the radial profile or R-z map of any column or
//! expression, azimuthally averaged with its standard error.

use anyhow::Result;
use discdiag_analysis::global::profile;
use discdiag_analysis::grid::Weight;
use discdiag_analysis::plot::figures;

use crate::global_args::{Common, RArgs};

/// Weighting of the averages.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum WeightArg {
    /// Mass-weighted.
    Mass,
    /// Every particle counts once.
    None,
}

/// Arguments of `discdiag profile`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// The quantity: a column or an expression over columns, e.g. `rho`,
    /// `h/H`, `vz^2`, `vtheta - vK` (columns: x y z vx vy vz m h rho ax ay az
    /// R theta zc vR vtheta r v cs H vK Omega; functions: sqrt abs ln log10 exp).
    #[arg(long)]
    quantity: String,
    /// An R-z map instead of a radial profile.
    #[arg(long)]
    map: bool,
    /// Weighting of the averages.
    #[arg(long, value_enum, default_value = "mass")]
    weight: WeightArg,
    #[command(flatten)]
    r: RArgs,
    /// z bins of a map.
    #[arg(long, default_value_t = 30)]
    nz: usize,
    /// Half-height of a map, code units.
    #[arg(long)]
    zmax: Option<f64>,
    /// Half-height of a map in units of H at the outer edge.
    #[arg(long = "zmax-in-H", default_value_t = 3.0)]
    zmax_in_h: f64,
}

/// Runs `discdiag profile`.
pub fn run(a: Args) -> Result<()> {
    let c = &a.common;
    c.check_outputs(&[])?;
    // The expression may read any column: load all the file holds.
    let snap = c.input.read(&c.snapshot, None)?;
    let p = profile::Params {
        centre: c.frame.centre,
        quantity: a.quantity.clone(),
        map: a.map,
        weight: match a.weight {
            WeightArg::Mass => Weight::Mass,
            WeightArg::None => Weight::None,
        },
        r: a.r.spec(),
        nz: a.nz,
        zmax: a.zmax,
        zmax_in_h: a.zmax_in_h,
        eos: c.eos()?,
    };
    let pr = profile::profile(&snap, &p).map_err(|e| c.fail(e))?;
    let (lo, hi) = pr
        .bins
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x.mean), b.max(x.mean))
        });
    println!(
        "<{}>: {} {}, values {lo:.4e} .. {hi:.4e}{}",
        pr.quantity,
        pr.bins.len(),
        if a.map { "cells" } else { "annuli" },
        if pr.skipped > 0 {
            format!(
                " ({} cells with fewer than 2 particles left out)",
                pr.skipped
            )
        } else {
            String::new()
        }
    );
    c.emit(snap.meta.units.as_ref(), &pr, |u| figures::profile(&pr, u))
}
