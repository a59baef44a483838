//! Counting the characteristic roots right of a vertical line `Re s = sigma` by the argument
//! principle: the cheap test behind the tuner's stability constraint.
//!
//! Split the characteristic function of [`crate::loops`] (its [`QuasiPolynomial`]) as
//! `chi(s) = P(s) + q(s)` with `P = P0` the delay-free part (RTDC `s^2 (s + gamma)(s + K)`, RC
//! `s^3 (K2 s + 1)`: real roots known in closed form) and `q` the delayed terms. Nothing here
//! knows a controller. With `f = chi / P = 1 + q / P`, the number of roots of `chi` in
//! `Re s > sigma` is `Z(P) + W`, where `Z(P)` counts the roots of `P` there and
//! `W = -(1/pi) Delta_{omega: 0 -> inf} arg f(sigma + i omega)` (conjugate symmetry halves the line;
//! `f(sigma)` is real, so `W` is an integer).
//!
//! The sum is exact once the sampling resolves `arg f`: steps are halved until each changes the
//! argument by at most `pi/4`, and never exceed `pi / (4 tau_max)` (the delay terms turn by at most
//! `pi/4` per step). Beyond `omega_T`, where the bound `|q| / |P| <= 1/2` holds for every larger
//! `omega` (from `|s - p| >= omega` for the real roots `p` of `P`, or `>= max(omega, sigma - p)`
//! where the quasi-polynomial says so, and `|e^{-s tau}| = e^{-sigma tau}`),
//! `f` stays in the disk `|f - 1| <= 1/2`, so the tail changes the argument by exactly
//! `-Arg f(sigma + i omega_T)`. Below `omega_T` the count rests on sampling, so it is a careful
//! heuristic, not a certificate: a change of the argument by a whole turn between two samples
//! (roots crowding the line within one step) is invisible. Anything inconclusive (a root of `P` on
//! the line, a non-integer winding, a step below its floor) returns `None`, and the caller uses the
//! collocation method. Against the refined collocation roots it has agreed in every case tested
//! (`tests/count.rs`).

use crate::complex::C64;
use crate::loops::{LinearLoop, QuasiPolynomial};

/// The largest number of samples of one count.
const MAX_SAMPLES: usize = 200_000;

/// The split `chi = P + q` of one loop: `P = P0`, `q = e^{-s tau_max} Pw + g0 e^{-s tau} N` of
/// its [`QuasiPolynomial`].
struct Split {
    lp: LinearLoop,
    qp: QuasiPolynomial,
}

impl Split {
    fn new(lp: &LinearLoop) -> Self {
        Self {
            lp: *lp,
            qp: lp.quasi_polynomial(),
        }
    }

    /// Real roots of `P` (with multiplicity).
    fn p_roots(&self) -> &[f64] {
        self.qp.p0_roots()
    }

    /// `f(s) = chi(s) / P(s)` and the logarithmic derivative `f'(s) / f(s)`.
    fn f(&self, s: C64) -> (C64, C64) {
        let qp = &self.qp;
        let (g0, tau, tm) = (self.lp.g0, self.lp.delays.tau_s, qp.tau_max_s);
        let e_tau = (-s * tau).exp() * g0;
        // q, q' and P'/P; f = 1 + q/P, f' = (q' - q P'/P) / P.
        let (n, dn) = qp.n.value_and_derivative(s);
        let mut q = e_tau * n;
        let mut dq = e_tau * (dn - n * tau);
        if qp.window.degree().is_some() {
            let e_max = (-s * tm).exp();
            let (w, dw) = qp.window.value_and_derivative(s);
            q += e_max * w;
            dq += e_max * (dw - w * tm);
        }
        let (p, dlog_p) = qp.p0_factored(s);
        let f = C64::ONE + q / p;
        let df = (dq - q * dlog_p) / p;
        (f, df / f)
    }

    /// An upper bound of `|q / P|` at `sigma + i omega`, non-increasing in `omega > 0`: `|q|` by
    /// the moduli of its coefficients with `|s| <= |sigma| + omega`, `|P|` by
    /// [`QuasiPolynomial::p0_count_bound`].
    fn tail_bound(&self, sigma: f64, omega: f64) -> f64 {
        let qp = &self.qp;
        let r = sigma.abs() + omega;
        let d_tau = (-sigma * self.lp.delays.tau_s).exp();
        let d_max = (-sigma * qp.tau_max_s).exp();
        let q = d_max * qp.window.bound(r) + self.lp.g0 * d_tau * qp.n.bound(r);
        q / qp.p0_count_bound(sigma, omega)
    }
}

fn wrap(d: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut d = d;
    while d > std::f64::consts::PI {
        d -= two_pi;
    }
    while d <= -std::f64::consts::PI {
        d += two_pi;
    }
    d
}

/// The number of characteristic roots of `lp` with `Re s > sigma` (see the module docs), or `None`
/// when the count is inconclusive (`sigma` not finite, a root of the delay-free part within `1e-9`
/// of the line, an unresolved argument).
#[must_use]
pub fn roots_right_of(lp: &LinearLoop, sigma: f64) -> Option<usize> {
    sweep(&Split::new(lp), sigma).map(|(n, _)| n)
}

/// The count of [`roots_right_of`] and the frequency at which the argument turned fastest (where a
/// root sits closest to the line).
fn sweep(sp: &Split, sigma: f64) -> Option<(usize, f64)> {
    use std::f64::consts::PI;
    if !sigma.is_finite() {
        return None;
    }
    let mut z_p = 0usize;
    for &p in sp.p_roots() {
        if (p - sigma).abs() <= 1e-9 * (1.0 + p.abs()) {
            return None;
        }
        if p > sigma {
            z_p += 1;
        }
    }
    // omega_T: the bound holds from here on.
    let mut omega_t = 1.0;
    while sp.tail_bound(sigma, omega_t) > 0.5 {
        omega_t *= 2.0;
        if omega_t > 1e9 {
            return None;
        }
    }
    let tau_max = sp.lp.delays.tau_s.max(sp.lp.delays.tau_max_s);
    let h_max = if tau_max > 0.0 {
        (PI / (4.0 * tau_max)).min(omega_t / 8.0)
    } else {
        omega_t / 8.0
    };
    let at = |w: f64| sp.f(C64::new(sigma, w));
    let (f0, l0) = at(0.0);
    if !f0.is_finite() || f0.abs() < 1e-300 {
        return None;
    }
    // d arg f / d omega = Re(f'/f) on the line; steps keep the argument's change near pi/8.
    let step = |rate: f64| (PI / 8.0 / rate.abs().max(1e-12)).min(h_max);
    let mut arg_prev = f0.arg();
    let mut rate = l0.re;
    let mut total = 0.0;
    let mut w = 0.0;
    let mut h = step(rate);
    let mut samples = 0usize;
    let mut peak = (rate.abs(), 0.0);
    while w < omega_t {
        let w1 = (w + h).min(omega_t);
        let (f1, l1) = at(w1);
        if !f1.is_finite() || !l1.is_finite() {
            return None;
        }
        let a1 = f1.arg();
        let d = wrap(a1 - arg_prev);
        samples += 1;
        if samples > MAX_SAMPLES {
            return None;
        }
        let hh = w1 - w;
        if d.abs() > PI / 4.0 || l1.re.abs() * hh > PI / 2.0 {
            if h <= 1e-9 * (1.0 + w) {
                return None;
            }
            h *= 0.5;
            continue;
        }
        total += d;
        arg_prev = a1;
        rate = l1.re;
        w = w1;
        if rate.abs() > peak.0 {
            peak = (rate.abs(), w);
        }
        h = step(rate).min(2.0 * hh.max(1e-9));
    }
    // Tail: f stays within 1/2 of 1, its argument returns to 0.
    let delta = total - arg_prev;
    let winding = -delta / PI;
    let rounded = winding.round();
    if (winding - rounded).abs() > 0.05 {
        return None;
    }
    let z = z_p as i64 + rounded as i64;
    usize::try_from(z).ok().map(|n| (n, peak.1))
}

/// The spectral abscissa located with [`roots_right_of`]: given a line `sigma_lo` with at least one
/// root right of it, brackets the abscissa between a line with roots right of it and one without,
/// and narrows the bracket by bisection. Once it is narrower than 0.05, Newton on `f` starts from the
/// bracket's middle at the frequency where the last sweep's argument turned fastest; a root it finds
/// inside the bracket with no root right of `Re z + tol/2` is the rightmost, and its real part is
/// returned (to Newton's precision). Otherwise bisection ends at width `tol` and returns its right end `a` (no
/// root right of `a`, at least one right of `a - tol`). `None` when a count is inconclusive (the
/// caller then uses the collocation roots) or `tol` is not positive.
#[must_use]
pub fn abscissa_by_count(lp: &LinearLoop, sigma_lo: f64, tol: f64) -> Option<f64> {
    if !(tol > 0.0 && tol.is_finite()) {
        return None;
    }
    let sp = Split::new(lp);
    // A line through a root of the delay-free part is moved by a hair.
    let count = |s: f64| sweep(&sp, s).or_else(|| sweep(&sp, s + 1e-9 * (1.0 + s.abs())));
    let mut lo = sigma_lo;
    let (n_lo, mut peak) = count(lo)?;
    if n_lo == 0 {
        return None;
    }
    let mut step = 1.0;
    let mut hi = lo + step;
    loop {
        let (n, w) = count(hi)?;
        if n == 0 {
            break;
        }
        (lo, peak) = (hi, w);
        step *= 2.0;
        if step > 1e7 {
            return None;
        }
        hi = lo + step;
    }
    let mut newton_tries = 0;
    while hi - lo > tol {
        if hi - lo < 0.05 && newton_tries < 3 {
            newton_tries += 1;
            if let Some(z) = newton(&sp, C64::new(0.5 * (lo + hi), peak))
                && z.re > lo - 1e-12 * (1.0 + lo.abs())
                && z.re <= hi
                && count(z.re + 0.5 * tol).is_some_and(|(n, _)| n == 0)
            {
                return Some(z.re);
            }
        }
        let mid = 0.5 * (lo + hi);
        let (n, w) = count(mid)?;
        if n > 0 {
            (lo, peak) = (mid, w);
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

/// Newton on `f = chi / P` from `s0`: `s <- s - f / f'`; `None` unless it converges.
fn newton(sp: &Split, s0: C64) -> Option<C64> {
    let mut s = s0;
    for _ in 0..40 {
        let (f, l) = sp.f(s);
        if !f.is_finite() || !l.is_finite() || l.abs() == 0.0 {
            return None;
        }
        let step = l.recip();
        // A trust region: never jump further than the point's own scale.
        let step = if step.abs() > 1.0 + s.abs() {
            step.scale((1.0 + s.abs()) / step.abs())
        } else {
            step
        };
        s -= step;
        if step.abs() <= 1e-14 * (1.0 + s.abs()) {
            return Some(s);
        }
    }
    None
}
