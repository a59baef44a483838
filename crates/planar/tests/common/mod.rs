//! The set-up the planar tests, the integrator example and the bench share (the example and the
//! bench include it by `#[path]`): `cable-20m` with Table 1's cable and the default tether file.
#![allow(dead_code, reason = "each binary uses a part")]

use tautline_control::EvalOptions;
use tautline_model::fixtures;
use tautline_model::scenario::Scenario;
use tautline_planar::{
    CableTable, Model, PlanarSetup, Tether, TetherParams, default_tether_path, load_tether,
};

/// The scenario `cable-20m`.
pub fn cable_20m() -> Scenario {
    fixtures::load_scenario("cable-20m").expect("cable-20m")
}

/// Table 1's cable constants.
pub fn table1_cable() -> CableTable {
    CableTable::from_table1(&fixtures::load_default_table1().expect("table 1"))
}

/// The default tether file's cable, `edit`ed, cut to `length_m`.
pub fn tether_with(length_m: f64, edit: impl FnOnce(&mut TetherParams)) -> Tether {
    let mut params = load_tether(&default_tether_path()).expect("tether file");
    edit(&mut params);
    params.check(length_m).expect("tether")
}

/// The default tether file's cable cut to `length_m`.
pub fn tether_at(length_m: f64) -> Tether {
    tether_with(length_m, |_| {})
}

/// `cable-20m` on `model` with `tether`.
pub fn cable_20m_on(model: Model, tether: Tether) -> PlanarSetup {
    PlanarSetup::new(
        model,
        &cable_20m(),
        table1_cable(),
        tether,
        EvalOptions::default(),
    )
    .expect("set-up")
}
