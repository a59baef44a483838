//! The robust objective (`tune::robust_tuning`): its cost is the aggregate of the samples'
//! scalar-driver fitness bit for bit, whatever the thread pool or SIMD width; costs under a limit
//! are exact within it and worse than it outside; the robust constraint is the grid of the
//! uncertainty box; tunings with cut-short evaluations equal tunings with exact costs.

use tautline_control::{ControllerKind, EvalOptions, Evaluator, LaneWidth};
use tautline_hho::hho::{Hho, HhoParams};
use tautline_hho::{
    ExactCosts, Executor, IterState, Objective, Parallelism, better, better_or_equal,
};
use tautline_model::fixtures::load_scenario;
use tautline_model::scenario::Scenario;
use tautline_tune::StabilityCheck;
use tautline_tune::robust_tuning::{
    Aggregate, FitnessScale, RobustConstraint, RobustObjective, sample_evaluators, uncertainty_box,
};

const M: usize = 6;
const SEED: u64 = 617;

fn scenario() -> Scenario {
    load_scenario("unknown-delay").expect("scenario loads")
}

fn constraint(sc: &Scenario) -> RobustConstraint {
    let c = StabilityCheck {
        min_decay_rate_1_s: 0.1,
        nodes: 8,
    };
    RobustConstraint::new(
        c,
        uncertainty_box(sc, 0.1),
        sc.controller_knowledge.tau_max_s,
    )
}

/// Candidates around the cable-20m RC winner, within a factor 3 either way.
fn candidates(n: usize, seed: u64) -> Vec<f64> {
    let centre = [18.5, 13.9, 10.4, 1.35, 0.0];
    let mut state = seed;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut xs = Vec::new();
    for _ in 0..n {
        for &g in &centre {
            xs.push(g * 3f64.powf(2.0 * next() - 1.0));
        }
    }
    xs
}

#[test]
fn the_box_is_the_uncertainty_s_support() {
    let sc = scenario();
    let b = uncertainty_box(&sc, 0.1);
    assert_eq!(b.tau_s, [0.05, 0.2]);
    // Offset in [0.9, 1.1], amplitude 0.2 kept.
    assert!(
        (b.g[0] - 0.7).abs() < 1e-15 && (b.g[1] - 1.3).abs() < 1e-15,
        "{:?}",
        b.g
    );
    let c = constraint(&sc);
    assert_eq!(c.taus.len(), 3);
    assert_eq!(c.gs.len(), 5);
    assert_eq!((c.gs[0], c.gs[4]), (b.g[0], b.g[1]));
}

#[test]
fn samples_take_the_lane_kernel_and_costs_are_the_scalar_aggregate() {
    let sc = scenario();
    let nominal = Evaluator::new(&sc, EvalOptions::default()).unwrap();
    let samples = sample_evaluators(&sc, M, SEED).unwrap();
    // Delays on the step grid: every sample has a lane plan.
    for ev in &samples {
        assert!(
            ev.lane_plan().is_some(),
            "delay {}",
            ev.scenario().plant.delay_s
        );
    }
    let xs = candidates(20, 3);
    for agg in [
        Aggregate::Mean,
        Aggregate::Worst,
        Aggregate::Cvar { alpha: 0.34 },
        Aggregate::Failures,
    ] {
        // Without the constraint, so every candidate is simulated.
        let obj = RobustObjective::new(&nominal, &samples, ControllerKind::Rc, agg, None).unwrap();
        let want: Vec<f64> = xs
            .chunks_exact(5)
            .map(|x| {
                let spec = ControllerKind::Rc.spec(x).unwrap();
                let f: Vec<f64> = samples
                    .iter()
                    .map(|ev| ev.fitness_of(&mut ev.workspace(), &spec))
                    .collect();
                agg.bound(&f, M, FitnessScale::of(&sc))
            })
            .collect();
        for (par, lanes) in [
            (Parallelism::Sequential, LaneWidth::Scalar),
            (Parallelism::Rayon, LaneWidth::Auto),
            (Parallelism::Sequential, LaneWidth::Auto),
        ] {
            let obj = RobustObjective::new(&nominal, &samples, ControllerKind::Rc, agg, None)
                .unwrap()
                .with_lanes(lanes)
                .unwrap();
            let mut got = vec![0.0; want.len()];
            obj.cost_bulk(&xs, &mut got, par);
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(g.to_bits(), w.to_bits(), "{agg:?} {par:?} {lanes:?} #{k}");
            }
        }
        assert_eq!(obj.cost(&xs[..5]).to_bits(), want[0].to_bits());
        // Not a constant: the candidates differ (here one of the six samples fails them all, so
        // the worst is a failure's fitness).
        let mut v = want.clone();
        v.sort_by(f64::total_cmp);
        v.dedup();
        assert!(v.len() > want.len() / 2, "{want:?}");
    }
}

#[test]
fn costs_within_the_limits_are_exact_and_the_rest_are_worse() {
    let sc = scenario();
    let nominal = Evaluator::new(&sc, EvalOptions::default()).unwrap();
    let samples = sample_evaluators(&sc, M, SEED).unwrap();
    let xs = candidates(12, 8);
    for agg in [
        Aggregate::Mean,
        Aggregate::Worst,
        Aggregate::Cvar { alpha: 0.5 },
        Aggregate::Failures,
    ] {
        let obj = RobustObjective::new(
            &nominal,
            &samples,
            ControllerKind::Rc,
            agg,
            Some(constraint(&sc)),
        )
        .unwrap();
        let exact: Vec<f64> = xs.chunks_exact(5).map(|x| obj.cost(x)).collect();
        let mut rows = Vec::new();
        let mut limits = Vec::new();
        let mut want = Vec::new();
        for (x, &e) in xs.chunks_exact(5).zip(&exact) {
            for l in [0.5 * e, e, 1.5 * e, 0.01, 1099.0, f64::INFINITY, f64::NAN] {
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
                if better_or_equal(w, l) {
                    assert_eq!(g.to_bits(), w.to_bits(), "{agg:?} {par:?} #{k}: {g} vs {w}");
                } else {
                    assert!(better(l, g), "{agg:?} {par:?} #{k}: {g} not worse than {l}");
                    cut += usize::from(g != w);
                }
            }
            assert!(cut > 0, "{agg:?}: nothing was cut short");
        }
    }
}

#[test]
fn the_constraint_prices_a_violation_above_every_run() {
    let sc = scenario();
    let nominal = Evaluator::new(&sc, EvalOptions::default()).unwrap();
    let samples = sample_evaluators(&sc, 2, SEED).unwrap();
    let c = constraint(&sc);
    let obj = RobustObjective::new(
        &nominal,
        &samples,
        ControllerKind::Rc,
        Aggregate::Mean,
        Some(c),
    )
    .unwrap();
    let free = RobustObjective::new(
        &nominal,
        &samples,
        ControllerKind::Rc,
        Aggregate::Mean,
        None,
    )
    .unwrap();
    let xs = candidates(40, 21);
    let (mut violated, mut kept) = (0, 0);
    for x in xs.chunks_exact(5) {
        let (with, without) = (obj.cost(x), free.cost(x));
        if with > sc.fitness.j_max {
            // J_max + 1 + the excess: worse than any run.
            assert!(with >= sc.fitness.j_max + 1.0, "{with}");
            violated += 1;
        } else {
            assert_eq!(with.to_bits(), without.to_bits());
            kept += 1;
        }
    }
    assert!(violated > 0 && kept > 0, "{violated} violated, {kept} kept");
}

#[test]
fn tunings_with_cut_evaluations_equal_tunings_with_exact_costs() {
    let sc = scenario();
    let nominal = Evaluator::new(&sc, EvalOptions::default()).unwrap();
    let samples = sample_evaluators(&sc, 3, SEED).unwrap();
    let obj = RobustObjective::new(
        &nominal,
        &samples,
        ControllerKind::Rc,
        Aggregate::Worst,
        Some(constraint(&sc)),
    )
    .unwrap();
    let exact = ExactCosts(&obj);
    let trace = |o: &dyn Objective| {
        let mut v = Vec::new();
        let mut observer = |st: &IterState<'_>| {
            v.push(st.best_cost.to_bits());
            v.extend(st.best_position.iter().map(|x| x.to_bits()));
        };
        Executor::new(o, Hho::new(HhoParams::new(12, 4).seed(3).check().unwrap()))
            .parallelism(Parallelism::Rayon)
            .observer(&mut observer)
            .run()
            .unwrap();
        v
    };
    assert_eq!(trace(&obj), trace(&exact));
}

/// An RTDC candidate (a robust winner found when the constraint's box was, wrongly, the nominal
/// point) that keeps the margin 0.1 1/s at the nominal delay and coupling (abscissa -0.1047 1/s)
/// but not at the box's corner tau = 0.2 s, g = 1.3 (abscissa +0.106 1/s): the robust constraint
/// over the uncertainty box prices it as a violation, the box of the nominal scenario does not.
#[test]
fn the_constraint_covers_the_box_not_the_nominal_point() {
    let sc = scenario();
    let nominal = Evaluator::new(&sc.nominal(), EvalOptions::default()).unwrap();
    let samples = sample_evaluators(&sc, 1, SEED).unwrap();
    let x = [
        5.727145809071639,
        0.5900076549823149,
        1.5917991067311519,
        125.34957975484755,
    ];
    let with_box = |b: &Scenario| {
        let c = StabilityCheck {
            min_decay_rate_1_s: 0.1,
            nodes: 8,
        };
        let rc = RobustConstraint::new(c, uncertainty_box(b, 0.1), 0.2);
        RobustObjective::new(
            &nominal,
            &samples,
            ControllerKind::Rtdc,
            Aggregate::Mean,
            Some(rc),
        )
        .unwrap()
        .cost(&x)
    };
    assert!(with_box(&sc) > sc.fitness.j_max + 1.0);
    assert!(with_box(&sc.nominal()) < sc.fitness.j_max);
}
