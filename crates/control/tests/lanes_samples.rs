//! Monte Carlo realisations in lanes (`tautline_control::metrics_of_samples`): every metric of
//! every realisation equal, bit for bit, to the scalar driver's, at every lane width this machine
//! runs, for the three kernels (RTDC, RC with its filter, the algebraic RC), on draws that
//! complete, fail by the error bound and settle.

mod common;

use common::widths;
use tautline_control::{
    ControllerKind, EvalOptions, Evaluator, LaneWidth, Metrics, RunEnd, metrics_of_samples,
};
use tautline_model::fixtures::load_scenario;

/// Every field, bits included (`Debug` prints `-0.0` and `NaN` as such).
fn bits(m: &Metrics) -> String {
    format!("{m:?}")
}

fn evaluators(name: &str, n: u64) -> Vec<Evaluator> {
    let sc = load_scenario(name).unwrap();
    (0..n)
        .map(|k| Evaluator::new(&sc.sample(k, 617).unwrap(), EvalOptions::default()).unwrap())
        .collect()
}

#[test]
fn samples_in_lanes_equal_the_scalar_driver() {
    let specs = [
        ControllerKind::Rtdc.spec(&[6.0, 1.13, 0.0, 413.7]).unwrap(),
        ControllerKind::Rtdc.spec(&[2.0, 0.5, 3.0, 40.0]).unwrap(),
        ControllerKind::Rc
            .spec(&[18.53, 13.89, 10.35, 1.35, 0.0])
            .unwrap(),
        ControllerKind::Rc
            .spec(&[3.125, 0.977, 2.5, 1.0, 0.0])
            .unwrap(),
        ControllerKind::Rc.spec(&[8.0, 2.0, 4.0, 2.0, 0.3]).unwrap(),
    ];
    for name in ["unknown-delay", "unknown-delay-linear"] {
        let evs = evaluators(name, 41);
        for spec in &specs {
            let want: Vec<Metrics> = evs
                .iter()
                .map(|ev| ev.metrics(&mut ev.workspace(), spec))
                .collect();
            let ends = |e: RunEnd| want.iter().filter(|m| m.outcome == e).count();
            for w in widths() {
                let (got, stats) = metrics_of_samples(&evs, spec, w).unwrap();
                assert_eq!(
                    stats.scalar_candidates, 0,
                    "{name} {spec:?} {w:?}: all in lanes"
                );
                assert_eq!(stats.lane_candidates, evs.len());
                for (k, (g, m)) in got.iter().zip(&want).enumerate() {
                    assert_eq!(bits(g), bits(m), "{name} sample {k} {spec:?} {w:?}");
                }
            }
            // The linearised gust's draws fail for every controller here; the physical gust's
            // complete: both kinds of run are compared.
            if name == "unknown-delay-linear" {
                assert!(ends(RunEnd::ErrorBound) > 0, "{spec:?}: no failed run");
            }
            assert!(
                ends(RunEnd::Completed) > 0,
                "{name} {spec:?}: no completed run"
            );
        }
    }
}

/// A sample the kernel cannot take (a cable with a minimum tension above 0) goes through the
/// scalar driver, in its place.
#[test]
fn a_sample_the_kernel_cannot_take_runs_scalar() {
    let sc = load_scenario("unknown-delay").unwrap();
    let mut v = serde_json::to_value(sc.params()).unwrap();
    v["cable"]["tension_min_n"] = serde_json::json!(2.0);
    let odd: tautline_model::scenario::ScenarioParams = serde_json::from_value(v).unwrap();
    let odd = odd.check().unwrap();
    let mut evs = evaluators("unknown-delay", 9);
    evs.insert(
        4,
        Evaluator::new(&odd.sample(4, 617).unwrap(), EvalOptions::default()).unwrap(),
    );
    let spec = ControllerKind::Rc.spec(&[8.0, 2.0, 4.0, 2.0, 0.3]).unwrap();
    let (got, stats) = metrics_of_samples(&evs, &spec, LaneWidth::Auto).unwrap();
    assert_eq!((stats.scalar_candidates, stats.lane_candidates), (1, 9));
    for (g, ev) in got.iter().zip(&evs) {
        assert_eq!(bits(g), bits(&ev.metrics(&mut ev.workspace(), &spec)));
    }
}
