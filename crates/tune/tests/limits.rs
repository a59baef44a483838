//! `TuningObjective::cost_bulk_below`: costs within the limits are exact, the others are worse
//! than their limits, and a tuning with cut-short evaluations is bit-identical to one with exact
//! costs (`ExactCosts`).

use proptest::prelude::*;
use tautline_control::{ControllerKind, EvalOptions, Evaluator};
use tautline_hho::de::{De, DeParams};
use tautline_hho::hho::{Hho, HhoParams};
use tautline_hho::pso::{Pso, PsoParams};
use tautline_hho::{
    ExactCosts, Executor, IterState, Objective, Parallelism, Solver, better, better_or_equal,
};
use tautline_model::fixtures::load_scenario;
use tautline_tune::{StabilityCheck, TuningObjective, sum_cap};

fn evaluator(name: &str) -> Evaluator {
    let sc = load_scenario(name).expect("scenario loads");
    Evaluator::new(&sc, EvalOptions::default()).expect("evaluator")
}

fn constraint() -> Option<StabilityCheck> {
    Some(StabilityCheck {
        min_decay_rate_1_s: 0.1,
        nodes: 8,
    })
}

/// Candidates around a good gain set, within a factor 4 either way (some fail, some break the
/// constraint, K2 = 0 at the box edge now and then).
fn candidates(kind: ControllerKind, n: usize, seed: u64) -> Vec<f64> {
    let centre: &[f64] = match kind {
        ControllerKind::Rtdc => &[6.0, 1.1, 0.5, 413.0],
        ControllerKind::Rc => &[18.5, 13.9, 10.4, 1.35, 0.0],
    };
    let mut state = seed;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let d = centre.len();
    let mut xs = Vec::new();
    for j in 0..n {
        for (p, &g) in centre.iter().enumerate() {
            let f = 10f64.powf(1.2 * next() - 0.6);
            xs.push(if j % 7 == 0 && p == d - 1 { 0.0 } else { g * f });
        }
    }
    xs
}

#[test]
fn costs_within_the_limits_are_exact_and_the_rest_are_worse() {
    for (name, c) in [("cable-20m", constraint()), ("table2", None)] {
        let ev = evaluator(name);
        for guub_weight in [0.0, 0.05] {
            for kind in [ControllerKind::Rtdc, ControllerKind::Rc] {
                let obj = TuningObjective::new(&ev, kind, guub_weight, c).unwrap();
                let d = obj.dim();
                let xs = candidates(kind, 24, 5);
                let exact: Vec<f64> = xs.chunks_exact(d).map(|x| obj.cost(x)).collect();
                let median = {
                    let mut v: Vec<f64> = exact.iter().copied().filter(|c| *c < 100.0).collect();
                    v.sort_by(f64::total_cmp);
                    v[v.len() / 2]
                };
                // Each candidate against limits around its own cost and around the median.
                let mut rows = Vec::new();
                let mut limits = Vec::new();
                let mut want = Vec::new();
                for (x, &e) in xs.chunks_exact(d).zip(&exact) {
                    for l in [
                        0.5 * e,
                        e,
                        1.5 * e,
                        median,
                        0.0,
                        1099.0,
                        f64::INFINITY,
                        f64::NAN,
                    ] {
                        rows.extend_from_slice(x);
                        limits.push(l);
                        want.push(e);
                    }
                }
                for par in [Parallelism::Sequential, Parallelism::Rayon] {
                    let mut got = vec![0.0; want.len()];
                    obj.cost_bulk_below(&rows, &limits, &mut got, par);
                    let mut cut = 0;
                    for (k, ((&g, &w), &l)) in got.iter().zip(&want).zip(&limits).enumerate() {
                        let label = format!("{name} w={guub_weight} {kind:?} {par:?} #{k}");
                        if better_or_equal(w, l) {
                            assert_eq!(g.to_bits(), w.to_bits(), "{label}: {g} vs exact {w}");
                        } else {
                            assert!(better(l, g), "{label}: {g} not worse than limit {l}");
                            if g != w {
                                cut += 1;
                            }
                        }
                    }
                    assert!(cut > want.len() / 10, "{name} {kind:?}: only {cut} cut");
                }
            }
        }
    }
}

fn trace<S: Solver>(obj: &dyn Objective, solver: S) -> Vec<u64> {
    let mut v = Vec::new();
    let mut observer = |st: &IterState<'_>| {
        v.push(st.evals);
        v.push(st.best_cost.to_bits());
        v.extend(st.best_position.iter().map(|x| x.to_bits()));
        v.extend(st.positions.iter().map(|x| x.to_bits()));
    };
    Executor::new(obj, solver)
        .parallelism(Parallelism::Rayon)
        .observer(&mut observer)
        .run()
        .unwrap();
    v
}

#[test]
fn tunings_with_cut_evaluations_equal_tunings_with_exact_costs() {
    let ev = evaluator("cable-20m");
    for kind in [ControllerKind::Rtdc, ControllerKind::Rc] {
        let obj = TuningObjective::new(&ev, kind, 0.0, constraint()).unwrap();
        let exact = ExactCosts(&obj);
        let (n, t) = (24, 6);
        let hho = || Hho::new(HhoParams::new(n, t).seed(11).check().unwrap());
        assert_eq!(trace(&obj, hho()), trace(&exact, hho()), "{kind:?} hho");
        let stats = |o: &dyn Objective| *Executor::new(o, hho()).run().unwrap().solver.stats();
        assert_eq!(stats(&obj), stats(&exact), "{kind:?} hho case counts");
        let de = || De::new(DeParams::new(n, t).seed(12).check().unwrap());
        assert_eq!(trace(&obj, de()), trace(&exact, de()), "{kind:?} de");
        let pso = || Pso::new(PsoParams::new(n, t).seed(13).check().unwrap());
        assert_eq!(trace(&obj, pso()), trace(&exact, pso()), "{kind:?} pso");
    }
}

proptest! {
    /// `sum_cap(limit, added)` splits the sums exactly: `P > cap` if and only if
    /// `P + added > limit` in floating point.
    #[test]
    fn sum_cap_is_the_exact_split(
        limit in 0.0f64..2.0,
        added in 0.0f64..3.0,
        frac in -0.1f64..1.1,
        ulps in -4i64..4,
    ) {
        let cap = sum_cap(limit, added);
        prop_assume!(cap.is_finite());
        let mut p = (cap.abs() * frac).max(0.0);
        if ulps != 0 {
            p = cap;
            for _ in 0..ulps.unsigned_abs() {
                p = if ulps > 0 { p.next_up() } else { p.next_down() };
            }
        }
        prop_assert_eq!(p > cap, p + added > limit, "p {} cap {}", p, cap);
    }
}

proptest! {
    /// The split is found even when the penalty dominates the cost (the ulps of `limit` and of
    /// `limit - added` far apart).
    #[test]
    fn sum_cap_is_found_when_the_penalty_dominates(
        added in 1.0f64..1e4,
        delta in 1e-9f64..10.0,
        frac in 0.0f64..1.0,
    ) {
        let limit = added + delta;
        let cap = sum_cap(limit, added);
        prop_assert!(cap.is_finite(), "no cap for limit {} added {}", limit, added);
        prop_assert!(cap + added <= limit);
        prop_assert!(cap.next_up() + added > limit);
        let p = cap * frac;
        prop_assert_eq!(p > cap, p + added > limit);
    }
}

#[test]
fn sum_cap_examples() {
    assert!(sum_cap(10.05, 10.0).is_finite());
    assert!(sum_cap(100.01, 100.0).is_finite());
    assert_eq!(sum_cap(1.0, 0.0), 1.0);
    assert!(sum_cap(f64::INFINITY, 1.0).is_infinite());
    assert!(sum_cap(1.0, f64::NAN).is_infinite());
    // A penalty above the limit: every fitness (>= 0) loses.
    let c = sum_cap(1.0, 5.0);
    assert!(c < 0.0 && c + 5.0 <= 1.0 && c.next_up() + 5.0 > 1.0);
}
