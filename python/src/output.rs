//! Diagnostic results as Python objects: the command line's table as a
//! `pyarrow.Table` or polars `DataFrame` (the columns of its CSV), or its
//! JSON layout as a dict.

use discdiag_analysis::global::Diagnostic;
use pyo3::prelude::*;
use serde::Serialize;

use crate::args;
use crate::arrow::ArrowBatch;
use crate::error;

/// What a diagnostic returns, chosen by its `frame` argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Frame {
    /// A `pyarrow.Table` of the flat table.
    Pyarrow,
    /// A polars `DataFrame` of the flat table.
    Polars,
    /// The JSON layout of `-o result.json`, as a dict.
    Dict,
}

impl Frame {
    /// Parses the `frame` argument, `default` when not given.
    pub fn parse(s: Option<&str>, default: Frame) -> PyResult<Frame> {
        let Some(s) = s else {
            return Ok(default);
        };
        args::choice(
            "frame",
            s,
            &[
                ("pyarrow", Frame::Pyarrow),
                ("polars", Frame::Polars),
                ("dict", Frame::Dict),
            ],
        )
    }
}

/// A serialisable value as the Python object `json.loads` makes of its
/// JSON (non-finite numbers become `None`, as in the command line's files).
pub fn to_python<'py>(py: Python<'py>, value: &impl Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("JSON: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A Python object (a dict of numbers, strings, lists) as JSON; `what`
/// names it in errors (a NaN or infinite number is one: JSON has none).
pub fn from_python(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<serde_json::Value> {
    let kwargs = pyo3::types::PyDict::new(obj.py());
    kwargs.set_item("allow_nan", false)?;
    let text: String = obj
        .py()
        .import("json")?
        .call_method("dumps", (obj,), Some(&kwargs))
        .map_err(|e| error::arg(format!("{what}: {}", e.value(obj.py()))))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| error::arg(format!("{what}: {e}")))
}

/// The result `d` in the form `frame` asks for.
pub fn emit<'py>(
    py: Python<'py>,
    d: &impl Diagnostic,
    frame: Frame,
) -> PyResult<Bound<'py, PyAny>> {
    let table = || -> PyResult<Bound<'py, PyAny>> {
        let batch = d.table().to_batch().map_err(|e| error::analysis(e, None))?;
        Ok(Bound::new(py, ArrowBatch { batch })?.into_any())
    };
    match frame {
        Frame::Dict => to_python(py, d),
        Frame::Pyarrow => py.import("pyarrow")?.call_method1("table", (table()?,)),
        Frame::Polars => py.import("polars")?.call_method1("DataFrame", (table()?,)),
    }
}
