//! The oracle's last resort on a realisation the bounding and ceiling paths leave undecided: a
//! backward dynamic-programming pass for the **viability kernel** of the error band
//! (`docs/math.md` ch. 10, "The oracle bound", the DP pass).
//!
//! After the delay the input is free in `[lo, hi]`, held over blocks of `K` grid steps. Eq. (4)'s
//! right side does not depend on `x`, so a block's motion from velocity `v` under the held input
//! `u` is a displacement `dx(v, u)` and an end velocity `v'(v, u)`, the same at every `x`. The set
//! of positions from which the band can be kept to the horizon at velocity `v`, at block `m`, is
//! then an interval `[p_m(v), q_m(v)]`:
//!
//! ```text
//! p_M = x_lo,  q_M = x_hi                                     (any velocity at the horizon)
//! [p_m(v), q_m(v)] = hull over u of  [p_{m+1}(v') - dx, q_{m+1}(v') - dx] ∩ [x_lo, x_hi]
//! ```
//!
//! tabulated on a velocity grid spanning every admissible path's velocity (the full-pull and slack
//! paths bound it, by comparison on the `v` equation alone) and interpolated linearly. The hull
//! assumes the union over `u` is connected (the intervals move continuously with `u`).
//!
//! * **Feasible** is proven by a witness, never by the table: the DP's policy (at each block the
//!   input whose predicted end state sits deepest inside the kernel) is integrated on the
//!   scenario's own grid with the stage tables (RK4, the input held over the block), and the path
//!   stays inside the band with [`PROOF_TOLERANCE_M`] to spare at every node: an admissible input
//!   that keeps the bound.
//! * **Infeasible** is the kernel excluding the state at the delay on two grids: its row empty
//!   at every velocity, or the state outside a defined interval by more than [`KERNEL_GAP_M`]
//!   (the second grid twice as fine in velocity, input and time): converged on its grids, not a
//!   proof by a path (the kernel checks the band at block ends only, a relaxation, and the input
//!   on a grid of values, a restriction), so the outcome carries no `fail_by_s`.
//! * Otherwise the realisation stays **undecided**.
//!
//! The pass allocates its tables (a few MB) and costs `blocks * n_v * n_u` block steps per grid;
//! it runs only on the draws the paths leave undecided.

use super::{PROOF_TOLERANCE_M, Setup};

/// The kernel must exclude the initial state by this much (m) on both grids to call a
/// realisation infeasible: ten times the largest change of the initial state's depth in the
/// kernel between the two grids on the first 120 draws of `unknown-delay-linear` (5.5 mm; the
/// unit test `the_pass_agrees_with_the_paths_where_they_decide` holds the first 40 to a fifth of
/// this).
pub const KERNEL_GAP_M: f64 = 0.05;

/// One resolution of the pass.
#[derive(Debug, Clone, Copy)]
struct Grid {
    /// Velocity nodes.
    n_v: usize,
    /// Input values, `lo` to `hi` evenly.
    n_u: usize,
    /// Grid steps per block (the input's hold).
    block_steps: usize,
}

/// The coarse grid, then the fine one (twice as fine in every direction).
const GRIDS: [Grid; 2] = [
    Grid {
        n_v: 96,
        n_u: 17,
        block_steps: 20,
    },
    Grid {
        n_v: 192,
        n_u: 33,
        block_steps: 10,
    },
];

/// What the pass found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum DpVerdict {
    /// The DP's policy was integrated and kept the band: a witness.
    Witness,
    /// The kernel excludes the initial state on both grids.
    Excluded,
    /// Neither.
    Open,
}

/// The kernel on one grid: `[p, q]` per block node and velocity node, row-major by block.
struct Kernel {
    grid: Grid,
    /// Block start nodes (grid step indices), then the horizon's node.
    starts: Vec<usize>,
    v_min: f64,
    dv: f64,
    p: Vec<f64>,
    q: Vec<f64>,
}

impl Kernel {
    /// The input values of the grid.
    fn input(&self, s: &Setup<'_>, k: usize) -> f64 {
        let n = self.grid.n_u;
        if n == 1 {
            return s.hi;
        }
        s.lo + (s.hi - s.lo) * k as f64 / (n - 1) as f64
    }

    /// The kernel's interval at block node `m` and velocity `v`, `None` outside the velocity
    /// range or where a neighbouring node's interval is empty.
    fn at(&self, m: usize, v: f64) -> Option<(f64, f64)> {
        let n = self.grid.n_v;
        let r = (v - self.v_min) / self.dv;
        if !(0.0..=(n - 1) as f64).contains(&r) {
            return None;
        }
        let j = (r.floor() as usize).min(n - 2);
        let w = r - j as f64;
        let row = m * n;
        let (p0, q0, p1, q1) = (
            self.p[row + j],
            self.q[row + j],
            self.p[row + j + 1],
            self.q[row + j + 1],
        );
        if p0 > q0 || p1 > q1 {
            return None;
        }
        Some((p0 + w * (p1 - p0), q0 + w * (q1 - q0)))
    }

    /// The backward pass from the horizon to the block that starts at `n0`.
    fn build(s: &Setup<'_>, grid: Grid, n0: usize, v_min: f64, v_max: f64) -> Kernel {
        let mut starts: Vec<usize> = (n0..s.n_steps).step_by(grid.block_steps).collect();
        starts.push(s.n_steps);
        let blocks = starts.len() - 1;
        let n = grid.n_v;
        let dv = (v_max - v_min) / (n - 1) as f64;
        let mut ker = Kernel {
            grid,
            starts,
            v_min,
            dv,
            p: vec![s.x_lo; (blocks + 1) * n],
            q: vec![s.x_hi; (blocks + 1) * n],
        };
        for m in (0..blocks).rev() {
            for i in 0..n {
                let v = v_min + dv * i as f64;
                let (mut lo_x, mut hi_x) = (f64::INFINITY, f64::NEG_INFINITY);
                for k in 0..grid.n_u {
                    let [dx, v_end] = block_step(s, &ker.starts, m, v, ker.input(s, k));
                    if let Some((p, q)) = ker.at(m + 1, v_end) {
                        let (a, b) = ((p - dx).max(s.x_lo), (q - dx).min(s.x_hi));
                        if a <= b {
                            lo_x = lo_x.min(a);
                            hi_x = hi_x.max(b);
                        }
                    }
                }
                ker.p[m * n + i] = lo_x;
                ker.q[m * n + i] = hi_x;
            }
            if ker.row_empty(m) {
                // No state at block m keeps the band to the horizon, so none at an earlier
                // block does: the kernel is empty from here back.
                ker.p[..m * n].fill(f64::INFINITY);
                ker.q[..m * n].fill(f64::NEG_INFINITY);
                break;
            }
        }
        ker
    }

    /// How far inside the kernel `(x, v)` sits at block node `m` (m; negative outside, `-inf`
    /// where the interpolation is undefined: `v` out of range or next to an empty node).
    fn depth(&self, m: usize, x: f64, v: f64) -> f64 {
        self.at(m, v)
            .map_or(f64::NEG_INFINITY, |(p, q)| (x - p).min(q - x))
    }

    /// Whether the kernel is empty at every velocity node of block node `m`: no state there
    /// keeps the band to the horizon.
    fn row_empty(&self, m: usize) -> bool {
        let n = self.grid.n_v;
        let row = m * n..(m + 1) * n;
        self.p[row.clone()]
            .iter()
            .zip(&self.q[row])
            .all(|(p, q)| p > q)
    }

    /// The DP's policy from `y` at block 0, integrated on the scenario's grid: whether it keeps
    /// the band at every node with the proof's tolerance.
    fn witness(&self, s: &Setup<'_>, mut y: [f64; 2]) -> bool {
        for m in 0..self.starts.len() - 1 {
            let u = (0..self.grid.n_u)
                .map(|k| {
                    let u = self.input(s, k);
                    let [dx, v_end] = block_step(s, &self.starts, m, y[1], u);
                    (self.depth(m + 1, y[0] + dx, v_end), u)
                })
                .fold(
                    (f64::NEG_INFINITY, s.hi),
                    |a, b| if b.0 > a.0 { b } else { a },
                )
                .1;
            for n in self.starts[m]..self.starts[m + 1] {
                y = s.step(n, y, u);
                if !(y[0] > s.x_lo + PROOF_TOLERANCE_M && y[0] < s.x_hi - PROOF_TOLERANCE_M) {
                    return false;
                }
            }
        }
        true
    }
}

/// One block of the DP (block `m`, from velocity `v`, input `u` held): one RK4 step of the block's
/// length on eq. (4) with the stage tables at the block's start, middle and end. Returns the
/// displacement and the end velocity.
fn block_step(s: &Setup<'_>, starts: &[usize], m: usize, v: f64, u: f64) -> [f64; 2] {
    let (n_a, n_b) = (starts[m], starts[m + 1]);
    let big_h = (n_b - n_a) as f64 * s.h;
    let p = s.ev.plant();
    let acc = |v: f64, i: usize| {
        let [g, d] = s.gd[i];
        p.drag_accel(v) + g * u + d
    };
    let (i0, i1, i2) = (2 * n_a, n_a + n_b, 2 * n_b);
    let a1 = acc(v, i0);
    let v2 = v + 0.5 * big_h * a1;
    let a2 = acc(v2, i1);
    let v3 = v + 0.5 * big_h * a2;
    let a3 = acc(v3, i1);
    let v4 = v + big_h * a3;
    let a4 = acc(v4, i2);
    [
        big_h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4),
        v + big_h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
    ]
}

/// The pass on the realisation `s`: the delay on the grid (a straddling step stays undecided),
/// the path before it fixed (input 0), the kernel from there.
pub(super) fn decide(s: &Setup<'_>) -> DpVerdict {
    if s.straddle || s.n_before >= s.n_steps {
        return DpVerdict::Open;
    }
    // Before the delay the path is fixed (input 0): a witness needs it inside the band with the
    // proof's tolerance too.
    let mut y = s.y0;
    for n in 0..s.n_before {
        y = s.step(n, y, 0.0);
        if !(y[0] > s.x_lo + PROOF_TOLERANCE_M && y[0] < s.x_hi - PROOF_TOLERANCE_M) {
            return DpVerdict::Open;
        }
    }
    let n0 = s.n_before;
    // Every admissible path's velocity lies between the full-pull and slack paths'.
    let (mut v_lo, mut v_hi) = (y[1], y[1]);
    let (mut a, mut b) = (y, y);
    for n in n0..s.n_steps {
        a = s.step(n, a, s.lo);
        b = s.step(n, b, s.hi);
        if !(a[1].is_finite() && b[1].is_finite()) {
            return DpVerdict::Open;
        }
        v_lo = v_lo.min(a[1]);
        v_hi = v_hi.max(b[1]);
    }
    let pad = 0.05 * (v_hi - v_lo) + 0.1;
    let mut excluded = 0;
    for grid in GRIDS {
        let ker = Kernel::build(s, grid, n0, v_lo - pad, v_hi + pad);
        let depth = ker.depth(0, y[0], y[1]);
        if depth > 0.0 && ker.witness(s, y) {
            return DpVerdict::Witness;
        }
        // Excluded: the whole row is empty, or the state lies outside a defined interval by
        // more than the gap (an undefined depth next to an empty node is not an exclusion).
        if ker.row_empty(0) || (depth.is_finite() && depth < -KERNEL_GAP_M) {
            excluded += 1;
        }
    }
    if excluded == GRIDS.len() {
        DpVerdict::Excluded
    } else {
        DpVerdict::Open
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{EvalOptions, Evaluator, Proof, oracle};

    fn linear_draws() -> impl Iterator<Item = (u64, Evaluator)> {
        let sc = tautline_model::fixtures::load_scenario("unknown-delay-linear").unwrap();
        (0..40).map(move |k| {
            let r = sc.sample(k, 617).unwrap();
            (k, Evaluator::new(&r, EvalOptions::default()).unwrap())
        })
    }

    /// The initial state's depth in the kernel on each grid.
    fn depths(s: &Setup<'_>) -> Vec<f64> {
        let mut y = s.y0;
        for n in 0..s.n_before {
            y = s.step(n, y, 0.0);
        }
        let (mut a, mut b) = (y, y);
        let (mut v_lo, mut v_hi) = (y[1], y[1]);
        for n in s.n_before..s.n_steps {
            a = s.step(n, a, s.lo);
            b = s.step(n, b, s.hi);
            v_lo = v_lo.min(a[1]);
            v_hi = v_hi.max(b[1]);
        }
        let pad = 0.05 * (v_hi - v_lo) + 0.1;
        GRIDS
            .iter()
            .map(|&g| Kernel::build(s, g, s.n_before, v_lo - pad, v_hi + pad).depth(0, y[0], y[1]))
            .collect()
    }

    /// Where the paths decide, the pass agrees: the kernel holds the initial state on both grids
    /// and the policy's witness keeps the bound on a feasible draw, and the kernel excludes it
    /// by more than the gap on an infeasible one; where both grids give a depth, they agree within
    /// a fifth of the gap (the largest change on the first 120 draws is 5.5 mm).
    #[test]
    fn the_pass_agrees_with_the_paths_where_they_decide() {
        let (mut feasible, mut infeasible) = (0, 0);
        for (k, ev) in linear_draws() {
            let proof = oracle(&ev).unwrap().proof;
            let s = Setup::new(&ev).unwrap();
            let d = depths(&s);
            if d.iter().all(|d| d.is_finite()) {
                assert!(
                    (d[0] - d[1]).abs() < 0.2 * KERNEL_GAP_M,
                    "sample {k}: {d:?}"
                );
            }
            match proof {
                Proof::Ceiling | Proof::CeilingHold => {
                    feasible += 1;
                    assert!(d.iter().all(|&d| d > 0.0), "sample {k}: {d:?}");
                    assert_eq!(decide(&s), DpVerdict::Witness, "sample {k}");
                }
                Proof::SlackUpwind | Proof::PullDownwind => {
                    infeasible += 1;
                    assert!(d.iter().all(|&d| d < -KERNEL_GAP_M), "sample {k}: {d:?}");
                }
                _ => {}
            }
        }
        assert!(feasible >= 30 && infeasible >= 4, "{feasible} {infeasible}");
    }
}
