//! Differential evolution (Storn & Price 1997): DE/rand/1/bin and DE/best/1/bin.
//!
//! Per generation, for each target `x_i` in index order: distinct random indices `r1, r2, r3`
//! (all `!= i`, drawn by rejection), mutant `v = b + F (x_r1 - x_r2)` with `b = x_r3`
//! (rand/1) or `b = x_best` (best/1), binomial crossover with rate `CR` and one forced
//! coordinate `j_rand`, the trial clipped to the box. All trials of a generation are evaluated
//! in one bulk call; a trial replaces its target when it is at least as good (`<=`, NaN/inf
//! worst). Random draws: per target `r1, r2, (r3)`, `j_rand`, then `D` crossover uniforms.
//!
//! Defaults: rand/1/bin, `F = 0.5`, `CR = 0.9` (Storn & Price's usual choice). DE is
//! translation-invariant, which makes it the control for HHO's origin bias.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::solver::{Population, check_iterations, check_population, check_seed};
use crate::{Error, IterState, Objective, Parallelism, Solver, better_or_equal};

/// Mutation base vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum DeStrategy {
    /// DE/rand/1/bin: base is a random member (population >= 4). **Default.**
    Rand1Bin,
    /// DE/best/1/bin: base is the current best (population >= 3).
    Best1Bin,
}

/// Unvalidated DE parameters (builder).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeParams {
    /// Population size.
    pub population: usize,
    /// Generations.
    pub iterations: usize,
    /// Seed (required).
    pub seed: Option<u64>,
    /// Mutation strategy.
    pub strategy: DeStrategy,
    /// Differential weight `F` in `(0, 2]`; default 0.5.
    pub differential_weight: f64,
    /// Crossover rate `CR` in `[0, 1]`; default 0.9.
    pub crossover: f64,
}

/// Validated DE parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidDeParams(DeParams, u64);

impl DeParams {
    /// Defaults: rand/1/bin, F = 0.5, CR = 0.9, no seed.
    pub fn new(population: usize, iterations: usize) -> Self {
        Self {
            population,
            iterations,
            seed: None,
            strategy: DeStrategy::Rand1Bin,
            differential_weight: 0.5,
            crossover: 0.9,
        }
    }
    /// Sets the seed.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = Some(seed);
        self
    }
    /// Sets the strategy.
    pub fn strategy(mut self, s: DeStrategy) -> Self {
        self.strategy = s;
        self
    }
    /// Sets `F`.
    pub fn differential_weight(mut self, f: f64) -> Self {
        self.differential_weight = f;
        self
    }
    /// Sets `CR`.
    pub fn crossover(mut self, cr: f64) -> Self {
        self.crossover = cr;
        self
    }
    /// Validates.
    ///
    /// ```
    /// use tautline_hho::de::DeParams;
    /// let e = DeParams::new(3, 10).seed(0).check().unwrap_err();
    /// assert_eq!(e.to_string(), "population = 3 must be >= 4");
    /// ```
    pub fn check(self) -> Result<ValidDeParams, Error> {
        let min = match self.strategy {
            DeStrategy::Rand1Bin => 4,
            DeStrategy::Best1Bin => 3,
        };
        check_population(self.population, min)?;
        check_iterations(self.iterations)?;
        let seed = check_seed(self.seed)?;
        let f = self.differential_weight;
        if !(f.is_finite() && f > 0.0 && f <= 2.0) {
            return Err(Error::Parameter {
                name: "differential_weight",
                value: f,
                expected: "in (0, 2]",
            });
        }
        let cr = self.crossover;
        if !(0.0..=1.0).contains(&cr) {
            return Err(Error::Parameter {
                name: "crossover",
                value: cr,
                expected: "in [0, 1]",
            });
        }
        Ok(ValidDeParams(self, seed))
    }
}

/// Differential evolution as a [`Solver`].
#[derive(Debug, Clone)]
pub struct De {
    p: DeParams,
    seed: u64,
    rng: ChaCha8Rng,
    pop: Option<Population>,
    trials: Vec<f64>,
    trial_cost: Vec<f64>,
}

impl De {
    /// A solver with validated parameters.
    pub fn new(params: ValidDeParams) -> Self {
        let ValidDeParams(p, seed) = params;
        Self {
            p,
            seed,
            rng: ChaCha8Rng::seed_from_u64(seed),
            pop: None,
            trials: Vec::new(),
            trial_cost: Vec::new(),
        }
    }
}

fn distinct(rng: &mut ChaCha8Rng, n: usize, avoid: &[usize]) -> usize {
    loop {
        let k = rng.random_range(0..n);
        if !avoid.contains(&k) {
            return k;
        }
    }
}

impl Solver for De {
    fn name(&self) -> String {
        match self.p.strategy {
            DeStrategy::Rand1Bin => "de-rand1bin".to_string(),
            DeStrategy::Best1Bin => "de-best1bin".to_string(),
        }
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
        let (n, d) = (pop.n, pop.dim);
        let b = obj.bounds();
        let (f, cr) = (self.p.differential_weight, self.p.crossover);
        self.trials.clear();
        self.trials.resize(n * d, 0.0);
        for i in 0..n {
            let r1 = distinct(&mut self.rng, n, &[i]);
            let r2 = distinct(&mut self.rng, n, &[i, r1]);
            let base: &[f64] = match self.p.strategy {
                DeStrategy::Rand1Bin => {
                    let r3 = distinct(&mut self.rng, n, &[i, r1, r2]);
                    &pop.x[r3 * d..(r3 + 1) * d]
                }
                DeStrategy::Best1Bin => &pop.best_x,
            };
            let jrand = self.rng.random_range(0..d);
            let t = &mut self.trials[i * d..(i + 1) * d];
            for j in 0..d {
                let c: f64 = self.rng.random();
                t[j] = if c < cr || j == jrand {
                    base[j] + f * (pop.x[r1 * d + j] - pop.x[r2 * d + j])
                } else {
                    pop.x[i * d + j]
                };
            }
            b.clip(t);
        }
        self.trial_cost.clear();
        self.trial_cost.resize(n, f64::NAN);
        // A trial only needs to know whether it is at least as good as its target.
        obj.cost_bulk_below(&self.trials, &pop.cost, &mut self.trial_cost, par);
        pop.evals += n as u64;
        for i in 0..n {
            if better_or_equal(self.trial_cost[i], pop.cost[i]) {
                pop.cost[i] = self.trial_cost[i];
                pop.x[i * d..(i + 1) * d].copy_from_slice(&self.trials[i * d..(i + 1) * d]);
            }
        }
        pop.update_best();
        pop.iter += 1;
        Ok(())
    }

    fn state(&self) -> Option<IterState<'_>> {
        self.pop.as_ref().map(Population::state)
    }
}
