//! Tuning over a scenario's uncertainty: the fitness of a candidate aggregated over a fixed set of
//! `M` realisations (samples `0..M` of one seed: common random numbers, so every candidate meets
//! the same draws), with a robust stability constraint over the scenario's box of plant delays and
//! frozen couplings (`docs/math.md`, chapter 10).
//!
//! * **Aggregates** ([`Aggregate`]): `mean` (the samples' fitness summed in sample order, over
//!   `M`), `worst` (the largest), `cvar:ALPHA` (the mean of the `ceil(ALPHA M)` largest: the
//!   empirical upper-tail conditional value at risk; `cvar:1` is the mean up to summation order).
//! * **Lanes:** each sample is a realised scenario with its delay on the step grid, so one
//!   [`Evaluator`] per sample simulates the candidates of a bulk call in SIMD lanes, exactly as
//!   the nominal objective does; a candidate x sample pair is one lane.
//! * **Early stopping:** every fitness is `>= 0`, so the aggregate of the samples simulated so far
//!   with the others at 0 ([`Aggregate::bound`]) is a lower bound of the cost; once it is worse
//!   than the optimiser's limit the candidate's remaining samples are skipped, and each sample's
//!   run is capped ([`Aggregate::cap`]) so it stops once its fitness sum alone makes the bound
//!   worse than the limit. For `cvar` the cap uses the `n - 1` largest values so far (the new
//!   value can only enter the tail). Costs within the limit are exact.
//! * **Constraint** ([`RobustConstraint`]): the scenario's stability margin must hold at every
//!   point of a grid over the box (3 delays x 5 couplings, the box's corners among them),
//!   each decided by the argument-principle count in microseconds. It is a sampled necessary
//!   condition of the certificate, cheap enough for every candidate; the winner is then certified
//!   over the whole box by `tautline_stability::certificate::certify` and the verdict reported.
//!   A candidate that breaks it costs `J_max + 1 + excess`, after every run that keeps it, and is
//!   not simulated.

use rayon::prelude::*;
use tautline_control::{ControllerKind, ControllerSpec, EvalOptions, Evaluator, LaneWidth};
use tautline_hho::{Bounds, Objective, Parallelism, better};
use tautline_model::scenario::Scenario;
use tautline_model::scenario::uncertainty::Target;
use tautline_stability::{CertificateBox, LinearLoop, LoopDelays};

use crate::TuneError;
use crate::objective::{
    Excess, StabilityCheck, TuningObjective, excess_of, loop_gains, simulate, violation_cost,
};

/// How the samples' fitness values make one cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Aggregate {
    /// The mean over the `M` samples.
    Mean,
    /// The largest value.
    Worst,
    /// The mean of the `ceil(alpha M)` largest values, `0 < alpha <= 1`.
    Cvar {
        /// The tail fraction.
        alpha: f64,
    },
    /// Failures first, then fitness: `n_fail + sum_{completed} F_k / (2 M S_max)`, `S_max` the
    /// largest fitness a completed run can score ([`FitnessScale`]). The fitness part is below
    /// 1/2, so a candidate that fails fewer samples always wins, and a failed run costs 1 however
    /// late it fails.
    Failures,
}

/// What [`Aggregate::Failures`] needs of the scenario: a run failed when its fitness is at least
/// the failed-run floor `J_max - K_error T_end`, and a completed run scores at most
/// `S_max = K_e e_bound^2 h n (n + 1) / 2` (every node's `|e| <= e_bound`, `t_i = i h`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitnessScale {
    /// The failed-run floor.
    pub failed_from: f64,
    /// `S_max`.
    pub completed_max: f64,
}

impl FitnessScale {
    /// The scale of `scenario`.
    pub fn of(scenario: &Scenario) -> Self {
        let n = scenario.n_steps() as f64;
        let f = &scenario.fitness;
        Self {
            failed_from: scenario.failed_run_floor(),
            completed_max: f.k_e * f.e_bound_m * f.e_bound_m * scenario.time.step_s * n * (n + 1.0)
                / 2.0,
        }
    }

    /// One sample's share of [`Aggregate::Failures`] over `m` samples: 1 for a failed run, its
    /// fitness over `2 m S_max` for a completed one (NaN: `+inf`).
    fn share(self, f: f64, m: usize) -> f64 {
        if f.is_nan() {
            f64::INFINITY
        } else if f >= self.failed_from {
            1.0
        } else {
            f / (2.0 * m as f64 * self.completed_max)
        }
    }
}

/// A tuning objective: the scenario as written, or an aggregate over its uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectiveKind {
    /// The nominal scenario's fitness (the paper's objective).
    Nominal,
    /// An aggregate over samples of the scenario's uncertainty.
    Robust(Aggregate),
}

impl ObjectiveKind {
    /// Parses `nominal`, `mean`, `worst`, `cvar:ALPHA` (`0 < ALPHA <= 1`) or `failures`.
    ///
    /// # Errors
    /// [`TuneError::BadSetting`] naming `objective` and the text.
    pub fn parse(text: &str) -> Result<Self, TuneError> {
        let t = text.trim();
        let bad = |requirement| TuneError::BadSetting {
            field: "objective",
            value: format!("{text:?}"),
            requirement,
        };
        match t {
            "nominal" => Ok(Self::Nominal),
            "mean" => Ok(Self::Robust(Aggregate::Mean)),
            "worst" => Ok(Self::Robust(Aggregate::Worst)),
            "failures" => Ok(Self::Robust(Aggregate::Failures)),
            _ => match t.strip_prefix("cvar:") {
                Some(a) => {
                    let alpha: f64 = a
                        .trim()
                        .parse()
                        .map_err(|_| bad("must be cvar:ALPHA with ALPHA a number in (0, 1]"))?;
                    if alpha > 0.0 && alpha <= 1.0 {
                        Ok(Self::Robust(Aggregate::Cvar { alpha }))
                    } else {
                        Err(bad("must be cvar:ALPHA with 0 < ALPHA <= 1"))
                    }
                }
                None => Err(bad(
                    "must be one of nominal, mean, worst, cvar:ALPHA, failures",
                )),
            },
        }
    }

    /// The name as parsed (`cvar:0.2`).
    pub fn name(self) -> String {
        match self {
            Self::Nominal => "nominal".to_owned(),
            Self::Robust(a) => a.name(),
        }
    }
}

impl Aggregate {
    /// The name (`mean`, `worst`, `cvar:ALPHA`).
    pub fn name(self) -> String {
        match self {
            Aggregate::Mean => "mean".to_owned(),
            Aggregate::Worst => "worst".to_owned(),
            Aggregate::Cvar { alpha } => format!("cvar:{alpha}"),
            Aggregate::Failures => "failures".to_owned(),
        }
    }

    /// The number of largest values averaged over `m` samples (`m` for the mean, 1 for the
    /// worst, `ceil(alpha m)` for CVaR).
    pub fn tail(self, m: usize) -> usize {
        match self {
            Aggregate::Mean | Aggregate::Failures => m,
            Aggregate::Worst => 1,
            Aggregate::Cvar { alpha } => {
                // `alpha m` within 1e-9 of an integer is that integer (0.07 x 100 is
                // 7.000000000000001 in floating point).
                let am = alpha * m as f64;
                let n = if (am - am.round()).abs() <= 1e-9 * am.abs().max(1.0) {
                    am.round()
                } else {
                    am.ceil()
                };
                (n as usize).clamp(1, m.max(1))
            }
        }
    }

    /// The aggregate of `known` (the first samples' fitness values, each `>= 0`) with the other
    /// `m - known.len()` samples at 0: a lower bound of the cost, and the cost itself once
    /// `known.len() == m`. A NaN anywhere gives `+inf`. `scale` is read by
    /// [`Aggregate::Failures`] only.
    pub fn bound(self, known: &[f64], m: usize, scale: FitnessScale) -> f64 {
        if known.iter().any(|f| f.is_nan()) {
            return f64::INFINITY;
        }
        match self {
            // Every share is >= 0, so the missing samples at 0 give a lower bound.
            Aggregate::Failures => known.iter().map(|&f| scale.share(f, m)).sum(),
            Aggregate::Mean => known.iter().sum::<f64>() / m as f64,
            Aggregate::Worst => known.iter().copied().fold(0.0, f64::max),
            Aggregate::Cvar { .. } => {
                let n = self.tail(m);
                let mut v = known.to_vec();
                v.sort_by(|a, b| b.total_cmp(a));
                v.iter().take(n).sum::<f64>() / n as f64
            }
        }
    }

    /// A fitness cap for the next sample: any fitness above it makes [`Aggregate::bound`] worse
    /// than `limit` (so the run may stop there), and every fitness at or below the exact
    /// threshold is below it (the cap sits a few ulps above the threshold, never below). A run's
    /// partial sum is a lower bound of its fitness only below the failed-run floor `failed_from`
    /// (a run can still fail, at a fitness down to it), so a cap at or above it is `+inf`.
    ///
    /// For [`Aggregate::Failures`] the cap is in fitness units: with `r` = `limit` less the
    /// bound so far, a failure (share 1) is within the limit when `r >= 1`, so nothing is
    /// capped; otherwise the run must complete below `r 2 m S_max`, and a run cut above that has
    /// a share above `r` whether it would have completed (its fitness is at least the partial
    /// sum) or failed (share 1).
    pub fn cap(self, known: &[f64], m: usize, limit: f64, scale: FitnessScale) -> f64 {
        let c = self.cap_below(known, m, limit, scale);
        if c >= scale.failed_from {
            f64::INFINITY
        } else {
            c
        }
    }

    fn cap_below(self, known: &[f64], m: usize, limit: f64, scale: FitnessScale) -> f64 {
        if !limit.is_finite() {
            return f64::INFINITY;
        }
        let slack = |a: f64, b: f64| 8.0 * f64::EPSILON * (a.abs() + b.abs()) + f64::MIN_POSITIVE;
        match self {
            Aggregate::Failures => {
                let b = self.bound(known, m, scale);
                let r = limit - b;
                if r >= 1.0 {
                    return f64::INFINITY;
                }
                let unit = 2.0 * m as f64 * scale.completed_max;
                let cap = r * unit;
                let cap = cap + slack(cap, b * unit) + 8.0 * f64::EPSILON * unit;
                if cap >= scale.completed_max {
                    f64::INFINITY
                } else {
                    cap
                }
            }
            Aggregate::Worst => limit,
            Aggregate::Mean => {
                let whole = limit * m as f64;
                let s: f64 = known.iter().sum();
                whole - s + slack(whole, s)
            }
            Aggregate::Cvar { .. } => {
                let n = self.tail(m);
                let mut v = known.to_vec();
                v.sort_by(|a, b| b.total_cmp(a));
                let rest: f64 = v.iter().take(n - 1).sum();
                let whole = limit * n as f64;
                whole - rest + slack(whole, rest)
            }
        }
    }
}

/// The scenario's box of plant delays and frozen couplings: the supports of its uncertain delay
/// and of `g = offset + sum of amplitude sin(..)` (offset and amplitudes at their extreme draws),
/// or the nominal values where they are not uncertain; `margin` as given.
pub fn uncertainty_box(scenario: &Scenario, margin: f64) -> CertificateBox {
    let unc = scenario.uncertainty();
    let support = |t: Target, nominal: f64| {
        unc.and_then(|u| u.quantity(t))
            .map_or((nominal, nominal), |q| q.distribution.support())
    };
    let tau = support(Target::DelayS, scenario.plant.delay_s);
    let off = support(Target::CouplingOffset, scenario.coupling.offset);
    let amp: f64 = scenario
        .coupling
        .sines
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let (lo, hi) = support(Target::CouplingAmplitude { sine: k }, s.amplitude);
            lo.abs().max(hi.abs())
        })
        .sum();
    CertificateBox {
        tau_s: [tau.0, tau.1],
        g: [off.0 - amp, off.1 + amp],
        margin,
    }
}

/// The robust stability constraint: the margin at every point of a grid over the box.
#[derive(Debug, Clone, PartialEq)]
pub struct RobustConstraint {
    /// The margin and the collocation fallback's nodes.
    pub constraint: StabilityCheck,
    /// The box.
    pub region: CertificateBox,
    /// The controller's delay bound (s).
    pub tau_max_s: f64,
    /// The grid's delays (s).
    pub taus: Vec<f64>,
    /// The grid's couplings.
    pub gs: Vec<f64>,
}

impl RobustConstraint {
    /// The constraint `constraint` over `region`: 3 delays `{lo, (lo + hi)/2, hi}` x 5 couplings
    /// evenly spaced over `[lo, hi]` (each reduced to one point on a degenerate side). The
    /// couplings are the denser side: the worst abscissa over a box sits at a delay end but often
    /// at an interior coupling.
    pub fn new(constraint: StabilityCheck, region: CertificateBox, tau_max_s: f64) -> Self {
        let even = |[lo, hi]: [f64; 2], n: usize| -> Vec<f64> {
            if lo == hi {
                return vec![lo];
            }
            (0..n)
                .map(|k| {
                    if k + 1 == n {
                        hi
                    } else {
                        lo + (hi - lo) * k as f64 / (n - 1) as f64
                    }
                })
                .collect()
        };
        let taus = even(region.tau_s, 3);
        let gs = even(region.g, 5);
        Self {
            constraint,
            region,
            tau_max_s,
            taus,
            gs,
        }
    }

    /// What the grid finds for `spec`: [`Excess::Certified`] when every point keeps the margin,
    /// else the largest measured excess (0 when `measure` is false).
    pub(crate) fn excess(&self, spec: &ControllerSpec, measure: bool) -> Excess {
        let gains = loop_gains(spec);
        let mut worst: Option<f64> = None;
        for &tau in &self.taus {
            for &g in &self.gs {
                let lp = LinearLoop::new(
                    gains,
                    LoopDelays {
                        tau_s: tau,
                        tau_max_s: self.tau_max_s,
                    },
                    g,
                )
                .ok();
                // A NaN excess counts as a violation.
                if let Excess::Measured(e) = excess_of(lp.as_ref(), &self.constraint, measure)
                    && (e >= 0.0 || e.is_nan())
                {
                    if !measure {
                        return Excess::Measured(0.0);
                    }
                    let e = if e.is_nan() { f64::INFINITY } else { e };
                    worst = Some(worst.map_or(e, |w: f64| w.max(e)));
                }
            }
        }
        worst.map_or(Excess::Certified, Excess::Measured)
    }
}

/// The `m` realisations `0..m` of `seed` of `scenario`, each with its evaluator.
///
/// # Errors
/// A realisation that fails its check or an evaluator that cannot be built.
pub fn sample_evaluators(
    scenario: &Scenario,
    m: usize,
    seed: u64,
) -> Result<Vec<Evaluator>, TuneError> {
    (0..m as u64)
        .into_par_iter()
        .map(|k| {
            let s = scenario.sample(k, seed)?;
            Ok(Evaluator::new(&s, EvalOptions::default())?)
        })
        .collect()
}

/// Which realisations a robust objective is tuned on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Draws {
    /// Samples `0..M` of the seed, whatever they are.
    #[default]
    All,
    /// The first `M` samples of the seed that the oracle proves survivable by some admissible
    /// input ([`tautline_control::oracle()`]); infeasible and undecided ones are skipped.
    Feasible,
}

impl Draws {
    /// Parses `all` or `feasible` (case-insensitive, blanks ignored).
    ///
    /// # Errors
    /// [`TuneError::BadSetting`] naming `draws` and the text.
    pub fn parse(text: &str) -> Result<Self, TuneError> {
        match text.trim().to_ascii_lowercase().as_str() {
            "all" => Ok(Self::All),
            "feasible" => Ok(Self::Feasible),
            _ => Err(TuneError::BadSetting {
                field: "draws",
                value: format!("{text:?}"),
                requirement: "must be all or feasible",
            }),
        }
    }

    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            Self::All => "all",
            Self::Feasible => "feasible",
        }
    }
}

/// The realisations a robust objective is tuned on, with their sample indices.
#[derive(Debug)]
pub struct DrawSet {
    /// One evaluator per realisation, in index order.
    pub evaluators: Vec<Evaluator>,
    /// Their sample indices.
    pub indices: Vec<u64>,
    /// Sample indices examined (`0..scanned`).
    pub scanned: u64,
}

/// How far [`draw_set`] scans for feasible realisations: `16 M + 1024` indices.
pub fn max_scan(m: usize) -> u64 {
    16 * m as u64 + 1024
}

/// The `m` realisations of `draws` from `scenario`'s seed `seed`: samples `0..m`, or the first `m`
/// the oracle proves feasible (scanned in index order, in parallel chunks, up to [`max_scan`]).
///
/// # Errors
/// A realisation that fails its check, an evaluator that cannot be built, or fewer than `m`
/// feasible realisations within the scan.
pub fn draw_set(
    scenario: &Scenario,
    m: usize,
    seed: u64,
    draws: Draws,
) -> Result<DrawSet, TuneError> {
    // The `m` held, and while scanning for feasible ones at least one more a thread.
    let threads = rayon::current_num_threads().max(1) as u64;
    let in_flight = if draws == Draws::All { 0 } else { threads };
    crate::robust::check_held(
        scenario,
        m as u64 + in_flight,
        || format!("--samples {m}"),
        "use fewer samples or a shorter horizon",
    )?;
    if draws == Draws::All {
        return Ok(DrawSet {
            evaluators: sample_evaluators(scenario, m, seed)?,
            indices: (0..m as u64).collect(),
            scanned: m as u64,
        });
    }
    let limit = max_scan(m);
    // A chunk's evaluators are held beside the `m` found: the chunk fits what the budget leaves.
    let room =
        tautline_control::evaluators_within_budget(scenario.n_steps()).saturating_sub(m as u64);
    let chunk = (m as u64).clamp(64, 1024).min(room.max(1));
    let mut set = DrawSet {
        evaluators: Vec::with_capacity(m),
        indices: Vec::with_capacity(m),
        scanned: 0,
    };
    let mut start = 0u64;
    while set.evaluators.len() < m && start < limit {
        let end = (start + chunk).min(limit);
        let found: Vec<Option<(u64, Evaluator)>> = (start..end)
            .into_par_iter()
            .map(|k| {
                let s = scenario.sample(k, seed)?;
                let ev = Evaluator::new(&s, EvalOptions::default())?;
                let ok = tautline_control::oracle(&ev)
                    .is_some_and(|o| o.verdict == tautline_control::Verdict::Feasible);
                Ok(ok.then_some((k, ev)))
            })
            .collect::<Result<_, TuneError>>()?;
        for (k, ev) in found.into_iter().flatten() {
            if set.evaluators.len() == m {
                break;
            }
            set.scanned = k + 1;
            set.indices.push(k);
            set.evaluators.push(ev);
        }
        if set.evaluators.len() < m {
            set.scanned = end;
        }
        start = end;
    }
    if set.evaluators.len() < m {
        return Err(TuneError::BadSetting {
            field: "samples",
            value: m.to_string(),
            requirement: "must be at most the feasible realisations among the first 16 M + 1024 (the oracle proves too few feasible)",
        });
    }
    Ok(set)
}

/// The robust tuning problem of one controller: the search box of the nominal scenario, the
/// aggregate over the samples' evaluators, the robust constraint. `Sync`; every cost is a pure
/// function of the candidate (and, under a limit, of the limit), whatever `par` or the lanes.
#[derive(Debug)]
pub struct RobustObjective<'a> {
    base: TuningObjective<'a>,
    samples: &'a [Evaluator],
    aggregate: Aggregate,
    constraint: Option<RobustConstraint>,
    j_max: f64,
    /// The failed-run floor `J_max - K_error T_end` (>= 0, checked) and the completed-run bound.
    scale: FitnessScale,
    lanes: LaneWidth,
}

impl<'a> RobustObjective<'a> {
    /// Tuning `kind` over `samples` (realisations of `nominal`'s scenario, at least one) with
    /// `aggregate`; the search box and `J_max` are the nominal scenario's.
    ///
    /// # Errors
    /// No samples, or a setting the nominal objective refuses.
    pub fn new(
        nominal: &'a Evaluator,
        samples: &'a [Evaluator],
        kind: ControllerKind,
        aggregate: Aggregate,
        constraint: Option<RobustConstraint>,
    ) -> Result<Self, TuneError> {
        if samples.is_empty() {
            return Err(TuneError::BadSetting {
                field: "samples",
                value: "0".to_owned(),
                requirement: "must be at least 1 for a robust objective",
            });
        }
        let sc = nominal.scenario();
        let failed_from = sc.failed_run_floor();
        if failed_from < 0.0 || failed_from.is_nan() {
            return Err(TuneError::BadSetting {
                field: "fitness.j_max",
                value: format!(
                    "{} (with fitness.k_error = {} and time.horizon_s = {})",
                    sc.fitness.j_max, sc.fitness.k_error, sc.time.horizon_s
                ),
                requirement: "must be >= k_error x horizon_s for a robust objective (its bounds need every fitness >= 0)",
            });
        }
        let scale = FitnessScale::of(sc);
        if aggregate == Aggregate::Failures
            && (scale.completed_max.is_nan() || scale.completed_max >= failed_from)
        {
            return Err(TuneError::BadSetting {
                field: "fitness.j_max",
                value: format!(
                    "{} (failed-run floor {failed_from}, completed-run bound {})",
                    sc.fitness.j_max, scale.completed_max
                ),
                requirement: "must put the failed-run floor above the completed-run bound for the failures objective (a failure is told from its fitness)",
            });
        }
        Ok(Self {
            base: TuningObjective::new(nominal, kind, 0.0, None)?,
            samples,
            aggregate,
            constraint,
            j_max: sc.fitness.j_max,
            scale,
            lanes: LaneWidth::Auto,
        })
    }

    /// The SIMD width of the simulations (checked here; costs do not depend on it).
    pub fn with_lanes(mut self, lanes: LaneWidth) -> Result<Self, TuneError> {
        lanes.lanes()?;
        self.lanes = lanes;
        self.base = self.base.with_lanes(lanes)?;
        Ok(self)
    }

    /// The aggregate.
    pub fn aggregate(&self) -> Aggregate {
        self.aggregate
    }

    /// The fitness of every sample for candidate `x` (`None` when `x` is outside the controller's
    /// domain), uncapped, in sample order.
    pub fn sample_fitness(&self, x: &[f64]) -> Option<Vec<f64>> {
        let spec = self.base.kind().spec(x).ok()?;
        Some(
            self.samples
                .iter()
                .map(|ev| {
                    simulate(
                        ev,
                        &[spec],
                        &[f64::INFINITY],
                        Parallelism::Sequential,
                        self.lanes,
                    )[0]
                })
                .collect(),
        )
    }

    fn bulk(&self, xs: &[f64], limits: Option<&[f64]>, out: &mut [f64], par: Parallelism) {
        let d = self.dim();
        let m = self.samples.len();
        let limit_of = |k: usize| limits.map_or(f64::INFINITY, |l| l[k]);
        let kind = self.base.kind();
        // Per candidate: `Some(spec)` while it is still simulated, its cost in `out` otherwise.
        let decide = |(k, (x, o)): (usize, (&[f64], &mut f64))| -> Option<ControllerSpec> {
            let Ok(spec) = kind.spec(x) else {
                *o = f64::INFINITY;
                return None;
            };
            let Some(c) = &self.constraint else {
                return Some(spec);
            };
            let limit = limit_of(k);
            // Measure a violation only where its cost could be within the limit.
            let measure = !better(limit, violation_cost(self.j_max, 0.0));
            match c.excess(&spec, measure) {
                Excess::Certified => Some(spec),
                Excess::Measured(e) => {
                    *o = violation_cost(self.j_max, e.max(0.0));
                    None
                }
            }
        };
        let specs: Vec<Option<ControllerSpec>> = match par {
            Parallelism::Rayon => xs
                .par_chunks_exact(d)
                .zip(out.par_iter_mut())
                .enumerate()
                .map(decide)
                .collect(),
            Parallelism::Sequential => xs
                .chunks_exact(d)
                .zip(out.iter_mut())
                .enumerate()
                .map(decide)
                .collect(),
        };
        let mut alive: Vec<usize> = (0..specs.len()).filter(|&k| specs[k].is_some()).collect();
        let mut known: Vec<Vec<f64>> = vec![Vec::new(); specs.len()];
        for ev in self.samples {
            if alive.is_empty() {
                break;
            }
            let batch: Vec<ControllerSpec> = alive.iter().filter_map(|&k| specs[k]).collect();
            let caps: Vec<f64> = alive
                .iter()
                .map(|&k| self.aggregate.cap(&known[k], m, limit_of(k), self.scale))
                .collect();
            let fit = simulate(ev, &batch, &caps, par, self.lanes);
            let mut still = Vec::with_capacity(alive.len());
            for (&k, f) in alive.iter().zip(fit) {
                known[k].push(f);
                let b = self.aggregate.bound(&known[k], m, self.scale);
                if better(limit_of(k), b) {
                    // Worse than the limit whatever the other samples give.
                    out[k] = b;
                } else {
                    still.push(k);
                }
            }
            alive = still;
        }
        for k in alive {
            out[k] = self.aggregate.bound(&known[k], m, self.scale);
        }
    }
}

impl Objective for RobustObjective<'_> {
    fn bounds(&self) -> &Bounds {
        self.base.bounds()
    }

    fn cost(&self, x: &[f64]) -> f64 {
        let mut out = [0.0];
        self.bulk(x, None, &mut out, Parallelism::Sequential);
        out[0]
    }

    /// Every candidate x sample pair in lanes, sample after sample (see the module docs).
    fn cost_bulk(&self, xs: &[f64], out: &mut [f64], par: Parallelism) {
        self.bulk(xs, None, out, par);
    }

    /// `cost_bulk` with early stopping under the limits (module docs); costs within the limits
    /// are exact.
    fn cost_bulk_below(&self, xs: &[f64], limits: &[f64], out: &mut [f64], par: Parallelism) {
        self.bulk(xs, Some(limits), out, par);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn objectives_parse_and_bad_ones_name_the_text() {
        assert_eq!(
            ObjectiveKind::parse("nominal").unwrap(),
            ObjectiveKind::Nominal
        );
        assert_eq!(
            ObjectiveKind::parse("cvar:0.25").unwrap(),
            ObjectiveKind::Robust(Aggregate::Cvar { alpha: 0.25 })
        );
        assert_eq!(
            ObjectiveKind::parse("cvar:0.25").unwrap().name(),
            "cvar:0.25"
        );
        for bad in ["cvar:0", "cvar:1.5", "cvar:x", "median", "cvar:"] {
            let e = ObjectiveKind::parse(bad).unwrap_err().to_string();
            assert!(e.starts_with("objective = \""), "{e}");
            assert!(e.contains(bad), "{e}");
        }
    }

    const SCALE: FitnessScale = FitnessScale {
        failed_from: 1100.0,
        completed_max: 1.25,
    };

    #[test]
    fn aggregates_of_known_values() {
        let f = [3.0, 1.0, 4.0, 1.0, 5.0];
        assert_eq!(Aggregate::Mean.bound(&f, 5, SCALE), 14.0 / 5.0);
        assert_eq!(Aggregate::Worst.bound(&f, 5, SCALE), 5.0);
        // ceil(0.4 * 5) = 2 largest: (5 + 4) / 2.
        assert_eq!(Aggregate::Cvar { alpha: 0.4 }.bound(&f, 5, SCALE), 4.5);
        assert_eq!(Aggregate::Cvar { alpha: 1e-9 }.tail(5), 1);
        assert_eq!(Aggregate::Cvar { alpha: 0.07 }.tail(100), 7);
        assert_eq!(Aggregate::Cvar { alpha: 0.071 }.tail(100), 8);
        // A cap at or above the failed-run floor is dropped.
        assert_eq!(Aggregate::Worst.cap(&[], 4, 50.0, SCALE), 50.0);
        assert_eq!(Aggregate::Worst.cap(&[], 4, 1100.0, SCALE), f64::INFINITY);
        // With samples missing (at 0): lower bounds.
        assert_eq!(Aggregate::Mean.bound(&f[..2], 5, SCALE), 4.0 / 5.0);
        assert_eq!(Aggregate::Cvar { alpha: 0.6 }.bound(&f[..1], 5, SCALE), 1.0);
        assert_eq!(
            Aggregate::Mean.bound(&[1.0, f64::NAN], 5, SCALE),
            f64::INFINITY
        );
    }

    /// The cap's promise, checked on random values: a fitness just above it makes the bound
    /// worse than the limit (the bound is monotone, so every larger one does too, and every
    /// fitness that keeps the bound within the limit is at or below the cap).
    #[test]
    fn caps_separate_the_fitness_that_stays_within_the_limit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for agg in [
            Aggregate::Mean,
            Aggregate::Worst,
            Aggregate::Cvar { alpha: 0.3 },
        ] {
            for _ in 0..2000 {
                let m = rng.random_range(1..12usize);
                let k = rng.random_range(0..m);
                let known: Vec<f64> = (0..k).map(|_| rng.random_range(0.0..50.0)).collect();
                let limit = rng.random_range(0.0..60.0);
                let inf = FitnessScale {
                    failed_from: f64::INFINITY,
                    completed_max: f64::INFINITY,
                };
                if better(limit, agg.bound(&known, m, inf)) {
                    continue;
                }
                let cap = agg.cap(
                    &known,
                    m,
                    limit,
                    FitnessScale {
                        failed_from: f64::INFINITY,
                        completed_max: f64::INFINITY,
                    },
                );
                let with = |f: f64| {
                    let mut v = known.clone();
                    v.push(f);
                    agg.bound(
                        &v,
                        m,
                        FitnessScale {
                            failed_from: f64::INFINITY,
                            completed_max: f64::INFINITY,
                        },
                    )
                };
                let above = f64::from_bits(cap.to_bits() + 1);
                assert!(
                    better(limit, with(above)),
                    "{agg:?} {known:?} {limit} {cap}"
                );
            }
        }
    }

    /// Failures first: one more failed sample always costs more than any fitness of completed
    /// ones, and a failed run's share does not depend on when it failed.
    #[test]
    fn the_failures_aggregate_ranks_failures_first_and_ignores_when() {
        let a = Aggregate::Failures;
        let m = 4;
        // One failure at t = 9 s (fitness 1110) or at t = 1 s (1190): the same cost.
        let late = a.bound(&[0.01, 1110.0, 0.02, 0.0], m, SCALE);
        let early = a.bound(&[0.01, 1190.0, 0.02, 0.0], m, SCALE);
        assert_eq!(late, early);
        // No failure but the worst completed runs possible: still below one failure.
        let bad_completions = a.bound(&[1.25; 4], m, SCALE);
        assert!(
            bad_completions < 1.0 && bad_completions < late,
            "{bad_completions}"
        );
        assert!((late - (1.0 + 0.03 / 10.0)).abs() < 1e-15, "{late}");
        assert_eq!(a.tail(m), m);
        assert_eq!(ObjectiveKind::parse("failures").unwrap().name(), "failures");
    }

    /// The failures aggregate's cap keeps the cap's promise: a completed fitness just above it
    /// makes the bound worse than the limit, and so does a failure whenever the cap is finite.
    #[test]
    fn failures_caps_separate_the_runs_within_the_limit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let a = Aggregate::Failures;
        let mut finite = 0;
        for _ in 0..4000 {
            let m = rng.random_range(1..12usize);
            let k = rng.random_range(0..m);
            let known: Vec<f64> = (0..k)
                .map(|_| {
                    if rng.random_bool(0.2) {
                        rng.random_range(1100.0..1200.0)
                    } else {
                        rng.random_range(0.0..1.25)
                    }
                })
                .collect();
            let limit = a.bound(&known, m, SCALE) + rng.random_range(-0.1..1.2) / (2.0 * m as f64);
            if better(limit, a.bound(&known, m, SCALE)) {
                continue;
            }
            let cap = a.cap(&known, m, limit, SCALE);
            let with = |f: f64| {
                let mut v = known.clone();
                v.push(f);
                a.bound(&v, m, SCALE)
            };
            if cap.is_finite() {
                finite += 1;
                let above = f64::from_bits(cap.to_bits() + 1);
                assert!(better(limit, with(above)), "{known:?} {limit} {cap}");
                assert!(better(limit, with(1100.0)), "{known:?} {limit} {cap}");
                // Every completed fitness within the limit is at or below the cap.
                let r = limit - a.bound(&known, m, SCALE);
                let exact = r * 2.0 * m as f64 * SCALE.completed_max;
                assert!(exact <= cap, "{exact} {cap}");
            } else {
                // Uncapped: a failure is within the limit, or every completed run is.
                assert!(!better(limit, with(1100.0)) || !better(limit, with(1.25)));
            }
        }
        assert!(finite > 1000, "{finite}");
    }

    /// `feasible` draws are the first M realisations the oracle proves feasible, in index order;
    /// `all` draws are `0..M`.
    #[test]
    fn feasible_draws_skip_what_the_oracle_does_not_prove() {
        let sc = tautline_model::fixtures::load_scenario("unknown-delay-linear").unwrap();
        let set = draw_set(&sc, 24, 617, Draws::Feasible).unwrap();
        assert_eq!(set.indices.len(), 24);
        let mut want = Vec::new();
        let mut k = 0u64;
        while want.len() < 24 {
            let ev = Evaluator::new(&sc.sample(k, 617).unwrap(), EvalOptions::default()).unwrap();
            if tautline_control::oracle(&ev).unwrap().verdict == tautline_control::Verdict::Feasible
            {
                want.push(k);
            }
            k += 1;
        }
        assert_eq!(set.indices, want);
        assert_eq!(set.scanned, want[23] + 1);
        assert!(set.scanned > 24, "some draws are skipped: {}", set.scanned);
        let all = draw_set(&sc, 5, 617, Draws::All).unwrap();
        assert_eq!(all.indices, vec![0, 1, 2, 3, 4]);
        assert_eq!(Draws::parse(" Feasible ").unwrap(), Draws::Feasible);
        assert!(
            Draws::parse("most")
                .unwrap_err()
                .to_string()
                .contains("draws")
        );
    }
}
