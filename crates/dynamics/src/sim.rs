//! The simulation driver: fixed-step integration of a plant with a delayed input, a controller
//! whose states are integrated with it (or sampled with a zero-order hold), and the sliding window
//! `W(t) = int_{t - tau_max}^t u(s) ds` carried as a state, `W' = u(t) - u(t - tau_max)`.

// The stage arithmetic indexes several same-length arrays in lockstep; index loops read best.
#![allow(
    clippy::needless_range_loop,
    reason = "the stage arithmetic indexes several same-length arrays in lockstep"
)]

use crate::DynamicsError;
use crate::delay::{DelayLine, History, Interpolation};
use crate::etd::EtdCoefficients;
use crate::grid::{Delays, GRID_SNAP, TimeGrid, on_grid};
use crate::lane::{self, Scalar};
use crate::system::{
    Controller, Flow, Observer, Plant, SampledController, Stage, StageNode, StageValues, StepView,
};
use serde::{Deserialize, Serialize};

/// The explicit one-step method. Controller states with a linear decay rate (see
/// [`Controller::decay_rates`]) use the exponential version of each (exponential Euler, ETD2RK,
/// ETDRK4), which reduces to the classic method when the rate is zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Scheme {
    /// Explicit Euler, order 1.
    Euler,
    /// Heun (explicit trapezoid), order 2.
    Heun,
    /// Classic Runge-Kutta, order 4 (the default).
    #[default]
    Rk4,
}

/// How a run ended. A diverging simulation is an outcome, not an error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Outcome {
    /// Every step was taken.
    Completed,
    /// The observer asked to stop at `t_s`.
    Stopped {
        /// Time of the stop, seconds.
        t_s: f64,
    },
    /// A state or the input became non-finite or left the divergence bound at `t_s`.
    Diverged {
        /// Time of the divergence, seconds.
        t_s: f64,
        /// True when a value was non-finite, false when it only exceeded the bound.
        non_finite: bool,
    },
}

/// What a run returns besides what its observer gathered.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary<const NP: usize, const NC: usize> {
    /// How it ended.
    pub outcome: Outcome,
    /// Steps taken.
    pub steps: usize,
    /// Final plant state.
    pub y: [f64; NP],
    /// Final controller state.
    pub xc: [f64; NC],
    /// Final window state `W`.
    pub w: f64,
}

/// The divergence bound of a run: a run whose state or input exceeds it in absolute value (or
/// becomes non-finite) has diverged ([`Outcome::Diverged`]). [`SimSpec::new`]'s default.
pub const DIVERGENCE_BOUND: f64 = 1e9;

/// The settings of a simulation, validated once by [`SimSpec::check`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimSpec {
    /// Step h, seconds.
    pub h_s: f64,
    /// Horizon, seconds (a whole number of steps).
    pub horizon_s: f64,
    /// The plant's input delay tau, seconds.
    pub tau_s: f64,
    /// The delay bound tau_max (the window length), seconds.
    pub tau_max_s: f64,
    /// One-step method.
    pub scheme: Scheme,
    /// Delay-line interpolation (forced to zero-order hold in the sampled-data model).
    pub interpolation: Interpolation,
    /// Known switching times of the input (s), besides those the delays create.
    pub switching_times_s: Vec<f64>,
    /// How many generations of delay-induced breakpoints to land on (`i tau + j tau_max` with
    /// `1 <= i + j <= generations`). First-generation landing is what keeps RK4 at order 4.
    pub breakpoint_generations: usize,
    /// Land steps on breakpoints (split the step that contains one). Off only for order studies.
    pub land_breakpoints: bool,
    /// A run is declared diverged when any state exceeds this in absolute value.
    pub divergence_bound: f64,
    /// Delay-line capacity in nodes (`None`: the minimum for tau_max).
    pub capacity: Option<usize>,
    /// `Some(T)`: the sampled-data controller model with period T (a whole number of steps).
    pub sampling_period_s: Option<f64>,
}

impl SimSpec {
    /// Defaults: RK4, Hermite, landing on two generations of breakpoints, divergence bound
    /// [`DIVERGENCE_BOUND`].
    pub fn new(h_s: f64, horizon_s: f64, tau_s: f64, tau_max_s: f64) -> Self {
        Self {
            h_s,
            horizon_s,
            tau_s,
            tau_max_s,
            scheme: Scheme::Rk4,
            interpolation: Interpolation::Hermite,
            switching_times_s: Vec::new(),
            breakpoint_generations: 2,
            land_breakpoints: true,
            divergence_bound: DIVERGENCE_BOUND,
            capacity: None,
            sampling_period_s: None,
        }
    }

    /// Validates every field and allocates the prototype delay line: a [`Simulation::Continuous`]
    /// without a sampling period, a [`Simulation::Sampled`] with one. The only other allocation
    /// of a simulation is [`Simulation::workspace`].
    pub fn check(&self) -> Result<Simulation, DynamicsError> {
        let grid = TimeGrid::new(self.h_s, self.horizon_s)?;
        let delays = Delays::new(self.tau_s, self.tau_max_s, self.h_s)?;
        if self.divergence_bound.is_nan() || self.divergence_bound <= 0.0 {
            return Err(DynamicsError::BadDivergenceBound {
                bound: self.divergence_bound,
            });
        }
        let h = grid.h();
        let period_steps = match self.sampling_period_s {
            None => None,
            Some(p) => match on_grid(p, h) {
                Some(k) if p.is_finite() && k >= 1 => {
                    if k as usize > grid.n_steps() {
                        return Err(DynamicsError::SamplingPeriodBeyondHorizon {
                            period: p,
                            horizon: grid.horizon(),
                        });
                    }
                    Some(k as usize)
                }
                _ => return Err(DynamicsError::BadSamplingPeriod { period: p, h }),
            },
        };
        for &t in &self.switching_times_s {
            if !t.is_finite() {
                return Err(DynamicsError::BadBreakpoint { t });
            }
        }
        let interp = if period_steps.is_some() {
            Interpolation::ZeroOrderHold
        } else {
            self.interpolation
        };
        let buffer = DelayLine::new(delays.tau_max(), h, self.capacity, interp)?;
        let breakpoints = if self.land_breakpoints {
            breakpoints(
                &grid,
                &delays,
                &self.switching_times_s,
                self.breakpoint_generations,
                period_steps,
            )
        } else {
            Vec::new()
        };
        // A step is split into at most MAX_PIECES_PER_STEP pieces: refuse, rather than silently
        // skip, more breakpoints in one step.
        let mut i = 0;
        while i < breakpoints.len() {
            let step = (breakpoints[i] / h).floor();
            let j = breakpoints[i..]
                .iter()
                .take_while(|t| (*t / h).floor() == step)
                .count();
            if j > MAX_PIECES_PER_STEP {
                return Err(DynamicsError::TooManyBreakpoints {
                    t: breakpoints[i],
                    count: j,
                    max: MAX_PIECES_PER_STEP,
                });
            }
            i += j;
        }
        let plan_tau = ReadPlan::new(delays.tau(), h, interp);
        let plan_tau_max = ReadPlan::new(delays.tau_max(), h, interp);
        let setup = Setup {
            grid,
            delays,
            scheme: self.scheme,
            plan_tau,
            plan_tau_max,
            n_hist_end: plan_tau.n_hist.max(plan_tau_max.n_hist),
            end_is_next_start: plan_tau.end_is_next_start() && plan_tau_max.end_is_next_start(),
            proto: buffer,
            breakpoints,
            bound: self.divergence_bound,
        };
        Ok(match period_steps {
            None => Simulation::Continuous(ContinuousSim { s: setup }),
            Some(period_steps) => Simulation::Sampled(SampledSim {
                s: setup,
                period_steps,
            }),
        })
    }

    /// [`SimSpec::check`] for the continuous controller model: refuses a spec with a sampling
    /// period.
    pub fn check_continuous(&self) -> Result<ContinuousSim, DynamicsError> {
        self.check()?.continuous()
    }

    /// [`SimSpec::check`] for the sampled-data controller model: refuses a spec without a
    /// sampling period.
    pub fn check_sampled(&self) -> Result<SampledSim, DynamicsError> {
        self.check()?.sampled()
    }
}

/// The most breakpoints one step may contain (a step is split into at most this many + 1 pieces).
pub const MAX_PIECES_PER_STEP: usize = 16;

/// The off-grid breakpoints in `(0, horizon)`, sorted, deduplicated.
fn breakpoints(
    grid: &TimeGrid,
    d: &Delays,
    switching: &[f64],
    generations: usize,
    period_steps: Option<usize>,
) -> Vec<f64> {
    let h = grid.h();
    let horizon = grid.horizon();
    let mut bases: Vec<f64> = vec![0.0];
    bases.extend(
        switching
            .iter()
            .copied()
            .filter(|t| *t >= 0.0 && *t < horizon),
    );
    if let Some(k) = period_steps {
        // A zero-order hold switches at every sample time.
        let period = k as f64 * h;
        let mut j = 1usize;
        while (j as f64) * period < horizon {
            bases.push(j as f64 * period);
            j += 1;
        }
    }
    let mut out = Vec::new();
    for (bi, &b) in bases.iter().enumerate() {
        for i in 0..=generations {
            for j in 0..=(generations - i) {
                if bi == 0 && i + j == 0 {
                    continue;
                }
                // Sample times and the origin are on the grid; user switching times count as is.
                let t = b + i as f64 * d.tau() + j as f64 * d.tau_max();
                if t > 0.0 && t < horizon && on_grid(t, h).is_none() {
                    out.push(t);
                }
            }
        }
    }
    out.sort_by(f64::total_cmp);
    out.dedup_by(|a, b| (*a - *b).abs() <= GRID_SNAP * h);
    out
}

/// Precomputed reads of one delay on the regular grid: for each stage node `c` in {0, 1/2, 1} the
/// node offset and the interpolation weights are the same at every step.
#[derive(Debug, Clone, Copy)]
struct ReadPlan {
    delay: f64,
    /// Node offset `j - n` per stage node.
    offset: [i64; 3],
    /// Weights for `(u_j, u_{j+1}, du_j, du_{j+1})` (derivative weights include h).
    weights: [[f64; 4]; 3],
    /// Stage nodes whose read lands exactly on a node (weights `(1, 0, 0, 0)`): read the node's
    /// value alone. Same value as the weighted sum, up to the sign of a zero result.
    on_node: [bool; 3],
    /// Steps `n >= n_hist` read the delay line at every stage (the delayed start of the step is
    /// at or after 0); before, each stage reads as [`DelayLine::read`] does (see
    /// [`ReadPlan::fast_read`]).
    n_hist: usize,
    /// The fast path is valid (delay at least one step).
    fast: bool,
}

/// `delay / h` in steps, snapped to a whole number when the delay is on the grid.
#[inline(always)]
fn steps_of(delay: f64, h: f64) -> f64 {
    match on_grid(delay, h) {
        Some(k) => k as f64,
        None => delay / h,
    }
}

impl ReadPlan {
    /// The read at the end of step n is the read at the start of step n + 1.
    fn end_is_next_start(&self) -> bool {
        self.fast
            && self.offset[2] == self.offset[0] + 1
            && self.weights[2] == self.weights[0]
            && self.on_node[2] == self.on_node[0]
    }

    fn new(delay: f64, h: f64, interp: Interpolation) -> Self {
        let r = steps_of(delay, h);
        let mut offset = [0i64; 3];
        let mut weights = [[0.0; 4]; 3];
        let mid = 0.5 - r;
        for (k, c) in [0.0, 0.5, 1.0].into_iter().enumerate() {
            let x = if interp == Interpolation::ZeroOrderHold {
                mid
            } else {
                c - r
            };
            let f = x.floor();
            let th = x - f;
            offset[k] = f as i64;
            weights[k] = match interp {
                Interpolation::Hermite => {
                    let w = crate::delay::hermite_weights(th);
                    [w[0], w[1], h * w[2], h * w[3]]
                }
                Interpolation::Linear => [1.0 - th, th, 0.0, 0.0],
                Interpolation::ZeroOrderHold => [1.0, 0.0, 0.0, 0.0],
            };
        }
        // n h - delay < 0  <=>  n < r
        let n_hist = r.ceil().max(0.0) as usize;
        let on_node = weights.map(|w| w == [1.0, 0.0, 0.0, 0.0]);
        Self {
            delay,
            offset,
            weights,
            on_node,
            n_hist,
            fast: r >= 1.0,
        }
    }
}

/// The delayed reads of one run, as a `Copy` value the loop keeps in registers.
#[derive(Debug, Clone, Copy)]
struct Reads {
    pt: ReadPlan,
    pm: ReadPlan,
    n_hist_end: usize,
    tau: f64,
    tau_max: f64,
    h: f64,
}

impl Reads {
    /// `(u(t - tau), u(t - tau_max))` at stage node `k` of grid step `n`.
    #[inline(always)]
    fn at<const FAST: bool, H: History>(
        &self,
        buf: &DelayLine,
        history: &H,
        n: usize,
        k: usize,
    ) -> (f64, f64) {
        if FAST {
            if n >= self.n_hist_end {
                return (self.pt.node(buf, n, k), self.pm.node(buf, n, k));
            }
            return (
                self.pt.fast_read(buf, n, k, self.h, history),
                self.pm.fast_read(buf, n, k, self.h, history),
            );
        }
        let t0 = n as f64 * self.h;
        let t = t0 + 0.5 * self.h * k as f64;
        let tm = t0 + 0.5 * self.h;
        (
            buf.read(t - self.tau, tm - self.tau, history),
            buf.read(t - self.tau_max, tm - self.tau_max, history),
        )
    }
}

impl ReadPlan {
    /// The fast read of a stage whose delayed time is at or after 0 (every stage of a step
    /// `n >= n_hist`; see [`ReadPlan::fast_read`] for the others), so `n + offset[k] >= 0`.
    #[inline(always)]
    fn node(&self, buf: &DelayLine, n: usize, k: usize) -> f64 {
        let j = n as i64 + self.offset[k];
        debug_assert!(j >= 0, "delayed read before t = 0 on the delay line");
        let j = j.max(0) as usize;
        if self.on_node[k] {
            return buf.node_fast(j);
        }
        buf.weighted(j, &self.weights[k])
    }

    /// The fast read with [`DelayLine::read`]'s rule: a stage whose delayed time is before 0
    /// reads the history there, one after 0 the delay line; at 0 exactly (in units of steps,
    /// `n + k/2 = r`) the history's `history(0)` when the step's delayed midpoint is before 0.
    #[inline(always)]
    fn fast_read<H: History>(
        &self,
        buf: &DelayLine,
        n: usize,
        k: usize,
        h: f64,
        history: &H,
    ) -> f64 {
        if n < self.n_hist {
            let c = n as f64 + 0.5 * k as f64;
            let r = steps_of(self.delay, h);
            if c < r || (c == r && n as f64 + 0.5 < r) {
                let s = c * h - self.delay;
                return history.value(s.min(0.0));
            }
        }
        self.node(buf, n, k)
    }
}

/// The fixed shape of every step of a simulation whose steps are never split: what a
/// specialised (for example lane-batched) integrator of the same scheme needs to reproduce
/// [`ContinuousSim::run`] operation for operation. Returned by [`ContinuousSim::lane_plan`] only when it
/// applies (RK4, continuous controller model, no off-grid breakpoint, both delays at least one step
/// and on the grid, so the delayed reads at the start and end of a step fall on nodes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LanePlan {
    /// Step h (s).
    pub h_s: f64,
    /// Steps in the horizon.
    pub n_steps: usize,
    /// `tau / h` (whole steps).
    pub tau_steps: usize,
    /// `tau_max / h` (whole steps).
    pub tau_max_steps: usize,
    /// Weights of the delayed read at a step's midpoint on `(u_j, u_{j+1}, du_j, du_{j+1})`, node
    /// `j = n - delay_steps` (the derivative weights include h; the same for both delays).
    pub mid_weights: [f64; 4],
    /// Delay-line capacity in nodes (a power of two, at least `tau_max_steps + 3`).
    pub capacity: usize,
    /// The divergence bound the driver applies (finite).
    pub divergence_bound: f64,
}

/// What both controller models share: the grid, the delays, their read plans, the breakpoints,
/// the bound and the prototype delay line.
#[derive(Debug, Clone)]
struct Setup {
    grid: TimeGrid,
    delays: Delays,
    scheme: Scheme,
    plan_tau: ReadPlan,
    plan_tau_max: ReadPlan,
    /// `max(plan_tau.n_hist, plan_tau_max.n_hist)`: from this step on no fast read needs history.
    n_hist_end: usize,
    /// A regular step's end reads are, bit for bit, the next step's start reads (same node, same
    /// weights), so they are reused.
    end_is_next_start: bool,
    /// The delay line a [`Workspace`] starts from (capacity and interpolation of this simulation).
    proto: DelayLine,
    breakpoints: Vec<f64>,
    bound: f64,
}

/// A validated simulation ([`SimSpec::check`]): the continuous controller model or the
/// sampled-data one, each with its own `run`. Immutable and `Sync`: many threads run one
/// simulation, each with its own [`Workspace`].
#[derive(Debug, Clone)]
pub enum Simulation {
    /// The controller integrated with the plant ([`ContinuousSim::run`], [`Controller`]).
    Continuous(ContinuousSim),
    /// The controller sampled with a zero-order hold ([`SampledSim::run`], [`SampledController`]).
    Sampled(SampledSim),
}

/// The continuous controller model: a validated simulation whose [`ContinuousSim::run`] may be
/// called many times, each with a [`Workspace`] (the tuner keeps one per worker thread).
#[derive(Debug, Clone)]
pub struct ContinuousSim {
    s: Setup,
}

/// The sampled-data controller model (zero-order hold, a period of whole steps).
#[derive(Debug, Clone)]
pub struct SampledSim {
    s: Setup,
    period_steps: usize,
}

/// The mutable state of one run (the delay line), kept by the caller and reused: the per-step
/// loop allocates nothing. A workspace from [`Simulation::workspace`] (or its model's) fits that
/// simulation; a run given one that does not fit (another capacity or interpolation) replaces it
/// with one that does, so a mix-up costs an allocation, never a wrong result.
#[derive(Debug, Clone)]
pub struct Workspace {
    buffer: DelayLine,
}

impl Workspace {
    /// The delay line after a run (for cross-checks such as [`DelayLine::window_integral`]).
    pub fn delay_line(&self) -> &DelayLine {
        &self.buffer
    }

    /// Makes this workspace fit `setup` (allocates only when it did not).
    #[inline]
    fn fit(&mut self, setup: &Setup) -> &mut DelayLine {
        if !self.buffer.same_shape(&setup.proto) {
            self.buffer = setup.proto.clone();
        }
        &mut self.buffer
    }
}

/// The accessors both models share.
macro_rules! setup_accessors {
    () => {
        /// The grid.
        pub fn grid(&self) -> &TimeGrid {
            &self.s.grid
        }

        /// The delays.
        pub fn delays(&self) -> &Delays {
            &self.s.delays
        }

        /// The one-step method.
        pub fn scheme(&self) -> Scheme {
            self.s.scheme
        }

        /// The off-grid breakpoints the driver lands on.
        pub fn breakpoints(&self) -> &[f64] {
            &self.s.breakpoints
        }

        /// A workspace for this simulation (allocates its delay line).
        pub fn workspace(&self) -> Workspace {
            Workspace {
                buffer: self.s.proto.clone(),
            }
        }
    };
}

impl ContinuousSim {
    setup_accessors!();
}

impl SampledSim {
    setup_accessors!();

    /// The sampling period in steps (at least 1).
    pub fn period_steps(&self) -> usize {
        self.period_steps
    }
}

impl Simulation {
    fn setup(&self) -> &Setup {
        match self {
            Simulation::Continuous(c) => &c.s,
            Simulation::Sampled(c) => &c.s,
        }
    }

    /// The grid.
    pub fn grid(&self) -> &TimeGrid {
        &self.setup().grid
    }

    /// The delays.
    pub fn delays(&self) -> &Delays {
        &self.setup().delays
    }

    /// The off-grid breakpoints the driver lands on.
    pub fn breakpoints(&self) -> &[f64] {
        &self.setup().breakpoints
    }

    /// A workspace for this simulation (allocates its delay line).
    pub fn workspace(&self) -> Workspace {
        Workspace {
            buffer: self.setup().proto.clone(),
        }
    }

    /// The sampled-data period in steps, if this is a sampled-data simulation.
    pub fn sampling_period_steps(&self) -> Option<usize> {
        match self {
            Simulation::Continuous(_) => None,
            Simulation::Sampled(c) => Some(c.period_steps),
        }
    }

    /// The continuous model, or [`DynamicsError::WrongControllerModel`].
    pub fn continuous(self) -> Result<ContinuousSim, DynamicsError> {
        match self {
            Simulation::Continuous(c) => Ok(c),
            Simulation::Sampled(_) => Err(DynamicsError::WrongControllerModel {
                wanted: "continuous",
                spec: "sampled-data (a sampling period is set)",
            }),
        }
    }

    /// The sampled-data model, or [`DynamicsError::WrongControllerModel`].
    pub fn sampled(self) -> Result<SampledSim, DynamicsError> {
        match self {
            Simulation::Sampled(c) => Ok(c),
            Simulation::Continuous(_) => Err(DynamicsError::WrongControllerModel {
                wanted: "sampled-data",
                spec: "continuous (no sampling period)",
            }),
        }
    }
}

#[inline(always)]
fn axpy<const N: usize>(y: &[f64; N], a: f64, x: &[f64; N]) -> [f64; N] {
    let mut out = *y;
    for i in 0..N {
        out[i] = lane::axpy(Scalar, y[i], a, x[i]);
    }
    out
}

/// The sum of the absolute values: at most `bound` (NaN and infinities propagate, and
/// `bound` is made finite by the caller) only when every value is finite and within `bound`, so one
/// comparison clears the common case; otherwise the caller decides with [`all_ok`].
#[inline(always)]
fn abs_sum<const N: usize>(x: &[f64; N]) -> f64 {
    x.iter().fold(0.0, |s, v| s + v.abs())
}

#[inline(always)]
fn all_ok<const N: usize>(x: &[f64; N], bound: f64) -> Option<bool> {
    for v in x {
        if !v.is_finite() {
            return Some(true);
        }
        if v.abs() > bound {
            return Some(false);
        }
    }
    None
}

/// Per-controller-state ETD coefficients for one step size.
#[derive(Debug, Clone, Copy)]
struct Etd<const NC: usize> {
    rate: [f64; NC],
    c: [EtdCoefficients; NC],
}

impl<const NC: usize> Etd<NC> {
    /// Coefficients for rates `rate`; states not in `decaying` get the classic ones (rate 0).
    fn new(mut rate: [f64; NC], decaying: [bool; NC], h: f64) -> Self {
        let mut c = [EtdCoefficients::plain(h); NC];
        for i in 0..NC {
            if !decaying[i] {
                rate[i] = 0.0;
            } else if rate[i] != 0.0 {
                c[i] = EtdCoefficients::new(rate[i], h);
            }
        }
        Self { rate, c }
    }
}

/// `factor * x` for a decaying controller state, `x` for one the controller declares rate-free
/// (its factor is exactly 1).
#[inline(always)]
fn decay<C: Controller<NP, NC>, const NP: usize, const NC: usize>(
    i: usize,
    factor: f64,
    x: f64,
) -> f64 {
    if C::DECAYING[i] { factor * x } else { x }
}

/// The controller state at a half step, `e2 xc + q N` (ETDRK4's `a_n`, `b_n`).
#[inline(always)]
fn half_step_xc<C: Controller<NP, NC>, const NP: usize, const NC: usize>(
    etd: &Etd<NC>,
    xc: &[f64; NC],
    nc: &[f64; NC],
) -> [f64; NC] {
    let mut out = [0.0; NC];
    for i in 0..NC {
        out[i] = lane::etd_half(
            Scalar,
            decay::<C, NP, NC>(i, etd.c[i].e2, xc[i]),
            etd.c[i].q,
            nc[i],
        );
    }
    out
}

/// Derivatives at one stage.
struct StageEval<const NP: usize, const NC: usize> {
    dy: [f64; NP],
    /// Nonlinear part `N = xc' + a xc`.
    nc: [f64; NC],
    dw: f64,
}

impl ContinuousSim {
    /// The step shape for a specialised integrator, when every step of [`ContinuousSim::run`]
    /// takes the regular path (see [`LanePlan`]); `None` otherwise. Reads before `t = 0` (steps
    /// `n < delay_steps` for a delay) take the history value there.
    pub fn lane_plan(&self) -> Option<LanePlan> {
        let s = &self.s;
        let h = s.grid.h();
        let whole = |d: f64| on_grid(d, h).filter(|k| *k >= 1).map(|k| k as usize);
        let tau_steps = whole(s.delays.tau())?;
        let tau_max_steps = whole(s.delays.tau_max())?;
        if s.scheme != Scheme::Rk4
            || s.grid.n_steps() == 0
            || !s.breakpoints.is_empty()
            || s.proto.interpolation() != Interpolation::Hermite
        {
            return None;
        }
        let p = s.plan_tau;
        if !(p.on_node[0] && !p.on_node[1] && p.on_node[2]) || p.n_hist != tau_steps {
            return None;
        }
        Some(LanePlan {
            h_s: h,
            n_steps: s.grid.n_steps(),
            tau_steps,
            tau_max_steps,
            mid_weights: p.weights[1],
            capacity: s.proto.capacity(),
            divergence_bound: s.bound.min(f64::MAX),
        })
    }

    /// Runs the continuous-time closed loop from `y0` over the grid, with the delay line of `ws`.
    /// The observer sees `t = 0` and every node after it; the run ends when the horizon is
    /// reached, the observer stops it, or the state diverges.
    pub fn run<const NP: usize, const NC: usize, P, C, H, O>(
        &self,
        ws: &mut Workspace,
        plant: &P,
        ctrl: &C,
        y0: [f64; NP],
        history: &H,
        observer: &mut O,
    ) -> RunSummary<NP, NC>
    where
        P: Plant<NP>,
        C: Controller<NP, NC>,
        H: History,
        O: Observer<NP, NC>,
    {
        let fast = self.s.plan_tau.fast && self.s.plan_tau_max.fast;
        match (self.s.scheme, fast) {
            (Scheme::Euler, true) => self.run_continuous::<EulerStep, true, NP, NC, P, C, H, O>(
                ws, plant, ctrl, y0, history, observer,
            ),
            (Scheme::Euler, false) => self.run_continuous::<EulerStep, false, NP, NC, P, C, H, O>(
                ws, plant, ctrl, y0, history, observer,
            ),
            (Scheme::Heun, true) => self.run_continuous::<HeunStep, true, NP, NC, P, C, H, O>(
                ws, plant, ctrl, y0, history, observer,
            ),
            (Scheme::Heun, false) => self.run_continuous::<HeunStep, false, NP, NC, P, C, H, O>(
                ws, plant, ctrl, y0, history, observer,
            ),
            (Scheme::Rk4, true) => self.run_continuous::<Rk4Step, true, NP, NC, P, C, H, O>(
                ws, plant, ctrl, y0, history, observer,
            ),
            (Scheme::Rk4, false) => self.run_continuous::<Rk4Step, false, NP, NC, P, C, H, O>(
                ws, plant, ctrl, y0, history, observer,
            ),
        }
    }
}

/// The one-step method of a run, as a type: the step's shape is fixed at compile time.
trait StepMethod {
    /// The scheme this tag stands for.
    const SCHEME: Scheme;
}

/// [`Scheme::Euler`]: explicit (exponential) Euler.
struct EulerStep;
/// [`Scheme::Heun`]: Heun (ETD2RK).
struct HeunStep;
/// [`Scheme::Rk4`]: classic RK4 (ETDRK4).
struct Rk4Step;

impl StepMethod for EulerStep {
    const SCHEME: Scheme = Scheme::Euler;
}
impl StepMethod for HeunStep {
    const SCHEME: Scheme = Scheme::Heun;
}
impl StepMethod for Rk4Step {
    const SCHEME: Scheme = Scheme::Rk4;
}

/// The state at one stage: where it is, the plant and controller states and the window.
#[derive(Clone, Copy)]
struct StagePoint<'a, const NP: usize, const NC: usize> {
    stage: Stage,
    y: &'a [f64; NP],
    xc: &'a [f64; NC],
    w: f64,
}

/// The delayed reads `(u(t - tau), u(t - tau_max))` at the middle and the end of a step.
#[derive(Clone, Copy)]
struct StepReads {
    mid: (f64, f64),
    end: (f64, f64),
}

/// A step (or a piece of one) as its remaining stages need it: its span, where it lies on the
/// grid, the state at its start and the first stage's derivatives.
#[derive(Clone, Copy)]
struct StepStart<'a, const NP: usize, const NC: usize> {
    dt: f64,
    t0: f64,
    /// The grid step `n` for a whole regular step (its stages are on the signal tables), `None`
    /// for a piece of a split step.
    grid_step: Option<usize>,
    y: &'a [f64; NP],
    xc: &'a [f64; NC],
    w: f64,
    e1: &'a StageEval<NP, NC>,
}

/// The derivatives at one stage, the controller's rates `xc'` and its output `u`, given the
/// delayed reads `(u(t - tau), u(t - tau_max))` there.
#[inline(always)]
fn eval<const NP: usize, const NC: usize, P: Plant<NP>, C: Controller<NP, NC>>(
    plant: &P,
    ctrl: &C,
    rate: &[f64; NC],
    at: StagePoint<'_, NP, NC>,
    reads: (f64, f64),
) -> (StageEval<NP, NC>, [f64; NC], f64) {
    let (ud, wt) = reads;
    let dy = plant.rhs(at.stage, at.y, ud);
    let dxc = ctrl.rhs(at.stage, at.y, at.xc, at.w);
    let u = ctrl.output(at.stage.t, at.y, at.xc, at.w);
    let mut nc = dxc;
    for i in 0..NC {
        if C::DECAYING[i] {
            nc[i] += rate[i] * at.xc[i];
        }
    }
    (StageEval { dy, nc, dw: u - wt }, dxc, u)
}

/// The first stage at `t0`: derivatives and the input derivative `du/dt` (stored in the delay
/// line for the Hermite reads of the later stages).
#[inline(always)]
fn first_stage<const NP: usize, const NC: usize, P: Plant<NP>, C: Controller<NP, NC>>(
    plant: &P,
    ctrl: &C,
    rate: &[f64; NC],
    at: StagePoint<'_, NP, NC>,
    reads0: (f64, f64),
) -> (StageEval<NP, NC>, f64) {
    let (e1, dxc1, _u1) = eval(plant, ctrl, rate, at, reads0);
    let du1 = ctrl.output_rate(&StageValues {
        t: at.stage.t,
        y: at.y,
        dy: &e1.dy,
        xc: at.xc,
        dxc: &dxc1,
        w: at.w,
        dw: e1.dw,
    });
    (e1, du1)
}

/// The remaining stages of method `M` over `[t0, t0 + dt]` given the first stage and the
/// delayed reads at the middle and the end of the step: the state `(y, xc, W)` at its end.
#[inline(always)]
fn finish_step<M: StepMethod, const NP: usize, const NC: usize, P, C>(
    plant: &P,
    ctrl: &C,
    etd: &Etd<NC>,
    start: &StepStart<'_, NP, NC>,
    reads: StepReads,
) -> ([f64; NP], [f64; NC], f64)
where
    P: Plant<NP>,
    C: Controller<NP, NC>,
{
    let StepStart {
        dt,
        t0,
        grid_step,
        y,
        xc,
        w,
        e1,
    } = *start;
    let StepReads { mid, end } = reads;
    let st = |k: StageNode, t: f64| Stage {
        t,
        grid: grid_step.map(|n| (n, k)),
    };
    match M::SCHEME {
        Scheme::Euler => {
            let mut xn = [0.0; NC];
            for i in 0..NC {
                xn[i] = decay::<C, NP, NC>(i, etd.c[i].e, xc[i]) + etd.c[i].p1 * e1.nc[i];
            }
            (axpy(y, dt, &e1.dy), xn, w + dt * e1.dw)
        }
        Scheme::Heun => {
            let yp = axpy(y, dt, &e1.dy);
            let mut xp = [0.0; NC];
            for i in 0..NC {
                xp[i] = decay::<C, NP, NC>(i, etd.c[i].e, xc[i]) + etd.c[i].p1 * e1.nc[i];
            }
            let wp = w + dt * e1.dw;
            let at = StagePoint {
                stage: st(StageNode::End, t0 + dt),
                y: &yp,
                xc: &xp,
                w: wp,
            };
            let (e2, _, _) = eval(plant, ctrl, &etd.rate, at, end);
            let mut yn = *y;
            for i in 0..NP {
                yn[i] += 0.5 * dt * (e1.dy[i] + e2.dy[i]);
            }
            let mut xn = xp;
            for i in 0..NC {
                xn[i] += etd.c[i].p2 * (e2.nc[i] - e1.nc[i]);
            }
            (yn, xn, w + 0.5 * dt * (e1.dw + e2.dw))
        }
        Scheme::Rk4 => {
            let hh = 0.5 * dt;
            let tm = t0 + hh;
            let ya = axpy(y, hh, &e1.dy);
            let xa = half_step_xc::<C, NP, NC>(etd, xc, &e1.nc);
            let wa = lane::axpy(Scalar, w, hh, e1.dw);
            let at = StagePoint {
                stage: st(StageNode::Mid, tm),
                y: &ya,
                xc: &xa,
                w: wa,
            };
            let (e2, _, _) = eval(plant, ctrl, &etd.rate, at, mid);
            let yb = axpy(y, hh, &e2.dy);
            let xb = half_step_xc::<C, NP, NC>(etd, xc, &e2.nc);
            let wb = lane::axpy(Scalar, w, hh, e2.dw);
            let at = StagePoint {
                stage: st(StageNode::Mid, tm),
                y: &yb,
                xc: &xb,
                w: wb,
            };
            let (e3, _, _) = eval(plant, ctrl, &etd.rate, at, mid);
            let ycc = axpy(y, dt, &e3.dy);
            let mut xcc = [0.0; NC];
            for i in 0..NC {
                xcc[i] = lane::etd_end(
                    Scalar,
                    decay::<C, NP, NC>(i, etd.c[i].e2, xa[i]),
                    etd.c[i].q,
                    2.0,
                    e3.nc[i],
                    e1.nc[i],
                );
            }
            let wc = lane::axpy(Scalar, w, dt, e3.dw);
            let at = StagePoint {
                stage: st(StageNode::End, t0 + dt),
                y: &ycc,
                xc: &xcc,
                w: wc,
            };
            let (e4, _, _) = eval(plant, ctrl, &etd.rate, at, end);
            let s6 = dt / 6.0;
            let mut yn = *y;
            for i in 0..NP {
                yn[i] = lane::rk4_update(
                    Scalar,
                    y[i],
                    s6,
                    2.0,
                    [e1.dy[i], e2.dy[i], e3.dy[i], e4.dy[i]],
                );
            }
            let mut xn = [0.0; NC];
            for i in 0..NC {
                let c = &etd.c[i];
                xn[i] = lane::etd_update(
                    Scalar,
                    decay::<C, NP, NC>(i, c.e, xc[i]),
                    [c.f1, c.f2x2, c.f3],
                    [e1.nc[i], e2.nc[i], e3.nc[i], e4.nc[i]],
                );
            }
            let wn = lane::rk4_update(Scalar, w, s6, 2.0, [e1.dw, e2.dw, e3.dw, e4.dw]);
            (yn, xn, wn)
        }
    }
}

/// The fixed quantities of one run, its delay line (fitted and cleared) and the breakpoints
/// still ahead of it.
struct RunFrame<'a> {
    h: f64,
    n_steps: usize,
    bound: f64,
    tau: f64,
    tau_max: f64,
    buffer: &'a mut DelayLine,
    pieces: Pieces<'a>,
}

impl Setup {
    /// The start of a run of either controller model: the grid's step and length, the bound and
    /// the delays, with the delay line of `ws` fitted to this simulation and cleared.
    #[inline]
    fn begin<'a>(&'a self, ws: &'a mut Workspace) -> RunFrame<'a> {
        let buffer = ws.fit(self);
        buffer.reset();
        RunFrame {
            h: self.grid.h(),
            n_steps: self.grid.n_steps(),
            bound: self.bound,
            tau: self.delays.tau(),
            tau_max: self.delays.tau_max(),
            buffer,
            pieces: Pieces {
                bps: &self.breakpoints,
                next: 0,
                at: [0.0; MAX_PIECES_PER_STEP],
            },
        }
    }
}

/// The off-grid breakpoints of a run, taken step by step.
struct Pieces<'a> {
    bps: &'a [f64],
    /// The first breakpoint not taken yet.
    next: usize,
    /// The breakpoints inside the current step.
    at: [f64; MAX_PIECES_PER_STEP],
}

impl Pieces<'_> {
    /// Takes the breakpoints before `t1` into `at` (the first [`MAX_PIECES_PER_STEP`] of them;
    /// any further ones are passed over): how many it kept.
    #[inline(always)]
    fn take_before(&mut self, t1: f64) -> usize {
        let mut n_pieces = 0usize;
        while self.next < self.bps.len() && self.bps[self.next] < t1 {
            if n_pieces < self.at.len() {
                self.at[n_pieces] = self.bps[self.next];
                n_pieces += 1;
            }
            self.next += 1;
        }
        n_pieces
    }
}

/// The summary of a run that diverged at `t_s` after `steps` steps.
#[inline(always)]
fn diverged<const NP: usize, const NC: usize>(
    t_s: f64,
    non_finite: bool,
    steps: usize,
    y: [f64; NP],
    xc: [f64; NC],
    w: f64,
) -> RunSummary<NP, NC> {
    RunSummary {
        outcome: Outcome::Diverged { t_s, non_finite },
        steps,
        y,
        xc,
        w,
    }
}

/// Shows `view` to the observer: the summary of the run when it stops there (`view.n` steps
/// taken), `None` when the run goes on.
#[inline(always)]
fn observe<const NP: usize, const NC: usize, O: Observer<NP, NC>>(
    observer: &mut O,
    view: StepView<'_, NP, NC>,
) -> Option<RunSummary<NP, NC>> {
    if observer.observe(&view) == Flow::Stop {
        return Some(RunSummary {
            outcome: Outcome::Stopped { t_s: view.t },
            steps: view.n,
            y: *view.y,
            xc: *view.xc,
            w: view.w,
        });
    }
    None
}

/// The state `(y, xc, W)` of a continuous run: plant, controller, window.
type RunState<const NP: usize, const NC: usize> = ([f64; NP], [f64; NC], f64);

/// What every step of a continuous run reads: the plant, the controller, the history, the
/// controller's decay rates, the ETD coefficients of a whole step and the delayed-read plan.
struct ContinuousLoop<'a, const NC: usize, P, C, H> {
    plant: &'a P,
    ctrl: &'a C,
    history: &'a H,
    rates: [f64; NC],
    etd: Etd<NC>,
    rd: Reads,
    /// A regular step's end reads may serve as the next step's start reads.
    reuse_end: bool,
}

impl<const NC: usize, P, C, H: History> ContinuousLoop<'_, NC, P, C, H> {
    /// A regular step `n` of method `M` from `at` (its start node, with the reads `reads0`
    /// there), on the precomputed grid reads: the state at its end, and the end's reads when they
    /// are the next step's start reads.
    #[inline(always)]
    fn regular_step<M: StepMethod, const FAST: bool, const NP: usize>(
        &self,
        buffer: &mut DelayLine,
        n: usize,
        at: StagePoint<'_, NP, NC>,
        reads0: (f64, f64),
    ) -> (RunState<NP, NC>, Option<(f64, f64)>)
    where
        P: Plant<NP>,
        C: Controller<NP, NC>,
    {
        let (plant, ctrl, history, rd) = (self.plant, self.ctrl, self.history, &self.rd);
        let (e1, du1) = first_stage(plant, ctrl, &self.etd.rate, at, reads0);
        buffer.set_newest_derivative(du1);
        let mid = rd.at::<FAST, H>(buffer, history, n, 1);
        let end = rd.at::<FAST, H>(buffer, history, n, 2);
        let next_start = (FAST && self.reuse_end && n >= rd.n_hist_end).then_some(end);
        let start = StepStart {
            dt: rd.h,
            t0: at.stage.t,
            grid_step: Some(n),
            y: at.y,
            xc: at.xc,
            w: at.w,
            e1: &e1,
        };
        let x =
            finish_step::<M, NP, NC, P, C>(plant, ctrl, &self.etd, &start, StepReads { mid, end });
        (x, next_start)
    }

    /// The start of a run from `y0`: the state at `t = 0` and the reads at step 0's start, with
    /// the input there pushed on the delay line and shown to the observer; the run's summary
    /// instead when it diverges at `t = 0` (past `bound`) or the observer stops it there.
    #[inline]
    #[allow(
        clippy::type_complexity,
        reason = "the state (y, xc, W) and a read pair"
    )]
    fn start<const FAST: bool, const NP: usize, O>(
        &self,
        buffer: &mut DelayLine,
        y0: [f64; NP],
        bound: f64,
        observer: &mut O,
    ) -> Result<(RunState<NP, NC>, (f64, f64)), RunSummary<NP, NC>>
    where
        P: Plant<NP>,
        C: Controller<NP, NC>,
        O: Observer<NP, NC>,
    {
        let ctrl = self.ctrl;
        let y = y0;
        let xc = ctrl.initial_state(&y0);
        let w = 0.0;
        let u = ctrl.output(0.0, &y, &xc, w);
        if let Some(nf) = all_ok(&y, bound)
            .or(all_ok(&xc, bound))
            .or(all_ok(&[u], bound))
        {
            return Err(diverged(0.0, nf, 0, y, xc, w));
        }
        buffer.push(u);
        let reads0 = self.rd.at::<FAST, H>(buffer, self.history, 0, 0);
        let view = StepView {
            n: 0,
            t: 0.0,
            y: &y,
            xc: &xc,
            w,
            u_cmd: u,
            u_applied: reads0.0,
        };
        match observe(observer, view) {
            Some(stopped) => Err(stopped),
            None => Ok(((y, xc, w), reads0)),
        }
    }

    /// Completes the last node's Hermite data (its input derivative at `at`, with the reads
    /// `reads0` there) so the delay line describes the whole run.
    #[inline]
    fn complete_last_node<const NP: usize>(
        &self,
        buffer: &mut DelayLine,
        at: StagePoint<'_, NP, NC>,
        reads0: (f64, f64),
    ) where
        P: Plant<NP>,
        C: Controller<NP, NC>,
    {
        let (_, du) = first_stage(self.plant, self.ctrl, &self.etd.rate, at, reads0);
        buffer.set_newest_derivative(du);
    }

    /// A step `[t0, t1]` of method `M` from `x = (y, xc, W)`, split at the breakpoints `pieces`
    /// inside it: general reads, off-grid stages, the ETD coefficients of each piece's length.
    /// The state at `t1`.
    #[inline(always)]
    fn split_step<M: StepMethod, const NP: usize>(
        &self,
        buffer: &mut DelayLine,
        pieces: &[f64],
        (t0, t1): (f64, f64),
        x: RunState<NP, NC>,
    ) -> RunState<NP, NC>
    where
        P: Plant<NP>,
        C: Controller<NP, NC>,
    {
        let (plant, ctrl, history) = (self.plant, self.ctrl, self.history);
        let (tau, tau_max, h) = (self.rd.tau, self.rd.tau_max, self.rd.h);
        let (mut y, mut xc, mut w) = x;
        let n_pieces = pieces.len();
        let mut a = t0;
        for p in 0..=n_pieces {
            let b = if p < n_pieces { pieces[p] } else { t1 };
            let dt = b - a;
            if dt <= GRID_SNAP * h {
                continue;
            }
            let etd_p = Etd::new(self.rates, C::DECAYING, dt);
            let tm = a + 0.5 * dt;
            let r0 = (
                buffer.read(a - tau, tm - tau, history),
                buffer.read(a - tau_max, tm - tau_max, history),
            );
            let at = StagePoint {
                stage: Stage::at(a),
                y: &y,
                xc: &xc,
                w,
            };
            let (e1, du1) = first_stage(plant, ctrl, &self.etd.rate, at, r0);
            if p == 0 {
                buffer.set_newest_derivative(du1);
            }
            let mid = (
                buffer.read(tm - tau, tm - tau, history),
                buffer.read(tm - tau_max, tm - tau_max, history),
            );
            let end = (
                buffer.read(b - tau, tm - tau, history),
                buffer.read(b - tau_max, tm - tau_max, history),
            );
            let start = StepStart {
                dt,
                t0: a,
                grid_step: None,
                y: &y,
                xc: &xc,
                w,
                e1: &e1,
            };
            (y, xc, w) =
                finish_step::<M, NP, NC, P, C>(plant, ctrl, &etd_p, &start, StepReads { mid, end });
            a = b;
        }
        (y, xc, w)
    }
}

impl ContinuousSim {
    fn run_continuous<
        M: StepMethod,
        const FAST: bool,
        const NP: usize,
        const NC: usize,
        P,
        C,
        H,
        O,
    >(
        &self,
        ws: &mut Workspace,
        plant: &P,
        ctrl: &C,
        y0: [f64; NP],
        history: &H,
        observer: &mut O,
    ) -> RunSummary<NP, NC>
    where
        P: Plant<NP>,
        C: Controller<NP, NC>,
        H: History,
        O: Observer<NP, NC>,
    {
        let s = &self.s;
        let RunFrame {
            h,
            n_steps,
            bound,
            tau,
            tau_max,
            buffer,
            mut pieces,
        } = s.begin(ws);
        let rates = ctrl.decay_rates();
        // Everything the loop reads, copied into locals or borrowed field by field, so the delay
        // line's stores cannot make the compiler reload it every step.
        let lp = ContinuousLoop {
            plant,
            ctrl,
            history,
            rates,
            etd: Etd::new(rates, C::DECAYING, h),
            rd: Reads {
                pt: s.plan_tau,
                pm: s.plan_tau_max,
                n_hist_end: s.n_hist_end,
                tau,
                tau_max,
                h,
            },
            reuse_end: s.end_is_next_start,
        };
        let ((mut y, mut xc, mut w), mut reads0) =
            match lp.start::<FAST, NP, O>(buffer, y0, bound, observer) {
                Ok(started) => started,
                Err(ended) => return ended,
            };
        // The divergence test's quick bound: finite, so an infinite value never passes it.
        let quick_bound = bound.min(f64::MAX);
        for n in 0..n_steps {
            let t0 = n as f64 * h;
            let t1 = (n + 1) as f64 * h;
            let n_pieces = pieces.take_before(t1);
            let mut next_start = None;
            if n_pieces == 0 {
                let stage = Stage {
                    t: t0,
                    grid: Some((n, StageNode::Start)),
                };
                let at = StagePoint {
                    stage,
                    y: &y,
                    xc: &xc,
                    w,
                };
                ((y, xc, w), next_start) = lp.regular_step::<M, FAST, NP>(buffer, n, at, reads0);
            } else {
                let at = &pieces.at[..n_pieces];
                (y, xc, w) = lp.split_step::<M, NP>(buffer, at, (t0, t1), (y, xc, w));
            }
            ctrl.project(&mut xc);
            let u = ctrl.output(t1, &y, &xc, w);
            let b = bound;
            // NaN fails the comparison, so `quick_ok` is false for any non-finite value.
            let quick_ok = abs_sum(&y) + abs_sum(&xc) + (w.abs() + u.abs()) <= quick_bound;
            if !quick_ok && let Some(nf) = all_ok(&y, b).or(all_ok(&xc, b)).or(all_ok(&[w, u], b)) {
                return diverged(t1, nf, n + 1, y, xc, w);
            }
            buffer.push(u);
            reads0 = match next_start {
                Some(r) => r,
                None => lp.rd.at::<FAST, H>(buffer, history, n + 1, 0),
            };
            let view = StepView {
                n: n + 1,
                t: t1,
                y: &y,
                xc: &xc,
                w,
                u_cmd: u,
                u_applied: reads0.0,
            };
            if let Some(stopped) = observe(observer, view) {
                return stopped;
            }
        }
        let at = StagePoint {
            stage: Stage {
                t: n_steps as f64 * h,
                grid: None,
            },
            y: &y,
            xc: &xc,
            w,
        };
        lp.complete_last_node(buffer, at, reads0);
        RunSummary {
            outcome: Outcome::Completed,
            steps: n_steps,
            y,
            xc,
            w,
        }
    }
}

/// The sampled-data run's stage controller: plant and window only, the input held at `self.0`.
struct Held(f64);

impl<const NP: usize> Controller<NP, 0> for Held {
    fn initial_state(&self, _y0: &[f64; NP]) -> [f64; 0] {
        []
    }
    fn rhs(&self, _s: Stage, _y: &[f64; NP], _xc: &[f64; 0], _w: f64) -> [f64; 0] {
        []
    }
    fn output(&self, _t: f64, _y: &[f64; NP], _xc: &[f64; 0], _w: f64) -> f64 {
        self.0
    }
    fn output_rate(&self, _at: &StageValues<'_, NP, 0>) -> f64 {
        0.0
    }
}

/// What every step of a sampled-data run reads: the plant, the history, the ETD coefficients
/// of a whole step (none: no controller state is integrated), the delays and the step.
struct HeldLoop<'a, P, H> {
    plant: &'a P,
    history: &'a H,
    etd: Etd<0>,
    tau: f64,
    tau_max: f64,
    h: f64,
}

impl<P, H: History> HeldLoop<'_, P, H> {
    /// Grid step `n` of method `M` for the plant and the window from `(y, W)` under the held
    /// input `held`, split at the breakpoints `pieces` inside it: `(y, W)` at its end.
    /// `u_applied` is set to the delayed input of each piece integrated.
    #[inline(always)]
    fn step<M: StepMethod, const NP: usize>(
        &self,
        buffer: &DelayLine,
        held: &Held,
        n: usize,
        pieces: &[f64],
        (y, w): ([f64; NP], f64),
        u_applied: &mut f64,
    ) -> ([f64; NP], f64)
    where
        P: Plant<NP>,
    {
        let (plant, history, etd) = (self.plant, self.history, &self.etd);
        let (tau, tau_max, h) = (self.tau, self.tau_max, self.h);
        let t0 = n as f64 * h;
        let t1 = (n + 1) as f64 * h;
        let n_pieces = pieces.len();
        let mut a = t0;
        let (mut ys, mut wsum) = (y, w);
        for p in 0..=n_pieces {
            let b = if p < n_pieces { pieces[p] } else { t1 };
            let dt = b - a;
            if dt <= GRID_SNAP * h {
                continue;
            }
            let tm = a + 0.5 * dt;
            // The delayed held inputs are constant on this piece: read them at its midpoint.
            let r = (
                buffer.read(tm - tau, tm - tau, history),
                buffer.read(tm - tau_max, tm - tau_max, history),
            );
            *u_applied = r.0;
            let grid = if n_pieces == 0 { Some(n) } else { None };
            let stage = Stage {
                t: a,
                grid: grid.map(|n| (n, StageNode::Start)),
            };
            let at = StagePoint {
                stage,
                y: &ys,
                xc: &[],
                w: wsum,
            };
            let (e1, _) = first_stage(plant, held, &etd.rate, at, r);
            let etd_p = if n_pieces == 0 {
                *etd
            } else {
                Etd::<0>::new([], [], dt)
            };
            let start = StepStart {
                dt,
                t0: a,
                grid_step: grid,
                y: &ys,
                xc: &[],
                w: wsum,
                e1: &e1,
            };
            let (yn, _, wn) = finish_step::<M, NP, 0, _, _>(
                plant,
                held,
                &etd_p,
                &start,
                StepReads { mid: r, end: r },
            );
            ys = yn;
            wsum = wn;
            a = b;
        }
        (ys, wsum)
    }
}

impl SampledSim {
    /// Runs the sampled-data closed loop with the delay line of `ws`: the controller is sampled
    /// every `T` (a whole number of steps), its output held (zero-order hold) and delayed; the
    /// plant and the window are integrated with the spec's scheme, landing on every instant where
    /// the delayed held input switches.
    pub fn run<const NP: usize, const NC: usize, P, C, H, O>(
        &self,
        ws: &mut Workspace,
        plant: &P,
        ctrl: &C,
        y0: [f64; NP],
        history: &H,
        observer: &mut O,
    ) -> RunSummary<NP, NC>
    where
        P: Plant<NP>,
        C: SampledController<NP, NC>,
        H: History,
        O: Observer<NP, NC>,
    {
        match self.s.scheme {
            Scheme::Euler => self
                .run_held::<EulerStep, NP, NC, P, C, H, O>(ws, plant, ctrl, y0, history, observer),
            Scheme::Heun => self
                .run_held::<HeunStep, NP, NC, P, C, H, O>(ws, plant, ctrl, y0, history, observer),
            Scheme::Rk4 => {
                self.run_held::<Rk4Step, NP, NC, P, C, H, O>(ws, plant, ctrl, y0, history, observer)
            }
        }
    }

    fn run_held<M: StepMethod, const NP: usize, const NC: usize, P, C, H, O>(
        &self,
        ws: &mut Workspace,
        plant: &P,
        ctrl: &C,
        y0: [f64; NP],
        history: &H,
        observer: &mut O,
    ) -> RunSummary<NP, NC>
    where
        P: Plant<NP>,
        C: SampledController<NP, NC>,
        H: History,
        O: Observer<NP, NC>,
    {
        let RunFrame {
            h,
            n_steps,
            bound,
            tau,
            tau_max,
            buffer,
            mut pieces,
        } = self.s.begin(ws);
        let period_steps = self.period_steps;
        let period = period_steps as f64 * h;
        let mut y = y0;
        let mut xc = ctrl.initial_state(&y0);
        let mut w = 0.0;
        let mut u_hold = 0.0;
        let mut u_applied = history.value(-tau);
        let lp = HeldLoop {
            plant,
            history,
            etd: Etd::<0>::new([], [], h),
            tau,
            tau_max,
            h,
        };
        for n in 0..n_steps {
            let t0 = n as f64 * h;
            let t1 = (n + 1) as f64 * h;
            if n % period_steps == 0 {
                u_hold = ctrl.sample(t0, &y, &mut xc, w, period);
                if let Some(nf) = all_ok(&xc, bound).or(all_ok(&[u_hold], bound)) {
                    return diverged(t0, nf, n, y, xc, w);
                }
            }
            if n == 0 {
                let ud = buffer.read(-tau, -0.5 * h - tau, history);
                let view = StepView {
                    n: 0,
                    t: 0.0,
                    y: &y,
                    xc: &xc,
                    w,
                    u_cmd: u_hold,
                    u_applied: ud,
                };
                if let Some(stopped) = observe(observer, view) {
                    return stopped;
                }
            }
            buffer.push(u_hold);
            buffer.set_newest_derivative(0.0);
            let held = Held(u_hold);
            let n_pieces = pieces.take_before(t1);
            let at = &pieces.at[..n_pieces];
            (y, w) = lp.step::<M, NP>(buffer, &held, n, at, (y, w), &mut u_applied);
            if let Some(nf) = all_ok(&y, bound).or(all_ok(&[w], bound)) {
                return diverged(t1, nf, n + 1, y, xc, w);
            }
            let view = StepView {
                n: n + 1,
                t: t1,
                y: &y,
                xc: &xc,
                w,
                u_cmd: u_hold,
                u_applied,
            };
            if let Some(stopped) = observe(observer, view) {
                return stopped;
            }
        }
        RunSummary {
            outcome: Outcome::Completed,
            steps: n_steps,
            y,
            xc,
            w,
        }
    }
}
