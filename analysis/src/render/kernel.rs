//! The cubic spline of Eq. 2 as images need it, all derived from
//! [`discdiag_sim::kernel`] (there is one kernel in the code base):
//!
//! - [`column()`]: its exact line-of-sight integral `F(q) = ∫ W(√(q² + z²)) dz`
//!   (in units of `1/h²`), and the 2D Laplacian of `F`;
//! - [`ColumnTable`]: `F` and its Laplacian as polynomials on pieces of
//!   `s = q²` (no square root and no table look-up per pixel), for the
//!   pixels of particles larger than a pixel;
//! - [`CornerTable`]: `G(u, v) = ∫_{-2}^{u} ∫_{-2}^{v} F dy dx`, the fraction of
//!   a particle's mass in the quarter-plane below and left of `(u, v)`, so
//!   that the mass in any pixel is four corner values (exact pixel-area
//!   integration, for particles comparable to or smaller than a pixel);
//! - [`plane_integral`]: the integral of `W` over a plane at distance `w h`
//!   from the particle (a slice's total weight of one particle).
//!
//! The line integrals are exact: on each of its two pieces the kernel shape
//! is a cubic in `r`, whose coefficients are read off
//! [`discdiag_sim::kernel::shape`], and `∫ r^k dz` along a line at impact
//! parameter `q` has a closed form for every power used.

use std::f64::consts::PI;
use std::sync::OnceLock;

use discdiag_sim::kernel::{Dimension, SUPPORT, shape};

#[cfg(target_arch = "x86_64")]
use super::simd::{Avx2, Avx512, Lanes};

/// One piece of the kernel shape: `f(r) = Σ_k c[k] r^k` for `lo <= r < hi`
/// (`r` in units of `h`).
#[derive(Clone, Copy, Debug)]
struct Piece {
    lo: f64,
    hi: f64,
    c: [f64; 4],
}

/// The kernel's two cubic pieces, `[0, 1)` and `[1, 2)`, each the cubic
/// through the shape's values at four points of the piece (exact for a
/// piecewise cubic; the shape is continuous, so the end points may be
/// sampled on either side).
fn pieces() -> [Piece; 2] {
    let fit = |lo: f64, hi: f64| {
        let r: [f64; 4] = std::array::from_fn(|i| lo + (hi - lo) * i as f64 / 3.0);
        Piece {
            lo,
            hi,
            c: interpolate(r, r.map(shape)),
        }
    };
    [fit(0.0, 1.0), fit(1.0, SUPPORT)]
}

/// The coefficients `c` of the polynomial `Σ_j c[j] x^j` of degree `N - 1`
/// through the points `(x[i], y[i])`: the Vandermonde system solved by
/// Gaussian elimination with partial pivoting.
fn interpolate<const N: usize>(x: [f64; N], y: [f64; N]) -> [f64; N] {
    // Rows [x^0 .. x^(N-1) | y].
    let mut a: [Vec<f64>; N] = std::array::from_fn(|i| {
        let mut row: Vec<f64> = (0..N).map(|j| x[i].powi(j as i32)).collect();
        row.push(y[i]);
        row
    });
    for k in 0..N {
        let p = (k..N)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap_or(k);
        a.swap(k, p);
        let pivot = a[k].clone();
        for row in a.iter_mut().skip(k + 1) {
            let f = row[k] / pivot[k];
            for (v, p) in row.iter_mut().zip(&pivot).skip(k) {
                *v -= f * p;
            }
        }
    }
    let mut c = [0.0; N];
    for k in (0..N).rev() {
        let s: f64 = (k + 1..N).map(|j| a[k][j] * c[j]).sum();
        c[k] = (a[k][N] - s) / a[k][k];
    }
    c
}

/// `sigma_3 = 1/pi`, the 3D normalisation of Eq. 2.
fn sigma3() -> f64 {
    Dimension::Three.sigma()
}

/// `∫ g(√(q² + z²)) dz` over the whole line, for the radial function `g(r)
/// = Σ_k c_k r^k` with `k = -1..=3` (`c[0]` the coefficient of `1/r`) on
/// each piece: the sum over pieces of the closed-form antiderivatives.
fn line_integral(q: f64, parts: &[(f64, f64, [f64; 5])]) -> f64 {
    let q2 = q * q;
    let mut total = 0.0;
    for &(lo, hi, c) in parts {
        if hi <= q {
            continue;
        }
        let za = (lo * lo - q2).max(0.0).sqrt();
        let zb = (hi * hi - q2).sqrt();
        let (ra, rb) = ((q2 + za * za).sqrt(), (q2 + zb * zb).sqrt());
        // ln((z + r)/q) between the ends (asinh(z/q)); it only enters
        // multiplied by a power of q, or for 1/r on a piece away from r = 0.
        let dl = if za + ra > 0.0 {
            ((zb + rb) / (za + ra)).ln()
        } else {
            0.0
        };
        let a1 = |z: f64, r: f64| 0.5 * z * r;
        let a3 = |z: f64, r: f64| z * (2.0 * z * z + 5.0 * q2) * r / 8.0;
        let i_m1 = dl;
        let i_0 = zb - za;
        let i_1 = a1(zb, rb) - a1(za, ra) + 0.5 * q2 * dl;
        let i_2 = q2 * (zb - za) + (zb * zb * zb - za * za * za) / 3.0;
        let i_3 = a3(zb, rb) - a3(za, ra) + 3.0 * q2 * q2 / 8.0 * dl;
        total += c[0] * i_m1 + c[1] * i_0 + c[2] * i_1 + c[3] * i_2 + c[4] * i_3;
    }
    2.0 * total
}

/// The column kernel `F(q)` and its 2D Laplacian `∇²F (q)`, both in units
/// of the particle's `h` (`Σ = m F(r/h) / h²`): the exact line-of-sight
/// integrals of `W` and of its 3D Laplacian `f'' + 2 f'/r` (whose `z`-part
/// integrates to zero, leaving the Laplacian across the line of sight).
pub fn column(q: f64) -> (f64, f64) {
    let p = pieces();
    let f: Vec<(f64, f64, [f64; 5])> = p
        .iter()
        .map(|p| (p.lo, p.hi, [0.0, p.c[0], p.c[1], p.c[2], p.c[3]]))
        .collect();
    // ∇²(c_k r^k) = k (k + 1) c_k r^(k - 2) in three dimensions.
    let lap: Vec<(f64, f64, [f64; 5])> = p
        .iter()
        .map(|p| {
            (
                p.lo,
                p.hi,
                [2.0 * p.c[1], 6.0 * p.c[2], 12.0 * p.c[3], 0.0, 0.0],
            )
        })
        .collect();
    (
        sigma3() * line_integral(q, &f),
        sigma3() * line_integral(q, &lap),
    )
}

/// `∫∫ W(√(ρ² + w²)) dA` over the plane at distance `w` (units of `h`) from
/// the particle, in units of `1/h`: `2 pi sigma_3 ∫_w^2 f(r) r dr`. A
/// particle of mass `m` puts `m P(w) / h` into the integral of a slice's
/// density over its plane.
pub fn plane_integral(w: f64) -> f64 {
    let w = w.abs();
    let mut total = 0.0;
    for p in pieces() {
        let (a, b) = (p.lo.max(w), p.hi);
        if b <= a {
            continue;
        }
        // ∫ c_k r^(k+1) dr = c_k r^(k+2) / (k + 2).
        total += (0..4)
            .map(|k| p.c[k] * (b.powi(k as i32 + 2) - a.powi(k as i32 + 2)) / (k as f64 + 2.0))
            .sum::<f64>();
    }
    2.0 * PI * sigma3() * total
}

/// The 3D kernel's value `f(r) sigma_3` at `r` (units of `h`), the
/// integrand of a slice.
#[inline]
pub fn point(r2: f64) -> f64 {
    sigma3() * shape(r2.sqrt())
}

/// Pieces of [`ColumnTable`] over `s = q²` in `[0, 4)`: piece 0 is `[0,
/// 1/32)`, piece `k >= 1` the octave `[2^(k-6), 2^(k-5))`, so that a
/// piece is the exponent of `s` as an `f32`. The octaves narrow towards
/// `s = 0`, where `F` and `∇²F` hold `s² ln s` and `s ln s` terms (from the
/// `r³` of the kernel) that no polynomial follows far.
const PIECES: usize = 8;

/// Coefficients of each piece's polynomial (degree 7).
const COEFFS: usize = 8;

/// The bounds `[lo, hi)` of piece `k` of [`ColumnTable`].
fn piece_bounds(k: usize) -> (f64, f64) {
    if k == 0 {
        (0.0, 1.0 / 32.0)
    } else {
        let lo = 2f64.powi(k as i32 - 6);
        (lo, 2.0 * lo)
    }
}

/// The piece of [`ColumnTable`] holding `s` in `[0, 4)`: the exponent of
/// `s` offset so that `[1/32, 1/16)` is piece 1, everything below piece 0
/// (the same integer steps as the AVX2 path).
#[inline(always)]
fn piece_of(s: f32) -> usize {
    ((s.to_bits() >> 23) as i32 - 121).max(0) as usize
}

/// `F(s)` and `∇²F(s)` as one polynomial of degree 7 per piece of `s = q²`
/// (see `PIECES`) in the piece's own variable `t = 2 (s - lo)/(hi - lo) -
/// 1` in `[-1, 1]`, each interpolating the exact [`column()`] at the 8
/// Chebyshev nodes of its piece, zero beyond the support. It meets the
/// exact values to 4e-6 of `F(0)` in piece 0 and to 1.5e-6 elsewhere (for
/// `F + ∇²F / 384`, the largest correction a pixel gets), as close as
/// linear interpolation on 1024 steps of `s` (6e-6 and 2e-6), and a row of
/// pixels evaluates it with no table look-up: the coefficients of all
/// pieces fit one AVX2 register per power, and a permutation picks each
/// pixel's.
pub struct ColumnTable {
    /// `F`'s coefficients, `f[j][k]` of `t^j` in piece `k`.
    f: [[f32; PIECES]; COEFFS],
    /// `∇²F`'s coefficients, as `f`.
    lap: [[f32; PIECES]; COEFFS],
}

/// Eight `f32`, one per piece, aligned for one AVX2 load.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct Row8([f32; PIECES]);

/// [`ColumnTable`] for one pixel-average correction `c`: the coefficients
/// of `F + c ∇²F`, with the pieces' variables, as a row of pixels reads
/// them.
pub struct Column {
    /// `coef[j]` of `t^j`, per piece.
    coef: [Row8; COEFFS],
    /// Per piece, `t = s scale + offset` (both exact in `f32`: the widths
    /// are powers of two).
    scale: Row8,
    offset: Row8,
}

impl ColumnTable {
    fn build() -> ColumnTable {
        let mut f = [[0.0; PIECES]; COEFFS];
        let mut lap = [[0.0; PIECES]; COEFFS];
        for k in 0..PIECES {
            let (lo, hi) = piece_bounds(k);
            let t: [f64; COEFFS] =
                std::array::from_fn(|i| -((2 * i + 1) as f64 * PI / (2 * COEFFS) as f64).cos());
            let exact: [(f64, f64); COEFFS] =
                std::array::from_fn(|i| column((lo + 0.5 * (t[i] + 1.0) * (hi - lo)).sqrt()));
            let cf = interpolate(t, exact.map(|v| v.0));
            let cl = interpolate(t, exact.map(|v| v.1));
            for j in 0..COEFFS {
                f[j][k] = cf[j] as f32;
                lap[j][k] = cl[j] as f32;
            }
        }
        ColumnTable { f, lap }
    }

    /// The shared table (built once, in well under a millisecond).
    pub fn get() -> &'static ColumnTable {
        static T: OnceLock<ColumnTable> = OnceLock::new();
        T.get_or_init(ColumnTable::build)
    }

    /// The polynomials of `F + c ∇²F`: the pixel average of `F` over a
    /// square of side `a` to fourth order when `c = a² / 24` (both in units
    /// of `h`).
    pub fn at(&self, c: f64) -> Column {
        let mut col = Column {
            coef: [Row8([0.0; PIECES]); COEFFS],
            scale: Row8(std::array::from_fn(|k| {
                let (lo, hi) = piece_bounds(k);
                (2.0 / (hi - lo)) as f32
            })),
            offset: Row8(std::array::from_fn(|k| {
                let (lo, hi) = piece_bounds(k);
                (-2.0 * lo / (hi - lo) - 1.0) as f32
            })),
        };
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the processor has the features the function is
            // compiled for (checked just above).
            unsafe { combine_fma(self, c as f32, &mut col.coef) };
            return col;
        }
        combine(self, c as f32, &mut col.coef);
        col
    }

    /// `F + c ∇²F` at `s = q²` (0 for `s >= 4`), as [`ColumnTable::at`].
    pub fn corrected(&self, s: f64, c: f64) -> f64 {
        self.at(c).value(s)
    }
}

/// `coef = f + c lap`, coefficient by coefficient (fused).
#[inline(always)]
fn combine(t: &ColumnTable, c: f32, coef: &mut [Row8; COEFFS]) {
    for ((out, f), l) in coef.iter_mut().zip(&t.f).zip(&t.lap) {
        for ((o, f), l) in out.0.iter_mut().zip(f).zip(l) {
            *o = c.mul_add(*l, *f);
        }
    }
}

/// [`combine`] compiled with FMA instructions (the same values).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn combine_fma(t: &ColumnTable, c: f32, coef: &mut [Row8; COEFFS]) {
    combine(t, c, coef);
}

impl Column {
    /// `F + c ∇²F` at `s = q²` (0 for `s >= 4`), evaluated in `f32` from
    /// `s` rounded to `f32`, as every pixel of [`Column::rows`] is. Near
    /// the support's edge, where the exact value falls to 0, the
    /// polynomials' error (1.5e-6 of `F(0)`) could make it negative: it is
    /// 0 there, so that no pixel of a column density is below 0.
    pub fn value(&self, s: f64) -> f64 {
        f64::from(self.value_f32(s as f32))
    }

    #[inline(always)]
    fn value_f32(&self, s: f32) -> f32 {
        if s.is_nan() || s >= 4.0 {
            return 0.0;
        }
        let k = piece_of(s);
        let t = s.mul_add(self.scale.0[k], self.offset.0[k]);
        let p = self
            .coef
            .iter()
            .rev()
            .fold(0.0, |p: f32, c| p.mul_add(t, c.0[k]));
        // As `maxps` does it (+0 for -0 too), so every path has the bits.
        if p > 0.0 { p } else { 0.0 }
    }

    /// [`Column::value`] at the pixel centres of the rows of `chords`, one
    /// after the other into `out` (grown as needed, to at least fifteen
    /// values more than the rows hold): row `i` at `s = (u0 + (lo_i + k)
    /// a)² + v2_i` for `k` in `0..n_i`, its first centre `u0 + lo_i a`
    /// formed in `f64`. Returns the sum of the values. Sixteen pixels at a
    /// time with AVX-512, eight with AVX2, where the processor has them
    /// (the same values: the same operations, fused alike).
    pub fn rows(&self, chords: &Chords, u0: f64, a: f64, out: &mut Vec<f64>) -> f64 {
        let need = chords.pixels() + 15;
        if out.len() < need {
            out.resize(need, 0.0);
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the processor has the features the function is
                // compiled for (checked just above), and `out` has room
                // for the rows and fifteen more values.
                return unsafe { rows_avx512(self, chords, u0, a, out) };
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: as above, for AVX2 and seven more values.
                return unsafe { rows_avx2(self, chords, u0, a, out) };
            }
        }
        rows_scalar(self, chords, u0, a, out)
    }
}

/// The rows of pixels of one particle's column image: row `i` holds the
/// pixels from column `lo[i]`, `n[i]` of them, at the squared offset
/// `v2[i]` (units of `h²`) from the particle across the row. The vectors
/// may hold more values than `rows` (room for whole vector stores).
#[derive(Default)]
pub struct Chords {
    /// Rows held.
    pub rows: usize,
    /// Squared offset of each row's pixel centres from the particle.
    pub v2: Vec<f64>,
    /// Each row's first pixel.
    pub lo: Vec<i32>,
    /// Each row's pixels (0 for a row outside the support).
    pub n: Vec<i32>,
}

impl Chords {
    /// One row at `v2`, `n` pixels from column 0.
    pub fn one(v2: f64, n: usize) -> Chords {
        Chords {
            rows: 1,
            v2: vec![v2],
            lo: vec![0],
            n: vec![n as i32],
        }
    }

    /// The pixels of all rows.
    pub fn pixels(&self) -> usize {
        self.n[..self.rows].iter().map(|&n| n as usize).sum()
    }

    /// Each row's first pixel centre `u0 + lo a` (units of `h`), `v2` and
    /// pixel count.
    #[inline(always)]
    fn iter(&self, u0: f64, a: f64) -> impl Iterator<Item = (f64, f64, usize)> + '_ {
        (0..self.rows).map(move |i| {
            (
                u0 + f64::from(self.lo[i]) * a,
                self.v2[i],
                self.n[i] as usize,
            )
        })
    }
}

/// `s = (u0 + k a)² + v2` at pixel `k` of a row, in `f32` from `u0`, `a`
/// and `v2` rounded to `f32`, by two fused multiply-adds (as the vector
/// paths form it: the same bits).
#[inline(always)]
fn row_s(k: u32, u0: f64, a: f64, v2: f64) -> f32 {
    let u = (k as f32).mul_add(a as f32, u0 as f32);
    u.mul_add(u, v2 as f32)
}

/// [`Column::rows`], one pixel at a time. Not inlined: as a leaf of its
/// own its loop keeps every value in a register.
#[inline(never)]
fn rows_scalar(col: &Column, chords: &Chords, u0: f64, a: f64, out: &mut [f64]) -> f64 {
    let mut sum = 0.0;
    let mut at = 0;
    for (u0, v2, n) in chords.iter(u0, a) {
        for (k, o) in out[at..at + n].iter_mut().enumerate() {
            *o = f64::from(col.value_f32(row_s(k as u32, u0, a, v2)));
            sum += *o;
        }
        at += n;
    }
    sum
}

/// [`Column::rows`], [`Lanes::N`] pixels at a time: `s` as [`row_s`]
/// forms it, each pixel's coefficients
/// picked from the eight pieces by one permutation per power. A row's last
/// `N` are stored whole (the next row overwrites the extra ones) and summed
/// without the extra ones.
///
/// # Safety
/// The processor must have the features of `L`, and `out` must hold the
/// rows' values and `L::N - 1` more.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn rows_simd<L: Lanes>(
    col: &Column,
    chords: &Chords,
    u0: f64,
    a: f64,
    out: &mut [f64],
) -> f64 {
    let half = L::N / 2;
    // SAFETY (the whole body): the caller guarantees the features, and
    // `out` holds `L::N` values from `at + k` (the row's and, at its end,
    // up to `L::N - 1` more).
    unsafe {
        let coef: [L::Ps; COEFFS] = std::array::from_fn(|j| L::pieces(col.coef[j].0.as_ptr()));
        let (scale, offset) = (
            L::pieces(col.scale.0.as_ptr()),
            L::pieces(col.offset.0.as_ptr()),
        );
        let va = L::splat_ps(a as f32);
        let step = L::splat_ps(L::N as f32);
        let support = L::splat_ps(4.0);
        let mut acc = L::splat_pd(0.0);
        let mut at = 0;
        for (u0, v2, n) in chords.iter(u0, a) {
            let (vu0, vv2) = (L::splat_ps(u0 as f32), L::splat_ps(v2 as f32));
            let mut kv = L::iota_ps();
            let mut k = 0;
            while k < n {
                let u = L::fmadd_ps(kv, va, vu0);
                let s = L::fmadd_ps(u, u, vv2);
                let piece = L::exponent_above(s, 121);
                let t = L::fmadd_ps(s, L::pick(scale, piece), L::pick(offset, piece));
                let mut p = L::pick(coef[COEFFS - 1], piece);
                for c in coef[..COEFFS - 1].iter().rev() {
                    p = L::fmadd_ps(p, t, L::pick(*c, piece));
                }
                let (mut lo, mut hi) = L::split(L::inside(p, s, support));
                let o = out.as_mut_ptr().add(at + k);
                L::store_pd(o, lo);
                L::store_pd(o.add(half), hi);
                if n - k < L::N {
                    lo = L::first(lo, n - k);
                    hi = L::first(hi, (n - k).saturating_sub(half));
                }
                acc = L::add_pd(acc, L::add_pd(lo, hi));
                kv = L::add_ps(kv, step);
                k += L::N;
            }
            at += n;
        }
        L::sum_pd(acc)
    }
}

/// [`rows_simd`] with AVX2, eight pixels at a time.
///
/// # Safety
/// As [`rows_simd`] for [`Avx2`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn rows_avx2(col: &Column, chords: &Chords, u0: f64, a: f64, out: &mut [f64]) -> f64 {
    // SAFETY: as the caller guarantees.
    unsafe { rows_simd::<Avx2>(col, chords, u0, a, out) }
}

/// [`rows_simd`] with AVX-512, sixteen pixels at a time.
///
/// # Safety
/// As [`rows_simd`] for [`Avx512`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn rows_avx512(col: &Column, chords: &Chords, u0: f64, a: f64, out: &mut [f64]) -> f64 {
    // SAFETY: as the caller guarantees.
    unsafe { rows_simd::<Avx512>(col, chords, u0, a, out) }
}

/// Cells of the corner table along each axis over `[-2, 2]`.
const CORNER_CELLS: usize = 256;

/// `G(u, v)`, the fraction of a particle's projected mass at `x < u h`, `y
/// < v h`, on a grid of spacing `1/64` over `[-2, 2]²`, normalised so that
/// `G(2, 2) = 1` exactly: then the pixels of a particle whose support lies
/// inside an image add up to its mass to rounding, whatever the table's
/// interpolation error.
pub struct CornerTable {
    g: Vec<f64>,
}

impl CornerTable {
    fn build(col: &ColumnTable) -> CornerTable {
        let n = CORNER_CELLS;
        let d = 2.0 * SUPPORT / n as f64;
        // 4-point Gauss-Legendre on each cell.
        let (a, b) = (0.339_981_043_584_856_3, 0.861_136_311_594_052_6);
        let (wa, wb) = (0.652_145_154_862_546_1, 0.347_854_845_137_453_9);
        let gauss = [(-b, wb), (-a, wa), (a, wa), (b, wb)];
        let centre = |k: usize| -SUPPORT + (k as f64 + 0.5) * d;
        let f = col.at(0.0);
        let cell = |i: usize, j: usize| {
            let mut s = 0.0;
            for &(x, wx) in &gauss {
                let u = centre(i) + 0.5 * d * x;
                for &(y, wy) in &gauss {
                    let v = centre(j) + 0.5 * d * y;
                    s += wx * wy * f.value(u * u + v * v);
                }
            }
            s * 0.25 * d * d
        };
        let w = n + 1;
        let mut g = vec![0.0; w * w];
        for j in 0..n {
            let mut row = 0.0;
            for i in 0..n {
                row += cell(i, j);
                g[(j + 1) * w + i + 1] = g[j * w + i + 1] + row;
            }
        }
        let total = g[w * w - 1];
        for v in &mut g {
            *v /= total;
        }
        g[w * w - 1] = 1.0;
        CornerTable { g }
    }

    /// The shared table (built once).
    pub fn get() -> &'static CornerTable {
        static T: OnceLock<CornerTable> = OnceLock::new();
        T.get_or_init(|| CornerTable::build(ColumnTable::get()))
    }

    /// The table coordinate of `u` (units of `h`, clamped to the support):
    /// the cell index and the fraction within it.
    #[inline(always)]
    pub fn coord(u: f64) -> Coord {
        let t = (u.clamp(-SUPPORT, SUPPORT) + SUPPORT) * (CORNER_CELLS as f64 / (2.0 * SUPPORT));
        let i = (t as usize).min(CORNER_CELLS - 1);
        Coord { i, f: t - i as f64 }
    }

    /// The two table rows `j` and `j + 1` of a coordinate's cell.
    #[inline(always)]
    fn rows(&self, v: Coord) -> &[f64; 2 * (CORNER_CELLS + 1)] {
        let k = v.i.min(CORNER_CELLS - 1) * (CORNER_CELLS + 1);
        self.g[k..k + 2 * (CORNER_CELLS + 1)]
            .try_into()
            .expect("a cell's two rows lie inside the table")
    }

    /// `G` at table coordinates `(x, y)` (from [`CornerTable::coord`]),
    /// bilinear, for every `x` of `xs` (one row of corners), into `out`:
    /// the table's two rows of `y` looked up once.
    pub fn row(&self, xs: &[Coord], y: Coord, out: &mut Vec<f64>) {
        let rows = self.rows(y);
        out.clear();
        out.extend(xs.iter().map(|&x| Self::bilinear(rows, x, y.f)));
    }

    /// The fractions of the mass in the pixels between corners `xs` (along
    /// a row) and `ys` (along a column), from the four corner values of
    /// each (the mixed difference of `G`; one that rounding leaves below 0,
    /// by 1e-17 of the mass, is 0): the `ys.len() - 1` rows of
    /// `xs.len() - 1` pixels one after the other into `out` (grown as
    /// needed; `corners` holds two rows of corners). Each corner's `G` is
    /// computed once, shared by its four pixels, so the pixels telescope to
    /// the outer corners. With AVX-512, where the processor has it, a row
    /// of up to [`CORNER_ROW`] corners at a time in one to three vectors,
    /// the table's values by gathers (the same operations, so the same
    /// values).
    pub fn pixels(
        &self,
        xs: &[Coord],
        ys: &[Coord],
        corners: &mut [Vec<f64>; 2],
        out: &mut Vec<f64>,
    ) {
        let (cols, rows) = (xs.len().saturating_sub(1), ys.len().saturating_sub(1));
        let need = cols * rows + CORNER_ROW;
        if out.len() < need {
            out.resize(need, 0.0);
        }
        #[cfg(target_arch = "x86_64")]
        if xs.len() <= CORNER_ROW && std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the processor has the features the function is
            // compiled for (checked just above), the row fits the vectors
            // and `out` has room for whole vectors past the last pixel.
            return unsafe {
                match xs.len().div_ceil(8) {
                    0 | 1 => pixels_avx512::<1>(self, xs, ys, out),
                    2 => pixels_avx512::<2>(self, xs, ys, out),
                    _ => pixels_avx512::<3>(self, xs, ys, out),
                }
            };
        }
        pixels_scalar(self, xs, ys, corners, out);
    }

    /// Bilinear interpolation in a cell of `rows` (from [`Self::rows`]).
    #[inline(always)]
    fn bilinear(rows: &[f64; 2 * (CORNER_CELLS + 1)], x: Coord, fy: f64) -> f64 {
        const W: usize = CORNER_CELLS + 1;
        // The clamp (a no-op: `coord` keeps the index below the last cell)
        // bounds the four indices by the array's length.
        let i = x.i.min(CORNER_CELLS - 1);
        let lo = rows[i] + x.f * (rows[i + 1] - rows[i]);
        let hi = rows[W + i] + x.f * (rows[W + i + 1] - rows[W + i]);
        lo + fy * (hi - lo)
    }
}

/// [`CornerTable::pixels`], one corner at a time.
fn pixels_scalar(
    g: &CornerTable,
    xs: &[Coord],
    ys: &[Coord],
    [a, b]: &mut [Vec<f64>; 2],
    out: &mut [f64],
) {
    let cols = xs.len().saturating_sub(1);
    let Some((&first, rest)) = ys.split_first() else {
        return;
    };
    g.row(xs, first, a);
    for (r, &y) in rest.iter().enumerate() {
        g.row(xs, y, b);
        let px = &mut out[r * cols..(r + 1) * cols];
        for ((o, b), a) in px.iter_mut().zip(b.windows(2)).zip(a.windows(2)) {
            *o = ((b[1] - b[0]) - (a[1] - a[0])).max(0.0);
        }
        std::mem::swap(a, b);
    }
}

/// The most corners of a row [`CornerTable::pixels`] takes in vectors.
const CORNER_ROW: usize = 24;

/// [`CornerTable::pixels`] with AVX-512, `V` vectors of eight corners: each
/// corner's four table values gathered, interpolated as
/// [`CornerTable::bilinear`] does, the differences along a row by a shift
/// of one lane, each pixel's value the difference of two rows' differences.
///
/// # Safety
/// The processor must support AVX-512F, `xs` hold at most `8 V <=`
/// [`CORNER_ROW`] corners and `out` room for `8 V` values past the last
/// pixel.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
unsafe fn pixels_avx512<const V: usize>(
    g: &CornerTable,
    xs: &[Coord],
    ys: &[Coord],
    out: &mut [f64],
) {
    use std::arch::x86_64::*;
    const W: usize = CORNER_CELLS + 1;
    let cols = xs.len().saturating_sub(1);
    let (mut idx, mut fx) = ([0i32; CORNER_ROW], [0.0; CORNER_ROW]);
    for (k, x) in xs.iter().enumerate() {
        // The clamp (a no-op, as in `bilinear`) keeps the gathers in the table.
        idx[k] = x.i.min(CORNER_CELLS - 1) as i32;
        fx[k] = x.f;
    }
    // SAFETY (the whole body): the caller guarantees the features and the
    // room in `out`; every gathered index is below the last cell of a row
    // pair of the table, which `rows` hands out whole.
    unsafe {
        let idx: [__m256i; V] =
            std::array::from_fn(|v| _mm256_loadu_si256(idx.as_ptr().add(8 * v).cast()));
        let fx: [__m512d; V] = std::array::from_fn(|v| _mm512_loadu_pd(fx.as_ptr().add(8 * v)));
        let zero = _mm512_setzero_pd();
        let mut prev = [zero; V];
        for (r, &y) in ys.iter().enumerate() {
            let rows = g.rows(y).as_ptr();
            let fy = _mm512_set1_pd(y.f);
            let corner: [__m512d; V] = std::array::from_fn(|v| {
                let at = |p: *const f64| _mm512_i32gather_pd::<8>(idx[v], p.cast());
                let (r00, r01) = (at(rows), at(rows.add(1)));
                let (r10, r11) = (at(rows.add(W)), at(rows.add(W + 1)));
                let lo = _mm512_add_pd(r00, _mm512_mul_pd(fx[v], _mm512_sub_pd(r01, r00)));
                let hi = _mm512_add_pd(r10, _mm512_mul_pd(fx[v], _mm512_sub_pd(r11, r10)));
                _mm512_add_pd(lo, _mm512_mul_pd(fy, _mm512_sub_pd(hi, lo)))
            });
            let diff: [__m512d; V] = std::array::from_fn(|v| {
                let next = if v + 1 < V { corner[v + 1] } else { zero };
                let shifted = _mm512_castsi512_pd(_mm512_alignr_epi64::<1>(
                    _mm512_castpd_si512(next),
                    _mm512_castpd_si512(corner[v]),
                ));
                _mm512_sub_pd(shifted, corner[v])
            });
            if r > 0 {
                let o = out.as_mut_ptr().add((r - 1) * cols);
                for v in 0..V {
                    _mm512_storeu_pd(
                        o.add(8 * v),
                        _mm512_max_pd(_mm512_sub_pd(diff[v], prev[v]), zero),
                    );
                }
            }
            prev = diff;
        }
    }
}

/// A coordinate of the [`CornerTable`]: the cell (below the last) and the
/// fraction within it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coord {
    i: usize,
    f: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use discdiag_sim::kernel::CubicSpline;

    #[test]
    fn the_pieces_reproduce_the_shape() {
        let p = pieces();
        for k in 0..=400 {
            let r = 2.0 * k as f64 / 400.0;
            let piece = if r < 1.0 { p[0] } else { p[1] };
            let v: f64 = (0..4).map(|i| piece.c[i] * r.powi(i as i32)).sum();
            assert!((v - shape(r)).abs() < 1e-13, "r = {r}");
        }
    }

    /// Midpoint sum of the simulator's W along the line of sight: an
    /// integral that uses neither the pieces nor the closed forms.
    fn brute_column(q: f64) -> f64 {
        let w = CubicSpline::three_d();
        let n = 200_000;
        let dz = 4.0 / n as f64;
        (0..n)
            .map(|i| {
                let z = -2.0 + (i as f64 + 0.5) * dz;
                w.w((q * q + z * z).sqrt(), 1.0)
            })
            .sum::<f64>()
            * dz
    }

    #[test]
    fn column_kernel_is_the_line_integral_of_w() {
        // F(0) = 2 sigma_3 ∫_0^2 f = (2/pi)(3/4) by hand.
        assert!((column(0.0).0 - 1.5 / PI).abs() < 1e-14);
        for q in [1e-9, 0.1, 0.5, 0.99, 1.0, 1.3, 1.9, 1.999] {
            let (f, b) = (column(q).0, brute_column(q));
            assert!((f - b).abs() < 1e-8, "q = {q}: {f} against {b}");
        }
        assert_eq!(column(2.0).0, 0.0);
        assert_eq!(column(3.0).0, 0.0);
        // Normalised over the plane: 2 pi ∫ F q dq = 1 (midpoint rule).
        let n = 20_000;
        let dq = 2.0 / n as f64;
        let norm: f64 = (0..n)
            .map(|i| {
                let q = (i as f64 + 0.5) * dq;
                2.0 * PI * q * column(q).0 * dq
            })
            .sum();
        assert!((norm - 1.0).abs() < 1e-7, "{norm}");
    }

    #[test]
    fn the_laplacian_matches_finite_differences() {
        // ∇²F = F'' + F'/q in the plane.
        let e = 1e-4;
        for q in [0.2, 0.6, 0.9, 1.2, 1.6, 1.9] {
            let f = |q: f64| column(q).0;
            let d1 = (f(q + e) - f(q - e)) / (2.0 * e);
            let d2 = (f(q + e) - 2.0 * f(q) + f(q - e)) / (e * e);
            let lap = column(q).1;
            assert!((lap - (d2 + d1 / q)).abs() < 1e-5, "q = {q}");
        }
    }

    #[test]
    fn the_plane_integral_is_a_sum_of_w_over_the_plane() {
        let w = CubicSpline::three_d();
        let n = 800;
        let d = 4.0 / n as f64;
        for dz in [0.0, 0.3, 1.0, 1.7] {
            let mut s = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let (x, y) = (-2.0 + (i as f64 + 0.5) * d, -2.0 + (j as f64 + 0.5) * d);
                    s += w.w((x * x + y * y + dz * dz).sqrt(), 1.0);
                }
            }
            let p = plane_integral(dz);
            assert!((s * d * d - p).abs() < 1e-5, "dz = {dz}: {p}");
        }
        // Over all planes: the kernel's unit mass.
        let n = 4000;
        let dz = 4.0 / n as f64;
        let total: f64 = (0..n)
            .map(|i| plane_integral(-2.0 + (i as f64 + 0.5) * dz) * dz)
            .sum();
        assert!((total - 1.0).abs() < 1e-6, "{total}");
    }

    #[test]
    fn a_row_holds_the_table_at_each_pixel_centre() {
        // Rows of 1 to 85 pixels (every length modulo sixteen), crossing
        // the support's edge, on every vector path the processor has and
        // the dispatched one, each the same bits as the plain one, and
        // that against the table at `s` formed in `f64`: in `f32`, `s` is
        // good to about 1e-6 (a few 2^-24 of 4), and |dF/ds| <= 0.66 (its
        // value at s = 0, 1.4 F(0)), so a pixel is good to 2e-6 of F(0)
        // (2.3e-7 in these rows).
        type Path = fn(&Column, &Chords, f64, f64, &mut [f64]) -> f64;
        let mut paths: Vec<Path> = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: AVX2 and FMA are there; the rows' buffers hold
                // fifteen values more than the rows.
                paths.push(|c, r, u, a, o| unsafe { rows_avx2(c, r, u, a, o) });
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: as above, for AVX-512F.
                paths.push(|c, r, u, a, o| unsafe { rows_avx512(c, r, u, a, o) });
            }
        }
        let t = ColumnTable::get();
        let f0 = column(0.0).0;
        let cases = [
            (-2.1, 0.05, 0.0, 1e-4, 85),
            (-1.3, 0.25, 1.7, 2.6e-3, 11),
            (-0.4, 0.11, 3.99, 5e-4, 3),
            (0.7, 0.3, 0.5, 0.0, 1),
            (-1.9, 0.2, 0.01, 1e-3, 22),
            (-2.05, 0.25, 0.2, 2.6e-3, 16),
            (-1.0, 0.1, 0.9, 1e-3, 7),
            (-0.3, 0.2, 0.0, 2e-4, 12),
            (0.1, 0.05, 2.0, 0.0, 2),
            (-1.6, 0.1, 0.3, 1e-3, 31),
            (-1.8, 0.1, 0.1, 1e-3, 37),
        ];
        for (u0, a, v2, c, n) in cases {
            let want: Vec<f64> = (0..n)
                .map(|k| {
                    let u = u0 + k as f64 * a;
                    t.corrected(u * u + v2, c)
                })
                .collect();
            let mut fast = vec![0.0; n];
            let row = Chords::one(v2, n);
            let sum = t.at(c).rows(&row, u0, a, &mut fast);
            let mut plain = vec![0.0; n];
            let plain_sum = rows_scalar(&t.at(c), &row, u0, a, &mut plain);
            let mut all = vec![(fast, sum)];
            for path in &paths {
                let mut out = vec![0.0; n + 15];
                let sum = path(&t.at(c), &row, u0, a, &mut out);
                all.push((out, sum));
            }
            for (out, sum) in &all {
                assert_eq!(out[..n], plain[..], "{u0} {a} {v2}");
                assert!((sum - out[..n].iter().sum::<f64>()).abs() < 1e-13 * f0);
            }
            for k in 0..n {
                assert!(
                    (plain[k] - want[k]).abs() < 2e-6 * f0,
                    "{u0} {a} {v2}, pixel {k}"
                );
            }
            assert!((plain_sum - plain.iter().sum::<f64>()).abs() < 1e-13 * f0);
        }
    }

    #[test]
    fn a_small_particles_pixels_telescope_on_every_path() {
        // Corner grids of 1 to 24 corners a row (every vector count), over
        // a particle's whole support and across it: the pixels add up to
        // the mixed difference of G at the outer corners (to 1e-15, the
        // pixels' rounding, and the 1e-17 of a clamped negative), and the
        // vector path gives the plain one's bits.
        let g = CornerTable::get();
        let mut rng = discdiag_sim::rng::Rng::new(3);
        for n in 1..=24 {
            for _ in 0..20 {
                let step = 4.4 / n as f64 * (0.5 + rng.uniform());
                let (x0, y0) = (-2.2 + 0.3 * rng.uniform(), -2.2 + 0.3 * rng.uniform());
                let ny = 1 + (n * 7) % 20;
                let xs: Vec<Coord> = (0..n)
                    .map(|k| CornerTable::coord(x0 + k as f64 * step))
                    .collect();
                let ys: Vec<Coord> = (0..ny)
                    .map(|k| CornerTable::coord(y0 + k as f64 * step))
                    .collect();
                let (cols, rows) = (n - 1, ny - 1);
                let mut plain = vec![0.0; cols * rows];
                pixels_scalar(g, &xs, &ys, &mut Default::default(), &mut plain);
                let mut fast = Vec::new();
                g.pixels(&xs, &ys, &mut Default::default(), &mut fast);
                assert_eq!(fast[..cols * rows], plain[..], "{n} x {ny} corners");
                let corner = |x: Coord, y: Coord| {
                    let mut out = Vec::new();
                    g.row(&[x], y, &mut out);
                    out[0]
                };
                let (xa, xb, ya, yb) = (xs[0], xs[n - 1], ys[0], ys[ny - 1]);
                let want = corner(xb, yb) - corner(xa, yb) - corner(xb, ya) + corner(xa, ya);
                let held: f64 = plain.iter().sum();
                assert!(
                    (held - want).abs() < 1e-15,
                    "{n} x {ny}: {held} against {want}"
                );
                assert!(plain.iter().all(|&v| v >= 0.0));
            }
        }
    }

    #[test]
    fn column_values_are_never_negative() {
        // The exact F + c ∇²F is not negative inside the support for the
        // corrections a pixel gets (to the rounding of its quadrature,
        // 1e-15); the polynomials meet it to 1.5e-6 of F(0), so near q = 2,
        // where it falls to 0 as (2 - q)^3.5, they alone would dip below 0.
        let t = ColumnTable::get();
        for c in [0.0, 1e-4, 1.0 / 384.0] {
            let col = t.at(c);
            for k in 0..200_000 {
                let s = 4.0 * k as f64 / 200_000.0;
                let (f, l) = column(s.sqrt());
                assert!(f + c * l >= -1e-15, "exact, c {c}, s {s}: {}", f + c * l);
                assert!(col.value(s) >= 0.0, "c {c}, s {s}: {}", col.value(s));
            }
        }
    }

    #[test]
    fn tables_interpolate_the_exact_values() {
        let t = ColumnTable::get();
        // F and its Laplacian hold q^4 ln q and q^2 ln q terms (from the
        // r^3 of the kernel), so the first interval of s is the least
        // accurate one: 4e-5 of F(0) there for c = 0.01, 1e-6 elsewhere.
        let mut worst: f64 = 0.0;
        for k in 0..1000 {
            let q = 2.0 * (k as f64 + 0.37) / 1000.0;
            let (f, l) = column(q);
            let c = 0.01;
            worst = worst.max((t.corrected(q * q, c) - (f + c * l)).abs());
        }
        assert!(worst < 5e-5 * column(0.0).0, "{worst}");
        assert_eq!(t.corrected(4.0, 0.1), 0.0);
        assert_eq!(t.corrected(9.0, 0.1), 0.0);
        let g = CornerTable::get();
        let at = |u: f64, v: f64| {
            let mut out = Vec::new();
            g.row(&[CornerTable::coord(u)], CornerTable::coord(v), &mut out);
            out[0]
        };
        assert_eq!(at(2.0, 2.0), 1.0);
        assert_eq!(at(-2.0, 1.0), 0.0);
        assert_eq!(at(5.0, 5.0), 1.0);
        // Symmetries of a radial kernel: G(0, 0) = 1/4, G(0, 2) = 1/2,
        // G(u, v) = G(v, u).
        assert!((at(0.0, 0.0) - 0.25).abs() < 1e-12);
        assert!((at(0.0, 2.0) - 0.5).abs() < 1e-12);
        assert!((at(0.3, -0.7) - at(-0.7, 0.3)).abs() < 1e-12);
    }
}
