//! Typed errors of the model crate. Every variant names the file (or context), the field and the
//! offending value, so a user can fix the input without reading the code.

use std::path::PathBuf;

/// A value that parsed but is out of its allowed range (or inconsistent with another value).
///
/// Displays as `"{context}: field {field} = {value} {requirement}"`, e.g.
/// `scenario table2: field plant.mass_kg = -1 must be > 0`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{context}: field {field} = {value} {requirement}")]
pub struct ValidationError {
    /// What was being validated, e.g. `scenario table2` or `table1 /path/table1.json`.
    pub context: String,
    /// Dotted path of the offending field, e.g. `plant.mass_kg`.
    pub field: String,
    /// The offending value, formatted.
    pub value: String,
    /// The requirement it breaks, e.g. `must be > 0`.
    pub requirement: String,
}

/// Everything that can go wrong when reading a fixture or a user-supplied JSON file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FixtureError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// File that was being read.
        path: PathBuf,
        /// Underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid JSON for the expected schema (syntax error, missing or unknown
    /// field, text where a number belongs, ...).
    #[error("{path}: field {field}: {message}")]
    Parse {
        /// File that was being parsed.
        path: PathBuf,
        /// Dotted path of the field where parsing failed (`.` for the top level).
        field: String,
        /// The parser's message (includes the offending value where serde reports it).
        message: String,
    },
    /// The file parsed but a value is out of range.
    #[error("{path}: {error}")]
    Invalid {
        /// File that was being validated.
        path: PathBuf,
        /// What is wrong, naming the field and value.
        #[source]
        error: ValidationError,
    },
    /// A scenario name that is neither a path nor a file in `fixtures/scenarios/`.
    #[error(
        "unknown scenario {name:?}: no file {path}; the scenarios there are {} (or give the path of a JSON file)",
        known_list(known)
    )]
    UnknownScenario {
        /// The name as given.
        name: String,
        /// Where it was looked for.
        path: PathBuf,
        /// The scenario names that do exist (empty when there are none or the folder cannot be
        /// read).
        known: Vec<String>,
    },
}

fn known_list(known: &[String]) -> String {
    if known.is_empty() {
        "none (no scenario file found there)".to_owned()
    } else {
        known.join(", ")
    }
}

impl FixtureError {
    /// The field this error is about, if it is about one (`None` for I/O errors).
    pub fn field(&self) -> Option<&str> {
        match self {
            FixtureError::Parse { field, .. } => Some(field),
            FixtureError::Invalid { error, .. } => Some(&error.field),
            FixtureError::Io { .. } | FixtureError::UnknownScenario { .. } => None,
        }
    }
}

/// Small helper that validates values and builds [`ValidationError`]s with a fixed context.
#[derive(Debug, Clone)]
pub(crate) struct Checker {
    context: String,
}

/// A number as error messages show it: as written for ordinary magnitudes (`0.5`, `1`, `150`),
/// in exponent form outside `[1e-5, 1e16)` (`1e300`, not three hundred digits).
pub fn shown(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

impl Checker {
    pub(crate) fn new(context: impl Into<String>) -> Self {
        Self {
            context: context.into(),
        }
    }

    pub(crate) fn fail(
        &self,
        field: &str,
        value: impl std::fmt::Display,
        requirement: impl Into<String>,
    ) -> ValidationError {
        ValidationError {
            context: self.context.clone(),
            field: field.to_owned(),
            value: value.to_string(),
            requirement: requirement.into(),
        }
    }

    /// `value` must be finite.
    pub(crate) fn finite(&self, field: &str, value: f64) -> Result<f64, ValidationError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.fail(field, shown(value), "must be finite"))
        }
    }

    /// `value` must be finite and meet `holds`; otherwise the error states `requirement`.
    fn finite_and<R: Into<String>>(
        &self,
        field: &str,
        value: f64,
        holds: impl FnOnce(f64) -> bool,
        requirement: impl FnOnce() -> R,
    ) -> Result<f64, ValidationError> {
        self.finite(field, value)?;
        if holds(value) {
            Ok(value)
        } else {
            Err(self.fail(field, shown(value), requirement()))
        }
    }

    /// `value` must be finite and > 0.
    pub(crate) fn positive(&self, field: &str, value: f64) -> Result<f64, ValidationError> {
        self.finite_and(field, value, |v| v > 0.0, || "must be > 0")
    }

    /// `value` must be finite and >= 0.
    pub(crate) fn non_negative(&self, field: &str, value: f64) -> Result<f64, ValidationError> {
        self.finite_and(field, value, |v| v >= 0.0, || "must be >= 0")
    }

    /// `value` must be finite and at least `min` (`what` names the bound in the message).
    pub(crate) fn at_least(
        &self,
        field: &str,
        value: f64,
        min: f64,
        what: &str,
    ) -> Result<f64, ValidationError> {
        self.finite_and(
            field,
            value,
            |v| v >= min,
            || format!("must be >= {what} = {}", shown(min)),
        )
    }

    /// `value` must be finite and strictly greater than `min`.
    pub(crate) fn greater_than(
        &self,
        field: &str,
        value: f64,
        min: f64,
        what: &str,
    ) -> Result<f64, ValidationError> {
        self.finite_and(
            field,
            value,
            |v| v > min,
            || format!("must be > {what} = {}", shown(min)),
        )
    }

    /// `[lo, hi]` must be finite with `lo < hi`.
    pub(crate) fn interval(
        &self,
        field: &str,
        lohi: [f64; 2],
    ) -> Result<[f64; 2], ValidationError> {
        let [lo, hi] = lohi;
        // The value's text only when it is reported.
        let text = || format!("[{}, {}]", shown(lo), shown(hi));
        if !lo.is_finite() || !hi.is_finite() {
            return Err(self.fail(field, text(), "must have finite bounds"));
        }
        if lo < hi {
            Ok(lohi)
        } else {
            Err(self.fail(field, text(), "must satisfy lo < hi"))
        }
    }

    /// A text field must not be empty.
    pub(crate) fn non_empty(&self, field: &str, value: &str) -> Result<(), ValidationError> {
        if value.trim().is_empty() {
            Err(self.fail(field, format!("{value:?}"), "must not be empty"))
        } else {
            Ok(())
        }
    }
}
