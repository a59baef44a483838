//! `cargo xtask ci`: runs `.ci/run` itself, so the two can never list different checks (fmt, clippy
//! with warnings denied, the API docs with warnings denied, the test suite, the Slurm end-to-end
//! test).

use anyhow::{Context, bail};
use std::path::Path;
use std::process::Command;

/// Runs `.ci/run` of the workspace; fails when it does.
pub fn run() -> anyhow::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .context("xtask's manifest directory has no parent (the workspace root)")?;
    let script = root.join(".ci").join("run");
    eprintln!("xtask ci: bash {}", script.display());
    let status = Command::new("bash")
        .arg(&script)
        .current_dir(root)
        .status()
        .with_context(|| format!("running bash {}", script.display()))?;
    if !status.success() {
        bail!("{} failed with {status}", script.display());
    }
    Ok(())
}
