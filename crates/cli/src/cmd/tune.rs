//! `tautline tune`: one tuning run on a user's scenario (the pipeline of `cargo xtask reproduce`
//! for one controller): the optimiser over the scenario's search box, the paper's fitness with the
//! scenario's penalty weight and stability constraint, then the winner's linear stability.
//!
//! Objectives: `nominal` (the scenario as written), or `mean`, `worst`, `cvar:A` of the fitness
//! over realisations `0..M` of the scenario's uncertainty (seed `--seed`), with the scenario's
//! stability margin on a grid of its uncertainty box (`tune::robust_tuning`). A robust winner is
//! then certified over the whole box and evaluated by a Monte Carlo run of `--mc-samples` samples
//! of the same seed (the samples of `tautline robustness --seed S`).

use std::io::{IsTerminal as _, Write as _};
use std::path::PathBuf;

use anyhow::{Context as _, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use tautline_control::{ControllerKind, ControllerSpec};
use tautline_model::fixtures;
use tautline_model::format::{shell_word, significant};
use tautline_model::scenario::Scenario;
use tautline_stability::StabilityReport;
use tautline_stability::certificate::{CertificateOptions, certify};
use tautline_tune::figures::convergence_figure;
use tautline_tune::jobs::{TuningParams, TuningRecord};
use tautline_tune::objective::linear_loop;
use tautline_tune::robust::{MAX_SAMPLES, monte_carlo, summarise};
use tautline_tune::robust_tuning::{Aggregate, Draws, ObjectiveKind, uncertainty_box};
use tautline_tune::{Optimizer, TuneError, TuningResult};

use super::{CmdError, CmdResult, bad, failed, output};

/// Options of `tautline tune`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario name in fixtures/scenarios (e.g. table2, cable-20m) or a path to a JSON file.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: String,
    /// Controller: rtdc or rc.
    #[arg(long, value_name = "rtdc|rc")]
    pub controller: String,
    /// Optimiser: hho (as published), hho-code (as the authors' code runs), de, pso, random.
    #[arg(long, value_name = "NAME", default_value = "hho")]
    pub optimizer: String,
    /// Population (default: the scenario's `tuning.population`).
    #[arg(long, value_name = "N")]
    pub population: Option<usize>,
    /// Iterations (default: the scenario's `tuning.iterations`).
    #[arg(long, value_name = "T")]
    pub iterations: Option<usize>,
    /// Objective: nominal (the scenario as written), or over the scenario's uncertainty: mean,
    /// worst, cvar:A (the mean of the worst ceil(A M) samples, 0 < A <= 1), or failures (the
    /// samples failed first, then the fitness of the completed ones; a failure costs the same
    /// however late it comes).
    #[arg(
        long,
        value_name = "nominal|mean|worst|cvar:A|failures",
        default_value = "nominal"
    )]
    pub objective: String,
    /// Which realisations a robust objective is tuned on: all (samples 0..M) or feasible (the
    /// first M the oracle proves survivable by some admissible input; the others skipped).
    #[arg(long, value_name = "all|feasible", default_value = "all")]
    pub draws: String,
    /// Samples M of a robust objective (default: the scenario's `uncertainty.samples`).
    #[arg(long, value_name = "M")]
    pub samples: Option<usize>,
    /// Monte Carlo samples of a robust winner's robustness summary (default 1000; only with a
    /// robust objective).
    #[arg(long, value_name = "N")]
    pub mc_samples: Option<u64>,
    /// Seed (default: the scenario's `tuning.seed`).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Worker threads (default: every core; the result does not depend on it).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Print one JSON object to stdout instead of a text summary (and no progress bar).
    #[arg(long)]
    pub json: bool,
    /// Write tuning.json, convergence.svg and convergence.csv into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// `--optimizer`, in any case, blanks around ignored.
fn parse_optimizer(text: &str) -> Result<Optimizer, CmdError> {
    Optimizer::parse(text).ok_or_else(|| {
        bad(anyhow!(
            "--optimizer {text:?}: one of hho, hho-code, de, pso, random"
        ))
    })
}

/// `--draws`: `all` or `feasible` (only a robust objective takes `feasible`: the job checks).
fn parse_draws(text: &str) -> Result<Draws, CmdError> {
    Draws::parse(text).map_err(|e| bad(anyhow!("--draws {text:?}: {e}")))
}

/// `--objective` and `--samples` against the scenario: the aggregate and `M` of a robust
/// objective, `None` for `nominal`.
fn check_objective(
    text: &str,
    samples: Option<usize>,
    sc: &Scenario,
) -> Result<Option<(Aggregate, usize)>, CmdError> {
    let kind = ObjectiveKind::parse(&text.to_ascii_lowercase()).map_err(|_| {
        bad(anyhow!(
            "--objective {text:?}: one of nominal, mean, worst, cvar:A with 0 < A <= 1, failures"
        ))
    })?;
    let agg = match kind {
        ObjectiveKind::Nominal => {
            if let Some(m) = samples {
                return Err(bad(anyhow!(
                    "--samples {m}: only a robust objective draws samples (the objective is nominal)"
                )));
            }
            return Ok(None);
        }
        ObjectiveKind::Robust(a) => a,
    };
    let Some(unc) = sc.uncertainty() else {
        return Err(bad(anyhow!(
            "--objective {text}: scenario {} has no uncertainty section to draw samples from",
            sc.name
        )));
    };
    let m = match (samples, unc.samples()) {
        (Some(m), _) => m,
        (None, Some(m)) => usize::try_from(m).unwrap_or(usize::MAX),
        (None, None) => {
            return Err(bad(anyhow!(
                "--objective {text}: scenario {} gives no uncertainty.samples; pass --samples M",
                sc.name
            )));
        }
    };
    Ok(Some((agg, m)))
}

/// Runs the tuning. All inputs are read and validated before anything runs or is written.
pub fn run(args: Args) -> CmdResult {
    let kind = ControllerKind::parse(&args.controller).map_err(bad)?;
    let optimizer = parse_optimizer(&args.optimizer)?;
    let sc = fixtures::load_scenario(&args.scenario).map_err(bad)?;
    let robust = check_objective(&args.objective, args.samples, &sc)?;
    let draws = parse_draws(&args.draws)?;
    let mc_samples = match (robust, args.mc_samples) {
        (None, Some(n)) => {
            return Err(bad(anyhow!(
                "--mc-samples {n}: only a robust objective's winner gets a Monte Carlo summary (the objective is nominal)"
            )));
        }
        (_, Some(n)) if n == 0 || n > MAX_SAMPLES => {
            return Err(bad(anyhow!(
                "--mc-samples {n}: between 1 and {MAX_SAMPLES}"
            )));
        }
        (_, n) => n.unwrap_or(1000),
    };
    if robust.is_some() && sc.tuning.guub_penalty_weight != 0.0 {
        return Err(bad(anyhow!(
            "--objective {}: scenario {} sets tuning.guub_penalty_weight = {}; a robust \
             objective takes no GUUB penalty (a nominal notion), so the weight must be 0",
            args.objective,
            sc.name,
            sc.tuning.guub_penalty_weight
        )));
    }
    let job = TuningParams {
        controller: kind,
        optimizer,
        population: args.population.unwrap_or(sc.tuning.population),
        iterations: args.iterations.unwrap_or(sc.tuning.iterations),
        seed: args.seed.unwrap_or(sc.tuning.seed),
        robust,
        draws,
    }
    .check()
    .map_err(|e| bad(anyhow!("--{} {e}", e.setting)))?;
    let TuningParams {
        population,
        iterations,
        seed,
        ..
    } = *job.params();
    if let Some(dir) = &args.out {
        output::check_out_dir(dir)?;
    }
    let ev = job.evaluator(&sc).map_err(bad)?;
    let pool = super::worker_pool(args.threads)?;
    let bar = if args.json || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(iterations as u64 + 1);
        b.set_style(
            ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} iterations")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b.set_message(format!(
            "{} {} on {}",
            optimizer.name(),
            kind.name(),
            sc.name
        ));
        b
    };
    let record = pool.install(|| {
        job.run_on(&sc, &ev, &mut |st: &tautline_hho::IterState<'_>| {
            bar.set_position(st.iter as u64 + 1);
        })
    });
    bar.finish_and_clear();
    // Settings the optimiser refuses are the user's input, named with the flags that set them.
    let TuningRecord {
        result: r,
        spec,
        fitness,
        stability,
    } = record.map_err(|e| match e {
        TuneError::Optimizer(_) | TuneError::BadSetting { .. } => bad(anyhow!(e).context(format!(
            "--optimizer {} --population {population} --iterations {iterations}",
            optimizer.name()
        ))),
        e @ TuneError::MemoryBudget { .. } => bad(anyhow!(e)),
        other => failed(anyhow!(other).context("tuning")),
    })?;
    let (stable, abscissa) = match &stability {
        Ok(rep) => (Some(rep.stable), Some(rep.spectral_abscissa)),
        Err(_) => (None, None),
    };
    let history: Vec<f64> = r.history.iter().map(|row| row.best_cost).collect();
    // A robust winner: its certificate over the uncertainty box and its Monte Carlo summary.
    let robustness = match robust {
        None => None,
        Some((_, m)) => Some(
            pool.install(|| robustness_of(&args, &sc, kind, &spec, &r, (m, mc_samples), seed))
                .map_err(failed)?,
        ),
    };
    let objective = match robust {
        None => "nominal".to_owned(),
        Some((agg, _)) => agg.name(),
    };
    let mut value = json!({
        "scenario": sc.name,
        "controller": kind.name(),
        "optimizer": optimizer.name(),
        "objective": objective,
        "population": population,
        "iterations": iterations,
        "seed": seed,
        "best_params": r.best_params,
        "best_fitness": fitness,
        "best_cost": r.best_cost,
        "history": history,
        "evaluations": r.evaluations,
        "stable": stable,
        "spectral_abscissa": abscissa,
        "wall_s": r.wall_s,
    });
    if let Some((rob, _)) = &robustness {
        value["robustness"] = rob.clone();
    }

    let written = match &args.out {
        Some(dir) => write_files(dir, &value, &r, optimizer, kind, &sc)?,
        None => Vec::new(),
    };
    let text = TextSummary {
        kind,
        sc: &sc,
        optimizer,
        population,
        iterations,
        seed,
        r: &r,
        fitness,
    };
    print(
        &args,
        &value,
        &text,
        &stability,
        robustness.as_ref(),
        &written,
    )
}

/// Writes `tuning.json` and the convergence figure into `dir` as one commit; the paths written.
fn write_files(
    dir: &std::path::Path,
    value: &serde_json::Value,
    r: &TuningResult,
    optimizer: Optimizer,
    kind: ControllerKind,
    sc: &Scenario,
) -> Result<Vec<PathBuf>, CmdError> {
    let staging = output::Staging::new(dir)?;
    let path = staging.path().join("tuning.json");
    let text = serde_json::to_string_pretty(value).map_err(failed)?;
    std::fs::write(&path, text)
        .with_context(|| format!("writing {}", path.display()))
        .map_err(failed)?;
    let mut files = vec![path];
    let label = format!("{} {}", optimizer.name(), kind.name());
    files.extend(
        convergence_figure(
            staging.path(),
            staging.path(),
            "convergence",
            &format!("{} on {}: best cost per iteration", label, sc.name),
            &[(label.as_str(), r)],
            None,
        )
        .map_err(failed)?,
    );
    staging.commit(&files)
}

/// What the text output says of the run.
struct TextSummary<'a> {
    kind: ControllerKind,
    sc: &'a Scenario,
    optimizer: Optimizer,
    population: usize,
    iterations: usize,
    seed: u64,
    r: &'a TuningResult,
    fitness: f64,
}

/// Prints the JSON value (`--json`) or the text summary, then the files written.
fn print(
    args: &Args,
    value: &serde_json::Value,
    t: &TextSummary<'_>,
    stability: &Result<StabilityReport, TuneError>,
    robustness: Option<&(serde_json::Value, String)>,
    written: &[PathBuf],
) -> CmdResult {
    let TextSummary {
        kind,
        sc,
        optimizer,
        population,
        iterations,
        seed,
        r,
        fitness,
    } = *t;
    let (stable, abscissa) = match stability {
        Ok(rep) => (Some(rep.stable), Some(rep.spectral_abscissa)),
        Err(_) => (None, None),
    };
    let mut out = std::io::stdout().lock();
    let write = |e: std::io::Error| CmdError::Failed(anyhow!(e).context("writing to stdout"));
    if args.json {
        writeln!(out, "{value:#}").map_err(write)?;
        return Ok(());
    }
    writeln!(
        out,
        "{} tuned on {} by {} ({} x {}, seed {}): {} evaluations in {:.1} s",
        kind.name(),
        sc.name,
        optimizer.name(),
        population,
        iterations,
        seed,
        r.evaluations,
        r.wall_s
    )
    .map_err(write)?;
    let gains: Vec<String> = r
        .best_params
        .iter()
        .map(|(k, v)| format!("{k} = {}", significant(*v, 6)))
        .collect();
    writeln!(out, "best: {}", gains.join(", ")).map_err(write)?;
    writeln!(
        out,
        "fitness {} (cost {})",
        significant(fitness, 6),
        significant(r.best_cost, 6)
    )
    .map_err(write)?;
    match (stability, stable, abscissa) {
        (Ok(_), Some(s), Some(a)) => writeln!(
            out,
            "nominal linear loop: {} (spectral abscissa {} 1/s)",
            if s { "stable" } else { "unstable" },
            significant(a, 4)
        ),
        (Err(e), ..) => writeln!(out, "nominal linear loop: not decided ({e})"),
        _ => Ok(()),
    }
    .map_err(write)?;
    if let Some((_, text)) = robustness {
        write!(out, "{text}").map_err(write)?;
    }
    for p in written {
        writeln!(out, "wrote {}", p.display()).map_err(write)?;
    }
    Ok(())
}

/// The robustness of a robust winner: the `robustness` JSON value (the Monte Carlo summary's keys
/// plus `objective_samples` and `certificate`) and its text lines.
fn robustness_of(
    args: &Args,
    sc: &Scenario,
    kind: ControllerKind,
    spec: &ControllerSpec,
    r: &TuningResult,
    (m, mc_samples): (usize, u64),
    seed: u64,
) -> anyhow::Result<(serde_json::Value, String)> {
    let results = monte_carlo(sc, spec, mc_samples, seed).context("Monte Carlo")?;
    let params: Vec<String> = r.best_position.iter().map(|v| v.to_string()).collect();
    let params = params.join(",");
    let replay = |k: u64| {
        format!(
            "tautline simulate --scenario {} --controller {} --params {} --sample {k} --seed {seed}",
            shell_word(&args.scenario),
            kind.name(),
            shell_word(&params)
        )
    };
    let report = summarise(&results, seed, replay);
    let margin = sc.tuning.stability_constraint.min_decay_rate_1_s;
    let region = uncertainty_box(sc, margin);
    let lp = linear_loop(sc, spec)?;
    let cert = certify(&lp, &region, &CertificateOptions::default())?;
    let mut v = serde_json::to_value(&report)?;
    v["objective_samples"] = json!(m);
    v["certificate"] = serde_json::to_value(&cert.certificate)?;
    let mut text = format!(
        "robustness over {} samples of seed {seed}: failure probability {} (95 % interval {} to {})\n",
        report.samples,
        significant(report.failure_probability, 4),
        significant(report.failure_ci95[0], 4),
        significant(report.failure_ci95[1], 4),
    );
    text.push_str(&format!(
        "certificate over tau in [{}, {}] s, g in [{}, {}], margin {} 1/s: {}\n",
        region.tau_s[0],
        region.tau_s[1],
        significant(region.g[0], 4),
        significant(region.g[1], 4),
        margin,
        if cert.certificate.certified {
            "certified".to_owned()
        } else {
            match (cert.certificate.worst_abscissa, cert.certificate.at_tau_s) {
                (Some(a), Some(t)) if a > -margin => format!(
                    "not certified (abscissa {} 1/s at tau = {} s)",
                    significant(a, 4),
                    significant(t, 4)
                ),
                _ => "not certified (undecided)".to_owned(),
            }
        }
    ));
    Ok((v, text))
}
