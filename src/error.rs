//! Errors for invalid configuration, materials and scenes. Every variant names the field.

use std::fmt;

/// What went wrong, naming the offending field and value.
#[derive(Clone, Debug, PartialEq, bevy::reflect::Reflect)]
pub enum SphError {
    /// A parameter is outside its valid range (`field`, the value, what is required).
    InvalidParameter {
        /// Name of the field.
        field: &'static str,
        /// Its value (NaN when it is not one number, e.g. a vector).
        value: f64,
        /// What the field must satisfy.
        requirement: &'static str,
    },
    /// A scene-level problem (no particles, block outside the domain, …).
    InvalidScene(String),
}

impl SphError {
    pub(crate) fn param(field: &'static str, value: f64, requirement: &'static str) -> Self {
        Self::InvalidParameter {
            field,
            value,
            requirement,
        }
    }
}

impl fmt::Display for SphError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SphError::InvalidParameter {
                field,
                value,
                requirement,
            } => write!(f, "invalid `{field}` = {value}: {requirement}"),
            SphError::InvalidScene(msg) => write!(f, "invalid scene: {msg}"),
        }
    }
}

impl std::error::Error for SphError {}

/// Checks `value` is finite and `> 0`.
pub(crate) fn positive(field: &'static str, value: f32) -> Result<(), SphError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SphError::param(
            field,
            value as f64,
            "must be finite and > 0",
        ))
    }
}

/// Checks `value` is finite and `>= 0`.
pub(crate) fn non_negative(field: &'static str, value: f32) -> Result<(), SphError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(SphError::param(
            field,
            value as f64,
            "must be finite and >= 0",
        ))
    }
}
