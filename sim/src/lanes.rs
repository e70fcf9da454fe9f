//! Numbers that the pair terms of the kernel (Eq. 2), the viscosity
//! (Eq. 4-6), the force loop (Eq. 1) and the density sums (Eq. A8) are
//! written for once: one `f64`, or (on x86-64 processors with AVX2) four
//! pairs at a time in a vector register, with the same IEEE operations in
//! the same order in every lane, so that both give the same bits. No
//! operation fuses a multiply and an add.

use std::ops::{Add, Div, Mul, Neg, Sub};

mod sealed {
    pub trait Sealed {}
}

/// One or several `f64` lanes with the arithmetic the pair terms need.
/// Every operation is the correctly rounded IEEE one, lane by lane.
/// Implemented for `f64` and, inside the crate, for a vector of four.
pub trait Lanes:
    sealed::Sealed
    + Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// The larger of `self` and `other` (neither NaN).
    fn max(self, other: Self) -> Self;
    /// The smaller of `self` and `other` (neither NaN).
    fn min(self, other: Self) -> Self;
    /// Absolute value (the sign bit cleared).
    fn abs(self) -> Self;
    /// 1 where `self < other`, else 0: a factor to multiply by, where a
    /// branch on an unpredictable comparison would cost more.
    fn lt(self, other: Self) -> Self;
}

impl sealed::Sealed for f64 {}

impl Lanes for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn min(self, other: Self) -> Self {
        f64::min(self, other)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn lt(self, other: Self) -> Self {
        f64::from(u8::from(self < other))
    }
}

/// Four `f64` lanes in an AVX register. Values of this type exist only
/// inside functions compiled with AVX2 and called after
/// [`has_avx2`] returned true: that is what makes its safe operations
/// sound, so it stays private to the crate.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
pub(crate) struct F64x4(pub(crate) std::arch::x86_64::__m256d);

/// Whether this processor runs the crate's AVX2 code paths (detected once,
/// then a cached load).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

#[cfg(target_arch = "x86_64")]
mod avx {
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    use super::{F64x4, Lanes, sealed};

    // SAFETY (every `unsafe` block below): an `F64x4` exists only where
    // the processor has AVX2 (see the type), so its instructions run.

    macro_rules! binary {
        ($trait:ident, $method:ident, $intrinsic:ident) => {
            impl $trait for F64x4 {
                type Output = F64x4;
                #[inline(always)]
                fn $method(self, other: F64x4) -> F64x4 {
                    F64x4(unsafe { $intrinsic(self.0, other.0) })
                }
            }
        };
    }
    binary!(Add, add, _mm256_add_pd);
    binary!(Sub, sub, _mm256_sub_pd);
    binary!(Mul, mul, _mm256_mul_pd);
    binary!(Div, div, _mm256_div_pd);

    impl Neg for F64x4 {
        type Output = F64x4;
        #[inline(always)]
        fn neg(self) -> F64x4 {
            F64x4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
        }
    }

    impl sealed::Sealed for F64x4 {}

    impl F64x4 {
        /// The four lanes, in order.
        #[inline(always)]
        pub(crate) fn to_array(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            // SAFETY: an `F64x4` exists only where AVX2 is there; `out`
            // holds four values.
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
    }

    impl F64x4 {
        /// The columns of four rows of four values: lane `l` of column
        /// `k` is lane `k` of row `l` (a 4 x 4 transpose in eight
        /// shuffles), so that fields stored side by side in each of four
        /// structs become one register per field.
        #[inline(always)]
        pub(crate) fn transpose(rows: [F64x4; 4]) -> [F64x4; 4] {
            let [a, b, c, d] = rows.map(|r| r.0);
            unsafe {
                let (ab_lo, ab_hi) = (_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b));
                let (cd_lo, cd_hi) = (_mm256_unpacklo_pd(c, d), _mm256_unpackhi_pd(c, d));
                [
                    F64x4(_mm256_permute2f128_pd::<0x20>(ab_lo, cd_lo)),
                    F64x4(_mm256_permute2f128_pd::<0x20>(ab_hi, cd_hi)),
                    F64x4(_mm256_permute2f128_pd::<0x31>(ab_lo, cd_lo)),
                    F64x4(_mm256_permute2f128_pd::<0x31>(ab_hi, cd_hi)),
                ]
            }
        }
    }

    impl Lanes for F64x4 {
        #[inline(always)]
        fn splat(x: f64) -> Self {
            F64x4(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            F64x4(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn max(self, other: Self) -> Self {
            F64x4(unsafe { _mm256_max_pd(self.0, other.0) })
        }
        #[inline(always)]
        fn min(self, other: Self) -> Self {
            F64x4(unsafe { _mm256_min_pd(self.0, other.0) })
        }
        #[inline(always)]
        fn abs(self) -> Self {
            F64x4(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
        }
        #[inline(always)]
        fn lt(self, other: Self) -> Self {
            F64x4(unsafe {
                _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, other.0),
                    _mm256_set1_pd(1.0),
                )
            })
        }
    }
}
