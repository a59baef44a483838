//! The reproduction's section "Under the unknown delay" (`docs/math.md`, chapter 10): the
//! scenario `unknown-delay` (the `cable-20m` plant with the delay, mass, drag, coupling offset and
//! disturbance phases drawn, plus Dryden gusts) and, for each controller, the winners of three
//! objectives:
//!
//! * `nominal`: the `cable-20m` winners (the unknown-delay scenario's nominal realisation *is*
//!   `cable-20m`, checked by [`nominal_is_cable_20m`]), and the `table2` winners beside them;
//! * `mean` and `worst` over samples `0..M` of the scenario's seed, tuned by HHO at the study's
//!   own (smaller) scale with the robust constraint (`robust_tuning`).
//!
//! Each winner gets a Monte Carlo summary over `mc_samples` realisations of the same seed (the
//! samples of `tautline robustness`), the certificate over the scenario's uncertainty box, its
//! fitness on the nominal nonlinear loop for plant delays over `(0, tau_max]`, and the spectral
//! abscissa of its linear loop over `[0, 2 tau_max]` (a plant delay beyond `tau_max` breaks
//! Assumption 4, which the scenario check enforces and the delay line is sized by, so the
//! nonlinear sweep stops at `tau_max`; the linear loop is defined for any delay).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use tautline_control::{ControllerKind, ControllerSpec, EvalOptions, Evaluator};
use tautline_hho::{IterState, Parallelism};
use tautline_model::figures::{CurveStyle, SubPixelCurves, tick_label};
use tautline_model::fixtures;
use tautline_model::format::shell_word;
use tautline_model::scenario::Scenario;
use tautline_stability::certificate::{CertificateOptions, certify};
use tautline_stability::{CertificateBox, LinearLoop, LoopDelays, RootOptions, spectral_abscissa};

use crate::baseline::SimcPid;
use crate::entries::{
    BASELINE_OBJECTIVE, BASELINE_TUNED_ON, DelayOnly, Event, FRONT_MARGINS, FrontSetup,
    LinearGustEntry, LinearGustLine, NOMINAL_SCENARIO, PairedEntry, RobustRun, RobustnessEntry,
    SCENARIO, Study, StudySetup, entry_key, front_objective, label,
};
use crate::entries::{ReproduceConfig, RunKey, RunTiming, TunedEntry};
use tautline_tune::TuneError;
use tautline_tune::objective::{StabilityCheck, linear_loop, loop_gains};
use tautline_tune::robust::{
    MonteCarloReport, SampleResult, monte_carlo_many, paired, sign_test, summarise, wilson_ci95,
};
use tautline_tune::robust_tuning::{
    Aggregate, Draws, draw_set, sample_evaluators, uncertainty_box,
};
use tautline_tune::run::{Optimizer, TuningConfig, TuningResult, robust_cost, tune_robust};

/// Points of the nonlinear delay sweep over `(0, tau_max]`.
const FITNESS_SWEEP_POINTS: usize = 40;

/// Points of the linear delay sweep over `[0, 2 tau_max]`.
const ABSCISSA_SWEEP_POINTS: usize = 41;

/// A winner to evaluate: where it was tuned, its controller, objective, gains, robust run and
/// the margin of its certificate.
type Winner = (
    String,
    ControllerKind,
    String,
    Vec<f64>,
    Option<RobustRun>,
    f64,
);

fn werr(path: &Path, e: impl std::fmt::Display) -> TuneError {
    TuneError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// True when `unknown`'s nominal realisation is `nominal`'s scenario in every number (names,
/// descriptions and sources aside).
pub fn nominal_is_cable_20m(unknown: &Scenario, nominal: &Scenario) -> bool {
    let mut a = unknown.nominal().params().clone();
    let mut b = nominal.params().clone();
    for p in [&mut a, &mut b] {
        p.name = String::new();
        p.description = String::new();
        p.source = String::new();
    }
    a == b
}

/// The robust tunings' scale: `(population, iterations, mc_samples)`.
fn scale(cfg: &ReproduceConfig) -> (usize, usize, u64) {
    if cfg.quick {
        (8, 3, 64)
    } else {
        (cfg.robust_population, cfg.robust_iterations, cfg.mc_samples)
    }
}

/// The failures-first tunings' scale: `(population, iterations, M)`.
fn front_scale(cfg: &ReproduceConfig) -> (usize, usize, usize) {
    if cfg.quick {
        (8, 3, 16)
    } else {
        (
            cfg.front_population,
            cfg.front_iterations,
            cfg.front_samples,
        )
    }
}

/// Runs the study. `tuned` holds the nominal winners (`table2.*`, `cable-20m.*`); figures and
/// their CSVs go to `figs` and `data`; every robust tuning's timing is appended to `timings`.
pub fn study(
    cfg: &ReproduceConfig,
    tuned: &BTreeMap<RunKey, TunedEntry>,
    figs: &Path,
    data: &Path,
    timings: &mut Vec<RunTiming>,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<(Study, Scenario), TuneError> {
    let sc = fixtures::load_scenario(SCENARIO)?;
    let nominal_sc = fixtures::load_scenario(NOMINAL_SCENARIO)?;
    if !nominal_is_cable_20m(&sc, &nominal_sc) {
        return Err(TuneError::BadSetting {
            field: "fixtures/scenarios/unknown-delay.json",
            value: "its nominal numbers".to_owned(),
            requirement: "must equal cable-20m's (the study's nominal winners are cable-20m's)",
        });
    }
    let seed = cfg.seed.unwrap_or(sc.tuning.seed);
    let (population, iterations, mc_samples) = scale(cfg);
    let m = sc
        .uncertainty()
        .and_then(|u| u.samples())
        .map_or(16, |m| m as usize);
    let margin = sc.tuning.stability_constraint.min_decay_rate_1_s;
    let region = uncertainty_box(&sc, margin);
    let baseline = SimcPid::of(&sc);

    let mut winners = nominal_winners(tuned, margin);
    on_event(Event::Stage(
        "unknown delay: drawing the objective's samples",
    ));
    let nominal_ev = Evaluator::new(&sc.nominal(), EvalOptions::default())?;
    let samples = sample_evaluators(&sc, m, seed)?;
    let (f_pop, f_iter, f_m) = front_scale(cfg);
    let feasible = draw_set(&sc, f_m, seed, Draws::Feasible)?;
    let front = FrontSetup {
        margins_1_s: FRONT_MARGINS.to_vec(),
        samples: f_m,
        draws: Draws::Feasible.name(),
        scanned: feasible.scanned,
        population: f_pop,
        iterations: f_iter,
    };
    let mut tunings = RobustTunings {
        cfg,
        sc: &sc,
        nominal_ev: &nominal_ev,
        seed,
        on_event: &mut *on_event,
        timings,
    };
    for kind in ControllerKind::ALL {
        tunings.winners_of(
            kind,
            (&samples, &feasible.evaluators),
            (population, iterations, margin),
            (f_pop, f_iter),
            &mut winners,
        )?;
    }
    drop(feasible);
    winners.push((
        BASELINE_TUNED_ON.to_owned(),
        ControllerKind::Rc,
        BASELINE_OBJECTIVE.to_owned(),
        baseline.rc_params.to_vec(),
        None,
        margin,
    ));

    on_event(Event::Stage(
        "unknown delay: Monte Carlo of the winners (one set of samples)",
    ));
    let specs = winners
        .iter()
        .map(|(_, kind, _, x, _, _)| kind.spec(x))
        .collect::<Result<Vec<_>, _>>()?;
    let all_results = monte_carlo_many(&sc, &specs, mc_samples, seed)?;
    let keys: Vec<String> = winners
        .iter()
        .map(|(t, k, o, ..)| entry_key(t, k.name(), o))
        .collect();
    let delay_only = delay_only_all(&sc, &specs)?;
    let linear_gust = linear_gust_line(&winners, &specs, mc_samples / 5, seed)?;

    let mut entries: BTreeMap<String, BTreeMap<String, BTreeMap<String, RobustnessEntry>>> =
        BTreeMap::new();
    for (i, ((tuned_on, kind, objective, ..), spec)) in winners.iter().zip(&specs).enumerate() {
        on_event(Event::Stage(
            "unknown delay: certificate and sweeps of a winner",
        ));
        let entry = winner_entry(
            &sc,
            &region,
            &winners[i],
            spec,
            (&all_results, &keys, i),
            delay_only.as_ref().map(|d| d[i]),
            seed,
        )?;
        entries
            .entry(tuned_on.clone())
            .or_default()
            .entry(kind.name().to_owned())
            .or_default()
            .insert(objective.clone(), entry);
    }
    let setup = StudySetup {
        scenario: SCENARIO.to_owned(),
        region,
        mc_samples,
        seed,
        objective_samples: m,
        population,
        iterations,
        front,
        baseline,
        linear_gust,
    };
    let study = Study { setup, entries };
    on_event(Event::Stage("unknown delay: figures"));
    sweep_figures(figs, data, &study, &sc)?;
    Ok((study, sc))
}

/// The unknown-delay study's robust tunings: each controller's mean and worst winners on the
/// objective's samples, and its failures-first front on the feasible draws.
struct RobustTunings<'a> {
    cfg: &'a ReproduceConfig,
    sc: &'a Scenario,
    nominal_ev: &'a Evaluator,
    seed: u64,
    on_event: &'a mut dyn FnMut(Event<'_>),
    timings: &'a mut Vec<RunTiming>,
}

impl RobustTunings<'_> {
    /// HHO on the study's scenario at `(population, iterations, margin)`, with the scenario's
    /// stability constraint at that margin.
    fn config(
        &self,
        kind: ControllerKind,
        (pop, iters, margin): (usize, usize, f64),
    ) -> TuningConfig {
        TuningConfig {
            controller: kind,
            optimizer: Optimizer::Hho,
            population: pop,
            iterations: iters,
            seed: self.seed,
            max_evals: None,
            guub_weight: 0.0,
            stability: StabilityCheck::of_scenario(self.sc, self.cfg.constraint_nodes).map(
                |mut s| {
                    s.min_decay_rate_1_s = margin;
                    s
                },
            ),
            parallelism: Parallelism::Rayon,
            lanes: self.cfg.lanes,
        }
    }

    /// One robust tuning, its events and its timing: the winner's gains and its run.
    fn run(
        &mut self,
        kind: ControllerKind,
        agg: Aggregate,
        objective: &str,
        evaluators: &[Evaluator],
        scale: (usize, usize, f64),
    ) -> Result<(Vec<f64>, RobustRun), TuneError> {
        let c = self.config(kind, scale);
        let iters = c.iterations;
        let label = format!("{SCENARIO}.{}.hho.{objective}", kind.name());
        (self.on_event)(Event::RunStarted(&label, iters));
        let on_event = &mut *self.on_event;
        let r: TuningResult = tune_robust(
            self.sc,
            self.nominal_ev,
            evaluators,
            agg,
            &c,
            &mut |st: &IterState<'_>| on_event(Event::Iteration(st.iter, st.best_cost)),
        )?;
        (self.on_event)(Event::RunFinished(&label, r.best_cost));
        self.timings.push(RunTiming {
            label,
            wall_s: r.wall_s,
            evaluations: r.evaluations,
            evals_per_s: r.evals_per_s,
        });
        Ok((
            r.best_position.clone(),
            RobustRun {
                best_cost: r.best_cost,
                evaluations: r.evaluations,
                wall_s: r.wall_s,
                found_at_margin_1_s: None,
                found_by_objective: None,
            },
        ))
    }

    /// `kind`'s robust winners, appended to `winners`: mean and worst on `samples` at the
    /// scenario's `(population, iterations, margin)`, then the failures-first front on
    /// `feasible` at `(f_pop, f_iter)` and every margin of [`FRONT_MARGINS`].
    fn winners_of(
        &mut self,
        kind: ControllerKind,
        (samples, feasible): (&[Evaluator], &[Evaluator]),
        (population, iterations, margin): (usize, usize, f64),
        (f_pop, f_iter): (usize, usize),
        winners: &mut Vec<Winner>,
    ) -> Result<(), TuneError> {
        for agg in [Aggregate::Mean, Aggregate::Worst] {
            let (x, run) = self.run(
                kind,
                agg,
                &agg.name(),
                samples,
                (population, iterations, margin),
            )?;
            winners.push((SCENARIO.to_owned(), kind, agg.name(), x, Some(run), margin));
        }
        // From the largest margin down: a winner certified at a larger margin is admissible at
        // every smaller one, so each margin keeps the better of its own winner and the last. The
        // largest starts from the mean and worst winners (tuned at the scenario's own margin),
        // ranked by the same failures-first cost on the same feasible draws.
        let top = FRONT_MARGINS[FRONT_MARGINS.len() - 1];
        let mut last: Option<(Vec<f64>, f64, f64, Option<String>)> = None;
        if top <= margin {
            for (_, _, objective, x, _, _) in &winners[winners.len() - 2..] {
                let cost = robust_cost(
                    self.sc,
                    self.nominal_ev,
                    feasible,
                    Aggregate::Failures,
                    &self.config(kind, (f_pop, f_iter, top)),
                    x,
                )?;
                if last
                    .as_ref()
                    .is_none_or(|l| tautline_hho::better(cost, l.1))
                {
                    last = Some((x.clone(), cost, margin, Some(objective.clone())));
                }
            }
        }
        for &fm in FRONT_MARGINS.iter().rev() {
            let objective = front_objective(fm, margin);
            let (mut x, mut run) = self.run(
                kind,
                Aggregate::Failures,
                &objective,
                feasible,
                (f_pop, f_iter, fm),
            )?;
            if let Some((lx, lcost, lm, lby)) = &last
                && tautline_hho::better(*lcost, run.best_cost)
            {
                x = lx.clone();
                run.best_cost = *lcost;
                run.found_at_margin_1_s = Some(*lm);
                run.found_by_objective.clone_from(lby);
            }
            last = Some((
                x.clone(),
                run.best_cost,
                run.found_at_margin_1_s.unwrap_or(fm),
                run.found_by_objective.clone(),
            ));
            winners.push((SCENARIO.to_owned(), kind, objective, x, Some(run), fm));
        }
        Ok(())
    }
}

/// The nominal winners of `tuned` (`table2.*`, `cable-20m.*`), certified at `margin`.
fn nominal_winners(tuned: &BTreeMap<RunKey, TunedEntry>, margin: f64) -> Vec<Winner> {
    let mut winners: Vec<Winner> = Vec::new();
    for name in ["table2", NOMINAL_SCENARIO] {
        for kind in ControllerKind::ALL {
            if let Some(e) = tuned.get(&RunKey::new(name, kind)) {
                let x: Vec<f64> = kind
                    .param_names()
                    .iter()
                    .map(|p| e.best_params.get(*p).copied().unwrap_or(f64::NAN))
                    .collect();
                winners.push((name.to_owned(), kind, "nominal".to_owned(), x, None, margin));
            }
        }
    }
    winners
}

/// One winner's entry: its Monte Carlo summary (`all_results[i]`, paired with the winners it is
/// compared with, found among `keys`), its certificate at its own margin over `region`, its
/// sweeps over the delay and its delay-only share.
fn winner_entry(
    sc: &Scenario,
    region: &CertificateBox,
    winner: &Winner,
    spec: &ControllerSpec,
    (all_results, keys, i): (&[Vec<SampleResult>], &[String], usize),
    delay_only: Option<DelayOnly>,
    seed: u64,
) -> Result<RobustnessEntry, TuneError> {
    let (tuned_on, kind, objective, x, run, own_margin) = winner;
    let results = &all_results[i];
    let params: Vec<String> = x.iter().map(|v| v.to_string()).collect();
    let params = params.join(",");
    let replay = |k: u64| {
        format!(
            "tautline simulate --scenario {SCENARIO} --controller {} --params {} --sample {k} --seed {seed}",
            kind.name(),
            shell_word(&params)
        )
    };
    let rep: MonteCarloReport = summarise(results, seed, replay);
    let lp = linear_loop(sc, spec)?;
    let own_region = CertificateBox {
        margin: *own_margin,
        ..*region
    };
    let cert = certify(&lp, &own_region, &CertificateOptions::default())?;
    let mut paired_with = BTreeMap::new();
    for other in comparison_keys(tuned_on, *kind, objective) {
        if let Some(j) = keys.iter().position(|k| *k == other) {
            paired_with.insert(other, paired_entry(results, &all_results[j]));
        }
    }
    let entry = RobustnessEntry {
        best_params: kind
            .param_names()
            .iter()
            .zip(x)
            .map(|(n, v)| (n.to_string(), *v))
            .collect(),
        tuning: run.clone(),
        samples: rep.samples,
        failure_probability: rep.failure_probability,
        failure_ci95: rep.failure_ci95,
        fitness_quantiles: rep.fitness_quantiles,
        peak_tension_n_quantiles: rep.peak_tension_n_quantiles,
        settle_time_s_quantiles: rep.settle_time_s_quantiles,
        worst_sample: rep.worst_sample,
        certificate: cert.certificate,
        fitness_vs_tau: fitness_sweep(sc, spec)?,
        abscissa_vs_tau: abscissa_sweep(sc, spec),
        oracle: rep.oracle,
        settled_share: rep.settled_share,
        completed_second_half_max_abs_error_m_quantiles: rep
            .completed_second_half_max_abs_error_m_quantiles,
        margin_1_s: *own_margin,
        delay_only,
        paired: paired_with,
    };
    Ok(entry)
}

/// The winners a winner is compared with, paired: its controller's `cable-20m` nominal winner,
/// the rule-tuned baseline, and the other controller's winner of the same tuning.
fn comparison_keys(tuned_on: &str, kind: ControllerKind, objective: &str) -> Vec<String> {
    let own = entry_key(tuned_on, kind.name(), objective);
    let mut out = vec![
        entry_key(NOMINAL_SCENARIO, kind.name(), "nominal"),
        entry_key(
            BASELINE_TUNED_ON,
            ControllerKind::Rc.name(),
            BASELINE_OBJECTIVE,
        ),
    ];
    if tuned_on != BASELINE_TUNED_ON {
        for other in ControllerKind::ALL {
            if other != kind {
                out.push(entry_key(tuned_on, other.name(), objective));
            }
        }
    }
    out.retain(|k| *k != own);
    out
}

/// A against B on the same draws: failures on all and on the feasible draws, and the fitness.
pub fn paired_entry(a: &[SampleResult], b: &[SampleResult]) -> PairedEntry {
    PairedEntry {
        all: paired(a, b, false),
        feasible: paired(a, b, true),
        fitness_feasible: sign_test(a, b, true),
    }
}

/// Every controller of `specs` on the delay-only realisations of `sc`: the drawn delay's grid
/// law enumerated (uniform on `[lo, hi]` moved to the step grid, end points with half weight when
/// on it; chapter 10), every other number nominal. `None` when the delay is not drawn uniformly.
fn delay_only_all(
    sc: &Scenario,
    specs: &[ControllerSpec],
) -> Result<Option<Vec<DelayOnly>>, TuneError> {
    use tautline_model::scenario::uncertainty::{Distribution, Target};
    let Some(q) = sc.uncertainty().and_then(|u| u.quantity(Target::DelayS)) else {
        return Ok(None);
    };
    let Distribution::Uniform([lo, hi]) = q.distribution else {
        return Ok(None);
    };
    let h = sc.time.step_s;
    let on = |t: f64| ((t / h) - (t / h).round()).abs() <= 1e-9 * (t / h).round().max(1.0);
    let (k_lo, k_hi) = (
        (lo / h - 1e-9).ceil() as u64,
        (hi / h + 1e-9).floor() as u64,
    );
    let grid: Vec<(f64, f64)> = (k_lo..=k_hi)
        .map(|k| {
            let t = k as f64 * h;
            let end = (k == k_lo && on(lo)) || (k == k_hi && on(hi));
            (t, if end && lo < hi { 0.5 } else { 1.0 })
        })
        .collect();
    let total: f64 = grid.iter().map(|g| g.1).sum();
    let base = sc.nominal();
    let runs: Vec<Vec<(bool, bool)>> = {
        use rayon::prelude::*;
        grid.par_iter()
            .map(|&(tau, _)| {
                let mut p = base.params().clone();
                p.plant.delay_s = tau;
                let s = p.check()?;
                let ev = Evaluator::new(&s, EvalOptions::default())?;
                let mut ws = ev.workspace();
                Ok(specs
                    .iter()
                    .map(|spec| {
                        let m = ev.metrics(&mut ws, spec);
                        (m.t_error_s.is_some(), m.settling_time_0p1_s.is_some())
                    })
                    .collect())
            })
            .collect::<Result<_, TuneError>>()?
    };
    Ok(Some(
        (0..specs.len())
            .map(|j| {
                let (mut fail, mut settled) = (0.0, 0.0);
                for ((_, w), r) in grid.iter().zip(&runs) {
                    if r[j].0 {
                        fail += w;
                    }
                    if r[j].1 {
                        settled += w;
                    }
                }
                DelayOnly {
                    delays: grid.len(),
                    failure_probability: fail / total,
                    settled_probability: settled / total,
                }
            })
            .collect(),
    ))
}

/// The `cable-20m` nominal winners and the baseline under the linearised, moderate-intensity gust
/// (`unknown-delay-linear`, `n` samples of `seed`); `None` when that scenario is absent.
fn linear_gust_line(
    winners: &[Winner],
    specs: &[ControllerSpec],
    n: u64,
    seed: u64,
) -> Result<Option<LinearGustLine>, TuneError> {
    const LINEAR: &str = "unknown-delay-linear";
    let Ok(lin) = fixtures::load_scenario(LINEAR) else {
        return Ok(None);
    };
    let picked: Vec<usize> = winners
        .iter()
        .enumerate()
        .filter(|(_, (t, ..))| t == NOMINAL_SCENARIO || t == BASELINE_TUNED_ON)
        .map(|(i, _)| i)
        .collect();
    let sub: Vec<ControllerSpec> = picked.iter().map(|&i| specs[i]).collect();
    let results = monte_carlo_many(&lin, &sub, n.max(1), seed)?;
    let mut entries = BTreeMap::new();
    for (&i, r) in picked.iter().zip(&results) {
        let (t, k, o, ..) = &winners[i];
        let failures = r.iter().filter(|s| s.failed()).count() as u64;
        entries.insert(
            entry_key(t, k.name(), o),
            LinearGustEntry {
                failure_probability: failures as f64 / r.len().max(1) as f64,
                failure_ci95: wilson_ci95(failures, r.len() as u64),
                oracle: tautline_tune::robust::oracle_summary(r),
            },
        );
    }
    Ok(Some(LinearGustLine {
        scenario: LINEAR.to_owned(),
        samples: n.max(1),
        entries,
    }))
}

/// The fitness of `spec` on `sc`'s nominal loop with the plant delay at `k tau_max / n`,
/// `k = 1..=n` (each on the step grid when `tau_max / n` is).
fn fitness_sweep(sc: &Scenario, spec: &ControllerSpec) -> Result<Vec<[f64; 2]>, TuneError> {
    let tau_max = sc.controller_knowledge.tau_max_s;
    let h = sc.time.step_s;
    let base = sc.nominal();
    let mut out = Vec::with_capacity(FITNESS_SWEEP_POINTS);
    for k in 1..=FITNESS_SWEEP_POINTS {
        // Rounded to the step grid (as a drawn delay is), at least one step.
        let tau = ((tau_max * k as f64 / FITNESS_SWEEP_POINTS as f64 / h).round() * h).max(h);
        let mut p = base.params().clone();
        p.plant.delay_s = tau;
        let s = p.check()?;
        let ev = Evaluator::new(&s, EvalOptions::default())?;
        out.push([tau, ev.fitness_of(&mut ev.workspace(), spec)]);
    }
    Ok(out)
}

/// The spectral abscissa of `spec`'s linear loop (g at the nominal offset) for plant delays
/// `k 2 tau_max / (n - 1)`, `k = 0..n`.
fn abscissa_sweep(sc: &Scenario, spec: &ControllerSpec) -> Vec<(f64, Option<f64>)> {
    let tau_max = sc.controller_knowledge.tau_max_s;
    let n = ABSCISSA_SWEEP_POINTS;
    (0..n)
        .map(|k| {
            let tau = 2.0 * tau_max * k as f64 / (n - 1) as f64;
            let a = LinearLoop::new(
                loop_gains(spec),
                LoopDelays {
                    tau_s: tau,
                    tau_max_s: tau_max,
                },
                sc.coupling.offset,
            )
            .ok()
            .and_then(|lp| spectral_abscissa(&lp, &RootOptions::default()).ok());
            (tau, a)
        })
        .collect()
}

/// `unknown-delay-fitness-vs-tau-<controller>.svg` and `unknown-delay-abscissa-vs-tau-<controller>.svg`,
/// each with its CSV in `data`.
fn sweep_figures(figs: &Path, data: &Path, study: &Study, sc: &Scenario) -> Result<(), TuneError> {
    let tau_max = sc.controller_knowledge.tau_max_s;
    for kind in ControllerKind::ALL {
        let mut fit: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        let mut abs: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for (tuned_on, per) in &study.entries {
            let Some(objs) = per.get(kind.name()) else {
                continue;
            };
            for (objective, e) in objs {
                let l = label(tuned_on, objective);
                fit.push((
                    l.clone(),
                    e.fitness_vs_tau.iter().map(|p| (p[0], p[1])).collect(),
                ));
                abs.push((
                    l,
                    e.abscissa_vs_tau
                        .iter()
                        .filter_map(|(t, a)| a.map(|a| (*t, a)))
                        .collect(),
                ));
            }
        }
        let c = kind.name();
        let up = c.to_uppercase();
        line_figure(
            figs,
            data,
            &format!("unknown-delay-fitness-vs-tau-{c}"),
            &format!("{up} winners on the unknown-delay plant: fitness against the plant delay"),
            "plant delay tau (s)",
            "fitness (log scale)",
            true,
            (0.0, tau_max),
            &fit,
        )?;
        line_figure(
            figs,
            data,
            &format!("unknown-delay-abscissa-vs-tau-{c}"),
            &format!("{up} winners: spectral abscissa of the linear loop against the plant delay"),
            "plant delay tau (s)",
            "spectral abscissa (1/s)",
            false,
            (0.0, 2.0 * tau_max),
            &abs,
        )?;
    }
    Ok(())
}

/// A figure of several curves and its CSV (`label,x,y` rows).
#[allow(
    clippy::too_many_arguments,
    reason = "a figure's names, axes and data; each a different kind"
)]
fn line_figure(
    figs: &Path,
    data: &Path,
    stem: &str,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    log_y: bool,
    x_range: (f64, f64),
    curves: &[(String, Vec<(f64, f64)>)],
) -> Result<Vec<PathBuf>, TuneError> {
    let svg = figs.join(format!("{stem}.svg"));
    let csv = data.join(format!("{stem}.csv"));
    let mut text = String::from("curve,x,y\n");
    for (l, pts) in curves {
        for (x, y) in pts {
            let _ = writeln!(text, "{l},{x},{y:e}");
        }
    }
    std::fs::write(&csv, text).map_err(|e| werr(&csv, e))?;
    let ys = || {
        curves
            .iter()
            .flat_map(|c| c.1.iter().map(|p| p.1))
            .filter(|v| v.is_finite() && (!log_y || *v > 0.0))
    };
    let lo = ys().fold(f64::INFINITY, f64::min);
    let hi = ys().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if !lo.is_finite() {
        (
            if log_y { 1e-3 } else { -1.0 },
            if log_y { 1e4 } else { 1.0 },
        )
    } else if log_y {
        (lo * 0.5, hi * 2.0)
    } else {
        let pad = 0.05 * (hi - lo).max(1e-6);
        (lo - pad, hi + pad)
    };
    let colours = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];
    let mut out = String::new();
    let mut sub = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| werr(&svg, e))?;
        let mut b = ChartBuilder::on(&root);
        b.caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70);
        macro_rules! body {
            ($chart:expr) => {{
                let mut chart = $chart.map_err(|e| werr(&svg, e))?;
                chart
                    .configure_mesh()
                    .x_desc(x_desc)
                    .y_desc(y_desc)
                    .x_label_formatter(&tick_label)
                    .y_label_formatter(&|v| {
                        if log_y {
                            format!("{v:e}")
                        } else {
                            tick_label(v)
                        }
                    })
                    .draw()
                    .map_err(|e| werr(&svg, e))?;
                for (i, (l, pts)) in curves.iter().enumerate() {
                    let mut style = CurveStyle::solid(&colours[i % colours.len()].to_rgba(), 2.0);
                    if i >= colours.len() {
                        style = style.dashed(6.0, 4.0);
                    }
                    let pts: Vec<(f64, f64)> = pts
                        .iter()
                        .map(|&(x, y)| (x, if log_y { y.max(lo) } else { y }))
                        .collect();
                    sub.draw(&mut chart, pts, &style)
                        .map_err(|e| werr(&svg, e))?
                        .label(l.clone())
                        .legend(style.legend());
                }
                chart
                    .configure_series_labels()
                    .border_style(BLACK)
                    .background_style(WHITE.mix(0.8))
                    .position(SeriesLabelPosition::UpperLeft)
                    .draw()
                    .map_err(|e| werr(&svg, e))?;
            }};
        }
        if log_y {
            body!(b.build_cartesian_2d(x_range.0..x_range.1, (lo..hi).log_scale()));
        } else {
            body!(b.build_cartesian_2d(x_range.0..x_range.1, lo..hi));
        }
        root.present().map_err(|e| werr(&svg, e))?;
    }
    sub.write(&svg, &out).map_err(|e| werr(&svg, e))?;
    Ok(vec![svg, csv])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unknown_delay_nominal_is_cable_20m() {
        let u = fixtures::load_scenario(SCENARIO).unwrap();
        let c = fixtures::load_scenario(NOMINAL_SCENARIO).unwrap();
        assert!(nominal_is_cable_20m(&u, &c));
        let t = fixtures::load_scenario("table2").unwrap();
        assert!(!nominal_is_cable_20m(&u, &t));
    }
}
