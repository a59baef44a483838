//! The delay line: a ring buffer of an input signal and its derivative at the grid nodes, read at any
//! past time by cubic Hermite interpolation, with a history function before `t = 0`.

use crate::DynamicsError;
use crate::grid::GRID_SNAP;
use crate::lane::{self, Scalar};
use serde::{Deserialize, Serialize};

/// The input before `t = 0` (a DDE's initial function). The paper uses `u(t) = 0` for `t < 0`.
pub trait History {
    /// The value at `t <= 0`.
    fn value(&self, t: f64) -> f64;
    /// The integral over `[a, b]` with `a <= b <= 0`. The provided method uses composite Simpson
    /// with 64 panels; override it where the integral is known exactly.
    fn integral(&self, a: f64, b: f64) -> f64 {
        let n = 64;
        let dx = (b - a) / n as f64;
        let mut s = self.value(a) + self.value(b);
        for i in 1..n {
            let w = if i % 2 == 1 { 4.0 } else { 2.0 };
            s += w * self.value(a + i as f64 * dx);
        }
        s * dx / 3.0
    }
}

/// `u(t) = 0` before `t = 0` (the paper's choice, eq. (4): `u(t - tau) = 0` for `t < tau`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ZeroHistory;

impl History for ZeroHistory {
    #[inline(always)]
    fn value(&self, _t: f64) -> f64 {
        0.0
    }
    fn integral(&self, _a: f64, _b: f64) -> f64 {
        0.0
    }
}

/// A constant history `u(t) = c` for `t < 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantHistory(pub f64);

impl History for ConstantHistory {
    #[inline(always)]
    fn value(&self, _t: f64) -> f64 {
        self.0
    }
    fn integral(&self, a: f64, b: f64) -> f64 {
        self.0 * (b - a)
    }
}

/// A history given by a closure.
#[derive(Debug, Clone, Copy)]
pub struct FnHistory<F>(pub F);

impl<F: Fn(f64) -> f64> History for FnHistory<F> {
    fn value(&self, t: f64) -> f64 {
        (self.0)(t)
    }
}

/// How the delay line reconstructs the input between nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Interpolation {
    /// Cubic Hermite on the node values and derivatives: fourth-order accurate (the default).
    #[default]
    Hermite,
    /// Linear on the node values: second-order accurate (for comparison studies).
    Linear,
    /// Piecewise constant: node `j` holds the value in force on `[t_j, t_{j+1})`. Exact for a
    /// zero-order-hold (sampled-data) input; used by the sampled-data controller model.
    ZeroOrderHold,
}

/// Cubic Hermite weights at `theta` in `[0, 1]` for `(u_j, u_{j+1}, h du_j, h du_{j+1})`.
#[inline(always)]
pub(crate) fn hermite_weights(theta: f64) -> [f64; 4] {
    let t2 = theta * theta;
    let t3 = t2 * theta;
    [
        2.0 * t3 - 3.0 * t2 + 1.0,
        -2.0 * t3 + 3.0 * t2,
        t3 - 2.0 * t2 + theta,
        t3 - t2,
    ]
}

/// Integrals of the Hermite basis over `[theta, 1]` (in units of one interval).
fn hermite_tail_integrals(theta: f64) -> [f64; 4] {
    // Antiderivatives of the basis on [0, x]:
    let prim = |x: f64| {
        let x2 = x * x;
        let x3 = x2 * x;
        let x4 = x3 * x;
        [
            0.5 * x4 - x3 + x,
            -0.5 * x4 + x3,
            0.25 * x4 - 2.0 / 3.0 * x3 + 0.5 * x2,
            0.25 * x4 - x3 / 3.0,
        ]
    };
    let a = prim(theta);
    let b = prim(1.0);
    [b[0] - a[0], b[1] - a[1], b[2] - a[2], b[3] - a[3]]
}

/// Neumaier's compensated summation.
#[derive(Debug, Clone, Copy, Default)]
pub struct CompensatedSum {
    sum: f64,
    c: f64,
}

impl CompensatedSum {
    /// Adds `x`.
    pub fn add(&mut self, x: f64) {
        let t = self.sum + x;
        if self.sum.abs() >= x.abs() {
            self.c += (self.sum - t) + x;
        } else {
            self.c += (x - t) + self.sum;
        }
        self.sum = t;
    }
    /// The compensated total.
    pub fn total(&self) -> f64 {
        self.sum + self.c
    }
}

/// The most nodes a delay line may hold (after rounding up to a power of two): 2^22 nodes, 64 MiB
/// of `[u, u']` pairs (and 768 MiB in the 8-lane batched kernel, which keeps three lane vectors
/// per node). With the 1 ms step of the paper's scenarios this is a delay bound of about 4,194 s.
pub const MAX_DELAY_LINE_NODES: usize = 1 << 22;

/// The smallest capacity (in nodes) a delay line for `tau_max` at step `h` needs, or `None` when
/// it does not fit in a `usize` (no silent wrap or saturation).
pub fn checked_min_capacity(tau_max: f64, h: f64) -> Option<usize> {
    let steps = ((tau_max / h) * (1.0 - GRID_SNAP)).ceil();
    // 2^53: every whole number below it is exact in f64 and fits a usize on 64-bit targets.
    if !(steps.is_finite() && (0.0..9.007_199_254_740_992e15).contains(&steps)) {
        return None;
    }
    usize::try_from(steps as u64).ok()?.checked_add(3)
}

/// The smallest capacity (in nodes) a delay line for `tau_max` at step `h` needs
/// (`usize::MAX` when it does not fit; see [`checked_min_capacity`]).
pub fn min_capacity(tau_max: f64, h: f64) -> usize {
    checked_min_capacity(tau_max, h).unwrap_or(usize::MAX)
}

/// A ring buffer holding the input `u` and its derivative at the nodes `t_j = j h`, allocated once.
///
/// Invariant for the interpolating reads: every stored value is finite (the driver stops a run
/// before it would store a non-finite input), so zero-weight reads of stale slots never produce
/// NaN. [`DelayLine::lagged`] reads one node alone and returns exactly what was stored.
#[derive(Debug, Clone)]
pub struct DelayLine {
    h: f64,
    mask: usize,
    /// `[u_j, du_j]` at slot `j & mask`: a node's value and derivative side by side.
    nodes: Vec<[f64; 2]>,
    /// Number of nodes pushed (the newest is `len - 1`).
    len: usize,
    /// Whether the newest node's derivative has been set.
    newest_deriv_known: bool,
    interp: Interpolation,
}

impl DelayLine {
    /// A delay line for delays up to `tau_max` (s) at step `h` (s), with at least `capacity` nodes
    /// (rounded up to a power of two, and to the minimum the bound needs when `None`).
    pub fn new(
        tau_max: f64,
        h: f64,
        capacity: Option<usize>,
        interp: Interpolation,
    ) -> Result<Self, DynamicsError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(DynamicsError::BadStep { h });
        }
        if !(tau_max.is_finite() && tau_max > 0.0) {
            return Err(DynamicsError::BadDelayBound { tau_max });
        }
        let too_large = |nodes: f64| DynamicsError::DelayLineTooLarge {
            tau_max,
            h,
            nodes,
            max: MAX_DELAY_LINE_NODES,
        };
        let minimum =
            checked_min_capacity(tau_max, h).ok_or_else(|| too_large((tau_max / h).ceil()))?;
        let cap = match capacity {
            Some(c) if c < minimum => {
                return Err(DynamicsError::CapacityTooSmall {
                    capacity: c,
                    minimum,
                    tau_max,
                });
            }
            Some(c) => c,
            None => minimum,
        };
        let cap = cap
            .checked_next_power_of_two()
            .filter(|&c| c <= MAX_DELAY_LINE_NODES)
            .ok_or_else(|| too_large(cap as f64))?;
        Ok(Self {
            h,
            mask: cap - 1,
            nodes: vec![[0.0; 2]; cap],
            len: 0,
            newest_deriv_known: false,
            interp,
        })
    }

    /// True when `other` has the same step, capacity and interpolation (so either serves the
    /// same simulation).
    pub(crate) fn same_shape(&self, other: &DelayLine) -> bool {
        self.h.to_bits() == other.h.to_bits()
            && self.mask == other.mask
            && self.interp == other.interp
    }

    /// Forgets every node (no reallocation).
    pub fn reset(&mut self) {
        self.nodes.iter_mut().for_each(|x| *x = [0.0; 2]);
        self.len = 0;
        self.newest_deriv_known = false;
    }

    /// The capacity in nodes (a power of two).
    pub fn capacity(&self) -> usize {
        self.mask + 1
    }

    /// The interpolation in use.
    pub fn interpolation(&self) -> Interpolation {
        self.interp
    }

    /// Number of nodes pushed so far.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True before the first push.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends the value at the next node `t_len = len h`. Its derivative is unknown until
    /// [`DelayLine::set_newest_derivative`]. The caller guarantees `u` is finite where the line
    /// is read by interpolation ([`DelayLine::read`], the driver's weighted reads).
    #[inline(always)]
    pub fn push(&mut self, u: f64) {
        let i = self.len & self.mask;
        self.nodes[i] = [u, 0.0];
        self.len += 1;
        self.newest_deriv_known = false;
    }

    /// Sets the derivative at the newest node.
    #[inline(always)]
    pub fn set_newest_derivative(&mut self, du: f64) {
        if self.len > 0 {
            self.nodes[(self.len - 1) & self.mask][1] = du;
            self.newest_deriv_known = true;
        }
    }

    /// The value at node `j` (must be one of the last `capacity` nodes).
    #[inline(always)]
    pub fn node(&self, j: usize) -> f64 {
        self.nodes[j & self.mask][0]
    }

    /// The derivative at node `j`.
    #[inline(always)]
    pub fn node_derivative(&self, j: usize) -> f64 {
        self.nodes[j & self.mask][1]
    }

    /// Weighted read `w0 u_j + w1 u_{j+1} + w2 du_j + w3 du_{j+1}` (the fast path of the driver,
    /// with the Hermite weights already scaled by `h`).
    #[inline(always)]
    pub(crate) fn weighted(&self, j: usize, w: &[f64; 4]) -> f64 {
        let mask = self.mask;
        // A slice of exactly mask + 1 nodes: `i & mask` is provably in bounds, no checks per read.
        let nodes = &self.nodes[..=mask];
        let [ua, dua] = nodes[j & mask];
        let [ub, dub] = nodes[(j + 1) & mask];
        lane::hermite(Scalar, w, ua, ub, dua, dub)
    }

    /// The value at node `j` with the same bounds-check-free indexing as [`DelayLine::weighted`]
    /// (the fast path of an on-grid read, whose weights are `(1, 0, 0, 0)`).
    #[inline(always)]
    pub(crate) fn node_fast(&self, j: usize) -> f64 {
        let mask = self.mask;
        let nodes = &self.nodes[..=mask];
        nodes[j & mask][0]
    }

    /// The value `lag` whole steps before the newest node, `u_{n - lag}` (`n` the newest node,
    /// `lag` below the capacity), or the history's value at that node's time when it is before
    /// `t = 0`: the delayed input of an input held from node to node (a zero-order hold at
    /// every step), read at a delay of whole steps without interpolation.
    #[inline(always)]
    pub fn lagged<H: History>(&self, lag: usize, history: &H) -> f64 {
        debug_assert!(
            lag < self.capacity(),
            "a lag beyond the delay line's capacity"
        );
        match self.len.checked_sub(lag + 1) {
            Some(j) => self.node(j),
            None => history.value((self.len as f64 - 1.0 - lag as f64) * self.h),
        }
    }

    /// The sliding window `W(t) = int_{t - tau_max}^t u` one step on, for an input held from
    /// node to node and a window of `lag` whole steps: `W' = u(t) - u(t - tau_max)` integrated
    /// exactly over the step from the newest node `t_n`, `W(t_{n+1}) = w + h (u_n - u_{n - lag})`
    /// (the history's value for a node before `t = 0`).
    #[inline(always)]
    pub fn held_window_step<H: History>(&self, w: f64, lag: usize, history: &H) -> f64 {
        w + self.h * (self.lagged(0, history) - self.lagged(lag, history))
    }

    /// The input at past time `s`: the history's value for `s < 0`, the delay line's
    /// reconstruction for `s > 0` (times within [`GRID_SNAP`] steps of 0 count as 0, which absorbs
    /// the rounding of `t - delay` on the grid). At `s = 0` itself, `side` (a time in the same piece
    /// of the step being taken: its delayed midpoint) picks the one-sided value: `side < 0` gives
    /// the history's `history(0)` (the end of a piece that lands on the delayed 0 from the left), else
    /// the first node `u(0)`. So a jump or a kink at `t = 0` is never interpolated across, and every
    /// stage of a step that straddles the delayed 0 without landing on it reads the input at its own
    /// time. For [`Interpolation::ZeroOrderHold`] (where callers pass `s = side`) the value is taken
    /// from the node interval containing `side`.
    ///
    /// Reads that need the newest node's unknown derivative (delays shorter than one step, which
    /// [`crate::SimSpec::check`] refuses; only direct calls get here) use the quadratic through
    /// `u_{n-1}`, `du_{n-1}` and `u_n`, extrapolated past `t_n` if needed.
    pub fn read<H: History>(&self, s: f64, side: f64, history: &H) -> f64 {
        let snap = GRID_SNAP * self.h;
        if self.len == 0 || s < -snap || (s <= snap && side < 0.0) {
            return history.value(s.min(0.0));
        }
        let s = s.max(0.0);
        let newest = self.len - 1;
        if self.interp == Interpolation::ZeroOrderHold {
            let j = ((side / self.h).floor() as usize).min(newest);
            return self.node(j);
        }
        let x = s / self.h;
        let mut j = x.floor() as usize;
        if j >= newest || (j + 1 == newest && !self.newest_deriv_known) {
            if newest == 0 {
                let slope = if self.newest_deriv_known {
                    self.node_derivative(0)
                } else {
                    0.0
                };
                return self.node(0) + slope * s;
            }
            let a = self.node(newest - 1);
            let da = self.node_derivative(newest - 1) * self.h;
            let b = self.node(newest);
            let th = x - (newest - 1) as f64;
            if self.newest_deriv_known && j >= newest {
                // Extrapolate the last Hermite piece.
                j = newest - 1;
                let w = hermite_weights(th);
                let db = self.node_derivative(newest) * self.h;
                return w[0] * self.node(j) + w[1] * b + w[2] * da + w[3] * db;
            }
            return a + da * th + (b - a - da) * th * th;
        }
        let th = x - j as f64;
        match self.interp {
            Interpolation::Linear => (1.0 - th) * self.node(j) + th * self.node(j + 1),
            _ => {
                let w = hermite_weights(th);
                w[0] * self.node(j)
                    + w[1] * self.node(j + 1)
                    + self.h * (w[2] * self.node_derivative(j) + w[3] * self.node_derivative(j + 1))
            }
        }
    }

    /// The integral of the reconstructed input over `[t_n - length, t_n]`, `t_n` the newest node, by
    /// exact integration of the Hermite pieces with compensated summation (and of the history before
    /// `t = 0`). O(length / h): a cross-check of the window state, not for the step loop.
    pub fn window_integral<H: History>(&self, length: f64, history: &H) -> f64 {
        if self.len == 0 {
            return 0.0;
        }
        let newest = self.len - 1;
        let t_n = newest as f64 * self.h;
        let a = t_n - length;
        let mut acc = CompensatedSum::default();
        if a < 0.0 {
            acc.add(history.integral(a, 0.0_f64.min(t_n)));
        }
        let a = a.max(0.0);
        let xa = a / self.h;
        let mut j = xa.floor() as usize;
        let hermite = self.interp == Interpolation::Hermite;
        let zoh = self.interp == Interpolation::ZeroOrderHold;
        // Partial first interval [a, t_{j+1}].
        if j < newest {
            let th = xa - j as f64;
            if th > 0.0 {
                let part = if zoh {
                    self.node(j) * (1.0 - th)
                } else if hermite {
                    let w = hermite_tail_integrals(th);
                    w[0] * self.node(j)
                        + w[1] * self.node(j + 1)
                        + self.h
                            * (w[2] * self.node_derivative(j) + w[3] * self.node_derivative(j + 1))
                } else {
                    let (u0, u1) = (self.node(j), self.node(j + 1));
                    let ua = u0 + th * (u1 - u0);
                    0.5 * (ua + u1) * (1.0 - th)
                };
                acc.add(part * self.h);
                j += 1;
            }
        }
        while j < newest {
            let (u0, u1) = (self.node(j), self.node(j + 1));
            let full = if zoh {
                u0 * self.h
            } else if hermite {
                0.5 * self.h * (u0 + u1)
                    + self.h * self.h / 12.0
                        * (self.node_derivative(j) - self.node_derivative(j + 1))
            } else {
                0.5 * self.h * (u0 + u1)
            };
            acc.add(full);
            j += 1;
        }
        acc.total()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled(f: impl Fn(f64) -> (f64, f64), h: f64, n: usize) -> DelayLine {
        let mut d = DelayLine::new(n as f64 * h, h, None, Interpolation::Hermite).unwrap();
        for j in 0..n {
            let (u, du) = f(j as f64 * h);
            d.push(u);
            d.set_newest_derivative(du);
        }
        d
    }

    #[test]
    fn hermite_reproduces_cubics_exactly() {
        let f = |t: f64| {
            (
                1.0 + 2.0 * t - 0.5 * t * t + 0.25 * t * t * t,
                2.0 - t + 0.75 * t * t,
            )
        };
        let h = 0.1;
        let d = filled(f, h, 20);
        for k in 0..150 {
            let s = k as f64 * 0.0123;
            let got = d.read(s, s, &ZeroHistory);
            assert!((got - f(s).0).abs() < 1e-13, "s = {s}: {got} vs {}", f(s).0);
        }
    }

    #[test]
    fn capacity_arithmetic_is_checked_and_bounded() {
        let h = 1e-3;
        // The largest bound that fits: 2^22 nodes hold tau_max / h + 3 <= 2^22.
        let fits = (MAX_DELAY_LINE_NODES - 3) as f64 * h;
        let d = DelayLine::new(fits, h, None, Interpolation::Hermite).unwrap();
        assert_eq!(d.capacity(), MAX_DELAY_LINE_NODES);
        // Just above, 1e5 s, 1e15 s, 1e17 s (which wrapped the capacity arithmetic) and 1e300 s:
        // refused with the bound, the step and the nodes named, before anything is allocated.
        for tau_max in [fits + 2.0 * h, 1e5, 1e15, 1e17, 1e300] {
            let e = DelayLine::new(tau_max, h, None, Interpolation::Hermite).unwrap_err();
            assert!(
                matches!(
                    e,
                    DynamicsError::DelayLineTooLarge {
                        max: MAX_DELAY_LINE_NODES,
                        ..
                    }
                ),
                "{tau_max}: {e:?}"
            );
            let shown = if tau_max < 1e16 {
                format!("{tau_max}")
            } else {
                format!("{tau_max:e}")
            };
            assert!(
                e.to_string().contains(&format!("tau_max = {shown} s")),
                "{e}"
            );
        }
        assert_eq!(checked_min_capacity(1e300, h), None);
        assert_eq!(checked_min_capacity(1e17, h), None);
        assert_eq!(checked_min_capacity(1.0, h), Some(1003));
        assert_eq!(min_capacity(1e300, h), usize::MAX);
        // An explicit capacity above the limit (or whose next power of two overflows).
        for cap in [MAX_DELAY_LINE_NODES + 1, usize::MAX] {
            let e = DelayLine::new(1.0, h, Some(cap), Interpolation::Hermite).unwrap_err();
            assert!(
                matches!(e, DynamicsError::DelayLineTooLarge { .. }),
                "{e:?}"
            );
        }
    }

    #[test]
    fn history_is_used_on_the_left_side_only() {
        let h = 0.1;
        let d = filled(|_| (1.0, 0.0), h, 5);
        assert_eq!(d.read(-0.05, -0.05, &ZeroHistory), 0.0);
        // At s = 0 exactly: left side gives the history, right side the node.
        assert_eq!(d.read(0.0, -0.01, &ZeroHistory), 0.0);
        assert_eq!(d.read(0.0, 0.01, &ZeroHistory), 1.0);
        assert_eq!(d.read(-1e-17, 0.01, &ZeroHistory), 1.0);
        // Every stage of a step that straddles the delayed t = 0 without landing on it reads at
        // its own time: the history before 0 (even when the step's midpoint is after 0), the
        // line after 0 (even when the midpoint is before 0).
        assert_eq!(d.read(-0.04, 0.01, &ZeroHistory), 0.0);
        assert_eq!(d.read(-0.04, 0.01, &ConstantHistory(3.0)), 3.0);
        assert_eq!(d.read(0.04, -0.01, &ConstantHistory(3.0)), 1.0);
        // At 0 (within the grid tolerance) the side decides.
        assert_eq!(d.read(1e-17, -0.01, &ConstantHistory(3.0)), 3.0);
    }

    #[test]
    fn window_integral_is_exact_for_cubics() {
        let f = |t: f64| (1.0 + t * t * t, 3.0 * t * t);
        let h = 0.01;
        let d = filled(f, h, 301); // nodes up to t = 3.0
        let prim = |t: f64| t + t.powi(4) / 4.0;
        for &len in &[1.0, 0.7537, 0.013, 2.5] {
            let got = d.window_integral(len, &ZeroHistory);
            let want = prim(3.0) - prim(3.0 - len);
            assert!((got - want).abs() < 1e-11, "len {len}: {got} vs {want}");
        }
        // A window reaching before t = 0 uses the history.
        let got = d.window_integral(3.5, &ConstantHistory(2.0));
        let want = prim(3.0) - prim(0.0) + 2.0 * 0.5;
        assert!((got - want).abs() < 1e-11, "{got} vs {want}");
    }

    #[test]
    fn lagged_reads_and_the_held_window_are_the_node_values() {
        let h = 0.25;
        let mut d = DelayLine::new(3.0 * h, h, None, Interpolation::ZeroOrderHold).unwrap();
        let history = ConstantHistory(-1.0);
        let (mut w, mut sum) = (0.0, 0.0);
        for k in 0..20 {
            let u = (k as f64 * 0.7).sin();
            d.push(u);
            let old = |lag: usize| {
                if k >= lag {
                    ((k - lag) as f64 * 0.7).sin()
                } else {
                    -1.0
                }
            };
            assert_eq!(d.lagged(0, &history), u);
            assert_eq!(d.lagged(2, &history), old(2));
            assert_eq!(d.lagged(3, &history), old(3));
            // W over the 3 steps before t_{k+1}: u_k enters, u_{k-3} leaves.
            w = d.held_window_step(w, 3, &history);
            sum += u;
            if k >= 3 {
                sum -= old(3);
            } else {
                sum += 1.0;
            }
            assert!((w - h * sum).abs() < 1e-12, "k = {k}: {w} vs {}", h * sum);
        }
        let empty = DelayLine::new(h, h, None, Interpolation::ZeroOrderHold).unwrap();
        assert_eq!(empty.lagged(1, &history), -1.0);
    }

    #[test]
    fn capacity_is_checked_and_rounded() {
        let e = DelayLine::new(1.0, 1e-3, Some(10), Interpolation::Hermite).unwrap_err();
        assert!(
            matches!(e, DynamicsError::CapacityTooSmall { minimum: 1003, .. }),
            "{e}"
        );
        let d = DelayLine::new(1.0, 1e-3, None, Interpolation::Hermite).unwrap();
        assert_eq!(d.capacity(), 1024);
    }

    #[test]
    fn compensated_sum_beats_naive() {
        let mut c = CompensatedSum::default();
        let mut naive = 0.0;
        for _ in 0..1_000_000 {
            c.add(0.1);
            naive += 0.1;
        }
        assert!((c.total() - 100_000.0).abs() < 1e-9);
        assert!((naive - 100_000.0_f64).abs() > 1e-7);
    }
}
