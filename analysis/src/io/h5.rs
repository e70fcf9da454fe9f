//! Small HDF5 helpers shared by the HDF5-based readers and the native writer:
//! error mapping that names the file and object, typed attribute and dataset
//! access with the shape checks every reader needs.

use std::path::{Path, PathBuf};

use hdf5::types::VarLenUnicode;
use hdf5::{Dataset, Group, H5Type, Location};

use crate::error::{Error, Result};

/// The longest fixed-length string attribute read whole (HDF5 converts a
/// shorter one to this length).
const FIXED_STRING: usize = 1024;

/// An open HDF5 file together with its path, for error messages.
pub struct H5 {
    /// The file.
    pub file: hdf5::File,
    /// Its path.
    pub path: PathBuf,
}

impl H5 {
    /// Opens `path` read-only.
    pub fn open(path: &Path) -> Result<Self> {
        let file = open_file(path).map_err(|e| err(path, "/", e))?;
        Ok(H5 {
            file,
            path: path.to_path_buf(),
        })
    }

    /// The error for `object` of this file.
    pub fn err(&self, object: &str, source: hdf5::Error) -> Error {
        err(&self.path, object, source)
    }

    /// A format error naming this file.
    pub fn invalid(&self, what: impl Into<String>) -> Error {
        Error::format(&self.path, what)
    }

    /// The numeric array attribute `name` of `loc`: `None` when absent, an
    /// error naming it when it is there but not numbers.
    pub fn attr_f64s(&self, loc: &Location, name: &str) -> Result<Option<Vec<f64>>> {
        let Ok(a) = loc.attr(name) else {
            return Ok(None);
        };
        a.read_raw::<f64>()
            .map(Some)
            .map_err(|_| self.not_a(loc, name, "numeric", &a))
    }

    /// The numeric scalar attribute `name` of `loc` (or the first value of a
    /// numeric array): `None` when absent, an error naming it when it is
    /// there but not a number.
    pub fn attr_f64(&self, loc: &Location, name: &str) -> Result<Option<f64>> {
        match self.attr_f64s(loc, name)? {
            None => Ok(None),
            Some(v) => v.first().copied().map(Some).ok_or_else(|| {
                self.invalid(format!("attribute `{}` is empty", attr_path(loc, name)))
            }),
        }
    }

    /// The string attribute `name` of `loc`, variable- or fixed-length:
    /// `None` when absent, an error naming it when it is there but not text.
    pub fn attr_string(&self, loc: &Location, name: &str) -> Result<Option<String>> {
        let Ok(a) = loc.attr(name) else {
            return Ok(None);
        };
        if let Ok(s) = a.read_scalar::<VarLenUnicode>() {
            return Ok(Some(s.as_str().to_string()));
        }
        if let Ok(s) = a.read_scalar::<hdf5::types::VarLenAscii>() {
            return Ok(Some(s.as_str().to_string()));
        }
        if let Ok(s) = a.read_scalar::<hdf5::types::FixedUnicode<FIXED_STRING>>() {
            return Ok(Some(s.as_str().trim_end_matches(['\0', ' ']).to_string()));
        }
        if let Ok(s) = a.read_scalar::<hdf5::types::FixedAscii<FIXED_STRING>>() {
            return Ok(Some(s.as_str().trim_end_matches(['\0', ' ']).to_string()));
        }
        Err(self.not_a(loc, name, "a string", &a))
    }

    /// The error of an attribute of the wrong type.
    fn not_a(&self, loc: &Location, name: &str, want: &str, a: &hdf5::Attribute) -> Error {
        let held = a
            .dtype()
            .ok()
            .and_then(|dt| dt.to_descriptor().ok())
            .map_or_else(|| "unknown".to_string(), |d| d.to_string());
        self.invalid(format!(
            "attribute `{}` is not {want} (it holds {held})",
            attr_path(loc, name)
        ))
    }

    /// Opens a group, or says which one is missing.
    pub fn group(&self, name: &str) -> Result<Group> {
        self.file
            .group(name)
            .map_err(|_| self.invalid(format!("missing group `{name}`")))
    }

    /// Opens a dataset of `group`, or says which one is missing.
    pub fn dataset(&self, group: &Group, name: &str) -> Result<Dataset> {
        group
            .dataset(name)
            .map_err(|_| self.invalid(format!("missing dataset `{}/{name}`", group.name())))
    }

    /// Reads a 1-D dataset of length `n` as `T` (converting from the stored
    /// numeric type), checking its shape.
    pub fn read_1d<T: H5Type>(&self, ds: &Dataset, n: usize) -> Result<Vec<T>> {
        self.read_1d_rows(ds, n, 0..n)
    }

    /// [`H5::read_1d`] of the values `rows` only (the part of one process
    /// of a snapshot split between processes), `values[0]` being value
    /// `rows.start` of the dataset.
    pub fn read_1d_rows<T: H5Type>(
        &self,
        ds: &Dataset,
        n: usize,
        rows: std::ops::Range<usize>,
    ) -> Result<Vec<T>> {
        let shape = ds.shape();
        if shape != [n] {
            return Err(self.invalid(format!(
                "dataset `{}` has shape {shape:?}, expected [{n}]",
                ds.name()
            )));
        }
        self.check_rows(ds, n, &rows)?;
        if rows.len() == n {
            return ds.read_raw::<T>().map_err(|e| self.err(&ds.name(), e));
        }
        Ok(ds
            .read_slice_1d::<T, _>(rows)
            .map_err(|e| self.err(&ds.name(), e))?
            .into_raw_vec_and_offset()
            .0)
    }

    /// Reads the three columns of an N x 3 dataset (positions, velocities),
    /// each straight into its own vector through a strided selection.
    pub fn read_nx3(&self, ds: &Dataset, n: usize) -> Result<[Vec<f64>; 3]> {
        self.read_nx3_rows(ds, n, 0..n)
    }

    /// [`H5::read_nx3`] of the rows `rows` only (a hyperslab of those rows
    /// per column: the part of one process of a snapshot split between
    /// processes), `values[0]` being row `rows.start` of the dataset.
    pub fn read_nx3_rows(
        &self,
        ds: &Dataset,
        n: usize,
        rows: std::ops::Range<usize>,
    ) -> Result<[Vec<f64>; 3]> {
        let shape = ds.shape();
        if shape != [n, 3] {
            return Err(self.invalid(format!(
                "dataset `{}` has shape {shape:?}, expected [{n}, 3]",
                ds.name()
            )));
        }
        self.check_rows(ds, n, &rows)?;
        let col = |k: usize| -> Result<Vec<f64>> {
            let a = ds
                .read_slice_1d::<f64, _>((rows.clone(), k))
                .map_err(|e| self.err(&ds.name(), e))?;
            Ok(a.into_raw_vec_and_offset().0)
        };
        Ok([col(0)?, col(1)?, col(2)?])
    }

    /// An error unless `rows` is a range of the `n` rows of `ds`.
    fn check_rows(&self, ds: &Dataset, n: usize, rows: &std::ops::Range<usize>) -> Result<()> {
        if rows.start > rows.end || rows.end > n {
            return Err(self.invalid(format!(
                "rows {rows:?} of dataset `{}` of {n} values",
                ds.name()
            )));
        }
        Ok(())
    }
}

/// Opens an HDF5 file read-only without HDF5's file lock.
///
/// libhdf5 locks files with `flock` on descriptors that are not
/// close-on-exec, so a process started while a file is open inherits the
/// lock and can keep it after the file is closed, and a later open of the
/// same file then fails with "unable to lock file". discdiag never writes a
/// file another process is reading (outputs go to a temporary name and are
/// renamed), so it needs no lock.
pub fn open_file(path: &Path) -> hdf5::Result<hdf5::File> {
    hdf5::File::with_options()
        .with_fapl(|p| p.file_locking(false))
        .open(path)
}

/// Creates (truncates) an HDF5 file without HDF5's file lock; see [`open_file`].
pub fn create_file(path: &Path) -> hdf5::Result<hdf5::File> {
    hdf5::File::with_options()
        .with_fapl(|p| p.file_locking(false))
        .create(path)
}

/// The HDF5 error for `object` of the file at `path`.
pub fn err(path: &Path, object: &str, source: hdf5::Error) -> Error {
    Error::Hdf5 {
        path: path.to_path_buf(),
        object: object.to_string(),
        source,
    }
}

/// The full name of attribute `name` of `loc`, as `/group/name`.
fn attr_path(loc: &Location, name: &str) -> String {
    let g = loc.name();
    format!("{}/{name}", g.trim_end_matches('/'))
}

/// Writes a scalar f64 attribute.
pub fn put_f64(loc: &Location, name: &str, v: f64) -> hdf5::Result<()> {
    loc.new_attr::<f64>().create(name)?.write_scalar(&v)
}

/// Writes a scalar u64 attribute.
pub fn put_u64(loc: &Location, name: &str, v: u64) -> hdf5::Result<()> {
    loc.new_attr::<u64>().create(name)?.write_scalar(&v)
}

/// Writes an f64 array attribute.
pub fn put_f64s(loc: &Location, name: &str, v: &[f64]) -> hdf5::Result<()> {
    loc.new_attr_builder().with_data(v).create(name)?;
    Ok(())
}

/// Writes a variable-length UTF-8 string attribute.
pub fn put_str(loc: &Location, name: &str, v: &str) -> hdf5::Result<()> {
    let s: VarLenUnicode = v
        .parse()
        .map_err(|e| hdf5::Error::from(format!("attribute {name}: {e}")))?;
    loc.new_attr::<VarLenUnicode>()
        .create(name)?
        .write_scalar(&s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An attribute of the wrong type is named as such, not as missing; an
    /// absent one is `None`; numbers and strings of every storage read.
    #[test]
    fn attributes_of_the_wrong_type_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.h5");
        let file = create_file(&path).unwrap();
        let g = file.create_group("header").unwrap();
        put_str(&g, "time", "ten").unwrap();
        put_f64(&g, "G", 1.0).unwrap();
        g.new_attr::<i32>()
            .create("count")
            .unwrap()
            .write_scalar(&7)
            .unwrap();
        put_f64s(&g, "v", &[1.0, 2.0, 3.0]).unwrap();
        let fixed: hdf5::types::FixedAscii<8> =
            hdf5::types::FixedAscii::from_ascii(b"mg83").unwrap();
        g.new_attr::<hdf5::types::FixedAscii<8>>()
            .create("kind")
            .unwrap()
            .write_scalar(&fixed)
            .unwrap();
        drop(file);
        let f = H5::open(&path).unwrap();
        let h = f.group("header").unwrap();
        let e = f.attr_f64(&h, "time").unwrap_err().to_string();
        assert!(
            e.ends_with("attribute `/header/time` is not numeric (it holds unicode (var len))"),
            "{e}"
        );
        let e = f.attr_string(&h, "G").unwrap_err().to_string();
        assert!(
            e.contains("attribute `/header/G` is not a string (it holds float64)"),
            "{e}"
        );
        assert_eq!(f.attr_f64(&h, "G").unwrap(), Some(1.0));
        assert_eq!(f.attr_f64(&h, "count").unwrap(), Some(7.0));
        assert_eq!(f.attr_f64s(&h, "v").unwrap(), Some(vec![1.0, 2.0, 3.0]));
        assert_eq!(f.attr_string(&h, "kind").unwrap().as_deref(), Some("mg83"));
        assert_eq!(f.attr_string(&h, "time").unwrap().as_deref(), Some("ten"));
        assert_eq!(f.attr_f64(&h, "absent").unwrap(), None);
        assert_eq!(f.attr_string(&h, "absent").unwrap(), None);
    }

    /// Contiguous, chunked, deflated and float32 storage of the same values
    /// read as those values (float32 as their f64 widening).
    #[test]
    fn every_storage_reads_the_same_values() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.h5");
        let n = 300_001;
        let v: Vec<f64> = (0..n).map(|i| (i as f64).sqrt() - 7.0).collect();
        let file = create_file(&path).unwrap();
        let b = || file.new_dataset_builder().with_data(&v);
        b().create("contiguous").unwrap();
        b().chunk(65_536).create("chunked").unwrap();
        b().chunk(65_536).deflate(1).create("deflated").unwrap();
        file.new_dataset_builder()
            .with_data(&v.iter().map(|&x| x as f32).collect::<Vec<_>>())
            .create("float32")
            .unwrap();
        drop(file);
        let f = H5::open(&path).unwrap();
        let g = f.file.as_group().unwrap();
        for name in ["contiguous", "chunked", "deflated", "float32"] {
            let ds = f.dataset(&g, name).unwrap();
            let got = f.read_1d::<f64>(&ds, n).unwrap();
            let want: Vec<f64> = match name {
                "float32" => v.iter().map(|&x| f64::from(x as f32)).collect(),
                _ => v.clone(),
            };
            assert_eq!(got, want, "{name}");
            let e = f.read_1d::<f64>(&ds, n + 1).unwrap_err().to_string();
            assert!(e.contains("expected [300002]"), "{e}");
        }
    }
}
