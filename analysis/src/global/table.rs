//! Result tables: named columns that become a polars `DataFrame`, CSV,
//! Parquet or (through each diagnostic's own `Serialize`) JSON.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use polars::prelude::{Column, DataFrame};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::io::write_atomic;

/// The values of one column.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// Floating-point values.
    F64(Vec<f64>),
    /// Counts.
    U64(Vec<u64>),
    /// Labels (run names, settings).
    Str(Vec<String>),
}

impl Values {
    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::U64(v) => v.len(),
            Values::Str(v) => v.len(),
        }
    }
}

/// A table of equal-length named columns.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Table {
    /// Columns in output order.
    pub columns: Vec<(String, Values)>,
}

impl Table {
    /// Appends a float column.
    pub fn f64(mut self, name: &str, v: Vec<f64>) -> Self {
        self.columns.push((name.to_string(), Values::F64(v)));
        self
    }

    /// Appends a count column.
    pub fn u64(mut self, name: &str, v: Vec<u64>) -> Self {
        self.columns.push((name.to_string(), Values::U64(v)));
        self
    }

    /// Appends a label column.
    pub fn str(mut self, name: &str, v: Vec<String>) -> Self {
        self.columns.push((name.to_string(), Values::Str(v)));
        self
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.columns.first().map_or(0, |(_, v)| v.len())
    }

    /// Checks that the columns have equal lengths and every float is finite,
    /// so no NaN row is ever written.
    pub fn check(&self) -> Result<()> {
        let h = self.height();
        for (name, v) in &self.columns {
            if v.len() != h {
                return Err(Error::Diagnostic(format!(
                    "column `{name}` has {} rows, expected {h}",
                    v.len()
                )));
            }
            if let Values::F64(v) = v
                && let Some(i) = v.iter().position(|x| !x.is_finite())
            {
                return Err(Error::Invalid(format!(
                    "the result is not finite (row {i} of column `{name}` came out {}; \
                     an input or flag out of range?): nothing written",
                    v[i]
                )));
            }
        }
        Ok(())
    }

    /// The table as a polars `DataFrame`.
    pub fn to_frame(&self) -> Result<DataFrame> {
        let cols = self
            .columns
            .iter()
            .map(|(n, v)| match v {
                Values::F64(v) => Column::new(n.as_str().into(), v),
                Values::U64(v) => Column::new(n.as_str().into(), v),
                Values::Str(v) => Column::new(n.as_str().into(), v),
            })
            .collect();
        Ok(DataFrame::new(self.height(), cols)?)
    }

    /// The table as CSV text with a header line (floats in shortest
    /// round-trip form).
    pub fn to_csv(&self) -> String {
        let mut out = self
            .columns
            .iter()
            .map(|(n, _)| n.as_str())
            .collect::<Vec<_>>()
            .join(",");
        out.push('\n');
        for r in 0..self.height() {
            let row: Vec<String> = self
                .columns
                .iter()
                .map(|(_, v)| match v {
                    Values::F64(v) => v[r].to_string(),
                    Values::U64(v) => v[r].to_string(),
                    Values::Str(v) => csv_field(&v[r]),
                })
                .collect();
            out.push_str(&row.join(","));
            out.push('\n');
        }
        out
    }

    /// The table as an Arrow record batch (for Parquet and for Python).
    pub fn to_batch(&self) -> Result<RecordBatch> {
        let fields: Vec<Field> = self
            .columns
            .iter()
            .map(|(n, v)| {
                let t = match v {
                    Values::F64(_) => DataType::Float64,
                    Values::U64(_) => DataType::UInt64,
                    Values::Str(_) => DataType::Utf8,
                };
                Field::new(n, t, false)
            })
            .collect();
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter()
            .map(|(_, v)| -> ArrayRef {
                match v {
                    Values::F64(v) => Arc::new(Float64Array::from(v.clone())),
                    Values::U64(v) => Arc::new(UInt64Array::from(v.clone())),
                    Values::Str(v) => Arc::new(StringArray::from(v.clone())),
                }
            })
            .collect();
        RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
            .map_err(|e| Error::Diagnostic(e.to_string()))
    }
}

/// A CSV field: quoted (with doubled quotes) when it holds a comma, a
/// quote or a line break (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A diagnostic result: a table for CSV and Parquet, and its own JSON layout.
pub trait Diagnostic: Serialize {
    /// The result as a flat table (one row per bin or radius).
    fn table(&self) -> Table;

    /// The flat table as a polars `DataFrame`.
    fn to_frame(&self) -> Result<DataFrame> {
        self.table().to_frame()
    }
}

/// Writes a diagnostic to `path` atomically, in the format its extension
/// names: `.csv`, `.parquet` (the flat table) or `.json` (the result's JSON
/// layout). Non-finite values are refused before anything is written.
pub fn write(path: &Path, d: &impl Diagnostic) -> Result<()> {
    let format = TableFormat::of(path)?;
    let table = d.table();
    table.check().map_err(|e| e.in_file(path))?;
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| Error::Io { path: p, source }
    };
    match format {
        TableFormat::Csv => write_atomic(path, |tmp| {
            std::fs::write(tmp, table.to_csv()).map_err(io(tmp))
        }),
        TableFormat::Json => {
            let text = serde_json::to_string_pretty(d)
                .map_err(|e| Error::format(path, format!("JSON: {e}")))?;
            write_atomic(path, |tmp| {
                let mut f = BufWriter::new(File::create(tmp).map_err(io(tmp))?);
                f.write_all(text.as_bytes()).map_err(io(tmp))?;
                f.write_all(b"\n").map_err(io(tmp))?;
                f.flush().map_err(io(tmp))
            })
        }
        TableFormat::Parquet => {
            let batch = table.to_batch()?;
            write_atomic(path, |tmp| {
                let file = BufWriter::new(File::create(tmp).map_err(io(tmp))?);
                let perr = |e: parquet::errors::ParquetError| Error::Parquet {
                    path: tmp.to_path_buf(),
                    source: e,
                };
                let mut w = parquet::arrow::ArrowWriter::try_new(file, batch.schema(), None)
                    .map_err(perr)?;
                w.write(&batch).map_err(perr)?;
                w.close().map_err(perr)?;
                Ok(())
            })
        }
    }
}

/// The formats [`write()`] writes a diagnostic in, named by the extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TableFormat {
    /// `.csv`: the flat table.
    Csv,
    /// `.json`: the result's JSON layout.
    Json,
    /// `.parquet`: the flat table.
    Parquet,
}

impl TableFormat {
    /// The format `path`'s extension names, so that a command can check its
    /// output before any work.
    pub fn of(path: &Path) -> Result<Self> {
        match crate::io::extension(path).as_deref() {
            Some("csv") => Ok(TableFormat::Csv),
            Some("json") => Ok(TableFormat::Json),
            Some("parquet") => Ok(TableFormat::Parquet),
            _ => Err(Error::OutputName {
                path: path.to_path_buf(),
                what: "table",
                known: ".csv, .json or .parquet",
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_frame_hold_the_same_values() {
        let t = Table::default()
            .f64("R", vec![0.5, 1.5])
            .u64("n", vec![3, 4]);
        assert_eq!(t.to_csv(), "R,n\n0.5,3\n1.5,4\n");
        let df = t.to_frame().unwrap();
        assert_eq!(df.shape(), (2, 2));
        assert!(t.check().is_ok());
        let bad = Table::default().f64("v", vec![1.0, f64::NAN]);
        assert!(
            bad.check()
                .unwrap_err()
                .to_string()
                .contains("row 1 of column `v`")
        );
        let e = bad.check().unwrap_err().in_file(Path::new("out/bad.csv"));
        assert!(
            e.to_string().starts_with(
                "out/bad.csv: the result is not finite (row 1 of column `v` came out NaN"
            ),
            "{e}"
        );
    }

    #[test]
    fn label_columns_are_quoted_only_when_needed() {
        let t = Table::default()
            .str("run", vec!["S1".into(), "a,b \"c\"".into()])
            .f64("x", vec![1.0, 2.0]);
        assert_eq!(t.to_csv(), "run,x\nS1,1\n\"a,b \"\"c\"\"\",2\n");
        assert_eq!(t.to_frame().unwrap().shape(), (2, 2));
        assert_eq!(t.to_batch().unwrap().num_columns(), 2);
    }
}
