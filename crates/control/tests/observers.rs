//! Metrics and fitness: definitions on hand-made runs, invariants over the search box, golden
//! trajectories, determinism across threads.

mod common;

use common::*;
use proptest::prelude::*;
use tautline_control::metrics::{FitnessConstants, MetricsSetup};
use tautline_control::{ControllerKind, FitnessOnly, MetricsObserver, RunEnd};
use tautline_dynamics::{Flow, Observer, Outcome, StepView};

const FIT: FitnessConstants = FitnessConstants {
    k_e: 1e-6,
    j_max: 1200.0,
    k_error: 10.0,
    e_bound_m: 5.0,
};

fn setup() -> MetricsSetup {
    MetricsSetup {
        fitness: FIT,
        setpoint_m: 0.0,
        step_s: 0.5,
        horizon_s: 4.0,
        mass_kg: 2.0,
        tension_min_n: 0.0,
        tension_max_n: 10.0,
    }
}

/// Feeds positions x_n (t = n/2) and inputs u_n to a metrics observer.
fn feed(xs: &[f64], us: &[f64]) -> (MetricsObserver, Option<usize>) {
    let mut m = MetricsObserver::new(setup());
    for (n, (&x, &u)) in xs.iter().zip(us).enumerate() {
        let y = [x, 0.0];
        let xc = [0.0, u];
        let v = StepView {
            n,
            t: n as f64 * 0.5,
            y: &y,
            xc: &xc,
            w: 0.0,
            u_cmd: u,
            u_applied: u,
        };
        if <MetricsObserver as Observer<2, 2>>::observe(&mut m, &v) == Flow::Stop {
            return (m, Some(n));
        }
    }
    (m, None)
}

#[test]
fn metrics_follow_their_definitions() {
    // t:     0    0.5   1.0   1.5    2.0    2.5   3.0    3.5    4.0
    let xs = [1.0, 0.5, 0.2, -0.05, 0.02, 0.005, 0.2, 0.003, -0.002];
    let us = [0.0, -1.0, -5.0, -6.0, 1.0, 0.0, -3.0, -2.0, -1.0];
    let (m, stop) = feed(&xs, &us);
    assert_eq!(stop, None);
    let r = m.finish(Outcome::Completed);
    assert_eq!(r.outcome, RunEnd::Completed);
    let fit: f64 = xs
        .iter()
        .enumerate()
        .skip(1)
        .map(|(n, x)| 1e-6 * (n as f64 * 0.5) * x * x)
        .sum();
    assert!((r.fitness - fit).abs() < 1e-18 && r.fitness == r.fitness_sum);
    // Last |e| > 0.1 at n = 6 (t = 3.0): settled from t = 3.5; last |e| > 0.01 at n = 6 too.
    assert_eq!(r.settling_time_0p1_s, Some(3.5));
    assert_eq!(r.settling_time_0p01_s, Some(3.5));
    assert_eq!(r.max_abs_error_after_settling_0p1_m, Some(0.003));
    // Second half: t >= 2.0.
    assert_eq!(r.steady_state_max_abs_error_m, Some(0.2));
    assert_eq!(r.max_abs_error_m, 1.0);
    // Tensions T = -2 u at n >= 1: 2, 10, 12, -2, 0, 6, 4, 2.
    assert_eq!(r.peak_tension_n, 12.0);
    assert_eq!(r.min_tension_n, -2.0);
    assert!((r.mean_tension_n - 34.0 / 8.0).abs() < 1e-12);
    assert_eq!(r.time_slack_s, 1.0); // T = -2 and T = 0
    assert_eq!(r.time_at_limit_s, 1.0); // T = 10 and T = 12
    assert_eq!(r.diverged_at_s, None);
    let itse: f64 = (1..xs.len())
        .map(|n| {
            let (a, b) = ((n - 1) as f64 * 0.5, n as f64 * 0.5);
            0.25 * (a * xs[n - 1] * xs[n - 1] + b * xs[n] * xs[n])
        })
        .sum();
    assert!((r.itse - itse).abs() < 1e-15);
    // Settling at the very last node is "not settled".
    let (m, _) = feed(&[1.0, 0.5, 0.2], &[0.0; 3]);
    assert_eq!(m.finish(Outcome::Completed).settling_time_0p1_s, None);
    // Never outside: settled at 0.
    let (m, _) = feed(&[0.001, 0.002], &[0.0; 2]);
    assert_eq!(m.finish(Outcome::Completed).settling_time_0p01_s, Some(0.0));
}

#[test]
fn settling_needs_a_tenth_of_the_span_left() {
    // 21 nodes, t = 0 .. 10 s: settled at t_s only if 10 - t_s >= 1 s (SETTLING_MIN_DWELL_FRACTION).
    assert_eq!(tautline_control::metrics::SETTLING_MIN_DWELL_FRACTION, 0.1);
    let run = |last_out: usize| {
        let xs: Vec<f64> = (0..=20)
            .map(|n| if n <= last_out { 0.5 } else { 0.001 })
            .collect();
        let (m, stop) = feed(&xs, &[0.0; 21]);
        assert_eq!(stop, None);
        m.finish(Outcome::Completed)
    };
    // Last node outside at t = 8.5 s: in the band from 9 s, 1 s left: settled at 9 s.
    let r = run(17);
    assert_eq!(r.settling_time_0p1_s, Some(9.0));
    assert_eq!(r.settling_time_0p01_s, Some(9.0));
    assert_eq!(r.max_abs_error_after_settling_0p1_m, Some(0.001));
    // Last node outside at t = 9 s: in the band from 9.5 s with only 0.5 s left: not settled
    // (entering the band near the end shows nothing about staying in it).
    let r = run(18);
    assert_eq!(r.settling_time_0p1_s, None);
    assert_eq!(r.max_abs_error_after_settling_0p1_m, None);
    // Outside at the last node: not settled either.
    assert_eq!(run(20).settling_time_0p1_s, None);
}

#[test]
fn failed_runs_score_by_their_failure_time() {
    let (m, stop) = feed(&[1.0, 3.0, 5.5, 9.0], &[0.0; 4]);
    assert_eq!(stop, Some(2));
    let r = m.finish(Outcome::Stopped { t_s: 1.0 });
    assert_eq!(r.outcome, RunEnd::ErrorBound);
    assert_eq!(r.fitness, 1200.0 - 10.0 * 1.0);
    assert_eq!(r.diverged_at_s, Some(1.0));
    assert_eq!(r.settling_time_0p1_s, None);
    assert_eq!(r.steady_state_max_abs_error_m, None);
    // The node that broke the bound is in the record: the largest and the final error are its
    // 5.5 m (above e_bound = 5 m), and the steps count it.
    assert_eq!((r.max_abs_error_m, r.final_abs_error_m), (5.5, 5.5));
    assert_eq!(r.steps, 2);
    // The integrals stop at the node before: ITSE over t in [0, 0.5] only.
    assert!(
        (r.itse - 0.25 * (0.0 + 0.5 * 9.0)).abs() < 1e-15,
        "{}",
        r.itse
    );
    // A NaN error fails the run too (never a NaN fitness), and leaves the record as it was.
    let (m, stop) = feed(&[1.0, f64::NAN], &[0.0; 2]);
    assert_eq!(stop, Some(1));
    let r = m.finish(Outcome::Stopped { t_s: 0.5 });
    assert_eq!(r.fitness, 1195.0);
    assert_eq!(
        (r.max_abs_error_m, r.final_abs_error_m, r.steps),
        (1.0, 1.0, 0)
    );
    // Numerical divergence reported by the driver.
    let (m, _) = feed(&[1.0, 2.0], &[0.0; 2]);
    let r = m.finish(Outcome::Diverged {
        t_s: 0.75,
        non_finite: true,
    });
    assert_eq!(
        (r.outcome, r.fitness, r.diverged_at_s),
        (RunEnd::Diverged, 1192.5, Some(0.75))
    );
    let f = FitnessOnly::new(FIT, 0.0);
    assert_eq!(
        f.fitness(Outcome::Diverged {
            t_s: 2.0,
            non_finite: false
        }),
        1180.0
    );
}

#[test]
fn fitness_only_agrees_bitwise_with_metrics() {
    let s = table2();
    let ev = evaluator(&s);
    let mut ws = ev.workspace();
    for spec in [
        rtdc(RTDC_OK),
        rc(RC_OK),
        rtdc([2.0, 0.5, 0.5, 20.0]),
        rc([0.0; 5]),
    ] {
        let f = ev.fitness_of(&mut ws, &spec);
        let m = ev.metrics(&mut ws, &spec);
        assert_eq!(f.to_bits(), m.fitness.to_bits(), "{spec:?}");
    }
    // The paper's Table 2 orders: a failed run scores in [J_max - K_error T_end, J_max].
    let m = ev.metrics(&mut ws, &rc([0.0; 5]));
    assert_eq!(m.outcome, RunEnd::ErrorBound);
    assert!((1100.0..=1200.0).contains(&m.fitness));
}

#[test]
fn evaluations_are_deterministic_across_threads() {
    let s = table2();
    let ev = evaluator(&s);
    let specs = [rtdc(RTDC_OK), rc(RC_OK), rtdc([1.0, 2.0, 3.0, 400.0])];
    let mut ws = ev.workspace();
    let serial: Vec<u64> = specs
        .iter()
        .map(|p| ev.fitness_of(&mut ws, p).to_bits())
        .collect();
    let again: Vec<u64> = specs
        .iter()
        .map(|p| ev.fitness_of(&mut ws, p).to_bits())
        .collect();
    assert_eq!(serial, again);
    let threaded: Vec<Vec<u64>> = std::thread::scope(|sc| {
        let hs: Vec<_> = (0..2)
            .map(|_| {
                sc.spawn(|| {
                    let mut ws = ev.workspace();
                    specs
                        .iter()
                        .rev()
                        .map(|p| ev.fitness_of(&mut ws, p).to_bits())
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for t in threaded {
        assert_eq!(t.into_iter().rev().collect::<Vec<_>>(), serial);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    /// Over the search boxes of reading.md s.7 (both controller models), the fitness is finite
    /// and in [0, J_max], and a completed run's fitness is its sum.
    #[test]
    fn fitness_is_finite_and_bounded(
        a in 0.0..100.0f64, b in 0.0..100.0f64, c in 0.0..100.0f64, k in 0.0..1000.0f64,
        kp in 0.0..100.0f64, ki in 0.0..100.0f64, kd in 0.0..100.0f64, k1 in 0.0..100.0f64, k2 in 0.0..1.0f64,
        sampled in any::<bool>(),
    ) {
        let s = table2();
        let opts = tautline_control::EvalOptions {
            sampling_period_s: if sampled { Some(2e-3) } else { None },
            x0_m: None,
        };
        let ev = tautline_control::Evaluator::new(&s, opts).unwrap();
        let mut ws = ev.workspace();
        for (kind, p) in [(ControllerKind::Rtdc, vec![a, b, c, k]), (ControllerKind::Rc, vec![kp, ki, kd, k1, k2])] {
            let m = ev.metrics(&mut ws, &kind.spec(&p).unwrap());
            prop_assert!(m.fitness.is_finite() && (0.0..=1200.0).contains(&m.fitness), "{m:?}");
            if m.outcome == RunEnd::Completed {
                prop_assert_eq!(m.fitness, m.fitness_sum);
                prop_assert!(m.fitness <= 1e-6 * 10.0 * 25.0 * 10_000.0);
            } else {
                prop_assert!(m.fitness >= 1100.0);
            }
            prop_assert!(m.min_tension_n >= 0.0 && m.peak_tension_n <= 150.0 + 1e-9);
        }
    }
}
