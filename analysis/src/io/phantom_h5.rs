//! Phantom dumps converted to HDF5 by `phantom2hdf5`.
//!
//! Layout: group `header` with one dataset per header tag (scalars, arrays of
//! 8 for `massoftype` and `npartoftype`), group `particles` with `xyz` and
//! `vxyz` (N x 3), `h` (float32, negative for accreted particles), `iorig`,
//! optional `itype`, and group `sinks`. The values are those of the native
//! dump, so the same conventions apply ([`super::phantom::assemble`]).

use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;

use super::ReadOptions;
use super::h5::H5;
use super::phantom::{self, HeaderLookup, RawParticles};
use super::phantom_dump::ArrayData;
use crate::error::Result;
use crate::meta::{Sink, SourceFormat};
use crate::snapshot::Snapshot;

/// The `header` group, every dataset read as numbers.
struct Header(HashMap<String, Vec<f64>>);

impl HeaderLookup for Header {
    fn value(&self, tag: &str) -> Option<f64> {
        self.0.get(tag).and_then(|v| v.first().copied())
    }

    fn values(&self, tag: &str) -> Option<Vec<f64>> {
        self.0.get(tag).cloned()
    }

    fn all(&self) -> Vec<(String, Vec<f64>)> {
        self.0.iter().map(|(k, v)| (k.clone(), v.clone())).collect()
    }
}

fn read_header(f: &H5) -> Result<Header> {
    let g = f.group("header")?;
    let mut map = HashMap::new();
    for name in g.member_names().map_err(|e| f.err("/header", e))? {
        // Non-numeric entries (strings) are not header values we use.
        if let Ok(v) = g.dataset(&name).and_then(|d| d.read_raw::<f64>()) {
            map.insert(name, v);
        }
    }
    Ok(Header(map))
}

/// Reads a `phantom2hdf5` file.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Snapshot> {
    read_rows(path, opts, &|n| 0..n).map(|(snap, _, _)| snap)
}

/// Reads the `part`-th of `parts` contiguous ranges of the particles of a
/// `phantom2hdf5` file ([`crate::io::native::part_rows`], the split of a
/// native snapshot), a hyperslab of every particle dataset, with the whole
/// header and the sinks; returns it, the index in the file of its first
/// particle and the file's particle count. Its accreted particles (h <= 0)
/// are left out and counted in its [`crate::meta::Accreted`], which covers
/// this range only: the parts' totals sum to the file's.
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
    rows: &dyn Fn(usize) -> Range<usize>,
) -> Result<(Snapshot, usize, usize)> {
    let f = H5::open(path)?;
    let header = read_header(&f)?;
    let p = f.group("particles")?;
    let h_ds = f.dataset(&p, "h")?;
    let n = h_ds.size();
    if n == 0 {
        return Err(f.invalid("`/particles/h` is empty: the file holds no particles"));
    }
    let rows = rows(n);
    let h = f.read_1d_rows::<f64>(&h_ds, n, rows.clone())?;
    let xyz = f.read_nx3_rows(&f.dataset(&p, "xyz")?, n, rows.clone())?;
    let v = match p.dataset("vxyz") {
        Ok(ds) if opts.wants("vx") => Some(f.read_nx3_rows(&ds, n, rows.clone())?),
        _ => None,
    };
    let id = match p.dataset("iorig") {
        Ok(ds) if opts.wants("id") => {
            Some(phantom::ids(f.read_1d_rows::<i64>(&ds, n, rows.clone())?))
        }
        _ => None,
    };
    let itype = match p.dataset("itype") {
        Ok(ds) => Some(f.read_1d_rows::<i8>(&ds, n, rows.clone())?),
        Err(_) => None,
    };
    let sinks = read_sinks(&f)?;
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    let provenance = format!("phantom2hdf5 conversion of a Phantom dump ({name})");
    let snap = phantom::assemble(
        &header,
        RawParticles {
            total: n,
            first: rows.start,
            id,
            xyz,
            v,
            h: ArrayData::F8(h),
            itype,
            rho: None,
        },
        sinks,
        SourceFormat::PhantomHdf5,
        provenance,
        opts,
    )
    .map_err(|e| e.in_file(path))?;
    Ok((snap, rows.start, n))
}

fn read_sinks(f: &H5) -> Result<Vec<Sink>> {
    let Ok(g) = f.file.group("sinks") else {
        return Ok(Vec::new());
    };
    let Ok(xyz_ds) = g.dataset("xyz") else {
        return Ok(Vec::new());
    };
    let n = xyz_ds.shape().first().copied().unwrap_or(0);
    let xyz = f.read_nx3(&xyz_ds, n)?;
    let vel = match g.dataset("vxyz") {
        Ok(ds) => f.read_nx3(&ds, n)?,
        Err(_) => [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
    };
    let col = |name: &str| -> Result<Vec<f64>> {
        match g.dataset(name) {
            Ok(ds) => f.read_1d::<f64>(&ds, n),
            Err(_) => Ok(vec![0.0; n]),
        }
    };
    let (m, hacc, hsoft) = (col("m")?, col("h")?, col("hsoft")?);
    Ok((0..n)
        .map(|i| Sink {
            pos: [xyz[0][i], xyz[1][i], xyz[2][i]],
            vel: [vel[0][i], vel[1][i], vel[2][i]],
            m: m[i],
            h_acc: hacc[i],
            h_soft: hsoft[i],
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::phantom::tests::assert_parts_make_whole;

    /// The file Phantom's `phantom2hdf5` wrote (20000 particles).
    fn fixture() -> &'static Path {
        Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/phantom/disc20k_00000.h5"
        ))
    }

    /// The parts of K = 1..4 contiguous ranges (hyperslabs of every
    /// dataset) concatenate to the whole read, of the phantom2hdf5 fixture
    /// and of a copy of it in which every 997th particle is accreted (h < 0):
    /// their accreted totals sum to the whole's. The MPI split of so few
    /// particles gives them all to the last part.
    #[test]
    fn parts_concatenate_to_the_whole_read() {
        let dir = tempfile::tempdir().unwrap();
        let accreted = dir.path().join("accreted.h5");
        std::fs::copy(fixture(), &accreted).unwrap();
        {
            let f = hdf5::File::with_options()
                .with_fapl(|p| p.file_locking(false))
                .open_rw(&accreted)
                .unwrap();
            let ds = f.dataset("particles/h").unwrap();
            let mut h = ds.read_raw::<f32>().unwrap();
            h.iter_mut().step_by(997).for_each(|h| *h = -*h);
            ds.write_raw(&h).unwrap();
        }
        let opts = ReadOptions::default();
        for path in [fixture(), accreted.as_path()] {
            let whole = read(path, &opts).unwrap();
            let n = 20_000;
            for parts in 1..=4 {
                let split: Vec<(Snapshot, usize, usize)> = (0..parts)
                    .map(|k| {
                        read_rows(path, &opts, &|n| n * k / parts..n * (k + 1) / parts).unwrap()
                    })
                    .collect();
                for (k, (_, first, total)) in split.iter().enumerate() {
                    assert_eq!((*first, *total), (n * k / parts, n));
                }
                let snaps: Vec<Snapshot> = split.into_iter().map(|(s, _, _)| s).collect();
                assert_parts_make_whole(&whole, &snaps);
                let snaps: Vec<Snapshot> = (0..parts)
                    .map(|k| read_part(path, &opts, k, parts).unwrap().0)
                    .collect();
                assert_eq!(snaps[parts - 1].len(), whole.len());
                assert_parts_make_whole(&whole, &snaps);
            }
        }
        let whole = read(&accreted, &opts).unwrap();
        assert_eq!((whole.len(), whole.meta.accreted.count), (19_979, 21));
    }

    /// The shared phantom2hdf5 fixture with its `npartoftype` changed from
    /// 20000 to 19999 gas particles is refused, naming both counts.
    #[test]
    fn a_wrong_npartoftype_is_refused() {
        let fixture = fixture();
        assert_eq!(
            read(fixture, &ReadOptions::default()).unwrap().len(),
            20_000
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("wrong.h5");
        std::fs::copy(fixture, &path).unwrap();
        {
            let f = hdf5::File::with_options()
                .with_fapl(|p| p.file_locking(false))
                .open_rw(&path)
                .unwrap();
            let ds = f.dataset("header/npartoftype").unwrap();
            let mut counts = ds.read_raw::<i64>().unwrap();
            counts[0] -= 1;
            ds.write_raw(&counts).unwrap();
        }
        let e = read(&path, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("npartoftype sums to 19999, the particle arrays hold 20000"),
            "{e}"
        );
    }
}
