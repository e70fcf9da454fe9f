//! `discdiag report`: every diagnostic of the paper on a snapshot series,
//! written to one directory (tables, figures, summary.json, index.html).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result, anyhow, bail};
use discdiag_analysis::fluct::ring::RingParams;
use discdiag_report::{Params, Progress, Summary};
use indicatif::ProgressBar;

use crate::global_args::{AvArgs, Frame};
use crate::input::InputArgs;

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
    /// Radial bins of the R-(z/H) grid of the fluctuation diagnostics.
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
    /// Radial bins of Sigma, Mdot and the v_R map.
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
        let positive = [
            ("--dR", self.dr),
            ("--cs0", self.frame.cs0.unwrap_or(1.0)),
            ("--k1", self.k1.unwrap_or(1.0)),
        ];
        if let Some((flag, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            bail!("{flag} {v}: must be a positive number");
        }
        if let Some(q) = self.frame.q.filter(|q| !q.is_finite()) {
            bail!("--q {q}: must be a finite number");
        }
        if let Some(r) = self
            .radii
            .iter()
            .chain([&self.ring_r, &self.dt_r])
            .find(|r| !(r.is_finite() && **r > 0.0))
        {
            bail!("radius {r}: --R, --ring-R and --dt-R must be positive");
        }
        let counts = [
            ("--fit-nz", self.fit_nz, 3),
            ("--ring-points", self.ring_points, 8),
            ("--grid-nr", self.grid_nr, 1),
            ("--grid-nz", self.grid_nz, 1),
            ("--bins", self.bins, 2),
        ];
        if let Some((flag, v, min)) = counts.iter().find(|(_, v, min)| v < min) {
            bail!("{flag} {v}: must be at least {min}");
        }
        let av = self.av.viscosity()?;
        let d = Params::default();
        Ok(Params {
            av,
            read: discdiag_analysis::io::ReadOptions {
                format: self.input.format,
                columns: None,
                ascii_columns: self.input.ascii_columns.clone(),
            },
            centre: self.frame.centre,
            eos: self.frame.eos(),
            name: self.name.clone(),
            fit_radii: if self.radii.is_empty() {
                d.fit_radii
            } else {
                self.radii.clone()
            },
            fit_dr: self.dr,
            fit_nz: self.fit_nz,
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
        })
    }
}

/// Files that sit beside snapshots in a run directory and are not ones.
const NOT_SNAPSHOTS: [&str; 12] = [
    "csv", "json", "toml", "txt", "log", "md", "png", "svg", "html", "in", "setup", "pdf",
];

/// The snapshot files of `paths`: files as given, directories expanded to
/// their files in name order (hidden files and the text, table and figure
/// files of a run directory left out).
pub fn expand(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("{}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && is_snapshot_name(f))
                .collect();
            if files.is_empty() {
                bail!("{}: no snapshot files in the directory", p.display());
            }
            files.sort();
            out.extend(files);
        } else if p.exists() {
            out.push(p.clone());
        } else {
            bail!("{}: no such file", p.display());
        }
    }
    Ok(out)
}

fn is_snapshot_name(f: &Path) -> bool {
    let hidden = f
        .file_name()
        .is_some_and(|n| n.to_string_lossy().starts_with('.'));
    let ext = f
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    !hidden && !ext.is_some_and(|e| NOT_SNAPSHOTS.contains(&e.as_str()))
}

/// Progress bars on stderr, one per stage; hidden when not a terminal.
#[derive(Default)]
pub struct Bars(Mutex<Option<ProgressBar>>);

impl Progress for Bars {
    fn stage(&self, name: &str, len: u64) {
        let mut b = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(old) = b.take() {
            old.finish_and_clear();
        }
        *b = Some(crate::progress::bar(len, name));
    }

    fn step(&self) {
        if let Some(b) = &*self.0.lock().unwrap_or_else(|e| e.into_inner()) {
            b.inc(1);
        }
    }

    fn note(&self, msg: &str) {
        match &*self.0.lock().unwrap_or_else(|e| e.into_inner()) {
            Some(b) => b.suspend(|| eprintln!("{msg}")),
            None => eprintln!("{msg}"),
        }
    }
}

impl Drop for Bars {
    fn drop(&mut self) {
        if let Some(b) = self.0.get_mut().unwrap_or_else(|e| e.into_inner()).take() {
            b.finish_and_clear();
        }
    }
}

/// Prints the headline numbers of a summary.
pub fn print(s: &Summary, out: &Path) {
    let v = |x: &Option<discdiag_report::summary::Value>| {
        x.map_or("—".into(), |v| format!("{:.4e} ± {:.1e}", v.value, v.err))
    };
    println!(
        "{}: {} snapshot(s), N = {}, t = {:.4} .. {:.4}",
        s.run.name, s.run.snapshots, s.run.n, s.run.t_first, s.run.t_last
    );
    for a in &s.alpha_2d {
        let x = a
            .value
            .zip(a.err)
            .map_or("—".into(), |(x, e)| format!("{x:.4e} ± {e:.1e}"));
        let flag = a
            .note
            .as_deref()
            .map_or(String::new(), |n| format!(" ({n})"));
        println!("  alpha_2D(R = {}) = {x}{flag}", a.R);
    }
    println!("  mean alpha_2D = {}", v(&s.alpha_2d_mean));
    println!(
        "  alpha_RS = {}, Re_T = {}",
        v(&s.alpha_rs_mean),
        v(&s.re_t)
    );
    println!(
        "  Mdot_0 = {} Msun/yr, D_T/(c_s H) = {}, Ma_f = {}",
        v(&s.mdot0_msun_yr),
        v(&s.d_t_over_csh),
        v(&s.ma_f_mean)
    );
    for n in &s.notes {
        println!("  note: {n}");
    }
    println!(
        "wrote {} files to {} (open {})",
        s.outputs.len() + 1,
        out.display(),
        out.join("index.html").display()
    );
}

/// Runs `discdiag report` (across the ranks of an MPI job when started by
/// an MPI launcher, with the feature `mpi`).
pub fn run(a: Args) -> Result<()> {
    #[cfg(feature = "mpi")]
    if let Some(mpi) = discdiag_report::mpi::Mpi::init() {
        return run_ranks(a, mpi);
    }
    let files = expand(&a.snapshots)?;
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
            expand(&a.snapshots).map_err(|e| crate::one_line(&e))
        } else {
            Ok(Vec::new())
        };
        let bars: Box<dyn Progress> = if root {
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
