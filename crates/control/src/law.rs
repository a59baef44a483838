//! The closed loop's algebra written once, generic over the lane type: the plant's acceleration
//! (eq. (4)), the RTDC law (eqs. (8), (12)), the RC law (Section 4), the cable limit (clamp and
//! anti-windup freeze), the slow-manifold rates of a stiff filter and the Section 4 fitness sum.
//!
//! Each function is called with [`Scalar`] (one `f64` lane) by the scalar controllers and the
//! plant ([`crate::Rtdc`], [`crate::Rc`], [`crate::TuavPlant`]), and with a SIMD vector by the
//! lane kernel (`lanes.rs`), so both compute every candidate's numbers with the same operations in
//! the same order: a numerics change is one edit here. The only difference between the two is
//! the target's `min`/`max` for NaN and signed-zero operands (see [`freeze`]).

use tautline_dynamics::lane::{Lanes, Scalar};

/// The constants a law reads, splatted over the lanes.
#[derive(Clone, Copy)]
pub(crate) struct LawConsts<L: Lanes> {
    pub(crate) zero: L::V,
    pub(crate) one: L::V,
    pub(crate) two: L::V,
    /// Lower bound of `u` (m/s^2).
    pub(crate) lo: L::V,
    /// Upper bound of `u` (m/s^2).
    pub(crate) hi: L::V,
    /// Set-point `x_d` (m).
    pub(crate) sp: L::V,
    pub(crate) inf: L::V,
    pub(crate) neg_inf: L::V,
}

impl<L: Lanes> LawConsts<L> {
    /// The constants for cable bounds `lo <= hi` and set-point `sp_m`.
    #[inline(always)]
    pub(crate) fn new(s: L, lo: f64, hi: f64, sp_m: f64) -> Self {
        Self {
            zero: s.splat_f64s(0.0),
            one: s.splat_f64s(1.0),
            two: s.splat_f64s(2.0),
            lo: s.splat_f64s(lo),
            hi: s.splat_f64s(hi),
            sp: s.splat_f64s(sp_m),
            inf: s.splat_f64s(f64::INFINITY),
            neg_inf: s.splat_f64s(f64::NEG_INFINITY),
        }
    }
}

/// The scalar constants of a law with set-point `sp_m` and cable bounds `(lo, hi)`.
#[inline(always)]
pub(crate) fn scalar_consts(lo: f64, hi: f64, sp_m: f64) -> LawConsts<Scalar> {
    LawConsts::new(Scalar, lo, hi, sp_m)
}

/// The tracking error `e = x_d - x` (m).
#[inline(always)]
pub(crate) fn error<L: Lanes>(s: L, c: &LawConsts<L>, x: L::V) -> L::V {
    s.sub_f64s(c.sp, x)
}

/// `u` clamped into the cable's bounds, as `min(max(u, lo), hi)`: with [`Scalar`] this is
/// `f64::clamp` bit for bit (NaN included); a vector target's min/max give the same number for
/// every finite `u` (only the sign of a zero result can differ).
#[inline(always)]
pub(crate) fn clamp<L: Lanes>(s: L, c: &LawConsts<L>, u: L::V) -> L::V {
    s.min_f64s(s.max_f64s(u, c.lo), c.hi)
}

/// The anti-windup freeze: `du` with its outward part removed at a bound, `min(du, 0)` where
/// `u >= hi` and `max(., 0)` where `u <= lo` (conditional integration).
///
/// On one lane ([`Scalar`], and the kernel's scalar lanes) it is that branch,
/// `if (u >= hi && du > 0) || (u <= lo && du < 0) { 0 } else { du }`, which the select form
/// equals bit for bit on [`Scalar`], NaN and signed zeros included (`lanes::tests::scalar_freezes_agree_with_the_branch_on_nan_and_signed_zeros`). Where a blend is slow ([`Lanes::BLEND_IS_SLOW`]) it is written
/// with masks ([`freeze_masked`]); the two forms give the same bits for every non-NaN `du`
/// (`lanes::tests::both_freezes_give_the_same_bits`). A NaN `du` (which no run reaches: gains are
/// at most 1e12 and states at most 1e9 at a step's start, so no stage overflows) stays NaN with
/// [`Scalar`], but on a vector target becomes 0 at the upper bound and, in the masked form,
/// `+inf` elsewhere; either way the step's filter update is not finite, so the run fails at the
/// same step with the same fitness.
#[inline(always)]
pub(crate) fn freeze<L: Lanes>(s: L, c: &LawConsts<L>, u: L::V, du: L::V) -> L::V {
    if L::LANES == 1 {
        // One lane: the branch itself (well predicted: a bound is rarely active), which is what
        // the select form computes, NaN and signed zeros included, in fewer instructions.
        let (u, du) = (L::get(&u, 0), L::get(&du, 0));
        let (lo, hi) = (L::get(&c.lo, 0), L::get(&c.hi, 0));
        let frozen = (u >= hi && du > 0.0) || (u <= lo && du < 0.0);
        return s.splat_f64s(if frozen { 0.0 } else { du });
    }
    if L::BLEND_IS_SLOW {
        freeze_masked(s, c, u, du)
    } else {
        freeze_select(s, c, u, du)
    }
}

/// [`freeze`] as `max(min(du, top), bottom)` with `top = 0` where `u >= hi` (else `+inf`) and
/// `bottom = 0` where `u <= lo` (else `-inf`): the same `min`/`max` instructions with the same
/// operand order as [`freeze_select`] wherever a bound holds, and `du` itself elsewhere. The
/// bounds are masks of `u` only: two single-uop `and-not`s off the `du` chain instead of two
/// blends on it.
#[inline(always)]
pub(crate) fn freeze_masked<L: Lanes>(s: L, c: &LawConsts<L>, u: L::V, du: L::V) -> L::V {
    let top = s.select_f64s(s.greater_than_or_equal_f64s(u, c.hi), c.zero, c.inf);
    let bottom = s.select_f64s(s.less_than_or_equal_f64s(u, c.lo), c.zero, c.neg_inf);
    s.max_f64s(s.min_f64s(du, top), bottom)
}

/// [`freeze`] as two selects: `min(du, 0)` where `u >= hi`, then `max(., 0)` where `u <= lo`.
#[inline(always)]
pub(crate) fn freeze_select<L: Lanes>(s: L, c: &LawConsts<L>, u: L::V, du: L::V) -> L::V {
    let t = s.select_f64s(
        s.greater_than_or_equal_f64s(u, c.hi),
        s.min_f64s(du, c.zero),
        du,
    );
    s.select_f64s(s.less_than_or_equal_f64s(u, c.lo), s.max_f64s(t, c.zero), t)
}

/// Eq. (4)'s acceleration with the signed drag, `(((-c) v) |v| + g u(t - tau)) + d` (m/s^2).
#[inline(always)]
pub(crate) fn accel<L: Lanes>(s: L, neg_c: L::V, v: L::V, g: L::V, ud: L::V, d: L::V) -> L::V {
    s.add_f64s(
        s.add_f64s(
            s.mul_f64s(s.mul_f64s(neg_c, v), s.abs_f64s(v)),
            s.mul_f64s(g, ud),
        ),
        d,
    )
}

/// The RTDC's gains as a law reads them (eqs. (8), (12)).
#[derive(Clone, Copy)]
pub(crate) struct RtdcLaw<V> {
    pub(crate) alpha: V,
    pub(crate) beta: V,
    /// `-gamma`.
    pub(crate) neg_gamma: V,
    pub(crate) k: V,
    /// `K / (gamma + K)`: the filter's static gain.
    pub(crate) k_over_rate: V,
}

/// RTDC, eqs. (8) and (12): `(e, u')` with `lambda = ((-v + alpha e) + beta I) - window - u` and
/// `u' = (-gamma) u + K lambda`, frozen at a bound. `window` is `gamma W` (0 for the comparison
/// form without the history term).
#[inline(always)]
#[allow(
    clippy::too_many_arguments,
    reason = "one argument per state of the loop, as the stage helpers of the driver"
)]
pub(crate) fn rtdc_rhs<L: Lanes>(
    s: L,
    c: &LawConsts<L>,
    g: &RtdcLaw<L::V>,
    x: L::V,
    v: L::V,
    i: L::V,
    u: L::V,
    window: L::V,
) -> (L::V, L::V) {
    let e = error(s, c, x);
    // -v + alpha e is alpha e - v, bit for bit.
    let drive = s.sub_f64s(
        s.add_f64s(s.sub_f64s(s.mul_f64s(g.alpha, e), v), s.mul_f64s(g.beta, i)),
        window,
    );
    let lambda = s.sub_f64s(drive, u);
    let du = s.add_f64s(s.mul_f64s(g.neg_gamma, u), s.mul_f64s(g.k, lambda));
    (e, freeze(s, c, u, du))
}

/// The RTDC filter's slow-manifold rate `K m' / (gamma + K)` with
/// `m' = ((-v') - alpha v) + beta e - window_rate` (`window_rate = gamma W'`, `e' = -v`,
/// `e'' = -v'`); see [`crate::exact_rate_weight`].
#[inline(always)]
pub(crate) fn rtdc_slow_rate<L: Lanes>(
    s: L,
    c: &LawConsts<L>,
    g: &RtdcLaw<L::V>,
    x: L::V,
    v: L::V,
    dv: L::V,
    window_rate: L::V,
) -> L::V {
    let e = error(s, c, x);
    // ((-v') - alpha v) + beta e is beta e - (v' + alpha v), bit for bit except the sign of a
    // zero: when v' + alpha v is 0 and beta e is -0 (e = -0, or beta = 0 with e < 0), the first
    // gives +0 and this -0; a zero rate's sign does not reach any output (the goldens and
    // `reproduce --check` match with either form).
    let dm = s.sub_f64s(
        s.sub_f64s(
            s.mul_f64s(g.beta, e),
            s.add_f64s(dv, s.mul_f64s(g.alpha, v)),
        ),
        window_rate,
    );
    s.mul_f64s(g.k_over_rate, dm)
}

/// The RC's gains as a law reads them (Section 4).
#[derive(Clone, Copy)]
pub(crate) struct RcLaw<V> {
    /// `-Kd`.
    pub(crate) neg_kd: V,
    pub(crate) kp: V,
    pub(crate) ki: V,
    pub(crate) k1: V,
    /// `1/K2` (0 for the algebraic law).
    pub(crate) inv_k2: V,
}

/// The RC's drive `K1 (((-Kd) v + Kp e) + Ki I)` (its filter's input, or the algebraic law).
#[inline(always)]
pub(crate) fn rc_drive<L: Lanes>(
    s: L,
    c: &LawConsts<L>,
    g: &RcLaw<L::V>,
    x: L::V,
    v: L::V,
    i: L::V,
) -> L::V {
    let e = error(s, c, x);
    s.mul_f64s(
        g.k1,
        s.add_f64s(
            s.add_f64s(s.mul_f64s(g.neg_kd, v), s.mul_f64s(g.kp, e)),
            s.mul_f64s(g.ki, i),
        ),
    )
}

/// RC with a filter: `(e, u')` with `u' = (drive - u) / K2`, frozen at a bound.
#[inline(always)]
pub(crate) fn rc_rhs<L: Lanes>(
    s: L,
    c: &LawConsts<L>,
    g: &RcLaw<L::V>,
    x: L::V,
    v: L::V,
    i: L::V,
    u: L::V,
) -> (L::V, L::V) {
    let drive = rc_drive(s, c, g, x, v, i);
    let du = s.mul_f64s(s.sub_f64s(drive, u), g.inv_k2);
    (error(s, c, x), freeze(s, c, u, du))
}

/// The rate of the RC's drive, `K1 ((((-Kd) v') - Kp v) + Ki e)` (`e' = -v`, `e'' = -v'`,
/// `I' = e`): the algebraic law's rate, and the slow-manifold rate of a stiff filter.
#[inline(always)]
pub(crate) fn rc_slow_rate<L: Lanes>(
    s: L,
    c: &LawConsts<L>,
    g: &RcLaw<L::V>,
    x: L::V,
    v: L::V,
    dv: L::V,
) -> L::V {
    let e = error(s, c, x);
    s.mul_f64s(
        g.k1,
        s.add_f64s(
            s.sub_f64s(s.mul_f64s(g.neg_kd, dv), s.mul_f64s(g.kp, v)),
            s.mul_f64s(g.ki, e),
        ),
    )
}

/// The Hermite derivative of a filter's output inside the bounds: the exact rate `du` blended
/// with the slow-manifold rate, `wt du + (1 - wt) slow`, frozen at a bound
/// ([`crate::exact_rate_weight`]; `one_minus_wt = 1 - wt`).
#[inline(always)]
pub(crate) fn blended_rate<L: Lanes>(
    s: L,
    c: &LawConsts<L>,
    u: L::V,
    du: L::V,
    wt: L::V,
    one_minus_wt: L::V,
    slow: L::V,
) -> L::V {
    freeze(
        s,
        c,
        u,
        s.add_f64s(s.mul_f64s(wt, du), s.mul_f64s(one_minus_wt, slow)),
    )
}

/// The Section 4 fitness sum after node `n >= 1` ([`crate::FitnessConstants`]):
/// `sum + ((K_e t_n) e_n) e_n`.
#[inline(always)]
pub(crate) fn fitness_add<L: Lanes>(s: L, sum: L::V, k_e: L::V, t: L::V, e: L::V) -> L::V {
    s.add_f64s(sum, s.mul_f64s(s.mul_f64s(s.mul_f64s(k_e, t), e), e))
}
