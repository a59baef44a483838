//! Runs the `tautline statics` binary end to end.

mod common;

use common::{assert_ok, fixture, json, json_of, tautline};

/// The keys of `--json` that other tools rely on.
const CONTRACT_KEYS: [&str; 9] = [
    "untethered_max_drag_n",
    "untethered_critical_pitch_rad",
    "tethered_max_drag_n",
    "tethered_max_drag_pitch_rad",
    "tethered_max_drag_cable_angle_rad",
    "tethered_max_drag_tension_n",
    "tethered_max_drag_tension_limited_n",
    "critical_cable_angle_rad",
    "critical_cable_angle_paper_rad",
];

#[test]
fn json_prints_one_object_with_the_contract_keys() {
    // Exactly one JSON value on stdout.
    let v = json_of(&["statics", "--json"]);
    for key in CONTRACT_KEYS {
        assert!(v[key].is_f64(), "missing or non-number {key}");
    }
    // Paper's 37.6 N, 263 N and 1.18 rad within 0.5 % (the paper prints 3 digits).
    let within = |k: &str, paper: f64| (v[k].as_f64().unwrap() - paper).abs() / paper < 0.005;
    assert!(within("untethered_max_drag_n", 37.6));
    assert!(within("tethered_max_drag_n", 263.0));
    assert!(within("critical_cable_angle_paper_rad", 1.18));
}

#[test]
fn out_writes_figures_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let out = tautline()
        .args(["statics", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_ok(&out, "statics --out");
    for n in [2, 3, 4] {
        let svg = std::fs::read_to_string(dir.path().join(format!("figure{n}.svg"))).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("(N)"),
            "figure{n}.svg"
        );
        let csv = std::fs::read_to_string(dir.path().join(format!("figure{n}.csv"))).unwrap();
        assert!(csv.lines().count() > 10, "figure{n}.csv");
    }
    let fig4 = std::fs::read_to_string(dir.path().join("figure4.svg")).unwrap();
    assert!(fig4.contains("37.6") && fig4.contains("1.18"));
    // Figure 2's grid marks where the equilibrium needs the cable to push (T < 0).
    let fig2 = std::fs::read_to_string(dir.path().join("figure2.csv")).unwrap();
    let mut rows = fig2.lines();
    assert_eq!(
        rows.next(),
        Some("alpha_rad,theta_rad,drag_n,tension_n,cable_pulls")
    );
    let (mut pulls, mut pushes) = (0, 0);
    for row in rows {
        let cols: Vec<&str> = row.split(',').collect();
        let tension: f64 = cols[3].parse().unwrap();
        assert_eq!(cols[4] == "true", tension >= 0.0, "{row}");
        if tension >= 0.0 {
            pulls += 1;
        } else {
            pushes += 1;
        }
    }
    assert!(pulls > 0 && pushes > 0, "{pulls} {pushes}");
}

#[test]
fn bad_table1_exits_2_names_the_field_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read_to_string(fixture("paper/table1.json")).unwrap();
    let bad = good.replacen("\"value\": 1.4,", "\"value\": -1.4,", 1);
    assert_ne!(good, bad);
    let t1 = dir.path().join("bad.json");
    std::fs::write(&t1, bad).unwrap();
    let out_dir = dir.path().join("figs");
    let out = tautline()
        .args(["statics", "--json", "--table1"])
        .arg(&t1)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("uav_mass.value") && err.contains("-1.4"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
    assert!(!out_dir.exists());
}

#[test]
fn missing_table1_file_exits_2() {
    let out = tautline()
        .args(["statics", "--table1", "/nonexistent/table1.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/table1.json"));
}

#[test]
fn fixtures_dir_can_be_overridden_by_env() {
    // A copy of fixtures/paper where the paper's rounded free maximum reads 38.0 N: the
    // paper-style critical angle must move to where D* = 38 N, i.e. below the shipped 1.18 rad.
    let src = fixture("paper");
    let dir = tempfile::tempdir().unwrap();
    let paper = dir.path().join("paper");
    std::fs::create_dir(&paper).unwrap();
    for f in ["table1.json", "statics.json", "reported.json"] {
        std::fs::copy(src.join(f), paper.join(f)).unwrap();
    }
    let reported = std::fs::read_to_string(paper.join("reported.json")).unwrap();
    let edited = reported.replacen("\"value\": 37.6,", "\"value\": 38.0,", 1);
    assert_ne!(reported, edited);
    std::fs::write(paper.join("reported.json"), edited).unwrap();

    let run = |fixtures: Option<&std::path::Path>| {
        let mut cmd = tautline();
        cmd.args(["statics", "--json"]);
        if let Some(d) = fixtures {
            cmd.env("TAUTLINE_FIXTURES", d);
        }
        json(&cmd.output().unwrap())["critical_cable_angle_paper_rad"]
            .as_f64()
            .unwrap()
    };
    let shipped = run(None);
    let moved = run(Some(dir.path()));
    assert!(moved < shipped - 0.01, "{moved} vs {shipped}");
}
