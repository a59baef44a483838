//! `cargo xtask hho-benchmarks`: the statistical validation run of the hho crate (the HHO paper's
//! setting by default), written as a markdown table and a JSON report.

use anyhow::Context;
use std::path::PathBuf;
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
    /// Dimension, at least 1 (the HHO paper uses 30).
    #[arg(long, default_value_t = 30, allow_negative_numbers = true, value_parser = crate::flags::parse_count)]
    dim: u64,
    /// Iterations, at least 1 (the HHO paper uses 500).
    #[arg(long, default_value_t = 500, allow_negative_numbers = true, value_parser = crate::flags::parse_count)]
    iterations: u64,
}

/// Runs the suite and writes the table and the report.
pub fn run(args: Args) -> anyhow::Result<()> {
    // clap has checked the flags (bad values exit with code 2 before this runs).
    let cfg = SuiteConfig {
        dim: usize::try_from(args.dim).context("--dim does not fit this machine's usize")?,
        iterations: usize::try_from(args.iterations)
            .context("--iterations does not fit this machine's usize")?,
        seeds: args.seeds,
        ..SuiteConfig::default()
    };
    let t0 = std::time::Instant::now();
    let report = run_suite(&cfg).context("running the benchmark suite")?;
    let md = render_markdown(&report);
    let out = args
        .out
        .unwrap_or_else(|| crate::paths::default_out("hho-benchmarks"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("hho-benchmarks.md"), &md)?;
    std::fs::write(
        out.join("hho-benchmarks.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    println!("{md}");
    eprintln!(
        "hho-benchmarks: {:.1} s; written to {}",
        t0.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}
