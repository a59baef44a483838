//! The entries of the section "Under the unknown delay" (`summary.json`'s `robustness` and
//! `robustness_setup`), its scenarios and the keys of its winners.

use std::collections::BTreeMap;

use serde::Serialize;
use tautline_stability::CertificateBox;
use tautline_stability::certificate::Certificate;
use tautline_tune::robust::{OracleSummary, Paired, Quantiles, SignTest, WorstSample};

use crate::baseline::SimcPid;

/// The scenario of the study.
pub const SCENARIO: &str = "unknown-delay";

/// The scenario whose winners are the study's nominal ones.
pub const NOMINAL_SCENARIO: &str = "cable-20m";

/// The settings of the study (in `summary.json` as `robustness_setup`).
#[derive(Debug, Clone, Serialize)]
pub struct StudySetup {
    /// The scenario.
    pub scenario: String,
    /// The box of the certificate and of the robust constraint's grid.
    pub region: CertificateBox,
    /// Monte Carlo samples per winner.
    pub mc_samples: u64,
    /// The seed of every draw.
    pub seed: u64,
    /// Samples `M` of the robust objectives.
    pub objective_samples: usize,
    /// Population and iterations of the robust tunings.
    pub population: usize,
    /// Iterations of the robust tunings.
    pub iterations: usize,
    /// The failures-first tunings on feasible draws, one per certified margin (the front).
    pub front: FrontSetup,
    /// The rule-tuned baseline (SIMC PID, run as RC).
    pub baseline: SimcPid,
    /// The same winners under the linearised gust (`unknown-delay-linear`: MIL "moderate" at a
    /// 6 m/s wind), for comparison.
    pub linear_gust: Option<LinearGustLine>,
}

/// The settings of the failures-first tunings (`robustness_setup.front`).
#[derive(Debug, Clone, Serialize)]
pub struct FrontSetup {
    /// The certified margins (1/s), one tuning each per controller.
    pub margins_1_s: Vec<f64>,
    /// Feasible realisations `M` each tuning is ranked on.
    pub samples: usize,
    /// How they were drawn (`feasible`: the first `M` the oracle proves survivable).
    pub draws: &'static str,
    /// Sample indices examined to find them (`0..scanned`).
    pub scanned: u64,
    /// Population.
    pub population: usize,
    /// Iterations.
    pub iterations: usize,
}

/// The nominal winners under the linearised, moderate-intensity gust (`robustness_setup.linear_gust`).
#[derive(Debug, Clone, Serialize)]
pub struct LinearGustLine {
    /// The scenario.
    pub scenario: String,
    /// Samples.
    pub samples: u64,
    /// `"<tuned on>.<controller>.<objective>"` -> its failures and the oracle's verdicts.
    pub entries: BTreeMap<String, LinearGustEntry>,
}

/// One winner under the linearised gust.
#[derive(Debug, Clone, Serialize)]
pub struct LinearGustEntry {
    /// Fraction of samples that failed.
    pub failure_probability: f64,
    /// Its 95 % Wilson interval.
    pub failure_ci95: [f64; 2],
    /// The oracle's verdicts and the failures among them.
    pub oracle: Option<OracleSummary>,
}

/// A winner on the delay-only realisations: only the delay drawn, every other number nominal.
/// The drawn delay's law is uniform on the step grid (chapter 10), so its failure probability is
/// computed exactly, over every grid delay with its weight, not sampled.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct DelayOnly {
    /// Grid delays enumerated.
    pub delays: usize,
    /// The exact failure probability over the delay's law.
    pub failure_probability: f64,
    /// The probability of settling into the 0.1 m band.
    pub settled_probability: f64,
}

/// One paired comparison (`paired."<other>"` of an entry): this winner is A, the other B.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PairedEntry {
    /// Failures on every draw (McNemar).
    pub all: Paired,
    /// Failures on the oracle's feasible draws (McNemar).
    pub feasible: Paired,
    /// The fitness on the feasible draws (sign test).
    pub fitness_feasible: SignTest,
}

/// A robust tuning's record.
#[derive(Debug, Clone, Serialize)]
pub struct RobustRun {
    /// The best aggregate cost.
    pub best_cost: f64,
    /// Evaluations (candidates, each over up to `M` samples).
    pub evaluations: u64,
    /// Wall time (s).
    pub wall_s: f64,
    /// On the front: the larger margin (1/s) whose tuning found this winner, when it beat the
    /// tuning at this margin on the same draws (a winner certified at a larger margin keeps every
    /// smaller one, so the front is the best found at each margin or above); `None` otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub found_at_margin_1_s: Option<f64>,
    /// On the front: the objective of the tuning that found this winner when it is not this
    /// margin's failures-first tuning (`mean` or `worst`, tuned at the scenario's own margin
    /// and ranked here by the same failures-first cost); `None` otherwise.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub found_by_objective: Option<String>,
}

/// One winner under the unknown delay (`summary.json`:
/// `robustness.<scenario>.<controller>.<objective>`).
#[derive(Debug, Clone, Serialize)]
pub struct RobustnessEntry {
    /// The gains.
    pub best_params: BTreeMap<String, f64>,
    /// The robust tuning that found them (`None` for the nominal winners, tuned elsewhere).
    pub tuning: Option<RobustRun>,
    /// Monte Carlo samples.
    pub samples: u64,
    /// Fraction of samples that left the error bound.
    pub failure_probability: f64,
    /// Its 95 % Wilson interval.
    pub failure_ci95: [f64; 2],
    /// The fitness over the samples.
    pub fitness_quantiles: Option<Quantiles>,
    /// The peak commanded tension (N).
    pub peak_tension_n_quantiles: Option<Quantiles>,
    /// Settling time to 0.1 m (s).
    pub settle_time_s_quantiles: Option<Quantiles>,
    /// The worst sample and its replay command.
    pub worst_sample: Option<WorstSample>,
    /// The certificate over the uncertainty box.
    pub certificate: Certificate,
    /// `[tau_s, fitness]` on the nominal nonlinear loop over `(0, tau_max]`.
    pub fitness_vs_tau: Vec<[f64; 2]>,
    /// `[tau_s, spectral abscissa (1/s)]` of the linear loop over `[0, 2 tau_max]` (`None` where
    /// the roots could not be computed).
    pub abscissa_vs_tau: Vec<(f64, Option<f64>)>,
    /// The oracle's verdicts on the samples and this winner's failures among them.
    pub oracle: Option<OracleSummary>,
    /// Share of the samples that settled into the 0.1 m band.
    pub settled_share: f64,
    /// Largest `|e|` over the second half of the completed runs (m).
    pub completed_second_half_max_abs_error_m_quantiles: Option<Quantiles>,
    /// The margin (1/s) of the certificate column: the one it was tuned for (the scenario's for
    /// the winners tuned without one).
    pub margin_1_s: f64,
    /// On the delay-only realisations (`None` when the delay's law is not uniform).
    pub delay_only: Option<DelayOnly>,
    /// `"<tuned on>.<controller>.<objective>"` of another winner -> the paired comparison on the
    /// same draws (this winner is A).
    pub paired: BTreeMap<String, PairedEntry>,
}

/// The objective name of the failures-first tuning at `margin` (the scenario's margin `own`
/// is plain `failures`).
pub fn front_objective(margin: f64, own: f64) -> String {
    if margin == own {
        "failures".to_owned()
    } else {
        format!("failures-margin-{margin}")
    }
}

/// The tuned-on segment of the rule-tuned baseline's key.
pub const BASELINE_TUNED_ON: &str = "rule";
/// Its objective segment.
pub const BASELINE_OBJECTIVE: &str = "simc-pid";

/// The certified margins of the front (1/s).
pub const FRONT_MARGINS: [f64; 3] = [0.0, 0.05, 0.1];

/// The study's result.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    /// Its settings.
    pub setup: StudySetup,
    /// `<scenario tuned on>` -> `<controller>` -> `<objective>` -> entry.
    pub entries: BTreeMap<String, BTreeMap<String, BTreeMap<String, RobustnessEntry>>>,
}

/// The key `"<tuned on>.<controller>.<objective>"` of a winner.
pub fn entry_key(tuned_on: &str, controller: &str, objective: &str) -> String {
    format!("{tuned_on}.{controller}.{objective}")
}

/// The label of a winner in figures and tables (`cable-20m nominal`, `unknown-delay mean`).
pub fn label(tuned_on: &str, objective: &str) -> String {
    format!("{tuned_on} {objective}")
}
