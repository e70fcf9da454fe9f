//! `discdiag render`: an image of a snapshot (column density, a
//! line-of-sight mean or an SPH slice of any quantity) as a figure, a NumPy
//! array or a table of pixels.

use std::path::{Path, PathBuf};

use anyhow::{Result, anyhow};
use discdiag_analysis::plot::figures::{self, Scales};
use discdiag_analysis::render::{self, Mode, View};

use crate::global_args::Frame;
use crate::input::InputArgs;

/// Arguments of `discdiag render`.
#[derive(clap::Args)]
pub struct Args {
    /// Snapshot file.
    snapshot: PathBuf,
    #[command(flatten)]
    frame: Frame,
    /// The quantity: `rho` (the column density with --column) or an
    /// expression over columns, e.g. `vR`, `vphi`, `vz`, `h/H` (as for
    /// `profile`; with --column its mass-weighted line-of-sight mean).
    #[arg(long, default_value = "rho")]
    quantity: String,
    /// Direction of view: face (x-y), edge (x-z) or three rotation angles in
    /// degrees about x, then y, then z (e.g. 60,0,30).
    #[arg(long, default_value = "face", value_parser = parse_view)]
    view: View,
    /// A cross-section at the plane z' = Z of the view (about the centre)
    /// instead of the column: `z=0` or `0`.
    #[arg(long, value_parser = parse_slice, conflicts_with = "column")]
    slice: Option<f64>,
    /// Integrate along the line of sight (the default).
    #[arg(long)]
    column: bool,
    /// Divide a slice by the interpolated unity Σ (m/rho) W (exact for a
    /// constant field; the default is the plain SPH sum).
    #[arg(long, requires = "slice")]
    normalise: bool,
    /// Pixels along the longer side (square pixels).
    #[arg(long, default_value_t = 512)]
    pixels: usize,
    /// Extent about the centre in image coordinates: X0,X1,Y0,Y1, or A,B
    /// for [-A, A] x [-B, B], or W for [-W, W]² (default: every particle's
    /// kernel).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    extent: Option<Vec<f64>>,
    /// Colours on a log10 scale (figures only).
    #[arg(long)]
    log: bool,
    /// Figure axes and colorbar in physical units (au, yr, g/cm², g/cm³,
    /// km/s) from the snapshot header; arrays and tables stay in code units.
    #[arg(long)]
    physical: bool,
    /// Outputs, by extension: .png or .svg (the figure), .npy (the array,
    /// float64 (ny, nx), row 0 at the bottom), .csv, .parquet or .json (one
    /// row per pixel: its centre and value). May be given more than once.
    #[arg(short, long, required = true)]
    output: Vec<PathBuf>,
    #[command(flatten)]
    input: InputArgs,
}

fn parse_view(s: &str) -> Result<View, String> {
    s.parse()
        .map_err(|e: discdiag_analysis::Error| e.to_string())
}

fn parse_slice(s: &str) -> Result<f64, String> {
    render::parse_slice(s).map_err(|e| e.to_string())
}

/// Runs `discdiag render`.
pub fn run(a: Args) -> Result<()> {
    for out in &a.output {
        render::check_output(out).map_err(|e| anyhow!(e))?;
    }
    discdiag_analysis::io::refuse_missing_dirs(a.output.iter().map(PathBuf::as_path))?;
    discdiag_analysis::io::refuse_inputs(
        [a.snapshot.as_path()],
        a.output.iter().map(PathBuf::as_path),
    )?;
    let mode = match a.slice {
        Some(z) => Mode::Slice {
            z,
            normalised: a.normalise,
        },
        None => Mode::Column,
    };
    let p = render::Params {
        centre: a.frame.centre,
        quantity: a.quantity.clone(),
        view: a.view,
        mode,
        pixels: a.pixels,
        extent: a
            .extent
            .as_deref()
            .map(render::extent)
            .transpose()
            .map_err(|e| anyhow!("--{e}"))?,
        eos: a.frame.eos()?,
    };
    let snap = a.input.read(&a.snapshot, p.columns())?;
    let fail = |e: discdiag_analysis::Error| crate::flags::in_file(&a.snapshot, e);
    let img = render::render(&snap, &p).map_err(fail)?;
    let [x0, x1, y0, y1] = img.extent();
    let (lo, hi) = img
        .values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let mass = if img.is_sigma() {
        let total: f64 = snap.f64s("m").map(|m| m.iter().sum()).unwrap_or(f64::NAN);
        format!(", mass in the image {:.6e} of {total:.6e}", img.mass())
    } else {
        String::new()
    };
    println!(
        "{} {}: {} x {} pixels of {:.4e}, x {x0:.4} .. {x1:.4}, y {y0:.4} .. {y1:.4}, values {lo:.4e} .. {hi:.4e}{mass}",
        a.quantity,
        a.view.describe(),
        img.nx,
        img.ny,
        img.dx
    );
    let scales = Scales::select(snap.meta.units.as_ref(), a.physical).map_err(fail)?;
    let paths: Vec<&Path> = a.output.iter().map(PathBuf::as_path).collect();
    discdiag_analysis::io::write_together(&paths, || {
        for out in &a.output {
            render::write(out, &img, || figures::image(&img, &scales, a.log))?;
        }
        Ok(())
    })
    .map_err(|e| anyhow!(e))?;
    for out in paths {
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}
