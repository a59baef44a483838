//! What `tautline` does with hostile or careless input: sizes bounded before anything is
//! allocated, output files replaced atomically without following links, one exit-code rule for
//! `--out` and stdout, and an answer or a refusal for every valid-looking input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

mod common;

use common::{
    assert_fails, edited_fixture, fixture, json, json_of, loop_args, run, stderr, tautline,
};

/// `table2.json` with `edit` applied, written to `dir/name.json`.
fn scenario_with(dir: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    edited_fixture("scenarios/table2.json", dir, &format!("{name}.json"), edit)
}

fn simulate(scenario: &Path, extra: &[&str]) -> Output {
    tautline()
        .args(["simulate", "--scenario"])
        .arg(scenario)
        .args(["--controller", "rtdc", "--params", "5,1,1,200"])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn a_delay_bound_the_integrator_cannot_hold_is_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    // Unchecked, 1e5 s would abort on an allocation, 1e15 s panic, 1e17 s wrap and "succeed".
    for tau_max in ["1e3", "1e5", "1e15", "1e17", "1e300"] {
        let p = scenario_with(dir.path(), "tau", |t| {
            t.replace("\"tau_max_s\": 1.0", &format!("\"tau_max_s\": {tau_max}"))
        });
        let o = simulate(&p, &["--json"]);
        if tau_max == "1e3" {
            // The largest accepted (1e6 nodes of 1 ms): it runs.
            assert!(o.status.success(), "{tau_max}: {}", stderr(&o));
            continue;
        }
        assert_fails(
            &o,
            2,
            &["controller_knowledge.tau_max_s", "must be <= 1000 s"],
            tau_max,
        );
        assert!(o.stdout.is_empty());
    }
    // Within 1e3 s but at a step so fine that the delay line would exceed its node limit: the
    // integrator's own check names tau_max and the step.
    let p = scenario_with(dir.path(), "fine", |t| {
        t.replace("\"tau_max_s\": 1.0", "\"tau_max_s\": 1000.0")
            .replace("\"step_s\": 0.001", "\"step_s\": 0.0001")
            .replace("\"horizon_s\": 10.0", "\"horizon_s\": 1.0")
    });
    let o = simulate(&p, &["--json"]);
    assert_fails(
        &o,
        2,
        &[
            "tau_max = 1000 s",
            "h = 0.0001 s",
            "more than the 4194304 allowed",
        ],
        "fine step",
    );
}

#[test]
fn a_time_grid_over_the_memory_budget_is_refused_with_steps_and_bytes() {
    let dir = tempfile::tempdir().unwrap();
    // 1e9 steps (16 GB up front) and 1e8 steps (3.2 GB): refused before anything is allocated.
    for (horizon, steps) in [("1000000.0", "1000000000"), ("100000.0", "100000000")] {
        let p = scenario_with(dir.path(), "long", |t| {
            t.replace("\"horizon_s\": 10.0", &format!("\"horizon_s\": {horizon}"))
        });
        let o = simulate(&p, &["--json"]);
        assert_fails(
            &o,
            2,
            &[
                &format!("time.step_s) has {steps} steps"),
                "bytes",
                "budget of 1073741824 bytes",
            ],
            horizon,
        );
        // The tuning job's evaluator is refused the same way, before any thread starts.
        let o = tautline()
            .args(["tune", "--scenario"])
            .arg(&p)
            .args([
                "--controller",
                "rc",
                "--population",
                "4",
                "--iterations",
                "1",
            ])
            .output()
            .unwrap();
        assert_fails(
            &o,
            2,
            &[&format!("has {steps} steps"), "budget of 1073741824 bytes"],
            "tune",
        );
    }
    // 1e7 steps fit the tables (480 MB) but not the trajectories --out would record.
    let p = scenario_with(dir.path(), "ten-million", |t| {
        t.replace("\"horizon_s\": 10.0", "\"horizon_s\": 10000.0")
    });
    let out = dir.path().join("figs");
    let o = tautline()
        .args(["simulate", "--scenario"])
        .arg(&p)
        .args(["--controller", "rtdc", "--params", "5,1,1,200", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_fails(&o, 2, &["with --out", "has 10000000 steps"], "--out");
    assert!(!out.exists());
}

/// `unknown-delay.json` with the horizon `horizon` (s), written into `dir`.
fn uncertain_with_horizon(dir: &Path, horizon: &str) -> PathBuf {
    edited_fixture(
        "scenarios/unknown-delay.json",
        dir,
        &format!("unknown-delay-{horizon}.json"),
        |t| t.replace("\"horizon_s\": 10.0", &format!("\"horizon_s\": {horizon}")),
    )
}

/// The memory budget is the command's: realisations held at once by parallel threads or by a
/// robust objective's samples count together, refused before anything runs (unchecked, they
/// abort on an allocation), and a count that fits runs.
#[test]
fn realisations_held_at_once_share_one_memory_budget_per_command() {
    let dir = tempfile::tempdir().unwrap();
    // 10,000 s: 1e7 steps, 458 MiB of tables a realisation, two fit; 16 threads hold 16.
    let long = uncertain_with_horizon(dir.path(), "10000.0");
    let out = dir.path().join("mc");
    let o = tautline()
        .args(["robustness", "--scenario"])
        .arg(&long)
        .args(["--controller", "rc", "--params", "18.53,13.89,10.35,1.35,0"])
        .args(["--samples", "64", "--threads", "16", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_fails(
        &o,
        2,
        &[
            "the Monte Carlo's 16 threads",
            "10000000 steps",
            "at most 2 fit",
            "--threads",
        ],
        "robustness --threads 16",
    );
    assert!(o.stdout.is_empty() && !out.exists());
    // 100 s: 1e5 steps, 223 realisations fit; a robust tuning over 1024 holds 1024.
    let h100 = uncertain_with_horizon(dir.path(), "100.0");
    let tune = |samples: &str| {
        tautline()
            .args(["tune", "--scenario"])
            .arg(&h100)
            .args([
                "--controller",
                "rc",
                "--objective",
                "mean",
                "--samples",
                samples,
            ])
            .args(["--population", "4", "--iterations", "1", "--json"])
            .output()
            .unwrap()
    };
    let o = tune("1024");
    assert_fails(
        &o,
        2,
        &[
            "--samples 1024 holds 1024",
            "100000 steps",
            "at most 223 fit",
            "budget",
        ],
        "tune --samples 1024",
    );
    assert!(o.stdout.is_empty());
    let o = tune("8");
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn json_without_out_records_no_trajectory_and_matches_the_recorded_run() {
    // `--json` alone runs the metrics-only path: the same numbers as the run that records the
    // trajectory for `--out`.
    let base = ["--controller", "rc", "--params", "1,0.3,1,2,0.01"];
    let json = |out: Option<&Path>| {
        let mut c = tautline();
        c.args(["simulate", "--scenario", "table2"])
            .args(base)
            .arg("--json");
        if let Some(d) = out {
            c.arg("--out").arg(d);
        }
        common::json(&c.output().unwrap())
    };
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(json(None), json(Some(dir.path())));
}

#[test]
fn unbounded_work_in_signals_and_grids_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sine = r#"{ "amplitude": 0.0, "omega_rad_s": 1.0, "phase_rad": 0.0 }"#;
    let many = vec![sine; 65].join(", ");
    let p = scenario_with(dir.path(), "sines", |t| {
        t.replacen("\"sines\": [", &format!("\"sines\": [{many}, "), 1)
    });
    let o = simulate(&p, &["--json"]);
    assert_fails(
        &o,
        2,
        &["coupling.sines", "must have at most 64 terms"],
        "sines",
    );
    // The statics grid: 1e6 points per axis at most, and 1e6 in all (here 1571 x 1471).
    for (step, expect, what) in [
        (
            "0.001",
            ["1571 x 1471 points", "at most 1000000 points"],
            "grid",
        ),
        (
            "1e-7",
            ["alpha.step_rad = 1e-7", "more than 1e6 points"],
            "axis",
        ),
    ] {
        let s = edited_fixture("paper/statics.json", dir.path(), "statics.json", |t| {
            t.replace("\"step_rad\": 0.01", &format!("\"step_rad\": {step}"))
        });
        let o = tautline()
            .args(["statics", "--json", "--setup"])
            .arg(&s)
            .output()
            .unwrap();
        assert_fails(&o, 2, &expect, what);
    }
}

#[test]
fn a_step_longer_than_the_delay_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = scenario_with(dir.path(), "coarse", |t| {
        t.replace("\"step_s\": 0.001", "\"step_s\": 1.0")
    });
    let o = simulate(&p, &["--json"]);
    assert_fails(
        &o,
        2,
        &["plant.delay_s = 0.5", "must be at least one step", "1 s"],
        "step 1 s, delay 0.5 s",
    );
}

#[test]
fn an_initial_state_beyond_the_divergence_bound_is_refused_and_one_beyond_the_error_bound_fails_at_t0()
 {
    let table2 = fixture("scenarios/table2.json");
    let o = simulate(&table2, &["--x0", "1e308", "--json"]);
    assert_fails(
        &o,
        2,
        &[
            "--x0 1e308",
            "initial position x0 = 1e308 m",
            "divergence bound",
        ],
        "x0 1e308",
    );
    // Outside the error bound (5 m) but inside the divergence bound: an outcome at t = 0 with
    // its real error, not zeros.
    let o = simulate(&table2, &["--x0", "7", "--json"]);
    let v = json(&o);
    assert_eq!(v["outcome"], "error-bound", "{v}");
    assert_eq!(v["diverged_at_s"], 0.0, "{v}");
    assert_eq!(v["max_abs_error_m"], 7.0, "{v}");
}

/// Table 1 with the UAV's maximum lift (40 N in the paper) replaced by `lift`, written into `dir`.
fn table1_with_lift(dir: &Path, lift: &str) -> PathBuf {
    edited_fixture("paper/table1.json", dir, "t1.json", |t| {
        t.replace("\"value\": 40.0,", &format!("\"value\": {lift},"))
    })
}

#[test]
fn a_table1_value_too_large_is_refused_naming_the_input_field() {
    let dir = tempfile::tempdir().unwrap();
    let p = table1_with_lift(dir.path(), "1e300");
    let o = tautline()
        .args(["statics", "--json", "--table1"])
        .arg(&p)
        .output()
        .unwrap();
    assert_fails(
        &o,
        2,
        &["uav_max_lift.value = 1e300", "must be <= 1e12"],
        "lift",
    );
    assert!(!stderr(&o).contains("paper_rounded_free_drag_n"));
}

#[test]
fn a_stronger_uav_than_the_papers_gets_an_answer_without_the_paper_style_angle() {
    // Lift 41 N or 100 N: the free maximum is above the paper's rounded 37.6 N, which D* never
    // meets; the analysis answers, with the paper-style angle null and the exact one given.
    for lift in ["41.0", "100.0"] {
        let dir = tempfile::tempdir().unwrap();
        let p = table1_with_lift(dir.path(), lift);
        let o = tautline()
            .args(["statics", "--json", "--table1"])
            .arg(&p)
            .output()
            .unwrap();
        let v = json(&o);
        assert!(v["untethered_max_drag_n"].as_f64().unwrap() > 37.6, "{v}");
        assert!(v["critical_cable_angle_paper_rad"].is_null(), "{v}");
        assert!(v["critical_cable_angle_rad"].as_f64().unwrap() > 0.0, "{v}");
        let text = tautline()
            .args(["statics", "--table1"])
            .arg(&p)
            .output()
            .unwrap();
        assert!(text.status.success(), "{lift}: {}", stderr(&text));
        assert!(
            String::from_utf8_lossy(&text.stdout).contains("no paper-style angle"),
            "{lift}"
        );
    }
}

#[test]
fn enum_values_are_case_insensitive() {
    for c in ["RTDC", "Rtdc", " rtdc "] {
        let o = tautline()
            .args(["stability", "--scenario", "table2", "--controller", c])
            .args(["--params", "1,0.2,1,2", "--json"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{c}: {}", stderr(&o));
    }
}

/// The three subcommands, each with `--out` appended by the caller.
fn with_out(sub: &str) -> Command {
    let mut c = tautline();
    match sub {
        "simulate" => c.args(loop_args(
            "simulate",
            "table2",
            "rtdc",
            "5,1,1,200",
            &["--json"],
        )),
        "statics" => c.args(["statics", "--json"]),
        _ => c.args(loop_args(
            "stability",
            "table2",
            "rtdc",
            "1,0.2,1,2",
            &["--json"],
        )),
    };
    c.arg("--out");
    c
}

#[test]
fn out_onto_a_file_is_bad_input_for_every_subcommand() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.txt");
    std::fs::write(&file, "keep").unwrap();
    let link = dir.path().join("link");
    std::os::unix::fs::symlink(&file, &link).unwrap();
    for sub in ["simulate", "statics", "stability"] {
        for target in [&file, &link] {
            let o = with_out(sub).arg(target).output().unwrap();
            assert_fails(&o, 2, &["--out", "not a directory"], sub);
            assert!(o.stdout.is_empty(), "{sub}: refused before the run");
        }
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep");
    }
}

#[test]
fn out_files_replace_links_without_following_them_and_leave_no_staging() {
    for (sub, name) in [
        ("simulate", "trajectory.csv"),
        ("statics", "figure2.svg"),
        ("stability", "roots.svg"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim.txt");
        std::fs::write(&victim, "keep").unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir(&out).unwrap();
        std::os::unix::fs::symlink(&victim, out.join(name)).unwrap();
        let o = with_out(sub).arg(&out).output().unwrap();
        assert!(o.status.success(), "{sub}: {}", stderr(&o));
        assert_eq!(
            std::fs::read_to_string(&victim).unwrap(),
            "keep",
            "{sub}: the link's target was written"
        );
        let meta = std::fs::symlink_metadata(out.join(name)).unwrap();
        assert!(
            meta.is_file(),
            "{sub}: {name} is the new file, not the link"
        );
        let names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(
            names
                .iter()
                .all(|n| !n.starts_with('.') || n == ".tautline.lock" || n == ".tautline-outputs"),
            "{sub}: staging left: {names:?}"
        );
        assert_manifest_matches(&out, sub);
    }
}

/// The folder's manifest names files that are all there, with the sizes and SHA-256 it gives;
/// returns the names.
fn assert_manifest_matches(out: &std::path::Path, what: &str) -> Vec<String> {
    use sha2::Digest as _;
    let text = std::fs::read_to_string(out.join(".tautline-outputs")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(m["format"], "tautline-outputs/1", "{what}");
    let files = m["files"].as_array().unwrap();
    assert!(!files.is_empty(), "{what}: an empty manifest");
    files
        .iter()
        .map(|f| {
            let name = f["name"].as_str().unwrap().to_owned();
            let bytes = std::fs::read(out.join(&name)).unwrap();
            assert_eq!(
                f["bytes"].as_u64(),
                Some(bytes.len() as u64),
                "{what}: {name}"
            );
            let digest: String = sha2::Sha256::digest(&bytes)
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            assert_eq!(
                f["sha256"].as_str(),
                Some(digest.as_str()),
                "{what}: {name}"
            );
            name
        })
        .collect()
}

#[test]
fn concurrent_runs_into_one_folder_leave_one_run_s_files() {
    // Four Monte Carlo runs with different seeds into one folder: every file the manifest names
    // is that run's (sizes and digests match), and the JSON and the samples agree on the seed.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let children: Vec<_> = (0..4)
        .map(|k| {
            let seed = (100 + k).to_string();
            tautline()
                .args(loop_args(
                    "robustness",
                    "unknown-delay",
                    "rc",
                    "18.53,13.89,10.35,1.35,0",
                    &["--samples", "64", "--seed", &seed, "--json", "--out"],
                ))
                .arg(&out)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let names = assert_manifest_matches(&out, "robustness");
    assert!(names.iter().any(|n| n == "samples.csv"), "{names:?}");
    let leftovers: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".tautline-partial-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn a_commit_killed_between_renames_is_finished_by_the_next_run() {
    // A run killed after its journal and its first rename: `trajectory.csv` moved, the rest
    // and the manifest still staged. The next run into the folder first finishes that commit
    // (the folder is then one run's), then commits its own.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let staged = out.join(".tautline-partial-4294967295-0");
    std::fs::create_dir(&staged).unwrap();
    std::fs::write(staged.join(".tautline-staging"), "pid 4294967295\n").unwrap();
    std::fs::write(out.join("a.csv"), "new a\n").unwrap();
    std::fs::write(staged.join("b.csv"), "new b\n").unwrap();
    std::fs::write(staged.join(".tautline-outputs"), "killed run's manifest\n").unwrap();
    std::fs::write(out.join("b.csv"), "old b\n").unwrap();
    std::fs::write(
        staged.join(".tautline-commit"),
        "tautline-commit/1\na.csv\nb.csv\n.tautline-outputs\n",
    )
    .unwrap();
    // A staging folder without a journal (killed before its commit) is only removed.
    let early = out.join(".tautline-partial-4294967295-1");
    std::fs::create_dir(&early).unwrap();
    std::fs::write(early.join(".tautline-staging"), "pid 4294967295\n").unwrap();
    std::fs::write(early.join("c.csv"), "never committed\n").unwrap();
    let o = with_out("statics").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("b.csv")).unwrap(),
        "new b\n"
    );
    assert!(!out.join("c.csv").exists());
    assert!(!staged.exists() && !early.exists());
    // The statics run committed after: the manifest is its own.
    let names = assert_manifest_matches(&out, "statics");
    assert!(names.iter().any(|n| n == "figure2.svg"), "{names:?}");
}

#[test]
fn a_killed_run_s_staging_folder_is_removed_by_the_next_run_and_nothing_else() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    // Left by a run that was killed (its marker unlocked), by one still running (its marker
    // locked: here by this test, as a live run holds it, whatever its pid or pid namespace), and
    // a user's folder of such a name without the marker.
    let dead = out.join(".tautline-partial-4294967295-0");
    let live = out.join(".tautline-partial-1-0");
    let user = out.join(".tautline-partial-mine");
    for (d, marker) in [
        (&dead, Some("pid 4294967295\n")),
        (&live, Some("pid 1\n")),
        (&user, None),
    ] {
        std::fs::create_dir(d).unwrap();
        std::fs::write(d.join("figure2.svg"), "partial").unwrap();
        if let Some(m) = marker {
            std::fs::write(d.join(".tautline-staging"), m).unwrap();
        }
    }
    let held = std::fs::File::open(live.join(".tautline-staging")).unwrap();
    rustix::fs::flock(&held, rustix::fs::FlockOperation::LockExclusive).unwrap();
    let o = with_out("statics").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!dead.exists(), "the killed run's staging folder is removed");
    assert!(
        user.join("figure2.svg").is_file(),
        "the user's folder stays"
    );
    assert!(
        live.join("figure2.svg").is_file(),
        "a live run's folder stays"
    );
    // Its run ends (the lock is released): the next run removes it.
    drop(held);
    let o = with_out("statics").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!live.exists(), "an abandoned staging folder is removed");
}

#[test]
fn a_journal_moves_only_plain_files_of_the_staging_folder() {
    // A planted journal naming a path through a link, a parent, an absolute path and a link
    // inside the staging folder: none of them moves; the plain file does.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let elsewhere = dir.path().join("elsewhere");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::fs::write(elsewhere.join("secret"), "secret").unwrap();
    let staged = out.join(".tautline-partial-4294967295-0");
    std::fs::create_dir(&staged).unwrap();
    std::fs::write(staged.join(".tautline-staging"), "pid 4294967295\n").unwrap();
    std::os::unix::fs::symlink(&elsewhere, staged.join("loot")).unwrap();
    std::os::unix::fs::symlink(elsewhere.join("secret"), staged.join("link.csv")).unwrap();
    std::fs::write(staged.join("plain.csv"), "plain\n").unwrap();
    std::fs::write(
        staged.join(".tautline-commit"),
        "tautline-commit/1\nloot/secret\n../x\n/etc/passwd\nlink.csv\nplain.csv\n",
    )
    .unwrap();
    let o = with_out("statics").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("plain.csv")).unwrap(),
        "plain\n"
    );
    assert!(!out.join("link.csv").exists() && !out.join("loot").exists());
    assert_eq!(
        std::fs::read_to_string(elsewhere.join("secret")).unwrap(),
        "secret"
    );
}

#[test]
fn a_folder_in_the_way_of_a_file_fails_before_anything_moves() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir_all(out.join("figure3.svg")).unwrap();
    std::fs::write(out.join("figure2.svg"), "old").unwrap();
    let o = with_out("statics").arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("is a folder"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("figure2.svg")).unwrap(),
        "old"
    );
    assert!(!out.join(".tautline-outputs").exists());
}

#[test]
fn an_unwritable_out_folder_fails_with_exit_1_and_keeps_the_old_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("figure2.svg"), "old").unwrap();
    let mut perm = std::fs::metadata(&out).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
    std::fs::set_permissions(&out, perm.clone()).unwrap();
    // Root ignores the mode: nothing to check then.
    let writable = std::fs::write(out.join("probe"), "").is_ok();
    let o = with_out("statics").arg(&out).output().unwrap();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
    std::fs::set_permissions(&out, perm).unwrap();
    if writable {
        return;
    }
    assert_fails(&o, 1, &["out"], "read-only --out");
    assert_eq!(
        std::fs::read_to_string(out.join("figure2.svg")).unwrap(),
        "old"
    );
}

#[test]
fn a_closed_stdout_or_pipe_is_a_failure_not_a_silent_success() {
    // stdout closed (`>&-`).
    let o = Command::new("sh")
        .arg("-c")
        .arg("exec \"$0\" statics --json >&-")
        .arg(env!("CARGO_BIN_EXE_tautline"))
        .output()
        .unwrap();
    assert_fails(&o, 1, &["stdout is closed"], ">&-");
    // `> /dev/null` is a choice, not a closed stdout.
    let o = tautline()
        .args(["statics", "--json"])
        .stdout(Stdio::null())
        .output()
        .unwrap();
    assert!(o.status.success(), "> /dev/null: {}", stderr(&o));
    // A pipe whose reader is gone (`| true` after true exited).
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    for args in [
        vec!["statics", "--json"],
        vec!["statics"],
        loop_args("simulate", "table2", "rc", "1,0.3,1,2,0.01", &["--json"]),
    ] {
        let o = tautline()
            .args(&args)
            .stdout(Stdio::from(writer.try_clone().unwrap()))
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        assert_fails(&o, 1, &["writing to stdout"], &format!("{args:?}"));
    }
}

fn stability(controller: &str, params: &str) -> Output {
    run(&loop_args(
        "stability",
        "table2",
        controller,
        params,
        &["--json"],
    ))
}

#[test]
fn an_open_or_nearly_open_loop_is_refused_with_its_known_roots() {
    // K = 0 with gamma = 0: chi(s) = s^4, all four roots at 0.
    for p in ["0,0,0,0", "1,0,0,0", "0,1,0,0"] {
        let o = stability("rtdc", p);
        assert_fails(
            &o,
            2,
            &[
                &format!("--params {p} (rtdc)"),
                "the loop is open",
                "s = 0 (four times)",
                "not asymptotically stable",
            ],
            p,
        );
        assert!(o.stdout.is_empty());
    }
    // K = 0 with a gamma too small to resolve -gamma from 0.
    let o = stability("rtdc", "0,0,1e-300,0");
    assert_fails(
        &o,
        2,
        &["s = 0 (three times) and s = -gamma = -1e-300"],
        "gamma 1e-300",
    );
    // Non-zero gains so small that the roots cluster at 0 (the bound is computed, not assumed).
    for (c, p, radius) in [
        ("rtdc", "1e-300,1e-300,1e-300,1e-300", "2.0e-150"),
        ("rtdc", "1e-20,1e-20,1e-20,1e-20", "2.0e-10"),
        ("rc", "1,0.3,1,1e-300,1e-300", "1.1e-100"),
    ] {
        let o = stability(c, p);
        assert_fails(
            &o,
            2,
            &[&format!(
                "every rightmost characteristic root lies within {radius} 1/s"
            )],
            p,
        );
    }
    // Small gains whose roots the finder resolves are answered, and K = 0 with a
    // gamma it resolves is answered: the open loop s^3 (s + 1), abscissa 0, not stable.
    for (c, p) in [
        ("rtdc", "1e-10,1e-10,1e-10,1e-10"),
        ("rtdc", "1,0.2,1,0"),
        ("rc", "0,0,0,0,0"),
    ] {
        let o = stability(c, p);
        let v = json(&o);
        assert_eq!(v["stable"], false, "{p}");
        let a = v["spectral_abscissa"].as_f64().unwrap();
        assert!(a.abs() < 1e-3, "{p}: abscissa {a}");
    }
}

/// Enum flags follow the README's rule (case-insensitive, blanks around ignored): `--model`
/// and `--optimizer` too, as `--controller` and `--lanes` do.
#[test]
fn model_and_optimizer_flags_are_case_insensitive() {
    let v = json_of(&loop_args(
        "simulate",
        "cable-20m",
        "rc",
        "18.5,13.9,10.4,1.35,0",
        &["--model", " PLANAR ", "--json"],
    ));
    // The planar model's own key: the run was eq. (3), not the reduced loop.
    assert!(v["max_altitude_excursion_m"].is_number(), "{v}");
    let tune = ["tune", "--scenario", "cable-20m", "--controller", "rc"];
    let v = json_of(
        &[
            &tune[..],
            &[
                "--optimizer",
                " PSO ",
                "--population",
                "4",
                "--iterations",
                "1",
                "--json",
            ],
        ]
        .concat(),
    );
    assert_eq!(v["optimizer"], "pso");
    // Anything else is still refused, naming the value.
    let o = run(&[&tune[..], &["--optimizer", "ga"]].concat());
    assert_fails(&o, 2, &["--optimizer \"ga\""], "unknown optimizer");
}
