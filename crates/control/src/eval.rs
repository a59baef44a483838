//! The reusable closed-loop evaluator: a scenario's plant, limits and fitness constants prepared
//! once; per evaluation only a run of the preallocated [`Simulation`] workspace.

use serde::Serialize;
use tautline_dynamics::{
    Both, Flow, LanePlan, Observer, RunSummary, SimSpec, Simulation, StepView, Workspace,
    ZeroHistory,
};
use tautline_model::scenario::Scenario;

use crate::controllers::{LoopController, Rc, Rtdc};
use crate::error::ControlError;
use crate::metrics::{FitnessConstants, FitnessOnly, Metrics, MetricsObserver, MetricsSetup};
use crate::params::{ControllerKind, ControllerSpec};
use crate::plant::{InputLimit, TuavPlant};

/// The memory budget (bytes) of the per-step tables of one command: the tabulated signals of
/// every evaluator it holds at once ([`TABLE_BYTES_PER_STEP`] each) and, where a trajectory is
/// recorded, its nodes and their CSV text ([`TRACE_BYTES_PER_STEP`] per run). 1 GiB: about 22
/// million steps of one evaluator's tables (6.2 hours at the paper's 1 ms step), or 4.6 million
/// steps with one recorded trajectory. A command that holds many evaluators (the Monte Carlo's
/// threads, a robust objective's `M` realisations) divides it among them
/// ([`evaluators_within_budget`]).
pub const MEMORY_BUDGET_BYTES: u64 = 1 << 30;

/// Bytes per step of one evaluator's signal tables: the `[g, d]` table of [`TuavPlant`] at two
/// stage points per step (4 `f64`), and the stage series of a realised gust that its disturbance
/// carries (2 `f64`; none for a nominal scenario, counted anyway).
pub const TABLE_BYTES_PER_STEP: u64 = 6 * 8;

/// How many evaluators of `steps` steps fit in [`MEMORY_BUDGET_BYTES`] together (0 when not one
/// does).
pub fn evaluators_within_budget(steps: usize) -> u64 {
    let per = (steps as u128 + 1).saturating_mul(u128::from(TABLE_BYTES_PER_STEP));
    u64::try_from(u128::from(MEMORY_BUDGET_BYTES) / per.max(1)).unwrap_or(u64::MAX)
}

/// Bytes per step of one recorded trajectory: its [`TracePoint`] (48 bytes) and, for
/// `trajectory.csv`, about 160 bytes of text.
pub const TRACE_BYTES_PER_STEP: u64 = std::mem::size_of::<TracePoint>() as u64 + 160;

/// The bytes of the per-step tables of `steps` steps with `traces` recorded trajectories, checked
/// against [`MEMORY_BUDGET_BYTES`] (no overflow: computed in `u128`, saturating at `u64::MAX`).
pub fn check_memory_budget(steps: usize, traces: usize) -> Result<u64, ControlError> {
    let per_step = (traces as u128)
        .saturating_mul(u128::from(TRACE_BYTES_PER_STEP))
        .saturating_add(u128::from(TABLE_BYTES_PER_STEP));
    let bytes = (steps as u128 + 1).saturating_mul(per_step);
    let bytes = u64::try_from(bytes).unwrap_or(u64::MAX);
    if bytes > MEMORY_BUDGET_BYTES {
        return Err(ControlError::TimeGridTooLarge {
            steps,
            bytes,
            budget: MEMORY_BUDGET_BYTES,
        });
    }
    Ok(bytes)
}

/// Options of an [`Evaluator`] beyond the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EvalOptions {
    /// `Some(T)`: the sampled-data controller model with period `T` (s, whole steps); `None`: the
    /// continuous model.
    pub sampling_period_s: Option<f64>,
    /// Overrides the scenario's initial position `x(0)` (m).
    pub x0_m: Option<f64>,
}

/// One recorded node of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TracePoint {
    /// Time (s).
    pub t_s: f64,
    /// Position `x` (m).
    pub x_m: f64,
    /// Velocity `x'` (m/s).
    pub v_m_s: f64,
    /// Window `W` (m/s).
    pub w_m_s: f64,
    /// Commanded input `u(t)` (m/s^2).
    pub u_cmd_m_s2: f64,
    /// Applied input `u(t - tau)` (m/s^2).
    pub u_applied_m_s2: f64,
}

/// Records every node (capacity reserved up front).
#[derive(Debug, Clone, Default)]
pub struct TraceRecorder {
    /// The nodes.
    pub points: Vec<TracePoint>,
}

impl<const NC: usize> Observer<2, NC> for TraceRecorder {
    fn observe(&mut self, v: &StepView<'_, 2, NC>) -> Flow {
        self.points.push(TracePoint {
            t_s: v.t,
            x_m: v.y[0],
            v_m_s: v.y[1],
            w_m_s: v.w,
            u_cmd_m_s2: v.u_cmd,
            u_applied_m_s2: v.u_applied,
        });
        Flow::Continue
    }
}

/// A recorded run with its metrics.
#[derive(Debug, Clone)]
pub struct Trajectory {
    /// The controller and its gains.
    pub spec: ControllerSpec,
    /// Every node until the run ended.
    pub points: Vec<TracePoint>,
    /// The run's metrics.
    pub metrics: Metrics,
}

/// Builds the controller of `$spec` as `$c` and evaluates `$body` with it: the one place that
/// lists the controllers (add an arm for a new one; the driver is untouched).
macro_rules! with_controller {
    ($self:ident, $spec:expr, $c:ident => $body:expr) => {
        match $spec {
            ControllerSpec::Rtdc(p) => {
                let $c = Rtdc::new(*p, $self.setpoint_m, $self.limit, $self.metrics.step_s);
                $body
            }
            ControllerSpec::Rc(p) => {
                let $c = Rc::new(*p, $self.setpoint_m, $self.limit, $self.metrics.step_s);
                $body
            }
        }
    };
}

/// A scenario prepared for many closed-loop evaluations: `Sync`, deterministic, and
/// allocation-free per [`Evaluator::fitness`] call (each worker thread owns one
/// [`Evaluator::workspace`]; the validated [`Simulation`] is shared).
#[derive(Debug, Clone)]
pub struct Evaluator {
    scenario: Scenario,
    plant: TuavPlant,
    limit: InputLimit,
    setpoint_m: f64,
    y0: [f64; 2],
    metrics: MetricsSetup,
    sim: Simulation,
}

impl Evaluator {
    /// Prepares `scenario`: tabulates `g` and `d` and validates the simulation set-up (step,
    /// horizon, `0 < tau <= tau_max`, sampling period: the controller model).
    pub fn new(scenario: &Scenario, options: EvalOptions) -> Result<Self, ControlError> {
        let x0 = options.x0_m.unwrap_or(scenario.initial.x0_m);
        if !x0.is_finite() {
            return Err(ControlError::BadInitialPosition { value: x0 });
        }
        let mut spec = SimSpec::new(
            scenario.time.step_s,
            scenario.time.horizon_s,
            scenario.plant.delay_s,
            scenario.controller_knowledge.tau_max_s,
        );
        // An initial state the driver would call diverged before its first node is bad input, not
        // an outcome with no trajectory and no error.
        let bound = spec.divergence_bound;
        for (name, value, unit) in [
            ("position x0", x0, "m"),
            ("velocity v0", scenario.initial.v0_m_s, "m/s"),
        ] {
            if value.abs() > bound {
                return Err(ControlError::InitialStateBeyondBound {
                    name,
                    value,
                    unit,
                    bound,
                });
            }
        }
        check_memory_budget(scenario.n_steps(), 0)?;
        spec.sampling_period_s = options.sampling_period_s;
        let sim = spec.check()?;
        let f = &scenario.fitness;
        Ok(Self {
            plant: TuavPlant::new(scenario),
            limit: InputLimit::from_bounds(scenario.input_bounds_m_s2()),
            setpoint_m: scenario.initial.setpoint_m,
            y0: [x0, scenario.initial.v0_m_s],
            metrics: MetricsSetup {
                fitness: FitnessConstants {
                    k_e: f.k_e,
                    j_max: f.j_max,
                    k_error: f.k_error,
                    e_bound_m: f.e_bound_m,
                },
                setpoint_m: scenario.initial.setpoint_m,
                step_s: scenario.time.step_s,
                horizon_s: sim.grid().horizon(),
                mass_kg: scenario.plant.mass_kg,
                tension_min_n: scenario.cable.tension_min_n,
                tension_max_n: scenario.cable.tension_max_n,
            },
            scenario: scenario.clone(),
            sim,
        })
    }

    /// A fresh workspace (one per worker thread; allocates its delay line); reuse it for every
    /// evaluation.
    pub fn workspace(&self) -> Workspace {
        self.sim.workspace()
    }

    /// The validated simulation (grid, delays, controller model).
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The step shape the lane kernel needs, when every step of a run takes the regular path
    /// (continuous model; see [`tautline_dynamics::ContinuousSim::lane_plan`]).
    pub fn lane_plan(&self) -> Option<LanePlan> {
        match &self.sim {
            Simulation::Continuous(c) => c.lane_plan(),
            Simulation::Sampled(_) => None,
        }
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The plant.
    pub fn plant(&self) -> &TuavPlant {
        &self.plant
    }

    /// The input limit in force.
    pub fn limit(&self) -> InputLimit {
        self.limit
    }

    /// The initial plant state `[x0, v0]`.
    pub fn initial_state(&self) -> [f64; 2] {
        self.y0
    }

    /// True for the sampled-data controller model.
    pub fn is_sampled(&self) -> bool {
        matches!(self.sim, Simulation::Sampled(_))
    }

    /// The metrics settings (fitness constants, mass, tension limits).
    pub fn metrics_setup(&self) -> &MetricsSetup {
        &self.metrics
    }

    /// Runs any [`LoopController`] with any observer in this evaluator's controller model.
    pub fn run_with<const NC: usize, C, O>(
        &self,
        ws: &mut Workspace,
        ctrl: &C,
        observer: &mut O,
    ) -> RunSummary<2, NC>
    where
        C: LoopController<NC>,
        O: Observer<2, NC>,
    {
        match &self.sim {
            Simulation::Continuous(sim) => {
                sim.run(ws, &self.plant, ctrl, self.y0, &ZeroHistory, observer)
            }
            Simulation::Sampled(sim) => {
                sim.run(ws, &self.plant, ctrl, self.y0, &ZeroHistory, observer)
            }
        }
    }

    /// The fitness of a validated controller (reading.md s.6). Never NaN; allocation-free.
    pub fn fitness_of(&self, ws: &mut Workspace, spec: &ControllerSpec) -> f64 {
        let mut obs = FitnessOnly::new(self.metrics.fitness, self.setpoint_m);
        let outcome = with_controller!(self, spec, c => self.run_with(ws, &c, &mut obs).outcome);
        obs.fitness(outcome)
    }

    /// The fitness of a validated controller where only a fitness up to `cap` is needed
    /// exactly: the run stops at the first node where the fitness sum passes `cap`
    /// ([`FitnessOnly::with_cap`]). Returns the fitness when it is `<= cap` or the run fails
    /// before its sum passes `cap`; otherwise the partial sum `P > cap`, and the fitness is
    /// `>= min(P, J_max - K_error T_end)`. Equal to [`Evaluator::fitness_of`] for a NaN or `+inf`
    /// `cap`. Allocation-free.
    pub fn fitness_capped_of(&self, ws: &mut Workspace, spec: &ControllerSpec, cap: f64) -> f64 {
        let mut obs = FitnessOnly::new(self.metrics.fitness, self.setpoint_m).with_cap(cap);
        let outcome = with_controller!(self, spec, c => self.run_with(ws, &c, &mut obs).outcome);
        obs.fitness(outcome)
    }

    /// The fitness of `kind` with raw gains `params` (validated here; errors name the value).
    pub fn fitness(
        &self,
        ws: &mut Workspace,
        kind: ControllerKind,
        params: &[f64],
    ) -> Result<f64, ControlError> {
        let spec = kind.spec(params)?;
        Ok(self.fitness_of(ws, &spec))
    }

    /// Every metric of one run; allocation-free.
    pub fn metrics(&self, ws: &mut Workspace, spec: &ControllerSpec) -> Metrics {
        let mut obs = MetricsObserver::new(self.metrics);
        let outcome = with_controller!(self, spec, c => self.run_with(ws, &c, &mut obs).outcome);
        obs.finish(outcome)
    }

    /// The recorded trajectory and metrics of one run (allocates the trace: check its size first
    /// with [`check_memory_budget`]).
    pub fn trajectory(&self, ws: &mut Workspace, spec: &ControllerSpec) -> Trajectory {
        let mut obs = Both(
            MetricsObserver::new(self.metrics),
            TraceRecorder {
                points: Vec::with_capacity(self.sim.grid().n_steps() + 1),
            },
        );
        let outcome = with_controller!(self, spec, c => self.run_with(ws, &c, &mut obs).outcome);
        let Both(m, trace) = obs;
        Trajectory {
            spec: *spec,
            points: trace.points,
            metrics: m.finish(outcome),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_sync<T: Sync + Send>() {}

    #[test]
    fn evaluator_is_sync_and_send() {
        assert_sync::<Evaluator>();
    }

    #[test]
    fn the_memory_budget_counts_tables_and_traces_without_overflow() {
        // 10 s at 1 ms: 10,001 nodes of 48 bytes, plus 208 per recorded run.
        assert_eq!(check_memory_budget(10_000, 0), Ok(10_001 * 48));
        assert_eq!(check_memory_budget(10_000, 2), Ok(10_001 * (48 + 2 * 208)));
        // 2,236 evaluators of 10 s fit in 1 GiB together; one of 22.4 million steps, none of more.
        assert_eq!(
            evaluators_within_budget(10_000),
            (1u64 << 30) / (10_001 * 48)
        );
        let one = (MEMORY_BUDGET_BYTES / TABLE_BYTES_PER_STEP) as usize - 1;
        assert_eq!(evaluators_within_budget(one), 1);
        assert_eq!(evaluators_within_budget(one + 1), 0);
        assert_eq!(evaluators_within_budget(usize::MAX), 0);
        let most = (MEMORY_BUDGET_BYTES / TABLE_BYTES_PER_STEP) as usize - 1;
        assert!(check_memory_budget(most, 0).is_ok());
        for (steps, traces) in [(most + 1, 0), (most, 1), (usize::MAX, usize::MAX)] {
            let e = check_memory_budget(steps, traces).unwrap_err();
            assert!(
                matches!(e, ControlError::TimeGridTooLarge { steps: s, .. } if s == steps),
                "{e:?}"
            );
            assert!(e.to_string().contains(&format!("has {steps} steps")), "{e}");
        }
    }
}
