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
    /// A fluid block cannot be spawned (outside the domain, no particle, not finite, …).
    FluidBlock(String),
    /// A fluid emitter is invalid.
    FluidEmitter(String),
    /// A boundary cannot be placed or sampled.
    Boundary(String),
    /// An input would take more than the crate allows: `amount` of `what` (lattice cells,
    /// samples, …) against `limit`, for `input`.
    TooLarge {
        /// What would be allocated.
        what: &'static str,
        /// How many the input asks for.
        amount: f64,
        /// The limit.
        limit: f64,
        /// The input, described.
        input: String,
    },
    /// The fluid's own thread pool of `threads` threads cannot be built.
    ThreadPool {
        /// Threads asked for ([`crate::SphConfig::threads`]).
        threads: usize,
        /// Why not.
        reason: String,
    },
    /// More materials than a particle's material index holds.
    TooManyMaterials {
        /// Most materials.
        limit: usize,
    },
    /// A scene (file or asset) cannot be applied.
    Scene(String),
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
            SphError::FluidBlock(m)
            | SphError::FluidEmitter(m)
            | SphError::Boundary(m)
            | SphError::Scene(m) => write!(f, "{m}"),
            SphError::TooLarge {
                what,
                amount,
                limit,
                input,
            } => write!(
                f,
                "{input} would take {amount:.1e} {what}, more than the limit of {limit:.0e}: shrink it or coarsen the spacing"
            ),
            SphError::ThreadPool { threads, reason } => {
                write!(f, "`threads` = {threads}: no thread pool: {reason}")
            }
            SphError::TooManyMaterials { limit } => {
                write!(f, "more than {limit} materials in one fluid")
            }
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
