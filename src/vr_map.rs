//! `discdiag vr-map`: the <v_R>_theta(R, z) map of the meridional flow
//! (Fig. 3).

use anyhow::Result;
use discdiag_analysis::global::vrmap;
use discdiag_analysis::grid::RSpec;
use discdiag_analysis::plot::figures;

use crate::global_args::Common;
use crate::ranks::Ranks;

/// Arguments of `discdiag vr-map`.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    common: Common,
    /// Inner edge of the map (default: the bulk of the disc, the 0.2 %
    /// innermost particles left out).
    #[arg(long)]
    rmin: Option<f64>,
    /// Outer edge of the map (default: the bulk of the disc, the 0.2 %
    /// outermost particles left out).
    #[arg(long)]
    rmax: Option<f64>,
    /// Number of radial bins [default: 40, at most one per 40 particles
    /// when both edges are defaulted; a count given is kept].
    #[arg(long)]
    nr: Option<usize>,
    /// Number of vertical bins.
    #[arg(long, default_value_t = 30)]
    nz: usize,
    /// Half-height of the map, code units.
    #[arg(long)]
    zmax: Option<f64>,
    /// Half-height of the map in units of H at the outer edge.
    #[arg(long = "zmax-in-H", default_value_t = 3.0)]
    zmax_in_h: f64,
    /// Cells with fewer particles are left out.
    #[arg(long, default_value_t = 2)]
    min_n: u64,
}

/// Runs `discdiag vr-map` (split between the ranks of an MPI job when
/// started by an MPI launcher, with the feature `mpi`).
///
/// Makes the map and, on rank 0, prints and writes it.
pub fn run(a: &Args, ranks: &Ranks) -> Result<()> {
    let c = &a.common;
    let snap = c.open(ranks, &["vx"])?;
    let p = vrmap::Params {
        centre: c.frame.centre,
        r: RSpec {
            rmin: a.rmin,
            rmax: a.rmax,
            bins: a.nr.unwrap_or(vrmap::Params::default().r.bins),
            log: false,
            exact: a.nr.is_some(),
        },
        nz: a.nz,
        zmax: a.zmax,
        zmax_in_h: a.zmax_in_h,
        min_n: a.min_n,
        eos: c.eos()?,
    };
    let m = vrmap::vr_map_in(ranks.particles(), &snap, &p).map_err(|e| c.fail(e))?;
    if !ranks.is_root() {
        return Ok(());
    }
    let inflow = m.cells.iter().filter(|c| c.vR < 0.0).count();
    println!(
        "<v_R>(R, z): {} cells ({} left out with fewer than {} particles), R = {:.4} .. {:.4}, |z| < {:.4}; inflow in {} cells",
        m.cells.len(),
        m.skipped,
        a.min_n.max(2),
        m.r.lo,
        m.r.hi,
        m.z.hi,
        inflow
    );
    c.emit(snap.meta.units.as_ref(), &m, |u| figures::vr_map(&m, u))
}
