//! Typed errors of the dynamics crate. Every variant names the offending value.

use thiserror::Error;

/// A number as the messages show it: as written for ordinary magnitudes, in exponent form outside
/// `[1e-5, 1e16)` (`1e300`, not three hundred digits).
fn shown(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Everything that can be wrong with a simulation set-up. No input makes this crate panic.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DynamicsError {
    /// The step `h` must be finite and strictly positive.
    #[error("step h = {h} s must be finite and > 0")]
    BadStep {
        /// The rejected step, in seconds.
        h: f64,
    },
    /// The horizon must be finite and non-negative.
    #[error("horizon = {horizon} s must be finite and >= 0")]
    BadHorizon {
        /// The rejected horizon, in seconds.
        horizon: f64,
    },
    /// The horizon must be a whole number of steps (within 1e-9 of a step).
    #[error("horizon = {horizon} s is not a whole number of steps of h = {h} s ({ratio} steps)")]
    HorizonNotWhole {
        /// The horizon, in seconds.
        horizon: f64,
        /// The step, in seconds.
        h: f64,
        /// horizon / h.
        ratio: f64,
    },
    /// The input delay must be finite and strictly positive.
    #[error("delay tau = {tau} s must be finite and > 0")]
    BadDelay {
        /// The rejected delay, in seconds.
        tau: f64,
    },
    /// The delay bound must be finite.
    #[error("delay bound tau_max = {tau_max} s must be finite and > 0")]
    BadDelayBound {
        /// The rejected bound, in seconds.
        tau_max: f64,
    },
    /// The input delay must cover at least one step: the fixed-step driver reads delayed
    /// inputs from the nodes behind the newest one (a shorter delay would need the current
    /// step's own unknown input).
    #[error(
        "delay tau = {tau} s is below the step h = {h} s: use a delay of at least one step or a smaller step"
    )]
    DelayBelowStep {
        /// The delay, in seconds.
        tau: f64,
        /// The step, in seconds.
        h: f64,
    },
    /// The delay may not exceed the bound the delay line was sized for.
    #[error("delay tau = {tau} s exceeds the delay bound tau_max = {tau_max} s")]
    DelayAboveBound {
        /// The delay, in seconds.
        tau: f64,
        /// The bound, in seconds.
        tau_max: f64,
    },
    /// The delay bound must cover at least one step.
    #[error("delay bound tau_max = {tau_max} s is below the step h = {h} s")]
    DelayBoundBelowStep {
        /// The bound, in seconds.
        tau_max: f64,
        /// The step, in seconds.
        h: f64,
    },
    /// A sampled-data controller's period must be a whole, positive number of steps.
    #[error(
        "sampling period = {period} s must be finite, > 0 and a whole number of steps of h = {h} s"
    )]
    BadSamplingPeriod {
        /// The period, in seconds.
        period: f64,
        /// The step, in seconds.
        h: f64,
    },
    /// A sampled-data controller's period longer than the horizon would never update its hold.
    #[error(
        "sampling period = {period} s is longer than the horizon of {horizon} s: the held input would never be updated"
    )]
    SamplingPeriodBeyondHorizon {
        /// The period, in seconds.
        period: f64,
        /// The horizon, in seconds.
        horizon: f64,
    },
    /// A simulation of one controller model was asked for as the other.
    #[error("a {wanted} simulation was asked for, but the spec is {spec}")]
    WrongControllerModel {
        /// The model asked for.
        wanted: &'static str,
        /// What the spec describes.
        spec: &'static str,
    },
    /// A switching time (breakpoint) must be finite.
    #[error("breakpoint t = {t} s must be finite")]
    BadBreakpoint {
        /// The rejected time, in seconds.
        t: f64,
    },
    /// The divergence bound must be positive (or infinite to disable it).
    #[error("divergence bound = {bound} must be > 0 (use f64::INFINITY to disable)")]
    BadDivergenceBound {
        /// The rejected bound.
        bound: f64,
    },
    /// A delay-line capacity below the minimum the delay bound needs.
    #[error(
        "delay-line capacity {capacity} nodes is below the minimum {minimum} for tau_max = {tau_max} s"
    )]
    CapacityTooSmall {
        /// Requested capacity.
        capacity: usize,
        /// Minimum capacity.
        minimum: usize,
        /// The bound, in seconds.
        tau_max: f64,
    },
    /// The delay line for this delay bound and step would hold more nodes than allowed.
    #[error(
        "delay bound tau_max = {t} s at step h = {h} s needs a delay line of {n} nodes, more than the {max} allowed: use a smaller tau_max or a larger step",
        t = shown(*tau_max),
        n = shown(*nodes)
    )]
    DelayLineTooLarge {
        /// The bound, in seconds.
        tau_max: f64,
        /// The step, in seconds.
        h: f64,
        /// Nodes needed (before rounding to a power of two when the request is explicit).
        nodes: f64,
        /// The most allowed ([`crate::MAX_DELAY_LINE_NODES`]).
        max: usize,
    },
    /// The linear decay rate of a state (ETD hint) must be finite and non-negative.
    #[error("linear decay rate of controller state {index} = {rate} 1/s must be finite and >= 0")]
    BadDecayRate {
        /// Index of the controller state.
        index: usize,
        /// The rejected rate.
        rate: f64,
    },
    /// More breakpoints fall inside one step than a step can be split at.
    #[error(
        "{count} breakpoints fall inside the step containing t = {t} s (at most {max}): use a smaller step"
    )]
    TooManyBreakpoints {
        /// The first breakpoint of that step, seconds.
        t: f64,
        /// How many fall in the step.
        count: usize,
        /// The most allowed.
        max: usize,
    },
    /// The horizon has more steps than this crate indexes.
    #[error("horizon of {steps} steps is too long")]
    TooManySteps {
        /// horizon / h.
        steps: f64,
    },
}
