//! Column buffers for large reads.
//!
//! A reader that fills hundreds of megabytes of fresh memory spends much of
//! its time in page faults: with 4 KiB pages the kernel faults and zeroes
//! every page separately. Each way of getting a column here asks the kernel
//! to back it, on Linux, with 2 MiB transparent huge pages, which cuts the
//! faults 512-fold (`benches/io.rs` measures the reads):
//! - [`zeroed`] allocates it zeroed (calloc: untouched pages, nothing written
//!   yet), for columns filled in place;
//! - [`collect`] (and [`unzip_summarised`], for two at once, summarised on
//!   the way) writes computed values straight into uninitialised memory;
//! - [`read_column`] reads it from a file straight into uninitialised memory
//!   (no zeroing at all, not even of memory the allocator recycles), in
//!   pieces read in parallel, each checked by the caller as soon as it has
//!   arrived, while it is still in cache.

use std::fs::File;
use std::io;
use std::mem::MaybeUninit;

use rayon::prelude::*;

/// Columns smaller than this are left to the allocator as they are.
const HUGE_MIN_BYTES: usize = 4 << 20;

/// Largest piece [`read_column`] reads at once: small enough to be still in
/// the core's L2 cache when the caller checks it, large enough that the
/// system call costs nothing.
pub(crate) const PIECE_BYTES: usize = 1 << 17;

/// A vector of `n` zero values, backed by huge pages where the system allows.
pub fn zeroed<T: Copy + Default>(n: usize) -> Vec<T> {
    let v = vec![T::default(); n];
    advise_huge(v.as_ptr().cast(), std::mem::size_of_val(v.as_slice()));
    v
}

/// The items of `iter` collected into a new vector: written in parallel
/// straight into its uninitialised memory (no zeroing), backed by huge pages
/// where the system allows. For columns computed from others.
pub(crate) fn collect<T: Send>(iter: impl IndexedParallelIterator<Item = T>) -> Vec<T> {
    let n = iter.len();
    let mut v = Vec::<T>::with_capacity(n);
    advise_huge(v.as_ptr().cast(), n * std::mem::size_of::<T>());
    iter.collect_into_vec(&mut v);
    v
}

/// Values per chunk of [`unzip_summarised`]: 32 KiB of f64 per column, in
/// the core's L1/L2 cache while it is summarised.
const SUMMARY_CHUNK: usize = 1 << 12;

/// Two new columns of `n` values computed in one parallel pass, with a
/// summary of them found on the way: `value(i)` gives the pair of row `i`;
/// `summary(first, a, b)` summarises each chunk of rows just written (the
/// first being row `first`), while it is in cache; `join` combines the summaries (`None` when `n` is 0). Both
/// columns are written straight into uninitialised memory, backed by huge
/// pages where the system allows. `B = ()` computes one column. If `value`
/// or `summary` panics, the values written so far are leaked, not dropped.
pub(crate) fn unzip_summarised<A: Send, B: Send, S: Send>(
    n: usize,
    value: impl Fn(usize) -> (A, B) + Sync,
    summary: impl Fn(usize, &[A], &[B]) -> S + Sync,
    join: impl Fn(S, S) -> S + Sync + Send,
) -> (Vec<A>, Vec<B>, Option<S>) {
    let mut a = Vec::<A>::with_capacity(n);
    let mut b = Vec::<B>::with_capacity(n);
    advise_huge(a.as_ptr().cast(), n * std::mem::size_of::<A>());
    advise_huge(b.as_ptr().cast(), n * std::mem::size_of::<B>());
    let s = a.spare_capacity_mut()[..n]
        .par_chunks_mut(SUMMARY_CHUNK)
        .zip(b.spare_capacity_mut()[..n].par_chunks_mut(SUMMARY_CHUNK))
        .enumerate()
        .map(|(k, (ca, cb))| {
            let first = k * SUMMARY_CHUNK;
            for (j, (x, y)) in ca.iter_mut().zip(cb.iter_mut()).enumerate() {
                let (va, vb) = value(first + j);
                x.write(va);
                y.write(vb);
            }
            // SAFETY: the chunks have the same length (both columns are cut
            // into chunks of SUMMARY_CHUNK from n values), and the loop has
            // just written every element of both; MaybeUninit<T> has the
            // layout of T.
            let (ia, ib) = unsafe {
                (
                    std::slice::from_raw_parts(ca.as_ptr().cast::<A>(), ca.len()),
                    std::slice::from_raw_parts(cb.as_ptr().cast::<B>(), cb.len()),
                )
            };
            summary(first, ia, ib)
        })
        .reduce_with(join);
    // SAFETY: the chunks tile 0..n of both columns and every element of
    // every chunk was written above; `n` is the capacity asked for.
    unsafe {
        a.set_len(n);
        b.set_len(n);
    }
    (a, b, s)
}

/// Numbers that can be filled from raw file bytes.
///
/// # Safety
///
/// Implement only for types without padding for which every bit pattern is a
/// valid value.
pub(crate) unsafe trait Plain: Copy + Send + Sync {}

// SAFETY: primitive integers and floats have no padding and no invalid bit
// patterns.
unsafe impl Plain for i8 {}
// SAFETY: as for i8.
unsafe impl Plain for i16 {}
// SAFETY: as for i8.
unsafe impl Plain for i32 {}
// SAFETY: as for i8.
unsafe impl Plain for i64 {}
// SAFETY: as for i8.
unsafe impl Plain for u64 {}
// SAFETY: as for i8.
unsafe impl Plain for f32 {}
// SAFETY: as for i8.
unsafe impl Plain for f64 {}

/// A run of a column stored contiguously in a file, in the machine's byte
/// order: `len` values, the first being value `first` of the column, at byte
/// `offset` of the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Piece {
    /// Index in the column of the run's first value.
    pub first: usize,
    /// Number of values.
    pub len: usize,
    /// Byte offset of the first value in the file.
    pub offset: u64,
}

/// Appends the run `run` of values of `size` bytes to `pieces`, cut into
/// pieces of at most [`PIECE_BYTES`].
pub(crate) fn split(run: Piece, size: usize, pieces: &mut Vec<Piece>) {
    let per = (PIECE_BYTES / size.max(1)).max(1);
    let mut k = 0;
    while k < run.len {
        let len = per.min(run.len - k);
        pieces.push(Piece {
            first: run.first + k,
            len,
            offset: run.offset + (k * size) as u64,
        });
        k += len;
    }
}

/// The parts of `pieces` (values of `size` bytes, tiling a column) that
/// hold the values `rows`, renumbered so that they tile `0..rows.len()`.
pub(crate) fn clip(pieces: &[Piece], rows: std::ops::Range<usize>, size: usize) -> Vec<Piece> {
    pieces
        .iter()
        .filter_map(|p| {
            let lo = p.first.max(rows.start);
            let hi = (p.first + p.len).min(rows.end);
            (lo < hi).then(|| Piece {
                first: lo - rows.start,
                len: hi - lo,
                offset: p.offset + ((lo - p.first) * size) as u64,
            })
        })
        .collect()
}

/// Reads a column of `n` values from `file`, whose `pieces` tile `0..n` in
/// order, straight into the column's uninitialised memory with `pread`, the
/// pieces in parallel. `check(first, values)` runs on every piece just after
/// it is read. The error is that of the first failing piece in column order:
/// `io_err(offset, error)` for a failed read at byte `offset` (a file
/// shorter than the pieces say gives `UnexpectedEof`), else the check's.
pub(crate) fn read_column<T: Plain, E: Send>(
    file: &File,
    n: usize,
    pieces: &[Piece],
    io_err: impl Fn(u64, io::Error) -> E + Sync,
    check: impl Fn(usize, &[T]) -> Result<(), E> + Sync,
) -> Result<Vec<T>, E> {
    let tiles = pieces
        .iter()
        .try_fold(0usize, |next, p| (p.first == next).then(|| next + p.len));
    if tiles != Some(n) {
        let e = io::Error::new(io::ErrorKind::InvalidInput, "pieces do not tile the column");
        return Err(io_err(pieces.first().map_or(0, |p| p.offset), e));
    }
    let mut column = Vec::<T>::with_capacity(n);
    let size = std::mem::size_of::<T>();
    advise_huge(column.as_ptr().cast(), n * size);
    let mut rest = &mut column.spare_capacity_mut()[..n];
    let mut jobs = Vec::with_capacity(pieces.len());
    for p in pieces {
        let (dest, tail) = rest.split_at_mut(p.len);
        jobs.push((p, dest));
        rest = tail;
    }
    let results: Vec<Result<(), E>> = jobs
        .into_par_iter()
        .map(|(p, dest)| {
            let bytes_len = std::mem::size_of_val(dest);
            // SAFETY: the view covers exactly the memory of `dest`, which it
            // borrows mutably for its whole life; MaybeUninit<u8> has
            // alignment 1 and no validity requirement.
            let bytes = unsafe {
                std::slice::from_raw_parts_mut(
                    dest.as_mut_ptr().cast::<MaybeUninit<u8>>(),
                    bytes_len,
                )
            };
            pread_exact(file, bytes, p.offset).map_err(|(at, e)| io_err(at, e))?;
            // SAFETY: pread_exact has written every byte of `dest`, and any
            // bytes make valid values of a `Plain` type.
            let values = unsafe { std::slice::from_raw_parts(dest.as_ptr().cast::<T>(), p.len) };
            check(p.first, values)
        })
        .collect();
    results.into_iter().collect::<Result<(), E>>()?;
    // SAFETY: the pieces tile 0..n (checked above) and every one was read in
    // full (a piece that was not returned its error above), so the first `n`
    // values are initialised; `n` is the capacity asked for.
    unsafe { column.set_len(n) };
    Ok(column)
}

/// Fills `dest` with the bytes of `file` from `offset` on, or gives the byte
/// offset where reading failed and why.
fn pread_exact(
    file: &File,
    dest: &mut [MaybeUninit<u8>],
    offset: u64,
) -> Result<(), (u64, io::Error)> {
    use std::os::fd::AsRawFd;
    let mut done = 0;
    while done < dest.len() {
        let at = offset + done as u64;
        let pos = libc::off_t::try_from(at).map_err(|_| {
            (
                at,
                io::Error::new(io::ErrorKind::InvalidInput, "offset too large"),
            )
        })?;
        let rest = &mut dest[done..];
        // SAFETY: the kernel writes at most `rest.len()` bytes into `rest`,
        // memory this function borrows mutably; the descriptor is open for
        // the life of `file`.
        let r = unsafe { libc::pread(file.as_raw_fd(), rest.as_mut_ptr().cast(), rest.len(), pos) };
        match r {
            0 => return Err((at, io::ErrorKind::UnexpectedEof.into())),
            r if r < 0 => {
                let e = io::Error::last_os_error();
                if e.kind() != io::ErrorKind::Interrupted {
                    return Err((at, e));
                }
            }
            r => done += r as usize,
        }
    }
    Ok(())
}

#[cfg(target_os = "linux")]
fn advise_huge(start: *const u8, bytes: usize) {
    if bytes < HUGE_MIN_BYTES {
        return;
    }
    const PAGE: usize = 4096;
    let start = start as usize;
    let aligned = start.div_ceil(PAGE) * PAGE;
    let end = (start + bytes) / PAGE * PAGE;
    if end > aligned {
        // SAFETY: the range lies inside the allocation the caller passed;
        // MADV_HUGEPAGE only changes how the kernel backs the pages, never
        // their contents. A failure (THP disabled) is harmless and ignored.
        unsafe {
            libc::madvise(
                aligned as *mut libc::c_void,
                end - aligned,
                libc::MADV_HUGEPAGE,
            );
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge(_start: *const u8, _bytes: usize) {}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::*;

    #[test]
    fn zeroed_columns_are_zero_of_the_right_length() {
        for n in [0, 1, 3, 1 << 20] {
            let v = super::zeroed::<f64>(n);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|&x| x == 0.0));
        }
    }

    #[test]
    fn unzip_summarised_writes_every_row_and_summarises_each_chunk_once() {
        let n = 3 * SUMMARY_CHUNK + 5;
        let (a, b, s) = unzip_summarised(
            n,
            |i| (i as f64, 2 * i as u64),
            |first, a: &[f64], b: &[u64]| {
                assert_eq!(a.len(), b.len());
                vec![(first, a.len(), a.iter().sum::<f64>(), b.iter().sum::<u64>())]
            },
            |mut x, y| {
                x.extend(y);
                x
            },
        );
        assert!(a.iter().enumerate().all(|(i, &x)| x == i as f64));
        assert!(b.iter().enumerate().all(|(i, &x)| x == 2 * i as u64));
        let mut s = s.unwrap();
        s.sort_by_key(|c| c.0);
        let tiles: Vec<(usize, usize)> = s.iter().map(|c| (c.0, c.1)).collect();
        let want: Vec<(usize, usize)> = (0..4)
            .map(|k| (k * SUMMARY_CHUNK, if k < 3 { SUMMARY_CHUNK } else { 5 }))
            .collect();
        assert_eq!(tiles, want);
        // Exact sums of 0..n and of 2 * (0..n).
        let total = (n * (n - 1) / 2) as u64;
        assert_eq!(s.iter().map(|c| c.2).sum::<f64>(), total as f64);
        assert_eq!(s.iter().map(|c| c.3).sum::<u64>(), 2 * total);
        let (a, b, s) = unzip_summarised(0, |i| (i, ()), |_, a: &[usize], _| a.len(), |x, y| x + y);
        assert!(a.is_empty() && b.is_empty() && s.is_none());
    }

    /// A file of `header` junk bytes followed by `values`.
    fn file_with(header: usize, values: &[f64]) -> File {
        let mut f = tempfile::tempfile().unwrap();
        f.write_all(&vec![7u8; header]).unwrap();
        for v in values {
            f.write_all(&v.to_ne_bytes()).unwrap();
        }
        f
    }

    #[test]
    fn columns_are_read_in_pieces_and_checked_per_piece() {
        let values: Vec<f64> = (0..300_000).map(|i| i as f64 * 0.5).collect();
        let f = file_with(12, &values[..200_000]);
        let mut pieces = Vec::new();
        split(
            Piece {
                first: 0,
                len: 200_000,
                offset: 12,
            },
            8,
            &mut pieces,
        );
        assert_eq!(pieces.len(), (200_000 * 8usize).div_ceil(PIECE_BYTES));
        // A second run that repeats the file's first 100 000 values.
        split(
            Piece {
                first: 200_000,
                len: 100_000,
                offset: 12,
            },
            8,
            &mut pieces,
        );
        let seen = std::sync::Mutex::new(Vec::new());
        let got = read_column::<f64, String>(
            &f,
            300_000,
            &pieces,
            |at, e| format!("{at}: {e}"),
            |first, v| {
                seen.lock().unwrap().push((first, v.len()));
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(&got[..200_000], &values[..200_000]);
        assert_eq!(&got[200_000..], &values[..100_000]);
        let mut seen = seen.into_inner().unwrap();
        seen.sort();
        let want: Vec<_> = pieces.iter().map(|p| (p.first, p.len)).collect();
        assert_eq!(seen, want);
    }

    #[test]
    fn short_files_bad_tilings_and_failed_checks_are_errors() {
        let f = file_with(0, &[1.0, 2.0, 3.0]);
        let run = |n, pieces: &[Piece]| {
            read_column::<f64, String>(
                &f,
                n,
                pieces,
                |at, e| format!("{at}: {e:?}"),
                |first, v| match v.iter().position(|x| x.is_nan()) {
                    Some(i) => Err(format!("NaN at {}", first + i)),
                    None => Ok(()),
                },
            )
        };
        let p = |first, len, offset| Piece { first, len, offset };
        assert_eq!(run(3, &[p(0, 3, 0)]).unwrap(), [1.0, 2.0, 3.0]);
        assert!(run(4, &[p(0, 4, 0)]).unwrap_err().contains("UnexpectedEof"));
        assert!(run(3, &[p(0, 2, 0)]).unwrap_err().contains("tile"));
        assert!(run(3, &[p(1, 3, 0)]).unwrap_err().contains("tile"));
        let g = file_with(0, &[1.0, f64::NAN, 3.0, f64::NAN]);
        let e = read_column::<f64, String>(
            &g,
            4,
            &[p(0, 2, 0), p(2, 2, 16)],
            |at, e| format!("{at}: {e}"),
            |first, v| match v.iter().position(|x| x.is_nan()) {
                Some(i) => Err(format!("NaN at {}", first + i)),
                None => Ok(()),
            },
        );
        assert_eq!(e.unwrap_err(), "NaN at 1");
    }
}
