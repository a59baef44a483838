//! Lane-batched fitness: many candidates of one controller simulated in lockstep SIMD lanes.
//!
//! [`Evaluator::fitness_batch`] computes, for a slice of controller specs, exactly the fitness
//! [`Evaluator::fitness_of`] returns for each: the same closed loop (plant (4), RTDC (8)/(12) or
//! RC, cable limit as anti-windup, the fitness observer with its early stop) integrated with the
//! same ETDRK4/RK4 step, operation for operation, so every lane gives the scalar driver's value
//! (tested to be equal bit for bit, see `tests/lanes.rs`). The SIMD width is chosen at run time
//! ([`LaneWidth::Auto`]: 8 f64 lanes with AVX-512, 4 with AVX2, 1 otherwise) through `pulp`.
//!
//! A step is one long dependency chain (four RK stages, each waiting for the last), so one vector
//! of candidates can leave the core waiting on latencies. Where that was measured to cost time,
//! the kernel runs two or four independent vectors side by side, operation by operation
//! (`group::Two`): two 4-lane vectors with AVX2 (8 candidates in flight), four scalar candidates
//! without SIMD, one 8-lane vector with AVX-512 (where a second one measured slower). Each lane
//! still does its candidate's operations in the scalar driver's order, so its numbers do not
//! change. See `docs/performance.md`, section 3, for the measurements.
//!
//! Lanes do not wait for each other: a lane whose run fails (error bound, divergence) or
//! completes hands in its result and takes the next candidate at once, so early stopping saves
//! time in a batch too. Each lane keeps its own step index: the signal table is gathered per lane;
//! the delay line is one ring buffer of lane vectors indexed by the batch's global step, so every
//! lane's delayed reads sit in the same slot and need no gather. The Hermite value at the middle
//! of each interval is computed once, when the derivative at its end node is known, into a
//! third ring that both delays read. Reads before a lane's own `t = 0` take the zero history: for
//! a filter law (whose input is `+0` at and before `t = 0`) by zeroing the lane's slots at refill
//! and the interval that straddles its `t = 0` at its first step, so that the hot loop needs no
//! history masks; for the algebraic RC by masks. (Masks for every law are as exact; measured on
//! the tuner's path they were slower, see docs/performance.md, section 3.)
//!
//! A candidate may carry a fitness cap ([`Evaluator::fitness_batch_capped`], the lane form of
//! [`Evaluator::fitness_capped_of`]): its lane hands in the partial sum once the sum passes the
//! cap. Candidates are claimed from a [`BatchQueue`], one relaxed atomic add each; several threads
//! can drain one queue together ([`Evaluator::fitness_batch_shared`]), and which thread or lane
//! runs a candidate does not change its value.
//!
//! The kernel applies when the simulation has the regular step shape
//! ([`tautline_dynamics::ContinuousSim::lane_plan`]: RK4, continuous controller model, delays on the
//! grid), the drag is the signed form and the cable bounds satisfy `lo < hi`, `lo <= 0 <= hi` (a
//! scenario with a minimum tension above 0 does not); otherwise every candidate goes through the scalar
//! driver, so `fitness_batch` always returns the scalar values. RTDC, RC and the algebraic RC
//! (`K2 < K2_ALGEBRAIC_S`, where the law is `u = clamp(K1 (Kd e' + Kp e + Ki I))`) each get their
//! own instance of the kernel.

pub(crate) mod group;
pub(crate) mod samples;

use core::sync::atomic::{AtomicUsize, Ordering};

use group::{One, Two};
use pulp::{Simd, WithSimd};
use serde::{Deserialize, Serialize};
use tautline_dynamics::lane::{self, Lanes, Scalar};
use tautline_dynamics::{EtdCoefficients, LanePlan, Outcome, Workspace};
use tautline_model::drag::DragForm;

use crate::controllers::{Rc, Rtdc};
use crate::error::ControlError;
use crate::eval::Evaluator;
use crate::law::{self, LawConsts, RcLaw, RtdcLaw};
use crate::metrics::{FitnessConstants, Metrics, MetricsObserver, MetricsSetup};
use crate::params::ControllerSpec;
use crate::plant::InputLimit;

/// The SIMD width of the lane-batched evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LaneWidth {
    /// The widest this CPU supports (AVX-512: 8 lanes, AVX2: 4, else 1).
    #[default]
    Auto,
    /// One lane (the same kernel without SIMD).
    Scalar,
    /// 4 f64 lanes (x86-64-v3: AVX2 + FMA; FMA is never used, so results match the scalar path).
    Avx2,
    /// 8 f64 lanes (x86-64-v4: AVX-512).
    Avx512,
}

impl LaneWidth {
    /// Parses `auto`, `scalar`, `avx2`, `avx512`, in any case (like every enum value of the
    /// command lines: `AVX2` is `avx2`), surrounding blanks ignored.
    pub fn parse(text: &str) -> Result<Self, ControlError> {
        match text.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "scalar" => Ok(Self::Scalar),
            "avx2" => Ok(Self::Avx2),
            "avx512" => Ok(Self::Avx512),
            _ => Err(ControlError::UnknownLaneWidth {
                name: text.to_string(),
            }),
        }
    }

    /// [`LaneWidth::parse`], refusing a width this CPU lacks: the `--lanes` flag of the command
    /// lines.
    pub fn parse_available(text: &str) -> Result<Self, ControlError> {
        let w = Self::parse(text)?;
        w.resolved()?;
        Ok(w)
    }

    /// The name `parse` accepts.
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Scalar => "scalar",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
        }
    }

    /// f64 lanes of one SIMD vector of this width on this CPU (`Auto` resolved), or an error
    /// naming the width when the CPU lacks the instructions. (The kernel may run several vectors
    /// at once: [`BatchStats::lanes`] counts the candidates in flight.)
    pub fn lanes(self) -> Result<usize, ControlError> {
        Ok(match self.resolve()? {
            Resolved::Scalar => 1,
            #[cfg(target_arch = "x86_64")]
            Resolved::V3(_) => 4,
            #[cfg(target_arch = "x86_64")]
            Resolved::V4(_) => 8,
        })
    }

    /// The concrete width this one runs at on this CPU (`Auto` resolved to `Scalar`, `Avx2` or
    /// `Avx512`), or an error naming the width when the CPU lacks the instructions.
    pub fn resolved(self) -> Result<Self, ControlError> {
        Ok(match self.resolve()? {
            Resolved::Scalar => Self::Scalar,
            #[cfg(target_arch = "x86_64")]
            Resolved::V3(_) => Self::Avx2,
            #[cfg(target_arch = "x86_64")]
            Resolved::V4(_) => Self::Avx512,
        })
    }

    pub(crate) fn resolve(self) -> Result<Resolved, ControlError> {
        #[cfg(target_arch = "x86_64")]
        {
            use pulp::x86::{V3, V4};
            let unavailable = |w: LaneWidth| ControlError::LaneWidthUnavailable { width: w.name() };
            match self {
                Self::Auto => Ok(match (V4::try_new(), V3::try_new()) {
                    (Some(v4), _) => Resolved::V4(v4),
                    (None, Some(v3)) => Resolved::V3(v3),
                    _ => Resolved::Scalar,
                }),
                Self::Scalar => Ok(Resolved::Scalar),
                Self::Avx2 => V3::try_new()
                    .map(Resolved::V3)
                    .ok_or_else(|| unavailable(self)),
                Self::Avx512 => V4::try_new()
                    .map(Resolved::V4)
                    .ok_or_else(|| unavailable(self)),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        match self {
            Self::Auto | Self::Scalar => Ok(Resolved::Scalar),
            _ => Err(ControlError::LaneWidthUnavailable { width: self.name() }),
        }
    }
}

#[derive(Clone, Copy)]
pub(crate) enum Resolved {
    Scalar,
    #[cfg(target_arch = "x86_64")]
    V3(pulp::x86::V3),
    #[cfg(target_arch = "x86_64")]
    V4(pulp::x86::V4),
}

/// What a batch did, for benchmarks and reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct BatchStats {
    /// Candidates in flight: the width's SIMD lanes times the vectors interleaved (8 with
    /// AVX-512 or AVX2, 4 without SIMD; 0 when no candidate took the lane path).
    pub lanes: usize,
    /// Candidates simulated in lanes.
    pub lane_candidates: usize,
    /// Candidates that went through the scalar driver instead.
    pub scalar_candidates: usize,
    /// Candidates that failed at `t = 0` (error bound or divergence before the first step), scored
    /// without a simulation.
    pub failed_at_start: usize,
    /// Lane steps taken (`lanes x` batch steps): the work including idle lanes at the tail.
    pub lane_steps: u64,
    /// Candidate steps simulated (useful work).
    pub candidate_steps: u64,
}

/// The most candidates in flight of any kernel instance (checked at compile time in `body`).
const MAX_LANES: usize = 8;

/// Scenario data shared by every lane.
#[derive(Clone, Copy)]
struct Shared<'a> {
    plan: LanePlan,
    /// `[g, d]` at stage-grid point `2 n + k`.
    gd: &'a [[f64; 2]],
    neg_c: f64,
    lo: f64,
    hi: f64,
    setpoint_m: f64,
    y0: [f64; 2],
    fit: FitnessConstants,
    /// The horizon (s) as the metrics read it.
    horizon_s: f64,
}

impl Shared<'_> {
    /// The set-point and the cable bounds as [`crate::law`] reads them, on one scalar lane.
    fn consts(&self) -> LawConsts<Scalar> {
        law::scalar_consts(self.lo, self.hi, self.setpoint_m)
    }
}

/// One candidate's controller, as the lane kernel consumes it: the precomputed constants of
/// [`Rtdc`] or [`Rc`] (identical values, so identical arithmetic).
trait LaneLaw: Copy + Send + Sync {
    /// Per-lane constants, in the order `set_lane` writes them.
    const N: usize;
    /// This law for `spec`, or `None` when `spec` takes another kernel.
    fn from_spec(
        spec: &ControllerSpec,
        setpoint_m: f64,
        limit: InputLimit,
        h_s: f64,
    ) -> Option<Self>;
    /// The constants of this candidate.
    fn constants(&self) -> [f64; 8];
    /// The filter's decay rate `a` (1/s).
    fn rate(&self) -> f64;
    /// The filter's rate blend weight.
    fn rate_weight(&self) -> f64;

    /// `(e, du)`: the controller right-hand side (`I' = e`, `u'` frozen at a bound).
    #[allow(
        clippy::too_many_arguments,
        reason = "mirrors the scalar driver's stage helper operation for operation"
    )]
    fn rhs<S: Lanes>(
        s: S,
        k: &[S::V; 8],
        c: &LawConsts<S>,
        x: S::V,
        v: S::V,
        i: S::V,
        u: S::V,
        w: S::V,
    ) -> (S::V, S::V);

    /// True when the commanded input is the (clamped) filter state `u`; false for the algebraic
    /// RC, whose input is `clamp(drive)` and whose `u` state stays 0.
    const FILTER: bool = true;

    /// The commanded input at `t = 0` (zero controller state).
    fn output0(&self, sh: &Shared<'_>) -> f64 {
        let _ = self;
        law::clamp(Scalar, &sh.consts(), 0.0)
    }

    /// The algebraic law's drive `K1 (Kd e' + Kp e + Ki I)` (used only when `FILTER` is false).
    #[inline(always)]
    fn drive<S: Lanes>(s: S, k: &[S::V; 8], c: &LawConsts<S>, x: S::V, v: S::V, i: S::V) -> S::V {
        let _ = (s, k, x, v, i);
        c.zero
    }

    /// The slow-manifold rate of the filter output (see [`crate::exact_rate_weight`]).
    #[allow(
        clippy::too_many_arguments,
        reason = "mirrors the scalar driver's stage helper operation for operation"
    )]
    fn slow_rate<S: Lanes>(
        s: S,
        k: &[S::V; 8],
        c: &LawConsts<S>,
        x: S::V,
        v: S::V,
        dv: S::V,
        dw: S::V,
    ) -> S::V;
}

/// RTDC constants: alpha, beta, gamma, -gamma, K, K/(gamma + K).
impl LaneLaw for Rtdc {
    const N: usize = 6;
    fn from_spec(spec: &ControllerSpec, sp: f64, limit: InputLimit, h: f64) -> Option<Self> {
        match spec {
            ControllerSpec::Rtdc(p) => Some(Rtdc::new(*p, sp, limit, h)),
            ControllerSpec::Rc(_) => None,
        }
    }
    fn constants(&self) -> [f64; 8] {
        let a = self.gamma + self.k;
        [
            self.alpha,
            self.beta,
            self.gamma,
            -self.gamma,
            self.k,
            self.k / a,
            0.0,
            0.0,
        ]
    }
    fn rate(&self) -> f64 {
        self.gamma + self.k
    }
    fn rate_weight(&self) -> f64 {
        self.rate_weight
    }
    #[inline(always)]
    fn rhs<S: Lanes>(
        s: S,
        k: &[S::V; 8],
        c: &LawConsts<S>,
        x: S::V,
        v: S::V,
        i: S::V,
        u: S::V,
        w: S::V,
    ) -> (S::V, S::V) {
        law::rtdc_rhs(s, c, &rtdc_law::<S>(k), x, v, i, u, s.mul_f64s(k[2], w))
    }
    #[inline(always)]
    fn slow_rate<S: Lanes>(
        s: S,
        k: &[S::V; 8],
        c: &LawConsts<S>,
        x: S::V,
        v: S::V,
        dv: S::V,
        dw: S::V,
    ) -> S::V {
        law::rtdc_slow_rate(s, c, &rtdc_law::<S>(k), x, v, dv, s.mul_f64s(k[2], dw))
    }
}

/// The RTDC law of the lane constants `[alpha, beta, gamma, -gamma, K, K/(gamma + K), ..]`.
#[inline(always)]
fn rtdc_law<S: Lanes>(k: &[S::V; 8]) -> RtdcLaw<S::V> {
    RtdcLaw {
        alpha: k[0],
        beta: k[1],
        neg_gamma: k[3],
        k: k[4],
        k_over_rate: k[5],
    }
}

/// The RC law of the lane constants `[-Kd, Kp, Ki, K1, 1/K2, ..]`.
#[inline(always)]
fn rc_law<S: Lanes>(k: &[S::V; 8]) -> RcLaw<S::V> {
    RcLaw {
        neg_kd: k[0],
        kp: k[1],
        ki: k[2],
        k1: k[3],
        inv_k2: k[4],
    }
}

/// RC constants: -Kd, Kp, Ki, K1, 1/K2.
impl LaneLaw for Rc {
    const N: usize = 5;
    fn from_spec(spec: &ControllerSpec, sp: f64, limit: InputLimit, h: f64) -> Option<Self> {
        match spec {
            ControllerSpec::Rc(p) if !p.is_algebraic() => Some(Rc::new(*p, sp, limit, h)),
            _ => None,
        }
    }
    fn constants(&self) -> [f64; 8] {
        [
            -self.kd,
            self.kp,
            self.ki,
            self.k1,
            self.inv_k2,
            0.0,
            0.0,
            0.0,
        ]
    }
    fn rate(&self) -> f64 {
        self.inv_k2
    }
    fn rate_weight(&self) -> f64 {
        self.rate_weight
    }
    #[inline(always)]
    fn rhs<S: Lanes>(
        s: S,
        k: &[S::V; 8],
        c: &LawConsts<S>,
        x: S::V,
        v: S::V,
        i: S::V,
        u: S::V,
        _w: S::V,
    ) -> (S::V, S::V) {
        law::rc_rhs(s, c, &rc_law::<S>(k), x, v, i, u)
    }
    #[inline(always)]
    fn slow_rate<S: Lanes>(
        s: S,
        k: &[S::V; 8],
        c: &LawConsts<S>,
        x: S::V,
        v: S::V,
        dv: S::V,
        _dw: S::V,
    ) -> S::V {
        law::rc_slow_rate(s, c, &rc_law::<S>(k), x, v, dv)
    }
}

/// The RC with `K2 < K2_ALGEBRAIC_S`: `u = clamp(K1 (Kd e' + Kp e + Ki I))`, no filter state.
#[derive(Clone, Copy)]
struct RcAlgebraic(Rc);

impl LaneLaw for RcAlgebraic {
    const N: usize = 4;
    fn from_spec(spec: &ControllerSpec, sp: f64, limit: InputLimit, h: f64) -> Option<Self> {
        match spec {
            ControllerSpec::Rc(p) if p.is_algebraic() => {
                Some(RcAlgebraic(Rc::new(*p, sp, limit, h)))
            }
            _ => None,
        }
    }
    const FILTER: bool = false;
    fn constants(&self) -> [f64; 8] {
        let r = &self.0;
        [-r.kd, r.kp, r.ki, r.k1, 0.0, 0.0, 0.0, 0.0]
    }
    fn rate(&self) -> f64 {
        0.0
    }
    fn rate_weight(&self) -> f64 {
        1.0
    }
    fn output0(&self, sh: &Shared<'_>) -> f64 {
        let c = sh.consts();
        let drive = law::rc_drive(Scalar, &c, &self.0.law(), sh.y0[0], sh.y0[1], 0.0);
        law::clamp(Scalar, &c, drive)
    }
    #[inline(always)]
    fn drive<S: Lanes>(s: S, k: &[S::V; 8], c: &LawConsts<S>, x: S::V, v: S::V, i: S::V) -> S::V {
        law::rc_drive(s, c, &rc_law::<S>(k), x, v, i)
    }
    #[inline(always)]
    fn rhs<S: Lanes>(
        s: S,
        _k: &[S::V; 8],
        c: &LawConsts<S>,
        x: S::V,
        _v: S::V,
        _i: S::V,
        _u: S::V,
        _w: S::V,
    ) -> (S::V, S::V) {
        (law::error(s, c, x), c.zero)
    }
    #[inline(always)]
    fn slow_rate<S: Lanes>(
        s: S,
        k: &[S::V; 8],
        c: &LawConsts<S>,
        x: S::V,
        v: S::V,
        dv: S::V,
        dw: S::V,
    ) -> S::V {
        <Rc as LaneLaw>::slow_rate(s, k, c, x, v, dv, dw)
    }
}

/// The commanded input of a law at a stage.
#[allow(
    clippy::too_many_arguments,
    reason = "mirrors the scalar driver's stage helper operation for operation"
)]
#[inline(always)]
fn output<S: Lanes, L: LaneLaw>(
    s: S,
    k: &[S::V; 8],
    c: &LawConsts<S>,
    x: S::V,
    v: S::V,
    i: S::V,
    u: S::V,
) -> S::V {
    if L::FILTER {
        law::clamp(s, c, u)
    } else {
        law::clamp(s, c, L::drive(s, k, c, x, v, i))
    }
}

/// Where a kernel run takes its candidates and hands in their fitness.
trait Feed<'s, L> {
    /// True for a feed of realisations (each candidate its own [`samples::Scene`], its
    /// [`Metrics`] handed in through `put_metrics`); false for candidates on the kernel's shared
    /// scenario, whose fitness is handed in through `put`. A constant: the kernel's code for the
    /// other kind is compiled out.
    const SAMPLES: bool = false;
    /// The next candidate of this kernel: its index, its law and its fitness cap (see
    /// [`Evaluator::fitness_capped_of`]); `None` ends the run once the lanes drain.
    fn next(&mut self) -> Option<(usize, L, f64)>;
    /// The fitness of candidate `j`.
    fn put(&mut self, j: usize, fitness: f64);
    /// Candidate `j` fails at `t = 0` (scored `fitness` without a simulation).
    fn put_failed_at_start(&mut self, j: usize, fitness: f64) {
        self.put(j, fitness);
    }
    /// The realisation of candidate `j` (feeds of realisations only).
    fn scene(&self, j: usize) -> Option<samples::Scene<'s>> {
        let _ = j;
        None
    }
    /// The metrics of candidate `j` (feeds of realisations only).
    fn put_metrics(&mut self, j: usize, m: Metrics) {
        let _ = (j, m);
    }
}

/// Candidates claimed from a [`BatchQueue`] while they take law `L`; the first one that takes
/// another law is left in `pending` for the next kernel run.
struct ClaimFeed<'a, P: FnMut(usize, f64)> {
    specs: &'a [ControllerSpec],
    caps: &'a [f64],
    queue: &'a BatchQueue,
    pending: &'a mut Option<usize>,
    setpoint_m: f64,
    limit: InputLimit,
    h_s: f64,
    put: P,
}

impl<L: LaneLaw, P: FnMut(usize, f64)> Feed<'_, L> for ClaimFeed<'_, P> {
    fn next(&mut self) -> Option<(usize, L, f64)> {
        let j = self.pending.take().or_else(|| self.queue.claim())?;
        match L::from_spec(&self.specs[j], self.setpoint_m, self.limit, self.h_s) {
            Some(law) => Some((j, law, self.caps[j])),
            None => {
                *self.pending = Some(j);
                None
            }
        }
    }
    fn put(&mut self, j: usize, fitness: f64) {
        (self.put)(j, fitness)
    }
}

/// One lane-batched run over the candidates of `feed`.
struct Kernel<'a, L: LaneLaw, F: Feed<'a, L>> {
    shared: Shared<'a>,
    feed: &'a mut F,
    _law: core::marker::PhantomData<L>,
}

/// The Hermite read at a step's midpoint: `(w0 u_a + w1 u_b) + (w2 du_a + w3 du_b)`, `b = a + 1`.
#[inline(always)]
fn hermite_mid<S: Lanes>(
    s: S,
    mw: &[S::V; 4],
    ub: &[S::V],
    dub: &[S::V],
    a: usize,
    mask: usize,
) -> S::V {
    let b = (a + 1) & mask;
    lane::hermite(s, mw, ub[a], ub[b], dub[a], dub[b])
}

/// Zeroes, in `mid`, the lanes whose candidate starts at global step `g`: the interval
/// `[g - 1, g]` lies before their `t = 0` (the history value is 0). Out of line: it runs once per
/// refill, and inlined it would sit in the hot loop.
#[cold]
#[inline(never)]
fn history_before_start<S: Lanes>(
    mid: &mut S::V,
    cand: [usize; MAX_LANES],
    start: [usize; MAX_LANES],
    g: usize,
) {
    for l in 0..S::LANES {
        if cand[l] != usize::MAX && start[l] == g {
            S::set(mid, l, 0.0);
        }
    }
}

/// The half-step stage state `y + (h/2) y'` (ETD form `e2 u + q N` for the filter state).
#[allow(
    clippy::too_many_arguments,
    reason = "mirrors the scalar driver's stage helper operation for operation"
)]
#[inline(always)]
fn half_step<S: Lanes>(
    s: S,
    hh: S::V,
    q0: S::V,
    etd: &EtdV<S>,
    y: [S::V; 5],
    d: [S::V; 5],
) -> [S::V; 5] {
    let [x, v, i, u, w] = y;
    let [dx, dv, de, n, dw] = d;
    [
        lane::axpy(s, x, hh, dx),
        lane::axpy(s, v, hh, dv),
        lane::etd_half(s, i, q0, de),
        lane::etd_half(s, s.mul_f64s(etd.e2, u), etd.q, n),
        lane::axpy(s, w, hh, dw),
    ]
}

/// A later stage's controller derivatives `(e, N, W')` at stage state `y` (`N = u' + a u`).
#[allow(
    clippy::too_many_arguments,
    reason = "mirrors the scalar driver's stage helper operation for operation"
)]
#[inline(always)]
fn later_stage<S: Lanes, L: LaneLaw>(
    s: S,
    k: &[S::V; 8],
    c: &LawConsts<S>,
    rate: S::V,
    y: [S::V; 5],
    um: S::V,
) -> (S::V, S::V, S::V) {
    let [x, v, i, u, w] = y;
    let (e, du) = L::rhs(s, k, c, x, v, i, u, w);
    let n = s.add_f64s(du, s.mul_f64s(rate, u));
    let dw = s.sub_f64s(output::<S, L>(s, k, c, x, v, i, u), um);
    (e, n, dw)
}

/// Per-lane ETD coefficients of the filter state `u` (state `I` has rate 0: classic RK4 weights).
#[derive(Clone, Copy)]
struct EtdV<S: Lanes> {
    e: S::V,
    e2: S::V,
    q: S::V,
    f1: S::V,
    f2x2: S::V,
    f3: S::V,
    rate: S::V,
    wt: S::V,
    one_minus_wt: S::V,
}

/// The kernel on one vector of the width (AVX-512: 8 candidates in flight).
struct Single<K>(K);
/// The kernel on two vectors side by side (AVX2: 8 candidates in flight).
struct Pair<K>(K);
/// The kernel on four one-lane vectors side by side (no SIMD: 4 candidates in flight).
struct Quad<K>(K);

impl<'a, L: LaneLaw, F: Feed<'a, L>> WithSimd for Single<Kernel<'a, L, F>> {
    type Output = BatchStats;
    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) -> BatchStats {
        self.0.body(One(s))
    }
}

impl<'a, L: LaneLaw, F: Feed<'a, L>> WithSimd for Pair<Kernel<'a, L, F>> {
    type Output = BatchStats;
    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) -> BatchStats {
        self.0.body(Two(One(s)))
    }
}

impl<'a, L: LaneLaw, F: Feed<'a, L>> WithSimd for Quad<Kernel<'a, L, F>> {
    type Output = BatchStats;
    #[inline(always)]
    fn with_simd<S: Simd>(self, s: S) -> BatchStats {
        self.0.body(Two(Two(One(s))))
    }
}

/// The constants of one kernel run: the shared scenario, and the step's constants as lane vectors.
#[derive(Clone, Copy)]
struct RunConsts<'a, S: Lanes> {
    shared: Shared<'a>,
    z: S::V,
    /// The ETD coefficients of rate 0 (state `I`: classic RK4 weights), and as vectors.
    plain: EtdCoefficients,
    q0: S::V,
    f1_0: S::V,
    f2x2_0: S::V,
    f3_0: S::V,
    /// `h`, `h/2` and `h/6`.
    hv: S::V,
    hhv: S::V,
    s6: S::V,
    /// The Hermite weights at a step's midpoint.
    mw: [S::V; 4],
    /// `tau_max / h`.
    nh_m: S::V,
    /// The steps of a whole run.
    n_end: S::V,
    /// The divergence bound.
    qb: S::V,
    /// The fitness's error bound and weight.
    eb: S::V,
    ke: S::V,
    /// The shared scenario's initial state is finite and inside the divergence bound.
    y0_ok: bool,
    /// The shared scenario's initial error is NaN or past the error bound.
    fails0: bool,
    acc_c: samples::AccConsts<S>,
}

impl<'a, S: Lanes> RunConsts<'a, S> {
    #[inline(always)]
    fn new(s: S, shared: Shared<'a>) -> Self {
        let p = shared.plan;
        let h = p.h_s;
        let plain = EtdCoefficients::plain(h);
        let fit = shared.fit;
        let y0 = shared.y0;
        let e0 = shared.setpoint_m - y0[0];
        Self {
            shared,
            z: s.splat_f64s(0.0),
            plain,
            q0: s.splat_f64s(plain.q),
            f1_0: s.splat_f64s(plain.f1),
            f2x2_0: s.splat_f64s(plain.f2x2),
            f3_0: s.splat_f64s(plain.f3),
            hv: s.splat_f64s(h),
            hhv: s.splat_f64s(0.5 * h),
            s6: s.splat_f64s(h / 6.0),
            mw: p.mid_weights.map(|x| s.splat_f64s(x)),
            nh_m: s.splat_f64s(p.tau_max_steps as f64),
            n_end: s.splat_f64s(p.n_steps as f64),
            qb: s.splat_f64s(p.divergence_bound),
            eb: s.splat_f64s(fit.e_bound_m),
            ke: s.splat_f64s(fit.k_e),
            y0_ok: y0
                .iter()
                .all(|v| v.is_finite() && v.abs() <= p.divergence_bound),
            fails0: e0.is_nan() || e0.abs() > fit.e_bound_m,
            acc_c: samples::AccConsts::new(s, h, shared.horizon_s),
        }
    }
}

/// The lanes' candidates: each one's law constants and state, one vector per quantity (lane `l`
/// of each belongs to candidate `cand[l]`; `usize::MAX` marks an idle lane). The step reads and
/// writes these vectors in memory (a refill writes them lane by lane), so they are laid out in
/// declaration order from a cache-line boundary: no vector straddles two lines.
#[repr(C, align(64))]
struct LaneState<S: Lanes> {
    /// The law's constants ([`LaneLaw::constants`]).
    k: [S::V; 8],
    etd: EtdV<S>,
    /// The state `(x, v, I, u, W)` at the lane's current node.
    x: S::V,
    v: S::V,
    i: S::V,
    u: S::V,
    w: S::V,
    /// The delayed inputs `u(t - tau)` and `u(t - tau_max)` at the node.
    ud0: S::V,
    um0: S::V,
    /// The fitness sum so far.
    sum: S::V,
    /// The nodes the lane's run has done.
    nf: S::V,
    /// 1 for a lane with a candidate, 0 for an idle one.
    active: S::V,
    /// `[g, d]` at the node.
    g0: S::V,
    d0: S::V,
    /// The fitness cap (`inf` for none).
    capv: S::V,
    /// The global step at which each lane's candidate started.
    start: [usize; MAX_LANES],
    cand: [usize; MAX_LANES],
    /// Set by a refill: the interval ending at a new lane's `t = 0` must read as history.
    fresh: bool,
    /// Some active lane's filter is slow enough that its rate blend weight is exactly 1 (its
    /// Hermite derivative is then `du1` itself). Rare in a tuning; without such a lane the
    /// select in `stage1` would always take the blend.
    any_plain: bool,
    stats: BatchStats,
}

impl<S: Lanes> LaneState<S> {
    /// Every lane idle.
    #[inline(always)]
    fn new(z: S::V) -> Self {
        let lanes = S::LANES;
        Self {
            k: [z; 8],
            etd: EtdV::<S> {
                e: z,
                e2: z,
                q: z,
                f1: z,
                f2x2: z,
                f3: z,
                rate: z,
                wt: z,
                one_minus_wt: z,
            },
            x: z,
            v: z,
            i: z,
            u: z,
            w: z,
            ud0: z,
            um0: z,
            sum: z,
            nf: z,
            active: z,
            g0: z,
            d0: z,
            capv: z,
            start: [0usize; MAX_LANES],
            cand: [usize::MAX; MAX_LANES],
            fresh: false,
            any_plain: false,
            stats: BatchStats {
                lanes,
                ..BatchStats::default()
            },
        }
    }

    /// Lane `l` takes a candidate of law `law` and fitness cap `cap` on scenario `sh`, at its
    /// `t = 0`: its constants, its ETD coefficients (step `h`; `plain` for rate 0), its initial
    /// state.
    #[inline(always)]
    fn place<L: LaneLaw>(
        &mut self,
        l: usize,
        law: &L,
        sh: &Shared<'_>,
        cap: f64,
        plain: EtdCoefficients,
    ) {
        let kc = law.constants();
        for (m, kv) in self.k.iter_mut().enumerate().take(L::N) {
            S::set(kv, l, kc[m]);
        }
        let a = law.rate();
        let ec = if a != 0.0 {
            EtdCoefficients::new(a, sh.plan.h_s)
        } else {
            plain
        };
        let etd = &mut self.etd;
        S::set(&mut etd.e, l, ec.e);
        S::set(&mut etd.e2, l, ec.e2);
        S::set(&mut etd.q, l, ec.q);
        S::set(&mut etd.f1, l, ec.f1);
        S::set(&mut etd.f2x2, l, ec.f2x2);
        S::set(&mut etd.f3, l, ec.f3);
        S::set(&mut etd.rate, l, a);
        let wt = law.rate_weight();
        S::set(&mut etd.wt, l, wt);
        S::set(&mut etd.one_minus_wt, l, 1.0 - wt);
        let y0 = sh.y0;
        S::set(&mut self.x, l, y0[0]);
        S::set(&mut self.v, l, y0[1]);
        S::set(&mut self.i, l, 0.0);
        S::set(&mut self.u, l, 0.0);
        S::set(&mut self.w, l, 0.0);
        S::set(&mut self.ud0, l, 0.0);
        S::set(&mut self.um0, l, 0.0);
        S::set(&mut self.sum, l, 0.0);
        S::set(&mut self.nf, l, 0.0);
        S::set(&mut self.g0, l, sh.gd[0][0]);
        S::set(&mut self.d0, l, sh.gd[0][1]);
        S::set(&mut self.active, l, 1.0);
        S::set(
            &mut self.capv,
            l,
            if cap.is_nan() { f64::INFINITY } else { cap },
        );
    }

    /// The first global step at which some active lane would run past its horizon (`n_steps`
    /// steps a run): every lane is handed in at its last step at the latest, so reaching it is a
    /// bug in the kernel (a lost attention flag), which must not turn into an endless loop.
    #[inline(always)]
    fn horizon(&self, n_steps: usize) -> usize {
        (0..S::LANES)
            .filter(|&l| self.cand[l] != usize::MAX)
            .map(|l| self.start[l] + n_steps)
            .min()
            .unwrap_or(usize::MAX)
    }

    /// True when some active lane's rate blend weight is exactly 1 (see `any_plain`).
    #[inline(always)]
    fn plain_rate(&self) -> bool {
        (0..S::LANES).any(|l| self.cand[l] != usize::MAX && S::get(&self.etd.wt, l) == 1.0)
    }
}

/// The lanes' scenario: the shared one for a feed of candidates; for a feed of realisations
/// each lane's own, with its table, plant delay, metrics setup and accumulators (unused, and
/// compiled out, for a feed of candidates). Kept apart from [`LaneState`], whose lanes a refill
/// writes one by one: for a feed of candidates nothing here is written per lane, so the
/// compiler keeps these constants in registers.
struct SampleLanes<'a, S: Lanes> {
    /// The set-point and the cable bounds.
    c: LawConsts<S>,
    /// The drag's `-c`.
    neg_c: S::V,
    /// `tau / h`.
    nh_t: S::V,
    tabs: [&'a [[f64; 2]]; MAX_LANES],
    rt_l: [usize; MAX_LANES],
    setups: [Option<MetricsSetup>; MAX_LANES],
    acc: samples::Acc<S>,
}

/// The delay line: rings of lane vectors indexed by the batch's global step (`& mask`).
struct DelayLine<S: Lanes> {
    /// The commanded input at each node.
    ub: Vec<S::V>,
    /// Its Hermite derivative at each node.
    dub: Vec<S::V>,
    /// The Hermite value at the middle of each interval `[j, j + 1]` of the delay line, computed
    /// once when node `j + 1` gets its derivative: both delays read the same intervals.
    umid: Vec<S::V>,
    mask: usize,
}

/// What a step leaves for the hand-in of the lanes that need attention. (Passed to the hand-in by
/// value: its lanes are read one by one there, and the copy keeps the step's own values in
/// registers.)
#[derive(Clone, Copy)]
struct StepEnd<S: Lanes> {
    /// `t` at the step's end node.
    t1: S::V,
    /// The filter update before the clamp.
    un: S::V,
    /// The commanded input at the end node.
    u_out: S::V,
    /// The divergence test's sum of magnitudes.
    quick: S::V,
    /// `|e|` at the end node.
    ae: S::V,
    /// Active lanes whose run failed, completed or passed its cap, or tripped the quick test.
    attention: S::M,
}

/// A step's delayed inputs `u(t - tau)` and `u(t - tau_max)` at its middle (Hermite) and its end
/// (node), zero before the lane's own `t = 0`; and the end reads as the delay line holds them.
#[derive(Clone, Copy)]
struct Delayed<S: Lanes> {
    udm: S::V,
    umm: S::V,
    ude: S::V,
    ume: S::V,
    node_t: S::V,
    node_m: S::V,
}

impl<'a, L: LaneLaw, F: Feed<'a, L>> Kernel<'a, L, F> {
    #[inline(always)]
    fn body<S: Lanes>(self, s: S) -> BatchStats {
        const { assert!(S::LANES <= MAX_LANES) };
        let Kernel { shared, feed, .. } = self;
        let lanes = S::LANES;
        let p = shared.plan;
        let rc = RunConsts::new(s, shared);
        let z = rc.z;
        let cap = p.capacity;
        let mut dl = DelayLine::<S> {
            ub: vec![z; cap],
            dub: vec![z; cap],
            umid: vec![z; cap],
            mask: cap - 1,
        };
        let mut st = LaneState::new(z);
        let mut sl = SampleLanes::<S> {
            c: LawConsts::new(s, shared.lo, shared.hi, shared.setpoint_m),
            neg_c: s.splat_f64s(shared.neg_c),
            nh_t: s.splat_f64s(p.tau_steps as f64),
            tabs: [shared.gd; MAX_LANES],
            rt_l: [p.tau_steps; MAX_LANES],
            setups: [None; MAX_LANES],
            acc: samples::Acc::<S>::new(z),
        };

        for l in 0..lanes {
            Self::refill(feed, &rc, &mut st, &mut sl, &mut dl, l, 0usize);
        }
        let mut g = 0usize;
        let mut n_active = st.cand[..lanes]
            .iter()
            .filter(|c| **c != usize::MAX)
            .count();
        let mut past = st.horizon(p.n_steps);
        st.any_plain = st.plain_rate();
        while n_active > 0 {
            let end = Self::step(s, &rc, &mut st, &mut sl, &mut dl, g);
            g += 1;
            st.stats.lane_steps += lanes as u64;
            if s.any(end.attention) {
                for l in 0..lanes {
                    if st.cand[l] == usize::MAX || !Self::hand_in(feed, &rc, &st, &mut sl, end, l) {
                        continue;
                    }
                    st.stats.candidate_steps += (g - st.start[l]) as u64;
                    Self::refill(feed, &rc, &mut st, &mut sl, &mut dl, l, g);
                    if st.cand[l] == usize::MAX {
                        n_active -= 1;
                    }
                }
                past = st.horizon(p.n_steps);
                st.any_plain = st.plain_rate();
            }
            assert!(g < past, "lane kernel: a lane ran past its last step");
        }
        st.stats
    }

    /// Puts the next candidate that needs a simulation into lane `l` at global step `g`; marks the
    /// lane idle when none is left. Candidates failing at t = 0 are scored on the spot.
    #[inline(always)]
    fn refill<S: Lanes>(
        feed: &mut F,
        rc: &RunConsts<'a, S>,
        st: &mut LaneState<S>,
        sl: &mut SampleLanes<'a, S>,
        dl: &mut DelayLine<S>,
        l: usize,
        g: usize,
    ) {
        let shared = rc.shared;
        let p = shared.plan;
        let fit = shared.fit;
        while let Some((j, law, cap)) = feed.next() {
            let scene = if F::SAMPLES { feed.scene(j) } else { None };
            let (sh, y0_ok, fails0) = match &scene {
                Some(sc) => {
                    let e0 = shared.setpoint_m - sc.y0[0];
                    (
                        Shared {
                            gd: sc.gd,
                            neg_c: sc.neg_c,
                            lo: sc.lo,
                            hi: sc.hi,
                            y0: sc.y0,
                            ..shared
                        },
                        sc.y0
                            .iter()
                            .all(|v| v.is_finite() && v.abs() <= p.divergence_bound),
                        e0.is_nan() || e0.abs() > fit.e_bound_m,
                    )
                }
                None => (shared, rc.y0_ok, rc.fails0 || F::SAMPLES),
            };
            let y0 = sh.y0;
            let u0 = law.output0(&sh);
            let init_ok = y0_ok && u0.is_finite() && u0.abs() <= p.divergence_bound;
            if !init_ok || fails0 {
                feed.put_failed_at_start(j, fit.failed(0.0));
                st.stats.failed_at_start += 1;
                continue;
            }
            if let Some(sc) = &scene {
                S::set(&mut sl.c.lo, l, sc.lo);
                S::set(&mut sl.c.hi, l, sc.hi);
                S::set(&mut sl.neg_c, l, sc.neg_c);
                S::set(&mut sl.nh_t, l, sc.tau_steps as f64);
                sl.tabs[l] = sc.gd;
                sl.rt_l[l] = sc.tau_steps;
                sl.setups[l] = Some(sc.setup);
                let o = samples::observer_at_start(sc.setup, y0, u0);
                sl.acc.set(l, &o.parts(), &sc.setup);
            }
            st.place(l, &law, &sh, cap, rc.plain);
            if L::FILTER {
                // A filter law's input is 0 before t = 0 and at it (u0 = +0), so a lane whose
                // delay line reads +0 everywhere needs no history masks: its reads before its
                // own t = 0 give the history value bit for bit. Nodes are never read further back
                // than tau_max_steps + 1 < capacity, so no value the lane uses comes from an
                // earlier candidate (but see `fresh`).
                for slot in dl.ub.iter_mut().chain(dl.umid.iter_mut()) {
                    S::set(slot, l, 0.0);
                }
            }
            S::set(&mut dl.ub[g & dl.mask], l, u0);
            S::set(&mut dl.dub[g & dl.mask], l, 0.0);
            st.fresh = true;
            st.start[l] = g;
            st.cand[l] = j;
            st.stats.lane_candidates += 1;
            return;
        }
        S::set(&mut st.active, l, 0.0);
        st.cand[l] = usize::MAX;
    }

    /// One batch step of every lane, global step `g` (each lane at its own step `g - start`).
    #[inline(always)]
    fn step<S: Lanes>(
        s: S,
        rc: &RunConsts<'a, S>,
        st: &mut LaneState<S>,
        sl: &mut SampleLanes<'a, S>,
        dl: &mut DelayLine<S>,
        g: usize,
    ) -> StepEnd<S> {
        let p = rc.shared.plan;
        let mask = dl.mask;
        let z = rc.z;
        let [gm, dm, g1, d1] = Self::signals(st, sl, rc.shared.gd, g, p.n_steps - 1);
        let (d1v, du) = Self::stage1(s, rc, st, sl);
        dl.dub[g & mask] = du;
        let rd = Self::delayed_reads(s, rc, st, sl, dl, g);
        let un = Self::advance(s, rc, st, sl, d1v, [gm, dm, g1, d1], rd);
        let c = &sl.c;
        let (x, v, i, u, w) = (st.x, st.v, st.i, st.u, st.w);
        let u_out = if L::FILTER {
            u
        } else {
            output::<S, L>(s, &st.k, c, x, v, i, u)
        };

        // The driver's divergence test, the push, the next step's start reads, the observer.
        let quick = s.add_f64s(
            s.add_f64s(
                s.add_f64s(s.abs_f64s(x), s.abs_f64s(v)),
                s.add_f64s(s.abs_f64s(i), s.abs_f64s(u)),
            ),
            // A filter law's u_out is u: its term would only repeat |u|.
            if L::FILTER {
                s.abs_f64s(w)
            } else {
                s.add_f64s(s.abs_f64s(w), s.abs_f64s(u_out))
            },
        );
        // A non-finite filter update must end the run as in the scalar path, where the clamp
        // keeps a NaN (the kernel's min/max clamp would not): `un - un` is NaN exactly then.
        let quick = s.add_f64s(quick, s.sub_f64s(un, un));
        let quick_bad = s.not_m64s(s.less_than_or_equal_f64s(quick, rc.qb));
        dl.ub[(g + 1) & mask] = u_out;
        dl.dub[(g + 1) & mask] = z;
        let nf1 = s.add_f64s(st.nf, c.one);
        (st.ud0, st.um0) = if L::FILTER {
            (rd.node_t, rd.node_m)
        } else {
            (
                s.select_f64s(s.less_than_f64s(nf1, sl.nh_t), z, rd.node_t),
                s.select_f64s(s.less_than_f64s(nf1, rc.nh_m), z, rd.node_m),
            )
        };
        let e = law::error(s, c, x);
        let ae = s.abs_f64s(e);
        // NaN or |e| > e_bound.
        let e_bad = s.not_m64s(s.less_than_or_equal_f64s(ae, rc.eb));
        let t1 = s.mul_f64s(nf1, rc.hv);
        st.sum = law::fitness_add(s, st.sum, rc.ke, t1, e);
        if F::SAMPLES {
            let clean = s.not_m64s(s.or_m64s(quick_bad, e_bad));
            sl.acc
                .step(s, &rc.acc_c, clean, nf1, t1, e, ae, u_out, st.sum);
        }
        st.nf = nf1;
        (st.g0, st.d0) = (g1, d1);
        let done = s.equal_f64s(nf1, rc.n_end);
        // The fitness cap: the sum passed it (FitnessOnly::with_cap).
        let over = s.greater_than_f64s(st.sum, st.capv);
        let attention = s.and_m64s(
            s.greater_than_f64s(st.active, z),
            s.or_m64s(s.or_m64s(quick_bad, e_bad), s.or_m64s(done, over)),
        );
        StepEnd {
            t1,
            un,
            u_out,
            quick,
            ae,
            attention,
        }
    }

    /// Signals `[g_m, d_m, g_1, d_1]` at the middle and end of each lane's own step (the start is
    /// the previous end), gathered per lane from `gd` (a feed of realisations: the lane's own
    /// table); `last` is a run's last step.
    #[inline(always)]
    fn signals<S: Lanes>(
        st: &LaneState<S>,
        sl: &SampleLanes<'a, S>,
        gd: &[[f64; 2]],
        g: usize,
        last: usize,
    ) -> [S::V; 4] {
        let mut stage = [[0.0f64; MAX_LANES]; 4];
        #[allow(
            clippy::needless_range_loop,
            reason = "lane l indexes the lane's start, its table and four stage arrays"
        )]
        for l in 0..S::LANES {
            let n = g.wrapping_sub(st.start[l]).min(last);
            let tab = if F::SAMPLES { sl.tabs[l] } else { gd };
            let row = &tab[2 * n + 1..2 * n + 3];
            stage[0][l] = row[0][0];
            stage[1][l] = row[0][1];
            stage[2][l] = row[1][0];
            stage[3][l] = row[1][1];
        }
        stage.map(|a| S::load(&a[..S::LANES]))
    }

    /// Stage 1 (t_n): `[dv1, e1, n1, dw1]`, and the Hermite derivative at the lane's node.
    #[inline(always)]
    fn stage1<S: Lanes>(
        s: S,
        rc: &RunConsts<'a, S>,
        st: &LaneState<S>,
        sl: &SampleLanes<'a, S>,
    ) -> ([S::V; 4], S::V) {
        let (k, c, etd) = (&st.k, &sl.c, &st.etd);
        let (x, v, i, u, w) = (st.x, st.v, st.i, st.u, st.w);
        // Stage 1 (t_n): Plant::rhs, Controller::rhs, output, N = u' + a u, W' = u - u(t - tau_max).
        let dv1 = law::accel(s, sl.neg_c, v, st.g0, st.ud0, st.d0);
        let (e1, du1) = L::rhs(s, k, c, x, v, i, u, w);
        // A filter state is clamped after every step (and starts at 0, inside the bounds), so
        // its output at the start of a step is the state itself.
        let uo1 = if L::FILTER {
            u
        } else {
            output::<S, L>(s, k, c, x, v, i, u)
        };
        let n1 = s.add_f64s(du1, s.mul_f64s(etd.rate, u));
        let dw1 = s.sub_f64s(uo1, st.um0);
        // Controller::output_rate: the Hermite derivative stored at node n.
        let du = if L::FILTER {
            let slow = L::slow_rate(s, k, c, x, v, dv1, dw1);
            let blend = law::blended_rate(s, c, u, du1, etd.wt, etd.one_minus_wt, slow);
            // Controller::output_rate's "outside the bounds" case cannot occur (see uo1).
            if st.any_plain {
                s.select_f64s(s.equal_f64s(etd.wt, c.one), du1, blend)
            } else {
                blend
            }
        } else {
            let ud = L::drive(s, k, c, x, v, i);
            let outside = s.or_m64s(s.greater_than_f64s(ud, c.hi), s.less_than_f64s(ud, c.lo));
            s.select_f64s(outside, rc.z, L::slow_rate(s, k, c, x, v, dv1, dw1))
        };
        ([dv1, e1, n1, dw1], du)
    }

    /// The midpoint value of the interval ending at node `g` (whose derivatives are both known
    /// now), and the step's delayed reads.
    #[inline(always)]
    fn delayed_reads<S: Lanes>(
        s: S,
        rc: &RunConsts<'a, S>,
        st: &mut LaneState<S>,
        sl: &SampleLanes<'a, S>,
        dl: &mut DelayLine<S>,
        g: usize,
    ) -> Delayed<S> {
        let p = rc.shared.plan;
        let (rt, rm) = (p.tau_steps, p.tau_max_steps);
        let mask = dl.mask;
        let z = rc.z;
        let (ub, umid) = (&dl.ub, &mut dl.umid);
        // The interval ending at node g now has both derivatives: its midpoint value, read
        // by both delays (rt, rm >= 1). For a lane that starts at g it lies before t = 0.
        let prev = g.wrapping_sub(1) & mask;
        umid[prev] = hermite_mid(s, &rc.mw, ub, &dl.dub, prev, mask);
        if st.fresh {
            st.fresh = false;
            history_before_start::<S>(&mut umid[prev], st.cand, st.start, g);
        }

        // Delayed reads at the middle (Hermite) and the end (node) of the step; zero before
        // the lane's own t = 0 (for a filter law the delay line holds those zeros).
        let (mid_t, node_t) = if F::SAMPLES {
            // Each realisation its own plant delay: the reads gathered lane by lane.
            let (mut a, mut b) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
            for l in 0..S::LANES {
                a[l] = S::get(&umid[g.wrapping_sub(sl.rt_l[l]) & mask], l);
                b[l] = S::get(&ub[(g + 1).wrapping_sub(sl.rt_l[l]) & mask], l);
            }
            (S::load(&a[..S::LANES]), S::load(&b[..S::LANES]))
        } else {
            (
                umid[g.wrapping_sub(rt) & mask],
                ub[(g + 1).wrapping_sub(rt) & mask],
            )
        };
        let mid_m = umid[g.wrapping_sub(rm) & mask];
        let node_m = ub[(g + 1).wrapping_sub(rm) & mask];
        let (udm, umm, ude, ume) = if L::FILTER {
            (mid_t, mid_m, node_t, node_m)
        } else {
            let hist_t = s.less_than_f64s(st.nf, sl.nh_t);
            let hist_m = s.less_than_f64s(st.nf, rc.nh_m);
            (
                s.select_f64s(hist_t, z, mid_t),
                s.select_f64s(hist_m, z, mid_m),
                s.select_f64s(hist_t, z, node_t),
                s.select_f64s(hist_m, z, node_m),
            )
        };
        Delayed {
            udm,
            umm,
            ude,
            ume,
            node_t,
            node_m,
        }
    }

    /// Stages 2 to 4 and the combination, from stage 1's `[dv1, e1, n1, dw1]`, the signals
    /// `[g_m, d_m, g_1, d_1]` and the delayed reads: the state at the step's end node (`u`
    /// clamped), and the filter update `un` before the clamp.
    #[inline(always)]
    fn advance<S: Lanes>(
        s: S,
        rc: &RunConsts<'a, S>,
        st: &mut LaneState<S>,
        sl: &SampleLanes<'a, S>,
        d1v: [S::V; 4],
        sig: [S::V; 4],
        rd: Delayed<S>,
    ) -> S::V {
        let (k, c, etd, neg_c) = (&st.k, &sl.c, &st.etd, sl.neg_c);
        let (hhv, hv, q0) = (rc.hhv, rc.hv, rc.q0);
        let (x, v, i, u, w) = (st.x, st.v, st.i, st.u, st.w);
        let [dv1, e1, n1, dw1] = d1v;
        let [gm, dm, g1, d1] = sig;

        // Stages 2 and 3 (t_n + h/2).
        let sa = half_step(s, hhv, q0, etd, [x, v, i, u, w], [v, dv1, e1, n1, dw1]);
        let [_, va, ia, ua, _] = sa;
        let dv2 = law::accel(s, neg_c, va, gm, rd.udm, dm);
        let (e2, n2, dw2) = later_stage::<S, L>(s, k, c, etd.rate, sa, rd.umm);
        let sb = half_step(s, hhv, q0, etd, [x, v, i, u, w], [va, dv2, e2, n2, dw2]);
        let [_, vb, _, _, _] = sb;
        let dv3 = law::accel(s, neg_c, vb, gm, rd.udm, dm);
        let (e3, n3, dw3) = later_stage::<S, L>(s, k, c, etd.rate, sb, rd.umm);

        // Stage 4 (t_n + h).
        let xc = lane::axpy(s, x, hv, vb);
        let vc = lane::axpy(s, v, hv, dv3);
        let ic = lane::etd_end(s, ia, q0, c.two, e3, e1);
        let uc = lane::etd_end(s, s.mul_f64s(etd.e2, ua), etd.q, c.two, n3, n1);
        let wc = lane::axpy(s, w, hv, dw3);
        let dv4 = law::accel(s, neg_c, vc, g1, rd.ude, d1);
        let (e4, n4, dw4) = later_stage::<S, L>(s, k, c, etd.rate, [xc, vc, ic, uc, wc], rd.ume);

        // Combination: RK4 for x, v, W; ETDRK4 for I (rate 0) and u.
        let s6 = rc.s6;
        let xn = lane::rk4_update(s, x, s6, c.two, [v, va, vb, vc]);
        let vn = lane::rk4_update(s, v, s6, c.two, [dv1, dv2, dv3, dv4]);
        let wn = lane::rk4_update(s, w, s6, c.two, [dw1, dw2, dw3, dw4]);
        let in_ = lane::etd_update(s, i, [rc.f1_0, rc.f2x2_0, rc.f3_0], [e1, e2, e3, e4]);
        let un = lane::etd_update(
            s,
            s.mul_f64s(etd.e, u),
            [etd.f1, etd.f2x2, etd.f3],
            [n1, n2, n3, n4],
        );
        // Controller::project (anti-windup clamp); the commanded input is the clamped state.
        let un_c = if L::FILTER { law::clamp(s, c, un) } else { un };
        (st.x, st.v, st.w, st.i, st.u) = (xn, vn, wn, in_, un_c);
        un
    }

    /// Lane `l` (with a candidate) after a step that needs attention: hands in its candidate's
    /// fitness (a feed of realisations: its metrics) when its run failed, completed or passed
    /// its cap; true when it did, and the lane then takes the next candidate.
    #[inline(always)]
    fn hand_in<S: Lanes>(
        feed: &mut F,
        rc: &RunConsts<'a, S>,
        st: &LaneState<S>,
        sl: &mut SampleLanes<'a, S>,
        end: StepEnd<S>,
        l: usize,
    ) -> bool {
        let p = rc.shared.plan;
        let fit = rc.shared.fit;
        let t1l = S::get(&end.t1, l);
        let vals = [
            S::get(&st.x, l),
            S::get(&st.v, l),
            S::get(&st.i, l),
            S::get(&st.u, l),
            S::get(&st.w, l),
            S::get(&end.u_out, l),
        ];
        let diverged = !S::get(&end.un, l).is_finite()
            || vals
                .iter()
                .any(|a| !a.is_finite() || a.abs() > p.divergence_bound);
        let el = rc.shared.setpoint_m - vals[0];
        let failed = diverged || el.is_nan() || el.abs() > fit.e_bound_m;
        let nf1 = S::get(&st.nf, l);
        let completed = nf1 == p.n_steps as f64;
        // (For a feed of candidates `setups` is not read: a read at a lane index would keep the
        // scenario's constants beside it out of registers.)
        let setup = if F::SAMPLES { sl.setups[l] } else { None };
        if let Some(setup) = setup {
            // The kernel's `quick_bad` and `e_bad`, for this lane.
            let clean =
                S::get(&end.quick, l) <= p.divergence_bound && S::get(&end.ae, l) <= fit.e_bound_m;
            if clean && !completed {
                return false;
            }
            let mut o = MetricsObserver::from_parts(setup, sl.acc.get(l));
            let outcome = if diverged {
                Outcome::Diverged {
                    t_s: t1l,
                    non_finite: true,
                }
            } else if !clean
                && samples::observe(&mut o, nf1 as usize, t1l, [vals[0], vals[1]], vals[5])
            {
                Outcome::Stopped { t_s: t1l }
            } else if completed {
                Outcome::Completed
            } else {
                // Only the quick test tripped: the node is observed, the run goes on.
                sl.acc.set(l, &o.parts(), &setup);
                return false;
            };
            feed.put_metrics(st.cand[l], o.finish(outcome));
        } else {
            let capped = S::get(&st.sum, l) > S::get(&st.capv, l);
            if !(failed || completed || capped) {
                return false;
            }
            feed.put(
                st.cand[l],
                if failed {
                    fit.failed(t1l)
                } else {
                    S::get(&st.sum, l)
                },
            );
        }
        true
    }
}

/// The candidates of one batch in kernel order (RTDC, RC, algebraic RC), handed out one at a
/// time to any number of threads ([`Evaluator::fitness_batch_shared`]). Which thread or lane
/// simulates a candidate does not change its fitness, so results do not depend on the thread
/// count.
#[derive(Debug)]
pub struct BatchQueue {
    order: Vec<usize>,
    next: AtomicUsize,
}

impl BatchQueue {
    /// A queue over `specs` (indices into it).
    pub fn new(specs: &[ControllerSpec]) -> Self {
        let kernel = |s: &ControllerSpec| match s {
            ControllerSpec::Rtdc(_) => 0u8,
            ControllerSpec::Rc(p) if !p.is_algebraic() => 1,
            ControllerSpec::Rc(_) => 2,
        };
        let mut order: Vec<usize> = (0..specs.len()).collect();
        // Stable: within a kernel, candidates keep their order.
        order.sort_by_key(|&j| kernel(&specs[j]));
        Self {
            order,
            next: AtomicUsize::new(0),
        }
    }

    /// Candidates in the queue.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// True for a queue over no candidates.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// The next unclaimed candidate (one relaxed atomic add; never blocks).
    fn claim(&self) -> Option<usize> {
        let k = self.next.fetch_add(1, Ordering::Relaxed);
        self.order.get(k).copied()
    }
}

impl Evaluator {
    /// The fitness of every spec in `specs` into `out` (same order), lane-batched where the kernel
    /// applies (see the [module docs](crate::lanes)) and through [`Evaluator::fitness_of`] on `ws`
    /// otherwise. Equal, candidate for candidate, to [`Evaluator::fitness_of`]; allocates one
    /// delay line of lane vectors per call.
    pub fn fitness_batch(
        &self,
        ws: &mut Workspace,
        specs: &[ControllerSpec],
        out: &mut [f64],
        width: LaneWidth,
    ) -> Result<BatchStats, ControlError> {
        let caps = vec![f64::INFINITY; specs.len()];
        self.fitness_batch_capped(ws, specs, &caps, out, width)
    }

    /// [`Evaluator::fitness_batch`] with a fitness cap per spec: `out[k]` is
    /// [`Evaluator::fitness_capped_of`]`(ws, &specs[k], caps[k])`, equal bit for bit. A lane whose
    /// sum passes its cap hands in that partial sum and takes the next candidate.
    pub fn fitness_batch_capped(
        &self,
        ws: &mut Workspace,
        specs: &[ControllerSpec],
        caps: &[f64],
        out: &mut [f64],
        width: LaneWidth,
    ) -> Result<BatchStats, ControlError> {
        if specs.len() != out.len() {
            return Err(ControlError::BatchLength {
                specs: specs.len(),
                out: out.len(),
            });
        }
        let queue = BatchQueue::new(specs);
        self.drain(ws, specs, caps, &queue, width, |j, f| out[j] = f)
    }

    /// One thread's share of a batch that several threads work on together: claims candidates
    /// of `queue` (built over `specs`) until none is left, and pushes `(index, fitness)` onto
    /// `results` (in the order they finish), the fitness being
    /// [`Evaluator::fitness_capped_of`]`(ws, &specs[index], caps[index])`. Call it once on each
    /// thread (for example with `rayon::broadcast`): a thread whose lanes run short of work takes
    /// the next candidate at once, so the batch ends within about one run of its last
    /// candidate, and the split between threads does not change any result.
    pub fn fitness_batch_shared(
        &self,
        ws: &mut Workspace,
        specs: &[ControllerSpec],
        caps: &[f64],
        queue: &BatchQueue,
        width: LaneWidth,
        results: &mut Vec<(usize, f64)>,
    ) -> Result<BatchStats, ControlError> {
        if queue.len() != specs.len() {
            return Err(ControlError::QueueLength {
                specs: specs.len(),
                queue: queue.len(),
            });
        }
        self.drain(ws, specs, caps, queue, width, |j, f| results.push((j, f)))
    }

    /// Runs the candidates claimed from `queue` through the kernels (or the scalar driver).
    fn drain(
        &self,
        ws: &mut Workspace,
        specs: &[ControllerSpec],
        caps: &[f64],
        queue: &BatchQueue,
        width: LaneWidth,
        mut put: impl FnMut(usize, f64),
    ) -> Result<BatchStats, ControlError> {
        if specs.len() != caps.len() {
            return Err(ControlError::CapsLength {
                specs: specs.len(),
                caps: caps.len(),
            });
        }
        let resolved = width.resolve()?;
        let (c_per_m, drag) = self.plant().drag_parts();
        let limit = self.limit();
        // The kernel's clamp and freeze assume ordered bounds around the zero initial state.
        let bounds_ok = limit.lo() < limit.hi() && limit.lo() <= 0.0 && 0.0 <= limit.hi();
        let plan = match (drag, self.lane_plan(), bounds_ok) {
            (DragForm::Signed, Some(p), true) => Some(p),
            _ => None,
        };
        let mut stats = BatchStats::default();
        let Some(plan) = plan else {
            while let Some(j) = queue.claim() {
                put(j, self.fitness_capped_of(ws, &specs[j], caps[j]));
                stats.scalar_candidates += 1;
            }
            return Ok(stats);
        };
        let shared = Shared {
            plan,
            gd: self.plant().stage_table(),
            neg_c: -c_per_m,
            lo: limit.lo(),
            hi: limit.hi(),
            setpoint_m: self.metrics_setup().setpoint_m,
            y0: self.initial_state(),
            fit: self.metrics_setup().fitness,
            horizon_s: self.metrics_setup().horizon_s,
        };
        let mut pending = queue.claim();
        while let Some(j) = pending {
            let mut feed = ClaimFeed {
                specs,
                caps,
                queue,
                pending: &mut pending,
                setpoint_m: shared.setpoint_m,
                limit,
                h_s: plan.h_s,
                put: &mut put,
            };
            *feed.pending = Some(j);
            let st = match &specs[j] {
                ControllerSpec::Rtdc(_) => run_kernel::<Rtdc, _>(resolved, shared, &mut feed),
                ControllerSpec::Rc(p) if !p.is_algebraic() => {
                    run_kernel::<Rc, _>(resolved, shared, &mut feed)
                }
                ControllerSpec::Rc(_) => run_kernel::<RcAlgebraic, _>(resolved, shared, &mut feed),
            };
            stats.lanes = stats.lanes.max(st.lanes);
            stats.lane_candidates += st.lane_candidates;
            stats.failed_at_start += st.failed_at_start;
            stats.lane_steps += st.lane_steps;
            stats.candidate_steps += st.candidate_steps;
        }
        Ok(stats)
    }
}

/// One kernel run of law `L` over `feed`.
fn run_kernel<'a, L: LaneLaw, F: Feed<'a, L>>(
    resolved: Resolved,
    shared: Shared<'a>,
    feed: &'a mut F,
) -> BatchStats {
    let kernel = Kernel::<L, F> {
        shared,
        feed,
        _law: core::marker::PhantomData,
    };
    // The grouping of each width, chosen by measurement (docs/performance.md, section 3); one instance each.
    match resolved {
        Resolved::Scalar => Simd::vectorize(pulp::Scalar::new(), Quad(kernel)),
        #[cfg(target_arch = "x86_64")]
        Resolved::V3(s) => Simd::vectorize(s, Pair(kernel)),
        #[cfg(target_arch = "x86_64")]
        Resolved::V4(s) => Simd::vectorize(s, Single(kernel)),
    }
}

#[cfg(test)]
mod tests {
    use super::group::{One, Two};
    use super::*;

    /// Both forms of the freeze, lane by lane, against each other and against
    /// [`InputLimit::freeze`] (as numbers), for `u` at, inside and outside bounds with
    /// `lo < 0 < hi` and with a bound at 0. With `bitwise`, the two forms must agree bit for bit
    /// (x86's `min`/`max` return their second operand for two zeros; `f64::min`/`max`, which
    /// `pulp::Scalar` uses, leave the sign of a zero result unspecified).
    fn freezes_agree<G: Lanes>(g: G, bitwise: bool) {
        let dus = [
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            1.0,
            -1.0,
            f64::MAX,
            -f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for (lo, hi) in [(-2.0, 150.0), (0.0, 150.0), (-150.0, 0.0)] {
            let c = LawConsts::new(g, lo, hi, 0.0);
            let limit = InputLimit::from_bounds(Some((lo, hi)));
            let us = [lo - 1.0, lo, 0.5 * (lo + hi), hi, hi + 1.0];
            for u in us {
                for du in dus {
                    let (uv, duv) = (g.splat_f64s(u), g.splat_f64s(du));
                    let masked = law::freeze_masked(g, &c, uv, duv);
                    let select = law::freeze_select(g, &c, uv, duv);
                    for l in 0..G::LANES {
                        let (m, s) = (G::get(&masked, l), G::get(&select, l));
                        let what = format!("bounds ({lo}, {hi}), u {u}, du {du}: {m:e} vs {s:e}");
                        if bitwise {
                            assert_eq!(m.to_bits(), s.to_bits(), "{what}");
                        } else {
                            assert_eq!(m, s, "{what}");
                        }
                        assert_eq!(
                            m,
                            limit.freeze(u, du),
                            "bounds ({lo}, {hi}), u {u}, du {du}"
                        );
                    }
                }
            }
        }
    }

    /// On [`Scalar`] the masked and the select forms are the branch itself, bit for bit, for
    /// every `du` (NaN and signed zeros included) and every `u` at, inside or beyond a bound.
    #[test]
    fn scalar_freezes_agree_with_the_branch_on_nan_and_signed_zeros() {
        let s = Scalar;
        let dus = [
            -1.0,
            -0.0,
            0.0,
            1.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for (lo, hi) in [(-2.0, 0.0), (-2.0, -0.0), (-1.0, 1.0)] {
            let c = LawConsts::new(s, lo, hi, 0.0);
            for u in [
                lo - 1.0,
                lo,
                -0.0,
                0.0,
                0.5 * (lo + hi),
                hi,
                hi + 1.0,
                f64::NAN,
            ] {
                for du in dus {
                    let branch = if (u >= hi && du > 0.0) || (u <= lo && du < 0.0) {
                        0.0
                    } else {
                        du
                    };
                    let what = format!("bounds ({lo}, {hi}), u {u}, du {du}");
                    for got in [
                        law::freeze_masked(s, &c, u, du),
                        law::freeze_select(s, &c, u, du),
                        law::freeze(s, &c, u, du),
                    ] {
                        assert_eq!(got.to_bits(), branch.to_bits(), "{what}");
                    }
                }
            }
        }
    }

    #[test]
    fn both_freezes_give_the_same_bits() {
        freezes_agree(Scalar, true);
        let s = pulp::Scalar::new();
        freezes_agree(One(s), false);
        freezes_agree(Two(One(s)), false);
        #[cfg(target_arch = "x86_64")]
        {
            struct Run;
            impl pulp::WithSimd for Run {
                type Output = ();
                #[inline(always)]
                fn with_simd<S: Simd>(self, s: S) {
                    freezes_agree(One(s), true);
                    freezes_agree(Two(One(s)), true);
                }
            }
            if let Some(v3) = pulp::x86::V3::try_new() {
                Simd::vectorize(v3, Run);
            }
            if let Some(v4) = pulp::x86::V4::try_new() {
                Simd::vectorize(v4, Run);
            }
        }
    }
}
