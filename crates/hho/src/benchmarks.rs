//! The statistical benchmark suite behind `cargo xtask hho-benchmarks`.
//!
//! [`run_suite`] runs every (function, shifted?, solver) cell over `seeds` seeds and reports the
//! distribution of the final best cost; [`render_markdown`] turns the report into the table kept
//! in the docs. The defaults reproduce the HHO paper's setting: 30 dimensions, 30 hawks,
//! 500 iterations, 30 runs. HHO variants always run their full schedule; the other solvers get
//! the same evaluation budget (the mean evaluation count of the first HHO variant on that
//! function), so the comparison is per evaluation, not per iteration.

use serde::Serialize;

use crate::de::{De, DeParams, DeStrategy};
use crate::hho::{Hho, HhoOptions, HhoParams, LevyScale};
use crate::pso::{Pso, PsoParams};
use crate::random_search::{RandomSearch, RandomSearchParams};
use crate::testfns::{Landscape, TestFunction};
use crate::{Error, Executor, Objective, Parallelism, RunReport, Solver};

/// One solver of the suite.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum SuiteSolver {
    /// HHO with the given options, under a label.
    Hho {
        /// Row label.
        label: String,
        /// Options.
        options: HhoOptions,
    },
    /// Differential evolution with default F, CR.
    De(DeStrategy),
    /// Particle swarm with default coefficients.
    Pso,
    /// Random search.
    Random,
}

impl SuiteSolver {
    /// Row label.
    pub fn label(&self) -> String {
        match self {
            SuiteSolver::Hho { label, .. } => label.clone(),
            SuiteSolver::De(DeStrategy::Rand1Bin) => "de-rand1bin".into(),
            SuiteSolver::De(DeStrategy::Best1Bin) => "de-best1bin".into(),
            SuiteSolver::Pso => "pso".into(),
            SuiteSolver::Random => "random".into(),
        }
    }
}

/// Suite configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuiteConfig {
    /// Dimensions (paper: 30).
    pub dim: usize,
    /// Population (paper: 30).
    pub population: usize,
    /// HHO iterations (paper: 500).
    pub iterations: usize,
    /// Seeds `0..seeds` (paper: 30 runs).
    pub seeds: u64,
    /// Functions.
    pub functions: Vec<Landscape>,
    /// Run the unshifted functions.
    pub unshifted: bool,
    /// Run the shifted functions.
    pub shifted: bool,
    /// Seed of the shift vectors.
    pub shift_seed: u64,
    /// Solvers; the first HHO entry sets the evaluation budget of the non-HHO ones.
    pub solvers: Vec<SuiteSolver>,
    /// Parallelism of the evaluations.
    pub parallelism: Parallelism,
}

impl Default for SuiteConfig {
    /// The HHO paper's setting, HHO as printed and as coded, DE/rand/1/bin, PSO, random.
    fn default() -> Self {
        Self {
            dim: 30,
            population: 30,
            iterations: 500,
            seeds: 30,
            functions: Landscape::ALL.to_vec(),
            unshifted: true,
            shifted: true,
            shift_seed: 2019,
            solvers: vec![
                SuiteSolver::Hho {
                    label: "hho (paper)".into(),
                    options: HhoOptions::default(),
                },
                SuiteSolver::Hho {
                    label: "hho (code)".into(),
                    options: HhoOptions {
                        levy_scale: LevyScale::AuthorsCode,
                        ..Default::default()
                    },
                },
                SuiteSolver::De(DeStrategy::Rand1Bin),
                SuiteSolver::Pso,
                SuiteSolver::Random,
            ],
            parallelism: Parallelism::Rayon,
        }
    }
}

/// Distribution of the final best costs of one cell.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuiteRow {
    /// Function name.
    pub function: String,
    /// Shifted optimum?
    pub shifted: bool,
    /// Solver label.
    pub solver: String,
    /// Runs.
    pub runs: usize,
    /// Mean of the final best costs.
    pub mean: f64,
    /// Sample standard deviation.
    pub std: f64,
    /// Midpoint median (the mean of the two middle runs for an even count).
    pub median: f64,
    /// Best run.
    pub min: f64,
    /// Worst run.
    pub max: f64,
    /// Mean evaluations per run.
    pub mean_evals: f64,
    /// Mean distance of the best position to the true minimiser.
    pub mean_distance: f64,
}

/// What the HHO paper reports for a function (30-D, 30 hawks, 500 iterations, 30 runs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperValue {
    /// Function.
    pub function: Landscape,
    /// Reported average.
    pub mean: f64,
    /// Reported standard deviation.
    pub std: f64,
}

/// HHO paper, Table 4 (unshifted, 30 dimensions), as recalled from the paper; see the docs.
pub const PAPER_VALUES: [PaperValue; 4] = [
    PaperValue {
        function: Landscape::Sphere,
        mean: 3.95e-97,
        std: 1.72e-96,
    },
    PaperValue {
        function: Landscape::Rosenbrock,
        mean: 1.32e-2,
        std: 1.87e-2,
    },
    PaperValue {
        function: Landscape::Rastrigin,
        mean: 0.0,
        std: 0.0,
    },
    PaperValue {
        function: Landscape::Ackley,
        mean: 8.88e-16,
        std: 4.01e-31,
    },
];

/// The suite result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuiteReport {
    /// The configuration run.
    pub config: SuiteConfig,
    /// One row per cell.
    pub rows: Vec<SuiteRow>,
    /// The paper's values.
    pub paper: Vec<PaperValue>,
}

fn run_one<O: Objective + ?Sized, S: Solver>(
    obj: &O,
    solver: S,
    par: Parallelism,
    budget: Option<u64>,
) -> Result<RunReport, Error> {
    let mut ex = Executor::new(obj, solver).parallelism(par);
    if let Some(b) = budget {
        ex = ex.max_evals(b);
    }
    Ok(ex.run()?.report)
}

/// Runs the suite. Deterministic: same config, same report.
pub fn run_suite(config: &SuiteConfig) -> Result<SuiteReport, Error> {
    let mut rows = Vec::new();
    let mut variants = Vec::new();
    if config.unshifted {
        variants.push(false);
    }
    if config.shifted {
        variants.push(true);
    }
    for &kind in &config.functions {
        for &shifted in &variants {
            let f = if shifted {
                TestFunction::shifted(kind, config.dim, config.shift_seed)?
            } else {
                TestFunction::new(kind, config.dim)?
            };
            let xstar = f.minimiser();
            let mut budget: Option<u64> = None;
            for s in &config.solvers {
                let mut finals = Vec::new();
                let mut evals = 0u64;
                let mut dist = 0.0;
                for seed in 0..config.seeds {
                    let (n, t, par) = (config.population, config.iterations, config.parallelism);
                    // Non-HHO solvers: iterations enough to exhaust the budget.
                    let long = budget.map_or(t, |b| (b as usize).div_ceil(n).max(1));
                    let r = match s {
                        SuiteSolver::Hho { options, .. } => {
                            let p = HhoParams::new(n, t).seed(seed).options(*options).check()?;
                            run_one(&f, Hho::new(p), par, None)?
                        }
                        SuiteSolver::De(st) => {
                            let p = DeParams::new(n, long).seed(seed).strategy(*st).check()?;
                            run_one(&f, De::new(p), par, budget)?
                        }
                        SuiteSolver::Pso => {
                            let p = PsoParams::new(n, long).seed(seed).check()?;
                            run_one(&f, Pso::new(p), par, budget)?
                        }
                        SuiteSolver::Random => {
                            let p = RandomSearchParams::new(n, long).seed(seed).check()?;
                            run_one(&f, RandomSearch::new(p), par, budget)?
                        }
                    };
                    finals.push(r.best_cost);
                    evals += r.evals;
                    dist += r
                        .best_position
                        .iter()
                        .zip(&xstar)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>()
                        .sqrt();
                }
                let runs = finals.len();
                let mean_evals = evals as f64 / runs.max(1) as f64;
                if budget.is_none() && matches!(s, SuiteSolver::Hho { .. }) {
                    budget = Some(mean_evals.round() as u64);
                }
                rows.push(summarise(
                    kind,
                    shifted,
                    s.label(),
                    finals,
                    mean_evals,
                    dist,
                ));
            }
        }
    }
    Ok(SuiteReport {
        config: config.clone(),
        rows,
        paper: PAPER_VALUES.to_vec(),
    })
}

fn summarise(
    kind: Landscape,
    shifted: bool,
    solver: String,
    mut v: Vec<f64>,
    mean_evals: f64,
    dist_sum: f64,
) -> SuiteRow {
    let n = v.len();
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / n.max(1) as f64;
    let std = if n > 1 {
        (v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let median = if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    SuiteRow {
        function: kind.name().to_string(),
        shifted,
        solver,
        runs: n,
        mean,
        std,
        median,
        min: v.first().copied().unwrap_or(f64::NAN),
        max: v.last().copied().unwrap_or(f64::NAN),
        mean_evals,
        mean_distance: dist_sum / n.max(1) as f64,
    }
}

/// A markdown table of the report, with the paper's values on the unshifted HHO rows.
pub fn render_markdown(report: &SuiteReport) -> String {
    let c = &report.config;
    let mut s = format!(
        "D = {}, population = {}, HHO iterations = {}, {} seeds (0..{}), shift seed {}.\n\n",
        c.dim, c.population, c.iterations, c.seeds, c.seeds, c.shift_seed
    );
    s.push_str(
        "| function | shifted | solver | mean | std | median | best | worst | evals | dist to x* | paper mean (std) |\n",
    );
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in &report.rows {
        let paper = report
            .paper
            .iter()
            .find(|p| p.function.name() == r.function)
            .filter(|_| !r.shifted && r.solver.starts_with("hho"))
            .map_or(String::new(), |p| format!("{:.2e} ({:.2e})", p.mean, p.std));
        s.push_str(&format!(
            "| {} | {} | {} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.3e} | {:.0} | {:.3e} | {} |\n",
            r.function,
            if r.shifted { "yes" } else { "no" },
            r.solver,
            r.mean,
            r.std,
            r.median,
            r.min,
            r.max,
            r.mean_evals,
            r.mean_distance,
            paper
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_suite_runs_and_renders() {
        let cfg = SuiteConfig {
            dim: 3,
            population: 8,
            iterations: 10,
            seeds: 2,
            functions: vec![Landscape::Sphere],
            parallelism: Parallelism::Sequential,
            ..SuiteConfig::default()
        };
        let rep = run_suite(&cfg).unwrap();
        assert_eq!(rep.rows.len(), 2 * cfg.solvers.len());
        assert!(
            rep.rows
                .iter()
                .all(|r| r.runs == 2 && r.min <= r.median && r.median <= r.max)
        );
        // Non-HHO rows use the first HHO row's budget (up to one population of overshoot).
        let hho_evals = rep.rows[0].mean_evals;
        let de = rep.rows.iter().find(|r| r.solver == "de-rand1bin").unwrap();
        assert!(
            (de.mean_evals - hho_evals).abs() <= 8.0 + 0.5,
            "{} {}",
            de.mean_evals,
            hho_evals
        );
        let md = render_markdown(&rep);
        assert!(md.contains("| sphere | yes | de-rand1bin |"));
        assert!(md.contains("3.95e-97"));
        assert_eq!(rep, run_suite(&cfg).unwrap(), "suite must be deterministic");
    }
}
