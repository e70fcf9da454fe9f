//! The vector operations the rows of column-kernel values are written in,
//! for the two lane widths of x86-64: [`Avx2`] (eight `f32` or four `f64` a
//! register) and [`Avx512`] (sixteen or eight), so that one generic
//! function serves both widths.
//!
//! Every method is `#[inline(always)]` and must only be called, directly or
//! through other `#[inline(always)]` functions, from a function compiled
//! with the width's target features (`avx2,fma` or `avx512f`): there it
//! inlines to the instruction it names.

use std::arch::x86_64::*;

/// One lane width: `Ps` holds [`Lanes::N`] `f32`, `Pd` half as many `f64`
/// (the widening of either half of a `Ps`), `Pi` the `i32` of a `Ps`.
///
/// # Safety
/// The methods are only sound on a processor with the width's features.
pub(super) trait Lanes {
    /// `f32` lanes of a `Ps`.
    const N: usize;
    /// `N` × `f32`.
    type Ps: Copy;
    /// `N / 2` × `f64`.
    type Pd: Copy;
    /// `N` × `i32`.
    type Pi: Copy;

    /// The eight values at `p` (32-byte aligned) in lanes `0..8`, the only
    /// lanes [`Lanes::pick`] reads.
    unsafe fn pieces(p: *const f32) -> Self::Ps;
    /// `v` in every lane.
    unsafe fn splat_ps(v: f32) -> Self::Ps;
    /// `0, 1, .. N - 1`.
    unsafe fn iota_ps() -> Self::Ps;
    /// `a + b`.
    unsafe fn add_ps(a: Self::Ps, b: Self::Ps) -> Self::Ps;
    /// `a b + c`, rounded once.
    unsafe fn fmadd_ps(a: Self::Ps, b: Self::Ps, c: Self::Ps) -> Self::Ps;
    /// The lanes of `r` numbered by `i` (each in `0..8`).
    unsafe fn pick(r: Self::Ps, i: Self::Pi) -> Self::Ps;
    /// The biased exponent of each lane of `s` less `bias`, and at least 0.
    unsafe fn exponent_above(s: Self::Ps, bias: i32) -> Self::Pi;
    /// `max(p, 0)` where `s < lim`, 0 elsewhere (and where `s` is NaN).
    unsafe fn inside(p: Self::Ps, s: Self::Ps, lim: Self::Ps) -> Self::Ps;
    /// The lower and upper halves of `p` widened to `f64`.
    unsafe fn split(p: Self::Ps) -> (Self::Pd, Self::Pd);

    /// `v` in every lane.
    unsafe fn splat_pd(v: f64) -> Self::Pd;
    /// `a + b`.
    unsafe fn add_pd(a: Self::Pd, b: Self::Pd) -> Self::Pd;
    /// `d` in lanes below `n`, 0 above.
    unsafe fn first(d: Self::Pd, n: usize) -> Self::Pd;
    /// The sum of the lanes.
    unsafe fn sum_pd(d: Self::Pd) -> f64;
    /// `N / 2` values to `p` (unaligned).
    unsafe fn store_pd(p: *mut f64, d: Self::Pd);
}

/// AVX2 with FMA: 256-bit registers.
pub(super) struct Avx2;

/// AVX-512F: 512-bit registers and mask registers.
pub(super) struct Avx512;

/// The AVX2 mask of the `f64` lanes below `n`.
#[inline(always)]
unsafe fn mask4(n: usize) -> __m256i {
    unsafe { _mm256_cmpgt_epi64(_mm256_set1_epi64x(n as i64), _mm256_set_epi64x(3, 2, 1, 0)) }
}

/// The AVX-512 mask of the `f64` lanes below `n`.
#[inline(always)]
fn mask8(n: usize) -> __mmask8 {
    ((1u32 << n.min(8)) - 1) as __mmask8
}

// SAFETY (all methods of both impls): each is one or a few intrinsics of
// its width's features, which the caller guarantees; pointers are as
// documented on the trait.
impl Lanes for Avx2 {
    const N: usize = 8;
    type Ps = __m256;
    type Pd = __m256d;
    type Pi = __m256i;

    #[inline(always)]
    unsafe fn pieces(p: *const f32) -> __m256 {
        unsafe { _mm256_load_ps(p) }
    }
    #[inline(always)]
    unsafe fn splat_ps(v: f32) -> __m256 {
        unsafe { _mm256_set1_ps(v) }
    }
    #[inline(always)]
    unsafe fn iota_ps() -> __m256 {
        unsafe { _mm256_set_ps(7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.0) }
    }
    #[inline(always)]
    unsafe fn add_ps(a: __m256, b: __m256) -> __m256 {
        unsafe { _mm256_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn fmadd_ps(a: __m256, b: __m256, c: __m256) -> __m256 {
        unsafe { _mm256_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn pick(r: __m256, i: __m256i) -> __m256 {
        unsafe { _mm256_permutevar8x32_ps(r, i) }
    }
    #[inline(always)]
    unsafe fn exponent_above(s: __m256, bias: i32) -> __m256i {
        unsafe {
            _mm256_max_epi32(
                _mm256_sub_epi32(
                    _mm256_srli_epi32::<23>(_mm256_castps_si256(s)),
                    _mm256_set1_epi32(bias),
                ),
                _mm256_setzero_si256(),
            )
        }
    }
    #[inline(always)]
    unsafe fn inside(p: __m256, s: __m256, lim: __m256) -> __m256 {
        unsafe {
            let p = _mm256_max_ps(p, _mm256_setzero_ps());
            _mm256_and_ps(p, _mm256_cmp_ps::<_CMP_LT_OQ>(s, lim))
        }
    }
    #[inline(always)]
    unsafe fn split(p: __m256) -> (__m256d, __m256d) {
        unsafe {
            (
                _mm256_cvtps_pd(_mm256_castps256_ps128(p)),
                _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(p)),
            )
        }
    }
    #[inline(always)]
    unsafe fn splat_pd(v: f64) -> __m256d {
        unsafe { _mm256_set1_pd(v) }
    }
    #[inline(always)]
    unsafe fn add_pd(a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_add_pd(a, b) }
    }
    #[inline(always)]
    unsafe fn first(d: __m256d, n: usize) -> __m256d {
        unsafe { _mm256_and_pd(d, _mm256_castsi256_pd(mask4(n))) }
    }
    #[inline(always)]
    unsafe fn sum_pd(d: __m256d) -> f64 {
        let mut v = [0.0; 4];
        unsafe { _mm256_storeu_pd(v.as_mut_ptr(), d) };
        v.iter().sum()
    }
    #[inline(always)]
    unsafe fn store_pd(p: *mut f64, d: __m256d) {
        unsafe { _mm256_storeu_pd(p, d) }
    }
}

impl Lanes for Avx512 {
    const N: usize = 16;
    type Ps = __m512;
    type Pd = __m512d;
    type Pi = __m512i;

    #[inline(always)]
    unsafe fn pieces(p: *const f32) -> __m512 {
        unsafe { _mm512_castps256_ps512(_mm256_load_ps(p)) }
    }
    #[inline(always)]
    unsafe fn splat_ps(v: f32) -> __m512 {
        unsafe { _mm512_set1_ps(v) }
    }
    #[inline(always)]
    unsafe fn iota_ps() -> __m512 {
        unsafe {
            _mm512_set_ps(
                15.0, 14.0, 13.0, 12.0, 11.0, 10.0, 9.0, 8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0,
                0.0,
            )
        }
    }
    #[inline(always)]
    unsafe fn add_ps(a: __m512, b: __m512) -> __m512 {
        unsafe { _mm512_add_ps(a, b) }
    }
    #[inline(always)]
    unsafe fn fmadd_ps(a: __m512, b: __m512, c: __m512) -> __m512 {
        unsafe { _mm512_fmadd_ps(a, b, c) }
    }
    #[inline(always)]
    unsafe fn pick(r: __m512, i: __m512i) -> __m512 {
        unsafe { _mm512_permutexvar_ps(i, r) }
    }
    #[inline(always)]
    unsafe fn exponent_above(s: __m512, bias: i32) -> __m512i {
        unsafe {
            _mm512_max_epi32(
                _mm512_sub_epi32(
                    _mm512_srli_epi32::<23>(_mm512_castps_si512(s)),
                    _mm512_set1_epi32(bias),
                ),
                _mm512_setzero_si512(),
            )
        }
    }
    #[inline(always)]
    unsafe fn inside(p: __m512, s: __m512, lim: __m512) -> __m512 {
        unsafe {
            let inside = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(s, lim);
            _mm512_maskz_max_ps(inside, p, _mm512_setzero_ps())
        }
    }
    #[inline(always)]
    unsafe fn split(p: __m512) -> (__m512d, __m512d) {
        unsafe {
            let d = _mm512_castps_pd(p);
            (
                _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_castpd512_pd256(d))),
                _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(d))),
            )
        }
    }
    #[inline(always)]
    unsafe fn splat_pd(v: f64) -> __m512d {
        unsafe { _mm512_set1_pd(v) }
    }
    #[inline(always)]
    unsafe fn add_pd(a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_add_pd(a, b) }
    }
    #[inline(always)]
    unsafe fn first(d: __m512d, n: usize) -> __m512d {
        unsafe { _mm512_maskz_mov_pd(mask8(n), d) }
    }
    #[inline(always)]
    unsafe fn sum_pd(d: __m512d) -> f64 {
        let mut v = [0.0; 8];
        unsafe { _mm512_storeu_pd(v.as_mut_ptr(), d) };
        v.iter().sum()
    }
    #[inline(always)]
    unsafe fn store_pd(p: *mut f64, d: __m512d) {
        unsafe { _mm512_storeu_pd(p, d) }
    }
}
