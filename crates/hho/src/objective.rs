//! The problem side: box bounds, the objective trait and the cost ordering.
//!
//! Costs are `f64` and are minimised. A cost that is NaN or infinite (either sign) is ranked
//! *worst*, below every finite cost, and two non-finite costs are equally bad; see [`better`].
//! Ties are broken by index wherever a best is chosen (the lowest index wins), so the order is
//! total and deterministic.

use rayon::prelude::*;
use serde::Serialize;

use crate::Error;

/// A validated box `[lower, upper]` in `R^D`: finite, `lower[j] < upper[j]`, finite width.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Bounds {
    /// Validates and builds the box.
    ///
    /// ```
    /// use tautline_hho::Bounds;
    /// let b = Bounds::new(vec![-1.0, 0.0], vec![1.0, 10.0]).unwrap();
    /// assert_eq!(b.dim(), 2);
    /// assert!(Bounds::new(vec![1.0], vec![1.0]).is_err());
    /// ```
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, Error> {
        if lower.len() != upper.len() {
            return Err(Error::BoundsLength {
                lower: lower.len(),
                upper: upper.len(),
            });
        }
        if lower.is_empty() {
            return Err(Error::EmptyBounds);
        }
        for (index, (&lo, &hi)) in lower.iter().zip(&upper).enumerate() {
            if !lo.is_finite() {
                return Err(Error::NonFiniteBound {
                    which: "lower",
                    index,
                    value: lo,
                });
            }
            if !hi.is_finite() {
                return Err(Error::NonFiniteBound {
                    which: "upper",
                    index,
                    value: hi,
                });
            }
            if lo >= hi {
                return Err(Error::UnorderedBound {
                    index,
                    lower: lo,
                    upper: hi,
                });
            }
            let width = hi - lo;
            if !width.is_finite() {
                return Err(Error::BoundsWidth { index, width });
            }
        }
        Ok(Self { lower, upper })
    }

    /// The same interval `[lower, upper]` in every one of `dim` dimensions.
    pub fn uniform(dim: usize, lower: f64, upper: f64) -> Result<Self, Error> {
        Self::new(vec![lower; dim], vec![upper; dim])
    }

    /// Number of dimensions `D`.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// Lower bounds `LB`.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds `UB`.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Clips `x` into the box in place (NaN coordinates become the lower bound).
    pub fn clip(&self, x: &mut [f64]) {
        for ((v, &lo), &hi) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
            // `max`/`min` would pass a NaN through as the other operand; make it explicit.
            *v = if v.is_nan() { lo } else { v.clamp(lo, hi) };
        }
    }

    /// Whether every coordinate of `x` lies in the closed box.
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim()
            && x.iter()
                .zip(&self.lower)
                .zip(&self.upper)
                .all(|((v, lo), hi)| lo <= v && v <= hi)
    }
}

/// How a bulk evaluation is executed. Chosen explicitly by the caller; results do not depend
/// on it (every solver draws its random numbers serially and evaluates points independently).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Parallelism {
    /// One point after another on the calling thread.
    Sequential,
    /// Points spread over the current rayon thread pool (one task per point).
    Rayon,
}

/// A box-bounded minimisation problem, shaped for populations.
///
/// Implement [`Objective::bounds`] and [`Objective::cost`]; override [`Objective::cost_bulk`]
/// when many points can be evaluated faster together (e.g. a lane-batched simulation). The
/// solvers in this crate always hand over whole batches: all hawks of an iteration in one
/// call, all dive candidates `Y` in a second call and all `Z` candidates in a third.
///
/// ```
/// use tautline_hho::{Bounds, Objective};
/// struct Sphere(Bounds);
/// impl Objective for Sphere {
///     fn bounds(&self) -> &Bounds { &self.0 }
///     fn cost(&self, x: &[f64]) -> f64 { x.iter().map(|v| v * v).sum() }
/// }
/// let s = Sphere(Bounds::uniform(3, -1.0, 1.0).unwrap());
/// assert_eq!(s.dim(), 3);
/// assert_eq!(s.cost(&[1.0, 2.0, 0.0]), 5.0);
/// ```
pub trait Objective: Sync {
    /// The search box. Solvers only pass points inside it, except the HHO dive candidates when
    /// [`crate::hho::HhoOptions::clip_dives`] is switched off.
    fn bounds(&self) -> &Bounds;

    /// Number of decision variables `D`; must equal `bounds().dim()` (checked at solver init).
    fn dim(&self) -> usize {
        self.bounds().dim()
    }

    /// The cost of one point `x` (length `D`). Smaller is better; NaN/inf are ranked worst.
    fn cost(&self, x: &[f64]) -> f64;

    /// Costs of `out.len()` points stored row-major in `xs` (`xs.len() == out.len() * D`),
    /// written to `out` in the same order. The provided version calls [`Objective::cost`] per
    /// point, sequentially or with rayon's `par_chunks`. An override must write `out[k]` as the
    /// cost of row `k` and must not let the result depend on `par`.
    fn cost_bulk(&self, xs: &[f64], out: &mut [f64], par: Parallelism) {
        let d = self.dim().max(1);
        debug_assert_eq!(
            xs.len(),
            out.len() * d,
            "cost_bulk: xs.len() != out.len() * dim"
        );
        match par {
            Parallelism::Sequential => {
                for (x, o) in xs.chunks_exact(d).zip(out.iter_mut()) {
                    *o = self.cost(x);
                }
            }
            Parallelism::Rayon => {
                xs.par_chunks_exact(d)
                    .zip(out.par_iter_mut())
                    .with_min_len(1)
                    .for_each(|(x, o)| *o = self.cost(x));
            }
        }
    }

    /// Costs of the rows of `xs`, where the caller only needs the exact cost of a row that is
    /// at least as good as its `limits[k]` (`better_or_equal(cost, limits[k])`).
    ///
    /// The contract, for every `k`: if `better_or_equal(cost(x_k), limits[k])`, then
    /// `out[k] == cost(x_k)`; otherwise `out[k]` is some value that is also worse than the limit
    /// (`better(limits[k], out[k])`), for example a lower bound of the cost reached before the
    /// evaluation was cut short. Comparing `out[k]` with `limits[k]`, or with any cost at least
    /// as good as it, therefore gives the same answer as comparing the exact cost; this is how
    /// the solvers of this crate use it (a DE trial against its target, a particle against its
    /// personal best, an HHO dive against its hawk), so their runs are bit-identical to runs with
    /// exact costs. A non-finite limit asks for the exact cost.
    ///
    /// The provided version ignores the limits and calls [`Objective::cost_bulk`]. Override it
    /// when an evaluation can stop once its cost is known to be worse than the limit (the tuner
    /// stops a simulation once its fitness sum passes the limit). Wrap an objective in
    /// [`ExactCosts`] to get exact costs everywhere (then [`crate::IterState::costs`] are exact
    /// for every point, not only for those the solver needs).
    fn cost_bulk_below(&self, xs: &[f64], limits: &[f64], out: &mut [f64], par: Parallelism) {
        debug_assert_eq!(limits.len(), out.len(), "cost_bulk_below: limits.len()");
        let _ = limits;
        self.cost_bulk(xs, out, par)
    }
}

/// An objective whose [`Objective::cost_bulk_below`] ignores the limits: every cost a solver
/// sees is exact. Solver results are the same as with the inner objective (see the contract of
/// `cost_bulk_below`); only the costs of points worse than their limits differ.
#[derive(Debug, Clone, Copy)]
pub struct ExactCosts<O>(pub O);

impl<O: Objective> Objective for ExactCosts<O> {
    fn bounds(&self) -> &Bounds {
        self.0.bounds()
    }
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn cost(&self, x: &[f64]) -> f64 {
        self.0.cost(x)
    }
    fn cost_bulk(&self, xs: &[f64], out: &mut [f64], par: Parallelism) {
        self.0.cost_bulk(xs, out, par)
    }
    fn cost_bulk_below(&self, xs: &[f64], _limits: &[f64], out: &mut [f64], par: Parallelism) {
        self.0.cost_bulk(xs, out, par)
    }
}

impl<O: Objective + ?Sized> Objective for &O {
    fn bounds(&self) -> &Bounds {
        (**self).bounds()
    }
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn cost(&self, x: &[f64]) -> f64 {
        (**self).cost(x)
    }
    fn cost_bulk(&self, xs: &[f64], out: &mut [f64], par: Parallelism) {
        (**self).cost_bulk(xs, out, par)
    }
    fn cost_bulk_below(&self, xs: &[f64], limits: &[f64], out: &mut [f64], par: Parallelism) {
        (**self).cost_bulk_below(xs, limits, out, par)
    }
}

/// An [`Objective`] made from bounds and a closure.
///
/// ```
/// use tautline_hho::{Bounds, FnObjective, Objective};
/// let f = FnObjective::new(Bounds::uniform(2, -5.0, 5.0).unwrap(), |x: &[f64]| x[0].abs() + x[1].abs());
/// assert_eq!(f.cost(&[1.0, -2.0]), 3.0);
/// ```
pub struct FnObjective<F> {
    bounds: Bounds,
    f: F,
}

impl<F: Fn(&[f64]) -> f64 + Sync> FnObjective<F> {
    /// Wraps `f` as the cost on `bounds`.
    pub fn new(bounds: Bounds, f: F) -> Self {
        Self { bounds, f }
    }
}

impl<F: Fn(&[f64]) -> f64 + Sync> Objective for FnObjective<F> {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn cost(&self, x: &[f64]) -> f64 {
        (self.f)(x)
    }
}

/// Strict "a is better than b": `a` finite and (`b` non-finite or `a < b`).
///
/// NaN and `±inf` are ranked worst; two non-finite costs are equal (neither is better).
///
/// ```
/// use tautline_hho::better;
/// assert!(better(1.0, 2.0));
/// assert!(better(1e300, f64::NAN));
/// assert!(!better(f64::NAN, f64::INFINITY));
/// assert!(!better(f64::NEG_INFINITY, 0.0));
/// ```
#[inline]
pub fn better(a: f64, b: f64) -> bool {
    a.is_finite() && (!b.is_finite() || a < b)
}

/// "a is at least as good as b": [`better`] or equal finite values, or both non-finite.
#[inline]
pub fn better_or_equal(a: f64, b: f64) -> bool {
    !better(b, a)
}

/// Index of the best cost (lowest index among ties); `None` for an empty slice.
pub fn argmin(costs: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, &c) in costs.iter().enumerate() {
        match best {
            None => best = Some(i),
            Some(b) if better(c, costs[b]) => best = Some(i),
            _ => {}
        }
    }
    best
}

pub(crate) fn check_objective<O: Objective + ?Sized>(obj: &O) -> Result<usize, Error> {
    let dim = obj.dim();
    let bounds_dim = obj.bounds().dim();
    if dim != bounds_dim {
        return Err(Error::DimensionMismatch { dim, bounds_dim });
    }
    Ok(dim)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_errors_name_field_and_value() {
        let e = Bounds::new(vec![0.0, 2.0], vec![1.0, 1.0]).unwrap_err();
        assert_eq!(e.to_string(), "bounds: lower[1] = 2 must be < upper[1] = 1");
        let e = Bounds::new(vec![f64::NAN], vec![1.0]).unwrap_err();
        assert_eq!(e.to_string(), "bounds: lower[0] = NaN must be finite");
        let e = Bounds::new(vec![0.0], vec![f64::INFINITY]).unwrap_err();
        assert!(matches!(
            e,
            Error::NonFiniteBound {
                which: "upper",
                index: 0,
                ..
            }
        ));
        assert_eq!(Bounds::new(vec![], vec![]).unwrap_err(), Error::EmptyBounds);
        assert!(matches!(
            Bounds::new(vec![0.0], vec![1.0, 2.0]).unwrap_err(),
            Error::BoundsLength { lower: 1, upper: 2 }
        ));
        assert!(matches!(
            Bounds::new(vec![-f64::MAX], vec![f64::MAX]).unwrap_err(),
            Error::BoundsWidth { index: 0, .. }
        ));
    }

    #[test]
    fn clip_handles_nan_and_outside() {
        let b = Bounds::new(vec![-1.0, 0.0, 0.0], vec![1.0, 2.0, 2.0]).unwrap();
        let mut x = [5.0, f64::NAN, -3.0];
        b.clip(&mut x);
        assert_eq!(x, [1.0, 0.0, 0.0]);
        assert!(b.contains(&x));
    }

    #[test]
    fn ranking_is_total_with_nonfinite_worst() {
        let costs = [3.0, f64::NAN, 1.0, f64::NEG_INFINITY, 1.0, f64::INFINITY];
        assert_eq!(argmin(&costs), Some(2));
        assert_eq!(argmin(&[f64::NAN, f64::INFINITY]), Some(0));
        assert_eq!(argmin(&[]), None);
        assert!(better_or_equal(1.0, 1.0));
        assert!(better_or_equal(f64::NAN, f64::INFINITY));
        assert!(!better_or_equal(f64::NAN, 1.0));
    }

    #[test]
    fn bulk_sequential_equals_rayon() {
        let f = FnObjective::new(Bounds::uniform(3, -1.0, 1.0).unwrap(), |x: &[f64]| {
            x[0] * 3.0 + x[1].sin() - x[2]
        });
        let xs: Vec<f64> = (0..300).map(|k| (k as f64 * 0.37).sin()).collect();
        let mut a = vec![0.0; 100];
        let mut b = vec![0.0; 100];
        f.cost_bulk(&xs, &mut a, Parallelism::Sequential);
        f.cost_bulk(&xs, &mut b, Parallelism::Rayon);
        assert_eq!(a, b);
        assert_eq!(a[7], f.cost(&xs[21..24]));
    }
}
