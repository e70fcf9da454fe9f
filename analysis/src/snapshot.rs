//! The particle table: an Arrow record batch in the canonical schema.
//!
//! Canonical columns (Arrow names and types): `id` (u64), `x y z` (f64),
//! `vx vy vz` (f64), `m` (f64), `h` (f64, the cubic-spline smoothing length
//! with support 2h), and where the file holds them `rho`, `ax ay az` (f64) and
//! `itype` (i8, Phantom's particle type). `x y z m h` are always present;
//! the other columns only when the source holds them: readers never invent a
//! column.

use std::sync::Arc;

use arrow_array::{
    Array, ArrayRef, Float64Array, Int8Array, RecordBatch, RecordBatchOptions, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::meta::Meta;

/// Canonical column names, in table order.
pub const CANONICAL: [&str; 14] = [
    "id", "x", "y", "z", "vx", "vy", "vz", "m", "h", "rho", "ax", "ay", "az", "itype",
];

/// Columns every snapshot holds.
pub const REQUIRED: [&str; 5] = ["x", "y", "z", "m", "h"];

/// Arrow type of a canonical column, `None` for a name outside the schema.
pub fn canonical_type(name: &str) -> Option<DataType> {
    match name {
        "id" => Some(DataType::UInt64),
        "itype" => Some(DataType::Int8),
        n if CANONICAL.contains(&n) => Some(DataType::Float64),
        _ => None,
    }
}

/// Particle columns as plain vectors, the form readers and the simulator
/// produce; [`Snapshot::from_columns`] turns them into a record batch without
/// copying.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Columns {
    /// Permanent particle identifiers.
    pub id: Option<Vec<u64>>,
    /// Positions.
    pub x: Vec<f64>,
    /// Positions.
    pub y: Vec<f64>,
    /// Positions.
    pub z: Vec<f64>,
    /// Velocities, as a triple, when the file holds them.
    pub v: Option<[Vec<f64>; 3]>,
    /// Masses.
    pub m: Vec<f64>,
    /// Cubic-spline smoothing lengths (kernel support 2h).
    pub h: Vec<f64>,
    /// Densities.
    pub rho: Option<Vec<f64>>,
    /// Accelerations, as a triple.
    pub a: Option<[Vec<f64>; 3]>,
    /// Particle types (Phantom's `itype`).
    pub itype: Option<Vec<i8>>,
}

impl Columns {
    /// Keeps only the particles whose `keep` flag is set, compacting every
    /// column in place (no second copy of the table).
    pub fn retain(&mut self, keep: &[bool]) {
        fn compact<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut w = 0;
            for r in 0..v.len() {
                if keep[r] {
                    v[w] = v[r];
                    w += 1;
                }
            }
            v.truncate(w);
        }
        if let Some(id) = &mut self.id {
            compact(id, keep);
        }
        for c in [
            &mut self.x,
            &mut self.y,
            &mut self.z,
            &mut self.m,
            &mut self.h,
        ] {
            compact(c, keep);
        }
        for triple in [&mut self.v, &mut self.a].into_iter().flatten() {
            for c in triple.iter_mut() {
                compact(c, keep);
            }
        }
        if let Some(rho) = &mut self.rho {
            compact(rho, keep);
        }
        if let Some(t) = &mut self.itype {
            compact(t, keep);
        }
    }
}

/// A snapshot: particles (an Arrow record batch in the canonical schema) and
/// their [`Meta`].
#[derive(Clone, Debug)]
pub struct Snapshot {
    batch: RecordBatch,
    /// Time, units, EOS, viscosity, accreted totals, sinks, provenance.
    pub meta: Meta,
}

/// Values per task of the parallel scans over a column.
const SCAN_CHUNK: usize = 1 << 16;

/// Whether `ok` holds for every value, in a form the compiler vectorises (a
/// branch-free fold per block, so the scan runs at memory bandwidth).
fn all(v: &[f64], ok: impl Fn(f64) -> bool) -> bool {
    v.chunks(512)
        .all(|c| c.iter().fold(true, |all, &x| all & ok(x)))
}

/// The range of no values: the identity of [`join_ranges`].
pub const EMPTY_RANGE: (f64, f64) = (f64::INFINITY, f64::NEG_INFINITY);

/// The smallest range holding both.
pub fn join_ranges((lo, hi): (f64, f64), (a, b): (f64, f64)) -> (f64, f64) {
    (lo.min(a), hi.max(b))
}

/// Smallest and largest of `v` ([`EMPTY_RANGE`] when empty), in a form the
/// compiler vectorises.
pub fn range_of(v: &[f64]) -> (f64, f64) {
    v.iter().fold(EMPTY_RANGE, |r, &x| join_ranges(r, (x, x)))
}

/// Whether `h` is a valid smoothing length: positive and finite (NaN fails
/// both comparisons, and they vectorise).
fn valid_h(h: f64) -> bool {
    (h > 0.0) & (h <= f64::MAX)
}

/// Checks the values of float column `name`: every value finite and, for `h`
/// and `m`, positive. This is the one value check of every snapshot, run by
/// [`Snapshot::new`] once over each column (the columns in parallel); the
/// error names the first particle that fails.
fn check_values(name: &str, values: &[f64]) -> Result<()> {
    // One vectorised pass; NaN fails both comparisons.
    let positive = name == "h" || name == "m";
    let ok = if positive {
        all(values, valid_h)
    } else {
        all(values, |x| x.abs() <= f64::MAX)
    };
    if ok {
        return Ok(());
    }
    let bad = |x: f64| !x.is_finite() || (positive && x <= 0.0);
    let particle = values.iter().position(|&x| bad(x)).unwrap_or(0);
    let v = values[particle];
    Err(Error::Invalid(if v.is_finite() {
        let what = if name == "h" {
            "smoothing length"
        } else {
            "mass"
        };
        format!("column `{name}`: particle {particle} has the non-positive {what} {v}")
    } else {
        format!("column `{name}`: particle {particle} has the non-finite value {v}")
    }))
}

/// Checks one column against the canonical schema: known name, canonical
/// type, no nulls, finite floats and positive `h` and `m`.
fn check_column(name: &str, dtype: &DataType, col: &ArrayRef) -> Result<()> {
    let want = canonical_type(name)
        .ok_or_else(|| Error::Invalid(format!("column `{name}` is not in the schema")))?;
    if dtype != &want {
        return Err(Error::Invalid(format!(
            "column `{name}` has type {dtype}, expected {want}"
        )));
    }
    if col.null_count() > 0 {
        return Err(Error::Invalid(format!("column `{name}` has null values")));
    }
    match col.as_any().downcast_ref::<Float64Array>() {
        Some(f) => check_values(name, f.values()),
        None => Ok(()),
    }
}

fn f64_array(v: Vec<f64>) -> ArrayRef {
    Arc::new(Float64Array::from(v))
}

impl Snapshot {
    /// Builds a snapshot from column vectors (moved, not copied) and validates
    /// it as [`Snapshot::new`] does.
    pub fn from_columns(c: Columns, meta: Meta) -> Result<Self> {
        let mut cols: Vec<(&str, ArrayRef)> = Vec::with_capacity(CANONICAL.len());
        if let Some(id) = c.id {
            cols.push(("id", Arc::new(UInt64Array::from(id))));
        }
        cols.push(("x", f64_array(c.x)));
        cols.push(("y", f64_array(c.y)));
        cols.push(("z", f64_array(c.z)));
        if let Some([vx, vy, vz]) = c.v {
            cols.push(("vx", f64_array(vx)));
            cols.push(("vy", f64_array(vy)));
            cols.push(("vz", f64_array(vz)));
        }
        cols.push(("m", f64_array(c.m)));
        cols.push(("h", f64_array(c.h)));
        if let Some(rho) = c.rho {
            cols.push(("rho", f64_array(rho)));
        }
        if let Some([ax, ay, az]) = c.a {
            cols.push(("ax", f64_array(ax)));
            cols.push(("ay", f64_array(ay)));
            cols.push(("az", f64_array(az)));
        }
        if let Some(t) = c.itype {
            cols.push(("itype", Arc::new(Int8Array::from(t))));
        }
        Self::from_arrays(cols, meta)
    }

    /// Builds a snapshot from named Arrow arrays in any order; they are put in
    /// canonical order and validated.
    pub fn from_arrays(mut cols: Vec<(&str, ArrayRef)>, meta: Meta) -> Result<Self> {
        cols.sort_by_key(|(n, _)| CANONICAL.iter().position(|c| c == n));
        let n = cols.first().map_or(0, |(_, a)| a.len());
        let fields: Vec<Field> = cols
            .iter()
            .map(|(name, a)| Field::new(*name, a.data_type().clone(), false))
            .collect();
        for (name, a) in &cols {
            if a.len() != n {
                return Err(Error::Invalid(format!(
                    "column `{name}` has {} values, expected {n}",
                    a.len()
                )));
            }
        }
        let schema = Arc::new(Schema::new(fields));
        let arrays = cols.into_iter().map(|(_, a)| a).collect();
        let batch = RecordBatch::try_new_with_options(
            schema,
            arrays,
            &RecordBatchOptions::new().with_row_count(Some(n)),
        )
        .map_err(|e| Error::Invalid(e.to_string()))?;
        Self::new(batch, meta)
    }

    /// Wraps a record batch, checking that it follows the canonical schema:
    /// the required columns are there, every column has its canonical type,
    /// no column has nulls, every float is finite and every `h` is positive.
    pub fn new(batch: RecordBatch, meta: Meta) -> Result<Self> {
        meta.check()?;
        let schema = batch.schema();
        for req in REQUIRED {
            if schema.column_with_name(req).is_none() {
                return Err(Error::MissingColumn(req.to_string()));
            }
        }
        schema
            .fields()
            .par_iter()
            .zip(batch.columns())
            .try_for_each(|(field, col)| check_column(field.name(), field.data_type(), col))?;
        Ok(Snapshot { batch, meta })
    }

    /// The particle table.
    pub fn batch(&self) -> &RecordBatch {
        &self.batch
    }

    /// Number of (gas) particles.
    pub fn len(&self) -> usize {
        self.batch.num_rows()
    }

    /// Whether the snapshot holds no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Names of the columns present, in table order.
    pub fn column_names(&self) -> Vec<String> {
        self.batch
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect()
    }

    /// Whether the column `name` is present.
    pub fn has(&self, name: &str) -> bool {
        self.batch.schema().column_with_name(name).is_some()
    }

    /// The values of a float column, or [`Error::MissingColumn`].
    pub fn f64s(&self, name: &str) -> Result<&[f64]> {
        self.batch
            .column_by_name(name)
            .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
            .map(|a| a.values().as_ref())
            .ok_or_else(|| Error::MissingColumn(name.to_string()))
    }

    /// The particle ids, or [`Error::MissingColumn`].
    pub fn ids(&self) -> Result<&[u64]> {
        self.batch
            .column_by_name("id")
            .and_then(|c| c.as_any().downcast_ref::<UInt64Array>())
            .map(|a| a.values().as_ref())
            .ok_or_else(|| Error::MissingColumn("id".to_string()))
    }

    /// The particle types, when present.
    pub fn itypes(&self) -> Option<&[i8]> {
        self.batch
            .column_by_name("itype")
            .and_then(|c| c.as_any().downcast_ref::<Int8Array>())
            .map(|a| a.values().as_ref())
    }

    /// A snapshot with only the named columns (the required ones are always
    /// kept); asking for a column that is not present is an error.
    pub fn project(&self, names: &[&str]) -> Result<Snapshot> {
        let schema = self.batch.schema();
        let mut idx = Vec::new();
        for (i, f) in schema.fields().iter().enumerate() {
            if REQUIRED.contains(&f.name().as_str()) || names.contains(&f.name().as_str()) {
                idx.push(i);
            }
        }
        if let Some(missing) = names.iter().find(|n| schema.column_with_name(n).is_none()) {
            return Err(Error::MissingColumn(missing.to_string()));
        }
        let batch = self
            .batch
            .project(&idx)
            .map_err(|e| Error::Invalid(e.to_string()))?;
        Ok(Snapshot {
            batch,
            meta: self.meta.clone(),
        })
    }

    /// Particle mass if all particles share one, else `None`.
    pub fn common_mass(&self) -> Option<f64> {
        let m = self.f64s("m").ok()?;
        let first = *m.first()?;
        m.par_chunks(SCAN_CHUNK)
            .all(|c| all(c, |v| v == first))
            .then_some(first)
    }

    /// Smallest and largest smoothing length, `None` when empty.
    pub fn h_range(&self) -> Option<(f64, f64)> {
        let h = self.f64s("h").ok()?;
        (!h.is_empty()).then(|| {
            h.par_chunks(SCAN_CHUNK)
                .map(range_of)
                .reduce(|| EMPTY_RANGE, join_ranges)
        })
    }

    /// Size in bytes of the particle columns.
    pub fn column_bytes(&self) -> usize {
        self.batch
            .columns()
            .iter()
            .map(|c| c.get_buffer_memory_size())
            .sum()
    }
}

/// Which run a snapshot comes from, as far as its header tells: the run's
/// id when the header records one (every snapshot of `discdiag simulate`),
/// else its particles counted with those accreted (a number accretion
/// leaves unchanged) and the seed of its initial conditions when recorded.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunIdentity {
    run_id: Option<String>,
    n: u64,
    seed: Option<String>,
}

impl RunIdentity {
    /// The identity of the run of `snap`.
    pub fn of(snap: &Snapshot) -> RunIdentity {
        let m = &snap.meta;
        RunIdentity {
            run_id: m.parameters.get(Meta::RUN_ID).cloned(),
            n: snap.len() as u64 + m.accreted.count,
            seed: m.parameters.get(Meta::SEED).cloned(),
        }
    }

    /// Why a snapshot of identity `other` is not of the run of `self`, if
    /// it is not.
    pub fn conflict(&self, other: &RunIdentity) -> Option<String> {
        if self.run_id.is_some() && other.run_id.is_some() {
            return self.recorded_conflict(other);
        }
        if self.n != other.n {
            return Some(format!(
                "N = {} (gas and accreted), not {}",
                other.n, self.n
            ));
        }
        self.recorded_conflict(other)
    }

    /// [`RunIdentity::conflict`] as far as the headers record it: the run
    /// ids when both have one, else the seeds when both have one.
    pub fn recorded_conflict(&self, other: &RunIdentity) -> Option<String> {
        if let (Some(a), Some(b)) = (&self.run_id, &other.run_id) {
            return (a != b).then(|| format!("run id {b}, not {a}"));
        }
        match (&self.seed, &other.seed) {
            (Some(a), Some(b)) if a != b => Some(format!("seed {b}, not {a}")),
            _ => None,
        }
    }
}

/// The run of a series' first snapshot, against which each later one is
/// checked: the time averages, D_T and Mdot_0(t) of snapshots of two runs
/// (particles followed by id across runs, accreted masses differenced)
/// measure nothing. Only what the headers record is compared (the run id,
/// else the seed): a particle count that changes may be particles a code
/// removed as accreted without counting them, which D_T follows.
#[derive(Default)]
pub struct OneRun {
    first: Option<(RunIdentity, std::path::PathBuf)>,
}

impl OneRun {
    /// An error naming `path` and the series' first snapshot when the
    /// header of `snap` (at `path`) records another run than the first's;
    /// the first snapshot seen sets the run.
    pub fn check(&mut self, path: &std::path::Path, snap: &Snapshot) -> Result<()> {
        let id = RunIdentity::of(snap);
        match &self.first {
            None => {
                self.first = Some((id, path.to_path_buf()));
                Ok(())
            }
            Some((first, first_path)) => match first.recorded_conflict(&id) {
                // A series that is not one, not a bad file: a Diagnostic
                // error (ValueError in Python), naming both files.
                Some(why) => Err(Error::Diagnostic(format!(
                    "{}: from another run than {} ({why}); give the snapshots of one run",
                    path.display(),
                    first_path.display()
                ))),
                None => Ok(()),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cols(n: usize) -> Columns {
        let f = |k: f64| (0..n).map(|i| k + i as f64).collect::<Vec<_>>();
        Columns {
            id: Some((1..=n as u64).collect()),
            x: f(0.0),
            y: f(1.0),
            z: f(2.0),
            v: None,
            m: vec![1e-3; n],
            h: f(0.5),
            ..Columns::default()
        }
    }

    #[test]
    fn h_range_and_common_mass_scan_the_columns() {
        let snap = |c| Snapshot::from_columns(c, Meta::default()).unwrap();
        // h of cols(3) is 0.5, 1.5, 2.5; every mass is 1e-3.
        assert_eq!(snap(cols(3)).h_range(), Some((0.5, 2.5)));
        assert_eq!(snap(cols(3)).common_mass(), Some(1e-3));
        let mut c = cols(3);
        c.m[2] = 2e-3;
        assert_eq!(snap(c).common_mass(), None);
    }

    #[test]
    fn columns_are_moved_not_copied() {
        let c = cols(10);
        let ptr = c.x.as_ptr();
        let s = Snapshot::from_columns(c, Meta::default()).unwrap();
        assert_eq!(s.f64s("x").unwrap().as_ptr(), ptr);
        assert_eq!(s.column_names(), ["id", "x", "y", "z", "m", "h"]);
    }

    #[test]
    fn non_finite_and_non_positive_h_are_rejected() {
        let mut c = cols(4);
        c.y[2] = f64::NAN;
        let e = Snapshot::from_columns(c, Meta::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "column `y`: particle 2 has the non-finite value NaN"
        );
        let mut c = cols(4);
        c.h[3] = 0.0;
        let e = Snapshot::from_columns(c, Meta::default()).unwrap_err();
        assert!(e.to_string().contains("particle 3"), "{e}");
    }

    #[test]
    fn retain_compacts_every_column() {
        let mut c = cols(5);
        c.retain(&[true, false, true, false, true]);
        assert_eq!(c.id.as_deref(), Some(&[1, 3, 5][..]));
        assert_eq!(c.x, [0.0, 2.0, 4.0]);
        assert_eq!(c.h, [0.5, 2.5, 4.5]);
    }

    #[test]
    fn projection_keeps_required_and_names_missing() {
        let s = Snapshot::from_columns(cols(3), Meta::default()).unwrap();
        let p = s.project(&[]).unwrap();
        assert_eq!(p.column_names(), ["x", "y", "z", "m", "h"]);
        assert_eq!(
            s.project(&["vx"]).unwrap_err().to_string(),
            "the snapshot has no column `vx`"
        );
    }
}
