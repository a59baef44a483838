//! Runs the `tautline stability` binary end to end: the JSON contract, the GUUB block, the
//! feasibility verdict, the figures, and exit code 2 on bad input with nothing written.

mod common;

use common::{assert_fails, assert_ok, json_of, loop_args, run, tautline, text_of};

#[test]
fn rtdc_json_has_the_contract_keys_and_the_guub_block() {
    let v = json_of(&loop_args(
        "stability",
        "cable-20m",
        "rtdc",
        "1,0.2,1,2",
        &["--json", "--feasibility"],
    ));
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
    let args = loop_args("stability", "cable-20m", "rtdc", "1,0.2,0,2", &[]);
    let v = json_of(&[args.as_slice(), &["--json"]].concat());
    let g = &v["guub"];
    assert_eq!(g["margins"][0]["rhs_infinite"].as_bool(), Some(true));
    assert!(g["margins"][0]["margin"].is_null());
    assert_eq!(g["margins"][2]["rhs_infinite"].as_bool(), Some(false));
    assert_eq!(g["penalty_capped"].as_bool(), Some(true));
    assert_eq!(g["penalty_terms"][0]["kind"], "capped");
    assert_eq!(g["penalty_terms"][3]["kind"], "holds");
    let finite = g["penalty_finite_part"].as_f64().unwrap();
    assert!(finite >= 0.0 && finite < g["penalty"].as_f64().unwrap() - 700.0);
    let out = run(&args);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("(capped: (14) infinite") && text.contains("rhs infinite at this point"),
        "{text}"
    );
}

#[test]
fn rc_json_has_no_guub_block_and_case_is_ignored() {
    let v = json_of(&loop_args(
        "stability",
        "table2",
        "RC",
        "1,0.2,1.5,1,0.05",
        &["--json"],
    ));
    assert!(v["guub"].is_null());
    assert!(v["spectral_abscissa"].is_number());
}

#[test]
fn out_writes_the_root_plot_and_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("st");
    let status = tautline()
        .args(loop_args(
            "stability",
            "cable-20m",
            "rc",
            "1,0.2,1.5,1,0.05",
            &["--out"],
        ))
        .arg(&out)
        .output()
        .unwrap();
    assert_ok(&status, "stability --out");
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
        assert_fails(&o, 2, &[needle], &format!("{args:?}"));
        assert!(!out.exists(), "{args:?} wrote output");
    }
    let o = run(&loop_args(
        "stability",
        "no-such-scenario",
        "rc",
        "1,1,1,1,1",
        &[],
    ));
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn the_text_summary_calls_a_delay_margin_one_only_for_a_stable_loop() {
    let text = |scenario: &str, params: &str| {
        text_of(&loop_args("stability", scenario, "rtdc", params, &[]))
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
    let text = text_of(&loop_args(
        "stability",
        "table2",
        "rc",
        "2,1,2,1,0",
        &["--feasibility"],
    ));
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
