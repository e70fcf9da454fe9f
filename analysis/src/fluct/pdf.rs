//! PDFs on the ring of App. A3 of `ln(rho/<rho>)` and `a_theta/<|a_theta|>`,
//! their skewness `S` and kurtosis `K` (Sect. 3.2 S3, Figs. 23-25), and the
//! log-normal model of Eqs. 25-27.
//!
//! `rho` at each ring point is the Eq. A8 solution; `a_theta` is the SPH
//! interpolation of each particle's azimuthal acceleration (its `ax ay`
//! projected on its own azimuth, so that the radial gravity of the star
//! leaves nothing). A snapshot without accelerations has them computed for the
//! particles near the ring by the simulator's force routine ([`super::accel`])
//! with the artificial viscosity given or recorded in the header, and the
//! result says so. `<.>` is the mean over the ring. `S = m_3 / m_2^(3/2)` and
//! `K = m_4 / m_2^2` are the sample moments about the mean (`K = 3` for a
//! Gaussian: the kurtosis, not the excess).
//!
//! The log-normal comparison: a density whose logarithm is Gaussian with the
//! variance (Eq. 26)
//!
//! ```text
//! sigma_p^2 = ln(1 + b^2 Ma^2),   b = 0.5,
//! ```
//!
//! `Ma` the fluctuation Mach number `sqrt(<|u|^2>) / c_s(R_s)` (Eq. 22, `u`
//! the interpolated velocity fluctuation about the mean flow,
//! [`Ring::fluctuations`], about its ring mean), has the PDF of Eq. 25 in
//! `x = ln(rho/<rho>)` and the skewness and kurtosis of `rho` of Eq. 27:
//!
//! ```text
//! S = (e^s + 2) sqrt(e^s - 1),   K = e^(4s) + 2 e^(3s) + 3 e^(2s) - 3,   s = sigma_p^2.
//! ```
//!
//! Several snapshots give the mean PDF and moments with their standard
//! deviation over time.

use average::Kurtosis;
use polars::prelude::*;
use serde::{Deserialize, Serialize};

use discdiag_sim::kernel::SUPPORT;
use discdiag_sim::viscosity::ArtificialViscosity;

use super::accel;
use super::ring::{ETA, Ring, RingParams};
use super::{TimeStat, column_stats};
use crate::error::{Error, Result};
use crate::global::table::{Diagnostic, Table};
use crate::grid::{self, Axis, Weight};
use crate::meta::{LocallyIsothermal, RadiusGeometry};
use crate::param::Param;
use crate::snapshot::Snapshot;

/// The paper's `b` of Eq. 26.
pub const B: f64 = 0.5;

/// The quantity whose PDF is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// `ln(rho / <rho>)`.
    LnRho,
    /// `a_theta / <|a_theta|>`.
    ATheta,
}

impl Quantity {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::LnRho => "lnrho",
            Quantity::ATheta => "a_theta",
        }
    }
}

/// Sample skewness and kurtosis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Moments {
    /// Skewness `S = m_3 / m_2^(3/2)`.
    pub s: f64,
    /// Kurtosis `K = m_4 / m_2^2` (3 for a Gaussian).
    pub k: f64,
}

/// The skewness and kurtosis of `x` (average's estimators; the kurtosis is
/// its excess plus 3). Fewer than 3 values, or values that do not vary,
/// are an error.
pub fn moments(x: &[f64]) -> Result<Moments> {
    let acc: Kurtosis = x.iter().copied().collect();
    let (s, k) = (acc.skewness(), acc.kurtosis() + 3.0);
    if x.len() < 3 || acc.population_variance() <= 0.0 || !(s.is_finite() && k.is_finite()) {
        return Err(Error::Diagnostic(format!(
            "skewness and kurtosis need at least 3 values that vary ({} given)",
            x.len()
        )));
    }
    Ok(Moments { s, k })
}

/// `sigma_p^2 = ln(1 + b^2 Ma^2)` (Eq. 26).
pub fn lognormal_sigma2(mach: f64, b: f64) -> f64 {
    (b * b * mach * mach).ln_1p()
}

/// An error unless `b` of Eq. 26 is a positive number (a zero `b` would
/// read as a fluctuation Mach number of zero, a NaN as no model at all),
/// checked before the ring is sampled.
fn check_b(b: f64) -> Result<()> {
    if b.is_finite() && b > 0.0 {
        return Ok(());
    }
    Err(Error::Diagnostic(format!(
        "b = {b} of Eq. 26 (sigma_p^2 = ln(1 + b^2 Ma^2)) must be a positive number"
    )))
}

/// Skewness and kurtosis of a log-normal variable whose logarithm has the
/// variance `sigma2` (Eq. 27).
pub fn lognormal_moments(sigma2: f64) -> Moments {
    let e = sigma2.exp();
    Moments {
        s: (e + 2.0) * (e - 1.0).sqrt(),
        k: (4.0 * sigma2).exp() + 2.0 * (3.0 * sigma2).exp() + 3.0 * (2.0 * sigma2).exp() - 3.0,
    }
}

/// The Gaussian PDF of Eq. 25 at `x`, mean `mean`, variance `sigma2`.
pub fn lognormal_pdf(x: f64, mean: f64, sigma2: f64) -> f64 {
    (-(x - mean).powi(2) / (2.0 * sigma2)).exp() / (std::f64::consts::TAU * sigma2).sqrt()
}

/// Parameters of the PDF diagnostic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// The ring.
    pub ring: RingParams,
    /// The quantity.
    pub quantity: Quantity,
    /// Number of bins of the PDF.
    pub bins: usize,
    /// `b` of Eq. 26.
    pub b: f64,
    /// Equation of state for the Mach number and computed accelerations
    /// (default: the header's).
    pub eos: Option<LocallyIsothermal>,
    /// Artificial viscosity for accelerations computed when the snapshot
    /// has none (default: the header's).
    pub av: Option<ArtificialViscosity>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            ring: RingParams::default(),
            quantity: Quantity::LnRho,
            bins: 40,
            b: B,
            eos: None,
            av: None,
        }
    }
}

/// The ring samples of one snapshot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Snapshot time.
    pub time: f64,
    /// The quantity at each ring point.
    pub x: Vec<f64>,
    /// For `lnrho`: `rho / <rho>` at each point (for Eq. 27).
    pub rho_ratio: Option<Vec<f64>>,
    /// For `lnrho`: the fluctuation Mach number on the ring, or why not.
    pub mach: std::result::Result<f64, String>,
    /// For `a_theta` computed by the force routine: how.
    pub accelerations: Option<String>,
    /// How many independent values the ring holds: its circumference over
    /// the kernel diameter `2 h` (neighbouring points share particles).
    pub independent: f64,
}

/// Samples the quantity on the ring of `snap`.
pub fn sample(snap: &Snapshot, params: &Params) -> Result<Sample> {
    check_b(params.b)?;
    sample_on(snap, &Ring::build(snap, &params.ring)?, params)
}

/// Samples the quantity on a ring already laid on `snap` with
/// `params.ring`.
pub fn sample_on(snap: &Snapshot, ring: &Ring, params: &Params) -> Result<Sample> {
    check_b(params.b)?;
    let independent =
        (std::f64::consts::TAU * ring.r / (SUPPORT * ring.h_mean())).clamp(1.0, ring.len() as f64);
    match params.quantity {
        Quantity::LnRho => {
            let mean = ring.rho_mean();
            let ratio: Vec<f64> = ring.rho.iter().map(|r| r / mean).collect();
            Ok(Sample {
                time: snap.meta.time,
                x: ratio.iter().map(|r| r.ln()).collect(),
                rho_ratio: Some(ratio),
                mach: ring_mach(snap, ring, params.eos.or(snap.meta.eos)),
                accelerations: None,
                independent,
            })
        }
        Quantity::ATheta => {
            let (a, accelerations) = if snap.has("ax") && snap.has("ay") {
                (ring.a_theta(snap)?, None)
            } else {
                computed_a_theta(snap, ring, params).map_err(|e| {
                    e.within(
                        "the snapshot has no column `ax`; computing a_theta with the force routine",
                    )
                })?
            };
            let mean_abs = a.iter().map(|v| v.abs()).sum::<f64>() / a.len() as f64;
            if mean_abs.is_nan() || mean_abs <= 0.0 {
                return Err(Error::Diagnostic(
                    "a_theta vanishes on the whole ring: its PDF is undefined".into(),
                ));
            }
            Ok(Sample {
                time: snap.meta.time,
                x: a.iter().map(|v| v / mean_abs).collect(),
                rho_ratio: None,
                mach: Err("not used for a_theta".into()),
                accelerations,
                independent,
            })
        }
    }
}

/// `a_theta` at the ring points from accelerations computed by the
/// simulator's force routine, and a note saying so.
fn computed_a_theta(
    snap: &Snapshot,
    ring: &Ring,
    params: &Params,
) -> Result<(Vec<f64>, Option<String>)> {
    let av = match (params.av, &snap.meta.av) {
        (Some(av), _) => av,
        (None, Some(v)) => ArtificialViscosity::try_from(v)?,
        (None, None) => {
            return Err(Error::param(
                Param::Viscosity,
                "the header records no artificial viscosity: give its scheme (mg83 or mu96), alpha and beta",
            ));
        }
    };
    let eos = params
        .eos
        .or(snap.meta.eos)
        .ok_or_else(|| Error::no_eos("the force routine"))?;
    let eta = params.ring.eta.or(snap.meta.hfact).unwrap_or(ETA);
    let (ax, ay) = accel::near_ring(snap, ring, &av, &eos, eta)?;
    let how = format!(
        "accelerations computed with the simulator's force routine (Eq. 1, {} alpha = {}, beta = {}): the snapshot has no ax ay az",
        av.kind(),
        av.alpha(),
        av.beta()
    );
    Ok((ring.a_theta_near(snap, &ax, &ay)?, Some(how)))
}

/// `Ma = sqrt(<|u|^2>) / c_s` on the ring (Eq. 22; `c_s` at `R_s`, or at
/// `sqrt(R_s^2 + z_s^2)` for a spherical EOS), or why it cannot be computed.
fn ring_mach(
    snap: &Snapshot,
    ring: &Ring,
    eos: Option<LocallyIsothermal>,
) -> std::result::Result<f64, String> {
    let eos = eos.ok_or_else(|| Error::no_eos("Ma on the ring").to_string())?;
    let v = ring.fluctuations(snap).map_err(|e| e.to_string())?;
    let n = ring.len() as f64;
    let u2: f64 = v
        .iter()
        .map(|c| {
            let m = c.iter().sum::<f64>() / n;
            c.iter().map(|w| (w - m).powi(2)).sum::<f64>() / n
        })
        .sum();
    let r = match eos.geometry() {
        RadiusGeometry::Cylindrical => ring.r,
        RadiusGeometry::Spherical => ring.r.hypot(ring.z),
    };
    Ok(u2.sqrt() / eos.sound_speed_at_radius(r))
}

/// The log-normal model of Eqs. 25-27 against the measured density moments.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LogNormal {
    /// `b` of Eq. 26.
    pub b: f64,
    /// The measured fluctuation Mach number on the ring, over time.
    pub mach: TimeStat,
    /// `sigma_p^2` of Eq. 26 from the mean Mach number.
    pub sigma_p2: f64,
    /// The measured variance of `ln(rho/<rho>)`, over time.
    pub sigma2_measured: TimeStat,
    /// `S` and `K` of `rho` predicted by Eq. 27.
    pub predicted: Moments,
    /// Measured skewness of `rho/<rho>`, over time.
    pub s_rho: TimeStat,
    /// Measured kurtosis of `rho/<rho>`, over time.
    pub k_rho: TimeStat,
    /// Eq. 25 at each bin centre (mean of the measured `x`, `sigma_p^2`).
    pub pdf: Vec<f64>,
    /// How well Eq. 25 describes the samples of every snapshot together.
    pub fit: KsTest,
}

/// A Kolmogorov-Smirnov test of samples against a distribution: the
/// goodness-of-fit number of the log-normal comparison.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct KsTest {
    /// The largest distance between the samples' empirical CDF and the
    /// model's.
    pub distance: f64,
    /// The number of independent samples the p-value takes: the ring
    /// points are correlated over a kernel diameter, so this is
    /// [`Sample::independent`] summed over the snapshots, not the count of
    /// points (which would make every small misfit significant).
    pub n_eff: f64,
    /// The probability of a distance this large or larger if the samples
    /// came from the model (Kolmogorov's asymptotic distribution at
    /// `n_eff`, with Stephens' small-sample correction).
    pub p: f64,
}

impl KsTest {
    /// The test of `values` against the normal distribution of `mean` and
    /// variance `var`, taking `n_eff` of them as independent.
    pub fn normal(values: &[f64], mean: f64, var: f64, n_eff: f64) -> Result<KsTest> {
        let model = statrs::distribution::Normal::new(mean, var.sqrt())
            .map_err(|e| Error::Diagnostic(format!("log-normal model: {e}")))?;
        let mut v = values.to_vec();
        v.sort_unstable_by(f64::total_cmp);
        let n = v.len() as f64;
        let distance = v
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let f = statrs::distribution::ContinuousCDF::cdf(&model, x);
                ((i + 1) as f64 / n - f).max(f - i as f64 / n)
            })
            .fold(0.0, f64::max);
        let root = n_eff.sqrt();
        Ok(KsTest {
            distance,
            n_eff,
            p: kolmogorov_q((root + 0.12 + 0.11 / root) * distance),
        })
    }
}

/// Kolmogorov's survival function `Q(l) = 2 sum_k (-1)^(k-1) exp(-2 k^2 l^2)`,
/// the probability that `sqrt(n) D` exceeds `l` for `n` independent samples
/// of the model.
fn kolmogorov_q(l: f64) -> f64 {
    if l < 0.2 {
        return 1.0;
    }
    let mut sum = 0.0;
    for k in 1..=100 {
        let kf = f64::from(k);
        let term = (-2.0 * kf * kf * l * l).exp();
        sum += if k % 2 == 1 { term } else { -term };
        if term < 1e-16 {
            break;
        }
    }
    (2.0 * sum).clamp(0.0, 1.0)
}

/// The time-averaged PDF on the ring.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct Pdf {
    /// The quantity.
    pub quantity: Quantity,
    /// Ring radius `R_s`.
    pub R: f64,
    /// Ring height `z_s`.
    pub z: f64,
    /// Number of ring points.
    pub points: usize,
    /// Snapshot times.
    pub times: Vec<f64>,
    /// Bin centres.
    pub x: Vec<f64>,
    /// Bin width.
    pub dx: f64,
    /// PDF (mean and standard deviation over time) in each bin.
    pub pdf: Vec<TimeStat>,
    /// Mean of the quantity on the ring, over time.
    pub mean: TimeStat,
    /// Skewness of the quantity, over time.
    pub S: TimeStat,
    /// Kurtosis of the quantity, over time.
    pub K: TimeStat,
    /// For `lnrho`: the log-normal comparison, when the Mach number is known.
    pub lognormal: Option<LogNormal>,
    /// Why there is no log-normal comparison, when there is none.
    pub lognormal_note: Option<String>,
    /// How the accelerations were computed, when the snapshots held none.
    pub accelerations: Option<String>,
}

/// Counts per bin of `values` on `axis`, through [`grid::bin`] (the values
/// take the place of `R` in a one-column frame).
fn histogram(values: &[f64], axis: Axis) -> Result<Vec<u64>> {
    let n = values.len();
    let lf = df!("R" => values, "m" => vec![1.0; n], "zc" => vec![0.0; n])?.lazy();
    let b = grid::bin(lf, axis, None, &[], Weight::None)?;
    Ok(b.cells
        .iter()
        .map(|c| c.as_ref().map_or(0, |c| c.n))
        .collect())
}

/// The PDF, moments and log-normal comparison of per-snapshot samples, on
/// `params.bins` equal bins spanning every sampled value.
pub fn pdf(samples: &[Sample], params: &Params) -> Result<Pdf> {
    check_b(params.b)?;
    if samples.is_empty() {
        return Err(Error::Diagnostic(
            "a PDF needs at least one snapshot".into(),
        ));
    }
    let (lo, hi) = samples
        .iter()
        .flat_map(|s| &s.x)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    // The upper edge just above the largest value, so that it is binned.
    let axis = Axis::new(
        lo,
        hi + 1e-9 * (hi - lo).max(f64::MIN_POSITIVE),
        params.bins,
        false,
    )
    .map_err(|e| Error::Diagnostic(format!("PDF of {}: {e}", params.quantity.name())))?;
    let dx = (axis.hi - axis.lo) / axis.n as f64;
    let mut rows = Vec::with_capacity(samples.len());
    let (mut s, mut k, mut mean) = (Vec::new(), Vec::new(), Vec::new());
    for smp in samples {
        let counts = histogram(&smp.x, axis)?;
        let norm = 1.0 / (smp.x.len() as f64 * dx);
        rows.push(counts.iter().map(|&c| c as f64 * norm).collect::<Vec<_>>());
        let m = moments(&smp.x)?;
        s.push(m.s);
        k.push(m.k);
        mean.push(smp.x.iter().sum::<f64>() / smp.x.len() as f64);
    }
    let x: Vec<f64> = (0..axis.n).map(|i| axis.centre(i)).collect();
    let mean = TimeStat::of(&mean);
    let (lognormal, lognormal_note) = if params.quantity == Quantity::LnRho {
        match lognormal(samples, params.b, mean.mean, &x)? {
            Ok(l) => (Some(l), None),
            Err(why) => (None, Some(why)),
        }
    } else {
        (None, None)
    };
    Ok(Pdf {
        quantity: params.quantity,
        R: params.ring.r,
        z: params.ring.z,
        points: params.ring.points,
        times: samples.iter().map(|s| s.time).collect(),
        x,
        dx,
        pdf: column_stats(&rows),
        mean,
        S: TimeStat::of(&s),
        K: TimeStat::of(&k),
        lognormal,
        lognormal_note,
        accelerations: samples.iter().find_map(|s| s.accelerations.clone()),
    })
}

/// The log-normal comparison of density samples, or why there is none.
fn lognormal(
    samples: &[Sample],
    b: f64,
    mean_x: f64,
    x: &[f64],
) -> Result<std::result::Result<LogNormal, String>> {
    let mut machs = Vec::new();
    for s in samples {
        match &s.mach {
            Ok(m) => machs.push(*m),
            Err(why) => return Ok(Err(format!("no log-normal comparison: {why}"))),
        }
    }
    let (mut s_rho, mut k_rho, mut var) = (Vec::new(), Vec::new(), Vec::new());
    for s in samples {
        let ratio = s
            .rho_ratio
            .as_ref()
            .ok_or_else(|| Error::Diagnostic("density samples without rho/<rho>".into()))?;
        let m = moments(ratio)?;
        s_rho.push(m.s);
        k_rho.push(m.k);
        let n = s.x.len() as f64;
        let mx = s.x.iter().sum::<f64>() / n;
        var.push(s.x.iter().map(|v| (v - mx).powi(2)).sum::<f64>() / n);
    }
    let mach = TimeStat::of(&machs);
    let sigma_p2 = lognormal_sigma2(mach.mean, b);
    if sigma_p2.is_nan() || sigma_p2 <= 0.0 {
        return Ok(Err(
            "no log-normal comparison: the fluctuation Mach number is zero".into(),
        ));
    }
    Ok(Ok(LogNormal {
        b,
        mach,
        sigma_p2,
        sigma2_measured: TimeStat::of(&var),
        predicted: lognormal_moments(sigma_p2),
        s_rho: TimeStat::of(&s_rho),
        k_rho: TimeStat::of(&k_rho),
        pdf: x
            .iter()
            .map(|&v| lognormal_pdf(v, mean_x, sigma_p2))
            .collect(),
        fit: KsTest::normal(
            &samples
                .iter()
                .flat_map(|s| s.x.iter().copied())
                .collect::<Vec<_>>(),
            mean_x,
            sigma_p2,
            samples.iter().map(|s| s.independent).sum(),
        )?,
    }))
}

impl Diagnostic for Pdf {
    /// Columns `x, pdf, pdf_std`, and `pdf_lognormal` (Eq. 25) when known.
    fn table(&self) -> Table {
        let mut t = Table::default()
            .f64("x", self.x.clone())
            .f64("pdf", self.pdf.iter().map(|s| s.mean).collect())
            .f64("pdf_std", self.pdf.iter().map(|s| s.std).collect());
        if let Some(l) = &self.lognormal {
            t = t.f64("pdf_lognormal", l.pdf.clone());
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use discdiag_sim::rng::Rng;

    /// Over many independent sets of 1000 normal values, the KS p-value
    /// against their own distribution is uniform (4.6 % +- 1.5 % of 300 sets
    /// below 0.05, counting the binomial spread), and a model of twice
    /// the variance is rejected every time; Q(l) against its tabulated
    /// values (Q(0.5) = 0.9639, Q(1) = 0.2700, Q(1.36) = 0.0494).
    #[test]
    fn the_ks_test_is_uniform_under_its_model_and_rejects_a_wrong_variance() {
        for (l, q) in [(0.5, 0.9639), (1.0, 0.2700), (1.36, 0.0494)] {
            assert!(
                (kolmogorov_q(l) - q).abs() < 5e-4,
                "Q({l}) = {}",
                kolmogorov_q(l)
            );
        }
        let mut rng = Rng::new(7);
        let (mean, var, n): (f64, f64, usize) = (-0.02, 0.04, 1000);
        let (mut low, mut rejected) = (0, 0);
        let sets = 300;
        for _ in 0..sets {
            let v: Vec<f64> = (0..n).map(|_| mean + var.sqrt() * rng.normal()).collect();
            if KsTest::normal(&v, mean, var, n as f64).unwrap().p < 0.05 {
                low += 1;
            }
            if KsTest::normal(&v, mean, 2.0 * var, n as f64).unwrap().p < 1e-3 {
                rejected += 1;
            }
        }
        let frac = f64::from(low) / f64::from(sets);
        assert!((0.02..=0.09).contains(&frac), "{frac} below p = 0.05");
        assert_eq!(rejected, sets);
    }

    #[test]
    fn eq_27_tends_to_the_gaussian_values() {
        let m = lognormal_moments(1e-12);
        assert!(m.s.abs() < 1e-5 && (m.k - 3.0).abs() < 1e-10);
        // sigma_p^2 = ln 2: S = 4, K = 16 + 16 + 12 - 3 = 41.
        let m = lognormal_moments(2f64.ln());
        assert!((m.s - 4.0).abs() < 1e-12 && (m.k - 41.0).abs() < 1e-12);
        assert!((lognormal_sigma2(2.0, 0.5) - 2f64.ln()).abs() < 1e-15);
    }

    #[test]
    fn histogram_counts_every_value_and_integrates_to_one() {
        let x: Vec<f64> = (0..100).map(|i| (i as f64 * 0.37).sin()).collect();
        let s = Sample {
            time: 0.0,
            x,
            rho_ratio: None,
            mach: Err(String::new()),
            accelerations: None,
            independent: 100.0,
        };
        let p = pdf(
            &[s],
            &Params {
                quantity: Quantity::ATheta,
                bins: 10,
                ..Params::default()
            },
        )
        .unwrap();
        let total: f64 = p.pdf.iter().map(|b| b.mean * p.dx).sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert!(moments(&[1.0, 1.0, 1.0]).is_err());
    }
}
