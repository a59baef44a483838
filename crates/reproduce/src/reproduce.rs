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

use tautline_control::{ControllerKind, EvalOptions, Evaluator};
use tautline_hho::{IterState, Parallelism};
use tautline_model::fixtures;
use tautline_model::paper::PaperValues;
use tautline_model::scenario::{Scenario, ScenarioParams};
use tautline_model::statics::{self, StaticModel};
use tautline_stability::{C64, LoopGains, RootOptions, analyse, frozen_g_scan, guub, plot_roots};

pub use crate::entries::{
    CompareEntry, Event, PAPER, PenaltyRun, ReproduceConfig, RunKey, RunTiming, SCENARIOS,
    SeedStudy, Spread, Summary, TABLE2_SCENARIO, Timing, TunedEntry,
};
use tautline_tune::objective::{
    StabilityCheck, TuningObjective, guub_settings, linear_loop, rtdc_gain_box,
};
use tautline_tune::run::{Optimizer, TuningConfig, TuningResult, tune};
use tautline_tune::{TuneError, figures};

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

/// Frozen-g grid points of each winner's scan over Assumption 5's range.
const FROZEN_G_POINTS: usize = 41;

/// One scenario's evaluators and settings, shared by its runs.
struct ScenarioRun<'a> {
    name: &'a str,
    sc: Scenario,
    ev: Evaluator,
    ev_rest: Evaluator,
    constraint: Option<StabilityCheck>,
    guub: tautline_stability::ValidGuubSettings,
    population: usize,
    iterations: usize,
    seed: u64,
}

impl<'a> ScenarioRun<'a> {
    fn new(name: &'a str, cfg: &ReproduceConfig) -> Result<Self, TuneError> {
        let sc = fixtures::load_scenario(name)?;
        let (population, iterations, seed) = scale(&sc, cfg);
        let ev = Evaluator::new(&sc, EvalOptions::default())?;
        let ev_rest = Evaluator::new(
            &sc,
            EvalOptions {
                x0_m: Some(0.0),
                ..EvalOptions::default()
            },
        )?;
        let constraint = StabilityCheck::of_scenario(&sc, cfg.constraint_nodes);
        let guub = guub_settings(&sc)?;
        Ok(Self {
            name,
            sc,
            ev,
            ev_rest,
            constraint,
            guub,
            population,
            iterations,
            seed,
        })
    }

    /// The HHO tuning of `kind` at `seed` with penalty weight `weight`.
    fn config(
        &self,
        kind: ControllerKind,
        seed: u64,
        weight: f64,
        cfg: &ReproduceConfig,
    ) -> TuningConfig {
        TuningConfig {
            controller: kind,
            optimizer: Optimizer::Hho,
            population: self.population,
            iterations: self.iterations,
            seed,
            max_evals: None,
            guub_weight: weight,
            stability: self.constraint,
            parallelism: Parallelism::Rayon,
            lanes: cfg.lanes,
        }
    }

    /// The winner of `run` analysed: its cost parts, metrics from x(0) and from rest, rightmost
    /// roots, delay crossings, GUUB margins and frozen-g scan. Returns the entry and the
    /// trajectory (for Figures 7-9).
    fn analyse(
        &self,
        kind: ControllerKind,
        run: &TuningResult,
        weight: f64,
    ) -> Result<(TunedEntry, tautline_control::Trajectory), TuneError> {
        let spec = kind.spec(&run.best_position)?;
        let mut ws = self.ev.workspace();
        let obj = TuningObjective::new(&self.ev, kind, weight, self.constraint)?;
        let cost_parts = obj.parts(&mut ws, &run.best_position);
        let traj = self.ev.trajectory(&mut ws, &spec);
        let mut ws_rest = self.ev_rest.workspace();
        let metrics_from_rest = self.ev_rest.metrics(&mut ws_rest, &spec);
        let lp = linear_loop(&self.sc, &spec)?;
        let rep = analyse(&lp, &RootOptions::default(), Some(&self.guub))?;
        let frozen_g = frozen_g_scan(
            &lp,
            self.sc.g_lo(),
            self.sc.g_hi(),
            FROZEN_G_POINTS,
            &RootOptions::default(),
        )?;
        let (equivalent_pid, equivalent_pid_taylor) = match lp.controller {
            LoopGains::Rtdc(g) => (
                Some(g.low_frequency_pid(lp.delays.tau_max_s)),
                Some(g.low_frequency_taylor(lp.delays.tau_max_s)),
            ),
            LoopGains::Rc(_) => (None, None),
        };
        let entry = TunedEntry {
            fitness_at_iteration: run.fitness_at_iteration.clone(),
            best_params: run.best_params.clone(),
            best_cost: run.best_cost,
            cost_parts,
            evaluations: run.evaluations,
            wall_s: run.wall_s,
            evals_per_s: run.evals_per_s,
            population: self.population,
            iterations: self.iterations,
            seed: run.config.seed,
            stability_constraint: self.constraint.is_some(),
            stable: rep.stable,
            spectral_abscissa: rep.spectral_abscissa,
            rightmost_roots: rep.rightmost_roots.clone(),
            delay_margin_s: rep.delay_margin_s,
            tau_s: self.sc.plant.delay_s,
            crossing_below_s: rep.crossing_below_s,
            crossing_above_s: rep.crossing_above_s,
            guub: rep.guub,
            metrics: traj.metrics,
            fitness_from_rest: metrics_from_rest.fitness,
            metrics_from_rest,
            frozen_g,
            equivalent_pid,
            equivalent_pid_taylor,
        };
        Ok((entry, traj))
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
    let choices = fixtures::load_choices()?;

    // Section 2.
    on_event(Event::Stage("statics"));
    let statics_report = statics_section(&figs, &data, &paper)?;

    let mut tuning = BTreeMap::new();
    let mut optimizers = BTreeMap::new();
    let mut feasibility = BTreeMap::new();
    let mut penalty = BTreeMap::new();
    let mut seed_study = None;
    let mut timings = Vec::new();
    // The scenario files as used (seed included), for the report.
    let mut used_scenarios = Vec::new();
    for name in SCENARIOS {
        let run = ScenarioRun::new(name, cfg)?;
        // The exact scenario used, with the seed actually used written into it.
        used_scenarios.push(write_used(&inputs, name, &run.sc, run.seed)?);
        on_event(Event::Stage("guub feasibility"));
        feasibility.insert(
            name.to_string(),
            guub::feasibility(&rtdc_gain_box(&run.sc), &run.guub)?,
        );

        let mut trajectories = Vec::new();
        let mut runs_for_fig = Vec::new();
        for kind in ControllerKind::ALL {
            let key = RunKey::new(name, kind);
            let base = run.config(kind, run.seed, run.sc.tuning.guub_penalty_weight, cfg);
            let (hho, compare) =
                compare_optimizers(&run, &base, &key, cfg, &mut timings, on_event)?;
            optimizers.insert(key.clone(), compare);

            // The winner.
            on_event(Event::Stage("analysing the winner"));
            let (entry, traj) = run.analyse(kind, &hho, base.guub_weight)?;
            write_roots(&figs, &data, &key, &entry)?;
            tuning.insert(key, entry);
            trajectories.push(traj);
            runs_for_fig.push((kind, hho));
        }
        // Figures 5-6 (convergence), 7-9 (the tuned loops).
        on_event(Event::Stage("figures"));
        scenario_figures(
            out,
            (&figs, &data),
            &run,
            &runs_for_fig,
            &trajectories,
            &paper,
        )?;

        if name == TABLE2_SCENARIO {
            seed_study = Some(seed_study_of(
                &run,
                cfg,
                &runs_for_fig,
                &mut timings,
                on_event,
            )?);
            let key = RunKey::new(name, ControllerKind::Rtdc);
            let runs = penalty_runs(&run, cfg, &key, &mut timings, on_event)?;
            if !runs.is_empty() {
                penalty.insert(key, runs);
            }
        }
    }
    let seeds: BTreeMap<String, u64> = tuning
        .iter()
        .map(|(k, v)| (k.to_string(), v.seed))
        .collect();
    let seeds_path = inputs.join("seeds.json");
    std::fs::write(
        &seeds_path,
        serde_json::to_string_pretty(&seeds).unwrap_or_default(),
    )
    .map_err(|e| werr(&seeds_path, e))?;

    // Under the unknown delay: the nominal winners and the robust ones.
    let (study, unknown) =
        crate::unknown_delay::study(cfg, &tuning, &figs, &data, &mut timings, on_event)?;
    write_used(
        &inputs,
        crate::entries::SCENARIO,
        &unknown,
        study.setup.seed,
    )?;

    // Beyond the reduced model: the same winners on the planar models.
    let planar = crate::planar_study::study(
        &tuning,
        &study.entries,
        &figs,
        &data,
        &mut timings,
        on_event,
    )?;

    let params: Vec<&ScenarioParams> = used_scenarios.iter().collect();
    let input_rows = choices
        .resolve(&params)
        .map_err(|e| werr(&fixtures::paper_dir().join("choices.json"), e))?;
    let summary = Summary {
        paper: PAPER,
        config: cfg.clone(),
        statics: statics_report,
        tuning,
        optimizers,
        guub_feasibility: feasibility,
        inputs: input_rows,
        calibration: choices.calibration.clone(),
        table2_seeds: seed_study.ok_or_else(|| TuneError::Write {
            path: out.display().to_string(),
            message: format!("the scenarios of the reproduction do not include {TABLE2_SCENARIO}"),
        })?,
        penalty,
        robustness: study.entries,
        robustness_setup: study.setup,
        planar: planar.results,
        planar_setup: Some(planar.setup),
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
    let md = crate::report::render(&summary, &paper, &params);
    let path = out.join("report.md");
    std::fs::write(&path, md).map_err(|e| werr(&path, e))?;
    Ok(summary)
}

/// Writes `inputs/<name>.json`: the scenario file as used, with the seed actually used; returns
/// its parameters.
fn write_used(
    inputs: &Path,
    name: &str,
    sc: &Scenario,
    seed: u64,
) -> Result<ScenarioParams, TuneError> {
    let mut used = sc.params().clone();
    used.tuning.seed = seed;
    let dst = inputs.join(format!("{name}.json"));
    let text = serde_json::to_string_pretty(&used).map_err(|e| werr(&dst, e))?;
    std::fs::write(&dst, text).map_err(|e| werr(&dst, e))?;
    Ok(used)
}

/// Section 2: the static wind-resistance analysis and Figures 2-4 (their CSVs moved to `data`).
fn statics_section(
    figs: &Path,
    data: &Path,
    paper: &PaperValues,
) -> Result<statics::StaticsReport, TuneError> {
    let table1 = fixtures::load_default_table1()?;
    let setup = fixtures::load_statics_setup(&fixtures::default_statics_setup_path())?;
    let statics_report = statics::analyse(&table1, &setup, paper.untethered_max_drag.value)
        .map_err(|e| werr(Path::new("statics"), e))?;
    let model = StaticModel::from_table1(&table1);
    let written = tautline_model::figures::write_all(figs, &model, &setup, &statics_report, paper)
        .map_err(|e| werr(figs, e))?;
    move_csvs(&written, data)?;
    Ok(statics_report)
}

/// The HHO tuning of `key` at `base`, and the comparison optimisers at its evaluation budget:
/// the HHO run and every optimiser's entry (HHO first).
fn compare_optimizers(
    run: &ScenarioRun<'_>,
    base: &TuningConfig,
    key: &RunKey,
    cfg: &ReproduceConfig,
    timings: &mut Vec<RunTiming>,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<(TuningResult, Vec<CompareEntry>), TuneError> {
    let label = format!("{key}.hho");
    let hho = run_one(&run.ev, base, &label, on_event)?;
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
            iterations: (hho.evaluations as usize / run.population.max(1)) + 1,
            max_evals: Some(hho.evaluations),
            ..base.clone()
        };
        let label = format!("{key}.{}", opt.name());
        let r = run_one(&run.ev, &c, &label, on_event)?;
        timings.push(timing_of(&label, &r));
        compare.push(CompareEntry {
            optimizer: opt.name(),
            best_cost: r.best_cost,
            best_params: r.best_params.clone(),
            evaluations: r.evaluations,
            wall_s: r.wall_s,
        });
    }
    Ok((hho, compare))
}

/// Figures 5-6 (convergence) and 7-9 (the tuned loops) of one scenario.
fn scenario_figures(
    out: &Path,
    (figs, data): (&Path, &Path),
    run: &ScenarioRun<'_>,
    runs_for_fig: &[(ControllerKind, TuningResult)],
    trajectories: &[tautline_control::Trajectory],
    paper: &PaperValues,
) -> Result<(), TuneError> {
    let name = run.name;
    for (kind, r) in runs_for_fig {
        let fig = if *kind == ControllerKind::Rtdc {
            "figure5"
        } else {
            "figure6"
        };
        let stem = format!("{fig}-{name}");
        let title = format!("{} tuning, scenario {name}", kind.name().to_uppercase());
        figures::convergence_figure(
            figs,
            data,
            &stem,
            &title,
            &[("hho", r)],
            (name == "table2")
                .then(|| figures::ReferencePoints::table2(paper, kind.name()))
                .flatten()
                .as_ref(),
        )?;
    }
    let tmp = out.join(format!(".figs-{name}"));
    let files = tautline_control::figures::write_all(&tmp, &run.ev, trajectories)
        .map_err(|e| werr(&tmp, e))?;
    for f in files {
        let fname = f.file_name().and_then(|s| s.to_str()).unwrap_or("file");
        let stem = fname.rsplit_once('.').map_or(fname, |p| p.0);
        let ext = fname.rsplit_once('.').map_or("", |p| p.1);
        let dest_dir = if ext == "csv" { data } else { figs };
        let dest = dest_dir.join(format!("{stem}-{name}.{ext}"));
        std::fs::rename(&f, &dest).map_err(|e| werr(&dest, e))?;
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(())
}

/// Remark 5's penalty study: RTDC on `key`'s scenario at every weight of
/// `cfg.penalty_weights`.
fn penalty_runs(
    run: &ScenarioRun<'_>,
    cfg: &ReproduceConfig,
    key: &RunKey,
    timings: &mut Vec<RunTiming>,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<Vec<PenaltyRun>, TuneError> {
    let kind = ControllerKind::Rtdc;
    let mut out = Vec::new();
    for &weight in &cfg.penalty_weights {
        let c = run.config(kind, run.seed, weight, cfg);
        let label = format!("{key}.hho.penalty-{weight}");
        let r = run_one(&run.ev, &c, &label, on_event)?;
        timings.push(timing_of(&label, &r));
        let (entry, _) = run.analyse(kind, &r, weight)?;
        out.push(PenaltyRun { weight, entry });
    }
    Ok(out)
}

/// Table 2 at `cfg.table2_seeds` seeds: the main runs' seed first (their results reused), then the
/// seeds after it.
fn seed_study_of(
    run: &ScenarioRun<'_>,
    cfg: &ReproduceConfig,
    main: &[(ControllerKind, TuningResult)],
    timings: &mut Vec<RunTiming>,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<SeedStudy, TuneError> {
    let seeds: Vec<u64> = (0..cfg.table2_seeds.max(1) as u64)
        .map(|i| run.seed.wrapping_add(i))
        .collect();
    let mut fitness: BTreeMap<String, BTreeMap<String, Vec<f64>>> = BTreeMap::new();
    let mut finals: BTreeMap<&'static str, Vec<f64>> = BTreeMap::new();
    for (kind, first) in main {
        let per_iter = fitness.entry(kind.name().to_owned()).or_default();
        let mut record = |r: &TuningResult| {
            for (it, v) in &r.fitness_at_iteration {
                per_iter.entry(it.clone()).or_default().push(*v);
            }
            finals.entry(kind.name()).or_default().push(r.best_cost);
        };
        record(first);
        for &seed in &seeds[1..] {
            let c = run.config(*kind, seed, run.sc.tuning.guub_penalty_weight, cfg);
            let label = format!("{}.{}.hho.seed-{seed}", run.name, kind.name());
            let r = run_one(&run.ev, &c, &label, on_event)?;
            timings.push(timing_of(&label, &r));
            record(&r);
        }
    }
    let spread = fitness
        .iter()
        .map(|(k, per)| {
            let s = per
                .iter()
                .filter_map(|(it, v)| Spread::of(v).map(|s| (it.clone(), s)))
                .collect();
            (k.clone(), s)
        })
        .collect();
    let ratio: Vec<f64> = match (
        finals.get(ControllerKind::Rc.name()),
        finals.get(ControllerKind::Rtdc.name()),
    ) {
        (Some(rc), Some(rtdc)) => rc.iter().zip(rtdc).map(|(c, r)| c / r).collect(),
        _ => Vec::new(),
    };
    Ok(SeedStudy {
        scenario: run.name.to_owned(),
        seeds,
        population: run.population,
        iterations: run.iterations,
        fitness,
        spread,
        ratio_spread: Spread::of(&ratio),
        ratio_rc_over_rtdc: ratio,
    })
}

/// The root plot and its CSV of a tuned winner.
fn write_roots(figs: &Path, data: &Path, key: &RunKey, e: &TunedEntry) -> Result<(), TuneError> {
    let roots: Vec<C64> = e
        .rightmost_roots
        .iter()
        .map(|r| C64 { re: r[0], im: r[1] })
        .collect();
    let stem = format!("roots-{}-{}", key.scenario, key.controller.name());
    let root_svg = figs.join(format!("{stem}.svg"));
    plot_roots(
        &root_svg,
        &roots,
        &format!("{key}: rightmost roots of the tuned loop"),
    )?;
    let root_csv = data.join(format!("{stem}.csv"));
    let mut text = String::from("re,im\n");
    for r in &e.rightmost_roots {
        text.push_str(&format!("{:e},{:e}\n", r[0], r[1]));
    }
    std::fs::write(&root_csv, text).map_err(|e| werr(&root_csv, e))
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
