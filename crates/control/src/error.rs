//! Typed errors of the control crate; every variant names the offending value.

use thiserror::Error;

/// Everything that can be wrong with a controller or a closed-loop set-up.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ControlError {
    /// A controller name that is not `rtdc` or `rc`.
    #[error("unknown controller {name:?} (expected one of: rtdc, rc)")]
    UnknownController {
        /// The rejected name.
        name: String,
    },
    /// The parameter list has the wrong length for the controller.
    #[error("controller {controller} takes {expected} parameters ({names}), got {got}")]
    WrongParamCount {
        /// Controller name.
        controller: &'static str,
        /// Expected count.
        expected: usize,
        /// Parameter names in order.
        names: &'static str,
        /// Count given.
        got: usize,
    },
    /// A parameter that is not a number.
    #[error("controller {controller}: parameter {index} ({name}) = {text:?} is not a number")]
    NotANumber {
        /// Controller name.
        controller: &'static str,
        /// 1-based position in the list.
        index: usize,
        /// The parameter's name at that position (`"beyond the list"` past the last one).
        name: &'static str,
        /// The rejected text.
        text: String,
    },
    /// A parameter outside `[0, MAX_PARAM]` or not finite.
    #[error("controller {controller}: parameter {name} = {value} must be finite and in [0, {max}]")]
    BadParam {
        /// Controller name.
        controller: &'static str,
        /// Parameter name.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The largest accepted value.
        max: f64,
    },
    /// The simulation set-up was rejected by the integrator (step, horizon, delays, period).
    #[error("simulation set-up: {0}")]
    Dynamics(#[from] tautline_dynamics::DynamicsError),
    /// An initial-position override that is not finite.
    #[error("initial position x0 = {value} m must be finite")]
    BadInitialPosition {
        /// The rejected value.
        value: f64,
    },
    /// An initial state beyond the simulation's divergence bound: the run would end before its
    /// first node.
    #[error(
        "initial {name} = {v} {unit} is beyond the divergence bound {bound} {unit} of the simulation: the run would end before its first node",
        v = tautline_model::error::shown(*value)
    )]
    InitialStateBeyondBound {
        /// `position x0` or `velocity v0`.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// Its unit.
        unit: &'static str,
        /// The divergence bound.
        bound: f64,
    },
    /// The per-step tables of a time grid would exceed the memory budget.
    #[error(
        "the time grid (time.horizon_s / time.step_s) has {steps} steps, whose per-step tables would need {bytes} bytes ({mib:.1} MiB), more than the budget of {budget} bytes ({budget_mib:.0} MiB): use a shorter horizon or a larger step",
        mib = *bytes as f64 / 1048576.0,
        budget_mib = *budget as f64 / 1048576.0
    )]
    TimeGridTooLarge {
        /// Steps of the grid.
        steps: usize,
        /// Bytes the tables would need (saturating at `u64::MAX`).
        bytes: u64,
        /// The budget, bytes ([`crate::eval::MEMORY_BUDGET_BYTES`]).
        budget: u64,
    },
    /// A lane width name that is not one of `auto`, `scalar`, `avx2`, `avx512`.
    #[error("unknown lane width {name:?} (expected one of: auto, scalar, avx2, avx512)")]
    UnknownLaneWidth {
        /// The rejected name.
        name: String,
    },
    /// A lane width this CPU cannot run.
    #[error("lane width {width} is not available on this CPU (use auto or scalar)")]
    LaneWidthUnavailable {
        /// The requested width.
        width: &'static str,
    },
    /// `specs` and `out` of a batch differ in length.
    #[error("batch of {specs} specs but {out} output slots")]
    BatchLength {
        /// Number of specs.
        specs: usize,
        /// Number of output slots.
        out: usize,
    },
    /// A shared batch's queue was built over a different number of specs.
    #[error("batch of {specs} specs but a queue of {queue}")]
    QueueLength {
        /// Number of specs.
        specs: usize,
        /// Candidates in the queue.
        queue: usize,
    },
    /// `specs` and `caps` of a capped batch differ in length.
    #[error("batch of {specs} specs but {caps} fitness caps")]
    CapsLength {
        /// Number of specs.
        specs: usize,
        /// Number of caps.
        caps: usize,
    },
}
