//! Known answers of the oracle bound (`tautline_control::oracle`, docs/math.md ch. 10).

use tautline_control::{ControllerKind, EvalOptions, Evaluator, Proof, Verdict, oracle};
use tautline_model::scenario::{Scenario, ScenarioParams};

fn scenario(name: &str) -> Scenario {
    tautline_model::fixtures::load_scenario(name).expect("scenario")
}

/// `cable-20m` with the disturbance replaced by a constant push `d_m_s2` (no sines).
fn constant_push(d_m_s2: f64) -> Scenario {
    let base = scenario("cable-20m");
    let mut v = serde_json::to_value(base.params()).unwrap();
    v["disturbance"]["components"] = serde_json::json!([
        {"name": "d1", "description": "constant", "offset": d_m_s2, "sines": []}
    ]);
    let p: ScenarioParams = serde_json::from_value(v).unwrap();
    p.check().expect("checked")
}

/// The `cable-20m` RC and RTDC winners (rounded) and the SIMC PID as RC.
fn three_controllers() -> [tautline_control::ControllerSpec; 3] {
    [
        ControllerKind::Rc
            .spec(&[18.53, 13.89, 10.35, 1.35, 0.0])
            .unwrap(),
        ControllerKind::Rtdc.spec(&[6.0, 1.13, 0.0, 413.7]).unwrap(),
        ControllerKind::Rc
            .spec(&[3.125, 0.977, 2.5, 1.0, 0.0])
            .unwrap(),
    ]
}

fn evaluator(s: &Scenario) -> Evaluator {
    Evaluator::new(s, EvalOptions::default()).expect("evaluator")
}

/// A constant upwind push `d < 0` with the cable slack from rest at `x0 = 1 m`: the UAV drifts
/// upwind as `x(t) = x0 - ln(cosh(t sqrt(c |d|))) / c` (signed drag, `v < 0`), so it leaves the
/// 5 m bound at `t* = acosh(exp(c (x0 + 5))) / sqrt(c |d|)`; no pull-only cable can stop that.
#[test]
fn a_constant_upwind_push_is_infeasible_at_the_closed_form_time() {
    let d = -3.0;
    let s = constant_push(d);
    let ev = evaluator(&s);
    let o = oracle(&ev).expect("limited cable");
    assert_eq!(o.verdict, Verdict::Infeasible);
    assert_eq!(o.proof, Proof::SlackUpwind);
    let c = s.plant.c_per_m();
    let k = (c * -d).sqrt();
    let t_star = ((c * (s.initial.x0_m + s.fitness.e_bound_m)).exp()).acosh() / k;
    let t = o.fail_by_s.expect("a time");
    let h = s.time.step_s;
    // The first node past t* (the tolerance of 1e-6 m moves it by far less than a step).
    assert!(t >= t_star && t - t_star <= h + 1e-12, "{t} vs {t_star}");
    // Every controller fails, no later than the bound says.
    for (kind, p) in [
        (ControllerKind::Rc, vec![18.53, 13.89, 10.35, 1.35, 0.0]),
        (ControllerKind::Rtdc, vec![6.0, 1.13, 0.0, 413.7]),
        (ControllerKind::Rc, vec![0.0, 0.0, 0.0, 0.0, 0.0]),
    ] {
        let m = ev.metrics(&mut ev.workspace(), &kind.spec(&p).unwrap());
        let te = m.t_error_s.expect("fails");
        assert!(te <= t + 1e-12, "{kind:?} fails at {te} after {t}");
    }
}

/// A constant downwind push the cable can hold: feasible (the ceiling comes to rest and the
/// hold `U = -d/g` is inside the limits for the rest of the horizon).
#[test]
fn a_constant_push_the_cable_can_hold_is_feasible() {
    let o = oracle(&evaluator(&constant_push(7.0))).unwrap();
    assert_eq!(
        (o.verdict, o.proof),
        (Verdict::Feasible, Proof::CeilingHold)
    );
    assert_eq!(o.fail_by_s, None);
}

/// A push beyond what the cable's 150 N can hold (a 1.4 kg UAV, g >= 0.8: at most 85.7 m/s^2):
/// the full-pull path leaves the bound downwind, so no input keeps it.
#[test]
fn a_push_beyond_the_tension_limit_is_infeasible_downwind() {
    let o = oracle(&evaluator(&constant_push(120.0))).unwrap();
    assert_eq!(
        (o.verdict, o.proof),
        (Verdict::Infeasible, Proof::PullDownwind)
    );
    assert!(o.fail_by_s.unwrap() < 1.0);
}

/// No gust: the nominal scenarios are feasible.
#[test]
fn the_nominal_scenarios_are_feasible() {
    for name in ["table2", "cable-20m", "unknown-delay"] {
        let s = scenario(name).nominal();
        let o = oracle(&evaluator(&s)).unwrap();
        assert_eq!(o.verdict, Verdict::Feasible, "{name}: {o:?}");
    }
}

/// Soundness on real draws: on the linearised gust's realisations, every draw a bounding path proves
/// infeasible is failed by every controller, no later than the bounding path's time; and the
/// physical gust's draws are all feasible or undecided, never infeasible, in the first 200.
#[test]
fn infeasible_draws_are_failed_by_every_controller_in_time() {
    let lin = scenario("unknown-delay-linear");
    let specs = three_controllers();
    let mut infeasible = 0;
    for k in 0..200 {
        let s = lin.sample(k, 617).unwrap();
        let ev = evaluator(&s);
        let o = oracle(&ev).unwrap();
        // The DP's kernel gives no bounding time (checked below).
        let (Verdict::Infeasible, Some(by)) = (o.verdict, o.fail_by_s) else {
            continue;
        };
        infeasible += 1;
        for spec in &specs {
            let m = ev.metrics(&mut ev.workspace(), spec);
            let te = m.t_error_s.unwrap_or(f64::INFINITY);
            assert!(
                te <= by + 1e-12,
                "sample {k}: {spec:?} fails at {te}, bound {by}"
            );
        }
    }
    assert!(infeasible >= 10, "{infeasible}");
    let phys = scenario("unknown-delay");
    for k in 0..200 {
        let o = oracle(&evaluator(&phys.sample(k, 617).unwrap())).unwrap();
        assert_ne!(o.verdict, Verdict::Infeasible, "sample {k}");
    }
}

/// An unlimited cable admits any input: no verdict.
#[test]
fn an_unlimited_cable_has_no_oracle() {
    let base = scenario("cable-20m");
    let mut v = serde_json::to_value(base.params()).unwrap();
    v["cable"]["limit"] = serde_json::json!("unlimited");
    let p: ScenarioParams = serde_json::from_value(v).unwrap();
    let s = p.check().unwrap();
    assert!(oracle(&evaluator(&s)).is_none());
}

/// `cable-20m` with `g = 1` and the push `offset + amplitude sin(omega t)`.
fn sine_push(offset: f64, amplitude: f64, omega_rad_s: f64) -> Scenario {
    let base = scenario("cable-20m");
    let mut v = serde_json::to_value(base.params()).unwrap();
    v["coupling"]["sines"] = serde_json::json!([]);
    v["disturbance"]["components"] = serde_json::json!([
        {"name": "d1", "description": "slow surge", "offset": offset,
         "sines": [{"amplitude": amplitude, "omega_rad_s": omega_rad_s, "phase_rad": 0.0}]}
    ]);
    let p: ScenarioParams = serde_json::from_value(v).unwrap();
    p.check().expect("checked")
}

/// A surge past the cable's pull: `d = 60 + 50 sin t` peaks at 110 m/s^2 against the 150 N /
/// 1.4 kg = 107.1 m/s^2 the cable can pull with `g = 1`. The ceiling, parked 2-50 mm inside the
/// downwind bound, is pushed out by the overload (about 0.1 m), so it fails downwind, while the
/// full-pull path runs far upwind and proves nothing: the paths leave the draw undecided. A path
/// that waits further upwind absorbs the overload, and the DP pass finds it (its witness is
/// integrated on the grid).
#[test]
fn a_surge_the_ceiling_cannot_ride_is_rescued_by_the_dp() {
    let s = sine_push(60.0, 50.0, 1.0);
    let ev = evaluator(&s);
    let o = oracle(&ev).unwrap();
    assert_eq!((o.verdict, o.proof), (Verdict::Feasible, Proof::DpWitness));
    assert_eq!(o.fail_by_s, None);
    // The same surge well past the pull (130 m/s^2 at the peak, over 1 rad of each period): no
    // room in a 10 m band absorbs 23 m/s^2 for a second, and the kernel says so on both grids.
    let o = oracle(&evaluator(&sine_push(60.0, 70.0, 1.0))).unwrap();
    assert_eq!(o.verdict, Verdict::Infeasible, "{o:?}");
}

/// The DP's infeasible verdicts on the linearised gust's draws are failed by every controller.
#[test]
fn dp_infeasible_draws_are_failed_by_every_controller() {
    let lin = scenario("unknown-delay-linear");
    let specs = three_controllers();
    let mut seen = 0;
    for k in 0..400 {
        let s = lin.sample(k, 617).unwrap();
        let ev = evaluator(&s);
        let o = oracle(&ev).unwrap();
        assert_ne!(o.verdict, Verdict::Undecided, "sample {k}");
        if o.proof != Proof::DpKernel {
            continue;
        }
        seen += 1;
        for spec in &specs {
            let m = ev.metrics(&mut ev.workspace(), spec);
            assert!(m.t_error_s.is_some(), "sample {k}: {spec:?} survives");
        }
    }
    assert!(seen >= 3, "{seen}");
}

/// The lane pass (`oracles`) equals the oracle of each realisation, bit for bit, on draws of both
/// gusts (every proof kind the paths give) and on the constructed pushes above.
#[test]
fn the_lane_pass_equals_the_oracle_of_each() {
    use tautline_control::oracles;
    let mut evs = Vec::new();
    for name in ["unknown-delay", "unknown-delay-linear"] {
        let sc = scenario(name);
        evs.extend((0..150).map(|k| evaluator(&sc.sample(k, 617).unwrap())));
    }
    for s in [
        constant_push(-3.0),
        constant_push(7.0),
        constant_push(120.0),
        sine_push(60.0, 50.0, 1.0),
        scenario("table2"),
        scenario("cable-20m"),
    ] {
        evs.push(evaluator(&s));
    }
    let want: Vec<String> = evs.iter().map(|ev| format!("{:?}", oracle(ev))).collect();
    let got: Vec<String> = oracles(&evs).iter().map(|o| format!("{o:?}")).collect();
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g, w, "realisation {k}");
    }
    let kinds: std::collections::BTreeSet<String> = want
        .iter()
        .map(|w| {
            w.split("proof: ")
                .nth(1)
                .unwrap_or("")
                .split(',')
                .next()
                .unwrap_or("")
                .to_owned()
        })
        .collect();
    assert!(kinds.len() >= 4, "{kinds:?}");
}
