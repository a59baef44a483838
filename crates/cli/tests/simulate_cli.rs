//! Runs `tautline simulate` end to end: the JSON contract, the figures, and the bad-input errors.

mod common;

use common::{assert_fails, assert_ok, fixture, json_of, loop_args, tautline, text_of};

/// The keys of `--json` that other tools rely on.
const CONTRACT_KEYS: [&str; 12] = [
    "fitness",
    "itse",
    "iae",
    "settling_time_0p1_s",
    "settling_time_0p01_s",
    "steady_state_max_abs_error_m",
    "peak_tension_n",
    "min_tension_n",
    "mean_tension_n",
    "time_slack_s",
    "time_at_limit_s",
    "diverged_at_s",
];

/// `simulate ... --json` of the loop, with `extra` flags.
fn simulate_json(
    scenario: &str,
    controller: &str,
    params: &str,
    extra: &[&str],
) -> serde_json::Value {
    json_of(&loop_args(
        "simulate",
        scenario,
        controller,
        params,
        &[extra, &["--json"]].concat(),
    ))
}

#[test]
fn json_has_the_contract_keys() {
    let v = simulate_json("table2", "rtdc", "5,1,1,200", &[]);
    for key in CONTRACT_KEYS {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert!(v["fitness"].as_f64().unwrap() < 1.0);
    assert!(v["diverged_at_s"].is_null());
    assert_eq!(v["controller"], "rtdc");
    assert_eq!(v["outcome"], "completed");
    // A failed run: diverged_at_s is its stop time and the fitness J_max - K_error t.
    let v = simulate_json("table2", "rc", "0,0,0,0,0", &[]);
    let t = v["diverged_at_s"].as_f64().unwrap();
    assert!((v["fitness"].as_f64().unwrap() - (1200.0 - 10.0 * t)).abs() < 1e-9);
    // Sampled model and --x0.
    let v = simulate_json(
        "cable-20m",
        "rc",
        "1,0.3,1,2,0.01",
        &["--sampled", "0.002", "--x0", "0.5"],
    );
    assert_eq!(v["model"], "sampled");
    // Several runs: {"runs": [...]}.
    let v = simulate_json(
        "table2",
        "rtdc",
        "5,1,1,200",
        &["--controller", "rc", "--params", "1,0.3,1,2,0.01"],
    );
    assert_eq!(v["runs"].as_array().unwrap().len(), 2);
    assert_eq!(v["runs"][1]["controller"], "rc");
}

#[test]
fn out_writes_csv_and_three_figures() {
    let dir = tempfile::tempdir().unwrap();
    let out = tautline()
        .args(loop_args(
            "simulate",
            "table2",
            "rtdc",
            "5,1,1,200",
            &["--controller", "rc", "--params", "1,0.3,1,2,0.01", "--out"],
        ))
        .arg(dir.path())
        .output()
        .unwrap();
    assert_ok(&out, "simulate --out");
    let csv = std::fs::read_to_string(dir.path().join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert!(lines.next().unwrap().starts_with("run,controller,t_s,x_m"));
    assert_eq!(lines.count(), 2 * 10_001);
    for n in [7, 8, 9] {
        let svg = std::fs::read_to_string(dir.path().join(format!("figure{n}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("Fig. "),
            "figure{n}"
        );
    }
    let fig8 = std::fs::read_to_string(dir.path().join("figure8.svg")).unwrap();
    // Legends give the gains to 4 significant digits (ControllerSpec::short_label).
    assert!(
        fig8.contains("rtdc(5, 1, 1, 200)") && fig8.contains("rc(1, 0.3, 1, 2, 0.01)"),
        "legends"
    );
}

fn bad(args: &[&str], expect: &str) {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("out");
    let out = tautline()
        .args(args)
        .arg("--out")
        .arg(&target)
        .output()
        .unwrap();
    assert_fails(&out, 2, &[expect], &format!("{args:?}"));
    assert!(!target.exists(), "{args:?} wrote output");
}

#[test]
fn bad_input_exits_2_naming_the_value_and_writes_nothing() {
    let sim = |c: &'static str, p: &'static str| loop_args("simulate", "table2", c, p, &[]);
    bad(&sim("pid", "1,2,3"), "unknown controller \"pid\"");
    bad(&sim("rtdc", "1,2,3"), "takes 4 parameters");
    bad(&sim("rc", "1,2,3,4,5,6"), "got 6");
    bad(&sim("rtdc", "1,-2,3,4"), "beta = -2");
    bad(&sim("rtdc", "1,2,NaN,4"), "gamma = NaN");
    bad(&sim("rtdc", "1,2,inf,4"), "gamma = inf");
    bad(&sim("rc", "1,2,x,4,5"), "\"x\"");
    fn rc_in<'a>(scenario: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
        loop_args("simulate", scenario, "rc", "1,2,3,4,5", extra)
    }
    bad(&rc_in("nosuch", &[]), "nosuch");
    bad(
        &rc_in("table2", &["--sampled", "0.0015"]),
        "scenario table2 with --sampled 0.0015: simulation set-up: sampling period",
    );
    // A period longer than the 10 s horizon would never update the hold.
    for period in ["11", "1e9"] {
        bad(
            &rc_in("table2", &["--sampled", period]),
            "is longer than the horizon of 10 s",
        );
    }
    // tau > tau_max, and a delay shorter than one step (h = 1 ms), in a scenario file: refused,
    // not simulated.
    let dir = tempfile::tempdir().unwrap();
    for (delay, name, expect) in [
        ("1.5", "late", "1.5"),
        (
            "0.0004",
            "short",
            "plant.delay_s = 0.0004 must be at least one step, time.step_s = 0.001 s",
        ),
    ] {
        let text = std::fs::read_to_string(fixture("scenarios/table2.json"))
            .unwrap()
            .replace("\"delay_s\": 0.5", &format!("\"delay_s\": {delay}"));
        let path = dir.path().join(format!("{name}.json"));
        std::fs::write(&path, text).unwrap();
        bad(&rc_in(path.to_str().unwrap(), &[]), expect);
    }
}

#[test]
fn the_text_summary_reads_in_words() {
    let text = |params: &str, controller: &str| {
        text_of(&loop_args("simulate", "table2", controller, params, &[]))
    };
    let done = text("5,1,1,200", "rtdc");
    assert!(done.contains("outcome: completed the horizon;"), "{done}");
    assert!(
        done.contains("settling to 0.1 m: not settled; to 0.01 m: not settled"),
        "{done}"
    );
    assert!(done.contains("final 1.255 m"), "{done}");
    // A loop with no control leaves the 5 m bound at t = 1.146 s (a failed run).
    let failed = text("0,0,0,0,0", "rc");
    assert!(
        failed.contains("outcome: failed: |e| left the error bound at t = 1.146 s;"),
        "{failed}"
    );
    assert!(
        failed.contains("max |e| second half - (the run did not complete)"),
        "{failed}"
    );
}
