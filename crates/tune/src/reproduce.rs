//! The paper reproduction pipeline behind `cargo xtask reproduce`: Section 2's statics, the four
//! tuning runs (scenarios `table2` and `cable-20m`, controllers RTDC and RC) with HHO at the
//! scenario's population and iterations, the analysis of each winner (metrics, fitness from rest,
//! rightmost roots, GUUB margins), the same tunings with DE and PSO at the same evaluation budget,
//! the GUUB feasibility analysis, every figure with its data, `summary.json` and `report.md`.
//!
//! Everything is written into one output folder; the caller (xtask) makes it atomic.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use tautline_control::{ControllerKind, EvalOptions, Evaluator, LaneWidth, Metrics};
use tautline_hho::{IterState, Parallelism};
use tautline_model::fixtures;
use tautline_model::paper::PaperValues;
use tautline_model::scenario::{Scenario, ScenarioParams};
use tautline_model::statics::{self, StaticModel, StaticsReport};
use tautline_stability::{
    C64, FeasibilityReport, GainBox, GuubReport, RootOptions, analyse, guub, plot_roots,
};

use crate::objective::{
    CostParts, StabilityConstraint, TuningObjective, guub_settings, linear_loop,
};
use crate::run::{Optimizer, TuningConfig, TuningResult, tune};
use crate::{TuneError, figures};

/// The scenarios of the reproduction, in order.
pub const SCENARIOS: [&str; 2] = ["table2", "cable-20m"];

/// Settings of a reproduction.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReproduceConfig {
    /// Smoke-test scale (population 16, 6 iterations) instead of the scenario's (paper: 1000 x 100).
    pub quick: bool,
    /// Overrides every scenario's seed.
    pub seed: Option<u64>,
    /// Rayon threads in use (recorded; the caller builds the pool).
    pub threads: usize,
    /// The comparison optimisers, run at the HHO run's evaluation budget.
    pub compare: Vec<Optimizer>,
    /// Collocation nodes of the tuner's stability constraint.
    pub constraint_nodes: usize,
    /// The SIMD width of every tuning's bulk evaluation (results do not depend on it).
    pub lanes: LaneWidth,
}

impl ReproduceConfig {
    /// Defaults: the paper's scale, scenario seeds; as controls HHO with the authors' code's Levy
    /// scale (1.0; the main run uses the scale as printed, 0.01), DE and PSO.
    pub fn new(quick: bool, threads: usize) -> Self {
        Self {
            quick,
            seed: None,
            threads,
            compare: vec![Optimizer::HhoCode, Optimizer::De, Optimizer::Pso],
            constraint_nodes: 8,
            lanes: LaneWidth::Auto,
        }
    }
}

/// Progress events for a progress bar.
#[derive(Debug, Clone)]
pub enum Event<'a> {
    /// A tuning run starts: its label and iteration count.
    RunStarted(&'a str, usize),
    /// An iteration of the current run ended: iteration, best cost.
    Iteration(usize, f64),
    /// The current run ended.
    RunFinished(&'a str, f64),
    /// A stage of the pipeline (statics, figures, ...).
    Stage(&'a str),
}

/// The analysis of one tuned controller.
#[derive(Debug, Clone, Serialize)]
pub struct TunedEntry {
    /// Best cost after iterations 1, 50, 100 (Table 2).
    pub fitness_at_iteration: BTreeMap<String, f64>,
    /// The winner's parameters by name.
    pub best_params: BTreeMap<String, f64>,
    /// The winner's cost as the optimiser saw it.
    pub best_cost: f64,
    /// Its parts (fitness, GUUB penalty, constraint).
    pub cost_parts: CostParts,
    /// Evaluations spent.
    pub evaluations: u64,
    /// Wall time (s).
    pub wall_s: f64,
    /// Evaluations per second.
    pub evals_per_s: f64,
    /// Population and iterations.
    pub population: usize,
    /// Iterations.
    pub iterations: usize,
    /// Seed.
    pub seed: u64,
    /// Whether the stability constraint was on.
    pub stability_constraint: bool,
    /// Nominal linearised loop exponentially stable.
    pub stable: bool,
    /// Its spectral abscissa (1/s).
    pub spectral_abscissa: f64,
    /// Rightmost roots `[re, im]`.
    pub rightmost_roots: Vec<[f64; 2]>,
    /// Delay margin (s) with tau_max held: the smallest tau at which a root crosses the axis.
    pub delay_margin_s: Option<f64>,
    /// The scenario's true delay tau (s), for comparison with the margin.
    pub tau_s: f64,
    /// The largest tau `<= tau_s` with a root on the imaginary axis (s), if any.
    pub crossing_below_s: Option<f64>,
    /// The smallest tau `> tau_s` with a root on the imaginary axis (s), if any: a stable loop
    /// stays stable up to it.
    pub crossing_above_s: Option<f64>,
    /// The GUUB conditions at the winner (RTDC only).
    pub guub: Option<GuubReport>,
    /// Metrics of the winner from the scenario's x(0) (keys of `tautline simulate --json`).
    pub metrics: Metrics,
    /// The fitness of the winner from x(0) = 0.
    pub fitness_from_rest: f64,
    /// Metrics from x(0) = 0.
    pub metrics_from_rest: Metrics,
}

/// One comparison run.
#[derive(Debug, Clone, Serialize)]
pub struct CompareEntry {
    /// Optimiser name.
    pub optimizer: &'static str,
    /// Best cost.
    pub best_cost: f64,
    /// Best parameters.
    pub best_params: BTreeMap<String, f64>,
    /// Evaluations.
    pub evaluations: u64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// Timing of the whole reproduction.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    /// Wall time of everything (s).
    pub total_wall_s: f64,
    /// Rayon threads.
    pub threads: usize,
    /// The SIMD width the tunings ran at (`auto` resolved: `scalar`, `avx2` or `avx512`).
    pub lanes: &'static str,
    /// Per run: label, wall time, evaluations per second.
    pub runs: Vec<RunTiming>,
}

/// The paper, as `summary.json`'s `paper` names it (how `cargo xtask reproduce` knows an earlier
/// output).
pub const PAPER: &str = "Liang, Bai, Meng, HHO-Based Cable Tension Control of Tethered UAV with Unknown Input Time Delay, Drones 2025, 9(9), 617";

/// Timing of one tuning run.
#[derive(Debug, Clone, Serialize)]
pub struct RunTiming {
    /// `scenario.controller.optimizer`.
    pub label: String,
    /// Wall time (s).
    pub wall_s: f64,
    /// Evaluations.
    pub evaluations: u64,
    /// Evaluations per second.
    pub evals_per_s: f64,
}

/// Everything `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// The paper.
    pub paper: &'static str,
    /// Settings.
    pub config: ReproduceConfig,
    /// Section 2 (keys of `tautline statics --json`).
    pub statics: StaticsReport,
    /// `"<scenario>.<controller>"` -> the tuned controller.
    pub tuning: BTreeMap<String, TunedEntry>,
    /// `"<scenario>.<controller>"` -> HHO and the comparison optimisers at the same budget.
    pub optimizers: BTreeMap<String, Vec<CompareEntry>>,
    /// `"<scenario>"` -> the GUUB feasibility analysis over the RTDC search box.
    pub guub_feasibility: BTreeMap<String, FeasibilityReport>,
    /// Timing.
    pub timing: Timing,
}

fn werr(path: &Path, e: impl std::fmt::Display) -> TuneError {
    TuneError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn scale(sc: &Scenario, cfg: &ReproduceConfig) -> (usize, usize, u64) {
    let seed = cfg.seed.unwrap_or(sc.tuning.seed);
    if cfg.quick {
        (16, 6, seed)
    } else {
        (sc.tuning.population, sc.tuning.iterations, seed)
    }
}

/// Runs the whole reproduction into `out` (created; expected empty). `on_event` drives a progress
/// display. Returns the summary (also written as `summary.json`, with `report.md`).
pub fn reproduce(
    out: &Path,
    cfg: &ReproduceConfig,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<Summary, TuneError> {
    let t_all = Instant::now();
    // Checked before any work: an unavailable width is an error naming it.
    let lanes = cfg.lanes.resolved()?;
    let figs = out.join("figures");
    let data = out.join("data");
    let inputs = out.join("inputs");
    for d in [&figs, &data, &inputs] {
        std::fs::create_dir_all(d).map_err(|e| werr(d, e))?;
    }
    let paper = fixtures::load_paper_values()?;

    // Section 2.
    on_event(Event::Stage("statics"));
    let table1 = fixtures::load_default_table1()?;
    let setup = fixtures::load_statics_setup(&fixtures::default_statics_setup_path())?;
    let statics_report = statics::analyse(&table1, &setup, paper.untethered_max_drag.value)
        .map_err(|e| werr(Path::new("statics"), e))?;
    let model = StaticModel::from_table1(&table1);
    let written =
        tautline_model::figures::write_all(&figs, &model, &setup, &statics_report, &paper)
            .map_err(|e| werr(&figs, e))?;
    move_csvs(&written, &data)?;

    let mut tuning = BTreeMap::new();
    let mut optimizers = BTreeMap::new();
    let mut feasibility = BTreeMap::new();
    let mut timings = Vec::new();
    // The scenario files as used (seed included), for the report.
    let mut used_scenarios = Vec::new();
    for name in SCENARIOS {
        let sc = fixtures::load_scenario(name)?;
        // The exact scenario used, with the seed actually used written into it.
        let (population, iterations, seed) = scale(&sc, cfg);
        let mut used = sc.params().clone();
        used.tuning.seed = seed;
        let dst = inputs.join(format!("{name}.json"));
        let text = serde_json::to_string_pretty(&used).map_err(|e| werr(&dst, e))?;
        std::fs::write(&dst, text).map_err(|e| werr(&dst, e))?;
        used_scenarios.push(used);
        let ev = Evaluator::new(&sc, EvalOptions::default())?;
        let ev_rest = Evaluator::new(
            &sc,
            EvalOptions {
                x0_m: Some(0.0),
                ..EvalOptions::default()
            },
        )?;
        let constraint = StabilityConstraint::of_scenario(&sc, cfg.constraint_nodes);
        let guub_s = guub_settings(&sc)?;
        on_event(Event::Stage("guub feasibility"));
        let b = &sc.search.rtdc;
        let gain_box = GainBox {
            alpha: (b.alpha[0], b.alpha[1]),
            beta: (b.beta[0], b.beta[1]),
            gamma: (b.gamma[0], b.gamma[1]),
            k: (b.k[0], b.k[1]),
        };
        feasibility.insert(name.to_string(), guub::feasibility(&gain_box, &guub_s)?);

        let mut trajectories = Vec::new();
        let mut runs_for_fig = Vec::new();
        for kind in ControllerKind::ALL {
            let key = format!("{name}.{}", kind.name());
            let base = TuningConfig {
                controller: kind,
                optimizer: Optimizer::Hho,
                population,
                iterations,
                seed,
                max_evals: None,
                guub_weight: sc.tuning.guub_penalty_weight,
                stability: constraint,
                parallelism: Parallelism::Rayon,
                lanes: cfg.lanes,
            };
            let label = format!("{key}.hho");
            let hho = run_one(&ev, &base, &label, on_event)?;
            timings.push(timing_of(&label, &hho));
            let mut compare = vec![CompareEntry {
                optimizer: Optimizer::Hho.name(),
                best_cost: hho.best_cost,
                best_params: hho.best_params.clone(),
                evaluations: hho.evaluations,
                wall_s: hho.wall_s,
            }];
            for &opt in &cfg.compare {
                let c = TuningConfig {
                    optimizer: opt,
                    // Enough iterations that the budget, not the count, ends the run.
                    iterations: (hho.evaluations as usize / population.max(1)) + 1,
                    max_evals: Some(hho.evaluations),
                    ..base.clone()
                };
                let label = format!("{key}.{}", opt.name());
                let r = run_one(&ev, &c, &label, on_event)?;
                timings.push(timing_of(&label, &r));
                compare.push(CompareEntry {
                    optimizer: opt.name(),
                    best_cost: r.best_cost,
                    best_params: r.best_params.clone(),
                    evaluations: r.evaluations,
                    wall_s: r.wall_s,
                });
            }
            optimizers.insert(key.clone(), compare);

            // The winner.
            on_event(Event::Stage("analysing the winner"));
            let spec = kind.spec(&hho.best_position)?;
            let mut ws = ev.workspace();
            let obj = TuningObjective::new(&ev, kind, base.guub_weight, constraint)?;
            let cost_parts = obj.parts(&mut ws, &hho.best_position);
            let traj = ev.trajectory(&mut ws, &spec);
            let metrics = traj.metrics;
            let mut ws_rest = ev_rest.workspace();
            let metrics_from_rest = ev_rest.metrics(&mut ws_rest, &spec);
            let lp = linear_loop(&sc, kind, &hho.best_position)?;
            let rep = analyse(&lp, &RootOptions::default(), Some(&guub_s))?;
            let roots: Vec<C64> = rep
                .rightmost_roots
                .iter()
                .map(|r| C64 { re: r[0], im: r[1] })
                .collect();
            let root_svg = figs.join(format!("roots-{name}-{}.svg", kind.name()));
            plot_roots(
                &root_svg,
                &roots,
                &format!("{key}: rightmost roots of the tuned loop"),
            )?;
            let root_csv = data.join(format!("roots-{name}-{}.csv", kind.name()));
            let mut text = String::from("re,im\n");
            for r in &rep.rightmost_roots {
                text.push_str(&format!("{:e},{:e}\n", r[0], r[1]));
            }
            std::fs::write(&root_csv, text).map_err(|e| werr(&root_csv, e))?;
            tuning.insert(
                key,
                TunedEntry {
                    fitness_at_iteration: hho.fitness_at_iteration.clone(),
                    best_params: hho.best_params.clone(),
                    best_cost: hho.best_cost,
                    cost_parts,
                    evaluations: hho.evaluations,
                    wall_s: hho.wall_s,
                    evals_per_s: hho.evals_per_s,
                    population,
                    iterations,
                    seed,
                    stability_constraint: constraint.is_some(),
                    stable: rep.stable,
                    spectral_abscissa: rep.spectral_abscissa,
                    rightmost_roots: rep.rightmost_roots.clone(),
                    delay_margin_s: rep.delay_margin_s,
                    tau_s: sc.plant.delay_s,
                    crossing_below_s: rep.crossing_below_s,
                    crossing_above_s: rep.crossing_above_s,
                    guub: rep.guub,
                    metrics,
                    fitness_from_rest: metrics_from_rest.fitness,
                    metrics_from_rest,
                },
            );
            trajectories.push(traj);
            runs_for_fig.push((kind, hho));
        }
        // Figures 5-6 (convergence), 7-9 (the tuned loops).
        on_event(Event::Stage("figures"));
        for (kind, r) in &runs_for_fig {
            let fig = if *kind == ControllerKind::Rtdc {
                "figure5"
            } else {
                "figure6"
            };
            let stem = format!("{fig}-{name}");
            let title = format!("{} tuning, scenario {name}", kind.name().to_uppercase());
            figures::convergence_figure(
                &figs,
                &data,
                &stem,
                &title,
                &[("hho", r)],
                (name == "table2")
                    .then(|| figures::ReferencePoints::table2(&paper, kind.name()))
                    .flatten()
                    .as_ref(),
            )?;
        }
        let tmp = out.join(format!(".figs-{name}"));
        let files = tautline_control::figures::write_all(&tmp, &ev, &trajectories)
            .map_err(|e| werr(&tmp, e))?;
        for f in files {
            let fname = f.file_name().and_then(|s| s.to_str()).unwrap_or("file");
            let stem = fname.rsplit_once('.').map_or(fname, |p| p.0);
            let ext = fname.rsplit_once('.').map_or("", |p| p.1);
            let dest_dir = if ext == "csv" { &data } else { &figs };
            let dest = dest_dir.join(format!("{stem}-{name}.{ext}"));
            std::fs::rename(&f, &dest).map_err(|e| werr(&dest, e))?;
        }
        let _ = std::fs::remove_dir_all(&tmp);
    }
    let seeds: BTreeMap<&str, u64> = tuning.iter().map(|(k, v)| (k.as_str(), v.seed)).collect();
    let seeds_path = inputs.join("seeds.json");
    std::fs::write(
        &seeds_path,
        serde_json::to_string_pretty(&seeds).unwrap_or_default(),
    )
    .map_err(|e| werr(&seeds_path, e))?;

    let summary = Summary {
        paper: PAPER,
        config: cfg.clone(),
        statics: statics_report,
        tuning,
        optimizers,
        guub_feasibility: feasibility,
        timing: Timing {
            total_wall_s: t_all.elapsed().as_secs_f64(),
            threads: cfg.threads,
            lanes: lanes.name(),
            runs: timings,
        },
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| werr(out, e))?;
    let path = out.join("summary.json");
    std::fs::write(&path, json).map_err(|e| werr(&path, e))?;
    let params: Vec<&ScenarioParams> = used_scenarios.iter().collect();
    let md = crate::report::render(&summary, &paper, &params);
    let path = out.join("report.md");
    std::fs::write(&path, md).map_err(|e| werr(&path, e))?;
    Ok(summary)
}

fn timing_of(label: &str, r: &TuningResult) -> RunTiming {
    RunTiming {
        label: label.to_string(),
        wall_s: r.wall_s,
        evaluations: r.evaluations,
        evals_per_s: r.evals_per_s,
    }
}

fn run_one(
    ev: &Evaluator,
    cfg: &TuningConfig,
    label: &str,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<TuningResult, TuneError> {
    on_event(Event::RunStarted(label, cfg.iterations));
    let r = tune(ev, cfg, &mut |st: &IterState<'_>| {
        on_event(Event::Iteration(st.iter, st.best_cost))
    });
    let r = r?;
    on_event(Event::RunFinished(label, r.best_cost));
    Ok(r)
}

fn move_csvs(files: &[PathBuf], data: &Path) -> Result<(), TuneError> {
    for f in files {
        if f.extension().and_then(|e| e.to_str()) == Some("csv")
            && let Some(name) = f.file_name()
        {
            let dest = data.join(name);
            std::fs::rename(f, &dest).map_err(|e| werr(&dest, e))?;
        }
    }
    Ok(())
}

/// The paper values, for the report (re-exported for xtask).
pub fn paper_values() -> Result<PaperValues, TuneError> {
    Ok(fixtures::load_paper_values()?)
}
