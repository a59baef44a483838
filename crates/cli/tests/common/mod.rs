//! What the end-to-end tests of `tautline` share: running the binary, reading what it printed,
//! the fixtures, and the checks of a refusal.

// Each test binary uses a part of these.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// The `tautline` binary under test.
pub fn tautline() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tautline"))
}

/// Runs `tautline args`.
pub fn run(args: &[&str]) -> Output {
    tautline().args(args).output().expect("tautline runs")
}

/// What a run wrote to stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts that a run succeeded; `what` and its stderr name a failure.
pub fn assert_ok(o: &Output, what: &str) {
    assert!(o.status.success(), "{what}: {}", stderr(o));
}

/// The one JSON value a successful run printed.
pub fn json(o: &Output) -> Value {
    assert_ok(o, "tautline");
    serde_json::from_slice(&o.stdout).expect("exactly one JSON value")
}

/// The one JSON value `tautline args` printed.
pub fn json_of(args: &[&str]) -> Value {
    let o = run(args);
    assert_ok(&o, &format!("{args:?}"));
    json(&o)
}

/// The text `tautline args` printed.
pub fn text_of(args: &[&str]) -> String {
    let o = run(args);
    assert_ok(&o, &format!("{args:?}"));
    String::from_utf8(o.stdout).unwrap()
}

/// A file of the workspace's `fixtures` folder.
pub fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures")
        .join(rel)
}

/// Asserts that a run exited with `code` and that its stderr holds every one of `expect`.
pub fn assert_fails(o: &Output, code: i32, expect: &[&str], what: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{what}: {err}");
    for e in expect {
        assert!(err.contains(e), "{what}: {e:?} not in {err}");
    }
}

/// `command --scenario scenario --controller controller --params params`, then `extra`.
pub fn loop_args<'a>(
    command: &'a str,
    scenario: &'a str,
    controller: &'a str,
    params: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut a = vec![
        command,
        "--scenario",
        scenario,
        "--controller",
        controller,
        "--params",
        params,
    ];
    a.extend_from_slice(extra);
    a
}

/// The fixture `rel` with `edit` applied, written to `dir/name`; the edit must change something.
pub fn edited_fixture(
    rel: &str,
    dir: &Path,
    name: &str,
    edit: impl Fn(String) -> String,
) -> PathBuf {
    let good = std::fs::read_to_string(fixture(rel)).unwrap();
    let text = edit(good.clone());
    assert_ne!(text, good, "{name}: the edit changed nothing");
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}
