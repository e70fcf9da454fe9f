//! The one error of a parameter out of range, shared by every constructor
//! of the simulator (equation of state, viscosity, star, state, scenes).

use thiserror::Error;

/// A parameter out of range: what it belongs to, its name, the value given
/// and what is required.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{owner}: {name} = {value} is invalid ({reason})")]
pub struct InvalidParameter {
    /// What the parameter belongs to (`equation of state`, `star`, ...).
    pub owner: &'static str,
    /// Parameter name.
    pub name: &'static str,
    /// Value given.
    pub value: f64,
    /// What is required.
    pub reason: &'static str,
}

impl InvalidParameter {
    /// Checks that `value` is finite and satisfies `ok`, naming it otherwise.
    pub fn require(
        owner: &'static str,
        name: &'static str,
        value: f64,
        ok: bool,
        reason: &'static str,
    ) -> Result<(), InvalidParameter> {
        if ok && value.is_finite() {
            Ok(())
        } else {
            Err(InvalidParameter {
                owner,
                name,
                value,
                reason,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_the_owner_the_parameter_and_the_rule() {
        assert!(InvalidParameter::require("star", "mass", 1.0, true, "must be positive").is_ok());
        let nan = InvalidParameter::require("star", "mass", f64::NAN, true, "must be positive");
        assert_eq!(
            nan.unwrap_err().to_string(),
            "star: mass = NaN is invalid (must be positive)"
        );
        let neg = InvalidParameter::require("star", "mass", -1.0, false, "must be positive");
        assert_eq!(neg.unwrap_err().value, -1.0);
    }
}
