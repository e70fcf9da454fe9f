//! Vertical density profile rho(R_s, z) and the Gaussian scale height
//! (Sect. 3.1 (i b), Eq. 9), compared with the analytic H(R) (Eq. 13).

use std::cmp::Ordering;

use nalgebra::{Matrix2, Vector2};
use polars::prelude::col;
use serde::Serialize;

use crate::error::{Error, Result, shown_to};
use crate::global::disc::Disc;
use crate::global::fit;
use crate::global::frame_in;
use crate::global::table::{Diagnostic, Table};
use crate::grid::{self, Axis, Centre, Frame, Particles, RSpec, Weight, Whole};
use crate::meta::{LocallyIsothermal, Meta};
use crate::param::Param;
use crate::snapshot::Snapshot;

/// Parameters of [`vertical`].
#[derive(Clone, Debug)]
pub struct Params {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Radius R_s of the annulus.
    pub r: f64,
    /// Radial width of the annulus.
    pub dr: f64,
    /// Number of z bins.
    pub nz: usize,
    /// Half-height of the z range in units of the first-guess H (the
    /// analytic one when the EOS is known, else the rms height).
    pub zmax_in_h: f64,
    /// Equation of state replacing the snapshot's.
    pub eos: Option<LocallyIsothermal>,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            centre: Centre::Auto,
            r: 1.0,
            dr: 0.2,
            nz: 30,
            zmax_in_h: 3.0,
            eos: None,
        }
    }
}

/// One z bin of the vertical profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ZBin {
    /// Bin centre.
    pub z: f64,
    /// Volume density: bin mass / (pi (R_hi^2 - R_lo^2) dz).
    pub rho: f64,
    /// Poisson error of rho from the fitted model's expected mass in the
    /// bin (what the fit weights the bin by).
    pub rho_err: f64,
    /// Number of particles.
    pub n: u64,
}

/// rho(R_s, z) and the fitted Gaussian H(R_s).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[allow(non_snake_case)]
pub struct VerticalProfile {
    /// Radius of the annulus.
    pub R: f64,
    /// Fitted Gaussian scale height (Eq. 9).
    pub H: f64,
    /// Its error, from the Fisher information of the Poisson fit.
    pub H_err: f64,
    /// Fitted midplane density rho_0.
    pub rho0: f64,
    /// Pearson chi^2 per degree of freedom of the Gaussian fit (with the
    /// model's Poisson variances).
    pub chi2_red: f64,
    /// H(R) of the equation of state (Eq. 13), when known.
    pub H_analytic: Option<f64>,
    /// Particles in the annulus within the z range.
    pub n: u64,
    /// The profile.
    pub bins: Vec<ZBin>,
}

/// The Gaussian of Eq. 9 at fixed R, rho(z) = rho_0 exp(-z^2 / (2 H^2)),
/// parameterised by (ln rho_0, ln H) so that H > 0; returns the value and
/// its gradient.
pub fn gaussian(p: &[f64], z: f64) -> (f64, Vec<f64>) {
    let h = p[1].exp();
    let u = z / h;
    let f = p[0].exp() * (-0.5 * u * u).exp();
    (f, vec![f, f * u * u])
}

/// The Gaussian of Eq. 9 averaged over the bin `z ± dz/2`, as a binned
/// density (the bin's mass over its volume) is:
/// rho_0 (1/dz) ∫ exp(-z'^2 / (2 H^2)) dz' = rho_0 (H/dz) sqrt(pi/2)
/// [erf(u_b/√2) - erf(u_a/√2)], u = z'/H at the bin's edges; parameterised
/// as [`gaussian`], whose value it tends to as dz -> 0. Returns the value
/// and its gradient. Fitting the value at the bin centre instead would
/// widen H by about dz^2 / (24 H) (4 % for dz = H).
pub fn gaussian_bin(p: &[f64], z: f64, dz: f64) -> (f64, Vec<f64>) {
    let (rho0, h) = (p[0].exp(), p[1].exp());
    let (ua, ub) = ((z - 0.5 * dz) / h, (z + 0.5 * dz) / h);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    // ∫_ua^ub exp(-u^2/2) du, from erfc in the tails (no cancellation).
    let integral = (std::f64::consts::PI / 2.0).sqrt()
        * if ua >= 0.0 {
            libm::erfc(ua * s) - libm::erfc(ub * s)
        } else if ub <= 0.0 {
            libm::erfc(-ub * s) - libm::erfc(-ua * s)
        } else {
            libm::erf(ub * s) - libm::erf(ua * s)
        };
    let k = rho0 * h / dz;
    let f = k * integral;
    // d/d ln H of H ∫ exp(-u^2/2) du over fixed z edges, by parts.
    let edge = |u: f64| u * (-0.5 * u * u).exp();
    (f, vec![f, f + k * (edge(ua) - edge(ub))])
}

/// The Gaussian of Eq. 9 fitted to a binned vertical profile.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussianFit {
    /// Midplane density rho_0.
    pub rho0: f64,
    /// Scale height H.
    pub h: f64,
    /// Error of H from the Fisher information (scaled by
    /// [`fit::error_scale`]).
    pub h_err: f64,
    /// Pearson chi^2 per degree of freedom, with the model's variances.
    pub chi2_red: f64,
}

/// Fisher-scoring steps of [`fit_gaussian`] before it gives up.
const MAX_STEPS: usize = 100;

/// Fits [`gaussian_bin`] to the binned density `rho` (bins of width `dz`
/// centred on `z`) by Poisson maximum likelihood, from the starting scale
/// height `h0`. `unit` is the density that one particle adds to a bin (the
/// mass-weighted mean particle mass over the bin volume), so that a bin's
/// mass is a Poisson count of such particles and var(rho_i) = unit
/// rho(z_i), with rho(z) the model's, not the data's.
///
/// The parameters (ln rho_0, ln H) maximise
/// ln L = sum_i [rho_i ln rho(z_i) - rho(z_i)] / unit by Fisher scoring:
/// each step solves I dp = U with the score
/// U = sum_i (rho_i - rho(z_i)) / (unit rho(z_i)) grad rho(z_i) and the
/// Fisher information I = sum_i grad rho grad rho^T / (unit rho(z_i)),
/// halving it until ln L does not fall. Errors taken from the data instead
/// (Neyman's chi^2, an empty bin given one particle) pull H low by 2 to
/// 5 % with a thousand particles in the profile. The covariance is I^-1
/// at the maximum, scaled by [`fit::error_scale`] of the Pearson chi^2
/// (the model's variances).
pub fn fit_gaussian(z: &[f64], rho: &[f64], dz: f64, h0: f64, unit: f64) -> Result<GaussianFit> {
    let peak = rho.iter().cloned().fold(0.0, f64::max);
    if peak <= 0.0 {
        return Err(Error::Diagnostic("the vertical profile is empty".into()));
    }
    if z.len() <= 2 || z.len() != rho.len() {
        return Err(Error::Diagnostic(format!(
            "a Gaussian fit needs more than 2 bins with one density each, got {} and {}",
            z.len(),
            rho.len()
        )));
    }
    if !(unit > 0.0 && unit.is_finite() && h0 > 0.0 && h0.is_finite()) {
        return Err(Error::Diagnostic(format!(
            "a Gaussian fit needs a positive one-particle density and starting H, got {unit} and {h0}"
        )));
    }
    let bins = Bins { z, rho, dz };
    let mut p = Vector2::new(peak.ln(), h0.ln());
    for _ in 0..MAX_STEPS {
        let (info, score) = bins.scoring(&p);
        let step = info.try_inverse().ok_or_else(singular)? * score;
        let start = bins.nll(&p);
        let mut t = 1.0;
        // Halve the step while ln L falls (or is not a number).
        while let Some(Ordering::Greater) | None = bins.nll(&(p + step * t)).partial_cmp(&start) {
            t *= 0.5;
            if t < 1e-9 {
                // No step along the score raises ln L: p is the maximum.
                return bins.at_maximum(&p, unit);
            }
        }
        p += step * t;
        if (step * t).amax() < 1e-10 {
            return bins.at_maximum(&p, unit);
        }
    }
    Err(Error::Diagnostic(format!(
        "the Poisson fit of the Gaussian did not converge in {MAX_STEPS} steps"
    )))
}

fn singular() -> Error {
    Error::Diagnostic("the Gaussian fit's Fisher information is singular".into())
}

/// A binned profile with the likelihood terms of [`fit_gaussian`], each in
/// units of `unit` (which drops out of the steps).
struct Bins<'a> {
    z: &'a [f64],
    rho: &'a [f64],
    dz: f64,
}

impl Bins<'_> {
    /// The model density of each bin with its gradient, and the data's.
    fn terms(&self, p: &Vector2<f64>) -> impl Iterator<Item = (f64, Vector2<f64>, f64)> + '_ {
        let p = [p[0], p[1]];
        self.z.iter().zip(self.rho).map(move |(&zi, &ri)| {
            let (m, g) = gaussian_bin(&p, zi, self.dz);
            (m, Vector2::new(g[0], g[1]), ri)
        })
    }

    /// -ln L times unit, up to a constant.
    fn nll(&self, p: &Vector2<f64>) -> f64 {
        self.terms(p)
            .map(|(m, _, r)| if r > 0.0 { m - r * m.ln() } else { m })
            .sum()
    }

    /// Fisher information (divided by unit) and score (times unit).
    fn scoring(&self, p: &Vector2<f64>) -> (Matrix2<f64>, Vector2<f64>) {
        self.terms(p).filter(|(m, _, _)| *m > 0.0).fold(
            (Matrix2::zeros(), Vector2::zeros()),
            |(info, score), (m, g, r)| (info + g * g.transpose() / m, score + g * ((r - m) / m)),
        )
    }

    /// The fit at the maximum `p`: covariance I^-1 and Pearson chi^2.
    fn at_maximum(&self, p: &Vector2<f64>, unit: f64) -> Result<GaussianFit> {
        let (info, _) = self.scoring(p);
        let cov = info.try_inverse().ok_or_else(singular)? * unit;
        let chi2: f64 = self
            .terms(p)
            .filter(|(m, _, _)| *m > 0.0)
            .map(|(m, _, r)| (r - m).powi(2) / (unit * m))
            .sum();
        let chi2_red = chi2 / (self.z.len() - 2) as f64;
        let h = p[1].exp();
        if !(h.is_finite() && p[0].is_finite()) {
            return Err(Error::Diagnostic(
                "the Gaussian fit gave non-finite parameters".into(),
            ));
        }
        Ok(GaussianFit {
            rho0: p[0].exp(),
            h,
            h_err: h * (cov[(1, 1)] * fit::error_scale(chi2_red)).sqrt(),
            chi2_red,
        })
    }
}

/// Mass-weighted rms height of the annulus `r`.
fn rms_height(parts: &dyn Particles, frame: &Frame, r: Axis) -> Result<f64> {
    let lf = frame.select(&[])?;
    let b = parts.bin(lf, r, None, &[("z2", col("zc") * col("zc"))], Weight::Mass)?;
    Ok(b.require(1)?[0].mean[0].sqrt())
}

/// rho(z) in the annulus R_s ± dR/2 and its Gaussian fit H(R_s) (Eq. 9),
/// with the analytic H of Eq. 13 when the EOS is known. A radius outside
/// the disc, or an annulus with fewer than 10 particles in the z range, is
/// an error.
pub fn vertical(snap: &Snapshot, params: &Params) -> Result<VerticalProfile> {
    vertical_in(&Whole, snap, params)
}

/// [`vertical`] of the snapshot whose particles `parts` holds, `snap`
/// being this process's part of them.
pub fn vertical_in(
    parts: &dyn Particles,
    snap: &Snapshot,
    params: &Params,
) -> Result<VerticalProfile> {
    vertical_on(
        parts,
        &snap.meta,
        &frame_in(parts, snap, params.centre, &[])?,
        params,
    )
}

/// [`vertical_in`] of the particles of `frame` (which gives the centre:
/// `params.centre` is not used), `meta` the snapshot's header: for
/// diagnostics of one snapshot that share a held [`Frame`].
pub fn vertical_on(
    parts: &dyn Particles,
    meta: &Meta,
    frame: &Frame,
    params: &Params,
) -> Result<VerticalProfile> {
    let disc = Disc::from_meta(meta, params.eos);
    profile_at(
        parts,
        frame,
        &disc,
        (
            Axis::annulus(params.r, params.dr)?,
            params.r,
            Param::AnnulusWidth,
        ),
        params.nz,
        params.zmax_in_h,
    )
}

/// [`profile_at`] of the `i`-th annulus of `axis`: at its centre
/// ([`Axis::centre`]: geometric for log bins, as every table of the bins
/// gives it), over its whole width.
pub(crate) fn annulus_profile(
    parts: &dyn Particles,
    frame: &Frame,
    disc: &Disc,
    axis: Axis,
    i: usize,
    nz: usize,
    zmax_in_h: f64,
) -> Result<VerticalProfile> {
    let ring = Axis::new(axis.edge(i), axis.edge(i + 1), 1, false)?;
    profile_at(
        parts,
        frame,
        disc,
        (ring, axis.centre(i), Param::Bins),
        nz,
        zmax_in_h,
    )
}

/// [`vertical`] about a resolved centre (shared by the α diagnostics), in
/// the annulus `(ra, r, widen)`: its one radial bin, the radius the profile
/// is at (where the analytic H is taken, and its label), and the parameter
/// that widens it (the width itself, or fewer radial bins) for the error
/// of an annulus with too few particles.
pub(crate) fn profile_at(
    parts: &dyn Particles,
    frame: &Frame,
    disc: &Disc,
    (ra, r, widen): (Axis, f64, Param),
    nz: usize,
    zmax_in_h: f64,
) -> Result<VerticalProfile> {
    let h_analytic = disc.h_analytic(r);
    let h_guess = match h_analytic {
        Some(h) => h,
        None => rms_height(parts, frame, ra)?,
    };
    if zmax_in_h.is_nan() || zmax_in_h <= 0.0 {
        return Err(Error::Diagnostic(format!(
            "the profile's extent |z| < {zmax_in_h} H must be positive"
        )));
    }
    if 2.0 * zmax_in_h > nz as f64 {
        return Err(Error::Diagnostic(format!(
            "the profile's {nz} bins over |z| < {zmax_in_h} H are {} H wide: a Gaussian of width H needs bins at most H wide (a smaller extent in H, or more z bins)",
            2.0 * zmax_in_h / nz as f64
        )));
    }
    let zmax = zmax_in_h * h_guess;
    let za = Axis::new(-zmax, zmax, nz, false)?;
    let b = parts.bin(frame.select(&[])?, ra, Some(za), &[], Weight::Mass)?;
    let n: u64 = b.cells.iter().flatten().map(|c| c.n).sum();
    if n < 10 {
        let how = match widen {
            Param::Bins => "fewer radial bins widen it",
            _ => "widen it",
        };
        return Err(Error::param(
            widen,
            format!(
                "the annulus R = {} .. {} holds {n} particles within |z| < {zmax:.4}, at least 10 needed: {how}",
                shown_to(ra.lo, 4),
                shown_to(ra.hi, 4)
            ),
        ));
    }
    let area = std::f64::consts::PI * (ra.hi * ra.hi - ra.lo * ra.lo);
    let dz = (za.hi - za.lo) / nz as f64;
    let vol = area * dz;
    let z: Vec<f64> = (0..nz).map(|iz| za.centre(iz)).collect();
    let rho: Vec<f64> = (0..nz)
        .map(|iz| b.cell(0, iz).map_or(0.0, |c| c.mass / vol))
        .collect();
    let unit = particle_mass(&b) / vol;
    let f = fit_gaussian(&z, &rho, dz, h_guess, unit)
        .map_err(|e| Error::Diagnostic(format!("vertical profile at R = {r}: {e}")))?;
    let fitted = [f.rho0.ln(), f.h.ln()];
    let bins: Vec<ZBin> = (0..nz)
        .map(|iz| ZBin {
            z: z[iz],
            rho: rho[iz],
            rho_err: (unit * gaussian_bin(&fitted, z[iz], dz).0).sqrt(),
            n: b.cell(0, iz).map_or(0, |c| c.n),
        })
        .collect();
    Ok(VerticalProfile {
        R: r,
        H: f.h,
        H_err: f.h_err,
        rho0: f.rho0,
        chi2_red: f.chi2_red,
        H_analytic: h_analytic,
        n,
        bins,
    })
}

/// The mass-weighted mean particle mass sum(m^2) / sum(m) over the
/// occupied cells of `b`: a bin's mass M holding n particles has variance
/// n <m^2>, that of a Poisson count of particles of this mass (the mass
/// itself when the masses are equal).
fn particle_mass(b: &grid::Binned) -> f64 {
    let (m, m2) = b
        .cells
        .iter()
        .flatten()
        .fold((0.0, 0.0), |(m, m2), c| (m + c.mass, m2 + c.mass2));
    m2 / m
}

impl Diagnostic for VerticalProfile {
    fn table(&self) -> Table {
        Table::default()
            .f64("z", self.bins.iter().map(|b| b.z).collect())
            .f64("rho", self.bins.iter().map(|b| b.rho).collect())
            .f64("rho_err", self.bins.iter().map(|b| b.rho_err).collect())
            .u64("n", self.bins.iter().map(|b| b.n).collect())
    }
}

/// H(R) in every annulus (`vertical --all-R`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScaleHeights {
    /// One fitted profile per annulus (bins included in JSON).
    pub radii: Vec<VerticalProfile>,
}

/// Parameters of [`scale_heights`].
#[derive(Clone, Debug)]
pub struct AllParams {
    /// Centre of the cylindrical coordinates.
    pub centre: Centre,
    /// Annuli.
    pub r: RSpec,
    /// Number of z bins per annulus.
    pub nz: usize,
    /// Half-height of the z range in units of the first-guess H.
    pub zmax_in_h: f64,
    /// Equation of state replacing the snapshot's.
    pub eos: Option<LocallyIsothermal>,
}

/// The Gaussian scale height of every annulus of `params.r`.
pub fn scale_heights(snap: &Snapshot, params: &AllParams) -> Result<ScaleHeights> {
    scale_heights_in(&Whole, snap, params)
}

/// [`scale_heights`] of the snapshot whose particles `parts` holds, `snap`
/// being this process's part of them.
pub fn scale_heights_in(
    parts: &dyn Particles,
    snap: &Snapshot,
    params: &AllParams,
) -> Result<ScaleHeights> {
    scale_heights_on(
        parts,
        &snap.meta,
        &frame_in(parts, snap, params.centre, &[])?,
        params,
    )
}

/// [`scale_heights_in`] of the particles of `frame` (which gives the
/// centre: `params.centre` is not used), `meta` the snapshot's header: for
/// diagnostics of one snapshot that share a held [`Frame`].
pub fn scale_heights_on(
    parts: &dyn Particles,
    meta: &Meta,
    frame: &Frame,
    params: &AllParams,
) -> Result<ScaleHeights> {
    let disc = Disc::from_meta(meta, params.eos);
    let axis = parts.axis(&params.r, &frame.select(&[])?)?;
    let radii = (0..axis.n)
        .map(|i| annulus_profile(parts, frame, &disc, axis, i, params.nz, params.zmax_in_h))
        .collect::<Result<_>>()?;
    Ok(ScaleHeights { radii })
}

impl Diagnostic for ScaleHeights {
    fn table(&self) -> Table {
        let col = |f: fn(&VerticalProfile) -> f64| self.radii.iter().map(f).collect::<Vec<_>>();
        let t = Table::default()
            .f64("R", col(|v| v.R))
            .f64("H", col(|v| v.H))
            .f64("H_err", col(|v| v.H_err))
            .f64("chi2_red", col(|v| v.chi2_red));
        let t = if self.radii.iter().all(|v| v.H_analytic.is_some()) {
            t.f64("H_analytic", col(|v| v.H_analytic.unwrap_or(f64::NAN)))
        } else {
            t
        };
        t.u64("n", self.radii.iter().map(|v| v.n).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mean of `f` over `[a, b]` by composite Simpson with 2000 panels.
    fn mean_of(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
        let n = 2000;
        let h = (b - a) / n as f64;
        let sum: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * f(a + i as f64 * h)
            })
            .sum();
        sum * h / 3.0 / (b - a)
    }

    #[test]
    fn poisson_fit_of_sampled_columns_is_unbiased_with_its_fisher_error() {
        // 1000 columns of 1000 heights drawn from a unit Gaussian, binned in
        // 30 bins over ±3 (a few particles in the outer bins, as in one
        // annulus of a disc of 2e4 particles). One H scatters by about
        // 1/sqrt(2000) = 2.2 %, so the mean is known to 0.07 %: the bound
        // 0.25 % is 3.5 standard errors, where errors from the counts
        // (Neyman's chi^2) put it 3.0 % low on these columns.
        let (columns, n, nz, zmax) = (1000, 1000, 30, 3.0);
        let dz = 2.0 * zmax / nz as f64;
        let z: Vec<f64> = (0..nz).map(|i| -zmax + (i as f64 + 0.5) * dz).collect();
        let mut rng = discdiag_sim::rng::Rng::new(5);
        let (mut sum, mut sum2, mut err, mut chi2, mut rho0) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for _ in 0..columns {
            let mut count = vec![0.0; nz];
            for _ in 0..n {
                let i = ((rng.normal() + zmax) / dz).floor();
                if (0.0..nz as f64).contains(&i) {
                    count[i as usize] += 1.0;
                }
            }
            // Unit masses in bins of volume dz.
            let rho: Vec<f64> = count.iter().map(|c| c / dz).collect();
            let f = fit_gaussian(&z, &rho, dz, 1.2, 1.0 / dz).unwrap();
            sum += f.h;
            sum2 += f.h * f.h;
            err += f.h_err;
            chi2 += f.chi2_red;
            rho0 += f.rho0;
        }
        let k = columns as f64;
        let mean = sum / k;
        let sd = ((sum2 / k - mean * mean) * k / (k - 1.0)).sqrt();
        assert!(
            (mean - 1.0).abs() < 0.0025,
            "mean H {mean} ± {}",
            sd / k.sqrt()
        );
        // The Fisher error (times sqrt(chi2_red) when above 1) is the spread.
        let ratio = err / k / sd;
        assert!(ratio > 0.95 && ratio < 1.15, "mean error / spread {ratio}");
        // Pearson chi^2 / dof averages 1 (standard error 0.01).
        assert!((chi2 / k - 1.0).abs() < 0.05, "mean chi2_red {}", chi2 / k);
        // rho_0 = n / sqrt(2 pi) for unit masses and H = 1.
        let want = n as f64 / (2.0 * std::f64::consts::PI).sqrt();
        assert!((rho0 / k / want - 1.0).abs() < 0.003, "rho0 {}", rho0 / k);
        assert!(fit_gaussian(&z, &vec![0.0; nz], dz, 1.0, 1.0).is_err());
        assert!(fit_gaussian(&z, &vec![1.0; nz], dz, 1.0, 0.0).is_err());
    }

    #[test]
    fn binned_gaussian_is_the_bin_mean_with_its_gradient() {
        let p = [2.0f64.ln(), 0.3f64.ln()];
        let at = |p: &[f64], z: f64| gaussian(p, z).0;
        for (z, dz) in [
            (0.0, 0.3),
            (0.1, 0.3),
            (-0.45, 0.3),
            (0.9, 0.3),
            (1.5, 0.1),
            (-2.4, 0.6),
        ] {
            let (f, g) = gaussian_bin(&p, z, dz);
            let want = mean_of(|x| at(&p, x), z - dz / 2.0, z + dz / 2.0);
            assert!((f / want - 1.0).abs() < 1e-10, "z {z}: {f} vs {want}");
            // Central differences of the value in ln rho0 and ln H.
            for k in 0..2 {
                let e = 1e-6;
                let (mut hi, mut lo) = (p, p);
                hi[k] += e;
                lo[k] -= e;
                let fd = (gaussian_bin(&hi, z, dz).0 - gaussian_bin(&lo, z, dz).0) / (2.0 * e);
                assert!(
                    (g[k] - fd).abs() < 1e-6 * f.abs().max(1e-300),
                    "z {z} k {k}: {} vs {fd}",
                    g[k]
                );
            }
        }
        // A narrow bin is the Gaussian at its centre.
        let (f, g) = gaussian_bin(&p, 0.4, 1e-5);
        let (f0, g0) = gaussian(&p, 0.4);
        assert!((f / f0 - 1.0).abs() < 1e-9 && (g[1] / g0[1] - 1.0).abs() < 1e-6);
    }
}
