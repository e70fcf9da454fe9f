//! The M4 cubic-spline smoothing kernel truncated at `2h` (Eq. 2).
//!
//! `W(r, h) = sigma_d / h^d f(q)`, `q = r / h`, with the dimensionless shape
//!
//! ```text
//! f(q) = 1/4 (2 - q)^3 - (1 - q)^3   for 0 <= q < 1
//!        1/4 (2 - q)^3               for 1 <= q < 2
//!        0                           for q >= 2
//! ```
//!
//! and `sigma_d = 2/3, 10/(7 pi), 1/pi` in `d = 1, 2, 3` dimensions.

use std::f64::consts::PI;

use crate::lanes::Lanes;

/// Support radius of the kernel in units of `h`: `W = 0` for `q >= 2` (Eq. 2).
pub const SUPPORT: f64 = 2.0;

/// Number of spatial dimensions of the kernel, fixing its normalisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dimension {
    /// One dimension, `sigma = 2/3`.
    One,
    /// Two dimensions, `sigma = 10 / (7 pi)`.
    Two,
    /// Three dimensions, `sigma = 1 / pi` (the paper's case).
    Three,
}

impl Dimension {
    /// The dimension as a number, `d`.
    pub fn d(self) -> i32 {
        match self {
            Dimension::One => 1,
            Dimension::Two => 2,
            Dimension::Three => 3,
        }
    }

    /// The normalisation constant `sigma_d` of Eq. 2.
    pub fn sigma(self) -> f64 {
        match self {
            Dimension::One => 2.0 / 3.0,
            Dimension::Two => 10.0 / (7.0 * PI),
            Dimension::Three => 1.0 / PI,
        }
    }
}

/// `inner` where `q < 1`, else `outer`, by arithmetic rather than a
/// branch (`outer` must be finite): the pair loops see `q` in no
/// predictable order, and a mispredicted branch costs more than the
/// evaluation of both pieces. Either piece times zero is zero, so the
/// result is the chosen piece exactly (beyond the support, where `outer`
/// is zero, possibly with a negative sign).
#[inline(always)]
fn blend<L: Lanes>(q: L, inner: L, outer: L) -> L {
    let m = q.lt(L::splat(1.0));
    m * inner + (L::splat(1.0) - m) * outer
}

/// The dimensionless kernel shape `f(q)` of Eq. 2 (without `sigma / h^d`),
/// without a branch: `1/4 a^3 - b^3` with `a = max(2 - q, 0)` and
/// `b = max(1 - q, 0)` is each piece of Eq. 2 exactly. For one `q` or
/// several at once ([`Lanes`]).
#[inline(always)]
pub fn shape<L: Lanes>(q: L) -> L {
    let a = (L::splat(2.0) - q).max(L::splat(0.0));
    let b = (L::splat(1.0) - q).max(L::splat(0.0));
    L::splat(0.25) * a * a * a - b * b * b
}

/// The derivative `df/dq` of the shape of Eq. 2.
#[inline(always)]
pub fn shape_derivative<L: Lanes>(q: L) -> L {
    let a = (L::splat(2.0) - q).max(L::splat(0.0));
    blend(
        q,
        q * (L::splat(-3.0) + L::splat(2.25) * q),
        L::splat(-0.75) * a * a,
    )
}

/// `(df/dq) / q`, finite at `q = 0` (where it is `-3`), so that the kernel
/// gradient `grad W = sigma / h^(d+2) (f'(q)/q) r_vec` needs no division by
/// `r`; for one `q` or several at once ([`Lanes`]).
#[inline(always)]
pub fn shape_derivative_over_q<L: Lanes>(q: L) -> L {
    let a = (L::splat(2.0) - q).max(L::splat(0.0));
    blend(
        q,
        L::splat(-3.0) + L::splat(2.25) * q,
        L::splat(-0.75) * a * a / q.max(L::splat(1.0)),
    )
}

/// The cubic-spline kernel of Eq. 2 in a given number of dimensions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CubicSpline {
    dim: Dimension,
}

impl CubicSpline {
    /// The kernel in `dim` dimensions.
    pub fn new(dim: Dimension) -> Self {
        CubicSpline { dim }
    }

    /// The three-dimensional kernel used by the simulator.
    pub fn three_d() -> Self {
        CubicSpline::new(Dimension::Three)
    }

    /// The dimension the kernel is normalised for.
    pub fn dimension(&self) -> Dimension {
        self.dim
    }

    /// `sigma_d / h^d`, the prefactor of Eq. 2.
    #[inline]
    pub fn norm(&self, h: f64) -> f64 {
        self.dim.sigma() / h.powi(self.dim.d())
    }

    /// `W(r, h)` of Eq. 2, at one `r` or several ([`Lanes`]).
    #[inline(always)]
    pub fn w<L: Lanes>(&self, r: L, h: f64) -> L {
        L::splat(self.norm(h)) * shape(r / L::splat(h))
    }

    /// `dW/dr (r, h) = sigma / h^(d+1) f'(q)` from Eq. 2.
    #[inline]
    pub fn dw_dr(&self, r: f64, h: f64) -> f64 {
        self.norm(h) / h * shape_derivative(r / h)
    }

    /// `(dW/dr) / r`, so that `grad_i W(r_ij, h) = gradient_factor * (r_i - r_j)`;
    /// finite for coincident particles (`r = 0`).
    #[inline]
    pub fn gradient_factor(&self, r: f64, h: f64) -> f64 {
        self.norm(h) / (h * h) * shape_derivative_over_q(r / h)
    }

    /// `dW/dh (r, h) = -sigma / h^(d+1) [d f(q) + q f'(q)]`, the derivative
    /// entering the grad-h term `Omega` of the density iteration (Eq. 3).
    #[inline(always)]
    pub fn dw_dh<L: Lanes>(&self, r: L, h: f64) -> L {
        let q = r / L::splat(h);
        L::splat(-self.norm(h) / h)
            * (L::splat(f64::from(self.dim.d())) * shape(q) + q * shape_derivative(q))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Midpoint-rule sum of `W` over a Cartesian grid of spacing `dx` covering
    /// the support `[-2h, 2h]^d`: an integral that does not use the radial
    /// reduction behind `sigma_d`.
    fn grid_integral(dim: Dimension, h: f64, cells: usize) -> f64 {
        let kernel = CubicSpline::new(dim);
        let dx = 2.0 * SUPPORT * h / cells as f64;
        let coord = |k: usize| -SUPPORT * h + (k as f64 + 0.5) * dx;
        let d = dim.d();
        let ny = if d >= 2 { cells } else { 1 };
        let nz = if d >= 3 { cells } else { 1 };
        let mut sum = 0.0;
        for i in 0..cells {
            for j in 0..ny {
                for k in 0..nz {
                    let x = coord(i);
                    let y = if d >= 2 { coord(j) } else { 0.0 };
                    let z = if d >= 3 { coord(k) } else { 0.0 };
                    sum += kernel.w((x * x + y * y + z * z).sqrt(), h);
                }
            }
        }
        sum * dx.powi(d)
    }

    #[test]
    fn normalised_in_one_two_three_dimensions() {
        // Midpoint rule on a piecewise-cubic integrand: error ~ dx^2, below 1e-4 here.
        assert!((grid_integral(Dimension::One, 0.7, 4000) - 1.0).abs() < 1e-6);
        assert!((grid_integral(Dimension::Two, 1.3, 800) - 1.0).abs() < 1e-5);
        assert!((grid_integral(Dimension::Three, 0.4, 120) - 1.0).abs() < 1e-4);
    }

    #[test]
    fn shape_values_and_continuity() {
        assert_eq!(shape(0.0), 1.0);
        assert_eq!(shape(1.0), 0.25);
        assert_eq!(shape(2.0), 0.0);
        assert_eq!(shape(3.0), 0.0);
        for q in [1.0f64, 2.0] {
            assert!((shape(q - 1e-12) - shape(q + 1e-12)).abs() < 1e-10);
            assert!((shape_derivative(q - 1e-12) - shape_derivative(q + 1e-12)).abs() < 1e-10);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let kernel = CubicSpline::three_d();
        let h = 0.3;
        let eps = 1e-6;
        for k in 1..40 {
            let r = 0.015 * k as f64;
            let fd_r = (kernel.w(r + eps, h) - kernel.w(r - eps, h)) / (2.0 * eps);
            let fd_h = (kernel.w(r, h + eps) - kernel.w(r, h - eps)) / (2.0 * eps);
            let scale = kernel.norm(h) / h;
            assert!(
                (kernel.dw_dr(r, h) - fd_r).abs() < 1e-6 * scale,
                "dW/dr at r={r}"
            );
            assert!(
                (kernel.dw_dh(r, h) - fd_h).abs() < 1e-6 * scale,
                "dW/dh at r={r}"
            );
            let g = kernel.gradient_factor(r, h) * r;
            assert!((g - kernel.dw_dr(r, h)).abs() < 1e-12 * scale);
        }
        assert_eq!(
            kernel.gradient_factor(0.0, h),
            -3.0 * kernel.norm(h) / (h * h)
        );
    }
}
