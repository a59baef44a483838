//! `tautline simulate`: the closed loop of Sections 3-4 (RTDC or RC on the design model (4) with
//! its unknown input delay), its metrics, and Figures 7-9.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context as _, anyhow};
use serde::Serialize;
use tautline_control::metrics::RunEnd;
use tautline_control::{
    ControllerKind, ControllerSpec, EvalOptions, Evaluator, Metrics, check_memory_budget, figures,
};
use tautline_model::error::shown;
use tautline_model::fixtures;
use tautline_model::format::significant;
use tautline_model::scenario::Scenario;
use tautline_planar::{Model, PlanarMetrics, PlanarSetup};

use super::{CmdError, CmdResult, bad, output};

/// Options of `tautline simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario name in fixtures/scenarios (e.g. table2, cable-20m) or a path to a JSON file.
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: String,
    /// Controller: rtdc or rc. Repeat together with --params to overlay several runs.
    #[arg(long, value_name = "rtdc|rc", required = true)]
    pub controller: Vec<String>,
    /// Gains, comma separated: rtdc alpha,beta,gamma,k; rc kp,ki,kd,k1,k2. One per --controller.
    #[arg(
        long,
        value_name = "A,B,C,...",
        required = true,
        allow_hyphen_values = true
    )]
    pub params: Vec<String>,
    /// Initial position x(0) in m (default: the scenario's).
    #[arg(long, value_name = "M", allow_hyphen_values = true)]
    pub x0: Option<f64>,
    /// Sampled-data controller with this period in s (zero-order hold; a whole number of steps).
    #[arg(long, value_name = "PERIOD", allow_hyphen_values = true)]
    pub sampled: Option<f64>,
    /// Run sample K of the scenario's `uncertainty` section instead of its nominal values (the
    /// replay of a `tautline robustness` sample).
    #[arg(long, value_name = "K")]
    pub sample: Option<u64>,
    /// The seed of --sample (default: the scenario's `tuning.seed`).
    #[arg(long, value_name = "S", requires = "sample")]
    pub seed: Option<u64>,
    /// Write trajectory.csv and figure7/8/9.svg into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the metrics as JSON (one object for one run, {"runs": [...]} for several).
    #[arg(long)]
    pub json: bool,
    /// The plant: reduced (eq. (4), g prescribed; the default), planar (eq. (3) with a straight
    /// massless cable, g emerging) or planar-cable (eq. (3) on the lumped-mass elastic cable).
    #[arg(
        long,
        value_name = "reduced|planar|planar-cable",
        default_value = "reduced"
    )]
    pub model: String,
    /// Segments of the planar-cable's cable (default: the tether file's).
    #[arg(long, value_name = "N")]
    pub segments: Option<usize>,
    /// Unstretched cable length in m for planar and planar-cable (default: Table 1's 20 m).
    #[arg(long, value_name = "L", allow_hyphen_values = true)]
    pub cable_length: Option<f64>,
    /// The tether file of planar and planar-cable (default: fixtures/planar/tether.json);
    /// the scenario's optional `tether` section overrides it field by field, --segments and
    /// --cable-length override both.
    #[arg(long, value_name = "FILE")]
    pub tether: Option<PathBuf>,
}

/// One run as printed by `--json`: the controller, its gains, and every metric at top level.
#[derive(Debug, Serialize)]
struct RunReport<'a> {
    scenario: &'a str,
    controller: &'static str,
    params: Vec<f64>,
    param_names: &'static [&'static str],
    model: &'static str,
    sampling_period_s: Option<f64>,
    tau_s: f64,
    tau_max_s: f64,
    cable_limit: &'static str,
    #[serde(flatten)]
    metrics: Metrics,
    /// planar and planar-cable only: `max_altitude_excursion_m`, `peak_tension_winch_n`,
    /// `peak_tension_uav_n`.
    #[serde(flatten)]
    planar: Option<PlanarMetrics>,
}

/// Refuses the cable flags that do not apply to `model` (exit 2 naming the flag).
fn check_model_flags(args: &Args, model: Model) -> Result<(), CmdError> {
    if model == Model::Reduced {
        for (flag, given) in [
            ("--segments", args.segments.is_some()),
            ("--cable-length", args.cable_length.is_some()),
            ("--tether", args.tether.is_some()),
        ] {
            if given {
                return Err(bad(anyhow!(
                    "{flag} applies to --model planar or planar-cable, not reduced"
                )));
            }
        }
    }
    if model == Model::Planar && args.segments.is_some() {
        return Err(bad(anyhow!(
            "--segments applies to --model planar-cable (the planar cable is straight and massless)"
        )));
    }
    Ok(())
}

/// One controller per `--controller`/`--params` pair, in the order given.
fn parse_specs(args: &Args) -> Result<Vec<ControllerSpec>, CmdError> {
    if args.controller.len() != args.params.len() {
        return Err(bad(anyhow!(
            "got {} --controller and {} --params: give one --params list per --controller",
            args.controller.len(),
            args.params.len()
        )));
    }
    let mut specs: Vec<ControllerSpec> = Vec::new();
    for (c, p) in args.controller.iter().zip(&args.params) {
        let kind = ControllerKind::parse(c).map_err(bad)?;
        specs.push(kind.parse_params(p).map_err(bad)?);
    }
    Ok(specs)
}

/// The scenario of `--scenario`, or its sample `--sample` drawn with `--seed`.
fn load_scenario(args: &Args) -> Result<Scenario, CmdError> {
    // Display only: the fixture error already names the file, field and value.
    let scenario = fixtures::load_scenario(&args.scenario).map_err(|e| bad(anyhow!("{e}")))?;
    let Some(k) = args.sample else {
        return Ok(scenario);
    };
    let seed = args.seed.unwrap_or(scenario.tuning.seed);
    if scenario.uncertainty().is_none() {
        return Err(bad(anyhow!(
            "--sample {k}: scenario {} has no uncertainty section to draw from",
            scenario.name
        )));
    }
    scenario
        .sample(k, seed)
        .with_context(|| format!("--sample {k} --seed {seed}"))
        .map_err(CmdError::BadInput)
}

/// The evaluator of `scenario` under `options`; a failed set-up names the scenario and the flags
/// that change it.
fn evaluator(
    args: &Args,
    scenario: &Scenario,
    options: EvalOptions,
) -> Result<Evaluator, CmdError> {
    let flags: String = [
        args.sampled.map(|p| format!("--sampled {}", shown(p))),
        args.x0.map(|x| format!("--x0 {}", shown(x))),
    ]
    .into_iter()
    .flatten()
    .collect::<Vec<_>>()
    .join(" ");
    Evaluator::new(scenario, options)
        .with_context(|| {
            if flags.is_empty() {
                format!("scenario {}", scenario.name)
            } else {
                format!("scenario {} with {flags}", scenario.name)
            }
        })
        .map_err(CmdError::BadInput)
}

/// Each run's controller and metrics, in the order given.
type Runs = Vec<(ControllerSpec, Metrics)>;

/// The runs on the reduced model and the files written: with `--out` the trajectories and the
/// figures, else the metrics alone (no per-step table).
fn reduced_runs(
    args: &Args,
    ev: &Evaluator,
    specs: &[ControllerSpec],
) -> Result<(Runs, Vec<PathBuf>), CmdError> {
    let mut ws = ev.workspace();
    let Some(dir) = &args.out else {
        let runs = specs.iter().map(|s| (*s, ev.metrics(&mut ws, s))).collect();
        return Ok((runs, Vec::new()));
    };
    let traces: Vec<_> = specs.iter().map(|s| ev.trajectory(&mut ws, s)).collect();
    let staging = output::Staging::new(dir)?;
    let files =
        figures::write_all(staging.path(), ev, &traces).map_err(|e| CmdError::Failed(e.into()))?;
    let written = staging.commit(&files)?;
    Ok((
        traces.iter().map(|t| (t.spec, t.metrics)).collect(),
        written,
    ))
}

/// The report of one run on the reduced model (the planar models change what they add).
fn reduced_report<'a>(
    args: &Args,
    scenario: &'a Scenario,
    sampled: bool,
    spec: &ControllerSpec,
    metrics: &Metrics,
) -> RunReport<'a> {
    RunReport {
        scenario: &scenario.name,
        controller: spec.kind().name(),
        params: spec.values(),
        param_names: spec.kind().param_names(),
        model: if sampled { "sampled" } else { "continuous" },
        sampling_period_s: args.sampled,
        tau_s: scenario.plant.delay_s,
        tau_max_s: scenario.controller_knowledge.tau_max_s,
        cable_limit: if scenario.input_bounds_m_s2().is_some() {
            "limited"
        } else {
            "unlimited"
        },
        metrics: *metrics,
        planar: None,
    }
}

/// Prints the `--json` output: one object for one run, `{"runs": [...]}` for several.
fn print_json(stdout: &mut impl std::io::Write, reports: &[RunReport<'_>]) -> CmdResult {
    let text = if reports.len() == 1 {
        serde_json::to_string_pretty(&reports[0])
    } else {
        serde_json::to_string_pretty(&serde_json::json!({ "runs": reports }))
    }
    .context("serialising the metrics")
    .map_err(CmdError::Failed)?;
    writeln!(stdout, "{text}").map_err(stdout_error)?;
    Ok(())
}

/// A failed write to stdout.
fn stdout_error(e: std::io::Error) -> CmdError {
    CmdError::Failed(anyhow!(e).context("writing to stdout"))
}

/// The text summary of one run on the reduced model.
fn run_lines(r: &RunReport<'_>) -> [String; 6] {
    let opt = |x: Option<f64>| x.map_or("-".to_owned(), |v| format!("{v:.3}"));
    // "at 1.234 s (max |e| after 0.050 m)", or "not settled".
    let settling = |t: Option<f64>, after: Option<f64>| match t {
        Some(t) => format!("at {t:.3} s (max |e| after {} m)", opt(after)),
        None => "not settled".to_owned(),
    };
    let m = &r.metrics;
    let label = format!(
        "{}({})",
        r.controller,
        r.params
            .iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(",")
    );
    [
        format!(
            "{label} on {} ({} model, tau = {} s, tau_max = {} s, cable {}):",
            r.scenario, r.model, r.tau_s, r.tau_max_s, r.cable_limit
        ),
        format!(
            "  outcome: {}; fitness {} (sum part {})",
            outcome(m),
            significant(m.fitness, 6),
            significant(m.fitness_sum, 6)
        ),
        format!("  ITSE {:.6} m^2 s^2, IAE {:.6} m s", m.itse, m.iae),
        format!(
            "  settling to 0.1 m: {}; to 0.01 m: {}",
            settling(m.settling_time_0p1_s, m.max_abs_error_after_settling_0p1_m),
            settling(
                m.settling_time_0p01_s,
                m.max_abs_error_after_settling_0p01_m
            ),
        ),
        format!(
            "  max |e| second half {}, overall {:.4} m, final {} m",
            m.steady_state_max_abs_error_m
                .map_or("- (the run did not complete)".to_owned(), |v| format!(
                    "{v:.3} m"
                )),
            m.max_abs_error_m,
            significant(m.final_abs_error_m, 4)
        ),
        format!(
            "  tension peak {:.2} N, min {:.2} N, mean {:.2} N; slack {:.3} s, at limit {:.3} s",
            m.peak_tension_n, m.min_tension_n, m.mean_tension_n, m.time_slack_s, m.time_at_limit_s
        ),
    ]
}

/// How the run ended, in words.
fn outcome(m: &Metrics) -> String {
    match m.outcome {
        RunEnd::Completed => "completed the horizon".to_owned(),
        RunEnd::ErrorBound => format!(
            "failed: |e| left the error bound{}",
            m.diverged_at_s
                .map_or(String::new(), |t| format!(" at t = {t:.3} s"))
        ),
        RunEnd::Diverged => format!(
            "diverged{}",
            m.diverged_at_s
                .map_or(String::new(), |t| format!(" at t = {t:.3} s"))
        ),
    }
}

/// Runs the subcommand. Every input is read and validated before anything is simulated or written.
pub fn run(args: Args) -> CmdResult {
    let model = Model::parse(&args.model).map_err(bad)?;
    check_model_flags(&args, model)?;
    let specs = parse_specs(&args)?;
    let scenario = load_scenario(&args)?;
    let options = EvalOptions {
        sampling_period_s: args.sampled,
        x0_m: args.x0,
    };
    if args.out.is_some() {
        // The trajectories (and their CSV) are recorded only for the files: check, before the
        // evaluator tabulates anything, that they fit the memory budget with the tables.
        check_memory_budget(scenario.n_steps(), specs.len())
            .with_context(|| format!("scenario {} with --out", scenario.name))
            .map_err(CmdError::BadInput)?;
    }
    let ev = evaluator(&args, &scenario, options)?;
    if let Some(dir) = &args.out {
        output::check_out_dir(dir)?;
    }
    if model != Model::Reduced {
        let setup = super::transmission::planar_setup(
            model,
            &scenario,
            options,
            args.tether.as_deref(),
            args.cable_length,
            args.segments,
        )?;
        return run_planar(&args, &scenario, &setup, &specs, ev.is_sampled());
    }

    let (runs, written) = reduced_runs(&args, &ev, &specs)?;
    let reports: Vec<RunReport<'_>> = runs
        .iter()
        .map(|(spec, metrics)| reduced_report(&args, &scenario, ev.is_sampled(), spec, metrics))
        .collect();

    let mut stdout = std::io::stdout().lock();
    if args.json {
        return print_json(&mut stdout, &reports);
    }
    for r in &reports {
        for line in run_lines(r) {
            writeln!(stdout, "{line}").map_err(stdout_error)?;
        }
    }
    for p in &written {
        writeln!(stdout, "wrote {}", p.display()).map_err(stdout_error)?;
    }
    Ok(())
}

/// `--model planar|planar-cable`: the same controllers on eq. (3); the same report with the
/// planar keys, and the planar files.
fn run_planar(
    args: &Args,
    scenario: &Scenario,
    setup: &PlanarSetup,
    specs: &[ControllerSpec],
    sampled: bool,
) -> CmdResult {
    let record = args.out.is_some();
    let mut runs = Vec::with_capacity(specs.len());
    for s in specs {
        runs.push(setup.run(s, record).map_err(|e| {
            CmdError::BadInput(anyhow!(e).context(format!("scenario {}", scenario.name)))
        })?);
    }
    let mut written = Vec::new();
    if let Some(dir) = &args.out {
        let staging = output::Staging::new(dir)?;
        let files = tautline_planar::figures::write_all(
            staging.path(),
            &scenario.name,
            setup.model(),
            &runs,
        )
        .map_err(|e| CmdError::Failed(e.into()))?;
        written = staging.commit(&files)?;
    }
    let reports: Vec<RunReport<'_>> = runs
        .iter()
        .map(|r| RunReport {
            model: if sampled || setup.model() == Model::PlanarCable {
                "sampled"
            } else {
                "continuous"
            },
            sampling_period_s: if setup.model() == Model::PlanarCable {
                Some(scenario.time.step_s)
            } else {
                args.sampled
            },
            planar: Some(r.planar),
            ..reduced_report(args, scenario, sampled, &r.spec, &r.metrics)
        })
        .collect();
    let mut stdout = std::io::stdout().lock();
    let io = stdout_error;
    if args.json {
        return print_json(&mut stdout, &reports);
    }
    let hv = setup.hover();
    let t = setup.tether();
    writeln!(
        stdout,
        "{} model: hover at x = {} m, y = {} m (cable {} m{}, angle {} rad, tension {} N, lift {} N)",
        setup.model().name(),
        significant(hv.x_m, 5),
        significant(hv.y_m, 5),
        significant(t.cable_length_m, 5),
        if setup.model() == Model::PlanarCable {
            format!(", {} segments, EA = {} N", t.segments, significant(t.axial_stiffness_n, 4))
        } else {
            String::new()
        },
        significant(hv.cable_angle_rad, 4),
        significant(hv.tension_n, 4),
        significant(hv.lift_n, 4),
    )
    .map_err(io)?;
    for (r, run) in reports.iter().zip(&runs) {
        let m = &r.metrics;
        let p = r.planar.unwrap_or(PlanarMetrics {
            max_altitude_excursion_m: 0.0,
            peak_tension_winch_n: 0.0,
            peak_tension_uav_n: 0.0,
        });
        writeln!(
            stdout,
            "{}({}): {:?}, fitness {}, max |e| {:.4} m; altitude excursion {} m; peak tension winch {:.2} N, UAV {:.2} N",
            r.controller,
            r.params.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","),
            m.outcome,
            significant(m.fitness, 6),
            m.max_abs_error_m,
            significant(p.max_altitude_excursion_m, 4),
            p.peak_tension_winch_n,
            p.peak_tension_uav_n,
        )
        .map_err(io)?;
        if setup.model() == Model::PlanarCable {
            let mesh = &run.mesh;
            writeln!(
                stdout,
                "  winch mesh: {} segments at the start, {} at the end ({}..{}); {} nodes wound on, {} paid out{}",
                mesh.segments_start,
                mesh.segments_end,
                mesh.segments_min,
                mesh.segments_max,
                mesh.nodes_removed,
                mesh.nodes_inserted,
                match mesh.limit {
                    None => String::new(),
                    Some(tautline_planar::MeshLimit::ReeledIn) => {
                        "; stopped: the whole cable was reeled in".to_owned()
                    }
                    Some(tautline_planar::MeshLimit::PaidOut) => format!(
                        "; stopped: the winch paid out beyond {} segments",
                        setup.max_segments()
                    ),
                }
            )
            .map_err(io)?;
        }
    }
    for p in &written {
        writeln!(stdout, "wrote {}", p.display()).map_err(io)?;
    }
    Ok(())
}
