//! The solver state machine: `init` once, then `next_iter` until the executor stops it.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{Bounds, Error, Objective, Parallelism, argmin, better};

/// A read-only view of a solver after `init` (iteration 0) or after a `next_iter`.
#[derive(Debug, Clone, Copy)]
pub struct IterState<'a> {
    /// Completed iterations: 0 right after `init`, `t` after the `t`-th `next_iter`.
    pub iter: usize,
    /// Objective evaluations so far (every point passed to `cost`/`cost_bulk`).
    pub evals: u64,
    /// Best cost found so far (only in-box points count).
    pub best_cost: f64,
    /// Position of `best_cost` (the HHO "rabbit").
    pub best_position: &'a [f64],
    /// The current population, row-major `n x dim`.
    pub positions: &'a [f64],
    /// Costs of `positions`, same order, as the solver asked for them: where it passed a limit
    /// ([`crate::Objective::cost_bulk_below`]), a point worse than its limit may carry any value
    /// worse than the limit instead of its cost (wrap the objective in [`crate::ExactCosts`] for
    /// exact costs everywhere).
    pub costs: &'a [f64],
    /// Number of decision variables.
    pub dim: usize,
}

impl IterState<'_> {
    /// Population size `n`.
    pub fn population(&self) -> usize {
        self.costs.len()
    }
}

/// A population-based optimiser driven by [`crate::Executor`].
///
/// The contract: `init` validates the objective, creates and evaluates the initial population;
/// each `next_iter` performs one iteration of the algorithm; all random draws are made on the
/// calling thread from one seeded stream in a fixed order, so results do not depend on
/// [`Parallelism`] or on the number of rayon threads.
pub trait Solver {
    /// Short name used in reports, e.g. `"hho"`.
    fn name(&self) -> String;
    /// Length of the solver's own schedule (HHO's `T`); the executor never runs more.
    fn max_iters(&self) -> usize;
    /// Creates and evaluates the initial population.
    fn init<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) -> Result<(), Error>;
    /// Performs one iteration. Errors with [`Error::NotInitialised`] before `init`.
    fn next_iter<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) -> Result<(), Error>;
    /// The current state; `None` before `init`.
    fn state(&self) -> Option<IterState<'_>>;
}

/// Shared population bookkeeping for the solvers in this crate.
#[derive(Debug, Clone)]
pub(crate) struct Population {
    pub dim: usize,
    pub n: usize,
    pub x: Vec<f64>,
    pub cost: Vec<f64>,
    pub best_x: Vec<f64>,
    pub best_cost: f64,
    pub has_best: bool,
    pub evals: u64,
    pub iter: usize,
}

impl Population {
    /// A run's first population: the objective checked, `rng` restarted from `seed`, then
    /// [`Population::init_uniform`].
    pub(crate) fn start<O: Objective + ?Sized>(
        obj: &O,
        n: usize,
        seed: u64,
        rng: &mut ChaCha8Rng,
        par: Parallelism,
    ) -> Result<Self, Error> {
        crate::check_objective(obj)?;
        *rng = ChaCha8Rng::seed_from_u64(seed);
        Ok(Self::init_uniform(obj, n, rng, par))
    }

    /// Uniform initialisation `X = LB + U(0,1) (UB - LB)`, drawn row by row, dimension by
    /// dimension (Heidari et al. 2019, Algorithm 1 line 2), then one bulk evaluation.
    pub fn init_uniform<O: Objective + ?Sized>(
        obj: &O,
        n: usize,
        rng: &mut ChaCha8Rng,
        par: Parallelism,
    ) -> Self {
        let b = obj.bounds();
        let dim = b.dim();
        let mut x = vec![0.0; n * dim];
        for row in x.chunks_exact_mut(dim) {
            sample_uniform(b, rng, row);
        }
        let mut p = Self {
            dim,
            n,
            x,
            cost: vec![f64::NAN; n],
            best_x: vec![f64::NAN; dim],
            best_cost: f64::NAN,
            has_best: false,
            evals: 0,
            iter: 0,
        };
        p.evaluate_all(obj, par);
        p
    }

    /// Evaluates every row of `x` in one bulk call and updates the best.
    pub fn evaluate_all<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) {
        obj.cost_bulk(&self.x, &mut self.cost, par);
        self.evals += self.n as u64;
        self.update_best();
    }

    /// [`Population::evaluate_all`] with cost limits (see [`Objective::cost_bulk_below`]).
    pub fn evaluate_all_below<O: Objective + ?Sized>(
        &mut self,
        obj: &O,
        limits: &[f64],
        par: Parallelism,
    ) {
        obj.cost_bulk_below(&self.x, limits, &mut self.cost, par);
        self.evals += self.n as u64;
        self.update_best();
    }

    /// Updates the best from `cost` (lowest index wins ties; a new best must be strictly better).
    pub fn update_best(&mut self) {
        if let Some(i) = argmin(&self.cost)
            && (!self.has_best || better(self.cost[i], self.best_cost))
        {
            self.has_best = true;
            self.best_cost = self.cost[i];
            let d = self.dim;
            self.best_x.copy_from_slice(&self.x[i * d..(i + 1) * d]);
        }
    }

    pub fn state(&self) -> IterState<'_> {
        IterState {
            iter: self.iter,
            evals: self.evals,
            best_cost: self.best_cost,
            best_position: &self.best_x,
            positions: &self.x,
            costs: &self.cost,
            dim: self.dim,
        }
    }
}

/// `row = LB + U(0,1) (UB - LB)`, one draw per dimension in order.
pub(crate) fn sample_uniform(b: &Bounds, rng: &mut ChaCha8Rng, row: &mut [f64]) {
    for ((v, &lo), &hi) in row.iter_mut().zip(b.lower()).zip(b.upper()) {
        let r: f64 = rng.random();
        *v = lo + r * (hi - lo);
    }
    // Guard against rounding up to just past UB.
    b.clip(row);
}

pub(crate) fn check_population(value: usize, min: usize) -> Result<(), Error> {
    if value < min {
        Err(Error::Population { value, min })
    } else {
        Ok(())
    }
}

pub(crate) fn check_iterations(value: usize) -> Result<(), Error> {
    if value < 1 {
        Err(Error::Iterations(value))
    } else {
        Ok(())
    }
}

pub(crate) fn check_seed(seed: Option<u64>) -> Result<u64, Error> {
    seed.ok_or(Error::MissingSeed)
}
