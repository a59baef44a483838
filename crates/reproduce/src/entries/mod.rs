//! The data model of a reproduction: what `summary.json` holds, what `report.md` is rendered
//! from, and what the golden files compare. The pipeline (`reproduce`) fills it; the report reads
//! it; neither knows the other.

use std::collections::BTreeMap;
use std::fmt;

use serde::{Serialize, Serializer};

use tautline_control::{ControllerKind, LaneWidth, Metrics};
use tautline_model::choices::{Calibration, InputRow};
use tautline_model::statics::StaticsReport;
use tautline_stability::{EquivalentPid, FeasibilityReport, FrozenGScan, GuubReport};

use tautline_tune::objective::CostParts;
use tautline_tune::run::Optimizer;

mod planar;
mod unknown_delay;

pub use planar::*;
pub use unknown_delay::*;

/// The scenarios of the reproduction, in order.
pub const SCENARIOS: [&str; 2] = ["table2", "cable-20m"];

/// Progress events for a progress bar.
#[derive(Debug, Clone)]
pub enum Event<'a> {
    /// A tuning run starts: its label and iteration count.
    RunStarted(&'a str, usize),
    /// An iteration of the current run ended: iteration, best cost.
    Iteration(usize, f64),
    /// The current run ended.
    RunFinished(&'a str, f64),
    /// A stage of the pipeline (statics, figures, ...).
    Stage(&'a str),
}

/// The scenario whose Table 2 the paper prints: its cells are compared, tuned at several seeds and
/// with Remark 5's penalty.
pub const TABLE2_SCENARIO: &str = "table2";

/// A tuning run's key: scenario and controller, written `"<scenario>.<controller>"` in
/// `summary.json` and ordered as that text (so the JSON keys keep their order).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunKey {
    /// Scenario name.
    pub scenario: String,
    /// Controller.
    pub controller: ControllerKind,
}

impl RunKey {
    /// The key of `controller` tuned in `scenario`.
    pub fn new(scenario: &str, controller: ControllerKind) -> Self {
        Self {
            scenario: scenario.to_owned(),
            controller,
        }
    }
}

impl fmt::Display for RunKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.scenario, self.controller.name())
    }
}

impl Ord for RunKey {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.to_string().cmp(&other.to_string())
    }
}

impl PartialOrd for RunKey {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Serialize for RunKey {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Settings of a reproduction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReproduceConfig {
    /// Smoke-test scale (population 16, 6 iterations) instead of the scenario's (paper: 1000 x 100).
    pub quick: bool,
    /// Overrides every scenario's seed.
    pub seed: Option<u64>,
    /// Rayon threads in use (recorded; the caller builds the pool).
    pub threads: usize,
    /// The threads `--threads` asked for: more than [`Self::threads`] when the pool runs at
    /// [`tautline_tune::pool::oversubscription_cap`].
    pub threads_requested: usize,
    /// The comparison optimisers, run at the HHO run's evaluation budget.
    pub compare: Vec<Optimizer>,
    /// Collocation nodes of the tuner's stability constraint.
    pub constraint_nodes: usize,
    /// The SIMD width of every tuning's bulk evaluation (results do not depend on it).
    pub lanes: LaneWidth,
    /// How many seeds Table 2 is tuned at (the scenario's seed and the ones after it).
    pub table2_seeds: usize,
    /// Remark 5's penalty weights of the penalty study (scenario `table2`, RTDC).
    pub penalty_weights: Vec<f64>,
    /// Population of the robust tunings of the unknown-delay study (paper scale; `--quick`: 8).
    pub robust_population: usize,
    /// Iterations of the robust tunings (paper scale; `--quick`: 3).
    pub robust_iterations: usize,
    /// Monte Carlo samples per winner in the unknown-delay study (`--quick`: 64).
    pub mc_samples: u64,
    /// Population of the failures-first tunings on feasible draws (the front; `--quick`: 8).
    pub front_population: usize,
    /// Their iterations (`--quick`: 3).
    pub front_iterations: usize,
    /// Their feasible realisations `M` (`--quick`: 16).
    pub front_samples: usize,
}

impl ReproduceConfig {
    /// Defaults: the paper's scale, scenario seeds; as controls HHO with the authors' code's Levy
    /// scale (1.0; the main run uses the scale as printed, 0.01), DE and PSO.
    pub fn new(quick: bool, threads: usize) -> Self {
        Self {
            quick,
            seed: None,
            threads,
            threads_requested: threads,
            compare: vec![Optimizer::HhoCode, Optimizer::De, Optimizer::Pso],
            constraint_nodes: 8,
            lanes: LaneWidth::Auto,
            table2_seeds: 8,
            penalty_weights: vec![1e-3, 1e-1],
            robust_population: 200,
            robust_iterations: 30,
            mc_samples: 10_000,
            front_population: 150,
            front_iterations: 25,
            front_samples: 128,
        }
    }
}

/// The analysis of one tuned controller.
#[derive(Debug, Clone, Serialize)]
pub struct TunedEntry {
    /// Best cost after iterations 1, 50, 100 (Table 2).
    pub fitness_at_iteration: BTreeMap<String, f64>,
    /// The winner's parameters by name.
    pub best_params: BTreeMap<String, f64>,
    /// The winner's cost as the optimiser saw it.
    pub best_cost: f64,
    /// Its parts (fitness, GUUB penalty, constraint).
    pub cost_parts: CostParts,
    /// Evaluations spent.
    pub evaluations: u64,
    /// Wall time (s).
    pub wall_s: f64,
    /// Evaluations per second.
    pub evals_per_s: f64,
    /// Population and iterations.
    pub population: usize,
    /// Iterations.
    pub iterations: usize,
    /// Seed.
    pub seed: u64,
    /// Whether the stability constraint was on.
    pub stability_constraint: bool,
    /// Nominal linearised loop exponentially stable.
    pub stable: bool,
    /// Its spectral abscissa (1/s).
    pub spectral_abscissa: f64,
    /// Rightmost roots `[re, im]`.
    pub rightmost_roots: Vec<[f64; 2]>,
    /// Delay margin (s) with tau_max held: the smallest tau at which a root crosses the axis.
    pub delay_margin_s: Option<f64>,
    /// The scenario's true delay tau (s), for comparison with the margin.
    pub tau_s: f64,
    /// The largest tau `<= tau_s` with a root on the imaginary axis (s), if any.
    pub crossing_below_s: Option<f64>,
    /// The smallest tau `> tau_s` with a root on the imaginary axis (s), if any: a stable loop
    /// stays stable up to it.
    pub crossing_above_s: Option<f64>,
    /// The GUUB conditions at the winner (RTDC only).
    pub guub: Option<GuubReport>,
    /// Metrics of the winner from the scenario's x(0) (keys of `tautline simulate --json`).
    pub metrics: Metrics,
    /// The fitness of the winner from x(0) = 0.
    pub fitness_from_rest: f64,
    /// Metrics from x(0) = 0.
    pub metrics_from_rest: Metrics,
    /// Stability with g frozen over Assumption 5's range.
    pub frozen_g: FrozenGScan,
    /// RTDC only: the low-frequency (quasi-static) equivalent PID of the winner
    /// (`RtdcGains::low_frequency_pid`), `Kd <= 1`.
    pub equivalent_pid: Option<EquivalentPid>,
    /// RTDC only: the exact Taylor coefficients of `s C(s)` at `s = 0`
    /// (`RtdcGains::low_frequency_taylor`).
    pub equivalent_pid_taylor: Option<EquivalentPid>,
}

/// One comparison run.
#[derive(Debug, Clone, Serialize)]
pub struct CompareEntry {
    /// Optimiser name.
    pub optimizer: &'static str,
    /// Best cost.
    pub best_cost: f64,
    /// Best parameters.
    pub best_params: BTreeMap<String, f64>,
    /// Evaluations.
    pub evaluations: u64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// Timing of the whole reproduction.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    /// Wall time of everything (s).
    pub total_wall_s: f64,
    /// Rayon threads.
    pub threads: usize,
    /// The SIMD width the tunings ran at (`auto` resolved: `scalar`, `avx2` or `avx512`).
    pub lanes: &'static str,
    /// Per run: label, wall time, evaluations per second.
    pub runs: Vec<RunTiming>,
}

/// The paper, as `summary.json`'s `paper` names it (how `cargo xtask reproduce` knows an earlier
/// output).
pub const PAPER: &str = "Liang, Bai, Meng, HHO-Based Cable Tension Control of Tethered UAV with Unknown Input Time Delay, Drones 2025, 9(9), 617";

/// Timing of one tuning run.
#[derive(Debug, Clone, Serialize)]
pub struct RunTiming {
    /// `scenario.controller.optimizer`.
    pub label: String,
    /// Wall time (s).
    pub wall_s: f64,
    /// Evaluations.
    pub evaluations: u64,
    /// Evaluations per second.
    pub evals_per_s: f64,
}

/// Everything `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The paper.
    pub paper: &'static str,
    /// Settings.
    pub config: ReproduceConfig,
    /// Section 2 (keys of `tautline statics --json`).
    pub statics: StaticsReport,
    /// `"<scenario>.<controller>"` -> the tuned controller.
    pub tuning: BTreeMap<RunKey, TunedEntry>,
    /// `"<scenario>.<controller>"` -> HHO and the comparison optimisers at the same budget.
    pub optimizers: BTreeMap<RunKey, Vec<CompareEntry>>,
    /// `"<scenario>"` -> the GUUB feasibility analysis over the RTDC search box.
    pub guub_feasibility: BTreeMap<String, FeasibilityReport>,
    /// The constants the paper does not print, with their values and origins.
    pub inputs: Vec<InputRow>,
    /// Which Table 2 values the calibrated constants were chosen to reproduce.
    pub calibration: Calibration,
    /// Table 2 at several seeds.
    pub table2_seeds: SeedStudy,
    /// `"<scenario>.<controller>"` -> the same tuning with Remark 5's penalty at positive weights.
    pub penalty: BTreeMap<RunKey, Vec<PenaltyRun>>,
    /// `"<scenario>"` -> `"<controller>"` -> `"<objective>"` -> the winner under the unknown
    /// delay (`unknown_delay`): Monte Carlo summary, certificate, delay sweeps.
    pub robustness: BTreeMap<String, BTreeMap<String, BTreeMap<String, RobustnessEntry>>>,
    /// The unknown-delay study's settings.
    pub robustness_setup: StudySetup,
    /// Beyond the reduced model (`planar_study`): `"<model>"` -> `"<length_m>"` ->
    /// `"<scenario>"` (`unknown-delay:<objective>` for the robust winners) -> `"<controller>"` ->
    /// the winner on that model, and `transmission` (the `tautline transmission --json` runs).
    pub planar: PlanarResults,
    /// The planar section's settings (`None` when it was not run).
    pub planar_setup: Option<PlanarStudySetup>,
    /// Timing.
    pub timing: Timing,
}

/// The median and range of a set of values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Midpoint median ([`midpoint_median`]: the mean of the two middle values for an even count;
    /// `robust::Quantiles::p50` is the nearest-rank median instead).
    pub median: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values`; `None` when empty or when any value is NaN.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() || values.iter().any(|v| v.is_nan()) {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        Some(Self {
            median: midpoint_median(&v),
            min: v[0],
            max: v[n - 1],
        })
    }
}

/// The midpoint median of sorted, non-empty `sorted`: the middle value for an odd count, the mean
/// of the two middle values for an even count.
pub fn midpoint_median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// Table 2 again at several seeds: how much of a single run's value is the seed.
#[derive(Debug, Clone, Serialize)]
pub struct SeedStudy {
    /// The scenario (`table2`).
    pub scenario: String,
    /// The seeds, the scenario's own first.
    pub seeds: Vec<u64>,
    /// Population and iterations of every run.
    pub population: usize,
    /// Iterations of every run.
    pub iterations: usize,
    /// Controller -> iteration (`"1"`, `"50"`, ...) -> best cost after it, per seed (seed order).
    pub fitness: BTreeMap<String, BTreeMap<String, Vec<f64>>>,
    /// The same as median and range.
    pub spread: BTreeMap<String, BTreeMap<String, Spread>>,
    /// Final best cost of RC over that of RTDC, per seed (paired by seed).
    pub ratio_rc_over_rtdc: Vec<f64>,
    /// Its median and range.
    pub ratio_spread: Option<Spread>,
}

/// One tuning with Remark 5's penalty at a positive weight.
#[derive(Debug, Clone, Serialize)]
pub struct PenaltyRun {
    /// The penalty weight.
    pub weight: f64,
    /// The winner, analysed as the main runs' winners are.
    pub entry: TunedEntry,
}
