//! Realised scenarios of the `uncertainty` section run through the unchanged plant and
//! evaluator: the tabulated gust reaches the stage table and the off-grid stages, and a sample's
//! cost depends only on `(seed, index)` and the gains.

mod common;

use common::*;
use tautline_control::TuavPlant;
use tautline_dynamics::{Plant, Stage};
use tautline_model::SignalTable;
use tautline_model::fixtures::load_scenario;
use tautline_model::scenario::uncertainty::GUST_COMPONENT;

#[test]
fn the_plant_reads_the_realised_gust_on_and_off_the_grid() {
    let s = load_scenario("unknown-delay").unwrap();
    let r = s.sample(3, 617).unwrap();
    let plant = TuavPlant::new(&r);
    let (h, n) = (r.time.step_s, r.n_steps());
    let g = SignalTable::new(&r.coupling, h, n);
    let d = SignalTable::new(&r.disturbance_signal(), h, n);
    assert_eq!(plant.stage_table().len(), 2 * n + 1);
    for (i, gd) in plant.stage_table().iter().enumerate() {
        assert_eq!(*gd, [g.as_slice()[i], d.as_slice()[i]], "point {i}");
    }
    // The gust is in d: the same realisation without its gust component differs by the gust's
    // table (to rounding of the sum, 1e-12 m/s^2).
    let gust = r
        .disturbance
        .component(GUST_COMPONENT)
        .unwrap()
        .table
        .clone()
        .unwrap();
    let mut without = r.params().clone();
    without
        .disturbance
        .components
        .retain(|c| c.name != GUST_COMPONENT);
    let plain = SignalTable::new(&without.disturbance.signal(), h, n);
    let moved = (0..=2 * n)
        .map(|i| (d.as_slice()[i] - plain.as_slice()[i] - gust.as_slice()[i]).abs())
        .fold(0.0, f64::max);
    assert!(moved < 1e-12, "{moved}");
    assert!(gust.as_slice().iter().any(|v| v.abs() > 0.1));
    // An off-grid stage (a step split at a delay breakpoint) evaluates d(t) with the gust
    // interpolated linearly between its stage points.
    let (c, form) = plant.drag_parts();
    let y = [0.3, -0.7];
    let u = -5.0;
    for t in [0.123_456_7, 4.000_25, 9.999_9] {
        let f = plant.rhs(Stage::at(t), &y, u);
        let want = form.accel(c, y[1]) + r.coupling.value(t) * u + r.disturbance_signal().value(t);
        assert_eq!(f[0], y[1]);
        assert!((f[1] - want).abs() < 1e-12, "t = {t}: {} vs {want}", f[1]);
        let j = (t / (0.5 * h)).floor() as usize;
        assert!(
            (gust.value(t) - gust.as_slice()[j]).abs()
                <= (gust.as_slice()[j + 1] - gust.as_slice()[j]).abs() + 1e-15
        );
    }
}

#[test]
fn a_samples_cost_depends_only_on_seed_index_and_gains() {
    // Common random numbers: every controller evaluated on sample k sees the same plant,
    // whether the sample was drawn alone or after others, in this thread or another.
    let s = load_scenario("unknown-delay").unwrap();
    let specs = [rtdc(RTDC_OK), rc(RC_OK)];
    let cost = |sc: &tautline_model::Scenario, i: usize| {
        let ev = evaluator(sc);
        let mut ws = ev.workspace();
        ev.fitness_of(&mut ws, &specs[i])
    };
    let alone = s.sample(5, 617).unwrap();
    let mut later = None;
    for k in 0..=5 {
        later = Some(s.sample(k, 617).unwrap());
    }
    let later = later.unwrap();
    let s2 = s.clone();
    let threaded = std::thread::spawn(move || s2.sample(5, 617).unwrap())
        .join()
        .unwrap();
    for i in 0..specs.len() {
        let a = cost(&alone, i);
        eprintln!(
            "sample 5 of seed 617 (tau = {} s): controller {i} fitness {a}",
            alone.plant.delay_s
        );
        assert!(a.is_finite(), "controller {i}: {a}");
        assert_eq!(a.to_bits(), cost(&later, i).to_bits());
        assert_eq!(a.to_bits(), cost(&threaded, i).to_bits());
    }
    // Another sample is another plant.
    let other = s.sample(6, 617).unwrap();
    assert_ne!(cost(&alone, 0).to_bits(), cost(&other, 0).to_bits());
}

/// The scenario check's bound on the initial state is the evaluator's divergence bound: a file
/// that passes the check builds an evaluator.
#[test]
fn the_initial_state_bound_is_the_divergence_bound() {
    let spec = tautline_dynamics::SimSpec::new(1e-3, 1.0, 0.1, 0.2);
    assert_eq!(
        tautline_model::scenario::INITIAL_STATE_BOUND,
        spec.divergence_bound
    );
}
