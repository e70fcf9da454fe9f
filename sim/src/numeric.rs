//! Numerical tools of the scenes' reference solutions: the Gamma function,
//! the exponentially scaled modified Bessel function `e^-z I_nu(z)` (the
//! viscous ring's Green's function, [`crate::scene::ring`]), and a
//! golden-section search for the maximum of a function of one variable
//! (the ring's maximum-likelihood fit).

use std::f64::consts::PI;

/// `Gamma(nu + 1)` for `nu >= 0` by the Lanczos approximation (g = 7,
/// 9 terms; relative error below 1e-13).
pub fn gamma_plus_one(nu: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    // Gamma(z + 1) = sqrt(2 pi) t^(z + 1/2) e^-t A(z), t = z + g + 1/2.
    let z = nu;
    let a = C[1..]
        .iter()
        .enumerate()
        .fold(C[0], |s, (k, &c)| s + c / (z + k as f64 + 1.0));
    let t = z + G + 0.5;
    (2.0 * PI).sqrt() * t.powf(z + 0.5) * (-t).exp() * a
}

/// The exponentially scaled modified Bessel function `e^-z I_nu(z)` for
/// `nu >= 0`, `z > 0`: the power series below `z = 30`, the asymptotic
/// expansion above. Scaled so that the Green's function of a ring can be
/// evaluated at large `z` without overflow.
pub fn bessel_i_scaled(nu: f64, z: f64) -> f64 {
    if z < 30.0 {
        let y = 0.25 * z * z;
        let mut term = (0.5 * z).powf(nu) / gamma_plus_one(nu);
        let mut sum = term;
        let mut k = 0.0;
        while term > 1e-17 * sum {
            k += 1.0;
            term *= y / (k * (k + nu));
            sum += term;
        }
        sum * (-z).exp()
    } else {
        let mu = 4.0 * nu * nu;
        let mut term = 1.0;
        let mut sum = 1.0;
        for k in 1..20 {
            let kf = k as f64;
            let odd = 2.0 * kf - 1.0;
            term *= -(mu - odd * odd) / (kf * 8.0 * z);
            sum += term;
            if term.abs() < 1e-16 * sum.abs() {
                break;
            }
        }
        sum / (2.0 * PI * z).sqrt()
    }
}

/// The point of `[a, b]` where `f` is largest, to within `tol`, by
/// golden-section search; `f` must be unimodal on `[a, b]`.
pub fn golden_section_max(f: impl Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> f64 {
    let (mut a, mut b) = (a, b);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > tol {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `(nu, z, e^-z I_nu(z))` rounded to f64, from mpmath 1.3 (`exp(-z) *
    /// besseli(nu, z)` at 30 digits); the integer orders agree with
    /// Abramowitz & Stegun Table 9.8 to its 10 digits.
    const BESSEL: [(f64, f64, f64); 12] = [
        (0.0, 1.0, 0.465_759_607_593_640_43),
        (1.0, 1.0, 0.207_910_415_349_708_44),
        (0.0, 10.0, 0.127_833_337_163_428_6),
        (1.0, 10.0, 0.121_262_681_384_455_52),
        (2.0, 5.0, 0.117_951_905_831_511_41),
        (0.25, 0.1, 0.472_998_945_383_004_9),
        (0.25, 2.0, 0.298_191_598_787_902_13),
        (0.25, 29.0, 0.074_325_895_888_610_42),
        (0.25, 31.0, 0.071_872_795_242_271_58),
        (0.25, 100.0, 0.039_931_835_556_842_86),
        (0.25, 1000.0, 0.012_616_845_975_937_636),
        (0.0, 50.0, 0.056_561_626_647_454_19),
    ];

    #[test]
    fn bessel_matches_tabulated_values_on_both_branches() {
        for (nu, z, exact) in BESSEL {
            let got = bessel_i_scaled(nu, z);
            assert!(
                (got / exact - 1.0).abs() < 1e-12,
                "nu = {nu}, z = {z}: {got} vs {exact}"
            );
        }
    }

    #[test]
    fn bessel_matches_the_closed_form_for_order_one_half() {
        // I_{1/2}(z) = sqrt(2 / (pi z)) sinh z.
        for z in [0.01, 0.5, 3.0, 17.0, 29.9, 30.1, 80.0, 400.0] {
            let exact = (2.0 / (PI * z)).sqrt() * 0.5 * (1.0 - (-2.0 * z).exp());
            let got = bessel_i_scaled(0.5, z);
            assert!(
                (got / exact - 1.0).abs() < 1e-12,
                "z = {z}: {got} vs {exact}"
            );
        }
        // Series and asymptotic branches agree for order 1/4 where they meet.
        let mu = 0.25f64;
        let series_at_40 = {
            let y = 400.0;
            let mut t = 20f64.powf(mu) / gamma_plus_one(mu);
            let mut s = t;
            for k in 1..200 {
                t *= y / (k as f64 * (k as f64 + mu));
                s += t;
            }
            s * (-40f64).exp()
        };
        assert!((bessel_i_scaled(mu, 40.0) / series_at_40 - 1.0).abs() < 1e-12);
        assert!((gamma_plus_one(0.25) - 0.906_402_477_055_477).abs() < 1e-13);
    }

    #[test]
    fn gamma_matches_tabulated_values() {
        // Gamma(nu + 1): 1, Gamma(5/4) (mpmath, rounded to f64), sqrt(pi)/2,
        // 3 sqrt(pi)/4, 15 sqrt(pi)/8, 10!.
        let sqrt_pi = PI.sqrt();
        for (nu, exact) in [
            (0.0, 1.0),
            (0.25, 0.906_402_477_055_477),
            (0.5, 0.5 * sqrt_pi),
            (1.5, 0.75 * sqrt_pi),
            (2.5, 1.875 * sqrt_pi),
            (10.0, 3_628_800.0),
        ] {
            let got = gamma_plus_one(nu);
            assert!(
                (got / exact - 1.0).abs() < 1e-13,
                "nu = {nu}: {got} vs {exact}"
            );
        }
    }

    #[test]
    fn golden_section_finds_known_maxima() {
        // sin x on [0, 3]: pi/2; x e^-x on [0, 10]: 1; a parabola peaked
        // at -0.3. Near a maximum f changes by f'' dx^2 / 2, below the
        // rounding of f once dx < sqrt(2 eps |f| / |f''|), about 2e-8
        // here: the position is found to within 1e-7 whatever `tol`.
        let x = golden_section_max(f64::sin, 0.0, 3.0, 1e-9);
        assert!((x - 0.5 * PI).abs() < 1e-7, "{x}");
        let x = golden_section_max(|x| x * (-x).exp(), 0.0, 10.0, 1e-9);
        assert!((x - 1.0).abs() < 1e-7, "{x}");
        let x = golden_section_max(|x| -(x + 0.3) * (x + 0.3), -2.0, 5.0, 1e-9);
        assert!((x + 0.3).abs() < 1e-7, "{x}");
        // A coarse tolerance bounds the error by the final bracket.
        let x = golden_section_max(f64::sin, 0.0, 3.0, 1e-3);
        assert!((x - 0.5 * PI).abs() < 1e-3, "{x}");
    }
}
