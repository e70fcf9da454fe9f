//! Velocity fluctuations about the mean flow (Sect. 3.2, 5): the mean field
//! is the azimuthal average in cells of R and z/H, the fluctuation of a
//! particle is u_i = v_i - <v_i> (i = R, theta, z), and the cell moments give
//! the Reynolds-stress viscosity alpha_RS (Eq. 18) with Re_T (Eq. 19), the
//! fluctuation Mach number Ma_f (Eq. 22) and the anisotropy vector delta
//! (Eq. 23).
//!
//! The cells follow the flaring disc: z is binned in units of the analytic
//! scale height H(R) (Eq. 13), over |z/H| < `zmax_in_h`. Each snapshot is
//! binned twice, in memory: first the mean field of every cell, then the
//! mass-weighted moments of the particles' fluctuations about it: u_i^2,
//! u_R u_theta, |u_i| and the modulus |u| = sqrt(u_R^2 + u_theta^2 + u_z^2)
//! that Eq. 22 averages (which no combination of the variances gives).
//! Several snapshots make a time average on the grid of the first; every
//! value is reported with its standard deviation over time.
//!
//! Departure from the paper: by default the mean field varies linearly in R
//! across a cell ([`MeanFieldKind::Linear`]), where the paper takes the plain
//! cell mean ([`MeanFieldKind::Cell`], `--mean-field cell`). With the plain
//! mean, the Keplerian shear across a cell of width dR, a spread of
//! 0.5 v_K dR/R in v_theta, counts as fluctuation: <|u_theta|> / c_s =
//! (v_K/c_s)(dR/R)/8 for mass spread evenly in R, 0.25 at the paper's
//! H/R = 0.05 with dR = 0.1 at R = 1, more than the paper's midplane
//! Ma_f of 0.1. The linear mean removes it, so Ma_f and delta are then
//! smaller than the paper's Figs. 17-19 would show on the same disc; the
//! cell mean reproduces the paper's definition for a comparison.

use std::fmt;
use std::str::FromStr;

use polars::prelude::{Expr, IntoLazy, col};
use serde::{Deserialize, Serialize};

use super::TimeStat;
use crate::error::{Error, Result};
use crate::global::disc::{Disc, cs_expr};
use crate::global::table::{Diagnostic, Table};
use crate::grid::{self, Axis, Centre, Frame, Particles, RSpec, Weight, Whole};
use crate::meta::{LocallyIsothermal, Meta};
use crate::param::Param;
use crate::snapshot::Snapshot;

/// How the mean velocity of a cell, about which the fluctuations are taken,
/// is made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MeanFieldKind {
    /// The mass-weighted least-squares line ⟨v_i⟩(R) = a_i + b_i (R - ⟨R⟩)
    /// across the cell, so that the shear of the rotation inside a cell is
    /// not counted as turbulence (the default; a departure from the paper).
    #[default]
    Linear,
    /// The paper's plain mass-weighted cell mean <v_i> (Sect. 3.2).
    Cell,
}

impl MeanFieldKind {
    /// `linear` or `cell`, as the flag `--mean-field` takes it.
    pub fn name(self) -> &'static str {
        match self {
            MeanFieldKind::Linear => "linear",
            MeanFieldKind::Cell => "cell",
        }
    }
}

impl fmt::Display for MeanFieldKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for MeanFieldKind {
    type Err = Error;

    /// Parses `linear` or `cell`.
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "linear" => Ok(MeanFieldKind::Linear),
            "cell" => Ok(MeanFieldKind::Cell),
            _ => Err(Error::Diagnostic(format!(
                "unknown mean field `{s}`: expected linear or cell"
            ))),
        }
    }
}

/// Which average of the fluctuations a Mach number of [`mach_fluct`] takes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MachKind {
    /// The mean modulus, Ma_f = <|u|> / c_s and <|u_i|> / c_s (Eq. 22, the
    /// paper's definition).
    #[default]
    Modulus,
    /// The root mean square, sqrt(sum_i sigma_i^2) / c_s and sigma_i / c_s:
    /// sqrt(3 pi / 8) = 1.085 times the modulus for isotropic Gaussian
    /// fluctuations, sqrt(pi / 2) = 1.25 times for purely radial ones.
    Rms,
}

impl MachKind {
    /// `modulus` or `rms`, as the flag `--ma-f` takes it.
    pub fn name(self) -> &'static str {
        match self {
            MachKind::Modulus => "modulus",
            MachKind::Rms => "rms",
        }
    }

    /// The suffix of the quantity and column names: none for the paper's
    /// modulus, `_rms` for the rms.
    pub fn suffix(self) -> &'static str {
        match self {
            MachKind::Modulus => "",
            MachKind::Rms => "_rms",
        }
    }

    /// Ma_f of a cell.
    fn total(self, m: &Moments) -> f64 {
        match self {
            MachKind::Modulus => mach_f_of(m.modulus, m.cs2),
            MachKind::Rms => mach_f_rms_of(m.var, m.cs2),
        }
    }

    /// The Mach number of component `i` of a cell.
    fn component(self, m: &Moments, i: usize) -> f64 {
        match self {
            MachKind::Modulus => m.abs[i] / m.cs2.sqrt(),
            MachKind::Rms => (m.var[i] / m.cs2).sqrt(),
        }
    }
}

impl fmt::Display for MachKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for MachKind {
    type Err = Error;

    /// Parses `modulus` or `rms`.
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "modulus" => Ok(MachKind::Modulus),
            "rms" => Ok(MachKind::Rms),
            _ => Err(Error::Diagnostic(format!(
                "unknown Ma_f average `{s}`: expected modulus or rms"
            ))),
        }
    }
}

/// The R-(z/H) grid of the mean field.
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Radial bins (the range of the first snapshot is kept for the others).
    pub r: RSpec,
    /// Number of z/H bins.
    pub nz: usize,
    /// Half-height of the grid in units of H(R).
    pub zmax_in_h: f64,
    /// Cells with fewer particles are left out (at least 2).
    pub min_n: u64,
    /// Equation of state replacing the snapshot's.
    pub eos: Option<LocallyIsothermal>,
    /// How the mean velocity of a cell is made.
    pub mean_field: MeanFieldKind,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            r: RSpec::over_disc(30, false),
            nz: 12,
            zmax_in_h: 3.0,
            min_n: 10,
            eos: None,
            mean_field: MeanFieldKind::default(),
        }
    }
}

/// Mass-weighted moments of the fluctuations of one cell.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct Moments {
    n: u64,
    mass: f64,
    /// <u_R^2>, <u_theta^2>, <u_z^2>.
    var: [f64; 3],
    /// <|u_R|>, <|u_theta|>, <|u_z|>.
    abs: [f64; 3],
    /// <|u|>, the mean modulus of the fluctuation (Eq. 22).
    modulus: f64,
    /// <u_R u_theta>.
    cov_r_theta: f64,
    /// The standard error of <u_R u_theta> over the cell's particles.
    cov_r_theta_err: f64,
    /// <c_s^2>.
    cs2: f64,
    /// <|v|> / <c_s>: the Mach number of the flow (Eq. 16, 19).
    mach: f64,
    /// The standard error of `mach` over the cell's particles.
    mach_err: f64,
}

/// The mean field of one snapshot: fluctuation moments in R-(z/H) cells,
/// index ir * nz + iz (`None`: too few particles). Made by [`mean_field`];
/// a series is reduced by [`alpha_rs`], [`mach_fluct`] and [`anisotropy`],
/// so that only one snapshot need be in memory at a time.
#[derive(Debug, Serialize, Deserialize)]
pub struct MeanField {
    r: Axis,
    z: Axis,
    /// Analytic H at each radial bin centre (Eq. 13).
    h: Vec<f64>,
    kind: MeanFieldKind,
    cells: Vec<Option<Moments>>,
}

impl MeanField {
    /// The radial axis, to make the other snapshots of a series on the same
    /// grid.
    pub fn radial_axis(&self) -> Axis {
        self.r
    }

    /// How the mean velocity of a cell was made.
    pub fn kind(&self) -> MeanFieldKind {
        self.kind
    }
}

/// The z/H coordinate of a particle, replacing `zc` so the grid's z axis
/// follows the disc.
fn z_over_h(disc: &Disc, eos: LocallyIsothermal) -> Expr {
    (col("zc") / disc.h_expr(eos)).alias("zc")
}

/// The velocity components of a [`grid::frame`].
const V: [&str; 3] = ["vR", "vtheta", "vz"];

/// The mean velocity of a cell as a function of R: <v_i> at the cell's
/// mass-weighted mean radius `r`, and its slope in R (zero for the plain
/// cell mean).
#[derive(Clone, Copy, Debug)]
struct Line {
    v: [f64; 3],
    slope: [f64; 3],
    r: f64,
}

/// The quantities of the first binning, whose cell means give the [`Line`]
/// (the first eight, in the order [`line`] reads them) and the cell's c_s^2
/// and Mach number.
fn mean_quantities() -> [(&'static str, Expr); 11] {
    let v = |k: usize| col(V[k]);
    [
        ("vR", v(0)),
        ("vtheta", v(1)),
        ("vz", v(2)),
        ("R", col("R")),
        ("R2", col("R") * col("R")),
        ("vR_R", v(0) * col("R")),
        ("vtheta_R", v(1) * col("R")),
        ("vz_R", v(2) * col("R")),
        ("cs2", col("cs") * col("cs")),
        ("speed", (v(0) * v(0) + v(1) * v(1) + v(2) * v(2)).sqrt()),
        ("cs", col("cs")),
    ]
}

/// The mean velocity of a cell from the means `m` of [`mean_quantities`].
///
/// The linear mean is the mass-weighted least-squares fit in R:
/// b_i = cov(v_i, R) / var(R). A cell whose spread in R is not resolved in
/// f64 (var(R) below 1e-10 <R>^2, i.e. all particles at one radius to a part
/// in 1e5) keeps the plain mean.
fn line(m: &[f64], kind: MeanFieldKind) -> Line {
    let var_r = m[4] - m[3] * m[3];
    let linear = kind == MeanFieldKind::Linear && var_r > 1e-10 * m[3] * m[3];
    let slope = |k: usize| {
        if linear {
            (m[5 + k] - m[k] * m[3]) / var_r
        } else {
            0.0
        }
    };
    Line {
        v: [m[0], m[1], m[2]],
        slope: [0, 1, 2].map(slope),
        r: m[3],
    }
}

/// The quantities of the second binning, from the fluctuation columns
/// `uR, utheta, uz`, in the order [`mean_field`] reads them.
fn fluct_quantities() -> [(&'static str, Expr); 8] {
    let u = |k: usize| col(["uR", "utheta", "uz"][k]);
    let sq = |k: usize| u(k) * u(k);
    [
        ("uR2", sq(0)),
        ("utheta2", sq(1)),
        ("uz2", sq(2)),
        ("uRutheta", u(0) * u(1)),
        ("abs_uR", sq(0).sqrt()),
        ("abs_utheta", sq(1).sqrt()),
        ("abs_uz", sq(2).sqrt()),
        ("abs_u", (sq(0) + sq(1) + sq(2)).sqrt()),
    ]
}

/// The mean field of `snap` on the grid of `p`, with the radial axis
/// `r_fixed` when given (the first snapshot's, for a time series).
pub fn mean_field(snap: &Snapshot, p: &Params, r_fixed: Option<Axis>) -> Result<MeanField> {
    mean_field_in(&Whole, snap, p, r_fixed)
}

/// [`mean_field`] of the snapshot whose particles `parts` holds, `snap`
/// being this process's part of them: the cell means of the first binning
/// are those of the whole snapshot, so the fluctuations of the second are
/// taken about them on every process.
pub fn mean_field_in(
    parts: &dyn Particles,
    snap: &Snapshot,
    p: &Params,
    r_fixed: Option<Axis>,
) -> Result<MeanField> {
    let origin = parts.origin(snap, p.centre)?;
    let frame = Frame::available(snap, origin, &V)?;
    mean_field_on(parts, &snap.meta, &frame, p, r_fixed)
}

/// [`mean_field_in`] of the particles of `frame` (which gives the centre:
/// `p.centre` is not used), `meta` the snapshot's header: several mean
/// fields of one snapshot share one held [`Frame`] and so compute its
/// cylindrical columns once.
pub fn mean_field_on(
    parts: &dyn Particles,
    meta: &Meta,
    frame: &Frame,
    p: &Params,
    r_fixed: Option<Axis>,
) -> Result<MeanField> {
    let disc = Disc::from_meta(meta, p.eos);
    let eos = disc.require_eos("the fluctuation mean field")?;
    let r = match r_fixed {
        Some(r) => r,
        None => parts.axis(&p.r, &frame.select(&[])?)?,
    };
    let z = Axis::new(-p.zmax_in_h, p.zmax_in_h, p.nz, false)?;
    // c_s before zc becomes z/H: a spherical EOS needs the height. The
    // columns and the cells are computed once here, not again by each
    // query the two binnings make of them (the counts, each slice).
    let lf = frame
        .select(&V)?
        .with_column(cs_expr(eos).alias("cs"))
        .with_column(z_over_h(&disc, eos));
    let lf = grid::with_cells(lf, r, Some(z)).collect()?.lazy();
    let q = mean_quantities();
    let means = parts.bin_held_means(lf.clone(), r, Some(z), &q, &["speed"], Weight::Mass)?;
    let lines: Vec<Option<Line>> = means
        .cells
        .iter()
        .map(|c| c.as_ref().map(|c| line(&c.mean, p.mean_field)))
        .collect();
    let per_cell = |f: &dyn Fn(&Line) -> f64| {
        grid::cell_value(
            lines
                .iter()
                .map(|l| l.as_ref().map_or(f64::NAN, f))
                .collect(),
        )
    };
    let u = |k: usize| {
        (col(V[k])
            - per_cell(&|l| l.v[k])
            - per_cell(&|l| l.slope[k]) * (col("R") - per_cell(&|l| l.r)))
        .alias(["uR", "utheta", "uz"][k])
    };
    let lf = lf
        .select([
            col("m"),
            col("R"),
            col("zc"),
            col(grid::CELL),
            u(0),
            u(1),
            u(2),
        ])
        .collect()?
        .lazy();
    let q = fluct_quantities();
    let fluct = parts.bin_held_means(lf, r, Some(z), &q, &["uRutheta"], Weight::Mass)?;
    let min_n = p.min_n.max(2);
    let cells = means
        .cells
        .iter()
        .zip(&fluct.cells)
        .map(|(m, f)| match (m, f) {
            (Some(m), Some(f)) if m.n >= min_n => Some(Moments {
                n: m.n,
                mass: m.mass,
                var: [f.mean[0], f.mean[1], f.mean[2]],
                abs: [f.mean[4], f.mean[5], f.mean[6]],
                modulus: f.mean[7],
                cov_r_theta: f.mean[3],
                cov_r_theta_err: f.err[3],
                cs2: m.mean[8],
                mach: m.mean[9] / m.mean[10],
                mach_err: m.err[9] / m.mean[10],
            }),
            _ => None,
        })
        .collect();
    let h = (0..r.n)
        .map(|ir| disc.h_analytic(r.centre(ir)).unwrap_or(f64::NAN))
        .collect();
    Ok(MeanField {
        r,
        z,
        h,
        kind: p.mean_field,
        cells,
    })
}

/// The first mean field of a series, or an error for an empty one.
fn first(fields: &[MeanField]) -> Result<&MeanField> {
    fields
        .first()
        .ok_or_else(|| Error::Diagnostic("no snapshot given".into()))
}

/// The Reynolds-stress viscosity of a cell, alpha_RS = (2/3) <u_R u_theta> /
/// c_s^2 (Eq. 18).
pub fn alpha_rs_of(cov_r_theta: f64, cs2: f64) -> f64 {
    2.0 / 3.0 * cov_r_theta / cs2
}

/// The fluctuation Mach number Ma_f = <|u|> / c_s (Eq. 22) of a cell, from
/// the mean modulus of the fluctuations and <c_s^2>.
pub fn mach_f_of(modulus: f64, cs2: f64) -> f64 {
    modulus / cs2.sqrt()
}

/// The rms fluctuation Mach number sqrt(<u_R^2> + <u_theta^2> + <u_z^2>) / c_s
/// of a cell, from its three dispersions ([`MachKind::Rms`]).
pub fn mach_f_rms_of(var: [f64; 3], cs2: f64) -> f64 {
    ((var[0] + var[1] + var[2]) / cs2).sqrt()
}

/// The anisotropy vector delta_i = 2 - (sigma_j^2 + sigma_k^2) / sigma_i^2
/// (Eq. 23) of the dispersions (sigma_R^2, sigma_theta^2, sigma_z^2).
pub fn anisotropy_of(var: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| 2.0 - (var[(i + 1) % 3] + var[(i + 2) % 3]) / var[i])
}

/// One value of a map or profile: the time mean, its standard deviation
/// over the snapshots and the particles of the first.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct MapValue {
    /// Radial cell centre.
    pub R: f64,
    /// Height of the cell centre, code units (z/H times H(R)).
    pub z: f64,
    /// Cell centre in units of H(R).
    pub z_over_H: f64,
    /// Time mean.
    pub value: f64,
    /// Standard deviation over time.
    pub std: f64,
    /// Particles in the cell (first snapshot).
    pub n: u64,
}

/// A profile point (`x` is R or z/H).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ProfilePoint {
    /// R or z/H.
    pub x: f64,
    /// Time mean of the mass-weighted average.
    pub value: f64,
    /// Standard deviation over time.
    pub std: f64,
}

/// A quantity on the grid: R-z map, vertically averaged radial profile and
/// radially averaged vertical profile in z/H.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FieldMaps {
    /// Name of the quantity.
    pub quantity: String,
    /// Cells present in every snapshot.
    pub cells: Vec<MapValue>,
    /// Mass-weighted vertical average at each R.
    pub radial: Vec<ProfilePoint>,
    /// Mass-weighted radial average at each z/H.
    pub vertical: Vec<ProfilePoint>,
    /// Mass-weighted average over the whole grid.
    pub mean: TimeStat,
}

/// The time statistics of the mass-weighted average of `f` over the cells
/// `keys` that every snapshot has (`None`: no such cell).
fn average(grids: &[MeanField], keys: &[usize], f: &dyn Fn(&Moments) -> f64) -> Option<TimeStat> {
    per_snapshot(grids, keys, &|m| (f(m), 0.0))
        .map(|v| TimeStat::of(&v.iter().map(|x| x.0).collect::<Vec<_>>()))
}

/// The mass-weighted mean of `f` over the cells `keys` (those present in
/// every snapshot) of each snapshot, with its standard error, or `None` when
/// no cell is. `f` gives a cell's value and standard error; the cells are
/// independent samples, so the error of the mean is
/// sqrt(sum_k (m_k/M)^2 err_k^2).
fn per_snapshot(
    grids: &[MeanField],
    keys: &[usize],
    f: &dyn Fn(&Moments) -> (f64, f64),
) -> Option<Vec<(f64, f64)>> {
    let keys: Vec<usize> = keys
        .iter()
        .copied()
        .filter(|&k| grids.iter().all(|g| g.cells[k].is_some()))
        .collect();
    if keys.is_empty() {
        return None;
    }
    Some(
        grids
            .iter()
            .map(|g| {
                let (s, e2, w) = keys.iter().filter_map(|&k| g.cells[k]).fold(
                    (0.0, 0.0, 0.0),
                    |(s, e2, w), c| {
                        let (v, e) = f(&c);
                        (s + c.mass * v, e2 + (c.mass * e).powi(2), w + c.mass)
                    },
                );
                (s / w, e2.sqrt() / w)
            })
            .collect(),
    )
}

/// A mass-weighted mean over the cells of a range and over the snapshots,
/// with its uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RangeMean {
    /// Time mean of the mass-weighted average over the cells.
    pub mean: f64,
    /// Standard deviation of the average over time.
    pub std: f64,
    /// Standard error of `mean`: the larger of the particle sampling error
    /// (each cell's standard error over its particles, combined with the
    /// mass weights and over the snapshots as independent samples) and,
    /// for two snapshots or more, the scatter over time std / sqrt(n),
    /// which also holds what the snapshots share.
    pub err: f64,
}

/// The [`RangeMean`] of `f` (a cell's value and its standard error) over
/// the cells `keys` present in every snapshot, `None` when none is.
fn range_mean(
    grids: &[MeanField],
    keys: &[usize],
    f: &dyn Fn(&Moments) -> (f64, f64),
) -> Option<RangeMean> {
    let per = per_snapshot(grids, keys, f)?;
    let n = per.len() as f64;
    let t = TimeStat::of(&per.iter().map(|x| x.0).collect::<Vec<_>>());
    let sampling = per.iter().map(|x| x.1 * x.1).sum::<f64>().sqrt() / n;
    Some(RangeMean {
        mean: t.mean,
        std: t.std,
        err: sampling.max(t.std / n.sqrt()),
    })
}

/// The cells of the first grid whose radius lies in [`MEAN_RANGE`].
fn range_keys(g0: &MeanField) -> Vec<usize> {
    let nz = g0.z.n;
    (0..g0.r.n)
        .filter(|&ir| (MEAN_RANGE.0..=MEAN_RANGE.1).contains(&g0.r.centre(ir)))
        .flat_map(|ir| (0..nz).map(move |iz| ir * nz + iz))
        .collect()
}

/// The cells of radial bin `ir`.
fn column_keys(g0: &MeanField, ir: usize) -> Vec<usize> {
    let nz = g0.z.n;
    (0..nz).map(|iz| ir * nz + iz).collect()
}

/// Time statistics of `f` over the cells of `grids`, and its profiles.
fn field(grids: &[MeanField], name: &str, f: &dyn Fn(&Moments) -> f64) -> Result<FieldMaps> {
    let g0 = first(grids)?;
    let (nr, nz) = (g0.r.n, g0.z.n);
    let present = |k: usize| grids.iter().all(|g| g.cells[k].is_some());
    let cell = |g: &MeanField, k: usize| g.cells[k].expect("present in every snapshot");
    let mut cells = Vec::new();
    for ir in 0..nr {
        for iz in 0..nz {
            let k = ir * nz + iz;
            if !present(k) {
                continue;
            }
            let vals: Vec<f64> = grids.iter().map(|g| f(&cell(g, k))).collect();
            let t = TimeStat::of(&vals);
            let (r, zh) = (g0.r.centre(ir), g0.z.centre(iz));
            cells.push(MapValue {
                R: r,
                z: zh * g0.h[ir],
                z_over_H: zh,
                value: t.mean,
                std: t.std,
                n: cell(g0, k).n,
            });
        }
    }
    if cells.is_empty() {
        return Err(Error::param(
            Param::Cells,
            format!(
                "no R-z cell holds enough particles in every snapshot for {name}: \
                 use fewer cells or a lower minimum of particles per cell"
            ),
        ));
    }
    let average = |keys: &[usize]| average(grids, keys, f);
    let radial = (0..nr)
        .filter_map(|ir| {
            average(&column_keys(g0, ir)).map(|t| ProfilePoint {
                x: g0.r.centre(ir),
                value: t.mean,
                std: t.std,
            })
        })
        .collect();
    let vertical = (0..nz)
        .filter_map(|iz| {
            let keys: Vec<usize> = (0..nr).map(|ir| ir * nz + iz).collect();
            average(&keys).map(|t| ProfilePoint {
                x: g0.z.centre(iz),
                value: t.mean,
                std: t.std,
            })
        })
        .collect();
    let all: Vec<usize> = (0..nr * nz).collect();
    Ok(FieldMaps {
        quantity: name.to_string(),
        cells,
        radial,
        vertical,
        mean: average(&all).expect("at least one cell is present"),
    })
}

/// alpha_RS is taken as consistent with zero, and Re_T (Eq. 19) as
/// undetermined, when |alpha_RS| is below this many standard errors (a
/// two-sided 95 % test).
pub const ZERO_SIGMAS: f64 = 2.0;

/// The turbulent Reynolds number Re_T = Ma / |alpha_RS| (Eq. 19; the paper
/// quotes its size, Re_T ~ 1e4 from Ma ~ 10 and |alpha_RS| ~ 1e-3, for the
/// negative alpha_RS of its viscous runs) with its standard error propagated
/// from those of Ma and alpha_RS, or why it is not determined: an alpha_RS
/// within [`ZERO_SIGMAS`] standard errors of zero would give any Re_T, of
/// either sign, up to infinity.
pub fn re_t_of(ma: RangeMean, alpha: RangeMean) -> std::result::Result<(f64, f64), String> {
    // A NaN error counts as consistent with zero.
    let significant = alpha.mean.abs() > ZERO_SIGMAS * alpha.err;
    if !significant {
        return Err(format!(
            "alpha_RS = {:.2e} ± {:.1e} is consistent with zero (|alpha_RS| < {ZERO_SIGMAS} standard errors), so Re_T = Ma / |alpha_RS| is not determined",
            alpha.mean, alpha.err
        ));
    }
    let re = ma.mean / alpha.mean.abs();
    let err = re * ((ma.err / ma.mean).powi(2) + (alpha.err / alpha.mean).powi(2)).sqrt();
    Ok((re, err))
}

/// Re_T over R in [`MEAN_RANGE`], or why it is not determined.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TurbulentReynolds {
    /// Re_T = ⟨Ma⟩ / |⟨alpha_RS⟩| (Eq. 19).
    pub value: Option<f64>,
    /// Its standard error.
    pub err: Option<f64>,
    /// Why `value` is `None`.
    pub note: Option<String>,
}

/// The Reynolds-stress viscosity alpha_RS(R, z) (Eq. 18) and the turbulent
/// Reynolds number Re_T = Ma / |alpha_RS| (Eq. 19).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlphaRs {
    /// How the mean velocity of a cell was made.
    pub mean_field: MeanFieldKind,
    /// alpha_RS map and profiles.
    pub alpha_rs: FieldMaps,
    /// alpha_RS over R in [`MEAN_RANGE`] (`None`: no cell there).
    pub alpha_rs_range: Option<RangeMean>,
    /// The Mach number of the flow Ma = <|v|> / <c_s> over the same range.
    pub ma_range: Option<RangeMean>,
    /// Re_T(R) from the vertically averaged Ma and alpha_RS, at the radii
    /// where alpha_RS is not consistent with zero; `std` is its standard
    /// error.
    pub re_t: Vec<ProfilePoint>,
    /// Re_T from the means over R in [`MEAN_RANGE`].
    pub re_t_mean: TurbulentReynolds,
}

/// alpha_RS of a cell (Eq. 18) with its standard error.
fn alpha_rs_cell(m: &Moments) -> (f64, f64) {
    (
        alpha_rs_of(m.cov_r_theta, m.cs2),
        alpha_rs_of(m.cov_r_theta_err, m.cs2),
    )
}

/// alpha_RS (Eq. 18) and Re_T (Eq. 19) over the mean fields of a series.
pub fn alpha_rs(grids: &[MeanField]) -> Result<AlphaRs> {
    let alpha = field(grids, "alpha_RS", &|m| alpha_rs_cell(m).0)?;
    let g0 = first(grids)?;
    let mach = |m: &Moments| (m.mach, m.mach_err);
    let re_t = (0..g0.r.n)
        .filter_map(|ir| {
            let keys = column_keys(g0, ir);
            let ma = range_mean(grids, &keys, &mach)?;
            let a = range_mean(grids, &keys, &alpha_rs_cell)?;
            let (value, std) = re_t_of(ma, a).ok()?;
            Some(ProfilePoint {
                x: g0.r.centre(ir),
                value,
                std,
            })
        })
        .collect();
    let keys = range_keys(g0);
    let alpha_rs_range = range_mean(grids, &keys, &alpha_rs_cell);
    let ma_range = range_mean(grids, &keys, &mach);
    let re = match ma_range.zip(alpha_rs_range) {
        Some((ma, a)) => re_t_of(ma, a),
        None => Err(format!(
            "no R-z cell in R = [{}, {}] for Re_T",
            MEAN_RANGE.0, MEAN_RANGE.1
        )),
    };
    let re_t_mean = match re {
        Ok((v, e)) => TurbulentReynolds {
            value: Some(v),
            err: Some(e),
            note: None,
        },
        Err(note) => TurbulentReynolds {
            value: None,
            err: None,
            note: Some(note),
        },
    };
    Ok(AlphaRs {
        mean_field: g0.kind,
        alpha_rs: alpha,
        alpha_rs_range,
        ma_range,
        re_t,
        re_t_mean,
    })
}

/// Ma_f (Eq. 22) and the per-component Mach numbers, as the mean modulus
/// (the paper's) or the rms ([`MachKind`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MachFluct {
    /// How the mean velocity of a cell was made.
    pub mean_field: MeanFieldKind,
    /// Which average of the fluctuations the Mach numbers take.
    pub estimator: MachKind,
    /// Ma_f = <|u|> / c_s (`Ma_f`), or sqrt(sum_i sigma_i^2) / c_s
    /// (`Ma_f_rms`).
    pub ma_f: FieldMaps,
    /// <|u_R|> / c_s (`Ma_R`), or sigma_R / c_s (`Ma_R_rms`).
    pub ma_r: FieldMaps,
    /// The same for u_theta.
    pub ma_theta: FieldMaps,
    /// The same for u_z.
    pub ma_z: FieldMaps,
    /// Mass-weighted mean Ma_f over R in [`MEAN_RANGE`] (Fig. 18), with its
    /// standard deviation over time.
    pub ma_f_mean: TimeStat,
}

/// The radial range over which the paper averages (Figs. 18, 19).
pub const MEAN_RANGE: (f64, f64) = (1.0, 2.5);

/// Fluctuation Mach numbers (Eq. 22) over the mean fields of a series.
pub fn mach_fluct(grids: &[MeanField], kind: MachKind) -> Result<MachFluct> {
    let sfx = kind.suffix();
    let comp =
        |i: usize, name: &str| field(grids, &format!("{name}{sfx}"), &|m| kind.component(m, i));
    let total = |m: &Moments| kind.total(m);
    let ma_f = field(grids, &format!("Ma_f{sfx}"), &total)?;
    let g0 = first(grids)?;
    let ma_f_mean = average(grids, &range_keys(g0), &total).ok_or_else(|| {
        Error::Diagnostic(format!(
            "no R-z cell in R = [{}, {}] for the mean Ma_f",
            MEAN_RANGE.0, MEAN_RANGE.1
        ))
    })?;
    Ok(MachFluct {
        mean_field: g0.kind,
        estimator: kind,
        ma_r: comp(0, "Ma_R")?,
        ma_theta: comp(1, "Ma_theta")?,
        ma_z: comp(2, "Ma_z")?,
        ma_f_mean,
        ma_f,
    })
}

/// The anisotropy vector (Eq. 23) from dispersions averaged vertically,
/// azimuthally and over a radial range.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct Anisotropy {
    /// How the mean velocity of a cell was made.
    pub mean_field: MeanFieldKind,
    /// delta_R.
    pub delta_R: TimeStat,
    /// delta_theta.
    pub delta_theta: TimeStat,
    /// delta_z.
    pub delta_z: TimeStat,
    /// sigma_R (square root of the averaged sigma_R^2).
    pub sigma_R: TimeStat,
    /// sigma_theta.
    pub sigma_theta: TimeStat,
    /// sigma_z.
    pub sigma_z: TimeStat,
}

/// delta (Eq. 23) over the whole grid of the mean fields (set its radial
/// range to the one wanted, the paper's [1, 2.5]), a time average.
pub fn anisotropy(grids: &[MeanField]) -> Result<Anisotropy> {
    let kind = first(grids)?.kind;
    let per: Vec<[f64; 3]> = grids
        .iter()
        .map(|g| {
            let (mut s, mut w) = ([0.0; 3], 0.0);
            for c in g.cells.iter().flatten() {
                for (si, vi) in s.iter_mut().zip(c.var) {
                    *si += c.mass * vi;
                }
                w += c.mass;
            }
            s.map(|v| v / w)
        })
        .collect();
    for (k, v) in per.iter().enumerate() {
        if let Some(a) = (0..3).find(|&a| !(v[a].is_finite() && v[a] > 0.0)) {
            return Err(Error::Diagnostic(format!(
                "snapshot {} of {}: the mass-weighted dispersion of u_{} over the radial range \
                 is {:e}, not positive (a disc without fluctuations, such as initial \
                 conditions?): no anisotropy",
                k + 1,
                per.len(),
                ["R", "theta", "z"][a],
                v[a]
            )));
        }
    }
    let stat = |f: &dyn Fn(&[f64; 3]) -> f64| TimeStat::of(&per.iter().map(f).collect::<Vec<_>>());
    Ok(Anisotropy {
        mean_field: kind,
        delta_R: stat(&|v| anisotropy_of(*v)[0]),
        delta_theta: stat(&|v| anisotropy_of(*v)[1]),
        delta_z: stat(&|v| anisotropy_of(*v)[2]),
        sigma_R: stat(&|v| v[0].sqrt()),
        sigma_theta: stat(&|v| v[1].sqrt()),
        sigma_z: stat(&|v| v[2].sqrt()),
    })
}

impl FieldMaps {
    fn table(&self, value: &str) -> Table {
        let c = &self.cells;
        Table::default()
            .f64("R", c.iter().map(|v| v.R).collect())
            .f64("z", c.iter().map(|v| v.z).collect())
            .f64("z_over_H", c.iter().map(|v| v.z_over_H).collect())
            .f64(value, c.iter().map(|v| v.value).collect())
            .f64(&format!("{value}_std"), c.iter().map(|v| v.std).collect())
            .u64("n", c.iter().map(|v| v.n).collect())
    }
}

impl Diagnostic for AlphaRs {
    fn table(&self) -> Table {
        self.alpha_rs.table("alpha_rs")
    }
}

impl Diagnostic for MachFluct {
    /// Columns `R, z, z_over_H, ma_f, ma_f_std, n, ma_R, ma_theta, ma_z`,
    /// each Mach name ending in `_rms` for [`MachKind::Rms`].
    fn table(&self) -> Table {
        let f = |m: &FieldMaps| m.cells.iter().map(|v| v.value).collect::<Vec<_>>();
        let sfx = self.estimator.suffix();
        self.ma_f
            .table(&format!("ma_f{sfx}"))
            .f64(&format!("ma_R{sfx}"), f(&self.ma_r))
            .f64(&format!("ma_theta{sfx}"), f(&self.ma_theta))
            .f64(&format!("ma_z{sfx}"), f(&self.ma_z))
    }
}

impl Diagnostic for Anisotropy {
    fn table(&self) -> Table {
        let row = |t: TimeStat| vec![t.mean, t.std];
        Table::default()
            .f64("stat_mean_std", vec![0.0, 1.0])
            .f64("delta_R", row(self.delta_R))
            .f64("delta_theta", row(self.delta_theta))
            .f64("delta_z", row(self.delta_z))
            .f64("sigma_R", row(self.sigma_R))
            .f64("sigma_theta", row(self.sigma_theta))
            .f64("sigma_z", row(self.sigma_z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_23_limits() {
        // sigma_R >> sigma_theta = sigma_z: delta -> (2, -inf-like, ...).
        let d = anisotropy_of([100.0, 1.0, 1.0]);
        assert!((d[0] - 1.98).abs() < 1e-12);
        assert!((d[1] - (2.0 - 101.0)).abs() < 1e-12);
        // Isotropic: delta = 0.
        assert_eq!(anisotropy_of([2.0, 2.0, 2.0]), [0.0; 3]);
        assert!((alpha_rs_of(3e-6, 1e-3) - 2e-3).abs() < 1e-18);
        assert!((mach_f_rms_of([1.0, 2.0, 6.0], 4.0) - 1.5).abs() < 1e-15);
        assert!((mach_f_of(0.3, 4.0) - 0.15).abs() < 1e-15);
    }

    fn range(mean: f64, err: f64) -> RangeMean {
        RangeMean {
            mean,
            std: 0.0,
            err,
        }
    }

    #[test]
    fn re_t_takes_the_modulus_and_is_undetermined_near_zero() {
        let ma = range(10.0, 0.1);
        // Eq. 19 with |alpha_RS|: the sign of the stress does not matter.
        for a in [1e-3, -1e-3] {
            let (re, err) = re_t_of(ma, range(a, 1e-4)).unwrap();
            assert!((re - 1e4).abs() < 1e-8);
            // 1e4 sqrt(0.01^2 + 0.1^2).
            assert!((err - 1e4 * 0.0101f64.sqrt()).abs() < 1e-8, "{err}");
        }
        // Within 2 standard errors of zero, on either side, or no error.
        for (a, e) in [(1e-4, 1e-4), (-1.9e-4, 1e-4), (0.0, 0.0), (1e-3, f64::NAN)] {
            let why = re_t_of(ma, range(a, e)).unwrap_err();
            assert!(why.contains("consistent with zero"), "{why}");
        }
        assert!(re_t_of(ma, range(-2.1e-4, 1e-4)).is_ok());
    }
}
