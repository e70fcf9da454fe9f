//! Depositing particles into pixels: each particle's kernel integrated over
//! the area of every pixel it touches, so that no particle is lost however
//! small it is against a pixel, and so that the pixels of a particle whose
//! support lies inside the image add up to its full weight.
//!
//! - Column, particle with `h < SMALL_H` pixels: exact pixel-area
//!   integration, four corner values of the [`CornerTable`] per pixel (the
//!   pixel sums telescope to the table's corners, which are exact).
//! - Column, larger particle: the pixel-centre value of `F` with its
//!   fourth-order correction `(a²/24) ∇²F` (the pixel average of `F` to
//!   `O((a/h)^4)`), renormalised to the particle's full weight.
//! - Slice: the cross-section of `W` at the plane integrated over each
//!   pixel's overlap with the particle's support by Gauss-Legendre (2 x 2
//!   points per pixel for particles of `SLICE_SMALL_H` pixels and more,
//!   6 x 6 per overlap for smaller ones), renormalised to the exact plane
//!   integral of `W`.
//!
//! Work is split over tiles of the image between rayon threads, all
//! writing one image, in an order that makes every pixel's sum the same
//! bits for any number of threads (see [`deposit`]).

use std::sync::atomic::{AtomicUsize, Ordering};

use discdiag_sim::kernel::SUPPORT;
use rayon::prelude::*;

use super::kernel::{Chords, ColumnTable, Coord, CornerTable, plane_integral, point};

/// Particles smaller than this many pixels (in `h`) take the exact
/// corner-table path in column images; larger ones the corrected pixel
/// centre. The corner table is good to about 3e-4 of the particle's peak
/// pixel up to 5 pixels; the corrected centre to 2e-3 at 2 pixels, 6e-4 at
/// 3 and 2e-4 at 5 (against a brute-force integral of W), so the switch is
/// at 4.
pub const SMALL_H: f64 = 4.0;

/// Particles smaller than this many pixels (in `h`) are integrated over
/// each pixel overlap of a slice with 6 x 6 Gauss points, larger ones with
/// 2 x 2 per pixel (good to 2e-3 of the peak pixel from 1.5 pixels on).
pub const SLICE_SMALL_H: f64 = 1.5;

/// Square pixels: `nx` x `ny` of side `dx` from the lower-left corner
/// `(x0, y0)`, row-major with row 0 at `y0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Left edge.
    pub x0: f64,
    /// Bottom edge.
    pub y0: f64,
    /// Pixel side.
    pub dx: f64,
    /// Pixels along x.
    pub nx: usize,
    /// Pixels along y.
    pub ny: usize,
}

impl Grid {
    /// Pixels `lo..=hi` covering `[a - r, a + r]` along an axis starting at
    /// `origin` with `n` pixels, clipped to the image (`None`: no overlap),
    /// and whether the interval lies inside the image.
    fn span(&self, a: f64, r: f64, origin: f64, n: usize) -> Option<(usize, usize, bool)> {
        // The floors of `lo` and `hi` compare with 0 and `n` as they do, and
        // where they are kept (from 0 up) they are the truncations: no call
        // of `floor` (a library call without SSE4.1).
        let lo = (a - r - origin) / self.dx;
        let hi = (a + r - origin) / self.dx;
        let top = n as f64;
        if !(hi >= 0.0 && lo < top) {
            return None;
        }
        let inside = lo >= 0.0 && hi < top;
        Some((lo.max(0.0) as usize, (hi as usize).min(n - 1), inside))
    }
}

/// Projected particles: positions in the image plane `(x, y)`, depth `z`
/// along the line of sight, smoothing length `h`, and `C` weights each
/// (one image per weight).
pub struct Particles<'a, const C: usize> {
    /// Image-plane x.
    pub x: &'a [f64],
    /// Image-plane y.
    pub y: &'a [f64],
    /// Depth.
    pub z: &'a [f64],
    /// Smoothing lengths.
    pub h: &'a [f64],
    /// Weights (mass-like: the image is `Σ_j w_j × kernel`).
    pub w: [&'a [f64]; C],
}

/// What a pixel receives from a particle of weight `w`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kernel {
    /// The column `w F(r/h) / h²`, averaged over the pixel.
    Column,
    /// The cross-section `w W(r, h)` at the plane `z = z0`, averaged over
    /// the pixel.
    Slice(f64),
}

/// One task's buffers of one particle's pixel values.
#[derive(Default)]
struct Scratch {
    corners: [Vec<f64>; 2],
    u: Vec<Coord>,
    v: Vec<Coord>,
    vals: Vec<f64>,
    chords: Chords,
    gx: Vec<(f64, f64)>,
    gy: Vec<(f64, f64)>,
}

/// Pixels `col..col + len` of image row `row`.
#[derive(Clone, Copy)]
struct Run {
    row: usize,
    col: usize,
    len: usize,
}

/// The images (`C` interleaved channels per pixel, `grid.nx * grid.ny * C`
/// values) of `p` under `kernel`, the same bits whatever the number of
/// threads and however rayon schedules them.
///
/// The image is cut into square tiles (their side from the particles'
/// sizes: the smallest that the particles doing all but 1/64 of the work
/// fit into, and at least a 32nd of the image) and each particle belongs
/// to the tile holding the lower left pixel of its support, so that it
/// writes only into that tile and the three above and to the right of it
/// (a block of 2 x 2 tiles). One task per tile deposits its particles, one
/// after the other in their sorted order, straight into the one image; a
/// task starts only once the tasks of its eight neighbours that come
/// before it are done (the order of the parities of a tile's column and
/// row, in which neighbours always differ), and those that come after wait
/// for it, so that two tasks running at once never write the same pixel
/// and every pixel receives its particles' values in one order fixed by
/// the image and the particles alone. The few particles wider than a tile
/// are added at the end, one after the other.
pub fn deposit<const C: usize>(grid: &Grid, p: &Particles<C>, kernel: Kernel) -> Vec<f64> {
    let len = grid.nx * grid.ny * C;
    let mut img = vec![0.0; len];
    let plan = plan(grid, p);
    let image = Image(img.as_mut_ptr());
    let one = |q: &Packed<C>, win: &mut Window<C>, s: &mut Scratch| match kernel {
        Kernel::Column => column(grid, (q.x, q.y, q.h), q.w, win, s),
        Kernel::Slice(z0) => slice(grid, (q.x, q.y, q.z - z0, q.h), q.w, win, s),
    };
    let tiles = plan.tiles;
    let pending: Vec<AtomicUsize> = (0..tiles.count())
        .map(|t| AtomicUsize::new(tiles.before(t).count()))
        .collect();
    let task = |t: usize| {
        let (c0, r0) = tiles.origin(t);
        let (c1, r1) = (
            (c0 + 2 * tiles.side).min(grid.nx),
            (r0 + 2 * tiles.side).min(grid.ny),
        );
        // SAFETY: the window is the tile's block of 2 x 2 tiles, which only
        // the tasks of the tile's eight neighbours also write, and none of
        // those runs now: the earlier ones are done (`pending` reached 0),
        // the later ones wait for this one.
        let mut win = unsafe { Window::new(image, grid.nx, (c0, c1), (r0, r1)) };
        let mut s = Scratch::default();
        for q in &plan.particles[plan.starts[t]..plan.starts[t + 1]] {
            one(q, &mut win, &mut s);
        }
    };
    rayon::scope(|scope| {
        for t in (0..tiles.count()).filter(|&t| pending[t].load(Ordering::Relaxed) == 0) {
            spawn_tile(scope, t, &task, &pending, &tiles);
        }
    });
    // SAFETY: every task is done; this window is the only one.
    let mut win = unsafe { Window::new(image, grid.nx, (0, grid.nx), (0, grid.ny)) };
    let mut s = Scratch::default();
    for q in &plan.particles[plan.starts[tiles.count()]..] {
        one(q, &mut win, &mut s);
    }
    img
}

/// Runs tile `t`'s task, then spawns each later neighbour whose earlier
/// neighbours are now all done (the release and acquire of `pending` order
/// a task's pixels before those of the tasks it lets start).
fn spawn_tile<'s, F: Fn(usize) + Sync>(
    scope: &rayon::Scope<'s>,
    t: usize,
    task: &'s F,
    pending: &'s [AtomicUsize],
    tiles: &'s Tiles,
) {
    scope.spawn(move |scope| {
        task(t);
        for u in tiles.after(t) {
            if pending[u].fetch_sub(1, Ordering::AcqRel) == 1 {
                spawn_tile(scope, u, task, pending, tiles);
            }
        }
    });
}

/// The tiles of [`deposit`]: `nx` x `ny` squares of `side` pixels from the
/// image's lower left corner, numbered row by row.
#[derive(Clone, Copy)]
struct Tiles {
    side: usize,
    nx: usize,
    ny: usize,
}

impl Tiles {
    fn count(&self) -> usize {
        self.nx * self.ny
    }

    /// The lower left pixel (column, row) of tile `t`.
    fn origin(&self, t: usize) -> (usize, usize) {
        ((t % self.nx) * self.side, (t / self.nx) * self.side)
    }

    /// The tiles next to `t` (sides and corners).
    fn neighbours(&self, t: usize) -> impl Iterator<Item = usize> + '_ {
        let (i, j) = ((t % self.nx) as isize, (t / self.nx) as isize);
        (-1..=1)
            .flat_map(move |dj| (-1..=1).map(move |di| (i + di, j + dj)))
            .filter(move |&(a, b)| {
                (a, b) != (i, j) && a >= 0 && b >= 0 && a < self.nx as isize && b < self.ny as isize
            })
            .map(move |(a, b)| b as usize * self.nx + a as usize)
    }

    /// The neighbours of `t` whose tasks come before its own.
    fn before(&self, t: usize) -> impl Iterator<Item = usize> + '_ {
        self.neighbours(t)
            .filter(move |&u| self.colour(u) < self.colour(t))
    }

    /// The neighbours of `t` whose tasks come after its own.
    fn after(&self, t: usize) -> impl Iterator<Item = usize> + '_ {
        self.neighbours(t)
            .filter(move |&u| self.colour(u) > self.colour(t))
    }

    /// The order of a tile's task among its neighbours': the parities of
    /// its column and row, 0 to 3. Neighbours differ in at least one, so
    /// any two neighbours are ordered, and tiles of one colour are never
    /// neighbours, so they run at once.
    fn colour(&self, t: usize) -> usize {
        (t % self.nx) % 2 + 2 * ((t / self.nx) % 2)
    }
}

/// The image's values, shared by the tasks of [`deposit`], each writing
/// through its own [`Window`].
#[derive(Clone, Copy)]
struct Image(*mut f64);

// SAFETY: the tasks write disjoint windows at any one time (see `deposit`).
unsafe impl Send for Image {}
// SAFETY: as above.
unsafe impl Sync for Image {}

/// The part of the image one task may write: pixel columns `c0..c1` of rows
/// `r0..r1`, `C` channels a pixel, rows of `nx` pixels.
struct Window<const C: usize> {
    img: Image,
    nx: usize,
    cols: (usize, usize),
    rows: (usize, usize),
}

impl<const C: usize> Window<C> {
    /// The window of columns `cols` and rows `rows` of the image at `img`,
    /// whose rows are `nx` pixels long.
    ///
    /// # Safety
    /// The window lies inside the image, and while it lives no other
    /// window of the image overlapping it is used.
    unsafe fn new(img: Image, nx: usize, cols: (usize, usize), rows: (usize, usize)) -> Self {
        Window {
            img,
            nx,
            cols,
            rows,
        }
    }

    /// The values of `run`'s pixels. Panics when the run leaves the
    /// window (a bug of the tiling, never of the input).
    #[inline(always)]
    fn run(&mut self, run: Run) -> &mut [f64] {
        assert!(
            run.row >= self.rows.0
                && run.row < self.rows.1
                && run.col >= self.cols.0
                && run.col + run.len <= self.cols.1,
            "a particle's pixels lie outside its tiles"
        );
        // SAFETY: the run lies inside the window (just checked), so inside
        // the image, and no one else uses the window (see `new`).
        unsafe {
            std::slice::from_raw_parts_mut(
                self.img.0.add((run.row * self.nx + run.col) * C),
                run.len * C,
            )
        }
    }
}

/// Cells of the image along each axis by which [`plan`] orders the
/// particles (at most; a cell is at least [`ORDER_CELL`] pixels).
const ORDER_CELLS: usize = 256;

/// The smallest side of a cell of [`plan`], pixels (a power of two).
const ORDER_CELL: usize = 16;

/// The most tiles of [`deposit`] along an axis.
const MAX_TILES: usize = 32;

/// The particles wider than a tile carry at most `1 / GIANT_SHARE` of the
/// work (pixels covered): they are deposited by one thread.
const GIANT_SHARE: u64 = 64;

/// One particle as the deposit reads it.
#[derive(Clone, Copy)]
struct Packed<const C: usize> {
    x: f64,
    y: f64,
    z: f64,
    h: f64,
    w: [f64; C],
}

/// The particles as [`deposit`] takes them: the tiles, and the particles
/// touching the image packed together tile by tile, tile `t`'s at
/// `starts[t]..starts[t + 1]`, then those wider than a tile (from
/// `starts[tiles.count()]`).
struct Plan<const C: usize> {
    tiles: Tiles,
    particles: Vec<Packed<C>>,
    starts: Vec<usize>,
}

/// Marks a particle whose support misses the image.
const OFF: u32 = u32::MAX;

/// [`deposit`]'s tiles and particles. The tile's side is the smallest
/// whole number of order cells (and at least a [`MAX_TILES`]th of the
/// image) that the particles carrying all but [`GIANT_SHARE`] of the work
/// fit into. Within a tile (and among the giants) the particles are in the
/// order of the cell of the image holding the lower left pixel of their
/// support, cells along a Z-order (Morton) curve, so that the particles one
/// after the other touch the same pixels while these are in the cache (at
/// 2048 x 2048 pixels this alone makes a render 1.7 times faster). A
/// stable counting sort, one chunk of the particles per thread, each
/// counting its own and writing them to their slots: the same order for
/// any number of chunks.
fn plan<const C: usize>(grid: &Grid, p: &Particles<C>) -> Plan<C> {
    let n = p.x.len();
    let side = grid.nx.max(grid.ny);
    // A power of two, so that a pixel's cell is a shift.
    let cell = side
        .div_ceil(ORDER_CELLS)
        .max(ORDER_CELL)
        .next_power_of_two();
    let shift = cell.trailing_zeros();
    let chunk = n.div_ceil(rayon::current_num_threads().max(1)).max(1);
    // Each particle's lower left cell and width in cells (`OFF` when it
    // misses the image), and the work (pixels of its box) by width.
    let mut code = vec![OFF; n];
    let hist: Vec<Vec<u64>> = code
        .par_chunks_mut(chunk)
        .enumerate()
        .map(|(t, codes)| {
            let mut hist = vec![0u64; ORDER_CELLS + 1];
            for (k, code) in codes.iter_mut().enumerate() {
                let j = t * chunk + k;
                let (x, y, r) = (p.x[j], p.y[j], 2.0 * p.h[j]);
                if let (Some((i0, i1, _)), Some((j0, j1, _))) = (
                    grid.span(x, r, grid.x0, grid.nx),
                    grid.span(y, r, grid.y0, grid.ny),
                ) {
                    let (w, h) = (i1 - i0 + 1, j1 - j0 + 1);
                    let wide = (w.max(h) + cell - 1) >> shift;
                    hist[wide] += (w * h) as u64;
                    *code = ((i0 >> shift) | (j0 >> shift) << 8 | wide << 16) as u32;
                }
            }
            hist
        })
        .collect();
    let work: Vec<u64> = (0..=ORDER_CELLS)
        .map(|k| hist.iter().map(|h| h[k]).sum())
        .collect();
    let total: u64 = work.iter().sum();
    let least = side.div_ceil(MAX_TILES * cell).max(1);
    let mut wider = total;
    let mut span = 1;
    loop {
        wider -= work[span];
        if span >= ORDER_CELLS || (span >= least && wider * GIANT_SHARE <= total) {
            break;
        }
        span += 1;
    }
    let tiles = Tiles {
        side: span * cell,
        nx: grid.nx.div_ceil(span * cell),
        ny: grid.ny.div_ceil(span * cell),
    };
    // Slots per tile: the Z-order indices of its cells; each cell's slot
    // looked up, not divided out per particle.
    let per_tile = span.next_power_of_two().pow(2);
    let giants = tiles.count() * per_tile;
    let slot_of: Vec<u32> = (0..ORDER_CELLS * ORDER_CELLS)
        .map(|c| {
            let (ci, cj) = (c % ORDER_CELLS, c / ORDER_CELLS);
            let tile = (cj / span).min(tiles.ny - 1) * tiles.nx + (ci / span).min(tiles.nx - 1);
            let z = morton((ci % span) as u32, (cj % span) as u32);
            (tile * per_tile + usize::from(z)) as u32
        })
        .collect();
    let bucket = |code: u32| {
        let at = slot_of[(code & 0xffff) as usize] as usize;
        if (code >> 16) as usize > span {
            giants + at
        } else {
            at
        }
    };
    let buckets = 2 * giants;
    // Each chunk's first slot in each bucket: the buckets in order, and
    // within a bucket the chunks in order, so that the sort is stable.
    let mut next: Vec<Vec<usize>> = code
        .par_chunks(chunk)
        .map(|cs| {
            let mut count = vec![0usize; buckets];
            for &c in cs.iter().filter(|&&c| c != OFF) {
                count[bucket(c)] += 1;
            }
            count
        })
        .collect();
    let mut placed = 0;
    let mut starts = Vec::with_capacity(tiles.count() + 1);
    for b in 0..buckets {
        if b % per_tile == 0 && b <= giants {
            starts.push(placed);
        }
        for count in &mut next {
            let v = count[b];
            count[b] = placed;
            placed += v;
        }
    }
    starts.push(placed);
    let mut out: Vec<Packed<C>> = Vec::with_capacity(placed);
    let slots = Slots(out.spare_capacity_mut().as_mut_ptr());
    code.par_chunks(chunk)
        .zip(next.par_iter_mut())
        .enumerate()
        .for_each(|(t, (cs, next))| {
            for (k, &c) in cs.iter().enumerate().filter(|&(_, &c)| c != OFF) {
                let j = t * chunk + k;
                let slot = &mut next[bucket(c)];
                let q = Packed {
                    x: p.x[j],
                    y: p.y[j],
                    z: p.z[j],
                    h: p.h[j],
                    w: std::array::from_fn(|c| p.w[c][j]),
                };
                // SAFETY: the slots of the chunks' buckets are disjoint
                // ranges below `placed` (the prefix sums above), each slot
                // taken once.
                unsafe { slots.write(*slot, q) };
                *slot += 1;
            }
        });
    // SAFETY: the counts add up to `placed`, so every slot below it was
    // written.
    unsafe { out.set_len(placed) };
    Plan {
        tiles,
        particles: out,
        starts,
    }
}

/// The uninitialised slots of [`plan`]'s output, written from several
/// threads at disjoint indices.
struct Slots<T>(*mut std::mem::MaybeUninit<T>);

// SAFETY: the threads write disjoint slots (see `plan`).
unsafe impl<T: Send> Sync for Slots<T> {}

impl<T> Slots<T> {
    /// Writes `v` into slot `i`.
    ///
    /// # Safety
    /// `i` is inside the allocation and no other thread writes it.
    unsafe fn write(&self, i: usize, v: T) {
        // SAFETY: as the caller promises.
        unsafe { (*self.0.add(i)).write(v) };
    }
}

/// The Z-order index of cell `(i, j)`, both below 256: the bits of `i` and
/// `j` interleaved.
fn morton(i: u32, j: u32) -> u16 {
    let spread = |v: u32| {
        let v = (v | (v << 4)) & 0x0f0f;
        let v = (v | (v << 2)) & 0x3333;
        (v | (v << 1)) & 0x5555
    };
    (spread(i) | (spread(j) << 1)) as u16
}

/// Adds `amp[c] × v` to the pixels of `runs` in `win`, the runs' values
/// `v` one after the other in `vals`. One channel four pixels at a time
/// with AVX2 where the processor has it.
fn add_runs<const C: usize>(
    win: &mut Window<C>,
    runs: impl IntoIterator<Item = Run>,
    vals: &[f64],
    amp: [f64; C],
) {
    #[cfg(target_arch = "x86_64")]
    if C == 1
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        // SAFETY: the processor has the features the function is compiled
        // for (checked just above).
        return unsafe { add_runs_avx2(win, runs, vals, amp[0]) };
    }
    let mut k = 0;
    for run in runs {
        let px = win.run(run);
        for (dst, v) in px.chunks_exact_mut(C).zip(&vals[k..k + run.len]) {
            for c in 0..C {
                dst[c] += amp[c] * v;
            }
        }
        k += run.len;
    }
}

/// [`add_runs`] of one channel, four pixels at a time (fused), each run's
/// last one to three pixels by masked loads and stores.
///
/// # Safety
/// The processor must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn add_runs_avx2<const C: usize>(
    win: &mut Window<C>,
    runs: impl IntoIterator<Item = Run>,
    vals: &[f64],
    amp: f64,
) {
    use std::arch::x86_64::*;
    let vamp = _mm256_set1_pd(amp);
    let lanes = _mm256_set_epi64x(3, 2, 1, 0);
    let mut k = 0;
    for run in runs {
        let len = run.len;
        let (dst, src) = (win.run(run), &vals[k..k + len]);
        let (d, v) = (dst.as_mut_ptr(), src.as_ptr());
        let mut i = 0;
        while i + 4 <= len {
            // SAFETY: i + 4 <= len, the length of both slices (one channel).
            unsafe {
                let sum =
                    _mm256_fmadd_pd(vamp, _mm256_loadu_pd(v.add(i)), _mm256_loadu_pd(d.add(i)));
                _mm256_storeu_pd(d.add(i), sum);
            }
            i += 4;
        }
        if i < len {
            let mask = _mm256_cmpgt_epi64(_mm256_set1_epi64x((len - i) as i64), lanes);
            // SAFETY: the mask selects the lanes below len - i, inside both
            // slices; the others are neither read nor written.
            unsafe {
                let sum = _mm256_fmadd_pd(
                    vamp,
                    _mm256_maskload_pd(v.add(i), mask),
                    _mm256_maskload_pd(d.add(i), mask),
                );
                _mm256_maskstore_pd(d.add(i), mask, sum);
            }
        }
        k += len;
    }
}

/// One particle's column: `w ∫∫_pixel F / (h² dx²)` in each pixel.
fn column<const C: usize>(
    grid: &Grid,
    (x, y, h): (f64, f64, f64),
    w: [f64; C],
    win: &mut Window<C>,
    s: &mut Scratch,
) {
    let r = 2.0 * h;
    let (Some((i0, i1, in_x)), Some((j0, j1, in_y))) = (
        grid.span(x, r, grid.x0, grid.nx),
        grid.span(y, r, grid.y0, grid.ny),
    ) else {
        return;
    };
    if h < SMALL_H * grid.dx {
        column_small(grid, (x, y, h), (i0, i1, j0, j1), w, win, s);
    } else {
        column_large(grid, (x, y, h), (i0, i1, j0, j1), in_x && in_y, w, win, s);
    }
}

/// The column of a particle smaller than [`SMALL_H`] pixels: the fraction
/// of its mass in each pixel `i0..=i1`, `j0..=j1` from the four corner
/// values of the [`CornerTable`] (the pixel sums telescope to the table's
/// corners, so a particle inside the image deposits its whole weight). A
/// fraction that rounding leaves below 0 (by 1e-17 of the mass: the table's
/// mixed differences are not negative) is 0, so that no pixel of a column
/// density is below 0.
fn column_small<const C: usize>(
    grid: &Grid,
    (x, y, h): (f64, f64, f64),
    (i0, i1, j0, j1): (usize, usize, usize, usize),
    w: [f64; C],
    win: &mut Window<C>,
    s: &mut Scratch,
) {
    let dx = grid.dx;
    let coord = |edge: f64, k: usize, at: f64| CornerTable::coord((edge + k as f64 * dx - at) / h);
    s.u.clear();
    s.u.extend((i0..=i1 + 1).map(|c| coord(grid.x0, c, x)));
    s.v.clear();
    s.v.extend((j0..=j1 + 1).map(|k| coord(grid.y0, k, y)));
    CornerTable::get().pixels(&s.u, &s.v, &mut s.corners, &mut s.vals);
    let amp: [f64; C] = std::array::from_fn(|c| w[c] / (dx * dx));
    let runs = (j0..=j1).map(|row| Run {
        row,
        col: i0,
        len: i1 - i0 + 1,
    });
    add_runs(win, runs, &s.vals, amp);
}

/// The column of a particle of [`SMALL_H`] pixels or more: the pixel-centre
/// value of `F` with its fourth-order correction `(a²/24) ∇²F` (the pixel
/// average of `F` to `O((a/h)^4)`), renormalised to the particle's full
/// weight when its support lies inside the image (`inside`). Only the
/// pixels of each row whose centre may lie inside the support are
/// evaluated (the others hold exactly zero).
fn column_large<const C: usize>(
    grid: &Grid,
    (x, y, h): (f64, f64, f64),
    (i0, i1, j0, j1): (usize, usize, usize, usize),
    inside: bool,
    w: [f64; C],
    win: &mut Window<C>,
    s: &mut Scratch,
) {
    let dx = grid.dx;
    let a = dx / h;
    let col = ColumnTable::get().at(a * a / 24.0);
    // Pixel centre i at u = u0 + i a, row centre j at v = v0 + (j - j0) a
    // (units of h).
    let u0 = (grid.x0 + 0.5 * dx - x) / h;
    let v0 = (grid.y0 + (j0 as f64 + 0.5) * dx - y) / h;
    let across = Across {
        u0,
        v0,
        a,
        inv_a: h / dx,
        first: i0 as i32,
        last: i1 as i32,
    };
    chords(&across, j1 - j0 + 1, &mut s.chords);
    let sum = col.rows(&s.chords, u0, a, &mut s.vals);
    // Pixel values times the pixel area (a² in units of h²) add up to the
    // particle's unit mass when its support is inside the image.
    let norm = if inside && sum > 0.0 {
        1.0 / (sum * a * a)
    } else {
        1.0
    };
    let amp: [f64; C] = std::array::from_fn(|c| w[c] * norm / (h * h));
    let ch = &s.chords;
    let runs = (0..ch.rows).map(|r| Run {
        row: j0 + r,
        col: ch.lo[r] as usize,
        len: ch.n[r] as usize,
    });
    add_runs(win, runs, &s.vals, amp);
}

/// One particle's pixel centres in units of its `h` as [`chords`] reads
/// them: column `i`'s at `u0 + i a`, row `r`'s (counted from the particle's
/// first row) at `v0 + r a`, `inv_a = 1 / a`, and the particle's columns
/// `first..=last` in the image.
struct Across {
    u0: f64,
    v0: f64,
    a: f64,
    inv_a: f64,
    first: i32,
    last: i32,
}

/// The pixels of each of `rows` rows whose centres may lie inside the
/// particle's support, into `out`: in row `r` (at `v`), the centres with
/// `|u| < c = √(4 - v²)` are pixels `floor(x) + 1` to `ceil(y) - 1` for
/// `x = (-c - u0)/a`, `y = (c - u0)/a`; the row takes `trunc(x)` to
/// `trunc(y) + 1` within `first..=last` (from column 0 on, where the
/// truncations are floors: one pixel more on each side, against rounding;
/// `F` is zero beyond the support). A row outside the support or the image
/// gets no pixels (and `lo = first`). Eight rows at a time with AVX-512
/// where the processor has it (the same values).
fn chords(g: &Across, rows: usize, out: &mut Chords) {
    let room = rows.next_multiple_of(8);
    if out.v2.len() < room {
        out.v2.resize(room, 0.0);
        out.lo.resize(room, 0);
        out.n.resize(room, 0);
    }
    out.rows = rows;
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
        && std::arch::is_x86_feature_detected!("avx2")
    {
        // SAFETY: the processor has the features the function is compiled
        // for (checked just above), and `out` has room for whole groups of
        // eight rows.
        return unsafe { chords_avx512(g, out) };
    }
    chords_scalar(g, out);
}

/// [`chords`], one row at a time.
fn chords_scalar(g: &Across, out: &mut Chords) {
    for r in 0..out.rows {
        let v = g.v0 + r as f64 * g.a;
        let v2 = v * v;
        let (mut lo, mut n) = (g.first, 0);
        if v2 < SUPPORT * SUPPORT {
            let c = (SUPPORT * SUPPORT - v2).sqrt();
            let l = (((-c - g.u0) * g.inv_a) as i64).max(i64::from(g.first));
            let h = (((c - g.u0) * g.inv_a) as i64 + 1).min(i64::from(g.last));
            if l <= h {
                (lo, n) = (l as i32, (h - l + 1) as i32);
            }
        }
        out.v2[r] = v2;
        out.lo[r] = lo;
        out.n[r] = n;
    }
}

/// [`chords`] eight rows at a time: the same operations in `f64` lanes, the
/// ends clamped to `first..=last` (one pixel beyond, so that an empty row
/// stays empty) before their conversion to integers, which then needs no
/// saturation: the same integers as the saturating conversions of
/// [`chords_scalar`].
///
/// # Safety
/// The processor must support AVX-512F, AVX-512VL and AVX2, and `out` must
/// have room for `out.rows` rounded up to eight.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2")]
unsafe fn chords_avx512(g: &Across, out: &mut Chords) {
    use std::arch::x86_64::*;
    let iota = _mm512_set_pd(7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.0);
    let (a, v0, u0, inv_a) = (
        _mm512_set1_pd(g.a),
        _mm512_set1_pd(g.v0),
        _mm512_set1_pd(g.u0),
        _mm512_set1_pd(g.inv_a),
    );
    let support = _mm512_set1_pd(SUPPORT * SUPPORT);
    let sign = _mm512_castpd_si512(_mm512_set1_pd(-0.0));
    let (first, last) = (f64::from(g.first), f64::from(g.last));
    let (lo_min, lo_max) = (_mm512_set1_pd(first), _mm512_set1_pd(last + 2.0));
    let (hi_min, hi_max) = (_mm512_set1_pd(first - 2.0), _mm512_set1_pd(last));
    let (first_i, last_i) = (_mm256_set1_epi32(g.first), _mm256_set1_epi32(g.last));
    let one = _mm256_set1_epi32(1);
    let zero = _mm256_setzero_si256();
    for r in (0..out.rows).step_by(8) {
        let v = _mm512_add_pd(
            v0,
            _mm512_mul_pd(_mm512_add_pd(_mm512_set1_pd(r as f64), iota), a),
        );
        let v2 = _mm512_mul_pd(v, v);
        let inside = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(v2, support);
        let c = _mm512_sqrt_pd(_mm512_sub_pd(support, v2));
        let neg = _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(c), sign));
        // Where c is NaN (outside the support) max takes the bound.
        let l = _mm512_mul_pd(_mm512_sub_pd(neg, u0), inv_a);
        let h = _mm512_mul_pd(_mm512_sub_pd(c, u0), inv_a);
        let l = _mm512_min_pd(_mm512_max_pd(l, lo_min), lo_max);
        let h = _mm512_min_pd(_mm512_max_pd(h, hi_min), hi_max);
        let l = _mm256_max_epi32(_mm512_cvttpd_epi32(l), first_i);
        let h = _mm256_min_epi32(_mm256_add_epi32(_mm512_cvttpd_epi32(h), one), last_i);
        let n = _mm256_maskz_mov_epi32(inside, _mm256_add_epi32(_mm256_sub_epi32(h, l), one));
        let some = _mm256_cmpgt_epi32(n, zero);
        let n = _mm256_and_si256(n, some);
        let lo = _mm256_blendv_epi8(first_i, l, some);
        // SAFETY: `out` has room for the eight rows from `r` (see above).
        unsafe {
            _mm512_storeu_pd(out.v2.as_mut_ptr().add(r), v2);
            _mm256_storeu_si256(out.lo.as_mut_ptr().add(r).cast(), lo);
            _mm256_storeu_si256(out.n.as_mut_ptr().add(r).cast(), n);
        }
    }
}

/// Gauss-Legendre nodes and weights on `[-1, 1]`.
const GAUSS_2: [(f64, f64); 2] = [
    (-0.577_350_269_189_625_8, 1.0),
    (0.577_350_269_189_625_8, 1.0),
];
const GAUSS_6: [(f64, f64); 6] = [
    (-0.932_469_514_203_152, 0.171_324_492_379_170_3),
    (-0.661_209_386_466_264_5, 0.360_761_573_048_138_6),
    (-0.238_619_186_083_196_9, 0.467_913_934_572_691),
    (0.238_619_186_083_196_9, 0.467_913_934_572_691),
    (0.661_209_386_466_264_5, 0.360_761_573_048_138_6),
    (0.932_469_514_203_152, 0.171_324_492_379_170_3),
];

/// Gauss nodes (squared offsets from the particle, units of `h`) and
/// weights (lengths in units of `h`) over the overlap of each pixel
/// `lo..=hi` with `[a - b, a + b]`, `n` per pixel, into `out`.
#[allow(clippy::too_many_arguments)]
fn gauss_axis(
    origin: f64,
    dx: f64,
    (lo, hi): (usize, usize),
    a: f64,
    b: f64,
    h: f64,
    rule: &[(f64, f64)],
    out: &mut Vec<(f64, f64)>,
) {
    out.clear();
    for c in lo..=hi {
        let e0 = (origin + c as f64 * dx).max(a - b);
        let e1 = (origin + (c + 1) as f64 * dx).min(a + b);
        let (mid, half) = (0.5 * (e0 + e1), 0.5 * (e1 - e0).max(0.0));
        for &(t, wt) in rule {
            let u = (mid + half * t - a) / h;
            out.push((u * u, wt * half / h));
        }
    }
}

/// One particle's slice at depth offset `dz` from the plane: `w ∫∫_pixel
/// W / dx²` in each pixel.
fn slice<const C: usize>(
    grid: &Grid,
    (x, y, dz, h): (f64, f64, f64, f64),
    w: [f64; C],
    win: &mut Window<C>,
    s: &mut Scratch,
) {
    let wz = dz / h;
    if wz.abs() >= 2.0 {
        return;
    }
    let b = (4.0 - wz * wz).sqrt() * h;
    let (Some((i0, i1, in_x)), Some((j0, j1, in_y))) = (
        grid.span(x, b, grid.x0, grid.nx),
        grid.span(y, b, grid.y0, grid.ny),
    ) else {
        return;
    };
    let rule: &[(f64, f64)] = if h < SLICE_SMALL_H * grid.dx {
        &GAUSS_6
    } else {
        &GAUSS_2
    };
    let n = rule.len();
    let dx = grid.dx;
    gauss_axis(grid.x0, dx, (i0, i1), x, b, h, rule, &mut s.gx);
    gauss_axis(grid.y0, dx, (j0, j1), y, b, h, rule, &mut s.gy);
    let (cols, rows) = (i1 - i0 + 1, j1 - j0 + 1);
    let w2 = wz * wz;
    s.vals.clear();
    let mut sum = 0.0;
    for gy in s.gy.chunks_exact(n) {
        for gx in s.gx.chunks_exact(n) {
            let mut v = 0.0;
            for &(v2, wy) in gy {
                for &(u2, wx) in gx {
                    v += wx * wy * point(u2 + v2 + w2);
                }
            }
            s.vals.push(v);
            sum += v;
        }
    }
    // The pixel integrals (units of h²) add up to the plane integral P(w)
    // (units of 1/h, times h³ for the kernel's 1/h³) when the support is
    // inside the image.
    let norm = if in_x && in_y && sum > 0.0 {
        plane_integral(wz) / sum
    } else {
        1.0
    };
    let amp: [f64; C] = std::array::from_fn(|c| w[c] * norm / (h * dx * dx));
    let runs = (j0..j0 + rows).map(|row| Run {
        row,
        col: i0,
        len: cols,
    });
    add_runs(win, runs, &s.vals[..cols * rows], amp);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Centre;
    use crate::render::{self, Mode, Params};
    use discdiag_sim::rng::Rng;

    /// `f` run in a pool of each of `threads` threads.
    fn in_pools<T: Send>(threads: &[usize], f: impl Fn() -> T + Sync) -> Vec<T> {
        threads
            .iter()
            .map(|&k| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(k)
                    .build()
                    .expect("a thread pool")
                    .install(&f)
            })
            .collect()
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn images_are_the_same_bits_in_pools_of_any_size() {
        let snap = crate::synthetic::disc(30_000, 7, 0.0).expect("a synthetic disc");
        let column = |quantity: &str| Params {
            quantity: quantity.into(),
            pixels: 192,
            centre: Centre::Point([0.0; 3]),
            ..Params::default()
        };
        let slice = Params {
            mode: Mode::Slice {
                z: 0.0,
                normalised: false,
            },
            ..column("rho")
        };
        for params in [column("rho"), column("vz"), slice] {
            let images = in_pools(&[1, 2, 3], || {
                bits(&render::render(&snap, &params).expect("an image").values)
            });
            assert!(images[0].iter().any(|&b| f64::from_bits(b) > 0.0));
            assert_eq!(images[0], images[1], "{:?}, 1 and 2 threads", params.mode);
            assert_eq!(images[0], images[2], "{:?}, 1 and 3 threads", params.mode);
        }
    }

    #[test]
    fn the_chords_hold_every_pixel_centre_inside_the_support() {
        // Random particles of 4 to 60 pixels, some across the image's
        // edges: every pixel centre of the particle's columns with s = u² +
        // v² < 4 (formed in f64 from the pixel's own position) lies in its
        // row's chord, the chord is at most one pixel wider each side than
        // those centres, and every vector path gives the same chords as
        // the plain one.
        let mut rng = Rng::new(5);
        for _ in 0..2000 {
            let (nx, dx) = (300usize, 0.01);
            let h = dx * (4.0 + 56.0 * rng.uniform());
            let (x, y) = (-0.5 + 4.0 * rng.uniform(), -0.5 + 4.0 * rng.uniform());
            let grid = Grid {
                x0: 0.0,
                y0: 0.0,
                dx,
                nx,
                ny: nx,
            };
            let (Some((i0, i1, _)), Some((j0, j1, _))) = (
                grid.span(x, 2.0 * h, 0.0, nx),
                grid.span(y, 2.0 * h, 0.0, nx),
            ) else {
                continue;
            };
            let g = Across {
                u0: (0.5 * dx - x) / h,
                v0: ((j0 as f64 + 0.5) * dx - y) / h,
                a: dx / h,
                inv_a: h / dx,
                first: i0 as i32,
                last: i1 as i32,
            };
            let rows = j1 - j0 + 1;
            let mut plain = Chords::default();
            plain.v2.resize(rows, 0.0);
            plain.lo.resize(rows, 0);
            plain.n.resize(rows, 0);
            plain.rows = rows;
            chords_scalar(&g, &mut plain);
            let mut fast = Chords::default();
            chords(&g, rows, &mut fast);
            assert_eq!(fast.v2[..rows], plain.v2[..]);
            assert_eq!(fast.lo[..rows], plain.lo[..]);
            assert_eq!(fast.n[..rows], plain.n[..]);
            for r in 0..rows {
                let v = ((j0 + r) as f64 + 0.5) * dx - y;
                let inside: Vec<i32> = (i0..=i1)
                    .filter(|&i| {
                        let u = (i as f64 + 0.5) * dx - x;
                        (u * u + v * v) / (h * h) < 4.0
                    })
                    .map(|i| i as i32)
                    .collect();
                let (lo, n) = (plain.lo[r], plain.n[r]);
                if let (Some(&a), Some(&b)) = (inside.first(), inside.last()) {
                    assert!(
                        lo <= a && b < lo + n,
                        "row {r}: {a}..={b} outside {lo} + {n}"
                    );
                    assert!(a - lo <= 1 && lo + n - 1 - b <= 1, "row {r}: too wide");
                } else {
                    assert!(n <= 2, "row {r}: {n} pixels and no centre inside");
                }
            }
        }
    }

    #[test]
    fn particles_wider_than_a_tile_keep_their_mass_and_the_bits() {
        // 40000 particles of 0.3 to 3 pixels and six of 18 (1.2 % of the
        // pixels covered; wider than the tiles of 16 pixels), all inside
        // a 256 x 256 image: each deposits its whole weight (the corner
        // table's telescoping sums and the large particles'
        // renormalisation), so the image holds their total to rounding.
        let grid = Grid {
            x0: 0.0,
            y0: 0.0,
            dx: 1.0,
            nx: 256,
            ny: 256,
        };
        let mut rng = Rng::new(11);
        let n = 40_006;
        let mut p: [Vec<f64>; 5] = Default::default();
        for k in 0..n {
            let h = if k % 8000 == 0 {
                18.0
            } else {
                0.3 + 2.7 * rng.uniform()
            };
            let at = |u: f64| 2.0 * h + (256.0 - 4.0 * h) * u;
            p[0].push(at(rng.uniform()));
            p[1].push(at(rng.uniform()));
            p[2].push(0.0);
            p[3].push(h);
            p[4].push(0.5 + rng.uniform());
        }
        let parts = Particles {
            x: &p[0],
            y: &p[1],
            z: &p[2],
            h: &p[3],
            w: [&p[4]],
        };
        let plan = plan(&grid, &parts);
        assert_eq!(plan.tiles.side, 16);
        assert_eq!(plan.particles.len() - plan.starts[plan.tiles.count()], 6);
        let images = in_pools(&[1, 2, 3], || deposit(&grid, &parts, Kernel::Column));
        let mass: f64 = p[4].iter().sum();
        let held: f64 = images[0].iter().sum();
        assert!((held / mass - 1.0).abs() < 1e-12, "{held} against {mass}");
        assert_eq!(bits(&images[0]), bits(&images[1]));
        assert_eq!(bits(&images[0]), bits(&images[2]));
    }
}
