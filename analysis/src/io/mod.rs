//! Readers and writers, one file per format, and format detection.
//!
//! [`read`] sniffs the format from the file's first bytes (or takes it from
//! [`ReadOptions::format`]) and dispatches to the reader; every reader
//! converts to the canonical schema of [`crate::snapshot`]. [`write()`] picks
//! the format from the output file's extension and writes through a
//! temporary file that is renamed into place, so an interrupted or failed
//! write never leaves a partial file.

pub mod arrow;
pub mod ascii;
pub mod detect;
pub mod gadget;
mod h5;
pub mod native;
pub mod phantom;
pub mod phantom_dump;
pub mod phantom_h5;
pub mod phantom_write;

use std::ops::Range;
use std::path::{Path, PathBuf};

use crate::cleanup;
use crate::error::{Error, Result};
use crate::meta::SourceFormat;
use crate::snapshot::{CANONICAL, REQUIRED, Snapshot};

/// The unit a column is loaded as: a vector's components go together.
fn column_group(n: &str) -> &str {
    match n {
        "vx" | "vy" | "vz" => "v",
        "ax" | "ay" | "az" => "a",
        other => other,
    }
}

/// How to read a snapshot file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReadOptions {
    /// Format to assume instead of sniffing it from the first bytes.
    pub format: Option<SourceFormat>,
    /// Canonical columns to load besides the required `x y z m h`
    /// (`None`: every column the file holds). Columns not asked for are
    /// skipped without being read where the format allows it.
    pub columns: Option<Vec<String>>,
    /// For ASCII files: the canonical name of each file column, in order,
    /// replacing the file's own header (`-` skips a column).
    pub ascii_columns: Option<Vec<String>>,
}

impl ReadOptions {
    /// Whether the canonical column `name` should be loaded. Vector columns
    /// come as a whole: asking for any of `vx vy vz` loads all three, and
    /// likewise for `ax ay az`.
    pub fn wants(&self, name: &str) -> bool {
        REQUIRED.contains(&name)
            || self
                .columns
                .as_ref()
                .is_none_or(|c| c.iter().any(|n| column_group(n) == column_group(name)))
    }

    /// Checks that every requested column is a canonical one.
    fn validate(&self) -> Result<()> {
        if let Some(c) = self
            .columns
            .as_ref()
            .and_then(|c| c.iter().find(|n| !CANONICAL.contains(&n.as_str())).cloned())
        {
            return Err(Error::Invalid(format!(
                "`{c}` is not a snapshot column (known: {})",
                CANONICAL.join(", ")
            )));
        }
        Ok(())
    }
}

/// Reads one snapshot file of any supported format; a file with no
/// particles at all is an error.
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Snapshot> {
    read_as(path, opts).map(|(_, s)| s)
}

/// The text of a small file given by a user (a configuration, a summary),
/// at most `limit` bytes: a directory, a device (`/dev/zero` never ends)
/// or a longer file or stream is an error of kind `InvalidData` saying so,
/// instead of filling the memory.
pub fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    use std::io::{ErrorKind, Read};
    use std::os::unix::fs::FileTypeExt;
    let kind = std::fs::metadata(path)?.file_type();
    let not = |what: &str| std::io::Error::new(ErrorKind::InvalidData, what.to_string());
    if kind.is_dir() {
        return Err(not("is a directory, not a text file"));
    }
    if kind.is_char_device() || kind.is_block_device() {
        return Err(not("is a device, not a text file"));
    }
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(limit + 1)
        .read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(not(&format!(
            "is over {limit} bytes: not a file this reads"
        )));
    }
    Ok(text)
}

/// [`read`], also returning the format the file was read as (detected, or
/// `opts.format`), from the one opening of the file.
pub fn read_as(path: &Path, opts: &ReadOptions) -> Result<(SourceFormat, Snapshot)> {
    opts.validate()?;
    let kind = std::fs::metadata(path)
        .map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?
        .file_type();
    if kind.is_dir() {
        return Err(Error::format(path, "is a directory, not a snapshot file"));
    }
    {
        use std::os::unix::fs::FileTypeExt;
        // A device (/dev/zero, a terminal, a disk) never ends like a file:
        // copying one as a stream would fill the temporary directory.
        if kind.is_char_device() || kind.is_block_device() {
            return Err(Error::format(
                path,
                "is a device, not a snapshot file (a FIFO or a pipe is read, a device is not)",
            ));
        }
    }
    if !kind.is_file() {
        return read_stream(path, opts);
    }
    let format = match opts.format {
        Some(f) => f,
        None => detect::detect(path)?,
    };
    let snap = match format {
        SourceFormat::Native => native::read(path, opts),
        SourceFormat::Phantom => phantom::read(path, opts),
        SourceFormat::PhantomHdf5 => phantom_h5::read(path, opts),
        SourceFormat::Gadget | SourceFormat::Swift => gadget::read(path, opts),
        SourceFormat::Ascii => ascii::read(path, opts),
        SourceFormat::Parquet => arrow::read_parquet(path, opts),
        SourceFormat::Arrow => arrow::read_ipc(path, opts),
        SourceFormat::Memory => Err(Error::format(path, "`memory` is not a file format")),
    };
    snap.and_then(|s| holds_particles(&s, "the file holds no particles").map(|()| (format, s)))
        .map_err(|e| e.in_file(path))
}

/// Reads the `part`-th of `parts` contiguous ranges ([`part_rows`]) of the
/// particles of a `format` snapshot, with its whole header: the part of one
/// process of a snapshot split between processes, which never reads the
/// others' particles. Returns the part, the index in the file of its first
/// particle and the file's particle count; `None` for a format that is not
/// read in parts (only the HDF5 flavours, Parquet, Arrow IPC and Phantom
/// dumps are: each format's `read_rows` says what a part holds).
pub fn read_part(
    path: &Path,
    opts: &ReadOptions,
    format: SourceFormat,
    part: usize,
    parts: usize,
) -> Result<Option<(Snapshot, usize, usize)>> {
    let rows = |n| part_rows(n, part, parts);
    let read = match format {
        SourceFormat::Native => native::read_rows(path, opts, &rows),
        SourceFormat::Parquet => arrow::read_parquet_rows(path, opts, &rows),
        SourceFormat::Arrow => arrow::read_ipc_rows(path, opts, &rows),
        SourceFormat::Phantom => phantom::read_rows(path, opts, &rows),
        SourceFormat::PhantomHdf5 => phantom_h5::read_rows(path, opts, &rows),
        SourceFormat::Gadget | SourceFormat::Swift => gadget::read_rows(path, opts, &rows),
        SourceFormat::Ascii | SourceFormat::Memory => return Ok(None),
    };
    read.map(Some)
}

/// The rows of the `part`-th of `parts` ranges of `n` particles: whole
/// slices of [`crate::grid::CHUNK_ROWS`] shared out as evenly as they go,
/// so that binning a part slices the snapshot as one process does.
pub fn part_rows(n: usize, part: usize, parts: usize) -> Range<usize> {
    let slices = n.div_ceil(crate::grid::CHUNK_ROWS);
    let edge = |k: usize| (slices * k / parts * crate::grid::CHUNK_ROWS).min(n);
    edge(part)..edge(part + 1)
}

/// Reads a snapshot from a stream that can be opened only once (a FIFO,
/// `/dev/stdin`, a process substitution): it is copied once to a file in
/// the temporary directory, which every format can then seek in (HDF5,
/// Parquet and Arrow need to). The copy is made without a name
/// (`O_TMPFILE`) and read through this process's descriptor of it
/// (`/proc/self/fd/N`), so that its space returns to the filesystem when
/// the read ends or the process does, however it ends (an interrupt, a
/// kill): no copy is left behind. libhdf5 resolves a file's real path,
/// which a descriptor's is not, so an HDF5 copy is given a name for the
/// while libhdf5 reads it (removed after, and by the CLI's signal
/// handlers). Errors name `path`.
fn read_stream(path: &Path, opts: &ReadOptions) -> Result<(SourceFormat, Snapshot)> {
    use rustix::fs::{AtFlags, CWD, Mode, OFlags};
    use std::os::fd::AsRawFd;
    use std::sync::atomic::{AtomicUsize, Ordering};
    static COUNT: AtomicUsize = AtomicUsize::new(0);
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |source| Error::Io { path: p, source }
    };
    let dir = std::env::temp_dir();
    let unnamed = rustix::fs::openat(
        CWD,
        &dir,
        OFlags::TMPFILE | OFlags::RDWR | OFlags::CLOEXEC,
        Mode::from_raw_mode(0o600),
    )
    .map_err(|e| {
        Error::Invalid(format!(
            "cannot make an unnamed copy of the stream in {} ({e}): set TMPDIR to a directory \
             whose filesystem supports O_TMPFILE (tmpfs, ext4, xfs, btrfs), or write the \
             snapshot to a file first",
            dir.display()
        ))
    })?;
    let mut to = std::fs::File::from(unnamed);
    let copy = PathBuf::from(format!("/proc/self/fd/{}", to.as_raw_fd()));
    let result = (|| {
        let mut from = std::fs::File::open(path).map_err(io(path))?;
        copy_leaving_room(&mut from, &mut to, &dir, STREAM_CHUNK, stream_spare)?;
        let hdf5 = match opts.format {
            Some(f) => f.is_hdf5(),
            None => {
                use std::os::unix::fs::FileExt;
                let mut head = [0u8; 8];
                let n = to.read_at(&mut head, 0).map_err(io(&copy))?;
                n == head.len() && head == detect::HDF5_MAGIC
            }
        };
        if !hdf5 {
            return read_as(&copy, opts);
        }
        let named = dir.join(format!(
            ".discdiag-stream-{}-{}",
            std::process::id(),
            COUNT.fetch_add(1, Ordering::Relaxed)
        ));
        let _guard = cleanup::Partial::register(&named);
        rustix::fs::linkat(CWD, &copy, CWD, &named, AtFlags::SYMLINK_FOLLOW)
            .map_err(|e| io(&named)(e.into()))?;
        let read = read_as(&named, opts);
        let _ = std::fs::remove_file(&named);
        read.map_err(|e| e.moved(&named, &copy))
    })();
    drop(to);
    result.map_err(|e| e.moved(&copy, path).in_file(path))
}

/// Bytes a stream's copy is made in between two looks at the free space.
const STREAM_CHUNK: u64 = 64 << 20;

/// Space a stream's copy leaves free on the filesystem of the temporary
/// directory: 1 GiB, or 5 % of the filesystem when that is less.
fn stream_spare(total: u64) -> u64 {
    (1u64 << 30).min(total / 20)
}

/// Copies the stream `from` to `to` (a file in `dir`), `chunk` bytes at a
/// time, stopping with an error once the filesystem of `dir` has less
/// than `spare(its size)` bytes free: a stream that does not end (`cat
/// /dev/zero |`) must not fill the disk, for this process or the
/// machine's others.
fn copy_leaving_room(
    from: &mut impl std::io::Read,
    to: &mut std::fs::File,
    dir: &Path,
    chunk: u64,
    spare: fn(u64) -> u64,
) -> Result<()> {
    use std::io::Read;
    let mut copied = 0u64;
    loop {
        let n = std::io::copy(&mut from.by_ref().take(chunk), to).map_err(|source| Error::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        if n == 0 {
            return Ok(());
        }
        copied += n;
        if let Ok(fs) = rustix::fs::statvfs(dir) {
            let free = fs.f_bavail.saturating_mul(fs.f_frsize);
            if free < spare(fs.f_blocks.saturating_mul(fs.f_frsize)) {
                return Err(Error::Invalid(format!(
                    "the stream has not ended after {:.1} GB, and its copy in {} would leave \
                     only {:.1} GB free: write the snapshot to a file first",
                    copied as f64 / 1e9,
                    dir.display(),
                    free as f64 / 1e9
                )));
            }
        }
    }
}

/// Refuses a snapshot with no particles at all, none left and none accreted
/// (`why` says what that means where it is met): there is nothing in it to
/// measure, and neither [`read`] nor [`write`] (nor the Python package's
/// `from_arrow`) lets one through. A snapshot
/// whose particles were all accreted is kept, as its header still records
/// the accreted mass (as Phantom keeps accreted particles in its dumps).
pub fn holds_particles(snap: &Snapshot, why: &str) -> Result<()> {
    if snap.is_empty() && snap.meta.accreted.count == 0 {
        return Err(Error::Invalid(why.into()));
    }
    Ok(())
}

/// An error when one file stands twice in `paths` (also under two names),
/// for diagnostics that take the snapshots of a series as independent
/// samples.
pub fn distinct<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Result<()> {
    let mut seen = std::collections::HashMap::new();
    for path in paths {
        let key = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        if let Some(first) = seen.insert(key, path) {
            return Err(Error::Diagnostic(format!(
                "{} and {} are the same snapshot: give each snapshot once",
                first.display(),
                path.display()
            )));
        }
    }
    Ok(())
}

/// Whether `a` and `b` are the same existing file: the same device and
/// inode, so that a symbolic link (followed by `metadata`) or a hard link to
/// an input counts as the input. A path that does not exist yet is no input.
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Refuses, before anything is written, an output that is one of the
/// inputs ([`same_file`]): the rule every writer of discdiag follows, the
/// command line's and the Python package's alike.
pub fn refuse_inputs<'a>(
    inputs: impl IntoIterator<Item = &'a Path> + Clone,
    outputs: impl IntoIterator<Item = &'a Path>,
) -> Result<()> {
    for out in outputs {
        if let Some(input) = inputs.clone().into_iter().find(|i| same_file(i, out)) {
            return Err(Error::OutputIsInput {
                output: out.to_path_buf(),
                input: input.to_path_buf(),
            });
        }
    }
    Ok(())
}

/// Refuses, before anything is read or written, an output whose directory
/// does not exist or is not a directory: a command with several outputs
/// (a table and a figure, the images of `render`) would otherwise write
/// the first and then fail on the next, leaving a partial result behind.
pub fn refuse_missing_dirs<'a>(outputs: impl IntoIterator<Item = &'a Path>) -> Result<()> {
    for out in outputs {
        let dir = out
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !dir.is_dir() {
            let why = if dir.exists() {
                format!("{} is not a directory", dir.display())
            } else {
                format!("no directory {} to write it in", dir.display())
            };
            return Err(Error::Io {
                path: out.to_path_buf(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, why),
            });
        }
    }
    Ok(())
}

/// The extension of `path` in lower case, which names an output's format.
pub fn extension(path: &Path) -> Option<String> {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
}

/// Formats [`write()`] can produce, chosen by the output file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputFormat {
    /// `.h5` / `.hdf5`: the native HDF5 layout.
    Native,
    /// `.parquet`.
    Parquet,
    /// `.arrow` / `.feather` / `.ipc`: Arrow IPC file.
    Arrow,
}

impl OutputFormat {
    /// The format implied by a file name's extension.
    pub fn from_path(path: &Path) -> Result<Self> {
        match crate::io::extension(path).as_deref() {
            Some("h5" | "hdf5") => Ok(OutputFormat::Native),
            Some("parquet") => Ok(OutputFormat::Parquet),
            Some("arrow" | "feather" | "ipc") => Ok(OutputFormat::Arrow),
            _ => Err(Error::OutputName {
                path: path.to_path_buf(),
                what: "snapshot",
                known: ".h5, .parquet or .arrow",
            }),
        }
    }
}

/// How to write a snapshot.
#[derive(Clone, Copy, Debug, Default)]
pub struct WriteOptions {
    /// Deflate level 1-9 for native HDF5 (`None`: uncompressed).
    pub compression: Option<u8>,
}

/// Writes a snapshot in the format given by `path`'s extension, atomically;
/// a snapshot with no particles at all is refused.
pub fn write(path: &Path, snap: &Snapshot, opts: &WriteOptions) -> Result<()> {
    let format = OutputFormat::from_path(path)?;
    holds_particles(snap, "the snapshot holds no particles: nothing to write")
        .map_err(|e| e.in_file(path))?;
    write_atomic(path, |tmp| match format {
        OutputFormat::Native => native::write(tmp, snap, opts),
        OutputFormat::Parquet => arrow::write_parquet(tmp, snap),
        OutputFormat::Arrow => arrow::write_ipc(tmp, snap),
    })
}

/// Runs `write` on a temporary file beside `path` (`.NAME.tmp-PID`) and
/// renames it to `path` only when `write` succeeded; on failure the
/// temporary file is removed, and SIGINT/SIGTERM remove it too
/// ([`crate::cleanup`]). Temporary files of `path` that killed processes
/// left are removed first. Errors that name the temporary file are
/// re-labelled with `path`.
///
/// A link is written through (its target replaced, the link kept); an
/// existing path that is not a regular file (a FIFO, a device, a
/// directory, or a link to one) is refused, as renaming over it would
/// replace it, not write to it.
pub fn write_atomic(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let target = written_path(path)?;
    let path = target.as_path();
    cleanup::sweep(path, &[TMP]);
    let tmp = cleanup::partial_name(path, TMP);
    let _guard = cleanup::Partial::register(&tmp);
    let result = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })
    });
    if result.is_err() {
        // The temporary file may not exist if `write` failed before creating it.
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| e.moved(&tmp, path))
}

/// The file that writing `path` replaces: `path`, or the target of the
/// link `path`; an error when that exists and is not a regular file.
fn written_path(path: &Path) -> Result<PathBuf> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let target = match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => std::fs::canonicalize(path).map_err(io)?,
        _ => path.to_path_buf(),
    };
    match std::fs::metadata(&target) {
        Ok(m) if !m.is_file() => Err(Error::Invalid(format!(
            "{}: exists and is not a regular file (a FIFO, a device or a directory): give the path of a file",
            path.display()
        ))),
        _ => Ok(target),
    }
}

/// The kind of the temporary files of [`write_atomic`].
const TMP: &str = "tmp";
/// The kind of the earlier files [`write_together`] keeps aside.
const KEPT: &str = "kept";

/// Runs `write`, which writes the files `paths` (each with
/// [`write_atomic`]), so that they are written together or not at all:
/// when `write` fails, every file of `paths` it already wrote is put back
/// as it was (the earlier file) or removed (a new one). A table and its
/// figure are so never left one new and one old.
pub fn write_together(paths: &[&Path], write: impl FnOnce() -> Result<()>) -> Result<()> {
    /// What was at a path before `write`.
    enum Before {
        /// Nothing.
        Nothing,
        /// A file, hard-linked aside here: the rename of its new version
        /// leaves the link the old contents.
        Kept(PathBuf),
        /// Something that could not be kept aside: left as it is.
        Left,
    }
    let targets = paths
        .iter()
        .map(|p| written_path(p))
        .collect::<Result<Vec<_>>>()?;
    let mut before = Vec::new();
    for path in targets {
        cleanup::sweep(&path, &[KEPT]);
        let was = match std::fs::symlink_metadata(&path) {
            Err(_) => Before::Nothing,
            Ok(_) => {
                let aside = cleanup::partial_name(&path, KEPT);
                let _ = std::fs::remove_file(&aside);
                match std::fs::hard_link(&path, &aside) {
                    Ok(()) => Before::Kept(aside),
                    Err(_) => Before::Left,
                }
            }
        };
        before.push((path, was));
    }
    let result = write();
    for (path, was) in before {
        match (&result, was) {
            (Ok(()), Before::Kept(aside)) => {
                let _ = std::fs::remove_file(aside);
            }
            (Err(_), Before::Kept(aside)) => {
                let _ = std::fs::rename(aside, &path);
            }
            (Err(_), Before::Nothing) => {
                let _ = std::fs::remove_file(&path);
            }
            (_, _) => {}
        }
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A failure part way leaves every file as it was: the earlier one
    /// back, the new one gone, nothing aside.
    #[test]
    fn files_written_together_are_all_or_none() {
        let dir = tempfile::tempdir().unwrap();
        let (old, new) = (dir.path().join("t.csv"), dir.path().join("f.png"));
        let put = |p: &Path, b: &'static [u8]| {
            write_atomic(p, |tmp| {
                std::fs::write(tmp, b).map_err(|source| Error::Io {
                    path: tmp.to_path_buf(),
                    source,
                })
            })
        };
        std::fs::write(&old, b"earlier").unwrap();
        let e = write_together(&[&old, &new], || {
            put(&old, b"later")?;
            put(&new, b"fig")?;
            Err(Error::Invalid("the third output failed".into()))
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read(&old).unwrap(), b"earlier");
        assert!(!new.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        write_together(&[&old, &new], || {
            put(&old, b"later")?;
            put(&new, b"fig")
        })
        .unwrap();
        assert_eq!(std::fs::read(&old).unwrap(), b"later");
        assert_eq!(std::fs::read(&new).unwrap(), b"fig");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    /// A link is written through; a FIFO or a directory is refused, not
    /// replaced.
    #[test]
    fn writes_go_through_links_and_refuse_what_is_not_a_file() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().unwrap();
        let (target, link) = (dir.path().join("target.csv"), dir.path().join("link.csv"));
        std::fs::write(&target, b"old").unwrap();
        std::os::unix::fs::symlink(&target, &link).unwrap();
        write_atomic(&link, |tmp| {
            std::fs::write(tmp, b"new").map_err(|source| Error::Io {
                path: tmp.to_path_buf(),
                source,
            })
        })
        .unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        let sub = dir.path().join("sub.csv");
        std::fs::create_dir(&sub).unwrap();
        let fifo = dir.path().join("fifo.csv");
        assert!(
            std::process::Command::new("mkfifo")
                .arg(&fifo)
                .status()
                .unwrap()
                .success()
        );
        for p in [&sub, &fifo] {
            let e = write_atomic(p, |_| unreachable!("refused before writing")).unwrap_err();
            assert!(e.to_string().ends_with("exists and is not a regular file (a FIFO, a device or a directory): give the path of a file"), "{e}");
        }
        assert!(
            std::fs::symlink_metadata(&fifo)
                .unwrap()
                .file_type()
                .is_fifo()
        );
    }

    #[test]
    fn failed_write_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out.h5");
        let r = write_atomic(&out, |tmp| {
            std::fs::write(tmp, b"partial").unwrap();
            Err(Error::format(tmp, "boom"))
        });
        assert_eq!(
            r.unwrap_err().to_string(),
            format!("{}: boom", out.display())
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    /// A device never ends like a file: it is refused, not copied.
    #[test]
    fn a_device_is_refused_before_any_byte_is_copied() {
        for dev in ["/dev/zero", "/dev/null"] {
            let e = read(Path::new(dev), &ReadOptions::default())
                .unwrap_err()
                .to_string();
            assert_eq!(
                e,
                format!(
                    "{dev}: is a device, not a snapshot file (a FIFO or a pipe is read, a device is not)"
                )
            );
        }
    }

    /// A stream that does not end stops once the free space falls below
    /// the spare (here more than the filesystem holds: after one chunk).
    #[test]
    fn an_endless_stream_stops_before_filling_the_disk() {
        let dir = tempfile::tempdir().unwrap();
        let copy = dir.path().join("copy");
        let mut to = std::fs::File::create_new(&copy).unwrap();
        let e = copy_leaving_room(&mut std::io::repeat(0), &mut to, dir.path(), 4096, |_| {
            u64::MAX
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("the stream has not ended after 0.0 GB, and its copy in "),
            "{e}"
        );
        assert!(e.ends_with("write the snapshot to a file first"), "{e}");
        assert_eq!(std::fs::metadata(&copy).unwrap().len(), 4096);
        // With room to spare, a stream that ends is copied whole.
        let mut to = std::fs::File::create(&copy).unwrap();
        copy_leaving_room(&mut &[7u8; 10_000][..], &mut to, dir.path(), 4096, |_| 0).unwrap();
        assert_eq!(std::fs::read(&copy).unwrap(), vec![7u8; 10_000]);
    }

    /// A FIFO is opened once: the snapshot streamed through it is the
    /// file's, and its errors name the FIFO.
    #[test]
    fn a_snapshot_streamed_through_a_fifo_reads_as_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let fixture = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../fixtures/phantom/disc20k_00000"
        ));
        let fifo = dir.path().join("pipe");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path and a plain mode.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let feed = |bytes: Vec<u8>| {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::write(fifo, bytes).unwrap())
        };
        let writer = feed(std::fs::read(fixture).unwrap());
        let got = read(&fifo, &ReadOptions::default()).unwrap();
        writer.join().unwrap();
        let want = read(fixture, &ReadOptions::default()).unwrap();
        assert_eq!(got.len(), 20_000);
        assert_eq!(got.f64s("x").unwrap(), want.f64s("x").unwrap());
        // An HDF5 copy, which libhdf5 reads through a name of its own.
        let writer = feed(std::fs::read(fixture.with_extension("h5")).unwrap());
        let got = read(&fifo, &ReadOptions::default()).unwrap();
        writer.join().unwrap();
        assert_eq!(got.f64s("x").unwrap(), want.f64s("x").unwrap());
        let writer = feed(b"not a snapshot\n".to_vec());
        let e = read(&fifo, &ReadOptions::default())
            .unwrap_err()
            .to_string();
        writer.join().unwrap();
        assert!(e.starts_with(&format!("{}: ", fifo.display())), "{e}");
        let e = read(dir.path(), &ReadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.ends_with("is a directory, not a snapshot file"), "{e}");
    }

    /// A `convert` killed mid-write leaves `.NAME.tmp-PID`; the next write of
    /// the same output removes it once that process is gone.
    #[test]
    fn next_write_removes_a_killed_writers_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out.h5");
        let left = dir.path().join(".out.h5.tmp-4194305");
        std::fs::write(&left, vec![0u8; 1024]).unwrap();
        write_atomic(&out, |tmp| {
            std::fs::write(tmp, b"done").map_err(|source| Error::Io {
                path: tmp.to_path_buf(),
                source,
            })
        })
        .unwrap();
        assert!(!left.exists());
        assert_eq!(std::fs::read(&out).unwrap(), b"done");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn output_format_from_extension() {
        assert_eq!(
            OutputFormat::from_path(Path::new("a/b.PARQUET")).unwrap(),
            OutputFormat::Parquet
        );
        assert!(OutputFormat::from_path(Path::new("b.csv")).is_err());
    }
}
