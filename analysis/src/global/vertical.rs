//! Vertical density profile rho(R_s, z) and the Gaussian scale height
//! (Sect. 3.1 (i b), Eq. 9), compared with the analytic H(R) (Eq. 13).

use polars::prelude::col;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::global::disc::Disc;
use crate::global::fit;
use crate::global::table::{Diagnostic, Table};
use crate::grid::{self, Axis, Centre, Origin, RSpec, Weight};
use crate::meta::Eos;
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
    pub eos: Option<Eos>,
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
    /// Poisson error of rho.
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
    /// Its error.
    pub H_err: f64,
    /// Fitted midplane density rho_0.
    pub rho0: f64,
    /// chi^2 per degree of freedom of the Gaussian fit.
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

/// Fits [`gaussian_bin`] to the binned density `(z, rho ± err)` of bins of
/// width `dz` by Gauss-Newton from the starting scale height `h0`; returns
/// (rho_0, H, H_err, chi2_red).
pub fn fit_gaussian(
    z: &[f64],
    rho: &[f64],
    err: &[f64],
    dz: f64,
    h0: f64,
) -> Result<(f64, f64, f64, f64)> {
    let peak = rho.iter().cloned().fold(0.0, f64::max);
    if peak <= 0.0 {
        return Err(Error::Diagnostic("the vertical profile is empty".into()));
    }
    let model = |p: &[f64], z: f64| gaussian_bin(p, z, dz);
    let f = fit::gauss_newton(&model, z, rho, err, &[peak.ln(), h0.ln()])?;
    let h = f.params[1].exp();
    Ok((f.params[0].exp(), h, h * f.err(1), f.chi2_red))
}

/// Mass-weighted rms height and particle count of the annulus `r`.
fn rms_height(snap: &Snapshot, origin: Origin, r: Axis) -> Result<(f64, u64)> {
    let lf = grid::frame(snap, origin, &[])?;
    let b = grid::bin(lf, r, None, &[("z2", col("zc") * col("zc"))], Weight::Mass)?;
    let c = b.require(1)?[0];
    Ok((c.mean[0].sqrt(), c.n))
}

/// rho(z) in the annulus R_s ± dR/2 and its Gaussian fit H(R_s) (Eq. 9),
/// with the analytic H of Eq. 13 when the EOS is known. A radius outside
/// the disc, or an annulus with fewer than 10 particles, is an error.
pub fn vertical(snap: &Snapshot, params: &Params) -> Result<VerticalProfile> {
    let origin = params.centre.resolve(snap)?;
    let disc = Disc::from_meta(&snap.meta, params.eos);
    profile_at(
        snap,
        origin,
        &disc,
        params.r,
        params.dr,
        params.nz,
        params.zmax_in_h,
    )
}

/// [`vertical`] about a resolved centre (shared by the α diagnostics).
pub(crate) fn profile_at(
    snap: &Snapshot,
    origin: Origin,
    disc: &Disc,
    r: f64,
    dr: f64,
    nz: usize,
    zmax_in_h: f64,
) -> Result<VerticalProfile> {
    if !(r > 0.0 && dr > 0.0 && dr < 2.0 * r) {
        return Err(Error::Diagnostic(format!(
            "annulus R = {r} ± {}: need 0 < dR < 2R",
            dr / 2.0
        )));
    }
    let ra = Axis::around(r, dr)?;
    let (rms, n_all) = rms_height(snap, origin, ra)?;
    if n_all < 10 {
        return Err(Error::Diagnostic(format!(
            "the annulus R = {r} ± {} holds {n_all} particles, at least 10 needed: widen it with --dR",
            dr / 2.0
        )));
    }
    let h_analytic = disc.h_analytic(r);
    let h_guess = h_analytic.unwrap_or(rms);
    let zmax = zmax_in_h * h_guess;
    let za = Axis::new(-zmax, zmax, nz, false)?;
    let lf = grid::frame(snap, origin, &[])?;
    let b = grid::bin(lf, ra, Some(za), &[], Weight::Mass)?;
    let area = std::f64::consts::PI * (ra.hi * ra.hi - ra.lo * ra.lo);
    let dz = (za.hi - za.lo) / nz as f64;
    let vol = area * dz;
    let m_mean = snap_mean_mass(&b);
    let bins: Vec<ZBin> = (0..nz)
        .map(|iz| {
            let c = b.cell(0, iz);
            ZBin {
                z: za.centre(iz),
                rho: c.map_or(0.0, |c| c.mass / vol),
                // An empty bin gets the error of one particle, so the fit
                // neither ignores nor over-weights it.
                rho_err: c.map_or(m_mean, |c| c.mass2.sqrt()) / vol,
                n: c.map_or(0, |c| c.n),
            }
        })
        .collect();
    let z: Vec<f64> = bins.iter().map(|b| b.z).collect();
    let rho: Vec<f64> = bins.iter().map(|b| b.rho).collect();
    let err: Vec<f64> = bins.iter().map(|b| b.rho_err).collect();
    let (rho0, h, h_err, chi2_red) = fit_gaussian(&z, &rho, &err, dz, h_guess)
        .map_err(|e| Error::Diagnostic(format!("vertical profile at R = {r}: {e}")))?;
    Ok(VerticalProfile {
        R: r,
        H: h,
        H_err: h_err,
        rho0,
        chi2_red,
        H_analytic: h_analytic,
        n: bins.iter().map(|b| b.n).sum(),
        bins,
    })
}

/// Mean particle mass over the occupied cells of `b`.
fn snap_mean_mass(b: &grid::Binned) -> f64 {
    let (m, n) = b
        .cells
        .iter()
        .flatten()
        .fold((0.0, 0u64), |(m, n), c| (m + c.mass, n + c.n));
    m / n.max(1) as f64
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
    pub eos: Option<Eos>,
}

/// The Gaussian scale height of every annulus of `params.r`.
pub fn scale_heights(snap: &Snapshot, params: &AllParams) -> Result<ScaleHeights> {
    let origin = params.centre.resolve(snap)?;
    let disc = Disc::from_meta(&snap.meta, params.eos);
    let axis = params.r.axis(&grid::frame(snap, origin, &[])?)?;
    let radii = (0..axis.n)
        .map(|i| {
            let (lo, hi) = (axis.edge(i), axis.edge(i + 1));
            profile_at(
                snap,
                origin,
                &disc,
                0.5 * (lo + hi),
                hi - lo,
                params.nz,
                params.zmax_in_h,
            )
        })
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
