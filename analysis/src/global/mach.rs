//! Midplane Mach number Ma(R) = |v| / c_s (Sect. 3.1 (ii b), Sect. 4.2.2).

use polars::prelude::{Expr, IntoLazy, col, lit};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::global::disc::{Disc, cs_expr};
use crate::global::frame_in;
use crate::global::table::{Diagnostic, Table};
use crate::grid::{self, Axis, Centre, Frame, Particles, RSpec, Weight, Whole};
use crate::meta::{LocallyIsothermal, Meta};
use crate::param::Param;
use crate::snapshot::Snapshot;

/// Parameters of [`mach`].
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Radial bins.
    pub r: RSpec,
    /// The midplane slab is |z| < `zmid_in_h` H(R) (analytic H, Eq. 13).
    pub zmid_in_h: f64,
    /// Equation of state replacing the snapshot's.
    pub eos: Option<LocallyIsothermal>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            r: RSpec::over_disc(30, true),
            zmid_in_h: 0.5,
            eos: None,
        }
    }
}

/// One annulus of the Mach-number profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct MachBin {
    /// Radius.
    pub R: f64,
    /// Mass-weighted midplane <|v| / c_s>.
    pub mach: f64,
    /// Its standard error.
    pub mach_err: f64,
    /// The Keplerian estimate v_K / c_s = R^((q-1)/2) / c_s0 (Sect. 4.2.2).
    pub mach_kepler: f64,
    /// Number of midplane particles.
    pub n: u64,
}

/// Ma(R) in the midplane.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MachProfile {
    /// Annuli, inside out.
    pub bins: Vec<MachBin>,
}

/// The local Mach number |v| / c_s of each particle (Sect. 3.1 (ii b)).
pub fn mach_expr(eos: LocallyIsothermal) -> Expr {
    (col("vx") * col("vx") + col("vy") * col("vy") + col("vz") * col("vz")).sqrt() / cs_expr(eos)
}

/// The columns of a [`Frame`] that the Mach number reads (with `m`, `R`
/// and `zc`): the velocities about the centre.
pub(crate) const VELOCITIES: [&str; 3] = ["vx", "vy", "vz"];

/// Midplane statistics of |v|/c_s of the particles of `frame` in the
/// annuli of `axis`. The particles of the slab |z| < `zmid_in_h` H(R) are
/// found once and held: a binning reads its rows in slices, and a slice of
/// a filter still to be run would run it over every particle again.
pub(crate) fn midplane_mach(
    parts: &dyn Particles,
    frame: &Frame,
    disc: &Disc,
    axis: Axis,
    zmid_in_h: f64,
) -> Result<grid::Binned> {
    if !(zmid_in_h.is_finite() && zmid_in_h > 0.0) {
        return Err(Error::param(
            Param::ZmidInH,
            format!("the midplane slab |z| < {zmid_in_h} H needs a positive, finite half-height"),
        ));
    }
    let eos = disc.require_eos("the Mach number")?;
    let slab = disc.h_expr(eos) * lit(zmid_in_h);
    let midplane = frame
        .select(&VELOCITIES)?
        .filter((col("zc") * col("zc")).lt(slab.clone() * slab))
        .collect()?
        .lazy();
    parts.bin(
        midplane,
        axis,
        None,
        &[("mach", mach_expr(eos))],
        Weight::Mass,
    )
}

/// Ma(R) = <|v| / c_s> over the midplane slab of each annulus; every annulus
/// needs at least 2 midplane particles.
pub fn mach(snap: &Snapshot, params: &Params) -> Result<MachProfile> {
    mach_in(&Whole, snap, params)
}

/// [`mach`] of the snapshot whose particles `parts` holds, `snap` being
/// this process's part of them.
pub fn mach_in(parts: &dyn Particles, snap: &Snapshot, params: &Params) -> Result<MachProfile> {
    mach_on(
        parts,
        &snap.meta,
        &frame_in(parts, snap, params.centre, &VELOCITIES)?,
        params,
    )
}

/// [`mach_in`] of the particles of `frame` (which gives the centre:
/// `params.centre` is not used), `meta` the snapshot's header: for
/// diagnostics of one snapshot that share a held [`Frame`].
pub fn mach_on(
    parts: &dyn Particles,
    meta: &Meta,
    frame: &Frame,
    params: &Params,
) -> Result<MachProfile> {
    let disc = Disc::from_meta(meta, params.eos);
    let eos = disc.require_eos("the Mach number")?;
    let axis = parts.axis(&params.r, &frame.select(&[])?)?;
    let b = midplane_mach(parts, frame, &disc, axis, params.zmid_in_h)?;
    let bins = b
        .require(2)?
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let r = axis.centre(i);
            MachBin {
                R: r,
                mach: c.mean[0],
                mach_err: c.err[0],
                mach_kepler: disc.v_kepler(r) / eos.sound_speed_at_radius(r),
                n: c.n,
            }
        })
        .collect();
    Ok(MachProfile { bins })
}

impl Diagnostic for MachProfile {
    fn table(&self) -> Table {
        let col = |f: fn(&MachBin) -> f64| self.bins.iter().map(f).collect::<Vec<_>>();
        Table::default()
            .f64("R", col(|b| b.R))
            .f64("mach", col(|b| b.mach))
            .f64("mach_err", col(|b| b.mach_err))
            .f64("mach_kepler", col(|b| b.mach_kepler))
            .u64("n", self.bins.iter().map(|b| b.n).collect())
    }
}
