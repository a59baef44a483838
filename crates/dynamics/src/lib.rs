//! # tautline-dynamics
//!
//! Fixed-step integration of a plant driven by a delayed scalar input, the numerical core of
//! tautline. It knows nothing about UAVs, cables or the paper's controllers: it integrates
//!
//! ```text
//! y'(t)  = F(t, y, u(t - tau))                 plant (trait Plant)
//! xc'(t) = G(t, y, xc, W)                      controller states (trait Controller)
//! W'(t)  = u(t) - u(t - tau_max)               sliding window W = int_{t - tau_max}^t u
//! u(t)   = output(t, y, xc, W)                 the commanded input, stored in the delay line
//! ```
//!
//! on the grid `t_n = n h` with classic RK4 (plus Euler and Heun for comparison studies). Controller
//! states may declare a linear decay rate; the driver then integrates that part exactly (ETDRK4), so
//! filters with time constants far below the step stay stable. A sampled-data model (zero-order hold
//! at a period of whole steps) is the other controller model.
//!
//! * [`DelayLine`]: a ring buffer of `u` and `u'` at the nodes, allocated once, read at `t - tau`
//!   for any `tau` in `(0, tau_max]` by cubic Hermite interpolation; history before `t = 0`.
//! * Breakpoints: the step containing `t = tau`, `t = tau_max` (and their low-order combinations, and
//!   any known switching time) is split so a step lands exactly on it; this keeps RK4 at order 4.
//! * [`ContinuousSim::run`] is generic over plant, controller, history and [`Observer`]: static
//!   dispatch, no allocation, no locking per step; a diverging run is an [`Outcome`], not a panic.
//!
//! ```
//! use tautline_dynamics::{
//!     Controller, NoObserver, Outcome, Plant, SimSpec, Stage, StageValues, ZeroHistory,
//! };
//!
//! /// x'' = u(t - tau)
//! struct DoubleIntegrator;
//! impl Plant<2> for DoubleIntegrator {
//!     fn rhs(&self, _s: Stage, y: &[f64; 2], ud: f64) -> [f64; 2] { [y[1], ud] }
//! }
//! /// u' = -a (u + x + 2 v): a PD with unit static gain through a first-order filter.
//! struct Pd;
//! impl Controller<2, 1> for Pd {
//!     fn initial_state(&self, _y0: &[f64; 2]) -> [f64; 1] { [0.0] }
//!     fn decay_rates(&self) -> [f64; 1] { [50.0] }
//!     fn rhs(&self, _s: Stage, y: &[f64; 2], xc: &[f64; 1], _w: f64) -> [f64; 1] {
//!         [-50.0 * (xc[0] + y[0] + 2.0 * y[1])]
//!     }
//!     fn output(&self, _t: f64, _y: &[f64; 2], xc: &[f64; 1], _w: f64) -> f64 { xc[0] }
//!     fn output_rate(&self, at: &StageValues<'_, 2, 1>) -> f64 { at.dxc[0] }
//! }
//! let sim = SimSpec::new(1e-3, 20.0, 0.05, 0.1).check_continuous().unwrap();
//! let mut ws = sim.workspace();
//! let r = sim.run(&mut ws, &DoubleIntegrator, &Pd, [1.0, 0.0], &ZeroHistory, &mut NoObserver);
//! assert_eq!(r.outcome, Outcome::Completed);
//! assert!(r.y[0].abs() < 1e-2);
//! ```

mod delay;
mod error;
mod etd;
mod grid;
pub mod lane;
mod sim;
mod system;

pub use delay::{
    CompensatedSum, ConstantHistory, DelayLine, FnHistory, History, Interpolation,
    MAX_DELAY_LINE_NODES, ZeroHistory, checked_min_capacity, min_capacity,
};
pub use error::DynamicsError;
pub use etd::EtdCoefficients;
pub use grid::{Delays, GRID_SNAP, TimeGrid, on_grid};
pub use sim::{
    ContinuousSim, DIVERGENCE_BOUND, LanePlan, MAX_PIECES_PER_STEP, Outcome, RunSummary,
    SampledSim, Scheme, SimSpec, Simulation, Workspace,
};
pub use system::{
    Both, Controller, Flow, NoObserver, Observer, Plant, Recorder, Sample, SampledController,
    Stage, StageNode, StageValues, StepView,
};
