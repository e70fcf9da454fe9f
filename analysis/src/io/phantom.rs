//! Phantom native dumps, and the Phantom conventions shared with
//! [`super::phantom_h5`].
//!
//! The byte-level parsing is [`super::phantom_dump`]; this module turns a
//! parsed dump into a [`Snapshot`]:
//! - particle mass from `massoftype(itype)` (every particle is gas, type 1,
//!   when the block has no `itype` array);
//! - accreted (dead) particles, which Phantom keeps with h < 0, are excluded
//!   from the table and counted in [`Accreted`] (their number, mass, linear
//!   and angular momentum at the moment they were removed);
//! - `rho = m (hfact / h)^3` (Phantom's h-rho relation) when the dump does not
//!   store a density;
//! - sinks (block 2) are kept in [`Meta::sinks`]; the first sink's mass is
//!   `M_star`; without sinks, `iexternalforce = 1` (a point-mass star with
//!   Phantom's default `mass1 = 1`) gives `M_star = 1`;
//! - EOS from the header: `ieos = 1` isothermal (c_s^2 = polyk), `ieos = 3`
//!   and `6` locally isothermal, c_s^2 = polyk r^(-2 qfacdisc) in the
//!   spherical r, with polyk = (2/3) RK2, so c_s0 = sqrt(polyk) and
//!   q = 2 qfacdisc in the notation of Eq. 12;
//! - units `udist umass utime` (cgs) from the real8 header; G = 1.

use std::path::Path;

use rayon::prelude::*;

use super::ReadOptions;
use super::phantom_dump::{self, ArrayData, Block, Dump};
use crate::error::{Error, Result};
use crate::meta::{Accreted, Eos, EosRadius, Meta, Sink, SourceFormat, Units, Viscosity};
use crate::snapshot::{Columns, Snapshot};

/// Header values by tag, whatever the file stored them as.
pub trait HeaderLookup {
    /// The first value of a numeric tag.
    fn value(&self, tag: &str) -> Option<f64>;
    /// All values of a numeric tag (arrays such as `massoftype`).
    fn values(&self, tag: &str) -> Option<Vec<f64>>;
    /// Every tag with its values, for [`Meta::parameters`].
    fn all(&self) -> Vec<(String, Vec<f64>)>;
}

/// The header as run parameters: each tag's values, comma-separated.
fn parameters(h: &dyn HeaderLookup) -> std::collections::BTreeMap<String, String> {
    h.all()
        .into_iter()
        .map(|(tag, v)| {
            let text: Vec<String> = v.iter().map(|x| x.to_string()).collect();
            (tag, text.join(","))
        })
        .collect()
}

/// Gas-block arrays as read, before Phantom's conventions are applied.
pub struct RawParticles {
    /// `iorig`, when present.
    pub id: Option<Vec<u64>>,
    /// Positions.
    pub xyz: [Vec<f64>; 3],
    /// Velocities, when present (not in small dumps).
    pub v: Option<[Vec<f64>; 3]>,
    /// Smoothing lengths, negative for accreted particles.
    pub h: Vec<f64>,
    /// `itype`, when present.
    pub itype: Option<Vec<i8>>,
    /// A stored density, when present.
    pub rho: Option<Vec<f64>>,
}

/// Applies Phantom's conventions (see the module docs) and builds the snapshot.
pub fn assemble(
    header: &dyn HeaderLookup,
    raw: RawParticles,
    sinks: Vec<Sink>,
    format: SourceFormat,
    provenance: String,
    opts: &ReadOptions,
) -> Result<Snapshot> {
    let n = raw.h.len();
    let massoftype = header
        .values("massoftype")
        .ok_or_else(|| Error::Invalid("header has no `massoftype`".into()))?;
    let m: Vec<f64> = match &raw.itype {
        Some(t) => t
            .iter()
            .enumerate()
            .map(|(i, &ty)| {
                usize::try_from(ty)
                    .ok()
                    .and_then(|k| k.checked_sub(1))
                    .and_then(|k| massoftype.get(k).copied())
                    .ok_or_else(|| Error::Invalid(format!("particle {i} has itype {ty}")))
            })
            .collect::<Result<_>>()?,
        None => {
            let mut m = crate::buffer::zeroed(n);
            m.par_iter_mut()
                .for_each(|v| *v = *massoftype.first().unwrap_or(&0.0));
            m
        }
    };
    if let Some(i) = m.iter().position(|&v| v <= 0.0) {
        return Err(Error::Invalid(format!(
            "particle {i} has massoftype {} (not positive)",
            m[i]
        )));
    }

    let alive: Vec<bool> = raw.h.iter().map(|&h| h > 0.0 || h.is_nan()).collect();
    let mut accreted = Accreted::default();
    for i in (0..n).filter(|&i| !alive[i]) {
        let r = [raw.xyz[0][i], raw.xyz[1][i], raw.xyz[2][i]];
        let v = raw
            .v
            .as_ref()
            .map_or([0.0; 3], |v| [v[0][i], v[1][i], v[2][i]]);
        let p = v.map(|c| m[i] * c);
        accreted.count += 1;
        accreted.mass += m[i];
        for (total, pk) in accreted.momentum.iter_mut().zip(p) {
            *total += pk;
        }
        accreted.angular_momentum[0] += r[1] * p[2] - r[2] * p[1];
        accreted.angular_momentum[1] += r[2] * p[0] - r[0] * p[2];
        accreted.angular_momentum[2] += r[0] * p[1] - r[1] * p[0];
    }

    let hfact = header.value("hfact");
    let rho = match (raw.rho, opts.wants("rho"), hfact) {
        (Some(rho), true, _) => Some(rho),
        (None, true, Some(hf)) => {
            let mut rho = crate::buffer::zeroed(n);
            rho.par_iter_mut()
                .zip(m.par_iter().zip(&raw.h))
                .for_each(|(r, (&mi, &h))| *r = mi * (hf / h.abs()).powi(3));
            Some(rho)
        }
        _ => None,
    };
    let [x, y, z] = raw.xyz;
    let mut cols = Columns {
        id: raw.id.filter(|_| opts.wants("id")),
        x,
        y,
        z,
        v: raw.v.filter(|_| opts.wants("vx")),
        m,
        h: raw.h,
        rho,
        a: None,
        itype: raw.itype.filter(|_| opts.wants("itype")),
    };
    if accreted.count > 0 {
        cols.retain(&alive);
    }
    let meta = meta_from_header(header, accreted, sinks, format, provenance);
    Snapshot::from_columns(cols, meta)
}

fn meta_from_header(
    h: &dyn HeaderLookup,
    accreted: Accreted,
    sinks: Vec<Sink>,
    format: SourceFormat,
    provenance: String,
) -> Meta {
    let units = match (h.value("udist"), h.value("umass"), h.value("utime")) {
        (Some(udist), Some(umass), Some(utime)) => Some(Units {
            udist,
            umass,
            utime,
        }),
        _ => None,
    };
    let polyk = h.value("RK2").map(|rk2| 2.0 / 3.0 * rk2);
    let eos = match (h.value("ieos").map(|v| v as i64), polyk) {
        (Some(1), Some(k)) => Some(Eos {
            cs0: k.sqrt(),
            q: 0.0,
            radius: EosRadius::Spherical,
        }),
        (Some(3 | 6), Some(k)) => Some(Eos {
            cs0: k.sqrt(),
            q: 2.0 * h.value("qfacdisc").unwrap_or(0.0),
            radius: EosRadius::Spherical,
        }),
        _ => None,
    };
    let m_star = sinks
        .first()
        .map(|s| s.m)
        .or_else(|| (h.value("iexternalforce").map(|v| v as i64) == Some(1)).then_some(1.0));
    Meta {
        time: h.value("time").unwrap_or(0.0),
        units,
        g: 1.0,
        m_star,
        eos,
        av: h.value("alpha").map(|alpha| Viscosity {
            kind: "phantom".into(),
            alpha,
            beta: None,
        }),
        hfact: h.value("hfact"),
        accreted,
        sinks,
        source_format: format,
        provenance,
        parameters: parameters(h),
    }
}

impl HeaderLookup for phantom_dump::Header {
    fn value(&self, tag: &str) -> Option<f64> {
        self.real(tag).or_else(|| self.int(tag).map(|v| v as f64))
    }

    fn values(&self, tag: &str) -> Option<Vec<f64>> {
        self.reals(tag).map(<[f64]>::to_vec).or_else(|| {
            self.ints(tag)
                .map(|v| v.iter().map(|&i| i as f64).collect())
        })
    }

    fn all(&self) -> Vec<(String, Vec<f64>)> {
        self.entries()
            .iter()
            .map(|e| {
                let v = match &e.values {
                    phantom_dump::HeaderValues::Int(v) => v.iter().map(|&i| i as f64).collect(),
                    phantom_dump::HeaderValues::Real(v) => v.clone(),
                };
                (e.tag.clone(), v)
            })
            .collect()
    }
}

/// Tags of the gas block that a read with `opts` needs.
fn gas_tag_wanted(tag: &str, opts: &ReadOptions) -> bool {
    match tag {
        "x" | "y" | "z" | "h" | "itype" => true,
        "vx" | "vy" | "vz" => opts.wants("vx"),
        "iorig" => opts.wants("id"),
        "rho" => opts.wants("rho"),
        _ => false,
    }
}

/// An integer array (ids, types); a real-typed one is a format error.
fn integers(a: ArrayData, tag: &str) -> Result<Vec<i64>> {
    a.into_i64()
        .ok_or_else(|| Error::Invalid(format!("array `{tag}` holds reals, not integers")))
}

/// An array as f64: moved when it is f64 already; float32 (Phantom's `h`)
/// widened in parallel into a huge-page buffer.
fn widen(a: ArrayData) -> Vec<f64> {
    match a {
        ArrayData::F4(v) => {
            let mut out = crate::buffer::zeroed(v.len());
            out.par_iter_mut()
                .zip(v.par_iter())
                .for_each(|(o, &x)| *o = f64::from(x));
            out
        }
        other => other.into_f64(),
    }
}

/// Takes a required array of the gas block.
fn need(block: &mut Block, tag: &str) -> Result<Vec<f64>> {
    block
        .take(tag)
        .map(widen)
        .ok_or_else(|| Error::Invalid(format!("particle block has no array `{tag}`")))
}

/// Reads a Phantom native dump.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Snapshot> {
    let dump = phantom_dump::read_dump(path, &|block, tag| match block {
        0 => gas_tag_wanted(tag, opts),
        1 => true,
        _ => false,
    })
    .map_err(|source| Error::Phantom {
        path: path.to_path_buf(),
        source,
    })?;
    from_dump(dump, opts).map_err(|e| e.in_file(path))
}

/// Converts a parsed dump into a snapshot.
pub fn from_dump(mut dump: Dump, opts: &ReadOptions) -> Result<Snapshot> {
    let npart: i64 = dump
        .header
        .ints("npartoftype")
        .map_or(0, |v| v.iter().sum());
    let gas = dump
        .blocks
        .first_mut()
        .ok_or_else(|| Error::Invalid("the dump has no particle block".into()))?;
    if gas.n == 0 || npart <= 0 {
        return Err(Error::Invalid(format!(
            "the dump holds no particles (npartoftype sums to {npart}, block 1 has {})",
            gas.n
        )));
    }
    let xyz = [need(gas, "x")?, need(gas, "y")?, need(gas, "z")?];
    let h = need(gas, "h")?;
    let v = match (gas.take("vx"), gas.take("vy"), gas.take("vz")) {
        (Some(a), Some(b), Some(c)) => Some([widen(a), widen(b), widen(c)]),
        _ => None,
    };
    let id = match gas.take("iorig") {
        Some(a) => Some(
            integers(a, "iorig")?
                .into_iter()
                .map(|i| i as u64)
                .collect(),
        ),
        None => None,
    };
    let itype = match gas.take("itype") {
        Some(a) => Some(integers(a, "itype")?.into_iter().map(|i| i as i8).collect()),
        None => None,
    };
    let rho = gas.take("rho").map(widen);
    let sinks = match dump.blocks.get_mut(1) {
        Some(b) if b.n > 0 => {
            let n = b.n;
            let mut col = |tag: &str| {
                b.take(tag)
                    .map_or_else(|| vec![0.0; n], ArrayData::into_f64)
            };
            let (x, y, z, m) = (col("x"), col("y"), col("z"), col("m"));
            let (vx, vy, vz) = (col("vx"), col("vy"), col("vz"));
            let (hacc, hsoft) = (col("h"), col("hsoft"));
            (0..x.len())
                .map(|i| Sink {
                    pos: [x[i], y[i], z[i]],
                    vel: [vx[i], vy[i], vz[i]],
                    m: m[i],
                    h_acc: hacc[i],
                    h_soft: hsoft[i],
                })
                .collect()
        }
        _ => Vec::new(),
    };
    let provenance = dump.file_id.trim().to_string();
    assemble(
        &dump.header,
        RawParticles {
            id,
            xyz,
            v,
            h,
            itype,
            rho,
        },
        sinks,
        SourceFormat::Phantom,
        provenance,
        opts,
    )
}
