//! `tautline tune`: the JSON contract, determinism across thread counts, the output folder and
//! the refusals. Small runs (8 hawks, 2 iterations) keep the debug-build test fast.

use serde_json::Value;

mod common;

use common::{assert_fails, assert_ok, json_of as json, loop_args, run};

const SMALL: [&str; 8] = [
    "tune",
    "--scenario",
    "table2",
    "--population",
    "8",
    "--iterations",
    "2",
    "--json",
];

#[test]
fn json_has_the_contract_keys_and_a_monotone_history() {
    let mut args = SMALL.to_vec();
    args.extend(["--controller", "rc", "--threads", "1"]);
    let v = json(&args);
    for key in [
        "best_params",
        "best_fitness",
        "history",
        "evaluations",
        "stable",
    ] {
        assert!(v.get(key).is_some(), "{key} missing in {v}");
    }
    let params = v["best_params"].as_object().unwrap();
    let names: Vec<&str> = params.keys().map(String::as_str).collect();
    assert_eq!(names, ["k1", "k2", "kd", "ki", "kp"]);
    let history: Vec<f64> = v["history"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    // Index 0 is the initial population, then one value per iteration; the best never worsens.
    assert_eq!(history.len(), 3);
    assert!(history.windows(2).all(|w| w[1] <= w[0]), "{history:?}");
    assert_eq!(v["best_cost"].as_f64(), history.last().copied());
    assert!(v["evaluations"].as_u64().unwrap() >= 8 * 2);
    assert!(v["stable"].is_boolean());
    // Without a GUUB weight or a violated constraint the cost is the fitness.
    assert_eq!(v["best_fitness"], v["best_cost"]);
}

#[test]
fn the_result_does_not_depend_on_the_thread_count() {
    let strip = |mut v: Value| {
        v.as_object_mut().unwrap().remove("wall_s");
        v
    };
    let mut one = SMALL.to_vec();
    one.extend(["--controller", "rtdc", "--threads", "1"]);
    let mut two = SMALL.to_vec();
    two.extend(["--controller", "rtdc", "--threads", "2"]);
    assert_eq!(strip(json(&one)), strip(json(&two)));
}

#[test]
fn out_writes_the_result_and_the_convergence_figure() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tuned");
    let o = run(&[
        "tune",
        "--scenario",
        "table2",
        "--controller",
        "rtdc",
        "--optimizer",
        "DE",
        "--population",
        "8",
        "--iterations",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_ok(&o, "tune --out");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("rtdc tuned on table2 by de"), "{text}");
    for f in ["tuning.json", "convergence.svg", "convergence.csv"] {
        assert!(out.join(f).is_file(), "{f} not written");
    }
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("tuning.json")).unwrap()).unwrap();
    assert_eq!(v["optimizer"], "de");
    let csv = std::fs::read_to_string(out.join("convergence.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3, "header and iterations 0..=2");
}

#[test]
fn bad_input_is_exit_2_naming_the_flag_and_value() {
    let cases: [(&[&str], &[&str]); 10] = [
        (&["--optimizer", "anneal"], &["--optimizer", "anneal"]),
        (&["--objective", "median"], &["--objective", "median"]),
        (&["--objective", "cvar:1.5"], &["--objective", "cvar:1.5"]),
        (
            &["--objective", "mean"],
            &["--objective mean", "table2 has no uncertainty section"],
        ),
        (
            &["--optimizer", "de", "--population", "3"],
            &["--population 3", "de needs 4"],
        ),
        (
            &["--iterations", "1000000000000000"],
            &["--iterations 1000000000000000"],
        ),
        (&["--samples", "16"], &["--samples 16", "nominal"]),
        (&["--population", "1"], &["--population 1"]),
        (&["--threads", "0"], &["--threads 0"]),
        (&["--controller", "pid"], &["pid"]),
    ];
    for (extra, expect) in cases {
        let mut args = vec!["tune", "--scenario", "table2"];
        if !extra.contains(&"--controller") {
            args.extend(["--controller", "rtdc"]);
        }
        args.extend_from_slice(extra);
        assert_fails(&run(&args), 2, expect, &format!("{extra:?}"));
    }
    let o = run(&[
        "tune",
        "--scenario",
        "no-such-scenario",
        "--controller",
        "rc",
    ]);
    assert_fails(&o, 2, &[], "no-such-scenario");
}

/// A robust objective on the unknown-delay scenario: tiny (4 samples, 8 hawks x 2 iterations,
/// 20 Monte Carlo samples) so the debug build stays fast.
const ROBUST: [&str; 16] = [
    "tune",
    "--scenario",
    "unknown-delay",
    "--controller",
    "rtdc",
    "--objective",
    "worst",
    "--samples",
    "4",
    "--population",
    "8",
    "--iterations",
    "2",
    "--mc-samples",
    "20",
    "--json",
];

#[test]
fn a_robust_objective_reports_the_winner_s_robustness_whatever_the_threads() {
    let with = |threads: &str| {
        let mut a = ROBUST.to_vec();
        a.extend(["--threads", threads]);
        json(&a)
    };
    let v = with("1");
    assert_eq!(v["objective"], "worst");
    let r = &v["robustness"];
    assert_eq!(r["samples"], 20);
    assert_eq!(r["seed"], 617);
    assert_eq!(r["objective_samples"], 4);
    for k in [
        "failure_probability",
        "failure_ci95",
        "fitness_quantiles",
        "worst_sample",
    ] {
        assert!(!r[k].is_null(), "{k} missing in {r}");
    }
    for k in [
        "certified",
        "margin",
        "worst_abscissa",
        "at_tau_s",
        "at_g",
        "undecided",
    ] {
        assert!(
            r["certificate"].get(k).is_some(),
            "certificate.{k} missing in {r}"
        );
    }
    // The same numbers as `tautline robustness` with the winner's gains and the same seed.
    let p = &v["best_params"];
    let params = ["alpha", "beta", "gamma", "k"]
        .map(|k| p[k].as_f64().unwrap().to_string())
        .join(",");
    let mc = json(&loop_args(
        "robustness",
        "unknown-delay",
        "rtdc",
        &params,
        &["--samples", "20", "--json"],
    ));
    assert_eq!(mc["failure_probability"], r["failure_probability"]);
    assert_eq!(mc["fitness_quantiles"], r["fitness_quantiles"]);
    // Two threads: the same result, bit for bit (JSON numbers print every bit).
    let mut w = with("2");
    let mut v = v;
    v["wall_s"] = Value::Null;
    w["wall_s"] = Value::Null;
    assert_eq!(v, w);
}

#[test]
fn robust_objectives_refuse_bad_sample_counts() {
    for (m, needle) in [("0", "--samples 0"), ("5000", "--samples 5000")] {
        let mut a = ROBUST.to_vec();
        a[8] = m;
        assert_fails(&run(&a), 2, &[needle], m);
    }
    let mut a = ROBUST.to_vec();
    a[14] = "0";
    assert_fails(&run(&a), 2, &["--mc-samples 0"], "--mc-samples 0");
    // With the nominal objective there is no Monte Carlo to size.
    let o = run(&[
        "tune",
        "--scenario",
        "table2",
        "--controller",
        "rc",
        "--mc-samples",
        "10",
    ]);
    assert_fails(&o, 2, &["--mc-samples 10"], "nominal --mc-samples");
}
