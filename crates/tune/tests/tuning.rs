//! Small seeded tunings: deterministic across thread counts, histories non-increasing, evaluation
//! counts exact, Table 2 iterations recorded.

use tautline_control::{ControllerKind, EvalOptions, Evaluator};
use tautline_hho::Parallelism;
use tautline_model::fixtures::load_scenario;
use tautline_tune::{Optimizer, StabilityCheck, TuningConfig, tune};

fn evaluator(name: &str) -> Evaluator {
    let sc = load_scenario(name).expect("scenario loads");
    Evaluator::new(&sc, EvalOptions::default()).expect("evaluator")
}

fn config(kind: ControllerKind, optimizer: Optimizer, par: Parallelism) -> TuningConfig {
    TuningConfig {
        controller: kind,
        optimizer,
        population: 12,
        iterations: 4,
        seed: 617,
        max_evals: None,
        guub_weight: 0.0,
        stability: None,
        parallelism: par,
        lanes: tautline_control::LaneWidth::Auto,
    }
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn seeded_tuning_is_bit_identical_across_thread_counts() {
    let ev = evaluator("table2");
    let run = |threads: usize, par: Parallelism| {
        let cfg = config(ControllerKind::Rtdc, Optimizer::Hho, par);
        in_pool(threads, || tune(&ev, &cfg, &mut |_| {}).unwrap())
    };
    let a = run(1, Parallelism::Sequential);
    let b = run(2, Parallelism::Rayon);
    let c = run(5, Parallelism::Rayon);
    for other in [&b, &c] {
        assert_eq!(a.evaluations, other.evaluations);
        assert_eq!(a.best_cost.to_bits(), other.best_cost.to_bits());
        let bits = |v: &Vec<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.best_position), bits(&other.best_position));
        for (ra, rb) in a.history.iter().zip(&other.history) {
            assert_eq!(ra.best_cost.to_bits(), rb.best_cost.to_bits());
        }
    }
}

#[test]
fn histories_are_non_increasing_and_table2_keys_present() {
    let ev = evaluator("table2");
    for (kind, opt) in [
        (ControllerKind::Rtdc, Optimizer::Hho),
        (ControllerKind::Rc, Optimizer::Hho),
        (ControllerKind::Rc, Optimizer::De),
        (ControllerKind::Rtdc, Optimizer::Pso),
    ] {
        let r = tune(&ev, &config(kind, opt, Parallelism::Rayon), &mut |_| {}).unwrap();
        assert_eq!(r.history.len(), 5, "init + 4 iterations");
        for w in r.history.windows(2) {
            assert!(w[1].best_cost <= w[0].best_cost, "{kind:?} {opt:?}: {w:?}");
        }
        assert!(r.fitness_at_iteration.contains_key("1"));
        assert!(
            !r.fitness_at_iteration.contains_key("50"),
            "only 4 iterations ran"
        );
        assert_eq!(r.best_params.len(), kind.param_names().len());
        assert!(r.best_cost.is_finite());
        assert_eq!(r.history.last().unwrap().evals, r.evaluations);
    }
}

#[test]
fn de_spends_exactly_population_times_iterations_plus_one() {
    let ev = evaluator("table2");
    let r = tune(
        &ev,
        &config(ControllerKind::Rc, Optimizer::De, Parallelism::Rayon),
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(r.evaluations, 12 * 5);
}

#[test]
fn the_stability_constraint_ranks_unstable_loops_after_every_feasible_one() {
    let ev = evaluator("cable-20m");
    let sigma = 0.1; // cable-20m's min_decay_rate_1_s
    let c = Some(StabilityCheck {
        min_decay_rate_1_s: sigma,
        nodes: 8,
    });
    let obj = tautline_tune::TuningObjective::new(&ev, ControllerKind::Rtdc, 0.0, c).unwrap();
    let free = tautline_tune::TuningObjective::new(&ev, ControllerKind::Rtdc, 0.0, None).unwrap();
    let mut ws = ev.workspace();
    // Bounded over 10 s with a better fitness (0.0048) than the stable one below, but its
    // linearised loop is unstable (spectral abscissa +0.06 1/s).
    let unstable = [10.0, 3.0, 2.0, 300.0];
    // Stable with decay rate 0.102 > sigma (fitness 0.0127).
    let stable = [6.0, 1.1, 0.0, 413.0];
    let pu = obj.parts(&mut ws, &unstable);
    let ps = obj.parts(&mut ws, &stable);
    assert!(pu.fitness < ps.fitness, "{} vs {}", pu.fitness, ps.fitness);
    assert!(pu.constraint_violated);
    assert!(pu.spectral_abscissa.unwrap() > 0.0);
    assert!(pu.cost > 1200.0, "violating cost {}", pu.cost);
    assert!(!ps.constraint_violated);
    assert!(ps.spectral_abscissa.unwrap() < -sigma);
    assert_eq!(ps.cost.to_bits(), ps.fitness.to_bits());
    // Without the constraint the unstable loop wins.
    assert!(free.parts(&mut ws, &unstable).cost < free.parts(&mut ws, &stable).cost);
    // A seeded constrained tuning reports a winner whose cost parts are consistent.
    let mut cfg = config(ControllerKind::Rc, Optimizer::Hho, Parallelism::Rayon);
    cfg.stability = c;
    let r = tune(&ev, &cfg, &mut |_| {}).unwrap();
    let parts = obj_rc(&ev, c).parts(&mut ws, &r.best_position);
    assert_eq!(parts.cost.to_bits(), r.best_cost.to_bits());
    if parts.cost < 1100.0 {
        assert!(!parts.constraint_violated && parts.spectral_abscissa.unwrap() < -sigma);
    }
}

fn obj_rc(ev: &Evaluator, c: Option<StabilityCheck>) -> tautline_tune::TuningObjective<'_> {
    tautline_tune::TuningObjective::new(ev, ControllerKind::Rc, 0.0, c).unwrap()
}

/// The tuner's cheap stability check (8 collocation nodes, one refined root) against the full
/// analysis (32 nodes) on random loops across the search boxes: same spectral abscissa.
#[test]
fn cheap_constraint_check_agrees_with_the_full_analysis() {
    use tautline_stability::{RootOptions, spectral_abscissa};
    let scenarios = [
        load_scenario("cable-20m").unwrap(),
        load_scenario("table2").unwrap(),
    ];
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..40 {
        let sc = &scenarios[i % 4 / 2];
        let (kind, gains) = if i % 2 == 0 {
            let g = vec![
                10f64.powf(3.0 * rnd() - 1.0),
                10f64.powf(3.0 * rnd() - 1.0),
                10f64.powf(3.0 * rnd() - 1.0),
                10f64.powf(3.0 * rnd()),
            ];
            (ControllerKind::Rtdc, g)
        } else {
            let g = vec![
                100.0 * rnd(),
                100.0 * rnd(),
                100.0 * rnd(),
                100.0 * rnd(),
                rnd(),
            ];
            (ControllerKind::Rc, g)
        };
        let spec = kind.spec(&gains).unwrap();
        let lp = tautline_tune::objective::linear_loop(sc, &spec).unwrap();
        let cheap = RootOptions {
            nodes: 8,
            max_roots: 1,
            ..RootOptions::default()
        };
        let full = RootOptions {
            nodes: 32,
            ..RootOptions::default()
        };
        let a = spectral_abscissa(&lp, &cheap).unwrap();
        let b = spectral_abscissa(&lp, &full).unwrap();
        assert!(
            (a - b).abs() <= 1e-9 * (1.0 + b.abs()),
            "{kind:?} {gains:?}: {a} vs {b}"
        );
    }
}

/// `cost_bulk` (lane kernel, count-based constraint) equals `cost` (scalar driver, same constraint
/// logic) candidate for candidate, at every lane width, with the constraint on and off.
#[test]
fn bulk_costs_equal_single_costs_at_every_lane_width() {
    use tautline_control::LaneWidth;
    use tautline_hho::Objective;
    let mut state = 99u64;
    let mut next = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for (name, constrained) in [("cable-20m", true), ("table2", false)] {
        let ev = evaluator(name);
        let c = constrained.then_some(StabilityCheck {
            min_decay_rate_1_s: 0.1,
            nodes: 8,
        });
        for (kind, centre) in [
            (ControllerKind::Rtdc, vec![6.0, 1.1, 0.5, 413.0]),
            (ControllerKind::Rc, vec![18.5, 13.9, 10.4, 1.35, 0.0]),
        ] {
            // Around a good gain set (most runs bounded, so the constraint is exercised), with
            // some failing and some at the box edge (K2 = 0: the algebraic RC).
            let d = centre.len();
            let mut xs = Vec::new();
            for j in 0..48 {
                for (p, &g) in centre.iter().enumerate() {
                    let f = 10f64.powf(1.2 * next() - 0.6);
                    xs.push(if j % 7 == 0 && p == d - 1 { 0.0 } else { g * f });
                }
            }
            let single: Vec<f64> = {
                let obj = tautline_tune::TuningObjective::new(&ev, kind, 0.0, c).unwrap();
                xs.chunks_exact(d).map(|x| obj.cost(x)).collect()
            };
            let (mut violated, mut bounded) = (0, 0);
            for s in &single {
                if *s > 1200.0 {
                    violated += 1;
                } else if *s < 1100.0 {
                    bounded += 1;
                }
            }
            assert!(bounded > 5, "{name} {kind:?}: only {bounded} bounded");
            if constrained {
                assert!(violated > 0, "{name} {kind:?}: no violating candidate");
            }
            for width in [
                LaneWidth::Scalar,
                LaneWidth::Avx2,
                LaneWidth::Avx512,
                LaneWidth::Auto,
            ] {
                let Ok(obj) = tautline_tune::TuningObjective::new(&ev, kind, 0.0, c)
                    .unwrap()
                    .with_lanes(width)
                else {
                    continue;
                };
                for par in [Parallelism::Sequential, Parallelism::Rayon] {
                    let mut bulk = vec![0.0; single.len()];
                    obj.cost_bulk(&xs, &mut bulk, par);
                    for (j, (b, s)) in bulk.iter().zip(&single).enumerate() {
                        assert!(
                            b == s,
                            "{name} {kind:?} {width:?} {par:?} candidate {j}: bulk {b} vs single {s}"
                        );
                    }
                }
            }
        }
    }
}
