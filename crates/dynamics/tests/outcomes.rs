//! Bad input gives typed errors; a diverging run is an outcome, not a panic.

mod common;

use tautline_dynamics::{
    Controller, DynamicsError, Flow, History, NoObserver, Observer, Outcome, Plant, Recorder,
    RunSummary, Scheme, SimSpec, Stage, StageValues, StepView, ZeroHistory,
};

/// `spec` checked and run from x = 1 in a fresh workspace.
fn run_from_one<const NC: usize>(
    spec: SimSpec,
    plant: &impl Plant<1>,
    ctrl: &impl Controller<1, NC>,
    history: &impl History,
    observer: &mut impl Observer<1, NC>,
) -> RunSummary<1, NC> {
    let sim = spec.check_continuous().unwrap();
    let mut ws = sim.workspace();
    sim.run(&mut ws, plant, ctrl, [1.0], history, observer)
}

struct Unstable;
impl Plant<1> for Unstable {
    fn rhs(&self, _s: Stage, y: &[f64; 1], _ud: f64) -> [f64; 1] {
        [5.0 * y[0]]
    }
}

struct NanController;
impl Controller<1, 0> for NanController {
    fn initial_state(&self, _y0: &[f64; 1]) -> [f64; 0] {
        []
    }
    fn rhs(&self, _s: Stage, _y: &[f64; 1], _xc: &[f64; 0], _w: f64) -> [f64; 0] {
        []
    }
    fn output(&self, t: f64, _y: &[f64; 1], _xc: &[f64; 0], _w: f64) -> f64 {
        if t > 0.25 { f64::NAN } else { 0.0 }
    }
    fn output_rate(&self, _at: &StageValues<'_, 1, 0>) -> f64 {
        0.0
    }
}

#[test]
fn divergence_past_the_bound_is_reported_with_its_time() {
    let mut spec = SimSpec::new(1e-3, 10.0, 0.1, 0.2);
    spec.divergence_bound = 1e3;
    let r = run_from_one(
        spec,
        &Unstable,
        &common::Feedthrough,
        &ZeroHistory,
        &mut NoObserver,
    );
    // x = e^{5t} passes 1e3 at t = ln(1e3)/5 = 1.3816 s.
    match r.outcome {
        Outcome::Diverged { t_s, non_finite } => {
            assert!(!non_finite);
            assert!((t_s - 1e3_f64.ln() / 5.0).abs() < 2e-3, "t = {t_s}");
        }
        other => panic!("expected divergence, got {other:?}"),
    }
}

#[test]
fn a_non_finite_input_is_a_divergence_not_a_panic() {
    let r = run_from_one(
        SimSpec::new(1e-3, 1.0, 0.1, 0.2),
        &common::NegDelayed,
        &NanController,
        &ZeroHistory,
        &mut NoObserver,
    );
    match r.outcome {
        Outcome::Diverged { t_s, non_finite } => {
            assert!(non_finite);
            assert!((t_s - 0.251).abs() < 1e-9, "t = {t_s}");
        }
        other => panic!("expected divergence, got {other:?}"),
    }
}

struct StopAt(f64, usize);
impl<const NP: usize, const NC: usize> Observer<NP, NC> for StopAt {
    fn observe(&mut self, v: &StepView<'_, NP, NC>) -> Flow {
        self.1 += 1;
        if v.t >= self.0 {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

#[test]
fn an_observer_can_stop_a_run_early() {
    let mut obs = StopAt(0.5, 0);
    let r = run_from_one(
        SimSpec::new(1e-3, 10.0, 0.1, 0.2),
        &common::NegDelayed,
        &common::Feedthrough,
        &ZeroHistory,
        &mut obs,
    );
    assert_eq!(r.outcome, Outcome::Stopped { t_s: 0.5 });
    assert_eq!(r.steps, 500);
    assert_eq!(obs.1, 501, "t = 0 and every step");
}

#[test]
fn bad_specs_are_typed_errors_naming_the_value() {
    let check = |s: SimSpec| s.check().unwrap_err();
    assert!(
        matches!(check(SimSpec::new(0.0, 1.0, 0.1, 0.2)), DynamicsError::BadStep { h } if h == 0.0)
    );
    assert!(matches!(
        check(SimSpec::new(f64::NAN, 1.0, 0.1, 0.2)),
        DynamicsError::BadStep { .. }
    ));
    assert!(matches!(
        check(SimSpec::new(1e-3, 1.0, 0.0, 0.2)),
        DynamicsError::BadDelay { .. }
    ));
    assert!(matches!(
        check(SimSpec::new(1e-3, 1.0, 0.3, 0.2)),
        DynamicsError::DelayAboveBound { .. }
    ));
    assert!(matches!(
        check(SimSpec::new(1e-3, 1.0, 1e-4, 5e-4)),
        DynamicsError::DelayBoundBelowStep { .. }
    ));
    let e = check(SimSpec::new(1e-3, 1.00005, 0.1, 0.2));
    assert!(matches!(e, DynamicsError::HorizonNotWhole { .. }));
    assert!(e.to_string().contains("1.00005"), "{e}");
    let mut s = SimSpec::new(1e-3, 1.0, 0.1, 0.2);
    s.sampling_period_s = Some(0.0015);
    assert!(matches!(check(s), DynamicsError::BadSamplingPeriod { .. }));
    let mut s = SimSpec::new(1e-3, 1.0, 0.1, 0.2);
    s.switching_times_s = vec![f64::INFINITY];
    assert!(matches!(check(s), DynamicsError::BadBreakpoint { .. }));
    let mut s = SimSpec::new(1e-3, 1.0, 0.1, 0.2);
    s.divergence_bound = f64::NAN;
    assert!(matches!(check(s), DynamicsError::BadDivergenceBound { .. }));
    let mut s = SimSpec::new(1e-3, 1.0, 0.1, 0.2);
    s.capacity = Some(3);
    assert!(matches!(check(s), DynamicsError::CapacityTooSmall { .. }));
}

#[test]
fn delays_shorter_than_a_step_are_refused() {
    // tau = 0.4 h would read inside the current step (the newest node's derivative is not known
    // yet): refused with the delay and the step named, not integrated at a lower order.
    let e = SimSpec::new(1e-3, 2.0, 4e-4, 2e-3).check().unwrap_err();
    assert_eq!(e, DynamicsError::DelayBelowStep { tau: 4e-4, h: 1e-3 });
    assert!(
        e.to_string()
            .contains("delay tau = 0.0004 s is below the step h = 0.001 s")
    );
    // The same delay with a step ten times smaller is four steps: accepted.
    assert!(SimSpec::new(1e-4, 2.0, 4e-4, 2e-3).check().is_ok());
}

#[test]
fn stiff_filter_states_stay_stable_at_any_rate() {
    // u' = -a (u - x), a = 1e7 1/s, h = 1 ms: a h = 1e4, far outside RK4's stability region.
    struct Lag(f64);
    impl Controller<1, 1> for Lag {
        fn initial_state(&self, y0: &[f64; 1]) -> [f64; 1] {
            [y0[0]]
        }
        fn decay_rates(&self) -> [f64; 1] {
            [self.0]
        }
        fn rhs(&self, _s: Stage, y: &[f64; 1], xc: &[f64; 1], _w: f64) -> [f64; 1] {
            [-self.0 * (xc[0] - y[0])]
        }
        fn output(&self, _t: f64, _y: &[f64; 1], xc: &[f64; 1], _w: f64) -> f64 {
            xc[0]
        }
        fn output_rate(&self, at: &StageValues<'_, 1, 1>) -> f64 {
            let StageValues { dxc, .. } = *at;
            dxc[0]
        }
    }
    let r = run_from_one(
        SimSpec::new(1e-3, 5.0, 1.0, 1.0),
        &common::NegDelayed,
        &Lag(1e7),
        &tautline_dynamics::ConstantHistory(1.0),
        &mut NoObserver,
    );
    assert_eq!(r.outcome, Outcome::Completed);
    // The lag is 1e-7 s: the loop is x' = -x(t - 1) to within ~1e-6; x(5) = 19/120.
    assert!((r.y[0] - 19.0 / 120.0).abs() < 1e-5, "{}", r.y[0]);
}

#[test]
fn too_many_breakpoints_in_one_step_is_an_error_not_a_silent_skip() {
    let mut s = SimSpec::new(1e-2, 1.0, 0.1, 0.2);
    s.switching_times_s = (0..20).map(|k| 0.5013 + k as f64 * 1e-4).collect();
    s.breakpoint_generations = 0;
    assert!(matches!(
        s.check(),
        Err(DynamicsError::TooManyBreakpoints { count: 20, .. })
    ));
    s.switching_times_s.truncate(10);
    assert!(s.check().is_ok());
}

/// The paper-shaped controller declaring its integral state rate-free (`DECAYING = [false, true]`).
struct RtdcRateFree(common::Rtdc);

impl Controller<2, 2> for RtdcRateFree {
    const DECAYING: [bool; 2] = [false, true];
    fn initial_state(&self, y0: &[f64; 2]) -> [f64; 2] {
        self.0.initial_state(y0)
    }
    fn decay_rates(&self) -> [f64; 2] {
        self.0.decay_rates()
    }
    fn rhs(&self, s: Stage, y: &[f64; 2], xc: &[f64; 2], w: f64) -> [f64; 2] {
        self.0.rhs(s, y, xc, w)
    }
    fn output(&self, t: f64, y: &[f64; 2], xc: &[f64; 2], w: f64) -> f64 {
        self.0.output(t, y, xc, w)
    }
    fn output_rate(&self, at: &StageValues<'_, 2, 2>) -> f64 {
        self.0.output_rate(at)
    }
}

#[test]
fn rate_free_states_give_the_same_numbers_as_rate_zero_decay() {
    // Every scheme, with and without split steps (tau = 0.3337 s is off the grid).
    for scheme in [Scheme::Euler, Scheme::Heun, Scheme::Rk4] {
        for tau in [0.5, 0.3337] {
            let mut spec = SimSpec::new(1e-3, 3.0, tau, 1.0);
            spec.scheme = scheme;
            let sim = spec.check_continuous().unwrap();
            let mut ws = sim.workspace();
            let ctrl = common::Rtdc {
                a: 2.0,
                b: 0.5,
                gamma: 0.3,
                k: 8.0,
            };
            let plant = common::PaperPlant { c: 0.174929 };
            let mut rec_a = Recorder::with_capacity(3001);
            let a = sim.run(&mut ws, &plant, &ctrl, [1.0, 0.0], &ZeroHistory, &mut rec_a);
            let free = RtdcRateFree(ctrl);
            let mut rec_b = Recorder::with_capacity(3001);
            let b = sim.run(&mut ws, &plant, &free, [1.0, 0.0], &ZeroHistory, &mut rec_b);
            assert_eq!(a.outcome, Outcome::Completed);
            assert_eq!(a.steps, b.steps);
            // Equal as numbers (only the sign of a zero may differ).
            for (p, q) in rec_a.samples.iter().zip(&rec_b.samples) {
                assert!(
                    p.y == q.y && p.xc == q.xc && p.w == q.w,
                    "{scheme:?} tau {tau}: {p:?} vs {q:?}"
                );
            }
        }
    }
}

#[test]
fn a_delay_bound_the_delay_line_cannot_hold_is_refused_by_the_check() {
    // Unchecked, 1e5 s would abort on the allocation, 1e15 s overflow the capacity, 1e17 s
    // wrap it.
    for tau_max in [1e5, 1e15, 1e17, 1e300] {
        let e = SimSpec::new(1e-3, 1.0, 0.1, tau_max).check().unwrap_err();
        assert!(
            matches!(e, DynamicsError::DelayLineTooLarge { .. }),
            "{tau_max}: {e:?}"
        );
        assert!(e.to_string().contains("tau_max"), "{e}");
    }
    let mut s = SimSpec::new(1e-3, 1.0, 0.1, 0.2);
    s.capacity = Some(usize::MAX);
    assert!(matches!(
        s.check().unwrap_err(),
        DynamicsError::DelayLineTooLarge { .. }
    ));
    // The largest accepted bound at this step still checks.
    let fits = (tautline_dynamics::MAX_DELAY_LINE_NODES - 3) as f64 * 1e-3;
    assert!(SimSpec::new(1e-3, 1.0, 0.1, fits).check().is_ok());
}
