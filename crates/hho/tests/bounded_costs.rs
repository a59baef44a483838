//! `Objective::cost_bulk_below`: a solver run on an objective that cuts evaluations short at the
//! limits is bit-identical to the same run with exact costs (`ExactCosts`), for every solver and
//! HHO variant, and the cutting really happens (so the comparison can fail).

use std::sync::atomic::{AtomicU64, Ordering};

use tautline_hho::de::{De, DeParams, DeStrategy};
use tautline_hho::hho::{Hho, HhoParams, LevyScale, UpdateMode};
use tautline_hho::pso::{Pso, PsoParams};
use tautline_hho::random_search::{RandomSearch, RandomSearchParams};
use tautline_hho::{
    Bounds, ExactCosts, Executor, IterState, Objective, Parallelism, Solver, better,
    better_or_equal,
};

/// A shifted, weighted sphere summed term by term; `cost_bulk_below` stops adding terms once
/// the partial sum passes the limit and returns that partial sum (a lower bound of the cost that
/// is worse than the limit), the way the tuner stops a simulation.
struct Truncating {
    bounds: Bounds,
    cut: AtomicU64,
    exact: AtomicU64,
}

impl Truncating {
    fn new(dim: usize) -> Self {
        Self {
            bounds: Bounds::uniform(dim, -5.0, 5.0).unwrap(),
            cut: AtomicU64::new(0),
            exact: AtomicU64::new(0),
        }
    }
    fn partial(x: &[f64], limit: f64) -> (f64, bool) {
        let mut s = 0.0;
        for (j, v) in x.iter().enumerate() {
            let d = v - 0.3 * j as f64 - 0.1;
            s += (1.0 + j as f64) * d * d + 0.01 * (3.0 * v).sin().abs();
            if limit.is_finite() && s > limit {
                return (s, true);
            }
        }
        (s, false)
    }
}

impl Objective for Truncating {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn cost(&self, x: &[f64]) -> f64 {
        Self::partial(x, f64::INFINITY).0
    }
    fn cost_bulk_below(&self, xs: &[f64], limits: &[f64], out: &mut [f64], _par: Parallelism) {
        let d = self.dim();
        for ((x, &l), o) in xs.chunks_exact(d).zip(limits).zip(out.iter_mut()) {
            let (c, cut) = Self::partial(x, l);
            let counter = if cut { &self.cut } else { &self.exact };
            counter.fetch_add(1, Ordering::Relaxed);
            *o = c;
        }
    }
}

/// Every iteration's evaluations, best cost and best position, as bits.
fn trace<S: Solver>(obj: &dyn Objective, solver: S) -> Vec<u64> {
    let mut v = Vec::new();
    let mut observer = |st: &IterState<'_>| {
        v.push(st.iter as u64);
        v.push(st.evals);
        v.push(st.best_cost.to_bits());
        v.extend(st.best_position.iter().map(|x| x.to_bits()));
        v.extend(st.positions.iter().map(|x| x.to_bits()));
    };
    let out = Executor::new(obj, solver)
        .parallelism(Parallelism::Sequential)
        .observer(&mut observer)
        .run()
        .unwrap();
    v.push(out.report.evals);
    v.push(out.report.best_cost.to_bits());
    v
}

fn check_same<S: Solver>(name: &str, make: impl Fn() -> S) {
    let bounded = Truncating::new(6);
    let a = trace(&bounded, make());
    let exact = ExactCosts(Truncating::new(6));
    let b = trace(&exact, make());
    assert_eq!(a, b, "{name}: cut evaluations changed the run");
    let cut = bounded.cut.load(Ordering::Relaxed);
    let total = cut + bounded.exact.load(Ordering::Relaxed);
    assert!(cut > total / 10, "{name}: only {cut} of {total} cut short");
    assert_eq!(exact.0.cut.load(Ordering::Relaxed), 0, "{name}");
}

#[test]
fn hho_variants_are_unchanged_by_cut_evaluations() {
    for (update, reuse) in [
        (UpdateMode::Snapshot, true),
        (UpdateMode::Snapshot, false),
        (UpdateMode::InPlace, true),
        (UpdateMode::InPlace, false),
    ] {
        for scale in [LevyScale::Paper, LevyScale::AuthorsCode] {
            let make = || {
                Hho::new(
                    HhoParams::new(40, 30)
                        .seed(7)
                        .levy_scale(scale)
                        .update(update)
                        .reuse_dive_costs(reuse)
                        .check()
                        .unwrap(),
                )
            };
            check_same(&format!("hho {update:?} reuse={reuse} {scale:?}"), make);
            // The case counts too.
            let s1 = {
                let o = Truncating::new(6);
                *Executor::new(&o, make()).run().unwrap().solver.stats()
            };
            let s2 = {
                let o = ExactCosts(Truncating::new(6));
                *Executor::new(&o, make()).run().unwrap().solver.stats()
            };
            assert_eq!(s1, s2);
        }
    }
}

#[test]
fn de_pso_random_search_are_unchanged_by_cut_evaluations() {
    for strategy in [DeStrategy::Rand1Bin, DeStrategy::Best1Bin] {
        check_same(&format!("de {strategy:?}"), || {
            De::new(
                DeParams::new(30, 40)
                    .seed(3)
                    .strategy(strategy)
                    .check()
                    .unwrap(),
            )
        });
    }
    check_same("pso", || {
        Pso::new(PsoParams::new(30, 40).seed(5).check().unwrap())
    });
    check_same("random search", || {
        RandomSearch::new(RandomSearchParams::new(30, 40).seed(9).check().unwrap())
    });
}

#[test]
fn the_test_objective_keeps_the_contract() {
    // What the solvers rely on, checked on the test objective itself.
    let o = Truncating::new(6);
    let mut k = 0u64;
    for i in 0..2000u64 {
        let x: Vec<f64> = (0..6)
            .map(|j| ((i * 7 + j * 13) as f64 * 0.618).sin() * 5.0)
            .collect();
        let limit = match i % 4 {
            0 => f64::INFINITY,
            1 => f64::NAN,
            _ => (i % 97) as f64 * 0.5,
        };
        let exact = o.cost(&x);
        let mut out = [0.0];
        o.cost_bulk_below(&x, &[limit], &mut out, Parallelism::Sequential);
        if better_or_equal(exact, limit) {
            assert_eq!(out[0].to_bits(), exact.to_bits());
        } else {
            assert!(better(limit, out[0]) && out[0] <= exact);
            k += 1;
        }
    }
    assert!(k > 100);
}
