//! Known-answer tests: DDEs solved exactly by the method of steps, a delayed second-order plant with a
//! closed-form response, and observed orders of convergence.

mod common;

use common::*;
use serde::Deserialize;
use tautline_dynamics::{
    ConstantHistory, DynamicsError, Interpolation, NoObserver, Outcome, Recorder, Scheme, SimSpec,
    Simulation, Workspace, ZeroHistory,
};

#[derive(Deserialize)]
struct Reference {
    cases: Vec<Case>,
}
#[derive(Deserialize)]
struct Case {
    tau_s: f64,
    values: Vec<Value>,
}
#[derive(Deserialize)]
struct Value {
    t_s: f64,
    value: f64,
}

fn reference() -> Reference {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/reference/dde_method_of_steps.json"
    );
    let text = std::fs::read_to_string(path).expect("reference file present");
    serde_json::from_str(&text).expect("reference file parses")
}

/// Solution of x' = -x(t - tau), history 1, at whole seconds.
fn dde_values(tau: f64, h: f64, land: bool) -> Vec<f64> {
    let mut spec = SimSpec::new(h, 5.0, tau, tau);
    spec.land_breakpoints = land;
    spec.breakpoint_generations = 6;
    let sim = spec.check_continuous().unwrap();
    let mut ws = sim.workspace();
    let mut rec = Recorder::<1, 0>::with_capacity(sim.grid().n_steps() + 1);
    let r = sim.run(
        &mut ws,
        &NegDelayed,
        &Feedthrough,
        [1.0],
        &ConstantHistory(1.0),
        &mut rec,
    );
    assert_eq!(r.outcome, Outcome::Completed);
    let per_second = (1.0 / h).round() as usize;
    (1..=5).map(|k| rec.samples[k * per_second].y[0]).collect()
}

#[test]
fn dde_unit_delay_matches_method_of_steps() {
    let refs = reference();
    let case = refs.cases.iter().find(|c| c.tau_s == 1.0).unwrap();
    let got = dde_values(1.0, 1e-2, true);
    // Exact values 0, -1/2, -1/6, 5/24, 19/120; RK4 at h = 0.01 is accurate to ~1e-10 here.
    for (v, g) in case.values.iter().zip(&got) {
        assert!(
            (g - v.value).abs() < 1e-9,
            "t = {}: {g} vs {}",
            v.t_s,
            v.value
        );
    }
    assert!((got[1] + 0.5).abs() < 1e-9);
}

#[test]
fn dde_off_grid_delay_matches_method_of_steps() {
    let refs = reference();
    let case = refs.cases.iter().find(|c| c.tau_s == 0.7537).unwrap();
    for (h, tol) in [(1e-2, 2e-6), (1e-3, 2e-9)] {
        let got = dde_values(0.7537, h, true);
        for (v, g) in case.values.iter().zip(&got) {
            assert!(
                (g - v.value).abs() < tol,
                "h = {h}, t = {}: {g} vs {}",
                v.t_s,
                v.value
            );
        }
    }
}

fn max_err_at_end(
    h: f64,
    tau: f64,
    land: bool,
    sine: bool,
    scheme: Scheme,
    interp: Interpolation,
) -> f64 {
    let osc = Oscillator {
        zeta: 0.3,
        omega: 4.0,
    };
    let horizon = 4.0;
    let mut spec = SimSpec::new(h, horizon, tau, 0.9);
    spec.land_breakpoints = land;
    spec.scheme = scheme;
    spec.interpolation = interp;
    let sim = spec.check_continuous().unwrap();
    let mut ws = sim.workspace();
    let r = if sine {
        sim.run(
            &mut ws,
            &osc,
            &Signal::Sine(3.0),
            [0.0, 0.0],
            &ZeroHistory,
            &mut NoObserver,
        )
    } else {
        sim.run(
            &mut ws,
            &osc,
            &Signal::Step,
            [0.0, 0.0],
            &ZeroHistory,
            &mut NoObserver,
        )
    };
    let exact = if sine {
        osc.sine_response(horizon, tau, 3.0)
    } else {
        osc.step_response(horizon, tau)
    };
    (r.y[0] - exact).abs()
}

fn observed_order(f: impl Fn(f64) -> f64, hs: &[f64]) -> f64 {
    let e: Vec<f64> = hs.iter().map(|&h| f(h)).collect();
    // Least-squares slope of log(e) against log(h).
    let xs: Vec<f64> = hs.iter().map(|h| h.ln()).collect();
    let ys: Vec<f64> = e.iter().map(|e| e.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let num: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let den: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    num / den
}

const HS: [f64; 4] = [0.04, 0.02, 0.01, 0.005];
const TAU: f64 = 0.3337; // not a multiple of any h in HS

#[test]
fn delayed_step_response_is_exact_to_rk4_accuracy() {
    let e = max_err_at_end(1e-3, TAU, true, false, Scheme::Rk4, Interpolation::Hermite);
    assert!(e < 1e-11, "step response error {e}");
}

#[test]
fn delayed_sine_response_closed_form() {
    let e = max_err_at_end(1e-3, TAU, true, true, Scheme::Rk4, Interpolation::Hermite);
    assert!(e < 1e-11, "sine response error {e}");
}

/// Asserts that the observed order of the closed-form run (breakpoints landed or not, the sine
/// or the step input) over the steps `hs` lies in `range`; `what` names it in the message.
fn assert_order(
    (land, sine): (bool, bool),
    scheme: Scheme,
    interp: Interpolation,
    hs: &[f64],
    range: impl std::ops::RangeBounds<f64>,
    what: &str,
) {
    let p = observed_order(|h| max_err_at_end(h, TAU, land, sine, scheme, interp), hs);
    assert!(range.contains(&p), "{what} {p}");
}

#[test]
fn rk4_with_breakpoint_landing_has_order_four() {
    let (rk4, hermite) = (Scheme::Rk4, Interpolation::Hermite);
    assert_order((true, true), rk4, hermite, &HS, 3.8.., "observed order");
}

#[test]
fn without_landing_the_order_drops_to_two() {
    let (rk4, hermite) = (Scheme::Rk4, Interpolation::Hermite);
    let what = "observed order without landing";
    assert_order((false, true), rk4, hermite, &HS, 1.5..2.6, what);
    // And a delayed jump (the step) drops it to one.
    let what = "observed order for a delayed jump without landing";
    assert_order((false, false), rk4, hermite, &HS, 0.7..1.4, what);
}

#[test]
fn linear_interpolation_limits_the_order_to_two() {
    let what = "observed order with linear interpolation";
    let (rk4, linear) = (Scheme::Rk4, Interpolation::Linear);
    assert_order((true, true), rk4, linear, &HS, 1.7..2.5, what);
}

#[test]
fn euler_and_heun_have_their_orders() {
    let hermite = Interpolation::Hermite;
    assert_order(
        (true, true),
        Scheme::Euler,
        hermite,
        &HS,
        0.85..1.2,
        "Euler order",
    );
    let fine = [0.005, 0.0025, 0.00125, 0.000625];
    assert_order(
        (true, true),
        Scheme::Heun,
        hermite,
        &fine,
        1.8..2.3,
        "Heun order",
    );
}

/// The paper-shaped closed loop (no closed form): the order from successive differences
/// |x_h - x_{h/2}| / |x_{h/2} - x_{h/4}| = 2^p. The drag is switched off here: `-c v|v|` is only C1 at
/// `v = 0`, so each zero crossing of the velocity costs an O(h^3) local error that has nothing to do
/// with the integrator (see docs/math.md).
fn paper_loop_final(h: f64, land: bool) -> f64 {
    let mut spec = SimSpec::new(h, 6.0, 0.5337, 1.0173);
    spec.land_breakpoints = land;
    let sim = spec.check_continuous().unwrap();
    let mut ws = sim.workspace();
    let ctrl = Rtdc {
        a: 2.0,
        b: 0.5,
        gamma: 0.3,
        k: 8.0,
    };
    let r = sim.run(
        &mut ws,
        &PaperPlant { c: 0.0 },
        &ctrl,
        [1.0, 0.0],
        &ZeroHistory,
        &mut NoObserver,
    );
    assert_eq!(r.outcome, Outcome::Completed);
    r.y[0]
}

fn difference_order(hs: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let x: Vec<f64> = hs.iter().map(|&h| f(h)).collect();
    let d: Vec<f64> = x.windows(2).map(|w| (w[0] - w[1]).abs()).collect();
    // Least-squares slope of log2(d) against -log2(h): halving h divides d by 2^p.
    let pts: Vec<(f64, f64)> = d
        .iter()
        .enumerate()
        .map(|(i, d)| (i as f64, d.log2()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p.0 / n, a.1 + p.1 / n));
    let num: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let den: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    -num / den
}

#[test]
fn paper_loop_converges_at_order_four_with_landing() {
    let hs = [0.01, 0.005, 0.0025, 0.00125, 0.000625];
    let p = difference_order(&hs, |h| paper_loop_final(h, true));
    assert!(p >= 3.8, "order with landing {p}");
    // Without landing the error depends on where tau falls inside a step, so successive differences are
    // erratic: measure against a fine landed reference instead.
    let reference = paper_loop_final(0.0003125, true);
    let coarse = [0.01, 0.005, 0.0025];
    let q = observed_order(|h| (paper_loop_final(h, false) - reference).abs(), &coarse);
    assert!(q < 2.6, "order without landing {q}");
    let landed = observed_order(|h| (paper_loop_final(h, true) - reference).abs(), &coarse);
    assert!(landed > 3.8, "landed order against the reference {landed}");
}

/// The oscillator of the sampled-model tests.
const SAMPLED_OSC: Oscillator = Oscillator {
    zeta: 0.3,
    omega: 4.0,
};

/// x(4 s) of [`SAMPLED_OSC`] driven through the delay [`TAU`] by `input`, held every `period`
/// seconds, integrated at step `h` by `scheme`; the run completes.
fn sampled_final(h: f64, period: f64, scheme: Scheme, input: &Signal) -> f64 {
    let mut spec = SimSpec::new(h, 4.0, TAU, 0.9);
    spec.sampling_period_s = Some(period);
    spec.scheme = scheme;
    let sim = spec.check_sampled().unwrap();
    assert_eq!(sim.scheme(), scheme);
    let mut ws = sim.workspace();
    let r = sim.run(
        &mut ws,
        &SAMPLED_OSC,
        input,
        [0.0, 0.0],
        &ZeroHistory,
        &mut NoObserver,
    );
    assert_eq!(r.outcome, Outcome::Completed);
    r.y[0]
}

#[test]
fn sampled_zero_order_hold_of_a_step_is_the_step() {
    // A held step is the step itself: the sampled model must reproduce the closed form, with the
    // delayed switching instant off the grid.
    let x = sampled_final(1e-3, 0.01, Scheme::Rk4, &Signal::Step);
    let e = (x - SAMPLED_OSC.step_response(4.0, TAU)).abs();
    assert!(e < 1e-11, "sampled step error {e}");
}

#[test]
fn sampled_model_converges_to_continuous_as_period_shrinks() {
    let exact = SAMPLED_OSC.sine_response(4.0, TAU, 3.0);
    let errs: Vec<f64> = [0.04, 0.02, 0.01]
        .iter()
        .map(|&period| (sampled_final(1e-3, period, Scheme::Rk4, &Signal::Sine(3.0)) - exact).abs())
        .collect();
    // Zero-order hold lags by half a period: first order in the period.
    let p = (errs[0] / errs[2]).log2() / 2.0;
    assert!((0.8..1.3).contains(&p), "errors {errs:?}, order {p}");
}

/// The sampled-data model integrates the plant with the spec's scheme: on a held step (whose
/// closed form the RK4 run meets to 1e-11), Euler's error is first order in h and Heun's second.
#[test]
fn sampled_model_uses_the_specs_scheme() {
    let exact = SAMPLED_OSC.step_response(4.0, TAU);
    let err =
        |scheme: Scheme, h: f64| (sampled_final(h, 0.01, scheme, &Signal::Step) - exact).abs();
    let order = |scheme: Scheme| (err(scheme, 1e-3) / err(scheme, 5e-4)).log2();
    let (pe, ph) = (order(Scheme::Euler), order(Scheme::Heun));
    assert!((0.8..1.3).contains(&pe), "Euler order {pe}");
    assert!((1.7..2.4).contains(&ph), "Heun order {ph}");
    assert!(err(Scheme::Rk4, 1e-3) < 1e-11);
    assert!(err(Scheme::Euler, 1e-3) > 1e-6);
}

/// `check` returns the model the spec describes; asking for the other one is an error naming
/// both, never a run of the wrong model.
#[test]
fn a_spec_gives_only_its_own_controller_model() {
    let continuous = SimSpec::new(1e-3, 1.0, 0.1, 0.2);
    let mut sampled = continuous.clone();
    sampled.sampling_period_s = Some(0.01);
    assert!(matches!(
        continuous.check().unwrap(),
        Simulation::Continuous(_)
    ));
    assert!(matches!(sampled.check().unwrap(), Simulation::Sampled(_)));
    assert_eq!(sampled.check().unwrap().sampling_period_steps(), Some(10));
    for (spec, wanted) in [(&continuous, "sampled-data"), (&sampled, "continuous")] {
        let e = if wanted == "continuous" {
            spec.check_continuous().unwrap_err()
        } else {
            spec.check_sampled().unwrap_err()
        };
        match e {
            DynamicsError::WrongControllerModel { wanted: w, .. } => assert_eq!(w, wanted),
            other => panic!("{other:?}"),
        }
        assert!(e.to_string().contains(wanted), "{e}");
    }
}

/// A workspace made for another simulation (another capacity) is replaced by one that fits:
/// the result is the same as with the simulation's own workspace.
#[test]
fn a_workspace_that_does_not_fit_is_replaced_not_misused() {
    let osc = Oscillator {
        zeta: 0.3,
        omega: 4.0,
    };
    let sim = SimSpec::new(1e-3, 2.0, TAU, 0.9)
        .check_continuous()
        .unwrap();
    let small = SimSpec::new(1e-3, 2.0, 0.01, 0.02)
        .check_continuous()
        .unwrap();
    let mut own = sim.workspace();
    let mut other = small.workspace();
    let run = |ws: &mut Workspace| {
        sim.run(
            ws,
            &osc,
            &Signal::Step,
            [0.0, 0.0],
            &ZeroHistory,
            &mut NoObserver,
        )
        .y
    };
    let a = run(&mut own);
    let b = run(&mut other);
    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
    assert_eq!(
        other.delay_line().capacity(),
        own.delay_line().capacity(),
        "the workspace now fits"
    );
}
