//! The sliding window W(t) = int_{t - tau_max}^t u, carried as a state, against the compensated sum
//! of the delay line and against the exact integral, over 10^7 steps.

mod common;

use common::Signal;
use proptest::prelude::*;
use tautline_dynamics::{NoObserver, Outcome, Plant, SimSpec, Stage, ZeroHistory};

/// A plant with one dummy state: only the window matters here.
struct Idle;
impl Plant<1> for Idle {
    fn rhs(&self, _s: Stage, _y: &[f64; 1], _ud: f64) -> [f64; 1] {
        [0.0]
    }
}

#[test]
fn window_state_does_not_drift_over_ten_million_steps() {
    // u = sin(omega t) from t = 0: W(t) = (cos(omega (t - tau_max)) - cos(omega t)) / omega for
    // t >= tau_max.
    let (h, n, tau_max, omega) = (1e-3, 10_000_000usize, 1.0, 3.0);
    let sim = SimSpec::new(h, n as f64 * h, 0.5, tau_max)
        .check_continuous()
        .unwrap();
    let mut ws = sim.workspace();
    let r = sim.run(
        &mut ws,
        &Idle,
        &Signal::Sine(omega),
        [0.0],
        &ZeroHistory,
        &mut NoObserver,
    );
    assert_eq!(r.outcome, Outcome::Completed);
    let t = n as f64 * h;
    let exact = ((omega * (t - tau_max)).cos() - (omega * t).cos()) / omega;
    let from_buffer = ws.delay_line().window_integral(tau_max, &ZeroHistory);
    // Each step adds an O(h^5) local error and rounding of ~1e-16; over 1e7 steps both stay < 1e-10.
    assert!(
        (r.w - exact).abs() < 1e-10,
        "state {} vs exact {exact}",
        r.w
    );
    assert!(
        (r.w - from_buffer).abs() < 1e-10,
        "state {} vs buffer {from_buffer}",
        r.w
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// The window state equals the compensated sum of the buffer, for delays on or off the grid.
    #[test]
    fn window_equals_buffer_sum(
        tau_frac in 0.05f64..1.0,
        tau_max in 0.0137f64..0.8,
        omega in 0.1f64..8.0,
        steps in 50usize..3000,
    ) {
        let h = 1e-3;
        let tau = (tau_frac * tau_max).max(h);
        let tau_max = tau_max.max(h);
        let sim = SimSpec::new(h, steps as f64 * h, tau, tau_max).check_continuous().unwrap();
        let mut ws = sim.workspace();
        let r = sim.run(&mut ws, &Idle, &Signal::Sine(omega), [0.0], &ZeroHistory, &mut NoObserver);
        prop_assert_eq!(r.outcome, Outcome::Completed);
        let from_buffer = ws.delay_line().window_integral(tau_max, &ZeroHistory);
        let bound = 1e-11 * (1.0 + omega);
        prop_assert!((r.w - from_buffer).abs() < bound, "state {} vs buffer {}", r.w, from_buffer);
    }

    /// The result does not depend on the delay-line capacity beyond the minimum: bit-identical.
    #[test]
    fn capacity_does_not_change_results(extra in 0usize..5000, tau in 0.05f64..0.6) {
        use tautline_dynamics::min_capacity;
        let (h, tau_max) = (1e-3, 0.6);
        let run = |cap: Option<usize>| {
            let mut spec = SimSpec::new(h, 2.0, tau, tau_max);
            spec.capacity = cap;
            let sim = spec.check_continuous().unwrap();
            let mut ws = sim.workspace();
            let ctrl = common::Rtdc { a: 2.0, b: 0.5, gamma: 0.3, k: 8.0 };
            sim.run(&mut ws, &common::PaperPlant { c: 0.17 }, &ctrl, [1.0, 0.0], &ZeroHistory, &mut NoObserver)
        };
        let a = run(None);
        let b = run(Some(min_capacity(tau_max, h) + extra));
        prop_assert_eq!(a.y.map(f64::to_bits), b.y.map(f64::to_bits));
        prop_assert_eq!(a.xc.map(f64::to_bits), b.xc.map(f64::to_bits));
        prop_assert_eq!(a.w.to_bits(), b.w.to_bits());
    }
}
