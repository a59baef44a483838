//! The paper's fitness (Section 4, reading.md s.6) as an [`Objective`] for the hho crate: one
//! closed-loop simulation per candidate, stopped early once `|e|` passes the bound, plus the
//! optional GUUB penalty of Remark 5 and the optional exponential-stability constraint.

use rayon::prelude::*;
use serde::Serialize;
use tautline_control::{BatchQueue, ControllerKind, ControllerSpec, Evaluator, LaneWidth};
use tautline_dynamics::Workspace;
use tautline_hho::{Bounds, Objective, Parallelism, better};
use tautline_model::scenario::Scenario;
use tautline_stability::{
    GainBox, GuubSettings, LinearLoop, LoopDelays, LoopGains, RcGains, RootOptions, RtdcGains,
    ValidGuubSettings, abscissa_by_count, guub, roots_right_of, spectral_abscissa,
};

/// Resolution (1/s) of the constraint violation `abscissa + min_decay_rate` measured by bisection.
pub const CONSTRAINT_TOL: f64 = 1e-6;

use crate::TuneError;

/// The exponential-stability constraint as the objective checks it: the candidate's nominal
/// linearised loop must have spectral abscissa `<= -min_decay_rate_1_s`. Built from the scenario's
/// `tuning.stability_constraint` section (`tautline_model::scenario::StabilityConstraint`) with the
/// collocation nodes of the check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StabilityCheck {
    /// Required decay rate (1/s); 0 asks for plain asymptotic stability.
    pub min_decay_rate_1_s: f64,
    /// Chebyshev collocation nodes used by the tuner's check.
    pub nodes: usize,
}

impl StabilityCheck {
    /// The scenario's constraint (`tuning.stability_constraint`), checked with `nodes`
    /// collocation nodes where the root count is inconclusive; `None` when it is off.
    pub fn of_scenario(scenario: &Scenario, nodes: usize) -> Option<Self> {
        let c = &scenario.tuning.stability_constraint;
        c.enabled.then_some(Self {
            min_decay_rate_1_s: c.min_decay_rate_1_s,
            nodes,
        })
    }
}

/// The parts of one candidate's cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CostParts {
    /// The paper's fitness of the simulation.
    pub fitness: f64,
    /// The unweighted GUUB penalty (RTDC only; 0 for RC).
    pub guub_penalty: f64,
    /// Weight of the GUUB penalty in the cost.
    pub guub_weight: f64,
    /// Spectral abscissa of the nominal loop when the constraint was checked (1/s).
    pub spectral_abscissa: Option<f64>,
    /// True when the stability constraint is on and violated.
    pub constraint_violated: bool,
    /// The cost the optimiser saw.
    pub cost: f64,
}

/// The stability crate's gains of a validated controller: the one mapping from
/// `tautline-control`'s parameters to `tautline-stability`'s (which depends on no other crate),
/// field by field.
pub fn loop_gains(spec: &ControllerSpec) -> LoopGains {
    match spec {
        ControllerSpec::Rtdc(p) => {
            let p = p.params();
            LoopGains::Rtdc(RtdcGains {
                alpha: p.alpha,
                beta: p.beta,
                gamma: p.gamma,
                k: p.k,
            })
        }
        ControllerSpec::Rc(p) => {
            let p = p.params();
            LoopGains::Rc(RcGains {
                kp: p.kp,
                ki: p.ki,
                kd: p.kd,
                k1: p.k1,
                k2: p.k2,
            })
        }
    }
}

/// The nominal linearised loop of a validated controller in a scenario (g at its offset, drag
/// linearised at hover, no saturation).
pub fn linear_loop(scenario: &Scenario, spec: &ControllerSpec) -> Result<LinearLoop, TuneError> {
    Ok(LinearLoop::new(
        loop_gains(spec),
        LoopDelays {
            tau_s: scenario.plant.delay_s,
            tau_max_s: scenario.controller_knowledge.tau_max_s,
        },
        scenario.coupling.offset,
    )?)
}

/// The scenario's RTDC search box as the stability crate's [`GainBox`] (the box the GUUB
/// feasibility search covers).
pub fn rtdc_gain_box(scenario: &Scenario) -> GainBox {
    let b = &scenario.search.rtdc;
    GainBox {
        alpha: (b.alpha[0], b.alpha[1]),
        beta: (b.beta[0], b.beta[1]),
        gamma: (b.gamma[0], b.gamma[1]),
        k: (b.k[0], b.k[1]),
    }
}

/// The GUUB settings of a scenario (Theorem 1's free constants come from the scenario file).
pub fn guub_settings(scenario: &Scenario) -> Result<ValidGuubSettings, TuneError> {
    Ok(GuubSettings {
        mu1: scenario.guub.mu1,
        mu2: scenario.guub.mu2,
        eta: scenario.guub.eta,
        tau_hat_s: scenario.tau_hat_s(),
        t_max_s: scenario.guub.t_max_s,
        g_lo: scenario.g_lo(),
        g_hi: scenario.g_hi(),
        tau_max_s: scenario.controller_knowledge.tau_max_s,
    }
    .check()?)
}

/// The tuning problem of one controller in one scenario. `Sync`; every cost is a pure function of
/// the candidate, so results do not depend on the thread count.
#[derive(Debug)]
pub struct TuningObjective<'a> {
    evaluator: &'a Evaluator,
    kind: ControllerKind,
    bounds: Bounds,
    guub: ValidGuubSettings,
    guub_weight: f64,
    stability: Option<StabilityCheck>,
    /// Fitness at or above which a run failed (`J_max - K_error * T_end`).
    failed_from: f64,
    j_max: f64,
    lanes: LaneWidth,
}

impl<'a> TuningObjective<'a> {
    /// The problem of tuning `kind` on `evaluator`'s scenario within its search box.
    pub fn new(
        evaluator: &'a Evaluator,
        kind: ControllerKind,
        guub_weight: f64,
        stability: Option<StabilityCheck>,
    ) -> Result<Self, TuneError> {
        let sc = evaluator.scenario();
        if !(guub_weight.is_finite() && guub_weight >= 0.0) {
            return Err(TuneError::BadSetting {
                field: "guub_penalty_weight",
                value: guub_weight.to_string(),
                requirement: "must be finite and >= 0",
            });
        }
        if let Some(c) = stability
            && !(c.min_decay_rate_1_s.is_finite() && c.min_decay_rate_1_s >= 0.0)
        {
            return Err(TuneError::BadSetting {
                field: "stability_constraint.min_decay_rate_1_s",
                value: c.min_decay_rate_1_s.to_string(),
                requirement: "must be finite and >= 0",
            });
        }
        let boxes: Vec<[f64; 2]> = match kind {
            ControllerKind::Rtdc => {
                let b = &sc.search.rtdc;
                vec![b.alpha, b.beta, b.gamma, b.k]
            }
            ControllerKind::Rc => {
                let b = &sc.search.rc;
                vec![b.kp, b.ki, b.kd, b.k1, b.k2]
            }
        };
        let bounds = Bounds::new(
            boxes.iter().map(|b| b[0]).collect(),
            boxes.iter().map(|b| b[1]).collect(),
        )?;
        let f = &sc.fitness;
        Ok(Self {
            evaluator,
            kind,
            bounds,
            guub: guub_settings(sc)?,
            guub_weight,
            stability,
            failed_from: sc.failed_run_floor(),
            j_max: f.j_max,
            lanes: LaneWidth::Auto,
        })
    }

    /// The SIMD width of the bulk evaluation (default [`LaneWidth::Auto`]); checked here, so an
    /// unavailable width is an error, not a silent fallback. Costs do not depend on it.
    pub fn with_lanes(mut self, lanes: LaneWidth) -> Result<Self, TuneError> {
        lanes.lanes()?;
        self.lanes = lanes;
        Ok(self)
    }

    /// The SIMD width of the bulk evaluation.
    pub fn lanes(&self) -> LaneWidth {
        self.lanes
    }

    /// The controller being tuned.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// The evaluator.
    pub fn evaluator(&self) -> &Evaluator {
        self.evaluator
    }

    /// Every part of the cost of candidate `x`, using workspace `ws`.
    pub fn parts(&self, ws: &mut Workspace, x: &[f64]) -> CostParts {
        match self.kind.spec(x) {
            Ok(spec) => {
                let fitness = self.evaluator.fitness_of(ws, &spec);
                self.parts_from_fitness(x, fitness, Abscissa::Always)
            }
            Err(_) => self.invalid(),
        }
    }

    /// The cost of a candidate the controller rejects (outside its parameter domain).
    fn invalid(&self) -> CostParts {
        CostParts {
            fitness: f64::INFINITY,
            guub_penalty: 0.0,
            guub_weight: self.guub_weight,
            spectral_abscissa: None,
            constraint_violated: false,
            cost: f64::INFINITY,
        }
    }

    /// Every part of the cost of a valid candidate `x` whose simulated fitness is `fitness`.
    /// `abscissa` says when the spectral abscissa is reported ([`Abscissa::Always`]: even where
    /// the cheap count already certified the constraint; the cost is the same either way).
    pub fn parts_from_fitness(&self, x: &[f64], fitness: f64, abscissa: Abscissa) -> CostParts {
        self.parts_with(x, fitness, abscissa, Precomputed::default(), f64::INFINITY)
    }

    /// The GUUB penalty of `x` and the term it adds to the cost.
    fn guub_part(&self, x: &[f64]) -> GuubPart {
        let penalty = match self.kind.spec(x).as_ref().map(loop_gains) {
            Ok(LoopGains::Rtdc(g)) => {
                guub::evaluate(&g, &self.guub).map_or(f64::MAX, |r| r.penalty)
            }
            Ok(LoopGains::Rc(_)) => 0.0,
            // Not reached: only valid candidates are costed this way.
            Err(_) => f64::MAX,
        };
        let added = (self.guub_weight > 0.0).then_some(self.guub_weight * penalty);
        GuubPart { penalty, added }
    }

    /// The constraint's excess `abscissa + min_decay_rate` of `x`: [`Excess::Certified`] when the
    /// count certified it (no root right of the line), else the measured excess (violated when
    /// `>= 0`; infinite when nothing could be measured). Without `measure`, a violation the
    /// count sees is reported as excess 0 (a lower bound) instead of being measured by
    /// bisection: enough when the violation cost is worse than the limit whatever the excess.
    fn constraint_excess(&self, c: &StabilityCheck, x: &[f64], measure: bool) -> Excess {
        let lp = self
            .kind
            .spec(x)
            .ok()
            .and_then(|spec| linear_loop(self.evaluator.scenario(), &spec).ok());
        excess_of(lp.as_ref(), c, measure)
    }

    /// The cost of a violated constraint with excess `excess >= 0`: after every feasible
    /// candidate and every failed run; less violation is better, so the search can climb back
    /// into the feasible set.
    fn violation_cost(&self, excess: f64) -> f64 {
        violation_cost(self.j_max, excess)
    }

    /// `parts_from_fitness` with what planning already computed (`pre`: the GUUB part and the
    /// constraint's excess), so that neither is computed twice. Under a finite `limit` the cost
    /// only has to be exact when it is within the limit: a violation whose cost is worse than
    /// the limit for any excess is not measured (the cost is then `violation_cost(0)`, and the
    /// other parts are not meaningful).
    fn parts_with(
        &self,
        x: &[f64],
        fitness: f64,
        abscissa: Abscissa,
        pre: Precomputed,
        limit: f64,
    ) -> CostParts {
        let GuubPart {
            penalty: guub_penalty,
            added,
        } = pre.guub.unwrap_or_else(|| self.guub_part(x));
        let with_abscissa = abscissa == Abscissa::Always;
        let mut cost = fitness;
        if let Some(a) = added {
            cost += a;
        }
        let mut spectral = None;
        let mut violated = false;
        // A failed run is already ranked below every bounded one: no need to analyse it.
        if let (Some(c), true) = (self.stability, fitness < self.failed_from) {
            let measure = !better(limit, self.violation_cost(0.0));
            let excess = pre
                .excess
                .unwrap_or_else(|| self.constraint_excess(&c, x, measure));
            if with_abscissa {
                spectral = self
                    .kind
                    .spec(x)
                    .ok()
                    .and_then(|spec| linear_loop(self.evaluator.scenario(), &spec).ok())
                    .and_then(|lp| spectral_abscissa(&lp, &root_options(&c)).ok());
            }
            if let Excess::Measured(excess) = excess
                && excess >= 0.0
            {
                violated = true;
                if !with_abscissa {
                    spectral = Some(excess - c.min_decay_rate_1_s);
                }
                cost = self.violation_cost(excess);
            }
        }
        CostParts {
            fitness,
            guub_penalty,
            guub_weight: self.guub_weight,
            spectral_abscissa: spectral,
            constraint_violated: violated,
            cost,
        }
    }

    /// How candidate `x` (valid) is evaluated under the cost limit `limit` (see
    /// [`Objective::cost_bulk_below`]). The cost of a run is `F (+ w P_guub)` with `F` its
    /// fitness, or the violation cost when the run completes and breaks the constraint; the
    /// fitness of a failed run is at least `failed_from`. So:
    /// - when `failed_from (+ w P_guub)` is within the limit, a failed run could be too: the run
    ///   goes to its end (or failure) and the constraint is analysed afterwards, only for a
    ///   bounded run, exactly as in [`TuningObjective::parts_from_fitness`];
    /// - otherwise the constraint is analysed first (microseconds, against a simulation's tens
    ///   of microseconds): a candidate that breaks it costs at least
    ///   `min(violation cost, failed_from (+ w P_guub))` whatever its run does, which is then
    ///   worse than the limit, so it is not simulated at all;
    /// - a candidate that keeps it costs `F (+ w P_guub)`, increasing in `F`, and its run stops
    ///   once the fitness sum passes the largest `cap` with `cap (+ w P_guub) <= limit`
    ///   ([`sum_cap`]).
    fn plan(&self, x: &[f64], limit: f64) -> Plan {
        if !limit.is_finite() {
            return Plan::Simulate {
                cap: f64::INFINITY,
                pre: Precomputed::default(),
            };
        }
        let guub = self.guub_part(x);
        let added = guub.added;
        let with_guub = |f: f64| added.map_or(f, |a| f + a);
        if !better(limit, with_guub(self.failed_from)) {
            // A failed run can be within the limit: the run has to be simulated to the end or
            // to its failure, and the constraint is only analysed for a bounded run, as in
            // `parts_from_fitness`.
            return Plan::Simulate {
                cap: f64::INFINITY,
                pre: Precomputed {
                    guub: Some(guub),
                    excess: None,
                },
            };
        }
        // Measure a violation only if its cost could be within the limit (only possible when a
        // large GUUB term puts a failed run's cost above `J_max + 1`).
        let measure = !better(limit, self.violation_cost(0.0));
        let pre = Precomputed {
            guub: Some(guub),
            excess: self
                .stability
                .map(|c| self.constraint_excess(&c, x, measure)),
        };
        if let Some(Excess::Measured(excess)) = pre.excess
            && excess >= 0.0
        {
            let floor = self.violation_cost(excess).min(with_guub(self.failed_from));
            if better(limit, floor) {
                return Plan::Known(floor);
            }
            return Plan::Simulate {
                cap: f64::INFINITY,
                pre,
            };
        }
        let cap = match added {
            None => limit,
            Some(a) => sum_cap(limit, a),
        };
        Plan::Simulate { cap, pre }
    }

    /// The bulk evaluation behind `cost_bulk` (no limits) and `cost_bulk_below`.
    fn bulk(&self, xs: &[f64], limits: Option<&[f64]>, out: &mut [f64], par: Parallelism) {
        let d = self.dim();
        let specs: Vec<Option<ControllerSpec>> =
            xs.chunks_exact(d).map(|x| self.kind.spec(x).ok()).collect();
        let plan_of = |(k, (x, s)): (usize, (&[f64], &Option<ControllerSpec>))| match s {
            None => Plan::Known(self.invalid().cost),
            Some(_) => self.plan(x, limits.map_or(f64::INFINITY, |l| l[k])),
        };
        let plans: Vec<Plan> = match (par, limits.is_some() && self.stability.is_some()) {
            // Planning measures the constraint: spread it over the pool.
            (Parallelism::Rayon, true) => xs
                .par_chunks_exact(d)
                .zip(specs.par_iter())
                .enumerate()
                .map(plan_of)
                .collect(),
            _ => xs
                .chunks_exact(d)
                .zip(specs.iter())
                .enumerate()
                .map(plan_of)
                .collect(),
        };
        // The candidates to simulate, with their caps.
        let mut sim: Vec<(ControllerSpec, f64)> = Vec::with_capacity(specs.len());
        for (s, p) in specs.iter().zip(&plans) {
            if let (Some(spec), Plan::Simulate { cap, .. }) = (s, p) {
                sim.push((*spec, *cap));
            }
        }
        let (valid, caps): (Vec<ControllerSpec>, Vec<f64>) = sim.into_iter().unzip();
        let fit = simulate(self.evaluator, &valid, &caps, par, self.lanes);
        // Where each simulated fitness goes.
        let mut slot = vec![usize::MAX; specs.len()];
        let mut next = 0;
        for (k, p) in plans.iter().enumerate() {
            if matches!(p, Plan::Simulate { .. }) {
                slot[k] = next;
                next += 1;
            }
        }
        let finish = |(k, (x, o)): (usize, (&[f64], &mut f64))| {
            *o = match plans[k] {
                Plan::Known(c) => c,
                Plan::Simulate { pre, .. } => {
                    let limit = limits.map_or(f64::INFINITY, |l| l[k]);
                    self.parts_with(x, fit[slot[k]], Abscissa::IfViolated, pre, limit)
                        .cost
                }
            };
        };
        match par {
            Parallelism::Sequential => xs
                .chunks_exact(d)
                .zip(out.iter_mut())
                .enumerate()
                .for_each(finish),
            Parallelism::Rayon => xs
                .par_chunks_exact(d)
                .zip(out.par_iter_mut())
                .enumerate()
                .for_each(finish),
        }
    }
}

/// What the constraint's count (and, when `measure`, its bisection) finds for the linear loop
/// `lp` (`None`: the candidate has no valid linear loop, which violates by an infinite excess).
pub(crate) fn excess_of(lp: Option<&LinearLoop>, c: &StabilityCheck, measure: bool) -> Excess {
    let abscissa = || lp.and_then(|lp| spectral_abscissa(lp, &root_options(c)).ok());
    // The argument-principle count decides the constraint in microseconds, and bisection on it
    // measures the violation (to CONSTRAINT_TOL); the collocation roots are the fallback where a
    // count is inconclusive.
    let sigma = -c.min_decay_rate_1_s;
    // A line through a root of the delay-free part (sigma = 0: the double root at s = 0) is
    // inconclusive; no root right of a line a hair to its left certifies it too.
    let count = lp.and_then(|lp| {
        roots_right_of(lp, sigma).or_else(|| roots_right_of(lp, sigma - 1e-9 * (1.0 + sigma.abs())))
    });
    match (count, lp) {
        (Some(0), _) => Excess::Certified,
        (Some(_), Some(_)) if !measure => Excess::Measured(0.0),
        // The count saw a root right of the line: violated, by the measured amount.
        (Some(_), Some(lp)) => Excess::Measured(
            abscissa_by_count(lp, sigma, CONSTRAINT_TOL)
                .map(|a| (a - sigma).max(0.0))
                // A counted root violates whatever the collocation says (as with
                // `measure = false`).
                .or_else(|| abscissa().map(|a| (a - sigma).max(0.0)))
                .unwrap_or(f64::INFINITY),
        ),
        _ => Excess::Measured(abscissa().map_or(f64::INFINITY, |a| a - sigma)),
    }
}

/// The cost of a violated constraint with excess `excess >= 0` in a scenario whose fitness is
/// at most `j_max`: after every feasible candidate and every failed run; less violation is
/// better, so the search can climb back into the feasible set.
pub(crate) fn violation_cost(j_max: f64, excess: f64) -> f64 {
    j_max + 1.0 + excess.min(1e6)
}

/// The candidates one worker of a shared batch keeps in flight: the widest lane group (two
/// 4-lane AVX2 vectors, one 8-lane AVX-512 vector).
const CANDIDATES_PER_WORKER: usize = 8;

/// The capped fitness of every candidate of `valid` on `evaluator` (see
/// [`Evaluator::fitness_capped_of`]): in SIMD lanes, one [`BatchQueue`] drained by every thread
/// of the rayon pool when `par` is `Rayon` and the batch is worth sharing, on this thread
/// otherwise; the scalar driver for any candidate a batch did not finish. The values do not
/// depend on `par` or `lanes`.
pub(crate) fn simulate(
    evaluator: &Evaluator,
    valid: &[ControllerSpec],
    caps: &[f64],
    par: Parallelism,
    lanes: LaneWidth,
) -> Vec<f64> {
    let mut fit = vec![f64::NAN; valid.len()];
    let mut done = vec![false; valid.len()];
    // A batch too small to share (an in-place HHO dive is one candidate) stays on this thread.
    let shared = par == Parallelism::Rayon && valid.len() > 8;
    match shared {
        _ if valid.is_empty() => {}
        false => {
            let mut ws = evaluator.workspace();
            if evaluator
                .fitness_batch_capped(&mut ws, valid, caps, &mut fit, lanes)
                .is_ok()
            {
                done.fill(true);
            }
        }
        true => {
            // One queue for the whole batch, drained by as many workers as the pool has
            // threads, but no more than the batch fills (a worker keeps up to
            // `CANDIDATES_PER_WORKER` candidates in flight): a worker whose lanes run short takes
            // the next candidate, so the batch ends within about one simulation of its last
            // candidate, and a pool far larger than the batch (`--threads 1024`) does not set up
            // a workspace on every thread for every batch.
            let queue = BatchQueue::new(valid);
            let workers = rayon::current_num_threads()
                .min(valid.len().div_ceil(CANDIDATES_PER_WORKER))
                .max(1);
            let parts: Vec<Vec<(usize, f64)>> = (0..workers)
                .into_par_iter()
                .map(|_| {
                    let mut ws = evaluator.workspace();
                    let mut mine = Vec::new();
                    // An error comes before any claim (an unavailable width, checked by
                    // `with_lanes` already): the candidates are then left to the fallback.
                    let _ = evaluator
                        .fitness_batch_shared(&mut ws, valid, caps, &queue, lanes, &mut mine);
                    mine
                })
                .collect();
            for (j, f) in parts.into_iter().flatten() {
                fit[j] = f;
                done[j] = true;
            }
        }
    }
    // The scalar driver gives the same values, should a batch have failed.
    if done.iter().any(|d| !d) {
        let mut ws = evaluator.workspace();
        for (k, d) in done.iter().enumerate() {
            if !d {
                fit[k] = evaluator.fitness_capped_of(&mut ws, &valid[k], caps[k]);
            }
        }
    }
    fit
}

/// How one candidate of a bulk call is evaluated.
#[derive(Debug, Clone, Copy)]
enum Plan {
    /// Its cost (or, under a limit, a value worse than the limit) is known without simulating.
    Known(f64),
    /// Simulate with this fitness cap; `pre` holds what planning already computed.
    Simulate { cap: f64, pre: Precomputed },
}

/// When [`TuningObjective::parts_from_fitness`] reports the spectral abscissa.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Abscissa {
    /// Always (computed by collocation even where the count certified the constraint).
    Always,
    /// Only where the constraint is violated (its measured value); the optimiser's path.
    IfViolated,
}

/// The GUUB part of a cost: the penalty and the term it adds (`None` when its weight is 0).
#[derive(Debug, Clone, Copy)]
struct GuubPart {
    penalty: f64,
    added: Option<f64>,
}

/// What the stability constraint's count and measurement found for a candidate.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Excess {
    /// No root right of the line `Re s = -min_decay_rate`: the constraint holds.
    Certified,
    /// The excess `abscissa + min_decay_rate` (violated when `>= 0`; a lower bound 0 where a
    /// violation was not measured).
    Measured(f64),
}

/// The parts of a cost that planning computed before the simulation (`None`: not yet).
#[derive(Debug, Clone, Copy, Default)]
struct Precomputed {
    guub: Option<GuubPart>,
    excess: Option<Excess>,
}

/// The collocation settings of the constraint's fallback: only the rightmost root matters, so
/// one candidate set is refined, not twelve roots.
fn root_options(c: &StabilityCheck) -> RootOptions {
    RootOptions {
        nodes: c.nodes,
        max_roots: 1,
        ..RootOptions::default()
    }
}

/// The largest fitness `c` with `c + added <= limit` in floating point (`limit`, `added`
/// finite): a sum `P > c` then gives a cost `P + added > limit`, because rounding is monotone.
/// Found by bisection over the ordered bit patterns of a bracket around `limit - added`; infinite
/// (no cap: always safe) when the bracket does not hold.
pub fn sum_cap(limit: f64, added: f64) -> f64 {
    let c0 = limit - added;
    if !c0.is_finite() || !added.is_finite() || !limit.is_finite() {
        return f64::INFINITY;
    }
    let within = |c: f64| c + added <= limit;
    // `c + added` differs from `limit` by a few ulps of the larger magnitude around `c0`.
    let span = 8.0
        * f64::EPSILON
        * limit
            .abs()
            .max(added.abs())
            .max(c0.abs())
            .max(f64::MIN_POSITIVE);
    let (lo, hi) = (c0 - span, c0 + span);
    if !within(lo) || within(hi) {
        return f64::INFINITY;
    }
    // A total order on the finite floats as integers.
    let key = |x: f64| {
        let b = x.to_bits() as i64;
        if b < 0 { i64::MIN - b } else { b }
    };
    let unkey = |k: i64| {
        f64::from_bits(if k < 0 {
            (i64::MIN - k) as u64
        } else {
            k as u64
        })
    };
    let (mut a, mut b) = (key(lo), key(hi));
    // Invariant: within(unkey(a)), !within(unkey(b)).
    while b - a > 1 {
        let m = a + (b - a) / 2;
        if within(unkey(m)) {
            a = m;
        } else {
            b = m;
        }
    }
    unkey(a)
}

impl Objective for TuningObjective<'_> {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// One candidate through the scalar driver; the same cost as `parts` (which also reports the
    /// collocation abscissa) and as `cost_bulk`.
    fn cost(&self, x: &[f64]) -> f64 {
        match self.kind.spec(x) {
            Ok(spec) => {
                let mut ws = self.evaluator.workspace();
                let fitness = self.evaluator.fitness_of(&mut ws, &spec);
                self.parts_from_fitness(x, fitness, Abscissa::IfViolated)
                    .cost
            }
            Err(_) => self.invalid().cost,
        }
    }

    /// Simulates the candidates in SIMD lanes (one [`BatchQueue`] drained by every thread of the
    /// rayon pool when `par` is `Rayon`, [`Evaluator::fitness_batch_capped`] on this thread
    /// otherwise), then adds the GUUB penalty and the stability constraint per candidate. Equal to
    /// `cost` candidate for candidate.
    fn cost_bulk(&self, xs: &[f64], out: &mut [f64], par: Parallelism) {
        self.bulk(xs, None, out, par);
    }

    /// `cost_bulk` where only costs up to `limits` are needed exactly: a simulation stops once
    /// its fitness sum shows the cost is worse than the limit, and a candidate that breaks the
    /// stability constraint is not simulated when its cost is worse than the limit whatever the
    /// run does (see `plan`). Costs within the limits equal `cost`; the others are values worse
    /// than the limits, as the contract asks.
    fn cost_bulk_below(&self, xs: &[f64], limits: &[f64], out: &mut [f64], par: Parallelism) {
        self.bulk(xs, Some(limits), out, par);
    }
}
