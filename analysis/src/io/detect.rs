//! Format detection from a file's first bytes.
//!
//! - HDF5: the 8-byte signature `\x89HDF\r\n\x1a\n`; the layout inside then
//!   tells native (root attribute `discdiag_format`), SWIFT (group
//!   `HydroScheme`), GADGET (group `PartType0`)
//!   and Phantom's `phantom2hdf5` (groups `header` and `particles`).
//! - Parquet: `PAR1`. Arrow IPC file: `ARROW1`.
//! - Phantom native dump: a first Fortran record marker of 20, 24 or 28 bytes
//!   (either byte order) followed by the int32 magic number 60769.
//! - ASCII: anything else that is printable text.

use std::io::Read;
use std::path::Path;

use crate::error::{Error, Result};
use crate::meta::SourceFormat;
use crate::param::Param;

/// The HDF5 superblock signature.
pub const HDF5_MAGIC: [u8; 8] = [0x89, b'H', b'D', b'F', b'\r', b'\n', 0x1a, b'\n'];

/// Phantom's first magic integer (`i1` of record 1).
const PHANTOM_I1: i32 = 60769;

/// Sniffs the format of `path`.
pub fn detect(path: &Path) -> Result<SourceFormat> {
    let mut head = [0u8; 512];
    let n = {
        let mut f = std::fs::File::open(path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        read_up_to(&mut f, &mut head).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?
    };
    let head = &head[..n];
    match sniff_bytes(head) {
        Some(Sniffed::Hdf5) => detect_hdf5(path),
        Some(Sniffed::Format(f)) => Ok(f),
        None if n == 0 => Err(Error::format(path, "the file is empty")),
        None => Err(Error::format_needing(
            path,
            Param::Format,
            format!(
                "unknown format (first bytes {}): name the format",
                hex(&head[..head.len().min(8)])
            ),
        )),
    }
}

fn read_up_to(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..])? {
            0 => break,
            k => n += k,
        }
    }
    Ok(n)
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// What the first bytes alone tell.
#[derive(Debug, PartialEq, Eq)]
enum Sniffed {
    /// An HDF5 file: the groups inside decide.
    Hdf5,
    /// A format known from the bytes.
    Format(SourceFormat),
}

fn sniff_bytes(head: &[u8]) -> Option<Sniffed> {
    if head.starts_with(&HDF5_MAGIC) {
        return Some(Sniffed::Hdf5);
    }
    if head.starts_with(b"PAR1") {
        return Some(Sniffed::Format(SourceFormat::Parquet));
    }
    if head.starts_with(b"ARROW1") {
        return Some(Sniffed::Format(SourceFormat::Arrow));
    }
    if head.len() >= 8 {
        let m = [head[0], head[1], head[2], head[3]];
        let i1 = [head[4], head[5], head[6], head[7]];
        let le = i32::from_le_bytes(m);
        let be = i32::from_be_bytes(m);
        if (matches!(le, 20 | 24 | 28) && i32::from_le_bytes(i1) == PHANTOM_I1)
            || (matches!(be, 20 | 24 | 28) && i32::from_be_bytes(i1) == PHANTOM_I1)
        {
            return Some(Sniffed::Format(SourceFormat::Phantom));
        }
    }
    let text = head
        .iter()
        .all(|&b| b.is_ascii_graphic() || b.is_ascii_whitespace());
    (text && !head.is_empty()).then_some(Sniffed::Format(SourceFormat::Ascii))
}

fn detect_hdf5(path: &Path) -> Result<SourceFormat> {
    let file = super::h5::open_file(path).map_err(|source| Error::Hdf5 {
        path: path.to_path_buf(),
        object: "/".into(),
        source,
    })?;
    let has_group = |name: &str| file.group(name).is_ok();
    if file.attr(super::native::FORMAT_ATTR).is_ok() {
        Ok(SourceFormat::Native)
    } else if has_group("PartType0") && has_group("HydroScheme") {
        Ok(SourceFormat::Swift)
    } else if has_group("PartType0") {
        Ok(SourceFormat::Gadget)
    } else if has_group("header") && has_group("particles") {
        Ok(SourceFormat::PhantomHdf5)
    } else {
        Err(Error::format(
            path,
            "an HDF5 file of no known snapshot layout (no discdiag_format attribute, \
             PartType0 group or header/particles groups)",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magic_bytes() {
        let mut phantom = 24i32.to_le_bytes().to_vec();
        phantom.extend(60769i32.to_le_bytes());
        assert_eq!(
            sniff_bytes(&phantom),
            Some(Sniffed::Format(SourceFormat::Phantom))
        );
        let mut big = 20i32.to_be_bytes().to_vec();
        big.extend(60769i32.to_be_bytes());
        assert_eq!(
            sniff_bytes(&big),
            Some(Sniffed::Format(SourceFormat::Phantom))
        );
        assert_eq!(sniff_bytes(&HDF5_MAGIC), Some(Sniffed::Hdf5));
        assert_eq!(
            sniff_bytes(b"PAR1\x15\x04"),
            Some(Sniffed::Format(SourceFormat::Parquet))
        );
        assert_eq!(
            sniff_bytes(b"ARROW1\0\0"),
            Some(Sniffed::Format(SourceFormat::Arrow))
        );
        assert_eq!(
            sniff_bytes(b"# x y z\n1 2 3\n"),
            Some(Sniffed::Format(SourceFormat::Ascii))
        );
        assert_eq!(sniff_bytes(&[0, 1, 2, 3, 4, 5, 6, 7, 0xff]), None);
    }
}
