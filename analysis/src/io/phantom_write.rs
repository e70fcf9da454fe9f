//! Writer for Phantom's native dump format (Fortran unformatted sequential, tagged), the
//! counterpart of [`super::phantom_dump`]; the layout is described in
//! `shared/formats/phantom-dump.md`.
//!
//! [`write_dump`] writes a [`DumpSpec`] record by record, as gfortran lays out the
//! records Phantom writes: 4-byte record markers in the file's byte order, the magic
//! numbers, the file identifier blank-padded to 100 characters, the global header (for
//! each of the eight types a count record and, if the count is not 0, a record of 16-byte
//! blank-padded tags and a record of values) and, for each MPI domain, the headers of its
//! array blocks followed by their arrays (tag record, values record), grouped by type in
//! type order. Records longer than [`DumpSpec::max_subrecord`] are split into gfortran
//! subrecords.
//!
//! The writer checks only what it needs to encode the spec: the widths of the default
//! types, the length of the file identifier and of the tags, that every header value fits
//! its section and that every array is stored in the width of its type. It leaves the
//! consistency of the dump to the caller (element counts against array lengths, `nblocks`
//! against the number of domains, the same arrays in every domain), so that it can also
//! write the malformed files a reader must reject. A spec it cannot encode is rejected,
//! with [`io::ErrorKind::InvalidInput`], before anything is written.
//!
//! ```
//! use discdiag_analysis::io::phantom_dump::{
//!     ArrayData, ByteOrder, DataType, HeaderEntry, HeaderValues, read_dump_from,
//! };
//! use discdiag_analysis::io::phantom_write::{
//!     ArraySpec, BlockSpec, DumpSpec, GFORTRAN_MAX_SUBRECORD, write_dump,
//! };
//!
//! let spec = DumpSpec {
//!     byte_order: ByteOrder::Little,
//!     real_bytes: 8,
//!     int_bytes: 4,
//!     version: 1,
//!     file_id: "FT:Phantom:2026.0.1: (hydro): example".to_owned(),
//!     header: vec![HeaderEntry {
//!         data_type: DataType::DefaultReal,
//!         tag: "time".to_owned(),
//!         values: HeaderValues::Real(vec![0.5]),
//!     }],
//!     domains: vec![vec![
//!         BlockSpec {
//!             n: 2,
//!             arrays: vec![ArraySpec::new(
//!                 "x",
//!                 DataType::DefaultReal,
//!                 ArrayData::F8(vec![1.0, 2.0]),
//!             )],
//!         },
//!         BlockSpec { n: 0, arrays: Vec::new() },
//!     ]],
//!     max_subrecord: GFORTRAN_MAX_SUBRECORD,
//! };
//! let mut bytes = Vec::new();
//! write_dump(&spec, &mut bytes)?;
//! let len = bytes.len() as u64;
//! let dump = read_dump_from(std::io::Cursor::new(bytes), len, &|_, _| true)?;
//! assert_eq!(dump.header.real("time"), Some(0.5));
//! assert_eq!(dump.blocks[0].get("x"), Some(&ArrayData::F8(vec![1.0, 2.0])));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::io::{self, BufWriter, Write};

use super::phantom_dump::{
    ArrayData, ByteOrder, DataType, HeaderEntry, HeaderValues, INT1, INT1_OLD, INT2, Layout,
    TAG_LEN,
};
use crate::error::{Error, Result};
use crate::snapshot::Snapshot;

/// The Phantom full dump of a double-precision build (`iorig` int8; x, y,
/// z, vx, vy, vz real8; h real4, as Phantom writes it) of the particles
/// of `snap`, one gas type of its common mass, cut into MPI blocks of
/// `blocks` particles (which sum to its count), the particles for which
/// `accreted(i)` marked accreted (h < 0, as Phantom keeps them), records
/// longer than `max_subrecord` bytes split into gfortran subrecords. The
/// header holds what discdiag reads back: `npartoftype`, `massoftype`,
/// `nblocks`, `time`, a point-mass star (`iexternalforce` = 1), the
/// locally isothermal EOS (`ieos` = 3, RK2 = 3/2 c_s0^2, `qfacdisc` =
/// q/2), `hfact` and the viscosity's `alpha` when `snap` has them. For
/// making large dumps to measure and test the reader on, from a synthetic
/// disc.
pub fn snapshot_dump(
    snap: &Snapshot,
    blocks: &[usize],
    accreted: &dyn Fn(usize) -> bool,
    max_subrecord: usize,
) -> Result<DumpSpec> {
    let n = snap.len();
    if blocks.iter().sum::<usize>() != n {
        return Err(Error::Invalid(format!(
            "MPI blocks of {} particles in all for a snapshot of {n}",
            blocks.iter().sum::<usize>()
        )));
    }
    let m0 = snap.common_mass().ok_or_else(|| {
        Error::Invalid("the particles have several masses: a dump of one type needs one".into())
    })?;
    let entry = |data_type, tag: &str, values| HeaderEntry {
        data_type,
        tag: tag.to_owned(),
        values,
    };
    let real = |tag: &str, v: f64| entry(DataType::DefaultReal, tag, HeaderValues::Real(vec![v]));
    let mut npartoftype = vec![0; 8];
    npartoftype[0] = n as i64;
    let mut massoftype = vec![0.0; 8];
    massoftype[0] = m0;
    let mut header = vec![
        entry(
            DataType::DefaultInt,
            "npartoftype",
            HeaderValues::Int(npartoftype),
        ),
        entry(
            DataType::DefaultInt,
            "nblocks",
            HeaderValues::Int(vec![blocks.len() as i64]),
        ),
        entry(DataType::Int4, "iexternalforce", HeaderValues::Int(vec![1])),
        real("time", snap.meta.time),
        entry(
            DataType::DefaultReal,
            "massoftype",
            HeaderValues::Real(massoftype),
        ),
    ];
    if let Some(eos) = snap.meta.eos {
        header.push(entry(DataType::Int4, "ieos", HeaderValues::Int(vec![3])));
        header.push(real("RK2", 1.5 * eos.cs0().powi(2)));
        header.push(real("qfacdisc", eos.q() / 2.0));
    }
    header.extend(snap.meta.hfact.map(|h| real("hfact", h)));
    header.extend(snap.meta.av.as_ref().map(|av| real("alpha", av.alpha)));
    const TAGS: [&str; 6] = ["x", "y", "z", "vx", "vy", "vz"];
    let cols = TAGS
        .iter()
        .map(|c| snap.f64s(c))
        .collect::<Result<Vec<_>>>()?;
    let h: Vec<f32> = snap
        .f64s("h")?
        .iter()
        .enumerate()
        .map(|(i, &h)| if accreted(i) { -(h as f32) } else { h as f32 })
        .collect();
    let mut start = 0;
    let mut domains = Vec::with_capacity(blocks.len());
    for &b in blocks {
        let r = start..start + b;
        start += b;
        let mut gas = vec![ArraySpec::new(
            "iorig",
            DataType::Int8,
            ArrayData::I8((r.start as i64 + 1..=r.end as i64).collect()),
        )];
        for (tag, c) in TAGS.iter().zip(&cols) {
            gas.push(ArraySpec::new(
                tag,
                DataType::DefaultReal,
                ArrayData::F8(c[r.clone()].to_vec()),
            ));
        }
        gas.push(ArraySpec::new(
            "h",
            DataType::Real4,
            ArrayData::F4(h[r].to_vec()),
        ));
        domains.push(vec![BlockSpec { n: b, arrays: gas }, BlockSpec::default()]);
    }
    Ok(DumpSpec {
        byte_order: ByteOrder::Little,
        real_bytes: 8,
        int_bytes: 4,
        version: 1,
        file_id: "FT:Phantom:2026.0.1: (hydro): discdiag synthetic disc".to_owned(),
        header,
        domains,
        max_subrecord,
    })
}

/// Longest subrecord gfortran writes (2³¹ − 9 bytes): longer records are split.
pub const GFORTRAN_MAX_SUBRECORD: usize = 2_147_483_639;
/// Length of the file identifier record; shorter identifiers are blank-padded.
const FILE_ID_LEN: usize = 100;
/// Capacity of the output buffer, and size of the pieces arrays are encoded in.
const CHUNK: usize = 64 * 1024;

/// One array of an array block.
#[derive(Debug, Clone, PartialEq)]
pub struct ArraySpec {
    /// Tag, at most 16 bytes (blank-padded in the file).
    pub tag: String,
    /// Type section the array is written in.
    pub data_type: DataType,
    /// Values, stored as [`ArrayData`] of the width of `data_type` in the file (for
    /// example `F4` for a default real in a dump with 4-byte default reals). Their number
    /// gives the length of the record, whatever the block's element count.
    pub data: ArrayData,
}

impl ArraySpec {
    /// An array with tag `tag`.
    pub fn new(tag: &str, data_type: DataType, data: ArrayData) -> ArraySpec {
        ArraySpec {
            tag: tag.to_owned(),
            data_type,
            data,
        }
    }
}

/// One array block of one MPI domain.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BlockSpec {
    /// Element count written in the block header (not checked against the arrays).
    pub n: usize,
    /// The arrays, in any order: they are written grouped by type, in type order, and in
    /// the order given within a type.
    pub arrays: Vec<ArraySpec>,
}

/// A dump to be written by [`write_dump`].
#[derive(Debug, Clone, PartialEq)]
pub struct DumpSpec {
    /// Byte order of the markers and of every value.
    pub byte_order: ByteOrder,
    /// Width of the default real, 4 or 8 bytes.
    pub real_bytes: u8,
    /// Width of the default integer, 4 or 8 bytes.
    pub int_bytes: u8,
    /// Value written as `iversion` in the first record: 1 for the current format;
    /// [`read_dump`](super::phantom_dump::read_dump) takes 0 and 690706 as version 0 and
    /// rejects other values.
    pub version: i64,
    /// File identifier, at most 100 bytes, e.g. `FT:Phantom:2026.0.1: (hydro): …`
    /// (`F` full or `S` small dump, `T` tagged).
    pub file_id: String,
    /// Global header. The entries of each section are written in the order given here;
    /// an entry with several values (`npartoftype`, `massoftype`) is written as its tag
    /// repeated once per value. Reals are rounded to `f32` in 4-byte sections; integers
    /// must fit the width of their section.
    pub header: Vec<HeaderEntry>,
    /// Per MPI domain, its array blocks (2 for hydrodynamics: gas and sinks; 4 with MHD).
    /// The number of array blocks written (`nblockarrays`) is the total over domains.
    pub domains: Vec<Vec<BlockSpec>>,
    /// Records after the first whose payload is longer than this are split into gfortran
    /// subrecords of at most this many bytes (1 to `i32::MAX`);
    /// [`GFORTRAN_MAX_SUBRECORD`] gives the files gfortran writes. The first record (the
    /// magic numbers) is never split: readers take the byte order from its leading
    /// marker.
    pub max_subrecord: usize,
}

/// Writes the dump described by `spec` to `out`, streaming: arrays are encoded in pieces
/// of 64 KiB and the output is buffered, so `out` can be an unbuffered file. Fails with
/// [`io::ErrorKind::InvalidInput`], before anything is written, if `spec` cannot be
/// encoded (see the module docs), and with the error of `out` if writing fails.
pub fn write_dump(spec: &DumpSpec, out: &mut impl Write) -> io::Result<()> {
    let layout = Layout {
        order: spec.byte_order,
        real_bytes: spec.real_bytes,
        int_bytes: spec.int_bytes,
    };
    if !matches!(layout.real_bytes, 4 | 8) || !matches!(layout.int_bytes, 4 | 8) {
        return Err(invalid(format!(
            "default real of {} and default integer of {} bytes (each must be 4 or 8)",
            layout.real_bytes, layout.int_bytes
        )));
    }
    if spec.max_subrecord == 0 || i32::try_from(spec.max_subrecord).is_err() {
        return Err(invalid(format!(
            "maximum subrecord length {} is not 1 to {}",
            spec.max_subrecord,
            i32::MAX
        )));
    }
    let file_id = file_id_record(&spec.file_id)?;
    let magic = magic_record(spec.version, layout)?;
    let header = header_records(&spec.header, layout)?;
    let nblockarrays = count_bytes(spec.domains.iter().map(Vec::len).sum(), layout)?;
    // Block headers and tags of every domain, encoded before anything is written.
    let mut domains = Vec::with_capacity(spec.domains.len());
    for domain in &spec.domains {
        let mut heads = Vec::with_capacity(domain.len());
        let mut arrays = Vec::new();
        for block in domain {
            heads.push(block_header(block, layout)?);
            for data_type in DataType::ALL {
                for array in block.arrays.iter().filter(|a| a.data_type == data_type) {
                    check_storage(array, layout)?;
                    arrays.push((tag_bytes(&array.tag)?, &array.data));
                }
            }
        }
        domains.push((heads, arrays));
    }

    let mut w = Records {
        out: BufWriter::with_capacity(CHUNK, out),
        order: layout.order,
        limit: usize::MAX,
        len: 0,
        pos: 0,
        piece_start: 0,
        piece_end: 0,
    };
    w.record(&magic)?;
    w.limit = spec.max_subrecord;
    w.record(&file_id)?;
    for section in &header {
        w.record(&section.count)?;
        if let Some((tags, values)) = &section.tags_and_values {
            w.record(tags)?;
            w.record(values)?;
        }
    }
    w.record(&nblockarrays)?;
    for (heads, arrays) in &domains {
        for head in heads {
            w.record(head)?;
        }
        for (tag, data) in arrays {
            w.record(tag)?;
            w.array(data)?;
        }
    }
    w.out.flush()
}

/// An [`io::ErrorKind::InvalidInput`] error.
fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// A count as the `i64` it is encoded from.
fn usize_to_i64(n: usize) -> io::Result<i64> {
    i64::try_from(n).map_err(|_| invalid(format!("count {n} too large")))
}

/// A count as a default integer.
fn count_bytes(n: usize, layout: Layout) -> io::Result<Vec<u8>> {
    let width = DataType::DefaultInt.bytes(layout);
    int_bytes(usize_to_i64(n)?, width, layout.order)
}

/// The signed integer `v` in `width` (1, 2, 4 or 8) bytes, if it fits.
fn int_bytes(v: i64, width: u64, order: ByteOrder) -> io::Result<Vec<u8>> {
    let out_of_range = || invalid(format!("integer {v} does not fit in {width} bytes"));
    Ok(match width {
        1 => encode(i8::try_from(v).map_err(|_| out_of_range())?, order),
        2 => encode(i16::try_from(v).map_err(|_| out_of_range())?, order),
        4 => encode(i32::try_from(v).map_err(|_| out_of_range())?, order),
        8 => encode(v, order),
        _ => return Err(out_of_range()),
    })
}

/// The real `v` in `width` (4, rounded to `f32`, or 8) bytes.
fn real_bytes(v: f64, width: u64, order: ByteOrder) -> io::Result<Vec<u8>> {
    match width {
        // Rounding to the section's width is documented on `DumpSpec::header`.
        4 => Ok(encode(v as f32, order)),
        8 => Ok(encode(v, order)),
        _ => Err(invalid(format!("no real type of {width} bytes"))),
    }
}

/// Payload of record 1: the magic numbers and the format version.
fn magic_record(version: i64, layout: Layout) -> io::Result<Vec<u8>> {
    let order = layout.order;
    let mut p = int_bytes(INT1, 4, order)?;
    p.extend(real_bytes(
        INT2 as f64,
        DataType::DefaultReal.bytes(layout),
        order,
    )?);
    p.extend(int_bytes(INT2, 4, order)?);
    p.extend(int_bytes(
        version,
        DataType::DefaultInt.bytes(layout),
        order,
    )?);
    p.extend(int_bytes(INT1_OLD, 4, order)?);
    Ok(p)
}

/// Payload of record 2: the identifier, blank-padded to 100 bytes.
fn file_id_record(file_id: &str) -> io::Result<Vec<u8>> {
    let mut id = file_id.as_bytes().to_vec();
    if id.len() > FILE_ID_LEN {
        return Err(invalid(format!(
            "file identifier of {} bytes (at most {FILE_ID_LEN})",
            id.len()
        )));
    }
    id.resize(FILE_ID_LEN, b' ');
    Ok(id)
}

/// A tag blank-padded to 16 bytes.
fn tag_bytes(tag: &str) -> io::Result<Vec<u8>> {
    let mut t = tag.as_bytes().to_vec();
    if t.len() > TAG_LEN {
        return Err(invalid(format!(
            "tag '{tag}' is longer than {TAG_LEN} bytes"
        )));
    }
    t.resize(TAG_LEN, b' ');
    Ok(t)
}

/// The encoded records of one header section.
struct Section {
    /// Payload of the count record.
    count: Vec<u8>,
    /// Payloads of the tags and values records, if the count is not 0.
    tags_and_values: Option<(Vec<u8>, Vec<u8>)>,
}

/// Encodes the header, section by section in type order.
fn header_records(header: &[HeaderEntry], layout: Layout) -> io::Result<Vec<Section>> {
    let mut sections = Vec::with_capacity(DataType::ALL.len());
    for data_type in DataType::ALL {
        let width = data_type.bytes(layout);
        let is_real = matches!(
            data_type,
            DataType::DefaultReal | DataType::Real4 | DataType::Real8
        );
        let (mut tags, mut values, mut count) = (Vec::new(), Vec::new(), 0usize);
        for entry in header.iter().filter(|e| e.data_type == data_type) {
            let tag = tag_bytes(&entry.tag)?;
            match (&entry.values, is_real) {
                (HeaderValues::Int(v), false) => {
                    for &x in v {
                        values.extend(int_bytes(x, width, layout.order)?);
                    }
                }
                (HeaderValues::Real(v), true) => {
                    for &x in v {
                        values.extend(real_bytes(x, width, layout.order)?);
                    }
                }
                _ => {
                    return Err(invalid(format!(
                        "header tag '{}': values of the wrong kind for the {} section",
                        entry.tag,
                        data_type.name()
                    )));
                }
            }
            for _ in 0..entry.values.len() {
                tags.extend_from_slice(&tag);
            }
            count += entry.values.len();
        }
        sections.push(Section {
            count: count_bytes(count, layout)?,
            tags_and_values: (count > 0).then_some((tags, values)),
        });
    }
    Ok(sections)
}

/// Checks that the values of `array` are stored in the width of its type.
fn check_storage(array: &ArraySpec, layout: Layout) -> io::Result<()> {
    let needed = ArrayData::empty(array.data_type, layout);
    if std::mem::discriminant(&needed) != std::mem::discriminant(&array.data) {
        return Err(invalid(format!(
            "array '{}' ({}): values stored as {}, the file needs {}",
            array.tag,
            array.data_type.name(),
            storage(&array.data),
            storage(&needed)
        )));
    }
    Ok(())
}

/// How the values of `data` are stored, for messages.
fn storage(data: &ArrayData) -> &'static str {
    match data {
        ArrayData::I1(_) => "1-byte integers",
        ArrayData::I2(_) => "2-byte integers",
        ArrayData::I4(_) => "4-byte integers",
        ArrayData::I8(_) => "8-byte integers",
        ArrayData::F4(_) => "4-byte reals",
        ArrayData::F8(_) => "8-byte reals",
    }
}

/// Payload of the header of an array block: element count (int64) and the number of
/// arrays of each type (default integers).
fn block_header(block: &BlockSpec, layout: Layout) -> io::Result<Vec<u8>> {
    let mut p = int_bytes(usize_to_i64(block.n)?, 8, layout.order)?;
    for data_type in DataType::ALL {
        let count = block
            .arrays
            .iter()
            .filter(|a| a.data_type == data_type)
            .count();
        p.extend(count_bytes(count, layout)?);
    }
    Ok(p)
}

/// Numbers that arrays are written from.
trait Value: Copy {
    /// The bytes of the value.
    type Bytes: AsRef<[u8]>;
    /// Little-endian bytes.
    fn le(self) -> Self::Bytes;
    /// Big-endian bytes.
    fn be(self) -> Self::Bytes;
}

macro_rules! value {
    ($($t:ty),*) => {
        $(impl Value for $t {
            type Bytes = [u8; std::mem::size_of::<$t>()];
            fn le(self) -> Self::Bytes {
                self.to_le_bytes()
            }
            fn be(self) -> Self::Bytes {
                self.to_be_bytes()
            }
        })*
    };
}
value!(i8, i16, i32, i64, f32, f64);

/// The bytes of one value in `order`.
fn encode<T: Value>(v: T, order: ByteOrder) -> Vec<u8> {
    match order {
        ByteOrder::Little => v.le().as_ref().to_vec(),
        ByteOrder::Big => v.be().as_ref().to_vec(),
    }
}

/// The output, written as Fortran records, with the state of the record being written.
struct Records<W: Write> {
    out: W,
    order: ByteOrder,
    /// Longest subrecord (`usize::MAX` while the first record, never split, is written).
    limit: usize,
    /// Payload length of the current record.
    len: usize,
    /// Payload bytes of the current record written so far.
    pos: usize,
    /// Payload offsets of the current subrecord (the whole record if it is not split).
    piece_start: usize,
    piece_end: usize,
}

impl<W: Write> Records<W> {
    /// Writes a record marker.
    fn marker(&mut self, len: usize, negative: bool) -> io::Result<()> {
        let len = i32::try_from(len).map_err(|_| invalid(format!("subrecord of {len} bytes")))?;
        let value = if negative { -len } else { len };
        let bytes = encode(value, self.order);
        self.out.write_all(&bytes)
    }

    /// Starts the subrecord at payload offset `start`: a negative leading marker if
    /// another one follows.
    fn open_piece(&mut self, start: usize) -> io::Result<()> {
        self.piece_start = start;
        self.piece_end = start.saturating_add(self.limit).min(self.len);
        self.marker(self.piece_end - start, self.piece_end < self.len)
    }

    /// Ends the current subrecord: a negative trailing marker if one precedes it.
    fn close_piece(&mut self) -> io::Result<()> {
        self.marker(self.piece_end - self.piece_start, self.piece_start > 0)
    }

    /// Starts a record of `len` payload bytes.
    fn begin(&mut self, len: usize) -> io::Result<()> {
        self.len = len;
        self.pos = 0;
        self.open_piece(0)
    }

    /// Writes the next payload bytes of the current record.
    fn put(&mut self, mut bytes: &[u8]) -> io::Result<()> {
        while !bytes.is_empty() {
            if self.pos == self.piece_end {
                if self.pos == self.len {
                    return Err(invalid("record payload longer than announced".to_owned()));
                }
                self.close_piece()?;
                self.open_piece(self.pos)?;
            }
            let take = (self.piece_end - self.pos).min(bytes.len());
            let (head, tail) = bytes.split_at(take);
            self.out.write_all(head)?;
            self.pos += take;
            bytes = tail;
        }
        Ok(())
    }

    /// Ends the current record, whose payload must be complete.
    fn end(&mut self) -> io::Result<()> {
        if self.pos != self.len {
            return Err(invalid("record payload shorter than announced".to_owned()));
        }
        self.close_piece()
    }

    /// Writes a record with payload `payload`.
    fn record(&mut self, payload: &[u8]) -> io::Result<()> {
        self.begin(payload.len())?;
        self.put(payload)?;
        self.end()
    }

    /// Writes a record holding the values of `data`.
    fn array(&mut self, data: &ArrayData) -> io::Result<()> {
        match data {
            ArrayData::I1(v) => self.values(v),
            ArrayData::I2(v) => self.values(v),
            ArrayData::I4(v) => self.values(v),
            ArrayData::I8(v) => self.values(v),
            ArrayData::F4(v) => self.values(v),
            ArrayData::F8(v) => self.values(v),
        }
    }

    /// Writes a record holding `values`, encoded in pieces of about 64 KiB.
    fn values<T: Value>(&mut self, values: &[T]) -> io::Result<()> {
        let size = std::mem::size_of::<T>();
        let len = values
            .len()
            .checked_mul(size)
            .ok_or_else(|| invalid(format!("{} values too many", values.len())))?;
        self.begin(len)?;
        let mut buf = Vec::with_capacity(CHUNK);
        for chunk in values.chunks(CHUNK / size) {
            buf.clear();
            match self.order {
                ByteOrder::Little => chunk
                    .iter()
                    .for_each(|v| buf.extend_from_slice(v.le().as_ref())),
                ByteOrder::Big => chunk
                    .iter()
                    .for_each(|v| buf.extend_from_slice(v.be().as_ref())),
            }
            self.put(&buf)?;
        }
        self.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dump with one 5-value int4 array (20 bytes) in its gas block.
    fn spec() -> DumpSpec {
        DumpSpec {
            byte_order: ByteOrder::Little,
            real_bytes: 8,
            int_bytes: 4,
            version: 1,
            file_id: "FT:Phantom".to_owned(),
            header: vec![HeaderEntry {
                data_type: DataType::Int1,
                tag: "flag".to_owned(),
                values: HeaderValues::Int(vec![-3, 7]),
            }],
            domains: vec![vec![
                BlockSpec {
                    n: 5,
                    arrays: vec![ArraySpec::new(
                        "i",
                        DataType::Int4,
                        ArrayData::I4(vec![1, 2, 3, 4, 5]),
                    )],
                },
                BlockSpec::default(),
            ]],
            max_subrecord: GFORTRAN_MAX_SUBRECORD,
        }
    }

    fn write(spec: &DumpSpec) -> io::Result<Vec<u8>> {
        let mut out = Vec::new();
        write_dump(spec, &mut out).map(|()| out)
    }

    fn le(v: i32) -> [u8; 4] {
        v.to_le_bytes()
    }

    /// The dump of a synthetic disc in three MPI blocks reads back as the
    /// disc: the positions and velocities bit for bit, h rounded to real4,
    /// the accreted particles left out and their mass counted, the header's
    /// EOS, hfact and star.
    #[test]
    fn a_snapshot_dump_reads_back_as_the_snapshot() {
        let disc = crate::synthetic::disc(1000, 5, 0.5).unwrap();
        let accreted = |i: usize| i % 100 == 7;
        let spec = snapshot_dump(&disc, &[300, 600, 100], &accreted, 1000).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("disc_00000");
        std::fs::write(&path, write(&spec).unwrap()).unwrap();
        let back = crate::io::read(&path, &Default::default()).unwrap();
        let kept: Vec<usize> = (0..1000).filter(|&i| !accreted(i)).collect();
        assert_eq!(back.len(), 990);
        for c in ["x", "y", "z", "vx", "vy", "vz", "h"] {
            let (want, got) = (disc.f64s(c).unwrap(), back.f64s(c).unwrap());
            for (&i, &g) in kept.iter().zip(got) {
                let w = if c == "h" {
                    f64::from(want[i] as f32)
                } else {
                    want[i]
                };
                assert_eq!(g, w, "{c} of particle {i}");
            }
        }
        let ids: Vec<u64> = kept.iter().map(|&i| i as u64 + 1).collect();
        assert_eq!(back.ids().unwrap(), ids);
        assert_eq!(back.meta.accreted.count, 10);
        assert!((back.meta.accreted.mass - 10.0 * 1e-5).abs() <= 1e-18);
        let eos = back.meta.eos.unwrap();
        assert!((eos.cs0() - 0.05).abs() <= 1e-15 && (eos.q() - 0.75).abs() <= 1e-15);
        assert_eq!(
            (back.meta.hfact, back.meta.m_star, back.meta.time),
            (Some(1.14), Some(1.0), 0.5)
        );
        let e = snapshot_dump(&disc, &[999], &accreted, 1000).unwrap_err();
        assert!(e.to_string().contains("1000"), "{e}");
    }

    #[test]
    fn long_records_are_split_into_gfortran_subrecords() {
        let whole = write(&spec()).unwrap();
        // The array record is last: marker, 20 bytes, marker.
        let tail = whole.len() - 28;
        assert_eq!(whole[tail..tail + 4], le(20));
        let mut split_spec = spec();
        split_spec.max_subrecord = 8;
        let split = write(&split_spec).unwrap();
        let values: Vec<u8> = (1..=5).flat_map(le).collect();
        let mut expected = Vec::new();
        for (lead, range, trail) in [(-8, 0..8, 8), (-8, 8..16, -8), (4, 16..20, -4)] {
            expected.extend(le(lead));
            expected.extend(&values[range]);
            expected.extend(le(trail));
        }
        assert_eq!(split[split.len() - expected.len()..], expected[..]);
        // The first record (24 bytes) is not split.
        assert_eq!(split[..4], le(24));
        assert_eq!(split[28..32], le(24));
    }

    /// A change to a spec.
    type Change = fn(&mut DumpSpec);

    #[test]
    fn specs_that_cannot_be_encoded_write_nothing() {
        let cases: [(&str, Change); 8] = [
            ("4 or 8", |s| s.real_bytes = 6),
            ("4 or 8", |s| s.int_bytes = 2),
            ("subrecord", |s| s.max_subrecord = 0),
            ("file identifier", |s| s.file_id = "F".repeat(101)),
            ("does not fit", |s| {
                s.header[0].values = HeaderValues::Int(vec![300]);
            }),
            ("wrong kind", |s| {
                s.header[0].values = HeaderValues::Real(vec![1.0]);
            }),
            ("longer than 16", |s| {
                s.domains[0][0].arrays[0].tag = "a_tag_of_17_bytes".to_owned();
            }),
            ("the file needs 4-byte integers", |s| {
                s.domains[0][0].arrays[0].data = ArrayData::I8(vec![1; 5]);
            }),
        ];
        for (message, change) in cases {
            let mut s = spec();
            change(&mut s);
            let mut out = Vec::new();
            let err = write_dump(&s, &mut out).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidInput);
            assert!(err.to_string().contains(message), "{err}");
            assert!(out.is_empty());
        }
    }
}
