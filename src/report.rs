//! `discdiag report`: every diagnostic of the paper on a snapshot series,
//! written to one directory (tables, figures, summary.json, index.html).

use std::path::PathBuf;

use anyhow::{Result, anyhow};
use discdiag_analysis::fluct::ring::RingParams;
use discdiag_report::Params;

use crate::global_args::{AvArgs, Frame};
use crate::input::InputArgs;
use crate::progress::Bars;
use crate::summary::print;

/// Arguments of `discdiag report`.
#[derive(clap::Args, Clone, Debug)]
pub struct Args {
    /// Snapshot files in time order, or directories of them (read in name
    /// order).
    #[arg(required = true)]
    pub snapshots: Vec<PathBuf>,
    /// Report directory (an earlier report there is replaced; any other
    /// existing directory is refused).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Radius of an alpha_2D fit, of alpha_cont and Re_eff (repeat; default 1 and 2).
    #[arg(long = "R")]
    pub radii: Vec<f64>,
    /// Radial width of each fit annulus.
    #[arg(long = "dR", default_value_t = 0.2)]
    pub dr: f64,
    /// z bins of the v_R(z) profile of the alpha_2D fit.
    #[arg(long = "fit-nz", default_value_t = 20)]
    pub fit_nz: usize,
    /// Model of the alpha_2D fit: derived (TL02 Eq. 11 with the EOS's
    /// c_s(R)) or paper (Eq. 15 as printed, c_s0 = the fitted H(R0)
    /// Omega(R0) of App. B).
    #[arg(long = "fit-form", value_enum, default_value = "derived")]
    pub fit_form: crate::fit_args::FormArg,
    /// Radius R_s of the ring of the spectra and PDFs.
    #[arg(long = "ring-R", default_value_t = 2.0)]
    pub ring_r: f64,
    /// Height z_s of the ring.
    #[arg(long = "ring-z", default_value_t = 0.0, allow_negative_numbers = true)]
    pub ring_z: f64,
    /// Points N_g on the ring.
    #[arg(long = "ring-points", default_value_t = 1024)]
    pub ring_points: usize,
    /// k_1 of the spectral slope fit, which ends at k_W = 0.094/h where the
    /// kernel transfer falls to 0.9 (default: k_W / 4).
    #[arg(long, allow_negative_numbers = true)]
    pub k1: Option<f64>,
    /// Radial bins of the R-(z/H) grid of the fluctuation diagnostics
    /// (fitted to the first snapshot's disc as --bins is).
    #[arg(long = "grid-nr", default_value_t = 30)]
    pub grid_nr: usize,
    /// z/H bins of that grid.
    #[arg(long = "grid-nz", default_value_t = 12)]
    pub grid_nz: usize,
    /// The mean velocity of a grid cell: `linear` in R across the cell (the
    /// default, leaving out the Keplerian shear inside it) or `cell`, the
    /// paper's plain cell mean (to compare with its Figs. 17-19).
    #[arg(long = "mean-field", value_parser = crate::turbulence_args::parse_mean_field, default_value = "linear")]
    pub mean_field: discdiag_analysis::fluct::turbulence::MeanFieldKind,
    /// Radius of the D_T annulus.
    #[arg(long = "dt-R", default_value_t = 2.0)]
    pub dt_r: f64,
    /// Radial bins of Sigma, Mdot and the v_R map (fitted to the first
    /// snapshot's disc: at most one per 40 of its particles).
    #[arg(long, default_value_t = 40)]
    pub bins: usize,
    /// Time averages, the alpha_2D fit and D_T start at this time
    /// (default: after the initial conditions, leaving out snapshots at
    /// t = 0); a time after every snapshot is an error.
    #[arg(long)]
    pub tmin: Option<f64>,
    /// Run the single-snapshot diagnostics on every snapshot (in each/), not
    /// only on the last.
    #[arg(long)]
    pub each: bool,
    /// Skip unreadable snapshots, saying so, instead of stopping.
    #[arg(long)]
    pub skip_bad: bool,
    /// Accept snapshots from different runs (by the run id, else N and
    /// seed, of their headers) instead of refusing the series.
    #[arg(long)]
    pub mixed_runs: bool,
    #[command(flatten)]
    pub av: AvArgs,
    /// Run name in the summary (default: the snapshots' directory).
    #[arg(long)]
    pub name: Option<String>,
    /// Also measure how the headline numbers move with the analysis
    /// resolution (tables/accuracy.csv and figures/accuracy).
    #[arg(long)]
    pub accuracy: bool,
    #[command(flatten)]
    pub frame: Frame,
    /// Figure axes of the global diagnostics in physical units.
    #[arg(long)]
    pub physical: bool,
    #[command(flatten)]
    pub input: InputArgs,
}

impl Args {
    /// The report parameters, or one error naming the flag that is out of
    /// range.
    pub fn params(&self) -> Result<Params> {
        let av = self.av.replacing_headers()?;
        let d = Params::default();
        let p = Params {
            av,
            read: self.input.options(None),
            centre: self.frame.centre,
            eos: self.frame.eos()?,
            name: self.name.clone(),
            fit_radii: if self.radii.is_empty() {
                d.fit_radii
            } else {
                self.radii.clone()
            },
            fit_dr: self.dr,
            fit_nz: self.fit_nz,
            fit_form: self.fit_form.into(),
            r_bins: self.bins,
            ring: RingParams {
                r: self.ring_r,
                z: self.ring_z,
                points: self.ring_points,
                ..d.ring
            },
            k1: self.k1,
            grid_nr: self.grid_nr,
            grid_nz: self.grid_nz,
            mean_field: self.mean_field,
            d_t_r: self.dt_r,
            tmin: self.tmin,
            each: self.each,
            skip_bad: self.skip_bad,
            mixed_runs: self.mixed_runs,
            physical: self.physical,
            accuracy: self.accuracy,
            ..d
        };
        p.check()?;
        Ok(p)
    }
}

/// Runs `discdiag report` (across the ranks of an MPI job when started by
/// an MPI launcher, with the feature `mpi`).
pub fn run(a: Args) -> Result<()> {
    #[cfg(feature = "mpi")]
    if let Some(mpi) = discdiag_report::mpi::Mpi::init() {
        return run_ranks(a, mpi);
    }
    let files = discdiag_report::inputs::expand(&a.snapshots)?;
    let p = a.params()?;
    let bars = Bars::default();
    let s = discdiag_report::report(&files, &a.output, &p, &bars).map_err(|e| anyhow!(e))?;
    drop(bars);
    print(&s, &a.output);
    Ok(())
}

/// `discdiag report` as one rank of an MPI job: rank 0 lists the snapshots,
/// shows the progress, writes the report and prints.
#[cfg(feature = "mpi")]
fn run_ranks(a: Args, mpi: discdiag_report::mpi::Mpi) -> Result<()> {
    let root = mpi.is_root();
    let made = a.params().and_then(|p| {
        let files = if root {
            discdiag_report::inputs::expand(&a.snapshots).map_err(|e| e.to_string())
        } else {
            Ok(Vec::new())
        };
        let bars: Box<dyn discdiag_report::Progress> = if root {
            Box::new(Bars::default())
        } else {
            Box::new(discdiag_report::Quiet)
        };
        let s = discdiag_report::mpi::report(&mpi, files, &a.output, &p, bars.as_ref())
            .map_err(|e| anyhow!(e));
        drop(bars);
        s
    });
    let shown = made.map(|s| {
        if let Some(s) = s {
            print(&s, &a.output);
        }
    });
    crate::ranks::finish(mpi, shown)
}
