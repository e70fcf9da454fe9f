//! The azimuthally averaged radial velocity <v_R>_theta(R, z) in the
//! meridian plane (Sect. 3.1 (ii a), Fig. 3).

use polars::prelude::{LazyFrame, col};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::global::disc::Disc;
use crate::global::frame_in;
use crate::global::table::{Diagnostic, Table};
use crate::grid::{Axis, Centre, Frame, Particles, RSpec, Weight, Whole};
use crate::meta::{LocallyIsothermal, Meta};
use crate::param::Param;
use crate::snapshot::Snapshot;

/// Parameters of [`vr_map`].
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Radial bins.
    pub r: RSpec,
    /// Number of z bins.
    pub nz: usize,
    /// Half-height of the map, code units (`None`: `zmax_in_h` H at the
    /// outer edge).
    pub zmax: Option<f64>,
    /// Half-height of the map in units of H(R_max): the analytic H when the
    /// EOS is known, else the rms height of the particles in the map.
    pub zmax_in_h: f64,
    /// Cells with fewer particles are left out of the table (and counted).
    pub min_n: u64,
    /// Equation of state replacing the snapshot's.
    pub eos: Option<LocallyIsothermal>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            r: RSpec::over_disc(40, false),
            nz: 30,
            zmax: None,
            zmax_in_h: 3.0,
            min_n: 2,
            eos: None,
        }
    }
}

/// One cell of the map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct VrCell {
    /// Radial bin centre.
    pub R: f64,
    /// Vertical bin centre.
    pub z: f64,
    /// Mass-weighted mean radial velocity (negative: inflow).
    pub vR: f64,
    /// Its standard error.
    pub vR_err: f64,
    /// Number of particles.
    pub n: u64,
}

/// The <v_R>_theta(R, z) map.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VrMap {
    /// Radial axis.
    #[serde(skip)]
    pub r: Axis,
    /// Vertical axis.
    #[serde(skip)]
    pub z: Axis,
    /// Cells with at least `min_n` particles, R-major.
    pub cells: Vec<VrCell>,
    /// Cells left out for holding fewer than `min_n` particles.
    pub skipped: usize,
}

/// Half-height of an R-z map over the radial axis `r`: `zmax` when given,
/// else `zmax_in_h` times the analytic H at the outer edge (Eq. 13) or,
/// without an EOS, times the rms height of the particles of `lf` in `r`.
pub(crate) fn map_height(
    parts: &dyn Particles,
    lf: &LazyFrame,
    r: Axis,
    disc: &Disc,
    zmax: Option<f64>,
    zmax_in_h: f64,
) -> Result<f64> {
    match (zmax, disc.h_analytic(r.hi)) {
        (Some(z), _) => Ok(z),
        (None, Some(h)) => Ok(zmax_in_h * h),
        (None, None) => {
            let b = parts.bin(
                lf.clone(),
                Axis::new(r.lo, r.hi, 1, false)?,
                None,
                &[("z2", col("zc") * col("zc"))],
                Weight::Mass,
            )?;
            Ok(zmax_in_h * b.require(1)?[0].mean[0].sqrt())
        }
    }
}

/// <v_R>_theta(R, z): mass-weighted azimuthal means of v_R (DESIGN
/// convention v_R = (x v_x + y v_y)/R) in R-z cells, with standard errors.
pub fn vr_map(snap: &Snapshot, params: &Params) -> Result<VrMap> {
    vr_map_in(&Whole, snap, params)
}

/// [`vr_map`] of the snapshot whose particles `parts` holds, `snap` being
/// this process's part of them.
pub fn vr_map_in(parts: &dyn Particles, snap: &Snapshot, params: &Params) -> Result<VrMap> {
    vr_map_on(
        parts,
        &snap.meta,
        &frame_in(parts, snap, params.centre, &["vR"])?,
        params,
    )
}

/// [`vr_map_in`] of the particles of `frame` (which gives the centre:
/// `params.centre` is not used), `meta` the snapshot's header: for
/// diagnostics of one snapshot that share a held [`Frame`].
pub fn vr_map_on(
    parts: &dyn Particles,
    meta: &Meta,
    frame: &Frame,
    params: &Params,
) -> Result<VrMap> {
    let disc = Disc::from_meta(meta, params.eos);
    let lf = frame.select(&["vR"])?;
    let r = parts.axis(&params.r, &lf)?;
    let zmax = map_height(parts, &lf, r, &disc, params.zmax, params.zmax_in_h)?;
    let z = Axis::new(-zmax, zmax, params.nz, false)?;
    let b = parts.bin(lf, r, Some(z), &[("vR", col("vR"))], Weight::Mass)?;
    let mut cells = Vec::new();
    let mut skipped = 0;
    for ir in 0..r.n {
        for iz in 0..z.n {
            match b.cell(ir, iz) {
                Some(c) if c.n >= params.min_n.max(2) => cells.push(VrCell {
                    R: r.centre(ir),
                    z: z.centre(iz),
                    vR: c.mean[0],
                    vR_err: c.err[0],
                    n: c.n,
                }),
                _ => skipped += 1,
            }
        }
    }
    if cells.is_empty() {
        return Err(Error::param(
            Param::Cells,
            format!(
                "no R-z cell of the v_R map holds at least {} particles (all {skipped} left out): \
                 use fewer cells or a lower minimum of particles per cell",
                params.min_n.max(2)
            ),
        ));
    }
    Ok(VrMap {
        r,
        z,
        cells,
        skipped,
    })
}

impl Diagnostic for VrMap {
    fn table(&self) -> Table {
        let col = |f: fn(&VrCell) -> f64| self.cells.iter().map(f).collect::<Vec<_>>();
        Table::default()
            .f64("R", col(|c| c.R))
            .f64("z", col(|c| c.z))
            .f64("vR", col(|c| c.vR))
            .f64("vR_err", col(|c| c.vR_err))
            .u64("n", self.cells.iter().map(|c| c.n).collect())
    }
}
