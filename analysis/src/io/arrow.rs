//! Arrow IPC files and Parquet, both ways.
//!
//! Written files hold the canonical columns plus the snapshot's [`Meta`] as
//! JSON under the schema metadata key [`META_KEY`], so discdiag reads them
//! back exactly, while polars, pandas, pyarrow or DuckDB see plain columns.
//! Files from elsewhere are accepted when their columns carry canonical names
//! (`mass` and `iorig` are taken as `m` and `id`); numeric columns are cast
//! to the canonical types and other columns are ignored.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{ArrowError, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::{ParquetRecordBatchReaderBuilder, RowSelection, RowSelector};

use super::ReadOptions;
use crate::error::{Error, Result};
use crate::meta::{Meta, SourceFormat};
use crate::snapshot::{Snapshot, canonical_type};

/// Schema metadata key holding the JSON-encoded [`Meta`].
pub const META_KEY: &str = "discdiag.meta";

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn arrow_err(path: &Path) -> impl Fn(ArrowError) -> Error + '_ {
    move |source| Error::Arrow {
        path: path.to_path_buf(),
        source,
    }
}

fn parquet_err(path: &Path) -> impl Fn(parquet::errors::ParquetError) -> Error + '_ {
    move |source| Error::Parquet {
        path: path.to_path_buf(),
        source,
    }
}

/// The canonical name a file column stands for, if any.
fn canonical_name(name: &str) -> Option<&str> {
    match name {
        "mass" => Some("m"),
        "iorig" => Some("id"),
        n if canonical_type(n).is_some() => Some(n),
        _ => None,
    }
}

/// The batch with the meta JSON attached to its schema (under
/// [`META_KEY`]); the columns are shared, not copied.
pub fn with_meta(snap: &Snapshot) -> Result<RecordBatch> {
    let json = serde_json::to_string(&snap.meta).map_err(|e| Error::Invalid(e.to_string()))?;
    let batch = snap.batch();
    let schema = Schema::new_with_metadata(
        batch.schema().fields().clone(),
        HashMap::from([(META_KEY.to_string(), json)]),
    );
    batch
        .clone()
        .with_schema(Arc::new(schema))
        .map_err(|e| Error::Invalid(e.to_string()))
}

/// Writes an Arrow IPC file.
pub fn write_ipc(path: &Path, snap: &Snapshot) -> Result<()> {
    let batch = with_meta(snap)?;
    let file = BufWriter::new(File::create(path).map_err(io_err(path))?);
    let mut w =
        arrow_ipc::writer::FileWriter::try_new(file, &batch.schema()).map_err(arrow_err(path))?;
    w.write(&batch).map_err(arrow_err(path))?;
    w.finish().map_err(arrow_err(path))?;
    Ok(())
}

/// Writes a Parquet file (uncompressed, for speed; any Parquet reader
/// accepts it).
pub fn write_parquet(path: &Path, snap: &Snapshot) -> Result<()> {
    let batch = with_meta(snap)?;
    let file = BufWriter::new(File::create(path).map_err(io_err(path))?);
    let mut w = ArrowWriter::try_new(file, batch.schema(), None).map_err(parquet_err(path))?;
    w.write(&batch).map_err(parquet_err(path))?;
    w.close().map_err(parquet_err(path))?;
    Ok(())
}

/// Indices of the file columns to load, and the canonical name of each.
/// Two columns that stand for one canonical column (`m` and `mass`, `id`
/// and `iorig`, a name twice) are an [`Error::Invalid`] naming both: which
/// one holds the data is not ours to guess.
pub fn projection<'a>(schema: &'a Schema, opts: &ReadOptions) -> Result<Vec<(usize, &'a str)>> {
    let all: Vec<(usize, &str)> = schema
        .fields()
        .iter()
        .enumerate()
        .filter_map(|(i, f)| canonical_name(f.name()).map(|c| (i, c)))
        .collect();
    for (k, &(i, c)) in all.iter().enumerate() {
        if let Some(&(j, _)) = all[..k].iter().find(|(_, d)| *d == c) {
            let name = |i: usize| schema.field(i).name();
            return Err(Error::Invalid(format!(
                "columns {} (`{}`) and {} (`{}`) both stand for the column `{c}`: keep one",
                j,
                name(j),
                i,
                name(i)
            )));
        }
    }
    Ok(all.into_iter().filter(|(_, c)| opts.wants(c)).collect())
}

/// Builds the snapshot from projected batches: columns concatenated across
/// batches, cast to canonical types, meta taken from the schema metadata
/// (errors name `path`); a single batch's columns of canonical type are
/// shared, not copied.
pub fn assemble(
    path: &Path,
    schema: &Schema,
    names: &[&str],
    batches: Vec<RecordBatch>,
    format: SourceFormat,
) -> Result<Snapshot> {
    let meta = match schema.metadata().get(META_KEY) {
        Some(json) => serde_json::from_str::<Meta>(json)
            .map_err(|e| Error::format(path, format!("schema metadata `{META_KEY}`: {e}")))?,
        None => Meta {
            source_format: format,
            provenance: format!("{} file without discdiag metadata", format.name()),
            ..Meta::default()
        },
    };
    let mut cols: Vec<(&str, ArrayRef)> = Vec::with_capacity(names.len());
    for (k, name) in names.iter().enumerate() {
        let parts: Vec<&dyn arrow_array::Array> =
            batches.iter().map(|b| b.column(k).as_ref()).collect();
        let want = canonical_type(name).expect("projection keeps canonical names only");
        let joined = match parts.as_slice() {
            [] => arrow_array::new_empty_array(&want),
            [_] => batches[0].column(k).clone(),
            _ => arrow_select::concat::concat(&parts).map_err(arrow_err(path))?,
        };
        let array = if joined.data_type() == &want {
            joined
        } else if !castable(joined.data_type(), &want) {
            return Err(Error::format(
                path,
                format!(
                    "column `{name}` has type {}, not {}",
                    joined.data_type(),
                    if want.is_floating() {
                        "a number (integer or float)"
                    } else {
                        "an integer"
                    }
                ),
            ));
        } else {
            arrow_cast::cast(&joined, &want).map_err(|e| {
                Error::format(
                    path,
                    format!("column `{name}` cannot be read as {want}: {e}"),
                )
            })?
        };
        cols.push((name, array));
    }
    Snapshot::from_arrays(cols, meta)
}

/// Whether a foreign column of type `from` holds what the canonical type
/// `want` means: integers for the integer columns (`id`, `itype`), integers
/// or floats for the float ones. Booleans, strings, times, dates and
/// decimals are not particle data, whatever `arrow_cast` could make of them.
fn castable(from: &arrow_schema::DataType, want: &arrow_schema::DataType) -> bool {
    from.is_integer() || (want.is_floating() && from.is_floating())
}

/// Reads an Arrow IPC file.
pub fn read_ipc(path: &Path, opts: &ReadOptions) -> Result<Snapshot> {
    let file = BufReader::new(File::open(path).map_err(io_err(path))?);
    let probe = arrow_ipc::reader::FileReader::try_new(file, None).map_err(arrow_err(path))?;
    let schema = probe.schema();
    let proj = projection(&schema, opts).map_err(|e| e.in_file(path))?;
    drop(probe);
    let file = BufReader::new(File::open(path).map_err(io_err(path))?);
    let idx = proj.iter().map(|(i, _)| *i).collect();
    let reader =
        arrow_ipc::reader::FileReader::try_new(file, Some(idx)).map_err(arrow_err(path))?;
    let batches = reader
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(arrow_err(path))?;
    let names: Vec<&str> = proj.iter().map(|(_, c)| *c).collect();
    assemble(path, &schema, &names, batches, SourceFormat::Arrow)
}

/// The rows `rows(n)` of the `n` of an Arrow IPC file (of a part,
/// [`crate::io::read_part`]), without reading the others:
/// the file is memory-mapped and every record batch decoded without a
/// copy (which reads its metadata only), then the batches are cut to the
/// range, so that only the pages of the range's values of the projected
/// columns are read. Returns their snapshot (with the file's whole
/// metadata), the index of their first row and the file's row count. Their
/// columns stay in the mapping (the file must not be truncated
/// while they are in use; discdiag never writes over a file it reads).
pub fn read_ipc_rows(
    path: &Path,
    opts: &ReadOptions,
    rows: &dyn Fn(usize) -> std::ops::Range<usize>,
) -> Result<(Snapshot, usize, usize)> {
    let file = File::open(path).map_err(io_err(path))?;
    // SAFETY: the mapping is only read, and discdiag writes every output
    // under a temporary name renamed into place, never into a file it
    // reads.
    let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io_err(path))?;
    let buffer = arrow_buffer::Buffer::from(bytes::Bytes::from_owner(map));
    let ipc = |what: String| Error::format(path, format!("not an Arrow IPC file: {what}"));
    let len = buffer.len();
    let tail: [u8; 10] = buffer
        .get(len.saturating_sub(10)..)
        .and_then(|t| t.try_into().ok())
        .ok_or_else(|| ipc(format!("{len} bytes")))?;
    let footer_len = arrow_ipc::reader::read_footer_length(tail).map_err(arrow_err(path))?;
    let footer_at = (len - 10)
        .checked_sub(footer_len)
        .ok_or_else(|| ipc(format!("a footer of {footer_len} bytes in {len}")))?;
    let footer = arrow_ipc::root_as_footer(&buffer[footer_at..len - 10])
        .map_err(|e| ipc(format!("footer: {e}")))?;
    let schema = Arc::new(
        arrow_ipc::convert::try_fb_to_schema(
            footer
                .schema()
                .ok_or_else(|| ipc("a footer without a schema".into()))?,
        )
        .map_err(arrow_err(path))?,
    );
    let proj = projection(&schema, opts).map_err(|e| e.in_file(path))?;
    let mut decoder = arrow_ipc::reader::FileDecoder::new(schema.clone(), footer.version())
        .with_projection(proj.iter().map(|(i, _)| *i).collect());
    let block_data = |b: &arrow_ipc::Block| -> Result<arrow_buffer::Buffer> {
        let start = usize::try_from(b.offset()).ok();
        let size = usize::try_from(b.metaDataLength())
            .ok()
            .zip(usize::try_from(b.bodyLength()).ok())
            .and_then(|(meta, body)| meta.checked_add(body));
        match (start, size) {
            (Some(start), Some(size))
                if start.checked_add(size).is_some_and(|e| e <= footer_at) =>
            {
                Ok(buffer.slice_with_length(start, size))
            }
            _ => Err(ipc(format!("a block at byte {} past the data", b.offset()))),
        }
    };
    for block in footer.dictionaries().iter().flatten() {
        decoder
            .read_dictionary(block, &block_data(block)?)
            .map_err(arrow_err(path))?;
    }
    let mut batches = Vec::new();
    for block in footer.recordBatches().iter().flatten() {
        let batch = decoder
            .read_record_batch(block, &block_data(block)?)
            .map_err(arrow_err(path))?;
        batches.extend(batch);
    }
    let n = batches.iter().map(RecordBatch::num_rows).sum();
    let rows = rows(n);
    let mut start = 0;
    let mut mine = Vec::new();
    for batch in &batches {
        let end = start + batch.num_rows();
        let (lo, hi) = (rows.start.max(start), rows.end.min(end));
        if lo < hi {
            mine.push(batch.slice(lo - start, hi - lo));
        }
        start = end;
    }
    let names: Vec<&str> = proj.iter().map(|(_, c)| *c).collect();
    let snap = assemble(path, &schema, &names, mine, SourceFormat::Arrow)?;
    Ok((snap, rows.start, n))
}

/// Reads a Parquet file, decoding only the projected columns.
pub fn read_parquet(path: &Path, opts: &ReadOptions) -> Result<Snapshot> {
    read_parquet_rows(path, opts, &|n| 0..n).map(|(snap, _, _)| snap)
}

/// The rows `rows(n)` of the `n` of a Parquet file (of a part,
/// [`crate::io::read_part`]), decoding only the row groups that hold them
/// and, inside those, only those rows: their snapshot (with the file's
/// whole metadata), the index of their first row and the file's row
/// count.
pub(crate) fn read_parquet_rows(
    path: &Path,
    opts: &ReadOptions,
    rows: &dyn Fn(usize) -> std::ops::Range<usize>,
) -> Result<(Snapshot, usize, usize)> {
    let file = File::open(path).map_err(io_err(path))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(parquet_err(path))?;
    let schema = builder.schema().clone();
    let proj = projection(&schema, opts).map_err(|e| e.in_file(path))?;
    let n = builder.metadata().file_metadata().num_rows().max(0) as usize;
    let rows = rows(n);
    let mask = ProjectionMask::roots(
        builder.parquet_schema(),
        proj.iter().map(|(i, _)| *i).collect::<Vec<_>>(),
    );
    let mut builder = builder
        .with_projection(mask)
        .with_batch_size(rows.len().max(1));
    if rows.len() < n {
        // The row groups that overlap the range, and the range inside them.
        let (mut groups, mut first) = (Vec::new(), None);
        let mut start = 0;
        for (g, meta) in builder.metadata().row_groups().iter().enumerate() {
            let end = start + meta.num_rows().max(0) as usize;
            if start < rows.end && end > rows.start {
                first.get_or_insert(start);
                groups.push(g);
            }
            start = end;
        }
        let skip = rows.start - first.unwrap_or(rows.start);
        builder = builder
            .with_row_groups(groups)
            .with_row_selection(RowSelection::from(vec![
                RowSelector::skip(skip),
                RowSelector::select(rows.len()),
            ]));
    }
    let reader = builder.build().map_err(parquet_err(path))?;
    let batches = reader
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(arrow_err(path))?;
    let names: Vec<&str> = proj.iter().map(|(_, c)| *c).collect();
    let snap = assemble(path, &schema, &names, batches, SourceFormat::Parquet)?;
    Ok((snap, rows.start, n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::read_part;
    use arrow_array::{
        BooleanArray, Decimal128Array, Float64Array, Int32Array, StringArray, TimestampSecondArray,
    };

    /// A foreign Parquet file of three particles whose `x` is `x` and whose
    /// other required columns are floats.
    fn foreign(path: &Path, x: ArrayRef) {
        let f = |v: f64| -> ArrayRef { Arc::new(Float64Array::from(vec![v; 3])) };
        let batch = RecordBatch::try_from_iter([
            ("x", x),
            ("y", f(0.5)),
            ("z", f(0.0)),
            ("mass", f(1e-3)),
            ("h", f(0.1)),
        ])
        .unwrap();
        let mut w =
            ArrowWriter::try_new(File::create(path).unwrap(), batch.schema(), None).unwrap();
        w.write(&batch).unwrap();
        w.close().unwrap();
    }

    #[test]
    fn only_numbers_are_read_as_particle_data() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.parquet");
        let refused: [(ArrayRef, &str); 4] = [
            (
                Arc::new(BooleanArray::from(vec![true, false, true])),
                "Boolean",
            ),
            (Arc::new(StringArray::from(vec!["1", "2", "3"])), "Utf8"),
            (
                Arc::new(TimestampSecondArray::from(vec![1, 2, 3])),
                "Timestamp",
            ),
            (
                Arc::new(
                    Decimal128Array::from(vec![100, 200, 300])
                        .with_precision_and_scale(10, 2)
                        .unwrap(),
                ),
                "Decimal128",
            ),
        ];
        for (x, ty) in refused {
            foreign(&path, x);
            let e = read_parquet(&path, &ReadOptions::default())
                .unwrap_err()
                .to_string();
            assert!(e.contains("column `x` has type ") && e.contains(ty), "{e}");
            assert!(e.ends_with("not a number (integer or float)"), "{e}");
        }
        foreign(&path, Arc::new(Int32Array::from(vec![1, 2, 3])));
        let s = read_parquet(&path, &ReadOptions::default()).unwrap();
        assert_eq!(s.f64s("x").unwrap(), [1.0, 2.0, 3.0]);
        assert_eq!(s.f64s("m").unwrap(), [1e-3; 3]);
    }

    /// A file whose `mass` and `m` both stand for the masses is refused
    /// naming both columns, whichever is asked for.
    #[test]
    fn two_columns_for_one_canonical_column_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.parquet");
        let f = |v: f64| -> ArrayRef { Arc::new(Float64Array::from(vec![v; 3])) };
        let batch = RecordBatch::try_from_iter([
            ("x", f(1.0)),
            ("y", f(0.5)),
            ("z", f(0.0)),
            ("m", f(1e-3)),
            ("h", f(0.1)),
            ("mass", f(2e-3)),
        ])
        .unwrap();
        let mut w =
            ArrowWriter::try_new(File::create(&path).unwrap(), batch.schema(), None).unwrap();
        w.write(&batch).unwrap();
        w.close().unwrap();
        let e = read_parquet(&path, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.ends_with("columns 3 (`m`) and 5 (`mass`) both stand for the column `m`: keep one"),
            "{e}"
        );
        assert!(e.starts_with(&path.display().to_string()), "{e}");
    }

    /// The parts of an Arrow IPC file concatenate to the whole read: of
    /// K = 1..4 ranges of the one-batch file pyarrow wrote (with columns
    /// of other types, cast), and of the MPI split of 6e5 rows in batches
    /// of 1e5 (parts of 2^18, 2^18 and the rest, ending inside batches).
    #[test]
    fn parts_of_an_arrow_ipc_file_concatenate_to_the_whole_read() {
        use crate::io::phantom::tests::assert_parts_make_whole;
        let opts = ReadOptions::default();
        let fixture = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/arrow/disc2k_pyarrow.arrow"
        ));
        let whole = read_ipc(fixture, &opts).unwrap();
        let n = 2_000;
        assert_eq!(whole.len(), n);
        for parts in 1..=4 {
            let split: Vec<(Snapshot, usize, usize)> = (0..parts)
                .map(|k| {
                    read_ipc_rows(fixture, &opts, &|n| n * k / parts..n * (k + 1) / parts).unwrap()
                })
                .collect();
            for (k, (_, first, total)) in split.iter().enumerate() {
                assert_eq!((*first, *total), (n * k / parts, n));
            }
            let snaps: Vec<Snapshot> = split.into_iter().map(|(s, _, _)| s).collect();
            assert_parts_make_whole(&whole, &snaps);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("disc.arrow");
        let snap = crate::synthetic::disc(600_000, 3, 1.0).unwrap();
        let batch = with_meta(&snap).unwrap();
        let mut w =
            arrow_ipc::writer::FileWriter::try_new(File::create(&path).unwrap(), &batch.schema())
                .unwrap();
        for k in 0..6 {
            w.write(&batch.slice(k * 100_000, 100_000)).unwrap();
        }
        w.finish().unwrap();
        let whole = read_ipc(&path, &opts).unwrap();
        let parts: Vec<(Snapshot, usize, usize)> = (0..3)
            .map(|k| {
                read_part(&path, &opts, SourceFormat::Arrow, k, 3)
                    .unwrap()
                    .unwrap()
            })
            .collect();
        let firsts: Vec<(usize, usize)> = parts.iter().map(|(_, f, n)| (*f, *n)).collect();
        assert_eq!(
            firsts,
            [(0, 600_000), (1 << 18, 600_000), (1 << 19, 600_000)]
        );
        let snaps: Vec<Snapshot> = parts.into_iter().map(|(s, _, _)| s).collect();
        assert_parts_make_whole(&whole, &snaps);
        std::fs::write(&path, b"ARROW1 too short").unwrap();
        let e = read_part(&path, &opts, SourceFormat::Arrow, 0, 2)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(&format!("{}: ", path.display())), "{e}");
    }

    #[test]
    fn parts_of_a_parquet_file_are_its_rows_in_order() {
        // 6e5 particles in row groups of 1e5: the three parts (of 2^18,
        // 2^18 and the rest) start and end inside row groups; the parts
        // together are the whole file, read at once by the same reader.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("disc.parquet");
        let snap = crate::synthetic::disc(600_000, 3, 1.0).unwrap();
        let batch = with_meta(&snap).unwrap();
        let props = parquet::file::properties::WriterProperties::builder()
            .set_max_row_group_row_count(Some(100_000))
            .build();
        let mut w = ArrowWriter::try_new(File::create(&path).unwrap(), batch.schema(), Some(props))
            .unwrap();
        w.write(&batch).unwrap();
        assert_eq!(w.close().unwrap().num_row_groups(), 6);
        let opts = ReadOptions::default();
        let whole = read_parquet(&path, &opts).unwrap();
        let mut next = 0;
        for k in 0..3 {
            let (part, first, n) = read_part(&path, &opts, SourceFormat::Parquet, k, 3)
                .unwrap()
                .unwrap();
            assert_eq!((first, n), (next, 600_000));
            assert_eq!(part.meta, whole.meta);
            for c in ["x", "vz", "h"] {
                let all = whole.f64s(c).unwrap();
                assert_eq!(
                    part.f64s(c).unwrap(),
                    &all[first..first + part.len()],
                    "{c}"
                );
            }
            next += part.len();
        }
        assert_eq!(next, 600_000);
    }
}
