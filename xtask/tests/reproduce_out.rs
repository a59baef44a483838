//! `cargo xtask reproduce --out`: the output folder replaces `--out` at the end, so a path that
//! names a file or a folder of the user's is refused before any work, and left as it was.

use std::path::Path;
use std::process::{Command, Output};

fn reproduce_quick(out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["reproduce", "--quick", "--threads", "2"])
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .expect("xtask runs")
}

/// One quick reproduction's output, made once for the tests that replace an earlier output (each
/// works on its own copy): a reproduction is the slow part of this test binary.
fn earlier_output() -> &'static Path {
    static OUT: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    OUT.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let o = reproduce_quick(&dir.path().join("repro"), &[]);
        assert!(o.status.success(), "{o:?}");
        dir
    })
    .path()
    .join("repro")
    .leak()
}

/// A copy of the folder `src` at `dst` (files and folders; the output has no links).
fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap().flatten() {
        let to = dst.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to);
        } else {
            std::fs::copy(e.path(), &to).unwrap();
        }
    }
}

fn no_staging_left(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        assert!(
            !name.contains(".partial-") && !name.ends_with(".previous"),
            "left behind: {name}"
        );
    }
}

#[test]
fn a_file_is_not_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.md");
    std::fs::write(&file, "keep me").unwrap();
    let o = reproduce_quick(&file, &[]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("notes.md") && err.contains("a file"), "{err}");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
    no_staging_left(dir.path());
}

/// A folder of the user's holding `files` (name, text) as `--out`: refused with exit code 1
/// naming each of `expect`, every file left as it was and nothing staged left behind.
fn assert_folder_kept(files: &[(&str, &str)], expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let mine = dir.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    for (name, text) in files {
        std::fs::write(mine.join(name), text).unwrap();
    }
    let o = reproduce_quick(&mine, &[]);
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    for e in expect {
        assert!(err.contains(e), "{err}");
    }
    for (name, text) in files {
        assert_eq!(std::fs::read_to_string(mine.join(name)).unwrap(), *text);
    }
    no_staging_left(dir.path());
}

#[test]
fn a_folder_of_other_files_is_not_replaced() {
    assert_folder_kept(&[("data.csv", "1,2")], &["not an earlier output"]);
}

#[test]
fn an_earlier_output_is_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("repro");
    copy_dir(earlier_output(), &out);
    std::fs::write(out.join("stale.txt"), "from the first run").unwrap();
    let o = reproduce_quick(&out, &["--seed", "7"]);
    assert!(o.status.success(), "{o:?}");
    assert!(!out.join("stale.txt").exists(), "the old output is gone");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("`cargo xtask reproduce --quick --seed 7`"),
        "the regenerate line keeps the seed"
    );
    no_staging_left(dir.path());
}

#[test]
fn a_folder_with_files_of_the_same_names_is_not_replaced() {
    assert_folder_kept(
        &[
            ("summary.json", "{\"mine\": 1}"),
            ("report.md", "# my report"),
        ],
        &[],
    );
}

#[test]
fn paths_without_a_final_name_or_through_a_link_are_refused() {
    // Run inside a scratch folder with a file in it, so that a regression cannot touch this crate.
    let dir = tempfile::tempdir().unwrap();
    let work = dir.path().join("work");
    std::fs::create_dir_all(work.join("sub")).unwrap();
    std::fs::write(work.join("sentinel"), "here").unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(work.join("sub"), work.join("link")).unwrap();
    let mut cases = vec![
        (".", "name a folder"),
        ("..", "name a folder"),
        ("sub/..", "name a folder"),
    ];
    if cfg!(unix) {
        cases.push(("link/", "a file (or link)"));
    }
    for (out, expect) in cases {
        let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
            .current_dir(&work)
            .args(["reproduce", "--quick", "--threads", "2", "--out", out])
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{out}: {o:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(expect), "{out}: {err}");
        assert_eq!(
            std::fs::read_to_string(work.join("sentinel")).unwrap(),
            "here"
        );
        assert!(work.join("sub").is_dir());
        no_staging_left(&work);
        no_staging_left(dir.path());
    }
    // `sub/.` is the folder `sub`: empty, so it is used, and the sentinel beside it stays.
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .current_dir(&work)
        .args(["reproduce", "--quick", "--threads", "2", "--out", "sub/."])
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    assert!(work.join("sub").join("summary.json").is_file());
    assert!(work.join("sub").join(".tautline-reproduce").is_file());
    assert_eq!(
        std::fs::read_to_string(work.join("sentinel")).unwrap(),
        "here"
    );
    no_staging_left(&work);
}

#[test]
fn a_huge_thread_count_is_a_flag_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(["reproduce", "--quick", "--threads", "99999999999", "--out"])
        .arg(dir.path().join("r"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("99999999999") && err.contains("from 1 to 1024"),
        "{err}"
    );
}

/// The marker a run writes into its staging folder (first line) with the pid of that run.
fn staging_marker(pid: u32) -> String {
    format!("written by `cargo xtask reproduce`; a later run replaces this folder\npid {pid}\n")
}

#[test]
fn folders_beside_out_that_are_not_ours_are_never_deleted() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fresh");
    // A user's folders that happen to carry the names of the backup and of staging folders.
    for name in [
        ".fresh.previous",
        ".fresh.partial-1",
        ".fresh.partial-4294967295",
    ] {
        let d = dir.path().join(name);
        std::fs::create_dir(&d).unwrap();
        std::fs::write(d.join("thesis.tex"), "mine").unwrap();
    }
    // A staging folder of a reproduction still running (pid 1 always runs where there is a
    // /proc) and one whose process is gone: only the second is a leftover.
    let live = dir.path().join(".fresh.partial-1");
    std::fs::write(live.join(".tautline-reproduce"), staging_marker(1)).unwrap();
    let stale = dir.path().join(".fresh.partial-99");
    std::fs::create_dir(&stale).unwrap();
    std::fs::write(
        stale.join(".tautline-reproduce"),
        staging_marker(4_294_967_295),
    )
    .unwrap();
    // An earlier output in `out`, so the run takes the exchange path (a fresh `out` is the
    // shared earlier run's own path).
    copy_dir(earlier_output(), &out);
    let o = reproduce_quick(&out, &[]);
    assert!(o.status.success(), "{o:?}");
    for name in [".fresh.previous", ".fresh.partial-4294967295"] {
        assert_eq!(
            std::fs::read_to_string(dir.path().join(name).join("thesis.tex")).unwrap(),
            "mine",
            "{name}"
        );
    }
    if Path::new("/proc/1").exists() {
        assert!(
            live.join("thesis.tex").is_file(),
            "a live run's folder stays"
        );
    }
    assert!(!stale.exists(), "the dead run's staging folder is removed");
    assert!(
        out.join("report.md").is_file(),
        "the new output is in place"
    );
}

#[test]
fn a_run_killed_between_the_two_renames_is_repaired_and_said() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("repro");
    copy_dir(earlier_output(), &out);
    // The state a kill between the two renames leaves: `out` missing, the old output in the
    // backup (the fault-injection unit tests in src/reproduce.rs make it by a kill).
    let backup = dir.path().join(".repro.previous");
    std::fs::rename(&out, &backup).unwrap();
    let o = reproduce_quick(&out, &["--seed", "3"]);
    assert!(o.status.success(), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("restored the previous output") && err.contains(".repro.previous"),
        "{err}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("--seed 3"), "the new output replaced it");
    no_staging_left(dir.path());
}

#[test]
fn enum_flag_values_are_case_insensitive() {
    // Parsed, not run: with `--out` onto a file the command gets past the flags (a bad value is
    // exit 2, before `--out` is looked at) and refuses the file (exit 1) before any work.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.md");
    std::fs::write(&file, "keep me").unwrap();
    for lanes in ["SCALAR", " Scalar ", "AUTO"] {
        let o = reproduce_quick(&file, &["--lanes", lanes]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{lanes:?}: {err}");
        assert!(err.contains("notes.md"), "{lanes:?}: {err}");
    }
    let o = reproduce_quick(&file, &["--lanes", "SCALER"]);
    assert_eq!(o.status.code(), Some(2), "{o:?}");
}

/// `xtask hho-benchmarks` at its smallest: one seed, one iteration, two dimensions.
fn tiny_hho_benchmarks() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.args(["hho-benchmarks", "--seeds", "1", "--iterations", "1"])
        .args(["--dim", "2"]);
    c
}

#[test]
fn hho_benchmarks_out_onto_a_file_is_refused_before_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("notes.md");
    std::fs::write(&file, "keep me").unwrap();
    let o = tiny_hho_benchmarks()
        .arg("--out")
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("notes.md") && err.contains("not a folder"),
        "{err}"
    );
    assert!(o.stdout.is_empty(), "refused before the run");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
}

#[test]
fn a_pipe_whose_reader_is_gone_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = tiny_hho_benchmarks()
        .arg("--out")
        .arg(dir.path().join("bench"))
        .stdout(std::process::Stdio::from(writer))
        .stderr(std::process::Stdio::piped())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("writing to stdout"), "{err}");
    // The files were written (atomically) before the table was printed.
    assert!(dir.path().join("bench/hho-benchmarks.json").is_file());
}
