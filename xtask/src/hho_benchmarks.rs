//! `cargo xtask hho-benchmarks`: the statistical validation run of the hho crate (the HHO paper's
//! setting by default), written as a markdown table and a JSON report.

use anyhow::{Context, bail};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use tautline_hho::benchmarks::{SuiteConfig, render_markdown, run_suite};

/// Options of `cargo xtask hho-benchmarks`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder for `hho-benchmarks.md` and `hho-benchmarks.json` (default:
    /// target/hho-benchmarks in the workspace root, from any directory).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Number of seeds, at least 1 (the HHO paper uses 30 runs).
    #[arg(long, default_value_t = 30, allow_negative_numbers = true, value_parser = crate::flags::parse_count)]
    seeds: u64,
    /// Dimension, from 1 to 10000 (the HHO paper uses 30; its scalability study goes to 10000).
    #[arg(long, default_value_t = 30, allow_negative_numbers = true, value_parser = crate::flags::parse_dim)]
    dim: u64,
    /// Iterations, at least 1 (the HHO paper uses 500).
    #[arg(long, default_value_t = 500, allow_negative_numbers = true, value_parser = crate::flags::parse_count)]
    iterations: u64,
}

/// Writes `text` to a temporary file beside `path` and renames it onto `path`: a reader sees the
/// old file or the new one, never a part, and a link at `path` is replaced, not followed.
fn write_replacing(path: &Path, text: &str) -> anyhow::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| {
        let _ = std::fs::remove_file(&tmp);
        format!("moving {} to {}", tmp.display(), path.display())
    })
}

/// Runs the suite and writes the table and the report.
pub fn run(args: Args) -> anyhow::Result<()> {
    // clap has checked the flags (bad values exit with code 2 before this runs).
    let cfg = SuiteConfig {
        dim: usize::try_from(args.dim).context("--dim does not fit the platform's usize")?,
        iterations: usize::try_from(args.iterations)
            .context("--iterations does not fit the platform's usize")?,
        seeds: args.seeds,
        ..SuiteConfig::default()
    };
    // --out before the run: a file (or a link to one) is refused, the folder is created (so a
    // permission error shows now, not after the run).
    let out = args
        .out
        .unwrap_or_else(|| crate::paths::default_out("hho-benchmarks"));
    if std::fs::symlink_metadata(&out).is_ok() && !out.is_dir() {
        bail!(
            "--out {}: exists and is not a folder; choose another path",
            out.display()
        );
    }
    std::fs::create_dir_all(&out).with_context(|| format!("--out: creating {}", out.display()))?;
    let t0 = std::time::Instant::now();
    let report = run_suite(&cfg).context("running the benchmark suite")?;
    let md = render_markdown(&report);
    write_replacing(&out.join("hho-benchmarks.md"), &md)?;
    write_replacing(
        &out.join("hho-benchmarks.json"),
        &serde_json::to_string_pretty(&report)?,
    )?;
    // A closed stdout is an error, not a panic.
    writeln!(std::io::stdout().lock(), "{md}").context("writing to stdout")?;
    eprintln!(
        "hho-benchmarks: {:.1} s; written to {}",
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}
