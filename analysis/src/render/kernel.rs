//! The cubic spline of Eq. 2 as images need it, all derived from
//! [`discdiag_sim::kernel`] (there is one kernel in the code base):
//!
//! - [`column`]: its exact line-of-sight integral `F(q) = ∫ W(√(q² + z²)) dz`
//!   (in units of `1/h²`), and the 2D Laplacian of `F`;
//! - [`ColumnTable`]: `F` and its Laplacian tabulated in `s = q²` (no square
//!   root per pixel), for the pixels of particles larger than a pixel;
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
        // Vandermonde system a c = f, solved by Gaussian elimination with
        // partial pivoting (4 x 4).
        let mut a: [[f64; 5]; 4] = std::array::from_fn(|i| {
            let x = r[i];
            [1.0, x, x * x, x * x * x, shape(x)]
        });
        for k in 0..4 {
            let p = (k..4)
                .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
                .unwrap_or(k);
            a.swap(k, p);
            let pivot = a[k];
            for row in a.iter_mut().skip(k + 1) {
                let f = row[k] / pivot[k];
                for (v, p) in row.iter_mut().zip(pivot).skip(k) {
                    *v -= f * p;
                }
            }
        }
        let mut c = [0.0; 4];
        for k in (0..4).rev() {
            let s: f64 = (k + 1..4).map(|j| a[k][j] * c[j]).sum();
            c[k] = (a[k][4] - s) / a[k][k];
        }
        Piece { lo, hi, c }
    };
    [fit(0.0, 1.0), fit(1.0, SUPPORT)]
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

/// Intervals of the column table over `s = q²` in `[0, 4]`.
const COLUMN_INTERVALS: usize = 1024;

/// `F(s)` and `∇²F(s)` tabulated at `s_i = 4 i / 1024` for linear
/// interpolation in `s = q²`, zero beyond the support.
pub struct ColumnTable {
    /// Per interval: `F_i`, `F_{i+1} - F_i`, `L_i`, `L_{i+1} - L_i`; one
    /// extra all-zero entry serves `s >= 4`.
    rows: Box<Rows>,
}

impl ColumnTable {
    fn build() -> ColumnTable {
        let nodes: Vec<(f64, f64)> = (0..=COLUMN_INTERVALS)
            .map(|i| column((4.0 * i as f64 / COLUMN_INTERVALS as f64).sqrt()))
            .collect();
        let rows = Box::new(std::array::from_fn(|i| {
            match (nodes.get(i), nodes.get(i + 1)) {
                (Some(a), Some(b)) => [a.0, b.0 - a.0, a.1, b.1 - a.1],
                _ => [0.0; 4],
            }
        }));
        ColumnTable { rows }
    }

    /// The shared table (built once, in about a millisecond).
    pub fn get() -> &'static ColumnTable {
        static T: OnceLock<ColumnTable> = OnceLock::new();
        T.get_or_init(ColumnTable::build)
    }

    /// `F + c ∇²F` at `s = q²` (0 for `s >= 4`): the pixel average of `F`
    /// over a square of side `a` to fourth order when `c = a² / 24` (both
    /// in units of `h`).
    #[inline(always)]
    pub fn corrected(&self, s: f64, c: f64) -> f64 {
        lookup(&self.rows, s, c)
    }

    /// [`ColumnTable::corrected`] at `s = (u0 + k a)² + v2` for `k` in
    /// `0..out.len()` (the pixel centres of one image row), into `out`;
    /// returns their sum. Four pixels at a time with AVX2 gathers where the
    /// processor has them (the same values to rounding: fused multiply-adds).
    pub fn corrected_row(&self, out: &mut [f64], row: (f64, f64, f64), c: f64) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the processor has the features the function is
            // compiled for (checked just above).
            return unsafe { corrected_row_avx2(&self.rows, out, row, c) };
        }
        corrected_row_scalar(&self.rows, out, row, c)
    }
}

/// The table rows of [`ColumnTable`].
type Rows = [[f64; 4]; COLUMN_INTERVALS + 1];

/// [`ColumnTable::corrected`] at `s = q²` from the table's rows.
#[inline(always)]
fn lookup(rows: &Rows, s: f64, c: f64) -> f64 {
    let t = s * (COLUMN_INTERVALS as f64 / 4.0);
    // Through u32: the conversions between f64 and u32 are single
    // instructions, those of usize are not.
    let i = (t as u32).min(COLUMN_INTERVALS as u32);
    let f = t - f64::from(i);
    let r = &rows[i as usize];
    (r[0] + c * r[2]) + f * (r[1] + c * r[3])
}

/// [`ColumnTable::corrected_row`], one pixel at a time. Not inlined: as a
/// leaf of its own its loop keeps every value in a register.
#[inline(never)]
fn corrected_row_scalar(rows: &Rows, out: &mut [f64], (u0, a, v2): (f64, f64, f64), c: f64) -> f64 {
    let mut sum = 0.0;
    for (k, o) in out.iter_mut().enumerate() {
        let u = u0 + k as u32 as f64 * a;
        *o = lookup(rows, u * u + v2, c);
        sum += *o;
    }
    sum
}

/// [`ColumnTable::corrected_row`], four pixels at a time: the four table
/// entries of each pixel by AVX2 gathers.
///
/// # Safety
/// The processor must support AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn corrected_row_avx2(
    rows: &Rows,
    out: &mut [f64],
    (u0, a, v2): (f64, f64, f64),
    c: f64,
) -> f64 {
    use std::arch::x86_64::*;
    let base = rows.as_ptr().cast::<f64>();
    let scale = _mm256_set1_pd(COLUMN_INTERVALS as f64 / 4.0);
    let top = _mm256_set1_pd(COLUMN_INTERVALS as f64);
    let (vc, vv2, va) = (_mm256_set1_pd(c), _mm256_set1_pd(v2), _mm256_set1_pd(a));
    let lanes = _mm256_set_pd(3.0, 2.0, 1.0, 0.0);
    // F + c ∇²F at the pixels k..k + 4 of the row.
    let four = |k: usize| {
        let k = _mm256_add_pd(_mm256_set1_pd(k as u32 as f64), lanes);
        let u = _mm256_fmadd_pd(k, va, _mm256_set1_pd(u0));
        // t = s * 256 in [0, 1024]: the index in i32 is exact.
        let t = _mm256_min_pd(_mm256_mul_pd(_mm256_fmadd_pd(u, u, vv2), scale), top);
        let ti = _mm256_cvttpd_epi32(t);
        let f = _mm256_sub_pd(t, _mm256_cvtepi32_pd(ti));
        let idx = _mm_slli_epi32::<2>(ti);
        // SAFETY: every index is at most COLUMN_INTERVALS, a row of the
        // table, and the offsets 0..4 stay inside that row.
        let (f0, d0, l0, d1) = unsafe {
            (
                _mm256_i32gather_pd::<8>(base, idx),
                _mm256_i32gather_pd::<8>(base.add(1), idx),
                _mm256_i32gather_pd::<8>(base.add(2), idx),
                _mm256_i32gather_pd::<8>(base.add(3), idx),
            )
        };
        _mm256_fmadd_pd(f, _mm256_fmadd_pd(vc, d1, d0), _mm256_fmadd_pd(vc, l0, f0))
    };
    let mut acc = _mm256_setzero_pd();
    let (body, tail) = out.split_at_mut(out.len() / 4 * 4);
    for (k, o) in body.chunks_exact_mut(4).enumerate() {
        let v = four(4 * k);
        // SAFETY: `o` is a chunk of four f64.
        unsafe { _mm256_storeu_pd(o.as_mut_ptr(), v) };
        acc = _mm256_add_pd(acc, v);
    }
    let mut sums = [0.0; 4];
    // SAFETY: `sums` holds four f64.
    unsafe { _mm256_storeu_pd(sums.as_mut_ptr(), acc) };
    let mut sum = sums.iter().sum::<f64>();
    if !tail.is_empty() {
        // The last one to three pixels: four computed, the ones inside the
        // row kept.
        let mut last = [0.0; 4];
        // SAFETY: `last` holds four f64.
        unsafe { _mm256_storeu_pd(last.as_mut_ptr(), four(body.len())) };
        tail.copy_from_slice(&last[..tail.len()]);
        sum += tail.iter().sum::<f64>();
    }
    sum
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
        let cell = |i: usize, j: usize| {
            let mut s = 0.0;
            for &(x, wx) in &gauss {
                let u = centre(i) + 0.5 * d * x;
                for &(y, wy) in &gauss {
                    let v = centre(j) + 0.5 * d * y;
                    s += wx * wy * col.corrected(u * u + v * v, 0.0);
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
    pub fn coord(u: f64) -> (usize, f64) {
        let t = (u.clamp(-SUPPORT, SUPPORT) + SUPPORT) * (CORNER_CELLS as f64 / (2.0 * SUPPORT));
        let i = (t as usize).min(CORNER_CELLS - 1);
        (i, t - i as f64)
    }

    /// `G` at table coordinates `(x, y)` from [`CornerTable::coord`],
    /// bilinear.
    #[inline(always)]
    pub fn at(&self, (i, fx): (usize, f64), (j, fy): (usize, f64)) -> f64 {
        let w = CORNER_CELLS + 1;
        let k = j * w + i;
        let lo = self.g[k] + fx * (self.g[k + 1] - self.g[k]);
        let hi = self.g[k + w] + fx * (self.g[k + w + 1] - self.g[k + w]);
        lo + fy * (hi - lo)
    }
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
        // Rows of 1 to 85 pixels (every length modulo four), crossing the
        // support's edge, on the dispatched path (AVX2 where there is
        // one) and the plain one, against the table one value at a time.
        let t = ColumnTable::get();
        let f0 = column(0.0).0;
        let cases = [
            (-2.1, 0.05, 0.0, 1e-4, 85),
            (-1.3, 0.25, 1.7, 2.6e-3, 11),
            (-0.4, 0.11, 3.99, 5e-4, 3),
            (0.7, 0.3, 0.5, 0.0, 1),
            (-1.9, 0.2, 0.01, 1e-3, 22),
        ];
        for (u0, a, v2, c, n) in cases {
            let (mut fast, mut plain) = (vec![0.0; n], vec![0.0; n]);
            let sum = t.corrected_row(&mut fast, (u0, a, v2), c);
            let plain_sum = corrected_row_scalar(&t.rows, &mut plain, (u0, a, v2), c);
            for k in 0..n {
                let u = u0 + k as f64 * a;
                let want = t.corrected(u * u + v2, c);
                assert!(
                    (fast[k] - want).abs() < 1e-14 * f0,
                    "{u0} {a} {v2}, pixel {k}"
                );
                assert!(
                    (plain[k] - want).abs() < 1e-15 * f0,
                    "{u0} {a} {v2}, pixel {k}"
                );
            }
            assert!((sum - fast.iter().sum::<f64>()).abs() < 1e-13 * f0);
            assert!((plain_sum - plain.iter().sum::<f64>()).abs() < 1e-13 * f0);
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
        let at = |u: f64, v: f64| g.at(CornerTable::coord(u), CornerTable::coord(v));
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
