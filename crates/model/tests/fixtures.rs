//! The fixture loader: the shipped files load, and bad files fail with messages naming the field.

use std::path::Path;

use tautline_model::fixtures::{self, load_json, load_scenario, load_table1};
use tautline_model::scenario::ScenarioParams;
use tautline_model::{DragForm, FixtureError};

fn table1_text() -> String {
    std::fs::read_to_string(fixtures::default_table1_path()).expect("table1.json is shipped")
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn shipped_table1_loads_with_expected_units() {
    let t = fixtures::load_default_table1().unwrap();
    assert_eq!(t.uav_mass_kg, 1.4);
    assert_eq!(t.cable_diameter_m, 0.003);
    // c = C rho S / (2 m), reading.md: 0.174929 1/m
    assert!((t.drag_c_per_m() - 0.8 * 1.2245 * 0.5 / 2.8).abs() < 1e-15);
    assert!((t.drag_c_per_m() - 0.174929).abs() < 1e-6);
    // G = m g0 = 13.734 N with g0 = 9.81
    assert!((t.weight_n() - 13.734).abs() < 1e-12);
}

#[test]
fn remark1_cable_weight_and_drag_match_the_paper() {
    let t = fixtures::load_default_table1().unwrap();
    let paper = fixtures::load_paper_values().unwrap();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    // Tolerance 0.5 %: the paper rounds to 3 significant figures.
    assert!(
        rel(t.cable_weight_n(), paper.cable_weight.value) < 0.005,
        "{}",
        t.cable_weight_n()
    );
    let drag = t.cable_drag_n(
        t.reference_wind_speed_m_s,
        tautline_model::CableDragForm::PaperRemark1,
    );
    assert!(rel(drag, paper.cable_drag.value) < 0.005, "{drag}");
    // The textbook half-dynamic-pressure form is a factor 2 off, which is why it is not the default.
    let half = t.cable_drag_n(
        t.reference_wind_speed_m_s,
        tautline_model::CableDragForm::DynamicPressure,
    );
    assert!(rel(half, paper.cable_drag.value) > 0.4);
    // Remark 1's "about 10 N": steady tension balancing d1's mean, m * 7 m/s^2.
    let sc = load_scenario("table2").unwrap();
    let d1 = sc.disturbance.component("d1").unwrap();
    assert!(rel(sc.plant.mass_kg * d1.offset, paper.typical_tension.value) < 0.05);
}

#[test]
fn paper_values_hold_table2() {
    let p = fixtures::load_paper_values().unwrap();
    assert_eq!(p.table2_fitness("rtdc", 100), Some(0.0070));
    assert_eq!(p.table2_fitness("rc", 1), Some(1187.8993));
    assert_eq!(p.table2_fitness("rc", 2), None);
    assert_eq!(p.table2_fitness("pid", 1), None);
    assert_eq!(p.critical_cable_angle.unit, "rad");
    // 1.18 rad printed next to 67.6 degrees: consistent to the printed precision.
    assert!(
        (p.critical_cable_angle.value.to_degrees() - p.critical_cable_angle_deg.value).abs() < 0.3
    );
}

#[test]
fn both_scenarios_load_and_derive_their_quantities() {
    let names = fixtures::scenario_names().unwrap();
    assert!(names.contains(&"table2".to_owned()) && names.contains(&"cable-20m".to_owned()));
    let s = load_scenario("table2").unwrap();
    assert_eq!(s.name, "table2");
    assert_eq!(s.n_steps(), 10_000);
    assert_eq!(s.plant.drag_form, DragForm::Signed);
    assert!((s.plant.c_per_m() - 0.174929).abs() < 1e-6);
    assert!((s.g_lo() - 0.8).abs() < 1e-15 && (s.g_hi() - 1.2).abs() < 1e-15);
    assert_eq!(s.tau_hat_s(), s.controller_knowledge.tau_max_s);
    assert!(!s.tuning.stability_constraint.enabled);
    let (lo, hi) = s.input_bounds_m_s2().unwrap();
    assert!((lo + 150.0 / 1.4).abs() < 1e-12 && hi == 0.0);
    let d = s.disturbance_signal();
    assert!((d.value(0.0) - 7.0).abs() < 1e-15);
    let t = 0.3;
    assert!((d.value(t) - (7.0 + (2.0 * t).sin() + 0.5 * (20.0 * t).sin())).abs() < 1e-12);

    let c = load_scenario("cable-20m").unwrap();
    assert_eq!(c.plant.delay_s, 0.1);
    assert!(c.controller_knowledge.tau_max_s >= c.plant.delay_s);
    assert!(c.tuning.stability_constraint.enabled);

    // A path works too and gives the same scenario.
    let by_path = load_scenario(fixtures::resolve_scenario("table2").to_str().unwrap()).unwrap();
    assert_eq!(by_path, s);
}

#[test]
fn unknown_scenario_name_is_reported() {
    let err = load_scenario("no-such-scenario").unwrap_err();
    assert!(matches!(err, FixtureError::UnknownScenario { .. }), "{err}");
    let msg = err.to_string();
    assert!(msg.contains("no-such-scenario"), "{msg}");
    // The message lists the scenarios that exist, and shows the fixtures folder without the
    // build tree's `crates/model/../..`.
    assert!(msg.contains("table2") && msg.contains("cable-20m"), "{msg}");
    assert!(!msg.contains("model/../.."), "{msg}");
}

fn table1_with(replace: &str, with: &str) -> String {
    let t = table1_text();
    assert!(t.contains(replace), "fixture changed: {replace}");
    t.replacen(replace, with, 1)
}

fn table1_error(text: &str) -> FixtureError {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "t1.json", text);
    load_table1(&p).unwrap_err()
}

#[test]
fn bad_table1_negative_mass_names_field_and_value() {
    let err = table1_error(&table1_with("\"value\": 1.4,", "\"value\": -1.4,"));
    let msg = err.to_string();
    assert_eq!(err.field(), Some("uav_mass.value"));
    assert!(
        msg.contains("uav_mass.value") && msg.contains("-1.4") && msg.contains("> 0"),
        "{msg}"
    );
}

#[test]
fn bad_table1_missing_field_is_named() {
    let t = table1_text();
    let start = t.find("  \"cable_diameter\"").unwrap();
    let end = start + t[start..].find('\n').unwrap() + 1;
    let text = format!("{}{}", &t[..start], &t[end..]);
    let err = table1_error(&text);
    assert!(err.to_string().contains("cable_diameter"), "{err}");
}

#[test]
fn bad_table1_nan_and_text_are_rejected_naming_field() {
    let err = table1_error(&table1_with("\"value\": 0.0125,", "\"value\": NaN,"));
    assert_eq!(err.field(), Some("cable_linear_density.value"), "{err}");
    let err = table1_error(&table1_with("\"value\": 1.2245,", "\"value\": \"heavy\","));
    assert_eq!(err.field(), Some("air_density.value"), "{err}");
    assert!(err.to_string().contains("heavy"), "{err}");
    // A number too large for f64 parses as an error too, not as infinity.
    let err = table1_error(&table1_with("\"value\": 40.0,", "\"value\": 1e999,"));
    assert_eq!(err.field(), Some("uav_max_lift.value"), "{err}");
}

#[test]
fn bad_table1_unit_unknown_field_and_weak_lift() {
    let err = table1_error(&table1_with("\"unit\": \"kg\"", "\"unit\": \"g\""));
    assert_eq!(err.field(), Some("uav_mass.unit"), "{err}");
    let err = table1_error(&table1_with(
        "\"symbol\": \"S\",",
        "\"symbol\": \"S\", \"colour\": 1,",
    ));
    assert!(err.to_string().contains("colour"), "{err}");
    assert_eq!(err.field(), Some("uav_area.colour"), "{err}");
    let err = table1_error(&table1_with("\"value\": 40.0,", "\"value\": 10.0,"));
    assert_eq!(err.field(), Some("uav_max_lift.value"), "{err}");
    assert!(err.to_string().contains("weight"), "{err}");
}

fn scenario_text() -> String {
    std::fs::read_to_string(fixtures::resolve_scenario("table2")).unwrap()
}

fn scenario_error(text: &str) -> FixtureError {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "s.json", text);
    load_scenario(p.to_str().unwrap()).unwrap_err()
}

fn edit_scenario(f: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(&scenario_text()).unwrap();
    f(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

/// Sets `v[path[0]][path[1]]... = value`.
fn set(v: &mut serde_json::Value, path: &[&str], value: serde_json::Value) {
    let mut at = v;
    for key in path {
        at = &mut at[*key];
    }
    *at = value;
}

#[test]
fn bad_scenarios_name_the_field() {
    use serde_json::json;
    let cases: [(&[&str], serde_json::Value, &str); 15] = [
        (&["plant", "mass_kg"], json!(-1.0), "plant.mass_kg"),
        (&["plant", "delay_s"], json!(0.0), "plant.delay_s"),
        // Shorter than one step (time.step_s = 0.001).
        (&["plant", "delay_s"], json!(0.0004), "plant.delay_s"),
        (
            &["controller_knowledge", "tau_max_s"],
            json!(0.2),
            "controller_knowledge.tau_max_s",
        ),
        (&["time", "horizon_s"], json!(10.0005), "time.horizon_s"),
        (&["time", "step_s"], json!(-0.001), "time.step_s"),
        (
            &["cable", "tension_max_n"],
            json!(0.0),
            "cable.tension_max_n",
        ),
        (
            &["cable", "break_load_n"],
            json!(100.0),
            "cable.break_load_n",
        ),
        (&["search", "rtdc", "k"], json!([5.0, 5.0]), "search.rtdc.k"),
        (&["coupling", "offset"], json!(0.1), "coupling"),
        (&["tuning", "population"], json!(1), "tuning.population"),
        (&["guub", "tau_hat_s"], json!(2.0), "guub.tau_hat_s"),
        (
            &["plant", "drag_form"],
            json!("quadratic"),
            "plant.drag_form",
        ),
        (&["plant", "wind"], json!(3.0), "plant.wind"),
        (&["fitness", "k_e"], json!("small"), "fitness.k_e"),
    ];
    for (path, value, field) in cases {
        let err = scenario_error(&edit_scenario(|v| set(v, path, value)));
        assert_eq!(err.field(), Some(field), "{err}");
        assert!(err.to_string().contains(field), "{err}");
    }
}

#[test]
fn scenario_message_has_the_agreed_shape() {
    let err = scenario_error(&edit_scenario(|v| v["plant"]["mass_kg"] = (-1.0).into()));
    assert!(
        err.to_string()
            .ends_with("scenario table2: field plant.mass_kg = -1 must be > 0"),
        "{err}"
    );
}

#[test]
fn scenario_roundtrips_through_serde() {
    let p: ScenarioParams = load_json(&fixtures::resolve_scenario("cable-20m")).unwrap();
    let back: ScenarioParams = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
    assert_eq!(p, back);
}

#[test]
fn a_file_cut_short_says_where_in_words() {
    let text = scenario_text();
    // Cut right after the first top-level entry's comma, and inside the `time` object.
    let top = &text[..text.find(",\n").unwrap() + 2];
    let err = scenario_error(top);
    assert_eq!(
        err.field(),
        Some("(top level, where its next entry should begin)"),
        "{err}"
    );
    let inner = &text[..text.find("\"step_s\"").unwrap()];
    let err = scenario_error(inner);
    let field = err.field().unwrap();
    assert!(
        field.ends_with("(where its next entry should begin)") && !field.contains('?'),
        "{err}"
    );
}

#[test]
fn bad_tether_sections_name_the_field_and_value() {
    use serde_json::json;
    let cases: [(&str, serde_json::Value, &str, &str); 10] = [
        (
            "axial_stiffness_n",
            json!(0.0),
            "tether.axial_stiffness_n",
            "= 0 must be > 0",
        ),
        (
            "axial_stiffness_n",
            json!(-5.0),
            "tether.axial_stiffness_n",
            "= -5 must be > 0",
        ),
        (
            "altitude_bandwidth_rad_s",
            json!(0.0),
            "tether.altitude_bandwidth_rad_s",
            "= 0 must be > 0",
        ),
        (
            "axial_damping_n_s",
            json!(-0.5),
            "tether.axial_damping_n_s",
            "= -0.5 must be >= 0",
        ),
        (
            "segments",
            json!(0),
            "tether.segments",
            "= 0 must be in [1, 2000]",
        ),
        (
            "segments",
            json!(2001),
            "tether.segments",
            "= 2001 must be in [1, 2000]",
        ),
        (
            "winch_time_constant_s",
            json!(0.0),
            "tether.winch_time_constant_s",
            "= 0 must be > 0",
        ),
        (
            "winch_mass_kg",
            json!(-0.1),
            "tether.winch_mass_kg",
            "= -0.1 must be > 0",
        ),
        (
            "hover_altitude_m",
            json!(-12.0),
            "tether.hover_altitude_m",
            "= -12 must be > 0",
        ),
        (
            "source",
            json!({"ea": "typo"}),
            "tether.source",
            "= \"ea\" must name a tether field",
        ),
    ];
    for (key, value, field, tail) in cases {
        let text = edit_scenario(|v| v["tether"] = json!({ key: value }));
        let err = scenario_error(&text);
        assert_eq!(err.field(), Some(field), "{err}");
        assert!(
            err.to_string().contains(&format!("{field} {tail}")),
            "{err}"
        );
    }
    // Wrong types and unknown keys are named by the parser.
    for (section, field) in [
        (
            json!({"axial_stiffness_n": "stiff"}),
            "tether.axial_stiffness_n",
        ),
        (json!({"segments": -3}), "tether.segments"),
        (json!({"ea": 1.0}), "tether"),
    ] {
        let err = scenario_error(&edit_scenario(|v| v["tether"] = section.clone()));
        assert!(err.field().is_some_and(|f| f.starts_with(field)), "{err}");
    }
}

#[test]
fn a_tether_section_round_trips_and_its_absence_serialises_as_before() {
    let p: ScenarioParams = load_json(&fixtures::resolve_scenario("cable-20m")).unwrap();
    assert!(p.tether.is_none());
    assert!(!serde_json::to_string(&p).unwrap().contains("tether"));
    let text = edit_scenario(|v| {
        v["tether"] = serde_json::json!({"axial_stiffness_n": 3100.0, "segments": 8,
            "source": {"axial_stiffness_n": "a compliant tether"}})
    });
    let dir = tempfile::tempdir().unwrap();
    let path = write(dir.path(), "t.json", &text);
    let s = load_scenario(path.to_str().unwrap()).unwrap();
    let t = s.tether.as_ref().unwrap();
    assert_eq!(t.axial_stiffness_n, Some(3100.0));
    assert_eq!(t.segments, Some(8));
    assert_eq!(t.axial_damping_n_s, None);
    let back: ScenarioParams =
        serde_json::from_str(&serde_json::to_string(s.params()).unwrap()).unwrap();
    assert_eq!(&back, s.params());
}
