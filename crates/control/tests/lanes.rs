//! The lane-batched fitness equals the scalar driver's, candidate for candidate, at every lane
//! width this CPU has: same arithmetic in the same order, so the values are equal bit for bit
//! (identity, not merely agreement to 1e-12 relative).

mod common;

use common::widths;
use tautline_control::{ControllerKind, ControllerSpec, EvalOptions, Evaluator, LaneWidth};
use tautline_model::fixtures::load_scenario;

/// A deterministic spread of candidates over the tuner's boxes: uniform, log-uniform (small gains
/// matter), the box corners and a few known gain sets.
fn candidates(kind: ControllerKind, n: usize) -> Vec<ControllerSpec> {
    let hi: &[f64] = match kind {
        ControllerKind::Rtdc => &[100.0, 100.0, 100.0, 1000.0],
        ControllerKind::Rc => &[100.0, 100.0, 100.0, 100.0, 1.0],
    };
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = Vec::new();
    let known: &[&[f64]] = match kind {
        ControllerKind::Rtdc => &[
            &[5.0, 1.0, 1.0, 200.0],
            &[0.0; 4],
            &[100.0, 100.0, 100.0, 1000.0],
        ],
        ControllerKind::Rc => &[
            &[1.0, 0.3, 1.0, 2.0, 0.01],
            &[0.0, 0.0, 0.0, 0.0, 1.0],
            &[100.0, 100.0, 100.0, 100.0, 1.0],
        ],
    };
    for k in known {
        out.push(kind.spec(k).unwrap());
    }
    while out.len() < n {
        let v: Vec<f64> = if out.len() % 2 == 0 {
            hi.iter()
                .map(|&b| {
                    let r = next();
                    if next() < 0.5 {
                        r * b
                    } else {
                        b * 10f64.powf(-6.0 * r)
                    }
                })
                .collect()
        } else {
            // Around the first known (completing) gain set, within a factor 10 either way.
            known[0]
                .iter()
                .zip(hi)
                .map(|(&g, &b)| (g * 10f64.powf(2.0 * next() - 1.0)).min(b))
                .collect()
        };
        let mut v = v;
        // The tuner clamps to the box: K2 = 0 (the algebraic RC) is common.
        if kind == ControllerKind::Rc && out.len() % 5 == 0 {
            v[4] = 0.0;
        }
        out.push(kind.spec(&v).unwrap());
    }
    out
}

#[test]
fn batch_equals_scalar_driver_in_both_scenarios() {
    for name in ["table2", "cable-20m"] {
        let sc = load_scenario(name).unwrap();
        let ev = Evaluator::new(&sc, EvalOptions::default()).unwrap();
        let mut ws = ev.workspace();
        assert!(ev.lane_plan().is_some(), "{name}: the kernel should apply");
        for kind in [ControllerKind::Rtdc, ControllerKind::Rc] {
            let specs = candidates(kind, 101);
            let want: Vec<f64> = specs.iter().map(|s| ev.fitness_of(&mut ws, s)).collect();
            let (mut failed, mut completed) = (0, 0);
            for f in &want {
                if *f >= 1000.0 {
                    failed += 1
                } else {
                    completed += 1
                }
            }
            assert!(
                failed > 3 && completed > 3,
                "{name} {kind:?}: a poor spread ({failed} failed, {completed} completed)"
            );
            for width in widths() {
                let mut got = vec![f64::NAN; specs.len()];
                let stats = ev.fitness_batch(&mut ws, &specs, &mut got, width).unwrap();
                assert_eq!(
                    stats.lane_candidates + stats.scalar_candidates + stats.failed_at_start,
                    specs.len()
                );
                assert!(stats.lane_candidates > 0);
                for (j, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        g.to_bits() == w.to_bits(),
                        "{name} {kind:?} {width:?} candidate {j} {:?}: batch {g} vs scalar {w}",
                        specs[j]
                    );
                }
            }
        }
    }
}

#[test]
fn the_sampled_model_falls_back_to_the_scalar_driver() {
    let sc = load_scenario("table2").unwrap();
    let ev = Evaluator::new(&sc, EvalOptions::default()).unwrap();
    let mut ws = ev.workspace();
    let specs = vec![
        ControllerKind::Rc.spec(&[1.0, 0.3, 1.0, 2.0, 0.0]).unwrap(),
        ControllerKind::Rc
            .spec(&[1.0, 0.3, 1.0, 2.0, 0.01])
            .unwrap(),
    ];
    let mut got = vec![0.0; 2];
    let st = ev
        .fitness_batch(&mut ws, &specs, &mut got, LaneWidth::Auto)
        .unwrap();
    assert_eq!((st.scalar_candidates, st.lane_candidates), (0, 2));
    for (g, s) in got.iter().zip(&specs) {
        assert_eq!(g.to_bits(), ev.fitness_of(&mut ws, s).to_bits());
    }
    let ev = Evaluator::new(
        &sc,
        EvalOptions {
            sampling_period_s: Some(0.01),
            x0_m: None,
        },
    )
    .unwrap();
    let mut ws = ev.workspace();
    let st = ev
        .fitness_batch(&mut ws, &specs, &mut got, LaneWidth::Auto)
        .unwrap();
    assert_eq!((st.scalar_candidates, st.lane_candidates), (2, 0));
    let mut short = vec![0.0; 1];
    let err = ev
        .fitness_batch(&mut ws, &specs, &mut short, LaneWidth::Auto)
        .unwrap_err();
    assert!(err.to_string().contains("2 specs but 1"), "{err}");
    assert!(
        LaneWidth::parse("avx3")
            .unwrap_err()
            .to_string()
            .contains("avx3")
    );
}

/// Edge shapes: a one-step delay under a long window, an unlimited cable, and runs that fail at
/// t = 0; the batch still equals the scalar driver.
#[test]
fn batch_equals_scalar_driver_at_the_edges() {
    use tautline_model::scenario::TensionLimit;
    let base = load_scenario("table2").unwrap();
    let mut one_step = base.params().clone();
    one_step.plant.delay_s = 0.001;
    one_step.controller_knowledge.tau_max_s = 0.5;
    let mut unlimited = base.params().clone();
    unlimited.cable.limit = TensionLimit::Unlimited;
    let cases = [
        ("tau = h", one_step.check().unwrap(), None),
        ("unlimited", unlimited.check().unwrap(), None),
        ("x0 = 6 m", base.clone(), Some(6.0)),
    ];
    for (label, sc, x0) in cases {
        let ev = Evaluator::new(
            &sc,
            EvalOptions {
                sampling_period_s: None,
                x0_m: x0,
            },
        )
        .unwrap();
        let mut ws = ev.workspace();
        assert!(ev.lane_plan().is_some(), "{label}: the kernel should apply");
        for kind in [ControllerKind::Rtdc, ControllerKind::Rc] {
            let specs = candidates(kind, 41);
            let want: Vec<f64> = specs.iter().map(|s| ev.fitness_of(&mut ws, s)).collect();
            for width in widths() {
                let mut got = vec![f64::NAN; specs.len()];
                let st = ev.fitness_batch(&mut ws, &specs, &mut got, width).unwrap();
                assert_eq!(
                    st.lane_candidates + st.failed_at_start,
                    specs.len(),
                    "{label}"
                );
                if x0.is_some() {
                    assert_eq!(st.failed_at_start, specs.len(), "{label}");
                }
                for (j, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        g.to_bits() == w.to_bits(),
                        "{label} {kind:?} {width:?} candidate {j}: batch {g} vs scalar {w}"
                    );
                }
            }
        }
    }
}

/// Fitness caps: the capped batch equals the capped scalar driver bit for bit, and both keep the
/// contract of `fitness_capped_of` (exact up to the cap; above it a value over the cap that
/// bounds the fitness from below).
#[test]
fn capped_batch_equals_capped_scalar_driver() {
    for name in ["table2", "cable-20m"] {
        let sc = load_scenario(name).unwrap();
        let ev = Evaluator::new(&sc, EvalOptions::default()).unwrap();
        let f = &sc.fitness;
        let failed_from = f.j_max - f.k_error * sc.time.horizon_s;
        let mut ws = ev.workspace();
        for kind in [ControllerKind::Rtdc, ControllerKind::Rc] {
            let specs = candidates(kind, 60);
            let exact: Vec<f64> = specs.iter().map(|s| ev.fitness_of(&mut ws, s)).collect();
            // Caps around each run's own fitness and around a typical good fitness.
            let mut all_specs = Vec::new();
            let mut caps = Vec::new();
            for (s, &e) in specs.iter().zip(&exact) {
                for c in [
                    0.0,
                    0.3 * e,
                    0.99 * e,
                    e,
                    1.01 * e,
                    0.01,
                    f64::INFINITY,
                    f64::NAN,
                    f64::NEG_INFINITY,
                ] {
                    all_specs.push(*s);
                    caps.push(c);
                }
            }
            let want: Vec<f64> = all_specs
                .iter()
                .zip(&caps)
                .map(|(s, &c)| ev.fitness_capped_of(&mut ws, s, c))
                .collect();
            let mut cut = 0;
            for (k, (&w, &c)) in want.iter().zip(&caps).enumerate() {
                let e = exact[k / 9];
                if e <= c || c.is_nan() {
                    assert_eq!(w, e, "{name} {kind:?} #{k}: exact below the cap");
                } else if w != e {
                    cut += 1;
                    assert!(w > c, "{name} {kind:?} #{k}: {w} not above cap {c}");
                    assert!(
                        e >= w.min(failed_from),
                        "{name} {kind:?} #{k}: {w} does not bound {e}"
                    );
                }
            }
            assert!(cut > all_specs.len() / 8, "{name} {kind:?}: only {cut} cut");
            for width in widths() {
                let mut got = vec![f64::NAN; all_specs.len()];
                ev.fitness_batch_capped(&mut ws, &all_specs, &caps, &mut got, width)
                    .unwrap();
                for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        g.to_bits() == w.to_bits(),
                        "{name} {kind:?} {width:?} #{k}: batch {g} vs scalar {w}"
                    );
                }
            }
        }
    }
}

/// Several threads draining one `BatchQueue` give every candidate exactly once, with the
/// fitness of the single-threaded capped batch, whatever the split (mixed controller kinds, so
/// the kernel changes mid-queue).
#[test]
fn a_shared_queue_gives_each_candidate_once_with_the_same_fitness() {
    use std::sync::Mutex;
    use tautline_control::BatchQueue;
    let sc = load_scenario("table2").unwrap();
    let ev = Evaluator::new(&sc, EvalOptions::default()).unwrap();
    let mut specs = candidates(ControllerKind::Rc, 50);
    specs.extend(candidates(ControllerKind::Rtdc, 50));
    specs.rotate_left(17);
    let caps: Vec<f64> = (0..specs.len())
        .map(|k| [f64::INFINITY, 0.01, 0.05, 1e-4][k % 4])
        .collect();
    let mut ws = ev.workspace();
    let mut want = vec![f64::NAN; specs.len()];
    ev.fitness_batch_capped(&mut ws, &specs, &caps, &mut want, LaneWidth::Auto)
        .unwrap();
    for threads in [1, 3] {
        let queue = BatchQueue::new(&specs);
        let all = Mutex::new(Vec::new());
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| {
                    let mut ws = ev.workspace();
                    let mut mine = Vec::new();
                    ev.fitness_batch_shared(
                        &mut ws,
                        &specs,
                        &caps,
                        &queue,
                        LaneWidth::Auto,
                        &mut mine,
                    )
                    .unwrap();
                    all.lock().unwrap().extend(mine);
                });
            }
        });
        let mut all = all.into_inner().unwrap();
        all.sort_by_key(|r| r.0);
        assert_eq!(all.len(), specs.len(), "{threads} threads");
        for (k, (j, f)) in all.iter().enumerate() {
            assert_eq!(*j, k, "{threads} threads: candidate {k} missing or twice");
            assert!(*f == want[k], "{threads} threads #{k}: {f} vs {}", want[k]);
        }
    }
    let err = ev
        .fitness_batch_shared(
            &mut ws,
            &specs[1..],
            &caps[1..],
            &BatchQueue::new(&specs),
            LaneWidth::Auto,
            &mut Vec::new(),
        )
        .unwrap_err();
    assert!(
        err.to_string().contains("99 specs but a queue of 100"),
        "{err}"
    );
}

/// `resolved` names the concrete width a width runs at: `Auto` becomes the widest this CPU has,
/// a concrete width stays itself, and both run the same number of lanes.
#[test]
fn resolved_widths_are_concrete() {
    for w in widths() {
        let r = w.resolved().unwrap();
        assert_ne!(r, LaneWidth::Auto);
        assert_eq!(r.lanes().unwrap(), w.lanes().unwrap(), "{w:?}");
        if w != LaneWidth::Auto {
            assert_eq!(r, w);
        }
    }
    let widest = widths()
        .into_iter()
        .filter(|w| *w != LaneWidth::Auto)
        .max_by_key(|w| w.lanes().unwrap())
        .unwrap();
    assert_eq!(LaneWidth::Auto.resolved().unwrap(), widest);
}

/// Delay-line shapes around the ring's edges (`tau = h`, `tau = tau_max`, `tau_max` one step
/// short of the capacity, several capacities), with candidates in bursts of identical ones so that
/// lanes hand in and refill at the same step: the batch equals the scalar driver bit for bit, at
/// every width, exact and capped.
#[test]
fn batch_equals_scalar_driver_for_every_delay_line_shape() {
    let base = load_scenario("table2").unwrap();
    // (tau, tau_max) in steps of h = 1 ms; the ring holds at least tau_max + 3 nodes.
    let shapes = [
        (1, 1),
        (1, 2),
        (2, 2),
        (3, 13),
        (13, 13),
        (1, 29),
        (100, 125),
    ];
    let mut capacities = Vec::new();
    for (rt, rm) in shapes {
        let mut p = base.params().clone();
        p.plant.delay_s = rt as f64 * 1e-3;
        p.controller_knowledge.tau_max_s = rm as f64 * 1e-3;
        let sc = p.check().unwrap();
        let ev = Evaluator::new(&sc, EvalOptions::default()).unwrap();
        let mut ws = ev.workspace();
        let plan = ev.lane_plan().expect("the kernel should apply");
        assert_eq!((plan.tau_steps, plan.tau_max_steps), (rt, rm));
        capacities.push(plan.capacity);
        for kind in [ControllerKind::Rtdc, ControllerKind::Rc] {
            let mut specs = Vec::new();
            for (k, s) in candidates(kind, 13).into_iter().enumerate() {
                let burst = if k % 3 == 0 { 9 } else { 1 };
                specs.extend(std::iter::repeat_n(s, burst));
            }
            let caps: Vec<f64> = (0..specs.len())
                .map(|k| [f64::INFINITY, 1e-3, 0.02, 1e-6, f64::NAN][k % 5])
                .collect();
            let want: Vec<f64> = specs.iter().map(|s| ev.fitness_of(&mut ws, s)).collect();
            let want_capped: Vec<f64> = specs
                .iter()
                .zip(&caps)
                .map(|(s, &c)| ev.fitness_capped_of(&mut ws, s, c))
                .collect();
            for width in widths() {
                let mut got = vec![f64::NAN; specs.len()];
                ev.fitness_batch(&mut ws, &specs, &mut got, width).unwrap();
                let mut got_capped = vec![f64::NAN; specs.len()];
                ev.fitness_batch_capped(&mut ws, &specs, &caps, &mut got_capped, width)
                    .unwrap();
                for j in 0..specs.len() {
                    let label = format!("({rt}, {rm}) {kind:?} {width:?} candidate {j}");
                    assert_eq!(got[j].to_bits(), want[j].to_bits(), "{label}");
                    assert_eq!(
                        got_capped[j].to_bits(),
                        want_capped[j].to_bits(),
                        "{label} capped"
                    );
                }
            }
        }
    }
    // The shapes reach rings of 4 nodes (the smallest) and 128.
    assert_eq!(capacities.first(), Some(&4));
    assert_eq!(capacities.last(), Some(&128));
}

/// A candidate whose rate blend weight is exactly 1 (`gamma + K = 0`; its blend would be NaN)
/// that enters a lane only by a refill, after an initial fill without one: the kernel's flag for
/// such lanes must follow refills. (With the flag computed only at the initial fill, this
/// fails.)
#[test]
fn a_plain_rate_candidate_arriving_by_refill() {
    let table2 = load_scenario("table2").unwrap();
    let mut unlimited = table2.params().clone();
    unlimited.cable.limit = tautline_model::scenario::TensionLimit::Unlimited;
    for sc in [table2.clone(), unlimited.check().unwrap()] {
        let ev = Evaluator::new(&sc, EvalOptions::default()).unwrap();
        let mut ws = ev.workspace();
        // Twenty aggressive candidates fill the lanes (and fail early), then the plain one.
        let mut specs: Vec<_> = (0..20)
            .map(|k| {
                ControllerKind::Rtdc
                    .spec(&[100.0 * (k as f64 + 1.0), 100.0, 100.0, 1000.0])
                    .unwrap()
            })
            .collect();
        specs.push(ControllerKind::Rtdc.spec(&[0.0; 4]).unwrap());
        specs.push(ControllerKind::Rtdc.spec(&[5.0, 1.0, 1e-9, 1e-9]).unwrap());
        for k in 0..8 {
            let gains = [5.0, 1.0, 1.0, 200.0 + k as f64];
            specs.push(ControllerKind::Rtdc.spec(&gains).unwrap());
        }
        let want: Vec<f64> = specs.iter().map(|s| ev.fitness_of(&mut ws, s)).collect();
        for width in widths() {
            let mut got = vec![f64::NAN; specs.len()];
            ev.fitness_batch(&mut ws, &specs, &mut got, width).unwrap();
            for j in 0..specs.len() {
                assert_eq!(
                    got[j].to_bits(),
                    want[j].to_bits(),
                    "{width:?} candidate {j} {:?}: batch {} vs scalar {}",
                    specs[j],
                    got[j],
                    want[j]
                );
            }
        }
    }
}
