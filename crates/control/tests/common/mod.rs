//! Shared helpers of the integration tests.
#![allow(
    dead_code,
    missing_docs,
    reason = "shared test helpers: each test binary uses a part"
)]

use tautline_control::{ControllerKind, ControllerSpec, EvalOptions, Evaluator, LaneWidth};
use tautline_model::scenario::{Scenario, ScenarioParams, TensionLimit};

pub fn table2() -> Scenario {
    tautline_model::fixtures::load_scenario("table2").expect("table2 scenario")
}

/// `table2` with edits applied to its parameters.
pub fn table2_with(edit: impl FnOnce(&mut ScenarioParams)) -> Scenario {
    let mut p = table2().params().clone();
    edit(&mut p);
    p.check().expect("edited scenario is valid")
}

pub fn unlimited(p: &mut ScenarioParams) {
    p.cable.limit = TensionLimit::Unlimited;
}

pub fn evaluator(s: &Scenario) -> Evaluator {
    Evaluator::new(s, EvalOptions::default()).expect("evaluator")
}

pub fn rtdc(p: [f64; 4]) -> ControllerSpec {
    ControllerKind::Rtdc.spec(&p).expect("valid rtdc gains")
}

pub fn rc(p: [f64; 5]) -> ControllerSpec {
    ControllerKind::Rc.spec(&p).expect("valid rc gains")
}

/// Gains for which both loops complete table2 (bounded for 10 s), found by hand.
pub const RTDC_OK: [f64; 4] = [5.0, 1.0, 1.0, 200.0];
pub const RC_OK: [f64; 5] = [1.0, 0.3, 1.0, 2.0, 0.01];

/// Largest absolute difference of positions between two runs over their common nodes.
pub fn max_dx(a: &tautline_control::Trajectory, b: &tautline_control::Trajectory) -> f64 {
    a.points
        .iter()
        .zip(&b.points)
        .map(|(p, q)| (p.x_m - q.x_m).abs())
        .fold(0.0, f64::max)
}

/// Every lane width this CPU runs.
pub fn widths() -> Vec<LaneWidth> {
    [
        LaneWidth::Scalar,
        LaneWidth::Avx2,
        LaneWidth::Avx512,
        LaneWidth::Auto,
    ]
    .into_iter()
    .filter(|w| w.lanes().is_ok())
    .collect()
}
