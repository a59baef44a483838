//! Runs the `tautline stability` binary end to end: the JSON contract, the GUUB block, the
//! feasibility verdict, the figures, and exit code 2 on bad input with nothing written.

use std::process::Command;

fn tautline() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tautline"))
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = tautline().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn rtdc_json_has_the_contract_keys_and_the_guub_block() {
    let v = json(&[
        "stability",
        "--scenario",
        "cable-20m",
        "--controller",
        "rtdc",
        "--params",
        "1,0.2,1,2",
        "--json",
        "--feasibility",
    ]);
    let roots = v["rightmost_roots"].as_array().expect("rightmost_roots");
    assert!(!roots.is_empty());
    let re: Vec<f64> = roots.iter().map(|r| r[0].as_f64().unwrap()).collect();
    assert!(
        re.windows(2).all(|w| w[0] >= w[1]),
        "rightmost first: {re:?}"
    );
    let sa = v["spectral_abscissa"].as_f64().unwrap();
    assert_eq!(sa, re[0]);
    assert_eq!(v["stable"].as_bool(), Some(sa < 0.0));
    // The loop analysed in docs/math.md chapter 4: abscissa -0.0915, delay margin 0.356 s.
    assert!((sa + 0.0915).abs() < 1e-3, "{sa}");
    assert!((v["delay_margin_s"].as_f64().unwrap() - 0.356).abs() < 2e-3);
    assert!(v["crossing_frequency_rad_s"].as_f64().unwrap() > 0.0);
    let g = &v["guub"];
    assert_eq!(g["margins"].as_array().unwrap().len(), 4);
    for m in g["margins"].as_array().unwrap() {
        assert!(m["holds"].is_boolean());
        assert!(m.get("margin").is_some());
    }
    assert!(
        g["penalty"].as_f64().unwrap() >= 1.0,
        "conditions fail, penalty >= 1"
    );
    assert!(g["theta1"].is_number() && g["theta2"].is_number());
    assert_eq!(v["feasibility"]["satisfiable"].as_bool(), Some(false));
}

/// gamma = 0 makes the right side of (14) infinite: the JSON flags the condition and the capped
/// penalty term, and the text says the penalty is capped rather than printing it as a distance.
#[test]
fn a_capped_penalty_is_reported_as_capped() {
    let args = [
        "stability",
        "--scenario",
        "cable-20m",
        "--controller",
        "rtdc",
        "--params",
        "1,0.2,0,2",
    ];
    let mut with_json = args.to_vec();
    with_json.push("--json");
    let v = json(&with_json);
    let g = &v["guub"];
    assert_eq!(g["margins"][0]["rhs_infinite"].as_bool(), Some(true));
    assert!(g["margins"][0]["margin"].is_null());
    assert_eq!(g["margins"][2]["rhs_infinite"].as_bool(), Some(false));
    assert_eq!(g["penalty_capped"].as_bool(), Some(true));
    assert_eq!(g["penalty_terms"][0]["kind"], "capped");
    assert_eq!(g["penalty_terms"][3]["kind"], "holds");
    let finite = g["penalty_finite_part"].as_f64().unwrap();
    assert!(finite >= 0.0 && finite < g["penalty"].as_f64().unwrap() - 700.0);
    let out = tautline().args(args).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("(capped: (14) infinite") && text.contains("rhs infinite at this point"),
        "{text}"
    );
}

#[test]
fn rc_json_has_no_guub_block_and_case_is_ignored() {
    let v = json(&[
        "stability",
        "--scenario",
        "table2",
        "--controller",
        "RC",
        "--params",
        "1,0.2,1.5,1,0.05",
        "--json",
    ]);
    assert!(v["guub"].is_null());
    assert!(v["spectral_abscissa"].is_number());
}

#[test]
fn out_writes_the_root_plot_and_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("st");
    let status = tautline()
        .args([
            "stability",
            "--scenario",
            "cable-20m",
            "--controller",
            "rc",
            "--params",
            "1,0.2,1.5,1,0.05",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    for f in ["roots.svg", "stability_map.svg"] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(text.contains("<svg"), "{f}");
    }
}

#[test]
fn bad_input_exits_2_naming_the_value_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("nothing");
    for (args, needle) in [
        (vec!["--controller", "pid", "--params", "1,2,3"], "pid"),
        (vec!["--controller", "rtdc", "--params", "1,2,3"], "3"),
        (vec!["--controller", "rtdc", "--params", "1,-2,3,4"], "-2"),
        (vec!["--controller", "rtdc", "--params", "1,x,3,4"], "x"),
    ] {
        let mut cmd = tautline();
        cmd.args(["stability", "--scenario", "table2"])
            .args(&args)
            .arg("--out")
            .arg(&out);
        let o = cmd.output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote output");
    }
    let o = tautline()
        .args([
            "stability",
            "--scenario",
            "no-such-scenario",
            "--controller",
            "rc",
            "--params",
            "1,1,1,1,1",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// The text output of a successful run.
fn text_of(args: &[&str]) -> String {
    let out = tautline().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn the_text_summary_calls_a_delay_margin_one_only_for_a_stable_loop() {
    let text = |scenario: &str, params: &str| {
        text_of(&[
            "stability",
            "--scenario",
            scenario,
            "--controller",
            "rtdc",
            "--params",
            params,
        ])
    };
    // Stable at tau = 0.1 s with its first crossing at 0.356 s (docs/math.md chapter 4).
    let stable = text("cable-20m", "1,0.2,1,2");
    assert!(
        stable.contains("delay margin: stable for tau < 0.356")
            && stable.contains("(true 0.100000 s"),
        "{stable}"
    );
    // Unstable at the true 0.5 s: the first crossing is not a margin.
    let unstable = text("table2", "5,1,1,200");
    assert!(
        unstable.contains("delay margin: none: unstable at the true 0.500000 s"),
        "{unstable}"
    );
}

#[test]
fn rc_text_has_no_window_and_marks_the_feasibility_search_as_rtdc_s() {
    let text = text_of(&[
        "stability",
        "--scenario",
        "table2",
        "--controller",
        "rc",
        "--params",
        "2,1,2,1,0",
        "--feasibility",
    ]);
    let first = text.lines().next().unwrap();
    assert!(
        first.starts_with("rc on scenario table2: tau = 0.5 s, g0"),
        "{first}"
    );
    assert!(!first.contains("tau_max"), "{first}");
    assert!(
        text.contains("RTDC search box (these are RTDC's conditions"),
        "{text}"
    );
}
