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
//! Work is split over particles between rayon threads, each filling its own
//! image from batches of neighbouring particles dealt round to it; the
//! images are summed at the end.

use discdiag_sim::kernel::SUPPORT;
use rayon::prelude::*;

use super::kernel::{ColumnTable, Coord, CornerTable, plane_integral, point};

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
        let lo = ((a - r - origin) / self.dx).floor();
        let hi = ((a + r - origin) / self.dx).floor();
        if !(hi >= 0.0 && lo < n as f64) {
            return None;
        }
        let inside = lo >= 0.0 && hi < n as f64;
        Some((
            lo.max(0.0) as usize,
            hi.min(n as f64 - 1.0) as usize,
            inside,
        ))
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

/// Per-thread buffers of one particle's pixel values.
#[derive(Default)]
struct Scratch {
    a: Vec<f64>,
    b: Vec<f64>,
    u: Vec<Coord>,
    vals: Vec<f64>,
    runs: Vec<(usize, usize)>,
    rows: Vec<(f64, f64, usize)>,
    gx: Vec<(f64, f64)>,
    gy: Vec<(f64, f64)>,
}

/// Particles in one batch of [`deposit`]: small enough that the threads'
/// shares of the image cost about the same, large enough that a batch
/// keeps the pixels it touches in the cache.
const BATCH: usize = 1024;

/// The images (`C` interleaved channels per pixel, `grid.nx * grid.ny * C`
/// values) of `p` under `kernel`.
///
/// The particles, sorted by position, are cut into batches dealt round
/// to the threads (thread `t` of `T` takes batches `t`, `t + T`, ...), so
/// that every thread gets particles from all over the image; each fills its
/// own image (no atomics), and the images are summed in thread order, so
/// that the result is the same from run to run.
pub fn deposit<const C: usize>(grid: &Grid, p: &Particles<C>, kernel: Kernel) -> Vec<f64> {
    let n = p.x.len();
    let len = grid.nx * grid.ny * C;
    let sorted = sorted(grid, p);
    let batches = n.div_ceil(BATCH);
    let threads = rayon::current_num_threads().clamp(1, batches.max(1));
    let mut images: Vec<Vec<f64>> = (0..threads)
        .into_par_iter()
        .map(|t| {
            let mut img = vec![0.0; len];
            let mut s = Scratch::default();
            for b in (t..batches).step_by(threads) {
                for q in &sorted[b * BATCH..((b + 1) * BATCH).min(n)] {
                    match kernel {
                        Kernel::Column => column(grid, (q.x, q.y, q.h), q.w, &mut img, &mut s),
                        Kernel::Slice(z0) => {
                            slice(grid, (q.x, q.y, q.z - z0, q.h), q.w, &mut img, &mut s)
                        }
                    }
                }
            }
            img
        })
        .collect();
    let Some(mut sum) = images.pop() else {
        return vec![0.0; len];
    };
    for img in &images {
        sum.par_chunks_mut(1 << 14)
            .zip(img.par_chunks(1 << 14))
            .for_each(|(a, b)| a.iter_mut().zip(b).for_each(|(a, b)| *a += b));
    }
    sum
}

/// Cells of the image along each axis by which [`sorted`] orders the
/// particles (at most; a cell is at least [`ORDER_CELL`] pixels).
const ORDER_CELLS: usize = 256;

/// The smallest side of a cell of [`sorted`], pixels.
const ORDER_CELL: usize = 16;

/// One particle as the deposit reads it.
#[derive(Clone, Copy)]
struct Packed<const C: usize> {
    x: f64,
    y: f64,
    z: f64,
    h: f64,
    w: [f64; C],
}

/// The particles in the order they are deposited, packed together: by the
/// cell of the image holding their centre, cells along a Z-order (Morton)
/// curve, so that the particles one after the other touch the same pixels
/// while these are in the cache (at 2048 x 2048 pixels this alone makes a
/// render 1.7 times faster). A stable counting sort, one chunk of the
/// particles per thread, each counting its own and writing them to their
/// slots.
fn sorted<const C: usize>(grid: &Grid, p: &Particles<C>) -> Vec<Packed<C>> {
    let side = grid.nx.max(grid.ny);
    let cell = side.div_ceil(ORDER_CELLS).max(ORDER_CELL) as f64 * grid.dx;
    let top = (ORDER_CELLS - 1) as f64;
    // Centres off the image go to its border cells (NaN to cell 0).
    let at = |v: f64, origin: f64| ((v - origin) / cell).clamp(0.0, top) as u32;
    let key: Vec<u16> =
        p.x.par_iter()
            .zip(p.y)
            .map(|(&x, &y)| morton(at(x, grid.x0), at(y, grid.y0)))
            .collect();
    let n = key.len();
    let cells = ORDER_CELLS * ORDER_CELLS;
    let chunk = n.div_ceil(rayon::current_num_threads().max(1)).max(1);
    // Each chunk's first slot in each cell: the cells in order, and within
    // a cell the chunks in order, so that the sort is stable.
    let mut next: Vec<Vec<usize>> = key
        .par_chunks(chunk)
        .map(|ks| {
            let mut count = vec![0usize; cells];
            for &k in ks {
                count[usize::from(k)] += 1;
            }
            count
        })
        .collect();
    let mut total = 0;
    for c in 0..cells {
        for count in &mut next {
            let v = count[c];
            count[c] = total;
            total += v;
        }
    }
    let mut out: Vec<Packed<C>> = Vec::with_capacity(n);
    let slots = Slots(out.spare_capacity_mut().as_mut_ptr());
    key.par_chunks(chunk)
        .zip(next.par_iter_mut())
        .enumerate()
        .for_each(|(t, (ks, next))| {
            for (k, &key) in ks.iter().enumerate() {
                let j = t * chunk + k;
                let slot = &mut next[usize::from(key)];
                let q = Packed {
                    x: p.x[j],
                    y: p.y[j],
                    z: p.z[j],
                    h: p.h[j],
                    w: std::array::from_fn(|c| p.w[c][j]),
                };
                // SAFETY: the slots of the chunks' cells are disjoint ranges
                // below n (the prefix sums above), each slot taken once.
                unsafe { slots.write(*slot, q) };
                *slot += 1;
            }
        });
    // SAFETY: the counts add up to n, so every slot below n was written.
    unsafe { out.set_len(n) };
    out
}

/// The uninitialised slots of [`sorted`]'s output, written from several
/// threads at disjoint indices.
struct Slots<T>(*mut std::mem::MaybeUninit<T>);

// SAFETY: the threads write disjoint slots (see `sorted`).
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

/// Adds `amp[c] × vals` over pixels `i0..i0 + cols`, `j0..` to `img`.
fn add<const C: usize>(
    grid: &Grid,
    img: &mut [f64],
    (i0, j0, cols): (usize, usize, usize),
    vals: &[f64],
    amp: [f64; C],
) {
    for (r, row) in vals.chunks_exact(cols).enumerate() {
        let start = ((j0 + r) * grid.nx + i0) * C;
        let px = &mut img[start..start + cols * C];
        for (dst, v) in px.chunks_exact_mut(C).zip(row) {
            for c in 0..C {
                dst[c] += amp[c] * v;
            }
        }
    }
}

/// Adds `amp[c] × v` to the runs of pixels `start..start + len` of `img`
/// (pixel indices, `C` channels each), the runs' values `v` one after the
/// other in `vals`. One channel four pixels at a time with AVX2 where the
/// processor has it.
fn add_runs<const C: usize>(img: &mut [f64], runs: &[(usize, usize)], vals: &[f64], amp: [f64; C]) {
    #[cfg(target_arch = "x86_64")]
    if C == 1
        && std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        // SAFETY: the processor has the features the function is compiled
        // for (checked just above).
        return unsafe { add_runs_avx2(img, runs, vals, amp[0]) };
    }
    let mut k = 0;
    for &(start, len) in runs {
        let px = &mut img[start * C..(start + len) * C];
        for (dst, v) in px.chunks_exact_mut(C).zip(&vals[k..k + len]) {
            for c in 0..C {
                dst[c] += amp[c] * v;
            }
        }
        k += len;
    }
}

/// [`add_runs`] of one channel, four pixels at a time (fused), each run's
/// last one to three pixels by masked loads and stores.
///
/// # Safety
/// The processor must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn add_runs_avx2(img: &mut [f64], runs: &[(usize, usize)], vals: &[f64], amp: f64) {
    use std::arch::x86_64::*;
    let vamp = _mm256_set1_pd(amp);
    let lanes = _mm256_set_epi64x(3, 2, 1, 0);
    let mut k = 0;
    for &(start, len) in runs {
        let (dst, src) = (&mut img[start..start + len], &vals[k..k + len]);
        let (d, v) = (dst.as_mut_ptr(), src.as_ptr());
        let mut i = 0;
        while i + 4 <= len {
            // SAFETY: i + 4 <= len, the length of both slices.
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
    img: &mut [f64],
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
        column_small(grid, (x, y, h), (i0, i1, j0, j1), w, img, s);
    } else {
        column_large(grid, (x, y, h), (i0, i1, j0, j1), in_x && in_y, w, img, s);
    }
}

/// The column of a particle smaller than [`SMALL_H`] pixels: the fraction
/// of its mass in each pixel `i0..=i1`, `j0..=j1` from the four corner
/// values of the [`CornerTable`] (the pixel sums telescope to the table's
/// corners, so a particle inside the image deposits its whole weight).
fn column_small<const C: usize>(
    grid: &Grid,
    (x, y, h): (f64, f64, f64),
    (i0, i1, j0, j1): (usize, usize, usize, usize),
    w: [f64; C],
    img: &mut [f64],
    s: &mut Scratch,
) {
    let dx = grid.dx;
    let g = CornerTable::get();
    s.u.clear();
    s.u.extend((i0..=i1 + 1).map(|c| CornerTable::coord((grid.x0 + c as f64 * dx - x) / h)));
    let v = |k: usize| CornerTable::coord((grid.y0 + k as f64 * dx - y) / h);
    let cols = i1 - i0 + 1;
    let amp: [f64; C] = std::array::from_fn(|c| w[c] / (dx * dx));
    g.row(&s.u, v(j0), &mut s.a);
    for j in j0..=j1 {
        g.row(&s.u, v(j + 1), &mut s.b);
        s.vals.clear();
        s.vals.extend(
            s.b.windows(2)
                .zip(s.a.windows(2))
                .map(|(b, a)| (b[1] - b[0]) - (a[1] - a[0])),
        );
        add_runs(img, &[(j * grid.nx + i0, cols)], &s.vals, amp);
        std::mem::swap(&mut s.a, &mut s.b);
    }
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
    img: &mut [f64],
    s: &mut Scratch,
) {
    let dx = grid.dx;
    let a = dx / h;
    let col = ColumnTable::get().at(a * a / 24.0);
    // Pixel centre i at u = u0 + i a (units of h).
    let u0 = (grid.x0 + 0.5 * dx - x) / h;
    s.rows.clear();
    s.runs.clear();
    let (first, last) = (i0 as i64, i1 as i64);
    let inv_a = h / dx;
    // Row centre j at v = v0 + (j - j0) a (units of h).
    let v0 = (grid.y0 + (j0 as f64 + 0.5) * dx - y) / h;
    for j in j0..=j1 {
        let v = v0 + (j - j0) as f64 * a;
        let v2 = v * v;
        if v2 >= SUPPORT * SUPPORT {
            continue;
        }
        // Centres with |u| < c: pixels from floor((-c - u0)/a) + 1 to
        // ceil((c - u0)/a) - 1, which the truncations (towards zero, at
        // most one pixel outwards) hold, widened by one pixel on each side
        // against rounding; F is zero beyond the support.
        let c = (SUPPORT * SUPPORT - v2).sqrt();
        let lo = (((-c - u0) * inv_a) as i64 - 1).max(first);
        let hi = (((c - u0) * inv_a) as i64 + 1).min(last);
        if lo > hi {
            continue;
        }
        let (lo, n) = (lo as usize, (hi - lo + 1) as usize);
        s.rows.push((u0 + lo as f64 * a, v2, n));
        s.runs.push((j * grid.nx + lo, n));
    }
    let sum = col.rows(&s.rows, a, &mut s.vals);
    // Pixel values times the pixel area (a² in units of h²) add up to the
    // particle's unit mass when its support is inside the image.
    let norm = if inside && sum > 0.0 {
        1.0 / (sum * a * a)
    } else {
        1.0
    };
    let amp: [f64; C] = std::array::from_fn(|c| w[c] * norm / (h * h));
    add_runs(img, &s.runs, &s.vals, amp);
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
    img: &mut [f64],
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
    add(grid, img, (i0, j0, cols), &s.vals[..cols * rows], amp);
}
