//! The planar-cable run's divergence bound on the UAV's position: a parameter of the run
//! (`PlanarSetup::with_divergence_bound`, default `CABLE_DIVERGENCE_BOUND_M`), checked once, and
//! the step at which a run that blows up numerically ends depends on it.

use tautline_control::metrics::RunEnd;
use tautline_control::{ControllerKind, EvalOptions};
use tautline_dynamics::DIVERGENCE_BOUND;
use tautline_model::fixtures;
use tautline_planar::{
    CABLE_DIVERGENCE_BOUND_M, CableTable, Integrator, Model, PlanarError, PlanarSetup,
    default_tether_path, load_tether,
};

/// `cable-20m` with a gust amplitude of 1e8 m/s^2 and an error bound of 1e12 m, on a fixed
/// 20 m mesh stepped by the semi-implicit backward Euler: a run that blows up numerically.
fn blowing_up() -> PlanarSetup {
    let path = fixtures::resolve_scenario("cable-20m");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["disturbance"]["components"][0]["sines"][0]["amplitude"] = 1e8.into();
    v["fitness"]["e_bound_m"] = 1e12.into();
    let file =
        std::env::temp_dir().join(format!("tautline-blowing-up-{}.json", std::process::id()));
    std::fs::write(&file, v.to_string()).unwrap();
    let scenario = fixtures::load_scenario(file.to_str().unwrap()).unwrap();
    std::fs::remove_file(&file).unwrap();
    let table = CableTable::from_table1(&fixtures::load_default_table1().unwrap());
    let tether = load_tether(&default_tether_path())
        .unwrap()
        .check(20.0)
        .unwrap();
    PlanarSetup::new(
        Model::PlanarCable,
        &scenario,
        table,
        tether,
        EvalOptions::default(),
    )
    .unwrap()
    .with_integrator(Integrator::ImexEuler)
    .with_remesh(false)
}

#[test]
fn the_bound_is_a_checked_parameter_and_decides_when_a_blow_up_ends() {
    let setup = blowing_up();
    for bad in [0.0, -1.0, f64::NAN] {
        let e = setup.clone().with_divergence_bound(bad).unwrap_err();
        assert!(
            matches!(&e, PlanarError::Invalid { field, .. } if field == "divergence_bound_m"),
            "{e}"
        );
    }
    let spec = ControllerKind::Rtdc.spec(&[5.0, 1.0, 1.0, 200.0]).unwrap();
    let steps = |s: &PlanarSetup| {
        let r = s.run(&spec, false).unwrap();
        assert_eq!(r.metrics.outcome, RunEnd::Diverged);
        r.metrics.steps
    };
    let default = steps(&setup);
    let same = steps(
        &setup
            .clone()
            .with_divergence_bound(CABLE_DIVERGENCE_BOUND_M)
            .unwrap(),
    );
    let driver = steps(
        &setup
            .clone()
            .with_divergence_bound(DIVERGENCE_BOUND)
            .unwrap(),
    );
    assert_eq!((default, same, driver), (84, 84, 85));
}
