//! Reader for Phantom's native dump format (Fortran unformatted sequential, tagged).
//!
//! The layout is described in `shared/formats/phantom-dump.md`. In short: a dump is a
//! sequence of Fortran records (4-byte length, payload, the same 4-byte length), holding
//! the magic numbers, a 100-character file identifier, a global header of tagged values
//! in eight type sections, and the array blocks (gas particles, sinks and, with MHD, two
//! more), repeated once per MPI domain. [`super::phantom_write`] writes the format.
//!
//! The reader:
//!
//! * takes the byte order from the first record marker and the widths of the default real
//!   and default integer from the layout of the first record;
//! * checks both markers of every record and every record length against the remaining
//!   file size before it allocates anything, so no input can make it panic or allocate
//!   more than the file holds;
//! * reads each selected array straight into its `Vec` (one copy, no intermediate buffer),
//!   swapping the bytes of each piece after it is read when the file is not in the
//!   machine's byte order, and seeks past the arrays the caller did not select;
//! * accepts records that gfortran split into subrecords (records over 2 GiB);
//! * concatenates the array blocks of the MPI domains;
//! * reads, on request ([`read_dump_rows`]), only a contiguous range of the particles of
//!   the gas block (in their order over the MPI domains): each domain's element counts
//!   say which part of the range its arrays hold, and the reader seeks inside each array
//!   record (across gfortran subrecords) to that part, so that a process reads about its
//!   share of the file.
//!
//! Every array block of the file is returned as a [`Block`] with its element count and
//! the list of its arrays; `select(block index, tag)` decides which arrays are loaded.
//! Blocks 2 and 3 of MHD dumps (empty, and the magnetic field) are loaded only if
//! `select` asks for them.
//!
//! ```no_run
//! use discdiag_analysis::io::phantom_dump::read_dump;
//! use std::path::Path;
//!
//! let wanted = ["x", "y", "z", "h"];
//! let mut dump = read_dump(Path::new("disc_00010"), &|block, tag| {
//!     block == 0 && wanted.contains(&tag)
//! })?;
//! let time = dump.header.real("time");
//! let mass = dump.header.reals("massoftype").and_then(|m| m.first().copied());
//! let gas = &mut dump.blocks[0];
//! let x: Vec<f64> = gas.take("x").map(|a| a.into_f64()).unwrap_or_default();
//! # let _ = (time, mass, x);
//! # Ok::<(), discdiag_analysis::io::phantom_dump::PhantomError>(())
//! ```

use std::collections::HashMap;
use std::fs::File;
use std::io::{self, BufReader, Read, Seek, SeekFrom};
use std::ops::Range;
use std::path::Path;

use bytemuck::Pod;

/// First magic number (`int1` in Phantom).
pub(crate) const INT1: i64 = 60769;
/// Second magic number (`int2`), also written as the real `r1`.
pub(crate) const INT2: i64 = 60878;
/// Old first magic number (`int1o`); also the third magic number and version-0 marker.
pub(crate) const INT1_OLD: i64 = 690706;
/// Old second magic number (`int2o`).
const INT2_OLD: i64 = 780806;
/// Length of every tag, in bytes.
pub(crate) const TAG_LEN: usize = 16;
/// Longest file identifier accepted (Phantom writes 100 characters).
const MAX_FILE_ID: u64 = 1024;
/// Capacity of the read buffer for small records; bigger payloads bypass it.
const BUF_CAPACITY: usize = 64 * 1024;
/// Bytes read at a time into an array, so that a piece is swapped (in a file not in the
/// machine's byte order) while it is in cache.
const ARRAY_CHUNK: usize = 256 * 1024;
/// Sections searched by [`Header::ints`], in order.
const INT_SECTIONS: [DataType; 5] = [
    DataType::DefaultInt,
    DataType::Int4,
    DataType::Int8,
    DataType::Int2,
    DataType::Int1,
];
/// Sections searched by [`Header::reals`], in order.
const REAL_SECTIONS: [DataType; 3] = [DataType::DefaultReal, DataType::Real8, DataType::Real4];

/// An error found while reading a Phantom dump. Offsets count bytes from the start of the
/// dump; records are numbered from 1 in file order. The caller adds the file name.
#[derive(Debug, thiserror::Error)]
pub enum PhantomError {
    /// The underlying reader failed.
    #[error("I/O error at byte {offset}: {source}")]
    Io {
        /// Position of the reader when the error happened.
        offset: u64,
        /// The error of the reader.
        #[source]
        source: io::Error,
    },
    /// The file does not start like a Phantom dump.
    #[error("not a Phantom dump: {0}")]
    NotPhantom(String),
    /// A record's leading marker claims more bytes than the file has left.
    #[error(
        "truncated file: record {record} at byte {offset} claims {claimed} bytes \
         (plus a 4-byte trailing marker) but only {remaining} bytes remain"
    )]
    Truncated {
        /// Number of the record.
        record: u64,
        /// Offset of the record's leading marker.
        offset: u64,
        /// Payload length claimed by the marker.
        claimed: u64,
        /// Bytes left in the file after the leading marker.
        remaining: u64,
    },
    /// The file ends where a record marker should be.
    #[error(
        "truncated file: record {record} needs a 4-byte record marker at byte {marker_offset} \
         but only {remaining} bytes remain"
    )]
    TruncatedMarker {
        /// Number of the record.
        record: u64,
        /// Offset where the marker should start.
        marker_offset: u64,
        /// Bytes left in the file there.
        remaining: u64,
    },
    /// The leading and trailing markers of a record (or subrecord) differ.
    #[error(
        "record {record} at byte {offset}: leading record marker {leading} does not match \
         trailing marker {trailing}"
    )]
    MarkerMismatch {
        /// Number of the record.
        record: u64,
        /// Offset of the record's leading marker.
        offset: u64,
        /// Value of the (sub)record's leading marker.
        leading: i64,
        /// Value of its trailing marker.
        trailing: i64,
    },
    /// A trailing marker of the right length but the wrong sign: in
    /// gfortran's subrecords a negative trailing marker says that another
    /// subrecord precedes, so its sign must match the chain.
    #[error(
        "record {record} at byte {offset}: trailing marker {trailing} has the wrong sign, \
         expected {expected} ({why})"
    )]
    MarkerSign {
        /// Number of the record.
        record: u64,
        /// Offset of the record's leading marker.
        offset: u64,
        /// Value of the trailing marker.
        trailing: i64,
        /// The value the chain of subrecords requires.
        expected: i64,
        /// What the sign says.
        why: &'static str,
    },
    /// A record's length is not what its content requires.
    #[error("record {record} at byte {offset} ({what}) has {len} bytes, expected {expected}")]
    RecordLength {
        /// Number of the record.
        record: u64,
        /// Offset of the record's leading marker.
        offset: u64,
        /// What the record holds, e.g. the array's tag, type and block.
        what: String,
        /// Its payload length.
        len: u64,
        /// The length its content requires.
        expected: u64,
    },
    /// A valid Phantom dump of a kind this reader does not handle.
    #[error("unsupported Phantom dump: {0}")]
    Unsupported(String),
    /// A count or a structure that cannot be right (negative, too large, inconsistent).
    #[error("record {record} at byte {offset}: {reason}")]
    Invalid {
        /// Number of the record concerned (or the last record read).
        record: u64,
        /// Offset of that record's leading marker.
        offset: u64,
        /// What is wrong.
        reason: String,
    },
    /// Bytes follow the last array block.
    #[error("{extra} bytes of trailing data after the last array block, from byte {offset}")]
    TrailingData {
        /// Offset of the first byte after the last record.
        offset: u64,
        /// Number of bytes left over.
        extra: u64,
    },
}

/// The error of a trailing marker whose length is right and whose sign is
/// not: negative exactly when a subrecord precedes (`preceded`).
fn sign_error(record: u64, offset: u64, trailing: i32, preceded: bool) -> PhantomError {
    let t = i64::from(trailing);
    PhantomError::MarkerSign {
        record,
        offset,
        trailing: t,
        expected: if preceded { -t.abs() } else { t.abs() },
        why: if preceded {
            "a subrecord precedes this one, so it must be negative"
        } else {
            "no subrecord precedes this one, so it must be positive"
        },
    }
}

/// Byte order of a dump file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ByteOrder {
    /// Little endian (x86-64, the usual case).
    Little,
    /// Big endian (Phantom built with `ENDIAN=BIG`).
    Big,
}

impl ByteOrder {
    /// Whether this is the byte order of the machine running the reader.
    fn is_native(self) -> bool {
        match self {
            ByteOrder::Little => cfg!(target_endian = "little"),
            ByteOrder::Big => cfg!(target_endian = "big"),
        }
    }
}

/// The eight data types of the format, in the order of their sections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DataType {
    /// Default integer (4 bytes, or 8 in builds with 8-byte default integers).
    DefaultInt,
    /// 1-byte integer.
    Int1,
    /// 2-byte integer.
    Int2,
    /// 4-byte integer.
    Int4,
    /// 8-byte integer.
    Int8,
    /// Default real (8 bytes in full dumps of double-precision builds, else 4).
    DefaultReal,
    /// 4-byte real.
    Real4,
    /// 8-byte real.
    Real8,
}

impl DataType {
    /// All types in file order (type index k = 1…8).
    pub const ALL: [DataType; 8] = [
        DataType::DefaultInt,
        DataType::Int1,
        DataType::Int2,
        DataType::Int4,
        DataType::Int8,
        DataType::DefaultReal,
        DataType::Real4,
        DataType::Real8,
    ];

    /// Phantom's name of the type.
    pub fn name(self) -> &'static str {
        match self {
            DataType::DefaultInt => "default int",
            DataType::Int1 => "int1",
            DataType::Int2 => "int2",
            DataType::Int4 => "int4",
            DataType::Int8 => "int8",
            DataType::DefaultReal => "default real",
            DataType::Real4 => "real4",
            DataType::Real8 => "real8",
        }
    }

    /// Size in bytes of one value of this type in a file with the given layout.
    pub(crate) fn bytes(self, layout: Layout) -> u64 {
        match self {
            DataType::Int1 => 1,
            DataType::Int2 => 2,
            DataType::Int4 | DataType::Real4 => 4,
            DataType::Int8 | DataType::Real8 => 8,
            DataType::DefaultInt => u64::from(layout.int_bytes),
            DataType::DefaultReal => u64::from(layout.real_bytes),
        }
    }
}

/// The values of one array, in the width stored in the file.
#[derive(Debug, Clone, PartialEq)]
pub enum ArrayData {
    /// 1-byte integers.
    I1(Vec<i8>),
    /// 2-byte integers.
    I2(Vec<i16>),
    /// 4-byte integers (int4, or default integers of 4 bytes).
    I4(Vec<i32>),
    /// 8-byte integers (int8, or default integers of 8 bytes).
    I8(Vec<i64>),
    /// 4-byte reals (real4, or default reals of 4 bytes).
    F4(Vec<f32>),
    /// 8-byte reals (real8, or default reals of 8 bytes).
    F8(Vec<f64>),
}

impl ArrayData {
    /// An empty array of the storage used for `data_type` in a file with `layout`.
    pub(crate) fn empty(data_type: DataType, layout: Layout) -> ArrayData {
        match (data_type, layout.int_bytes, layout.real_bytes) {
            (DataType::Int1, _, _) => ArrayData::I1(Vec::new()),
            (DataType::Int2, _, _) => ArrayData::I2(Vec::new()),
            (DataType::Int4, _, _) | (DataType::DefaultInt, 4, _) => ArrayData::I4(Vec::new()),
            (DataType::Int8 | DataType::DefaultInt, _, _) => ArrayData::I8(Vec::new()),
            (DataType::Real4, _, _) | (DataType::DefaultReal, _, 4) => ArrayData::F4(Vec::new()),
            (DataType::Real8 | DataType::DefaultReal, _, _) => ArrayData::F8(Vec::new()),
        }
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            ArrayData::I1(v) => v.len(),
            ArrayData::I2(v) => v.len(),
            ArrayData::I4(v) => v.len(),
            ArrayData::I8(v) => v.len(),
            ArrayData::F4(v) => v.len(),
            ArrayData::F8(v) => v.len(),
        }
    }

    /// Whether the array has no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Size in bytes of one value.
    pub fn element_bytes(&self) -> usize {
        match self {
            ArrayData::I1(_) => 1,
            ArrayData::I2(_) => 2,
            ArrayData::I4(_) | ArrayData::F4(_) => 4,
            ArrayData::I8(_) | ArrayData::F8(_) => 8,
        }
    }

    /// The values as `f64`: moved out without a copy if they are `F8`, else converted
    /// (exactly, except for 8-byte integers beyond ±2⁵³, which are rounded).
    pub fn into_f64(self) -> Vec<f64> {
        match self {
            ArrayData::I1(v) => v.into_iter().map(f64::from).collect(),
            ArrayData::I2(v) => v.into_iter().map(f64::from).collect(),
            ArrayData::I4(v) => v.into_iter().map(f64::from).collect(),
            // Rounding above 2^53 is documented above.
            ArrayData::I8(v) => v.into_iter().map(|x| x as f64).collect(),
            ArrayData::F4(v) => v.into_iter().map(f64::from).collect(),
            ArrayData::F8(v) => v,
        }
    }

    /// The values as `i64` if they are integers (moved out without a copy if they are
    /// `I8`), `None` for reals.
    pub fn into_i64(self) -> Option<Vec<i64>> {
        match self {
            ArrayData::I1(v) => Some(v.into_iter().map(i64::from).collect()),
            ArrayData::I2(v) => Some(v.into_iter().map(i64::from).collect()),
            ArrayData::I4(v) => Some(v.into_iter().map(i64::from).collect()),
            ArrayData::I8(v) => Some(v),
            ArrayData::F4(_) | ArrayData::F8(_) => None,
        }
    }
}

/// The values of one header tag: integers widened to `i64`, reals to `f64` (exactly).
#[derive(Debug, Clone, PartialEq)]
pub enum HeaderValues {
    /// Values of an integer section.
    Int(Vec<i64>),
    /// Values of a real section.
    Real(Vec<f64>),
}

impl HeaderValues {
    /// Number of values (more than one for a tag repeated in its section).
    pub fn len(&self) -> usize {
        match self {
            HeaderValues::Int(v) => v.len(),
            HeaderValues::Real(v) => v.len(),
        }
    }

    /// Whether there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// An empty list of the same kind.
    fn empty_like(&self) -> HeaderValues {
        match self {
            HeaderValues::Int(_) => HeaderValues::Int(Vec::new()),
            HeaderValues::Real(_) => HeaderValues::Real(Vec::new()),
        }
    }

    /// Appends value `i` of `source` (same kind) to `self`.
    fn push_from(&mut self, source: &HeaderValues, i: usize) {
        match (self, source) {
            (HeaderValues::Int(d), HeaderValues::Int(s)) => d.extend(s.get(i)),
            (HeaderValues::Real(d), HeaderValues::Real(s)) => d.extend(s.get(i)),
            _ => {}
        }
    }
}

/// One tag of the global header.
#[derive(Debug, Clone, PartialEq)]
pub struct HeaderEntry {
    /// Section (type) the tag is in.
    pub data_type: DataType,
    /// Tag, trailing blanks removed.
    pub tag: String,
    /// Its values, in file order (one per occurrence of the tag in the section).
    pub values: HeaderValues,
}

/// The global header: tagged values kept per type section. A tag repeated within a
/// section (`npartoftype`, `massoftype`) is an array; the same tag in two sections
/// (`nparttot` as default int and int8) gives two entries.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Header {
    entries: Vec<HeaderEntry>,
}

impl Header {
    /// All entries, in file order (sections in type order, tags in order of first
    /// occurrence within their section).
    pub fn entries(&self) -> &[HeaderEntry] {
        &self.entries
    }

    /// The values of `tag` in the section of `data_type`.
    pub fn get(&self, data_type: DataType, tag: &str) -> Option<&HeaderValues> {
        self.entries
            .iter()
            .find(|e| e.data_type == data_type && e.tag == tag)
            .map(|e| &e.values)
    }

    /// The values of an integer tag, from the first section that has it, searched in
    /// the order default int, int4, int8, int2, int1.
    pub fn ints(&self, tag: &str) -> Option<&[i64]> {
        INT_SECTIONS.iter().find_map(|&t| match self.get(t, tag) {
            Some(HeaderValues::Int(v)) => Some(v.as_slice()),
            _ => None,
        })
    }

    /// The first (for a scalar, the only) value of an integer tag; see [`Header::ints`].
    pub fn int(&self, tag: &str) -> Option<i64> {
        self.ints(tag)?.first().copied()
    }

    /// The values of a real tag, from the first section that has it, searched in the
    /// order default real, real8, real4.
    pub fn reals(&self, tag: &str) -> Option<&[f64]> {
        REAL_SECTIONS.iter().find_map(|&t| match self.get(t, tag) {
            Some(HeaderValues::Real(v)) => Some(v.as_slice()),
            _ => None,
        })
    }

    /// The first (for a scalar, the only) value of a real tag; see [`Header::reals`].
    pub fn real(&self, tag: &str) -> Option<f64> {
        self.reals(tag)?.first().copied()
    }

    /// Adds one section: `tags[i]` has value `values[i]`; repeated tags are merged.
    fn add_section(&mut self, data_type: DataType, tags: Vec<String>, values: &HeaderValues) {
        let mut index: HashMap<String, usize> = HashMap::new();
        for (i, tag) in tags.into_iter().enumerate() {
            let slot = match index.get(&tag) {
                Some(&slot) => slot,
                None => {
                    let slot = self.entries.len();
                    index.insert(tag.clone(), slot);
                    self.entries.push(HeaderEntry {
                        data_type,
                        tag,
                        values: values.empty_like(),
                    });
                    slot
                }
            };
            if let Some(entry) = self.entries.get_mut(slot) {
                entry.values.push_from(values, i);
            }
        }
    }
}

/// One array block (block index 0: gas and other SPH particles; 1: sink particles;
/// 2 and 3 in MHD dumps: empty, and the magnetic field arrays), concatenated over MPI
/// domains.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Block {
    /// Number of elements (particles) in the block, summed over MPI domains.
    pub n: usize,
    /// Index, over all MPI domains, of the first loaded element: 0 unless only a range
    /// of the gas block was read ([`read_dump_rows`]).
    pub first: usize,
    /// The arrays that were selected, in file order: each of length `n`, or of the length
    /// of the range read.
    pub arrays: Vec<(String, ArrayData)>,
    /// Every array the file has in this block, loaded or not, in file order.
    pub available: Vec<(String, DataType)>,
}

impl Block {
    /// The loaded array `tag`.
    pub fn get(&self, tag: &str) -> Option<&ArrayData> {
        self.arrays.iter().find(|(t, _)| t == tag).map(|(_, a)| a)
    }

    /// Removes the loaded array `tag` from the block and returns it, without a copy.
    pub fn take(&mut self, tag: &str) -> Option<ArrayData> {
        let i = self.arrays.iter().position(|(t, _)| t == tag)?;
        Some(self.arrays.remove(i).1)
    }
}

/// A Phantom dump as read by [`read_dump`].
#[derive(Debug, Clone, PartialEq)]
pub struct Dump {
    /// Byte order of the file.
    pub byte_order: ByteOrder,
    /// Width of the default real, 4 or 8 bytes.
    pub real_bytes: u8,
    /// Width of the default integer, 4 or 8 bytes.
    pub int_bytes: u8,
    /// Format version, 0 or 1.
    pub version: u8,
    /// File identifier, trailing blanks removed, e.g. `FT:Phantom:2026.0.1: (hydro): …`.
    pub file_id: String,
    /// Full dump (`F…`), as opposed to a small dump (`S…`).
    pub full: bool,
    /// Number of MPI domains whose blocks were concatenated (header `nblocks`).
    pub mpi_blocks: u64,
    /// The global header.
    pub header: Header,
    /// The array blocks, one per array block index (2 for hydro, 4 for MHD).
    pub blocks: Vec<Block>,
}

/// Reads the dump at `path`, loading the arrays for which `select(block index, tag)` is
/// true and seeking past the others. The error does not name the file.
pub fn read_dump(path: &Path, select: &dyn Fn(usize, &str) -> bool) -> Result<Dump, PhantomError> {
    let io_err = |source| PhantomError::Io { offset: 0, source };
    let file = File::open(path).map_err(io_err)?;
    let len = file.metadata().map_err(io_err)?.len();
    read_dump_from(file, len, select)
}

/// Reads a dump of `len_bytes` bytes from `reader`, starting at its current position;
/// see [`read_dump`]. `len_bytes` must be the number of bytes from there to the end:
/// every record is checked against it before anything is allocated.
pub fn read_dump_from<R: Read + Seek>(
    reader: R,
    len_bytes: u64,
    select: &dyn Fn(usize, &str) -> bool,
) -> Result<Dump, PhantomError> {
    read_rows(reader, len_bytes, select, None)
}

/// Reads the dump at `path` as [`read_dump`] does, but loads of the gas block (block
/// index 0) only the particles `rows(n)` of its `n` over all MPI domains (clipped to
/// `0..n`), seeking past the others inside each array record; the other blocks are
/// loaded whole. The gas block's `first` is where the range starts. The error does not
/// name the file.
pub fn read_dump_rows(
    path: &Path,
    select: &dyn Fn(usize, &str) -> bool,
    rows: &dyn Fn(usize) -> Range<usize>,
) -> Result<Dump, PhantomError> {
    let io_err = |source| PhantomError::Io { offset: 0, source };
    let file = File::open(path).map_err(io_err)?;
    let len = file.metadata().map_err(io_err)?.len();
    read_dump_rows_from(file, len, select, rows)
}

/// [`read_dump_rows`] from `reader`, at its current position, with `len_bytes` bytes
/// from there to the end (see [`read_dump_from`]). The dump is passed twice: once loading
/// nothing, to find the number of particles of the gas block (the element counts of
/// every MPI domain, which follow the arrays of the domain before), then loading the
/// range.
pub fn read_dump_rows_from<R: Read + Seek>(
    mut reader: R,
    len_bytes: u64,
    select: &dyn Fn(usize, &str) -> bool,
    rows: &dyn Fn(usize) -> Range<usize>,
) -> Result<Dump, PhantomError> {
    let io_err = |source| PhantomError::Io { offset: 0, source };
    let start = reader.stream_position().map_err(io_err)?;
    let counted = read_rows(&mut reader, len_bytes, &|_, _| false, None)?;
    let n = counted.blocks.first().map_or(0, |b| b.n);
    let range = rows(n);
    let first = range.start.min(n);
    let range = first..range.end.clamp(first, n);
    reader.seek(SeekFrom::Start(start)).map_err(io_err)?;
    read_rows(reader, len_bytes, select, Some(range))
}

/// [`read_dump_from`], loading of the gas block only `rows` (all of it when `None`).
fn read_rows<R: Read + Seek>(
    reader: R,
    len_bytes: u64,
    select: &dyn Fn(usize, &str) -> bool,
    rows: Option<Range<usize>>,
) -> Result<Dump, PhantomError> {
    let mut src = Source {
        inner: BufReader::with_capacity(BUF_CAPACITY, reader),
        pos: 0,
        len: len_bytes,
        records: 0,
        last_offset: 0,
        order: ByteOrder::Little,
    };
    let (layout, version) = read_magic(&mut src)?;
    let (file_id, full) = read_file_id(&mut src)?;
    let header = read_header(&mut src, layout)?;
    let (mpi_blocks, blocks) = read_blocks(&mut src, layout, &header, select, rows)?;
    if src.pos != src.len {
        return Err(PhantomError::TrailingData {
            offset: src.pos,
            extra: src.remaining(),
        });
    }
    Ok(Dump {
        byte_order: layout.order,
        real_bytes: layout.real_bytes,
        int_bytes: layout.int_bytes,
        version,
        file_id,
        full,
        mpi_blocks,
        header,
        blocks,
    })
}

/// Byte order and widths of the default types of a file.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    /// Byte order of markers and values.
    pub(crate) order: ByteOrder,
    /// Width of the default real, 4 or 8 bytes.
    pub(crate) real_bytes: u8,
    /// Width of the default integer, 4 or 8 bytes.
    pub(crate) int_bytes: u8,
}

/// Position of one record in the file.
struct Record {
    /// Record number, from 1.
    number: u64,
    /// Offset of the leading marker.
    offset: u64,
    /// Payload length (sum of the subrecords).
    len: u64,
    /// Lengths of the subrecords if gfortran split the record, else empty.
    pieces: Vec<u64>,
    /// Offset just past the record's last trailing marker.
    end: u64,
}

/// How much of a split record's payload has been read.
#[derive(Default)]
struct Part {
    /// Index of the current subrecord.
    piece: usize,
    /// Bytes read from it.
    used: u64,
}

/// The file being read, with its position and the number of records read.
struct Source<R> {
    inner: BufReader<R>,
    pos: u64,
    len: u64,
    records: u64,
    last_offset: u64,
    order: ByteOrder,
}

/// Decodes the signed integer of `width` (1, 2, 4 or 8) bytes at `offset` of `bytes`.
fn int_at(bytes: &[u8], offset: usize, width: u8, order: ByteOrder) -> Option<i64> {
    let b = bytes.get(offset..offset.checked_add(usize::from(width))?)?;
    Some(match (width, order) {
        (4, ByteOrder::Little) => i64::from(i32::from_le_bytes(b.try_into().ok()?)),
        (4, ByteOrder::Big) => i64::from(i32::from_be_bytes(b.try_into().ok()?)),
        (8, ByteOrder::Little) => i64::from_le_bytes(b.try_into().ok()?),
        (8, ByteOrder::Big) => i64::from_be_bytes(b.try_into().ok()?),
        _ => return None,
    })
}

/// Decodes the real of `width` (4 or 8) bytes at `offset` of `bytes`.
fn real_at(bytes: &[u8], offset: usize, width: u8, order: ByteOrder) -> Option<f64> {
    let b = bytes.get(offset..offset.checked_add(usize::from(width))?)?;
    Some(match (width, order) {
        (4, ByteOrder::Little) => f64::from(f32::from_le_bytes(b.try_into().ok()?)),
        (4, ByteOrder::Big) => f64::from(f32::from_be_bytes(b.try_into().ok()?)),
        (8, ByteOrder::Little) => f64::from_le_bytes(b.try_into().ok()?),
        (8, ByteOrder::Big) => f64::from_be_bytes(b.try_into().ok()?),
        _ => return None,
    })
}

/// A tag with trailing blanks (and NULs) removed.
fn tag_string(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .trim_end_matches([' ', '\0'])
        .to_owned()
}

impl<R: Read + Seek> Source<R> {
    /// Bytes left after the current position.
    fn remaining(&self) -> u64 {
        self.len.saturating_sub(self.pos)
    }

    /// An I/O error at the current position.
    fn io_error(&self, source: io::Error) -> PhantomError {
        PhantomError::Io {
            offset: self.pos,
            source,
        }
    }

    /// An [`PhantomError::Invalid`] about `rec`.
    fn invalid(rec: &Record, reason: String) -> PhantomError {
        PhantomError::Invalid {
            record: rec.number,
            offset: rec.offset,
            reason,
        }
    }

    /// An [`PhantomError::Invalid`] about the last record read.
    fn invalid_here(&self, reason: String) -> PhantomError {
        PhantomError::Invalid {
            record: self.records,
            offset: self.last_offset,
            reason,
        }
    }

    /// Reads exactly `buf.len()` bytes (the caller has checked that they are there).
    fn read_raw(&mut self, buf: &mut [u8]) -> Result<(), PhantomError> {
        let result = self.inner.read_exact(buf);
        result.map_err(|e| self.io_error(e))?;
        self.pos = self.pos.saturating_add(buf.len() as u64);
        Ok(())
    }

    /// Moves `delta` bytes forwards or backwards (the caller has checked the range).
    fn seek_by(&mut self, delta: i64) -> Result<(), PhantomError> {
        let result = self.inner.seek_relative(delta);
        result.map_err(|e| self.io_error(e))?;
        self.pos = self.pos.saturating_add_signed(delta);
        Ok(())
    }

    /// Moves `n` bytes forwards (the caller has checked that they are there).
    fn skip(&mut self, n: u64) -> Result<(), PhantomError> {
        let delta = i64::try_from(n).map_err(|_| {
            self.io_error(io::Error::new(
                io::ErrorKind::InvalidInput,
                "seek distance too large",
            ))
        })?;
        self.seek_by(delta)
    }

    /// Reads a record marker of record `record`.
    fn marker(&mut self, record: u64) -> Result<i32, PhantomError> {
        if self.remaining() < 4 {
            return Err(PhantomError::TruncatedMarker {
                record,
                marker_offset: self.pos,
                remaining: self.remaining(),
            });
        }
        let mut b = [0u8; 4];
        self.read_raw(&mut b)?;
        Ok(match self.order {
            ByteOrder::Little => i32::from_le_bytes(b),
            ByteOrder::Big => i32::from_be_bytes(b),
        })
    }

    /// Checks that `len` payload bytes and a trailing marker follow.
    fn check_fits(&self, record: u64, offset: u64, len: u64) -> Result<(), PhantomError> {
        let remaining = self.remaining();
        if len.checked_add(4).is_none_or(|need| need > remaining) {
            return Err(PhantomError::Truncated {
                record,
                offset,
                claimed: len,
                remaining,
            });
        }
        Ok(())
    }

    /// Reads the leading marker of the next record.
    fn begin(&mut self) -> Result<Record, PhantomError> {
        let number = self.records.saturating_add(1);
        let offset = self.pos;
        self.records = number;
        self.last_offset = offset;
        let lead = self.marker(number)?;
        self.begin_with(number, offset, lead)
    }

    /// Continues a record whose leading marker `lead` has been read. A negative marker
    /// starts a chain of gfortran subrecords, which is checked to the end and then
    /// rewound, so that the total length is known before the payload is read.
    fn begin_with(&mut self, number: u64, offset: u64, lead: i32) -> Result<Record, PhantomError> {
        let first = u64::from(lead.unsigned_abs());
        if lead >= 0 {
            self.check_fits(number, offset, first)?;
            return Ok(Record {
                number,
                offset,
                len: first,
                pieces: Vec::new(),
                end: self.pos.saturating_add(first).saturating_add(4),
            });
        }
        let payload_start = self.pos;
        let mut pieces = Vec::new();
        let mut total: u64 = 0;
        let (mut lead, mut len) = (lead, first);
        loop {
            self.check_fits(number, offset, len)?;
            self.skip(len)?;
            let trail = self.marker(number)?;
            // A negative trailing marker means that a subrecord precedes this one.
            let preceded = !pieces.is_empty();
            if u64::from(trail.unsigned_abs()) != len {
                return Err(PhantomError::MarkerMismatch {
                    record: number,
                    offset,
                    leading: i64::from(lead),
                    trailing: i64::from(trail),
                });
            }
            if (trail < 0) != preceded {
                return Err(sign_error(number, offset, trail, preceded));
            }
            pieces.push(len);
            total = total.saturating_add(len);
            // A negative leading marker means that another subrecord follows.
            if lead >= 0 {
                break;
            }
            lead = self.marker(number)?;
            len = u64::from(lead.unsigned_abs());
        }
        let end = self.pos;
        let back = end.saturating_sub(payload_start);
        let delta = i64::try_from(back).map_err(|_| {
            self.io_error(io::Error::new(
                io::ErrorKind::InvalidInput,
                "seek distance too large",
            ))
        })?;
        self.seek_by(-delta)?;
        Ok(Record {
            number,
            offset,
            len: total,
            pieces,
            end,
        })
    }

    /// Reads the whole payload of `rec` into `buf` (of exactly `rec.len` bytes), then
    /// checks and passes its trailing marker.
    fn read_payload(&mut self, rec: &Record, buf: &mut [u8]) -> Result<(), PhantomError> {
        if buf.len() as u64 != rec.len {
            return Err(Self::invalid(
                rec,
                format!("payload of {} bytes read into {} bytes", rec.len, buf.len()),
            ));
        }
        self.read_part(rec, &mut Part::default(), buf)?;
        self.finish(rec)
    }

    /// Reads the next `buf.len()` bytes of the payload of `rec` (at most what is left of
    /// it), continuing from `part` across subrecord boundaries.
    fn read_part(
        &mut self,
        rec: &Record,
        part: &mut Part,
        mut buf: &mut [u8],
    ) -> Result<(), PhantomError> {
        if rec.pieces.is_empty() {
            return self.read_raw(buf);
        }
        while !buf.is_empty() {
            let Some(&piece) = rec.pieces.get(part.piece) else {
                return Err(Self::invalid(
                    rec,
                    "read past the last subrecord".to_owned(),
                ));
            };
            let left = piece.saturating_sub(part.used);
            if left == 0 {
                // Trailing marker of this subrecord and leading marker of the next.
                self.skip(8)?;
                part.piece += 1;
                part.used = 0;
                continue;
            }
            let take = usize::try_from(left).map_or(buf.len(), |left| left.min(buf.len()));
            let Some((head, tail)) = buf.split_at_mut_checked(take) else {
                return Err(Self::invalid(rec, "inconsistent subrecords".to_owned()));
            };
            self.read_raw(head)?;
            part.used = part.used.saturating_add(take as u64);
            buf = tail;
        }
        Ok(())
    }

    /// Moves `n` bytes forwards in the payload of `rec` (at most what is left of it),
    /// continuing from `part` across subrecord boundaries, as [`Source::read_part`]
    /// reads them.
    fn skip_part(&mut self, rec: &Record, part: &mut Part, mut n: u64) -> Result<(), PhantomError> {
        if rec.pieces.is_empty() {
            return self.skip(n);
        }
        while n > 0 {
            let Some(&piece) = rec.pieces.get(part.piece) else {
                return Err(Self::invalid(
                    rec,
                    "seek past the last subrecord".to_owned(),
                ));
            };
            let left = piece.saturating_sub(part.used);
            if left == 0 {
                // Trailing marker of this subrecord and leading marker of the next.
                self.skip(8)?;
                part.piece += 1;
                part.used = 0;
                continue;
            }
            let take = left.min(n);
            self.skip(take)?;
            part.used = part.used.saturating_add(take);
            n -= take;
        }
        Ok(())
    }

    /// Skips the payload of `rec` and checks and passes its trailing marker.
    fn skip_payload(&mut self, rec: &Record) -> Result<(), PhantomError> {
        if rec.pieces.is_empty() {
            self.skip(rec.len)?;
        }
        self.finish(rec)
    }

    /// Checks and passes the trailing marker of `rec`, whose payload has been passed.
    fn finish(&mut self, rec: &Record) -> Result<(), PhantomError> {
        if !rec.pieces.is_empty() {
            // The chain of markers was checked in `begin_with`: go to its end.
            return self.skip(rec.end.saturating_sub(self.pos));
        }
        let trail = self.marker(rec.number)?;
        if u64::from(trail.unsigned_abs()) == rec.len && trail < 0 {
            return Err(sign_error(rec.number, rec.offset, trail, false));
        }
        if u64::from(trail.unsigned_abs()) != rec.len {
            return Err(PhantomError::MarkerMismatch {
                record: rec.number,
                offset: rec.offset,
                leading: i64::try_from(rec.len).unwrap_or(i64::MAX),
                trailing: i64::from(trail),
            });
        }
        Ok(())
    }

    /// Reads the payload of `rec` as bytes (its length is bounded by the file size).
    fn payload_bytes(&mut self, rec: &Record) -> Result<Vec<u8>, PhantomError> {
        let n = usize::try_from(rec.len)
            .map_err(|_| Self::invalid(rec, "record too large for this machine".to_owned()))?;
        let mut buf = vec![0u8; n];
        self.read_payload(rec, &mut buf)?;
        Ok(buf)
    }

    /// Reads a record holding one default integer.
    fn read_int(&mut self, layout: Layout, what: &str) -> Result<(Record, i64), PhantomError> {
        let rec = self.begin()?;
        expect_len(&rec, u64::from(layout.int_bytes), what)?;
        let bytes = self.payload_bytes(&rec)?;
        let value = int_at(&bytes, 0, layout.int_bytes, layout.order)
            .ok_or_else(|| Self::invalid(&rec, format!("cannot decode {what}")))?;
        Ok((rec, value))
    }

    /// Appends the values `rows` (within `0..n`) of the `n` values of record `rec` to
    /// `data`, after checking the record length.
    fn read_array(
        &mut self,
        rec: &Record,
        data: &mut ArrayData,
        n: usize,
        rows: Range<usize>,
        what: &str,
    ) -> Result<(), PhantomError> {
        match data {
            ArrayData::I1(v) => self.fill(rec, v, n, rows, what),
            ArrayData::I2(v) => self.fill(rec, v, n, rows, what),
            ArrayData::I4(v) => self.fill(rec, v, n, rows, what),
            ArrayData::I8(v) => self.fill(rec, v, n, rows, what),
            ArrayData::F4(v) => self.fill(rec, v, n, rows, what),
            ArrayData::F8(v) => self.fill(rec, v, n, rows, what),
        }
    }

    /// Appends the values `rows` (within `0..n`) of the `n` values of record `rec` to
    /// `out`: seeks to the first, reads them, piece by piece, straight into a new vector
    /// (zeroed by the allocator, so not written twice), swaps the bytes of each piece if
    /// the file is not in native order, seeks past the rest, and moves the vector into
    /// `out` (or, for the second and later MPI domains, appends it).
    fn fill<T: Pod>(
        &mut self,
        rec: &Record,
        out: &mut Vec<T>,
        n: usize,
        rows: Range<usize>,
        what: &str,
    ) -> Result<(), PhantomError> {
        let size = std::mem::size_of::<T>();
        expect_values(rec, n, size as u64, what)?;
        if rows.start > rows.end || rows.end > n {
            let reason = format!("{what}: values {rows:?} asked of {n}");
            return Err(Self::invalid(rec, reason));
        }
        // The record fits in the file (checked in `begin`), so `n` values do too.
        let mut values = vec![T::zeroed(); rows.len()];
        let mut part = Part::default();
        let swap = !self.order.is_native();
        let bytes_of = |values: usize| values as u64 * size as u64;
        self.skip_part(rec, &mut part, bytes_of(rows.start))?;
        for piece in values.chunks_mut((ARRAY_CHUNK / size).max(1)) {
            let bytes: &mut [u8] = bytemuck::cast_slice_mut(piece);
            self.read_part(rec, &mut part, bytes)?;
            if swap {
                bytes.chunks_exact_mut(size).for_each(<[u8]>::reverse);
            }
        }
        self.skip_part(rec, &mut part, bytes_of(n - rows.end))?;
        self.finish(rec)?;
        if out.is_empty() {
            *out = values;
        } else {
            out.extend_from_slice(&values);
        }
        Ok(())
    }
}

/// Checks that `rec` has exactly `expected` payload bytes.
fn expect_len(rec: &Record, expected: u64, what: &str) -> Result<(), PhantomError> {
    if rec.len != expected {
        return Err(PhantomError::RecordLength {
            record: rec.number,
            offset: rec.offset,
            what: what.to_owned(),
            len: rec.len,
            expected,
        });
    }
    Ok(())
}

/// Checks that `rec` holds exactly `n` values of `size` bytes.
fn expect_values(rec: &Record, n: usize, size: u64, what: &str) -> Result<(), PhantomError> {
    match (n as u64).checked_mul(size) {
        Some(expected) => expect_len(rec, expected, what),
        None => Err(PhantomError::Invalid {
            record: rec.number,
            offset: rec.offset,
            reason: format!("{what}: {n} values of {size} bytes cannot fit in a file"),
        }),
    }
}

/// Reads record 1: byte order, widths of the default types and format version.
fn read_magic<R: Read + Seek>(src: &mut Source<R>) -> Result<(Layout, u8), PhantomError> {
    if src.len < 4 {
        return Err(PhantomError::NotPhantom(format!(
            "the file has only {} bytes",
            src.len
        )));
    }
    let mut b = [0u8; 4];
    src.read_raw(&mut b)?;
    let (le, be) = (i32::from_le_bytes(b), i32::from_be_bytes(b));
    let (order, lead) = if matches!(le, 20 | 24 | 28) {
        (ByteOrder::Little, le)
    } else if matches!(be, 20 | 24 | 28) {
        (ByteOrder::Big, be)
    } else {
        return Err(PhantomError::NotPhantom(format!(
            "first record marker is {le} read as little endian and {be} as big endian, \
             expected 20, 24 or 28"
        )));
    };
    src.order = order;
    src.records = 1;
    let rec = src.begin_with(1, 0, lead)?;
    let bytes = src.payload_bytes(&rec)?;
    // Try each layout (default real width R, default int width I) with 12 + R + I bytes.
    let layout = [(8u8, 4u8), (4, 4), (4, 8), (8, 8)]
        .into_iter()
        .filter(|&(r, i)| u64::from(12 + r + i) == rec.len)
        .find_map(|(r, i)| {
            let r8 = usize::from(r);
            let i1 = int_at(&bytes, 0, 4, order)?;
            let r1 = real_at(&bytes, 4, r, order)?;
            let i2 = int_at(&bytes, 4 + r8, 4, order)?;
            let version = int_at(&bytes, 8 + r8, i, order)?;
            let i3 = int_at(&bytes, 8 + r8 + usize::from(i), 4, order)?;
            let magic_ok = (i1 == INT1 || i1 == INT1_OLD)
                && (i2 == INT2 || i2 == INT2_OLD)
                && (r1 == INT2 as f64 || r1 == INT2_OLD as f64)
                && i3 == INT1_OLD;
            magic_ok.then_some((r, i, version))
        });
    let Some((real_bytes, int_bytes, version)) = layout else {
        return Err(PhantomError::NotPhantom(format!(
            "the magic numbers of the first record ({} bytes) match no known layout",
            rec.len
        )));
    };
    let version = match version {
        INT1_OLD | 0 => 0,
        1 => 1,
        v => {
            return Err(PhantomError::Unsupported(format!(
                "format version {v} (this reader knows versions 0 and 1)"
            )));
        }
    };
    let layout = Layout {
        order,
        real_bytes,
        int_bytes,
    };
    Ok((layout, version))
}

/// Reads record 2, the file identifier: returns it and whether the dump is full.
fn read_file_id<R: Read + Seek>(src: &mut Source<R>) -> Result<(String, bool), PhantomError> {
    let rec = src.begin()?;
    if !(2..=MAX_FILE_ID).contains(&rec.len) {
        return Err(PhantomError::RecordLength {
            record: rec.number,
            offset: rec.offset,
            what: "file identifier".to_owned(),
            len: rec.len,
            expected: 100,
        });
    }
    let bytes = src.payload_bytes(&rec)?;
    let id = tag_string(&bytes);
    if !matches!(bytes.get(1), Some(b'T' | b't')) {
        return Err(PhantomError::Unsupported(format!(
            "untagged dump (file identifier '{id}')"
        )));
    }
    let full = !matches!(bytes.first(), Some(b'S' | b's'));
    Ok((id, full))
}

/// Reads the global header: for each type, a count and, if it is not 0, tags and values.
fn read_header<R: Read + Seek>(
    src: &mut Source<R>,
    layout: Layout,
) -> Result<Header, PhantomError> {
    let mut header = Header::default();
    for data_type in DataType::ALL {
        let name = data_type.name();
        let (rec, count) = src.read_int(layout, &format!("{name} header count"))?;
        if count == 0 {
            continue;
        }
        let n = usize::try_from(count)
            .ok()
            .filter(|&n| n.checked_mul(TAG_LEN).is_some());
        let Some(n) = n else {
            return Err(Source::<R>::invalid(
                &rec,
                format!("{name} header count is {count}"),
            ));
        };
        let tags_rec = src.begin()?;
        expect_len(
            &tags_rec,
            (n as u64).saturating_mul(TAG_LEN as u64),
            &format!("tags of the {n} {name} header values"),
        )?;
        let tag_bytes = src.payload_bytes(&tags_rec)?;
        let tags = tag_bytes.chunks_exact(TAG_LEN).map(tag_string).collect();
        let values_rec = src.begin()?;
        let mut data = ArrayData::empty(data_type, layout);
        src.read_array(
            &values_rec,
            &mut data,
            n,
            0..n,
            &format!("the {n} {name} header values"),
        )?;
        let values = header_values(data);
        header.add_section(data_type, tags, &values);
    }
    Ok(header)
}

/// Header values from the array read from a values record.
fn header_values(data: ArrayData) -> HeaderValues {
    match data {
        ArrayData::F4(v) => HeaderValues::Real(v.into_iter().map(f64::from).collect()),
        ArrayData::F8(v) => HeaderValues::Real(v),
        ints => HeaderValues::Int(ints.into_i64().unwrap_or_default()),
    }
}

/// State of one array tag of a block while the MPI domains are read.
struct Slot {
    data_type: DataType,
    /// Index in the block's loaded arrays, if selected.
    array: Option<usize>,
    /// Last MPI domain in which the tag appeared.
    last_domain: u64,
    /// Values seen so far, over all domains.
    values: usize,
}

/// A block while the MPI domains are read.
#[derive(Default)]
struct BlockBuilder {
    block: Block,
    slots: HashMap<String, Slot>,
}

/// Reads the array blocks of all MPI domains. Returns the number of domains and the
/// blocks concatenated over them.
fn read_blocks<R: Read + Seek>(
    src: &mut Source<R>,
    layout: Layout,
    header: &Header,
    select: &dyn Fn(usize, &str) -> bool,
    rows: Option<Range<usize>>,
) -> Result<(u64, Vec<Block>), PhantomError> {
    let (rec, nblockarrays) = src.read_int(layout, "number of array blocks")?;
    let nblocks = header.int("nblocks").unwrap_or(1);
    let narraylengths = if nblocks >= 1 && nblockarrays % nblocks == 0 {
        nblockarrays / nblocks
    } else {
        0
    };
    let (Ok(domains), Ok(narraylengths @ 1..=4)) =
        (u64::try_from(nblocks), usize::try_from(narraylengths))
    else {
        return Err(Source::<R>::invalid(
            &rec,
            format!(
                "{nblockarrays} array blocks is not 1 to 4 array blocks for each of the \
                 {nblocks} MPI blocks (header nblocks)"
            ),
        ));
    };
    let mut builders: Vec<BlockBuilder> = (0..narraylengths)
        .map(|_| BlockBuilder::default())
        .collect();
    let head_len = 8 + 8 * u64::from(layout.int_bytes);
    for domain in 0..domains {
        let mut heads = Vec::with_capacity(narraylengths);
        for b in 0..narraylengths {
            let rec = src.begin()?;
            let what = format!(
                "header of array block {} in MPI block {}",
                b + 1,
                domain + 1
            );
            expect_len(&rec, head_len, &what)?;
            let bytes = src.payload_bytes(&rec)?;
            let raw = int_at(&bytes, 0, 8, layout.order).unwrap_or(-1);
            let Ok(n) = usize::try_from(raw) else {
                let reason = format!("{what}: invalid element count {raw}");
                return Err(Source::<R>::invalid(&rec, reason));
            };
            let mut nums = [0u64; 8];
            for (k, (num, data_type)) in nums.iter_mut().zip(DataType::ALL).enumerate() {
                let offset = 8 + k * usize::from(layout.int_bytes);
                let value = int_at(&bytes, offset, layout.int_bytes, layout.order)
                    .and_then(|v| u64::try_from(v).ok());
                let Some(value) = value else {
                    return Err(Source::<R>::invalid(
                        &rec,
                        format!("{what}: invalid number of {} arrays", data_type.name()),
                    ));
                };
                *num = value;
            }
            heads.push(BlockPos {
                domain,
                block: b,
                n,
                nums,
            });
        }
        for (pos, builder) in heads.iter().zip(builders.iter_mut()) {
            let rows = rows.clone().filter(|_| pos.block == 0);
            read_block(src, layout, select, pos, rows, builder)?;
        }
    }
    let mut blocks = Vec::with_capacity(narraylengths);
    for (b, builder) in builders.into_iter().enumerate() {
        for (tag, _) in &builder.block.available {
            let values = builder.slots.get(tag).map_or(0, |s| s.values);
            if values != builder.block.n {
                return Err(src.invalid_here(format!(
                    "array '{tag}' of array block {} has {values} values in all but the \
                     block has {} elements (it is missing from some MPI block)",
                    b + 1,
                    builder.block.n
                )));
            }
        }
        let mut block = builder.block;
        if let (0, Some(rows)) = (b, &rows) {
            block.first = rows.start.min(block.n);
        }
        blocks.push(block);
    }
    Ok((domains, blocks))
}

/// Which block of which MPI domain is being read, and its header.
struct BlockPos {
    /// MPI domain, from 0.
    domain: u64,
    /// Array block index, from 0.
    block: usize,
    /// Number of elements in this domain.
    n: usize,
    /// Number of arrays of each type.
    nums: [u64; 8],
}

/// Reads the arrays of one block of one MPI domain into `builder`: of the elements
/// `rows` of the block over all domains (all when `None`), the part that this domain
/// holds.
fn read_block<R: Read + Seek>(
    src: &mut Source<R>,
    layout: Layout,
    select: &dyn Fn(usize, &str) -> bool,
    pos: &BlockPos,
    rows: Option<Range<usize>>,
    builder: &mut BlockBuilder,
) -> Result<(), PhantomError> {
    let before = builder.block.n;
    let local = |i: usize| i.clamp(before, before.saturating_add(pos.n)) - before;
    let mine = rows.map_or(0..pos.n, |r| local(r.start)..local(r.end.max(r.start)));
    let place = format!(
        "array block {} in MPI block {}",
        pos.block + 1,
        pos.domain + 1
    );
    builder.block.n = before.checked_add(pos.n).ok_or_else(|| {
        src.invalid_here(format!("{place}: too many elements over all MPI blocks"))
    })?;
    for (data_type, &count) in DataType::ALL.into_iter().zip(pos.nums.iter()) {
        for _ in 0..count {
            let tag_rec = src.begin()?;
            let what = format!("tag of a {} array of {place}", data_type.name());
            expect_len(&tag_rec, TAG_LEN as u64, &what)?;
            let tag = tag_string(&src.payload_bytes(&tag_rec)?);
            let rec = src.begin()?;
            let what = format!(
                "array '{tag}' ({}) of {place}, {} elements",
                data_type.name(),
                pos.n
            );
            let array = match builder.slots.get_mut(&tag) {
                Some(slot) => {
                    if slot.last_domain == pos.domain {
                        let reason = format!("{what}: the tag appears twice in the block");
                        return Err(Source::<R>::invalid(&rec, reason));
                    }
                    if slot.data_type != data_type {
                        let reason = format!(
                            "{what}: type differs from earlier MPI blocks ({})",
                            slot.data_type.name()
                        );
                        return Err(Source::<R>::invalid(&rec, reason));
                    }
                    slot.last_domain = pos.domain;
                    slot.values = slot.values.saturating_add(pos.n);
                    slot.array
                }
                None => {
                    if before != 0 {
                        let reason = format!("{what}: missing from earlier MPI blocks");
                        return Err(Source::<R>::invalid(&rec, reason));
                    }
                    let array = select(pos.block, &tag).then(|| {
                        let empty = ArrayData::empty(data_type, layout);
                        builder.block.arrays.push((tag.clone(), empty));
                        builder.block.arrays.len() - 1
                    });
                    builder.block.available.push((tag.clone(), data_type));
                    let slot = Slot {
                        data_type,
                        array,
                        last_domain: pos.domain,
                        values: pos.n,
                    };
                    builder.slots.insert(tag.clone(), slot);
                    array
                }
            };
            match array.and_then(|i| builder.block.arrays.get_mut(i)) {
                Some((_, data)) => src.read_array(&rec, data, pos.n, mine.clone(), &what)?,
                None => {
                    expect_values(&rec, pos.n, data_type.bytes(layout), &what)?;
                    src.skip_payload(&rec)?;
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::phantom_write::{
        ArraySpec, BlockSpec, DumpSpec, GFORTRAN_MAX_SUBRECORD, write_dump,
    };
    use std::io::Cursor;

    /// Path of the fixture in the repository.
    fn fixture_path() -> &'static Path {
        Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/phantom/disc20k_00000"
        ))
    }

    fn fixture() -> Vec<u8> {
        std::fs::read(fixture_path()).unwrap()
    }

    fn read_all(bytes: &[u8]) -> Result<Dump, PhantomError> {
        read_dump_from(Cursor::new(bytes), bytes.len() as u64, &|_, _| true)
    }

    // ---------------------------------------------------------------- synthetic specs

    fn write(spec: &DumpSpec) -> Vec<u8> {
        let mut out = Vec::new();
        write_dump(spec, &mut out).unwrap();
        out
    }

    fn concat(a: &mut ArrayData, b: &ArrayData) {
        match (a, b) {
            (ArrayData::I1(a), ArrayData::I1(b)) => a.extend(b),
            (ArrayData::I2(a), ArrayData::I2(b)) => a.extend(b),
            (ArrayData::I4(a), ArrayData::I4(b)) => a.extend(b),
            (ArrayData::I8(a), ArrayData::I8(b)) => a.extend(b),
            (ArrayData::F4(a), ArrayData::F4(b)) => a.extend(b),
            (ArrayData::F8(a), ArrayData::F8(b)) => a.extend(b),
            _ => panic!("type mismatch"),
        }
    }

    /// The dump that reading `spec`'s file must give.
    fn expected(spec: &DumpSpec) -> Dump {
        let layout = Layout {
            order: spec.byte_order,
            real_bytes: spec.real_bytes,
            int_bytes: spec.int_bytes,
        };
        let mut header = Header::default();
        for e in &spec.header {
            let mut e = e.clone();
            if let HeaderValues::Real(v) = &mut e.values
                && e.data_type.bytes(layout) == 4
            {
                v.iter_mut().for_each(|x| *x = f64::from(*x as f32));
            }
            header.entries.push(e);
        }
        let narr = spec.domains[0].len();
        let mut blocks = vec![Block::default(); narr];
        for domain in &spec.domains {
            for (block, written) in blocks.iter_mut().zip(domain) {
                block.n += written.n;
                for dt in DataType::ALL {
                    for ArraySpec { tag, data, .. } in
                        written.arrays.iter().filter(|a| a.data_type == dt)
                    {
                        match block.arrays.iter_mut().find(|(t, _)| t == tag) {
                            Some((_, a)) => concat(a, data),
                            None => {
                                block.arrays.push((tag.clone(), data.clone()));
                                block.available.push((tag.clone(), dt));
                            }
                        }
                    }
                }
            }
        }
        Dump {
            byte_order: spec.byte_order,
            real_bytes: spec.real_bytes,
            int_bytes: spec.int_bytes,
            version: if spec.version == 1 { 1 } else { 0 },
            file_id: spec.file_id.clone(),
            full: spec.file_id.starts_with('F'),
            mpi_blocks: spec.domains.len() as u64,
            header,
            blocks,
        }
    }

    fn entry(data_type: DataType, tag: &str, values: HeaderValues) -> HeaderEntry {
        HeaderEntry {
            data_type,
            tag: tag.to_owned(),
            values,
        }
    }

    fn reals(v: impl Iterator<Item = f64>, width: u8) -> ArrayData {
        if width == 4 {
            ArrayData::F4(v.map(|x| x as f32).collect())
        } else {
            ArrayData::F8(v.collect())
        }
    }

    fn ints(v: impl Iterator<Item = i64>, width: u8) -> ArrayData {
        if width == 4 {
            ArrayData::I4(v.map(|x| x as i32).collect())
        } else {
            ArrayData::I8(v.collect())
        }
    }

    /// A synthetic dump with every header section, all array types in block 1 (given out
    /// of type order), an optional sink and optional MHD blocks, over `ndomains` MPI
    /// domains with different particle counts.
    fn synthetic(
        order: ByteOrder,
        real_bytes: u8,
        int_bytes: u8,
        ndomains: usize,
        mhd: bool,
        nsink: usize,
    ) -> DumpSpec {
        use DataType::*;
        let counts: Vec<usize> = (0..ndomains).map(|d| 5 + 3 * d).collect();
        let ntot: usize = counts.iter().sum();
        let mut npartoftype = vec![0i64; 8];
        npartoftype[0] = ntot as i64;
        let header = vec![
            entry(DefaultInt, "nparttot", HeaderValues::Int(vec![ntot as i64])),
            entry(
                DefaultInt,
                "npartoftype",
                HeaderValues::Int(npartoftype.clone()),
            ),
            entry(
                DefaultInt,
                "nblocks",
                HeaderValues::Int(vec![ndomains as i64]),
            ),
            entry(DefaultInt, "nptmass", HeaderValues::Int(vec![nsink as i64])),
            entry(Int1, "flag1", HeaderValues::Int(vec![-3, 7])),
            entry(Int2, "flag2", HeaderValues::Int(vec![-300])),
            entry(Int4, "ieos", HeaderValues::Int(vec![3])),
            entry(Int8, "nparttot", HeaderValues::Int(vec![ntot as i64])),
            entry(Int8, "big", HeaderValues::Int(vec![1 << 40])),
            entry(DefaultReal, "time", HeaderValues::Real(vec![0.5])),
            entry(DefaultReal, "hfact", HeaderValues::Real(vec![1.14])),
            entry(
                DefaultReal,
                "massoftype",
                HeaderValues::Real((0..8).map(|k| 1e-7 * f64::from(k + 1)).collect()),
            ),
            entry(Real4, "r4", HeaderValues::Real(vec![0.25])),
            entry(Real8, "udist", HeaderValues::Real(vec![1.496e15])),
            entry(Real8, "umass", HeaderValues::Real(vec![1.9891e33])),
        ];
        let domains = counts
            .iter()
            .enumerate()
            .map(|(d, &n)| {
                let base = 1000.0 * d as f64;
                let xs = |off: f64| (0..n).map(move |j| base + j as f64 + off);
                let id0 = counts[..d].iter().sum::<usize>() as i64;
                let gas = vec![
                    ArraySpec::new("x", DefaultReal, reals(xs(0.125), real_bytes)),
                    ArraySpec::new("h", Real4, reals(xs(0.5), 4)),
                    ArraySpec::new("iorig", Int8, ints((0..n as i64).map(|j| id0 + j + 1), 8)),
                    ArraySpec::new("y", DefaultReal, reals(xs(-0.1), real_bytes)),
                    ArraySpec::new(
                        "itype",
                        Int1,
                        ArrayData::I1((0..n).map(|j| (j % 3) as i8 + 1).collect()),
                    ),
                    ArraySpec::new(
                        "i2",
                        Int2,
                        ArrayData::I2((0..n).map(|j| -(j as i16) * 100).collect()),
                    ),
                    ArraySpec::new("i4", Int4, ints((0..n as i64).map(|j| j * 70_000), 4)),
                    ArraySpec::new(
                        "idef",
                        DefaultInt,
                        ints((0..n as i64).map(|j| -j), int_bytes),
                    ),
                    ArraySpec::new("dt8", Real8, reals(xs(1e-9), 8)),
                    ArraySpec::new("z", DefaultReal, reals(xs(0.3), real_bytes)),
                ];
                let sinks = if d == 0 && nsink > 0 {
                    let v = |x: f64| reals((0..nsink).map(move |k| x + k as f64), real_bytes);
                    vec![
                        ArraySpec::new("x", DefaultReal, v(0.0)),
                        ArraySpec::new("m", DefaultReal, v(1.0)),
                        ArraySpec::new("h", DefaultReal, v(0.1)),
                    ]
                } else {
                    Vec::new()
                };
                let nsink_here = if d == 0 { nsink } else { 0 };
                let mut blocks = vec![
                    BlockSpec { n, arrays: gas },
                    BlockSpec {
                        n: nsink_here,
                        arrays: sinks,
                    },
                ];
                if mhd {
                    blocks.push(BlockSpec::default());
                    blocks.push(BlockSpec {
                        n,
                        arrays: vec![
                            ArraySpec::new("Bx", Real4, reals(xs(0.01), 4)),
                            ArraySpec::new("By", Real4, reals(xs(0.02), 4)),
                            ArraySpec::new("Bz", Real4, reals(xs(0.03), 4)),
                            ArraySpec::new("psi", Real4, reals(xs(0.04), 4)),
                        ],
                    });
                }
                blocks
            })
            .collect();
        DumpSpec {
            byte_order: order,
            real_bytes,
            int_bytes,
            version: 1,
            file_id: format!(
                "{}T:Phantom:2026.0.1: (hydro): synthetic",
                if real_bytes == 4 { 'S' } else { 'F' }
            ),
            header,
            domains,
            max_subrecord: GFORTRAN_MAX_SUBRECORD,
        }
    }

    type Select = dyn Fn(usize, &str) -> bool;
    const SELECT_ALL_OR_NONE: [&Select; 2] = [&|_, _| true, &|_, _| false];
    const ORDERS: [ByteOrder; 2] = [ByteOrder::Little, ByteOrder::Big];
    const LAYOUTS: [(u8, u8); 4] = [(8, 4), (4, 4), (8, 8), (4, 8)];

    // ---------------------------------------------------------------- real fixture

    #[test]
    fn fixture_header_and_values_match_phantom2hdf5() {
        let dump = read_all(&fixture()).unwrap();
        assert_eq!(dump.byte_order, ByteOrder::Little);
        assert_eq!((dump.real_bytes, dump.int_bytes, dump.version), (8, 4, 1));
        assert!(dump.full);
        assert_eq!(dump.mpi_blocks, 1);
        assert!(dump.file_id.starts_with("FT:Phantom:2026.0.1: (hydro): "));
        assert!(!dump.file_id.ends_with(' '));

        // Header values below were read from disc20k_00000.h5 with h5py.
        let h = &dump.header;
        assert_eq!(h.int("nparttot"), Some(20000));
        assert_eq!(
            h.get(DataType::Int8, "nparttot"),
            Some(&HeaderValues::Int(vec![20000]))
        );
        assert_eq!(h.int("ntypes"), Some(8));
        assert_eq!(
            h.ints("npartoftype"),
            Some(&[20000, 0, 0, 0, 0, 0, 0, 0][..])
        );
        for (tag, v) in [
            ("nblocks", 1),
            ("nptmass", 0),
            ("idust", 7),
            ("idtmax_n", 1),
            ("idumpfile", 0),
            ("majorv", 2026),
            ("minorv", 0),
            ("microv", 1),
            ("isink", 0),
            ("iexternalforce", 1),
            ("ieos", 3),
        ] {
            assert_eq!(h.int(tag), Some(v), "{tag}");
        }
        assert_eq!(
            h.get(DataType::Int4, "ieos"),
            Some(&HeaderValues::Int(vec![3]))
        );
        // Not exactly 5e-7: Phantom computes it as mtot / N.
        let massoftype = [4.999999999999989e-7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(h.reals("massoftype"), Some(&massoftype[..]));
        for (tag, v) in [
            ("time", 0.0),
            ("hfact", 1.14),
            ("gamma", 1.0),
            ("RK2", 0.0037500000000000007),
            ("qfacdisc", 0.375),
            ("get_conserv", -1.0),
            ("mtot_in", 0.009999999999999105),
            ("etot_in", -0.0019496296218606147),
            ("angtot_in", 0.01208614829284297),
            ("totmom_in", 5.988155105365573e-20),
            ("udist", 1.496e15),
            ("umass", 1.9891e33),
            ("utime", 5022728790.082334),
            ("umagfd", 0.8138187949213826),
        ] {
            assert_eq!(h.real(tag), Some(v), "{tag}");
        }
        let count = |t| h.entries().iter().filter(|e| e.data_type == t).count();
        let counts: Vec<usize> = DataType::ALL.into_iter().map(count).collect();
        assert_eq!(counts, [15, 0, 0, 2, 3, 26, 0, 4]);

        assert_eq!(dump.blocks.len(), 2);
        let gas = &dump.blocks[0];
        assert_eq!(gas.n, 20000);
        let tags: Vec<&str> = gas.available.iter().map(|(t, _)| t.as_str()).collect();
        assert_eq!(
            tags,
            [
                "iorig", "x", "y", "z", "vx", "vy", "vz", "h", "alpha", "divv", "dt"
            ]
        );
        assert_eq!(gas.available[0].1, DataType::Int8);
        assert_eq!(gas.available[1].1, DataType::DefaultReal);
        assert_eq!(gas.available[7].1, DataType::Real4);
        assert_eq!(dump.blocks[1], Block::default());

        // First and last values, as bit patterns, from h5py on the .h5 conversion.
        let f8 = |tag| match gas.get(tag) {
            Some(ArrayData::F8(v)) => (v[0].to_bits(), v[v.len() - 1].to_bits()),
            other => panic!("{tag}: {other:?}"),
        };
        let f4 = |tag| match gas.get(tag) {
            Some(ArrayData::F4(v)) => (v[0].to_bits(), v[v.len() - 1].to_bits()),
            other => panic!("{tag}: {other:?}"),
        };
        assert_eq!(f8("x"), (0x3fe31eb8dc402aba, 0xbff9d0b29d2778fd));
        assert_eq!(f8("y"), (0x3ff21d6b402a8e8f, 0x3fe95a6934429bbd));
        assert_eq!(f8("z"), (0xbfafe1629b0ce8f0, 0x3facdd85a314fd00));
        assert_eq!(f8("vx"), (0xbfe8e67dd22126b0, 0xbfd4f01ab1c50d12));
        assert_eq!(f8("vy"), (0x3fda482cb35b5fa3, 0xbfe551ca96d15dcc));
        assert_eq!(f8("vz"), (0, 0));
        assert_eq!(f4("h"), (0x3da87f6f, 0x3db8c7ec));
        assert_eq!(f4("alpha"), (0x3f800000, 0x3f800000));
        assert_eq!(f4("divv"), (0xbe22269d, 0xbd40a86d));
        assert_eq!(f4("dt"), (0x3e000000, 0x3e000000));
        let Some(ArrayData::I8(iorig)) = gas.get("iorig") else {
            panic!("iorig")
        };
        assert!(iorig.iter().copied().eq(1..=20000));
        // Sums from h5py (math.fsum of the float64-widened values).
        let Some(ArrayData::F4(hs)) = gas.get("h") else {
            panic!("h")
        };
        assert!(hs.iter().all(|&h| h > 0.0));
        let sum_h: f64 = hs.iter().map(|&h| f64::from(h)).sum();
        assert!((sum_h - 1930.112226355821).abs() < 1e-9);
        let Some(ArrayData::F4(divv)) = gas.get("divv") else {
            panic!("divv")
        };
        let sum_divv: f64 = divv.iter().map(|&d| f64::from(d)).sum();
        assert!((sum_divv - -45.23771047837778).abs() < 1e-9);
        let Some(ArrayData::F8(x)) = gas.get("x") else {
            panic!("x")
        };
        let sum_abs_x: f64 = x.iter().map(|v| v.abs()).sum();
        assert!((sum_abs_x - 21335.514185382042).abs() < 1e-8);
    }

    #[test]
    fn fixture_select_reads_only_chosen_arrays_and_take_moves_them() {
        let select = |b: usize, t: &str| b == 0 && (t == "x" || t == "h");
        let mut dump = read_dump(fixture_path(), &select).unwrap();
        let gas = &mut dump.blocks[0];
        assert_eq!(gas.available.len(), 11);
        let tags: Vec<&str> = gas.arrays.iter().map(|(t, _)| t.as_str()).collect();
        assert_eq!(tags, ["x", "h"]);
        let x = gas.take("x").unwrap().into_f64();
        assert_eq!(x.len(), 20000);
        assert_eq!(x[0].to_bits(), 0x3fe31eb8dc402aba);
        assert!(gas.take("x").is_none());
        assert_eq!(gas.get("h").map(ArrayData::len), Some(20000));
        assert!(gas.get("y").is_none());
    }

    #[test]
    fn fixture_rewritten_by_phantom_write_is_byte_identical() {
        let bytes = fixture();
        let dump = read_all(&bytes).unwrap();
        let block_spec = |b: Block| BlockSpec {
            n: b.n,
            arrays: b
                .arrays
                .into_iter()
                .zip(b.available)
                .map(|((tag, data), (_, data_type))| ArraySpec {
                    tag,
                    data_type,
                    data,
                })
                .collect(),
        };
        let spec = DumpSpec {
            byte_order: dump.byte_order,
            real_bytes: dump.real_bytes,
            int_bytes: dump.int_bytes,
            version: i64::from(dump.version),
            file_id: dump.file_id,
            header: dump.header.entries,
            domains: vec![dump.blocks.into_iter().map(block_spec).collect()],
            max_subrecord: GFORTRAN_MAX_SUBRECORD,
        };
        assert!(write(&spec) == bytes);
    }

    /// Offsets of the leading markers of all records of a file with simple records.
    fn record_offsets(bytes: &[u8]) -> Vec<usize> {
        let mut offsets = Vec::new();
        let mut pos = 0;
        while pos + 4 <= bytes.len() {
            offsets.push(pos);
            let l = i32::from_le_bytes(bytes[pos..pos + 4].try_into().unwrap());
            pos += l as usize + 8;
        }
        assert_eq!(pos, bytes.len());
        offsets
    }

    #[test]
    fn fixture_truncated_anywhere_is_an_error() {
        let bytes = fixture();
        let mut cuts: Vec<usize> = (0..bytes.len()).step_by(997).collect();
        for off in record_offsets(&bytes) {
            cuts.extend(off.saturating_sub(5)..off + 9);
        }
        cuts.extend(bytes.len() - 5..bytes.len());
        for cut in cuts {
            let part = &bytes[..cut];
            let result = read_all(part);
            assert!(result.is_err(), "cut at {cut} was accepted");
            let skipped = read_dump_from(Cursor::new(part), cut as u64, &|_, _| false);
            assert!(skipped.is_err(), "cut at {cut} was accepted when skipping");
        }
    }

    #[test]
    fn fixture_truncation_reports_record_and_offset() {
        let bytes = fixture();
        // Record 27 (the `x` values) starts at 162088 with 160000 bytes.
        let err = read_all(&bytes[..200_000]).unwrap_err();
        match err {
            PhantomError::Truncated {
                record: 27,
                offset: 162088,
                claimed: 160000,
                remaining,
            } => assert_eq!(remaining, 200_000 - 162092),
            other => panic!("{other}"),
        }
        let msg = read_all(&bytes[..200_000]).unwrap_err().to_string();
        assert!(
            msg.contains("record 27 at byte 162088 claims 160000 bytes"),
            "{msg}"
        );
    }

    #[test]
    fn fixture_mismatched_marker_is_reported() {
        let mut bytes = fixture();
        // Trailing marker of record 27 (`x` values, leading marker at 162088).
        bytes[322092..322096].copy_from_slice(&160008i32.to_le_bytes());
        for select in SELECT_ALL_OR_NONE {
            let err = read_dump_from(Cursor::new(&bytes), bytes.len() as u64, select).unwrap_err();
            match err {
                PhantomError::MarkerMismatch {
                    record: 27,
                    offset: 162088,
                    leading: 160000,
                    trailing: 160008,
                } => {}
                other => panic!("{other}"),
            }
        }
    }

    /// A trailing marker of the right length and the wrong sign is named as
    /// such (it once read "leading marker 4 does not match trailing marker 4").
    #[test]
    fn fixture_marker_of_the_wrong_sign_is_reported() {
        let mut bytes = fixture();
        bytes[322092..322096].copy_from_slice(&(-160000i32).to_le_bytes());
        for select in SELECT_ALL_OR_NONE {
            let err = read_dump_from(Cursor::new(&bytes), bytes.len() as u64, select).unwrap_err();
            match &err {
                PhantomError::MarkerSign {
                    record: 27,
                    offset: 162088,
                    trailing: -160000,
                    expected: 160000,
                    ..
                } => {}
                other => panic!("{other}"),
            }
            assert!(
                err.to_string()
                    .contains("trailing marker -160000 has the wrong sign, expected 160000"),
                "{err}"
            );
        }
    }

    #[test]
    fn fixture_with_trailing_garbage_is_an_error() {
        let mut bytes = fixture();
        let len = bytes.len() as u64;
        bytes.extend([0, 0, 0]);
        match read_all(&bytes).unwrap_err() {
            PhantomError::TrailingData { offset, extra: 3 } => assert_eq!(offset, len),
            other => panic!("{other}"),
        }
    }

    // ---------------------------------------------------------------- synthetic dumps

    #[test]
    fn synthetic_dumps_round_trip() {
        for order in ORDERS {
            for (r, i) in LAYOUTS {
                for (ndomains, mhd, nsink) in
                    [(1, false, 0), (1, false, 1), (2, true, 1), (3, false, 2)]
                {
                    for max_subrecord in [GFORTRAN_MAX_SUBRECORD, 7] {
                        let mut spec = synthetic(order, r, i, ndomains, mhd, nsink);
                        spec.max_subrecord = max_subrecord;
                        let bytes = write(&spec);
                        let got = read_all(&bytes).unwrap_or_else(|e| {
                            panic!("{order:?} R={r} I={i} {ndomains} {mhd} {max_subrecord}: {e}")
                        });
                        assert_eq!(got, expected(&spec), "{order:?} R={r} I={i} {ndomains}");
                    }
                }
            }
        }
    }

    #[test]
    fn small_dump_has_float32_default_reals() {
        let spec = synthetic(ByteOrder::Big, 4, 4, 1, false, 1);
        let dump = read_all(&write(&spec)).unwrap();
        assert!(!dump.full);
        assert_eq!(dump.real_bytes, 4);
        assert_eq!(dump.header.real("hfact"), Some(f64::from(1.14f32)));
        assert_eq!(dump.header.real("udist"), Some(1.496e15));
        assert!(matches!(dump.blocks[0].get("x"), Some(ArrayData::F4(_))));
        assert!(matches!(dump.blocks[1].get("m"), Some(ArrayData::F4(_))));
    }

    #[test]
    fn mpi_blocks_are_concatenated_and_mhd_blocks_listed() {
        let spec = synthetic(ByteOrder::Little, 8, 8, 2, true, 1);
        let dump = read_all(&write(&spec)).unwrap();
        assert_eq!(dump.mpi_blocks, 2);
        assert_eq!(dump.int_bytes, 8);
        assert_eq!(dump.blocks.len(), 4);
        assert_eq!(dump.blocks[0].n, 5 + 8);
        let Some(ArrayData::I8(iorig)) = dump.blocks[0].get("iorig") else {
            panic!()
        };
        assert!(iorig.iter().copied().eq(1..=13));
        assert!(matches!(dump.blocks[0].get("idef"), Some(ArrayData::I8(_))));
        assert_eq!(dump.blocks[1].n, 1);
        assert_eq!(dump.blocks[2], Block::default());
        assert_eq!(dump.blocks[3].n, 13);
        // Not selecting the MHD blocks leaves them listed but unloaded.
        let bytes = write(&spec);
        let no_mhd =
            read_dump_from(Cursor::new(&bytes), bytes.len() as u64, &|b, _| b < 2).unwrap();
        assert!(no_mhd.blocks[3].arrays.is_empty());
        assert_eq!(no_mhd.blocks[3].available.len(), 4);
        assert_eq!(no_mhd.blocks[0], dump.blocks[0]);
    }

    #[test]
    fn version_zero_is_accepted_and_newer_versions_rejected() {
        let mut spec = synthetic(ByteOrder::Little, 8, 4, 1, false, 0);
        spec.version = INT1_OLD;
        assert_eq!(read_all(&write(&spec)).unwrap().version, 0);
        spec.version = 2;
        let err = read_all(&write(&spec)).unwrap_err();
        assert!(matches!(err, PhantomError::Unsupported(_)), "{err}");
    }

    #[test]
    fn untagged_dump_is_unsupported() {
        let mut spec = synthetic(ByteOrder::Little, 8, 4, 1, false, 0);
        spec.file_id = "F :Phantom".to_owned();
        let err = read_all(&write(&spec)).unwrap_err();
        assert!(err.to_string().contains("untagged"), "{err}");
    }

    #[test]
    fn other_files_are_not_phantom_dumps() {
        for bytes in [
            &b""[..],
            b"abc",
            b"hello, this is not a dump at all",
            &[24, 0, 0, 0, 1, 2, 3, 4],
            &[0, 0, 0, 24, 1, 2, 3, 4],
        ] {
            let err = read_all(bytes).unwrap_err();
            assert!(
                matches!(
                    err,
                    PhantomError::NotPhantom(_) | PhantomError::Truncated { .. }
                ),
                "{err}"
            );
        }
        // Right length and markers, wrong magic numbers.
        let mut bytes = write(&synthetic(ByteOrder::Little, 8, 4, 1, false, 0));
        bytes[4] ^= 1;
        assert!(matches!(read_all(&bytes), Err(PhantomError::NotPhantom(_))));
    }

    #[test]
    fn array_of_wrong_length_names_its_tag() {
        let mut spec = synthetic(ByteOrder::Little, 8, 4, 1, false, 0);
        spec.domains[0][0].arrays.push(ArraySpec::new(
            "vx",
            DataType::DefaultReal,
            ArrayData::F8(vec![1.0; 4]),
        ));
        let bytes = write(&spec);
        for select in SELECT_ALL_OR_NONE {
            let err = read_dump_from(Cursor::new(&bytes), bytes.len() as u64, select).unwrap_err();
            match &err {
                PhantomError::RecordLength {
                    what,
                    len: 32,
                    expected: 40,
                    ..
                } => assert!(what.contains("'vx'"), "{what}"),
                other => panic!("{other}"),
            }
        }
    }

    #[test]
    fn negative_header_count_is_invalid() {
        let mut bytes = write(&synthetic(ByteOrder::Little, 8, 4, 1, false, 0));
        // Payload of the default-int count record (record 3, at byte 140).
        bytes[144..148].copy_from_slice(&(-1i32).to_le_bytes());
        match read_all(&bytes).unwrap_err() {
            PhantomError::Invalid {
                record: 3,
                offset: 140,
                reason,
            } => assert!(reason.contains("-1"), "{reason}"),
            other => panic!("{other}"),
        }
    }

    #[test]
    fn inconsistent_block_counts_are_invalid() {
        let mut spec = synthetic(ByteOrder::Little, 8, 4, 1, false, 0);
        spec.header[2] = entry(DataType::DefaultInt, "nblocks", HeaderValues::Int(vec![3]));
        let err = read_all(&write(&spec)).unwrap_err();
        assert!(matches!(err, PhantomError::Invalid { .. }), "{err}");
    }

    #[test]
    fn inconsistent_mpi_blocks_are_invalid() {
        let base = synthetic(ByteOrder::Little, 8, 4, 2, false, 0);
        // Domain 2 lacks an array.
        let mut spec = base.clone();
        spec.domains[1][0].arrays.retain(|a| a.tag != "h");
        let err = read_all(&write(&spec)).unwrap_err().to_string();
        assert!(
            err.contains("'h'") && err.contains("missing from some MPI block"),
            "{err}"
        );
        // Domain 2 has an extra array.
        let mut spec = base.clone();
        spec.domains[1][0].arrays.push(ArraySpec::new(
            "u",
            DataType::Real4,
            ArrayData::F4(vec![0.0; 8]),
        ));
        let err = read_all(&write(&spec)).unwrap_err().to_string();
        assert!(
            err.contains("'u'") && err.contains("missing from earlier"),
            "{err}"
        );
        // A tag twice in one block.
        let mut spec = base.clone();
        spec.domains[0][0].arrays.push(ArraySpec::new(
            "h",
            DataType::Real4,
            ArrayData::F4(vec![0.0; 5]),
        ));
        let err = read_all(&write(&spec)).unwrap_err().to_string();
        assert!(err.contains("twice"), "{err}");
        // A tag with another type in domain 2.
        let mut spec = base;
        spec.domains[1][0].arrays.retain(|a| a.tag != "h");
        spec.domains[1][0].arrays.push(ArraySpec::new(
            "h",
            DataType::Real8,
            ArrayData::F8(vec![0.0; 8]),
        ));
        let err = read_all(&write(&spec)).unwrap_err().to_string();
        assert!(err.contains("type differs"), "{err}");
    }

    #[test]
    fn synthetic_truncated_or_corrupted_anywhere_never_panics() {
        let mut spec = synthetic(ByteOrder::Big, 8, 4, 2, true, 1);
        spec.max_subrecord = 13;
        let bytes = write(&spec);
        for cut in 0..bytes.len() {
            assert!(
                read_all(&bytes[..cut]).is_err(),
                "cut at {cut} was accepted"
            );
        }
        // Flip a bit of every byte: any result may come out, but no panic.
        let mut copy = bytes.clone();
        for pos in 0..bytes.len() {
            let bit = if pos % 2 == 0 { 0x01 } else { 0x80 };
            copy[pos] ^= bit;
            let _ = read_all(&copy);
            copy[pos] ^= bit;
        }
    }
}
