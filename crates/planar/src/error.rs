//! Typed errors of the planar models. Every variant names the field and the value.

/// What can go wrong when setting up a planar run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanarError {
    /// A parameter out of its range: `field tether.segments = 0 must be >= 1`.
    #[error("field {field} = {value} {requirement}")]
    Invalid {
        /// Dotted name of the field or flag.
        field: String,
        /// The offending value, formatted.
        value: String,
        /// The requirement it breaks.
        requirement: String,
    },
    /// The scenario or Table 1 could not be used (the message names the field).
    #[error("{0}")]
    Setup(String),
}

impl PlanarError {
    /// An [`PlanarError::Invalid`] for `field = value`.
    pub fn invalid(
        field: &str,
        value: impl std::fmt::Display,
        requirement: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            field: field.to_owned(),
            value: value.to_string(),
            requirement: requirement.into(),
        }
    }
}
