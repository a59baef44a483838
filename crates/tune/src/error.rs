//! Typed errors of the tuning crate.

use thiserror::Error;

/// What can go wrong when setting up or running a tuning.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum TuneError {
    /// The closed loop could not be prepared (scenario, delays, parameters).
    #[error(transparent)]
    Control(#[from] tautline_control::ControlError),
    /// The optimiser rejected its settings.
    #[error(transparent)]
    Optimizer(#[from] tautline_hho::Error),
    /// A stability analysis failed.
    #[error(transparent)]
    Stability(#[from] tautline_stability::StabilityError),
    /// A fixture could not be read.
    #[error(transparent)]
    Fixture(#[from] tautline_model::error::FixtureError),
    /// A scenario (or a realisation of its uncertainty) failed its check.
    #[error(transparent)]
    Scenario(#[from] tautline_model::error::ValidationError),
    /// A planar model (`tautline-planar`) could not be set up or run.
    #[error(transparent)]
    Planar(#[from] tautline_planar::PlanarError),
    /// A figure or file could not be written.
    #[error("writing {path}: {message}")]
    Write {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
    /// A command would hold more evaluators' tables at once than the memory budget allows
    /// ([`tautline_control::MEMORY_BUDGET_BYTES`], per command).
    #[error(
        "{what} hold{s} {count} realisations' tables at once, {steps} steps each (time.horizon_s / \
         time.step_s), {mib:.0} MiB in all, more than the budget of {budget_mib:.0} MiB per \
         command; at most {fit} fit: {remedy}",
        s = if what.ends_with('s') { "" } else { "s" },
        mib = *bytes as f64 / 1048576.0,
        budget_mib = tautline_control::MEMORY_BUDGET_BYTES as f64 / 1048576.0
    )]
    MemoryBudget {
        /// What holds them (`--threads 16`, `--samples 1024`).
        what: String,
        /// How many.
        count: u64,
        /// Steps of each.
        steps: usize,
        /// The bytes they need (saturating).
        bytes: u64,
        /// How many fit.
        fit: u64,
        /// What to change.
        remedy: &'static str,
    },
    /// A setting is out of range.
    #[error("{field} = {value} {requirement}")]
    BadSetting {
        /// The setting's name.
        field: &'static str,
        /// Its value.
        value: String,
        /// What it must satisfy.
        requirement: &'static str,
    },
}
