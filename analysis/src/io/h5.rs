//! Small HDF5 helpers shared by the HDF5-based readers and the native writer:
//! error mapping that names the file and object, typed attribute and dataset
//! access with the shape checks every reader needs.

use std::path::{Path, PathBuf};

use hdf5::types::VarLenUnicode;
use hdf5::{Dataset, Group, H5Type, Location};

use crate::error::{Error, Result};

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
    pub fn read_1d<T: H5Type + Copy + Default>(&self, ds: &Dataset, n: usize) -> Result<Vec<T>> {
        let shape = ds.shape();
        if shape != [n] {
            return Err(self.invalid(format!(
                "dataset `{}` has shape {shape:?}, expected [{n}]",
                ds.name()
            )));
        }
        let mut v = crate::buffer::zeroed::<T>(n);
        ds.read_into_raw(&mut v)
            .map_err(|e| self.err(&ds.name(), e))?;
        Ok(v)
    }

    /// Reads the three columns of an N x 3 dataset (positions, velocities),
    /// each straight into its own vector through a strided selection.
    pub fn read_nx3(&self, ds: &Dataset, n: usize) -> Result<[Vec<f64>; 3]> {
        let shape = ds.shape();
        if shape != [n, 3] {
            return Err(self.invalid(format!(
                "dataset `{}` has shape {shape:?}, expected [{n}, 3]",
                ds.name()
            )));
        }
        let col = |k: usize| -> Result<Vec<f64>> {
            let a = ds
                .read_slice_1d::<f64, _>((.., k))
                .map_err(|e| self.err(&ds.name(), e))?;
            Ok(a.into_raw_vec_and_offset().0)
        };
        Ok([col(0)?, col(1)?, col(2)?])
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

/// Reads a numeric scalar (or the first value of a numeric array) attribute.
pub fn attr_f64(loc: &Location, name: &str) -> Option<f64> {
    let a = loc.attr(name).ok()?;
    a.read_raw::<f64>().ok()?.first().copied()
}

/// Reads a numeric array attribute.
pub fn attr_f64s(loc: &Location, name: &str) -> Option<Vec<f64>> {
    loc.attr(name).ok()?.read_raw::<f64>().ok()
}

/// Reads a string attribute, variable- or fixed-length.
pub fn attr_string(loc: &Location, name: &str) -> Option<String> {
    let a = loc.attr(name).ok()?;
    if let Ok(s) = a.read_scalar::<VarLenUnicode>() {
        return Some(s.as_str().to_string());
    }
    if let Ok(s) = a.read_scalar::<hdf5::types::VarLenAscii>() {
        return Some(s.as_str().to_string());
    }
    let dt = a.dtype().ok()?;
    let bytes = a.read_raw::<u8>().ok().filter(|_| dt.size() > 0)?;
    Some(
        String::from_utf8_lossy(&bytes)
            .trim_end_matches(['\0', ' '])
            .to_string(),
    )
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
