//! Artificial viscosity `Pi_ij` (Sect. 2.1.1): Monaghan & Gingold 1983
//! (MG83, Eq. 4-5) and Murray 1996 (Mu96, Eq. 6), behind one enum.

use std::fmt;
use std::str::FromStr;

use thiserror::Error;

use crate::invalid::InvalidParameter;
use crate::lanes::Lanes;

/// `epsilon^2` of Eq. 5, keeping `mu_ij` finite for close pairs.
pub const EPSILON2: f64 = 0.01;

/// Coefficient of the viscous terms in the signal speed of the Courant
/// condition (Monaghan 1992): `v_sig = c + 1.2 (alpha c + beta |mu|)`.
pub const SIGNAL_COEFFICIENT: f64 = 1.2;

/// Errors building an artificial viscosity.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ViscosityError {
    /// An unknown scheme name.
    #[error("unknown artificial viscosity {0:?} (expected \"mg83\" or \"mu96\")")]
    UnknownKind(String),
    /// A parameter out of range.
    #[error(transparent)]
    Invalid(#[from] InvalidParameter),
    /// Coefficients given to replace a snapshot's viscosity without the
    /// scheme they belong to.
    #[error("alpha and beta replace the headers' viscosity only with a scheme: give mg83 or mu96")]
    WithoutScheme,
}

/// Which artificial viscosity scheme, selected by name (`mg83`, `mu96`):
/// the one identity of a scheme across the simulator, the snapshot headers
/// and the diagnostics, owning its default parameters and the coefficient
/// of its continuum limit (Eqs. 7, 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum AvKind {
    /// Monaghan & Gingold 1983, Eq. 4-5: approaching pairs only, `alpha`, `beta`.
    Mg83,
    /// Murray 1996, Eq. 6: all pairs, `beta = 0`.
    Mu96,
}

impl AvKind {
    /// The paper's default `alpha` of the scheme: 1 for both (Sect. 2.1.1,
    /// the "standard" MG83 value; the Mu96 runs of Table 1 use 1 too).
    pub fn default_alpha(self) -> f64 {
        1.0
    }

    /// The paper's default `beta` of the scheme: 2 for MG83 (the
    /// "standard" (alpha, beta) = (1, 2) of Sect. 2.1.1), 0 for Mu96, which
    /// has no beta term (Eq. 6).
    pub fn default_beta(self) -> f64 {
        match self {
            AvKind::Mg83 => 2.0,
            AvKind::Mu96 => 0.0,
        }
    }

    /// The coefficient k of the continuum limit `alpha_cont = k alpha <h>/H`
    /// (cubic-spline kernel): 1/10 for Mu96 (Eq. 7), 1/20 for MG83 (Eq. 8),
    /// whose switch acts on half the pairs.
    pub fn continuum_coefficient(self) -> f64 {
        match self {
            AvKind::Mu96 => 0.1,
            AvKind::Mg83 => 0.05,
        }
    }
}

impl FromStr for AvKind {
    type Err = ViscosityError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "mg83" => Ok(AvKind::Mg83),
            "mu96" => Ok(AvKind::Mu96),
            _ => Err(ViscosityError::UnknownKind(s.to_owned())),
        }
    }
}

impl fmt::Display for AvKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            AvKind::Mg83 => "mg83",
            AvKind::Mu96 => "mu96",
        })
    }
}

/// An artificial viscosity scheme with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ArtificialViscosity {
    /// MG83 (Eq. 4-5).
    Mg83 {
        /// Linear coefficient `alpha`.
        alpha: f64,
        /// Quadratic coefficient `beta`.
        beta: f64,
    },
    /// Mu96 (Eq. 6).
    Mu96 {
        /// Linear coefficient `alpha`.
        alpha: f64,
    },
}

/// `mu_ij = hbar (v_ij . r_ij) / (r_ij^2 + eps^2 hbar^2)` (Eq. 5), of one
/// pair or several ([`Lanes`]).
#[inline(always)]
pub fn mu_ij<L: Lanes>(hbar: L, vr: L, r2: L) -> L {
    hbar * vr / (r2 + L::splat(EPSILON2) * hbar * hbar)
}

impl ArtificialViscosity {
    /// The scheme `kind` with `alpha` and `beta`; Mu96 requires `beta = 0`
    /// (Eq. 6), and both parameters must be finite and non-negative.
    pub fn new(kind: AvKind, alpha: f64, beta: f64) -> Result<Self, ViscosityError> {
        const OWNER: &str = "artificial viscosity";
        for (name, value) in [("alpha", alpha), ("beta", beta)] {
            InvalidParameter::require(
                OWNER,
                name,
                value,
                value >= 0.0,
                "must be finite and non-negative",
            )?;
        }
        match kind {
            AvKind::Mg83 => Ok(ArtificialViscosity::Mg83 { alpha, beta }),
            AvKind::Mu96 => {
                InvalidParameter::require(
                    OWNER,
                    "beta",
                    beta,
                    beta == 0.0,
                    "Mu96 (Eq. 6) has beta = 0",
                )?;
                Ok(ArtificialViscosity::Mu96 { alpha })
            }
        }
    }

    /// The scheme `kind` with `alpha` and `beta` where given. What is not
    /// given comes from `base` (the run's viscosity: a scene's, or a
    /// snapshot header's) — its `alpha` always, its `beta` when it is of
    /// the same scheme — and otherwise from the scheme's paper defaults
    /// ([`AvKind::default_alpha`], [`AvKind::default_beta`]).
    pub fn with_defaults(
        kind: AvKind,
        alpha: Option<f64>,
        beta: Option<f64>,
        base: Option<&ArtificialViscosity>,
    ) -> Result<Self, ViscosityError> {
        let alpha = alpha
            .or(base.map(ArtificialViscosity::alpha))
            .unwrap_or(kind.default_alpha());
        let beta = beta
            .or(base
                .filter(|b| b.kind() == kind)
                .map(ArtificialViscosity::beta))
            .unwrap_or(kind.default_beta());
        ArtificialViscosity::new(kind, alpha, beta)
    }

    /// The viscosity that replaces the snapshot headers' (the report's and
    /// the a_theta PDF's): none without a scheme, and then no coefficients
    /// either ([`ViscosityError::WithoutScheme`]); else `kind` with what is
    /// not given at its paper defaults ([`ArtificialViscosity::with_defaults`]).
    pub fn replacing_headers(
        kind: Option<AvKind>,
        alpha: Option<f64>,
        beta: Option<f64>,
    ) -> Result<Option<Self>, ViscosityError> {
        match kind {
            Some(kind) => Self::with_defaults(kind, alpha, beta, None).map(Some),
            None if alpha.is_some() || beta.is_some() => Err(ViscosityError::WithoutScheme),
            None => Ok(None),
        }
    }

    /// The scheme's kind.
    pub fn kind(&self) -> AvKind {
        match self {
            ArtificialViscosity::Mg83 { .. } => AvKind::Mg83,
            ArtificialViscosity::Mu96 { .. } => AvKind::Mu96,
        }
    }

    /// `alpha`.
    pub fn alpha(&self) -> f64 {
        match *self {
            ArtificialViscosity::Mg83 { alpha, .. } | ArtificialViscosity::Mu96 { alpha } => alpha,
        }
    }

    /// `beta` (0 for Mu96).
    pub fn beta(&self) -> f64 {
        match *self {
            ArtificialViscosity::Mg83 { beta, .. } => beta,
            ArtificialViscosity::Mu96 { .. } => 0.0,
        }
    }

    /// Whether the viscosity acts on a pair with `v_ij . r_ij = vr`: MG83
    /// only on approaching pairs (Eq. 4), Mu96 on all pairs (Eq. 6).
    #[inline]
    pub fn acts(&self, vr: f64) -> bool {
        self.switch(vr) == 1.0
    }

    /// `Pi_ij` from Eq. 4 (MG83) or Eq. 6 (Mu96), given `mu_ij` (Eq. 5), the
    /// mean sound speed `cbar` and mean density `rhobar` of the pair (or of
    /// several pairs, [`Lanes`]).
    #[inline(always)]
    pub fn pi_ij<L: Lanes>(&self, vr: L, mu: L, cbar: L, rhobar: L) -> L {
        // Where the viscosity does not act, mu = 0 gives Pi = 0: a factor,
        // not a branch, as the sign of vr has no order along a pair loop.
        let mu = self.switch(vr) * mu;
        match *self {
            ArtificialViscosity::Mg83 { alpha, beta } => {
                (-L::splat(alpha) * cbar * mu + L::splat(beta) * mu * mu) / rhobar
            }
            ArtificialViscosity::Mu96 { alpha } => -L::splat(alpha) * cbar * mu / rhobar,
        }
    }

    /// Pair signal speed for the Courant condition, including the viscous
    /// terms where the viscosity acts: `cbar + 1.2 (alpha cbar + beta |mu|)`.
    #[inline(always)]
    pub fn signal_speed<L: Lanes>(&self, vr: L, mu: L, cbar: L) -> L {
        let viscous = L::splat(SIGNAL_COEFFICIENT)
            * (L::splat(self.alpha()) * cbar + L::splat(self.beta()) * mu.abs());
        cbar + self.switch(vr) * viscous
    }

    /// 1 where the viscosity acts on a pair with `v_ij . r_ij = vr`
    /// ([`ArtificialViscosity::acts`]), else 0, as a number to multiply by.
    #[inline(always)]
    fn switch<L: Lanes>(&self, vr: L) -> L {
        match self {
            ArtificialViscosity::Mg83 { .. } => vr.lt(L::splat(0.0)),
            ArtificialViscosity::Mu96 { .. } => L::splat(1.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq4_to_6_by_hand() {
        // hbar = 0.1, v.r = -0.02, r^2 = 0.01: mu = -0.002 / 0.0101.
        let mu = mu_ij(0.1, -0.02, 0.01);
        assert!((mu - (-0.002 / 0.0101)).abs() < 1e-16);
        let mg = ArtificialViscosity::new(AvKind::Mg83, 1.0, 2.0).unwrap();
        let expect = (-0.5 * mu + 2.0 * mu * mu) / 1.5;
        assert!((mg.pi_ij(-0.02, mu, 0.5, 1.5) - expect).abs() < 1e-15);
        // MG83 switches off for receding pairs; Mu96 does not.
        assert_eq!(mg.pi_ij(0.02, -mu, 0.5, 1.5), 0.0);
        let mu96 = ArtificialViscosity::new(AvKind::Mu96, 0.1, 0.0).unwrap();
        assert!((mu96.pi_ij(0.02, -mu, 0.5, 1.5) - 0.1 * 0.5 * mu / 1.5).abs() < 1e-16);
        assert!(
            (mg.signal_speed(-0.02, mu, 0.5) - (0.5 + 1.2 * (0.5 + 2.0 * mu.abs()))).abs() < 1e-15
        );
        assert_eq!(mg.signal_speed(0.02, -mu, 0.5), 0.5);
    }

    #[test]
    fn defaults_are_the_papers_or_the_runs() {
        // Sect. 2.1.1: the standard MG83 (alpha, beta) = (1, 2); Mu96 has
        // no beta (Eq. 6).
        let mg = ArtificialViscosity::with_defaults(AvKind::Mg83, None, None, None).unwrap();
        assert_eq!(
            mg,
            ArtificialViscosity::Mg83 {
                alpha: 1.0,
                beta: 2.0
            }
        );
        let mu = ArtificialViscosity::with_defaults(AvKind::Mu96, None, None, None).unwrap();
        assert_eq!(mu, ArtificialViscosity::Mu96 { alpha: 1.0 });
        // A run's alpha carries over to another scheme, its beta only to its own.
        let run = ArtificialViscosity::Mg83 {
            alpha: 0.5,
            beta: 5.0,
        };
        let to_mu = ArtificialViscosity::with_defaults(AvKind::Mu96, None, None, Some(&run));
        assert_eq!(to_mu.unwrap(), ArtificialViscosity::Mu96 { alpha: 0.5 });
        let same = ArtificialViscosity::with_defaults(AvKind::Mg83, Some(2.0), None, Some(&run));
        assert_eq!(
            same.unwrap(),
            ArtificialViscosity::Mg83 {
                alpha: 2.0,
                beta: 5.0
            }
        );
        assert!(ArtificialViscosity::with_defaults(AvKind::Mu96, None, Some(2.0), None).is_err());
        assert_eq!(
            (
                AvKind::Mu96.continuum_coefficient(),
                AvKind::Mg83.continuum_coefficient()
            ),
            (0.1, 0.05)
        );
    }

    #[test]
    fn names_and_validation() {
        assert_eq!("MG83".parse(), Ok(AvKind::Mg83));
        assert_eq!("mu96".parse(), Ok(AvKind::Mu96));
        assert!("sph".parse::<AvKind>().is_err());
        assert_eq!(AvKind::Mu96.to_string(), "mu96");
        assert!(ArtificialViscosity::new(AvKind::Mu96, 0.1, 2.0).is_err());
        assert!(ArtificialViscosity::new(AvKind::Mg83, -1.0, 2.0).is_err());
        assert!(ArtificialViscosity::new(AvKind::Mg83, 1.0, f64::INFINITY).is_err());
        let av = ArtificialViscosity::new(AvKind::Mg83, 5.0, 10.0).unwrap();
        assert_eq!(
            (av.kind(), av.alpha(), av.beta()),
            (AvKind::Mg83, 5.0, 10.0)
        );
    }
}
