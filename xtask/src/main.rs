//! `cargo xtask`: project automation. `main` only parses and dispatches; one module per command.

mod ci;
mod flags;
mod golden;
mod hho_benchmarks;
mod paths;
mod reproduce;
mod slurm_test;

use clap::{Parser, Subcommand};

/// tautline's task runner.
#[derive(Parser)]
#[command(name = "xtask", about = "tautline project automation")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run `.ci/run`: fmt --check, clippy -D warnings, the API docs, the tests, the Slurm test.
    Ci,
    /// The HHO validation suite: classical benchmarks (30-D, 30 hawks, 500 iterations, 30 seeds),
    /// plain and shifted, HHO against DE, PSO and random search.
    HhoBenchmarks(hho_benchmarks::Args),
    /// Regenerate every table and figure of the paper, with a report beside the paper's numbers.
    Reproduce(reproduce::Args),
    /// `tautline sweep` on a real one-node Slurm (installs slurm-wlm and munge when absent):
    /// a 4-task array against a local run, then a cancelled and resubmitted task.
    SlurmTest,
}

fn main() -> std::process::ExitCode {
    let result = match Cli::parse().command {
        Command::Ci => ci::run(),
        Command::HhoBenchmarks(args) => hho_benchmarks::run(args),
        Command::Reproduce(args) => reproduce::run(args),
        Command::SlurmTest => slurm_test::run(),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // The message and its causes on one line each; no backtrace (even with
            // RUST_BACKTRACE set): these are errors of input or environment, not of the program.
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            std::process::ExitCode::FAILURE
        }
    }
}
