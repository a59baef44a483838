//! Times one paper-scale tuning (the scenario's population, iterations and seed, as
//! `cargo xtask reproduce` runs HHO; DE and PSO get 130,000 evaluations unless `--evals N`, where
//! reproduce gives them the HHO run's count), with the costs cut at the solver's limits (the
//! default) or exact everywhere (`--exact`), and prints the wall time, the evaluations and the best
//! cost (equal either way, bit for bit).
//!
//! ```text
//! cargo run --release -p tautline-tune --example tune_one -- cable-20m rtdc de [--exact] [--evals N]
//! ```

use std::time::Instant;

use tautline_control::{ControllerKind, EvalOptions, Evaluator};
use tautline_hho::de::{De, DeParams};
use tautline_hho::hho::{Hho, HhoOptions, HhoParams};
use tautline_hho::pso::{Pso, PsoParams};
use tautline_hho::{ExactCosts, Executor, Objective, Parallelism, Solver};
use tautline_model::fixtures::load_scenario;
use tautline_tune::{StabilityCheck, TuningObjective};

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

const USAGE: &str =
    "usage: tune_one <scenario> <rtdc|rc> <hho|hho-code|de|pso> [--exact] [--evals N]";

fn run<S: Solver>(obj: &dyn Objective, solver: S, evals: Option<u64>) -> Result<(f64, u64, f64)> {
    let t0 = Instant::now();
    let mut ex = Executor::new(obj, solver).parallelism(Parallelism::Rayon);
    if let Some(m) = evals {
        ex = ex.max_evals(m).max_iters(usize::MAX / 2);
    }
    let out = ex.run()?;
    Ok((
        t0.elapsed().as_secs_f64(),
        out.report.evals,
        out.report.best_cost,
    ))
}

fn main() {
    if std::env::args().skip(1).any(|a| a == "--help" || a == "-h") {
        println!("{USAGE}");
        return;
    }
    if let Err(e) = tune() {
        eprintln!("error: {e}\n{USAGE}");
        std::process::exit(2);
    }
}

fn tune() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let exact = args.iter().any(|a| a == "--exact");
    let evals = match args.iter().position(|a| a == "--evals") {
        Some(k) => {
            let v = args.get(k + 1).ok_or("--evals needs a value")?;
            Some(
                v.parse::<u64>()
                    .map_err(|e| format!("--evals {v:?}: {e}"))?,
            )
        }
        None => None,
    };
    // The positional arguments: everything but the flags and --evals' value.
    let positional: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(k, a)| !(a.starts_with("--") || (*k > 0 && args[k - 1] == "--evals")))
        .map(|(_, a)| a)
        .collect();
    if let Some(flag) = args
        .iter()
        .find(|a| a.starts_with("--") && *a != "--exact" && *a != "--evals")
    {
        return Err(format!("unknown flag {flag:?}").into());
    }
    let [scenario, kind, opt] = match positional.as_slice() {
        [s, k, o] => [s.as_str(), k.as_str(), o.as_str()],
        other => {
            return Err(format!("3 arguments expected, {} given", other.len()).into());
        }
    };
    let kind = ControllerKind::parse(kind)?;
    if !["hho", "hho-code", "de", "pso"].contains(&opt) {
        return Err(format!("unknown optimiser {opt:?}").into());
    }
    let sc = load_scenario(scenario)?;
    let ev = Evaluator::new(&sc, EvalOptions::default())?;
    let constraint = StabilityCheck::of_scenario(&sc, 8);
    let obj = TuningObjective::new(&ev, kind, sc.tuning.guub_penalty_weight, constraint)?;
    let wrapped = ExactCosts(&obj);
    let o: &dyn Objective = if exact { &wrapped } else { &obj };
    let (n, t, seed) = (sc.tuning.population, sc.tuning.iterations, sc.tuning.seed);
    // The comparison optimisers get the HHO run's budget in reproduce; --evals sets it here.
    let (wall, used, best) = match opt {
        "hho" => run(o, Hho::new(HhoParams::new(n, t).seed(seed).check()?), evals)?,
        "hho-code" => run(
            o,
            Hho::new(
                HhoParams::new(n, t)
                    .seed(seed)
                    .options(HhoOptions::authors_code())
                    .check()?,
            ),
            evals,
        )?,
        "de" => run(
            o,
            De::new(DeParams::new(n, t + 40).seed(seed).check()?),
            evals.or(Some(130_000)),
        )?,
        "pso" => run(
            o,
            Pso::new(PsoParams::new(n, t + 40).seed(seed).check()?),
            evals.or(Some(130_000)),
        )?,
        _ => unreachable!("checked above"),
    };
    println!(
        "{scenario} {} {opt}{}: {wall:.2} s, {used} evaluations, {:.0} evaluations/s, best cost {best:.9}",
        kind.name(),
        if exact { " (exact costs)" } else { "" },
        used as f64 / wall
    );
    Ok(())
}
