//! Velocity fluctuations about the mean flow (Sect. 3.2, 5): the mean field
//! is the azimuthal average in cells of R and z/H, the fluctuation of a
//! particle is u_i = v_i - <v_i> (i = R, theta, z), and the cell moments give
//! the Reynolds-stress viscosity alpha_RS (Eq. 18) with Re_T (Eq. 19), the
//! fluctuation Mach number Ma_f (Eq. 22) and the anisotropy vector delta
//! (Eq. 23).
//!
//! The cells follow the flaring disc: z is binned in units of the analytic
//! scale height H(R) (Eq. 13), over |z/H| < `zmax_in_h`. Within a cell the
//! mass-weighted moments are <u_i u_j> = <v_i v_j> - <v_i><v_j>. Several
//! snapshots make a time average on the grid of the first; every value is
//! reported with its standard deviation over time.

use polars::prelude::{Expr, col};
use serde::Serialize;

use super::TimeStat;
use crate::error::{Error, Result};
use crate::global::disc::{Disc, cs_expr};
use crate::global::table::{Diagnostic, Table};
use crate::grid::{self, Axis, Centre, RSpec, Weight};
use crate::meta::Eos;
use crate::snapshot::Snapshot;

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
    pub eos: Option<Eos>,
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
        }
    }
}

/// Mass-weighted velocity moments of one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Moments {
    n: u64,
    mass: f64,
    /// <u_R^2>, <u_theta^2>, <u_z^2>.
    var: [f64; 3],
    /// <u_R u_theta>.
    cov_r_theta: f64,
    /// <c_s^2>.
    cs2: f64,
    /// <|v|> / <c_s>: the Mach number of the flow (Eq. 16, 19).
    mach: f64,
}

/// The mean field of one snapshot: velocity moments in R-(z/H) cells, index
/// ir * nz + iz (`None`: too few particles). Made by [`mean_field`]; a series
/// is reduced by [`alpha_rs`], [`mach_fluct`] and [`anisotropy`], so that
/// only one snapshot need be in memory at a time.
#[derive(Debug)]
pub struct MeanField {
    r: Axis,
    z: Axis,
    /// Analytic H at each radial bin centre (Eq. 13).
    h: Vec<f64>,
    cells: Vec<Option<Moments>>,
}

impl MeanField {
    /// The radial axis, to make the other snapshots of a series on the same
    /// grid.
    pub fn radial_axis(&self) -> Axis {
        self.r
    }
}

/// The z/H coordinate of a particle, replacing `zc` so the grid's z axis
/// follows the disc.
fn z_over_h(disc: &Disc, eos: Eos) -> Expr {
    (col("zc") / disc.h_expr(eos)).alias("zc")
}

/// The mean field of `snap` on the grid of `p`, with the radial axis
/// `r_fixed` when given (the first snapshot's, for a time series).
pub fn mean_field(snap: &Snapshot, p: &Params, r_fixed: Option<Axis>) -> Result<MeanField> {
    let origin = p.centre.resolve(snap)?;
    let disc = Disc::from_meta(&snap.meta, p.eos);
    let eos = disc.require_eos("the fluctuation diagnostics")?;
    let lf = grid::frame(snap, origin, &["vR", "vtheta", "vz"])?;
    let lf = lf.with_column(z_over_h(&disc, eos));
    let r = match r_fixed {
        Some(r) => r,
        None => p.r.axis(&lf)?,
    };
    let z = Axis::new(-p.zmax_in_h, p.zmax_in_h, p.nz, false)?;
    let v = |c: &str| col(c);
    let speed = (v("vR") * v("vR") + v("vtheta") * v("vtheta") + v("vz") * v("vz")).sqrt();
    let cs = cs_expr(eos);
    let q: [(&str, Expr); 15] = [
        ("vR", v("vR")),
        ("vtheta", v("vtheta")),
        ("vz", v("vz")),
        ("vR2", v("vR") * v("vR")),
        ("vtheta2", v("vtheta") * v("vtheta")),
        ("vz2", v("vz") * v("vz")),
        ("vRvtheta", v("vR") * v("vtheta")),
        ("cs2", cs.clone() * cs.clone()),
        ("speed", speed),
        ("cs", cs),
        ("R", v("R")),
        ("R2", v("R") * v("R")),
        ("vR_R", v("vR") * v("R")),
        ("vtheta_R", v("vtheta") * v("R")),
        ("vz_R", v("vz") * v("R")),
    ];
    let b = grid::bin(lf, r, Some(z), &q, Weight::Mass)?;
    let min_n = p.min_n.max(2);
    let cells = b
        .cells
        .iter()
        .map(|c| {
            c.as_ref()
                .filter(|c| c.n >= min_n)
                .map(|c| cell_moments(c.n, c.mass, &c.mean))
        })
        .collect();
    let h = (0..r.n)
        .map(|ir| disc.h_analytic(r.centre(ir)).unwrap_or(f64::NAN))
        .collect();
    Ok(MeanField { r, z, h, cells })
}

/// The moments of a cell from the mass-weighted means of the quantities of
/// [`mean_field`], in their order.
///
/// The mean field is taken to vary linearly with R across the cell, so that
/// the shear of the rotation inside a cell (v_K changes by about
/// 0.5 v_K dR/R across it, easily more than the fluctuations) is not counted
/// as turbulence: the moments are partial (co)variances given R,
/// <u_i u_j> = cov(v_i, v_j) - cov(v_i, R) cov(v_j, R) / var(R).
fn cell_moments(n: u64, mass: f64, m: &[f64]) -> Moments {
    let var_r = m[11] - m[10] * m[10];
    let cov_vr = |k: usize| m[12 + k] - m[k] * m[10];
    let trend = |i: usize, j: usize| {
        if var_r > 0.0 {
            cov_vr(i) * cov_vr(j) / var_r
        } else {
            0.0
        }
    };
    let var = |k: usize| (m[3 + k] - m[k] * m[k] - trend(k, k)).max(0.0);
    Moments {
        n,
        mass,
        var: [var(0), var(1), var(2)],
        cov_r_theta: m[6] - m[0] * m[1] - trend(0, 1),
        cs2: m[7],
        mach: m[8] / m[9],
    }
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

/// The fluctuation Mach number Ma_f = |u| / c_s (Eq. 22), with |u|^2 the sum
/// of the three dispersions.
pub fn mach_f_of(var: [f64; 3], cs2: f64) -> f64 {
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
    per_snapshot(grids, keys, f).map(|v| TimeStat::of(&v))
}

/// The mass-weighted mean of `f` over the cells `keys` (those present in
/// every snapshot) of each snapshot, or `None` when no cell is.
fn per_snapshot(
    grids: &[MeanField],
    keys: &[usize],
    f: &dyn Fn(&Moments) -> f64,
) -> Option<Vec<f64>> {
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
                let (s, w) = keys
                    .iter()
                    .filter_map(|&k| g.cells[k])
                    .fold((0.0, 0.0), |(s, w), c| (s + c.mass * f(&c), w + c.mass));
                s / w
            })
            .collect(),
    )
}

/// The cells of the first grid whose radius lies in [`MEAN_RANGE`].
fn range_keys(g0: &MeanField) -> Vec<usize> {
    let nz = g0.z.n;
    (0..g0.r.n)
        .filter(|&ir| (MEAN_RANGE.0..=MEAN_RANGE.1).contains(&g0.r.centre(ir)))
        .flat_map(|ir| (0..nz).map(move |iz| ir * nz + iz))
        .collect()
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
        return Err(Error::Diagnostic(format!(
            "no R-z cell holds enough particles in every snapshot for {name}: use fewer bins or a lower --min-n"
        )));
    }
    let average = |keys: &[usize]| average(grids, keys, f);
    let radial = (0..nr)
        .filter_map(|ir| {
            let keys: Vec<usize> = (0..nz).map(|iz| ir * nz + iz).collect();
            average(&keys).map(|t| ProfilePoint {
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

/// The Reynolds-stress viscosity alpha_RS(R, z) (Eq. 18) and the turbulent
/// Reynolds number Re_T = Ma / alpha_RS (Eq. 19) of the radial profile.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AlphaRs {
    /// alpha_RS map and profiles.
    pub alpha_rs: FieldMaps,
    /// Re_T(R) from the vertically averaged Ma and alpha_RS.
    pub re_t: Vec<ProfilePoint>,
    /// Re_T = <Ma> / <alpha_RS> over R in [`MEAN_RANGE`] (mass-weighted
    /// means of each snapshot, then over time), or `None` when no cell is
    /// in the range.
    pub re_t_mean: Option<TimeStat>,
}

/// alpha_RS (Eq. 18) and Re_T (Eq. 19) over the mean fields of a series.
pub fn alpha_rs(grids: &[MeanField]) -> Result<AlphaRs> {
    let alpha = field(grids, "alpha_RS", &|m| alpha_rs_of(m.cov_r_theta, m.cs2))?;
    let mach = field(grids, "Ma", &|m| m.mach)?;
    let re_t = alpha
        .radial
        .iter()
        .zip(&mach.radial)
        .map(|(a, ma)| ProfilePoint {
            x: a.x,
            value: ma.value / a.value,
            std: (ma.value / a.value).abs()
                * ((ma.std / ma.value).powi(2) + (a.std / a.value).powi(2)).sqrt(),
        })
        .collect();
    let keys = range_keys(first(grids)?);
    let re_t_mean = per_snapshot(grids, &keys, &|m| m.mach)
        .zip(per_snapshot(grids, &keys, &|m| {
            alpha_rs_of(m.cov_r_theta, m.cs2)
        }))
        .map(|(ma, a)| TimeStat::of(&ma.iter().zip(&a).map(|(m, a)| m / a).collect::<Vec<_>>()));
    Ok(AlphaRs {
        alpha_rs: alpha,
        re_t,
        re_t_mean,
    })
}

/// Ma_f (Eq. 22) and the per-component Mach numbers sigma_i / c_s.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MachFluct {
    /// Ma_f = |u| / c_s.
    pub ma_f: FieldMaps,
    /// sigma_R / c_s.
    pub ma_r: FieldMaps,
    /// sigma_theta / c_s.
    pub ma_theta: FieldMaps,
    /// sigma_z / c_s.
    pub ma_z: FieldMaps,
    /// Mass-weighted mean Ma_f over R in [`MEAN_RANGE`] (Fig. 18), with its
    /// standard deviation over time.
    pub ma_f_mean: TimeStat,
}

/// The radial range over which the paper averages (Figs. 18, 19).
pub const MEAN_RANGE: (f64, f64) = (1.0, 2.5);

/// Fluctuation Mach numbers (Eq. 22) over the mean fields of a series.
pub fn mach_fluct(grids: &[MeanField]) -> Result<MachFluct> {
    let comp = |i: usize, name: &str| field(grids, name, &|m| (m.var[i] / m.cs2).sqrt());
    let ma_f = field(grids, "Ma_f", &|m| mach_f_of(m.var, m.cs2))?;
    let keys = range_keys(first(grids)?);
    let ma_f_mean = average(grids, &keys, &|m| mach_f_of(m.var, m.cs2)).ok_or_else(|| {
        Error::Diagnostic(format!(
            "no R-z cell in R = [{}, {}] for the mean Ma_f",
            MEAN_RANGE.0, MEAN_RANGE.1
        ))
    })?;
    Ok(MachFluct {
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
    first(grids)?;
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
    if per
        .iter()
        .any(|v| v.iter().any(|x| !(x.is_finite() && *x > 0.0)))
    {
        return Err(Error::Diagnostic(
            "the velocity dispersions are not all positive in the radial range: no anisotropy"
                .into(),
        ));
    }
    let stat = |f: &dyn Fn(&[f64; 3]) -> f64| TimeStat::of(&per.iter().map(f).collect::<Vec<_>>());
    Ok(Anisotropy {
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
    fn table(&self) -> Table {
        let f = |m: &FieldMaps| m.cells.iter().map(|v| v.value).collect::<Vec<_>>();
        self.ma_f
            .table("ma_f")
            .f64("ma_R", f(&self.ma_r))
            .f64("ma_theta", f(&self.ma_theta))
            .f64("ma_z", f(&self.ma_z))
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
        assert!((mach_f_of([1.0, 2.0, 6.0], 4.0) - 1.5).abs() < 1e-15);
    }
}
