//! The reproduction's "Beyond the reduced model" section on a small set-up: the `summary.json`
//! keys of the contract exist and hold finite numbers, and an entry is a direct
//! `tautline-planar` run of the same gains, bit for bit.

use tautline_control::{ControllerKind, EvalOptions, Evaluator};
use tautline_model::fixtures;
use tautline_planar::{CableTable, Model, PlanarSetup, default_tether_path, load_tether};
use tautline_reproduce::entries::{PlanarConfig, PlanarWinner, scenario_segment};
use tautline_reproduce::planar_study::run;

const RTDC: [f64; 4] = [5.0, 1.0, 1.0, 200.0];
const RC: [f64; 5] = [1.0, 0.3, 1.0, 2.0, 0.01];

fn winners() -> Vec<PlanarWinner> {
    let cable = fixtures::load_scenario("cable-20m").unwrap();
    let unknown = fixtures::load_scenario("unknown-delay").unwrap().nominal();
    vec![
        PlanarWinner {
            key: scenario_segment("cable-20m", None),
            scenario: cable,
            controller: ControllerKind::Rtdc,
            params: RTDC.to_vec(),
        },
        PlanarWinner {
            key: scenario_segment("unknown-delay", Some("worst")),
            scenario: unknown,
            controller: ControllerKind::Rc,
            params: RC.to_vec(),
        },
    ]
}

#[test]
fn the_section_gives_the_contract_keys_and_direct_runs_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let (figs, data) = (dir.path().join("figures"), dir.path().join("data"));
    std::fs::create_dir_all(&figs).unwrap();
    std::fs::create_dir_all(&data).unwrap();
    let config = PlanarConfig {
        lengths_m: vec![20.0],
        transmission_lengths_m: vec![20.0, 50.0],
        segments: Some(8),
    };
    let st = run(&winners(), &config, &figs, &data).unwrap();
    assert!(figs.join("planar-transmission-delay.svg").is_file());
    assert!(data.join("planar-transmission-delay.csv").is_file());

    // The keys: planar.<model>.<length_m>.<scenario>.<controller>.{...} and planar.transmission.
    let v = serde_json::to_value(&st.results).unwrap();
    for model in ["planar", "planar-cable"] {
        for (sc, c) in [("cable-20m", "rtdc"), ("unknown-delay:worst", "rc")] {
            let e = &v[model]["20"][sc][c];
            for k in [
                "fitness",
                "peak_tension_winch_n",
                "peak_tension_uav_n",
                "max_altitude_excursion_m",
                "sag_m",
                "reduced_fitness",
            ] {
                let x = e[k]
                    .as_f64()
                    .unwrap_or_else(|| panic!("planar.{model}.20.{sc}.{c}.{k} missing"));
                assert!(x.is_finite() && x >= 0.0, "{model}.{sc}.{c}.{k} = {x}");
            }
            assert!(e["outcome"].is_string());
        }
    }
    let tr = v["transmission"].as_array().unwrap();
    assert_eq!(tr.len(), 2);
    for r in tr {
        for k in ["cable_length_m", "mean_tension_n", "dead_time_s"] {
            assert!(r[k].as_f64().unwrap().is_finite(), "{k}");
        }
        for k in ["gain", "time_constant_s", "dead_time_s"] {
            assert!(r["fopdt"][k].as_f64().unwrap().is_finite(), "fopdt.{k}");
        }
    }
    // The lumped cable sags; the straight one does not.
    let pc = st
        .results
        .get(Model::PlanarCable, 20.0, "cable-20m", ControllerKind::Rtdc)
        .unwrap();
    assert!(pc.sag_m > 0.01 && pc.sag_m < 5.0, "sag {}", pc.sag_m);
    let p = st
        .results
        .get(Model::Planar, 20.0, "cable-20m", ControllerKind::Rtdc)
        .unwrap();
    assert_eq!(p.sag_m, 0.0);

    // One entry against a direct run of the same gains, bit for bit.
    let sc = fixtures::load_scenario("cable-20m").unwrap();
    let table = CableTable::from_table1(&fixtures::load_default_table1().unwrap());
    let mut tp = load_tether(&default_tether_path()).unwrap();
    tp.segments = 8;
    let setup = PlanarSetup::new(
        Model::PlanarCable,
        &sc,
        table,
        tp.check(20.0).unwrap(),
        EvalOptions::default(),
    )
    .unwrap();
    let spec = ControllerKind::Rtdc.spec(&RTDC).unwrap();
    let direct = setup.run(&spec, false).unwrap();
    assert_eq!(pc.fitness.to_bits(), direct.metrics.fitness.to_bits());
    assert_eq!(
        pc.peak_tension_winch_n.to_bits(),
        direct.planar.peak_tension_winch_n.to_bits()
    );
    assert_eq!(
        pc.peak_tension_uav_n.to_bits(),
        direct.planar.peak_tension_uav_n.to_bits()
    );
    assert_eq!(
        pc.max_altitude_excursion_m.to_bits(),
        direct.planar.max_altitude_excursion_m.to_bits()
    );
    assert_eq!(pc.outcome, direct.metrics.outcome);
    // The reduced column is the control crate's run on the same scenario.
    let ev = Evaluator::new(&sc, EvalOptions::default()).unwrap();
    let reduced = ev.fitness_of(&mut ev.workspace(), &spec);
    assert_eq!(pc.reduced_fitness.to_bits(), reduced.to_bits());
    // planar.transmission holds the bench's runs (what `tautline transmission --json` prints).
    let bench = tautline_planar::transmission(&sc, table, tp.check(50.0).unwrap()).unwrap();
    assert_eq!(st.results.transmission[1], bench);
    // The same again on a second run (determinism).
    let again = run(&winners(), &config, &figs, &data).unwrap();
    assert_eq!(again.results, st.results);
}
