//! The paper's controllers as [`Controller`] (continuous) and [`SampledController`] (zero-order
//! hold) implementations for the driver of `tautline-dynamics`: RTDC, eqs. (8) and (12), and the
//! comparison controller RC of Section 4.
//!
//! Both have the controller state `xc = [I, u]` with `I = int_0^t e ds` (m s) and the filter state
//! `u` (m/s^2), the commanded input. The error is `e = x_d - x`, so `e' = -x'` (constant setpoint).
//! The driver supplies the window `W = int_{t - tau_max}^t u ds` (m/s) and integrates the linear
//! decay of `u` exactly (ETDRK4 with the rate from `decay_rates`).

use tautline_dynamics::lane::Scalar;
use tautline_dynamics::{Controller, SampledController, Stage, StageValues};

use crate::law::{self, LawConsts, RcLaw, RtdcLaw};
use crate::params::{ValidRc, ValidRtdc};
use crate::plant::InputLimit;

/// A controller of the tethered-UAV loop that runs in both controller models (continuous and
/// sampled-data). Every type implementing both driver traits is one; a new controller (a Smith
/// predictor, a plain PID) implements them and gets one arm in `Evaluator`'s dispatch, nothing in
/// the driver.
pub trait LoopController<const NC: usize>:
    Controller<2, NC> + SampledController<2, NC> + Sync
{
}

impl<const NC: usize, T> LoopController<NC> for T where
    T: Controller<2, NC> + SampledController<2, NC> + Sync
{
}

/// The exact step of `u' = -c u + b` over `T` with `b` constant: `u(T) = a u(0) + w b` with
/// `a = exp(-c T)` and `w = (1 - a)/c` (`T` when `c = 0`). Stable and exact for any `c T >= 0`.
#[inline]
pub fn decay_step(c: f64, period_s: f64) -> (f64, f64) {
    let z = -c * period_s;
    let a = z.exp();
    let w = if c > 0.0 { -z.exp_m1() / c } else { period_s };
    (a, w)
}

/// Weight of the exact filter derivative in the Hermite data, `exp(-(a h)^4)`: 1 (to within
/// `(a h)^4`) for a non-stiff filter, 0 for a stiff one, smooth in between.
///
/// Why: in the stiff limit ETDRK4 returns `u_{n+1} ~ N(c_n)/a` with the end stage `c_n` only
/// second-order accurate, so `u` carries an `O(h^2)` error and the exact rate `a (m - u)` carries
/// `a` times it (with `K2 = 1e-8 s` the position ends 20 m off). The slow-manifold rate (the chain
/// rule of the filter's static gain times its drive) is what the filter output follows there, with
/// a bias of order `m''/a`. The blend keeps fourth order for `a h << 1`
/// (bias `(a h)^4 m''/a`) and bounded errors for any `a h`.
#[inline(always)]
pub fn exact_rate_weight(rate: f64, step_s: f64) -> f64 {
    let z = rate * step_s;
    let z2 = z * z;
    (-(z2 * z2)).exp()
}

/// The robust time-delay compensator (RTDC), eqs. (8) and (12):
///
/// ```text
/// lambda = e' + alpha e + beta int_0^t e - gamma W - u          (8)
/// u      = K / (gamma + s) lambda,  i.e.  u' = -gamma u + K lambda
///        = -(gamma + K) u + K (e' + alpha e + beta I - gamma W)  (12)
/// ```
///
/// The decay rate `gamma + K` is integrated exactly (continuous model) or stepped exactly
/// (sampled model), so `gamma + K` far above `1/h` is stable. The cable limit acts on `u` as
/// anti-windup ([`InputLimit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rtdc {
    pub(crate) alpha: f64,
    pub(crate) beta: f64,
    pub(crate) gamma: f64,
    pub(crate) k: f64,
    pub(crate) setpoint_m: f64,
    pub(crate) limit: InputLimit,
    pub(crate) use_window: bool,
    /// `exact_rate_weight(gamma + K, h)`, computed once.
    pub(crate) rate_weight: f64,
}

impl Rtdc {
    /// The RTDC with validated gains, constant setpoint `x_d` (m), the cable limit, and the
    /// integrator's step `step_s` (s; only used to blend the rate of a stiff filter, see
    /// [`exact_rate_weight`]).
    pub fn new(p: ValidRtdc, setpoint_m: f64, limit: InputLimit, step_s: f64) -> Self {
        Self {
            alpha: p.alpha(),
            beta: p.beta(),
            gamma: p.gamma(),
            k: p.k(),
            setpoint_m,
            limit,
            use_window: true,
            rate_weight: exact_rate_weight(p.gamma() + p.k(), step_s),
        }
    }

    /// The same filter with the `- gamma W` term removed from `lambda` (the reading of RC as "RTDC
    /// without the history term", reading.md s.4); a comparison tool, not a paper controller.
    pub fn without_window(mut self) -> Self {
        self.use_window = false;
        self
    }

    /// The filtered error `lambda` of eq. (8) at `(y, I, u, W)`.
    #[inline(always)]
    pub fn lambda(&self, y: &[f64; 2], int_e: f64, u: f64, w: f64) -> f64 {
        self.drive(y, int_e, w) - u
    }

    /// `e' + alpha e + beta I - gamma W`: everything in `lambda` but `-u`.
    #[inline(always)]
    fn drive(&self, y: &[f64; 2], int_e: f64, w: f64) -> f64 {
        let e = self.setpoint_m - y[0];
        -y[1] + self.alpha * e + self.beta * int_e - self.window(w)
    }

    /// The history term `gamma W` of eq. (8) (0 without the window), and of its rate.
    #[inline(always)]
    fn window(&self, w: f64) -> f64 {
        if self.use_window { self.gamma * w } else { 0.0 }
    }

    /// The gains as [`crate::law`] reads them.
    #[inline(always)]
    pub(crate) fn law(&self) -> RtdcLaw<f64> {
        RtdcLaw {
            alpha: self.alpha,
            beta: self.beta,
            neg_gamma: -self.gamma,
            k: self.k,
            k_over_rate: self.k / (self.gamma + self.k),
        }
    }

    /// The set-point and the cable bounds as [`crate::law`] reads them.
    #[inline(always)]
    fn consts(&self) -> LawConsts<Scalar> {
        law::scalar_consts(self.limit.lo(), self.limit.hi(), self.setpoint_m)
    }
}

impl Controller<2, 2> for Rtdc {
    fn initial_state(&self, _y0: &[f64; 2]) -> [f64; 2] {
        // I(0) = 0 and u(0) = 0: the input is continuous at t = 0 (u = 0 before, eq. (4)).
        [0.0, 0.0]
    }

    fn decay_rates(&self) -> [f64; 2] {
        [0.0, self.gamma + self.k]
    }

    /// `I` has no decay; `u` decays at `gamma + K`.
    const DECAYING: [bool; 2] = [false, true];

    #[inline(always)]
    fn rhs(&self, _stage: Stage, y: &[f64; 2], xc: &[f64; 2], w: f64) -> [f64; 2] {
        let (e, du) = law::rtdc_rhs(
            Scalar,
            &self.consts(),
            &self.law(),
            y[0],
            y[1],
            xc[0],
            xc[1],
            self.window(w),
        );
        [e, du]
    }

    #[inline(always)]
    fn output(&self, _t: f64, _y: &[f64; 2], xc: &[f64; 2], _w: f64) -> f64 {
        law::clamp(Scalar, &self.consts(), xc[1])
    }

    #[inline(always)]
    fn output_rate(&self, at: &StageValues<'_, 2, 2>) -> f64 {
        let StageValues {
            y, dy, xc, dxc, dw, ..
        } = *at;
        if xc[1] > self.limit.hi() || xc[1] < self.limit.lo() {
            return 0.0;
        }
        let wt = self.rate_weight;
        if wt == 1.0 {
            return dxc[1];
        }
        // Slow manifold u = K m / (gamma + K): u' = K m' / (gamma + K), with
        // m' = e'' + alpha e' + beta e - gamma W' and e' = -v, e'' = -v'.
        let c = self.consts();
        let slow = law::rtdc_slow_rate(Scalar, &c, &self.law(), y[0], y[1], dy[1], self.window(dw));
        law::blended_rate(Scalar, &c, xc[1], dxc[1], wt, 1.0 - wt, slow)
    }

    fn project(&self, xc: &mut [f64; 2]) {
        xc[1] = law::clamp(Scalar, &self.consts(), xc[1]);
    }
}

impl SampledController<2, 2> for Rtdc {
    fn initial_state(&self, _y0: &[f64; 2]) -> [f64; 2] {
        [0.0, 0.0]
    }

    /// Measures at `t_k`, steps the filter exactly over one period with the drive held
    /// (`u <- a u + w K m`, `a = exp(-(gamma + K) T)`), clamps it, holds the new `u`, and advances
    /// `I` by the rectangle rule (`I <- I + T e_k`).
    fn sample(&self, _t: f64, y: &[f64; 2], xc: &mut [f64; 2], w: f64, period: f64) -> f64 {
        let e = self.setpoint_m - y[0];
        let m = self.drive(y, xc[0], w);
        let (a, wt) = decay_step(self.gamma + self.k, period);
        let u = self.limit.clamp(a * xc[1] + wt * self.k * m);
        xc[1] = u;
        xc[0] += period * e;
        u
    }
}

/// The comparison robust controller (RC) of Section 4:
///
/// ```text
/// K2 u' = -u + K1 (Kd e' + Kp e + Ki int_0^t e)
/// ```
///
/// For `K2 >= K2_ALGEBRAIC_S` the decay rate `1/K2` is integrated exactly; below it the law is
/// algebraic, `u = K1 (Kd e' + Kp e + Ki I)` (then `xc[1]` is unused and stays 0; the commanded
/// input is the driver's `u_cmd`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rc {
    pub(crate) kp: f64,
    pub(crate) ki: f64,
    pub(crate) kd: f64,
    pub(crate) k1: f64,
    pub(crate) k2: f64,
    pub(crate) algebraic: bool,
    pub(crate) setpoint_m: f64,
    pub(crate) limit: InputLimit,
    /// `1/K2` (0 when algebraic).
    pub(crate) inv_k2: f64,
    /// `exact_rate_weight(1/K2, h)`, computed once.
    pub(crate) rate_weight: f64,
}

impl Rc {
    /// The RC with validated gains, constant setpoint `x_d` (m), the cable limit, and the
    /// integrator's step `step_s` (s; only used to blend the rate of a stiff filter, see
    /// [`exact_rate_weight`]).
    pub fn new(p: ValidRc, setpoint_m: f64, limit: InputLimit, step_s: f64) -> Self {
        let q = p.params();
        Self {
            kp: q.kp,
            ki: q.ki,
            kd: q.kd,
            k1: q.k1,
            k2: q.k2,
            algebraic: p.is_algebraic(),
            setpoint_m,
            limit,
            inv_k2: if p.is_algebraic() { 0.0 } else { 1.0 / q.k2 },
            rate_weight: if p.is_algebraic() {
                1.0
            } else {
                exact_rate_weight(1.0 / q.k2, step_s)
            },
        }
    }

    /// `K1 (Kd e' + Kp e + Ki I)`: the filter's input.
    #[inline(always)]
    fn drive(&self, y: &[f64; 2], int_e: f64) -> f64 {
        law::rc_drive(Scalar, &self.consts(), &self.law(), y[0], y[1], int_e)
    }

    /// The gains as [`crate::law`] reads them.
    #[inline(always)]
    pub(crate) fn law(&self) -> RcLaw<f64> {
        RcLaw {
            neg_kd: -self.kd,
            kp: self.kp,
            ki: self.ki,
            k1: self.k1,
            inv_k2: self.inv_k2,
        }
    }

    /// The set-point and the cable bounds as [`crate::law`] reads them.
    #[inline(always)]
    fn consts(&self) -> LawConsts<Scalar> {
        law::scalar_consts(self.limit.lo(), self.limit.hi(), self.setpoint_m)
    }
}

impl Controller<2, 2> for Rc {
    fn initial_state(&self, _y0: &[f64; 2]) -> [f64; 2] {
        [0.0, 0.0]
    }

    /// `I` has no decay; `u` decays at `1/K2`.
    const DECAYING: [bool; 2] = [false, true];

    fn decay_rates(&self) -> [f64; 2] {
        if self.algebraic {
            [0.0, 0.0]
        } else {
            [0.0, self.inv_k2]
        }
    }

    #[inline(always)]
    fn rhs(&self, _stage: Stage, y: &[f64; 2], xc: &[f64; 2], _w: f64) -> [f64; 2] {
        let c = self.consts();
        if self.algebraic {
            return [law::error(Scalar, &c, y[0]), 0.0];
        }
        let (e, du) = law::rc_rhs(Scalar, &c, &self.law(), y[0], y[1], xc[0], xc[1]);
        [e, du]
    }

    #[inline(always)]
    fn output(&self, _t: f64, y: &[f64; 2], xc: &[f64; 2], _w: f64) -> f64 {
        let c = self.consts();
        if self.algebraic {
            law::clamp(Scalar, &c, self.drive(y, xc[0]))
        } else {
            law::clamp(Scalar, &c, xc[1])
        }
    }

    #[inline(always)]
    fn output_rate(&self, at: &StageValues<'_, 2, 2>) -> f64 {
        let StageValues { y, dy, xc, dxc, .. } = *at;
        // d/dt K1 (Kd e' + Kp e + Ki I) with e' = -v, e'' = -v', I' = e: the algebraic law's
        // rate, and the slow-manifold rate of a stiff filter.
        let c = self.consts();
        let slow = || law::rc_slow_rate(Scalar, &c, &self.law(), y[0], y[1], dy[1]);
        if self.algebraic {
            let u = self.drive(y, xc[0]);
            return if u > self.limit.hi() || u < self.limit.lo() {
                0.0
            } else {
                slow()
            };
        }
        if xc[1] > self.limit.hi() || xc[1] < self.limit.lo() {
            return 0.0;
        }
        let wt = self.rate_weight;
        if wt == 1.0 {
            return dxc[1];
        }
        law::blended_rate(Scalar, &c, xc[1], dxc[1], wt, 1.0 - wt, slow())
    }

    fn project(&self, xc: &mut [f64; 2]) {
        if !self.algebraic {
            xc[1] = law::clamp(Scalar, &self.consts(), xc[1]);
        }
    }
}

impl SampledController<2, 2> for Rc {
    fn initial_state(&self, _y0: &[f64; 2]) -> [f64; 2] {
        [0.0, 0.0]
    }

    /// `u <- a u + (1 - a) K1 (Kd e' + Kp e + Ki I)` with `a = exp(-T/K2)` (0 when algebraic),
    /// clamped and held; `I <- I + T e_k`.
    fn sample(&self, _t: f64, y: &[f64; 2], xc: &mut [f64; 2], _w: f64, period: f64) -> f64 {
        let e = self.setpoint_m - y[0];
        let m = self.drive(y, xc[0]);
        let a = if self.algebraic {
            0.0
        } else {
            (-period / self.k2).exp()
        };
        let u = self.limit.clamp(a * xc[1] + (1.0 - a) * m);
        xc[1] = u;
        xc[0] += period * e;
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decay_step_is_exact_and_stable() {
        let (a, w) = decay_step(0.0, 0.01);
        assert_eq!((a, w), (1.0, 0.01));
        let (a, w) = decay_step(1e6, 0.01);
        assert_eq!(a, 0.0);
        assert!((w - 1e-6).abs() < 1e-20);
        // Against the closed form u(T) = e^{-cT} u0 + (1 - e^{-cT}) b / c.
        let (c, t, u0, b) = (3.0, 0.2, 1.5, 2.0);
        let (a, w) = decay_step(c, t);
        let exact = (-c * t).exp() * u0 + (1.0 - (-c * t).exp()) * b / c;
        assert!((a * u0 + w * b - exact).abs() < 1e-15);
        // Tiny c: no cancellation.
        let (_, w) = decay_step(1e-12, 1.0);
        assert!((w - (1.0 - 0.5e-12)).abs() < 1e-15);
    }
}
