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
use serde::Serialize;
use tautline_control::{ControllerKind, ControllerSpec, EvalOptions, Evaluator};
use tautline_hho::{IterState, Parallelism};
use tautline_model::figures::{CurveStyle, SubPixelCurves, tick_label};
use tautline_model::fixtures;
use tautline_model::format::shell_word;
use tautline_model::scenario::Scenario;
use tautline_stability::certificate::{Certificate, CertificateOptions, certify};
use tautline_stability::{CertificateBox, LinearLoop, LoopDelays, RootOptions, spectral_abscissa};

use crate::TuneError;
use crate::objective::{StabilityConstraint, linear_loop, loop_gains};
use crate::reproduce::Event;
use crate::robust::{MonteCarloReport, Quantiles, WorstSample, monte_carlo_many, summarise};
use crate::robust_tuning::{Aggregate, sample_evaluators, uncertainty_box};
use crate::run::{Optimizer, TuningConfig, TuningResult, tune_robust};
use crate::summary::{ReproduceConfig, RunKey, RunTiming, TunedEntry};

/// The scenario of the study.
pub const SCENARIO: &str = "unknown-delay";

/// The scenario whose winners are the study's nominal ones.
pub const NOMINAL_SCENARIO: &str = "cable-20m";

/// Points of the nonlinear delay sweep over `(0, tau_max]`.
const FITNESS_SWEEP_POINTS: usize = 40;

/// Points of the linear delay sweep over `[0, 2 tau_max]`.
const ABSCISSA_SWEEP_POINTS: usize = 41;

/// The settings of the study (in `summary.json` as `robustness_setup`).
#[derive(Debug, Clone, Serialize)]
pub struct StudySetup {
    /// The scenario.
    pub scenario: String,
    /// The box of the certificate and of the robust constraint's grid.
    pub region: CertificateBox,
    /// Monte Carlo samples per winner.
    pub mc_samples: u64,
    /// The seed of every draw.
    pub seed: u64,
    /// Samples `M` of the robust objectives.
    pub objective_samples: usize,
    /// Population and iterations of the robust tunings.
    pub population: usize,
    /// Iterations of the robust tunings.
    pub iterations: usize,
}

/// A robust tuning's record.
#[derive(Debug, Clone, Serialize)]
pub struct RobustRun {
    /// The best aggregate cost.
    pub best_cost: f64,
    /// Evaluations (candidates, each over up to `M` samples).
    pub evaluations: u64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// One winner under the unknown delay (`summary.json`:
/// `robustness.<scenario>.<controller>.<objective>`).
#[derive(Debug, Clone, Serialize)]
pub struct RobustnessEntry {
    /// The gains.
    pub best_params: BTreeMap<String, f64>,
    /// The robust tuning that found them (`None` for the nominal winners, tuned elsewhere).
    pub tuning: Option<RobustRun>,
    /// Monte Carlo samples.
    pub samples: u64,
    /// Fraction of samples that left the error bound.
    pub failure_probability: f64,
    /// Its 95 % Wilson interval.
    pub failure_ci95: [f64; 2],
    /// The fitness over the samples.
    pub fitness_quantiles: Option<Quantiles>,
    /// The peak commanded tension (N).
    pub peak_tension_n_quantiles: Option<Quantiles>,
    /// Settling time to 0.1 m (s).
    pub settle_time_s_quantiles: Option<Quantiles>,
    /// The worst sample and its replay command.
    pub worst_sample: Option<WorstSample>,
    /// The certificate over the uncertainty box.
    pub certificate: Certificate,
    /// `[tau_s, fitness]` on the nominal nonlinear loop over `(0, tau_max]`.
    pub fitness_vs_tau: Vec<[f64; 2]>,
    /// `[tau_s, spectral abscissa (1/s)]` of the linear loop over `[0, 2 tau_max]` (`None` where
    /// the roots could not be computed).
    pub abscissa_vs_tau: Vec<(f64, Option<f64>)>,
}

/// The study's result.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    /// Its settings.
    pub setup: StudySetup,
    /// `<scenario tuned on>` -> `<controller>` -> `<objective>` -> entry.
    pub entries: BTreeMap<String, BTreeMap<String, BTreeMap<String, RobustnessEntry>>>,
}

/// A winner to evaluate: where it was tuned, its controller, objective, gains and robust run.
type Winner = (String, ControllerKind, String, Vec<f64>, Option<RobustRun>);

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
    let setup = StudySetup {
        scenario: SCENARIO.to_owned(),
        region,
        mc_samples,
        seed,
        objective_samples: m,
        population,
        iterations,
    };

    let mut winners: Vec<Winner> = Vec::new();
    for name in ["table2", NOMINAL_SCENARIO] {
        for kind in ControllerKind::ALL {
            if let Some(e) = tuned.get(&RunKey::new(name, kind)) {
                let x: Vec<f64> = kind
                    .param_names()
                    .iter()
                    .map(|p| e.best_params.get(*p).copied().unwrap_or(f64::NAN))
                    .collect();
                winners.push((name.to_owned(), kind, "nominal".to_owned(), x, None));
            }
        }
    }
    on_event(Event::Stage(
        "unknown delay: drawing the objective's samples",
    ));
    let nominal_ev = Evaluator::new(&sc.nominal(), EvalOptions::default())?;
    let samples = sample_evaluators(&sc, m, seed)?;
    for kind in ControllerKind::ALL {
        for agg in [Aggregate::Mean, Aggregate::Worst] {
            let c = TuningConfig {
                controller: kind,
                optimizer: Optimizer::Hho,
                population,
                iterations,
                seed,
                max_evals: None,
                guub_weight: 0.0,
                stability: StabilityConstraint::of_scenario(&sc, cfg.constraint_nodes),
                parallelism: Parallelism::Rayon,
                lanes: cfg.lanes,
            };
            let label = format!("{SCENARIO}.{}.hho.{}", kind.name(), agg.name());
            on_event(Event::RunStarted(&label, iterations));
            let r: TuningResult = tune_robust(
                &sc,
                &nominal_ev,
                &samples,
                agg,
                &c,
                &mut |st: &IterState<'_>| on_event(Event::Iteration(st.iter, st.best_cost)),
            )?;
            on_event(Event::RunFinished(&label, r.best_cost));
            timings.push(RunTiming {
                label,
                wall_s: r.wall_s,
                evaluations: r.evaluations,
                evals_per_s: r.evals_per_s,
            });
            winners.push((
                SCENARIO.to_owned(),
                kind,
                agg.name(),
                r.best_position.clone(),
                Some(RobustRun {
                    best_cost: r.best_cost,
                    evaluations: r.evaluations,
                    wall_s: r.wall_s,
                }),
            ));
        }
    }

    let mut entries: BTreeMap<String, BTreeMap<String, BTreeMap<String, RobustnessEntry>>> =
        BTreeMap::new();
    on_event(Event::Stage(
        "unknown delay: Monte Carlo of the winners (one set of samples)",
    ));
    let specs = winners
        .iter()
        .map(|(_, kind, _, x, _)| kind.spec(x))
        .collect::<Result<Vec<_>, _>>()?;
    let all_results = monte_carlo_many(&sc, &specs, mc_samples, seed)?;
    for (((tuned_on, kind, objective, x, run), spec), results) in
        winners.into_iter().zip(specs).zip(all_results)
    {
        on_event(Event::Stage(
            "unknown delay: certificate and sweeps of a winner",
        ));
        let params: Vec<String> = x.iter().map(|v| v.to_string()).collect();
        let params = params.join(",");
        let replay = |k: u64| {
            format!(
                "tautline simulate --scenario {SCENARIO} --controller {} --params {} --sample {k} --seed {seed}",
                kind.name(),
                shell_word(&params)
            )
        };
        let rep: MonteCarloReport = summarise(&results, seed, replay);
        let lp = linear_loop(&sc, &spec)?;
        let cert = certify(&lp, &region, &CertificateOptions::default())?;
        let entry = RobustnessEntry {
            best_params: kind
                .param_names()
                .iter()
                .zip(&x)
                .map(|(n, v)| (n.to_string(), *v))
                .collect(),
            tuning: run,
            samples: rep.samples,
            failure_probability: rep.failure_probability,
            failure_ci95: rep.failure_ci95,
            fitness_quantiles: rep.fitness_quantiles,
            peak_tension_n_quantiles: rep.peak_tension_n_quantiles,
            settle_time_s_quantiles: rep.settle_time_s_quantiles,
            worst_sample: rep.worst_sample,
            certificate: cert.certificate,
            fitness_vs_tau: fitness_sweep(&sc, &spec)?,
            abscissa_vs_tau: abscissa_sweep(&sc, &spec),
        };
        entries
            .entry(tuned_on)
            .or_default()
            .entry(kind.name().to_owned())
            .or_default()
            .insert(objective, entry);
    }
    let study = Study { setup, entries };
    on_event(Event::Stage("unknown delay: figures"));
    sweep_figures(figs, data, &study, &sc)?;
    Ok((study, sc))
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

/// The label of a winner in figures and tables (`cable-20m nominal`, `unknown-delay mean`).
pub fn label(tuned_on: &str, objective: &str) -> String {
    format!("{tuned_on} {objective}")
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
