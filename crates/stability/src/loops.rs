//! The linearised closed loops of the paper, about hover, as [`LinearDde`]s.
//!
//! Plant (eq. (4) linearised): `x'' = g0 u(t - tau)`, `e = x_d - x` with `x_d = 0`, so
//! `e'' = -g0 u(t - tau)`; `g0` is the nominal coupling (the offset of `g(t)`, 1 in the paper) and the
//! drag `f(v) = -c v|v|` has `f'(0) = 0`, so it drops out. No saturation.
//!
//! - RTDC, eqs. (8) and (12): `lambda = e' + alpha e + beta int e - gamma W - u`,
//!   `W(t) = int_{t - tau_max}^t u`, `u' = -gamma u + K lambda`.
//!   State `z = [e, e', I, W, u]` (`I = int e`), delays `[tau, tau_max]`.
//!   Characteristic function (derived, and checked in the tests to equal `det Delta(s) / s`):
//!   `chi(s) = s^3 (s + gamma + K) + K gamma s^2 (1 - e^{-s tau_max}) + g0 K e^{-s tau} (s^2 + alpha s + beta)`.
//!   Carrying `W` as a state adds the root `s = 0` of `det Delta`: the functional
//!   `W(t) - int_{t - tau_max}^t u` is constant along every solution, so its mode (eigenvector
//!   `beta I = gamma W`, all else 0) is window bookkeeping, not loop dynamics. It is declared as a
//!   bookkeeping root and left out.
//! - RC (Section 4): `K2 u' = -u + K1 (Kd e' + Kp e + Ki int e)`. State `[e, e', I, u]` for `K2 > 0`;
//!   for `K2 = 0`, `u` is algebraic and the state is `[e, e', I]` with the delayed PID term.
//!   `chi(s) = s^3 (K2 s + 1) + g0 K1 e^{-s tau} (Kd s^2 + Kp s + Ki)` (`det Delta = chi / K2`, or
//!   `chi` when `K2 = 0`).
//!
//! Both characteristic functions are one [`QuasiPolynomial`]:
//! `chi(s) = P0(s) + e^{-s tau_max} Pw(s) + g e^{-s tau} N(s)`, built here
//! ([`LinearLoop::quasi_polynomial`]) from the controller, with `P0`'s real roots in closed form
//! (RTDC `0, 0, -gamma, -K`; RC `0, 0, 0` and `-1/K2` for `K2 > 0`). The root count
//! ([`crate::count`]) and the certificate ([`crate::certificate`]) read only this form, so a new
//! controller is a new arm of [`LoopGains`] and of the functions of this file.

use crate::complex::C64;
use crate::dde::LinearDde;
use crate::error::{StabilityError, check};
use faer::Mat;
use serde::{Deserialize, Serialize};

/// RTDC gains of eqs. (8) and (12).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RtdcGains {
    /// `alpha` (1/s): proportional weight in `lambda`.
    pub alpha: f64,
    /// `beta` (1/s^2): integral weight in `lambda`.
    pub beta: f64,
    /// `gamma` (1/s): filter pole and weight of the input window `W`.
    pub gamma: f64,
    /// `K` (1/s): filter gain of eq. (12).
    pub k: f64,
}

/// Gains of the comparison controller RC: `K2 u' = -u + K1 (Kd e' + Kp e + Ki int e)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RcGains {
    /// `Kp` (1/s^2 together with `K1`).
    pub kp: f64,
    /// `Ki`.
    pub ki: f64,
    /// `Kd`.
    pub kd: f64,
    /// `K1`: common gain.
    pub k1: f64,
    /// `K2` (s): filter time constant; 0 means `u` is algebraic.
    pub k2: f64,
}

/// The two delays of the loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopDelays {
    /// True input delay `tau` (s).
    pub tau_s: f64,
    /// Known upper bound `tau_max` (s): the length of RTDC's input window `W`.
    pub tau_max_s: f64,
}

/// A controller of the loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum LoopGains {
    /// The paper's robust time-delay compensator.
    Rtdc(RtdcGains),
    /// The comparison robust controller.
    Rc(RcGains),
}

impl LoopGains {
    /// `"rtdc"` or `"rc"`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            LoopGains::Rtdc(_) => "rtdc",
            LoopGains::Rc(_) => "rc",
        }
    }

    /// The same controller with its loop gain (RTDC `K`, RC `K1`) times `factor`: the stability
    /// map's vertical axis.
    #[must_use]
    pub fn with_loop_gain_scaled(self, factor: f64) -> Self {
        match self {
            LoopGains::Rtdc(mut g) => {
                g.k *= factor;
                LoopGains::Rtdc(g)
            }
            LoopGains::Rc(mut g) => {
                g.k1 *= factor;
                LoopGains::Rc(g)
            }
        }
    }

    /// The name of [`LoopGains::with_loop_gain_scaled`]'s factor: `"K / K_nominal"` or
    /// `"K1 / K1_nominal"`.
    #[must_use]
    pub fn loop_gain_ratio_name(&self) -> &'static str {
        match self {
            LoopGains::Rtdc(_) => "K / K_nominal",
            LoopGains::Rc(_) => "K1 / K1_nominal",
        }
    }

    /// RTDC's gains, the subject of Theorem 1's GUUB conditions (`None` for RC).
    #[must_use]
    pub fn rtdc(&self) -> Option<&RtdcGains> {
        match self {
            LoopGains::Rtdc(g) => Some(g),
            LoopGains::Rc(_) => None,
        }
    }
}

fn nonneg(field: &'static str, v: f64) -> Result<f64, StabilityError> {
    check(field, v, v >= 0.0, "must be finite and >= 0")
}

impl RtdcGains {
    /// Validates: every gain finite and `>= 0`.
    ///
    /// # Errors
    /// [`StabilityError::InvalidParameter`] naming the gain.
    pub fn check(&self) -> Result<(), StabilityError> {
        nonneg("alpha", self.alpha)?;
        nonneg("beta", self.beta)?;
        nonneg("gamma", self.gamma)?;
        nonneg("k", self.k)?;
        Ok(())
    }
}

/// A PID law `u = Kd e' + Kp e + Ki int e` (the gains RC calls `K1 Kd`, `K1 Kp`, `K1 Ki`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EquivalentPid {
    /// Proportional gain (1/s^2 in the loop's units: `u` is an acceleration per unit `g`).
    pub kp: f64,
    /// Integral gain (1/s^3).
    pub ki: f64,
    /// Derivative gain (1/s).
    pub kd: f64,
}

impl RtdcGains {
    /// RTDC's controller transfer function `C(s) = u(s) / e(s)` from eqs. (8) and (12)
    /// linearised (`W(s) = (1 - e^{-s tau_max}) u(s) / s`):
    ///
    /// ```text
    /// C(s) = K (s^2 + alpha s + beta) / (s (s + gamma + K) + K gamma (1 - e^{-s tau_max}))
    /// ```
    ///
    /// (`chi(s) = s^2 den(s) + g0 K e^{-s tau} (s^2 + alpha s + beta)` is the loop's
    /// characteristic function with the plant `g0 e^{-s tau} / s^2`).
    #[must_use]
    pub fn transfer(&self, s: C64, tau_max_s: f64) -> C64 {
        let RtdcGains {
            alpha,
            beta,
            gamma,
            k,
        } = *self;
        let num = (s * s + s * alpha + C64::real(beta)) * k;
        let window = C64::ONE - (-s * tau_max_s).exp();
        let den = s * (s + C64::real(gamma + k)) + window * (k * gamma);
        num / den
    }

    /// RTDC's low-frequency (quasi-static) equivalent PID: with the filter (12) at equilibrium
    /// (`u' = 0`, so `K lambda = gamma u`) and the window of a slowly varying input `W = tau_max u`,
    /// eq. (8) gives `u (1 + gamma tau_max + gamma / K) = e' + alpha e + beta int e`, i.e.
    ///
    /// ```text
    /// u = r (e' + alpha e + beta int e),   r = K / (K + gamma + K gamma tau_max) = 1 / (1 + gamma tau_max + gamma / K)
    /// ```
    ///
    /// so `Kd = r <= 1` (`= 1` only for `gamma = 0`; `< 1 / (1 + gamma tau_max)` otherwise),
    /// `Kp = r alpha`, `Ki = r beta`: the leading term of `C(s)` as `s -> 0` (`s C(s) -> Ki`, and
    /// `s C(s) = r (s^2 + alpha s + beta) (1 + O(s))`). With the plant `g0 / s^2` the three roots
    /// of `s^3 + g0 (Kd s^2 + Kp s + Ki)` sum to `-g0 Kd >= -g0`, so the slowest has a real part
    /// `>= -g0 / 3`. `K = 0` gives the zero law.
    #[must_use]
    pub fn low_frequency_pid(&self, tau_max_s: f64) -> EquivalentPid {
        let RtdcGains {
            alpha,
            beta,
            gamma,
            k,
        } = *self;
        let c0 = k + gamma + k * gamma * tau_max_s;
        let r = if k > 0.0 { k / c0 } else { 0.0 };
        EquivalentPid {
            kp: r * alpha,
            ki: r * beta,
            kd: r,
        }
    }

    /// The exact Taylor coefficients of `s C(s) = Ki + Kp s + Kd s^2 + O(s^3)` at `s = 0`
    /// (what a PID fitted to `C` at vanishing frequency has). With `c0 = K + gamma + K gamma tau_max`,
    /// `a1 = 1 - K gamma tau_max^2 / 2`, `a2 = K gamma tau_max^3 / 6` (the expansion
    /// `den(s) / s = c0 + a1 s + a2 s^2 + O(s^3)`) and `r = K / c0`:
    ///
    /// ```text
    /// Ki = r beta,  Kp = r (alpha - beta a1 / c0),  Kd = r (1 - alpha a1 / c0 + beta (a1^2 / c0^2 - a2 / c0))
    /// ```
    ///
    /// These agree with [`RtdcGains::low_frequency_pid`] to leading order; the corrections come
    /// from the filter's and the window's lag, and `Kd` here is not bounded by 1 (it exceeds 1 when
    /// `alpha (K gamma tau_max^2 / 2 - 1) / c0` is large, e.g. `alpha = 50`, `gamma = 10`, `K = 100`,
    /// `tau_max = 1`: 2.1). `K = 0` gives zeros.
    #[must_use]
    pub fn low_frequency_taylor(&self, tau_max_s: f64) -> EquivalentPid {
        let RtdcGains {
            alpha,
            beta,
            gamma,
            k,
        } = *self;
        if k <= 0.0 {
            return EquivalentPid {
                kp: 0.0,
                ki: 0.0,
                kd: 0.0,
            };
        }
        let tm = tau_max_s;
        let c0 = k + gamma + k * gamma * tm;
        let a1 = 1.0 - k * gamma * tm * tm / 2.0;
        let a2 = k * gamma * tm * tm * tm / 6.0;
        let r = k / c0;
        EquivalentPid {
            ki: r * beta,
            kp: r * (alpha - beta * a1 / c0),
            kd: r * (1.0 - alpha * a1 / c0 + beta * (a1 * a1 / (c0 * c0) - a2 / c0)),
        }
    }
}

impl RcGains {
    /// Validates: every gain finite and `>= 0`.
    ///
    /// # Errors
    /// [`StabilityError::InvalidParameter`] naming the gain.
    pub fn check(&self) -> Result<(), StabilityError> {
        nonneg("kp", self.kp)?;
        nonneg("ki", self.ki)?;
        nonneg("kd", self.kd)?;
        nonneg("k1", self.k1)?;
        nonneg("k2", self.k2)?;
        Ok(())
    }
}

/// The largest degree of the loops' polynomials (RTDC's and RC's `P0` are quartics).
pub const MAX_DEGREE: usize = 4;

/// A real polynomial `sum_i c[i] s^i` of degree at most [`MAX_DEGREE`] (coefficients by power).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poly(pub [f64; MAX_DEGREE + 1]);

/// `[1, s, s^2, s^3, s^4]`, each power the previous one times `s`.
#[must_use]
pub fn powers(s: C64) -> [C64; MAX_DEGREE + 1] {
    let mut p = [C64::ONE; MAX_DEGREE + 1];
    p[1] = s;
    for i in 2..=MAX_DEGREE {
        p[i] = p[i - 1] * s;
    }
    p
}

impl Poly {
    /// The zero polynomial.
    pub const ZERO: Poly = Poly([0.0; MAX_DEGREE + 1]);

    /// The degree (`None` for the zero polynomial).
    #[must_use]
    pub fn degree(&self) -> Option<usize> {
        self.0.iter().rposition(|&c| c != 0.0)
    }

    /// The value at `s` (its [`powers`] `pw`) and the sum of the moduli of its terms `c_i s^i`,
    /// summed from the highest power down (zero coefficients skipped).
    #[must_use]
    pub fn terms(&self, pw: &[C64; MAX_DEGREE + 1]) -> (C64, f64) {
        self.sum_terms(|i| pw[i] * self.0[i])
    }

    /// [`Poly::terms`] of `f p(s)`, each term `(s^i f) c_i`.
    #[must_use]
    pub fn terms_times(&self, pw: &[C64; MAX_DEGREE + 1], f: C64) -> (C64, f64) {
        self.sum_terms(|i| (pw[i] * f) * self.0[i])
    }

    fn sum_terms(&self, term: impl Fn(usize) -> C64) -> (C64, f64) {
        let mut v = C64::ZERO;
        let mut scale = 0.0;
        for i in (0..=MAX_DEGREE).rev() {
            if self.0[i] != 0.0 {
                let t = term(i);
                v += t;
                scale += t.abs();
            }
        }
        (v, scale)
    }

    /// The value and the derivative's value at `s`, by Horner's rule from the degree down.
    #[must_use]
    #[inline]
    pub fn value_and_derivative(&self, s: C64) -> (C64, C64) {
        let Some(d) = self.degree() else {
            return (C64::ZERO, C64::ZERO);
        };
        let mut v = C64::real(self.0[d]);
        let mut dv = C64::ZERO;
        for i in (0..d).rev() {
            dv = dv * s + v;
            v = v * s + C64::real(self.0[i]);
        }
        (v, dv)
    }

    /// `sum_i |c_i| r^i`: a bound of `|p(s)|` where `|s| <= r`.
    #[must_use]
    pub fn bound(&self, r: f64) -> f64 {
        self.0.iter().rev().fold(0.0, |acc, &c| acc * r + c.abs())
    }

    /// `sum_i i |c_i| r^(i-1)`: a bound of `|p'(s)|` where `|s| <= r`.
    #[must_use]
    pub fn derivative_bound(&self, r: f64) -> f64 {
        (1..=MAX_DEGREE)
            .rev()
            .fold(0.0, |acc, i| acc * r + i as f64 * self.0[i].abs())
    }
}

/// A loop's characteristic function as one retarded quasi-polynomial (module docs):
/// `chi(s) = P0(s) + e^{-s tau_max} Pw(s) + g e^{-s tau} N(s)`, with `P0 = lead prod (s - p_i)`
/// over its real roots `p_i <= 0`.
///
/// Invariants (each controller's arm of [`LinearLoop::quasi_polynomial`] keeps them): `P0` has
/// degree [`Self::degree`] `>= 1` and only real roots, given in closed form; `N` and `Pw` have
/// degree at most the multiplicity of `P0`'s root at 0 (what makes the certificate's tail test
/// monotone; checked there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuasiPolynomial {
    /// `P0`: the delay-free part.
    pub p0: Poly,
    /// `Pw`: the part delayed by `tau_max` (RTDC's window, `-K gamma s^2`; zero for RC).
    pub window: Poly,
    /// `N`: the controller's numerator, delayed by the plant's `tau` and scaled by the coupling.
    pub n: Poly,
    /// `tau_max` (s): the window's delay.
    pub tau_max_s: f64,
    /// `P0`'s leading coefficient.
    pub lead: f64,
    roots: [f64; MAX_DEGREE],
    /// Per root: whether the root count's tail bound takes `|s - p| >= max(omega, sigma - p)`
    /// (true) or `|s - p| >= omega` (false). Both hold; the count's sampling stops where the
    /// bound allows, so the grid, and the tuner's results with it, depend on the choice: RTDC's
    /// factors take `omega`, RC's filter factor `K2 s + 1` the line's offset too.
    offset_in_count: [bool; MAX_DEGREE],
    n_roots: usize,
}

impl QuasiPolynomial {
    /// `P0`'s real roots, with multiplicity (as many as its degree).
    #[must_use]
    pub fn p0_roots(&self) -> &[f64] {
        &self.roots[..self.n_roots]
    }

    /// `P0`'s degree, which is `chi`'s.
    #[must_use]
    pub fn degree(&self) -> usize {
        self.n_roots
    }

    /// How many of `P0`'s roots are 0.
    #[must_use]
    pub fn zero_roots(&self) -> usize {
        self.p0_roots().iter().filter(|&&p| p == 0.0).count()
    }

    /// `|P0(s)|` bounded below on the line `Re s = sigma` at frequency `omega > 0`, as the root
    /// count's tail takes it: `|lead| prod b_i`, `b_i = max(omega, sigma - p_i)` or `omega` per
    /// root (see the field `offset_in_count`). Its logarithmic rate in `omega` is at least
    /// `z / omega` (`z` roots at 0).
    #[must_use]
    pub fn p0_count_bound(&self, sigma: f64, omega: f64) -> f64 {
        let mut v = self.lead.abs();
        let mut offset = 1.0;
        for (&p, &with_offset) in self.p0_roots().iter().zip(&self.offset_in_count) {
            if with_offset {
                offset *= omega.max(sigma - p);
            } else {
                v *= omega;
            }
        }
        v * offset
    }

    /// `P0(s) = lead prod (s - p_i)` and its logarithmic derivative `sum 1 / (s - p_i)` (the
    /// roots at 0 as `z / s`).
    #[must_use]
    #[inline]
    pub fn p0_factored(&self, s: C64) -> (C64, C64) {
        let mut v = C64::real(self.lead);
        let mut dl = C64::ZERO;
        let mut zeros = 0u32;
        for &p in self.p0_roots() {
            if p == 0.0 {
                zeros += 1;
                v = v * s;
            } else {
                let d = s - C64::real(p);
                v = v * d;
                dl += d.recip();
            }
        }
        if zeros > 0 {
            dl += s.recip() * f64::from(zeros);
        }
        (v, dl)
    }

    /// `P(s) = P0(s) + e^{-s tau_max} Pw(s)` and `N(s)` at `s` (its [`powers`] `pw`), with the
    /// sums of the moduli of their terms.
    #[must_use]
    pub fn parts(&self, pw: &[C64; MAX_DEGREE + 1], s: C64) -> ([C64; 2], [f64; 2]) {
        let (p0, p0_scale) = self.p0.terms(pw);
        let (p, p_scale) = if self.window.degree().is_some() {
            let (w, w_scale) = self.window.terms_times(pw, (-s * self.tau_max_s).exp());
            (p0 + w, p0_scale + w_scale)
        } else {
            (p0, p0_scale)
        };
        let (n, n_scale) = self.n.terms(pw);
        ([p, n], [p_scale, n_scale])
    }

    /// `|P0(s)|` bounded below on the line `Re s = sigma` at frequency `omega > 0`:
    /// `|lead| omega^z prod_{p_i != 0} |sigma + i omega - p_i|` (`z` roots at 0, each bounded by
    /// `|s| >= omega`; the others exact: `((sigma - p_i)^2 + omega^2)^{1/2}`). Its logarithmic
    /// rate in `omega` is at least `z / omega`.
    #[must_use]
    pub fn p0_lower_bound(&self, sigma: f64, omega: f64) -> f64 {
        self.p0_roots().iter().fold(self.lead.abs(), |acc, &p| {
            if p == 0.0 {
                acc * omega
            } else {
                acc * (sigma - p).hypot(omega)
            }
        })
    }
}

/// Validated inputs of a linear loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LinearLoop {
    /// The controller.
    pub controller: LoopGains,
    /// The delays.
    pub delays: LoopDelays,
    /// Nominal coupling `g0` (offset of `g(t)`).
    pub g0: f64,
}

impl LinearLoop {
    /// Validates gains (finite, `>= 0`), `tau_s >= 0`, `tau_max_s > 0`, `g0 > 0`.
    ///
    /// # Errors
    /// [`StabilityError::InvalidParameter`] naming the value.
    pub fn new(controller: LoopGains, delays: LoopDelays, g0: f64) -> Result<Self, StabilityError> {
        match &controller {
            LoopGains::Rtdc(g) => g.check()?,
            LoopGains::Rc(g) => g.check()?,
        }
        check(
            "tau_s",
            delays.tau_s,
            delays.tau_s >= 0.0,
            "must be finite and >= 0",
        )?;
        check(
            "tau_max_s",
            delays.tau_max_s,
            delays.tau_max_s > 0.0,
            "must be finite and > 0",
        )?;
        check("g0", g0, g0 > 0.0, "must be finite and > 0")?;
        Ok(Self {
            controller,
            delays,
            g0,
        })
    }

    /// Whether the controller's output stays 0 (RTDC `K = 0`, RC `K1 = 0`): the loop is open, and
    /// its characteristic function is `s^3 (s + gamma)` (RTDC) or `s^3 (K2 s + 1)` (RC), with a
    /// triple root at `s = 0` (a fourfold one for RTDC with `gamma = 0`).
    #[must_use]
    pub fn is_open(&self) -> bool {
        match self.controller {
            LoopGains::Rtdc(g) => g.k == 0.0,
            LoopGains::Rc(g) => g.k1 == 0.0,
        }
    }

    /// A bound (1/s) on the roots of `chi`'s Taylor polynomial about `s = 0` (Fujiwara's bound,
    /// `2 max |a_{n-j}|^{1/j}` for a monic polynomial, with every coefficient bounded by the sum of
    /// the magnitudes of its terms): RTDC's quartic `s^4 + (gamma + K + K gamma tau_max) s^3 +
    /// g0 K (1 + alpha tau + beta tau^2/2) s^2 + g0 K (alpha + beta tau) s + g0 K beta`, RC's cubic
    /// `s^3 + g0 K1 (Kd + Kp tau + Ki tau^2/2) s^2 + g0 K1 (Kp + Ki tau) s + g0 K1 Ki` (its `K2 s^4`
    /// dropped). When it is small (`bound * max(tau, tau_max, K2) << 1`), the loop's rightmost
    /// roots cluster within it of `s = 0`: gains this small make the loop nearly open.
    #[must_use]
    pub fn small_root_radius(&self) -> f64 {
        let (g0, tau, tm) = (self.g0, self.delays.tau_s, self.delays.tau_max_s);
        let coeffs: Vec<f64> = match self.controller {
            LoopGains::Rtdc(RtdcGains {
                alpha,
                beta,
                gamma,
                k,
            }) => vec![
                gamma + k + k * gamma * tm,
                g0 * k * (1.0 + alpha * tau + 0.5 * beta * tau * tau),
                g0 * k * (alpha + beta * tau),
                g0 * k * beta,
            ],
            LoopGains::Rc(RcGains { kp, ki, kd, k1, .. }) => vec![
                g0 * k1 * (kd + kp * tau + 0.5 * ki * tau * tau),
                g0 * k1 * (kp + ki * tau),
                g0 * k1 * ki,
            ],
        };
        let n = coeffs.len();
        coeffs
            .iter()
            .enumerate()
            .map(|(i, &a)| {
                let j = (i + 1) as f64;
                // Fujiwara halves the constant term.
                let a = if i + 1 == n { 0.5 * a } else { a };
                a.abs().powf(1.0 / j)
            })
            .fold(0.0, f64::max)
            * 2.0
    }

    /// The same loop with another true delay `tau` (used by delay-margin checks and maps).
    ///
    /// # Errors
    /// As [`LinearLoop::new`].
    pub fn with_tau(&self, tau_s: f64) -> Result<Self, StabilityError> {
        Self::new(
            self.controller,
            LoopDelays {
                tau_s,
                tau_max_s: self.delays.tau_max_s,
            },
            self.g0,
        )
    }

    /// The loop as `z' = A0 z + A1 z(t - tau) [+ A2 z(t - tau_max)]`, with RTDC's window root
    /// `s = 0` declared as bookkeeping.
    ///
    /// # Errors
    /// Never for a validated loop (kept fallible for the matrix checks of [`LinearDde::new`]).
    pub fn dde(&self) -> Result<LinearDde, StabilityError> {
        let g0 = self.g0;
        let tau = self.delays.tau_s;
        match self.controller {
            LoopGains::Rtdc(RtdcGains {
                alpha,
                beta,
                gamma,
                k,
            }) => {
                // z = [e, e', I, W, u]
                let mut a0 = Mat::<f64>::zeros(5, 5);
                let mut a1 = Mat::<f64>::zeros(5, 5);
                let mut a2 = Mat::<f64>::zeros(5, 5);
                a0[(0, 1)] = 1.0; // e' = e'
                a1[(1, 4)] = -g0; // e'' = -g0 u(t - tau)
                a0[(2, 0)] = 1.0; // I' = e
                a0[(3, 4)] = 1.0; // W' = u(t) - u(t - tau_max)
                a2[(3, 4)] = -1.0;
                // u' = -gamma u + K (e' + alpha e + beta I - gamma W - u)
                a0[(4, 0)] = k * alpha;
                a0[(4, 1)] = k;
                a0[(4, 2)] = k * beta;
                a0[(4, 3)] = -k * gamma;
                a0[(4, 4)] = -(gamma + k);
                Ok(
                    LinearDde::new(vec![a0, a1, a2], vec![tau, self.delays.tau_max_s])?
                        .with_bookkeeping_roots(vec![C64::ZERO]),
                )
            }
            LoopGains::Rc(RcGains { kp, ki, kd, k1, k2 }) => {
                if k2 > 0.0 {
                    // z = [e, e', I, u]
                    let mut a0 = Mat::<f64>::zeros(4, 4);
                    let mut a1 = Mat::<f64>::zeros(4, 4);
                    a0[(0, 1)] = 1.0;
                    a1[(1, 3)] = -g0;
                    a0[(2, 0)] = 1.0;
                    a0[(3, 0)] = k1 * kp / k2;
                    a0[(3, 1)] = k1 * kd / k2;
                    a0[(3, 2)] = k1 * ki / k2;
                    a0[(3, 3)] = -1.0 / k2;
                    LinearDde::new(vec![a0, a1], vec![tau])
                } else {
                    // K2 = 0: u = K1 (Kd e' + Kp e + Ki I) is algebraic; z = [e, e', I]
                    let mut a0 = Mat::<f64>::zeros(3, 3);
                    let mut a1 = Mat::<f64>::zeros(3, 3);
                    a0[(0, 1)] = 1.0;
                    a0[(2, 0)] = 1.0;
                    a1[(1, 0)] = -g0 * k1 * kp;
                    a1[(1, 1)] = -g0 * k1 * kd;
                    a1[(1, 2)] = -g0 * k1 * ki;
                    LinearDde::new(vec![a0, a1], vec![tau])
                }
            }
        }
    }

    /// The characteristic function as one [`QuasiPolynomial`] (module docs): the one place that
    /// writes each controller's `chi`.
    #[must_use]
    pub fn quasi_polynomial(&self) -> QuasiPolynomial {
        let mut roots = [0.0; MAX_DEGREE];
        let mut offset_in_count = [false; MAX_DEGREE];
        let (p0, window, n, lead, n_roots) = match self.controller {
            LoopGains::Rtdc(RtdcGains {
                alpha,
                beta,
                gamma,
                k,
            }) => {
                // s^3 (s + gamma + K) + K gamma s^2 = s^2 (s + gamma) (s + K)
                roots[2] = -gamma;
                roots[3] = -k;
                (
                    Poly([0.0, 0.0, k * gamma, gamma + k, 1.0]),
                    Poly([0.0, 0.0, -(k * gamma), 0.0, 0.0]),
                    Poly([k * beta, k * alpha, k, 0.0, 0.0]),
                    1.0,
                    4,
                )
            }
            LoopGains::Rc(RcGains { kp, ki, kd, k1, k2 }) => {
                // s^3 (K2 s + 1): a quartic with the root -1/K2, a cubic for K2 = 0 (and for a
                // K2 so small that -1/K2 overflows: its factor is 1 in double precision)
                let k2 = if (1.0 / k2).is_finite() { k2 } else { 0.0 };
                let n_roots = if k2 > 0.0 {
                    roots[3] = -1.0 / k2;
                    offset_in_count[3] = true;
                    4
                } else {
                    3
                };
                (
                    Poly([0.0, 0.0, 0.0, 1.0, k2]),
                    Poly::ZERO,
                    Poly([k1 * ki, k1 * kp, k1 * kd, 0.0, 0.0]),
                    if k2 > 0.0 { k2 } else { 1.0 },
                    n_roots,
                )
            }
        };
        QuasiPolynomial {
            p0,
            window,
            n,
            tau_max_s: self.delays.tau_max_s,
            lead,
            roots,
            offset_in_count,
            n_roots,
        }
    }

    /// The largest plant delay the controller is designed for, and why (RTDC: its window
    /// `tau_max`), or `None`.
    #[must_use]
    pub fn designed_delay_bound(&self) -> Option<(f64, &'static str)> {
        match self.controller {
            LoopGains::Rtdc(_) => Some((
                self.delays.tau_max_s,
                "RTDC is designed for tau <= tau_max (the window it knows); a larger plant delay is outside the paper's assumption",
            )),
            LoopGains::Rc(_) => None,
        }
    }

    /// The closed-loop characteristic function `chi(s)` (module docs) and a scale: the sum of the
    /// moduli of its terms, so `|chi| / scale` is a relative residual.
    #[must_use]
    pub fn char_function(&self, s: C64) -> (C64, f64) {
        let qp = self.quasi_polynomial();
        let pw = powers(s);
        let ([p, _], [p_scale, _]) = qp.parts(&pw, s);
        let (n, n_scale) =
            qp.n.terms_times(&pw, (-s * self.delays.tau_s).exp() * self.g0);
        (p + n, p_scale + n_scale)
    }

    /// `|chi(s)| / sum |terms|`: 0 at a loop root.
    #[must_use]
    pub fn char_residual(&self, s: C64) -> f64 {
        let (v, scale) = self.char_function(s);
        if scale > 0.0 { v.abs() / scale } else { 0.0 }
    }

    /// A frequency above which `|P(i w)| > |Q(i w)|`, so no imaginary-axis root exists for any
    /// `tau` (derived from the polynomial degrees, see docs/math.md):
    /// RTDC `c = 2 K gamma + g0 K (1 + alpha + beta)`, `w_max = max(1, min(sqrt c, c / (gamma + K)))`;
    /// RC `c = g0 K1 (Kd + Kp + Ki)`, `w_max = max(1, min(c, sqrt(c / K2)))`.
    #[must_use]
    pub fn omega_max(&self) -> f64 {
        let g0 = self.g0;
        let w = match self.controller {
            LoopGains::Rtdc(RtdcGains {
                alpha,
                beta,
                gamma,
                k,
            }) => {
                let c = 2.0 * k * gamma + g0 * k * (1.0 + alpha + beta);
                let b = if gamma + k > 0.0 {
                    c / (gamma + k)
                } else {
                    0.0
                };
                c.sqrt().min(b).max(1.0)
            }
            LoopGains::Rc(RcGains { kp, ki, kd, k1, k2 }) => {
                let c = g0 * k1 * (kd + kp + ki);
                let b = if k2 > 0.0 {
                    (c / k2).sqrt()
                } else {
                    f64::INFINITY
                };
                c.min(b).max(1.0)
            }
        };
        1.05 * w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derivative as the sum of its terms `i c_i s^(i-1)` (Horner's is the code's).
    fn derivative_by_terms(p: &Poly, pw: &[C64; MAX_DEGREE + 1]) -> C64 {
        (1..=MAX_DEGREE).fold(C64::ZERO, |v, i| v + pw[i - 1] * (i as f64 * p.0[i]))
    }

    fn loops() -> Vec<LinearLoop> {
        let delays = LoopDelays {
            tau_s: 0.13,
            tau_max_s: 0.2,
        };
        [
            LoopGains::Rtdc(RtdcGains {
                alpha: 5.0,
                beta: 1.0,
                gamma: 1.5,
                k: 200.0,
            }),
            LoopGains::Rc(RcGains {
                kp: 18.53,
                ki: 13.89,
                kd: 10.35,
                k1: 1.35,
                k2: 0.4,
            }),
            LoopGains::Rc(RcGains {
                kp: 2.0,
                ki: 1.0,
                kd: 3.0,
                k1: 1.0,
                k2: 0.0,
            }),
        ]
        .into_iter()
        .map(|c| LinearLoop::new(c, delays, 0.8).unwrap())
        .collect()
    }

    /// The module docs' closed forms of `chi`, written out per controller.
    fn chi_closed_form(lp: &LinearLoop, s: C64) -> C64 {
        let (g0, tau, tm) = (lp.g0, lp.delays.tau_s, lp.delays.tau_max_s);
        let (e_tau, e_max) = ((-s * tau).exp(), (-s * tm).exp());
        let s2 = s * s;
        let s3 = s2 * s;
        match lp.controller {
            LoopGains::Rtdc(RtdcGains {
                alpha,
                beta,
                gamma,
                k,
            }) => {
                s3 * (s + C64::real(gamma + k))
                    + s2 * (C64::ONE - e_max) * (k * gamma)
                    + e_tau * (s2 + s * alpha + C64::real(beta)) * (g0 * k)
            }
            LoopGains::Rc(RcGains { kp, ki, kd, k1, k2 }) => {
                s3 * (s * k2 + C64::ONE) + e_tau * (s2 * kd + s * kp + C64::real(ki)) * (g0 * k1)
            }
        }
    }

    #[test]
    fn the_quasi_polynomial_is_each_controller_s_chi_and_p0_is_its_factored_form() {
        for lp in loops() {
            let qp = lp.quasi_polynomial();
            assert_eq!(qp.p0_roots().len(), qp.degree());
            assert_eq!(qp.p0.degree(), Some(qp.degree()));
            for &(re, im) in &[(-0.3, 0.7), (0.1, 4.0), (-2.0, 0.01), (1.5, -30.0)] {
                let s = C64::new(re, im);
                let (chi, scale) = lp.char_function(s);
                let want = chi_closed_form(&lp, s);
                assert!((chi - want).abs() <= 1e-13 * scale, "{lp:?} at {s:?}");
                let pw = powers(s);
                let (factored, dlog) = qp.p0_factored(s);
                let p0 = qp.p0.terms(&pw).0;
                assert!(
                    (factored - p0).abs() <= 1e-13 * qp.p0.bound(s.abs()),
                    "{s:?}"
                );
                let dp0 = derivative_by_terms(&qp.p0, &pw);
                assert!((dlog * p0 - dp0).abs() <= 1e-12 * qp.p0.derivative_bound(s.abs()));
                // The lower bound on the line through s holds.
                assert!(qp.p0_lower_bound(re, im.abs()) <= p0.abs() * (1.0 + 1e-14));
            }
            for &p in qp.p0_roots() {
                assert!(qp.p0.terms(&powers(C64::real(p))).0.abs() <= 1e-12 * qp.p0.bound(p.abs()));
            }
        }
    }

    #[test]
    fn the_window_and_the_numerator_stay_within_the_zero_roots_degree() {
        for lp in loops() {
            let qp = lp.quasi_polynomial();
            let z = qp.zero_roots();
            assert!(qp.n.degree().unwrap_or(0) <= z, "{lp:?}");
            assert!(qp.window.degree().unwrap_or(0) <= z, "{lp:?}");
        }
    }

    #[test]
    fn polynomial_bounds_bound_the_value_and_the_derivative() {
        let p = Poly([1.0, -2.0, 0.5, 0.0, -3.0]);
        for &(re, im) in &[(0.3, 0.4), (-1.0, 2.0), (5.0, -1.0)] {
            let s = C64::new(re, im);
            let pw = powers(s);
            assert!(p.terms(&pw).0.abs() <= p.bound(s.abs()));
            assert!(derivative_by_terms(&p, &pw).abs() <= p.derivative_bound(s.abs()));
        }
        // p'(s) = -2 + s - 12 s^3 at s = 1: -13.
        assert_eq!(derivative_by_terms(&p, &powers(C64::ONE)), C64::real(-13.0));
        // Horner's value and derivative agree with the term sums.
        for &(re, im) in &[(0.3, 0.4), (-1.0, 2.0), (5.0, -1.0)] {
            let s = C64::new(re, im);
            let (v, dv) = p.value_and_derivative(s);
            assert!((v - p.terms(&powers(s)).0).abs() <= 1e-13 * p.bound(s.abs()));
            assert!(
                (dv - derivative_by_terms(&p, &powers(s))).abs()
                    <= 1e-13 * p.derivative_bound(s.abs())
            );
        }
        assert_eq!(
            Poly::ZERO.value_and_derivative(C64::ONE),
            (C64::ZERO, C64::ZERO)
        );
        assert_eq!(p.bound(1.0), 6.5);
        assert_eq!(p.derivative_bound(1.0), 15.0);
        assert_eq!(p.degree(), Some(4));
        assert_eq!(Poly::ZERO.degree(), None);
    }
}
