//! `tautline compare` (two controllers paired on the same draws) and the oracle's keys in
//! `tautline robustness --json` and `samples.csv`.

mod common;

use common::{assert_fails, json, run, tautline};

const RC: &str = "18.530155413587387,13.892182343699655,10.353577929973191,1.350455085859656,0";
const PID: &str = "3.125,0.9765625,2.5,1,0";

/// `--controller` and `--params` of controller A, then of B.
fn pair<'a>((ca, pa): (&'a str, &'a str), (cb, pb): (&'a str, &'a str)) -> [&'a str; 8] {
    [
        "--controller",
        ca,
        "--params",
        pa,
        "--controller",
        cb,
        "--params",
        pb,
    ]
}

#[test]
fn compare_gives_the_paired_counts_and_exact_p_values() {
    let o = tautline()
        .args([
            "compare",
            "--scenario",
            "unknown-delay-linear",
            "--samples",
            "60",
        ])
        .args(pair(("rc", RC), ("rc", PID)))
        .args(["--json", "--threads", "2"])
        .output()
        .unwrap();
    let v = json(&o);
    for k in [
        "all",
        "feasible",
        "fitness_feasible",
        "oracle",
        "verdict_failures_feasible",
    ] {
        assert!(v.get(k).is_some(), "{k} missing: {v}");
    }
    let all = &v["all"];
    let (b, c) = (
        all["only_a_fails"].as_u64().unwrap(),
        all["only_b_fails"].as_u64().unwrap(),
    );
    assert_eq!(all["n"].as_u64(), Some(60));
    // The exact McNemar p-value of these counts.
    let p = tautline_tune::robust::mcnemar_exact(b, c);
    // (serde_json's float parser may miss the printed value by an ulp.)
    let got = all["p_value"].as_f64().unwrap();
    assert!((got - p).abs() <= 1e-15 * p.max(1e-300), "{got} vs {p}");
    // The feasible draws are the oracle's.
    assert_eq!(v["feasible"]["n"], v["oracle"]["feasible"]);
    // A controller against itself: no discordant draw, p = 1, every fitness tied.
    let o = tautline()
        .args(["compare", "--scenario", "unknown-delay", "--samples", "8"])
        .args(pair(("rc", RC), ("RC", RC)))
        .arg("--json")
        .output()
        .unwrap();
    let v = json(&o);
    assert_eq!(v["all"]["only_a_fails"], 0);
    assert_eq!(v["all"]["p_value"].as_f64(), Some(1.0));
    assert_eq!(v["fitness_feasible"]["ties"], v["fitness_feasible"]["n"]);
}

#[test]
fn compare_refuses_bad_input_naming_it() {
    let two_rc = |extra: &[&'static str]| [&pair(("rc", RC), ("rc", RC))[..], extra].concat();
    let cases = [
        (vec!["--controller", "rc", "--params", RC], "exactly two"),
        (two_rc(&["--alpha", "1.5"]), "--alpha 1.5"),
        (two_rc(&["--samples", "0"]), "--samples 0"),
        (pair(("rc", RC), ("pid", RC)).to_vec(), "pid"),
    ];
    for (extra, want) in cases {
        let o = tautline()
            .args(["compare", "--scenario", "unknown-delay"])
            .args(&extra)
            .output()
            .unwrap();
        assert_fails(&o, 2, &[want], &format!("{extra:?}"));
    }
    let o = tautline()
        .args([
            "compare",
            "--scenario",
            "cable-20m",
            "--controller",
            "rc",
            "--params",
            RC,
        ])
        .args(["--controller", "rc", "--params", RC])
        .output()
        .unwrap();
    assert_fails(&o, 2, &["no uncertainty section"], "compare on cable-20m");
}

#[test]
fn robustness_reports_the_oracle_and_writes_its_columns() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("mc");
    let o = tautline()
        .args([
            "robustness",
            "--scenario",
            "unknown-delay-linear",
            "--samples",
            "40",
        ])
        .args(["--controller", "rc", "--params", RC, "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let v = json(&o);
    let orc = &v["oracle"];
    let (f, i, u) = (
        orc["feasible"].as_u64().unwrap(),
        orc["infeasible"].as_u64().unwrap(),
        orc["undecided"].as_u64().unwrap(),
    );
    assert_eq!(f + i + u, 40);
    // Every infeasible draw is a failure of this controller too.
    assert_eq!(orc["failures_infeasible"].as_u64(), Some(i));
    assert!(v["settled_share"].as_f64().is_some());
    let csv = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.ends_with(",oracle,oracle_proof,oracle_fail_by_s"),
        "{header}"
    );
    let verdicts: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').rev().nth(2).unwrap())
        .collect();
    assert_eq!(verdicts.len(), 40);
    assert_eq!(
        verdicts.iter().filter(|v| **v == "infeasible").count() as u64,
        i
    );
}

#[test]
fn tune_draws_are_checked() {
    let tune = |scenario: &'static str, extra: &[&'static str]| {
        let a = ["tune", "--scenario", scenario, "--controller", "rc"];
        run(&[&a[..], extra].concat())
    };
    let o = tune(
        "unknown-delay",
        &[
            "--objective",
            "failures",
            "--draws",
            "some",
            "--population",
            "4",
            "--iterations",
            "1",
        ],
    );
    assert_fails(&o, 2, &["--draws \"some\""], "--draws some");
    let o = tune("cable-20m", &["--draws", "feasible"]);
    assert_fails(&o, 2, &["only a robust objective"], "--draws alone");
    // A failures-first tuning on feasible draws runs and reports the winner's oracle summary.
    let o = tune(
        "unknown-delay",
        &[
            "--objective",
            "failures",
            "--draws",
            "feasible",
            "--samples",
            "4",
            "--population",
            "6",
            "--iterations",
            "2",
            "--mc-samples",
            "8",
            "--json",
        ],
    );
    let v = json(&o);
    assert_eq!(v["objective"], "failures");
    assert!(v["robustness"]["oracle"]["feasible"].as_u64().is_some());
}
