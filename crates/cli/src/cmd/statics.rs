//! `tautline statics`: Section 2's static wind-resistance analysis (eqs. (1)-(2), Figures 2-4).

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context as _, anyhow};
use tautline_model::statics::{self, StaticModel};
use tautline_model::{figures, fixtures};

use super::{CmdError, CmdResult, output};

/// Options of `tautline statics`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Table 1 file (default: fixtures/paper/table1.json).
    #[arg(long, value_name = "FILE")]
    pub table1: Option<PathBuf>,
    /// Grid and tension-band settings (default: fixtures/paper/statics.json).
    #[arg(long, value_name = "FILE")]
    pub setup: Option<PathBuf>,
    /// Write figure2/3/4 as SVG and CSV into this directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object with the results to stdout instead of a text summary.
    #[arg(long)]
    pub json: bool,
}

/// Runs the analysis. All inputs are read and validated before anything is written.
pub fn run(args: Args) -> CmdResult {
    let table1_path = args.table1.unwrap_or_else(fixtures::default_table1_path);
    let table1 = fixtures::load_table1(&table1_path).map_err(|e| CmdError::BadInput(e.into()))?;
    let setup_path = args
        .setup
        .unwrap_or_else(fixtures::default_statics_setup_path);
    let setup =
        fixtures::load_statics_setup(&setup_path).map_err(|e| CmdError::BadInput(e.into()))?;
    let paper = fixtures::load_paper_values().map_err(|e| CmdError::BadInput(e.into()))?;
    if let Some(dir) = &args.out {
        output::check_out_dir(dir)?;
    }
    let report = statics::analyse(&table1, &setup, paper.untethered_max_drag.value)
        .map_err(|e| CmdError::BadInput(e.into()))?;

    let mut written = Vec::new();
    if let Some(dir) = &args.out {
        let model = StaticModel::from_table1(&table1);
        let staging = output::Staging::new(dir)?;
        let files = figures::write_all(staging.path(), &model, &setup, &report, &paper)
            .map_err(|e| CmdError::Failed(e.into()))?;
        written = staging.commit(&files)?;
    }

    let mut stdout = std::io::stdout().lock();
    let io = |e: std::io::Error| CmdError::Failed(anyhow!(e).context("writing to stdout"));
    if args.json {
        let text = serde_json::to_string_pretty(&report)
            .context("serialising the report")
            .map_err(CmdError::Failed)?;
        writeln!(stdout, "{text}").map_err(io)?;
        return Ok(());
    }
    let r = &report;
    let lines = [
        format!(
            "Table 1: {}",
            std::fs::canonicalize(&table1_path)
                .unwrap_or(table1_path.clone())
                .display()
        ),
        format!(
            "G = m g0 = {:.4} N (g0 = {} m/s^2), U1 = {} N",
            r.weight_n, r.gravity_m_s2, r.max_lift_n
        ),
        format!(
            "free UAV, eq. (1): D_max = {:.3} N at alpha_c = {:.4} rad (paper {} N)",
            r.untethered_max_drag_n,
            r.untethered_critical_pitch_rad,
            paper.untethered_max_drag.value
        ),
        format!(
            "tethered, eq. (2), grid from theta = {} rad: D_max = {:.2} N at alpha = {:.3}, theta = {:.3} rad, needs T = {:.1} N (paper {} N)",
            r.theta_grid_start_rad,
            r.tethered_max_drag_n,
            r.tethered_max_drag_pitch_rad,
            r.tethered_max_drag_cable_angle_rad,
            r.tethered_max_drag_tension_n,
            paper.tethered_max_drag.value
        ),
        format!(
            "  with 0 <= T <= {} N: {:.2} N at alpha = {:.4}, theta = {:.3} rad; with T <= {} N: {:.2} N; theta -> 0 supremum {:.2} N",
            r.working_tension_max_n,
            r.tethered_max_drag_tension_limited_n,
            r.tethered_max_drag_tension_limited_pitch_rad,
            r.tethered_max_drag_tension_limited_cable_angle_rad,
            r.break_tension_max_n,
            r.tethered_max_drag_break_limited_n,
            r.tension_limited_supremum_n
        ),
        match (
            r.critical_cable_angle_paper_rad,
            r.critical_cable_angle_paper_deg,
        ) {
            (Some(rad), Some(deg)) => format!(
                "critical cable angle: exact {:.4} rad ({:.2} deg, T* = 0); paper-style {rad:.4} rad ({deg:.2} deg, D* = {} N; paper {} rad)",
                r.critical_cable_angle_rad,
                r.critical_cable_angle_deg,
                r.paper_rounded_free_drag_n,
                paper.critical_cable_angle.value
            ),
            _ => format!(
                "critical cable angle: exact {:.4} rad ({:.2} deg, T* = 0); no paper-style angle: the free maximum {:.3} N is above the paper's rounded {} N, which D* never meets (paper {} rad)",
                r.critical_cable_angle_rad,
                r.critical_cable_angle_deg,
                r.untethered_max_drag_n,
                r.paper_rounded_free_drag_n,
                paper.critical_cable_angle.value
            ),
        },
        format!(
            "Remark 1: cable weight {:.3} N (paper {}), drag at {} m/s {:.3} N over d*l = {} m^2 (paper {}; (1/2) C rho v^2 d l gives {:.3} N)",
            r.cable_weight_n,
            paper.cable_weight.value,
            r.reference_wind_speed_m_s,
            r.cable_drag_n,
            r.cable_projected_area_m2,
            paper.cable_drag.value,
            r.cable_drag_dynamic_pressure_n
        ),
    ];
    for line in lines.iter().chain(
        written
            .iter()
            .map(|p| format!("wrote {}", p.display()))
            .collect::<Vec<_>>()
            .iter(),
    ) {
        writeln!(stdout, "{line}").map_err(io)?;
    }
    Ok(())
}
