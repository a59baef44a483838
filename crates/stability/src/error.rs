//! Typed errors of the stability crate. Every variant names the offending field and value.

use thiserror::Error;

/// Errors from building or analysing a delay system or the GUUB conditions.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum StabilityError {
    /// A parameter is outside its admissible range (or not finite).
    #[error("invalid value for `{field}`: {value} ({reason})")]
    InvalidParameter {
        /// Name of the offending field.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// What the admissible range is.
        reason: &'static str,
    },
    /// Matrix dimensions do not agree.
    #[error("dimension mismatch in `{field}`: expected {expected}, got {got}")]
    Dimension {
        /// Which matrix or list is wrong.
        field: &'static str,
        /// Expected size.
        expected: usize,
        /// Actual size.
        got: usize,
    },
    /// The eigenvalue solver (faer) did not converge.
    #[error("eigenvalue solver did not converge for a {size}x{size} collocation matrix")]
    Eigen {
        /// Size of the collocation matrix.
        size: usize,
    },
    /// No characteristic root could be confirmed by Newton refinement.
    #[error("no characteristic root confirmed (collocation nodes = {nodes})")]
    NoRoots {
        /// Number of Chebyshev nodes used.
        nodes: usize,
    },
    /// A delay-margin computation needs the delay's matrix to have rank <= 1.
    #[error("delay index {index}: its coefficient matrix has rank > 1 (minor {minor:e})")]
    NotRankOne {
        /// Index of the delay.
        index: usize,
        /// Size of the largest 2x2 minor found.
        minor: f64,
    },
    /// Writing a figure failed.
    #[error("plot `{path}`: {message}")]
    Plot {
        /// Output path.
        path: String,
        /// Backend message.
        message: String,
    },
}

/// Checks that `value` is finite and satisfies `ok`; otherwise an [`StabilityError::InvalidParameter`].
pub(crate) fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<f64, StabilityError> {
    if value.is_finite() && ok {
        Ok(value)
    } else {
        Err(StabilityError::InvalidParameter {
            field,
            value,
            reason,
        })
    }
}
