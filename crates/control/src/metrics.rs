//! Per-run measurements as allocation-free observers: [`FitnessOnly`] (the optimiser's cost) and
//! [`MetricsObserver`] (everything the CLI reports), both stopping the run at the first
//! `|e| > e_bound` exactly as the paper's fitness does.

use serde::Serialize;
use tautline_dynamics::lane::Scalar;
use tautline_dynamics::{Flow, Observer, Outcome, StepView};

use crate::law;

/// The constants of the Section 4 fitness (reading.md s.6):
///
/// ```text
/// fitness = J_max - K_error t_error     if |e(t)| > e_bound at some t (the run stops at t_error)
///         = sum_{i=1}^{n} K_e t_i e_i^2 otherwise
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FitnessConstants {
    /// `K_e`.
    pub k_e: f64,
    /// `J_max`.
    pub j_max: f64,
    /// `K_error` (1/s).
    pub k_error: f64,
    /// `e_bound` (m).
    pub e_bound_m: f64,
}

impl FitnessConstants {
    /// The score of a run that failed (error bound exceeded, or numerically diverged) at `t_s`.
    #[inline]
    pub fn failed(&self, t_s: f64) -> f64 {
        self.j_max - self.k_error * t_s
    }

    /// True when the error at a node fails the run (`|e| > e_bound`, or `e` not finite).
    #[inline(always)]
    fn fails(&self, e: f64) -> bool {
        e.is_nan() || e.abs() > self.e_bound_m
    }
}

/// The fitness sum alone: the cheapest observer, for the optimiser.
#[derive(Debug, Clone, Copy)]
pub struct FitnessOnly {
    c: FitnessConstants,
    setpoint_m: f64,
    sum: f64,
    failed_at_s: Option<f64>,
    cap: f64,
    capped: bool,
}

impl FitnessOnly {
    /// A fresh accumulator.
    pub fn new(c: FitnessConstants, setpoint_m: f64) -> Self {
        Self {
            c,
            setpoint_m,
            sum: 0.0,
            failed_at_s: None,
            cap: f64::INFINITY,
            capped: false,
        }
    }

    /// Stops the run at the first node where the fitness sum exceeds `cap`, and makes that
    /// partial sum `P > cap` the result of [`FitnessOnly::fitness`]. The sum only grows (its
    /// terms `K_e t e^2` are `>= 0`), so had the run gone on its fitness would have been at least
    /// `min(P, J_max - K_error T_end)`: the sum of a completed run, or the score of a later
    /// failure. A NaN or `+inf` cap never stops the run (`-inf` stops it at the first node).
    pub fn with_cap(mut self, cap: f64) -> Self {
        self.cap = if cap.is_nan() { f64::INFINITY } else { cap };
        self
    }

    /// True when the run was stopped by the cap.
    pub fn capped(&self) -> bool {
        self.capped
    }

    /// The fitness of the finished run with driver outcome `outcome` (the partial sum when the
    /// cap stopped it). Never NaN.
    pub fn fitness(&self, outcome: Outcome) -> f64 {
        if self.capped {
            return self.sum;
        }
        match (self.failed_at_s, outcome) {
            (Some(t), _) => self.c.failed(t),
            (None, Outcome::Diverged { t_s, .. }) | (None, Outcome::Stopped { t_s }) => {
                self.c.failed(t_s)
            }
            (None, Outcome::Completed) => self.sum,
        }
    }
}

impl<const NP: usize, const NC: usize> Observer<NP, NC> for FitnessOnly {
    #[inline(always)]
    fn observe(&mut self, v: &StepView<'_, NP, NC>) -> Flow {
        let e = self.setpoint_m - v.y[0];
        if self.c.fails(e) {
            self.failed_at_s = Some(v.t);
            return Flow::Stop;
        }
        if v.n > 0 {
            self.sum = law::fitness_add(Scalar, self.sum, self.c.k_e, v.t, e);
            if self.sum > self.cap {
                self.capped = true;
                return Flow::Stop;
            }
        }
        Flow::Continue
    }
}

/// How a run ended, as reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RunEnd {
    /// The whole horizon was simulated with `|e| <= e_bound`.
    Completed,
    /// `|e|` exceeded `e_bound` (the paper's failed run); the run stopped there.
    ErrorBound,
    /// A state became non-finite or exceeded the driver's divergence bound.
    Diverged,
}

/// Settings of [`MetricsObserver`] besides the fitness constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsSetup {
    /// Fitness constants.
    pub fitness: FitnessConstants,
    /// Setpoint `x_d` (m).
    pub setpoint_m: f64,
    /// Step `h` (s).
    pub step_s: f64,
    /// Horizon (s).
    pub horizon_s: f64,
    /// UAV mass (kg): tension `T = -m u`.
    pub mass_kg: f64,
    /// Minimum tension (N): at or below it the cable is slack.
    pub tension_min_n: f64,
    /// Working maximum tension (N).
    pub tension_max_n: f64,
}

/// The settling bands (m): 0.1 m and 0.01 m (Section 4's claims about RTDC) and 0.5 m (its
/// claims about RC's fluctuation and when RC starts to converge).
pub const SETTLING_BANDS_M: [f64; 3] = [0.1, 0.01, 0.5];

/// The least part of the simulated span a settled run must stay in its band: a run settles at
/// `t_s` (it enters the band at `t_s` and stays inside until the end) only when at least this
/// fraction of the span is left, `t_end - t_s >= SETTLING_MIN_DWELL_FRACTION * t_end`; otherwise it is
/// "not settled". With the paper's 10 s horizon: settled by 9 s, with 1 s in the band to show it.
pub const SETTLING_MIN_DWELL_FRACTION: f64 = 0.1;

#[derive(Debug, Clone, Copy, Default)]
struct Band {
    /// Last node with `|e| > band`.
    last_violation: Option<usize>,
    /// Largest `|e|` since that node.
    max_since: f64,
}

/// Accumulates every metric of a run; allocation-free. Read the result with
/// [`MetricsObserver::finish`].
#[derive(Debug, Clone)]
pub struct MetricsObserver {
    s: MetricsSetup,
    fit: FitnessOnly,
    last_n: usize,
    prev_te2: f64,
    prev_ae: f64,
    itse: f64,
    iae: f64,
    max_ae: f64,
    final_e: f64,
    bands: [Band; 3],
    half_max: Option<f64>,
    t_peak: f64,
    t_min: f64,
    t_sum: f64,
    nodes: usize,
    slack: usize,
    at_limit: usize,
}

/// Everything measured in one run. Field names are the CLI's `--json` contract.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// How the run ended.
    pub outcome: RunEnd,
    /// The paper's fitness (reading.md s.6). Never NaN.
    pub fitness: f64,
    /// Its sum part `sum K_e t_i e_i^2` over the nodes simulated.
    pub fitness_sum: f64,
    /// `t_error` (s) when the run failed (error bound or divergence), else null.
    pub t_error_s: Option<f64>,
    /// `int t e^2 dt` (m^2 s^2), trapezoid rule over the simulated part.
    pub itse: f64,
    /// `int |e| dt` (m s), trapezoid rule over the simulated part.
    pub iae: f64,
    /// Time (s) at which `|e|` enters the 0.1 m band for good: the first node after the last one
    /// with `|e| > 0.1 m` (0 if never outside). Null ("not settled") if the run did not complete,
    /// or if less than [`SETTLING_MIN_DWELL_FRACTION`] of the simulated span is left after it.
    pub settling_time_0p1_s: Option<f64>,
    /// The same for 0.01 m.
    pub settling_time_0p01_s: Option<f64>,
    /// The same for 0.5 m.
    pub settling_time_0p5_s: Option<f64>,
    /// Largest `|e|` (m) after the 0.1 m settling time (the residual oscillation); null if not
    /// settled.
    pub max_abs_error_after_settling_0p1_m: Option<f64>,
    /// Largest `|e|` (m) after the 0.01 m settling time.
    pub max_abs_error_after_settling_0p01_m: Option<f64>,
    /// Largest `|e|` (m) over the second half of the horizon; null if the run did not complete.
    pub steady_state_max_abs_error_m: Option<f64>,
    /// Largest `|e|` (m) over the simulated part (from `t = 0`), including the node where the
    /// error bound failed the run.
    pub max_abs_error_m: f64,
    /// `|e|` (m) at the last simulated node (for a run failed by the error bound, the node that
    /// failed it).
    pub final_abs_error_m: f64,
    /// Largest commanded tension `T = -m u(t)` (N).
    pub peak_tension_n: f64,
    /// Smallest commanded tension (N); below 0 only with an unlimited cable (a push).
    pub min_tension_n: f64,
    /// Mean commanded tension (N) over the nodes after `t = 0`.
    pub mean_tension_n: f64,
    /// Time (s) with the commanded tension at or below the minimum (the cable slack; with an
    /// unlimited cable: the time the loop asks the cable to push).
    pub time_slack_s: f64,
    /// Time (s) with the commanded tension at or above the working maximum.
    pub time_at_limit_s: f64,
    /// Time (s) at which the run stopped early (error bound or divergence); null when completed.
    pub diverged_at_s: Option<f64>,
    /// Steps simulated.
    pub steps: usize,
}

/// A [`MetricsObserver`]'s accumulators, as the lane kernel carries them per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ObserverParts {
    pub(crate) sum: f64,
    pub(crate) last_n: usize,
    pub(crate) prev_te2: f64,
    pub(crate) prev_ae: f64,
    pub(crate) itse: f64,
    pub(crate) iae: f64,
    pub(crate) max_ae: f64,
    pub(crate) final_e: f64,
    pub(crate) last_violation: [Option<usize>; 3],
    pub(crate) max_since: [f64; 3],
    pub(crate) half_max: Option<f64>,
    pub(crate) t_peak: f64,
    pub(crate) t_min: f64,
    pub(crate) t_sum: f64,
    pub(crate) nodes: usize,
    pub(crate) slack: usize,
    pub(crate) at_limit: usize,
}

impl MetricsObserver {
    /// The observer holding `p` (a run's accumulators, no failure recorded yet).
    pub(crate) fn from_parts(s: MetricsSetup, p: ObserverParts) -> Self {
        let mut o = Self::new(s);
        o.fit.sum = p.sum;
        o.last_n = p.last_n;
        o.prev_te2 = p.prev_te2;
        o.prev_ae = p.prev_ae;
        o.itse = p.itse;
        o.iae = p.iae;
        o.max_ae = p.max_ae;
        o.final_e = p.final_e;
        for (b, (lv, ms)) in o
            .bands
            .iter_mut()
            .zip(p.last_violation.iter().zip(p.max_since))
        {
            b.last_violation = *lv;
            b.max_since = ms;
        }
        o.half_max = p.half_max;
        o.t_peak = p.t_peak;
        o.t_min = p.t_min;
        o.t_sum = p.t_sum;
        o.nodes = p.nodes;
        o.slack = p.slack;
        o.at_limit = p.at_limit;
        o
    }

    /// The accumulators (see [`MetricsObserver::from_parts`]).
    pub(crate) fn parts(&self) -> ObserverParts {
        ObserverParts {
            sum: self.fit.sum,
            last_n: self.last_n,
            prev_te2: self.prev_te2,
            prev_ae: self.prev_ae,
            itse: self.itse,
            iae: self.iae,
            max_ae: self.max_ae,
            final_e: self.final_e,
            last_violation: self.bands.map(|b| b.last_violation),
            max_since: self.bands.map(|b| b.max_since),
            half_max: self.half_max,
            t_peak: self.t_peak,
            t_min: self.t_min,
            t_sum: self.t_sum,
            nodes: self.nodes,
            slack: self.slack,
            at_limit: self.at_limit,
        }
    }

    /// A fresh accumulator.
    pub fn new(s: MetricsSetup) -> Self {
        Self {
            s,
            fit: FitnessOnly::new(s.fitness, s.setpoint_m),
            last_n: 0,
            prev_te2: 0.0,
            prev_ae: 0.0,
            itse: 0.0,
            iae: 0.0,
            max_ae: 0.0,
            final_e: 0.0,
            bands: [Band::default(); 3],
            half_max: None,
            t_peak: f64::NEG_INFINITY,
            t_min: f64::INFINITY,
            t_sum: 0.0,
            nodes: 0,
            slack: 0,
            at_limit: 0,
        }
    }

    /// The metrics of the finished run with driver outcome `outcome`.
    pub fn finish(&self, outcome: Outcome) -> Metrics {
        let fitness = self.fit.fitness(outcome);
        let (end, stop) = match (self.fit.failed_at_s, outcome) {
            (Some(t), _) => (RunEnd::ErrorBound, Some(t)),
            (None, Outcome::Completed) => (RunEnd::Completed, None),
            (None, Outcome::Stopped { t_s }) => (RunEnd::ErrorBound, Some(t_s)),
            (None, Outcome::Diverged { t_s, .. }) => (RunEnd::Diverged, Some(t_s)),
        };
        let completed = end == RunEnd::Completed;
        let h = self.s.step_s;
        // Settled at node j + 1 (the first node of the final stretch inside the band) only with
        // the minimum dwell left: last_n - (j + 1) >= fraction * last_n, in whole nodes.
        let span = self.last_n as f64;
        let settle = |b: &Band| -> (Option<f64>, Option<f64>) {
            if !completed {
                return (None, None);
            }
            let first_in = b.last_violation.map_or(0, |j| j + 1);
            let left = self.last_n as f64 - first_in as f64;
            if first_in > self.last_n || left < SETTLING_MIN_DWELL_FRACTION * span - 1e-9 {
                return (None, None);
            }
            (Some(first_in as f64 * h), Some(b.max_since))
        };
        let (s1, m1) = settle(&self.bands[0]);
        let (s2, m2) = settle(&self.bands[1]);
        let (s3, _) = settle(&self.bands[2]);
        let nodes = self.nodes.max(1) as f64;
        let finite_or = |x: f64, d: f64| if x.is_finite() { x } else { d };
        Metrics {
            outcome: end,
            fitness,
            fitness_sum: self.fit.sum,
            t_error_s: stop,
            itse: self.itse,
            iae: self.iae,
            settling_time_0p1_s: s1,
            settling_time_0p01_s: s2,
            settling_time_0p5_s: s3,
            max_abs_error_after_settling_0p1_m: m1,
            max_abs_error_after_settling_0p01_m: m2,
            steady_state_max_abs_error_m: if completed { self.half_max } else { None },
            max_abs_error_m: self.max_ae,
            final_abs_error_m: self.final_e.abs(),
            peak_tension_n: finite_or(self.t_peak, 0.0),
            min_tension_n: finite_or(self.t_min, 0.0),
            mean_tension_n: self.t_sum / nodes,
            time_slack_s: self.slack as f64 * h,
            time_at_limit_s: self.at_limit as f64 * h,
            diverged_at_s: stop,
            steps: self.last_n,
        }
    }
}

impl<const NP: usize, const NC: usize> Observer<NP, NC> for MetricsObserver {
    fn observe(&mut self, v: &StepView<'_, NP, NC>) -> Flow {
        if <FitnessOnly as Observer<NP, NC>>::observe(&mut self.fit, v) == Flow::Stop {
            // The node whose error failed the run is part of the record: the largest and the
            // final error show the error that broke the bound, and the step count includes it
            // (the integrals, the tensions and the settling bands stop at the node before).
            let e = self.s.setpoint_m - v.y[0];
            if self.fit.failed_at_s.is_some() && e.is_finite() {
                self.last_n = v.n;
                self.final_e = e;
                self.max_ae = self.max_ae.max(e.abs());
            }
            return Flow::Stop;
        }
        let e = self.s.setpoint_m - v.y[0];
        let ae = e.abs();
        let te2 = v.t * e * e;
        self.last_n = v.n;
        self.final_e = e;
        self.max_ae = self.max_ae.max(ae);
        for (band, &b) in self.bands.iter_mut().zip(SETTLING_BANDS_M.iter()) {
            if ae > b {
                band.last_violation = Some(v.n);
                band.max_since = 0.0;
            } else {
                band.max_since = band.max_since.max(ae);
            }
        }
        // Second half: t >= horizon / 2 (within rounding of the grid).
        if v.t >= 0.5 * self.s.horizon_s - 1e-9 * self.s.step_s {
            self.half_max = Some(self.half_max.map_or(ae, |m: f64| m.max(ae)));
        }
        if v.n > 0 {
            let h = self.s.step_s;
            self.itse += 0.5 * h * (self.prev_te2 + te2);
            self.iae += 0.5 * h * (self.prev_ae + ae);
            let tension = -self.s.mass_kg * v.u_cmd;
            // Compare and keep (not `f64::max`, whose result for two zeros is unspecified): the
            // lane kernel's select does the same, bit for bit.
            if tension > self.t_peak {
                self.t_peak = tension;
            }
            if tension < self.t_min {
                self.t_min = tension;
            }
            self.t_sum += tension;
            self.nodes += 1;
            let tol = 1e-9 * self.s.tension_max_n.abs().max(1.0);
            if tension <= self.s.tension_min_n + tol {
                self.slack += 1;
            }
            if tension >= self.s.tension_max_n - tol {
                self.at_limit += 1;
            }
        }
        self.prev_te2 = te2;
        self.prev_ae = ae;
        Flow::Continue
    }
}
