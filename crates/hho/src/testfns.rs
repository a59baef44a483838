//! Classical benchmark functions (as in Table 1 of Heidari et al. 2019), their shifted
//! variants, and an evaluation-counting wrapper.
//!
//! | function   | HHO paper | bounds           | minimiser (unshifted) |
//! |------------|-----------|------------------|-----------------------|
//! | sphere     | F1        | `[-100, 100]^D`  | `0`                   |
//! | rosenbrock | F5        | `[-30, 30]^D`    | `1`                   |
//! | rastrigin  | F9        | `[-5.12, 5.12]^D`| `0`                   |
//! | ackley     | F10       | `[-32, 32]^D`    | `0`                   |
//!
//! The minimum is 0 in every case. A shifted function evaluates `f(x - o)`: its minimiser is
//! moved by `o`, drawn per dimension as `U(-0.8, 0.8)` times the half-width of the box from a
//! seeded stream (so the minimiser stays inside the box), which removes the advantage that
//! origin-biased operators get (Kudela 2022).

use std::f64::consts::{E, PI};
use std::sync::atomic::{AtomicU64, Ordering};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::{Bounds, Error, Objective, Parallelism};

/// `sum x_j^2` on a custom box (convenient for examples and overhead benchmarks).
#[derive(Debug, Clone)]
pub struct Sphere {
    bounds: Bounds,
}

impl Sphere {
    /// Sphere in `dim` dimensions on `[lower, upper]^dim`.
    pub fn new(dim: usize, lower: f64, upper: f64) -> Result<Self, Error> {
        Ok(Self {
            bounds: Bounds::uniform(dim, lower, upper)?,
        })
    }
}

impl Objective for Sphere {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn cost(&self, x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }
}

/// Which classical test function (the cost landscape a solver is benchmarked on).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Landscape {
    /// F1, `sum x^2`.
    Sphere,
    /// F5, `sum 100 (x_{j+1} - x_j^2)^2 + (x_j - 1)^2`.
    Rosenbrock,
    /// F9, `sum x^2 - 10 cos(2 pi x) + 10`.
    Rastrigin,
    /// F10, `-20 exp(-0.2 sqrt(mean x^2)) - exp(mean cos 2 pi x) + 20 + e`.
    Ackley,
}

impl Landscape {
    /// All four, in table order.
    pub const ALL: [Landscape; 4] = [
        Landscape::Sphere,
        Landscape::Rosenbrock,
        Landscape::Rastrigin,
        Landscape::Ackley,
    ];

    /// Symmetric bound `b` of the box `[-b, b]^D` used in the HHO paper.
    pub fn half_width(self) -> f64 {
        match self {
            Landscape::Sphere => 100.0,
            Landscape::Rosenbrock => 30.0,
            Landscape::Rastrigin => 5.12,
            Landscape::Ackley => 32.0,
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Landscape::Sphere => "sphere",
            Landscape::Rosenbrock => "rosenbrock",
            Landscape::Rastrigin => "rastrigin",
            Landscape::Ackley => "ackley",
        }
    }

    /// The unshifted function value.
    pub fn eval(self, x: &[f64]) -> f64 {
        match self {
            Landscape::Sphere => x.iter().map(|v| v * v).sum(),
            Landscape::Rosenbrock => x
                .windows(2)
                .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (w[0] - 1.0).powi(2))
                .sum(),
            Landscape::Rastrigin => x
                .iter()
                .map(|v| v * v - 10.0 * (2.0 * PI * v).cos() + 10.0)
                .sum(),
            Landscape::Ackley => {
                let n = x.len() as f64;
                let s2 = x.iter().map(|v| v * v).sum::<f64>() / n;
                let sc = x.iter().map(|v| (2.0 * PI * v).cos()).sum::<f64>() / n;
                -20.0 * (-0.2 * s2.sqrt()).exp() - sc.exp() + 20.0 + E
            }
        }
    }

    /// The unshifted minimiser coordinate (0, or 1 for Rosenbrock).
    pub fn minimiser_coord(self) -> f64 {
        if self == Landscape::Rosenbrock {
            1.0
        } else {
            0.0
        }
    }
}

/// A classical function on its paper box, optionally shifted.
#[derive(Debug, Clone)]
pub struct TestFunction {
    kind: Landscape,
    bounds: Bounds,
    shift: Option<Vec<f64>>,
}

impl TestFunction {
    /// The unshifted function in `dim` dimensions on its paper box.
    pub fn new(kind: Landscape, dim: usize) -> Result<Self, Error> {
        let b = kind.half_width();
        Ok(Self {
            kind,
            bounds: Bounds::uniform(dim, -b, b)?,
            shift: None,
        })
    }

    /// The function shifted by `o_j = U(-0.8, 0.8) * half_width`, `o` drawn from `seed`.
    pub fn shifted(kind: Landscape, dim: usize, seed: u64) -> Result<Self, Error> {
        let mut f = Self::new(kind, dim)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let hw = kind.half_width();
        // Keep the minimiser inside the box also for Rosenbrock (minimiser 1 + o).
        let room = hw - kind.minimiser_coord().abs();
        f.shift = Some(
            (0..dim)
                .map(|_| (rng.random::<f64>() * 1.6 - 0.8) * room)
                .collect(),
        );
        Ok(f)
    }

    /// Which function.
    pub fn kind(&self) -> Landscape {
        self.kind
    }

    /// Whether the minimiser is shifted.
    pub fn is_shifted(&self) -> bool {
        self.shift.is_some()
    }

    /// The minimiser `x*` (cost 0).
    pub fn minimiser(&self) -> Vec<f64> {
        let c = self.kind.minimiser_coord();
        match &self.shift {
            None => vec![c; self.bounds.dim()],
            Some(o) => o.iter().map(|v| v + c).collect(),
        }
    }
}

impl Objective for TestFunction {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn cost(&self, x: &[f64]) -> f64 {
        match &self.shift {
            None => self.kind.eval(x),
            Some(o) => {
                let y: Vec<f64> = x.iter().zip(o).map(|(a, b)| a - b).collect();
                self.kind.eval(&y)
            }
        }
    }
}

/// Wraps an objective and counts every point evaluated (thread-safe), independently of the
/// solvers' own counters.
#[derive(Debug)]
pub struct Counting<O> {
    inner: O,
    count: AtomicU64,
    bulk_calls: AtomicU64,
}

impl<O: Objective> Counting<O> {
    /// Wraps `inner` with zeroed counters.
    pub fn new(inner: O) -> Self {
        Self {
            inner,
            count: AtomicU64::new(0),
            bulk_calls: AtomicU64::new(0),
        }
    }
    /// Points evaluated so far.
    pub fn count(&self) -> u64 {
        self.count.load(Ordering::SeqCst)
    }
    /// `cost_bulk` calls so far.
    pub fn bulk_calls(&self) -> u64 {
        self.bulk_calls.load(Ordering::SeqCst)
    }
}

impl<O: Objective> Objective for Counting<O> {
    fn bounds(&self) -> &Bounds {
        self.inner.bounds()
    }
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn cost(&self, x: &[f64]) -> f64 {
        self.count.fetch_add(1, Ordering::Relaxed);
        self.inner.cost(x)
    }
    fn cost_bulk(&self, xs: &[f64], out: &mut [f64], par: Parallelism) {
        self.bulk_calls.fetch_add(1, Ordering::Relaxed);
        self.count.fetch_add(out.len() as u64, Ordering::Relaxed);
        self.inner.cost_bulk(xs, out, par)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minima_are_zero_at_minimisers() {
        for kind in Landscape::ALL {
            for f in [
                TestFunction::new(kind, 7).unwrap(),
                TestFunction::shifted(kind, 7, 3).unwrap(),
            ] {
                let x = f.minimiser();
                assert!(f.bounds().contains(&x), "{kind:?}");
                assert!(f.cost(&x).abs() < 1e-12, "{kind:?} {}", f.cost(&x));
                let mut y = x.clone();
                y[2] += 0.1;
                assert!(f.cost(&y) > 1e-4, "{kind:?}");
            }
        }
    }

    #[test]
    fn known_values() {
        assert_eq!(Landscape::Sphere.eval(&[1.0, 2.0]), 5.0);
        assert_eq!(Landscape::Rosenbrock.eval(&[0.0, 0.0]), 1.0);
        assert!((Landscape::Rastrigin.eval(&[0.5]) - 20.25).abs() < 1e-12);
        // Ackley at x = (1,1): -20 e^{-0.2} - e + 20 + e = 20 (1 - e^{-0.2}).
        assert!(
            (Landscape::Ackley.eval(&[1.0, 1.0]) - 20.0 * (1.0 - (-0.2f64).exp())).abs() < 1e-12
        );
    }

    #[test]
    fn counting_counts_bulk_and_single() {
        let c = Counting::new(Sphere::new(2, -1.0, 1.0).unwrap());
        let mut out = [0.0; 3];
        c.cost_bulk(&[0.0; 6], &mut out, Parallelism::Rayon);
        assert_eq!((c.count(), c.bulk_calls()), (3, 1));
    }
}
