//! `tautline simulate --model planar|planar-cable` and `tautline transmission` end to end: the
//! reduced default unchanged, the JSON contracts, the files, bad input as exit code 2.

use std::collections::BTreeSet;

mod common;

use common::{fixture, json_of, loop_args, run};

/// The fixture file `fixtures/<rel>` as JSON.
fn fixture_json(rel: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(fixture(rel)).unwrap()).unwrap()
}

fn keys(v: &serde_json::Value) -> BTreeSet<String> {
    v.as_object().unwrap().keys().cloned().collect()
}

fn with<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    loop_args("simulate", "cable-20m", "rtdc", "5,1,1,200", extra)
}

#[test]
fn reduced_stays_the_default_byte_for_byte() {
    let a = run(&with(&["--json"]));
    let b = run(&with(&["--json", "--model", "reduced"]));
    assert!(a.status.success() && b.status.success());
    assert_eq!(a.stdout, b.stdout);
}

#[test]
fn planar_models_add_exactly_the_three_contract_keys() {
    let reduced = keys(&json_of(&with(&["--json"])));
    for model in ["planar", "planar-cable"] {
        let v = json_of(&with(&["--json", "--model", model]));
        let k = keys(&v);
        let added: BTreeSet<String> = k.difference(&reduced).cloned().collect();
        let want: BTreeSet<String> = [
            "max_altitude_excursion_m",
            "peak_tension_winch_n",
            "peak_tension_uav_n",
        ]
        .map(String::from)
        .into();
        assert_eq!(added, want, "{model}");
        assert!(reduced.is_subset(&k), "{model}");
        for key in &want {
            assert!(v[key].as_f64().unwrap() >= 0.0, "{model} {key}");
        }
        assert_eq!(v["outcome"], "completed", "{model}");
    }
}

#[test]
fn planar_cable_out_writes_trajectory_cable_and_tension_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pc");
    let o = run(&with(&[
        "--model",
        "planar-cable",
        "--segments",
        "8",
        "--cable-length",
        "25",
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let traj = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(traj.starts_with(
        "run,controller,model,t_s,x_m,y_m,e_m,v_m_s,tension_cmd_n,tension_winch_n,tension_uav_n,lift_n,g\n"
    ));
    assert_eq!(traj.lines().count(), 1 + 10_001);
    let cable = std::fs::read_to_string(out.join("cable.csv")).unwrap();
    // Seven shape times (0 to 10 s) of 9 nodes.
    assert_eq!(cable.lines().count(), 1 + 7 * 9);
    for f in ["cable.svg", "tension.svg"] {
        let svg = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("<path"), "{f}");
    }
}

#[test]
fn bad_cable_input_is_exit_2_naming_field_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let tether = dir.path().join("tether.json");
    let mut t: serde_json::Value = fixture_json("planar/tether.json");
    t["axial_stiffness_n"] = serde_json::json!(-1.0);
    std::fs::write(&tether, t.to_string()).unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            with(&["--model", "planar-cable", "--segments", "0"]),
            "tether.segments = 0",
        ),
        (
            with(&["--model", "planar", "--cable-length", "-3"]),
            "cable_length_m = -3",
        ),
        (
            with(&["--model", "planar-cable", "--cable-length", "10"]),
            "cable_length_m = 10 is too short",
        ),
        (
            with(&[
                "--model",
                "planar-cable",
                "--tether",
                tether.to_str().unwrap(),
            ]),
            "tether.axial_stiffness_n = -1",
        ),
        (with(&["--model", "bogus"]), "--model = bogus"),
        (
            with(&["--segments", "4"]),
            "--segments applies to --model planar",
        ),
        (
            with(&["--model", "planar", "--segments", "4"]),
            "--segments applies to --model planar-cable",
        ),
        (
            vec![
                "transmission",
                "--scenario",
                "cable-20m",
                "--cable-length",
                "20,x",
            ],
            "\"x\" is not a number",
        ),
        (
            vec![
                "transmission",
                "--scenario",
                "cable-20m",
                "--cable-length",
                "30,11",
            ],
            "cable_length_m = 11 is too short",
        ),
    ];
    for (args, want) in cases {
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}");
    }
}

#[test]
fn transmission_json_is_the_contract_for_one_length_or_a_list() {
    let v = json_of(&[
        "transmission",
        "--scenario",
        "cable-20m",
        "--cable-length",
        "20,40",
        "--json",
    ]);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(keys(&v), ["runs".to_owned()].into());
    assert_eq!(runs.len(), 2);
    for (r, l) in runs.iter().zip([20.0, 40.0]) {
        assert_eq!(
            keys(r),
            [
                "cable_length_m",
                "dead_time_s",
                "delay_50_s",
                "fopdt",
                "mean_tension_n",
                "quarter_wave_period_s",
                "ringing",
                "uav_force_n",
                "winch_loaded_period_s",
                "xcorr_delay_s"
            ]
            .map(String::from)
            .into()
        );
        assert_eq!(
            keys(&r["fopdt"]),
            [
                "dead_time_s",
                "gain",
                "max_error",
                "rms_error",
                "time_constant_s"
            ]
            .map(String::from)
            .into()
        );
        assert_eq!(
            keys(&r["ringing"]),
            [
                "damping_ratio",
                "low_after_front_over_step",
                "peak_over_step",
                "period_s"
            ]
            .map(String::from)
            .into()
        );
        assert_eq!(r["cable_length_m"], l);
        assert!(r["dead_time_s"].as_f64().unwrap() > 0.0);
    }
    let one = json_of(&["transmission", "--scenario", "cable-20m", "--json"]);
    assert_eq!(one["runs"][0]["cable_length_m"], 20.0);
}

/// The scenario file `cable-20m` with `tether` set to `section`, written into `dir`.
fn scenario_with_tether(dir: &std::path::Path, section: serde_json::Value) -> String {
    let mut s: serde_json::Value = fixture_json("scenarios/cable-20m.json");
    s["tether"] = section;
    let p = dir.join("cable-20m-tether.json");
    std::fs::write(&p, s.to_string()).unwrap();
    p.to_str().unwrap().to_owned()
}

/// `simulate ... --model planar-cable` (with `common`, ending in `--model`) and `transmission`,
/// both on the scenario file `scen`.
fn both_commands<'a>(scen: &'a str, common: &[&'a str]) -> [Vec<&'a str>; 2] {
    [
        [
            &["simulate", "--scenario", scen][..],
            common,
            &["planar-cable"],
        ]
        .concat(),
        vec!["transmission", "--scenario", scen],
    ]
}

#[test]
fn a_scenario_tether_section_equals_the_same_values_given_by_a_tether_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut t: serde_json::Value = fixture_json("planar/tether.json");
    t["axial_stiffness_n"] = serde_json::json!(2e4);
    t["axial_damping_n_s"] = serde_json::json!(2.0);
    t["segments"] = serde_json::json!(10);
    let file = dir.path().join("tether.json");
    std::fs::write(&file, t.to_string()).unwrap();
    let section =
        serde_json::json!({"axial_stiffness_n": 2e4, "axial_damping_n_s": 2.0, "segments": 10});
    let scen = scenario_with_tether(dir.path(), section);
    let common = ["--controller", "rtdc", "--params", "5,1,1,200", "--model"];
    let by_file = json_of(
        &[
            &["simulate", "--scenario", "cable-20m"][..],
            &common,
            &["planar-cable", "--json", "--tether", file.to_str().unwrap()],
        ]
        .concat(),
    );
    let by_section = json_of(
        &[
            &["simulate", "--scenario", scen.as_str()][..],
            &common,
            &["planar-cable", "--json"],
        ]
        .concat(),
    );
    let default = json_of(&with(&["--model", "planar-cable", "--json"]));
    // Only the scenario's name differs (the file's is the same "cable-20m").
    assert_eq!(by_file, by_section);
    assert_ne!(by_file["fitness"], default["fitness"]);
    // The section wins over a --tether file for the fields it states; the file gives the rest.
    let mut soft = t.clone();
    soft["axial_stiffness_n"] = serde_json::json!(5e5);
    let soft_file = dir.path().join("soft.json");
    std::fs::write(&soft_file, soft.to_string()).unwrap();
    let both = json_of(
        &[
            &["simulate", "--scenario", scen.as_str()][..],
            &common,
            &[
                "planar-cable",
                "--json",
                "--tether",
                soft_file.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert_eq!(both, by_section);
    // And a bad section is exit 2 naming the field and the value, for both commands.
    let bad = scenario_with_tether(dir.path(), serde_json::json!({"axial_stiffness_n": -2.0}));
    for args in both_commands(&bad, &common) {
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("tether.axial_stiffness_n = -2 must be > 0"),
            "{err}"
        );
    }
}

#[test]
fn a_cable_too_stiff_damped_or_fine_to_integrate_is_exit_2_before_it_runs() {
    // Each would need more than MAX_NODE_STEPS node-steps of the explicit integrator (unchecked,
    // 1e300 N hangs and 1e12 N s aborts on a 29.6 PB allocation): refused at once, naming the
    // field.
    let dir = tempfile::tempdir().unwrap();
    let common = ["--controller", "rtdc", "--params", "5,1,1,200", "--model"];
    for (section, field) in [
        (
            serde_json::json!({"axial_stiffness_n": 1e300}),
            "tether.axial_stiffness_n = 1e300",
        ),
        (
            serde_json::json!({"axial_damping_n_s": 1e12}),
            "tether.axial_damping_n_s = 1e12",
        ),
        (
            serde_json::json!({"segments": 2000}),
            "tether.axial_damping_n_s = 5",
        ),
    ] {
        let scen = scenario_with_tether(dir.path(), section);
        for args in both_commands(&scen, &common) {
            let started = std::time::Instant::now();
            let o = run(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(field), "{args:?}: {field:?} not in {err}");
            assert!(err.contains("node-steps"), "{err}");
            // Refused before it ran (not a timing assertion on speed: a run would take hours).
            assert!(started.elapsed().as_secs() < 60, "{args:?}");
        }
    }
}

#[test]
fn a_hover_too_slack_for_the_transmission_bench_is_exit_2_not_a_table_row() {
    // A mean push of 2 m/s^2 (hover tension 4.8 N at 50 m): the step reels the drum in past three
    // quarters of the winch segment; the run returned a gain of 1.5-4.7 before.
    let mut s: serde_json::Value = fixture_json("scenarios/cable-20m.json");
    s["disturbance"]["components"][0]["offset"] = serde_json::json!(2.0);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("slack.json");
    std::fs::write(&p, s.to_string()).unwrap();
    let o = run(&[
        "transmission",
        "--scenario",
        p.to_str().unwrap(),
        "--cable-length",
        "50",
        "--json",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(o.stdout.is_empty());
    assert!(
        err.contains("disturbance (sum of offsets) = 2") && err.contains("reels the drum in"),
        "{err}"
    );
}
