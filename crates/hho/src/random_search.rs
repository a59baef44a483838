//! Uniform random search: each iteration samples `population` fresh points in the box. The
//! floor any optimiser must beat. The state's population is the latest batch.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::solver::{Population, check_iterations, check_population, check_seed, sample_uniform};
use crate::{Error, IterState, Objective, Parallelism, Solver};

/// Unvalidated random-search parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RandomSearchParams {
    /// Points per iteration (>= 1).
    pub population: usize,
    /// Iterations (>= 1).
    pub iterations: usize,
    /// Seed (required).
    pub seed: Option<u64>,
}

/// Validated random-search parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidRandomSearchParams(RandomSearchParams, u64);

impl RandomSearchParams {
    /// `population` points per iteration, no seed yet.
    pub fn new(population: usize, iterations: usize) -> Self {
        Self {
            population,
            iterations,
            seed: None,
        }
    }
    /// Sets the seed.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = Some(seed);
        self
    }
    /// Validates.
    pub fn check(self) -> Result<ValidRandomSearchParams, Error> {
        check_population(self.population, 1)?;
        check_iterations(self.iterations)?;
        let seed = check_seed(self.seed)?;
        Ok(ValidRandomSearchParams(self, seed))
    }
}

/// Random search as a [`Solver`].
#[derive(Debug, Clone)]
pub struct RandomSearch {
    p: RandomSearchParams,
    seed: u64,
    rng: ChaCha8Rng,
    pop: Option<Population>,
}

impl RandomSearch {
    /// A solver with validated parameters.
    pub fn new(params: ValidRandomSearchParams) -> Self {
        let ValidRandomSearchParams(p, seed) = params;
        Self {
            p,
            seed,
            rng: ChaCha8Rng::seed_from_u64(seed),
            pop: None,
        }
    }
}

impl Solver for RandomSearch {
    fn name(&self) -> String {
        "random".to_string()
    }
    fn max_iters(&self) -> usize {
        self.p.iterations
    }
    fn init<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) -> Result<(), Error> {
        self.pop = Some(Population::start(
            obj,
            self.p.population,
            self.seed,
            &mut self.rng,
            par,
        )?);
        Ok(())
    }
    fn next_iter<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) -> Result<(), Error> {
        let pop = self.pop.as_mut().ok_or(Error::NotInitialised)?;
        let d = pop.dim;
        for row in pop.x.chunks_exact_mut(d) {
            sample_uniform(obj.bounds(), &mut self.rng, row);
        }
        // Only a point that could become the best needs its exact cost.
        let limit = if pop.has_best {
            pop.best_cost
        } else {
            f64::INFINITY
        };
        let limits = vec![limit; pop.n];
        pop.evaluate_all_below(obj, &limits, par);
        pop.iter += 1;
        Ok(())
    }
    fn state(&self) -> Option<IterState<'_>> {
        self.pop.as_ref().map(Population::state)
    }
}
