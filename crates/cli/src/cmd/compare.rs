//! `tautline compare`: two controllers on the same realisations of a scenario's uncertainty
//! (common random numbers), paired ([`tautline_tune::robust::paired`]): the draws only A fails,
//! only B fails, both fail, the exact two-sided McNemar p-value, on every draw and on the draws
//! the oracle proves feasible; and the sign test of the fitness on the feasible draws.

use std::io::Write as _;

use anyhow::{Context as _, anyhow};
use serde_json::json;
use tautline_control::{ControllerKind, ControllerSpec};
use tautline_model::fixtures;
use tautline_model::format::significant;
use tautline_tune::jobs::{ComparisonParams, ComparisonRecord};
use tautline_tune::robust::{Paired, SignTest};

use super::{CmdError, CmdResult, bad};

/// A difference counts when the p-value is below this.
const ALPHA: f64 = 0.05;

/// Options of `tautline compare`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario name in fixtures/scenarios (e.g. unknown-delay) or a path to a JSON file; its
    /// `uncertainty` section is what is sampled.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: String,
    /// Controller: rtdc or rc. Exactly two, each with its --params (A first, then B).
    #[arg(long, value_name = "rtdc|rc")]
    pub controller: Vec<String>,
    /// Gains, comma separated: rtdc alpha,beta,gamma,k; rc kp,ki,kd,k1,k2. One per --controller.
    #[arg(long, value_name = "A,B,C,...", allow_hyphen_values = true)]
    pub params: Vec<String>,
    /// Samples.
    #[arg(long, value_name = "N", default_value_t = 10_000)]
    pub samples: u64,
    /// Seed of the draws (default: the scenario's `tuning.seed`).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// The level below which a p-value separates the two (default 0.05), in (0, 1).
    #[arg(long, value_name = "ALPHA", default_value_t = ALPHA)]
    pub alpha: f64,
    /// Worker threads (default: every core; the result does not depend on it).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Print one JSON object to stdout instead of a text summary.
    #[arg(long)]
    pub json: bool,
}

/// The verdict of a paired failure count.
fn failure_verdict(p: &Paired, alpha: f64) -> String {
    match p.winner_a(alpha) {
        Some(true) => "A fails fewer draws than B".to_owned(),
        Some(false) => "B fails fewer draws than A".to_owned(),
        None => "not separated".to_owned(),
    }
}

/// The verdict of a sign test.
fn fitness_verdict(t: &SignTest, alpha: f64) -> String {
    if t.p_value < alpha && t.a_better != t.b_better {
        if t.a_better > t.b_better {
            "A has the lower fitness more often".to_owned()
        } else {
            "B has the lower fitness more often".to_owned()
        }
    } else {
        "not separated".to_owned()
    }
}

/// Runs the comparison. All inputs are read and validated before anything runs.
pub fn run(args: Args) -> CmdResult {
    if args.controller.len() != 2 || args.params.len() != 2 {
        return Err(bad(anyhow!(
            "got {} --controller and {} --params: give exactly two pairs (A, then B)",
            args.controller.len(),
            args.params.len()
        )));
    }
    let mut specs = Vec::new();
    for (c, p) in args.controller.iter().zip(&args.params) {
        let kind = ControllerKind::parse(c).map_err(bad)?;
        specs.push(kind.parse_params(p).map_err(bad)?);
    }
    let scenario = fixtures::load_scenario(&args.scenario).map_err(bad)?;
    let specs: [ControllerSpec; 2] = specs
        .try_into()
        .map_err(|_| bad(anyhow!("give exactly two --controller/--params pairs")))?;
    let job = ComparisonParams {
        scenario,
        specs,
        samples: args.samples,
        seed: args.seed,
        alpha: args.alpha,
    }
    .check()
    .map_err(|e| bad(anyhow!("--{} {e}", e.setting)))?;
    let (sc, specs, seed) = (&job.params().scenario, &job.params().specs, job.seed());
    let pool = super::worker_pool(args.threads)?;
    let ComparisonRecord {
        oracle,
        all,
        feasible,
        fitness_feasible: fitness,
    } = pool
        .install(|| job.run())
        .context("Monte Carlo")
        .map_err(CmdError::Failed)?;
    let labels = [specs[0].short_label(), specs[1].short_label()];
    let mut out = std::io::stdout().lock();
    let io = |e: std::io::Error| CmdError::Failed(anyhow!(e).context("writing to stdout"));
    if args.json {
        let v = json!({
            "scenario": sc.name,
            "samples": args.samples,
            "seed": seed,
            "alpha": args.alpha,
            "a": labels[0],
            "b": labels[1],
            "oracle": oracle,
            "all": all,
            "feasible": feasible,
            "fitness_feasible": fitness,
            "verdict_failures_all": failure_verdict(&all, args.alpha),
            "verdict_failures_feasible": failure_verdict(&feasible, args.alpha),
            "verdict_fitness_feasible": fitness_verdict(&fitness, args.alpha),
        });
        writeln!(
            out,
            "{}",
            serde_json::to_string_pretty(&v).map_err(|e| CmdError::Failed(e.into()))?
        )
        .map_err(io)?;
        return Ok(());
    }
    let line = |p: &Paired| {
        format!(
            "{} draws: only A fails {}, only B fails {}, both {}; McNemar p = {} ({})",
            p.n,
            p.only_a_fails,
            p.only_b_fails,
            p.both_fail,
            significant(p.p_value, 3),
            failure_verdict(p, args.alpha)
        )
    };
    let lines = [
        format!(
            "A = {}, B = {} on {}: {} samples of seed {seed}",
            labels[0], labels[1], sc.name, args.samples
        ),
        match oracle {
            Some(o) => format!(
                "  oracle: {} feasible, {} infeasible, {} undecided",
                o.feasible, o.infeasible, o.undecided
            ),
            None => "  oracle: not computed (an unlimited cable admits any input)".to_owned(),
        },
        format!("  failures, all draws:      {}", line(&all)),
        format!("  failures, feasible draws: {}", line(&feasible)),
        format!(
            "  fitness, feasible draws:  A lower on {}, B lower on {}, ties {}; sign test p = {} ({})",
            fitness.a_better,
            fitness.b_better,
            fitness.ties,
            significant(fitness.p_value, 3),
            fitness_verdict(&fitness, args.alpha)
        ),
    ];
    for l in lines {
        writeln!(out, "{l}").map_err(io)?;
    }
    Ok(())
}
