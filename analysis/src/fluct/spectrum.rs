//! Power spectra of the velocity fluctuations along a ring (Eq. 24,
//! App. A3, Figs. 20-22).
//!
//! On the [`Ring`] of `N_g` points at `(R_s, z_s)` each velocity fluctuation
//! `u_i` (i = R, theta, z; the particles' velocities less the axisymmetric
//! mean flow, [`Ring::fluctuations`]) is interpolated by SPH, and its
//! variation about the ring mean, `u_j = u_i(theta_j) - <u_i>`, is Fourier
//! transformed (rustfft) with the normalisation
//!
//! ```text
//! u_hat_m = (1/N_g) sum_j u_j exp(-2 pi i j m / N_g),    k_m = m / (2 pi R_s),
//! P(k_m)  = 2 |u_hat_m|^2    for 0 < m < N_g / 2,
//! ```
//!
//! (the wavenumber is `k = 1/lambda`, as in the paper), so that by Parseval
//! `sum_m P(k_m)` is the variance of `u` on the ring, less the Nyquist term
//! `|u_hat_{N_g/2}|^2` for even `N_g`. The resolution wavenumber is
//! `k_2 = 1 / h(R_s, z_s)`. Several snapshots give the time-averaged
//! spectrum and its standard deviation over time.
//!
//! The interpolated field is the particles' field smoothed by the kernel:
//! its spectrum is theirs times the kernel's transfer function
//! `T(k) = |W~(2 pi k h)|^2`, `W~` the Fourier transform of the cubic
//! spline (Eq. 2, [`kernel_transfer`]). `T` is 0.47 at `k_2 / 4` and 0.04 at
//! `k_2 / 2`, so that between `k_2 / 4` and `k_2` the slope is the kernel's
//! (white particle noise reads -6 there). The slope `a_2` of `P = P_0 k^a`
//! is therefore fitted in log-log between `k_1` and `k_W`, where `T` falls to
//! [`TRANSFER_MIN`] = 0.9 (`k_W = 0.094 / h`, [`window_top`]); by default
//! `k_1 = k_W / 4` ([`default_k1`]). The spectrum is not divided by `T`:
//! that would be exact only for a field varying along the ring alone, while
//! the one-dimensional spectrum of a three-dimensional field mixes the
//! transfer at every `|k| >= k` (the aliasing of Sect. 6.2); inside the
//! window dividing would change a slope by under 0.1.

use std::f64::consts::PI;

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};

use discdiag_sim::kernel::{Dimension, SUPPORT, shape};

use super::ring::{Ring, RingParams};
use super::{TimeStat, column_stats};
use crate::error::{Error, Result};
use crate::global::fit;
use crate::global::table::{Diagnostic, Table};
use crate::grid::{Particles, Whole};
use crate::param::Param;
use crate::snapshot::Snapshot;

/// Names of the velocity components, in order.
pub const COMPONENTS: [&str; 3] = ["R", "theta", "z"];

/// A one-sided power spectrum of samples on a ring.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RingSpectrum {
    /// Wavenumbers `k_m = m / (2 pi R_s)`, `m = 1 .. N_g/2 - 1` (or `(N_g-1)/2`).
    pub k: Vec<f64>,
    /// `P(k_m) = 2 |u_hat_m|^2`.
    pub p: Vec<f64>,
    /// Variance of the samples about their mean.
    pub variance: f64,
}

/// The one-sided spectrum of the fluctuations of `values` (equally spaced
/// in azimuth on a ring of radius `r`) about their mean (module docs).
pub fn ring_spectrum(values: &[f64], r: f64) -> Result<RingSpectrum> {
    let n = values.len();
    if n < 4 {
        return Err(Error::Diagnostic(format!(
            "a ring spectrum needs at least 4 samples, got {n}"
        )));
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = values.iter().map(|v| Complex::new(v - mean, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let scale = 1.0 / n as f64;
    let m_max = n.div_ceil(2);
    let k = (1..m_max).map(|m| m as f64 / (2.0 * PI * r)).collect();
    let p = buf[1..m_max]
        .iter()
        .map(|c| 2.0 * (c * scale).norm_sqr())
        .collect();
    let variance = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
    Ok(RingSpectrum { k, p, variance })
}

/// Intervals of the quadrature of [`kernel_transfer`] over the kernel's
/// support (even, for Simpson's rule; `q = 1` falls on a node).
const QUADRATURE: usize = 400;

/// The Fourier transform `W~(kappa h)` of the cubic spline (Eq. 2) in three
/// dimensions at the angular wavenumber `kappa`,
/// `4 pi sigma_3 int_0^2 f(q) q^2 sin(kappa h q) / (kappa h q) dq`
/// (Simpson's rule; `W~(0) = 1`).
fn kernel_fourier(kappa_h: f64) -> f64 {
    let dq = SUPPORT / QUADRATURE as f64;
    let integrand = |q: f64| {
        let x = kappa_h * q;
        let sinc = if x == 0.0 { 1.0 } else { x.sin() / x };
        shape(q) * q * q * sinc
    };
    let sum: f64 = (0..=QUADRATURE)
        .map(|i| {
            let w = match i {
                0 => 1.0,
                i if i == QUADRATURE => 1.0,
                i if i % 2 == 1 => 4.0,
                _ => 2.0,
            };
            w * integrand(i as f64 * dq)
        })
        .sum();
    4.0 * PI * Dimension::Three.sigma() * sum * dq / 3.0
}

/// The kernel's transfer function `|W~(2 pi k h)|^2` at `k h` (`k = 1/lambda`,
/// as the spectrum's): the factor by which SPH interpolation with the
/// smoothing length `h` multiplies the power of a field at wavenumber `k`.
pub fn kernel_transfer(kh: f64) -> f64 {
    kernel_fourier(2.0 * PI * kh).powi(2)
}

/// The slope fit keeps the wavenumbers where [`kernel_transfer`] is at least
/// this.
pub const TRANSFER_MIN: f64 = 0.9;

/// How the slope is fitted, as the outputs state it.
pub const FIT_METHOD: &str = "a_2 fitted over k_1 <= k <= k_W, where the kernel transfer \
     |W~(2 pi k h)|^2 >= 0.9; P not divided by the transfer";

/// `k_W h`: where [`kernel_transfer`] falls to [`TRANSFER_MIN`] (0.0942),
/// by bisection (the transfer decreases monotonically up to `k h = 0.5`).
pub fn window_top() -> f64 {
    let (mut lo, mut hi) = (0.0, 0.5);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if kernel_transfer(mid) > TRANSFER_MIN {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The default `k_1` of the slope fit: `k_W / 4`, two octaves below the top
/// of the window, with `k_2 = 1/h` averaged over the snapshots as
/// [`average()`] takes it.
pub fn default_k1(snaps: &[SnapshotSpectrum]) -> Result<f64> {
    if snaps.is_empty() {
        return Err(Error::Diagnostic(
            "a spectrum needs at least one snapshot".into(),
        ));
    }
    let k2 = snaps.iter().map(|s| 1.0 / s.h).sum::<f64>() / snaps.len() as f64;
    Ok(0.25 * window_top() * k2)
}

/// Parameters of the spectrum diagnostic.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Params {
    /// The ring.
    pub ring: RingParams,
    /// Fit the slope `a_2` of each component between this `k_1` and `k_W`
    /// (module docs).
    pub fit_k1: Option<f64>,
}

/// The spectra of one snapshot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotSpectrum {
    /// Snapshot time.
    pub time: f64,
    /// `h(R_s, z_s)`, the mean smoothing length of the ring points.
    pub h: f64,
    /// Spectra of `u_R`, `u_theta`, `u_z`.
    pub components: [RingSpectrum; 3],
}

/// Lays the ring on `snap`, interpolates the velocity fluctuations and
/// returns the spectrum of each component (needs `vx vy vz`).
pub fn snapshot_spectrum(snap: &Snapshot, ring: &RingParams) -> Result<SnapshotSpectrum> {
    snapshot_spectrum_in(&Whole, snap, ring)
}

/// [`snapshot_spectrum`] of the snapshot whose particles `parts` holds,
/// `snap` being this process's part of them ([`Ring::build_in`]).
pub fn snapshot_spectrum_in(
    parts: &dyn Particles,
    snap: &Snapshot,
    ring: &RingParams,
) -> Result<SnapshotSpectrum> {
    for c in ["vx", "vy", "vz"] {
        if !snap.has(c) {
            return Err(Error::MissingColumn(c.into()));
        }
    }
    on_ring(snap, &Ring::build_in(parts, snap, ring)?)
}

/// The spectra of the velocity fluctuations on a ring already laid on
/// `snap` (so that one ring serves the spectra and the PDFs of a snapshot).
pub fn on_ring(snap: &Snapshot, ring: &Ring) -> Result<SnapshotSpectrum> {
    let v = ring.fluctuations(snap)?;
    let [a, b, c] = &v;
    Ok(SnapshotSpectrum {
        time: snap.meta.time,
        h: ring.h_mean(),
        components: [
            ring_spectrum(a, ring.r)?,
            ring_spectrum(b, ring.r)?,
            ring_spectrum(c, ring.r)?,
        ],
    })
}

/// The fitted slope `a_2` of `P = P_0 k^a` of one component over `k_1 <= k <= k_W`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Slope {
    /// Component (`R`, `theta`, `z`).
    pub component: &'static str,
    /// Slope `a_2`.
    pub slope: f64,
    /// Its error.
    pub slope_err: f64,
    /// chi^2 per degree of freedom of the fit.
    pub chi2_red: f64,
    /// Number of wavenumbers fitted.
    pub n: usize,
}

/// The time-averaged power spectra along a ring.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct Spectrum {
    /// Ring radius `R_s`.
    pub R: f64,
    /// Ring height `z_s`.
    pub z: f64,
    /// Number of ring points `N_g`.
    pub points: usize,
    /// Snapshot times.
    pub times: Vec<f64>,
    /// `h(R_s, z_s)` over time.
    pub h: TimeStat,
    /// The resolution wavenumber `k_2 = 1/h` over time.
    pub k2: TimeStat,
    /// Variance of `u_R`, `u_theta`, `u_z` on the ring, over time.
    pub variance: [TimeStat; 3],
    /// Wavenumbers `k_m`.
    pub k: Vec<f64>,
    /// `P_R`, `P_theta`, `P_z` (mean and standard deviation over time) at each `k`.
    pub P: [Vec<TimeStat>; 3],
    /// The kernel's transfer function `|W~(2 pi k h)|^2` at each `k`, with
    /// `h = 1 / k_2` ([`kernel_transfer`]; `P` is not divided by it).
    pub transfer: Vec<f64>,
    /// `k_1` of the slope fit, when asked.
    pub fit_k1: Option<f64>,
    /// `k_W`, the top of the slope fit, where the transfer falls to
    /// [`TRANSFER_MIN`], when a fit is asked.
    pub fit_k_max: Option<f64>,
    /// How the slope is fitted ([`FIT_METHOD`]), when a fit is asked.
    pub fit_method: Option<&'static str>,
    /// The slopes `a_2` of `R`, `theta`, `z` between `k_1` and `k_W`, when
    /// asked; `None` for a component with power at fewer than two of those
    /// wavenumbers (e.g. `u_z` of a flow without vertical motion).
    pub slopes: Option<Vec<Option<Slope>>>,
}

/// Time average of per-snapshot spectra (all of one ring), with the slope
/// fit when `params.fit_k1` is set.
pub fn average(snaps: &[SnapshotSpectrum], params: &Params) -> Result<Spectrum> {
    let first = snaps
        .first()
        .ok_or_else(|| Error::Diagnostic("a spectrum needs at least one snapshot".into()))?;
    let k = first.components[0].k.clone();
    if let Some(s) = snaps.iter().find(|s| s.components[0].k != k) {
        return Err(Error::Diagnostic(format!(
            "the snapshot at t = {} was sampled on a different ring",
            s.time
        )));
    }
    let hs: Vec<f64> = snaps.iter().map(|s| s.h).collect();
    let k2s: Vec<f64> = hs.iter().map(|h| 1.0 / h).collect();
    let per =
        |c: usize| -> Vec<Vec<f64>> { snaps.iter().map(|s| s.components[c].p.clone()).collect() };
    let var = |c: usize| -> TimeStat {
        TimeStat::of(
            &snaps
                .iter()
                .map(|s| s.components[c].variance)
                .collect::<Vec<_>>(),
        )
    };
    let p = [
        column_stats(&per(0)),
        column_stats(&per(1)),
        column_stats(&per(2)),
    ];
    let k2 = TimeStat::of(&k2s);
    let k_w = window_top() * k2.mean;
    let slopes = params
        .fit_k1
        .map(|k1| {
            (0..3)
                .map(|c| fit_slope(&k, &p[c], k1, k_w, snaps.len(), COMPONENTS[c]))
                .collect::<Result<Vec<Option<Slope>>>>()
        })
        .transpose()?;
    let transfer = k.iter().map(|k| kernel_transfer(k / k2.mean)).collect();
    Ok(Spectrum {
        R: params.ring.r,
        z: params.ring.z,
        points: params.ring.points,
        times: snaps.iter().map(|s| s.time).collect(),
        h: TimeStat::of(&hs),
        k2,
        variance: [var(0), var(1), var(2)],
        k,
        P: p,
        transfer,
        fit_k1: params.fit_k1,
        fit_k_max: params.fit_k1.map(|_| k_w),
        fit_method: params.fit_k1.map(|_| FIT_METHOD),
        slopes,
    })
}

/// Power below this fraction of the largest is FFT rounding (the relative
/// precision squared), not signal: e.g. the odd modes that a
/// point-symmetric particle set (a disc set up in mirrored pairs) cancels
/// exactly.
pub const ROUNDING: f64 = 1e-24;

/// Least-squares slope of `ln P` against `ln k` over `k1 <= k <= k_w`, over
/// the wavenumbers with power above rounding (`None` with fewer than two
/// of them). Each
/// periodogram value of one snapshot is exponentially distributed, so
/// `ln P` has the standard deviation `pi / sqrt(6)`, divided by `sqrt(n)`
/// for the mean of `n` snapshots: the weight of every point.
fn fit_slope(
    k: &[f64],
    p: &[TimeStat],
    k1: f64,
    k_w: f64,
    n_snap: usize,
    component: &'static str,
) -> Result<Option<Slope>> {
    if !(k1.is_finite() && k1 > 0.0 && k1 < k_w) {
        return Err(Error::param(
            Param::FitSlope,
            format!(
                "the slope fit's k_1 = {k1} must be positive and below k_W = {k_w:.4}, where the \
                 kernel transfer |W~(2 pi k h)|^2 falls to {TRANSFER_MIN}"
            ),
        ));
    }
    let p_max = p.iter().map(|p| p.mean).fold(0.0, f64::max);
    let (lx, ly): (Vec<f64>, Vec<f64>) = k
        .iter()
        .zip(p)
        .filter(|(k, p)| **k >= k1 && **k <= k_w && p.mean > ROUNDING * p_max)
        .map(|(k, p)| (k.ln(), p.mean.ln()))
        .unzip();
    if lx.len() < 2 {
        return Ok(None);
    }
    let sigma = vec![PI / 6f64.sqrt() / (n_snap as f64).sqrt(); lx.len()];
    let f = fit::line(&lx, &ly, &sigma).map_err(|e| {
        Error::Diagnostic(format!(
            "slope of P_{component} between k_1 = {k1} and k_W = {k_w:.4}: {e}"
        ))
    })?;
    Ok(Some(Slope {
        component,
        slope: f.slope,
        slope_err: f.slope_err,
        chi2_red: f.chi2_red,
        n: f.n,
    }))
}

impl Diagnostic for Spectrum {
    /// Columns `k, P_R, P_theta, P_z`, their standard deviations over
    /// time `P_R_std, P_theta_std, P_z_std`, and the kernel's `transfer`.
    fn table(&self) -> Table {
        let mut t = Table::default().f64("k", self.k.clone());
        for (c, name) in COMPONENTS.iter().enumerate() {
            t = t.f64(
                &format!("P_{name}"),
                self.P[c].iter().map(|s| s.mean).collect(),
            );
        }
        for (c, name) in COMPONENTS.iter().enumerate() {
            t = t.f64(
                &format!("P_{name}_std"),
                self.P[c].iter().map(|s| s.std).collect(),
            );
        }
        t.f64("transfer", self.transfer.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pure_mode_has_power_a_squared_over_two_at_its_wavenumber() {
        let (n, r, m0, a) = (256, 2.0, 7, 0.3);
        let v: Vec<f64> = (0..n)
            .map(|j| 1.5 + a * (m0 as f64 * std::f64::consts::TAU * j as f64 / n as f64).cos())
            .collect();
        let s = ring_spectrum(&v, r).unwrap();
        assert_eq!(s.k.len(), n / 2 - 1);
        let peak = (0..s.p.len())
            .max_by(|&i, &j| s.p[i].total_cmp(&s.p[j]))
            .unwrap();
        assert!((s.k[peak] - m0 as f64 / (2.0 * PI * r)).abs() < 1e-12);
        assert!((s.p[peak] - a * a / 2.0).abs() < 1e-12);
        assert!((s.p.iter().sum::<f64>() - s.variance).abs() < 1e-12);
    }

    #[test]
    fn the_kernel_transfer_against_its_moments_and_the_projected_kernel() {
        // Normalisation: W~(0) = int W d^3r = 1.
        assert!((kernel_fourier(0.0) - 1.0).abs() < 1e-9);
        // W~ = 1 - kappa^2 <r^2> / 6 + O(kappa^4), with
        // <r^2> = 4 int f q^4 dq = 4 (2^8 B(5, 4) / 4 - B(5, 4)) = 0.9 h^2.
        let kappa = 1e-2;
        let curvature = (1.0 - kernel_fourier(kappa)) / (kappa * kappa);
        assert!((curvature - 0.9 / 6.0).abs() < 1e-5, "{curvature}");
        // Projection-slice: W~(kappa) is the cosine transform of the column
        // Sigma(x) = 2 pi sigma int_|x|^2 f(r) r dr, by the midpoint rule.
        let n = 20_000;
        let dr = SUPPORT / n as f64;
        let mut column = vec![0.0; n];
        let mut acc = 0.0;
        for i in (0..n).rev() {
            let r = (i as f64 + 0.5) * dr;
            acc += 2.0 * PI * Dimension::Three.sigma() * shape(r) * r * dr;
            column[i] = acc;
        }
        for kappa in [0.5, 1.5, 3.0, 6.0] {
            let projected: f64 = column
                .iter()
                .enumerate()
                .map(|(i, c)| 2.0 * c * (kappa * i as f64 * dr).cos() * dr)
                .sum();
            let w = kernel_fourier(kappa);
            assert!(
                (w - projected).abs() < 1e-4,
                "kappa h = {kappa}: {w} vs {projected}"
            );
        }
        // The window's top is where the transfer falls to 0.9, below k_2 / 8.
        let top = window_top();
        assert!((kernel_transfer(top) - TRANSFER_MIN).abs() < 1e-12);
        assert!(top > 0.05 && top < 0.125, "{top}");
    }

    #[test]
    fn an_odd_ring_sums_exactly_to_the_variance() {
        let v: Vec<f64> = (0..101).map(|j| ((j * j) % 17) as f64).collect();
        let s = ring_spectrum(&v, 1.0).unwrap();
        assert_eq!(s.p.len(), 50);
        assert!((s.p.iter().sum::<f64>() - s.variance).abs() < 1e-12 * s.variance);
    }

    #[test]
    fn too_few_samples_and_bad_k1_are_errors() {
        assert!(ring_spectrum(&[1.0, 2.0], 1.0).is_err());
        let p = vec![
            TimeStat {
                mean: 1.0,
                std: 0.0
            };
            3
        ];
        assert!(fit_slope(&[1.0, 2.0, 3.0], &p, 5.0, 2.0, 1, "R").is_err());
        let zero = vec![
            TimeStat {
                mean: 0.0,
                std: 0.0
            };
            3
        ];
        assert_eq!(
            fit_slope(&[1.0, 2.0, 3.0], &zero, 0.5, 4.0, 1, "z").unwrap(),
            None
        );
        // P = k^-2 exactly: slope -2.
        let k = [1.0, 2.0, 3.0, 4.0];
        let pl: Vec<TimeStat> = k
            .iter()
            .map(|k: &f64| TimeStat {
                mean: k.powi(-2),
                std: 0.0,
            })
            .collect();
        let f = fit_slope(&k, &pl, 1.0, 4.0, 1, "R").unwrap().unwrap();
        assert!((f.slope + 2.0).abs() < 1e-12 && f.n == 4);
        // Every other mode cancelled to rounding (a mirrored particle set):
        // those are left out, the slope is that of the others.
        let k: Vec<f64> = (1..=8).map(f64::from).collect();
        let alt: Vec<TimeStat> = k
            .iter()
            .map(|k| TimeStat {
                mean: if (*k as usize).is_multiple_of(2) {
                    k.powi(-3)
                } else {
                    1e-40
                },
                std: 0.0,
            })
            .collect();
        let f = fit_slope(&k, &alt, 1.0, 8.0, 1, "R").unwrap().unwrap();
        assert!((f.slope + 3.0).abs() < 1e-12 && f.n == 4);
    }
}
