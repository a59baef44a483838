//! `tautline`: the command-line front end. This file only parses arguments (clap derive) and
//! dispatches to one module per subcommand in `cmd/`; exit code 2 means bad input, 1 a failure
//! while running or writing (stdout included).

mod cmd;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Reproduction of "HHO-Based Cable Tension Control of Tethered UAV with Unknown Input Time
/// Delay" (Liang, Bai, Meng, Drones 2025).
#[derive(Debug, Parser)]
#[command(name = "tautline", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// One variant per subcommand; add a variant and a `cmd/<name>.rs` module to extend.
#[derive(Debug, Subcommand)]
enum Command {
    /// Section 2: static wind resistance with and without the cable (Figures 2-4).
    Statics(cmd::statics::Args),
    /// Sections 3-4: the RTDC/RC closed loop with the delayed cable input, its metrics, Figures 7-9.
    Simulate(cmd::simulate::Args),
    /// Section 3.3 and the exact linear answer: GUUB conditions (14)-(17), roots, delay margin.
    Stability(cmd::stability::Args),
    /// Monte Carlo of one controller over the scenario's uncertainty: failure probability,
    /// quantiles, the worst sample.
    Robustness(cmd::robustness::Args),
    /// Two controllers on the same draws of the scenario's uncertainty, paired: the draws only
    /// one of them fails (exact McNemar test), on all draws and on those the oracle proves
    /// feasible, and the sign test of their fitness.
    Compare(cmd::compare::Args),
    /// Section 4 on your scenario: tune RTDC or RC (HHO, DE, PSO, random search), with the
    /// winner's linear stability.
    Tune(cmd::tune::Args),
    /// Sweeps of tunings and Monte Carlo runs over scenario fields: plan, run a shard
    /// (resumable), merge the shards, or write the Slurm job array.
    Sweep(cmd::sweep::Args),
    /// Beyond the reduced model: the winch-to-UAV tension delay of the lumped elastic cable
    /// (dead time and first-order-plus-dead-time fit of a step in winch tension).
    Transmission(cmd::transmission::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = cmd::output::check_stdout_open().and_then(|()| match cli.command {
        Command::Statics(args) => cmd::statics::run(args),
        Command::Simulate(args) => cmd::simulate::run(args),
        Command::Stability(args) => cmd::stability::run(args),
        Command::Tune(args) => cmd::tune::run(args),
        Command::Robustness(args) => cmd::robustness::run(args),
        Command::Compare(args) => cmd::compare::run(args),
        Command::Sweep(args) => cmd::sweep::run(args),
        Command::Transmission(args) => cmd::transmission::run(args),
    });
    cmd::finish(result.and_then(|()| cmd::flush_stdout()))
}
