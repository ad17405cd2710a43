//! Typed errors of the engine. Every variant names the offending field and the reason, so
//! front ends (CLI, Python) can show it as it is.

use thiserror::Error;

/// Any error the engine reports for bad input or a failed run.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DemError {
    /// A parameter is outside its physical or numerical range.
    #[error("{field}: {reason}")]
    InvalidParameter {
        /// Dotted path of the parameter, e.g. `material.poisson_ratio`.
        field: String,
        /// Why the value is refused.
        reason: String,
    },
    /// The run became numerically unsound (NaN, runaway energy, particle escaped).
    #[error("unstable at step {step}: {reason}")]
    Unstable {
        /// Step at which it was detected.
        step: u64,
        /// What was detected, naming the particle where one is to blame.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{0}")]
    Io(String),
    /// The run was stopped from outside (Ctrl-C, SIGTERM).
    #[error("interrupted at step {step} in stage {stage}")]
    Interrupted {
        /// Step at which it stopped.
        step: u64,
        /// Stage it was in.
        stage: String,
    },
}

impl DemError {
    /// Shorthand for [`DemError::InvalidParameter`].
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        DemError::InvalidParameter { field: field.into(), reason: reason.into() }
    }
}

/// Result alias of the engine.
pub type Result<T> = std::result::Result<T, DemError>;

/// Checks that `value` is finite and strictly positive.
pub(crate) fn require_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DemError::invalid(field, format!("must be a finite number > 0, got {value}")))
    }
}

/// Checks that `value` is finite and not negative.
pub(crate) fn require_non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(DemError::invalid(field, format!("must be a finite number >= 0, got {value}")))
    }
}
