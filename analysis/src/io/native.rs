//! discdiag's own HDF5 snapshot layout (documented in `docs/format.md`).
//!
//! ```text
//! /            attrs  discdiag_format = "snapshot", format_version = 1
//! /header      attrs  time, G, hfact?, m_star?, udist? umass? utime?,
//!                     eos_cs0? eos_q? eos_radius?, av_kind? av_alpha? av_beta?,
//!                     accreted_count, accreted_mass, accreted_momentum[3],
//!                     accreted_angular_momentum[3], source_format, provenance
//! /header/parameters  attrs  one string per run parameter (name = value)
//! /particles   one 1-D dataset per canonical column (f64; id u64; itype i8),
//!              chunked (524288 values), optionally shuffled + deflated
//! /sinks       x y z vx vy vz m h_acc h_soft, 1-D of length n_sink
//! ```
//!
//! Values are stored in their in-memory types, so a write-read round trip
//! is bit-exact.

use std::path::Path;

use arrow_array::{Array, ArrayRef, Float64Array, Int8Array, UInt64Array};
use hdf5::{Group, H5Type, Location};

use super::ReadOptions;
use super::h5::{self, H5, put_f64, put_f64s, put_str, put_u64};
use crate::error::{Error, Result};
use crate::meta::{
    Accreted, LocallyIsothermal, Meta, RadiusGeometry, Sink, SourceFormat, Units, Viscosity,
    header_eos,
};
use crate::snapshot::{CANONICAL, Snapshot};

/// Root attribute that marks a native file.
pub const FORMAT_ATTR: &str = "discdiag_format";
/// Current layout version (root attribute `format_version`).
pub const FORMAT_VERSION: u64 = 1;
/// Values per chunk of a particle dataset: 4 MiB of f64, larger than
/// HDF5's default 1 MiB chunk cache, so uncompressed chunks are read straight
/// into the column instead of through the cache (one copy less).
const CHUNK: usize = 1 << 19;
/// Sink datasets, in order.
const SINK_FIELDS: [&str; 9] = ["x", "y", "z", "vx", "vy", "vz", "m", "h_acc", "h_soft"];

/// Writes `snap` to `path` in the native layout (not atomically: use
/// [`super::write`] for that).
pub fn write(path: &Path, snap: &Snapshot, opts: &super::WriteOptions) -> Result<()> {
    let e = |object: &str| {
        let object = object.to_string();
        move |source| h5::err(path, &object, source)
    };
    let file = h5::create_file(path).map_err(e("/"))?;
    put_str(&file, FORMAT_ATTR, "snapshot").map_err(e(FORMAT_ATTR))?;
    put_u64(&file, "format_version", FORMAT_VERSION).map_err(e("format_version"))?;
    let header = file.create_group("header").map_err(e("/header"))?;
    write_meta(&header, &snap.meta).map_err(e("/header"))?;
    let params = header
        .create_group("parameters")
        .map_err(e("/header/parameters"))?;
    for (k, v) in &snap.meta.parameters {
        put_str(&params, k, v).map_err(e(&format!("/header/parameters/{k}")))?;
    }

    let particles = file.create_group("particles").map_err(e("/particles"))?;
    let batch = snap.batch();
    for (field, col) in batch.schema().fields().iter().zip(batch.columns()) {
        let name = field.name();
        let object = format!("/particles/{name}");
        let any = col.as_any();
        let r = if let Some(a) = any.downcast_ref::<Float64Array>() {
            write_column(&particles, name, a.values(), opts)
        } else if let Some(a) = any.downcast_ref::<UInt64Array>() {
            write_column(&particles, name, a.values(), opts)
        } else if let Some(a) = any.downcast_ref::<Int8Array>() {
            write_column(&particles, name, a.values(), opts)
        } else {
            return Err(Error::Invalid(format!(
                "column `{name}` has no native type"
            )));
        };
        r.map_err(e(&object))?;
    }
    if !snap.meta.sinks.is_empty() {
        let sinks = file.create_group("sinks").map_err(e("/sinks"))?;
        for (k, name) in SINK_FIELDS.iter().enumerate() {
            let v: Vec<f64> = snap.meta.sinks.iter().map(|s| sink_field(s, k)).collect();
            write_column(&sinks, name, &v, opts).map_err(e(&format!("/sinks/{name}")))?;
        }
    }
    file.flush().map_err(e("/"))?;
    Ok(())
}

fn sink_field(s: &Sink, k: usize) -> f64 {
    match k {
        0..=2 => s.pos[k],
        3..=5 => s.vel[k - 3],
        6 => s.m,
        7 => s.h_acc,
        _ => s.h_soft,
    }
}

fn write_column<T: H5Type>(
    g: &Group,
    name: &str,
    v: &[T],
    opts: &super::WriteOptions,
) -> hdf5::Result<()> {
    let chunk = v.len().clamp(1, CHUNK);
    let b = g.new_dataset_builder().with_data(v).chunk(chunk);
    let b = match opts.compression {
        Some(level) => b.shuffle().deflate(level.min(9)),
        None => b,
    };
    b.create(name)?;
    Ok(())
}

fn write_meta(h: &Location, m: &Meta) -> hdf5::Result<()> {
    put_f64(h, "time", m.time)?;
    put_f64(h, "G", m.g)?;
    if let Some(v) = m.hfact {
        put_f64(h, "hfact", v)?;
    }
    if let Some(v) = m.m_star {
        put_f64(h, "m_star", v)?;
    }
    if let Some(u) = m.units {
        put_f64(h, "udist", u.udist)?;
        put_f64(h, "umass", u.umass)?;
        put_f64(h, "utime", u.utime)?;
    }
    if let Some(eos) = m.eos {
        put_f64(h, "eos_cs0", eos.cs0())?;
        put_f64(h, "eos_q", eos.q())?;
        put_f64(h, "eos_r0", eos.r0())?;
        put_f64(h, "eos_r_min", eos.r_min())?;
        put_str(h, "eos_radius", eos.geometry().as_str())?;
    }
    if let Some(av) = &m.av {
        put_str(h, "av_kind", &av.kind)?;
        put_f64(h, "av_alpha", av.alpha)?;
        if let Some(b) = av.beta {
            put_f64(h, "av_beta", b)?;
        }
    }
    put_u64(h, "accreted_count", m.accreted.count)?;
    put_f64(h, "accreted_mass", m.accreted.mass)?;
    put_f64s(h, "accreted_momentum", &m.accreted.momentum)?;
    put_f64s(h, "accreted_angular_momentum", &m.accreted.angular_momentum)?;
    put_str(h, "source_format", m.source_format.name())?;
    put_str(h, "provenance", &m.provenance)?;
    Ok(())
}

/// Reads a native snapshot.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Snapshot> {
    read_rows(path, opts, &|n| 0..n).map(|(snap, _, _)| snap)
}

/// [`read`] of the particles `rows(n)` of the file's `n` (of a part,
/// [`crate::io::read_part`]), with the whole header; returns it, the index
/// of its first particle and the file's particle count.
pub(crate) fn read_rows(
    path: &Path,
    opts: &ReadOptions,
    rows: &dyn Fn(usize) -> std::ops::Range<usize>,
) -> Result<(Snapshot, usize, usize)> {
    let f = H5::open(path)?;
    match f.attr_string(&f.file, FORMAT_ATTR)?.as_deref() {
        Some("snapshot") => {}
        _ => return Err(f.invalid(format!("no `{FORMAT_ATTR}` = \"snapshot\" root attribute"))),
    }
    let version = f
        .attr_f64(&f.file, "format_version")?
        .ok_or_else(|| f.invalid("no `format_version` root attribute"))?;
    if version != FORMAT_VERSION as f64 {
        return Err(f.invalid(format!(
            "format_version {version} is not supported (this discdiag reads {FORMAT_VERSION})"
        )));
    }
    let header = f.group("header")?;
    let meta = read_meta(&f, &header)?;

    let particles = f.group("particles")?;
    let n = f.dataset(&particles, "x")?.size();
    let rows = rows(n);
    let mut cols: Vec<(&str, ArrayRef)> = Vec::new();
    for name in CANONICAL {
        if !opts.wants(name) {
            continue;
        }
        let Ok(ds) = particles.dataset(name) else {
            if crate::snapshot::REQUIRED.contains(&name) {
                return Err(f.invalid(format!("missing dataset `/particles/{name}`")));
            }
            continue;
        };
        let array: ArrayRef = match name {
            "id" => std::sync::Arc::new(UInt64Array::from(f.read_1d_rows::<u64>(
                &ds,
                n,
                rows.clone(),
            )?)),
            "itype" => std::sync::Arc::new(Int8Array::from(f.read_1d_rows::<i8>(
                &ds,
                n,
                rows.clone(),
            )?)),
            _ => std::sync::Arc::new(Float64Array::from(f.read_1d_rows::<f64>(
                &ds,
                n,
                rows.clone(),
            )?)),
        };
        cols.push((name, array));
    }
    let snap = Snapshot::from_arrays(cols, meta)?;
    Ok((snap, rows.start, n))
}

fn read_meta(f: &H5, h: &Group) -> Result<Meta> {
    let req = |name: &str| {
        f.attr_f64(h, name)?
            .ok_or_else(|| f.invalid(format!("missing attribute `/header/{name}`")))
    };
    let units = match (
        f.attr_f64(h, "udist")?,
        f.attr_f64(h, "umass")?,
        f.attr_f64(h, "utime")?,
    ) {
        (Some(udist), Some(umass), Some(utime)) => Some(Units {
            udist,
            umass,
            utime,
        }),
        _ => None,
    };
    let eos = match (f.attr_f64(h, "eos_cs0")?, f.attr_f64(h, "eos_q")?) {
        (Some(cs0), Some(q)) => {
            let r = f.attr_string(h, "eos_radius")?.unwrap_or_default();
            let radius: RadiusGeometry = r
                .parse()
                .map_err(|_| f.invalid(format!("`/header/eos_radius` = {r:?} is unknown")))?;
            let eos = match (f.attr_f64(h, "eos_r0")?, f.attr_f64(h, "eos_r_min")?) {
                (Some(r0), Some(r_min)) => LocallyIsothermal::new(cs0, q, r0, radius, r_min)
                    .map_err(|e| f.invalid(format!("header: {e}"))),
                _ => header_eos(cs0, q, radius).map_err(|e| f.invalid(e.to_string())),
            };
            Some(eos?)
        }
        _ => None,
    };
    let av = match (f.attr_string(h, "av_kind")?, f.attr_f64(h, "av_alpha")?) {
        (Some(kind), Some(alpha)) => Some(Viscosity {
            kind,
            alpha,
            beta: f.attr_f64(h, "av_beta")?,
        }),
        _ => None,
    };
    let vec3 = |name: &str| -> Result<[f64; 3]> {
        let v = f.attr_f64s(h, name)?.unwrap_or_default();
        v.try_into()
            .map_err(|_| f.invalid(format!("attribute `/header/{name}` is not 3 numbers")))
    };
    let accreted = Accreted {
        count: h
            .attr("accreted_count")
            .and_then(|a| a.read_scalar::<u64>())
            .map_err(|e| f.err("/header/accreted_count", e))?,
        mass: req("accreted_mass")?,
        momentum: vec3("accreted_momentum")?,
        angular_momentum: vec3("accreted_angular_momentum")?,
    };
    let source = f.attr_string(h, "source_format")?.unwrap_or_default();
    Ok(Meta {
        time: req("time")?,
        units,
        g: req("G")?,
        m_star: f.attr_f64(h, "m_star")?,
        eos,
        av,
        hfact: f.attr_f64(h, "hfact")?,
        accreted,
        sinks: read_sinks(f)?,
        source_format: SourceFormat::parse(&source)
            .ok_or_else(|| f.invalid(format!("`/header/source_format` = {source:?} is unknown")))?,
        provenance: f.attr_string(h, "provenance")?.unwrap_or_default(),
        parameters: read_parameters(f, h)?,
    })
}

fn read_parameters(f: &H5, h: &Group) -> Result<std::collections::BTreeMap<String, String>> {
    let Ok(g) = h.group("parameters") else {
        return Ok(Default::default());
    };
    let names = g.attr_names().map_err(|e| f.err("/header/parameters", e))?;
    names
        .into_iter()
        .map(|k| {
            let v = f.attr_string(&g, &k)?.ok_or_else(|| {
                f.invalid(format!(
                    "attribute `/header/parameters/{k}` is not a string"
                ))
            })?;
            Ok((k, v))
        })
        .collect()
}

fn read_sinks(f: &H5) -> Result<Vec<Sink>> {
    let Ok(g) = f.file.group("sinks") else {
        return Ok(Vec::new());
    };
    let n = f.dataset(&g, "x")?.size();
    let cols = SINK_FIELDS
        .iter()
        .map(|name| f.read_1d::<f64>(&f.dataset(&g, name)?, n))
        .collect::<Result<Vec<_>>>()?;
    Ok((0..n)
        .map(|i| Sink {
            pos: [cols[0][i], cols[1][i], cols[2][i]],
            vel: [cols[3][i], cols[4][i], cols[5][i]],
            m: cols[6][i],
            h_acc: cols[7][i],
            h_soft: cols[8][i],
        })
        .collect())
}
