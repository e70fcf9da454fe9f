//! Memory that a series of snapshots reuses.
//!
//! Reading a snapshot fills hundreds of megabytes of memory. Fresh memory is
//! dear: the kernel faults in and zeroes every page on first touch (a fifth
//! of a native HDF5 read of 1e6 particles, by `perf`; on this project's VM
//! first touches cost up to 2 ms per MB), and glibc gives large blocks back
//! to the system on free, so every snapshot of a series used to pay again.
//! Two measures keep the memory of one snapshot for the next:
//! - [`tune`] (called first thing by the binary) makes glibc serve every
//!   block below [`LARGE`] from its heap and keep freed memory there instead
//!   of trimming it: a column of 1e6 particles (8 MB) is reused.
//! - [`PoolAlloc`], the binary's global allocator, serves blocks of
//!   [`LARGE`] and more, which glibc always maps fresh and unmaps on free,
//!   from its own mappings (advised for transparent huge pages, the data of
//!   a new one on a 2 MiB boundary) and keeps the freed ones for the next
//!   allocation of about the same size (zeroed by hand when zeroed memory
//!   is asked for): a column of 1e7 particles (80 MB) is reused. A kept
//!   block is marked `MADV_FREE`, so under memory pressure the kernel may
//!   still take its pages back; at most a quarter of physical memory and 64
//!   blocks are kept, the oldest going first.
//!
//! Pooling the smaller blocks too was tried and rejected: polars allocates
//! blocks of many sizes, which missed the pool and were mapped fresh where
//! glibc would have reused its heap (a whole report 25 % slower).
//! Over-aligned blocks, and everything on systems other than Linux with
//! 4 KiB pages, go to the system allocator. A binary installs it with
//!
//! ```text
//! #[global_allocator]
//! static ALLOC: discdiag_analysis::alloc::PoolAlloc = discdiag_analysis::alloc::PoolAlloc;
//! ```

use std::alloc::{GlobalAlloc, Layout, System};

/// Allocations of at least this many bytes come from the pool: glibc's
/// largest mmap threshold, above which it always maps fresh memory.
pub const LARGE: usize = 32 << 20;

/// Tunes glibc's allocator for the blocks below [`LARGE`]: served from its
/// heap (never a fresh mapping of their own), and up to 1 GiB of freed
/// memory at the top of the heap kept for reuse rather than given back to
/// the system at once. A no-op elsewhere.
pub fn tune() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes glibc's thresholds.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, LARGE as libc::c_int);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 1 << 30);
    }
}

/// The allocator: large blocks from reusable mappings, the rest from
/// [`System`]. See the module documentation.
#[derive(Clone, Copy, Debug, Default)]
pub struct PoolAlloc;

#[cfg(target_os = "linux")]
mod pool {
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// The system page size assumed for the header page (the largest
    /// alignment the pool serves).
    pub const PAGE: usize = 4096;
    /// Transparent huge page size: block data starts on this boundary.
    const HUGE: usize = 2 << 20;
    /// Most blocks kept at once.
    const SLOTS: usize = 64;

    /// One mapping `[base, base + len)`. Its first page is the header, which
    /// holds `len`; the data starts at `base + PAGE`.
    #[derive(Clone, Copy)]
    pub struct Block {
        base: usize,
        len: usize,
    }

    impl Block {
        /// A block that is not mapped, for the pool's bookkeeping tests.
        #[cfg(test)]
        pub fn unmapped(base: usize, len: usize) -> Block {
            Block { base, len }
        }

        /// The block whose data starts at `data`.
        ///
        /// # Safety
        ///
        /// `data` must have come from [`Block::data`] of a live block.
        pub unsafe fn of(data: *mut u8) -> Block {
            let base = data as usize - PAGE;
            // SAFETY: the header page of a live block holds its length.
            let len = unsafe { *(base as *const usize) };
            Block { base, len }
        }

        /// Where the data starts.
        pub fn data(self) -> *mut u8 {
            (self.base + PAGE) as *mut u8
        }

        /// Bytes of data the block can hold.
        pub fn capacity(self) -> usize {
            self.len - PAGE
        }

        /// Maps a new block for `size` bytes of data, or `None` when the
        /// system has no memory for it.
        pub fn map(size: usize) -> Option<Block> {
            let len = mapping_len(size)?;
            let total = len.checked_add(HUGE)?;
            // SAFETY: a fresh private anonymous mapping aliases nothing.
            let start = unsafe {
                libc::mmap(
                    std::ptr::null_mut(),
                    total,
                    libc::PROT_READ | libc::PROT_WRITE,
                    libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                    -1,
                    0,
                )
            };
            if start == libc::MAP_FAILED {
                return None;
            }
            let start = start as usize;
            // Both are page multiples, so `data` <= start + HUGE and the
            // block ends inside the mapping.
            let data = (start + PAGE).div_ceil(HUGE) * HUGE;
            let block = Block {
                base: data - PAGE,
                len,
            };
            // SAFETY: the ranges unmapped lie in the new mapping and outside
            // the block; the header page is the block's own.
            unsafe {
                if block.base > start {
                    libc::munmap(start as *mut libc::c_void, block.base - start);
                }
                let end = block.base + len;
                if start + total > end {
                    libc::munmap(end as *mut libc::c_void, start + total - end);
                }
                // The whole block, header included, so that nothing splits
                // its range into two mappings (VMAs): `mremap` needs the
                // range to lie in one.
                libc::madvise(block.base as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
                block.write_header();
            }
            Some(block)
        }

        /// Whether the block can serve `size` bytes as it is: it holds them
        /// and would not be more than half empty.
        pub fn fits(self, size: usize) -> bool {
            mapping_len(size).is_some_and(|len| len <= self.len && 2 * len >= self.len)
        }

        /// Grows or shrinks the block, in place or by moving its mapping,
        /// keeping its contents, so that it holds `size` bytes; `None` if it
        /// cannot.
        ///
        /// # Safety
        ///
        /// The caller must own the block and use only the returned one after.
        pub unsafe fn resize(self, size: usize) -> Option<Block> {
            let len = mapping_len(size)?;
            // SAFETY: the block is a mapping of its own; the kernel moves it
            // whole, contents included.
            let base = unsafe {
                libc::mremap(
                    self.base as *mut libc::c_void,
                    self.len,
                    len,
                    libc::MREMAP_MAYMOVE,
                )
            };
            if base == libc::MAP_FAILED {
                return None;
            }
            let block = Block {
                base: base as usize,
                len,
            };
            // SAFETY: the new mapping (advised for huge pages like the old
            // one) is the block's own.
            unsafe { block.write_header() };
            Some(block)
        }

        /// # Safety
        ///
        /// The caller must own the block.
        unsafe fn write_header(self) {
            // SAFETY: the header page belongs to the block.
            unsafe { *(self.base as *mut usize) = self.len };
        }

        /// Gives the block back to the system.
        ///
        /// # Safety
        ///
        /// The caller must own the block and not use it after.
        pub unsafe fn unmap(self) {
            // SAFETY: the block is a mapping of its own.
            unsafe { libc::munmap(self.base as *mut libc::c_void, self.len) };
        }
    }

    /// `sysconf(name)` as a count, read once into `cell` (0 until read; a
    /// failed read counts as 0 and is read again next time). The values
    /// read here cannot change while the process runs, so every allocation
    /// and free agrees.
    fn sysconf_once(cell: &AtomicUsize, name: libc::c_int) -> usize {
        match cell.load(Ordering::Relaxed) {
            0 => {
                // SAFETY: sysconf only reads a system value.
                let v = usize::try_from(unsafe { libc::sysconf(name) }).unwrap_or(0);
                cell.store(v, Ordering::Relaxed);
                v
            }
            v => v,
        }
    }

    /// Whether the system's page size is [`PAGE`].
    pub fn pages_fit() -> bool {
        static PAGE_SIZE: AtomicUsize = AtomicUsize::new(0);
        sysconf_once(&PAGE_SIZE, libc::_SC_PAGESIZE) == PAGE
    }

    /// Bytes of mapping (header page included) for `size` bytes of data.
    fn mapping_len(size: usize) -> Option<usize> {
        size.checked_add(2 * PAGE - 1).map(|v| v / PAGE * PAGE)
    }

    /// The kept blocks, each with the count of frees when it was kept (the
    /// oldest go first when the pool is full), and their total length.
    pub struct Kept {
        blocks: [Option<(u64, Block)>; SLOTS],
        bytes: usize,
        frees: u64,
    }

    impl Kept {
        /// An empty pool.
        pub const fn new() -> Kept {
            Kept {
                blocks: [None; SLOTS],
                bytes: 0,
                frees: 0,
            }
        }

        /// Takes the kept block for `size` bytes of data, the smallest that
        /// holds them without wasting more than a quarter.
        pub fn take(&mut self, size: usize) -> Option<Block> {
            let most = size.saturating_add(size / 4);
            let (slot, _) = self
                .blocks
                .iter()
                .enumerate()
                .filter_map(|(i, b)| b.map(|(_, b)| (i, b.capacity())))
                .filter(|&(_, cap)| cap >= size && cap <= most)
                .min_by_key(|&(_, cap)| cap)?;
            let (_, block) = self.blocks[slot].take()?;
            self.bytes -= block.len;
            Some(block)
        }

        /// Keeps `block`, taking out the oldest kept blocks while the pool
        /// is full or would hold more than `limit` bytes (the newest are the
        /// likeliest to be asked for again: the next snapshot of a series
        /// asks for the columns of the last). Gives back what has to be
        /// unmapped: those, or `block` itself when it alone is over `limit`.
        pub fn keep(&mut self, block: Block, limit: usize) -> [Option<Block>; SLOTS + 1] {
            let mut out = [None; SLOTS + 1];
            if block.len > limit {
                out[0] = Some(block);
                return out;
            }
            for slot in &mut out {
                let full = self.blocks.iter().all(Option::is_some);
                if !full && self.bytes + block.len <= limit {
                    break;
                }
                let oldest = (0..SLOTS)
                    .filter_map(|i| self.blocks[i].map(|(t, _)| (t, i)))
                    .min()
                    .map(|(_, i)| i);
                *slot = oldest.and_then(|i| self.blocks[i].take()).map(|(_, b)| b);
                self.bytes -= slot.map_or(0, |b| b.len);
            }
            self.frees += 1;
            if let Some(free) = self.blocks.iter_mut().find(|b| b.is_none()) {
                *free = Some((self.frees, block));
                self.bytes += block.len;
            }
            out
        }
    }

    static KEPT: Mutex<Kept> = Mutex::new(Kept::new());

    /// The most bytes kept: a quarter of physical memory (at least 1).
    fn limit() -> usize {
        static PHYS_PAGES: AtomicUsize = AtomicUsize::new(0);
        (sysconf_once(&PHYS_PAGES, libc::_SC_PHYS_PAGES).saturating_mul(PAGE) / 4).max(1)
    }

    fn kept() -> std::sync::MutexGuard<'static, Kept> {
        KEPT.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// A kept block for `size` bytes of data (see [`Kept::take`]).
    pub fn take(size: usize) -> Option<Block> {
        kept().take(size)
    }

    /// Keeps a freed block for reuse (see [`Kept::keep`]).
    ///
    /// # Safety
    ///
    /// The caller must own the block and not use it after.
    pub unsafe fn give(block: Block) {
        // Marked before it is shared: once kept, another thread may take it
        // and write to it, and a later MADV_FREE could drop those writes.
        // SAFETY: the block's data pages are the caller's to discard.
        unsafe {
            libc::madvise(block.data().cast(), block.capacity(), libc::MADV_FREE);
        }
        let unmap = kept().keep(block, limit());
        for b in unmap.into_iter().flatten() {
            // SAFETY: out of the pool, so no one else has it.
            unsafe { b.unmap() };
        }
    }
}

#[cfg(target_os = "linux")]
impl PoolAlloc {
    /// Whether `layout` is served by the pool: large, at most page-aligned,
    /// on a system of 4 KiB pages (the header page and the trimming of
    /// mappings assume them; kernels of 16 or 64 KiB pages get `System`).
    fn pooled(size: usize, layout: Layout) -> bool {
        size >= LARGE && layout.align() <= pool::PAGE && pool::pages_fit()
    }
}

#[cfg(target_os = "linux")]
// SAFETY: every pooled pointer is the data of a block of its own mapping,
// at least as large as asked and aligned to the page (the most a pooled
// layout asks for); a block is owned by exactly one allocation or by the
// pool's list at any time; everything else is the system allocator's.
unsafe impl GlobalAlloc for PoolAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !Self::pooled(layout.size(), layout) {
            // SAFETY: the caller's layout contract passes through.
            return unsafe { System.alloc(layout) };
        }
        pool::take(layout.size())
            .or_else(|| pool::Block::map(layout.size()))
            .map_or(std::ptr::null_mut(), pool::Block::data)
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if !Self::pooled(layout.size(), layout) {
            // SAFETY: as for alloc.
            return unsafe { System.alloc_zeroed(layout) };
        }
        // A kept block is zeroed by hand: writing memory the process already
        // has costs less than the kernel's faults and zeroing of a fresh
        // mapping (Arrow's readers, for one, read into zeroed buffers).
        if let Some(block) = pool::take(layout.size()) {
            // SAFETY: the block holds at least `size` bytes and is ours.
            unsafe { std::ptr::write_bytes(block.data(), 0, layout.size()) };
            return block.data();
        }
        pool::Block::map(layout.size()).map_or(std::ptr::null_mut(), pool::Block::data)
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if Self::pooled(layout.size(), layout) {
            // SAFETY: a pooled layout's pointer is a block's data, which the
            // caller gives up.
            unsafe { pool::give(pool::Block::of(ptr)) };
        } else {
            // SAFETY: allocated by System with this layout.
            unsafe { System.dealloc(ptr, layout) };
        }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let (old, new) = (
            Self::pooled(layout.size(), layout),
            Self::pooled(new_size, layout),
        );
        match (old, new) {
            // SAFETY: allocated by System with this layout.
            (false, false) => unsafe { System.realloc(ptr, layout, new_size) },
            (true, true) => {
                // SAFETY: a pooled layout's pointer is a block's data.
                let block = unsafe { pool::Block::of(ptr) };
                if block.fits(new_size) {
                    return ptr;
                }
                // SAFETY: the caller gives up `ptr`; only the result is used.
                unsafe { block.resize(new_size) }.map_or(std::ptr::null_mut(), pool::Block::data)
            }
            _ => {
                // SAFETY: the new layout has the old alignment and a
                // non-zero size (realloc's contract); the copy covers bytes
                // both blocks hold; the old one is freed with its layout.
                unsafe {
                    let new_layout = Layout::from_size_align_unchecked(new_size, layout.align());
                    let moved = self.alloc(new_layout);
                    if !moved.is_null() {
                        std::ptr::copy_nonoverlapping(ptr, moved, layout.size().min(new_size));
                        self.dealloc(ptr, layout);
                    }
                    moved
                }
            }
        }
    }
}

#[cfg(not(target_os = "linux"))]
// SAFETY: every call goes to the system allocator unchanged.
unsafe impl GlobalAlloc for PoolAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract passes through.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract passes through.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract passes through.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract passes through.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    const MB: usize = 1 << 20;

    fn layout(size: usize) -> Layout {
        Layout::from_size_align(size, 8).unwrap()
    }

    /// Writes a pattern seeded by `seed` into the first byte of every page
    /// of the `n` bytes at `p`.
    unsafe fn fill(p: *mut u8, n: usize, seed: u8) {
        for i in (0..n).step_by(4096) {
            unsafe { *p.add(i) = seed.wrapping_add((i / 4096) as u8) };
        }
    }

    /// Whether the `n` bytes at `p` hold the pattern of [`fill`].
    unsafe fn holds(p: *const u8, n: usize, seed: u8) -> bool {
        (0..n)
            .step_by(4096)
            .all(|i| unsafe { *p.add(i) } == seed.wrapping_add((i / 4096) as u8))
    }

    /// One test for everything that goes through the process's one pool,
    /// so that no other test takes or evicts its blocks in between.
    #[test]
    fn the_pool_reuses_zeroes_and_resizes_blocks() {
        unsafe {
            // A freed block serves the next allocation of about its size.
            let a = PoolAlloc.alloc(layout(40 * MB));
            assert!(!a.is_null());
            assert_eq!(a as usize % (2 * MB), 0, "data on a huge-page boundary");
            fill(a, 40 * MB, 3);
            assert!(holds(a, 40 * MB, 3));
            PoolAlloc.dealloc(a, layout(40 * MB));
            let b = PoolAlloc.alloc(layout(40 * MB - 1000));
            assert_eq!(b, a);
            fill(b, 40 * MB - 1000, 5);
            assert!(holds(b, 40 * MB - 1000, 5));

            // 2.5 times the size does not fit the kept block; 60 % of a
            // kept 100 MiB block would waste too much of it.
            PoolAlloc.dealloc(b, layout(40 * MB - 1000));
            let big = PoolAlloc.alloc(layout(100 * MB));
            assert_ne!(big, a);
            PoolAlloc.dealloc(big, layout(100 * MB));
            let part = PoolAlloc.alloc(layout(60 * MB));
            assert!(part != a && part != big);
            fill(part, 60 * MB, 7);

            // A zeroed allocation takes the kept block and zeroes it.
            PoolAlloc.dealloc(part, layout(60 * MB));
            let z = PoolAlloc.alloc_zeroed(layout(60 * MB));
            assert_eq!(z, part, "the kept block, zeroed by hand");
            assert!(
                std::slice::from_raw_parts(z, 60 * MB)
                    .iter()
                    .all(|&v| v == 0)
            );
            PoolAlloc.dealloc(z, layout(60 * MB));

            // realloc: from the system allocator into a block, growing it
            // (mremap), shrinking within it, shrinking it to less than half
            // (mremap again), and back out to the system allocator.
            let small = LARGE / 2;
            let p = PoolAlloc.alloc(layout(small));
            assert!(!p.is_null());
            fill(p, small, 11);
            let q = PoolAlloc.realloc(p, layout(small), 110 * MB);
            assert!(!q.is_null());
            assert!(holds(q, small, 11));
            fill(q, 110 * MB, 13);
            let r = PoolAlloc.realloc(q, layout(110 * MB), 330 * MB);
            assert!(!r.is_null());
            assert!(holds(r, 110 * MB, 13));
            let s = PoolAlloc.realloc(r, layout(330 * MB), 220 * MB);
            assert_eq!(s, r);
            let u = PoolAlloc.realloc(s, layout(220 * MB), 55 * MB);
            assert!(holds(u, 55 * MB, 13));
            assert!(pool::Block::of(u).capacity() < 110 * MB);
            let t = PoolAlloc.realloc(u, layout(55 * MB), small);
            assert!(holds(t, small, 13));
            PoolAlloc.dealloc(t, layout(small));

            // A vector of 6e6 f64 grown by doubling, across the threshold.
            let (mut cap, mut len) = (1024usize, 0usize);
            let mut v = PoolAlloc
                .alloc(Layout::array::<f64>(cap).unwrap())
                .cast::<f64>();
            while len < 6_000_000 {
                if len == cap {
                    let old = Layout::array::<f64>(cap).unwrap();
                    v = PoolAlloc.realloc(v.cast(), old, 2 * cap * 8).cast();
                    assert!(!v.is_null());
                    cap *= 2;
                }
                *v.add(len) = len as f64 * 0.5;
                len += 1;
            }
            let values = std::slice::from_raw_parts(v, len);
            assert!(values.iter().enumerate().all(|(i, &x)| x == i as f64 * 0.5));
            PoolAlloc.dealloc(v.cast(), Layout::array::<f64>(cap).unwrap());
        }
    }

    #[test]
    fn a_full_pool_gives_up_its_oldest_blocks() {
        let mb = 1 << 20;
        let block = |k: usize, len: usize| pool::Block::unmapped(k << 32, len);
        let mut kept = pool::Kept::new();
        let none = |out: [Option<pool::Block>; 65]| out.iter().all(Option::is_none);
        // The `k` of a block, and of each block given back.
        let k = |b: pool::Block| b.data() as usize >> 32;
        let ks = |out: [Option<pool::Block>; 65]| -> Vec<usize> {
            out.into_iter().flatten().map(k).collect()
        };
        // 64 slots: the 65th block pushes out the first.
        for k in 0..64 {
            assert!(none(kept.keep(block(k, 2 * mb), 1 << 40)));
        }
        let out = kept.keep(block(64, 2 * mb), 1 << 40);
        assert_eq!(ks(out), [0]);
        // A limit of 8 MiB, full with eight 1 MiB blocks: keeping a 4 MiB
        // one pushes out the four oldest (0..=3).
        let mut kept = pool::Kept::new();
        for k in 0..8 {
            assert!(none(kept.keep(block(k, mb), 8 * mb)));
        }
        let out = kept.keep(block(8, 4 * mb), 8 * mb);
        assert_eq!(ks(out), [0, 1, 2, 3]);
        // What is kept is what is taken: the 4 MiB block for 3.5 MiB, the
        // smallest fitting one (a 1 MiB block) for 1 MiB less a page.
        assert_eq!(kept.take(7 * mb / 2).map(k), Some(8));
        let small = kept.take(mb - 8192).map(k);
        assert!(matches!(small, Some(4..=7)));
        // Over the limit alone: given straight back.
        let out = kept.keep(block(9, 9 * mb), 8 * mb);
        assert_eq!(ks(out), [9]);
        // Taking counts the bytes out: with 4 and 8 taken, the three 1 MiB
        // blocks left (3 MiB) make room for 5 MiB more without eviction.
        let out = kept.keep(block(10, 5 * mb), 8 * mb);
        assert!(none(out));
    }
}
