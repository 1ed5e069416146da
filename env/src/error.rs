//! Typed errors of the physical system. Every invalid input names the field and the value.

use thiserror::Error;

/// An error raised while building or driving the plant, its sensors or its disturbances.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EnvError {
    /// A parameter that must be finite and strictly positive is not.
    #[error("invalid parameter `{field}` = {value}: must be finite and > 0")]
    NonPositive { field: String, value: f64 },
    /// A parameter that must be finite is NaN or infinite.
    #[error("invalid parameter `{field}` = {value}: must be finite")]
    NonFinite { field: String, value: f64 },
    /// A parameter outside its admissible range.
    #[error("invalid parameter `{field}` = {value}: {reason}")]
    OutOfRange {
        field: String,
        value: f64,
        reason: String,
    },
    /// Principal moments of inertia that no rigid body can have.
    #[error(
        "invalid inertia `{field}` = ({ixx}, {iyy}, {izz}): principal moments break the triangle \
         inequality (each must be at most the sum of the other two)"
    )]
    Inertia {
        field: String,
        ixx: f64,
        iyy: f64,
        izz: f64,
    },
    /// A world file (the world tables of a task file) that cannot be parsed or fails validation.
    #[error("malformed scenario: {0}")]
    WorldFile(String),
    /// A command (rotor speeds, forces) containing NaN or infinity.
    #[error("invalid command `{field}`: {reason}")]
    Command { field: String, reason: String },
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, EnvError>;

/// Checks `value` is finite and strictly positive.
pub fn positive(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(EnvError::NonPositive {
            field: field.to_string(),
            value,
        })
    }
}

/// Checks `value` is finite and not negative.
pub fn non_negative(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(EnvError::OutOfRange {
            field: field.to_string(),
            value,
            reason: "must be finite and >= 0".into(),
        })
    }
}

/// Checks `value` is finite.
pub fn finite(field: &str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(EnvError::NonFinite {
            field: field.to_string(),
            value,
        })
    }
}

/// Checks principal moments of inertia are positive and satisfy the triangle inequality.
pub fn inertia(field: &str, ixx: f64, iyy: f64, izz: f64) -> Result<()> {
    positive(&format!("{field}.xx"), ixx)?;
    positive(&format!("{field}.yy"), iyy)?;
    positive(&format!("{field}.zz"), izz)?;
    // A small relative slack admits thin rods (I_xx -> 0, I_yy = I_zz) exactly on the boundary.
    let tol = 1e-12 * (ixx + iyy + izz);
    if ixx + iyy + tol < izz || iyy + izz + tol < ixx || izz + ixx + tol < iyy {
        return Err(EnvError::Inertia {
            field: field.to_string(),
            ixx,
            iyy,
            izz,
        });
    }
    Ok(())
}

/// The message of the error `validate` reports for `config` once `edit` broke it: the tests of
/// every configuration's validation start from a valid one and break one field.
#[cfg(test)]
pub(crate) fn invalid_after<C>(
    mut config: C,
    edit: impl FnOnce(&mut C),
    validate: impl FnOnce(&C) -> Result<()>,
) -> String {
    edit(&mut config);
    validate(&config).unwrap_err().to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_field_and_value() {
        let e = positive("payload.mass", -0.5).unwrap_err();
        let s = e.to_string();
        assert!(s.contains("payload.mass") && s.contains("-0.5"), "{s}");
    }

    #[test]
    fn rejects_iris_inertia() {
        // The inertia often quoted for RotorS's iris: I_xx + I_yy < I_zz.
        assert!(inertia("quad.inertia", 0.0347, 0.0458, 0.0977).is_err());
        assert!(inertia("quad.inertia", 0.007, 0.007, 0.012).is_ok());
    }
}
