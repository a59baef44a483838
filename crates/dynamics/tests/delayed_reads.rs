//! Delayed reads at and around the delayed `t = 0`: a read at a time before 0 is the history's
//! value, whether the delay is on the grid or off it (fraction of a step below, at and above one
//! half), and whether or not the driver lands on the breakpoint `t = delay`.

mod common;

use common::*;
use tautline_dynamics::{
    Controller, DynamicsError, FnHistory, Outcome, Plant, Recorder, SimSpec, Stage, StageValues,
    ZeroHistory,
};

/// `x' = u(t - tau)`: the plant integrates the applied input.
struct Integrate;
impl Plant<1> for Integrate {
    fn rhs(&self, _s: Stage, _y: &[f64; 1], ud: f64) -> [f64; 1] {
        [ud]
    }
}

/// `u(t) = 1 + sin(omega t)`, continued before 0 by the same formula (see [`smooth_history`]), so
/// the delayed input is smooth everywhere and RK4 keeps its order without landing.
struct OnePlusSine(f64);
impl Controller<1, 0> for OnePlusSine {
    fn initial_state(&self, _y0: &[f64; 1]) -> [f64; 0] {
        []
    }
    fn rhs(&self, _s: Stage, _y: &[f64; 1], _xc: &[f64; 0], _w: f64) -> [f64; 0] {
        []
    }
    fn output(&self, t: f64, _y: &[f64; 1], _xc: &[f64; 0], _w: f64) -> f64 {
        1.0 + (self.0 * t).sin()
    }
    fn output_rate(&self, at: &StageValues<'_, 1, 0>) -> f64 {
        let StageValues { t, .. } = *at;
        self.0 * (self.0 * t).cos()
    }
}

const H: f64 = 5e-4;

/// Delays with `delay / h` = 707.4, 707.5, 707.6 and 707 (on the grid), in seconds.
const DELAYS_S: [f64; 4] = [0.3537, 0.35375, 0.3538, 0.3535];

/// The record of the unit step through the delay `tau` (s) into an integrator over 0.5 s, the
/// driver landing on the breakpoint or not; the run completes.
fn step_response(tau: f64, land: bool) -> Recorder<1, 0> {
    let mut spec = SimSpec::new(H, 0.5, tau, 0.4);
    spec.land_breakpoints = land;
    let sim = spec.check_continuous().unwrap();
    let mut ws = sim.workspace();
    let mut rec = Recorder::<1, 0>::with_capacity(sim.grid().n_steps() + 1);
    let r = sim.run(
        &mut ws,
        &Integrate,
        &Signal::Step,
        [0.0],
        &ZeroHistory,
        &mut rec,
    );
    assert_eq!(r.outcome, Outcome::Completed);
    rec
}

#[test]
fn applied_input_before_the_delay_is_the_history() {
    for tau in DELAYS_S {
        for land in [true, false] {
            let rec = step_response(tau, land);
            for s in &rec.samples {
                // The unit step is applied from t = tau on (right-continuous); before, the
                // history's 0.
                let want = if s.t < tau - 1e-12 { 0.0 } else { 1.0 };
                assert_eq!(
                    s.u_applied, want,
                    "tau = {tau} s, landing {land}: u_applied({}) = {}",
                    s.t, s.u_applied
                );
            }
        }
    }
    // The case where clamping the node index would read u at s + h: tau = 0.3537 s, node
    // t = 0.3535 s (n = 707), docs/math.md ch. 1.
    let s = step_response(0.3537, true).samples[707];
    assert!((s.t - 0.3535).abs() < 1e-15);
    assert_eq!(s.u_applied, 0.0);
}

/// With a smooth input continued smoothly before 0, the plant state and the window state match
/// the exact integrals to RK4's accuracy for every delay fraction, landing or not: the first
/// stage of the step that straddles the delayed 0 reads the history at its own time.
#[test]
fn states_are_unbiased_for_delays_off_the_grid() {
    let omega = 3.0;
    let horizon = 1.0;
    let hist = FnHistory(move |s: f64| 1.0 + (omega * s).sin());
    for tau_max in DELAYS_S {
        for land in [true, false] {
            // tau = tau_max and tau < tau_max both exercise the read of each delay.
            for tau in [tau_max, 0.2537] {
                let mut spec = SimSpec::new(H, horizon, tau, tau_max);
                spec.land_breakpoints = land;
                let sim = spec.check_continuous().unwrap();
                let mut ws = sim.workspace();
                let r = sim.run(
                    &mut ws,
                    &Integrate,
                    &OnePlusSine(omega),
                    [0.0],
                    &hist,
                    &mut tautline_dynamics::NoObserver,
                );
                assert_eq!(r.outcome, Outcome::Completed);
                let t = horizon;
                // W' = u(t) - u(t - tau_max) from W(0) = 0:
                // W(t) = int_{t - tau_max}^t u - int_{-tau_max}^0 u, u(s) = 1 + sin(omega s).
                let prim = |s: f64| s - (omega * s).cos() / omega;
                let w_exact = (prim(t) - prim(t - tau_max)) - (prim(0.0) - prim(-tau_max));
                // x(t) = int_0^t u(s - tau) ds = int_{-tau}^{t - tau} (1 + sin(omega s)) ds.
                let x_exact = prim(t - tau) - prim(-tau);
                // The stale read this replaces was off by about (h / 6) omega h = 1.25e-7.
                assert!(
                    (r.w - w_exact).abs() < 1e-11,
                    "tau_max = {tau_max}, tau = {tau}, landing {land}: W {} vs {w_exact}",
                    r.w
                );
                assert!(
                    (r.y[0] - x_exact).abs() < 1e-11,
                    "tau_max = {tau_max}, tau = {tau}, landing {land}: x {} vs {x_exact}",
                    r.y[0]
                );
            }
        }
    }
}

/// A delay shorter than one step is refused, naming the delay and the step.
#[test]
fn delays_below_one_step_are_refused() {
    let e = SimSpec::new(1e-3, 1.0, 4e-4, 0.1).check().unwrap_err();
    assert_eq!(e, DynamicsError::DelayBelowStep { tau: 4e-4, h: 1e-3 });
    let text = e.to_string();
    assert!(
        text.contains("tau = 0.0004") && text.contains("h = 0.001"),
        "{text}"
    );
    // One step exactly (within the grid tolerance) is accepted.
    assert!(SimSpec::new(1e-3, 1.0, 1e-3, 0.1).check().is_ok());
    assert!(
        SimSpec::new(1e-3, 1.0, 1e-3 * (1.0 - 1e-12), 0.1)
            .check()
            .is_ok()
    );
}
