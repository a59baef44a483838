//! The sufficient GUUB conditions (14)-(17) of Theorem 1, `theta1`, `theta2`, the ultimate bound,
//! a penalty for the fitness (Remark 5) and a deterministic feasibility search.
//!
//! Reading (signs restored; every coefficient traced to the proof's steps in docs/math.md), with
//! `g_hi` the upper bound of `g` and `G2 = max_{g in [g_lo, g_hi]} (gamma - g)^2` (worst case):
//!
//! ```text
//! (14) K       > 3 + g_hi^2 K^2 gamma^2 tau_max^2 + beta + 5 alpha + 2 (tau_max + tau_hat) / (tau_max gamma^2)
//! (15) alpha^3 > mu1^2/2 + beta/2 + 3 alpha^2/2 + alpha beta^2 (1 + alpha) t_max
//! (16) gamma   > alpha/2 + alpha^2/2 + K/2 + G2/2 + eta alpha gamma^2 tau_max^2 / 2
//!                + (tau_max + tau_hat) / (tau_max K^2)
//! (17) eta     > 2 + 2 alpha
//! ```
//!
//! Infeasibility certificate: (15) with `beta, mu1 >= 0` forces `alpha > 3/2`; (14) forces
//! `K > 3 + beta + 5 alpha`; then (16) needs `gamma - G2/2 > 3/2 + 3 alpha + alpha^2/2 > 57/8`,
//! but `sup_gamma (gamma - G2/2) = g_lo + 1/2` (if `g_hi - g_lo <= 2`), so the conditions can never
//! all hold when that supremum is `<= 57/8`; for a single `g` that is `g <= 6.625`.

use crate::error::{StabilityError, check};
use crate::loops::RtdcGains;
use serde::{Deserialize, Serialize};

/// Largest gain accepted by [`evaluate`] (keeps every term of (14)-(17) finite in `f64`).
pub const MAX_GAIN: f64 = 1e12;

/// Added to the penalty of each violated condition, so the penalty is positive as soon as one
/// margin is `<= 0` (including exactly 0: the inequalities are strict).
pub const PENALTY_FLOOR: f64 = 1.0;

/// The constants of Theorem 1 (all named settings, no defaults).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GuubSettings {
    /// `mu1 >= 0`: linear bound of `omega(t)`, eq. (10).
    pub mu1: f64,
    /// `mu2 >= 0`: constant bound of `omega(t)`, eq. (10); `theta2 = mu2^2 / 2`.
    pub mu2: f64,
    /// `eta > 0`: the auxiliary weight of `V5`.
    pub eta: f64,
    /// `tau_hat` (s), the mean-value point of eq. (11), `0 < tau_hat <= tau_max`; worst case `tau_max`.
    pub tau_hat_s: f64,
    /// `t_max` (s) `> 0`: horizon of the `V6` term.
    pub t_max_s: f64,
    /// Lower bound of `g`, `> 0`.
    pub g_lo: f64,
    /// Upper bound of `g` (`g_bar`), `>= g_lo`.
    pub g_hi: f64,
    /// `tau_max` (s) `> 0`.
    pub tau_max_s: f64,
}

/// [`GuubSettings`] that passed [`GuubSettings::check`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ValidGuubSettings(GuubSettings);

impl ValidGuubSettings {
    /// The validated values.
    #[must_use]
    pub fn get(&self) -> &GuubSettings {
        &self.0
    }
}

impl GuubSettings {
    /// Validates every field once.
    ///
    /// # Errors
    /// [`StabilityError::InvalidParameter`] naming the field.
    pub fn check(self) -> Result<ValidGuubSettings, StabilityError> {
        let big = 1e6;
        check(
            "mu1",
            self.mu1,
            (0.0..=big).contains(&self.mu1),
            "must be in [0, 1e6]",
        )?;
        check(
            "mu2",
            self.mu2,
            (0.0..=big).contains(&self.mu2),
            "must be in [0, 1e6]",
        )?;
        check(
            "eta",
            self.eta,
            self.eta > 0.0 && self.eta <= big,
            "must be in (0, 1e6]",
        )?;
        check(
            "tau_max_s",
            self.tau_max_s,
            self.tau_max_s > 0.0 && self.tau_max_s <= 1e3,
            "must be in (0, 1e3]",
        )?;
        check(
            "tau_hat_s",
            self.tau_hat_s,
            self.tau_hat_s > 0.0 && self.tau_hat_s <= self.tau_max_s,
            "must be in (0, tau_max_s]",
        )?;
        check(
            "t_max_s",
            self.t_max_s,
            self.t_max_s > 0.0 && self.t_max_s <= 1e6,
            "must be in (0, 1e6]",
        )?;
        check(
            "g_lo",
            self.g_lo,
            self.g_lo > 0.0 && self.g_lo <= big,
            "must be in (0, 1e6]",
        )?;
        check(
            "g_hi",
            self.g_hi,
            self.g_hi >= self.g_lo && self.g_hi <= big,
            "must be in [g_lo, 1e6]",
        )?;
        Ok(ValidGuubSettings(self))
    }
}

/// One condition `lhs > rhs`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ConditionMargin {
    /// `"(14)"` .. `"(17)"`.
    pub name: &'static str,
    /// Left side.
    pub lhs: f64,
    /// Right side (may be `+inf` when `gamma = 0` or `K = 0`).
    pub rhs: f64,
    /// `lhs - rhs` (may be `-inf`, printed as JSON `null`).
    pub margin: f64,
    /// `margin > 0`.
    pub holds: bool,
    /// The right side is infinite (`gamma = 0` in (14), `K = 0` in (16)): the margin is `-inf`,
    /// a condition that cannot hold at this point rather than a measured shortfall.
    pub rhs_infinite: bool,
}

/// What one condition adds to the penalty ([`penalty_of`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum PenaltyTerm {
    /// The condition holds (`margin > 0`): adds 0.
    Holds,
    /// Violated by the finite amount `violation = -margin >= 0`: adds
    /// `value = PENALTY_FLOOR + ln(1 + violation)`.
    Violated {
        /// `-margin`.
        violation: f64,
        /// The term added to the penalty.
        value: f64,
    },
    /// The margin is `-inf` (an infinite right side, see [`ConditionMargin::rhs_infinite`]) or
    /// the violation exceeds `f64::MAX`: the term is the cap
    /// `value = PENALTY_FLOOR + ln(1 + f64::MAX)` (about 710.8), an artefact of the cap that keeps
    /// the penalty finite, not a measure of how far the condition is from holding.
    Capped {
        /// The term added to the penalty (the cap).
        value: f64,
    },
}

impl PenaltyTerm {
    /// The term of one margin.
    #[must_use]
    pub fn of(margin: f64) -> Self {
        if margin > 0.0 {
            return Self::Holds;
        }
        let violation = -margin;
        if violation > f64::MAX {
            return Self::Capped {
                value: PENALTY_FLOOR + f64::MAX.ln_1p(),
            };
        }
        Self::Violated {
            violation,
            value: PENALTY_FLOOR + violation.clamp(0.0, f64::MAX).ln_1p(),
        }
    }

    /// The number added to the penalty.
    #[must_use]
    pub fn value(&self) -> f64 {
        match *self {
            Self::Holds => 0.0,
            Self::Violated { value, .. } | Self::Capped { value } => value,
        }
    }

    /// True for [`PenaltyTerm::Capped`].
    #[must_use]
    pub fn is_capped(&self) -> bool {
        matches!(self, Self::Capped { .. })
    }
}

/// The penalty term of each margin (see [`PenaltyTerm`]).
#[must_use]
pub fn penalty_terms(margins: &[f64; 4]) -> [PenaltyTerm; 4] {
    margins.map(PenaltyTerm::of)
}

/// Everything Theorem 1 says about one gain set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GuubReport {
    /// Conditions (14), (15), (16), (17) in order.
    pub margins: [ConditionMargin; 4],
    /// All four hold.
    pub all_hold: bool,
    /// Decay rate of `V' <= -theta1 V + theta2`, consistent with `V1 = (lambda^2 + alpha^2 e^2 + u^2)/2`:
    /// `min(2 c_lambda, 2 c_e / alpha^2, 2 c_u, c_4, 1/(2 tau_max), 1/(2 tau_hat), 1/(2 t_max))`
    /// with the coefficients of eq. (38). Positive only when all conditions hold.
    pub theta1: f64,
    /// `theta1` as printed in eq. (40) (the coefficients themselves, not divided by `V1`'s weights).
    pub theta1_as_printed: f64,
    /// `theta2 = mu2^2 / 2`, eq. (40).
    pub theta2: f64,
    /// Ultimate bound of `V`, `theta2 / theta1`, when all conditions hold.
    pub ultimate_bound: Option<f64>,
    /// The bound on `|e|` it implies, `sqrt(2 theta2 / theta1) / alpha` (m).
    pub ultimate_error_bound_m: Option<f64>,
    /// Penalty for the fitness (Remark 5), see [`penalty_of`]. Unweighted: the tuner owns the weight.
    /// When [`GuubReport::penalty_capped`] it contains the cap of an infinite violation and is
    /// not a measure of distance: report it as such (see [`GuubReport::penalty_terms`]).
    pub penalty: f64,
    /// What each condition (14)-(17) adds to `penalty`, in order.
    pub penalty_terms: [PenaltyTerm; 4],
    /// Some term of `penalty` is the cap of an infinite violation ([`PenaltyTerm::Capped`]).
    pub penalty_capped: bool,
    /// The part of `penalty` from finitely violated conditions alone (`penalty` minus the capped
    /// terms): the meaningful number when `penalty_capped`.
    pub penalty_finite_part: f64,
}

fn check_gains(g: &RtdcGains) -> Result<(), StabilityError> {
    for (field, v) in [
        ("alpha", g.alpha),
        ("beta", g.beta),
        ("gamma", g.gamma),
        ("k", g.k),
    ] {
        check(
            field,
            v,
            (0.0..=MAX_GAIN).contains(&v),
            "must be in [0, 1e12]",
        )?;
    }
    Ok(())
}

/// `max_{g in [g_lo, g_hi]} (gamma - g)^2`: the worst case of the `(gamma - g)^2` term of (16)
/// (and of `V4`'s weight).
#[must_use]
pub fn worst_gamma_minus_g_sq(gamma: f64, s: &GuubSettings) -> f64 {
    let a = gamma - s.g_lo;
    let b = gamma - s.g_hi;
    (a * a).max(b * b)
}

/// Left and right sides of (14)-(17), in that order.
#[must_use]
pub fn sides(g: &RtdcGains, s: &ValidGuubSettings) -> [(f64, f64); 4] {
    let s = s.get();
    let RtdcGains {
        alpha,
        beta,
        gamma,
        k,
    } = *g;
    let tm = s.tau_max_s;
    let th = s.tau_hat_s;
    let g2 = worst_gamma_minus_g_sq(gamma, s);
    let r14 = 3.0
        + s.g_hi * s.g_hi * k * k * gamma * gamma * tm * tm
        + beta
        + 5.0 * alpha
        + 2.0 * (tm + th) / (tm * gamma * gamma);
    let r15 = s.mu1 * s.mu1 / 2.0
        + beta / 2.0
        + 1.5 * alpha * alpha
        + alpha * beta * beta * (1.0 + alpha) * s.t_max_s;
    let r16 = alpha / 2.0
        + alpha * alpha / 2.0
        + k / 2.0
        + g2 / 2.0
        + s.eta * alpha * gamma * gamma * tm * tm / 2.0
        + (tm + th) / (tm * k * k);
    let r17 = 2.0 + 2.0 * alpha;
    [(k, r14), (alpha.powi(3), r15), (gamma, r16), (s.eta, r17)]
}

/// Penalty of a set of margins: `sum_i [margin_i <= 0] (PENALTY_FLOOR + ln(1 + violation_i))`,
/// `violation_i = -margin_i` capped at `f64::MAX` (so `-inf` margins give a finite penalty,
/// at most `4 (1 + 709.8)`). Zero iff every margin is `> 0`; never NaN for non-NaN margins.
/// The term of each margin, with whether it is the cap, is [`PenaltyTerm::of`].
#[must_use]
pub fn penalty_of(margins: &[f64]) -> f64 {
    margins.iter().map(|&m| PenaltyTerm::of(m).value()).sum()
}

/// Evaluates Theorem 1 for one gain set.
///
/// # Errors
/// [`StabilityError::InvalidParameter`] if a gain is not in `[0, MAX_GAIN]`.
pub fn evaluate(g: &RtdcGains, settings: &ValidGuubSettings) -> Result<GuubReport, StabilityError> {
    check_gains(g)?;
    let s = settings.get();
    let names = ["(14)", "(15)", "(16)", "(17)"];
    let sd = sides(g, settings);
    let margins: [ConditionMargin; 4] = std::array::from_fn(|i| {
        let (lhs, rhs) = sd[i];
        let margin = lhs - rhs;
        ConditionMargin {
            name: names[i],
            lhs,
            rhs,
            margin,
            holds: margin > 0.0,
            rhs_infinite: rhs == f64::INFINITY,
        }
    });
    let all_hold = margins.iter().all(|m| m.holds);
    // Coefficients of eq. (38): c_lambda = m14/2, c_e = m15, c_u = m16,
    // c_4 = alpha gamma^2 tau_max (eta - 2 - 2 alpha) / (2 G2) (weight of V4).
    let c_l = margins[0].margin / 2.0;
    let c_e = margins[1].margin;
    let c_u = margins[2].margin;
    let g2 = worst_gamma_minus_g_sq(g.gamma, s);
    let c4 = if g2 > 0.0 {
        g.alpha * g.gamma * g.gamma * s.tau_max_s * margins[3].margin / (2.0 * g2)
    } else {
        f64::INFINITY // V4 vanishes identically
    };
    let tails = [
        1.0 / (2.0 * s.tau_max_s),
        1.0 / (2.0 * s.tau_hat_s),
        1.0 / (2.0 * s.t_max_s),
    ];
    let ce_scaled = if g.alpha > 0.0 {
        2.0 * c_e / (g.alpha * g.alpha)
    } else {
        f64::NEG_INFINITY
    };
    let theta1 = [2.0 * c_l, ce_scaled, 2.0 * c_u, c4]
        .into_iter()
        .chain(tails)
        .fold(f64::INFINITY, f64::min);
    let theta1_as_printed = [c_l, c_e, c_u, c4]
        .into_iter()
        .chain(tails)
        .fold(f64::INFINITY, f64::min);
    let theta2 = s.mu2 * s.mu2 / 2.0;
    let (ultimate_bound, ultimate_error_bound_m) = if all_hold && theta1 > 0.0 {
        let v = theta2 / theta1;
        (Some(v), Some((2.0 * v).sqrt() / g.alpha))
    } else {
        (None, None)
    };
    let penalty_terms = penalty_terms(&margins.map(|m| m.margin));
    let penalty = penalty_of(&margins.map(|m| m.margin));
    let penalty_capped = penalty_terms.iter().any(PenaltyTerm::is_capped);
    let penalty_finite_part = penalty_terms
        .iter()
        .filter(|t| !t.is_capped())
        .map(PenaltyTerm::value)
        .sum();
    Ok(GuubReport {
        margins,
        all_hold,
        theta1,
        theta1_as_printed,
        theta2,
        ultimate_bound,
        ultimate_error_bound_m,
        penalty,
        penalty_terms,
        penalty_capped,
        penalty_finite_part,
    })
}

/// The analytic part of the verdict (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AnalyticCertificate {
    /// `sup_gamma (gamma - G2(gamma)/2)` over `gamma >= 0`.
    pub sup_gamma_term: f64,
    /// What (14) and (15) force the rest of (16) to exceed: `57/8 = 7.125`.
    pub required: f64,
    /// `sup_gamma_term <= required`: (14)-(17) can never hold together.
    pub impossible: bool,
}

/// Necessary-condition certificate for the settings (independent of mu1, mu2, eta, tau_hat,
/// tau_max, t_max: every term it drops is non-negative).
#[must_use]
pub fn analytic_certificate(settings: &ValidGuubSettings) -> AnalyticCertificate {
    let s = settings.get();
    let mid = 0.5 * (s.g_lo + s.g_hi);
    // For gamma >= mid the worst g is g_lo: gamma - (gamma - g_lo)^2/2, peak at g_lo + 1;
    // for gamma <= mid the worst g is g_hi and the function increases up to mid.
    let sup = if s.g_lo + 1.0 >= mid {
        s.g_lo + 0.5
    } else {
        mid - (mid - s.g_lo).powi(2) / 2.0
    };
    let required = 57.0 / 8.0;
    AnalyticCertificate {
        sup_gamma_term: sup,
        required,
        impossible: sup <= required,
    }
}

/// A box of RTDC gains `[lo, hi]` per gain.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GainBox {
    /// Range of `alpha`.
    pub alpha: (f64, f64),
    /// Range of `beta`.
    pub beta: (f64, f64),
    /// Range of `gamma`.
    pub gamma: (f64, f64),
    /// Range of `K`.
    pub k: (f64, f64),
}

impl GainBox {
    /// The HHO search box of reading.md s.7: alpha, beta, gamma in [0, 100], K in [0, 1000].
    #[must_use]
    pub fn paper_rtdc() -> Self {
        Self {
            alpha: (0.0, 100.0),
            beta: (0.0, 100.0),
            gamma: (0.0, 100.0),
            k: (0.0, 1000.0),
        }
    }

    fn ranges(&self) -> [(f64, f64); 4] {
        [self.alpha, self.beta, self.gamma, self.k]
    }

    fn check(&self) -> Result<(), StabilityError> {
        for (name, (lo, hi)) in ["box.alpha", "box.beta", "box.gamma", "box.k"]
            .into_iter()
            .zip(self.ranges())
        {
            check(
                name,
                lo,
                (0.0..=MAX_GAIN).contains(&lo),
                "lower end must be in [0, 1e12]",
            )?;
            check(
                name,
                hi,
                hi >= lo && hi <= MAX_GAIN,
                "upper end must be in [lo, 1e12]",
            )?;
        }
        Ok(())
    }
}

/// Result of the feasibility search. Its optima are the largest (smallest) values *found* by a
/// deterministic multi-start local search, not certified global optima: the analytic
/// certificate ([`AnalyticCertificate`]) is what proves infeasibility.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FeasibilityReport {
    /// Largest smallest-margin found, `max_box min_i margin_i`.
    pub best_min_margin: f64,
    /// Where.
    pub best_min_margin_at: RtdcGains,
    /// The four margins there.
    pub best_margins: [f64; 4],
    /// Smallest total violation found, `min_box sum_i max(0, -margin_i)`.
    pub min_total_violation: f64,
    /// Where.
    pub min_total_violation_at: RtdcGains,
    /// A point with all four margins `> 0` was found.
    pub satisfiable: bool,
    /// The analytic certificate for these settings.
    pub analytic: AnalyticCertificate,
    /// Condition evaluations spent.
    pub evaluations: usize,
    /// Local searches run (per objective), from the best distinct grid points.
    pub starts: usize,
}

fn to_gains(x: [f64; 4]) -> RtdcGains {
    RtdcGains {
        alpha: x[0],
        beta: x[1],
        gamma: x[2],
        k: x[3],
    }
}

fn margins_at(x: [f64; 4], s: &ValidGuubSettings) -> [f64; 4] {
    sides(&to_gains(x), s).map(|(l, r)| l - r)
}

fn min_margin(m: &[f64; 4]) -> f64 {
    m.iter().copied().fold(f64::INFINITY, f64::min)
}

fn total_violation(m: &[f64; 4]) -> f64 {
    m.iter().map(|&v| (-v).max(0.0)).sum()
}

/// Grid points per axis of the search's first stage: 11 linear and 12 geometric.
const GRID_LINEAR: usize = 11;
const GRID_GEOMETRIC: usize = 12;
/// Local searches per objective, from the best grid points that are at least two grid cells
/// apart from each other.
const STARTS: usize = 12;
/// Nelder-Mead restarts from the best point of the previous run (each with a fresh simplex).
const RESTARTS: usize = 30;
/// Iterations of one Nelder-Mead run.
const NM_ITERATIONS: usize = 2000;

/// Maximises `f` over the box by Nelder-Mead (reflection 1, expansion 2, contraction 1/2,
/// shrink 1/2), every trial point projected onto the box. `step` is the initial simplex's edge
/// per coordinate (a coordinate with step 0 stays fixed). Deterministic.
fn nelder_mead(
    f: &dyn Fn(&[f64; 4]) -> f64,
    x0: [f64; 4],
    step: [f64; 4],
    ranges: &[(f64, f64); 4],
    evals: &mut usize,
) -> ([f64; 4], f64) {
    let clamp = |mut x: [f64; 4]| {
        for i in 0..4 {
            x[i] = x[i].clamp(ranges[i].0, ranges[i].1);
        }
        x
    };
    let mut eval = |x: &[f64; 4]| {
        *evals += 1;
        let v = f(x);
        if v.is_nan() { f64::NEG_INFINITY } else { v }
    };
    let mut simplex: Vec<([f64; 4], f64)> = Vec::with_capacity(5);
    let x0 = clamp(x0);
    simplex.push((x0, eval(&x0)));
    for i in 0..4 {
        let mut x = x0;
        // Step inwards when the outward step would leave the box.
        x[i] = if x0[i] + step[i] <= ranges[i].1 {
            x0[i] + step[i]
        } else {
            x0[i] - step[i]
        };
        let x = clamp(x);
        simplex.push((x, eval(&x)));
    }
    for _ in 0..NM_ITERATIONS {
        // Best first (largest f); ties keep their order, so the run is deterministic.
        simplex.sort_by(|a, b| b.1.total_cmp(&a.1));
        let (fb, fw) = (simplex[0].1, simplex[4].1);
        let size = (1..5)
            .map(|k| {
                (0..4)
                    .map(|i| {
                        let w = (ranges[i].1 - ranges[i].0).max(1e-300);
                        ((simplex[k].0[i] - simplex[0].0[i]) / w).abs()
                    })
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        if size < 1e-13 || (fb - fw).abs() <= 1e-15 * (1.0 + fb.abs()) && size < 1e-9 {
            break;
        }
        let mut c = [0.0; 4];
        for (x, _) in &simplex[..4] {
            for i in 0..4 {
                c[i] += x[i] / 4.0;
            }
        }
        let worst = simplex[4].0;
        let along = |t: f64| clamp(std::array::from_fn(|i| c[i] + t * (c[i] - worst[i])));
        let xr = along(1.0);
        let fr = eval(&xr);
        if fr > simplex[0].1 {
            let xe = along(2.0);
            let fe = eval(&xe);
            simplex[4] = if fe > fr { (xe, fe) } else { (xr, fr) };
            continue;
        }
        if fr > simplex[3].1 {
            simplex[4] = (xr, fr);
            continue;
        }
        // Contract: outside if the reflection beat the worst, inside otherwise.
        let (xc, fc) = if fr > fw {
            let x = along(0.5);
            (x, eval(&x))
        } else {
            let x = along(-0.5);
            (x, eval(&x))
        };
        if fc > fw.max(fr) {
            simplex[4] = (xc, fc);
            continue;
        }
        let best = simplex[0].0;
        for vertex in simplex.iter_mut().skip(1) {
            let x = clamp(std::array::from_fn(|i| {
                best[i] + 0.5 * (vertex.0[i] - best[i])
            }));
            *vertex = (x, eval(&x));
        }
    }
    simplex.sort_by(|a, b| b.1.total_cmp(&a.1));
    simplex[0]
}

/// Compass (pattern) search polishing `start`: each coordinate `+-step`, step halved when no
/// move improves, down to `1e-12` of the box width.
fn compass(
    f: &dyn Fn(&[f64; 4]) -> f64,
    start: ([f64; 4], f64),
    ranges: &[(f64, f64); 4],
    evals: &mut usize,
) -> ([f64; 4], f64) {
    let (mut x, mut fx) = start;
    let width: [f64; 4] = std::array::from_fn(|i| ranges[i].1 - ranges[i].0);
    let mut step: [f64; 4] = std::array::from_fn(|i| (1e-3 * x[i].abs()).max(1e-9 * width[i]));
    let mut iters = 0;
    while iters < 4000 && (0..4).any(|i| step[i] > 1e-12 * width[i].max(1e-300)) {
        iters += 1;
        let mut improved = false;
        for i in 0..4 {
            for dir in [1.0, -1.0] {
                let mut y = x;
                y[i] = (y[i] + dir * step[i]).clamp(ranges[i].0, ranges[i].1);
                let fy = f(&y);
                *evals += 1;
                if fy > fx {
                    x = y;
                    fx = fy;
                    improved = true;
                }
            }
        }
        if !improved {
            for st in &mut step {
                *st *= 0.5;
            }
        }
    }
    (x, fx)
}

/// The local search from one start: Nelder-Mead restarted from its own best with a simplex a
/// tenth of the point's scale until a restart gains nothing, then a compass polish.
fn local_search(
    f: &dyn Fn(&[f64; 4]) -> f64,
    x0: [f64; 4],
    first_step: [f64; 4],
    ranges: &[(f64, f64); 4],
    evals: &mut usize,
) -> ([f64; 4], f64) {
    let width: [f64; 4] = std::array::from_fn(|i| ranges[i].1 - ranges[i].0);
    let mut best = nelder_mead(f, x0, first_step, ranges, evals);
    for _ in 0..RESTARTS {
        let step: [f64; 4] = std::array::from_fn(|i| (0.1 * best.0[i].abs()).max(1e-6 * width[i]));
        let next = nelder_mead(f, best.0, step, ranges, evals);
        let gain = next.1 - best.1;
        if next.1 > best.1 {
            best = next;
        }
        if gain.is_nan() || gain <= 1e-14 * (1.0 + best.1.abs()) {
            break;
        }
    }
    let polished = compass(f, best, ranges, evals);
    if polished.1 > best.1 { polished } else { best }
}

/// Deterministic feasibility search of (14)-(17) over a gain box: a tensor grid (11 linear and
/// 12 geometric points per axis) and, for each of the two objectives (the smallest margin, to
/// maximise; the total violation, to minimise), a local search from each of the `STARTS` (12) best
/// grid points that lie at least two grid cells apart: Nelder-Mead projected onto the box,
/// restarted from its own best until a restart gains nothing, then a compass polish. The
/// results are the best values *found*.
///
/// # Errors
/// [`StabilityError::InvalidParameter`] for a malformed box.
pub fn feasibility(
    gain_box: &GainBox,
    settings: &ValidGuubSettings,
) -> Result<FeasibilityReport, StabilityError> {
    gain_box.check()?;
    let ranges = gain_box.ranges();
    let axes: Vec<Vec<f64>> = ranges
        .iter()
        .map(|&(lo, hi)| {
            let mut v: Vec<f64> = (0..GRID_LINEAR)
                .map(|i| lo + (hi - lo) * i as f64 / (GRID_LINEAR - 1) as f64)
                .collect();
            let glo = if lo > 0.0 {
                lo
            } else {
                (hi * 1e-4).max(f64::MIN_POSITIVE)
            };
            if hi > glo {
                for i in 0..GRID_GEOMETRIC {
                    v.push(glo * (hi / glo).powf(i as f64 / (GRID_GEOMETRIC - 1) as f64));
                }
            }
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        })
        .collect();
    let mut evals = 0usize;
    // (grid indices, point, smallest margin, total violation)
    let mut pts: Vec<([usize; 4], [f64; 4], f64, f64)> = Vec::new();
    for (ia, &a) in axes[0].iter().enumerate() {
        for (ib, &b) in axes[1].iter().enumerate() {
            for (ic, &c) in axes[2].iter().enumerate() {
                for (id, &d) in axes[3].iter().enumerate() {
                    let x = [a, b, c, d];
                    let m = margins_at(x, settings);
                    evals += 1;
                    pts.push(([ia, ib, ic, id], x, min_margin(&m), total_violation(&m)));
                }
            }
        }
    }
    // The starts: best first, skipping points within one grid cell of an earlier start.
    let pick = |order: &[usize]| -> Vec<usize> {
        let mut chosen: Vec<usize> = Vec::new();
        for &i in order {
            let far = chosen
                .iter()
                .all(|&j| (0..4).any(|k| pts[i].0[k].abs_diff(pts[j].0[k]) >= 2));
            if far {
                chosen.push(i);
                if chosen.len() == STARTS {
                    break;
                }
            }
        }
        chosen
    };
    // The first simplex: the local grid spacing around the start, per axis.
    let spacing = |idx: [usize; 4]| -> [f64; 4] {
        std::array::from_fn(|k| {
            let ax = &axes[k];
            let i = idx[k];
            let up = if i + 1 < ax.len() {
                ax[i + 1] - ax[i]
            } else {
                0.0
            };
            let down = if i > 0 { ax[i] - ax[i - 1] } else { 0.0 };
            let s = match (up > 0.0, down > 0.0) {
                (true, true) => up.min(down),
                (true, false) => up,
                (false, true) => down,
                _ => 0.0,
            };
            0.5 * s
        })
    };
    let by_min = |x: &[f64; 4]| min_margin(&margins_at(*x, settings));
    let by_viol = |x: &[f64; 4]| -total_violation(&margins_at(*x, settings));
    let mut order: Vec<usize> = (0..pts.len()).collect();
    order.sort_by(|&i, &j| pts[j].2.total_cmp(&pts[i].2));
    let starts_min = pick(&order);
    let mut best = (pts[order[0]].1, pts[order[0]].2);
    for &i in &starts_min {
        let r = local_search(&by_min, pts[i].1, spacing(pts[i].0), &ranges, &mut evals);
        if r.1 > best.1 {
            best = r;
        }
    }
    order.sort_by(|&i, &j| pts[i].3.total_cmp(&pts[j].3));
    let starts_viol = pick(&order);
    let mut bestv = (pts[order[0]].1, -pts[order[0]].3);
    for &i in &starts_viol {
        let r = local_search(&by_viol, pts[i].1, spacing(pts[i].0), &ranges, &mut evals);
        if r.1 > bestv.1 {
            bestv = r;
        }
    }
    let best_margins = margins_at(best.0, settings);
    Ok(FeasibilityReport {
        best_min_margin: best.1,
        best_min_margin_at: to_gains(best.0),
        best_margins,
        min_total_violation: -bestv.1,
        min_total_violation_at: to_gains(bestv.0),
        satisfiable: best.1 > 0.0,
        analytic: analytic_certificate(settings),
        evaluations: evals,
        starts: starts_min.len().max(starts_viol.len()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_settings() -> ValidGuubSettings {
        GuubSettings {
            mu1: 1.0,
            mu2: 1.0,
            eta: 10.0,
            tau_hat_s: 1.0,
            t_max_s: 10.0,
            g_lo: 0.8,
            g_hi: 1.2,
            tau_max_s: 1.0,
        }
        .check()
        .unwrap()
    }

    #[test]
    fn hand_computed_margins() {
        let s = paper_settings();
        let g = RtdcGains {
            alpha: 2.0,
            beta: 1.0,
            gamma: 3.0,
            k: 4.0,
        };
        let r = evaluate(&g, &s).unwrap();
        // (14): 4 - (3 + 1.44*16*9*1 + 1 + 10 + 2*2/9)
        let m14 = 4.0 - (3.0 + 1.44 * 144.0 + 1.0 + 10.0 + 4.0 / 9.0);
        // (15): 8 - (0.5 + 0.5 + 6 + 2*1*3*10)
        let m15 = 8.0 - (0.5 + 0.5 + 6.0 + 60.0);
        // (16): 3 - (1 + 2 + 2 + (3-0.8)^2/2 + 10*2*9/2 + 2/16)
        let m16 = 3.0 - (1.0 + 2.0 + 2.0 + 2.2f64.powi(2) / 2.0 + 90.0 + 0.125);
        let m17 = 10.0 - 6.0;
        for (got, want) in r.margins.iter().zip([m14, m15, m16, m17]) {
            assert!((got.margin - want).abs() < 1e-12, "{got:?} vs {want}");
        }
        assert!(!r.all_hold);
        assert!(r.margins[3].holds);
        assert!(r.penalty > 3.0 * PENALTY_FLOOR);
        assert!(r.ultimate_bound.is_none());
        assert_eq!(r.theta2, 0.5);
    }

    #[test]
    fn settings_are_validated() {
        let mut s = *paper_settings().get();
        s.tau_hat_s = 2.0;
        let e = s.check().unwrap_err();
        assert!(e.to_string().contains("tau_hat_s"));
        let mut s = *paper_settings().get();
        s.g_hi = 0.5;
        assert!(s.check().unwrap_err().to_string().contains("g_hi"));
        let g = RtdcGains {
            alpha: f64::NAN,
            beta: 0.0,
            gamma: 1.0,
            k: 1.0,
        };
        assert!(
            evaluate(&g, &paper_settings())
                .unwrap_err()
                .to_string()
                .contains("alpha")
        );
    }

    #[test]
    fn zero_gains_give_finite_penalty() {
        let g = RtdcGains {
            alpha: 0.0,
            beta: 0.0,
            gamma: 0.0,
            k: 0.0,
        };
        let r = evaluate(&g, &paper_settings()).unwrap();
        assert!(r.penalty.is_finite() && r.penalty > 0.0);
        assert_eq!(r.margins[0].margin, f64::NEG_INFINITY);
    }
}
