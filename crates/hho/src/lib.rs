//! Generic, parallel and deterministic population metaheuristics for box-bounded minimisation.
//!
//! * [`hho`]: Harris Hawks Optimization (Heidari et al., FGCS 97 (2019) 849-872) with every
//!   point where the paper and the authors' code differ as a named option.
//! * [`de`]: differential evolution (DE/rand/1/bin and DE/best/1/bin).
//! * [`pso`]: inertia-weight particle swarm (Clerc-Kennedy constriction constants).
//! * [`random_search`]: uniform random sampling, the floor.
//!
//! The problem is an [`Objective`] (bounds + cost, with a bulk evaluation that runs in parallel
//! under [`Parallelism::Rayon`]); a [`Solver`] is a state machine (`init`, `next_iter`) driven
//! by an [`Executor`] that owns termination and calls [`IterObserver`]s such as [`IterLog`].
//! Solvers ask for costs through [`Objective::cost_bulk_below`], with the bar each point is compared
//! against, so an objective may stop an evaluation once its cost is known to lose; the run is the
//! same as with exact costs ([`ExactCosts`]).
//!
//! Determinism: every solver draws all its random numbers serially from one `ChaCha8Rng` seeded
//! from the validated parameters, in a fixed order, and evaluates points independently; results
//! are bit-identical for any [`Parallelism`] and any rayon thread count. Costs are minimised;
//! NaN and infinite costs are ranked worst ([`better`]); ties go to the lowest index.
//!
//! This crate knows nothing about the application (UAVs, controllers): it sees points in a box.
//!
//! ```
//! use tautline_hho::{Bounds, Executor, FnObjective, Parallelism};
//! use tautline_hho::de::{De, DeParams};
//! let f = FnObjective::new(Bounds::uniform(3, -5.0, 5.0).unwrap(), |x: &[f64]| {
//!     x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum()
//! });
//! let de = De::new(DeParams::new(20, 200).seed(1).check().unwrap());
//! let out = Executor::new(&f, de).parallelism(Parallelism::Rayon).run().unwrap();
//! assert!(out.report.best_position.iter().all(|v| (v - 1.0).abs() < 1e-4));
//! ```

pub mod benchmarks;
pub mod de;
mod error;
mod executor;
pub mod hho;
mod objective;
pub mod pso;
pub mod random_search;
mod solver;
pub mod testfns;

pub use error::Error;
pub use executor::{
    Executor, Finished, IterLog, IterObserver, IterRecord, RunReport, TerminationReason,
};
pub(crate) use objective::check_objective;
pub use objective::{
    Bounds, ExactCosts, FnObjective, Objective, Parallelism, argmin, better, better_or_equal,
};
pub use solver::{IterState, Solver};
