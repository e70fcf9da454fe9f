//! Locally isothermal equation of state (Eq. 11-12):
//! `P = c_s(R)^2 rho` with `c_s(R) = c_s0 (R / R0)^(-q/2)`.

use std::str::FromStr;

use thiserror::Error;

use crate::invalid::InvalidParameter;

/// Errors building an equation of state.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EosError {
    /// A parameter out of range.
    #[error(transparent)]
    Invalid(#[from] InvalidParameter),
    /// An unknown radius geometry name.
    #[error("unknown radius geometry {0:?} (expected \"cylindrical\" or \"spherical\")")]
    UnknownGeometry(String),
}

/// Which radius the sound-speed profile depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "lowercase")
)]
pub enum RadiusGeometry {
    /// Cylindrical `R = sqrt(x^2 + y^2)`, as in the paper.
    #[default]
    Cylindrical,
    /// Spherical `r = sqrt(x^2 + y^2 + z^2)`, Phantom's choice.
    Spherical,
}

impl RadiusGeometry {
    /// The lower-case name used in files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            RadiusGeometry::Cylindrical => "cylindrical",
            RadiusGeometry::Spherical => "spherical",
        }
    }
}

impl std::fmt::Display for RadiusGeometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for RadiusGeometry {
    type Err = EosError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "cylindrical" => Ok(RadiusGeometry::Cylindrical),
            "spherical" => Ok(RadiusGeometry::Spherical),
            _ => Err(EosError::UnknownGeometry(s.to_owned())),
        }
    }
}

/// The locally isothermal sound speed `c_s = c_s0 (R/R0)^(-q/2)` (Eq. 12):
/// the one type of the equation of state, for the simulator, the snapshot
/// headers and the diagnostics.
///
/// The radius is floored at `r_min` so that `c_s` stays finite near the axis
/// (cylindrical) or the star (spherical) when `q > 0`; `q = 0` is a plain
/// isothermal gas.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "Fields", into = "Fields")
)]
pub struct LocallyIsothermal {
    cs0: f64,
    q: f64,
    r0: f64,
    geometry: RadiusGeometry,
    r_min: f64,
}

/// The serialised form of [`LocallyIsothermal`], checked by its
/// constructor when read back.
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
struct Fields {
    cs0: f64,
    q: f64,
    r0: f64,
    radius: RadiusGeometry,
    r_min: f64,
}

#[cfg(feature = "serde")]
impl TryFrom<Fields> for LocallyIsothermal {
    type Error = EosError;
    fn try_from(f: Fields) -> Result<Self, EosError> {
        LocallyIsothermal::new(f.cs0, f.q, f.r0, f.radius, f.r_min)
    }
}

#[cfg(feature = "serde")]
impl From<LocallyIsothermal> for Fields {
    fn from(e: LocallyIsothermal) -> Fields {
        Fields {
            cs0: e.cs0,
            q: e.q,
            r0: e.r0,
            radius: e.geometry,
            r_min: e.r_min,
        }
    }
}

impl LocallyIsothermal {
    /// The profile of Eq. 12 with sound speed `cs0` at radius `r0`,
    /// temperature exponent `q` (Eq. 11), radius `geometry`, and floor `r_min`.
    pub fn new(
        cs0: f64,
        q: f64,
        r0: f64,
        geometry: RadiusGeometry,
        r_min: f64,
    ) -> Result<Self, EosError> {
        let check = |name, value, ok, reason| {
            InvalidParameter::require("equation of state", name, value, ok, reason)
        };
        check("cs0", cs0, cs0 > 0.0, "must be positive")?;
        check("q", q, q >= 0.0, "must be non-negative")?;
        check("r0", r0, r0 > 0.0, "must be positive")?;
        check("r_min", r_min, r_min > 0.0, "must be positive")?;
        Ok(LocallyIsothermal {
            cs0,
            q,
            r0,
            geometry,
            r_min,
        })
    }

    /// The profile of a snapshot header, which records `cs0` at `R0 = 1`,
    /// `q` and the geometry but no floor: the radius is floored only at the
    /// smallest positive number, so `c_s` is the plain power law at every
    /// radius a particle can have and finite on the axis.
    pub fn unfloored(cs0: f64, q: f64, geometry: RadiusGeometry) -> Result<Self, EosError> {
        LocallyIsothermal::new(cs0, q, 1.0, geometry, f64::MIN_POSITIVE)
    }

    /// A globally isothermal gas of sound speed `cs` (`q = 0`).
    pub fn isothermal(cs: f64) -> Result<Self, EosError> {
        LocallyIsothermal::new(cs, 0.0, 1.0, RadiusGeometry::Cylindrical, 1.0)
    }

    /// Sound speed at the reference radius, `c_s0`.
    pub fn cs0(&self) -> f64 {
        self.cs0
    }

    /// Temperature exponent `q` of Eq. 11.
    pub fn q(&self) -> f64 {
        self.q
    }

    /// Reference radius `R0`.
    pub fn r0(&self) -> f64 {
        self.r0
    }

    /// The radius the profile depends on.
    pub fn geometry(&self) -> RadiusGeometry {
        self.geometry
    }

    /// Radius floor below which `c_s` is held constant.
    pub fn r_min(&self) -> f64 {
        self.r_min
    }

    /// The radius (cylindrical or spherical) of a position, before the floor.
    pub fn radius(&self, x: [f64; 3]) -> f64 {
        match self.geometry {
            RadiusGeometry::Cylindrical => x[0].hypot(x[1]),
            RadiusGeometry::Spherical => (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt(),
        }
    }

    /// `c_s` at radius `r` (Eq. 12), with the floor applied.
    pub fn sound_speed_at_radius(&self, r: f64) -> f64 {
        if self.q == 0.0 {
            self.cs0
        } else {
            self.cs0 * (r.max(self.r_min) / self.r0).powf(-0.5 * self.q)
        }
    }

    /// `c_s` at a position (Eq. 12).
    pub fn sound_speed(&self, x: [f64; 3]) -> f64 {
        self.sound_speed_at_radius(self.radius(x))
    }

    /// `P = c_s^2 rho` at a position (Eq. 12).
    pub fn pressure(&self, x: [f64; 3], rho: f64) -> f64 {
        let c = self.sound_speed(x);
        c * c * rho
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_law_and_geometry() {
        let cyl =
            LocallyIsothermal::new(0.05, 0.75, 1.0, RadiusGeometry::Cylindrical, 0.1).unwrap();
        // c_s(4) = 0.05 * 4^(-3/8) exactly.
        assert!((cyl.sound_speed([4.0, 0.0, 3.0]) - 0.05 * 4f64.powf(-0.375)).abs() < 1e-15);
        let sph = LocallyIsothermal::new(0.05, 0.75, 1.0, RadiusGeometry::Spherical, 0.1).unwrap();
        assert!((sph.sound_speed([4.0, 0.0, 3.0]) - 0.05 * 5f64.powf(-0.375)).abs() < 1e-15);
        // The floor holds c_s at its r_min value on the axis.
        assert_eq!(
            cyl.sound_speed([0.0, 0.0, 1.0]),
            cyl.sound_speed_at_radius(0.1)
        );
        assert_eq!(cyl.pressure([1.0, 0.0, 0.0], 2.0), 0.05 * 0.05 * 2.0);
        let iso = LocallyIsothermal::isothermal(1.0).unwrap();
        assert_eq!(iso.pressure([0.0; 3], 0.125), 0.125);
    }

    #[test]
    fn invalid_parameters_and_names() {
        assert!(LocallyIsothermal::new(-1.0, 0.5, 1.0, RadiusGeometry::Cylindrical, 0.1).is_err());
        assert!(
            LocallyIsothermal::new(1.0, f64::NAN, 1.0, RadiusGeometry::Cylindrical, 0.1).is_err()
        );
        assert_eq!("Spherical".parse(), Ok(RadiusGeometry::Spherical));
        assert!("polar".parse::<RadiusGeometry>().is_err());
    }
}
