//! The physical model of the disc that the diagnostics compare against:
//! Keplerian rotation about the star and the locally isothermal equation of
//! state of Sect. 2.2 (Eqs. 10, 12, 13), in code units.

use polars::prelude::{Expr, col, lit, when};

use crate::error::{Error, Result};
use crate::meta::{LocallyIsothermal, Meta, RadiusGeometry};

/// Star, gravity and equation of state of a snapshot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    /// Gravitational constant, code units.
    pub g: f64,
    /// Mass of the central star, code units.
    pub m_star: f64,
    /// Locally isothermal equation of state, when known.
    pub eos: Option<LocallyIsothermal>,
}

impl Disc {
    /// The disc of a snapshot: `G` from the header; the star's mass from the
    /// header, else the first sink's, else 1 (the paper's units); the EOS
    /// from `eos` when given, else from the header.
    pub fn from_meta(meta: &Meta, eos: Option<LocallyIsothermal>) -> Self {
        Disc {
            g: meta.g,
            m_star: meta
                .m_star
                .or_else(|| meta.sinks.first().map(|s| s.m))
                .unwrap_or(1.0),
            eos: eos.or(meta.eos),
        }
    }

    /// Keplerian angular velocity Omega(R) = sqrt(G M / R^3).
    pub fn omega(&self, r: f64) -> f64 {
        (self.g * self.m_star / (r * r * r)).sqrt()
    }

    /// Keplerian speed v_K(R) = sqrt(G M / R).
    pub fn v_kepler(&self, r: f64) -> f64 {
        (self.g * self.m_star / r).sqrt()
    }

    /// The equation of state, or an error saying it is needed for `what`.
    pub fn require_eos(&self, what: &str) -> Result<LocallyIsothermal> {
        self.eos.ok_or_else(|| Error::no_eos(what))
    }

    /// Sound speed c_s(R) of the EOS (Eq. 12).
    pub fn cs(&self, r: f64) -> Option<f64> {
        self.eos.map(|e| e.sound_speed_at_radius(r))
    }

    /// Analytic scale height H(R) = c_s(R) / Omega(R) (Eq. 10), which for
    /// the EOS of Eq. 12 is H_0 (R/R0)^((3-q)/2) (Eq. 13).
    pub fn h_analytic(&self, r: f64) -> Option<f64> {
        self.cs(r).map(|c| c / self.omega(r))
    }
}

/// Per-particle sound speed of the EOS (Eq. 12), [`LocallyIsothermal::sound_speed`]
/// as an expression over a [`crate::grid::frame`]: r the cylindrical R or,
/// for Phantom's spherical EOS, sqrt(R^2 + z^2), floored at the EOS's r_min.
pub fn cs_expr(eos: LocallyIsothermal) -> Expr {
    let r = match eos.geometry() {
        RadiusGeometry::Cylindrical => col("R"),
        RadiusGeometry::Spherical => (col("R") * col("R") + col("zc") * col("zc")).sqrt(),
    };
    let floored = when(r.clone().lt(lit(eos.r_min())))
        .then(lit(eos.r_min()))
        .otherwise(r);
    lit(eos.cs0()) * (floored / lit(eos.r0())).pow(-0.5 * eos.q())
}

impl Disc {
    /// Per-particle analytic H(R) = c_s(R)/Omega(R) (Eqs. 10, 13) as an
    /// expression over a [`crate::grid::frame`].
    pub fn h_expr(&self, eos: LocallyIsothermal) -> Expr {
        let q = eos.q();
        lit(eos.cs0() * eos.r0().powf(0.5 * q) / (self.g * self.m_star).sqrt())
            * col("R").pow(0.5 * (3.0 - q))
    }

    /// Per-particle Keplerian speed v_K = sqrt(G M / R).
    pub fn v_kepler_expr(&self) -> Expr {
        lit((self.g * self.m_star).sqrt()) * col("R").pow(-0.5)
    }

    /// Per-particle Keplerian angular velocity Omega = sqrt(G M / R^3).
    pub fn omega_expr(&self) -> Expr {
        lit((self.g * self.m_star).sqrt()) * col("R").pow(-1.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meta::RadiusGeometry;

    #[test]
    fn scale_height_follows_eq_13() {
        let d = Disc {
            g: 1.0,
            m_star: 1.0,
            eos: Some(
                LocallyIsothermal::unfloored(0.05, 0.75, RadiusGeometry::Cylindrical).unwrap(),
            ),
        };
        for r in [0.5f64, 1.0, 2.0, 3.0] {
            let eq13 = 0.05 * r.powf((3.0 - 0.75) / 2.0);
            assert!((d.h_analytic(r).unwrap() - eq13).abs() < 1e-14 * eq13);
        }
    }
}
