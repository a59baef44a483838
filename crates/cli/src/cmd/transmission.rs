//! `tautline transmission`: the effective winch-to-UAV tension delay of the lumped elastic cable
//! (a step in winch force, the UAV end clamped at the hover point): the dead time to 10 % of the
//! step and a first-order-plus-dead-time fit, for one cable length or a comma list.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::anyhow;
use tautline_control::EvalOptions;
use tautline_model::fixtures;
use tautline_model::format::significant;
use tautline_model::scenario::Scenario;
use tautline_planar::{CableTable, Model, PlanarSetup, Tether, default_tether_path, load_tether};

use super::{CmdError, CmdResult};

/// The most lengths one `--cable-length` list may hold.
pub const MAX_LENGTHS: usize = 100;

/// Options of `tautline transmission`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario name in fixtures/scenarios or a path to a JSON file (its mean wind sets the hover
    /// tension).
    #[arg(long, value_name = "NAME|FILE")]
    pub scenario: String,
    /// Cable length in m, or a comma list of lengths (default: Table 1's 20 m).
    #[arg(long, value_name = "L[,L...]", allow_hyphen_values = true)]
    pub cable_length: Option<String>,
    /// Segments of the cable (default: the tether file's).
    #[arg(long, value_name = "N")]
    pub segments: Option<usize>,
    /// The tether file (default: fixtures/planar/tether.json);
    /// the scenario's optional `tether` section overrides it field by field, --segments and
    /// --cable-length override both.
    #[arg(long, value_name = "FILE")]
    pub tether: Option<PathBuf>,
    /// Print {"runs": [...]} as JSON.
    #[arg(long)]
    pub json: bool,
}

fn bad(e: impl std::fmt::Display) -> CmdError {
    CmdError::BadInput(anyhow!("{e}"))
}

/// Bad input at one `--cable-length`, naming the length.
fn at_length(tether: &Tether, e: impl std::fmt::Display) -> CmdError {
    bad(format!(
        "--cable-length {}: {e}",
        significant(tether.cable_length_m, 6)
    ))
}

/// Table 1's cable constants and the validated tether of one length (shared with `simulate`).
/// Precedence, lowest first: the tether file, the scenario's `tether` section, the flags.
fn cable_parts(
    scenario: &Scenario,
    tether: Option<&Path>,
    length_m: Option<f64>,
    segments: Option<usize>,
) -> Result<(CableTable, tautline_planar::Tether), CmdError> {
    let table1 = fixtures::load_default_table1().map_err(bad)?;
    let path = tether.map_or_else(default_tether_path, Path::to_owned);
    let mut params = load_tether(&path).map_err(bad)?.for_scenario(scenario);
    if let Some(n) = segments {
        params.segments = n;
    }
    let length = length_m.unwrap_or(table1.cable_max_length_m);
    let tether = params.check(length).map_err(|e| {
        let flag = match &e {
            tautline_planar::PlanarError::Invalid { field, .. }
                if field == "tether.segments" && segments.is_some() =>
            {
                "--segments: "
            }
            tautline_planar::PlanarError::Invalid { field, .. }
                if field == "cable_length_m" && length_m.is_some() =>
            {
                "--cable-length: "
            }
            tautline_planar::PlanarError::Invalid { field, .. }
                if field.starts_with("tether.") && scenario.tether.is_some() =>
            {
                "tether file and scenario section: "
            }
            _ => "",
        };
        bad(format!("{flag}{e}"))
    })?;
    Ok((CableTable::from_table1(&table1), tether))
}

/// The planar set-up of `simulate --model planar|planar-cable`.
pub fn planar_setup(
    model: Model,
    scenario: &Scenario,
    options: EvalOptions,
    tether: Option<&Path>,
    length_m: Option<f64>,
    segments: Option<usize>,
) -> Result<PlanarSetup, CmdError> {
    let (table, tether) = cable_parts(scenario, tether, length_m, segments)?;
    PlanarSetup::new(model, scenario, table, tether, options)
        .map_err(|e| bad(format!("scenario {}: {e}", scenario.name)))
}

/// Parses `--cable-length`: one length or a comma list, each a finite number.
fn lengths(text: Option<&str>) -> Result<Vec<Option<f64>>, CmdError> {
    let Some(text) = text else {
        return Ok(vec![None]);
    };
    let mut out = Vec::new();
    for part in text.split(',') {
        let v: f64 = part
            .trim()
            .parse()
            .map_err(|_| bad(format!("--cable-length {text}: {part:?} is not a number")))?;
        out.push(Some(v));
    }
    if out.len() > MAX_LENGTHS {
        return Err(bad(format!(
            "--cable-length: {} lengths, at most {MAX_LENGTHS}",
            out.len()
        )));
    }
    Ok(out)
}

/// Runs the subcommand: every length is validated before any is simulated.
pub fn run(args: Args) -> CmdResult {
    let scenario = fixtures::load_scenario(&args.scenario).map_err(bad)?;
    let lens = lengths(args.cable_length.as_deref())?;
    let mut parts = Vec::with_capacity(lens.len());
    for l in &lens {
        let (table, tether) = cable_parts(&scenario, args.tether.as_deref(), *l, args.segments)?;
        // The hover point must exist for each length (lift, tension limits): checked here.
        PlanarSetup::new(
            Model::PlanarCable,
            &scenario,
            table,
            tether,
            EvalOptions::default(),
        )
        .map_err(|e| at_length(&tether, e))?;
        parts.push((table, tether));
    }
    let mut runs = Vec::with_capacity(parts.len());
    for (table, tether) in parts {
        // A parameter the bench cannot run (too stiff a cable, too slack a hover) is the user's
        // input: exit 2 naming it; anything else is a failure.
        runs.push(
            tautline_planar::transmission(&scenario, table, tether).map_err(|e| match e {
                tautline_planar::PlanarError::Invalid { .. } => at_length(&tether, e),
                e => CmdError::Failed(anyhow!("{e}")),
            })?,
        );
    }
    let mut stdout = std::io::stdout().lock();
    let io = |e: std::io::Error| CmdError::Failed(anyhow!(e).context("writing to stdout"));
    if args.json {
        let text = serde_json::to_string_pretty(&serde_json::json!({ "runs": runs }))
            .map_err(|e| CmdError::Failed(e.into()))?;
        writeln!(stdout, "{text}").map_err(io)?;
        return Ok(());
    }
    writeln!(
        stdout,
        "winch-to-UAV tension transmission (lumped elastic cable, UAV end clamped at the hover point, step of {} % of the winch tension):",
        tautline_planar::run::TRANSMISSION_STEP_FRACTION * 100.0
    )
    .map_err(io)?;
    writeln!(
        stdout,
        "  length_m  uav_force_n  mean_tension_n  dead_time_s  fopdt: gain  time_constant_s  dead_time_s"
    )
    .map_err(io)?;
    for r in &runs {
        let cells = [
            (r.cable_length_m, 5),
            (r.uav_force_n, 5),
            (r.mean_tension_n, 5),
            (r.dead_time_s, 4),
            (r.fopdt.gain, 4),
            (r.fopdt.time_constant_s, 4),
            (r.fopdt.dead_time_s, 4),
        ];
        writeln!(
            stdout,
            "{}",
            table_row(&cells, &[8, 11, 14, 11, 11, 15, 11])
        )
        .map_err(io)?;
    }
    writeln!(
        stdout,
        "the response (not a first-order lag; the fit's error over the final change):\n  \
         length_m  delay_50_s  xcorr_delay_s  peak/step  ringing_period_s  winch_loaded_period_s  damping_ratio  fopdt_rms_error"
    )
    .map_err(io)?;
    for r in &runs {
        let cells = [
            (r.cable_length_m, 5),
            (r.delay_50_s, 4),
            (r.xcorr_delay_s, 4),
            (r.ringing.peak_over_step, 3),
            (r.ringing.period_s, 4),
            (r.winch_loaded_period_s, 4),
            (r.ringing.damping_ratio, 3),
            (r.fopdt.rms_error, 3),
        ];
        let widths = [8, 10, 13, 9, 16, 21, 13, 15];
        writeln!(stdout, "{}", table_row(&cells, &widths)).map_err(io)?;
    }
    Ok(())
}

/// A row of the text tables: each value to its significant digits, right-aligned to its width,
/// two blanks before each.
fn table_row(cells: &[(f64, usize)], widths: &[usize]) -> String {
    cells
        .iter()
        .zip(widths)
        .map(|(&(x, digits), &w)| format!("  {:>w$}", significant(x, digits)))
        .collect()
}
