//! GADGET-2/3/4 and SWIFT HDF5 snapshots (gas, `PartType0`).
//!
//! Read: `Header` attributes (`NumPart_ThisFile`, `MassTable`, `Time`),
//! `PartType0/{Coordinates, Velocities, ParticleIDs, Masses, SmoothingLength,
//! Density}` (SWIFT's plural names `SmoothingLengths`, `Densities` too), the
//! mass from `MassTable[0]` when there is no `Masses` dataset, and units
//! (GADGET-4 `Parameters/UnitLength_in_cm, UnitMass_in_g,
//! UnitVelocity_in_cm_per_s`; SWIFT `Units/Unit length in cgs (U_L)` ...).
//!
//! Smoothing lengths are converted to this project's cubic-spline h, whose
//! kernel support is 2h:
//! - GADGET stores the support radius itself, so h = `SmoothingLength` / 2;
//! - SWIFT stores its own h, with support gamma h where gamma is the
//!   `HydroScheme` attribute `Kernel gamma` (1.825742 for the cubic spline in
//!   3D), so h = gamma `SmoothingLengths` / 2.
//!
//! The conversion applied is recorded in the snapshot's provenance.

use std::ops::Range;
use std::path::Path;

use hdf5::Group;

use super::ReadOptions;
use super::h5::H5;
use crate::error::Result;
use crate::meta::{Meta, SourceFormat, Units};
use crate::snapshot::{Columns, Snapshot};

/// Newton's constant in cgs, for G in code units.
const G_CGS: f64 = 6.674_30e-8;

/// The first dataset of `g` among `names`.
fn first_dataset(g: &Group, names: &[&str]) -> Option<hdf5::Dataset> {
    names.iter().find_map(|n| g.dataset(n).ok())
}

/// The units of the file: SWIFT's `/Units` group, else GADGET's unit
/// attributes in `/Parameters` or `/Header`; `None` when none are complete.
fn units(f: &H5) -> Result<Option<Units>> {
    if let Ok(u) = f.file.group("Units") {
        let l = f.attr_f64(&u, "Unit length in cgs (U_L)")?;
        let m = f.attr_f64(&u, "Unit mass in cgs (U_M)")?;
        let t = f.attr_f64(&u, "Unit time in cgs (U_t)")?;
        return Ok(l.zip(m).zip(t).map(|((l, m), t)| Units {
            udist: l,
            umass: m,
            utime: t,
        }));
    }
    for g in ["Parameters", "Header"] {
        let Ok(g) = f.file.group(g) else { continue };
        let l = f.attr_f64(&g, "UnitLength_in_cm")?;
        let m = f.attr_f64(&g, "UnitMass_in_g")?;
        let v = f.attr_f64(&g, "UnitVelocity_in_cm_per_s")?;
        if let (Some(l), Some(m), Some(v)) = (l, m, v) {
            return Ok(Some(Units {
                udist: l,
                umass: m,
                utime: l / v,
            }));
        }
    }
    Ok(None)
}

/// Reads a GADGET or SWIFT snapshot; the file says which conventions
/// apply.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Snapshot> {
    read_rows(path, opts, &|n| 0..n).map(|(snap, _, _)| snap)
}

/// Reads the `part`-th of `parts` contiguous ranges of the gas particles of
/// a GADGET or SWIFT snapshot ([`crate::io::native::part_rows`], the split
/// of a native snapshot), a hyperslab of every `PartType0` dataset, with
/// the whole header; returns it, the index in the file of its first
/// particle and the file's gas particle count.
pub fn read_part(
    path: &Path,
    opts: &ReadOptions,
    part: usize,
    parts: usize,
) -> Result<(Snapshot, usize, usize)> {
    read_rows(path, opts, &|n| super::native::part_rows(n, part, parts))
}

/// [`read_part`] of the gas particles `rows(n)` of the file's `n`.
pub fn read_rows(
    path: &Path,
    opts: &ReadOptions,
    rows: &dyn Fn(usize) -> Range<usize>,
) -> Result<(Snapshot, usize, usize)> {
    let f = H5::open(path)?;
    let swift = f.file.group("HydroScheme").is_ok();
    let header = f.group("Header")?;
    let counts = f
        .attr_f64s(&header, "NumPart_ThisFile")?
        .ok_or_else(|| f.invalid("missing attribute `/Header/NumPart_ThisFile`"))?;
    let n_gas = counts.first().copied().unwrap_or(0.0);
    if n_gas < 1.0 {
        return Err(f.invalid(format!(
            "`/Header/NumPart_ThisFile` gives {n_gas} gas particles: nothing to read"
        )));
    }
    let n = n_gas as usize;
    let rows = rows(n);
    let gas = f.group("PartType0")?;
    let xyz = f.read_nx3_rows(&f.dataset(&gas, "Coordinates")?, n, rows.clone())?;
    let v = match gas.dataset("Velocities") {
        Ok(ds) if opts.wants("vx") => Some(f.read_nx3_rows(&ds, n, rows.clone())?),
        _ => None,
    };
    let id = match gas.dataset("ParticleIDs") {
        Ok(ds) if opts.wants("id") => Some(f.read_1d_rows::<u64>(&ds, n, rows.clone())?),
        _ => None,
    };
    let m = match gas.dataset("Masses") {
        Ok(ds) => f.read_1d_rows::<f64>(&ds, n, rows.clone())?,
        Err(_) => {
            let table = f.attr_f64s(&header, "MassTable")?.unwrap_or_default();
            match table.first() {
                Some(&m0) if m0 > 0.0 => vec![m0; rows.len()],
                _ => {
                    return Err(f.invalid(
                        "no `/PartType0/Masses` dataset and `/Header/MassTable[0]` is not positive",
                    ));
                }
            }
        }
    };
    let h_ds = first_dataset(&gas, &["SmoothingLength", "SmoothingLengths"])
        .ok_or_else(|| f.invalid("missing dataset `/PartType0/SmoothingLength`"))?;
    let mut h = f.read_1d_rows::<f64>(&h_ds, n, rows.clone())?;
    let conversion = if swift {
        let scheme = f.group("HydroScheme")?;
        let gamma = f.attr_f64(&scheme, "Kernel gamma")?.ok_or_else(|| {
            f.invalid("missing attribute `/HydroScheme/Kernel gamma`: cannot convert h")
        })?;
        h.iter_mut().for_each(|v| *v *= 0.5 * gamma);
        format!("h = {gamma} * SmoothingLengths / 2 (SWIFT h, kernel gamma {gamma})")
    } else {
        h.iter_mut().for_each(|v| *v *= 0.5);
        "h = SmoothingLength / 2 (GADGET stores the kernel support radius)".to_string()
    };
    let rho = match first_dataset(&gas, &["Density", "Densities"]) {
        Some(ds) if opts.wants("rho") => Some(f.read_1d_rows::<f64>(&ds, n, rows.clone())?),
        _ => None,
    };
    let a = match first_dataset(&gas, &["Acceleration", "Accelerations"]) {
        Some(ds) if opts.wants("ax") => Some(f.read_nx3_rows(&ds, n, rows.clone())?),
        _ => None,
    };
    let units = units(&f)?;
    let g = units.map_or(1.0, |u| {
        G_CGS * u.umass * u.utime * u.utime / u.udist.powi(3)
    });
    let format = if swift {
        SourceFormat::Swift
    } else {
        SourceFormat::Gadget
    };
    let meta = Meta {
        time: f.attr_f64(&header, "Time")?.unwrap_or(0.0),
        units,
        g,
        source_format: format,
        provenance: format!("{} HDF5 snapshot; {conversion}", format.name()),
        ..Meta::default()
    };
    let [x, y, z] = xyz;
    let snap = Snapshot::from_columns(
        Columns {
            id,
            x,
            y,
            z,
            v,
            m,
            h,
            rho,
            a,
            itype: None,
        },
        meta,
    )
    .map_err(|e| e.in_file(path))?;
    Ok((snap, rows.start, n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::phantom::tests::assert_parts_make_whole;

    /// The parts of K = 1..4 contiguous ranges (hyperslabs of every
    /// `PartType0` dataset, the masses of GADGET's `MassTable`)
    /// concatenate to the whole read, of the GADGET and SWIFT fixtures
    /// h5py wrote; the MPI split of so few particles gives them all to the
    /// last part.
    #[test]
    fn parts_concatenate_to_the_whole_read() {
        let opts = ReadOptions::default();
        for file in ["gadget/disc2k_gadget.hdf5", "swift/disc2k_swift.hdf5"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../fixtures")
                .join(file);
            let whole = read(&path, &opts).unwrap();
            let n = 2_000;
            assert_eq!(whole.len(), n);
            for parts in 1..=4 {
                let split: Vec<(Snapshot, usize, usize)> = (0..parts)
                    .map(|k| {
                        read_rows(&path, &opts, &|n| n * k / parts..n * (k + 1) / parts).unwrap()
                    })
                    .collect();
                for (k, (_, first, total)) in split.iter().enumerate() {
                    assert_eq!((*first, *total), (n * k / parts, n), "{file}");
                }
                let snaps: Vec<Snapshot> = split.into_iter().map(|(s, _, _)| s).collect();
                assert_parts_make_whole(&whole, &snaps);
                let snaps: Vec<Snapshot> = (0..parts)
                    .map(|k| read_part(&path, &opts, k, parts).unwrap().0)
                    .collect();
                assert_eq!(snaps[parts - 1].len(), n);
                assert_parts_make_whole(&whole, &snaps);
            }
        }
    }
}
