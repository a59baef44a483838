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
use tautline_hho::hho::{Hho, HhoParams, LevyScale};
use tautline_hho::pso::{Pso, PsoParams};
use tautline_hho::{ExactCosts, Executor, Objective, Parallelism, Solver};
use tautline_model::fixtures::load_scenario;
use tautline_tune::{StabilityConstraint, TuningObjective};

fn run<S: Solver>(obj: &dyn Objective, solver: S, evals: Option<u64>) -> (f64, u64, f64) {
    let t0 = Instant::now();
    let mut ex = Executor::new(obj, solver).parallelism(Parallelism::Rayon);
    if let Some(m) = evals {
        ex = ex.max_evals(m).max_iters(usize::MAX / 2);
    }
    let out = ex.run().expect("run");
    (
        t0.elapsed().as_secs_f64(),
        out.report.evals,
        out.report.best_cost,
    )
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: tune_one <scenario> <rtdc|rc> <hho|hho-code|de|pso> [--exact] [--evals N]";
    let [scenario, kind, opt] = [0, 1, 2].map(|k| args.get(k).cloned().expect(usage));
    let exact = args.iter().any(|a| a == "--exact");
    let evals = args
        .iter()
        .position(|a| a == "--evals")
        .map(|k| args[k + 1].parse::<u64>().expect("--evals N"));
    let sc = load_scenario(&scenario).expect("scenario");
    let ev = Evaluator::new(&sc, EvalOptions::default()).expect("evaluator");
    let kind = match kind.as_str() {
        "rtdc" => ControllerKind::Rtdc,
        "rc" => ControllerKind::Rc,
        _ => panic!("{usage}"),
    };
    let constraint = StabilityConstraint::of_scenario(&sc, 8);
    let obj = TuningObjective::new(&ev, kind, sc.tuning.guub_penalty_weight, constraint)
        .expect("objective");
    let wrapped = ExactCosts(&obj);
    let o: &dyn Objective = if exact { &wrapped } else { &obj };
    let (n, t, seed) = (sc.tuning.population, sc.tuning.iterations, sc.tuning.seed);
    // The comparison optimisers get the HHO run's budget in reproduce; --evals sets it here.
    let (wall, used, best) = match opt.as_str() {
        "hho" => run(
            o,
            Hho::new(HhoParams::new(n, t).seed(seed).check().unwrap()),
            evals,
        ),
        "hho-code" => run(
            o,
            Hho::new(
                HhoParams::new(n, t)
                    .seed(seed)
                    .levy_scale(LevyScale::AuthorsCode)
                    .check()
                    .unwrap(),
            ),
            evals,
        ),
        "de" => run(
            o,
            De::new(DeParams::new(n, t + 40).seed(seed).check().unwrap()),
            evals.or(Some(130_000)),
        ),
        "pso" => run(
            o,
            Pso::new(PsoParams::new(n, t + 40).seed(seed).check().unwrap()),
            evals.or(Some(130_000)),
        ),
        _ => panic!("{usage}"),
    };
    println!(
        "{scenario} {} {opt}{}: {wall:.2} s, {used} evaluations, {:.0} evaluations/s, best cost {best:.9}",
        kind.name(),
        if exact { " (exact costs)" } else { "" },
        used as f64 / wall
    );
}
