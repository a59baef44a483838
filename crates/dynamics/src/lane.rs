//! The step's arithmetic written once, generic over the lane type.
//!
//! [`Lanes`] is the per-lane `f64` arithmetic a closed-loop step needs. [`Scalar`] implements it
//! on plain `f64` (one lane), and the driver ([`crate::ContinuousSim::run`]) and the delay line use
//! it; a lane-batched integrator elsewhere (the SIMD fitness kernel of `tautline-control`)
//! implements it on vectors of `f64` and calls the same stage functions below, so both compute
//! every lane's numbers with the same operations in the same order. Nothing here knows of SIMD:
//! the trait is arithmetic only.
//!
//! The stage functions are the ETDRK4 / RK4 formulas of [`crate::EtdCoefficients`] (Cox and
//! Matthews 2002, eqs. (26)-(29)) and the cubic Hermite read of the delay line.
//!
//! `min`, `max` and `select` of [`Scalar`] are branches with the operand order of `f64::clamp`
//! and of a plain `if`: `min(a, b)` is `a` unless `b < a`, `max(a, b)` is `a` unless `b > a`, so
//! NaN and signed zeros pass through as they do in the branchy scalar code these functions
//! replaced. A vector implementation may differ from them only for NaN and signed-zero operands
//! (its target's instructions), which the callers document where they matter.

/// Per-lane `f64` arithmetic over [`Lanes::LANES`] lanes, operation by operation (never fused).
pub trait Lanes: Copy {
    /// A vector of `f64` lanes.
    type V: Copy;
    /// A lane mask.
    type M: Copy;
    /// Lanes of one `V`.
    const LANES: usize;
    /// True where a variable blend costs more than an `and-not` on the target (a lane kernel then
    /// writes masked forms of selects; see `tautline-control`'s `law::freeze`).
    const BLEND_IS_SLOW: bool;

    /// Every lane `x`.
    fn splat_f64s(self, x: f64) -> Self::V;
    /// `a + b`.
    fn add_f64s(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a - b`.
    fn sub_f64s(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a * b` (never fused).
    fn mul_f64s(self, a: Self::V, b: Self::V) -> Self::V;
    /// `a / b` (IEEE, correctly rounded: the same bits in every lane as the scalar `/`).
    fn div_f64s(self, a: Self::V, b: Self::V) -> Self::V;
    /// `min(a, b)` (see the module docs for NaN and signed zeros).
    fn min_f64s(self, a: Self::V, b: Self::V) -> Self::V;
    /// `max(a, b)` (see the module docs for NaN and signed zeros).
    fn max_f64s(self, a: Self::V, b: Self::V) -> Self::V;
    /// `|a|`.
    fn abs_f64s(self, a: Self::V) -> Self::V;
    /// `m ? a : b` per lane.
    fn select_f64s(self, m: Self::M, a: Self::V, b: Self::V) -> Self::V;
    /// `a == b`.
    fn equal_f64s(self, a: Self::V, b: Self::V) -> Self::M;
    /// `a > b`.
    fn greater_than_f64s(self, a: Self::V, b: Self::V) -> Self::M;
    /// `a >= b`.
    fn greater_than_or_equal_f64s(self, a: Self::V, b: Self::V) -> Self::M;
    /// `a < b`.
    fn less_than_f64s(self, a: Self::V, b: Self::V) -> Self::M;
    /// `a <= b`.
    fn less_than_or_equal_f64s(self, a: Self::V, b: Self::V) -> Self::M;
    /// `a && b`.
    fn and_m64s(self, a: Self::M, b: Self::M) -> Self::M;
    /// `a || b`.
    fn or_m64s(self, a: Self::M, b: Self::M) -> Self::M;
    /// `!a`.
    fn not_m64s(self, a: Self::M) -> Self::M;
    /// True when any lane of `m` is set.
    fn any(self, m: Self::M) -> bool;
    /// Writes lane `lane` of `v`.
    fn set(v: &mut Self::V, lane: usize, x: f64);
    /// Reads lane `lane` of `v`.
    fn get(v: &Self::V, lane: usize) -> f64;
    /// The vector of `a[..LANES]`.
    fn load(a: &[f64]) -> Self::V;
}

/// One plain `f64` lane: the arithmetic of the scalar driver and the scalar controllers.
#[derive(Debug, Clone, Copy, Default)]
pub struct Scalar;

impl Lanes for Scalar {
    type V = f64;
    type M = bool;
    const LANES: usize = 1;
    const BLEND_IS_SLOW: bool = false;

    #[inline(always)]
    fn splat_f64s(self, x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn add_f64s(self, a: f64, b: f64) -> f64 {
        a + b
    }
    #[inline(always)]
    fn sub_f64s(self, a: f64, b: f64) -> f64 {
        a - b
    }
    #[inline(always)]
    fn mul_f64s(self, a: f64, b: f64) -> f64 {
        a * b
    }
    #[inline(always)]
    fn div_f64s(self, a: f64, b: f64) -> f64 {
        a / b
    }
    #[inline(always)]
    fn min_f64s(self, a: f64, b: f64) -> f64 {
        if b < a { b } else { a }
    }
    #[inline(always)]
    fn max_f64s(self, a: f64, b: f64) -> f64 {
        if b > a { b } else { a }
    }
    #[inline(always)]
    fn abs_f64s(self, a: f64) -> f64 {
        a.abs()
    }
    #[inline(always)]
    fn select_f64s(self, m: bool, a: f64, b: f64) -> f64 {
        if m { a } else { b }
    }
    #[inline(always)]
    fn equal_f64s(self, a: f64, b: f64) -> bool {
        a == b
    }
    #[inline(always)]
    fn greater_than_f64s(self, a: f64, b: f64) -> bool {
        a > b
    }
    #[inline(always)]
    fn greater_than_or_equal_f64s(self, a: f64, b: f64) -> bool {
        a >= b
    }
    #[inline(always)]
    fn less_than_f64s(self, a: f64, b: f64) -> bool {
        a < b
    }
    #[inline(always)]
    fn less_than_or_equal_f64s(self, a: f64, b: f64) -> bool {
        a <= b
    }
    #[inline(always)]
    fn and_m64s(self, a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn or_m64s(self, a: bool, b: bool) -> bool {
        a || b
    }
    #[inline(always)]
    fn not_m64s(self, a: bool) -> bool {
        !a
    }
    #[inline(always)]
    fn any(self, m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn set(v: &mut f64, _lane: usize, x: f64) {
        *v = x;
    }
    #[inline(always)]
    fn get(v: &f64, _lane: usize) -> f64 {
        *v
    }
    #[inline(always)]
    fn load(a: &[f64]) -> f64 {
        a[0]
    }
}

/// `y + a x`: an explicit stage state (RK4's `y + (h/2) k`, `y + h k`).
#[inline(always)]
pub fn axpy<L: Lanes>(s: L, y: L::V, a: L::V, x: L::V) -> L::V {
    s.add_f64s(y, s.mul_f64s(a, x))
}

/// RK4's update `y + (h/6) ((k1 + 2 (k2 + k3)) + k4)`, with `s6 = h/6` and `two = 2`.
#[inline(always)]
pub fn rk4_update<L: Lanes>(s: L, y: L::V, s6: L::V, two: L::V, k: [L::V; 4]) -> L::V {
    let [k1, k2, k3, k4] = k;
    axpy(
        s,
        y,
        s6,
        s.add_f64s(s.add_f64s(k1, s.mul_f64s(two, s.add_f64s(k2, k3))), k4),
    )
}

/// ETDRK4's half-step states `a_n = e2 x + q N(x)` and `b_n = e2 x + q N(a_n)` (Cox-Matthews
/// eq. (26)-(27)), with `ex = e2 x` (or `x` itself for a state without decay, `e2 = 1`).
#[inline(always)]
pub fn etd_half<L: Lanes>(s: L, ex: L::V, q: L::V, n: L::V) -> L::V {
    axpy(s, ex, q, n)
}

/// ETDRK4's end stage `c_n = e2 a_n + q (2 N(b_n) - N(x))` (Cox-Matthews eq. (28)), with
/// `ea = e2 a_n` (or `a_n` itself without decay).
#[inline(always)]
pub fn etd_end<L: Lanes>(s: L, ea: L::V, q: L::V, two: L::V, n3: L::V, n1: L::V) -> L::V {
    axpy(s, ea, q, s.sub_f64s(s.mul_f64s(two, n3), n1))
}

/// ETDRK4's update `e x + f1 N(x) + f2x2 (N(a_n) + N(b_n)) + f3 N(c_n)` (Cox-Matthews eq. (29)),
/// summed left to right, with `ex = e x` (or `x` itself without decay).
#[inline(always)]
pub fn etd_update<L: Lanes>(s: L, ex: L::V, f: [L::V; 3], n: [L::V; 4]) -> L::V {
    let [f1, f2x2, f3] = f;
    let [n1, n2, n3, n4] = n;
    s.add_f64s(
        s.add_f64s(
            s.add_f64s(ex, s.mul_f64s(f1, n1)),
            s.mul_f64s(f2x2, s.add_f64s(n2, n3)),
        ),
        s.mul_f64s(f3, n4),
    )
}

/// The cubic Hermite read `(w0 u_a + w1 u_b) + (w2 du_a + w3 du_b)` between two nodes, with the
/// weights of [`crate::DelayLine`] (already scaled by `h` for the derivatives).
#[inline(always)]
pub fn hermite<L: Lanes>(s: L, w: &[L::V; 4], ua: L::V, ub: L::V, dua: L::V, dub: L::V) -> L::V {
    s.add_f64s(
        s.add_f64s(s.mul_f64s(w[0], ua), s.mul_f64s(w[1], ub)),
        s.add_f64s(s.mul_f64s(w[2], dua), s.mul_f64s(w[3], dub)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_min_max_keep_the_branchy_order() {
        let s = Scalar;
        // `f64::clamp`'s semantics: NaN passes through, and equal operands give the first.
        assert!(s.max_f64s(f64::NAN, 0.0).is_nan());
        assert!(s.min_f64s(f64::NAN, 0.0).is_nan());
        assert!(s.min_f64s(-0.0, 0.0).is_sign_negative());
        assert!(s.max_f64s(-0.0, 0.0).is_sign_negative());
        assert_eq!(s.min_f64s(1.0, 2.0), 1.0);
        assert_eq!(s.max_f64s(1.0, 2.0), 2.0);
        for u in [-3.0, -0.0, 0.0, 0.5, 7.0, f64::INFINITY, f64::NEG_INFINITY] {
            let c = s.min_f64s(s.max_f64s(u, -2.0), 1.0);
            assert_eq!(c.to_bits(), u.clamp(-2.0, 1.0).to_bits(), "u = {u}");
        }
    }

    /// Each formula sums in the documented order, bit for bit. The operands are chosen so that
    /// another association gives other bits (checked in the test), so a reordering fails it.
    #[test]
    fn stage_formulas_sum_in_their_order() {
        let s = Scalar;
        let third = 1.0 / 3.0;
        let (y, s6) = (0.3, 1.0);
        let k = [5.0 / 9.0, -1.1, 1.3, 0.1];
        let want: f64 = y + s6 * ((k[0] + 2.0 * (k[1] + k[2])) + k[3]);
        let other: f64 = y + s6 * (k[0] + (2.0 * (k[1] + k[2]) + k[3]));
        assert_ne!(
            want.to_bits(),
            other.to_bits(),
            "the operands must tell the orders apart"
        );
        assert_eq!(rk4_update(s, y, s6, 2.0, k).to_bits(), want.to_bits());
        let half: f64 = 0.9 * y + 0.004 * third;
        assert_eq!(etd_half(s, 0.9 * y, 0.004, third).to_bits(), half.to_bits());
        let end: f64 = 0.5 + 0.004 * (2.0 * third - 0.1);
        assert_eq!(
            etd_end(s, 0.5, 0.004, 2.0, third, 0.1).to_bits(),
            end.to_bits()
        );
        let (f, n) = ([0.2, 0.3, third], [0.1, 1e-16, 0.7, -1.3]);
        let want_u: f64 = ((0.1 + f[0] * n[0]) + f[1] * (n[1] + n[2])) + f[2] * n[3];
        let other_u: f64 = 0.1 + (f[0] * n[0] + (f[1] * (n[1] + n[2]) + f[2] * n[3]));
        assert_ne!(want_u.to_bits(), other_u.to_bits());
        assert_eq!(etd_update(s, 0.1, f, n).to_bits(), want_u.to_bits());
        let w = [third, 0.1, 0.1, 1e-16];
        let (ua, ub, da, db) = (0.7, 0.9, 0.6, 2.0 / 7.0);
        let want_r: f64 = (w[0] * ua + w[1] * ub) + (w[2] * da + w[3] * db);
        let other_r: f64 = ((w[0] * ua + w[1] * ub) + w[2] * da) + w[3] * db;
        assert_ne!(want_r.to_bits(), other_r.to_bits());
        assert_eq!(hermite(s, &w, ua, ub, da, db).to_bits(), want_r.to_bits());
    }
}
