//! Typed errors of the sweep crate: every variant names the file, field, value or cell at fault.

use std::path::PathBuf;

/// What can go wrong in a sweep. [`SweepError::is_bad_input`] tells the user's input (exit code
/// 2 in the CLI) from a failure while running or merging (exit code 1).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The spec (or a value in it, or an option) is invalid.
    #[error("{context}: {message}")]
    Spec {
        /// Where: the spec file, the axis, the option.
        context: String,
        /// What is wrong, naming the value.
        message: String,
    },
    /// A scenario (the base one, or a cell's edited one) does not load.
    #[error("{context}: {source}")]
    Scenario {
        /// Which cell or axis value made it.
        context: String,
        /// The loader's error (names the field and value).
        #[source]
        source: Box<tautline_model::error::FixtureError>,
    },
    /// The out folder holds the parts of another spec.
    #[error(
        "{path} holds records of another spec (spec hash {found}; this spec's is {expected}): use another --out folder"
    )]
    OtherSpec {
        /// The file holding the other spec's hash.
        path: PathBuf,
        /// Its hash.
        found: String,
        /// This spec's hash.
        expected: String,
    },
    /// The out folder holds a part file no sweep claimed (no spec file beside it): the sweep
    /// would take it for its own and cut it.
    #[error(
        "{path} is not a sweep's part file (the folder has no spec file of a sweep): use another --out folder, or remove it"
    )]
    NotOurs {
        /// The file.
        path: PathBuf,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A record (not the last one of its file) does not parse, or does not belong to this spec's
    /// cells.
    #[error("{place}: corrupt record: {message}")]
    Corrupt {
        /// `file:line`.
        place: String,
        /// What is wrong.
        message: String,
    },
    /// A cell recorded twice with different values.
    #[error(
        "cell {cell} is recorded twice with different values: at {first} and at {second} ({what} differs)"
    )]
    Conflict {
        /// The cell index.
        cell: u64,
        /// `file:line` of the first record.
        first: String,
        /// `file:line` of the second.
        second: String,
        /// The first input or result that differs.
        what: String,
    },
    /// Cells without a record.
    #[error("{count} of {cells} cells have no record: {list}; rerun with:\n{commands}")]
    Incomplete {
        /// How many are missing.
        count: u64,
        /// Cells of the sweep.
        cells: u64,
        /// The missing cells, as ranges (`3, 7-9`).
        list: String,
        /// The commands that run them, one a line.
        commands: String,
        /// The missing cell indices.
        missing: Vec<u64>,
    },
    /// A cell's run failed (the tuning or Monte Carlo refused its settings).
    #[error("cell {cell}: {message}")]
    Cell {
        /// The cell index.
        cell: u64,
        /// The cause.
        message: String,
    },
    /// A table or figure could not be written.
    #[error("writing {path}: {message}")]
    Output {
        /// The file.
        path: PathBuf,
        /// The cause.
        message: String,
    },
}

impl SweepError {
    /// True for the user's input (spec, scenario, options, out folder of another spec).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            SweepError::Spec { .. }
                | SweepError::Scenario { .. }
                | SweepError::OtherSpec { .. }
                | SweepError::NotOurs { .. }
        )
    }

    pub(crate) fn spec(context: impl Into<String>, message: impl Into<String>) -> Self {
        SweepError::Spec {
            context: context.into(),
            message: message.into(),
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| SweepError::Io { path, source }
    }
}
