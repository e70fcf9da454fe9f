//! `discdiag.Snapshot`, `discdiag.read` and `discdiag.from_arrow`, and the
//! snapshot arguments of the diagnostics: a `Snapshot`, or the path of a
//! file that is read when the diagnostic runs (one file at a time for a
//! series).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema};
use discdiag_analysis::io::arrow::{META_KEY, assemble, projection, with_meta};
use discdiag_analysis::io::{self, ReadOptions};
use discdiag_analysis::meta::{Meta, SourceFormat};
use discdiag_analysis::snapshot::OneRun;
use discdiag_analysis::{Error, Snapshot};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyCapsule, PyString, PyTuple};

use crate::output::{from_python, to_python};
use crate::{arrow, error, run};

/// An SPH snapshot: the particles as an Arrow table in discdiag's
/// canonical schema (`id x y z vx vy vz m h rho ax ay az itype`, code
/// units G = M_star = R0 = 1, only the columns the file holds) and its
/// metadata (time, units, EOS, viscosity, accreted totals, sinks).
///
/// The particles go to pyarrow, polars and pandas without a copy through
/// the Arrow PyCapsule interface: `pyarrow.table(snap)`,
/// `polars.DataFrame(snap)`, `snap.to_pandas()`. The schema carries the
/// metadata as JSON under `discdiag.meta`, so `discdiag.from_arrow` of
/// such a table gives the snapshot back.
#[pyclass(frozen, name = "Snapshot", module = "discdiag")]
pub struct PySnapshot {
    pub snap: Arc<Snapshot>,
    /// The file it was read from, which errors name as the command line
    /// does.
    pub path: Option<PathBuf>,
}

impl PySnapshot {
    fn batch(&self) -> PyResult<RecordBatch> {
        with_meta(&self.snap).map_err(|e| error::analysis(e, None))
    }
}

#[pymethods]
impl PySnapshot {
    /// Number of (gas) particles.
    #[getter]
    fn n(&self) -> usize {
        self.snap.len()
    }

    /// Simulation time, code units.
    #[getter]
    fn time(&self) -> f64 {
        self.snap.meta.time
    }

    /// The metadata as a dict (the `discdiag.meta` JSON of Arrow and
    /// Parquet files): time, units (udist, umass, utime in cgs), g,
    /// m_star, eos (cs0, q, radius of Eq. 12), av, hfact, accreted,
    /// sinks, source_format, provenance, parameters.
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.snap.meta)
    }

    /// Names of the particle columns, in table order.
    #[getter]
    fn columns(&self) -> Vec<String> {
        self.snap.column_names()
    }

    /// The file the snapshot was read from (`None` for `from_arrow`).
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.path.clone()
    }

    fn __len__(&self) -> usize {
        self.snap.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Snapshot(n={}, time={}, columns={:?}{})",
            self.snap.len(),
            self.snap.meta.time,
            self.snap.column_names(),
            self.path.as_ref().map_or(String::new(), |p| format!(
                ", path={:?}",
                p.display().to_string()
            ))
        )
    }

    /// The Arrow PyCapsule stream interface (one record batch; the
    /// requested schema is ignored, as the protocol allows).
    #[pyo3(signature = (requested_schema=None))]
    fn __arrow_c_stream__<'py>(
        &self,
        py: Python<'py>,
        requested_schema: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyCapsule>> {
        let _ = requested_schema;
        arrow::stream_capsule(py, self.batch()?)
    }

    /// The Arrow PyCapsule array interface: the particles as one struct
    /// array (the requested schema is ignored, as the protocol allows).
    #[pyo3(signature = (requested_schema=None))]
    fn __arrow_c_array__<'py>(
        &self,
        py: Python<'py>,
        requested_schema: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let _ = requested_schema;
        arrow::array_capsules(py, self.batch()?)
    }

    /// The Arrow PyCapsule schema interface.
    fn __arrow_c_schema__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyCapsule>> {
        arrow::schema_capsule(py, &self.batch()?.schema())
    }

    /// The particles as a `pyarrow.Table` (no copy).
    fn to_arrow<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        slf.py().import("pyarrow")?.call_method1("table", (slf,))
    }

    /// The particles as a polars `DataFrame` (no copy).
    fn to_polars<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        slf.py().import("polars")?.call_method1("DataFrame", (slf,))
    }

    /// The particles as a pandas `DataFrame` (through pyarrow).
    fn to_pandas<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        Self::to_arrow(slf)?.call_method0("to_pandas")
    }

    /// Address of the first value of column `name`: the memory that the
    /// Arrow exports share (compare with pyarrow's `Buffer.address`).
    fn buffer_address(&self, name: &str) -> PyResult<usize> {
        let col = self
            .snap
            .batch()
            .column_by_name(name)
            .ok_or_else(|| error::analysis(Error::MissingColumn(name.into()), None))?;
        let data = col.to_data();
        let width = col.data_type().primitive_width().unwrap_or(0);
        Ok(data.buffers()[0].as_ptr() as usize + data.offset() * width)
    }
}

/// A snapshot argument of a diagnostic.
#[derive(Clone, Debug)]
pub enum Input {
    /// A snapshot in memory, and the file it came from.
    Snap(Arc<Snapshot>, Option<PathBuf>),
    /// A file, read when needed.
    File(PathBuf),
}

impl Input {
    /// The file, if any: errors name it, as on the command line.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Input::Snap(_, p) => p.as_deref(),
            Input::File(p) => Some(p),
        }
    }

    /// The snapshot; a file is read with `columns` besides `x y z m h`
    /// (`None`: all it holds).
    pub fn load(&self, columns: Option<&[&str]>) -> PyResult<Arc<Snapshot>> {
        match self {
            Input::Snap(s, _) => Ok(s.clone()),
            Input::File(p) => {
                let opts = ReadOptions {
                    columns: columns.map(|c| c.iter().map(|s| s.to_string()).collect()),
                    ..ReadOptions::default()
                };
                io::read(p, &opts)
                    .map(Arc::new)
                    .map_err(|e| error::analysis(e, None))
            }
        }
    }

    /// [`Input::load`] of the `k`-th snapshot of a series, refused (as on
    /// the command line) when its header records another run than the
    /// series' first (`run` holds that run); a snapshot in memory without
    /// a file is named by its place in the list.
    pub fn load_in(
        &self,
        k: usize,
        columns: Option<&[&str]>,
        run: &mut OneRun,
    ) -> PyResult<Arc<Snapshot>> {
        let snap = self.load(columns)?;
        let name = self
            .path()
            .map_or_else(|| PathBuf::from(format!("snapshot {k}")), Path::to_path_buf);
        run.check(&name, &snap)
            .map_err(|e| error::analysis(e, None))?;
        Ok(snap)
    }

    /// An error of a diagnostic on this snapshot, named as on the command
    /// line.
    pub fn fail(&self, e: Error) -> PyErr {
        error::analysis(e, self.path())
    }
}

/// One snapshot argument: a `Snapshot`, or a path (`str` or `os.PathLike`).
pub fn input(obj: &Bound<'_, PyAny>) -> PyResult<Input> {
    if let Ok(s) = obj.cast::<PySnapshot>() {
        let s = s.get();
        return Ok(Input::Snap(s.snap.clone(), s.path.clone()));
    }
    if let Ok(b) = obj.cast::<PyBytes>() {
        use std::os::unix::ffi::OsStrExt;
        let path = std::ffi::OsStr::from_bytes(b.as_bytes());
        return Ok(Input::File(PathBuf::from(path)));
    }
    obj.extract::<PathBuf>().map(Input::File).map_err(|_| {
        PyTypeError::new_err(format!(
            "expected a discdiag.Snapshot or a path, not {}",
            obj.get_type().name().map_or("?".into(), |n| n.to_string())
        ))
    })
}

/// A series argument: one snapshot or path, or a sequence of them in time
/// order.
pub fn inputs(obj: &Bound<'_, PyAny>) -> PyResult<Vec<Input>> {
    if obj.hasattr("__arrow_c_stream__")? && obj.cast::<PySnapshot>().is_err() {
        return Err(PyTypeError::new_err(
            "an Arrow table is not a snapshot: make one with discdiag.from_arrow(table, meta=...)",
        ));
    }
    let single = obj.cast::<PySnapshot>().is_ok()
        || obj.cast::<PyString>().is_ok()
        || obj.cast::<PyBytes>().is_ok()
        || obj.hasattr("__fspath__")?;
    let list = if single {
        vec![input(obj)?]
    } else {
        let items = obj.try_iter().map_err(|_| {
            PyTypeError::new_err(format!(
                "expected a discdiag.Snapshot, a path or a sequence of them, not {}",
                obj.get_type().name().map_or("?".into(), |n| n.to_string())
            ))
        })?;
        items.map(|o| input(&o?)).collect::<PyResult<Vec<_>>>()?
    };
    if list.is_empty() {
        return Err(error::arg("no snapshots given"));
    }
    Ok(list)
}

/// An error when one snapshot stands twice in `list` (the same file, or
/// the same `Snapshot` object), for diagnostics that take the snapshots of
/// a series as independent samples.
pub fn distinct(list: &[Input]) -> PyResult<()> {
    for (k, a) in list.iter().enumerate() {
        for (b, j) in list[..k].iter().zip(0..) {
            if let (Input::Snap(x, _), Input::Snap(y, _)) = (a, b)
                && Arc::ptr_eq(x, y)
            {
                return Err(error::arg(format!(
                    "snapshots {j} and {k} are the same object: give each snapshot once"
                )));
            }
        }
    }
    io::distinct(list.iter().filter_map(Input::path)).map_err(|e| error::analysis(e, None))
}

/// Reads a snapshot file of any supported format (detected from its first
/// bytes unless `format` names it: native, phantom, phantom-hdf5, gadget,
/// swift, ascii, parquet, arrow), loading only `columns` besides
/// `x y z m h` (default: all the file holds). `ascii_columns` names the
/// columns of an ASCII file in order (`-` skips one). Positions, velocities
/// and masses are in code units (G = M_star = R0 = 1); `h` is the
/// cubic-spline smoothing length (support 2h, Eq. 2), converted from the
/// file's convention.
///
/// Raises OSError (FileNotFoundError, PermissionError) for a file that
/// cannot be read or parsed, ValueError for bad arguments or particle data
/// that break the schema (NaN positions, h <= 0), with the message of the
/// command line.
#[pyfunction]
#[pyo3(signature = (path, format=None, columns=None, ascii_columns=None))]
pub fn read(
    py: Python<'_>,
    path: PathBuf,
    format: Option<&str>,
    columns: Option<&Bound<'_, PyAny>>,
    ascii_columns: Option<&Bound<'_, PyAny>>,
) -> PyResult<PySnapshot> {
    let columns = crate::args::names(columns, "columns")?;
    let ascii_columns = crate::args::names(ascii_columns, "ascii_columns")?;
    let format = format.map(parse_format).transpose()?;
    let opts = ReadOptions {
        format,
        columns,
        ascii_columns,
    };
    let file = path.clone();
    let snap = run::compute(py, move || {
        io::read(&file, &opts).map_err(|e| error::analysis(e, None))
    })?;
    Ok(PySnapshot {
        snap: Arc::new(snap),
        path: Some(path),
    })
}

/// A `format` name, or the command line's message.
pub fn parse_format(s: &str) -> PyResult<SourceFormat> {
    SourceFormat::parse(s)
        .filter(|f| *f != SourceFormat::Memory)
        .ok_or_else(|| {
            let names: Vec<&str> = SourceFormat::ALL.iter().map(|f| f.name()).collect();
            error::arg(format!(
                "unknown format `{s}` (known: {})",
                names.join(", ")
            ))
        })
}

/// The name errors of `from_arrow` give the table.
const TABLE: &str = "from_arrow";

/// `base` with the keys of the user's `meta` dict replacing its own;
/// unknown keys are an error naming the known ones.
fn merged_meta(base: Meta, meta: Option<&Bound<'_, PyAny>>) -> PyResult<Meta> {
    let Some(meta) = meta else {
        return Ok(base);
    };
    let bad = |e: serde_json::Error| error::arg(format!("meta: {e}"));
    let mut value = serde_json::to_value(&base).map_err(bad)?;
    let serde_json::Value::Object(fields) = &mut value else {
        unreachable!("Meta serialises to a JSON object")
    };
    let serde_json::Value::Object(given) = from_python(meta, "meta")? else {
        return Err(error::arg("meta: expected a dict"));
    };
    for (k, v) in given {
        if !fields.contains_key(&k) {
            let known: Vec<&str> = fields.keys().map(String::as_str).collect();
            return Err(error::arg(format!(
                "meta: unknown key `{k}` (known: {})",
                known.join(", ")
            )));
        }
        fields.insert(k, v);
    }
    serde_json::from_value(value).map_err(bad)
}

/// Makes a snapshot from any Arrow table: a `pyarrow.Table` or
/// `RecordBatch`, a polars or pandas `DataFrame`, anything with
/// `__arrow_c_stream__` or `__arrow_c_array__` (a sarracen frame through
/// `pyarrow.Table.from_pandas`). Columns are taken by their canonical
/// names (`mass` and `iorig` stand for `m` and `id`), numbers are cast to
/// the canonical types, other columns are left out; a single-chunk column
/// of the canonical type is shared, not copied.
///
/// `meta` is a dict of metadata keys (see `Snapshot.meta`) replacing those
/// of the table's `discdiag.meta` (a table made from a Snapshot), else of
/// the defaults (time 0, G = 1, no EOS). `mass` gives every particle that
/// mass when the table has no mass column (sarracen keeps a common mass
/// in `params['mass']`).
///
/// Raises ValueError for a table without `x y z m h`, non-numeric or
/// non-finite columns, unknown meta keys; TypeError for a non-table.
#[pyfunction]
#[pyo3(signature = (table, meta=None, mass=None))]
pub fn from_arrow(
    py: Python<'_>,
    table: &Bound<'_, PyAny>,
    meta: Option<&Bound<'_, PyAny>>,
    mass: Option<f64>,
) -> PyResult<PySnapshot> {
    let (schema, mut batches) = arrow::import(table)?;
    let base = match schema.metadata().get(META_KEY) {
        Some(json) => serde_json::from_str::<Meta>(json)
            .map_err(|e| error::arg(format!("{TABLE}: schema metadata `{META_KEY}`: {e}")))?,
        None => Meta {
            source_format: SourceFormat::Arrow,
            provenance: "Arrow table from Python".into(),
            ..Meta::default()
        },
    };
    let meta = merged_meta(base, meta)?;
    let mut fields: Vec<Field> = schema.fields().iter().map(|f| (**f).clone()).collect();
    if let Some(m) = mass {
        let has_mass = projection(&schema, &ReadOptions::default())
            .map_err(|e| error::arg(format!("{TABLE}: {e}")))?
            .iter()
            .any(|(_, c)| *c == "m");
        if has_mass {
            return Err(error::arg(format!(
                "{TABLE}: mass={m} given, but the table has a mass column"
            )));
        }
        fields.push(Field::new("m", DataType::Float64, false));
        for b in &mut batches {
            let col: ArrayRef = Arc::new(Float64Array::from(vec![m; b.num_rows()]));
            let mut cols = b.columns().to_vec();
            cols.push(col);
            *b = RecordBatch::try_new(Arc::new(Schema::new(fields.clone())), cols)
                .map_err(|e| error::arg(format!("{TABLE}: {e}")))?;
        }
    }
    let json = serde_json::to_string(&meta).map_err(|e| error::arg(format!("meta: {e}")))?;
    let schema = Schema::new_with_metadata(fields, HashMap::from([(META_KEY.to_string(), json)]));
    let snap = run::compute(py, move || {
        let proj = projection(&schema, &ReadOptions::default())
            .map_err(|e| error::arg(format!("{TABLE}: {e}")))?;
        let idx: Vec<usize> = proj.iter().map(|(i, _)| *i).collect();
        let names: Vec<&str> = proj.iter().map(|(_, c)| *c).collect();
        let batches = batches
            .iter()
            .map(|b| b.project(&idx))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| error::arg(format!("{TABLE}: {e}")))?;
        let snap = assemble(
            Path::new(TABLE),
            &schema,
            &names,
            batches,
            SourceFormat::Memory,
        )
        .map_err(|e| error::arg(e.to_string()))?;
        // As read() refuses a file with no particles, and write() to make one.
        io::holds_particles(&snap, "the table holds no particles")
            .map_err(|e| error::arg(format!("{TABLE}: {e}")))?;
        Ok(snap)
    })?;
    Ok(PySnapshot {
        snap: Arc::new(snap),
        path: None,
    })
}
