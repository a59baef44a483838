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
    /// Number of seeds (the HHO paper uses 30 runs).
    #[arg(long, default_value_t = 30)]
    seeds: u64,
    /// Dimension (the HHO paper uses 30).
    #[arg(long, default_value_t = 30)]
    dim: usize,
    /// Iterations (the HHO paper uses 500).
    #[arg(long, default_value_t = 500)]
    iterations: usize,
}

/// Runs the suite and writes the table and the report.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(args.seeds >= 1, "--seeds = {} must be >= 1", args.seeds);
    anyhow::ensure!(args.dim >= 1, "--dim = {} must be >= 1", args.dim);
    anyhow::ensure!(
        args.iterations >= 1,
        "--iterations = {} must be >= 1",
        args.iterations
    );
    let cfg = SuiteConfig {
        dim: args.dim,
        iterations: args.iterations,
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
