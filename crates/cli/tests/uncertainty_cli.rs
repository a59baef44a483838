//! A scenario file with a bad `uncertainty` section is bad input: exit code 2, the field and
//! the value named, nothing written.

use std::process::Command;

fn scenario_with(uncertainty: serde_json::Value) -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/scenarios/cable-20m.json"
    );
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["uncertainty"] = uncertainty;
    v
}

fn simulate(file: &serde_json::Value) -> (Option<i32>, String, bool) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.json");
    std::fs::write(&path, file.to_string()).unwrap();
    let target = dir.path().join("out");
    let out = Command::new(env!("CARGO_BIN_EXE_tautline"))
        .args(["simulate", "--scenario"])
        .arg(&path)
        .args(["--controller", "rtdc", "--params", "5,1,1,200", "--out"])
        .arg(&target)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    (out.status.code(), err, target.exists())
}

#[test]
fn bad_uncertainty_exits_2_naming_field_and_value() {
    use serde_json::json;
    for (u, needles) in [
        (
            json!({"quantities": {"plant.delay_s": {"uniform": [0.05, 0.5]}}}),
            &[
                "field uncertainty.quantities.plant.delay_s",
                "hi = 0.5",
                "tau_max_s = 0.2",
            ][..],
        ),
        (
            json!({"quantities": {"plant.mass_kg": {"uniform": [1.6, 1.2]}}}),
            &["uncertainty.quantities.plant.mass_kg.uniform", "[1.6, 1.2]"][..],
        ),
        (
            json!({"quantities": {"coupling.offset": {"uniform": [0.2, 1.0]}}}),
            &["uncertainty.quantities.coupling.offset", "least g_lo = 0"][..],
        ),
        (
            json!({"quantities": {"plant.mass_kg": {"gamma": [1.0, 2.0]}}}),
            &[
                "uncertainty.quantities.plant.mass_kg",
                "unknown variant `gamma`",
            ][..],
        ),
    ] {
        let (code, err, wrote) = simulate(&scenario_with(u));
        assert_eq!(code, Some(2), "{err}");
        for n in needles {
            assert!(err.contains(n), "{err:?} lacks {n:?}");
        }
        assert!(!wrote);
    }
}
