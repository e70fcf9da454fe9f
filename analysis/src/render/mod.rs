//! Images of a snapshot (`discdiag render`): the column density or the
//! line-of-sight mean of any quantity, or an SPH cross-section, face-on,
//! edge-on or from any rotation, on square pixels.
//!
//! - Column (`Mode::Column`): for `rho`, the surface density `Σ(x, y) = Σ_j
//!   m_j F(|x - x_j| / h_j) / h_j²` with `F` the exact line-of-sight
//!   integral of the cubic spline (Eq. 2; [`kernel::column`]); for any other
//!   quantity `A`, its mass-weighted mean along the line of sight, `Σ_j m_j
//!   A_j F_j / Σ_j m_j F_j`.
//! - Slice (`Mode::Slice`) at the plane `z' = z0` of the view: the SPH
//!   interpolant `A(x) = Σ_j (m_j / rho_j) A_j W(|x - x_j|, h_j)`
//!   (unnormalised; for `rho`, `Σ_j m_j W`, which needs no density column),
//!   or normalised by `Σ_j (m_j / rho_j) W` (exact for a constant field).
//!
//! Every pixel holds the average of the field over its area: a particle
//! smaller than a pixel puts its whole weight into the pixels it overlaps
//! ([`deposit`]), so the pixels of a column-density image times the pixel
//! area add up to the mass of the particles inside it.
//!
//! Quantities are the expressions of [`crate::global::profile`] (`vphi` is
//! `vtheta`), evaluated per particle about the centre.

pub mod deposit;
pub mod kernel;
#[cfg(target_arch = "x86_64")]
mod simd;

use std::borrow::Cow;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::str::FromStr;

use polars::prelude::DataType;
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result, shown_to};
use crate::global::disc::Disc;
use crate::global::profile;
use crate::global::table::{Diagnostic, Table};
use crate::grid::{self, Centre};
use crate::io::write_atomic;
use crate::meta::LocallyIsothermal;
use crate::plot::{self, Figure};
use crate::snapshot::Snapshot;
use deposit::{Grid, Kernel, Particles};

/// The direction the disc is seen from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum View {
    /// Down the z axis: the image plane is (x, y).
    Face,
    /// Along the y axis: the image plane is (x, z), z up.
    Edge,
    /// Rotated by these angles in degrees about x, then y, then z (the
    /// image plane is the rotated (x, y), the line of sight the rotated z).
    Rotated([f64; 3]),
}

impl FromStr for View {
    type Err = Error;

    /// Parses `face`, `edge` or `AX,AY,AZ` (degrees).
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "face" => Ok(View::Face),
            "edge" => Ok(View::Edge),
            _ => {
                let bad = || {
                    Error::Diagnostic(format!(
                        "bad view `{s}`: expected face, edge or three angles in degrees AX,AY,AZ"
                    ))
                };
                let v: Vec<f64> = s
                    .split(',')
                    .map(|p| p.trim().parse::<f64>().map_err(|_| bad()))
                    .collect::<Result<_>>()?;
                match v[..] {
                    [a, b, c] if v.iter().all(|x| x.is_finite()) => Ok(View::Rotated([a, b, c])),
                    _ => Err(bad()),
                }
            }
        }
    }
}

impl View {
    /// The rotation taking positions about the centre to image coordinates
    /// (rows: image x, image y, line of sight).
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        let [a, b, c] = match self {
            View::Face => [0.0; 3],
            View::Edge => [-90.0, 0.0, 0.0],
            View::Rotated(r) => *r,
        }
        .map(f64::to_radians);
        let rx = [
            [1.0, 0.0, 0.0],
            [0.0, a.cos(), -a.sin()],
            [0.0, a.sin(), a.cos()],
        ];
        let ry = [
            [b.cos(), 0.0, b.sin()],
            [0.0, 1.0, 0.0],
            [-b.sin(), 0.0, b.cos()],
        ];
        let rz = [
            [c.cos(), -c.sin(), 0.0],
            [c.sin(), c.cos(), 0.0],
            [0.0, 0.0, 1.0],
        ];
        let mul = |p: [[f64; 3]; 3], q: [[f64; 3]; 3]| {
            std::array::from_fn(|i| {
                std::array::from_fn(|j| (0..3).map(|k| p[i][k] * q[k][j]).sum())
            })
        };
        let m: [[f64; 3]; 3] = mul(rz, mul(ry, rx));
        // The edge-on rotation is exact: no 1e-17 residue of cos(90°).
        m.map(|r| r.map(|v| if v.abs() < 1e-15 { 0.0 } else { v }))
    }

    /// Names of the image axes.
    pub fn axes(&self) -> (&'static str, &'static str) {
        match self {
            View::Face => ("x", "y"),
            View::Edge => ("x", "z"),
            View::Rotated(_) => ("x′", "y′"),
        }
    }

    /// A short description for titles.
    pub fn describe(&self) -> String {
        match self {
            View::Face => "face-on".into(),
            View::Edge => "edge-on".into(),
            View::Rotated([a, b, c]) => format!("rotated {a}°, {b}°, {c}°"),
        }
    }
}

/// What the pixels hold.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Mode {
    /// Integrated along the line of sight: the column density for `rho`,
    /// the mass-weighted line-of-sight mean for any other quantity.
    Column,
    /// The SPH interpolant at the plane `z' = z` of the view.
    Slice {
        /// Depth of the plane about the centre, code units.
        z: f64,
        /// Divided by the interpolated unity `Σ (m/rho) W`.
        normalised: bool,
    },
}

/// The most pixels an image may have (8192 x 8192): the per-thread images
/// of a larger one would need gigabytes.
pub const MAX_PIXELS: usize = 1 << 26;

/// Parameters of [`render`].
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the image (and of the cylindrical quantities).
    pub centre: Centre,
    /// The quantity: `rho` or an expression of [`crate::global::profile`].
    pub quantity: String,
    /// Direction of view.
    pub view: View,
    /// Column or slice.
    pub mode: Mode,
    /// Pixels along the longer side of the image.
    pub pixels: usize,
    /// Image extent `[x0, x1, y0, y1]` about the centre in image
    /// coordinates, code units (`None`: every particle's kernel support,
    /// square when face-on).
    /// The shorter side is widened about its middle to whole square pixels.
    pub extent: Option<[f64; 4]>,
    /// Equation of state replacing the snapshot's (for `cs`, `H`).
    pub eos: Option<LocallyIsothermal>,
}

impl Params {
    /// The columns a render reads besides `x y z m h`: none for the column
    /// or plain slice of `rho`, `rho` for the `m/rho` weights of a
    /// normalised one, and `None` (all the file holds) for an expression,
    /// which may read any column.
    pub fn columns(&self) -> Option<Vec<String>> {
        match (is_rho(&self.quantity), self.mode) {
            (
                true,
                Mode::Column
                | Mode::Slice {
                    normalised: false, ..
                },
            ) => Some(vec![]),
            (true, Mode::Slice { .. }) => Some(vec!["rho".to_string()]),
            (false, _) => None,
        }
    }
}

/// The depth of a slice, `z=Z` or `Z`.
pub fn parse_slice(s: &str) -> Result<f64> {
    let v = s.strip_prefix("z=").unwrap_or(s);
    v.trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| Error::Diagnostic(format!("bad slice `{s}`: expected z=Z or Z (a number)")))
}

/// The extent `[x0, x1, y0, y1]` of one, two or four numbers: `W` for
/// `[-W, W]²`, `A, B` for `[-A, A] x [-B, B]`, or the four edges.
pub fn extent(v: &[f64]) -> Result<[f64; 4]> {
    match *v {
        [w] => Ok([-w, w, -w, w]),
        [a, b] => Ok([-a, a, -b, b]),
        [x0, x1, y0, y1] => Ok([x0, x1, y0, y1]),
        _ => Err(Error::Diagnostic(format!(
            "extent: expected 1, 2 or 4 numbers, got {}",
            v.len()
        ))),
    }
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            quantity: "rho".into(),
            view: View::Face,
            mode: Mode::Column,
            pixels: 512,
            extent: None,
            eos: None,
        }
    }
}

/// An image: `ny` rows of `nx` pixel values, row 0 at the bottom (`y0`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Image {
    /// The quantity as given.
    pub quantity: String,
    /// Direction of view.
    pub view: View,
    /// Column or slice.
    pub mode: Mode,
    /// Snapshot time, code units.
    pub time: f64,
    /// Left and bottom edges about the centre, code units.
    pub x0: f64,
    /// Bottom edge.
    pub y0: f64,
    /// Pixel side, code units.
    pub dx: f64,
    /// Pixels along x.
    pub nx: usize,
    /// Pixels along y.
    pub ny: usize,
    /// Pixel averages, row-major from the bottom row; NaN where a mean or
    /// a normalised slice has no particle.
    pub values: Vec<f64>,
}

impl Image {
    /// `[x0, x1, y0, y1]`.
    pub fn extent(&self) -> [f64; 4] {
        [
            self.x0,
            self.x0 + self.nx as f64 * self.dx,
            self.y0,
            self.y0 + self.ny as f64 * self.dx,
        ]
    }

    /// The column density images (`rho`, column): `Σ pixels × area`, the
    /// mass in the image.
    pub fn mass(&self) -> f64 {
        self.values.iter().sum::<f64>() * self.dx * self.dx
    }

    /// Whether the pixels are the surface density (the column of `rho`).
    pub fn is_sigma(&self) -> bool {
        self.mode == Mode::Column && is_rho(&self.quantity)
    }
}

fn is_rho(q: &str) -> bool {
    q.trim() == "rho"
}

/// The grid of square pixels over `ext` (about the centre), `pixels` along
/// its longer side, the shorter one widened about its middle.
fn grid_of(ext: [f64; 4], pixels: usize) -> Result<Grid> {
    let [x0, x1, y0, y1] = ext;
    if !(ext.iter().all(|v| v.is_finite()) && x1 > x0 && y1 > y0) {
        return Err(Error::Diagnostic(format!(
            "bad extent {x0},{x1},{y0},{y1}: expected x0 < x1 and y0 < y1, finite"
        )));
    }
    if pixels == 0 {
        return Err(Error::Diagnostic(
            "the pixel count must be at least 1".into(),
        ));
    }
    let (w, h) = (x1 - x0, y1 - y0);
    let dx = w.max(h) / pixels as f64;
    let count = |len: f64| ((len / dx - 1e-9).ceil().max(1.0)) as usize;
    let (nx, ny) = (count(w), count(h));
    if nx.saturating_mul(ny) > MAX_PIXELS {
        return Err(Error::Diagnostic(format!(
            "{nx} x {ny} pixels: at most {MAX_PIXELS} allowed"
        )));
    }
    Ok(Grid {
        x0: 0.5 * (x0 + x1) - 0.5 * nx as f64 * dx,
        y0: 0.5 * (y0 + y1) - 0.5 * ny as f64 * dx,
        dx,
        nx,
        ny,
    })
}

/// Positions in image coordinates about the centre `c`: borrowed when the
/// view is face-on (the grid is shifted instead), rotated copies otherwise.
type Projected<'a> = [Cow<'a, [f64]>; 3];

fn project<'a>(snap: &'a Snapshot, view: View, c: [f64; 3]) -> Result<(Projected<'a>, [f64; 3])> {
    let (x, y, z) = (snap.f64s("x")?, snap.f64s("y")?, snap.f64s("z")?);
    if view == View::Face {
        return Ok(([x.into(), y.into(), z.into()], c));
    }
    let m = view.matrix();
    let rows: Vec<Vec<f64>> = m
        .par_iter()
        .map(|r| {
            x.iter()
                .zip(y)
                .zip(z)
                .map(|((&x, &y), &z)| r[0] * (x - c[0]) + r[1] * (y - c[1]) + r[2] * (z - c[2]))
                .collect()
        })
        .collect();
    let mut it = rows.into_iter().map(Cow::Owned);
    let p = [
        it.next().unwrap_or_default(),
        it.next().unwrap_or_default(),
        it.next().unwrap_or_default(),
    ];
    Ok((p, [0.0; 3]))
}

/// The quantity per particle (about the centre), checked finite.
fn quantity(snap: &Snapshot, p: &Params, origin: grid::Origin) -> Result<Vec<f64>> {
    let disc = Disc::from_meta(&snap.meta, p.eos);
    let q = profile::parse(&p.quantity, &disc)?;
    let df = grid::frame(snap, origin, &q.needs)?
        .select([q.expr.cast(DataType::Float64).alias("q")])
        .collect()?;
    let v: Vec<f64> = df
        .column("q")?
        .f64()?
        .iter()
        .map(|v| v.unwrap_or(f64::NAN))
        .collect();
    if let Some(i) = v.iter().position(|v| !v.is_finite()) {
        return Err(Error::Diagnostic(format!(
            "`{}` is not finite at particle {i}: check the expression (division by zero, log of a negative number?)",
            p.quantity
        )));
    }
    Ok(v)
}

/// Checks that the image can show the particles: some particle's kernel
/// (radius 2h) reaches the grid and, for a slice, the plane `z' = plane`
/// (else the image is empty: a slice above the disc or an extent beside
/// it, one error instead of a blank picture); and that at the grid's edges
/// f64 still places a particle to a thousandth of the mean h (an extent
/// of 1e15 about a disc of h = 0.05 moves the particles between pixels and
/// loses mass). `shift` is the centre in image coordinates, for the
/// messages.
fn reached(
    grid: &Grid,
    [x, y, z]: [&[f64]; 3],
    h: &[f64],
    plane: Option<f64>,
    shift: [f64; 3],
) -> Result<()> {
    let (x1, y1) = (
        grid.x0 + grid.nx as f64 * grid.dx,
        grid.y0 + grid.ny as f64 * grid.dx,
    );
    let far = [grid.x0, x1, grid.y0, y1]
        .map(f64::abs)
        .into_iter()
        .fold(0.0, f64::max);
    let mean = h.par_iter().sum::<f64>() / h.len() as f64;
    let resolution = far * f64::EPSILON;
    if resolution > 1e-3 * mean {
        return Err(Error::Diagnostic(format!(
            "the extent reaches {} from the origin, where f64 places a particle only to {}: \
             coarser than a thousandth of the particles' mean h ({}); give a smaller extent",
            shown_to(far, 4),
            shown_to(resolution, 2),
            shown_to(mean, 4)
        )));
    }
    let gap = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
    let hit = (0..h.len()).into_par_iter().any(|i| {
        let r = 2.0 * h[i];
        gap(x[i], grid.x0, x1) < r
            && gap(y[i], grid.y0, y1) < r
            && plane.is_none_or(|p| (z[i] - p).abs() < r)
    });
    if hit {
        return Ok(());
    }
    let s = |v: f64| shown_to(v, 4);
    let extent = format!(
        "x {} .. {}, y {} .. {}",
        s(grid.x0 - shift[0]),
        s(x1 - shift[0]),
        s(grid.y0 - shift[1]),
        s(y1 - shift[1])
    );
    Err(Error::Diagnostic(match plane {
        Some(p) => {
            let (lo, hi) = (0..h.len())
                .into_par_iter()
                .map(|i| (z[i] - 2.0 * h[i], z[i] + 2.0 * h[i]))
                .reduce(
                    || (f64::INFINITY, f64::NEG_INFINITY),
                    |a, b| (a.0.min(b.0), a.1.max(b.1)),
                );
            format!(
                "no particle's kernel reaches the slice z' = {} within {extent}: \
                 the kernels span z' = {} .. {}",
                s(p - shift[2]),
                s(lo - shift[2]),
                s(hi - shift[2])
            )
        }
        None => format!("no particle's kernel reaches the extent {extent}"),
    }))
}

/// The image of `params.quantity` (see the module docs).
pub fn render(snap: &Snapshot, params: &Params) -> Result<Image> {
    if snap.is_empty() {
        return Err(Error::Diagnostic("the snapshot holds no particles".into()));
    }
    let origin = params.centre.resolve(snap)?;
    let ([px, py, pz], shift) = project(snap, params.view, origin.pos)?;
    let h = snap.f64s("h")?;
    let m = snap.f64s("m")?;
    let ext = match params.extent {
        Some(e) => e,
        None => {
            let reach = |v: &[f64], c: f64| {
                v.par_iter()
                    .zip(h)
                    .map(|(&v, &h)| (v - c).abs() + 2.0 * h)
                    .reduce(|| 0.0, f64::max)
            };
            let (a, b) = (reach(&px, shift[0]), reach(&py, shift[1]));
            // A disc seen face-on gets a square image.
            let (a, b) = if params.view == View::Face {
                (a.max(b), a.max(b))
            } else {
                (a, b)
            };
            [-a, a, -b, b]
        }
    };
    let mut grid = grid_of(ext, params.pixels)?;
    grid.x0 += shift[0];
    grid.y0 += shift[1];
    let plane = match params.mode {
        Mode::Slice { z, .. } => Some(z + shift[2]),
        Mode::Column => None,
    };
    reached(&grid, [&px, &py, &pz], h, plane, shift)?;
    let rho = || {
        snap.f64s("rho").map_err(|_| {
            Error::Diagnostic(format!(
                "a slice of `{}` weights particles by m/rho: the snapshot has no column `rho`",
                params.quantity
            ))
        })
    };
    let volume = |rho: &[f64]| -> Vec<f64> { m.par_iter().zip(rho).map(|(m, r)| m / r).collect() };
    let times =
        |a: &[f64], b: &[f64]| -> Vec<f64> { a.par_iter().zip(b).map(|(a, b)| a * b).collect() };
    // The kernel, the weights of the image and those of its normaliser.
    type Weights<'a> = (Kernel, Cow<'a, [f64]>, Option<Cow<'a, [f64]>>);
    let (kernel, num, den): Weights = match params.mode {
        Mode::Column if is_rho(&params.quantity) => (Kernel::Column, m.into(), None),
        Mode::Column => {
            let a = quantity(snap, params, origin)?;
            (Kernel::Column, times(m, &a).into(), Some(m.into()))
        }
        Mode::Slice { z, normalised } => {
            let k = Kernel::Slice(z + shift[2]);
            match (is_rho(&params.quantity), normalised) {
                (true, false) => (k, m.into(), None),
                (true, true) => (k, m.into(), Some(volume(rho()?).into())),
                (false, n) => {
                    let a = quantity(snap, params, origin)?;
                    let vol = volume(rho()?);
                    let num = times(&vol, &a);
                    (k, num.into(), n.then_some(vol.into()))
                }
            }
        }
    };
    let values = match den {
        None => deposit::deposit(
            &grid,
            &Particles {
                x: &px,
                y: &py,
                z: &pz,
                h,
                w: [&num],
            },
            kernel,
        ),
        Some(den) => deposit::deposit(
            &grid,
            &Particles {
                x: &px,
                y: &py,
                z: &pz,
                h,
                w: [&num, &den],
            },
            kernel,
        )
        .par_chunks_exact(2)
        .map(|p| if p[1] > 0.0 { p[0] / p[1] } else { f64::NAN })
        .collect(),
    };
    Ok(Image {
        quantity: params.quantity.clone(),
        view: params.view,
        mode: params.mode,
        time: snap.meta.time,
        x0: grid.x0 - shift[0],
        y0: grid.y0 - shift[1],
        dx: grid.dx,
        nx: grid.nx,
        ny: grid.ny,
        values,
    })
}

impl Diagnostic for Image {
    /// One row per pixel with a finite value: its centre and value.
    fn table(&self) -> Table {
        let (mut x, mut y, mut v) = (Vec::new(), Vec::new(), Vec::new());
        for (k, &val) in self.values.iter().enumerate() {
            if val.is_finite() {
                let (i, j) = (k % self.nx, k / self.nx);
                x.push(self.x0 + (i as f64 + 0.5) * self.dx);
                y.push(self.y0 + (j as f64 + 0.5) * self.dx);
                v.push(val);
            }
        }
        let (ax, ay) = self.view.axes();
        Table::default()
            .f64(ax.trim_end_matches('′'), x)
            .f64(ay.trim_end_matches('′'), y)
            .f64("value", v)
    }
}

/// Writes the image as a NumPy `.npy` file: float64, shape `(ny, nx)`, row
/// 0 at the bottom of the image (`imshow(a, origin="lower")`).
pub fn write_npy(path: &Path, img: &Image) -> Result<()> {
    let dict = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}), }}",
        img.ny, img.nx
    );
    // Magic (6) + version (2) + header length (2) + dict, padded with
    // spaces and ended by a newline to a multiple of 64 bytes.
    let unpadded = 10 + dict.len() + 1;
    let header = format!(
        "{dict}{}\n",
        " ".repeat(unpadded.next_multiple_of(64) - unpadded)
    );
    write_atomic(path, |tmp| {
        let io = |source| Error::Io {
            path: tmp.to_path_buf(),
            source,
        };
        let mut f = BufWriter::new(File::create(tmp).map_err(io)?);
        f.write_all(b"\x93NUMPY\x01\x00").map_err(io)?;
        f.write_all(&(header.len() as u16).to_le_bytes())
            .map_err(io)?;
        f.write_all(header.as_bytes()).map_err(io)?;
        for v in &img.values {
            f.write_all(&v.to_le_bytes()).map_err(io)?;
        }
        f.flush().map_err(io)
    })
}

/// What [`write`] makes of an output path, by its extension.
enum Output {
    /// `.png` or `.svg`: the figure.
    Figure,
    /// `.npy`: the array.
    Npy,
    /// `.csv`, `.parquet` or `.json`: one row per pixel.
    Table,
}

impl Output {
    /// The output `path` names, or the error that it names none.
    fn of(path: &Path) -> Result<Self> {
        match crate::io::extension(path).as_deref() {
            Some("png" | "svg") => Ok(Output::Figure),
            Some("npy") => Ok(Output::Npy),
            Some("csv" | "parquet" | "json") => Ok(Output::Table),
            _ => Err(Error::OutputName {
                path: path.to_path_buf(),
                what: "output",
                known: ".png, .svg, .npy, .csv, .parquet or .json",
            }),
        }
    }
}

/// Checks that [`write`] can tell the format of `path` from its extension,
/// so that a command can refuse a bad output before it renders or writes
/// anything.
pub fn check_output(path: &Path) -> Result<()> {
    Output::of(path).map(|_| ())
}

/// Writes the image to `path` in the format its extension names: `.png` or
/// `.svg` (the figure `fig` makes), `.npy` (the array), `.csv`, `.parquet`
/// or `.json` (one row per pixel, see [`Diagnostic::table`]).
pub fn write(path: &Path, img: &Image, fig: impl FnOnce() -> Figure) -> Result<()> {
    match Output::of(path)? {
        Output::Figure => plot::save(path, &fig()),
        Output::Npy => write_npy(path, img),
        Output::Table => crate::global::write(path, img),
    }
}
