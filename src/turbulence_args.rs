//! Flags shared by `alpha-rs`, `mach-fluct` and `anisotropy`: the snapshot
//! series, the R-(z/H) grid of the mean field and how the mean is taken.

use std::path::PathBuf;

use anyhow::{Result, bail};
use discdiag_analysis::fluct::turbulence::{self, MeanField, MeanFieldKind, Params};
use discdiag_analysis::grid::RSpec;
use discdiag_analysis::snapshot::OneRun;

use crate::global_args::Common;
use crate::ranks::Ranks;

/// The snapshots and the mean-field grid.
#[derive(clap::Args, Clone, Debug)]
pub struct TurbulenceArgs {
    #[command(flatten)]
    pub common: Common,
    /// More snapshots: the result is the time average over all of them,
    /// with the standard deviation over time.
    pub more: Vec<PathBuf>,
    /// Inner edge of the grid (default: the bulk of the disc, the 0.2 %
    /// innermost particles left out; anisotropy: 1, the paper's range).
    #[arg(long)]
    pub rmin: Option<f64>,
    /// Outer edge of the grid (default: the bulk of the disc, the 0.2 %
    /// outermost particles left out; anisotropy: 2.5).
    #[arg(long)]
    pub rmax: Option<f64>,
    /// Number of radial bins [default: 30, at most one per 40 particles
    /// when both edges are defaulted; a count given is kept].
    #[arg(long)]
    pub nr: Option<usize>,
    /// Number of z/H bins.
    #[arg(long, default_value_t = 12)]
    pub nz: usize,
    /// Half-height of the grid in units of H(R).
    #[arg(long = "zmax-in-H", default_value_t = 3.0)]
    pub zmax_in_h: f64,
    /// Cells with fewer particles are left out.
    #[arg(long, default_value_t = 10)]
    pub min_n: u64,
    /// The mean velocity of a cell: `linear`, a least-squares line in R
    /// across the cell that leaves out the Keplerian shear inside it (the
    /// default, a departure from the paper), or `cell`, the paper's plain
    /// cell mean (to compare with its Figs. 17-19).
    #[arg(long = "mean-field", value_parser = parse_mean_field, default_value = "linear")]
    pub mean_field: MeanFieldKind,
}

/// Parses `--mean-field`.
pub fn parse_mean_field(s: &str) -> Result<MeanFieldKind, String> {
    s.parse()
        .map_err(|e: discdiag_analysis::Error| e.to_string())
}

impl TurbulenceArgs {
    /// The grid parameters, with `r` as the default radial range.
    pub fn params(&self, r: (Option<f64>, Option<f64>)) -> Result<Params> {
        Ok(Params {
            centre: self.common.frame.centre,
            r: RSpec {
                rmin: self.rmin.or(r.0),
                rmax: self.rmax.or(r.1),
                bins: self.nr.unwrap_or(Params::default().r.bins),
                log: false,
                exact: self.nr.is_some(),
            },
            nz: self.nz,
            zmax_in_h: self.zmax_in_h,
            min_n: self.min_n,
            eos: self.common.eos()?,
            mean_field: self.mean_field,
        })
    }

    /// The mean field of every snapshot on the radial axis of the first,
    /// reading one snapshot at a time.
    pub fn fields(&self, p: &Params, ranks: &Ranks) -> Result<Vec<MeanField>> {
        let files = self.common.series(&self.more)?;
        if self.common.physical {
            bail!("--physical: the figures of the fluctuation diagnostics are in code units");
        }
        let bar = crate::progress::bar(files.len() as u64, "snapshots");
        let mut out: Vec<MeanField> = Vec::with_capacity(files.len());
        let mut run = OneRun::default();
        for path in files {
            let snap = ranks.read_in(&self.common.input, path, &["vx"], &mut run)?;
            let r = out.first().map(MeanField::radial_axis);
            let f = turbulence::mean_field_in(ranks.particles(), &snap, p, r)
                .map_err(|e| crate::flags::in_file(path, e))?;
            out.push(f);
            bar.inc(1);
        }
        bar.finish_and_clear();
        Ok(out)
    }
}
