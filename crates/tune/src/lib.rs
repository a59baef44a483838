//! # tautline-tune
//!
//! The controller tuning of the paper's Section 4 and the jobs every front end runs (the CLI, the
//! sweep's cells, the reproduction of `tautline-reproduce`):
//!
//! * [`objective`]: the fitness (reading.md s.6) of one closed-loop simulation per candidate as an
//!   [`tautline_hho::Objective`], with the GUUB penalty of Remark 5 (weight a setting, default 0)
//!   and an optional exponential-stability constraint from the stability crate.
//! * [`run`]: one tuning run with HHO (1000 hawks x 100 iterations in the paper), DE, PSO or random
//!   search, recording Table 2's iterations and the per-iteration history of Figures 5-6.
//! * [`jobs`]: the tuning job every front end runs, its settings checked once
//!   (`TuningParams -> check() -> TuningJob`, `run` -> `TuningRecord`).
//! * [`pool`]: the worker pool's size for a `--threads` request (capped where more only contend).
//!
//! Invariants: this crate wires the others together and owns no physics, no integrator, no
//! optimiser and no stability method of its own.

mod error;
pub mod figures;
pub mod jobs;
pub mod objective;
pub mod pool;
pub mod robust;
pub mod robust_figures;
pub mod robust_tuning;
pub mod run;

pub use error::TuneError;
pub use objective::{CostParts, StabilityCheck, TuningObjective, sum_cap};
pub use run::{
    IterationRow, Optimizer, TuningConfig, TuningResult, robust_cost, tune, tune_robust,
};
