//! `tautline robustness`: the JSON contract, the known answer (a degenerate uncertainty is the
//! nominal run), determinism across threads, the replay command of the worst sample, and the
//! refusals.

use std::path::{Path, PathBuf};

use serde_json::Value;

mod common;

use common::{assert_fails, assert_ok, fixture, json_of as json, loop_args, run};

const RC: &str = "1,0.3,1,2,0.01";

/// `table2` with an uncertainty section whose every range is the nominal point.
fn degenerate(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(fixture("scenarios/table2.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["uncertainty"] = serde_json::json!({
        "quantities": {
            "plant.delay_s": { "uniform": [0.5, 0.5] },
            "plant.mass_kg": { "list": [1.4] },
            "initial.x0_m": { "normal": { "mean": 1.0, "sd": 0.0, "lo": 1.0, "hi": 1.0 } }
        }
    });
    let p = dir.join("degenerate.json");
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    p
}

#[test]
fn a_degenerate_uncertainty_gives_exactly_the_nominal_run() {
    let dir = tempfile::tempdir().unwrap();
    let sc = degenerate(dir.path());
    let sc = sc.to_str().unwrap();
    let nominal = json(&loop_args("simulate", "table2", "rc", RC, &["--json"]));
    let mc = json(&loop_args(
        "robustness",
        sc,
        "rc",
        RC,
        &["--samples", "5", "--json"],
    ));
    let fit = nominal["fitness"].as_f64().unwrap();
    for q in ["p50", "p90", "p99", "max"] {
        assert_eq!(mc["fitness_quantiles"][q].as_f64(), Some(fit), "{q}");
        assert_eq!(
            mc["peak_tension_n_quantiles"][q], nominal["peak_tension_n"],
            "{q}"
        );
    }
    assert_eq!(mc["failure_probability"].as_f64(), Some(0.0));
    // Every drawn value is the nominal one.
    let values = &mc["worst_sample"]["values"];
    assert_eq!(values["plant.delay_s"].as_f64(), Some(0.5));
    assert_eq!(values["plant.mass_kg"].as_f64(), Some(1.4));
    assert_eq!(values["initial.x0_m"].as_f64(), Some(1.0));
}

#[test]
fn contract_keys_threads_and_the_replay_of_the_worst_sample() {
    let args = |threads: &'static str| {
        loop_args(
            "robustness",
            "unknown-delay",
            "rc",
            RC,
            &["--samples", "24", "--threads", threads, "--json"],
        )
    };
    let one = json(&args("1"));
    let two = json(&args("2"));
    assert_eq!(one, two, "the thread count changes nothing");
    // A pool beyond the cap runs at the cap (64 threads on fewer than 8 cores), and says so.
    let o = run(&args("1024"));
    let many = common::json(&o);
    assert_eq!(many, one, "1024 threads change nothing");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let err = String::from_utf8_lossy(&o.stderr);
    if cores < 8 {
        assert!(
            err.contains("--threads 1024: running 64 worker threads"),
            "{err}"
        );
    }
    // Nor the lane width (every width this CPU has).
    for lanes in ["scalar", "avx2", "avx512"] {
        if tautline_control::LaneWidth::parse_available(lanes).is_err() {
            continue;
        }
        let mut a = args("2");
        a.extend(["--lanes", lanes]);
        assert_eq!(json(&a), one, "--lanes {lanes} changes nothing");
    }
    for key in [
        "samples",
        "seed",
        "failure_probability",
        "failure_ci95",
        "fitness_quantiles",
        "peak_tension_n_quantiles",
        "settle_time_s_quantiles",
        "worst_sample",
    ] {
        assert!(one.get(key).is_some(), "{key} missing");
    }
    assert_eq!(one["samples"].as_u64(), Some(24));
    for q in [
        "fitness_quantiles",
        "peak_tension_n_quantiles",
        "settle_time_s_quantiles",
    ] {
        let keys: Vec<&str> = one[q]
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(keys, ["max", "p50", "p90", "p99"], "{q}");
    }
    // Under unknown-delay's gusts some samples never settle to 0.1 m: infinitely late, `null`.
    assert!(
        one["settle_time_s_quantiles"]["max"].is_null(),
        "{}",
        one["settle_time_s_quantiles"]
    );
    assert_eq!(one["failure_ci95"].as_array().unwrap().len(), 2);
    assert_eq!(one["seed"].as_u64(), Some(617), "the scenario's seed");
    let ci = one["failure_ci95"].as_array().unwrap();
    let p = one["failure_probability"].as_f64().unwrap();
    assert!(ci[0].as_f64().unwrap() <= p && p <= ci[1].as_f64().unwrap());
    for k in ["index", "values", "command"] {
        assert!(one["worst_sample"].get(k).is_some(), "worst_sample.{k}");
    }
    // The replay command runs that sample alone and gives its fitness.
    let cmd = one["worst_sample"]["command"].as_str().unwrap();
    let mut words: Vec<&str> = cmd.split_whitespace().collect();
    assert_eq!(words.remove(0), "tautline");
    words.push("--json");
    let replay = json(&words);
    assert_eq!(replay["fitness"], one["worst_sample"]["fitness"]);
    assert_eq!(
        replay["fitness"], one["fitness_quantiles"]["max"],
        "the worst sample has the largest fitness"
    );
}

#[test]
fn out_writes_one_row_per_sample() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("mc");
    let o = run(&loop_args(
        "robustness",
        "unknown-delay",
        "rc",
        RC,
        &["--samples", "6", "--out", out.to_str().unwrap()],
    ));
    assert_ok(&o, "robustness --out");
    let csv = std::fs::read_to_string(out.join("samples.csv")).unwrap();
    let mut lines = csv.lines();
    let head = lines.next().unwrap();
    assert!(
        head.starts_with("index,") && head.contains("plant.delay_s"),
        "{head}"
    );
    assert_eq!(lines.count(), 6);
    for f in [
        "fitness_cdf.svg",
        "fitness_cdf.csv",
        "peak_tension_hist.svg",
        "peak_tension_hist.csv",
        "fitness_vs_delay.svg",
        "fitness_vs_delay.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} not written");
    }
    // The CDF ends at 1 over the 6 samples; the histogram counts every sample once.
    let cdf = std::fs::read_to_string(out.join("fitness_cdf.csv")).unwrap();
    assert_eq!(cdf.lines().count(), 1 + 6);
    assert!(cdf.lines().last().unwrap().ends_with(",1"), "{cdf}");
    let hist = std::fs::read_to_string(out.join("peak_tension_hist.csv")).unwrap();
    let total: u64 = hist
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().parse::<u64>().unwrap())
        .sum();
    assert_eq!(total, 6);
    let svg = std::fs::read_to_string(out.join("fitness_cdf.svg")).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.contains("6 samples"),
        "the CDF's legend"
    );
}

#[test]
fn bad_input_is_exit_2_naming_it() {
    let base = ["robustness", "--controller", "rc", "--params", RC];
    let cases: [(&[&str], &str); 6] = [
        (&["--scenario", "table2"], "no uncertainty section"),
        (
            &["--scenario", "unknown-delay", "--samples", "1000001"],
            "--samples 1000001: between 1 and 1000000",
        ),
        (
            &["--scenario", "unknown-delay", "--lanes", "avx3"],
            "unknown lane width \"avx3\"",
        ),
        (
            &["--scenario", "unknown-delay", "--samples", "0"],
            "--samples 0",
        ),
        (
            &["--scenario", "unknown-delay", "--threads", "0"],
            "--threads 0",
        ),
        (&["--scenario", "no-such-file"], "no-such-file"),
    ];
    for (extra, expect) in cases {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        assert_fails(&run(&args), 2, &[expect], &format!("{extra:?}"));
    }
    // simulate --sample on a nominal scenario, and --seed without --sample.
    let simulate = |extra| run(&loop_args("simulate", "table2", "rc", RC, extra));
    assert_fails(
        &simulate(&["--sample", "3"]),
        2,
        &["--sample 3"],
        "--sample",
    );
    assert_fails(&simulate(&["--seed", "3"]), 2, &[], "--seed");
}
