//! # tautline-control
//!
//! The closed loop of Sections 3-4 of Liang, Bai & Meng (Drones 2025, 9(9), 617): the design
//! model (4) with its unknown input delay and the cable's tension limit, the robust time-delay
//! compensator (RTDC, eqs. (8) and (12)), the comparison controller RC, and the per-run metrics
//! including the paper's fitness.
//!
//! * [`plant`]: [`TuavPlant`], eq. (4) `x'' = f(x') + g(t) u(t - tau) + d(t)`; [`InputLimit`].
//! * [`controllers`]: [`Rtdc`], [`Rc`] for both controller models of `tautline-dynamics`
//!   (continuous, integrated by ETDRK4 with the filter pole exact; sampled-data with an exact
//!   discrete filter step), and the [`LoopController`] trait.
//! * [`params`]: `RtdcParams -> check() -> ValidRtdc`, `RcParams -> check() -> ValidRc`,
//!   [`ControllerKind`], [`ControllerSpec`].
//! * [`metrics`]: [`FitnessOnly`] and [`MetricsObserver`] observers, [`Metrics`].
//! * [`eval`]: [`Evaluator`], the reusable, `Sync`, allocation-free evaluator the tuner calls.
//! * [`lanes`]: [`Evaluator::fitness_batch`], the same fitness for many candidates in SIMD lanes.
//! * [`mod@oracle`]: the oracle bound of a realisation: can any admissible input keep the bound?
//! * [`figures`]: Figures 7-9 (SVG) and the trajectory CSV.
//!
//! # Sign conventions
//! `x` horizontal position (m), `+x` downwind; `e = x_d - x`; `u` the cable input (m/s^2); tension
//! `T = -m u`, limited to `[T_min, T_max]`, i.e. `u` in `[-T_max/m, -T_min/m]`.
//!
//! ```
//! use tautline_control::{ControllerKind, EvalOptions, Evaluator};
//! let scenario = tautline_model::fixtures::load_scenario("table2").unwrap();
//! let ev = Evaluator::new(&scenario, EvalOptions::default()).unwrap();
//! let mut ws = ev.workspace();
//! let f = ev.fitness(&mut ws, ControllerKind::Rc, &[1.0, 0.1, 2.0, 1.0, 0.05]).unwrap();
//! assert!(f.is_finite() && f >= 0.0);
//! ```
//!
//! # Invariants
//! The crate knows the paper's loop but not the integrator's internals (it only implements the
//! driver's traits) nor any optimiser; it never panics on user input, never returns NaN as a
//! fitness, and allocates nothing per `fitness_of` (`fitness_batch` allocates its lane delay line
//! once per call, never per step).

pub mod controllers;
pub mod error;
pub mod eval;
pub mod figures;
pub mod golden;
pub mod lanes;
mod law;
pub mod metrics;
pub mod oracle;
pub mod params;
pub mod plant;

pub use controllers::{LoopController, Rc, Rtdc, decay_step, exact_rate_weight};
pub use error::ControlError;
pub use eval::{
    EvalOptions, Evaluator, MEMORY_BUDGET_BYTES, TracePoint, TraceRecorder, Trajectory,
    check_memory_budget, evaluators_within_budget,
};
pub use lanes::samples::metrics_of_samples;
pub use lanes::{BatchQueue, BatchStats, LaneWidth};
pub use metrics::{FitnessConstants, FitnessOnly, Metrics, MetricsObserver, MetricsSetup, RunEnd};
pub use oracle::{OracleOutcome, Proof, Verdict, oracle, oracles};
pub use params::{
    ControllerKind, ControllerSpec, K2_ALGEBRAIC_S, MAX_PARAM, RcParams, RtdcParams, ValidRc,
    ValidRtdc,
};
pub use plant::{InputLimit, TuavPlant};
