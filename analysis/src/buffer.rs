//! Column buffers for large reads.
//!
//! A reader that fills hundreds of megabytes of fresh memory spends much of
//! its time in page faults: with 4 KiB pages the kernel faults and zeroes
//! every page separately. [`zeroed`] allocates the column zeroed (calloc:
//! untouched pages, nothing written yet) and, on Linux, asks the kernel to
//! back it with 2 MiB transparent huge pages, which cuts the faults 512-fold
//! (measured in `benches/io.rs`: reads of 1e6 particles about 30 % faster).

/// Columns smaller than this are left to the allocator as they are.
const HUGE_MIN_BYTES: usize = 4 << 20;

/// A vector of `n` zero values, backed by huge pages where the system allows.
pub fn zeroed<T: Copy + Default>(n: usize) -> Vec<T> {
    let v = vec![T::default(); n];
    advise_huge(&v);
    v
}

#[cfg(target_os = "linux")]
fn advise_huge<T>(v: &[T]) {
    let bytes = std::mem::size_of_val(v);
    if bytes < HUGE_MIN_BYTES {
        return;
    }
    const PAGE: usize = 4096;
    let start = v.as_ptr() as usize;
    let aligned = start.div_ceil(PAGE) * PAGE;
    let end = (start + bytes) / PAGE * PAGE;
    if end > aligned {
        // SAFETY: the range lies inside the allocation of `v`, which this
        // function borrows; MADV_HUGEPAGE only changes how the kernel backs
        // the pages, never their contents. A failure (THP disabled) is
        // harmless and ignored.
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
fn advise_huge<T>(_v: &[T]) {}

#[cfg(test)]
mod tests {
    #[test]
    fn zeroed_columns_are_zero_of_the_right_length() {
        for n in [0, 1, 3, 1 << 20] {
            let v = super::zeroed::<f64>(n);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|&x| x == 0.0));
        }
    }
}
