//! Monte Carlo of one controller on the nonlinear loop over a scenario's uncertainty: sample `k`
//! of seed `s` is [`Scenario::sample`]`(k, s)` (common random numbers: the same numbers for every
//! controller and thread count), simulated with its own cable limits, anti-windup and early stop
//! at the error bound, and summarised as a failure probability with its 95 % Wilson interval and
//! quantiles of the outcomes.
//!
//! Each sample is a realised scenario with its own tables and (continuous, off-grid) delay, so it
//! runs through the scalar driver ([`Evaluator::metrics`]); samples are spread over the rayon
//! pool, and results are collected in sample order, so they do not depend on the thread count.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::{Serialize, Serializer};
use tautline_control::{
    ControllerSpec, EvalOptions, Evaluator, LaneWidth, Metrics, OracleOutcome, Verdict,
    evaluators_within_budget, metrics_of_samples,
};
use tautline_model::scenario::Scenario;

use crate::error::TuneError;

/// The largest sample count a Monte Carlo run takes: every sample's result is kept (about 1 KB
/// with its drawn values) and written out, so 100,000 samples hold about 100 MB.
pub const MAX_SAMPLES: u64 = 100_000;

/// The normal quantile of 97.5 %: the 95 % two-sided interval's `z`.
const Z95: f64 = 1.959_963_984_540_054;

/// The Wilson score interval for `failures` out of `n` Bernoulli trials at 95 % (Wilson 1927):
/// `(p + z^2/2n -+ z sqrt(p (1 - p)/n + z^2/4n^2)) / (1 + z^2/n)` with `p = failures / n`. Unlike
/// the normal approximation it stays inside `[0, 1]` and is not empty at `p = 0` or `p = 1`.
/// `[0, 1]` for `n = 0`.
pub fn wilson_ci95(failures: u64, n: u64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let nf = n as f64;
    let p = failures.min(n) as f64 / nf;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / nf;
    let centre = p + z2 / (2.0 * nf);
    let half = Z95 * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    // At p = 0 (p = 1) the lower (upper) end is 0 (1) exactly; the formula rounds it to a few ulps.
    let lo = if failures == 0 {
        0.0
    } else {
        ((centre - half) / denom).max(0.0)
    };
    let hi = if failures >= n {
        1.0
    } else {
        ((centre + half) / denom).min(1.0)
    };
    [lo, hi]
}

/// A quantile that may be infinite (a run that never settles counts as infinitely late):
/// serialised as `null` when it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaybeInfinite(pub f64);

impl Serialize for MaybeInfinite {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite() {
            s.serialize_f64(self.0)
        } else {
            s.serialize_none()
        }
    }
}

/// The 50 %, 90 % and 99 % quantiles and the largest value of a sample, each by the nearest-rank
/// rule ([`nearest_rank_quantiles`]): every quantile is one of the sample's values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quantiles {
    /// Median by the nearest rank, `sorted[ceil(n / 2) - 1]` (the lower middle value for an even
    /// count; `summary::Spread::median` is the midpoint median instead).
    pub p50: MaybeInfinite,
    /// 90 %.
    pub p90: MaybeInfinite,
    /// 99 %.
    pub p99: MaybeInfinite,
    /// Largest.
    pub max: MaybeInfinite,
}

/// The quantiles of `values` by the nearest-rank rule (the `p`-quantile is the smallest value with
/// at least a fraction `p` of the values at or below it: `sorted[ceil(p n) - 1]`); `None` when
/// `values` is empty or holds a NaN.
pub fn nearest_rank_quantiles(values: &[f64]) -> Option<Quantiles> {
    if values.is_empty() || values.iter().any(|v| v.is_nan()) {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let at = |p: f64| {
        let rank = ((p * n as f64).ceil() as usize).clamp(1, n);
        MaybeInfinite(v[rank - 1])
    };
    Some(Quantiles {
        p50: at(0.5),
        p90: at(0.9),
        p99: at(0.99),
        max: MaybeInfinite(v[n - 1]),
    })
}

/// One sample's drawn values and outcome.
#[derive(Debug, Clone, Serialize)]
pub struct SampleResult {
    /// The sample index `k`.
    pub index: u64,
    /// The drawn value of each uncertain quantity, by its path in the scenario file.
    pub values: BTreeMap<String, f64>,
    /// The run's metrics (keys of `tautline simulate --json`).
    pub metrics: Metrics,
    /// The oracle bound of the realisation ([`tautline_control::oracle()`]): could any admissible
    /// input keep the bound? `None` for an unlimited cable.
    pub oracle: Option<OracleOutcome>,
}

impl SampleResult {
    /// True when the run left the error bound (or diverged).
    pub fn failed(&self) -> bool {
        self.metrics.t_error_s.is_some()
    }

    /// True when the oracle proved the realisation survivable by some admissible input.
    pub fn feasible(&self) -> bool {
        self.oracle.is_some_and(|o| o.verdict == Verdict::Feasible)
    }
}

/// The oracle's verdicts over a Monte Carlo run and the controller's failures among them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OracleSummary {
    /// Realisations some admissible input survives (proven by a witness path).
    pub feasible: u64,
    /// Realisations no admissible input survives (proven by a bounding path).
    pub infeasible: u64,
    /// Realisations neither was proven for.
    pub undecided: u64,
    /// The controller's failure probability on the feasible realisations (0 when there are none).
    pub p_fail_feasible: f64,
    /// Its 95 % Wilson interval.
    pub p_fail_feasible_ci95: [f64; 2],
    /// Failures on feasible realisations: the ones the controller, not the disturbance, caused.
    pub controller_caused: u64,
    /// Failures on infeasible realisations (every controller fails those).
    pub failures_infeasible: u64,
    /// Failures on undecided realisations.
    pub failures_undecided: u64,
}

/// The oracle summary of `results`; `None` when no sample has an oracle verdict.
pub fn oracle_summary(results: &[SampleResult]) -> Option<OracleSummary> {
    oracle_counts(
        results
            .iter()
            .map(|r| (r.oracle.map(|o| o.verdict), r.failed())),
    )
}

/// The oracle summary of `(verdict, failed)` pairs, one a sample; `None` when none has a verdict.
fn oracle_counts(samples: impl Iterator<Item = (Option<Verdict>, bool)>) -> Option<OracleSummary> {
    let mut s = OracleSummary {
        feasible: 0,
        infeasible: 0,
        undecided: 0,
        p_fail_feasible: 0.0,
        p_fail_feasible_ci95: [0.0, 1.0],
        controller_caused: 0,
        failures_infeasible: 0,
        failures_undecided: 0,
    };
    let mut any = false;
    for (verdict, failed) in samples {
        let Some(verdict) = verdict else { continue };
        any = true;
        let failed = u64::from(failed);
        match verdict {
            Verdict::Feasible => {
                s.feasible += 1;
                s.controller_caused += failed;
            }
            Verdict::Infeasible => {
                s.infeasible += 1;
                s.failures_infeasible += failed;
            }
            Verdict::Undecided => {
                s.undecided += 1;
                s.failures_undecided += failed;
            }
        }
    }
    if s.feasible > 0 {
        s.p_fail_feasible = s.controller_caused as f64 / s.feasible as f64;
    }
    s.p_fail_feasible_ci95 = wilson_ci95(s.controller_caused, s.feasible);
    any.then_some(s)
}

/// A paired comparison of two controllers on the same realisations (common random numbers): the
/// discordant draws and the exact two-sided McNemar test on them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Paired {
    /// Draws compared.
    pub n: u64,
    /// Draws only A fails.
    pub only_a_fails: u64,
    /// Draws only B fails.
    pub only_b_fails: u64,
    /// Draws both fail.
    pub both_fail: u64,
    /// The exact two-sided McNemar p-value: `min(1, 2 P(X <= min(b, c)))`, `X ~ Bin(b + c, 1/2)`
    /// (1 when there is no discordant draw).
    pub p_value: f64,
}

impl Paired {
    /// `Some(true)` when A fails fewer draws than B at `p < alpha`, `Some(false)` when B does,
    /// `None` when the two are not separated.
    pub fn winner_a(&self, alpha: f64) -> Option<bool> {
        (self.p_value < alpha && self.only_a_fails != self.only_b_fails)
            .then_some(self.only_a_fails < self.only_b_fails)
    }
}

/// The exact two-sided McNemar (sign test) p-value for `b` and `c` discordant pairs:
/// `min(1, 2 sum_{i <= min(b, c)} C(b + c, i) / 2^(b + c))`, summed in log space (exact to
/// rounding for any count).
pub fn mcnemar_exact(b: u64, c: u64) -> f64 {
    let n = b + c;
    if n == 0 {
        return 1.0;
    }
    let k = b.min(c);
    // log C(n, i) by the recurrence log C(n, i + 1) = log C(n, i) + ln(n - i) - ln(i + 1).
    let ln2n = n as f64 * std::f64::consts::LN_2;
    let mut log_c = 0.0_f64;
    let mut terms = Vec::with_capacity(k as usize + 1);
    for i in 0..=k {
        if i > 0 {
            log_c += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        terms.push(log_c - ln2n);
    }
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let tail = top.exp() * terms.iter().map(|t| (t - top).exp()).sum::<f64>();
    (2.0 * tail).min(1.0)
}

/// A paired sign test of the fitness of two controllers on the same draws: on how many A scores
/// lower (better) than B and the reverse, and the exact two-sided p-value of the sign test
/// (ties left out; the binomial of [`mcnemar_exact`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SignTest {
    /// Draws compared.
    pub n: u64,
    /// Draws where A's fitness is lower.
    pub a_better: u64,
    /// Draws where B's fitness is lower.
    pub b_better: u64,
    /// Draws with equal fitness.
    pub ties: u64,
    /// The exact two-sided p-value.
    pub p_value: f64,
}

/// The draws `a` and `b` share (the same index), all or only the feasible ones (A's verdicts;
/// both runs share the realisations).
fn common<'a>(
    a: &'a [SampleResult],
    b: &'a [SampleResult],
    feasible_only: bool,
) -> impl Iterator<Item = (&'a SampleResult, &'a SampleResult)> {
    a.iter()
        .zip(b)
        .filter(move |(ra, rb)| ra.index == rb.index && (!feasible_only || ra.feasible()))
}

/// The sign test of `a` against `b` on every draw or only the feasible ones (as [`paired`]).
pub fn sign_test(a: &[SampleResult], b: &[SampleResult], feasible_only: bool) -> SignTest {
    let mut t = SignTest {
        n: 0,
        a_better: 0,
        b_better: 0,
        ties: 0,
        p_value: 1.0,
    };
    for (ra, rb) in common(a, b, feasible_only) {
        t.n += 1;
        match ra.metrics.fitness.total_cmp(&rb.metrics.fitness) {
            std::cmp::Ordering::Less => t.a_better += 1,
            std::cmp::Ordering::Greater => t.b_better += 1,
            std::cmp::Ordering::Equal => t.ties += 1,
        }
    }
    t.p_value = mcnemar_exact(t.a_better, t.b_better);
    t
}

/// The paired comparison of `a` and `b` (two [`monte_carlo`] runs on the same samples, in index
/// order) on every draw, or only on the oracle's feasible ones (A's verdicts; both runs share
/// the realisations). Draws whose indices differ are not compared.
pub fn paired(a: &[SampleResult], b: &[SampleResult], feasible_only: bool) -> Paired {
    let mut p = Paired {
        n: 0,
        only_a_fails: 0,
        only_b_fails: 0,
        both_fail: 0,
        p_value: 1.0,
    };
    for (ra, rb) in common(a, b, feasible_only) {
        p.n += 1;
        match (ra.failed(), rb.failed()) {
            (true, true) => p.both_fail += 1,
            (true, false) => p.only_a_fails += 1,
            (false, true) => p.only_b_fails += 1,
            (false, false) => {}
        }
    }
    p.p_value = mcnemar_exact(p.only_a_fails, p.only_b_fails);
    p
}

/// The worst sample and how to replay it.
#[derive(Debug, Clone, Serialize)]
pub struct WorstSample {
    /// Its index.
    pub index: u64,
    /// Its drawn values.
    pub values: BTreeMap<String, f64>,
    /// Its fitness.
    pub fitness: f64,
    /// A command that replays it.
    pub command: String,
}

/// The summary of a Monte Carlo run (the keys of `tautline robustness --json`).
#[derive(Debug, Clone, Serialize)]
pub struct MonteCarloReport {
    /// Samples simulated.
    pub samples: u64,
    /// The seed.
    pub seed: u64,
    /// Fraction of samples that left the error bound.
    pub failure_probability: f64,
    /// Its 95 % Wilson interval.
    pub failure_ci95: [f64; 2],
    /// The failure times (s) of the failed samples; `None` when none failed.
    pub failure_time_s_quantiles: Option<Quantiles>,
    /// The fitness.
    pub fitness_quantiles: Option<Quantiles>,
    /// The peak commanded tension (N).
    pub peak_tension_n_quantiles: Option<Quantiles>,
    /// Time with the cable slack (s).
    pub time_slack_s_quantiles: Option<Quantiles>,
    /// Time at the tension limit (s).
    pub time_at_limit_s_quantiles: Option<Quantiles>,
    /// Largest `|e|` over the second half of the horizon (m; a run that did not complete counts
    /// as infinite).
    pub second_half_max_abs_error_m_quantiles: Option<Quantiles>,
    /// Settling time to 0.1 m (s; a run that never settles counts as infinitely late).
    pub settle_time_s_quantiles: Option<Quantiles>,
    /// The sample of largest fitness (the first of equal ones).
    pub worst_sample: Option<WorstSample>,
    /// Share of the samples that settled into the 0.1 m band (and stayed, completed runs only).
    pub settled_share: f64,
    /// Largest `|e|` over the second half of the horizon among the completed runs (m); `None`
    /// when none completed.
    pub completed_second_half_max_abs_error_m_quantiles: Option<Quantiles>,
    /// The oracle's verdicts and the failures among them (`None` for an unlimited cable).
    pub oracle: Option<OracleSummary>,
}

/// The drawn value of every uncertain quantity of `scenario` in its realisation `realised`.
fn drawn(scenario: &Scenario, realised: &Scenario) -> BTreeMap<String, f64> {
    scenario
        .uncertainty()
        .map(|u| {
            u.quantities()
                .iter()
                .map(|q| (q.target.path(), q.target.value(realised.params())))
                .collect()
        })
        .unwrap_or_default()
}

/// Simulates samples `0..samples` of seed `seed` of `scenario` with the controller `spec` and
/// returns every sample's result in index order. A scenario without uncertainty gives `samples`
/// copies of the nominal run. The realisations run side by side in the lanes the machine has
/// ([`monte_carlo_with`] chooses the width; the results do not depend on it).
///
/// # Errors
/// A realisation that fails its check (only an overflow can), an evaluator that cannot be built
/// for a sample, or `samples` above [`MAX_SAMPLES`].
pub fn monte_carlo(
    scenario: &Scenario,
    spec: &ControllerSpec,
    samples: u64,
    seed: u64,
) -> Result<Vec<SampleResult>, TuneError> {
    monte_carlo_with(scenario, spec, samples, seed, LaneWidth::Auto)
}

/// [`monte_carlo`] with the lane width of the simulations: equal, bit for bit, at every width.
///
/// # Errors
/// As [`monte_carlo`], and a width this machine cannot run.
pub fn monte_carlo_with(
    scenario: &Scenario,
    spec: &ControllerSpec,
    samples: u64,
    seed: u64,
    lanes: LaneWidth,
) -> Result<Vec<SampleResult>, TuneError> {
    let mut per_spec =
        monte_carlo_many_with(scenario, std::slice::from_ref(spec), samples, seed, lanes)?;
    Ok(per_spec.pop().unwrap_or_default())
}

/// [`monte_carlo`] of several controllers on the same samples (common random numbers): each
/// sample is drawn and tabulated once and every controller of `specs` is run on it, so the
/// realisation's cost is shared. Element `j` of the result is what [`monte_carlo`] returns for
/// `specs[j]`, bit for bit.
///
/// # Errors
/// As [`monte_carlo`].
pub fn monte_carlo_many(
    scenario: &Scenario,
    specs: &[ControllerSpec],
    samples: u64,
    seed: u64,
) -> Result<Vec<Vec<SampleResult>>, TuneError> {
    monte_carlo_many_with(scenario, specs, samples, seed, LaneWidth::Auto)
}

/// The most realisations drawn, tabulated and simulated together (one thread's unit of work):
/// two rounds of eight lanes, so little idle time at the chunk's end, and their `[g, d]` tables
/// (320 kB each on a 10 s horizon at 1 ms, 5 MB in all) still in the cache when the lanes read
/// them. Measured (docs/performance.md s.5): 16 is 8 % faster than 64 and 8 is 30 % slower
/// (the allocator returns and refaults the tables' pages).
pub const MONTE_CARLO_CHUNK: u64 = 16;

/// The chunk for `samples` realisations of `steps` steps on the current rayon pool: at most
/// [`MONTE_CARLO_CHUNK`], small enough that every thread gets four chunks, at least one lane
/// round (8), and few enough that every thread's chunk fits the memory budget together
/// ([`tautline_control::MEMORY_BUDGET_BYTES`], per command: [`check_held`] has made sure one
/// realisation a thread does). The results do not depend on it.
fn chunk_len(samples: u64, steps: usize) -> u64 {
    let threads = rayon::current_num_threads().max(1) as u64;
    let fit = (evaluators_within_budget(steps) / threads).max(1);
    samples
        .div_ceil(4 * threads)
        .clamp(8, MONTE_CARLO_CHUNK)
        .min(fit)
}

/// Refuses a Monte Carlo of `samples` realisations of `scenario` on the current rayon pool whose
/// threads cannot each hold one realisation within the memory budget per command (the chunks
/// shrink to fit the rest); every Monte Carlo checks it before it draws, and a command calls it
/// before it writes anything.
///
/// # Errors
/// [`TuneError::MemoryBudget`] naming the threads.
pub fn check_monte_carlo_memory(scenario: &Scenario, samples: u64) -> Result<(), TuneError> {
    let threads = rayon::current_num_threads().max(1) as u64;
    check_held(
        scenario,
        threads.min(samples.max(1)),
        || format!("the Monte Carlo's {threads} threads"),
        "use fewer --threads or a shorter horizon",
    )
}

/// Refuses, before anything runs, a command that would hold `count` realisations' tables of
/// `scenario` at once beyond the memory budget per command
/// ([`tautline_control::MEMORY_BUDGET_BYTES`]): [`TuneError::MemoryBudget`] naming `what` holds
/// them and `remedy`.
pub fn check_held(
    scenario: &Scenario,
    count: u64,
    what: impl FnOnce() -> String,
    remedy: &'static str,
) -> Result<(), TuneError> {
    let steps = scenario.n_steps();
    let fit = evaluators_within_budget(steps);
    if count <= fit {
        return Ok(());
    }
    let bytes = (steps as u128 + 1)
        .saturating_mul(u128::from(tautline_control::eval::TABLE_BYTES_PER_STEP))
        .saturating_mul(u128::from(count));
    Err(TuneError::MemoryBudget {
        what: what(),
        count,
        steps,
        bytes: u64::try_from(bytes).unwrap_or(u64::MAX),
        fit,
        remedy,
    })
}

/// [`monte_carlo_many`] with the lane width of the simulations: equal, bit for bit, at every
/// width and thread count (each sample's result depends only on the sample).
///
/// # Errors
/// As [`monte_carlo`], and a width this machine cannot run.
pub fn monte_carlo_many_with(
    scenario: &Scenario,
    specs: &[ControllerSpec],
    samples: u64,
    seed: u64,
    lanes: LaneWidth,
) -> Result<Vec<Vec<SampleResult>>, TuneError> {
    if samples > MAX_SAMPLES {
        return Err(TuneError::BadSetting {
            field: "samples",
            value: samples.to_string(),
            requirement: "must be at most 100000",
        });
    }
    lanes.lanes()?;
    run_block(scenario, specs, 0..samples, seed, lanes)
}

/// The samples [`monte_carlo_blocks`] runs and hands over at a time: enough chunks of
/// [`MONTE_CARLO_CHUNK`] to keep every thread busy to the block's end, few enough that their
/// records (about 1 KB each) stay a few MB.
pub const MONTE_CARLO_BLOCK: u64 = 4096;

/// The most samples [`monte_carlo_blocks`] takes: its caller keeps a [`SampleOutcome`] a sample for the
/// exact quantiles (about 100 bytes), so a run of this many holds about 100 MB of them.
pub const MAX_STREAMED_SAMPLES: u64 = 1_000_000;

/// [`monte_carlo_many_with`] in blocks of [`MONTE_CARLO_BLOCK`] consecutive samples, for runs too
/// long to hold every record: `on_block(results)` receives each block in index order, element `j`
/// of `results` being `specs[j]`'s records of the block, bit for bit what the whole run returns
/// for those samples. Memory does not grow with the run beyond what `on_block` keeps.
///
/// # Errors
/// As [`monte_carlo`] (with [`MAX_STREAMED_SAMPLES`] as the limit), and whatever `on_block`
/// returns, which stops the run.
pub fn monte_carlo_blocks<E: From<TuneError>>(
    scenario: &Scenario,
    specs: &[ControllerSpec],
    samples: u64,
    seed: u64,
    lanes: LaneWidth,
    on_block: impl FnMut(&[Vec<SampleResult>]) -> Result<(), E>,
) -> Result<(), E> {
    if samples > MAX_STREAMED_SAMPLES {
        return Err(TuneError::BadSetting {
            field: "samples",
            value: samples.to_string(),
            requirement: "must be at most 1000000",
        }
        .into());
    }
    lanes.lanes().map_err(TuneError::from)?;
    in_blocks(
        scenario,
        specs,
        samples,
        seed,
        lanes,
        MONTE_CARLO_BLOCK,
        on_block,
    )
}

/// [`monte_carlo_blocks`] in blocks of `block` samples (the last one shorter).
fn in_blocks<E: From<TuneError>>(
    scenario: &Scenario,
    specs: &[ControllerSpec],
    samples: u64,
    seed: u64,
    lanes: LaneWidth,
    block: u64,
    mut on_block: impl FnMut(&[Vec<SampleResult>]) -> Result<(), E>,
) -> Result<(), E> {
    for start in (0..samples).step_by(block.max(1) as usize) {
        let ks = start..samples.min(start + block.max(1));
        on_block(&run_block(scenario, specs, ks, seed, lanes)?)?;
    }
    Ok(())
}

/// Samples `ks` of every controller of `specs`, spread over the rayon pool in chunks.
fn run_block(
    scenario: &Scenario,
    specs: &[ControllerSpec],
    ks: std::ops::Range<u64>,
    seed: u64,
    lanes: LaneWidth,
) -> Result<Vec<Vec<SampleResult>>, TuneError> {
    if specs.is_empty() {
        return Ok(Vec::new());
    }
    let (first, samples) = (ks.start, ks.end.saturating_sub(ks.start));
    check_monte_carlo_memory(scenario, samples)?;
    let chunk = chunk_len(samples, scenario.n_steps());
    let chunks: Vec<Vec<Vec<SampleResult>>> = (0..samples.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let ks = first + c * chunk..first + samples.min((c + 1) * chunk);
            let mut evs = Vec::with_capacity(ks.clone().count());
            let mut drawn_values = Vec::with_capacity(evs.capacity());
            for k in ks.clone() {
                let realised = scenario.sample(k, seed)?;
                drawn_values.push(drawn(scenario, &realised));
                evs.push(Evaluator::new(&realised, EvalOptions::default())?);
            }
            let oracles = tautline_control::oracles(&evs);
            specs
                .iter()
                .map(|spec| {
                    let (metrics, _) = metrics_of_samples(&evs, spec, lanes)?;
                    Ok(ks
                        .clone()
                        .zip(metrics)
                        .zip(drawn_values.iter().zip(&oracles))
                        .map(|((index, metrics), (values, oracle))| SampleResult {
                            index,
                            values: values.clone(),
                            metrics,
                            oracle: *oracle,
                        })
                        .collect())
                })
                .collect::<Result<Vec<Vec<SampleResult>>, TuneError>>()
        })
        .collect::<Result<_, TuneError>>()?;
    let mut per_spec: Vec<Vec<SampleResult>> = specs
        .iter()
        .map(|_| Vec::with_capacity(samples as usize))
        .collect();
    for chunk in chunks {
        for (out, rs) in per_spec.iter_mut().zip(chunk) {
            out.extend(rs);
        }
    }
    Ok(per_spec)
}

/// `samples.csv` of `tautline robustness --out`: one row per sample, the drawn values by their
/// paths (the first sample's names), the outcome and metrics, and the oracle's verdict, proof and
/// bounding time (empty where there is none). The same text as [`SamplesCsv`] writes block by
/// block.
pub fn samples_csv(results: &[SampleResult]) -> String {
    let mut csv = SamplesCsv::default();
    let mut text = String::new();
    csv.push(results, &mut text);
    text
}

/// `samples.csv` written as the blocks of a run arrive: the header before the first block's rows,
/// the drawn values' names taken from the first sample.
#[derive(Debug, Clone, Default)]
pub struct SamplesCsv {
    names: Option<Vec<String>>,
}

impl SamplesCsv {
    /// Appends the rows of `results` to `text` (after the header, on the first call).
    pub fn push(&mut self, results: &[SampleResult], text: &mut String) {
        use std::fmt::Write as _;
        let names = self.names.get_or_insert_with(|| {
            let names: Vec<String> = results
                .first()
                .map(|r| r.values.keys().cloned().collect())
                .unwrap_or_default();
            text.push_str("index");
            for n in &names {
                let _ = write!(text, ",{n}");
            }
            text.push_str(
                ",outcome,fitness,t_error_s,peak_tension_n,time_slack_s,time_at_limit_s,\
                 steady_state_max_abs_error_m,settling_time_0p1_s,oracle,oracle_proof,oracle_fail_by_s\n",
            );
            names
        });
        let opt = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
        // The serde name of an enum value (`completed`, `feasible`, `ceiling-hold`).
        let name = |v: serde_json::Result<serde_json::Value>| {
            v.ok()
                .and_then(|v| v.as_str().map(str::to_owned))
                .unwrap_or_default()
        };
        for r in results {
            let m = &r.metrics;
            let _ = write!(text, "{}", r.index);
            for n in names.iter() {
                let _ = write!(text, ",{}", r.values.get(n).copied().unwrap_or(f64::NAN));
            }
            let (verdict, proof, by) = match &r.oracle {
                Some(o) => (
                    name(serde_json::to_value(o.verdict)),
                    name(serde_json::to_value(o.proof)),
                    opt(o.fail_by_s),
                ),
                None => (String::new(), String::new(), String::new()),
            };
            let _ = writeln!(
                text,
                ",{},{},{},{},{},{},{},{},{verdict},{proof},{by}",
                name(serde_json::to_value(m.outcome)),
                m.fitness,
                opt(m.t_error_s),
                m.peak_tension_n,
                m.time_slack_s,
                m.time_at_limit_s,
                opt(m.steady_state_max_abs_error_m),
                opt(m.settling_time_0p1_s)
            );
        }
    }
}

/// The summary of `results` (from [`monte_carlo`] with `seed`); `replay(k)` is the command that
/// replays sample `k`. The same as pushing every result into a [`Tally`] and asking its report.
pub fn summarise(
    results: &[SampleResult],
    seed: u64,
    replay: impl Fn(u64) -> String,
) -> MonteCarloReport {
    let mut tally = Tally::default();
    for r in results {
        tally.push(r);
    }
    tally.report(seed, replay)
}

/// What a Monte Carlo summary and its figures keep of one sample: a few numbers (about 100 bytes)
/// instead of the full record with its drawn values, so a run of a million samples streams its
/// records to `samples.csv` and keeps only these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleOutcome {
    /// The sample index `k`.
    pub index: u64,
    /// The fitness.
    pub fitness: f64,
    /// The peak commanded tension (N).
    pub peak_tension_n: f64,
    /// Time with the cable slack (s).
    pub time_slack_s: f64,
    /// Time at the tension limit (s).
    pub time_at_limit_s: f64,
    /// When the run left the error bound (s); `None` for a completed run.
    pub t_error_s: Option<f64>,
    /// Largest `|e|` over the second half of the horizon (m; `None` for a run that did not
    /// complete).
    pub steady_state_max_abs_error_m: Option<f64>,
    /// Settling time to 0.1 m (s; `None` when the run never settled).
    pub settling_time_0p1_s: Option<f64>,
    /// The drawn input delay (s), when the delay is uncertain.
    pub delay_s: Option<f64>,
    /// The oracle's verdict (`None` for an unlimited cable).
    pub verdict: Option<Verdict>,
}

/// The delay's path in the drawn values.
pub const DELAY_PATH: &str = "plant.delay_s";

impl From<&SampleResult> for SampleOutcome {
    fn from(r: &SampleResult) -> Self {
        let m = &r.metrics;
        Self {
            index: r.index,
            fitness: m.fitness,
            peak_tension_n: m.peak_tension_n,
            time_slack_s: m.time_slack_s,
            time_at_limit_s: m.time_at_limit_s,
            t_error_s: m.t_error_s,
            steady_state_max_abs_error_m: m.steady_state_max_abs_error_m,
            settling_time_0p1_s: m.settling_time_0p1_s,
            delay_s: r.values.get(DELAY_PATH).copied(),
            verdict: r.oracle.map(|o| o.verdict),
        }
    }
}

impl SampleOutcome {
    /// True when the run left the error bound (or diverged).
    pub fn failed(&self) -> bool {
        self.t_error_s.is_some()
    }
}

/// A Monte Carlo summary built as the samples arrive: [`Tally::push`] each result (in index
/// order) and [`Tally::report`] gives what [`summarise`] gives for them all. It keeps a
/// [`SampleOutcome`] a sample (the quantiles are exact, so every value is kept) and the drawn values of
/// the worst sample only.
#[derive(Debug, Clone, Default)]
pub struct Tally {
    outcomes: Vec<SampleOutcome>,
    worst: Option<(u64, f64, BTreeMap<String, f64>)>,
}

impl Tally {
    /// An empty tally with room for `samples` outcomes (no reallocation on the way).
    pub fn with_capacity(samples: usize) -> Self {
        Self {
            outcomes: Vec::with_capacity(samples),
            worst: None,
        }
    }

    /// Adds one sample's result.
    pub fn push(&mut self, r: &SampleResult) {
        self.outcomes.push(SampleOutcome::from(r));
        // The sample of largest fitness, the first of equal ones.
        let replace = match &self.worst {
            // Not `f >= fitness`: a larger fitness, or one of them NaN (as the fold did).
            Some((_, f, _)) => matches!(
                f.partial_cmp(&r.metrics.fitness),
                None | Some(std::cmp::Ordering::Less)
            ),
            None => true,
        };
        if replace {
            self.worst = Some((r.index, r.metrics.fitness, r.values.clone()));
        }
    }

    /// The outcomes pushed so far, in push order.
    pub fn outcomes(&self) -> &[SampleOutcome] {
        &self.outcomes
    }

    /// The summary of the samples pushed (drawn with `seed`); `replay(k)` is the command that
    /// replays sample `k`.
    pub fn report(&self, seed: u64, replay: impl Fn(u64) -> String) -> MonteCarloReport {
        let results = &self.outcomes;
        let n = results.len() as u64;
        let failures = results.iter().filter(|r| r.failed()).count() as u64;
        let of = |f: &dyn Fn(&SampleOutcome) -> f64| {
            nearest_rank_quantiles(&results.iter().map(f).collect::<Vec<_>>())
        };
        let fail_times: Vec<f64> = results.iter().filter_map(|r| r.t_error_s).collect();
        let share = |count: usize| if n == 0 { 0.0 } else { count as f64 / n as f64 };
        MonteCarloReport {
            samples: n,
            seed,
            failure_probability: share(failures as usize),
            failure_ci95: wilson_ci95(failures, n),
            failure_time_s_quantiles: nearest_rank_quantiles(&fail_times),
            fitness_quantiles: of(&|r| r.fitness),
            peak_tension_n_quantiles: of(&|r| r.peak_tension_n),
            time_slack_s_quantiles: of(&|r| r.time_slack_s),
            time_at_limit_s_quantiles: of(&|r| r.time_at_limit_s),
            second_half_max_abs_error_m_quantiles: of(&|r| {
                r.steady_state_max_abs_error_m.unwrap_or(f64::INFINITY)
            }),
            settle_time_s_quantiles: of(&|r| r.settling_time_0p1_s.unwrap_or(f64::INFINITY)),
            worst_sample: self
                .worst
                .as_ref()
                .map(|(index, fitness, values)| WorstSample {
                    index: *index,
                    values: values.clone(),
                    fitness: *fitness,
                    command: replay(*index),
                }),
            settled_share: share(
                results
                    .iter()
                    .filter(|r| r.settling_time_0p1_s.is_some())
                    .count(),
            ),
            completed_second_half_max_abs_error_m_quantiles: nearest_rank_quantiles(
                &results
                    .iter()
                    .filter(|r| !r.failed())
                    .filter_map(|r| r.steady_state_max_abs_error_m)
                    .collect::<Vec<_>>(),
            ),
            oracle: oracle_counts(results.iter().map(|r| (r.verdict, r.failed()))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tautline_control::ControllerKind;

    #[test]
    fn several_controllers_on_one_set_of_samples_equal_their_own_runs() {
        let sc = tautline_model::fixtures::load_scenario("unknown-delay").expect("scenario");
        let specs = [
            ControllerKind::Rc
                .spec(&[18.5, 13.9, 10.4, 1.35, 0.0])
                .expect("rc"),
            ControllerKind::Rtdc
                .spec(&[5.0, 1.0, 1.0, 200.0])
                .expect("rtdc"),
        ];
        let many = monte_carlo_many(&sc, &specs, 6, 617).expect("many");
        assert_eq!(many.len(), 2);
        for (spec, got) in specs.iter().zip(&many) {
            let own = monte_carlo(&sc, spec, 6, 617).expect("own");
            assert_eq!(got.len(), 6);
            for (a, b) in got.iter().zip(&own) {
                assert_eq!((a.index, &a.values), (b.index, &b.values));
                assert_eq!(a.metrics, b.metrics, "sample {}", a.index);
                assert_eq!(a.metrics.fitness.to_bits(), b.metrics.fitness.to_bits());
            }
        }
    }

    /// The exact McNemar p-value against its closed form: b + c = 10 discordant draws split
    /// 1 / 9 give 2 (1 + 10) / 1024; an even split gives 1; none gives 1; symmetric in b, c.
    #[test]
    fn blocks_give_the_whole_run_and_its_summary_and_csv() {
        let sc = tautline_model::fixtures::load_scenario("unknown-delay").expect("scenario");
        let specs = [ControllerKind::Rc
            .spec(&[18.53, 13.89, 10.35, 1.35, 0.0])
            .expect("rc")];
        let whole = monte_carlo(&sc, &specs[0], 21, 617).expect("whole");
        // Blocks of 8: two full ones and a short one, in index order.
        let (mut lens, mut tally, mut csv, mut text) = (
            Vec::new(),
            Tally::default(),
            SamplesCsv::default(),
            String::new(),
        );
        in_blocks(
            &sc,
            &specs,
            21,
            617,
            LaneWidth::Auto,
            8,
            |b: &[Vec<SampleResult>]| {
                lens.push(b[0].len());
                b[0].iter().for_each(|r| tally.push(r));
                csv.push(&b[0], &mut text);
                Ok::<(), TuneError>(())
            },
        )
        .expect("blocks");
        assert_eq!(lens, [8, 8, 5]);
        let streamed: Vec<SampleOutcome> = tally.outcomes().to_vec();
        let expected: Vec<SampleOutcome> = whole.iter().map(SampleOutcome::from).collect();
        assert_eq!(streamed, expected);
        assert_eq!(text, samples_csv(&whole));
        let a = serde_json::to_string(&tally.report(617, |k| k.to_string())).unwrap();
        let b = serde_json::to_string(&summarise(&whole, 617, |k| k.to_string())).unwrap();
        assert_eq!(a, b);
        // A failing consumer stops the run at its first block.
        let mut calls = 0;
        let e = in_blocks(
            &sc,
            &specs,
            21,
            617,
            LaneWidth::Auto,
            8,
            |_: &[Vec<SampleResult>]| {
                calls += 1;
                Err(TuneError::BadSetting {
                    field: "test",
                    value: String::new(),
                    requirement: "stop",
                })
            },
        );
        assert!(e.is_err());
        assert_eq!(calls, 1);
        let over = monte_carlo_blocks(
            &sc,
            &specs,
            MAX_STREAMED_SAMPLES + 1,
            617,
            LaneWidth::Auto,
            |_| Ok::<(), TuneError>(()),
        );
        assert!(matches!(
            over,
            Err(TuneError::BadSetting {
                field: "samples",
                ..
            })
        ));
    }

    #[test]
    fn mcnemar_matches_the_binomial_closed_form() {
        assert!((mcnemar_exact(1, 9) - 22.0 / 1024.0).abs() < 1e-15);
        assert!((mcnemar_exact(9, 1) - 22.0 / 1024.0).abs() < 1e-15);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        assert_eq!(mcnemar_exact(5, 5), 1.0);
        // 0 of 8: 2 / 256.
        assert!((mcnemar_exact(0, 8) - 2.0 / 256.0).abs() < 1e-15);
        // 3 of 20: 2 (C(20,0) + C(20,1) + C(20,2) + C(20,3)) / 2^20 = 2 x 1351 / 1048576.
        assert!((mcnemar_exact(3, 17) - 2702.0 / 1_048_576.0).abs() < 1e-15);
        // Large counts stay finite and in (0, 1]: 4000 vs 4200 (z = 2.2, p about 0.027).
        let p = mcnemar_exact(4000, 4200);
        assert!(p > 0.02 && p < 0.035, "{p}");
    }

    fn result(index: u64, fitness: f64, failed: bool, feasible: bool) -> SampleResult {
        let sc = tautline_model::fixtures::load_scenario("cable-20m").unwrap();
        let ev = Evaluator::new(&sc, EvalOptions::default()).unwrap();
        let spec = ControllerKind::Rc
            .spec(&[18.5, 13.9, 10.4, 1.35, 0.0])
            .unwrap();
        let mut metrics = ev.metrics(&mut ev.workspace(), &spec);
        metrics.fitness = fitness;
        metrics.t_error_s = failed.then_some(1.0);
        SampleResult {
            index,
            values: BTreeMap::new(),
            metrics,
            oracle: Some(OracleOutcome {
                verdict: if feasible {
                    Verdict::Feasible
                } else {
                    Verdict::Infeasible
                },
                proof: tautline_control::Proof::None,
                fail_by_s: None,
            }),
        }
    }

    /// Paired counts on hand-made draws: the discordant pairs on all and on the feasible ones.
    #[test]
    fn paired_counts_the_discordant_draws() {
        // (A fails, B fails, feasible) per draw.
        let draws = [
            (true, true, false),
            (true, false, true),
            (false, true, true),
            (false, true, true),
            (false, false, true),
            (true, true, true),
            (false, true, false),
        ];
        let a: Vec<_> = draws
            .iter()
            .enumerate()
            .map(|(k, &(fa, _, fe))| result(k as u64, if fa { 1190.0 } else { 0.1 }, fa, fe))
            .collect();
        let b: Vec<_> = draws
            .iter()
            .enumerate()
            .map(|(k, &(_, fb, fe))| result(k as u64, if fb { 1190.0 } else { 0.2 }, fb, fe))
            .collect();
        let all = paired(&a, &b, false);
        assert_eq!(
            (all.n, all.only_a_fails, all.only_b_fails, all.both_fail),
            (7, 1, 3, 2)
        );
        assert_eq!(all.p_value, mcnemar_exact(1, 3));
        let fe = paired(&a, &b, true);
        assert_eq!(
            (fe.n, fe.only_a_fails, fe.only_b_fails, fe.both_fail),
            (5, 1, 2, 1)
        );
        assert_eq!(fe.winner_a(0.05), None);
        let t = sign_test(&a, &b, false);
        assert_eq!((t.a_better, t.b_better, t.ties), (4, 1, 2));
        let o = oracle_summary(&a).unwrap();
        assert_eq!((o.feasible, o.infeasible, o.controller_caused), (5, 2, 2));
        assert!((o.p_fail_feasible - 0.4).abs() < 1e-15);
    }

    #[test]
    fn wilson_interval_known_values() {
        // 0 of 10: [0, 0.2775] (Wilson's closed form: z^2 / (n + z^2) at p = 0).
        let [lo, hi] = wilson_ci95(0, 10);
        assert_eq!(lo, 0.0);
        let z2 = Z95 * Z95;
        assert!((hi - z2 / (10.0 + z2)).abs() < 1e-15, "{hi}");
        // Symmetric: k of n against n - k of n.
        let [a, b] = wilson_ci95(3, 20);
        let [c, d] = wilson_ci95(17, 20);
        assert!((a - (1.0 - d)).abs() < 1e-15 && (b - (1.0 - c)).abs() < 1e-15);
        // 50 of 100: 0.5 -+ 0.0962 (to 4 digits).
        let [lo, hi] = wilson_ci95(50, 100);
        assert!(
            (lo - 0.4038).abs() < 1e-4 && (hi - 0.5962).abs() < 1e-4,
            "{lo} {hi}"
        );
        assert_eq!(wilson_ci95(0, 0), [0.0, 1.0]);
        // The ends are exact at p = 0 and p = 1 for every n (the formula alone rounds them).
        for n in [1, 3, 10, 24, 999, 10_000, 12_345] {
            assert_eq!(wilson_ci95(0, n)[0], 0.0, "n = {n}");
            assert_eq!(wilson_ci95(n, n)[1], 1.0, "n = {n}");
            let [lo, hi] = wilson_ci95(n / 3, n);
            assert!(0.0 <= lo && lo <= hi && hi <= 1.0, "n = {n}");
        }
    }

    /// Coverage on a Bernoulli simulation: over many experiments of n trials with a known p, the
    /// interval holds p in close to 95 % of them (Wilson's coverage at n = 100, p = 0.1 is about
    /// 95.4 %; 2000 experiments give a standard error of 0.5 %, so [93 %, 97.5 %] is a wide band).
    #[test]
    fn wilson_interval_covers_the_true_probability() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha20Rng::seed_from_u64(17);
        let (n, p, runs) = (100u64, 0.1, 2000);
        let mut covered = 0;
        for _ in 0..runs {
            let k = (0..n).filter(|_| rng.random::<f64>() < p).count() as u64;
            let [lo, hi] = wilson_ci95(k, n);
            if lo <= p && p <= hi {
                covered += 1;
            }
        }
        let c = covered as f64 / runs as f64;
        assert!((0.93..=0.975).contains(&c), "coverage {c}");
    }

    #[test]
    fn nearest_rank_rule() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        let q = nearest_rank_quantiles(&v).unwrap();
        assert_eq!(
            (q.p50.0, q.p90.0, q.p99.0, q.max.0),
            (50.0, 90.0, 99.0, 100.0)
        );
        let q = nearest_rank_quantiles(&[3.0, f64::INFINITY, 1.0]).unwrap();
        assert_eq!(q.p50.0, 3.0);
        assert_eq!(
            serde_json::to_value(q.max).unwrap(),
            serde_json::Value::Null
        );
        assert!(nearest_rank_quantiles(&[]).is_none());
        assert!(nearest_rank_quantiles(&[1.0, f64::NAN]).is_none());
    }
}
