//! One tuning run: an optimiser from the hho crate on a [`TuningObjective`], with the record the
//! paper's Table 2 and Figures 5-6 need.

use std::collections::BTreeMap;
use std::time::Instant;

use serde::Serialize;
use tautline_control::{ControllerKind, Evaluator, LaneWidth};
use tautline_hho::de::{De, DeParams};
use tautline_hho::hho::{Hho, HhoOptions, HhoParams};
use tautline_hho::pso::{Pso, PsoParams};
use tautline_hho::random_search::{RandomSearch, RandomSearchParams};
use tautline_hho::{Executor, IterState, Objective, Parallelism, Solver};
use tautline_model::scenario::Scenario;

use crate::TuneError;
use crate::objective::{StabilityCheck, TuningObjective};
use crate::robust_tuning::{Aggregate, RobustConstraint, RobustObjective, uncertainty_box};

/// The optimiser of a tuning run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Optimizer {
    /// Harris Hawks Optimization with the hho crate's defaults (Levy scale as printed, 0.01;
    /// every move evaluated: `N (T + 1)` hawk evaluations).
    Hho,
    /// HHO as the authors' MATLAB code runs it ([`HhoOptions::authors_code`]): Levy scale 1.0,
    /// hawks evaluated at the top of each of the `T` iterations (the `T`-th move is never
    /// evaluated: `N T` hawk evaluations), no reuse of dive costs.
    HhoCode,
    /// Differential evolution, DE/rand/1/bin, F = 0.5, CR = 0.9.
    De,
    /// Particle swarm (Clerc-Kennedy constants).
    Pso,
    /// Uniform random search (the floor).
    RandomSearch,
}

impl Optimizer {
    /// Parses `hho`, `hho-code`, `de`, `pso`, `random` or `random-search`, in any case, blanks
    /// around ignored (the command lines' rule for enum values); `None` for anything else.
    pub fn parse(text: &str) -> Option<Self> {
        match text.trim().to_ascii_lowercase().as_str() {
            "hho" => Some(Optimizer::Hho),
            "hho-code" => Some(Optimizer::HhoCode),
            "de" => Some(Optimizer::De),
            "pso" => Some(Optimizer::Pso),
            "random" | "random-search" => Some(Optimizer::RandomSearch),
            _ => None,
        }
    }

    /// A short name (`hho`, `hho-code`, `de`, `pso`, `random-search`).
    pub fn name(self) -> &'static str {
        match self {
            Optimizer::Hho => "hho",
            Optimizer::HhoCode => "hho-code",
            Optimizer::De => "de",
            Optimizer::Pso => "pso",
            Optimizer::RandomSearch => "random-search",
        }
    }
}

/// The settings of one tuning run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuningConfig {
    /// The controller.
    pub controller: ControllerKind,
    /// The optimiser.
    pub optimizer: Optimizer,
    /// Population (HHO: hawks).
    pub population: usize,
    /// Iterations.
    pub iterations: usize,
    /// Seed.
    pub seed: u64,
    /// Evaluation budget (`None`: only the iteration count stops the run).
    pub max_evals: Option<u64>,
    /// Weight of the GUUB penalty (Remark 5).
    pub guub_weight: f64,
    /// The stability constraint, if on.
    pub stability: Option<StabilityCheck>,
    /// Sequential or rayon evaluation (results are identical).
    #[serde(skip)]
    pub parallelism: Parallelism,
    /// The SIMD width of the bulk evaluation (results are identical; an unavailable width is an
    /// error of [`tune`]).
    #[serde(skip)]
    pub lanes: LaneWidth,
}

/// One row of the convergence record (Figures 5-6).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IterationRow {
    /// Iteration: 0 is the initial population, `k` the population after the `k`-th iteration.
    pub iter: usize,
    /// Evaluations so far.
    pub evals: u64,
    /// Best cost so far.
    pub best_cost: f64,
    /// Best parameters so far, in `--params` order.
    pub best_params: Vec<f64>,
}

/// What a tuning run produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuningResult {
    /// The settings.
    pub config: TuningConfig,
    /// Parameter names in order.
    pub param_names: Vec<&'static str>,
    /// Best cost after iterations 1, 50 and 100 (Table 2), keyed by the iteration number, for those
    /// iterations the run reached.
    pub fitness_at_iteration: BTreeMap<String, f64>,
    /// Best cost and parameters after every iteration.
    pub history: Vec<IterationRow>,
    /// The best parameters by name.
    pub best_params: BTreeMap<String, f64>,
    /// The best parameters in order.
    pub best_position: Vec<f64>,
    /// The best cost.
    pub best_cost: f64,
    /// Objective evaluations (closed-loop simulations).
    pub evaluations: u64,
    /// Wall time of the optimisation (s).
    pub wall_s: f64,
    /// Evaluations per second.
    pub evals_per_s: f64,
}

/// The iterations of Table 2.
pub const TABLE2_ITERATIONS: [usize; 3] = [1, 50, 100];

fn drive<O: Objective, S: Solver>(
    obj: &O,
    solver: S,
    cfg: &TuningConfig,
    on_iter: &mut dyn FnMut(&IterState<'_>),
) -> Result<(tautline_hho::RunReport, Vec<IterationRow>), TuneError> {
    let mut rows = Vec::with_capacity(cfg.iterations + 1);
    let mut observer = |st: &IterState<'_>| {
        rows.push(IterationRow {
            iter: st.iter,
            evals: st.evals,
            best_cost: st.best_cost,
            best_params: st.best_position.to_vec(),
        });
        on_iter(st);
    };
    let mut ex = Executor::new(obj, solver)
        .parallelism(cfg.parallelism)
        .max_iters(cfg.iterations)
        .observer(&mut observer);
    if let Some(m) = cfg.max_evals {
        ex = ex.max_evals(m);
    }
    let out = ex.run()?;
    Ok((out.report, rows))
}

/// Runs one tuning. `on_iter` sees every iteration (for progress bars).
pub fn tune(
    evaluator: &Evaluator,
    cfg: &TuningConfig,
    on_iter: &mut dyn FnMut(&IterState<'_>),
) -> Result<TuningResult, TuneError> {
    let obj = TuningObjective::new(evaluator, cfg.controller, cfg.guub_weight, cfg.stability)?
        .with_lanes(cfg.lanes)?;
    tune_objective(&obj, cfg, on_iter)
}

/// Runs one tuning of `cfg.controller` over the realisations `samples` of `scenario` (the
/// scenario with its `uncertainty` section; `nominal` evaluates its nominal values) with
/// `aggregate` (see [`crate::robust_tuning`]); the robust constraint is `cfg.stability` over
/// `scenario`'s uncertainty box, when it is on. `cfg.guub_weight` must be 0 (the GUUB penalty is
/// a nominal notion).
///
/// # Errors
/// As [`tune`], and a non-zero GUUB weight.
pub fn tune_robust(
    scenario: &Scenario,
    nominal: &Evaluator,
    samples: &[Evaluator],
    aggregate: Aggregate,
    cfg: &TuningConfig,
    on_iter: &mut dyn FnMut(&IterState<'_>),
) -> Result<TuningResult, TuneError> {
    let obj = robust_objective(scenario, nominal, samples, aggregate, cfg)?;
    tune_objective(&obj, cfg, on_iter)
}

/// The cost `tune_robust` with these settings gives the gains `x` (one evaluation of the same
/// objective: its aggregate over `samples`, its certificate's penalty): how a winner tuned
/// elsewhere ranks in that tuning.
///
/// # Errors
/// As `tune_robust`'s settings.
pub fn robust_cost(
    scenario: &Scenario,
    nominal: &Evaluator,
    samples: &[Evaluator],
    aggregate: Aggregate,
    cfg: &TuningConfig,
    x: &[f64],
) -> Result<f64, TuneError> {
    let obj = robust_objective(scenario, nominal, samples, aggregate, cfg)?;
    Ok(obj.cost(x))
}

/// The objective of a robust tuning.
fn robust_objective<'a>(
    sc: &Scenario,
    nominal: &'a Evaluator,
    samples: &'a [Evaluator],
    aggregate: Aggregate,
    cfg: &TuningConfig,
) -> Result<RobustObjective<'a>, TuneError> {
    if cfg.guub_weight != 0.0 {
        return Err(TuneError::BadSetting {
            field: "guub_penalty_weight",
            value: cfg.guub_weight.to_string(),
            requirement: "must be 0 for a robust objective (the GUUB penalty is nominal)",
        });
    }
    let constraint = cfg.stability.map(|c| {
        RobustConstraint::new(
            c,
            uncertainty_box(sc, c.min_decay_rate_1_s),
            sc.controller_knowledge.tau_max_s,
        )
    });
    RobustObjective::new(nominal, samples, cfg.controller, aggregate, constraint)?
        .with_lanes(cfg.lanes)
}

/// Runs the optimiser of `cfg` on any objective over the controller's gains.
fn tune_objective<O: Objective>(
    obj: &O,
    cfg: &TuningConfig,
    on_iter: &mut dyn FnMut(&IterState<'_>),
) -> Result<TuningResult, TuneError> {
    let t0 = Instant::now();
    let (n, t, seed) = (cfg.population, cfg.iterations, cfg.seed);
    let (report, history) = match cfg.optimizer {
        Optimizer::Hho => drive(
            obj,
            Hho::new(HhoParams::new(n, t).seed(seed).check()?),
            cfg,
            on_iter,
        )?,
        Optimizer::HhoCode => {
            let p = HhoParams::new(n, t)
                .seed(seed)
                .options(HhoOptions::authors_code())
                .check()?;
            drive(obj, Hho::new(p), cfg, on_iter)?
        }
        Optimizer::De => drive(
            obj,
            De::new(DeParams::new(n, t).seed(seed).check()?),
            cfg,
            on_iter,
        )?,
        Optimizer::Pso => drive(
            obj,
            Pso::new(PsoParams::new(n, t).seed(seed).check()?),
            cfg,
            on_iter,
        )?,
        Optimizer::RandomSearch => drive(
            obj,
            RandomSearch::new(RandomSearchParams::new(n, t).seed(seed).check()?),
            cfg,
            on_iter,
        )?,
    };
    let wall_s = t0.elapsed().as_secs_f64();
    let names = cfg.controller.param_names().to_vec();
    let fitness_at_iteration = TABLE2_ITERATIONS
        .iter()
        .filter_map(|&k| {
            history
                .iter()
                .find(|r| r.iter == k)
                .map(|r| (k.to_string(), r.best_cost))
        })
        .collect();
    let best_params = names
        .iter()
        .zip(&report.best_position)
        .map(|(n, v)| (n.to_string(), *v))
        .collect();
    Ok(TuningResult {
        config: cfg.clone(),
        param_names: names,
        fitness_at_iteration,
        history,
        best_params,
        best_position: report.best_position.clone(),
        best_cost: report.best_cost,
        evaluations: report.evals,
        wall_s,
        evals_per_s: report.evals as f64 / wall_s.max(1e-9),
    })
}
