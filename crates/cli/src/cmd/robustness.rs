//! `tautline robustness`: Monte Carlo of one controller on the nonlinear loop over the scenario's
//! `uncertainty` section ([`tautline_tune::robust`]): the failure probability with its 95 % Wilson
//! interval, quantiles of the outcomes, the worst sample with a command that replays it.

use std::io::{IsTerminal as _, Write as _};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, anyhow};
use tautline_control::LaneWidth;
use tautline_model::fixtures;
use tautline_model::format::{shell_word, significant};
use tautline_tune::jobs::{MonteCarloJob, MonteCarloParams};
use tautline_tune::robust::{MaybeInfinite, Quantiles, SampleResult, SamplesCsv, Tally};
use tautline_tune::robust_figures::monte_carlo_figures;

use super::{CmdError, CmdResult, ControllerArgs, bad, failed, output};

/// Options of `tautline robustness`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario name in fixtures/scenarios (e.g. unknown-delay) or a path to a JSON file; its
    /// `uncertainty` section is what is sampled.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: String,
    #[command(flatten)]
    pub gains: ControllerArgs,
    /// Samples (at most 1,000,000; they run in blocks, so memory holds about 100 bytes a
    /// sample besides what `--out` writes; on a terminal, long runs show their progress on
    /// stderr).
    #[arg(long, value_name = "N", default_value_t = 10_000)]
    pub samples: u64,
    /// Seed of the draws (default: the scenario's `tuning.seed`).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Worker threads (default: every core; the result does not depend on it).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// SIMD width of the simulations: auto, scalar, avx2 or avx512 (the results do not depend
    /// on it; a width this CPU lacks is refused).
    #[arg(long, value_name = "auto|scalar|avx2|avx512", default_value = "auto",
          value_parser = |t: &str| LaneWidth::parse_available(t).map_err(|e| e.to_string()))]
    pub lanes: LaneWidth,
    /// Print one JSON object to stdout instead of a text summary.
    #[arg(long)]
    pub json: bool,
    /// Write samples.csv (one row per sample: drawn values and outcomes) and the figures
    /// fitness_cdf.svg, peak_tension_hist.svg and fitness_vs_delay.svg (each with its CSV).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// `p50 / p90 / p99 / max` of a quantile set, `-` when there is none, `never` for an infinite one.
fn quantile_text(q: &Option<Quantiles>, digits: usize) -> String {
    let v = |x: MaybeInfinite| {
        if x.0.is_finite() {
            significant(x.0, digits)
        } else {
            "never".to_owned()
        }
    };
    match q {
        None => "-".to_owned(),
        Some(q) => format!("{} / {} / {} / {}", v(q.p50), v(q.p90), v(q.p99), v(q.max)),
    }
}

/// Runs the Monte Carlo. All inputs are read and validated before anything runs or is written.
pub fn run(args: Args) -> CmdResult {
    let (kind, spec) = args.gains.parse()?;
    let scenario = fixtures::load_scenario(&args.scenario).map_err(bad)?;
    let job = MonteCarloParams {
        scenario,
        spec,
        samples: args.samples,
        seed: args.seed,
        lanes: args.lanes,
    }
    .check()
    .map_err(|e| bad(anyhow!("--{} {e}", e.setting)))?;
    if let Some(dir) = &args.out {
        output::check_out_dir(dir)?;
    }
    let (sc, spec, seed) = (&job.params().scenario, &job.params().spec, job.seed());
    let pool = super::worker_pool(args.threads)?;
    pool.install(|| job.check_memory())?;
    let staging = match &args.out {
        Some(dir) => Some(output::Staging::new(dir)?),
        None => None,
    };
    let csv_path = staging.as_ref().map(|s| s.path().join("samples.csv"));
    let tally = pool.install(|| stream(&job, csv_path.as_deref()))?;
    let replay = |k: u64| {
        format!(
            "tautline simulate --scenario {} --controller {} --params {} --sample {k} --seed {seed}",
            shell_word(&args.scenario),
            kind.name(),
            shell_word(&args.gains.params)
        )
    };
    let report = job.report(&tally, replay);

    let mut written = Vec::new();
    if let (Some(staging), Some(path)) = (staging, csv_path) {
        let mut files = vec![path];
        let title = format!("{} on {}", spec.short_label(), sc.name);
        files
            .extend(monte_carlo_figures(staging.path(), &title, tally.outcomes()).map_err(failed)?);
        written = staging.commit(&files)?;
    }

    let mut out = std::io::stdout().lock();
    let io = |e: std::io::Error| CmdError::Failed(anyhow!(e).context("writing to stdout"));
    if args.json {
        let text = serde_json::to_string_pretty(&report)
            .context("serialising the report")
            .map_err(failed)?;
        writeln!(out, "{text}").map_err(io)?;
        return Ok(());
    }
    let [lo, hi] = report.failure_ci95;
    let lines = [
        format!(
            "{} on {}: {} samples of seed {}",
            spec.short_label(),
            sc.name,
            report.samples,
            seed
        ),
        format!(
            "  failure probability {} (95 % Wilson interval {} - {})",
            significant(report.failure_probability, 4),
            significant(lo, 4),
            significant(hi, 4)
        ),
        "  quantiles p50 / p90 / p99 / max:".to_owned(),
        match &report.oracle {
            Some(o) => format!(
                "  oracle: {} feasible, {} infeasible, {} undecided; failure probability on the feasible {} \
                 (95 % Wilson interval {} - {}), {} caused by the controller",
                o.feasible,
                o.infeasible,
                o.undecided,
                significant(o.p_fail_feasible, 4),
                significant(o.p_fail_feasible_ci95[0], 4),
                significant(o.p_fail_feasible_ci95[1], 4),
                o.controller_caused
            ),
            None => "  oracle: not computed (an unlimited cable admits any input)".to_owned(),
        },
        format!(
            "  settled to 0.1 m: {} of the samples",
            significant(report.settled_share, 4)
        ),
    ];
    let quantiles = [
        ("fitness         ", &report.fitness_quantiles),
        ("peak tension N  ", &report.peak_tension_n_quantiles),
        ("settling 0.1 m s", &report.settle_time_s_quantiles),
        ("failure time s  ", &report.failure_time_s_quantiles),
    ]
    .map(|(name, q)| format!("    {name} {}", quantile_text(q, 4)));
    for l in lines.iter().chain(&quantiles) {
        writeln!(out, "{l}").map_err(io)?;
    }
    if let Some(w) = &report.worst_sample {
        writeln!(
            out,
            "  worst sample {} (fitness {}); replay: {}",
            w.index,
            significant(w.fitness, 6),
            w.command
        )
        .map_err(io)?;
    }
    for p in &written {
        writeln!(out, "wrote {}", p.display()).map_err(io)?;
    }
    Ok(())
}

/// Runs the job's samples in blocks: each block's records go to `csv` (when given) and into the
/// tally, then are dropped; on a terminal, stderr shows the progress.
fn stream(job: &MonteCarloJob, csv: Option<&Path>) -> Result<Tally, CmdError> {
    let mut file = match csv {
        Some(p) => Some((
            std::io::BufWriter::new(
                std::fs::File::create(p)
                    .with_context(|| format!("creating {}", p.display()))
                    .map_err(failed)?,
            ),
            p,
        )),
        None => None,
    };
    let mut rows = SamplesCsv::default();
    let mut text = String::new();
    let mut progress = Progress::new(job.params().samples);
    let tally = job
        .run(|results: &[SampleResult]| -> Result<(), CmdError> {
            if let Some((w, path)) = &mut file {
                text.clear();
                rows.push(results, &mut text);
                w.write_all(text.as_bytes())
                    .with_context(|| format!("writing {}", path.display()))
                    .map_err(failed)?;
            }
            progress.advance(results.len() as u64);
            Ok(())
        })
        .map_err(|e| match e {
            CmdError::Failed(e) => CmdError::Failed(e.context("Monte Carlo")),
            e => e,
        })?;
    progress.finish();
    if let Some((mut w, path)) = file {
        w.flush()
            .with_context(|| format!("writing {}", path.display()))
            .map_err(failed)?;
    }
    Ok(tally)
}

/// The progress line of a long run on a terminal: samples done, elapsed and remaining time,
/// rewritten in place on stderr; nothing when stderr is not a terminal.
struct Progress {
    total: u64,
    done: u64,
    start: Instant,
    shown: bool,
}

impl Progress {
    fn new(total: u64) -> Self {
        Self {
            total,
            done: 0,
            start: Instant::now(),
            shown: false,
        }
    }

    fn advance(&mut self, samples: u64) {
        self.done += samples;
        let elapsed = self.start.elapsed().as_secs_f64();
        // Only runs that last: a line for a run under a second is noise.
        if self.done >= self.total || elapsed < 1.0 || !std::io::stderr().is_terminal() {
            return;
        }
        let left = elapsed * (self.total - self.done) as f64 / self.done as f64;
        eprint!(
            "\r  {} / {} samples ({:.0} %), {:.0} s, about {:.0} s left   ",
            self.done,
            self.total,
            100.0 * self.done as f64 / self.total as f64,
            elapsed,
            left
        );
        self.shown = true;
    }

    fn finish(&self) {
        if self.shown {
            eprintln!();
        }
    }
}
