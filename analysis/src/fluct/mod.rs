//! Local-fluctuation diagnostics of Arena & Gonzalez 2013 (Sect. 3.2, 5, 6,
//! App. A) that sample the flow on a ring of points or follow particles:
//!
//! - [`ring`]: the ring of App. A3, `h` and `rho` at each point from the
//!   coupled iteration of Eq. A8 and SPH interpolation, all with the
//!   simulator's kernel, neighbour tree and solver ([`discdiag_sim`]);
//! - [`spectrum`]: power spectra of the velocity fluctuations along the ring
//!   (Eq. 24, Figs. 20-22), the resolution wavenumber `k_2 = 1/h` and the
//!   slope `a_2` between `k_1` and `k_2`;
//! - [`pdf`]: PDFs of `ln(rho/<rho>)` and `a_theta/<|a_theta|>` on the ring,
//!   skewness and kurtosis, and the log-normal model of Eqs. 25-27
//!   (Figs. 23-25);
//! - [`accel`]: accelerations of Eq. 1 near the ring from the simulator's
//!   force routine, for snapshots without `ax ay az`;
//! - [`turbulence`]: fluctuations about the azimuthal mean on an R-(z/H)
//!   grid: alpha_RS and Re_T (Eqs. 18-19), Ma_f (Eq. 22), the anisotropy
//!   vector (Eq. 23);
//! - [`diffusion`]: the turbulent diffusion coefficient `D_T(t)` of
//!   Eqs. 20-21 by particle id over a snapshot sequence, streaming (Fig. 15).
//!
//! Several snapshots make a time average; each mean is reported with the
//! standard deviation over time ([`TimeStat`]).

pub mod accel;
pub mod diffusion;
pub mod pdf;
pub mod ring;
pub mod spectrum;
pub mod turbulence;

use serde::Serialize;

/// A mean over snapshots and the standard deviation of the values about it
/// (`n - 1` in the denominator; 0 for a single snapshot).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TimeStat {
    /// Mean over snapshots.
    pub mean: f64,
    /// Standard deviation over snapshots.
    pub std: f64,
}

impl TimeStat {
    /// The mean and standard deviation of `values` (NaN mean when empty).
    pub fn of(values: &[f64]) -> Self {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let std = if values.len() > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        TimeStat { mean, std }
    }
}

/// Per-bin [`TimeStat`]s of equal-length rows (one row per snapshot).
fn column_stats(rows: &[Vec<f64>]) -> Vec<TimeStat> {
    let width = rows.first().map_or(0, Vec::len);
    (0..width)
        .map(|i| TimeStat::of(&rows.iter().map(|r| r[i]).collect::<Vec<_>>()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_stat_of_known_values() {
        let s = TimeStat::of(&[1.0, 2.0, 3.0]);
        assert_eq!(s.mean, 2.0);
        assert!((s.std - 1.0).abs() < 1e-15);
        assert_eq!(TimeStat::of(&[4.0]).std, 0.0);
        let c = column_stats(&[vec![1.0, 10.0], vec![3.0, 10.0]]);
        assert_eq!(c[0].mean, 2.0);
        assert_eq!(c[1].std, 0.0);
    }
}
