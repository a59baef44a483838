//! Harris Hawks Optimization (Heidari, Mirjalili, Faris, Aljarah, Mafarja, Chen, "Harris hawks
//! optimization: Algorithm and applications", FGCS 97 (2019) 849-872), equations (1)-(13).
//!
//! # The algorithm (one iteration `t = 0..T-1`)
//!
//! `N` hawks `X_i` in the box `[LB, UB]^D`; the rabbit `X_r` is the best hawk evaluated so far.
//! `init` draws `X_i = LB + U(0,1)^D (UB - LB)` and evaluates them. Each `next_iter`:
//!
//! 1. `E1 = 2 (1 - t/T)`, and per hawk `E0 = 2 r - 1`, escaping energy `E = E1 E0`, Eq. (3).
//! 2. `|E| >= 1`, exploration, Eq. (1), `q ~ U(0,1)`, `r1..r4` scalar `U(0,1)`:
//!    - random-hawk rule `X_i <- X_rand - r1 |X_rand - 2 r2 X_i|` ([`rules::explore_random_hawk`]);
//!    - mean rule `X_i <- (X_r - X_m) - r3 (LB + r4 (UB - LB))` with the per-dimension mean
//!      `X_m` of Eq. (2) ([`rules::explore_mean`]).
//!
//!    Which half of `q` picks which rule is [`ExplorationBranch`].
//! 3. `|E| < 1`, exploitation, `r ~ U(0,1)`, jump strength `J = 2 (1 - r5)`:
//!    - `r >= 0.5, |E| >= 0.5` soft besiege, Eqs. (4)-(5) ([`rules::soft_besiege`]);
//!    - `r >= 0.5, |E| < 0.5` hard besiege, Eq. (6) ([`rules::hard_besiege`]);
//!    - `r < 0.5, |E| >= 0.5` soft besiege with progressive rapid dives: `Y` of Eq. (7),
//!      `Z = Y + S * LF(D)` of Eq. (8), greedy choice of Eq. (10);
//!    - `r < 0.5, |E| < 0.5` hard besiege with progressive rapid dives: `Y` of Eq. (12) (built
//!      on `X_m`), `Z` of Eq. (13), greedy choice of Eq. (11).
//!
//!    The greedy choice takes `Y` if `F(Y) < F(X_i)`, else `Z` if `F(Z) < F(X_i)`, else keeps
//!    `X_i`. `F(X_i)` is the cached cost of the hawk (never re-evaluated); `Z` is formed and
//!    evaluated only for hawks whose `Y` failed.
//! 4. Levy flight, Eq. (9), beta = 1.5 (Mantegna): `LF = scale * u sigma / |v|^(1/beta)`,
//!    `u, v ~ N(0,1)`, `sigma = 0.696575...` ([`levy_sigma`]); `scale` is [`LevyScale`].
//! 5. All hawks are clipped to the box and evaluated in one bulk call; the rabbit is updated
//!    (strictly better only; the lowest index wins ties; NaN/inf are worst).
//!
//! # Batching, parallelism and determinism
//!
//! In the default [`UpdateMode::Snapshot`] every hawk moves from the same snapshot of the
//! population (same `X_m`, `X_rand` drawn from the snapshot). The evaluations of an iteration
//! are three bulk calls: all `Y` candidates, then all `Z` candidates (of hawks whose `Y`
//! failed), then all moved hawks. All random numbers are drawn serially on the calling thread
//! from one `ChaCha8Rng` seeded with `seed`, in this fixed order: for each hawk in index order
//! `E0`, then `q`, (`index`, `r1`, `r2`) or (`r3`, `r4`) for exploration, or `r`, (`r5`) for
//! exploitation; then, for each dive hawk whose `Y` failed, in index order, `S` (D uniforms),
//! `u` (D normals), `v` (D normals). Evaluations are independent, so the result is bit-identical
//! for any [`Parallelism`] and any rayon thread count.
//!
//! [`UpdateMode::InPlace`] reproduces the authors' MATLAB loop: hawk `i` sees the hawks
//! `0..i` already moved (their unclipped new positions, in `X_m` and as `X_rand`) and its dive
//! candidates are evaluated one at a time before hawk `i + 1` moves; the draws for `Z` follow
//! hawk `i`'s `Y` evaluation immediately. Only the final evaluation of all hawks is batched.
//!
//! # Evaluations
//!
//! `init`: `N`. Each iteration: one per `Y` and per `Z`, plus one per hawk, except that with
//! [`HhoOptions::reuse_dive_costs`] a dive hawk whose final position was already evaluated
//! (accepted clipped `Y`/`Z`, or unchanged) keeps its known cost; see [`HhoStats`]. Under
//! [`Schedule::AuthorsCode`] (the authors' `HHO.m`, which evaluates at the top of each of its `T`
//! iterations) the `T`-th move's hawks are not evaluated: `N T` hawk evaluations in all instead
//! of `N (T + 1)`, plus the dives.
//!
//! ```
//! use tautline_hho::{Executor, Parallelism, testfns::Sphere};
//! use tautline_hho::hho::{Hho, HhoParams, LevyScale};
//! let f = Sphere::new(4, -5.0, 5.0).unwrap();
//! let params = HhoParams::new(30, 100).seed(42).levy_scale(LevyScale::AuthorsCode).check().unwrap();
//! let out = Executor::new(&f, Hho::new(params)).parallelism(Parallelism::Rayon).run().unwrap();
//! assert!(out.report.best_cost < 1e-10);
//! let s = out.solver.stats();
//! assert_eq!(out.report.evals, s.evals_expected(30));
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::Serialize;

use crate::solver::{Population, check_iterations, check_population, check_seed};
use crate::{Error, IterState, Objective, Parallelism, Solver, better};

/// Levy exponent beta of Eq. (9), fixed at 1.5 as in the paper and the authors' code.
pub const LEVY_BETA: f64 = 1.5;

/// Mantegna's `sigma = (Gamma(1+b) sin(pi b/2) / (Gamma((1+b)/2) b 2^((b-1)/2)))^(1/b)`,
/// Eq. (9). For `b = 1.5` it is `0.696575...`.
pub fn levy_sigma(beta: f64) -> f64 {
    let num = libm::tgamma(1.0 + beta) * (std::f64::consts::PI * beta / 2.0).sin();
    let den = libm::tgamma((1.0 + beta) / 2.0) * beta * 2f64.powf((beta - 1.0) / 2.0);
    (num / den).powf(1.0 / beta)
}

/// The factor in front of the Levy step of Eq. (9).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum LevyScale {
    /// `0.01`, as printed in Eq. (9) of the paper. **Default.**
    Paper,
    /// `1`: the authors' `Levy` function returns `u sigma / |v|^(1/beta)` without the 0.01.
    AuthorsCode,
    /// Any other positive finite factor.
    Custom(f64),
}

impl LevyScale {
    /// The numeric factor.
    pub fn factor(self) -> f64 {
        match self {
            Self::Paper => 0.01,
            Self::AuthorsCode => 1.0,
            Self::Custom(s) => s,
        }
    }
}

/// The random vector `S` of Eqs. (8) and (13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum DiveStep {
    /// `S ~ U(0,1)^D` (the paper's "random vector of size 1 x D", the authors' `rand(1,dim)`).
    /// **Default.**
    Uniform,
    /// `S ~ U(0,1)^D * (UB - LB)`, scaled by the box width (as mealpy does). Not in the paper.
    UniformTimesWidth,
}

/// How the hawks of one iteration see each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum UpdateMode {
    /// Every hawk moves from the same snapshot; evaluations batched and parallel. **Default.**
    Snapshot,
    /// The authors' MATLAB loop: hawks updated in index order, later hawks see earlier moves;
    /// dive candidates evaluated one at a time (sequential semantics, no parallel dives).
    InPlace,
}

/// Which half of `q ~ U(0,1)` selects the random-hawk rule of Eq. (1). Equiprobable either way;
/// the choice only changes which random stream maps to which rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ExplorationBranch {
    /// `q >= 0.5` -> random-hawk rule, as printed in Eq. (1). **Default.**
    Paper,
    /// `q < 0.5` -> random-hawk rule, as in the authors' `HHO.m`.
    AuthorsCode,
}

/// When the hawks are evaluated, and so how many evaluations `T` iterations cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Schedule {
    /// `init` evaluates the initial hawks, every iteration moves them and evaluates the moved
    /// hawks: `N (T + 1)` hawk evaluations, and the best can come from the `T`-th move.
    /// **Default.**
    EvaluateEachMove,
    /// The authors' `HHO.m`: each of the `T` iterations evaluates the hawks at its top (clip,
    /// evaluate, update the rabbit) and then moves them, so the `T`-th move is never evaluated:
    /// `N T` hawk evaluations. Here `init` is the top of the first iteration and iteration `k`
    /// moves the hawks and, for `k < T`, evaluates them (the top of iteration `k + 1`); the last
    /// iteration moves them (its dives still evaluate `Y` and `Z`, as in the authors' code, but
    /// the rabbit changes only at the top evaluations) and keeps the last evaluated population
    /// as the solver's state. The rabbit is the best of the `N T` top evaluations. The case
    /// counts ([`HhoStats`]) and [`Hho::last_cases`] include the `T`-th move.
    AuthorsCode,
}

/// Every point where the paper, the authors' code and this crate may differ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HhoOptions {
    /// Factor of the Levy step, Eq. (9). Default [`LevyScale::Paper`] (0.01).
    pub levy_scale: LevyScale,
    /// Distribution of `S`, Eqs. (8), (13). Default [`DiveStep::Uniform`].
    pub dive_step: DiveStep,
    /// Clip `Y` and `Z` into the box before evaluating them. Default `true` (the authors' code
    /// evaluates them unclipped; for controller gains a point outside the box is not a valid
    /// parameter set). With `false` the objective must accept points outside its bounds.
    pub clip_dives: bool,
    /// Snapshot (default) or in-place updates.
    pub update: UpdateMode,
    /// Branch assignment of Eq. (1). Default [`ExplorationBranch::Paper`].
    pub exploration_branch: ExplorationBranch,
    /// Do not re-evaluate a dive hawk whose final position has a known cost (accepted `Y`/`Z`
    /// when `clip_dives`, or rejected candidates). Default `true`. Results are bit-identical
    /// either way for a deterministic objective; only the evaluation count changes. Switch it
    /// off for noisy objectives or to match the authors' evaluation count.
    pub reuse_dive_costs: bool,
    /// When hawks are evaluated. Default [`Schedule::EvaluateEachMove`].
    pub schedule: Schedule,
}

impl Default for HhoOptions {
    fn default() -> Self {
        Self {
            levy_scale: LevyScale::Paper,
            dive_step: DiveStep::Uniform,
            clip_dives: true,
            update: UpdateMode::Snapshot,
            exploration_branch: ExplorationBranch::Paper,
            reuse_dive_costs: true,
            schedule: Schedule::EvaluateEachMove,
        }
    }
}

impl HhoOptions {
    /// The options that follow the authors' `HHO.m` where it controls the result's cost and
    /// flow: the Levy factor 1 ([`LevyScale::AuthorsCode`]), the evaluation schedule
    /// [`Schedule::AuthorsCode`] and every hawk evaluated at the top of each iteration
    /// (`reuse_dive_costs = false`), so a run of `T` iterations costs exactly `N T` hawk
    /// evaluations plus its dives. The rest keeps the crate's defaults (snapshot updates, clipped
    /// dives, Eq. (1)'s branch as printed); see [`UpdateMode`], [`HhoOptions::clip_dives`],
    /// [`ExplorationBranch`].
    pub fn authors_code() -> Self {
        Self {
            levy_scale: LevyScale::AuthorsCode,
            schedule: Schedule::AuthorsCode,
            reuse_dive_costs: false,
            ..Self::default()
        }
    }
}

/// Unvalidated HHO parameters (builder). Validate with [`HhoParams::check`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HhoParams {
    /// Number of hawks `N` (>= 2).
    pub population: usize,
    /// Number of iterations `T` (>= 1); it also sets the energy schedule of Eq. (3).
    pub iterations: usize,
    /// Seed of the random stream (required).
    pub seed: Option<u64>,
    /// Variant options.
    pub options: HhoOptions,
}

/// Validated HHO parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ValidHhoParams {
    population: usize,
    iterations: usize,
    seed: u64,
    options: HhoOptions,
}

impl ValidHhoParams {
    /// Number of hawks.
    pub fn population(&self) -> usize {
        self.population
    }
    /// Number of iterations `T`.
    pub fn iterations(&self) -> usize {
        self.iterations
    }
    /// Seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// Options.
    pub fn options(&self) -> &HhoOptions {
        &self.options
    }
}

/// The builder setters of single [`HhoOptions`] fields.
macro_rules! option_setters {
    ($($field:ident: $ty:ty),* $(,)?) => {$(
        #[doc = concat!("Sets [`HhoOptions::", stringify!($field), "`].")]
        pub fn $field(mut self, value: $ty) -> Self {
            self.options.$field = value;
            self
        }
    )*};
}

impl HhoParams {
    /// `population` hawks, `iterations` iterations, default options, no seed yet.
    pub fn new(population: usize, iterations: usize) -> Self {
        Self {
            population,
            iterations,
            seed: None,
            options: HhoOptions::default(),
        }
    }
    /// Sets the seed.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = Some(seed);
        self
    }
    /// Replaces all options.
    pub fn options(mut self, options: HhoOptions) -> Self {
        self.options = options;
        self
    }
    option_setters!(
        levy_scale: LevyScale,
        update: UpdateMode,
        clip_dives: bool,
        reuse_dive_costs: bool,
        schedule: Schedule,
    );
    /// Validates: population >= 2, iterations >= 1, seed given, Levy factor positive finite.
    ///
    /// ```
    /// use tautline_hho::hho::HhoParams;
    /// let e = HhoParams::new(1, 10).seed(0).check().unwrap_err();
    /// assert_eq!(e.to_string(), "population = 1 must be >= 2");
    /// assert!(HhoParams::new(10, 10).check().is_err()); // no seed
    /// ```
    pub fn check(self) -> Result<ValidHhoParams, Error> {
        check_population(self.population, 2)?;
        check_iterations(self.iterations)?;
        let seed = check_seed(self.seed)?;
        let f = self.options.levy_scale.factor();
        if !(f.is_finite() && f > 0.0) {
            return Err(Error::Parameter {
                name: "levy_scale",
                value: f,
                expected: "finite and > 0",
            });
        }
        Ok(ValidHhoParams {
            population: self.population,
            iterations: self.iterations,
            seed,
            options: self.options,
        })
    }
}

/// Counts of the cases taken, cumulative over the run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct HhoStats {
    /// Iterations performed.
    pub iterations: u64,
    /// Exploration with the random-hawk rule, Eq. (1) first line.
    pub explore_random_hawk: u64,
    /// Exploration with the mean rule, Eq. (1) second line.
    pub explore_mean: u64,
    /// Soft besiege, Eq. (4).
    pub soft_besiege: u64,
    /// Hard besiege, Eq. (6).
    pub hard_besiege: u64,
    /// Soft besiege with progressive rapid dives, Eqs. (7)-(10).
    pub soft_dive: u64,
    /// Hard besiege with progressive rapid dives, Eqs. (11)-(13).
    pub hard_dive: u64,
    /// Dives that took `Y`.
    pub y_accepted: u64,
    /// Dives that took `Z`.
    pub z_accepted: u64,
    /// Dives that kept `X_i`.
    pub dive_rejected: u64,
    /// Evaluations of `Y` candidates (= dives).
    pub evals_y: u64,
    /// Evaluations of `Z` candidates (= dives whose `Y` failed).
    pub evals_z: u64,
    /// Hawk evaluations saved by [`HhoOptions::reuse_dive_costs`].
    pub evals_reused: u64,
    /// Moves whose hawks were never evaluated (the last move under [`Schedule::AuthorsCode`]).
    pub unevaluated_moves: u64,
}

impl HhoStats {
    /// The evaluation count these statistics imply for `population` hawks:
    /// `N (1 + iterations - unevaluated_moves) + evals_y + evals_z - evals_reused`.
    pub fn evals_expected(&self, population: u64) -> u64 {
        population * (1 + self.iterations - self.unevaluated_moves) + self.evals_y + self.evals_z
            - self.evals_reused
    }
    /// All dives.
    pub fn dives(&self) -> u64 {
        self.soft_dive + self.hard_dive
    }
}

/// The pure position rules of Heidari et al. (2019); each writes into `out`.
pub mod rules {
    /// Eq. (1), `q` in the random-hawk half: `X_rand - r1 |X_rand - 2 r2 X_i|`.
    pub fn explore_random_hawk(x: &[f64], x_rand: &[f64], r1: f64, r2: f64, out: &mut [f64]) {
        for ((o, &xi), &xr) in out.iter_mut().zip(x).zip(x_rand) {
            *o = xr - r1 * (xr - 2.0 * r2 * xi).abs();
        }
    }

    /// Eq. (1), other half: `(X_r - X_m) - r3 (LB + r4 (UB - LB))`, `r3`, `r4` scalars.
    pub fn explore_mean(
        rabbit: &[f64],
        mean: &[f64],
        lower: &[f64],
        upper: &[f64],
        r3: f64,
        r4: f64,
        out: &mut [f64],
    ) {
        for j in 0..out.len() {
            out[j] = (rabbit[j] - mean[j]) - r3 * (lower[j] + r4 * (upper[j] - lower[j]));
        }
    }

    /// Eqs. (4)-(5), soft besiege: `(X_r - X_i) - E |J X_r - X_i|`.
    pub fn soft_besiege(x: &[f64], rabbit: &[f64], e: f64, jump: f64, out: &mut [f64]) {
        for ((o, &xi), &xr) in out.iter_mut().zip(x).zip(rabbit) {
            *o = (xr - xi) - e * (jump * xr - xi).abs();
        }
    }

    /// Eq. (6), hard besiege: `X_r - E |X_r - X_i|`.
    pub fn hard_besiege(x: &[f64], rabbit: &[f64], e: f64, out: &mut [f64]) {
        for ((o, &xi), &xr) in out.iter_mut().zip(x).zip(rabbit) {
            *o = xr - e * (xr - xi).abs();
        }
    }

    /// Eq. (7) with `base = X_i` (soft dive) and Eq. (12) with `base = X_m` (hard dive):
    /// `Y = X_r - E |J X_r - base|`.
    pub fn dive_y(base: &[f64], rabbit: &[f64], e: f64, jump: f64, out: &mut [f64]) {
        for ((o, &b), &xr) in out.iter_mut().zip(base).zip(rabbit) {
            *o = xr - e * (jump * xr - b).abs();
        }
    }

    /// Eqs. (8), (13): `Z = Y + S * LF`, element-wise.
    pub fn dive_z(y: &[f64], s: &[f64], lf: &[f64], out: &mut [f64]) {
        for (((o, &yy), &ss), &l) in out.iter_mut().zip(y).zip(s).zip(lf) {
            *o = yy + ss * l;
        }
    }

    /// Eq. (9) for given normal draws: `scale * u sigma / |v|^(1/beta)`.
    pub fn levy_step(u: f64, v: f64, sigma: f64, beta: f64, scale: f64) -> f64 {
        scale * u * sigma / v.abs().powf(1.0 / beta)
    }
}

/// How a dive ended (Eqs. (10)-(11)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum DiveOutcome {
    /// `F(Y) < F(X_i)`: took `Y`.
    Y,
    /// `Y` failed, `F(Z) < F(X_i)`: took `Z`.
    Z,
    /// Both failed: kept `X_i`.
    Kept,
}

/// The case one hawk took in the last iteration (see [`Hho::last_cases`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum HawkCase {
    /// Eq. (1), random-hawk rule.
    ExploreRandomHawk,
    /// Eq. (1), mean rule.
    ExploreMean,
    /// Eq. (4).
    SoftBesiege,
    /// Eq. (6).
    HardBesiege,
    /// Eqs. (7)-(10).
    SoftDive(DiveOutcome),
    /// Eqs. (11)-(13).
    HardDive(DiveOutcome),
}

impl HawkCase {
    fn with_outcome(self, o: DiveOutcome) -> Self {
        match self {
            HawkCase::SoftDive(_) => HawkCase::SoftDive(o),
            HawkCase::HardDive(_) => HawkCase::HardDive(o),
            other => other,
        }
    }
}

/// The random draws of one hawk's move (see `Hho::draw_hawk`).
#[derive(Debug, Clone, Copy)]
enum Draw {
    RandomHawk { k: usize, r1: f64, r2: f64 },
    Mean { r3: f64, r4: f64 },
    HardBesiege,
    SoftBesiege { jump: f64 },
    SoftDive { jump: f64 },
    HardDive { jump: f64 },
}

/// The Harris Hawks optimiser as a [`Solver`].
#[derive(Debug, Clone)]
pub struct Hho {
    params: ValidHhoParams,
    rng: ChaCha8Rng,
    pop: Option<Population>,
    stats: HhoStats,
    sigma: f64,
    // scratch
    mean: Vec<f64>,
    next: Vec<f64>,
    dive_hawks: Vec<usize>,
    dive_y: Vec<f64>,
    dive_fy: Vec<f64>,
    z_hawks: Vec<usize>,
    dive_z: Vec<f64>,
    dive_fz: Vec<f64>,
    known: Vec<Option<f64>>,
    gather: Vec<f64>,
    gather_cost: Vec<f64>,
    limits: Vec<f64>,
    cases: Vec<HawkCase>,
    energies: Vec<f64>,
}

impl Hho {
    /// A solver with validated parameters; the random stream is seeded here.
    pub fn new(params: ValidHhoParams) -> Self {
        let rng = ChaCha8Rng::seed_from_u64(params.seed);
        Self {
            params,
            rng,
            pop: None,
            stats: HhoStats::default(),
            sigma: levy_sigma(LEVY_BETA),
            mean: Vec::new(),
            next: Vec::new(),
            dive_hawks: Vec::new(),
            dive_y: Vec::new(),
            dive_fy: Vec::new(),
            z_hawks: Vec::new(),
            dive_z: Vec::new(),
            dive_fz: Vec::new(),
            known: Vec::new(),
            gather: Vec::new(),
            gather_cost: Vec::new(),
            limits: Vec::new(),
            cases: Vec::new(),
            energies: Vec::new(),
        }
    }

    /// Case counts so far.
    pub fn stats(&self) -> &HhoStats {
        &self.stats
    }

    /// The parameters.
    pub fn params(&self) -> &ValidHhoParams {
        &self.params
    }

    /// The case each hawk took in the last iteration (empty before the first `next_iter`).
    pub fn last_cases(&self) -> &[HawkCase] {
        &self.cases
    }

    /// The escaping energy `E` of each hawk in the last iteration, Eq. (3).
    pub fn last_energies(&self) -> &[f64] {
        &self.energies
    }

    /// Draws the energy `E` and the case of one hawk (the random numbers of `plan_hawk`, in its
    /// order; positions and costs play no part, so the draws can be replayed ahead of time).
    fn draw_hawk(rng: &mut ChaCha8Rng, opts: &HhoOptions, e1: f64, n: usize) -> (Draw, f64) {
        let e0 = 2.0 * rng.random::<f64>() - 1.0;
        let e = e1 * e0; // Eq. (3)
        if e.abs() >= 1.0 {
            let q: f64 = rng.random();
            let random_hawk = match opts.exploration_branch {
                ExplorationBranch::Paper => q >= 0.5,
                ExplorationBranch::AuthorsCode => q < 0.5,
            };
            if random_hawk {
                let k = rng.random_range(0..n);
                let r1: f64 = rng.random();
                let r2: f64 = rng.random();
                return (Draw::RandomHawk { k, r1, r2 }, e);
            }
            let r3: f64 = rng.random();
            let r4: f64 = rng.random();
            return (Draw::Mean { r3, r4 }, e);
        }
        let r: f64 = rng.random();
        if r >= 0.5 && e.abs() < 0.5 {
            return (Draw::HardBesiege, e);
        }
        let jump = 2.0 * (1.0 - rng.random::<f64>());
        let draw = if r >= 0.5 {
            Draw::SoftBesiege { jump }
        } else if e.abs() >= 0.5 {
            Draw::SoftDive { jump }
        } else {
            Draw::HardDive { jump }
        };
        (draw, e)
    }

    /// Draws the energy and the case of one hawk and writes its new position (or its `Y`) to
    /// `out`. `x_i` is the hawk, `rabbit` the best, `mean` the current `X_m`, `rand_row` gives
    /// the row of hawk `k` for the random-hawk rule.
    #[allow(
        clippy::too_many_arguments,
        reason = "one hawk's move reads the whole iteration state; a struct would only rename it"
    )]
    fn plan_hawk<'p>(
        rng: &mut ChaCha8Rng,
        stats: &mut HhoStats,
        opts: &HhoOptions,
        e1: f64,
        n: usize,
        x_i: &[f64],
        rabbit: &[f64],
        mean: &[f64],
        lower: &[f64],
        upper: &[f64],
        rand_row: impl Fn(usize) -> &'p [f64],
        out: &mut [f64],
    ) -> (HawkCase, f64) {
        let (draw, e) = Self::draw_hawk(rng, opts, e1, n);
        let case = match draw {
            Draw::RandomHawk { k, r1, r2 } => {
                rules::explore_random_hawk(x_i, rand_row(k), r1, r2, out);
                stats.explore_random_hawk += 1;
                HawkCase::ExploreRandomHawk
            }
            Draw::Mean { r3, r4 } => {
                rules::explore_mean(rabbit, mean, lower, upper, r3, r4, out);
                stats.explore_mean += 1;
                HawkCase::ExploreMean
            }
            Draw::HardBesiege => {
                rules::hard_besiege(x_i, rabbit, e, out);
                stats.hard_besiege += 1;
                HawkCase::HardBesiege
            }
            Draw::SoftBesiege { jump } => {
                rules::soft_besiege(x_i, rabbit, e, jump, out);
                stats.soft_besiege += 1;
                HawkCase::SoftBesiege
            }
            Draw::SoftDive { jump } => {
                rules::dive_y(x_i, rabbit, e, jump, out); // Eq. (7)
                stats.soft_dive += 1;
                HawkCase::SoftDive(DiveOutcome::Kept)
            }
            Draw::HardDive { jump } => {
                rules::dive_y(mean, rabbit, e, jump, out); // Eq. (12)
                stats.hard_dive += 1;
                HawkCase::HardDive(DiveOutcome::Kept)
            }
        };
        (case, e)
    }

    /// The cost limits of the end-of-iteration evaluation (see [`Objective::cost_bulk_below`]):
    /// a hawk needs its exact cost when it could become the rabbit (limit: the rabbit's cost) or
    /// when it dives in the next iteration, where its cost is the bar of the greedy choice
    /// (limit: infinity). Which hawks dive next is found by replaying the next iteration's
    /// draws on a copy of the stream, which is at the start of that iteration now. In
    /// [`UpdateMode::InPlace`] the `Z` draws of a dive follow its `Y` evaluation, so the hawks
    /// after the first dive hawk cannot be known and get an infinite limit.
    fn end_limits(&self, out: &mut Vec<f64>) {
        out.clear();
        let Some(pop) = self.pop.as_ref() else { return };
        let n = pop.n;
        let best = if pop.has_best {
            pop.best_cost
        } else {
            f64::INFINITY
        };
        let t_next = pop.iter + 1;
        let e1 = 2.0 * (1.0 - t_next as f64 / self.params.iterations as f64);
        let mut rng = self.rng.clone();
        let opts = &self.params.options;
        let mut unknown = false;
        for _ in 0..n {
            if unknown {
                out.push(f64::INFINITY);
                continue;
            }
            let (draw, _) = Self::draw_hawk(&mut rng, opts, e1, n);
            let dives = matches!(draw, Draw::SoftDive { .. } | Draw::HardDive { .. });
            out.push(if dives { f64::INFINITY } else { best });
            if dives && opts.update == UpdateMode::InPlace {
                unknown = true;
            }
        }
    }

    fn step_snapshot<O: Objective + ?Sized>(
        &mut self,
        obj: &O,
        par: Parallelism,
        e1: f64,
        evaluate: bool,
    ) {
        let Some(pop) = self.pop.as_ref() else { return };
        let (n, d) = (pop.n, pop.dim);
        let b = obj.bounds();
        let opts = self.params.options;
        column_mean(&pop.x, n, d, &mut self.mean);
        self.next.clear();
        self.next.extend_from_slice(&pop.x);
        self.dive_hawks.clear();
        self.dive_y.clear();
        let mut row = vec![0.0; d];
        self.cases.clear();
        self.energies.clear();
        for i in 0..n {
            let x_i = &pop.x[i * d..(i + 1) * d];
            let (case, e) = Self::plan_hawk(
                &mut self.rng,
                &mut self.stats,
                &opts,
                e1,
                n,
                x_i,
                &pop.best_x,
                &self.mean,
                b.lower(),
                b.upper(),
                |k| &pop.x[k * d..(k + 1) * d],
                &mut row,
            );
            self.cases.push(case);
            self.energies.push(e);
            match case {
                HawkCase::SoftDive(_) | HawkCase::HardDive(_) => {
                    if opts.clip_dives {
                        b.clip(&mut row);
                    }
                    self.dive_hawks.push(i);
                    self.dive_y.extend_from_slice(&row);
                }
                _ => self.next[i * d..(i + 1) * d].copy_from_slice(&row),
            }
        }
        // Bulk evaluation of every Y.
        let m = self.dive_hawks.len();
        self.dive_fy.clear();
        self.dive_fy.resize(m, f64::NAN);
        let mut evals = 0u64;
        if m > 0 {
            // A dive only needs to know whether it beats its hawk.
            self.limits.clear();
            self.limits
                .extend(self.dive_hawks.iter().map(|&i| pop_cost(&self.pop, i)));
            obj.cost_bulk_below(&self.dive_y, &self.limits, &mut self.dive_fy, par);
            evals += m as u64;
            self.stats.evals_y += m as u64;
        }
        self.known.clear();
        self.known.resize(n, None);
        self.z_hawks.clear();
        self.dive_z.clear();
        let dive_y = std::mem::take(&mut self.dive_y);
        let (mut sbuf, mut lfbuf) = (vec![0.0; d], vec![0.0; d]);
        for (k, &i) in self.dive_hawks.iter().enumerate() {
            let y = &dive_y[k * d..(k + 1) * d];
            let fx = pop_cost(&self.pop, i);
            if better(self.dive_fy[k], fx) {
                self.next[i * d..(i + 1) * d].copy_from_slice(y);
                self.stats.y_accepted += 1;
                self.cases[i] = self.cases[i].with_outcome(DiveOutcome::Y);
                if opts.clip_dives {
                    self.known[i] = Some(self.dive_fy[k]);
                }
            } else {
                make_z(
                    &mut self.rng,
                    self.sigma,
                    &opts,
                    y,
                    b.lower(),
                    b.upper(),
                    &mut sbuf,
                    &mut lfbuf,
                    &mut row,
                );
                if opts.clip_dives {
                    b.clip(&mut row);
                }
                self.z_hawks.push(i);
                self.dive_z.extend_from_slice(&row);
            }
        }
        self.dive_y = dive_y;
        // Bulk evaluation of every Z.
        let mz = self.z_hawks.len();
        self.dive_fz.clear();
        self.dive_fz.resize(mz, f64::NAN);
        if mz > 0 {
            self.limits.clear();
            self.limits
                .extend(self.z_hawks.iter().map(|&i| pop_cost(&self.pop, i)));
            obj.cost_bulk_below(&self.dive_z, &self.limits, &mut self.dive_fz, par);
            evals += mz as u64;
            self.stats.evals_z += mz as u64;
        }
        for (k, &i) in self.z_hawks.iter().enumerate() {
            let fx = pop_cost(&self.pop, i);
            if better(self.dive_fz[k], fx) {
                self.next[i * d..(i + 1) * d].copy_from_slice(&self.dive_z[k * d..(k + 1) * d]);
                self.stats.z_accepted += 1;
                self.cases[i] = self.cases[i].with_outcome(DiveOutcome::Z);
                if opts.clip_dives {
                    self.known[i] = Some(self.dive_fz[k]);
                }
            } else {
                // Unchanged hawk: its cost is known.
                self.stats.dive_rejected += 1;
                self.known[i] = Some(fx);
            }
        }
        if let Some(pop) = self.pop.as_mut() {
            pop.evals += evals;
            std::mem::swap(&mut pop.x, &mut self.next);
        }
        if evaluate {
            self.evaluate_moved(obj, par);
        }
    }

    fn step_in_place<O: Objective + ?Sized>(
        &mut self,
        obj: &O,
        par: Parallelism,
        e1: f64,
        evaluate: bool,
    ) {
        let Some(mut pop) = self.pop.take() else {
            return;
        };
        let (n, d) = (pop.n, pop.dim);
        let b = obj.bounds();
        let opts = self.params.options;
        // Running column sums of the (partly updated) population for X_m, Eq. (2).
        let mut sum = vec![0.0; d];
        for r in pop.x.chunks_exact(d) {
            for (s, v) in sum.iter_mut().zip(r) {
                *s += v;
            }
        }
        self.known.clear();
        self.known.resize(n, None);
        let mut row = vec![0.0; d];
        let mut zrow = vec![0.0; d];
        let mut old = vec![0.0; d];
        let (mut sbuf, mut lfbuf) = (vec![0.0; d], vec![0.0; d]);
        let mut fy = [f64::NAN];
        self.cases.clear();
        self.energies.clear();
        for i in 0..n {
            self.mean.clear();
            self.mean.extend(sum.iter().map(|s| s / n as f64));
            old.copy_from_slice(&pop.x[i * d..(i + 1) * d]);
            let (case, e) = Self::plan_hawk(
                &mut self.rng,
                &mut self.stats,
                &opts,
                e1,
                n,
                &old,
                &pop.best_x,
                &self.mean,
                b.lower(),
                b.upper(),
                |k| &pop.x[k * d..(k + 1) * d],
                &mut row,
            );
            self.cases.push(case);
            self.energies.push(e);
            let fx = pop.cost[i];
            let new: Option<&[f64]> = match case {
                HawkCase::SoftDive(_) | HawkCase::HardDive(_) => {
                    if opts.clip_dives {
                        b.clip(&mut row);
                    }
                    obj.cost_bulk_below(&row, &[fx], &mut fy, par);
                    pop.evals += 1;
                    self.stats.evals_y += 1;
                    if better(fy[0], fx) {
                        self.stats.y_accepted += 1;
                        self.cases[i] = case.with_outcome(DiveOutcome::Y);
                        if opts.clip_dives {
                            self.known[i] = Some(fy[0]);
                        }
                        Some(&row)
                    } else {
                        make_z(
                            &mut self.rng,
                            self.sigma,
                            &opts,
                            &row,
                            b.lower(),
                            b.upper(),
                            &mut sbuf,
                            &mut lfbuf,
                            &mut zrow,
                        );
                        if opts.clip_dives {
                            b.clip(&mut zrow);
                        }
                        obj.cost_bulk_below(&zrow, &[fx], &mut fy, par);
                        pop.evals += 1;
                        self.stats.evals_z += 1;
                        if better(fy[0], fx) {
                            self.stats.z_accepted += 1;
                            self.cases[i] = case.with_outcome(DiveOutcome::Z);
                            if opts.clip_dives {
                                self.known[i] = Some(fy[0]);
                            }
                            Some(&zrow)
                        } else {
                            self.stats.dive_rejected += 1;
                            self.known[i] = Some(fx);
                            None
                        }
                    }
                }
                _ => Some(&row),
            };
            if let Some(new) = new {
                for j in 0..d {
                    sum[j] += new[j] - old[j];
                }
                pop.x[i * d..(i + 1) * d].copy_from_slice(new);
            }
        }
        self.pop = Some(pop);
        if evaluate {
            self.evaluate_moved(obj, par);
        }
    }

    /// Clips every hawk and evaluates those without a known cost in one bulk call.
    fn evaluate_moved<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) {
        let reuse = self.params.options.reuse_dive_costs;
        let mut limits = std::mem::take(&mut self.limits);
        self.end_limits(&mut limits);
        let Some(pop) = self.pop.as_mut() else { return };
        let (n, d) = (pop.n, pop.dim);
        let b = obj.bounds();
        for r in pop.x.chunks_exact_mut(d) {
            b.clip(r);
        }
        if !reuse || self.known.iter().all(Option::is_none) {
            pop.evaluate_all_below(obj, &limits, par);
            self.limits = limits;
            return;
        }
        self.gather.clear();
        let mut todo = Vec::with_capacity(n);
        let mut todo_limits = Vec::with_capacity(n);
        for (i, &limit) in limits.iter().enumerate().take(n) {
            match self.known[i] {
                Some(c) => {
                    pop.cost[i] = c;
                    self.stats.evals_reused += 1;
                }
                None => {
                    todo.push(i);
                    todo_limits.push(limit);
                    self.gather.extend_from_slice(&pop.x[i * d..(i + 1) * d]);
                }
            }
        }
        self.gather_cost.clear();
        self.gather_cost.resize(todo.len(), f64::NAN);
        if !todo.is_empty() {
            obj.cost_bulk_below(&self.gather, &todo_limits, &mut self.gather_cost, par);
        }
        self.limits = limits;
        for (k, &i) in todo.iter().enumerate() {
            pop.cost[i] = self.gather_cost[k];
        }
        pop.evals += todo.len() as u64;
        pop.update_best();
    }
}

/// `Z = Y + S * LF(D)`, Eqs. (8), (13), drawing `S` (D uniforms), then `u` (D normals), then
/// `v` (D normals), like the authors' `rand(1,dim).*Levy(dim)`. `s` and `lf` are scratch.
#[allow(
    clippy::too_many_arguments,
    reason = "the dive draws read the whole iteration state; a struct would only rename it"
)]
fn make_z(
    rng: &mut ChaCha8Rng,
    sigma: f64,
    opts: &HhoOptions,
    y: &[f64],
    lower: &[f64],
    upper: &[f64],
    s: &mut [f64],
    lf: &mut [f64],
    out: &mut [f64],
) {
    for (j, sj) in s.iter_mut().enumerate() {
        let r: f64 = rng.random();
        *sj = match opts.dive_step {
            DiveStep::Uniform => r,
            DiveStep::UniformTimesWidth => r * (upper[j] - lower[j]),
        };
    }
    for u in lf.iter_mut() {
        *u = rng.sample(StandardNormal);
    }
    let scale = opts.levy_scale.factor();
    for l in lf.iter_mut() {
        let v: f64 = rng.sample(StandardNormal);
        *l = rules::levy_step(*l, v, sigma, LEVY_BETA, scale);
    }
    rules::dive_z(y, s, lf, out);
}

fn pop_cost(pop: &Option<Population>, i: usize) -> f64 {
    pop.as_ref().map_or(f64::NAN, |p| p.cost[i])
}

/// Per-dimension mean `X_m` of Eq. (2), summed in index order.
fn column_mean(x: &[f64], n: usize, d: usize, out: &mut Vec<f64>) {
    out.clear();
    out.resize(d, 0.0);
    for r in x.chunks_exact(d) {
        for (o, v) in out.iter_mut().zip(r) {
            *o += v;
        }
    }
    for o in out.iter_mut() {
        *o /= n as f64;
    }
}

impl Solver for Hho {
    fn name(&self) -> String {
        "hho".to_string()
    }

    fn max_iters(&self) -> usize {
        self.params.iterations
    }

    fn init<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) -> Result<(), Error> {
        self.stats = HhoStats::default();
        self.pop = Some(Population::start(
            obj,
            self.params.population,
            self.params.seed,
            &mut self.rng,
            par,
        )?);
        Ok(())
    }

    fn next_iter<O: Objective + ?Sized>(&mut self, obj: &O, par: Parallelism) -> Result<(), Error> {
        let t = self.pop.as_ref().ok_or(Error::NotInitialised)?.iter;
        let e1 = 2.0 * (1.0 - t as f64 / self.params.iterations as f64); // Eq. (3)
        // Under the authors' schedule the T-th move is never evaluated: the state keeps the
        // population evaluated at the top of the last iteration (and its costs).
        let last_unevaluated = self.params.options.schedule == Schedule::AuthorsCode
            && t + 1 >= self.params.iterations;
        let kept = if last_unevaluated {
            self.pop.as_ref().map(|p| (p.x.clone(), p.cost.clone()))
        } else {
            None
        };
        let evaluate = !last_unevaluated;
        match self.params.options.update {
            UpdateMode::Snapshot => self.step_snapshot(obj, par, e1, evaluate),
            UpdateMode::InPlace => self.step_in_place(obj, par, e1, evaluate),
        }
        if let Some(p) = self.pop.as_mut() {
            if let Some((x, cost)) = kept {
                p.x = x;
                p.cost = cost;
                self.stats.unevaluated_moves += 1;
            }
            p.iter += 1;
        }
        self.stats.iterations += 1;
        Ok(())
    }

    fn state(&self) -> Option<IterState<'_>> {
        self.pop.as_ref().map(Population::state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levy_sigma_value() {
        assert!(
            (levy_sigma(1.5) - 0.696_575_5).abs() < 1e-6,
            "{}",
            levy_sigma(1.5)
        );
        // beta = 1: Gamma(2) sin(pi/2) / (Gamma(1) * 1 * 1) = 1.
        assert!((levy_sigma(1.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rules_by_hand() {
        let x = [1.0, -2.0];
        let rabbit = [0.5, 0.5];
        let mut o = [0.0; 2];
        rules::hard_besiege(&x, &rabbit, 0.0, &mut o);
        assert_eq!(o, rabbit);
        rules::hard_besiege(&x, &rabbit, 0.4, &mut o);
        assert_eq!(o, [0.5 - 0.4 * 0.5, 0.5 - 0.4 * 2.5]);
        rules::soft_besiege(&x, &rabbit, -0.6, 1.5, &mut o);
        assert_eq!(
            o,
            [(0.5 - 1.0) + 0.6 * (0.75f64 - 1.0).abs(), 2.5 + 0.6 * 2.75]
        );
        rules::dive_y(&x, &rabbit, 0.7, 0.2, &mut o);
        assert_eq!(o, [0.5 - 0.7 * 0.9, 0.5 - 0.7 * 2.1]);
        rules::explore_random_hawk(&x, &rabbit, 0.5, 0.25, &mut o);
        assert_eq!(o, [0.5 - 0.5 * 0.0, 0.5 - 0.5 * 1.5]);
        rules::explore_mean(&rabbit, &x, &[-1.0, 0.0], &[1.0, 4.0], 0.5, 0.5, &mut o);
        assert_eq!(o, [-0.5 - 0.5 * 0.0, 2.5 - 0.5 * 2.0]);
        rules::dive_z(&x, &[0.5, 1.0], &[2.0, -1.0], &mut o);
        assert_eq!(o, [2.0, -3.0]);
        let s = levy_sigma(1.5);
        assert_eq!(rules::levy_step(1.0, 1.0, s, 1.5, 0.01), 0.01 * s);
        // |v|^(1/beta) = 8^(2/3) = 4 up to rounding.
        assert!((rules::levy_step(-2.0, -8.0, 1.0, 1.5, 1.0) + 0.5).abs() < 1e-15);
    }

    #[test]
    fn params_validation() {
        assert_eq!(
            HhoParams::new(5, 0).seed(1).check().unwrap_err(),
            Error::Iterations(0)
        );
        assert_eq!(
            HhoParams::new(5, 5).check().unwrap_err(),
            Error::MissingSeed
        );
        let e = HhoParams::new(5, 5)
            .seed(1)
            .levy_scale(LevyScale::Custom(-1.0))
            .check();
        assert_eq!(
            e.unwrap_err().to_string(),
            "levy_scale = -1 must be finite and > 0"
        );
        let e = HhoParams::new(5, 5)
            .seed(1)
            .levy_scale(LevyScale::Custom(f64::NAN))
            .check();
        assert!(e.is_err());
        assert!(HhoParams::new(2, 1).seed(0).check().is_ok());
    }
}
