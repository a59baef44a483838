//! Global-best particle swarm optimisation with inertia weight (Shi & Eberhart 1998) and the
//! Clerc-Kennedy constriction constants `w = 0.7298`, `c1 = c2 = 1.49618`.
//!
//! Per iteration, for each particle in index order and each dimension: `r1, r2 ~ U(0,1)`,
//! `v <- w v + c1 r1 (p - x) + c2 r2 (g - x)`, `v` clamped to `+-vmax_fraction (UB - LB)`,
//! `x <- x + v`; a coordinate leaving the box is clipped and its velocity set to zero. All
//! particles are evaluated in one bulk call (synchronous update), then personal bests `p`
//! (strict improvement) and the global best `g` are updated. Initial velocities are
//! `U(-1,1) vmax_fraction (UB - LB)`, drawn after all initial positions.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::solver::{Population, check_iterations, check_population, check_seed};
use crate::{Error, IterState, Objective, Parallelism, Solver, better};

/// Unvalidated PSO parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PsoParams {
    /// Particles (>= 2).
    pub population: usize,
    /// Iterations (>= 1).
    pub iterations: usize,
    /// Seed (required).
    pub seed: Option<u64>,
    /// Inertia weight `w` in `[0, 1)`; default 0.7298.
    pub inertia: f64,
    /// Cognitive coefficient `c1 >= 0`; default 1.49618.
    pub cognitive: f64,
    /// Social coefficient `c2 >= 0`; default 1.49618.
    pub social: f64,
    /// Velocity clamp as a fraction of the box width, in `(0, 1]`; default 0.2.
    pub vmax_fraction: f64,
}

/// Validated PSO parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidPsoParams(PsoParams, u64);

impl PsoParams {
    /// Defaults as documented on the fields, no seed.
    pub fn new(population: usize, iterations: usize) -> Self {
        Self {
            population,
            iterations,
            seed: None,
            inertia: 0.7298,
            cognitive: 1.49618,
            social: 1.49618,
            vmax_fraction: 0.2,
        }
    }
    /// Sets the seed.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = Some(seed);
        self
    }
    /// Validates.
    pub fn check(self) -> Result<ValidPsoParams, Error> {
        check_population(self.population, 2)?;
        check_iterations(self.iterations)?;
        let seed = check_seed(self.seed)?;
        let w = self.inertia;
        if !(0.0..1.0).contains(&w) {
            return Err(Error::Parameter {
                name: "inertia",
                value: w,
                expected: "in [0, 1)",
            });
        }
        for (name, v) in [("cognitive", self.cognitive), ("social", self.social)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Parameter {
                    name,
                    value: v,
                    expected: "finite and >= 0",
                });
            }
        }
        let f = self.vmax_fraction;
        if !(f > 0.0 && f <= 1.0) {
            return Err(Error::Parameter {
                name: "vmax_fraction",
                value: f,
                expected: "in (0, 1]",
            });
        }
        Ok(ValidPsoParams(self, seed))
    }
}

/// Particle swarm as a [`Solver`].
#[derive(Debug, Clone)]
pub struct Pso {
    p: PsoParams,
    seed: u64,
    rng: ChaCha8Rng,
    pop: Option<Population>,
    vel: Vec<f64>,
    pbest: Vec<f64>,
    pbest_cost: Vec<f64>,
}

impl Pso {
    /// A solver with validated parameters.
    pub fn new(params: ValidPsoParams) -> Self {
        let ValidPsoParams(p, seed) = params;
        Self {
            p,
            seed,
            rng: ChaCha8Rng::seed_from_u64(seed),
            pop: None,
            vel: Vec::new(),
            pbest: Vec::new(),
            pbest_cost: Vec::new(),
        }
    }
}

impl Solver for Pso {
    fn name(&self) -> String {
        "pso".to_string()
    }
    fn max_iters(&self) -> usize {
        self.p.iterations
    }
    fn init<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) -> Result<(), Error> {
        let pop = Population::start(obj, self.p.population, self.seed, &mut self.rng, par)?;
        let b = obj.bounds();
        let d = pop.dim;
        self.vel = (0..pop.n * d)
            .map(|k| {
                let j = k % d;
                let r: f64 = self.rng.random();
                (2.0 * r - 1.0) * self.p.vmax_fraction * (b.upper()[j] - b.lower()[j])
            })
            .collect();
        self.pbest = pop.x.clone();
        self.pbest_cost = pop.cost.clone();
        self.pop = Some(pop);
        Ok(())
    }
    fn next_iter<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) -> Result<(), Error> {
        let pop = self.pop.as_mut().ok_or(Error::NotInitialised)?;
        let (n, d) = (pop.n, pop.dim);
        let b = obj.bounds();
        let (w, c1, c2) = (self.p.inertia, self.p.cognitive, self.p.social);
        for i in 0..n {
            for j in 0..d {
                let k = i * d + j;
                let (lo, hi) = (b.lower()[j], b.upper()[j]);
                let vmax = self.p.vmax_fraction * (hi - lo);
                let r1: f64 = self.rng.random();
                let r2: f64 = self.rng.random();
                let x = pop.x[k];
                let v =
                    w * self.vel[k] + c1 * r1 * (self.pbest[k] - x) + c2 * r2 * (pop.best_x[j] - x);
                let v = v.clamp(-vmax, vmax);
                let nx = x + v;
                if nx < lo || nx > hi {
                    pop.x[k] = nx.clamp(lo, hi);
                    self.vel[k] = 0.0;
                } else {
                    pop.x[k] = nx;
                    self.vel[k] = v;
                }
            }
        }
        // A particle's cost only matters when it beats its personal best (which is at least as
        // bad as the global best).
        pop.evaluate_all_below(obj, &self.pbest_cost, par);
        for i in 0..n {
            if better(pop.cost[i], self.pbest_cost[i]) {
                self.pbest_cost[i] = pop.cost[i];
                self.pbest[i * d..(i + 1) * d].copy_from_slice(&pop.x[i * d..(i + 1) * d]);
            }
        }
        pop.iter += 1;
        Ok(())
    }
    fn state(&self) -> Option<IterState<'_>> {
        self.pop.as_ref().map(Population::state)
    }
}
