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
    cand: &[usize; MAX_LANES],
    start: &[usize; MAX_LANES],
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

impl<'a, L: LaneLaw, F: Feed<'a, L>> Kernel<'a, L, F> {
    #[inline(always)]
    fn body<S: Lanes>(self, s: S) -> BatchStats {
        const { assert!(S::LANES <= MAX_LANES) };
        let Kernel { shared, feed, .. } = self;
        let lanes = S::LANES;
        let p = shared.plan;
        let h = p.h_s;
        let cap = p.capacity;
        let mask = cap - 1;
        let (rt, rm) = (p.tau_steps, p.tau_max_steps);
        let last = p.n_steps - 1;
        let z = s.splat_f64s(0.0);
        let mut c = LawConsts::new(s, shared.lo, shared.hi, shared.setpoint_m);
        let plain = EtdCoefficients::plain(h);
        let (q0, f1_0, f2x2_0, f3_0) = (
            s.splat_f64s(plain.q),
            s.splat_f64s(plain.f1),
            s.splat_f64s(plain.f2x2),
            s.splat_f64s(plain.f3),
        );
        let hh = 0.5 * h;
        let (hv, hhv, s6) = (s.splat_f64s(h), s.splat_f64s(hh), s.splat_f64s(h / 6.0));
        let mut neg_c = s.splat_f64s(shared.neg_c);
        let mw = p.mid_weights.map(|x| s.splat_f64s(x));
        let (mut nh_t, nh_m) = (s.splat_f64s(rt as f64), s.splat_f64s(rm as f64));
        let n_end = s.splat_f64s(p.n_steps as f64);
        let qb = s.splat_f64s(p.divergence_bound);
        let eb = s.splat_f64s(shared.fit.e_bound_m);
        let ke = s.splat_f64s(shared.fit.k_e);

        let mut ub = vec![z; cap];
        let mut dub = vec![z; cap];
        // The Hermite value at the middle of each interval `[j, j + 1]` of the delay line, computed
        // once when node `j + 1` gets its derivative: both delays read the same intervals.
        let mut umid = vec![z; cap];
        // Set by a refill: the interval ending at a new lane's `t = 0` must read as history.
        let mut fresh = false;
        let mut k = [z; 8];
        let mut etd = EtdV::<S> {
            e: z,
            e2: z,
            q: z,
            f1: z,
            f2x2: z,
            f3: z,
            rate: z,
            wt: z,
            one_minus_wt: z,
        };
        let (mut x, mut v, mut i, mut u, mut w) = (z, z, z, z, z);
        let (mut ud0, mut um0, mut sum, mut nf, mut active) = (z, z, z, z, z);
        let (mut g0, mut d0) = (z, z);
        let mut capv = z;
        let mut start = [0usize; MAX_LANES];
        let mut cand = [usize::MAX; MAX_LANES];
        let mut stats = BatchStats {
            lanes,
            ..BatchStats::default()
        };
        let fit = shared.fit;
        let y0 = shared.y0;
        let y0_ok = y0
            .iter()
            .all(|v| v.is_finite() && v.abs() <= p.divergence_bound);
        let e0 = shared.setpoint_m - y0[0];
        let fails0 = e0.is_nan() || e0.abs() > fit.e_bound_m;
        // A feed of realisations: each lane's own table, plant delay, metrics setup and
        // accumulators (unused, and compiled out, for a feed of candidates).
        let mut tabs: [&[[f64; 2]]; MAX_LANES] = [shared.gd; MAX_LANES];
        let mut rt_l = [rt; MAX_LANES];
        let mut setups: [Option<MetricsSetup>; MAX_LANES] = [None; MAX_LANES];
        let mut acc = samples::Acc::<S>::new(z);
        let acc_c = samples::AccConsts::new(s, h, shared.horizon_s);

        // Puts the next candidate that needs a simulation into `lane` at global step `g`; marks the
        // lane idle when none is left. Candidates failing at t = 0 are scored on the spot.
        macro_rules! refill {
            ($lane:expr, $g:expr) => {{
                let l = $lane;
                let g = $g;
                let mut placed = false;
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
                        None => (shared, y0_ok, fails0 || F::SAMPLES),
                    };
                    let y0 = sh.y0;
                    let u0 = law.output0(&sh);
                    let init_ok = y0_ok && u0.is_finite() && u0.abs() <= p.divergence_bound;
                    if !init_ok || fails0 {
                        feed.put_failed_at_start(j, fit.failed(0.0));
                        stats.failed_at_start += 1;
                        continue;
                    }
                    if let Some(sc) = &scene {
                        S::set(&mut c.lo, l, sc.lo);
                        S::set(&mut c.hi, l, sc.hi);
                        S::set(&mut neg_c, l, sc.neg_c);
                        S::set(&mut nh_t, l, sc.tau_steps as f64);
                        tabs[l] = sc.gd;
                        rt_l[l] = sc.tau_steps;
                        setups[l] = Some(sc.setup);
                        let o = samples::observer_at_start(sc.setup, y0, u0);
                        acc.set(l, &o.parts(), &sc.setup);
                    }
                    let kc = law.constants();
                    for (m, kv) in k.iter_mut().enumerate().take(L::N) {
                        S::set(kv, l, kc[m]);
                    }
                    let a = law.rate();
                    let ec = if a != 0.0 {
                        EtdCoefficients::new(a, h)
                    } else {
                        plain
                    };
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
                    S::set(&mut x, l, y0[0]);
                    S::set(&mut v, l, y0[1]);
                    S::set(&mut i, l, 0.0);
                    S::set(&mut u, l, 0.0);
                    S::set(&mut w, l, 0.0);
                    S::set(&mut ud0, l, 0.0);
                    S::set(&mut um0, l, 0.0);
                    S::set(&mut sum, l, 0.0);
                    S::set(&mut nf, l, 0.0);
                    S::set(&mut g0, l, sh.gd[0][0]);
                    S::set(&mut d0, l, sh.gd[0][1]);
                    S::set(&mut active, l, 1.0);
                    S::set(&mut capv, l, if cap.is_nan() { f64::INFINITY } else { cap });
                    if L::FILTER {
                        // A filter law's input is 0 before t = 0 and at it (u0 = +0), so a lane
                        // whose delay line reads +0 everywhere needs no history masks: its reads
                        // before its own t = 0 give the history value bit for bit. Nodes are
                        // never read further back than tau_max_steps + 1 < capacity, so no value
                        // the lane uses comes from an earlier candidate (but see `fresh`).
                        for slot in ub.iter_mut().chain(umid.iter_mut()) {
                            S::set(slot, l, 0.0);
                        }
                    }
                    S::set(&mut ub[g & mask], l, u0);
                    S::set(&mut dub[g & mask], l, 0.0);
                    fresh = true;
                    start[l] = g;
                    cand[l] = j;
                    stats.lane_candidates += 1;
                    placed = true;
                    break;
                }
                if !placed {
                    S::set(&mut active, l, 0.0);
                    cand[l] = usize::MAX;
                }
            }};
        }

        for l in 0..lanes {
            refill!(l, 0usize);
        }
        let mut g = 0usize;
        let mut n_active = cand[..lanes].iter().filter(|c| **c != usize::MAX).count();
        // The first global step at which some active lane would run past its horizon: every lane
        // is handed in at its last step at the latest, so reaching it is a bug in the kernel (a
        // lost attention flag), which must not turn into an endless loop.
        let horizon = |cand: &[usize; MAX_LANES], start: &[usize; MAX_LANES]| {
            (0..lanes)
                .filter(|&l| cand[l] != usize::MAX)
                .map(|l| start[l] + p.n_steps)
                .min()
                .unwrap_or(usize::MAX)
        };
        let mut past = horizon(&cand, &start);
        // Some active lane's filter is slow enough that its rate blend weight is exactly 1 (its
        // Hermite derivative is then `du1` itself). Rare in a tuning; without such a lane the
        // select below would always take the blend.
        let plain_rate = |cand: &[usize; MAX_LANES], wt: &S::V| {
            (0..lanes).any(|l| cand[l] != usize::MAX && S::get(wt, l) == 1.0)
        };
        let mut any_plain = plain_rate(&cand, &etd.wt);
        let mut stage = [[0.0f64; MAX_LANES]; 4];
        while n_active > 0 {
            // Signals at the middle and end of each lane's own step (the start is the previous
            // end), gathered per lane.
            for l in 0..lanes {
                let n = g.wrapping_sub(start[l]).min(last);
                let tab = if F::SAMPLES { tabs[l] } else { shared.gd };
                let row = &tab[2 * n + 1..2 * n + 3];
                stage[0][l] = row[0][0];
                stage[1][l] = row[0][1];
                stage[2][l] = row[1][0];
                stage[3][l] = row[1][1];
            }
            let [gm, dm, g1, d1] = stage.map(|a| S::load(&a[..lanes]));

            // Stage 1 (t_n): Plant::rhs, Controller::rhs, output, N = u' + a u, W' = u - u(t - tau_max).
            let dv1 = law::accel(s, neg_c, v, g0, ud0, d0);
            let (e1, du1) = L::rhs(s, &k, &c, x, v, i, u, w);
            // A filter state is clamped after every step (and starts at 0, inside the bounds), so
            // its output at the start of a step is the state itself.
            let uo1 = if L::FILTER {
                u
            } else {
                output::<S, L>(s, &k, &c, x, v, i, u)
            };
            let n1 = s.add_f64s(du1, s.mul_f64s(etd.rate, u));
            let dw1 = s.sub_f64s(uo1, um0);
            // Controller::output_rate: the Hermite derivative stored at node n.
            dub[g & mask] = if L::FILTER {
                let slow = L::slow_rate(s, &k, &c, x, v, dv1, dw1);
                let blend = law::blended_rate(s, &c, u, du1, etd.wt, etd.one_minus_wt, slow);
                // Controller::output_rate's "outside the bounds" case cannot occur (see uo1).
                if any_plain {
                    s.select_f64s(s.equal_f64s(etd.wt, c.one), du1, blend)
                } else {
                    blend
                }
            } else {
                let ud = L::drive(s, &k, &c, x, v, i);
                let outside = s.or_m64s(s.greater_than_f64s(ud, c.hi), s.less_than_f64s(ud, c.lo));
                s.select_f64s(outside, z, L::slow_rate(s, &k, &c, x, v, dv1, dw1))
            };

            // The interval ending at node g now has both derivatives: its midpoint value, read
            // by both delays (rt, rm >= 1). For a lane that starts at g it lies before t = 0.
            let prev = g.wrapping_sub(1) & mask;
            umid[prev] = hermite_mid(s, &mw, &ub, &dub, prev, mask);
            if fresh {
                fresh = false;
                history_before_start::<S>(&mut umid[prev], &cand, &start, g);
            }

            // Delayed reads at the middle (Hermite) and the end (node) of the step; zero before
            // the lane's own t = 0 (for a filter law the delay line holds those zeros).
            let (mid_t, node_t) = if F::SAMPLES {
                // Each realisation its own plant delay: the reads gathered lane by lane.
                let (mut a, mut b) = ([0.0; MAX_LANES], [0.0; MAX_LANES]);
                for l in 0..lanes {
                    a[l] = S::get(&umid[g.wrapping_sub(rt_l[l]) & mask], l);
                    b[l] = S::get(&ub[(g + 1).wrapping_sub(rt_l[l]) & mask], l);
                }
                (S::load(&a[..lanes]), S::load(&b[..lanes]))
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
                let hist_t = s.less_than_f64s(nf, nh_t);
                let hist_m = s.less_than_f64s(nf, nh_m);
                (
                    s.select_f64s(hist_t, z, mid_t),
                    s.select_f64s(hist_m, z, mid_m),
                    s.select_f64s(hist_t, z, node_t),
                    s.select_f64s(hist_m, z, node_m),
                )
            };

            // Stages 2 and 3 (t_n + h/2).
            let sa = half_step(s, hhv, q0, &etd, [x, v, i, u, w], [v, dv1, e1, n1, dw1]);
            let [_, va, ia, ua, _] = sa;
            let dv2 = law::accel(s, neg_c, va, gm, udm, dm);
            let (e2, n2, dw2) = later_stage::<S, L>(s, &k, &c, etd.rate, sa, umm);
            let sb = half_step(s, hhv, q0, &etd, [x, v, i, u, w], [va, dv2, e2, n2, dw2]);
            let [_, vb, _, _, _] = sb;
            let dv3 = law::accel(s, neg_c, vb, gm, udm, dm);
            let (e3, n3, dw3) = later_stage::<S, L>(s, &k, &c, etd.rate, sb, umm);

            // Stage 4 (t_n + h).
            let xc = lane::axpy(s, x, hv, vb);
            let vc = lane::axpy(s, v, hv, dv3);
            let ic = lane::etd_end(s, ia, q0, c.two, e3, e1);
            let uc = lane::etd_end(s, s.mul_f64s(etd.e2, ua), etd.q, c.two, n3, n1);
            let wc = lane::axpy(s, w, hv, dw3);
            let dv4 = law::accel(s, neg_c, vc, g1, ude, d1);
            let (e4, n4, dw4) = later_stage::<S, L>(s, &k, &c, etd.rate, [xc, vc, ic, uc, wc], ume);

            // Combination: RK4 for x, v, W; ETDRK4 for I (rate 0) and u.
            x = lane::rk4_update(s, x, s6, c.two, [v, va, vb, vc]);
            v = lane::rk4_update(s, v, s6, c.two, [dv1, dv2, dv3, dv4]);
            w = lane::rk4_update(s, w, s6, c.two, [dw1, dw2, dw3, dw4]);
            i = lane::etd_update(s, i, [f1_0, f2x2_0, f3_0], [e1, e2, e3, e4]);
            let un = lane::etd_update(
                s,
                s.mul_f64s(etd.e, u),
                [etd.f1, etd.f2x2, etd.f3],
                [n1, n2, n3, n4],
            );
            // Controller::project (anti-windup clamp); the commanded input is the clamped state.
            u = if L::FILTER { law::clamp(s, &c, un) } else { un };
            let u_out = if L::FILTER {
                u
            } else {
                output::<S, L>(s, &k, &c, x, v, i, u)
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
            let quick_bad = s.not_m64s(s.less_than_or_equal_f64s(quick, qb));
            ub[(g + 1) & mask] = u_out;
            dub[(g + 1) & mask] = z;
            let nf1 = s.add_f64s(nf, c.one);
            (ud0, um0) = if L::FILTER {
                (node_t, node_m)
            } else {
                (
                    s.select_f64s(s.less_than_f64s(nf1, nh_t), z, node_t),
                    s.select_f64s(s.less_than_f64s(nf1, nh_m), z, node_m),
                )
            };
            let e = law::error(s, &c, x);
            let ae = s.abs_f64s(e);
            // NaN or |e| > e_bound.
            let e_bad = s.not_m64s(s.less_than_or_equal_f64s(ae, eb));
            let t1 = s.mul_f64s(nf1, hv);
            sum = law::fitness_add(s, sum, ke, t1, e);
            if F::SAMPLES {
                let clean = s.not_m64s(s.or_m64s(quick_bad, e_bad));
                acc.step(s, &acc_c, clean, nf1, t1, e, ae, u_out, sum);
            }
            nf = nf1;
            (g0, d0) = (g1, d1);
            let done = s.equal_f64s(nf1, n_end);
            // The fitness cap: the sum passed it (FitnessOnly::with_cap).
            let over = s.greater_than_f64s(sum, capv);
            let attention = s.and_m64s(
                s.greater_than_f64s(active, z),
                s.or_m64s(s.or_m64s(quick_bad, e_bad), s.or_m64s(done, over)),
            );
            g += 1;
            stats.lane_steps += lanes as u64;
            if s.any(attention) {
                for l in 0..lanes {
                    if cand[l] == usize::MAX {
                        continue;
                    }
                    let t1l = S::get(&t1, l);
                    let vals = [
                        S::get(&x, l),
                        S::get(&v, l),
                        S::get(&i, l),
                        S::get(&u, l),
                        S::get(&w, l),
                        S::get(&u_out, l),
                    ];
                    let diverged = !S::get(&un, l).is_finite()
                        || vals
                            .iter()
                            .any(|a| !a.is_finite() || a.abs() > p.divergence_bound);
                    let el = shared.setpoint_m - vals[0];
                    let failed = diverged || el.is_nan() || el.abs() > fit.e_bound_m;
                    let completed = S::get(&nf1, l) == p.n_steps as f64;
                    if let Some(setup) = setups[l].filter(|_| F::SAMPLES) {
                        // The kernel's `quick_bad` and `e_bad`, for this lane.
                        let clean = S::get(&quick, l) <= p.divergence_bound
                            && S::get(&ae, l) <= fit.e_bound_m;
                        if clean && !completed {
                            continue;
                        }
                        let mut o = MetricsObserver::from_parts(setup, acc.get(l));
                        let outcome = if diverged {
                            Outcome::Diverged {
                                t_s: t1l,
                                non_finite: true,
                            }
                        } else if !clean
                            && samples::observe(
                                &mut o,
                                S::get(&nf1, l) as usize,
                                t1l,
                                [vals[0], vals[1]],
                                vals[5],
                            )
                        {
                            Outcome::Stopped { t_s: t1l }
                        } else if completed {
                            Outcome::Completed
                        } else {
                            // Only the quick test tripped: the node is observed, the run goes on.
                            acc.set(l, &o.parts(), &setup);
                            continue;
                        };
                        feed.put_metrics(cand[l], o.finish(outcome));
                    } else {
                        let capped = S::get(&sum, l) > S::get(&capv, l);
                        if !(failed || completed || capped) {
                            continue;
                        }
                        feed.put(
                            cand[l],
                            if failed {
                                fit.failed(t1l)
                            } else {
                                S::get(&sum, l)
                            },
                        );
                    }
                    stats.candidate_steps += (g - start[l]) as u64;
                    refill!(l, g);
                    if cand[l] == usize::MAX {
                        n_active -= 1;
                    }
                }
                past = horizon(&cand, &start);
                any_plain = plain_rate(&cand, &etd.wt);
            }
            assert!(g < past, "lane kernel: a lane ran past its last step");
        }
        stats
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
