//! Robust stability certificates over a box of plant delays and frozen couplings.
//!
//! Claim certified: for **every** plant delay `tau in [tau_lo, tau_hi]` (RTDC's window `tau_max`
//! held) and every frozen coupling `g in [g_lo, g_hi]`, every characteristic root of the
//! linearised loop has `Re s < -margin`, so the loop decays at least at the rate `margin`.
//!
//! With `g` frozen, the characteristic function of [`crate::loops`] (its [`QuasiPolynomial`],
//! the only form read here: nothing in this module knows a controller) is affine in `g`:
//!
//! ```text
//! chi(s; tau, g) = P(s) + g e^{-s tau} N(s),   P = P0 + e^{-s tau_max} Pw
//! RTDC: P = s^3 (s + gamma + K) + K gamma s^2 (1 - e^{-s tau_max}),  N = K (s^2 + alpha s + beta)
//! RC:   P = s^3 (K2 s + 1),                                          N = K1 (Kd s^2 + Kp s + Ki)
//! ```
//!
//! The certificate has three parts (docs/math.md, section "Robust certificate"):
//!
//! 1. **Anchor (proven, up to rounding).** At one point of the box, the number of roots with
//!    `Re s > -margin` is 0, by the argument principle with every sampling step justified by a
//!    derivative bound ([`proven_roots_right_of`]); no step is a guess.
//! 2. **No crossing (proven, up to rounding).** No `(tau, g)` of the box has a root on the line
//!    `Re s = -margin`: the line is cut at `Omega`, above which `|P| > g e^{margin tau} |N|`
//!    holds for every point of the box (so `chi != 0`), and `[0, Omega] x [tau_lo, tau_hi]` is
//!    covered by cells on each of which `min_g |chi|` at the centre exceeds a Lipschitz bound of
//!    `chi` over the cell (`g` is eliminated exactly: `chi` is affine in it). Negative
//!    frequencies follow by conjugate symmetry.
//! 3. Roots of a retarded quasi-polynomial move continuously with `(tau, g)` and stay bounded in
//!    `Re s >= -margin` uniformly on the compact box; the box is connected; so the count of part 1
//!    holds everywhere, and with part 2 every root has `Re s < -margin`.
//!
//! "Up to rounding": the arithmetic is IEEE double, not interval arithmetic; every exclusion test
//! keeps an allowance of `1e-12` of the sum of the moduli of `chi`'s terms, and every bound is
//! inflated by the same factor, against rounding errors of order `1e-16` of those terms.
//!
//! The worst spectral abscissa over the box is **sampled**: abscissae by root counts
//! ([`crate::count::abscissa_by_count`], the collocation roots where a count does not decide) on a
//! grid, a pattern search from the worst grid point, and at the worst point found the
//! Newton-confirmed rightmost root ([`crate::dde::LinearDde::rightmost_roots`]), whose real part
//! is reported. It is the largest found, not a proven maximum. A confirmed root right of the line
//! is a sure "not certified" (a witness).
//!
//! Anything the crate cannot decide (a count that does not close, cells that stay undecided at the
//! smallest size or beyond the budget, a root within `1e-9` of the line) is listed in
//! [`Certificate::undecided`], and `certified` is false.

use rayon::prelude::*;
use serde::Serialize;

use crate::complex::C64;
use crate::count::abscissa_by_count;
use crate::dde::RootOptions;
use crate::error::StabilityError;
use crate::loops::{LinearLoop, LoopDelays, QuasiPolynomial, powers};

/// A root within this distance (1/s) of the line `Re s = -margin` cannot be placed on either side
/// of it: the precision to which Newton-confirmed roots are trusted here.
pub const LINE_TOL: f64 = 1e-9;

/// Relative allowance for floating-point rounding in every proven inequality.
const ROUNDING: f64 = 1e-12;

/// The box and the rate to certify.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CertificateBox {
    /// Plant delays `[tau_lo, tau_hi]` (s), `0 <= tau_lo <= tau_hi` (RTDC: `tau_hi <= tau_max`).
    pub tau_s: [f64; 2],
    /// Frozen couplings `[g_lo, g_hi]`, `0 < g_lo <= g_hi`.
    pub g: [f64; 2],
    /// Decay rate to certify (1/s), `>= 0`: every root must satisfy `Re s < -margin`.
    pub margin: f64,
}

/// Numerical settings (not physical constants, so they have defaults).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CertificateOptions {
    /// Grid points in `tau` for the sampled worst abscissa (1 when `tau_lo = tau_hi`; per
    /// decade, geometrically spaced, when the range spans more than a decade).
    pub grid_tau: usize,
    /// Grid points in `g` (1 when `g_lo = g_hi`).
    pub grid_g: usize,
    /// Pattern-search moves after the grid.
    pub refine_steps: usize,
    /// Cells the crossing exclusion may examine before the rest is reported undecided.
    pub max_cells: usize,
    /// The rightmost-root settings of the confirmation at the worst point (and of the scan where a
    /// root count does not decide).
    pub roots: RootOptions,
}

impl Default for CertificateOptions {
    fn default() -> Self {
        Self {
            grid_tau: 9,
            grid_g: 5,
            refine_steps: 24,
            max_cells: 2_000_000,
            roots: RootOptions::default(),
        }
    }
}

/// Something the certificate could not decide.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Undecided {
    /// Why, in words.
    pub reason: String,
    /// The delays concerned (s), if the reason is local.
    pub tau_s: Option<[f64; 2]>,
    /// The couplings concerned.
    pub g: Option<[f64; 2]>,
    /// The frequencies on the line `Re s = -margin` concerned (rad/s).
    pub omega_rad_s: Option<[f64; 2]>,
}

/// The certificate. The serialised keys are a contract with the CLI
/// (`tautline stability ... --delay-range LO,HI --json`: `certificate`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certificate {
    /// True only when every root at every point of the box is proven to have `Re s < -margin`.
    pub certified: bool,
    /// The decay rate certified or refused (1/s).
    pub margin: f64,
    /// The largest spectral abscissa found over the box (1/s; sampled, so a lower bound of the
    /// box's worst, not a proven maximum); `None` when no sample could be computed.
    pub worst_abscissa: Option<f64>,
    /// The delay at which it was found (s).
    pub at_tau_s: Option<f64>,
    /// The frozen coupling at which it was found.
    pub at_g: Option<f64>,
    /// What could not be decided; empty when the answer is sure (certified, or a witness found).
    pub undecided: Vec<Undecided>,
}

/// A confirmed root on or right of the line: the box is surely not certified.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Witness {
    /// Delay (s).
    pub tau_s: f64,
    /// Frozen coupling.
    pub g: f64,
    /// The root `[re, im]` (Newton residual `<= 1e-9`).
    pub root: [f64; 2],
}

/// How the verdict was reached.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evidence {
    /// The box.
    pub region: CertificateBox,
    /// Points sampled for the worst abscissa.
    pub samples: usize,
    /// The anchor `(tau, g)` and its proven count of roots with `Re s > -margin`.
    pub anchor: Option<Anchor>,
    /// Above this frequency no root lies on the line anywhere in the box (rad/s).
    pub omega_bound_rad_s: Option<f64>,
    /// Cells examined by the crossing exclusion.
    pub cells: usize,
    /// Whether the exclusion covered `[0, omega_bound] x [tau_lo, tau_hi]` with no cell left.
    pub no_crossing_proven: bool,
    /// A root on or right of the line, if one was found.
    pub witness: Option<Witness>,
}

/// The anchor point of the count.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Anchor {
    /// Delay (s).
    pub tau_s: f64,
    /// Frozen coupling.
    pub g: f64,
    /// Proven count of roots with `Re s > -margin` (`None`: the count did not close).
    pub roots_right: Option<usize>,
}

/// The certificate and its evidence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CertificateReport {
    /// The verdict (the CLI's contract).
    pub certificate: Certificate,
    /// How it was reached.
    pub evidence: Evidence,
}

/// Upper bounds of `|P|, |P'|, |N|, |N'|` where `|s| <= r` and `Re s >= -margin`.
#[derive(Clone, Copy, Debug)]
struct Bounds {
    p: f64,
    dp: f64,
    n: f64,
    dn: f64,
}

/// The split `chi = P + g e^{-s tau} N` of one loop (its `tau` and `g0` ignored), with
/// `P = P0 + e^{-s tau_max} Pw` of its [`QuasiPolynomial`].
#[derive(Clone, Copy, Debug)]
struct Split {
    qp: QuasiPolynomial,
}

/// Values at one `s`: `P`, `N`, and the sums of the moduli of their terms.
#[derive(Clone, Copy, Debug)]
struct Values {
    p: C64,
    n: C64,
    p_scale: f64,
    n_scale: f64,
}

impl Split {
    fn new(lp: &LinearLoop) -> Self {
        Self {
            qp: lp.quasi_polynomial(),
        }
    }

    fn values(&self, s: C64) -> Values {
        let ([p, n], [p_scale, n_scale]) = self.qp.parts(&powers(s), s);
        Values {
            p,
            n,
            p_scale,
            n_scale,
        }
    }

    /// Bounds for `|s| <= r`, `Re s >= -margin` (each term by the modulus of its coefficient,
    /// `|e^{-s tau_max}| <= e^{margin tau_max}`), inflated against rounding.
    fn bounds(&self, r: f64, margin: f64) -> Bounds {
        let up = 1.0 + ROUNDING;
        let qp = &self.qp;
        let em = (margin * qp.tau_max_s).exp();
        let w = qp.window.bound(r);
        Bounds {
            p: (qp.p0.bound(r) + em * w) * up,
            dp: (qp.p0.derivative_bound(r)
                + em * (qp.window.derivative_bound(r) + qp.tau_max_s * w))
                * up,
            n: qp.n.bound(r) * up,
            dn: qp.n.derivative_bound(r) * up,
        }
    }

    /// The window's terms bounded where `|s| <= r`, `Re s >= -margin`:
    /// `e^{margin tau_max} sum |Pw_i| r^i`.
    fn window_bound(&self, r: f64, margin: f64) -> f64 {
        (margin * self.qp.tau_max_s).exp() * self.qp.window.bound(r)
    }

    /// Whether `|P(s)| > g_hi e^{margin tau_hi} |N(s)|` is guaranteed on the line `Re s = -margin`
    /// at frequency `omega`: `|P| >= |P0| - |e^{-s tau_max} Pw|` with `|P0|` bounded below by
    /// [`QuasiPolynomial::p0_lower_bound`], the window and `|N|` bounded above with
    /// `r = margin + omega >= |s|`. The lower bound's logarithmic rate is at least `z / omega`
    /// (`z` roots of `P0` at 0) and the upper bounds' at most their degree over `omega`, so once
    /// the test holds it holds for every larger `omega` when `z` is at least those degrees
    /// ([`Split::tail_is_monotone`]).
    fn tail_holds(&self, omega: f64, margin: f64, g_e: f64) -> bool {
        let r = margin + omega;
        let up = 1.0 + ROUNDING;
        let lower = self.qp.p0_lower_bound(-margin, omega);
        let upper = self.window_bound(r, margin) + g_e * self.qp.n.bound(r);
        lower > upper * up * up
    }

    /// Whether [`Split::tail_holds`] is monotone in `omega` (see there), for a retarded
    /// quasi-polynomial: `N` and `Pw` of degree at most the roots of `P0` at 0 and below `P0`'s.
    fn tail_is_monotone(&self) -> bool {
        let (z, d) = (self.qp.zero_roots(), self.qp.degree());
        [self.qp.n.degree(), self.qp.window.degree()]
            .into_iter()
            .all(|deg| deg.is_none_or(|k| k <= z && k < d))
    }

    /// The smallest frequency (to 1e-6 relative, by bisection of a monotone test) above which
    /// [`Split::tail_holds`]; `None` beyond `1e9` rad/s or when the test is not monotone.
    fn omega_bound(&self, margin: f64, g_e: f64) -> Option<f64> {
        if !self.tail_is_monotone() {
            return None;
        }
        let mut hi = 1.0;
        while !self.tail_holds(hi, margin, g_e) {
            hi *= 2.0;
            if hi > 1e9 {
                return None;
            }
        }
        let mut lo = 0.0;
        while hi - lo > 1e-6 * hi {
            let mid = 0.5 * (lo + hi);
            if self.tail_holds(mid, margin, g_e) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi)
    }

    /// Degree `d` and leading coefficient of `chi`, and the coefficients (index = power) of its
    /// delay-free polynomial part.
    fn leading(&self) -> (usize, f64, Vec<f64>) {
        let d = self.qp.degree();
        (d, self.qp.lead, self.qp.p0.0[..=d].to_vec())
    }
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

fn wrap(d: f64) -> f64 {
    use std::f64::consts::PI;
    let mut d = d;
    while d > PI {
        d -= 2.0 * PI;
    }
    while d <= -PI {
        d += 2.0 * PI;
    }
    d
}

/// The number of characteristic roots of `lp` (its own `tau` and `g0`) with `Re s > sigma`, by
/// the argument principle with every step justified (`None` when the count does not close).
///
/// With `M(s) = c (s - sigma - 1)^d` (`c`, `d` the leading coefficient and degree of `chi`: its
/// `d` roots lie right of the line) and `F = chi / M`, the count is `d + W`,
/// `W = -(1/pi) Delta_{omega: 0 -> inf} arg F(sigma + i omega)` (conjugate symmetry halves the
/// line; `F -> 1` uniformly as `|s| -> inf` in `Re s >= sigma`, so a large arc adds nothing). On
/// the line `|M| = c (1 + omega^2)^{d/2}` and `|s - sigma - 1| >= 1`, so on `[omega_j, omega_j + h]`
/// `|F'| <= (|chi'|_max + d |chi|_max) / (c (1 + omega_j^2)^{d/2}) = L`; a step is taken only when
/// `L h <= |F(omega_j)| / 2`, so `F` stays in a disc that excludes 0 and the change of its
/// argument is the principal difference of the end values. Above `Omega_F`, where the bound
/// `|chi - M| / (c omega^d)` (decreasing in `omega`) is `<= 1/2`, `F` stays in `|F - 1| <= 1/2` and
/// the tail changes the argument by `-Arg F(Omega_F)` exactly.
///
/// This is the cheap heuristic of [`crate::count::roots_right_of`] made a proof (up to rounding):
/// more steps, none of them a guess. Requires `sigma <= 0` (the bounds use `Re s >= sigma` with
/// `|e^{-s tau}| <= e^{-sigma tau}`).
#[must_use]
pub fn proven_roots_right_of(lp: &LinearLoop, sigma: f64) -> Option<usize> {
    if !(sigma.is_finite() && sigma <= 0.0) || lp.is_open() {
        return None;
    }
    let m = -sigma;
    let sp = Split::new(lp);
    let (d, lead, poly) = sp.leading();
    let tau = lp.delays.tau_s;
    let g = lp.g0;
    let e = (m * tau).exp();
    let sigma0 = sigma + 1.0;
    // |chi - M| <= U(r) for |s| <= r in Re s >= sigma: the polynomial parts' difference by the
    // moduli of its coefficients, the delayed terms by their bounds.
    let diff: Vec<f64> = (0..d)
        .map(|j| (poly[j] - lead * binomial(d, j) * (-sigma0).powi((d - j) as i32)).abs())
        .collect();
    let delayed = |r: f64| -> f64 { sp.window_bound(r, m) + g * e * sp.bounds(r, m).n };
    let u = |r: f64| -> f64 {
        diff.iter()
            .enumerate()
            .map(|(j, &c)| c * r.powi(j as i32))
            .sum::<f64>()
            + delayed(r)
    };
    let tail_ok = |w: f64| u(m + w) * (1.0 + ROUNDING) / (lead * w.powi(d as i32)) <= 0.5;
    let mut omega_f = 1.0;
    while !tail_ok(omega_f) {
        omega_f *= 2.0;
        if omega_f > 1e9 {
            return None;
        }
    }
    let f_at = |w: f64| -> C64 {
        let s = C64::new(sigma, w);
        let v = sp.values(s);
        let chi = v.p + (-s * tau).exp() * v.n * g;
        let mm = (s - C64::real(sigma0)).powi(d as u32) * lead;
        chi / mm
    };
    let lip = |a: f64, b: f64| -> f64 {
        let r = (m * m + b * b).sqrt();
        let bd = sp.bounds(r, m);
        let chi_max = bd.p + g * e * bd.n;
        let dchi_max = bd.dp + g * e * (bd.dn + tau * bd.n);
        (dchi_max + d as f64 * chi_max) * (1.0 + ROUNDING)
            / (lead * (1.0 + a * a).powf(0.5 * d as f64))
    };
    let mut w = 0.0;
    let mut f = f_at(0.0);
    if !f.is_finite() || f.abs() == 0.0 {
        return None;
    }
    let arg0 = f.arg();
    let mut arg_prev = arg0;
    let mut total = 0.0;
    let mut h = (omega_f / 64.0).max(1e-6);
    let mut steps = 0usize;
    while w < omega_f {
        steps += 1;
        if steps > 2_000_000 {
            return None;
        }
        let fa = f.abs();
        let mut hh = h.min(omega_f - w);
        while lip(w, w + hh) * hh > 0.5 * fa {
            hh *= 0.5;
            if hh < 1e-13 * (1.0 + w) {
                return None;
            }
        }
        let w1 = if hh >= omega_f - w { omega_f } else { w + hh };
        let f1 = f_at(w1);
        if !f1.is_finite() {
            return None;
        }
        let a1 = f1.arg();
        total += wrap(a1 - arg_prev);
        arg_prev = a1;
        f = f1;
        w = w1;
        h = 2.0 * hh;
    }
    let winding = -(total - arg_prev) / std::f64::consts::PI;
    let rounded = winding.round();
    if (winding - rounded).abs() > 1e-6 {
        return None;
    }
    let z = d as i64 + rounded as i64;
    usize::try_from(z).ok()
}

/// A cell `[w0, w1] x [t0, t1]` of the line's frequencies and the delays.
#[derive(Clone, Copy, Debug)]
struct Cell {
    w0: f64,
    w1: f64,
    t0: f64,
    t1: f64,
}

/// The outcome of the crossing exclusion.
struct Exclusion {
    cells: usize,
    undecided: Vec<Cell>,
    witness: Option<Witness>,
}

fn loop_at(lp: &LinearLoop, tau_s: f64, g: f64) -> Result<LinearLoop, StabilityError> {
    LinearLoop::new(
        lp.controller,
        LoopDelays {
            tau_s,
            tau_max_s: lp.delays.tau_max_s,
        },
        g,
    )
}

/// A Newton-confirmed root of the loop at `(tau, g)` near `s0` (both residuals `<= 1e-9`).
fn confirm_root(lp: &LinearLoop, tau: f64, g: f64, s0: C64, opts: &RootOptions) -> Option<C64> {
    let at = loop_at(lp, tau, g).ok()?;
    let dde = at.dde().ok()?;
    let (s, _, ok) = dde.newton(s0, opts);
    (ok && s.is_finite()
        && dde.relative_residual(s) <= opts.residual_tol
        && at.char_residual(s) <= opts.residual_tol)
        .then_some(s)
}

/// Covers `[0, omega_bound] x [tau_lo, tau_hi]` by cells on which `chi` has no zero for any `g`
/// of the box (module docs, part 2).
fn exclude_crossings(
    lp: &LinearLoop,
    b: &CertificateBox,
    omega_bound: f64,
    opts: &CertificateOptions,
) -> Exclusion {
    let sp = Split::new(lp);
    let m = b.margin;
    let [g_lo, g_hi] = b.g;
    let mut stack: Vec<Cell> = (0..64)
        .rev()
        .map(|i| Cell {
            w0: omega_bound * i as f64 / 64.0,
            w1: omega_bound * (i + 1) as f64 / 64.0,
            t0: b.tau_s[0],
            t1: b.tau_s[1],
        })
        .collect();
    let mut out = Exclusion {
        cells: 0,
        undecided: Vec::new(),
        witness: None,
    };
    let mut newton_tries = 0usize;
    while let Some(c) = stack.pop() {
        if out.cells >= opts.max_cells {
            out.undecided.push(c);
            out.undecided.append(&mut stack);
            break;
        }
        out.cells += 1;
        let (wc, tc) = (0.5 * (c.w0 + c.w1), 0.5 * (c.t0 + c.t1));
        let (hw, ht) = (0.5 * (c.w1 - c.w0), 0.5 * (c.t1 - c.t0));
        let s = C64::new(-m, wc);
        let v = sp.values(s);
        let q = (-s * tc).exp() * v.n;
        let q2 = q.re * q.re + q.im * q.im;
        let g_star = if q2 > 0.0 {
            (-(v.p.re * q.re + v.p.im * q.im) / q2).clamp(g_lo, g_hi)
        } else {
            g_lo
        };
        let dist = (v.p + q * g_star).abs();
        let scale = v.p_scale + g_hi * (m * tc).exp() * v.n_scale;
        // Bounds over the cell: |s| <= r, |e^{-s tau}| = e^{m tau} <= e^{m t1}.
        let r = (m * m + c.w1 * c.w1).sqrt();
        let bd = sp.bounds(r, m);
        let e1 = (m * c.t1).exp() * (1.0 + ROUNDING);
        let l_w = bd.dp + g_hi * e1 * (bd.dn + c.t1 * bd.n);
        let l_t = g_hi * r * e1 * bd.n;
        let need = (l_w * hw + l_t * ht) * (1.0 + ROUNDING) + ROUNDING * scale;
        if dist > need {
            continue;
        }
        // Close to a zero: try to confirm a root on the line there.
        if dist <= 1e-6 * scale && newton_tries < 2000 {
            newton_tries += 1;
            if let Some(z) = confirm_root(lp, tc, g_star, s, &opts.roots)
                && z.re >= -m - LINE_TOL
            {
                out.witness = Some(Witness {
                    tau_s: tc,
                    g: g_star,
                    root: [z.re, z.im],
                });
                return out;
            }
        }
        let small_w = hw <= 1e-10 * (1.0 + wc);
        let small_t = ht <= 1e-12 * (1.0 + tc);
        let split_w = !small_w && (l_w * hw >= l_t * ht || small_t);
        if split_w {
            stack.push(Cell { w1: wc, ..c });
            stack.push(Cell { w0: wc, ..c });
        } else if !small_t {
            stack.push(Cell { t1: tc, ..c });
            stack.push(Cell { t0: tc, ..c });
        } else {
            out.undecided.push(c);
        }
    }
    out
}

fn check_box(lp: &LinearLoop, b: &CertificateBox) -> Result<(), StabilityError> {
    let [t_lo, t_hi] = b.tau_s;
    let bad = |field, value, reason| {
        Err(StabilityError::InvalidParameter {
            field,
            value,
            reason,
        })
    };
    if !(t_lo.is_finite() && t_lo >= 0.0) {
        return bad("tau_lo", t_lo, "must be finite and >= 0");
    }
    if !(t_hi.is_finite() && t_hi >= t_lo) {
        return bad("tau_hi", t_hi, "must be finite and >= tau_lo");
    }
    if let Some((bound, why)) = lp.designed_delay_bound()
        && t_hi > bound
    {
        return bad("tau_hi", t_hi, why);
    }
    let [g_lo, g_hi] = b.g;
    if !(g_lo.is_finite() && g_lo > 0.0) {
        return bad("g_lo", g_lo, "must be finite and > 0");
    }
    if !(g_hi.is_finite() && g_hi >= g_lo) {
        return bad("g_hi", g_hi, "must be finite and >= g_lo");
    }
    if !(b.margin.is_finite() && b.margin >= 0.0) {
        return bad("margin", b.margin, "must be finite and >= 0");
    }
    Ok(())
}

/// One sample: (abscissa, tau, g).
type Sample = (f64, f64, f64);

/// The worst sample.
fn best(s: &[Sample]) -> Option<Sample> {
    s.iter().copied().max_by(|a, b| a.0.total_cmp(&b.0))
}

/// The spectral abscissa at `(tau, g)` for the scan: by root counts
/// ([`crate::count::abscissa_by_count`] from the line `-margin - 0.999`, then `-margin - 7.999`, to
/// `1e-7`), and by the collocation roots where the count does not decide.
fn scan_value(
    lp: &LinearLoop,
    tau: f64,
    g: f64,
    margin: f64,
    opts: &RootOptions,
) -> Result<f64, StabilityError> {
    let at = loop_at(lp, tau, g)?;
    // The count's brackets step up by 1 from the start: an odd start keeps its lines off the
    // delay-free part's roots at 0 (where a count is inconclusive) when the margin is 0.
    for below in [0.999, 7.999] {
        if let Some(a) = abscissa_by_count(&at, -margin - below, 1e-7) {
            return Ok(a);
        }
    }
    Ok(at.dde()?.rightmost_roots(opts)?.spectral_abscissa())
}

/// The Newton-confirmed rightmost root at `(tau, g)` ([`crate::dde::LinearDde::rightmost_roots`]).
fn confirmed_rightmost(
    lp: &LinearLoop,
    tau: f64,
    g: f64,
    opts: &RootOptions,
) -> Result<C64, StabilityError> {
    Ok(loop_at(lp, tau, g)?.dde()?.rightmost_roots(opts)?.roots[0].s)
}

/// The scan values at `points` `(tau, g)` (in parallel, recorded in order in `samples`; a
/// failure is recorded in `undecided`).
fn sample_all(
    lp: &LinearLoop,
    points: &[(f64, f64)],
    margin: f64,
    opts: &RootOptions,
    samples: &mut Vec<Sample>,
    undecided: &mut Vec<Undecided>,
) -> Vec<Option<f64>> {
    let results: Vec<Result<f64, StabilityError>> = points
        .par_iter()
        .map(|&(tau, g)| scan_value(lp, tau, g, margin, opts))
        .collect();
    points
        .iter()
        .zip(results)
        .map(|(&(tau, g), r)| match r {
            Ok(a) => {
                samples.push((a, tau, g));
                Some(a)
            }
            Err(e) => {
                undecided.push(Undecided {
                    reason: format!("the spectral abscissa could not be computed: {e}"),
                    tau_s: Some([tau, tau]),
                    g: Some([g, g]),
                    omega_rad_s: None,
                });
                None
            }
        })
        .collect()
}

fn finish(
    margin: f64,
    worst: Option<(f64, f64, f64)>,
    undecided: Vec<Undecided>,
    evidence: Evidence,
    certified: bool,
) -> CertificateReport {
    CertificateReport {
        certificate: Certificate {
            certified,
            margin,
            worst_abscissa: worst.map(|w| w.0),
            at_tau_s: worst.map(|w| w.1),
            at_g: worst.map(|w| w.2),
            undecided,
        },
        evidence,
    }
}

fn grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if hi == lo || n < 2 {
        return vec![0.5 * (lo + hi)];
    }
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// The delays sampled and the ratio of neighbours (0 for an even grid). A range over more than a
/// decade (`lo > 0`, `hi > 10 lo`) is sampled geometrically, `n` points a decade: the abscissa
/// changes fastest at the small delays, which an even grid over `[0.05, 1e6]` s would step over
/// (its first point past 0.05 s is 125,000 s). Ranges within a decade keep the even grid.
fn tau_grid(lo: f64, hi: f64, n: usize) -> (Vec<f64>, f64) {
    if !(lo > 0.0 && hi > 10.0 * lo) || n < 2 {
        return (grid(lo, hi, n), 0.0);
    }
    let decades = (hi / lo).log10();
    let points = ((n - 1) as f64 * decades).ceil() as usize + 1;
    let ratio = (hi / lo).powf(1.0 / (points - 1) as f64);
    let taus = (0..points)
        .map(|i| {
            if i + 1 == points {
                hi
            } else {
                lo * ratio.powi(i as i32)
            }
        })
        .collect();
    (taus, ratio)
}

/// Certifies that the loop decays at least at `region.margin` for every plant delay and frozen
/// coupling of `region` (module docs: what is proven, what is sampled). `lp`'s own `tau` and `g0`
/// are not used; its controller and `tau_max` are.
///
/// # Errors
/// [`StabilityError::InvalidParameter`] for a bad box (`tau_lo < 0`, `tau_hi < tau_lo`, RTDC
/// `tau_hi > tau_max`, `g_lo <= 0`, `g_hi < g_lo`, `margin < 0`, anything not finite) or bad
/// options. Failures of single root computations are reported in [`Certificate::undecided`].
pub fn certify(
    lp: &LinearLoop,
    region: &CertificateBox,
    opts: &CertificateOptions,
) -> Result<CertificateReport, StabilityError> {
    check_box(lp, region)?;
    if opts.grid_tau == 0 || opts.grid_g == 0 {
        return Err(StabilityError::InvalidParameter {
            field: "grid",
            value: 0.0,
            reason: "the sampling grid needs at least 1 point per axis",
        });
    }
    let m = region.margin;
    let [t_lo, t_hi] = region.tau_s;
    let [g_lo, g_hi] = region.g;
    let mut undecided = Vec::new();
    let mut evidence = Evidence {
        region: *region,
        samples: 0,
        anchor: None,
        omega_bound_rad_s: None,
        cells: 0,
        no_crossing_proven: false,
        witness: None,
    };
    if lp.is_open() {
        // chi = P(s) has s = 0 as a root for every (tau, g).
        evidence.witness = Some(Witness {
            tau_s: t_lo,
            g: g_lo,
            root: [0.0, 0.0],
        });
        return Ok(finish(
            m,
            Some((0.0, t_lo, g_lo)),
            undecided,
            evidence,
            false,
        ));
    }

    let samples = sample_box(lp, region, opts, &mut undecided);
    evidence.samples = samples.len();
    // The worst point's abscissa as reported: its Newton-confirmed rightmost root.
    let mut worst_root = None;
    if let Some((_, t, g)) = best(&samples) {
        match confirmed_rightmost(lp, t, g, &opts.roots) {
            Ok(z) => worst_root = Some((z, t, g)),
            Err(e) => undecided.push(Undecided {
                reason: format!("the worst sample's rightmost root could not be confirmed: {e}"),
                tau_s: Some([t, t]),
                g: Some([g, g]),
                omega_rad_s: None,
            }),
        }
    }
    let worst = worst_root.map(|(z, t, g)| (z.re, t, g));
    if let Some((z, t, g)) = worst_root {
        let a = z.re;
        if a > -m + LINE_TOL {
            evidence.witness = Some(Witness {
                tau_s: t,
                g,
                root: [z.re, z.im],
            });
            return Ok(finish(m, worst, Vec::new(), evidence, false));
        }
        if a >= -m - LINE_TOL {
            undecided.push(Undecided {
                reason: format!(
                    "a root within {LINE_TOL:e} 1/s of the line Re s = -{m}: its side cannot be told"
                ),
                tau_s: Some([t, t]),
                g: Some([g, g]),
                omega_rad_s: None,
            });
            return Ok(finish(m, worst, undecided, evidence, false));
        }
    } else {
        undecided.push(Undecided {
            reason: "no sample of the box could be computed and confirmed".to_owned(),
            tau_s: Some(region.tau_s),
            g: Some(region.g),
            omega_rad_s: None,
        });
        return Ok(finish(m, None, undecided, evidence, false));
    }

    // Part 1: the anchor, the sample with the most room.
    evidence.anchor = prove_anchor(lp, m, &samples, &mut undecided);

    // Part 2: no crossing of the line anywhere in the box.
    let g_e = g_hi * (m * t_hi).exp();
    let Some(omega_bound) = Split::new(lp).omega_bound(m, g_e) else {
        undecided.push(Undecided {
            reason: "no frequency bound for roots on the line below 1e9 rad/s".to_owned(),
            tau_s: Some(region.tau_s),
            g: Some(region.g),
            omega_rad_s: None,
        });
        return Ok(finish(m, worst, undecided, evidence, false));
    };
    evidence.omega_bound_rad_s = Some(omega_bound);
    let ex = exclude_crossings(lp, region, omega_bound, opts);
    evidence.cells = ex.cells;
    if let Some(w) = ex.witness {
        let on_line = (w.root[0] + m).abs() <= LINE_TOL;
        evidence.witness = Some(w);
        if on_line {
            undecided.push(Undecided {
                reason: format!(
                    "a root on the line Re s = -{m} (within {LINE_TOL:e}) at tau = {} s, g = {}: the margin is not exceeded there",
                    w.tau_s, w.g
                ),
                tau_s: Some([w.tau_s, w.tau_s]),
                g: Some([w.g, w.g]),
                omega_rad_s: Some([w.root[1], w.root[1]]),
            });
            return Ok(finish(m, worst, undecided, evidence, false));
        }
        return Ok(finish(m, worst, Vec::new(), evidence, false));
    }
    evidence.no_crossing_proven = ex.undecided.is_empty();
    list_undecided_cells(&ex.undecided, region, &mut undecided);
    let certified = undecided.is_empty();
    Ok(finish(m, worst, undecided, evidence, certified))
}

/// The sampled part of [`certify`]: the abscissa on the box's grid, then a pattern search from
/// the worst grid point (the four neighbours at a time, the best taken); failures go to
/// `undecided`.
fn sample_box(
    lp: &LinearLoop,
    region: &CertificateBox,
    opts: &CertificateOptions,
    undecided: &mut Vec<Undecided>,
) -> Vec<Sample> {
    let m = region.margin;
    let [t_lo, t_hi] = region.tau_s;
    let [g_lo, g_hi] = region.g;
    let mut samples: Vec<Sample> = Vec::new();
    let (taus, ratio) = tau_grid(t_lo, t_hi, opts.grid_tau);
    let gs = grid(g_lo, g_hi, opts.grid_g);
    let points: Vec<(f64, f64)> = taus
        .iter()
        .flat_map(|&t| gs.iter().map(move |&g| (t, g)))
        .collect();
    sample_all(lp, &points, m, &opts.roots, &mut samples, undecided);
    // Pattern search from the worst grid point: the four neighbours at a time, the best taken.
    if let Some((mut a, mut t, mut g)) = best(&samples) {
        let mut dt = if ratio > 0.0 {
            // Half the local spacing of the geometric grid.
            0.5 * t * (ratio - 1.0)
        } else if taus.len() > 1 {
            0.5 * (t_hi - t_lo) / (taus.len() - 1) as f64
        } else {
            0.0
        };
        let mut dg = if gs.len() > 1 {
            0.5 * (g_hi - g_lo) / (gs.len() - 1) as f64
        } else {
            0.0
        };
        let mut moves = 0;
        while moves < opts.refine_steps && (dt > 0.0 || dg > 0.0) {
            let mut cand: Vec<(f64, f64)> = Vec::new();
            for (ct, cg) in [(t + dt, g), (t - dt, g), (t, g + dg), (t, g - dg)] {
                let c = (ct.clamp(t_lo, t_hi), cg.clamp(g_lo, g_hi));
                if c != (t, g) && !cand.contains(&c) && moves + cand.len() < opts.refine_steps {
                    cand.push(c);
                }
            }
            moves += cand.len();
            let found = sample_all(lp, &cand, m, &opts.roots, &mut samples, undecided);
            let mut improved = false;
            for (&(ct, cg), ca) in cand.iter().zip(found) {
                if let Some(ca) = ca
                    && ca > a
                {
                    (a, t, g) = (ca, ct, cg);
                    improved = true;
                }
            }
            if cand.is_empty() {
                break;
            }
            if !improved {
                dt *= 0.5;
                dg *= 0.5;
            }
        }
    }
    samples
}

/// Part 1 of [`certify`]: the proven count right of `Re s = -m` at the sample with the most
/// room; a count that is not 0 goes to `undecided`.
fn prove_anchor(
    lp: &LinearLoop,
    m: f64,
    samples: &[Sample],
    undecided: &mut Vec<Undecided>,
) -> Option<Anchor> {
    let anchor = samples
        .iter()
        .copied()
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|s| (s.1, s.2));
    if let Some((t, g)) = anchor {
        let count = loop_at(lp, t, g)
            .ok()
            .and_then(|at| proven_roots_right_of(&at, -m));
        let found = Anchor {
            tau_s: t,
            g,
            roots_right: count,
        };
        match count {
            Some(0) => {}
            Some(k) => undecided.push(Undecided {
                reason: format!(
                    "the proven count finds {k} root(s) with Re s > -{m} at the anchor, where the collocation found none: the two methods disagree"
                ),
                tau_s: Some([t, t]),
                g: Some([g, g]),
                omega_rad_s: None,
            }),
            None => undecided.push(Undecided {
                reason: "the proven count of roots right of the line did not close at the anchor"
                    .to_owned(),
                tau_s: Some([t, t]),
                g: Some([g, g]),
                omega_rad_s: None,
            }),
        }
        return Some(found);
    }
    None
}

/// The crossing exclusion's undecided cells in [`certify`]'s list: the first few as they are,
/// the rest as one entry over their ranges.
fn list_undecided_cells(cells: &[Cell], region: &CertificateBox, undecided: &mut Vec<Undecided>) {
    const LISTED: usize = 16;
    let n_left = cells.len();
    for c in cells.iter().take(LISTED) {
        undecided.push(Undecided {
            reason: "no root-free bound on this cell at the smallest cell size or within the cell budget: a root may touch the line here".to_owned(),
            tau_s: Some([c.t0, c.t1]),
            g: Some(region.g),
            omega_rad_s: Some([c.w0, c.w1]),
        });
    }
    if n_left > LISTED {
        let w0 = cells.iter().map(|c| c.w0).fold(f64::INFINITY, f64::min);
        let w1 = cells.iter().map(|c| c.w1).fold(0.0, f64::max);
        let t0 = cells.iter().map(|c| c.t0).fold(f64::INFINITY, f64::min);
        let t1 = cells.iter().map(|c| c.t1).fold(0.0, f64::max);
        undecided.push(Undecided {
            reason: format!(
                "{} more undecided cells, within the ranges given",
                n_left - LISTED
            ),
            tau_s: Some([t0, t1]),
            g: Some(region.g),
            omega_rad_s: Some([w0, w1]),
        });
    }
}
