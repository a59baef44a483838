//! The reproduction's section "Beyond the reduced model" (`docs/math.md`, chapter 11, "In the
//! reproduction"): the tuned winners simulated on the two models above (4) of `tautline-planar`,
//! and the cable's tension transmission against its length.
//!
//! * The winners: the nominal winners of `table2` and `cable-20m` (RTDC, RC), each simulated on
//!   its own tuning scenario, and the robust winners of `unknown-delay` (`mean`, `worst`),
//!   simulated on that scenario's nominal realisation
//!   ([`tautline_model::scenario::Scenario::nominal`], the file's point values without drawing
//!   samples; it equals `cable-20m` in every number).
//! * Each on **planar** and **planar-cable** at the cable lengths of [`PlanarConfig`] (20 m,
//!   Table 1, and 50 m, Section 3.1's measured cable), with the tether file's segment count:
//!   the `control` crate's fitness of the x channel, the cable tension at the winch and at the
//!   UAV, the altitude excursion (Assumption 3) and the cable's sag ([`sag_m`]), beside the same
//!   winner's fitness on the reduced model (4).
//! * The transmission bench (`run::transmission`, the `tautline transmission --json` runs) over
//!   [`PlanarConfig::transmission_lengths_m`], and its figure against the paper's measured "more
//!   than 0.1 s at 50 m".
//!
//! `summary.json`: `planar.<model>.<length_m>.<scenario>.<controller>` ([`PlanarEntry`]),
//! `planar.transmission` (the command's `runs`) and `planar_setup` ([`PlanarStudySetup`]).
//! The robust winners' scenario segment is `unknown-delay:<objective>` ([`scenario_segment`]).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use rayon::prelude::*;
use tautline_control::metrics::RunEnd;
use tautline_control::{ControllerKind, EvalOptions, Evaluator};
use tautline_model::figures::{CurveStyle, SubPixelCurves, tick_label};
use tautline_model::fixtures;
use tautline_model::format::significant;
use tautline_planar::{
    CableTable, Model, PlanarRun, PlanarSetup, TetherParams, TransmissionRun, default_tether_path,
    load_tether, transmission,
};

use crate::entries::{
    ASSUMPTION3_THRESHOLD_M, DELAY_FIGURE, Event, HoverRow, MODELS, PlanarConfig, PlanarEntry,
    PlanarResults, PlanarStudy, PlanarStudySetup, PlanarWinner, RUNS_FIGURE, RobustnessEntry,
    RunKey, RunTiming, RunsFigure, TRANSMISSION_SCENARIO, TunedEntry, length_key, scenario_segment,
};
use tautline_tune::TuneError;

/// The sag of a cable shape (nodes from the winch to the UAV, m): the largest perpendicular
/// distance of a node from the chord between the two ends (0 for a straight cable or fewer than
/// three nodes; the distance from the first node when the ends coincide).
pub fn sag_m(nodes: &[[f64; 2]]) -> f64 {
    let (Some(a), Some(b)) = (nodes.first(), nodes.last()) else {
        return 0.0;
    };
    let (cx, cy) = (b[0] - a[0], b[1] - a[1]);
    let len = cx.hypot(cy);
    nodes[1..nodes.len().saturating_sub(1).max(1)]
        .iter()
        .map(|p| {
            let (dx, dy) = (p[0] - a[0], p[1] - a[1]);
            if len > 0.0 {
                (dx * cy - dy * cx).abs() / len
            } else {
                dx.hypot(dy)
            }
        })
        .fold(0.0, f64::max)
}

fn werr(path: &Path, e: impl std::fmt::Display) -> TuneError {
    TuneError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn gains(kind: ControllerKind, params: &BTreeMap<String, f64>) -> Vec<f64> {
    kind.param_names()
        .iter()
        .map(|p| params.get(*p).copied().unwrap_or(f64::NAN))
        .collect()
}

/// The reproduction's winners, in report order: `table2` and `cable-20m` nominal (each on its own
/// scenario), then `unknown-delay` `mean` and `worst` (on its nominal realisation); per scenario
/// RTDC then RC. Winners absent from `tuned` / `robust` are skipped.
pub fn winners(
    tuned: &BTreeMap<RunKey, TunedEntry>,
    robust: &BTreeMap<String, BTreeMap<String, BTreeMap<String, RobustnessEntry>>>,
) -> Result<Vec<PlanarWinner>, TuneError> {
    let mut out = Vec::new();
    for name in crate::entries::SCENARIOS {
        let sc = fixtures::load_scenario(name)?;
        for kind in ControllerKind::ALL {
            if let Some(e) = tuned.get(&RunKey::new(name, kind)) {
                out.push(PlanarWinner {
                    key: scenario_segment(name, None),
                    scenario: sc.clone(),
                    controller: kind,
                    params: gains(kind, &e.best_params),
                });
            }
        }
    }
    let unknown = crate::entries::SCENARIO;
    let nominal = fixtures::load_scenario(unknown)?.nominal();
    for objective in ["mean", "worst"] {
        for kind in ControllerKind::ALL {
            if let Some(e) = robust
                .get(unknown)
                .and_then(|m| m.get(kind.name()))
                .and_then(|m| m.get(objective))
            {
                out.push(PlanarWinner {
                    key: scenario_segment(unknown, Some(objective)),
                    scenario: nominal.clone(),
                    controller: kind,
                    params: gains(kind, &e.best_params),
                });
            }
        }
    }
    Ok(out)
}

/// Table 1's cable and the tether file's parameters at `length_m` (segments overridden by
/// `segments`).
fn tether_at(
    params: &TetherParams,
    length_m: f64,
    segments: Option<usize>,
) -> Result<tautline_planar::Tether, TuneError> {
    let mut p = params.clone();
    if let Some(n) = segments {
        p.segments = n;
    }
    Ok(p.check(length_m)?)
}

/// One closed-loop run of `w` on `model` at `length_m`, and the same winner on (4).
pub fn run_one(
    model: Model,
    length_m: f64,
    w: &PlanarWinner,
    table: CableTable,
    tether: &TetherParams,
    segments: Option<usize>,
) -> Result<(PlanarEntry, HoverRow, PlanarRun), TuneError> {
    let spec = w.controller.spec(&w.params)?;
    let t = tether_at(&tether.for_scenario(&w.scenario), length_m, segments)?;
    let setup = PlanarSetup::new(model, &w.scenario, table, t, EvalOptions::default())?;
    let run = setup.run(&spec, true)?;
    let ev = Evaluator::new(&w.scenario, EvalOptions::default())?;
    let reduced = ev.metrics(&mut ev.workspace(), &spec);
    let m = &run.metrics;
    let p = &run.planar;
    let first = run.shapes.first().map_or(0.0, |s| sag_m(&s.nodes));
    let (sag_end, sag_t) = run
        .shapes
        .last()
        .map_or((0.0, 0.0), |s| (sag_m(&s.nodes), s.t_s));
    let hv = setup.hover();
    Ok((
        PlanarEntry {
            fitness: m.fitness,
            peak_tension_winch_n: p.peak_tension_winch_n,
            peak_tension_uav_n: p.peak_tension_uav_n,
            max_altitude_excursion_m: p.max_altitude_excursion_m,
            assumption3_met: p.max_altitude_excursion_m <= ASSUMPTION3_THRESHOLD_M,
            sag_m: first,
            sag_end_m: sag_end,
            sag_end_t_s: sag_t,
            outcome: m.outcome,
            t_end_s: m.t_error_s,
            max_abs_error_m: m.max_abs_error_m,
            final_abs_error_m: m.final_abs_error_m,
            reduced_fitness: reduced.fitness,
            reduced_outcome: reduced.outcome,
            mesh: run.mesh,
        },
        HoverRow {
            x_m: hv.x_m,
            y_m: hv.y_m,
            tension_n: hv.tension_n,
            g: hv.x_m / hv.x_m.hypot(hv.y_m),
            dg_dy_per_m: hv.x_m * hv.y_m / hv.x_m.hypot(hv.y_m).powi(3),
        },
        run,
    ))
}

/// Runs the section for `winners` with `config`: the closed-loop runs and the transmission bench
/// in parallel (rayon, collected in order: the result does not depend on the thread count), and
/// the figure `planar-transmission-delay.svg` (CSV in `data`).
pub fn run(
    winners: &[PlanarWinner],
    config: &PlanarConfig,
    figs: &Path,
    data: &Path,
) -> Result<PlanarStudy, TuneError> {
    let table1 = fixtures::load_default_table1()?;
    let table = CableTable::from_table1(&table1);
    let tether_path = default_tether_path();
    let tether = load_tether(&tether_path)?;
    let segments = config.segments.unwrap_or(tether.segments);

    let t0 = Instant::now();
    let jobs: Vec<(Model, f64, &PlanarWinner)> = MODELS
        .iter()
        .flat_map(|&m| {
            config
                .lengths_m
                .iter()
                .flat_map(move |&l| winners.iter().map(move |w| (m, l, w)))
        })
        .collect();
    // The runs of the figure: planar-cable at the longest length (their records kept).
    let drawn_length = config.lengths_m.iter().copied().fold(f64::NAN, f64::max);
    let drawn = |m: Model, l: f64| m == Model::PlanarCable && l == drawn_length;
    let done: Vec<Result<_, TuneError>> = jobs
        .par_iter()
        .map(|&(m, l, w)| {
            run_one(m, l, w, table, &tether, config.segments)
                .map(|(e, h, r)| (e, h, drawn(m, l).then_some(r)))
        })
        .collect();
    let mut results = PlanarResults::default();
    let mut hover: BTreeMap<String, BTreeMap<String, BTreeMap<String, HoverRow>>> = BTreeMap::new();
    let mut kept: Vec<(String, bool, PlanarRun)> = Vec::new();
    for ((m, l, w), r) in jobs.iter().zip(done) {
        let (entry, hv, run) = r?;
        if let Some(run) = run {
            let label = format!("{} {}", w.key, w.controller.name().to_uppercase());
            kept.push((label, entry.outcome != RunEnd::Completed, run));
        }
        let lk = length_key(*l);
        results
            .models
            .entry(m.name().to_owned())
            .or_default()
            .entry(lk.clone())
            .or_default()
            .entry(w.key.clone())
            .or_default()
            .insert(w.controller.name().to_owned(), entry);
        hover
            .entry(m.name().to_owned())
            .or_default()
            .entry(lk)
            .or_default()
            .insert(w.key.clone(), hv);
    }
    let runs_wall_s = t0.elapsed().as_secs_f64();
    let runs_figure = draw_runs(figs, data, drawn_length, kept)?;

    let t1 = Instant::now();
    let sc = fixtures::load_scenario(TRANSMISSION_SCENARIO)?;
    // As `tautline transmission`: the scenario's tether section over the file.
    let sc_tether = tether.for_scenario(&sc);
    let tethers = config
        .transmission_lengths_m
        .iter()
        .map(|&l| tether_at(&sc_tether, l, config.segments))
        .collect::<Result<Vec<_>, _>>()?;
    results.transmission = tethers
        .par_iter()
        .map(|t| transmission(&sc, table, *t))
        .collect::<Result<Vec<_>, _>>()?;
    let transmission_wall_s = t1.elapsed().as_secs_f64();

    let lengths: Vec<String> = config
        .transmission_lengths_m
        .iter()
        .map(|l| length_key(*l))
        .collect();
    let mut command = format!(
        "tautline transmission --scenario {TRANSMISSION_SCENARIO} --cable-length {} --json",
        lengths.join(",")
    );
    if let Some(n) = config.segments {
        let _ = write!(command, " --segments {n}");
    }
    let paper = fixtures::load_paper_values()?;
    delay_figure(
        figs,
        data,
        &results.transmission,
        &tether,
        table,
        paper.delay_50m_cable.value,
        sc.plant.delay_s,
    )?;
    let simulated_on = winners
        .iter()
        .map(|w| {
            let name = if w.key.contains(':') {
                format!("{} (nominal realisation)", w.scenario.name)
            } else {
                w.scenario.name.clone()
            };
            (w.key.clone(), name)
        })
        .collect();
    let mut tether_overridden_by: Vec<String> = winners
        .iter()
        .map(|w| &w.scenario)
        .chain(std::iter::once(&sc))
        .filter(|s| s.tether.is_some())
        .map(|s| s.name.clone())
        .collect();
    tether_overridden_by.sort();
    tether_overridden_by.dedup();
    let fixtures_dir = fixtures::fixtures_dir();
    let tether_file = tether_path.strip_prefix(&fixtures_dir).map_or_else(
        |_| tether_path.display().to_string(),
        |p| p.display().to_string(),
    );
    Ok(PlanarStudy {
        setup: PlanarStudySetup {
            config: config.clone(),
            segments,
            tether_file,
            tether,
            tether_overridden_by,
            linear_density_kg_m: table.linear_density_kg_m,
            diameter_m: table.diameter_m,
            drag_coefficient: table.drag_coefficient,
            assumption3_threshold_m: ASSUMPTION3_THRESHOLD_M,
            min_rest_fraction: tautline_planar::CableSystem::<2>::MIN_REST_FRACTION,
            simulated_on,
            hover,
            transmission_scenario: TRANSMISSION_SCENARIO.to_owned(),
            transmission_command: command,
            runs_wall_s,
            transmission_wall_s,
            runs_figure,
        },
        results,
    })
}

/// The figure of the planar-cable runs at `length_m` (`kept`: label, failed, run): the runs that
/// failed, or every one when none did; `None` without runs.
fn draw_runs(
    figs: &Path,
    data: &Path,
    length_m: f64,
    kept: Vec<(String, bool, PlanarRun)>,
) -> Result<Option<RunsFigure>, TuneError> {
    let any_failed = kept.iter().any(|k| k.1);
    let shown: Vec<(String, &PlanarRun)> = kept
        .iter()
        .filter(|k| k.1 || !any_failed)
        .map(|k| (k.0.clone(), &k.2))
        .collect();
    if shown.is_empty() {
        return Ok(None);
    }
    let stem = format!("{RUNS_FIGURE}-{}m", length_key(length_m));
    runs_figure(figs, data, &stem, length_m, &shown)?;
    Ok(Some(RunsFigure {
        stem,
        cable_length_m: length_m,
        runs: shown.iter().map(|r| r.0.clone()).collect(),
    }))
}

/// The data of [`runs_figure`]: `<stem>.csv` (every run's time series) and `<stem>-shapes.csv`
/// (every run's recorded cable shapes), in `data`.
fn runs_data(data: &Path, stem: &str, runs: &[(String, &PlanarRun)]) -> Result<(), TuneError> {
    let csv = data.join(format!("{stem}.csv"));
    let shapes_csv = data.join(format!("{stem}-shapes.csv"));
    let mut text = String::from("run,t_s,e_m,tension_winch_n,tension_uav_n\n");
    let mut shapes = String::from("run,t_s,node,x_m,y_m\n");
    for (label, r) in runs {
        for p in &r.trace {
            let _ = writeln!(
                text,
                "{label},{},{:e},{:e},{:e}",
                p.t_s, p.e_m, p.tension_winch_n, p.tension_uav_n
            );
        }
        for sh in &r.shapes {
            for (j, q) in sh.nodes.iter().enumerate() {
                let _ = writeln!(shapes, "{label},{},{j},{:e},{:e}", sh.t_s, q[0], q[1]);
            }
        }
    }
    std::fs::write(&csv, text).map_err(|e| werr(&csv, e))?;
    std::fs::write(&shapes_csv, shapes).map_err(|e| werr(&shapes_csv, e))?;
    Ok(())
}

/// `<stem>.svg` and its CSVs (`<stem>.csv`: time series; `<stem>-shapes.csv`: the cable's
/// shapes): for each run, the position error, and the cable's tension at the winch (solid) and
/// at the UAV (faint); the first run's cable shape at the recorded instants.
fn runs_figure(
    figs: &Path,
    data: &Path,
    stem: &str,
    length_m: f64,
    runs: &[(String, &PlanarRun)],
) -> Result<(), TuneError> {
    let svg = figs.join(format!("{stem}.svg"));
    runs_data(data, stem, runs)?;

    // At most this many points a curve (the records hold one per step).
    const POINTS: usize = 3000;
    let thin = |pts: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        let stride = pts.len().div_ceil(POINTS).max(1);
        let last = pts.last().copied();
        let mut v: Vec<(f64, f64)> = pts.into_iter().step_by(stride).collect();
        if let (Some(l), Some(&e)) = (last, v.last())
            && e != l
        {
            v.push(l);
        }
        v
    };
    let span = |it: &mut dyn Iterator<Item = f64>| -> (f64, f64) {
        let (lo, hi) = it
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if lo.is_finite() && hi > lo {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        } else if lo.is_finite() {
            (lo - 1.0, lo + 1.0)
        } else {
            (0.0, 1.0)
        }
    };
    let t_hi = runs
        .iter()
        .flat_map(|r| r.1.trace.last().map(|p| p.t_s))
        .fold(1e-3, f64::max);
    let all = |f: fn(&tautline_planar::PlanarPoint) -> f64| {
        runs.iter()
            .flat_map(move |r| r.1.trace.iter().map(f))
            .collect::<Vec<f64>>()
    };
    let e_range = span(&mut all(|p| p.e_m).into_iter());
    let t_range = span(
        &mut all(|p| p.tension_winch_n)
            .into_iter()
            .chain(all(|p| p.tension_uav_n))
            .chain([0.0]),
    );
    let first = runs[0].1;
    let xs = span(
        &mut first
            .shapes
            .iter()
            .flat_map(|s| s.nodes.iter().map(|q| q[0])),
    );
    let ys = span(
        &mut first
            .shapes
            .iter()
            .flat_map(|s| s.nodes.iter().map(|q| q[1])),
    );

    let len = length_key(length_m);
    let mut errors = Vec::new();
    let mut tensions = Vec::new();
    for (i, (label, r)) in runs.iter().enumerate() {
        let c = Palette99::pick(i).to_rgba();
        let series = |f: fn(&tautline_planar::PlanarPoint) -> f64| {
            thin(r.trace.iter().map(|p| (p.t_s, f(p))).collect())
        };
        errors.push((
            Some(label.clone()),
            series(|p| p.e_m),
            CurveStyle::solid(&c, 1.5),
        ));
        tensions.push((
            Some(format!("{label}: winch")),
            series(|p| p.tension_winch_n),
            CurveStyle::solid(&c, 1.5),
        ));
        tensions.push((
            None,
            series(|p| p.tension_uav_n),
            CurveStyle::solid(&c.mix(0.4), 1.0),
        ));
    }
    let shape_curves: Vec<PanelCurve> = first
        .shapes
        .iter()
        .enumerate()
        .map(|(k, sh)| {
            (
                Some(format!("t = {} s", significant(sh.t_s, 3))),
                sh.nodes.iter().map(|q| (q[0], q[1])).collect(),
                CurveStyle::solid(&Palette99::pick(k).to_rgba(), 1.5),
            )
        })
        .collect();
    let mut out = String::new();
    let mut sub = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut out, (1000, 1250)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| werr(&svg, e))?;
        let panels = root.split_evenly((3, 1));
        let e = |e: &dyn std::fmt::Display| werr(&svg, e);
        panel(
            &panels[0],
            &mut sub,
            &format!("planar-cable runs at {len} m: position error"),
            ("t (s)", "e (m)"),
            ((0.0, t_hi), e_range),
            &errors,
            SeriesLabelPosition::UpperRight,
        )
        .map_err(|x| e(&x))?;
        panel(
            &panels[1],
            &mut sub,
            "cable tension: winch end (solid), UAV end (faint)",
            ("t (s)", "T (N)"),
            ((0.0, t_hi), t_range),
            &tensions,
            SeriesLabelPosition::UpperRight,
        )
        .map_err(|x| e(&x))?;
        panel(
            &panels[2],
            &mut sub,
            &format!("cable shape of {}", runs[0].0),
            ("x (m)", "y (m)"),
            (xs, ys),
            &shape_curves,
            SeriesLabelPosition::UpperLeft,
        )
        .map_err(|x| e(&x))?;
        root.present().map_err(|x| e(&x))?;
    }
    sub.write(&svg, &out).map_err(|e| werr(&svg, e))?;
    Ok(())
}

/// The section as the reproduction runs it: the winners of `tuned` and `robust`, the
/// [`PlanarConfig::reproduction`] set-up; its wall time is appended to `timings` (`planar.runs`,
/// `planar.transmission`; `evaluations` counts the simulations).
pub fn study(
    tuned: &BTreeMap<RunKey, TunedEntry>,
    robust: &BTreeMap<String, BTreeMap<String, BTreeMap<String, RobustnessEntry>>>,
    figs: &Path,
    data: &Path,
    timings: &mut Vec<RunTiming>,
    on_event: &mut dyn FnMut(Event<'_>),
) -> Result<PlanarStudy, TuneError> {
    on_event(Event::Stage("beyond the reduced model: planar runs"));
    let ws = winners(tuned, robust)?;
    let config = PlanarConfig::reproduction();
    let st = run(&ws, &config, figs, data)?;
    let n_runs = (MODELS.len() * config.lengths_m.len() * ws.len()) as u64;
    let n_tr = st.results.transmission.len() as u64;
    for (label, wall, n) in [
        ("planar.runs", st.setup.runs_wall_s, n_runs),
        ("planar.transmission", st.setup.transmission_wall_s, n_tr),
    ] {
        timings.push(RunTiming {
            label: label.to_owned(),
            wall_s: wall,
            evaluations: n,
            evals_per_s: if wall > 0.0 { n as f64 / wall } else { 0.0 },
        });
    }
    Ok(st)
}

/// One curve of a figure: label, points, style.
type Curve = (String, Vec<(f64, f64)>, CurveStyle);

/// The transmission figure's data: one row per length, every reading of the bench.
fn transmission_csv(runs: &[TransmissionRun], wave: impl Fn(f64) -> f64) -> String {
    let mut text = String::from(
        "cable_length_m,mean_tension_n,dead_time_s,fopdt_dead_time_s,fopdt_time_constant_s,fopdt_gain,axial_wave_s,\
         delay_50_s,peak_over_step,low_after_front_over_step,ringing_period_s,winch_loaded_period_s,\
         quarter_wave_period_s,damping_ratio,fopdt_rms_error,fopdt_max_error,uav_force_n,xcorr_delay_s\n",
    );
    for r in runs {
        let g = &r.ringing;
        let _ = writeln!(
            text,
            "{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
            r.cable_length_m,
            r.mean_tension_n,
            r.dead_time_s,
            r.fopdt.dead_time_s,
            r.fopdt.time_constant_s,
            r.fopdt.gain,
            wave(r.cable_length_m),
            r.delay_50_s,
            g.peak_over_step,
            g.low_after_front_over_step,
            g.period_s,
            r.winch_loaded_period_s,
            r.quarter_wave_period_s,
            g.damping_ratio,
            r.fopdt.rms_error,
            r.fopdt.max_error,
            r.uav_force_n,
            r.xcorr_delay_s,
        );
    }
    text
}

/// `planar-transmission-delay.svg` and its CSV: the dead time to 10 % and the FOPDT dead time
/// against the cable length, the axial wave's `L sqrt(mu / EA)`, the scenario's input delay as a
/// horizontal line and the paper's measured lower bound at 50 m as a marked point.
fn delay_figure(
    figs: &Path,
    data: &Path,
    runs: &[TransmissionRun],
    tether: &TetherParams,
    table: CableTable,
    paper_delay_s: f64,
    model_delay_s: f64,
) -> Result<Vec<PathBuf>, TuneError> {
    let svg = figs.join(format!("{DELAY_FIGURE}.svg"));
    let csv = data.join(format!("{DELAY_FIGURE}.csv"));
    let wave = |l: f64| l * (table.linear_density_kg_m / tether.axial_stiffness_n).sqrt();
    std::fs::write(&csv, transmission_csv(runs, wave)).map_err(|e| werr(&csv, e))?;
    let x_hi = runs
        .iter()
        .map(|r| r.cable_length_m)
        .fold(100.0_f64, f64::max)
        * 1.02;
    let y_hi = runs
        .iter()
        .flat_map(|r| [r.dead_time_s, r.fopdt.dead_time_s])
        .filter(|v| v.is_finite())
        .fold(paper_delay_s.max(model_delay_s), f64::max)
        * 1.25;
    let mut out = String::new();
    let mut sub = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| werr(&svg, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Winch-to-UAV tension delay of the lumped elastic cable against its length",
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..x_hi, 0.0..y_hi)
            .map_err(|e| werr(&svg, e))?;
        chart
            .configure_mesh()
            .x_desc("cable length L (m)")
            .y_desc("delay (s)")
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .draw()
            .map_err(|e| werr(&svg, e))?;
        let curves: [Curve; 4] = [
            (
                "cable: dead time to 10 % of a winch step".to_owned(),
                runs.iter()
                    .map(|r| (r.cable_length_m, r.dead_time_s))
                    .collect(),
                CurveStyle::solid(&BLUE, 2.0),
            ),
            (
                "cable: FOPDT dead time".to_owned(),
                runs.iter()
                    .map(|r| (r.cable_length_m, r.fopdt.dead_time_s))
                    .collect(),
                CurveStyle::solid(&RED, 2.0),
            ),
            (
                format!(
                    "axial wave L sqrt(mu/EA), EA = {} N",
                    significant(tether.axial_stiffness_n, 3)
                ),
                vec![(0.0, 0.0), (x_hi, wave(x_hi))],
                CurveStyle::solid(&BLACK, 1.0).dashed(3.0, 3.0),
            ),
            (
                format!(
                    "model input delay tau = {} s (cable-20m)",
                    significant(model_delay_s, 3)
                ),
                vec![(0.0, model_delay_s), (x_hi, model_delay_s)],
                CurveStyle::solid(&MAGENTA, 1.5).dashed(8.0, 4.0),
            ),
        ];
        for (l, pts, style) in &curves {
            sub.draw(&mut chart, pts.iter().copied(), style)
                .map_err(|e| werr(&svg, e))?
                .label(l.clone())
                .legend(style.legend());
        }
        let mark = RGBColor(0, 120, 0);
        let font = ("sans-serif", 13)
            .into_font()
            .color(&mark)
            .pos(Pos::new(HPos::Left, VPos::Bottom));
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((50.0, paper_delay_s))
                    + TriangleMarker::new((0, 0), 8, mark.filled())
                    + Text::new(
                        format!(
                            "paper (Section 3.1): more than {} s at 50 m",
                            significant(paper_delay_s, 3)
                        ),
                        (10, -8),
                        font,
                    ),
            ))
            .map_err(|e| werr(&svg, e))?
            .label(format!(
                "paper's measurement: > {} s at 50 m (a lower bound)",
                significant(paper_delay_s, 3)
            ))
            .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, mark.filled()));
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .position(SeriesLabelPosition::MiddleLeft)
            .draw()
            .map_err(|e| werr(&svg, e))?;
        root.present().map_err(|e| werr(&svg, e))?;
    }
    sub.write(&svg, &out).map_err(|e| werr(&svg, e))?;
    Ok(vec![svg, csv])
}

/// A curve of a panel: its legend label (none: no legend entry), points and style.
type PanelCurve = (Option<String>, Vec<(f64, f64)>, CurveStyle);

/// One panel of [`runs_figure`]: axes over `((x_lo, x_hi), (y_lo, y_hi))`, the curves, the legend.
fn panel(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    sub: &mut SubPixelCurves,
    caption: &str,
    (xd, yd): (&str, &str),
    ((x0, x1), (y0, y1)): ((f64, f64), (f64, f64)),
    curves: &[PanelCurve],
    legend: SeriesLabelPosition,
) -> Result<(), String> {
    let err = |e: &dyn std::fmt::Debug| format!("{e:?}");
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .draw()
        .map_err(|e| err(&e))?;
    for (label, pts, style) in curves {
        let drawn = sub
            .draw(&mut chart, pts.iter().copied(), style)
            .map_err(|e| err(&e))?;
        if let Some(l) = label {
            drawn.label(l.clone()).legend(style.legend());
        }
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .position(legend)
        .draw()
        .map_err(|e| err(&e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sag_is_the_largest_distance_from_the_chord() {
        // A straight cable has none, whatever its direction.
        assert_eq!(sag_m(&[[0.0, 0.0], [16.0, 12.0]]), 0.0);
        assert!(sag_m(&[[0.0, 0.0], [8.0, 6.0], [16.0, 12.0]]).abs() < 1e-12);
        // A node 1 m below the middle of a horizontal chord.
        assert_eq!(sag_m(&[[0.0, 0.0], [5.0, -1.0], [10.0, 0.0]]), 1.0);
        // The largest of several; the chord from (0, 0) to (3, 4) has length 5, and (4, -3) is
        // perpendicular to it at distance 5 from the origin.
        let s = sag_m(&[[0.0, 0.0], [0.8, 0.0], [4.0, -3.0], [3.0, 4.0]]);
        assert!((s - 5.0).abs() < 1e-12, "{s}");
        // A parabola y = 4 h (x/L)(x/L - 1) sampled finely: the sag tends to h.
        let n = 200;
        let pts: Vec<[f64; 2]> = (0..=n)
            .map(|i| {
                let x = i as f64 / n as f64;
                [10.0 * x, 4.0 * 0.3 * x * (x - 1.0)]
            })
            .collect();
        assert!((sag_m(&pts) - 0.3).abs() < 1e-12);
        // Degenerate inputs.
        assert_eq!(sag_m(&[]), 0.0);
        assert_eq!(sag_m(&[[1.0, 2.0]]), 0.0);
    }

    #[test]
    fn keys_are_spelled_as_the_contract_says() {
        assert_eq!(length_key(20.0), "20");
        assert_eq!(length_key(50.0), "50");
        assert_eq!(length_key(12.5), "12.5");
        assert_eq!(scenario_segment("cable-20m", None), "cable-20m");
        assert_eq!(
            scenario_segment("unknown-delay", Some("worst")),
            "unknown-delay:worst"
        );
        assert_eq!(Model::PlanarCable.name(), "planar-cable");
        let c = PlanarConfig::reproduction();
        assert_eq!(c.lengths_m, vec![20.0, 50.0]);
        assert_eq!(c.transmission_lengths_m.len(), 10);
        assert_eq!(c.transmission_lengths_m.last(), Some(&100.0));
    }
}
