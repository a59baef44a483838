//! The oracle bound of one realisation: could **any** admissible cable input keep the error inside
//! the bound over the horizon, even one chosen knowing the whole future disturbance and the true
//! delay? (`docs/math.md` ch. 10, "The oracle bound".)
//!
//! Eq. (4) reads `v' = f(v) + g(t) U(t) + d(t)` with the applied input `U(t) = u(t - tau)`: `0` for
//! `t < tau` (no input before `t = 0`), any value in the cable's `[lo, hi] = [-T_max/m, -T_min/m]`
//! after. `f` is decreasing and `g > 0`, so by the comparison theorem a larger `U` gives a larger
//! `v` and `x` at every later time. Hence:
//!
//! * the **slack** path (`U = hi`, the largest admissible input, from `tau`) bounds every
//!   admissible path from above: if it leaves the bound upwind (`x < x_d - e_bound`), every input
//!   does, by that time: **infeasible**;
//! * the **full-pull** path (`U = lo`) bounds every path from below: if it leaves the bound
//!   downwind, every input does: **infeasible**;
//! * a **ceiling** path, slack until the braking distance at full pull reaches the downwind bound
//!   less a margin, then a stiff hold there within the limits, is one admissible input: if it
//!   stays inside the bound it proves **feasible**; once it rests at the ceiling and the hold at
//!   rest, `U = -d/g`, is admissible for the rest of the horizon, it is feasible from there on
//!   without integrating further;
//! * where the paths disagree, a backward **dynamic-programming** pass for the band's viability
//!   kernel (`oracle::dp`) decides: feasible by a witness path of its policy, infeasible when the kernel
//!   excludes the initial state on two grids;
//! * otherwise **undecided**: never a guess.
//!
//! The paths are integrated by RK4 on the scenario's grid with the plant's stage tables, the input
//! held over each step; a verdict needs a margin of [`PROOF_TOLERANCE_M`] over the bound, far above
//! the integration error. The paths allocate nothing and cost one RK4 step per grid step; the DP
//! pass allocates its tables and runs only on the draws the paths leave undecided.

mod dp;
mod lanes;

pub use lanes::oracles;

use serde::Serialize;

use crate::eval::Evaluator;

/// A path proves a verdict only when it clears (feasible) or breaks (infeasible) the error bound
/// by this much (m): RK4's error at the 1 ms grid is below 1e-9 m here, and the closed loop's
/// Hermite reads of the delayed input can overshoot the limits by rounding only.
pub const PROOF_TOLERANCE_M: f64 = 1e-6;

/// The ceiling's margins below the downwind bound (m), tried in turn.
const CEILING_MARGINS_M: [f64; 3] = [0.05, 0.01, 0.002];

/// The ceiling's hold: a critically damped PD at this natural frequency (rad/s): `omega h = 0.04`
/// on the 1 ms grid, stiff against the wind's 2-20 rad/s.
const HOLD_OMEGA_RAD_S: f64 = 40.0;

/// The hold at rest counts as admissible only with this much of the cable's range to spare
/// (m/s^2) at every stage point, so the small velocity left at the ceiling (below
/// [`REST_SPEED_M_S`]) is absorbed within `1e-3 / 0.05 = 0.02 s`, moving the UAV by less than
/// `1e-5` m.
const HOLD_SPARE_M_S2: f64 = 0.05;

/// "At rest at the ceiling": `|x - X*|` below this (m) ...
const REST_OFFSET_M: f64 = 1e-3;
/// ... and `|v|` below this (m/s).
const REST_SPEED_M_S: f64 = 1e-3;

/// The oracle's verdict on one realisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Some admissible input keeps `|e| <= e_bound` over the horizon (a witness path).
    Feasible,
    /// No admissible input does (a bounding path leaves the bound).
    Infeasible,
    /// Neither was proven.
    Undecided,
}

/// What decided the verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Proof {
    /// The ceiling path came to rest and the hold at rest is admissible to the end.
    CeilingHold,
    /// The ceiling path stayed inside the bound to the end.
    Ceiling,
    /// The slack path left the bound upwind.
    SlackUpwind,
    /// The full-pull path left the bound downwind.
    PullDownwind,
    /// The DP pass's policy, integrated on the grid, kept the bound (a witness path).
    DpWitness,
    /// The DP pass's viability kernel excludes the initial state on two grids (converged on its
    /// grid; no bounding time).
    DpKernel,
    /// The initial state is outside the bound.
    InitialState,
    /// Nothing proved either verdict.
    None,
}

/// The oracle's answer for one realisation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OracleOutcome {
    /// The verdict.
    pub verdict: Verdict,
    /// What decided it.
    pub proof: Proof,
    /// For an infeasible realisation proven by a bounding path, the time (s) by which every
    /// admissible input has left the bound (its first node outside); `None` otherwise (feasible,
    /// undecided, or infeasible by the DP's kernel).
    pub fail_by_s: Option<f64>,
}

/// The realisation as the oracle integrates it.
struct Setup<'a> {
    gd: &'a [[f64; 2]],
    h: f64,
    n_steps: usize,
    /// Steps wholly before the delay (applied input 0).
    n_before: usize,
    /// Whether step `n_before` straddles the delay (0 before, free after).
    straddle: bool,
    lo: f64,
    hi: f64,
    x_lo: f64,
    x_hi: f64,
    /// The error bound (m): `x_hi - x_d`.
    e_bound: f64,
    y0: [f64; 2],
    ev: &'a Evaluator,
}

/// What the ceiling reads of the stage table, in one pass.
struct StageScan {
    /// The least braking deceleration at full pull over the horizon, drag left out (it only
    /// helps while moving downwind): `A = min (g |lo| - d)`.
    brake: f64,
    /// The last stage point where the hold at rest, `U = -d/g`, is not admissible with
    /// [`HOLD_SPARE_M_S2`] to spare.
    last_bad_stage: Option<usize>,
}

impl<'a> Setup<'a> {
    /// The stage table's scan (eight independent lanes of minima, so the pass vectorises; the
    /// minimum of exact values does not depend on their order).
    fn scan(&self) -> StageScan {
        const W: usize = 8;
        let (lo, hi) = (self.lo, self.hi);
        // Both tests evaluated (`|`, not `||`): no branch, so the pass vectorises.
        let bad =
            |g: f64, d: f64| (d < -g * hi + HOLD_SPARE_M_S2) | (d > -g * lo - HOLD_SPARE_M_S2);
        let mut mins = [f64::INFINITY; W];
        let mut last_bad_stage = None;
        let chunks = self.gd.chunks_exact(W);
        let tail = chunks.remainder();
        for (ci, chunk) in chunks.enumerate() {
            let chunk: &[[f64; 2]; W] = chunk.try_into().unwrap_or(&[[0.0; 2]; W]);
            let mut flags = [false; W];
            for k in 0..W {
                let [g, d] = chunk[k];
                let b = -g * lo - d;
                mins[k] = if b < mins[k] { b } else { mins[k] };
                flags[k] = bad(g, d);
            }
            if flags.iter().fold(false, |a, &f| a | f)
                && let Some(k) = flags.iter().rposition(|&f| f)
            {
                last_bad_stage = Some(ci * W + k);
            }
        }
        let base = self.gd.len() - tail.len();
        for (k, &[g, d]) in tail.iter().enumerate() {
            let b = -g * lo - d;
            if b < mins[0] {
                mins[0] = b;
            }
            if bad(g, d) {
                last_bad_stage = Some(base + k);
            }
        }
        let brake = mins
            .iter()
            .fold(f64::INFINITY, |a, &b| if b < a { b } else { a });
        StageScan {
            brake,
            last_bad_stage,
        }
    }

    /// The realisation `ev` simulates, `None` for an unlimited cable or a sampled-data evaluator.
    fn new(ev: &'a Evaluator) -> Option<Self> {
        let limit = ev.limit();
        if !limit.lo().is_finite() || !limit.hi().is_finite() || ev.is_sampled() {
            return None;
        }
        let ms = ev.metrics_setup();
        let h = ms.step_s;
        let gd = ev.plant().stage_table();
        let n_steps = gd.len().saturating_sub(1) / 2;
        let r = ev.scenario().plant.delay_s / h;
        let on_grid = (r - r.round()).abs() <= 1e-9 * r.round().max(1.0);
        let (n_before, straddle) = if on_grid {
            (r.round() as usize, false)
        } else {
            (r.floor() as usize, true)
        };
        let e_b = ms.fitness.e_bound_m;
        Some(Setup {
            gd,
            h,
            n_steps,
            n_before: n_before.min(n_steps),
            straddle,
            lo: limit.lo(),
            hi: limit.hi(),
            x_lo: ms.setpoint_m - e_b,
            x_hi: ms.setpoint_m + e_b,
            e_bound: e_b,
            y0: ev.initial_state(),
            ev,
        })
    }

    /// One RK4 step of eq. (4) from node `n` with the applied input held at `u`.
    #[inline(always)]
    fn step(&self, n: usize, y: [f64; 2], u: f64) -> [f64; 2] {
        let [x, v] = y;
        let p = self.ev.plant();
        let acc = |v: f64, i: usize| {
            let [g, d] = self.gd[i];
            p.drag_accel(v) + g * u + d
        };
        let (h, hh) = (self.h, 0.5 * self.h);
        let a1 = acc(v, 2 * n);
        let v2 = v + hh * a1;
        let a2 = acc(v2, 2 * n + 1);
        let v3 = v + hh * a2;
        let a3 = acc(v3, 2 * n + 1);
        let v4 = v + h * a3;
        let a4 = acc(v4, 2 * n + 2);
        [
            x + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4),
            v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        ]
    }

    /// The bounding path with the input `u_free` after the delay (`u_straddle` on a step that
    /// straddles it): the first node outside the bound on the side `upwind` (beyond the tolerance),
    /// as a time.
    fn bounding_path(&self, u_free: f64, u_straddle: f64, upwind: bool) -> Option<f64> {
        let mut y = self.y0;
        for n in 0..self.n_steps {
            let u = if n < self.n_before {
                0.0
            } else if n == self.n_before && self.straddle {
                u_straddle
            } else {
                u_free
            };
            y = self.step(n, y, u);
            let out = if upwind {
                y[0] < self.x_lo - PROOF_TOLERANCE_M
            } else {
                y[0] > self.x_hi + PROOF_TOLERANCE_M
            };
            if out || !y[0].is_finite() {
                return Some((n + 1) as f64 * self.h);
            }
        }
        None
    }

    /// The ceiling path at `margin` below the downwind bound: `Ok(proof)` when it stays inside,
    /// `Err(upwind)` with the side it left by.
    fn ceiling(&self, margin: f64, scan: &StageScan) -> Result<Proof, bool> {
        let p = self.ev.plant();
        let cap = self.x_hi - margin;
        let (brake, last_bad_stage) = (scan.brake, scan.last_bad_stage);
        let (k1, k2) = (HOLD_OMEGA_RAD_S.powi(2), 2.0 * HOLD_OMEGA_RAD_S);
        let mut y = self.y0;
        for n in 0..self.n_steps {
            let u = if n < self.n_before {
                0.0
            } else if n == self.n_before && self.straddle {
                if !(self.lo..=self.hi).contains(&0.0) {
                    return Err(true);
                }
                0.0
            } else {
                let [x, v] = y;
                let stop = if v <= 0.0 {
                    0.0
                } else if brake > 0.0 {
                    v * v / (2.0 * brake)
                } else {
                    f64::INFINITY
                };
                if x + stop < cap {
                    self.hi
                } else {
                    if (x - cap).abs() < REST_OFFSET_M
                        && v.abs() < REST_SPEED_M_S
                        && last_bad_stage.is_none_or(|b| b < 2 * n)
                    {
                        return Ok(Proof::CeilingHold);
                    }
                    let [g, d] = self.gd[2 * n + 1];
                    // The PD, or the deceleration that stops the UAV at the ceiling if larger.
                    let stop_at_cap = if v > 0.0 {
                        v * v / (2.0 * (cap - x).max(REST_OFFSET_M))
                    } else {
                        0.0
                    };
                    // Compare and keep (the lanes' select; `f64::min` leaves ties of zeros open).
                    let (pd, lim) = (-k1 * (x - cap) - k2 * v, -stop_at_cap);
                    let want = if pd < lim { pd } else { lim };
                    ((want - p.drag_accel(v) - d) / g).clamp(self.lo, self.hi)
                }
            };
            y = self.step(n, y, u);
            if y[0].is_nan() || y[0] > self.x_hi - PROOF_TOLERANCE_M {
                return Err(false);
            }
            if y[0] < self.x_lo + PROOF_TOLERANCE_M {
                return Err(true);
            }
        }
        Ok(Proof::Ceiling)
    }
}

/// The oracle bound of the realisation `ev` simulates (its plant, delay, cable limits, initial
/// state and error bound). `None` for an unlimited cable (any input is admissible, so the bound
/// can always be kept once the input acts) or a sampled-data evaluator.
pub fn oracle(ev: &Evaluator) -> Option<OracleOutcome> {
    let s = Setup::new(ev)?;
    Some(decide(&s, &s.scan(), None))
}

/// The verdict of `s` (stage table read into `scan`); `first` is the ceiling path at the first
/// margin when it was already integrated (the lane pass), computed here otherwise.
fn decide(s: &Setup<'_>, scan: &StageScan, first: Option<Result<Proof, bool>>) -> OracleOutcome {
    let e_b = s.e_bound;
    let out = |verdict, proof, fail_by_s| OracleOutcome {
        verdict,
        proof,
        fail_by_s,
    };
    if !(s.x_lo..=s.x_hi).contains(&s.y0[0]) {
        return out(Verdict::Infeasible, Proof::InitialState, Some(0.0));
    }
    let mut left_upwind = false;
    let mut left_downwind = false;
    for (k, margin) in CEILING_MARGINS_M.into_iter().enumerate() {
        let path = match first {
            Some(r) if k == 0 => r,
            _ => s.ceiling(margin.min(0.5 * e_b), scan),
        };
        match path {
            Ok(proof) => return out(Verdict::Feasible, proof, None),
            Err(true) => left_upwind = true,
            Err(false) => left_downwind = true,
        }
    }
    if left_upwind && let Some(t) = s.bounding_path(s.hi, s.hi.max(0.0), true) {
        return out(Verdict::Infeasible, Proof::SlackUpwind, Some(t));
    }
    if left_downwind && let Some(t) = s.bounding_path(s.lo, s.lo.min(0.0), false) {
        return out(Verdict::Infeasible, Proof::PullDownwind, Some(t));
    }
    match dp::decide(s) {
        dp::DpVerdict::Witness => out(Verdict::Feasible, Proof::DpWitness, None),
        dp::DpVerdict::Excluded => out(Verdict::Infeasible, Proof::DpKernel, None),
        dp::DpVerdict::Open => out(Verdict::Undecided, Proof::None, None),
    }
}
