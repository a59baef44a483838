//! Executor termination, observers, and the other solvers' quality on a shifted problem.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use proptest::prelude::*;
use tautline_hho::de::{De, DeParams, DeStrategy};
use tautline_hho::hho::{Hho, HhoParams};
use tautline_hho::pso::{Pso, PsoParams};
use tautline_hho::random_search::{RandomSearch, RandomSearchParams};
use tautline_hho::testfns::{Landscape, TestFunction};
use tautline_hho::{Executor, IterLog, IterState, Objective, Parallelism, TerminationReason};

fn hho(n: usize, t: usize, seed: u64) -> Hho {
    Hho::new(HhoParams::new(n, t).seed(seed).check().unwrap())
}

#[test]
fn termination_criteria() {
    let f = TestFunction::shifted(Landscape::Sphere, 4, 1).unwrap();
    // Solver schedule.
    let r = Executor::new(&f, hho(10, 7, 0)).run().unwrap().report;
    assert_eq!((r.iterations, r.reason), (7, TerminationReason::Iterations));
    // Executor iteration limit below the schedule.
    let r = Executor::new(&f, hho(10, 7, 0))
        .max_iters(3)
        .run()
        .unwrap()
        .report;
    assert_eq!((r.iterations, r.reason), (3, TerminationReason::Iterations));
    // Evaluation budget: stops at the first iteration boundary at or past it.
    let mut h = IterLog::default();
    let r = Executor::new(&f, hho(10, 100, 0))
        .max_evals(95)
        .observer(&mut h)
        .run()
        .unwrap()
        .report;
    assert_eq!(r.reason, TerminationReason::EvalBudget);
    assert!(r.evals >= 95);
    let before = h.records[h.records.len() - 2].evals;
    assert!(before < 95, "the previous iteration was still under budget");
    // Target cost (unshifted: HHO converges fast there).
    let g = TestFunction::new(Landscape::Sphere, 4).unwrap();
    let r = Executor::new(&g, hho(20, 500, 0))
        .target_cost(1e-3)
        .run()
        .unwrap()
        .report;
    assert_eq!(r.reason, TerminationReason::TargetCost);
    assert!(r.best_cost <= 1e-3 && r.iterations < 500);
    // Stop flag raised before the run: only init happens.
    let flag = Arc::new(AtomicBool::new(true));
    let r = Executor::new(&f, hho(10, 50, 0))
        .stop_flag(flag)
        .run()
        .unwrap()
        .report;
    assert_eq!(
        (r.iterations, r.evals, r.reason),
        (0, 10, TerminationReason::StopFlag)
    );
    // Bad executor settings.
    assert!(Executor::new(&f, hho(10, 5, 0)).max_evals(0).run().is_err());
    assert!(
        Executor::new(&f, hho(10, 5, 0))
            .target_cost(f64::NAN)
            .run()
            .is_err()
    );
}

#[test]
fn stop_flag_from_an_observer() {
    let f = TestFunction::new(Landscape::Ackley, 3).unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    let f2 = flag.clone();
    let mut obs = move |s: &IterState<'_>| {
        if s.iter == 4 {
            f2.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    };
    let r = Executor::new(&f, hho(10, 50, 0))
        .stop_flag(flag)
        .observer(&mut obs)
        .run()
        .unwrap();
    assert_eq!(r.report.iterations, 4);
}

#[test]
fn history_records_what_the_figures_need() {
    let f = TestFunction::shifted(Landscape::Rosenbrock, 4, 5).unwrap();
    let mut h = IterLog::default();
    let out = Executor::new(&f, hho(25, 30, 1))
        .observer(&mut h)
        .run()
        .unwrap();
    assert_eq!(h.records.len(), 31);
    for w in h.records.windows(2) {
        assert!(w[1].best_cost <= w[0].best_cost);
        assert!(w[1].evals > w[0].evals);
        assert_eq!(w[1].iter, w[0].iter + 1);
    }
    let last = h.records.last().unwrap();
    assert_eq!(last.best_cost, out.report.best_cost);
    assert_eq!(last.evals, out.report.evals);
    assert_eq!(last.best_position.len(), 4);
    assert!(last.cost_mean.unwrap() >= last.best_cost);
    let json = serde_json::to_string(&h).unwrap();
    assert!(json.contains("\"position_std\""));
}

#[test]
fn other_solvers_solve_a_shifted_sphere() {
    let f = TestFunction::shifted(Landscape::Sphere, 10, 77).unwrap();
    for seed in 0..3 {
        let de = De::new(DeParams::new(30, 400).seed(seed).check().unwrap());
        let r = Executor::new(&f, de)
            .parallelism(Parallelism::Rayon)
            .run()
            .unwrap()
            .report;
        assert!(r.best_cost < 1e-3, "de/rand seed {seed}: {}", r.best_cost);
        // DE/best/1 collapses prematurely with F = 0.5 at this population; F = 0.7 does not.
        let de = DeParams::new(30, 300)
            .seed(seed)
            .strategy(DeStrategy::Best1Bin);
        let de = De::new(de.differential_weight(0.7).check().unwrap());
        let r = Executor::new(&f, de).run().unwrap().report;
        assert!(r.best_cost < 1e-6, "de/best seed {seed}: {}", r.best_cost);
        let pso = Pso::new(PsoParams::new(30, 400).seed(seed).check().unwrap());
        let r = Executor::new(&f, pso).run().unwrap().report;
        assert!(r.best_cost < 1e-3, "pso seed {seed}: {}", r.best_cost);
        let rs = RandomSearch::new(RandomSearchParams::new(30, 400).seed(seed).check().unwrap());
        let r = Executor::new(&f, rs).run().unwrap().report;
        assert!(r.evals == 30 * 401);
        // Random search is the floor: far from the optimum in 10-D, but better than a typical point.
        assert!(
            r.best_cost > 1.0 && r.best_cost < 10.0 * 100.0 * 100.0 / 3.0,
            "{}",
            r.best_cost
        );
    }
}

#[test]
fn validation_errors_name_field_and_value() {
    let e = PsoParams::new(10, 10).seed(0);
    let e = tautline_hho::pso::PsoParams { inertia: 1.5, ..e }
        .check()
        .unwrap_err();
    assert_eq!(e.to_string(), "inertia = 1.5 must be in [0, 1)");
    let e = DeParams::new(10, 10)
        .seed(0)
        .crossover(1.1)
        .check()
        .unwrap_err();
    assert_eq!(e.to_string(), "crossover = 1.1 must be in [0, 1]");
    let e = DeParams::new(10, 10)
        .seed(0)
        .differential_weight(0.0)
        .check()
        .unwrap_err();
    assert_eq!(e.to_string(), "differential_weight = 0 must be in (0, 2]");
    let e = RandomSearchParams::new(0, 10).seed(0).check().unwrap_err();
    assert_eq!(e.to_string(), "population = 0 must be >= 1");
    assert_eq!(
        HhoParams::new(4, 0)
            .seed(0)
            .check()
            .unwrap_err()
            .to_string(),
        "iterations = 0 must be >= 1"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Invariants for any seed and small sizes: hawks stay in the box, the best is the true cost
    /// of the best position and never worsens, the evaluation formula holds.
    #[test]
    fn hho_invariants(seed in any::<u64>(), n in 2usize..20, t in 1usize..15, kind in 0usize..4, shifted in any::<bool>()) {
        let kind = Landscape::ALL[kind];
        let f = if shifted { TestFunction::shifted(kind, 3, seed ^ 1).unwrap() } else { TestFunction::new(kind, 3).unwrap() };
        let b = f.bounds().clone();
        let mut prev = f64::INFINITY;
        let mut ok = true;
        let mut obs = |s: &IterState<'_>| {
            ok &= s.positions.chunks(3).all(|x| b.contains(x));
            ok &= s.best_cost <= prev;
            ok &= f.cost(s.best_position).to_bits() == s.best_cost.to_bits();
            prev = s.best_cost;
        };
        let out = Executor::new(&f, hho(n, t, seed)).observer(&mut obs).run().unwrap();
        prop_assert!(ok);
        prop_assert_eq!(out.report.evals, out.solver.stats().evals_expected(n as u64));
    }
}
