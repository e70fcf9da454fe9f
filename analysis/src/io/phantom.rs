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
use crate::meta::{
    Accreted, Meta, RadiusGeometry, Sink, SourceFormat, Units, Viscosity, header_eos,
};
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

/// Gas-block arrays as read, before Phantom's conventions are applied: all the
/// particles of the file, or a contiguous range of them.
pub struct RawParticles {
    /// The particles of the file (of every part, accreted ones included).
    pub total: usize,
    /// The index in the file of the first particle of these arrays.
    pub first: usize,
    /// `iorig`, when present.
    pub id: Option<Vec<u64>>,
    /// Positions.
    pub xyz: [Vec<f64>; 3],
    /// Velocities, when present (not in small dumps).
    pub v: Option<[Vec<f64>; 3]>,
    /// Smoothing lengths as stored (Phantom writes real4), negative for
    /// accreted particles.
    pub h: ArrayData,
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
    let n = raw.total;
    if let Some(counts) = header.values("npartoftype") {
        let total: f64 = counts.iter().sum();
        if total != n as f64 {
            return Err(Error::Invalid(format!(
                "the header's npartoftype sums to {total}, the particle arrays hold {n}"
            )));
        }
    }
    let first = raw.first;
    let massoftype = header
        .values("massoftype")
        .ok_or_else(|| Error::Invalid("header has no `massoftype`".into()))?;
    let m: Vec<f64> = match &raw.itype {
        Some(t) => {
            let m: Vec<f64> = t
                .iter()
                .enumerate()
                .map(|(i, &ty)| {
                    usize::try_from(ty)
                        .ok()
                        .and_then(|k| k.checked_sub(1))
                        .and_then(|k| massoftype.get(k).copied())
                        .ok_or_else(|| {
                            Error::Invalid(format!("particle {} has itype {ty}", first + i))
                        })
                })
                .collect::<Result<_>>()?;
            if let Some(i) = m.iter().position(|&v| v <= 0.0) {
                return Err(not_positive(first + i, m[i]));
            }
            m
        }
        None => {
            let m0 = *massoftype.first().unwrap_or(&0.0);
            if m0 <= 0.0 {
                return Err(not_positive(0, m0));
            }
            vec![m0; raw.h.len()]
        }
    };
    let h = smoothing_lengths(raw.h)?;

    // Accreted particles (h < 0, and h = 0) are rare: listed only if there
    // are any.
    let gone = |h: f64| h <= 0.0;
    let alive: Vec<bool> = if h.par_iter().any(|&h| gone(h)) {
        h.iter().map(|&h| !gone(h)).collect()
    } else {
        Vec::new()
    };
    let mut accreted = Accreted::default();
    for i in (0..alive.len()).filter(|&i| !alive[i]) {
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
    let derive_rho = raw.rho.is_none() && opts.wants("rho");
    let [x, y, z] = raw.xyz;
    let mut cols = Columns {
        id: raw.id.filter(|_| opts.wants("id")),
        x,
        y,
        z,
        v: raw.v.filter(|_| opts.wants("vx")),
        m,
        h,
        rho: raw.rho.filter(|_| opts.wants("rho")),
        a: None,
        itype: raw.itype.filter(|_| opts.wants("itype")),
    };
    if accreted.count > 0 {
        cols.retain(&alive);
    }
    if let (true, Some(hfact)) = (derive_rho, hfact) {
        cols.rho = Some(density(&cols.m, &cols.h, hfact));
    }
    let meta = meta_from_header(header, accreted, sinks, format, provenance)?;
    Snapshot::from_columns(cols, meta)
}

/// The stored smoothing lengths as f64: real4 (as Phantom writes them)
/// widened in parallel, real8 moved.
fn smoothing_lengths(h: ArrayData) -> Result<Vec<f64>> {
    match h {
        ArrayData::F4(v) => Ok(v.par_iter().map(|&h| f64::from(h)).collect()),
        ArrayData::F8(v) => Ok(v),
        _ => Err(Error::Invalid("array `h` holds integers, not reals".into())),
    }
}

/// Phantom's h-rho relation, rho = m (hfact / h)^3 (Eq. 3 solved for rho,
/// with eta = hfact), for particles of masses `m` and smoothing lengths `h`.
fn density(m: &[f64], h: &[f64], hfact: f64) -> Vec<f64> {
    m.par_iter()
        .zip(h)
        .map(|(&m, &h)| m * (hfact / h).powi(3))
        .collect()
}

/// The error for particle `i` of mass `m` <= 0.
fn not_positive(i: usize, m: f64) -> Error {
    Error::Invalid(format!("particle {i} has massoftype {m} (not positive)"))
}

fn meta_from_header(
    h: &dyn HeaderLookup,
    accreted: Accreted,
    sinks: Vec<Sink>,
    format: SourceFormat,
    provenance: String,
) -> Result<Meta> {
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
        (Some(1), Some(k)) => Some(header_eos(k.sqrt(), 0.0, RadiusGeometry::Spherical)?),
        (Some(3 | 6), Some(k)) => Some(header_eos(
            k.sqrt(),
            2.0 * h.value("qfacdisc").unwrap_or(0.0),
            RadiusGeometry::Spherical,
        )?),
        _ => None,
    };
    let m_star = sinks
        .first()
        .map(|s| s.m)
        .or_else(|| (h.value("iexternalforce").map(|v| v as i64) == Some(1)).then_some(1.0));
    Ok(Meta {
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
    })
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

/// Takes a required array of the gas block, as stored.
fn take_required(block: &mut Block, tag: &str) -> Result<ArrayData> {
    block
        .take(tag)
        .ok_or_else(|| Error::Invalid(format!("particle block has no array `{tag}`")))
}

/// Takes a required array of the gas block, as f64.
fn need(block: &mut Block, tag: &str) -> Result<Vec<f64>> {
    take_required(block, tag).map(ArrayData::into_f64)
}

/// `iorig` as the schema's unsigned ids (`i as u64`): the same bits, so the
/// vector is reinterpreted in place, not copied.
pub(crate) fn ids(v: Vec<i64>) -> Vec<u64> {
    bytemuck::allocation::cast_vec(v)
}

/// Reads a Phantom native dump.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Snapshot> {
    let select = |block, tag: &str| select(block, tag, opts);
    let dump = phantom_dump::read_dump(path, &select).map_err(|source| Error::Phantom {
        path: path.to_path_buf(),
        source,
    })?;
    from_dump(dump, opts).map_err(|e| e.in_file(path))
}

/// Reads the `part`-th of `parts` contiguous ranges of the particles of a
/// Phantom native dump ([`crate::io::native::part_rows`] of the gas block's
/// particles over all its MPI blocks), with the whole header and the sinks,
/// seeking into each array to the range; returns it, the index in the file
/// of its first particle and the file's particle count. Its accreted
/// particles (h <= 0) are left out and counted in its [`Accreted`], which
/// covers this range only: the parts' totals sum to the file's.
pub fn read_part(
    path: &Path,
    opts: &ReadOptions,
    part: usize,
    parts: usize,
) -> Result<(Snapshot, usize, usize)> {
    read_rows(path, opts, &|n| super::native::part_rows(n, part, parts))
}

/// [`read_part`] of the particles `rows(n)` of the file's `n`.
pub fn read_rows(
    path: &Path,
    opts: &ReadOptions,
    rows: &dyn Fn(usize) -> std::ops::Range<usize>,
) -> Result<(Snapshot, usize, usize)> {
    let select = |block, tag: &str| select(block, tag, opts);
    let dump =
        phantom_dump::read_dump_rows(path, &select, rows).map_err(|source| Error::Phantom {
            path: path.to_path_buf(),
            source,
        })?;
    let (first, n) = dump.blocks.first().map_or((0, 0), |b| (b.first, b.n));
    let snap = from_dump(dump, opts).map_err(|e| e.in_file(path))?;
    Ok((snap, first, n))
}

/// The arrays a read with `opts` loads: of the gas block those it needs,
/// the sinks whole.
fn select(block: usize, tag: &str, opts: &ReadOptions) -> bool {
    match block {
        0 => gas_tag_wanted(tag, opts),
        1 => true,
        _ => false,
    }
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
    let h = take_required(gas, "h")?;
    let v = match (gas.take("vx"), gas.take("vy"), gas.take("vz")) {
        (Some(a), Some(b), Some(c)) => Some([a.into_f64(), b.into_f64(), c.into_f64()]),
        _ => None,
    };
    let id = match gas.take("iorig") {
        Some(a) => Some(ids(integers(a, "iorig")?)),
        None => None,
    };
    let itype = match gas.take("itype") {
        Some(a) => Some(integers(a, "itype")?.into_iter().map(|i| i as i8).collect()),
        None => None,
    };
    let rho = gas.take("rho").map(ArrayData::into_f64);
    let (total, first) = (gas.n, gas.first);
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
            total,
            first,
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::io::phantom_dump::{ByteOrder, DataType, HeaderEntry, HeaderValues};
    use crate::io::phantom_write::{
        ArraySpec, BlockSpec, DumpSpec, GFORTRAN_MAX_SUBRECORD, write_dump,
    };

    /// Reads a little-endian dump of three particles with positions `x` and
    /// smoothing lengths `h`.
    fn read_three(x: [f64; 3], h: [f32; 3]) -> Result<Snapshot> {
        let entry = |data_type, tag: &str, values| HeaderEntry {
            data_type,
            tag: tag.to_owned(),
            values,
        };
        let header = vec![
            entry(
                DataType::DefaultInt,
                "npartoftype",
                HeaderValues::Int(vec![3]),
            ),
            entry(DataType::DefaultInt, "nblocks", HeaderValues::Int(vec![1])),
            entry(
                DataType::DefaultReal,
                "massoftype",
                HeaderValues::Real(vec![1e-3]),
            ),
        ];
        let f8 =
            |tag, v: [f64; 3]| ArraySpec::new(tag, DataType::DefaultReal, ArrayData::F8(v.into()));
        let gas = vec![
            f8("x", x),
            f8("y", [0.0, 1.0, 2.0]),
            f8("z", [0.0; 3]),
            ArraySpec::new("h", DataType::Real4, ArrayData::F4(h.into())),
        ];
        let spec = DumpSpec {
            byte_order: ByteOrder::Little,
            real_bytes: 8,
            int_bytes: 4,
            version: 1,
            file_id: "FT:Phantom:test: (hydro)".to_owned(),
            header,
            domains: vec![vec![BlockSpec { n: 3, arrays: gas }, BlockSpec::default()]],
            max_subrecord: GFORTRAN_MAX_SUBRECORD,
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("dump_00000");
        write_dump(&spec, &mut std::fs::File::create(&path).unwrap()).unwrap();
        read(&path, &ReadOptions::default())
    }

    /// A header of `massoftype` and `hfact` only.
    struct TwoTags;

    impl HeaderLookup for TwoTags {
        fn value(&self, tag: &str) -> Option<f64> {
            self.values(tag).map(|v| v[0])
        }
        fn values(&self, tag: &str) -> Option<Vec<f64>> {
            match tag {
                "massoftype" => Some(vec![1e-3]),
                "hfact" => Some(vec![1.2]),
                _ => None,
            }
        }
        fn all(&self) -> Vec<(String, Vec<f64>)> {
            Vec::new()
        }
    }

    #[test]
    fn an_empty_snapshot_has_no_summaries() {
        for h in [ArrayData::F4(Vec::new()), ArrayData::F8(Vec::new())] {
            let raw = RawParticles {
                total: 0,
                first: 0,
                id: None,
                xyz: [Vec::new(), Vec::new(), Vec::new()],
                v: None,
                h,
                itype: None,
                rho: None,
            };
            let s = assemble(
                &TwoTags,
                raw,
                Vec::new(),
                SourceFormat::Memory,
                String::new(),
                &ReadOptions::default(),
            )
            .unwrap();
            assert!(s.is_empty());
            assert_eq!((s.h_range(), s.common_mass()), (None, None));
        }
    }

    #[test]
    fn h_range_and_mass_leave_out_accreted_particles() {
        let s = read_three([0.5, 1.5, 2.5], [0.3, 0.1, 0.2]).unwrap();
        assert_eq!(s.h_range(), Some((f64::from(0.1f32), f64::from(0.3f32))));
        assert_eq!(s.common_mass(), Some(1e-3));
        // The header has no hfact, so no rho is derived.
        assert!(s.f64s("rho").is_err());
        // Every particle accreted: nothing left to summarise.
        let s = read_three([0.5, 1.5, 2.5], [-0.3, -0.9, -0.2]).unwrap();
        assert_eq!((s.len(), s.h_range(), s.common_mass()), (0, None, None));
        // An accreted particle (h < 0) is left out of the range.
        let s = read_three([0.5, 1.5, 2.5], [0.3, -0.9, 0.2]).unwrap();
        assert_eq!(s.h_range(), Some((f64::from(0.2f32), f64::from(0.3f32))));
        assert_eq!(s.common_mass(), Some(1e-3));
        let fixture = read(
            Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../fixtures/phantom/disc20k_00000"
            )),
            &ReadOptions::default(),
        )
        .unwrap();
        // massoftype 5e-7 (stored as 4.999999999999989e-7).
        let m = fixture.common_mass().unwrap();
        assert!((m - 5e-7).abs() < 1e-12 * 5e-7, "{m}");
    }

    /// A little- or big-endian dump of three MPI blocks of 7, 0 and 13
    /// particles (every third accreted, h < 0; types 1 and 2) and one sink,
    /// its records split into gfortran subrecords of `max_subrecord` bytes.
    fn three_blocks(byte_order: ByteOrder, max_subrecord: usize) -> Vec<u8> {
        let counts = [7usize, 0, 13];
        let n: usize = counts.iter().sum();
        let header = vec![
            HeaderEntry {
                data_type: DataType::DefaultInt,
                tag: "npartoftype".into(),
                values: HeaderValues::Int(vec![16, 4, 0, 0, 0, 0, 0, 0]),
            },
            HeaderEntry {
                data_type: DataType::DefaultInt,
                tag: "nblocks".into(),
                values: HeaderValues::Int(vec![3]),
            },
            HeaderEntry {
                data_type: DataType::DefaultReal,
                tag: "massoftype".into(),
                values: HeaderValues::Real(vec![1e-3, 3e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
            },
            HeaderEntry {
                data_type: DataType::DefaultReal,
                tag: "hfact".into(),
                values: HeaderValues::Real(vec![1.2]),
            },
        ];
        let mut start = 0;
        // One sink in all, in the first MPI block.
        let domains = counts
            .iter()
            .enumerate()
            .map(|(d, &c)| {
                let i: Vec<usize> = (start..start + c).collect();
                start += c;
                let f8 = |tag, f: &dyn Fn(f64) -> f64| {
                    let v = i.iter().map(|&i| f(i as f64)).collect();
                    ArraySpec::new(tag, DataType::DefaultReal, ArrayData::F8(v))
                };
                let h = i
                    .iter()
                    .map(|&i| {
                        if i % 3 == 1 {
                            -0.1
                        } else {
                            0.05 + 0.01 * i as f32
                        }
                    })
                    .collect();
                let itype = i.iter().map(|&i| 1 + (i % 5 == 2) as i8).collect();
                let iorig = i.iter().map(|&i| 100 + i as i64).collect();
                let gas = vec![
                    ArraySpec::new("iorig", DataType::Int8, ArrayData::I8(iorig)),
                    ArraySpec::new("itype", DataType::Int1, ArrayData::I1(itype)),
                    f8("x", &|i| 0.5 + 0.1 * i),
                    f8("y", &|i| 1.0 - 0.03 * i),
                    f8("z", &|i| 0.01 * (i - 9.0)),
                    f8("vx", &|i| -0.2 * i),
                    f8("vy", &|i| 0.7 + i),
                    f8("vz", &|i| 1e-3 * i),
                    ArraySpec::new("h", DataType::Real4, ArrayData::F4(h)),
                ];
                let sink = match d {
                    0 => BlockSpec {
                        n: 1,
                        arrays: vec![ArraySpec::new(
                            "m",
                            DataType::DefaultReal,
                            ArrayData::F8(vec![0.9]),
                        )],
                    },
                    _ => BlockSpec::default(),
                };
                vec![BlockSpec { n: c, arrays: gas }, sink]
            })
            .collect();
        assert_eq!(start, n);
        let spec = DumpSpec {
            byte_order,
            real_bytes: 8,
            int_bytes: 4,
            version: 1,
            file_id: "FT:Phantom:test: (hydro+dust)".to_owned(),
            header,
            domains,
            max_subrecord,
        };
        let mut bytes = Vec::new();
        write_dump(&spec, &mut bytes).unwrap();
        bytes
    }

    /// Asserts that the parts concatenate to the whole: every column equal,
    /// the header the same, the accreted totals summed.
    pub(crate) fn assert_parts_make_whole(whole: &Snapshot, parts: &[Snapshot]) {
        let names = whole.column_names();
        for part in parts {
            assert_eq!(part.column_names(), names);
            let meta = |s: &Snapshot| Meta {
                accreted: Accreted::default(),
                ..s.meta.clone()
            };
            assert_eq!(meta(part), meta(whole));
        }
        for name in names
            .iter()
            .filter(|c| !matches!(c.as_str(), "id" | "itype"))
        {
            let joined: Vec<f64> = parts
                .iter()
                .flat_map(|p| p.f64s(name).unwrap().to_vec())
                .collect();
            assert_eq!(joined, whole.f64s(name).unwrap(), "column {name}");
        }
        let ids: Vec<u64> = parts
            .iter()
            .flat_map(|p| p.ids().unwrap().to_vec())
            .collect();
        assert_eq!(ids, whole.ids().unwrap());
        let itypes: Option<Vec<i8>> = parts
            .iter()
            .map(|p| p.itypes().map(<[i8]>::to_vec))
            .collect::<Option<Vec<_>>>()
            .map(|v| v.concat());
        assert_eq!(itypes.as_deref(), whole.itypes());
        let (a, want) = (parts.iter().map(|p| &p.meta.accreted), &whole.meta.accreted);
        let count: u64 = a.clone().map(|a| a.count).sum();
        assert_eq!(count, want.count);
        let close = |got: f64, want: f64| (got - want).abs() <= 1e-14 * want.abs().max(1e-300);
        let mass: f64 = a.clone().map(|a| a.mass).sum();
        assert!(close(mass, want.mass), "{mass} against {}", want.mass);
        for k in 0..3 {
            let p: f64 = a.clone().map(|a| a.momentum[k]).sum();
            let l: f64 = a.clone().map(|a| a.angular_momentum[k]).sum();
            assert!(close(p, want.momentum[k]), "momentum {k}");
            assert!(close(l, want.angular_momentum[k]), "angular momentum {k}");
        }
    }

    #[test]
    fn parts_of_a_dump_concatenate_to_the_whole_read() {
        let dir = tempfile::tempdir().unwrap();
        let fixture = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/phantom/disc20k_00000"
        ))
        .to_path_buf();
        let mut dumps = vec![(fixture, 20_000)];
        // Subrecords of 8 bytes (one f8 each, and h values split across
        // them) and of 44 (none aligned to a value).
        for (k, (order, piece)) in [
            (ByteOrder::Little, GFORTRAN_MAX_SUBRECORD),
            (ByteOrder::Big, 8),
            (ByteOrder::Little, 44),
        ]
        .into_iter()
        .enumerate()
        {
            let path = dir.path().join(format!("blocks{k}_00000"));
            std::fs::write(&path, three_blocks(order, piece)).unwrap();
            dumps.push((path, 20));
        }
        let opts = ReadOptions::default();
        for (path, n) in &dumps {
            let whole = read(path, &opts).unwrap();
            for parts in 1..=4 {
                let split: Vec<(Snapshot, usize, usize)> = (0..parts)
                    .map(|k| {
                        read_rows(path, &opts, &|n| n * k / parts..n * (k + 1) / parts).unwrap()
                    })
                    .collect();
                for (k, (_, first, total)) in split.iter().enumerate() {
                    assert_eq!((*first, *total), (n * k / parts, *n));
                }
                let snaps: Vec<Snapshot> = split.into_iter().map(|(s, _, _)| s).collect();
                assert_parts_make_whole(&whole, &snaps);
                // The slices of the MPI split: all of so few in the last part.
                let snaps: Vec<Snapshot> = (0..parts)
                    .map(|k| read_part(path, &opts, k, parts).unwrap().0)
                    .collect();
                assert_eq!(snaps[parts - 1].len(), whole.len());
                assert_parts_make_whole(&whole, &snaps);
            }
        }
        let whole = read(&dumps[1].0, &opts).unwrap();
        assert_eq!((whole.len(), whole.meta.accreted.count), (13, 7));
    }

    #[test]
    fn a_part_of_a_truncated_dump_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("blocks_00000");
        let bytes = three_blocks(ByteOrder::Little, 44);
        // Cut inside the last MPI block, which the first part does not read.
        std::fs::write(&path, &bytes[..bytes.len() - 30]).unwrap();
        let opts = ReadOptions::default();
        let e = read_rows(&path, &opts, &|_| 0..3).unwrap_err().to_string();
        assert!(e.contains("truncated file"), "{e}");
    }

    #[test]
    fn positions_reject_nan_but_not_of_accreted_particles() {
        let s = read_three([0.5, 1.5, 2.5], [0.1; 3]).unwrap();
        assert_eq!(s.f64s("x").unwrap(), [0.5, 1.5, 2.5]);
        let e = read_three([0.5, f64::NAN, 2.5], [0.1; 3]).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("column `x`: particle 1 has the non-finite value NaN"),
            "{e}"
        );
        let s = read_three([0.5, f64::NAN, 2.5], [0.1, -0.1, 0.1]).unwrap();
        assert_eq!(s.f64s("x").unwrap(), [0.5, 2.5]);
        assert_eq!(s.meta.accreted.count, 1);
    }
}
