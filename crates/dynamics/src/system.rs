//! The traits a plant, a controller and an observer implement so the driver can run them with
//! static dispatch. State sizes are const generics: no allocation, no dynamic dispatch per step.

/// Which of the three distinct RK stage times of a grid step a right-hand side is evaluated at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StageNode {
    /// `t_n`.
    Start = 0,
    /// `t_n + h/2`.
    Mid = 1,
    /// `t_n + h`.
    End = 2,
}

/// Where a right-hand side is evaluated: the time, and, when the stage lies on the regular grid,
/// the step index and stage node, so a plant can read parameter-independent signals from a table
/// instead of recomputing them. Off-grid stages (inside a step split at a breakpoint) carry `None`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage {
    /// Time in seconds.
    pub t: f64,
    /// `(step n, node)` when on the regular grid.
    pub grid: Option<(usize, StageNode)>,
}

impl Stage {
    /// An off-grid stage at time `t`.
    pub fn at(t: f64) -> Self {
        Self { t, grid: None }
    }
}

/// A plant `y' = F(t, y, u(t - tau))` driven by a delayed scalar input.
pub trait Plant<const NP: usize> {
    /// The right-hand side at `stage`, with the delayed input `u_delayed = u(t - tau)`.
    fn rhs(&self, stage: Stage, y: &[f64; NP], u_delayed: f64) -> [f64; NP];
}

/// A continuous-time controller with state `xc` (integrated with the plant). It measures the plant
/// state `y` and the sliding window `w = int_{t - tau_max}^t u` (kept by the driver), and commands the
/// input `u(t)` that enters the delay line.
pub trait Controller<const NP: usize, const NC: usize> {
    /// The controller state at `t = 0` given the plant's initial state.
    fn initial_state(&self, y0: &[f64; NP]) -> [f64; NC];

    /// Linear decay rates `a_i >= 0` (1/s): the driver integrates `xc_i' = -a_i xc_i + N_i` with the
    /// decay treated exactly (ETDRK4), so stiff filters stay stable at any step. Default: none.
    fn decay_rates(&self) -> [f64; NC] {
        [0.0; NC]
    }

    /// Which states may have a nonzero decay rate, as a fact of the controller type (default: all).
    /// The driver integrates a state marked `false` with the rate-free form of the scheme (the
    /// same numbers as the exponential form at rate 0, fewer operations); its entry of
    /// [`Controller::decay_rates`] is ignored and must be 0.
    const DECAYING: [bool; NC] = [true; NC];

    /// The full right-hand side `xc'` (including any linear decay part).
    fn rhs(&self, stage: Stage, y: &[f64; NP], xc: &[f64; NC], w: f64) -> [f64; NC];

    /// The commanded input `u(t)`.
    fn output(&self, t: f64, y: &[f64; NP], xc: &[f64; NC], w: f64) -> f64;

    /// `du/dt` by the chain rule, given the derivatives of everything `output` reads.
    fn output_rate(&self, at: &StageValues<'_, NP, NC>) -> f64;

    /// Called after each step: project the state back onto its admissible set (for example an
    /// anti-windup clamp of a filter state). Default: nothing.
    fn project(&self, _xc: &mut [f64; NC]) {}
}

/// Everything [`Controller::output_rate`] may read at a stage: the values `output` reads and
/// their time derivatives.
#[derive(Debug, Clone, Copy)]
pub struct StageValues<'a, const NP: usize, const NC: usize> {
    /// Time (s).
    pub t: f64,
    /// Plant state.
    pub y: &'a [f64; NP],
    /// Its derivative `y'`.
    pub dy: &'a [f64; NP],
    /// Controller state.
    pub xc: &'a [f64; NC],
    /// Its derivative `xc'` (as the controller's `rhs` returned it).
    pub dxc: &'a [f64; NC],
    /// The window `W`.
    pub w: f64,
    /// Its derivative `W' = u(t) - u(t - tau_max)`.
    pub dw: f64,
}

/// A sampled-data (digital) controller: read at `t_k = k T`, it updates its state over one period
/// and returns the input held (zero-order hold) on `[t_k, t_k + T)`.
pub trait SampledController<const NP: usize, const NC: usize> {
    /// The controller state at `t = 0`.
    fn initial_state(&self, y0: &[f64; NP]) -> [f64; NC];
    /// One sample: measure `y(t_k)` and `w(t_k)`, update `xc` to `t_{k+1}` (an exact discrete step of
    /// the linear filter parts), return the input held until the next sample.
    fn sample(&self, t: f64, y: &[f64; NP], xc: &mut [f64; NC], w: f64, period: f64) -> f64;
}

/// What the observer sees after each step (and once at `t = 0`).
#[derive(Debug, Clone, Copy)]
pub struct StepView<'a, const NP: usize, const NC: usize> {
    /// Node index (0 at the start).
    pub n: usize,
    /// Time `n h`, seconds.
    pub t: f64,
    /// Plant state.
    pub y: &'a [f64; NP],
    /// Controller state.
    pub xc: &'a [f64; NC],
    /// Sliding window `int_{t - tau_max}^t u`.
    pub w: f64,
    /// Commanded input `u(t)`.
    pub u_cmd: f64,
    /// Input acting on the plant, `u(t - tau)`.
    pub u_applied: f64,
}

/// Whether the run goes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Stop now (for example an optimiser's early stop); the outcome is `Stopped`.
    Stop,
}

/// Receives every node of a run. Metrics accumulate here with no allocation; a [`crate::Recorder`]
/// keeps the trajectory.
pub trait Observer<const NP: usize, const NC: usize> {
    /// Called at `t = 0` and after every step.
    fn observe(&mut self, view: &StepView<'_, NP, NC>) -> Flow;
}

/// An observer that records nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl<const NP: usize, const NC: usize> Observer<NP, NC> for NoObserver {
    #[inline(always)]
    fn observe(&mut self, _view: &StepView<'_, NP, NC>) -> Flow {
        Flow::Continue
    }
}

/// One recorded node of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Sample<const NP: usize, const NC: usize> {
    /// Time, seconds.
    pub t: f64,
    /// Plant state.
    #[serde(with = "serde_arrays")]
    pub y: [f64; NP],
    /// Controller state.
    #[serde(with = "serde_arrays")]
    pub xc: [f64; NC],
    /// Sliding window.
    pub w: f64,
    /// Commanded input.
    pub u_cmd: f64,
    /// Applied (delayed) input.
    pub u_applied: f64,
}

mod serde_arrays {
    use serde::Serializer;
    use serde::ser::SerializeSeq;
    pub fn serialize<S: Serializer, const N: usize>(a: &[f64; N], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(N))?;
        for x in a {
            seq.serialize_element(x)?;
        }
        seq.end()
    }
}

/// Records every node (capacity reserved up front by the caller, e.g. `n_steps + 1`).
#[derive(Debug, Clone, Default)]
pub struct Recorder<const NP: usize, const NC: usize> {
    /// The recorded nodes.
    pub samples: Vec<Sample<NP, NC>>,
    /// Record every `stride`-th node (0 or 1: all).
    pub stride: usize,
}

impl<const NP: usize, const NC: usize> Recorder<NP, NC> {
    /// A recorder with room for `capacity` nodes, keeping every node.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            samples: Vec::with_capacity(capacity),
            stride: 1,
        }
    }
}

impl<const NP: usize, const NC: usize> Observer<NP, NC> for Recorder<NP, NC> {
    fn observe(&mut self, v: &StepView<'_, NP, NC>) -> Flow {
        if self.stride <= 1 || v.n.is_multiple_of(self.stride) {
            self.samples.push(Sample {
                t: v.t,
                y: *v.y,
                xc: *v.xc,
                w: v.w,
                u_cmd: v.u_cmd,
                u_applied: v.u_applied,
            });
        }
        Flow::Continue
    }
}

/// Two observers in one (both see every node; the run stops if either asks).
#[derive(Debug, Clone, Default)]
pub struct Both<A, B>(pub A, pub B);

impl<const NP: usize, const NC: usize, A: Observer<NP, NC>, B: Observer<NP, NC>> Observer<NP, NC>
    for Both<A, B>
{
    #[inline(always)]
    fn observe(&mut self, v: &StepView<'_, NP, NC>) -> Flow {
        let a = self.0.observe(v);
        let b = self.1.observe(v);
        if a == Flow::Stop || b == Flow::Stop {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}
