//! `cargo xtask reproduce --quick` end to end: files present, JSON parses, the statics numbers
//! right, the fitness histories non-increasing, the seeded results stable across thread counts.

use std::path::Path;
use std::process::Command;

fn run_quick_with(out: &Path, threads: usize, lanes: &str) -> serde_json::Value {
    let status = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args([
            "reproduce",
            "--quick",
            "--threads",
            &threads.to_string(),
            "--lanes",
            lanes,
            "--out",
        ])
        .arg(out)
        .status()
        .expect("xtask runs");
    assert!(status.success(), "xtask reproduce --quick failed: {status}");
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json written");
    serde_json::from_str(&text).expect("summary.json parses")
}

/// One `reproduce --quick --check --threads 2` run, shared by the tests that read its outputs
/// (files, golden check, determinism): a reproduction is the slow part of this binary. Its out
/// folder, its summary and its stdout (a failed run panics with its stderr).
struct Shared {
    out: std::path::PathBuf,
    summary: serde_json::Value,
    stdout: String,
    _dir: tempfile::TempDir,
}

fn shared() -> &'static Shared {
    static RUN: std::sync::OnceLock<Shared> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("checked");
        let output = Command::new(env!("CARGO_BIN_EXE_xtask"))
            .args(["reproduce", "--quick", "--check", "--threads", "2", "--out"])
            .arg(&out)
            .output()
            .expect("xtask runs");
        assert!(
            output.status.success(),
            "reproduce --quick --check failed:\n{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
        Shared {
            summary: serde_json::from_str(&text).expect("summary.json parses"),
            stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
            out,
            _dir: dir,
        }
    })
}

#[test]
fn quick_reproduction_writes_everything() {
    let (out, s) = (&shared().out, &shared().summary);

    for f in [
        "report.md",
        "summary.json",
        "inputs/table2.json",
        "inputs/cable-20m.json",
        "inputs/seeds.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    for fig in [
        "figure2",
        "figure3",
        "figure4",
        "figure5-table2",
        "figure6-table2",
        "figure5-cable-20m",
        "figure6-cable-20m",
        "figure7-table2",
        "figure8-table2",
        "figure9-table2",
        "figure7-cable-20m",
        "figure8-cable-20m",
        "figure9-cable-20m",
        "roots-table2-rtdc",
        "roots-table2-rc",
        "roots-cable-20m-rtdc",
        "roots-cable-20m-rc",
        "planar-transmission-delay",
    ] {
        let p = out.join("figures").join(format!("{fig}.svg"));
        let text =
            std::fs::read_to_string(&p).unwrap_or_else(|_| panic!("{} missing", p.display()));
        assert!(text.contains("<svg"), "{fig} is not an SVG");
    }
    assert!(
        std::fs::read_dir(out.join("data")).unwrap().count() >= 10,
        "data/ holds the CSVs"
    );
    // No staging folder left behind.
    let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty(), "staging folder left: {leftovers:?}");

    // Statics: the paper's headline numbers (within 0.5 %).
    let st = &s["statics"];
    let close = |key: &str, want: f64| {
        let v = st[key]
            .as_f64()
            .unwrap_or_else(|| panic!("statics.{key} missing"));
        assert!(
            (v - want).abs() <= 0.005 * want,
            "statics.{key} = {v}, want {want}"
        );
    };
    close("untethered_max_drag_n", 37.57);
    close("tethered_max_drag_n", 263.8);
    close("critical_cable_angle_rad", 1.2203);
    close("critical_cable_angle_paper_rad", 1.18);

    // Tuning entries with the contract keys.
    for key in ["table2.rtdc", "table2.rc", "cable-20m.rtdc", "cable-20m.rc"] {
        let e = &s["tuning"][key];
        for k in [
            "fitness_at_iteration",
            "best_params",
            "evaluations",
            "wall_s",
            "stable",
            "spectral_abscissa",
            "metrics",
            "fitness_from_rest",
        ] {
            assert!(!e[k].is_null(), "tuning.{key}.{k} missing");
        }
        assert!(e["fitness_from_rest"].is_number());
        // Quick mode runs 6 iterations: only Table 2's first column exists.
        assert!(e["fitness_at_iteration"]["1"].is_number());
        assert!(e["fitness_at_iteration"]["50"].is_null());
        assert!(e["metrics"]["fitness"].is_number());
        assert!(e["evaluations"].as_u64().unwrap() > 0);
    }
    assert!(s["optimizers"]["table2.rtdc"].as_array().unwrap().len() >= 3);
    // Beyond the reduced model: planar.<model>.<length_m>.<scenario>.<controller> and the
    // transmission runs.
    for model in ["planar", "planar-cable"] {
        for len in ["20", "50"] {
            for sc in [
                "table2",
                "cable-20m",
                "unknown-delay:mean",
                "unknown-delay:worst",
            ] {
                for c in ["rtdc", "rc"] {
                    let e = &s["planar"][model][len][sc][c];
                    for k in [
                        "fitness",
                        "peak_tension_winch_n",
                        "peak_tension_uav_n",
                        "max_altitude_excursion_m",
                        "sag_m",
                    ] {
                        assert!(
                            e[k].as_f64().is_some_and(f64::is_finite),
                            "planar.{model}.{len}.{sc}.{c}.{k} missing"
                        );
                    }
                }
            }
        }
    }
    let tr = s["planar"]["transmission"].as_array().unwrap();
    assert_eq!(tr.len(), 10);
    assert!(tr.iter().all(|r| r["fopdt"]["dead_time_s"].is_number()));
    assert!(s["timing"]["total_wall_s"].as_f64().unwrap() > 0.0);
    assert_eq!(s["timing"]["threads"].as_u64(), Some(2));

    // Convergence histories (Figures 5-6 data) never increase.
    for f in [
        "figure5-table2.csv",
        "figure6-table2.csv",
        "figure5-cable-20m.csv",
        "figure6-cable-20m.csv",
    ] {
        let text = std::fs::read_to_string(out.join("data").join(f)).unwrap();
        let costs: Vec<f64> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(3).unwrap().parse().unwrap())
            .collect();
        assert!(costs.len() >= 2, "{f}");
        for w in costs.windows(2) {
            assert!(w[1] <= w[0], "{f}: fitness rose from {} to {}", w[0], w[1]);
        }
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Section 2") && report.contains("Table 2") && report.contains("GUUB"));
    // The findings come first, then the inputs, then the paper's sections.
    let heads: Vec<usize> = [
        "## Findings",
        "## Inputs and choices",
        "## Section 2",
        "## Section 4",
        "## Theorem 1",
    ]
    .iter()
    .map(|h| report.find(h).unwrap_or_else(|| panic!("no section {h}")))
    .collect();
    assert!(heads.windows(2).all(|w| w[0] < w[1]), "{heads:?}");
    // Every figure written is embedded once, with a caption, and every embedded figure exists.
    let embedded: Vec<&str> = report
        .match_indices("](figures/")
        .map(|(i, _)| {
            let rest = &report[i + "](figures/".len()..];
            &rest[..rest.find(')').unwrap()]
        })
        .collect();
    for f in &embedded {
        assert!(
            out.join("figures").join(f).is_file(),
            "{f} embedded but not written"
        );
        let after = &report[report.find(&format!("](figures/{f})")).unwrap()..];
        let caption = after.lines().nth(2).unwrap_or("");
        assert!(
            caption.starts_with('*') && caption.len() > 40,
            "{f}: no caption under it: {caption:?}"
        );
    }
    let written: Vec<String> = std::fs::read_dir(out.join("figures"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for f in &written {
        assert_eq!(
            embedded.iter().filter(|e| **e == f.as_str()).count(),
            1,
            "{f} written, embedded {} times",
            embedded.iter().filter(|e| **e == f.as_str()).count()
        );
    }
    // The 8-seed Table 2 and the penalty study are in the summary and the report.
    assert_eq!(s["table2_seeds"]["seeds"].as_array().unwrap().len(), 8);
    assert_eq!(
        s["table2_seeds"]["ratio_rc_over_rtdc"]
            .as_array()
            .unwrap()
            .len(),
        8
    );
    assert_eq!(s["penalty"]["table2.rtdc"].as_array().unwrap().len(), 2);
    assert!(report.contains("ours over 8 seeds: median (min-max)"));
    assert!(report.contains("*calibrated*"));
    // The paper's RC values at iterations 1 and 50 cannot occur under the scenario's constants.
    assert!(report.contains("**Paper values that cannot occur under our constants.**"));
    // Every table lists the paper's scenario first, RTDC before RC (the order of the runs), not
    // the keys' alphabetical order.
    let first_rows: Vec<usize> = ["table2.rtdc", "table2.rc", "cable-20m.rtdc", "cable-20m.rc"]
        .iter()
        .map(|k| {
            report
                .find(&format!("| {k} |"))
                .unwrap_or_else(|| panic!("no row {k}"))
        })
        .collect();
    assert!(first_rows.windows(2).all(|w| w[0] < w[1]), "{first_rows:?}");
    let feasibility: Vec<usize> = [
        "- `table2`: over the RTDC search box",
        "- `cable-20m`: over the RTDC search box",
    ]
    .iter()
    .map(|k| report.find(k).unwrap_or_else(|| panic!("no line {k}")))
    .collect();
    assert!(feasibility[0] < feasibility[1], "{feasibility:?}");
    // The RTDC-vs-RC line marks each winner whose own run failed, and gives a factor only
    // between two bounded runs.
    for sc in ["table2", "cable-20m"] {
        let line = report
            .lines()
            .find(|l| l.starts_with(&format!("- `{sc}`: final fitness")))
            .unwrap_or_else(|| panic!("no comparison line for {sc}"));
        let failed = ["rtdc", "rc"]
            .iter()
            .filter(|c| s["tuning"][format!("{sc}.{c}")]["metrics"]["outcome"] != "completed")
            .count();
        assert_eq!(line.matches("(a failed run)").count(), failed, "{line}");
        assert_eq!(
            line.contains("better by a factor"),
            failed == 0 && !line.contains("constraint)"),
            "{line}"
        );
    }
    // The tuned loops' table: each row's delay-margin cell agrees with its stability verdict (an
    // unstable loop has no margin), and summary.json has the crossings the cell is made from.
    for key in ["table2.rtdc", "table2.rc", "cable-20m.rtdc", "cable-20m.rc"] {
        let e = &s["tuning"][key];
        assert!(e.get("crossing_below_s").is_some() && e.get("crossing_above_s").is_some());
        let row = report
            .lines()
            .find(|l| l.starts_with(&format!("| {key} |")) && l.contains("1/s"))
            .unwrap_or_else(|| panic!("no row for {key}"));
        let cell = row.trim_end_matches('|').rsplit('|').next().unwrap().trim();
        let stable = e["stable"].as_bool().unwrap();
        assert_eq!(!stable, cell.starts_with("none:"), "{key}: {cell}");
    }
}

#[test]
fn quick_reproduction_is_deterministic_across_thread_counts() {
    // Across lane widths too: two threads at the widest width (the shared run), one thread
    // without SIMD.
    let dir = tempfile::tempdir().unwrap();
    let a = &shared().summary;
    let b = run_quick_with(&dir.path().join("b"), 1, "scalar");
    assert_eq!(b["timing"]["lanes"], "scalar");
    assert_eq!(b["config"]["lanes"], "scalar");
    for key in ["table2.rtdc", "table2.rc", "cable-20m.rtdc", "cable-20m.rc"] {
        assert_eq!(
            a["tuning"][key]["best_params"], b["tuning"][key]["best_params"],
            "{key}"
        );
        assert_eq!(
            a["tuning"][key]["best_cost"], b["tuning"][key]["best_cost"],
            "{key}"
        );
        assert_eq!(
            a["tuning"][key]["evaluations"], b["tuning"][key]["evaluations"],
            "{key}"
        );
    }
    let strip = |v: &serde_json::Value| {
        let mut v = v.clone();
        for list in v.as_object_mut().unwrap().values_mut() {
            for run in list.as_array_mut().unwrap() {
                run.as_object_mut().unwrap().remove("wall_s");
            }
        }
        v
    };
    assert_eq!(a["planar"], b["planar"], "the planar section");
    assert_eq!(
        strip(&a["optimizers"]),
        strip(&b["optimizers"]),
        "comparison runs (wall time aside)"
    );
}

/// The quick reproduction matches the committed golden summary (fixtures/golden/reproduce-quick.json;
/// floats within 1e-9 relative, counts exactly). Rewrite it with
/// `cargo xtask reproduce --quick --bless` after a deliberate change, and say why in the commit.
#[test]
fn quick_reproduction_matches_the_golden_summary() {
    // The shared run is `--check`: it succeeded only if every value matched.
    assert!(shared().stdout.contains("reproduce --check: matches"));
}

/// A bad `--lanes` is an error that names the flag and the value, before any work: exit code 2,
/// as for every bad flag value.
#[test]
fn an_unknown_lane_width_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["reproduce", "--quick", "--lanes", "avx3", "--out"])
        .arg(dir.path().join("never"))
        .output()
        .expect("xtask runs");
    assert_eq!(output.status.code(), Some(2));
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(err.contains("'avx3' for '--lanes"), "{err}");
    assert!(
        err.contains("expected one of: auto, scalar, avx2, avx512"),
        "{err}"
    );
    assert!(!dir.path().join("never").exists());
}

/// Every bad flag value exits with code 2 and names the flag and the value, before any work.
#[test]
fn bad_flag_values_exit_2_naming_flag_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let mut cases = vec![
        (vec!["reproduce", "--threads", "0"], "--threads", "'0'"),
        (
            vec!["reproduce", "--seed", "-1"],
            "whole number from 0 to",
            "'-1'",
        ),
        (vec!["hho-benchmarks", "--seeds", "0"], "--seeds", "'0'"),
        (
            vec!["hho-benchmarks", "--iterations", "x"],
            "--iterations",
            "'x'",
        ),
        // The golden summary is made with the scenarios' own seeds.
        (
            vec!["reproduce", "--seed", "5", "--check"],
            "--seed",
            "'--check'",
        ),
    ];
    // And dimensions whose population cannot be allocated: refused before the run.
    for (dim, value) in [
        ("-1", "'-1'"),
        ("1e10", "'1e10'"),
        ("10000000000", "'10000000000'"),
    ] {
        cases.push((
            vec!["hho-benchmarks", "--dim", dim],
            "from 1 to 10000",
            value,
        ));
    }
    for (args, flag, value) in cases {
        let output = Command::new(env!("CARGO_BIN_EXE_xtask"))
            .args(&args)
            .arg("--out")
            .arg(dir.path().join("never"))
            .output()
            .expect("xtask runs");
        let err = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag) && err.contains(value), "{args:?}: {err}");
        assert!(!dir.path().join("never").exists(), "{args:?}");
    }
}
