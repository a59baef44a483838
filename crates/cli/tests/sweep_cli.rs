//! `tautline sweep`: the `plan --json` contract, exit code 2 naming the value on bad input, exit
//! code 1 naming the missing cells and the rerun command, and a merge that writes the three
//! tables.

use std::path::Path;
use std::process::{Command, Output};

const SPEC: &str = r#"{
  "name": "cli-tiny",
  "scenario": "cable-20m",
  "set": { "time.horizon_s": 0.3 },
  "job": { "tune": { "controller": "rtdc", "population": 4, "iterations": 1, "seed": 5 } },
  "axes": [ { "path": "plant.delay_s", "values": [0.05, 0.1, 0.15] } ]
}"#;

fn tautline(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tautline"))
        .arg("sweep")
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn write_spec(dir: &Path, text: &str) -> String {
    let p = dir.join("spec.json");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn plan_json_has_cells_and_estimated_steps() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), SPEC);
    let o = tautline(&["plan", &spec, "--json", "--shards", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["cells"], 3);
    assert_eq!(v["estimated_steps"], 3 * 4 * 2 * 300);
    assert_eq!(v["partition"]["cells"], serde_json::json!([2, 1]));
}

#[test]
fn bad_input_is_exit_2_naming_the_value() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), SPEC);
    let out = tmp.path().join("out").display().to_string();
    for (shard, needle) in [("3/3", "shard index 3"), ("0/0", "N = 0"), ("a/2", "\"a\"")] {
        let o = tautline(&["run", &spec, "--shard", shard, "--out", &out]);
        assert_eq!(o.status.code(), Some(2), "{shard}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{shard}: {}", stderr(&o));
    }
    // Shard counts past the cell count (the split allocates one list per shard) are refused
    // before anything is written, by plan, run and slurm alike.
    for args in [
        vec!["plan", spec.as_str(), "--shards", "1000000000"],
        vec!["plan", spec.as_str(), "--shards", "18446744073709551615"],
        vec![
            "run",
            spec.as_str(),
            "--shard",
            "0/1000000000000",
            "--out",
            out.as_str(),
        ],
        vec![
            "slurm",
            spec.as_str(),
            "--shards",
            "1000000000000",
            "--out",
            out.as_str(),
        ],
    ] {
        let o = tautline(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("the shard count must be in [1, "),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    let bad = write_spec(tmp.path(), &SPEC.replace("plant.delay_s", "plant.delay"));
    let o = tautline(&["plan", &bad]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("plant.delay"), "{}", stderr(&o));
    let o = tautline(&["slurm", &spec, "--shards", "0", "--out", &out]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--shards 0"), "{}", stderr(&o));

    // Shard 0 of 2 runs; another spec into the same folder is refused.
    let spec = write_spec(tmp.path(), SPEC);
    let o = tautline(&[
        "run",
        &spec,
        "--shard",
        "0/2",
        "--out",
        &out,
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let other = write_spec(tmp.path(), &SPEC.replace("\"seed\": 5", "\"seed\": 6"));
    let o = tautline(&["run", &other, "--shard", "1/2", "--out", &out]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("another spec"), "{}", stderr(&o));

    // Merge of the half-done folder: exit 1 naming the missing cell and the command.
    let o = tautline(&["merge", &out]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("1 of 3 cells have no record: 1;"), "{e}");
    assert!(
        e.contains(&format!(
            "tautline sweep run {spec} --shard 1/2 --out {out}"
        )),
        "{e}"
    );
    // That command completes it.
    let spec = write_spec(tmp.path(), SPEC);
    let o = tautline(&["run", &spec, "--shard", "1/2", "--out", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = tautline(&["merge", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["sweep.csv", "sweep.json", "sweep.parquet"] {
        assert!(Path::new(&out).join(f).is_file(), "{f}");
    }
    // The merged files replace the folder's as one unit: the manifest names exactly them, and no
    // staging folder is left.
    let m: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(&out).join(".tautline-outputs")).unwrap(),
    )
    .unwrap();
    let mut names: Vec<&str> = m["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    names.sort_unstable();
    assert_eq!(names, ["sweep.csv", "sweep.json", "sweep.parquet"]);
    assert!(std::fs::read_dir(&out).unwrap().all(|e| {
        !e.unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with(".tautline-partial-")
    }));
}

/// `run --out` and `slurm --out` onto a file or a dangling link: exit 2 naming the path (as every
/// other subcommand's `--out`), and the file is left as it was.
#[test]
fn out_onto_a_file_or_a_dangling_link_is_exit_2_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), SPEC);
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "mine\n").unwrap();
    let link = tmp.path().join("dangling");
    std::os::unix::fs::symlink(tmp.path().join("nowhere"), &link).unwrap();
    for target in [&file, &link] {
        let t = target.display().to_string();
        for args in [
            vec!["run", spec.as_str(), "--shard", "0/1", "--out", t.as_str()],
            vec!["slurm", spec.as_str(), "--shards", "1", "--out", t.as_str()],
        ] {
            let o = tautline(&args);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
            assert!(stderr(&o).contains(&t), "{args:?}: {}", stderr(&o));
        }
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine\n");
    assert!(!tmp.path().join("nowhere").exists());
}

/// A folder no sweep claimed, holding a user's file named like a part: `sweep run` refuses it
/// (exit 2 naming the file) and leaves the file as it was: its line is not a cut-off record to
/// empty. A folder the sweep claimed resumes.
#[test]
fn a_part_file_the_sweep_did_not_write_is_left_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = write_spec(tmp.path(), SPEC);
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let mine = out.join("part-0-of-1.jsonl");
    std::fs::write(&mine, "my own notes, one line").unwrap();
    let o_dir = out.display().to_string();
    let o = tautline(&["run", &spec, "--shard", "0/1", "--out", &o_dir]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("part-0-of-1.jsonl"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(&mine).unwrap(),
        "my own notes, one line"
    );
    // Its own folder: runs, and a second run resumes (exit 0, nothing lost).
    let own = tmp.path().join("own").display().to_string();
    for _ in 0..2 {
        let o = tautline(&["run", &spec, "--shard", "0/1", "--out", &own]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let text = std::fs::read_to_string(tmp.path().join("own/part-0-of-1.jsonl")).unwrap();
    assert_eq!(text.lines().count(), 3, "{text}");
}
