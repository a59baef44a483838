//! The entries of the section "Beyond the reduced model" (`summary.json`'s `planar` and
//! `planar_setup`), its figure stems and the keys of its tables.

use std::collections::BTreeMap;

use serde::Serialize;
use tautline_control::ControllerKind;
use tautline_control::metrics::RunEnd;
use tautline_model::scenario::Scenario;
use tautline_planar::{MeshReport, Model, TetherParams, TransmissionRun};

/// The models of the section, in order (their `summary.json` names).
pub const MODELS: [Model; 2] = [Model::Planar, Model::PlanarCable];

/// The scenario of the transmission bench (its mean wind sets the hover tension; `docs/math.md`
/// ch. 11 s.4 uses the same).
pub const TRANSMISSION_SCENARIO: &str = "cable-20m";

/// The altitude excursion (m) below which Assumption 3 (the altitude is held) counts as met: the
/// 0.1 m band the paper judges the x channel against (Section 4), i.e. the resolution at which the
/// paper works. At the 20 m hover point (`x_h = 16 m`, `y_h = 12 m`) the emerging direction cosine
/// `g = x / r` moves by `|dg/dy| = x y / r^3 = 0.024` per metre of altitude, so 0.1 m moves it by
/// 0.0024 (0.3 % of `g = 0.8`), a hundredth of Assumption 5's range [0.8, 1.2].
pub const ASSUMPTION3_THRESHOLD_M: f64 = 0.1;

/// What the section runs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanarConfig {
    /// Cable lengths (m) of the closed-loop runs.
    pub lengths_m: Vec<f64>,
    /// Cable lengths (m) of the transmission bench.
    pub transmission_lengths_m: Vec<f64>,
    /// Segments of the lumped cable (`None`: the tether file's, at every length).
    pub segments: Option<usize>,
}

impl PlanarConfig {
    /// The reproduction's: 20 m (Table 1) and 50 m (Section 3.1); the transmission at 15, 20,
    /// 30, ..., 100 m (ten lengths; 10 m cannot reach the tether file's 12 m hover altitude);
    /// the tether file's segments. `--quick` runs the same (the section costs a few seconds).
    pub fn reproduction() -> Self {
        let mut t = vec![15.0];
        t.extend((2..=10).map(|k| 10.0 * k as f64));
        Self {
            lengths_m: vec![20.0, 50.0],
            transmission_lengths_m: t,
            segments: None,
        }
    }
}

/// One winner to simulate.
#[derive(Debug, Clone)]
pub struct PlanarWinner {
    /// Its scenario segment in `summary.json` (`table2`, `cable-20m`, `unknown-delay:mean`, ...).
    pub key: String,
    /// The scenario it is simulated on.
    pub scenario: Scenario,
    /// The controller.
    pub controller: ControllerKind,
    /// The gains, in [`ControllerKind::param_names`] order.
    pub params: Vec<f64>,
}

/// One winner on one model at one length (`summary.json`:
/// `planar.<model>.<length_m>.<scenario>.<controller>`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanarEntry {
    /// The `control` crate's fitness of the x channel (the paper's fitness).
    pub fitness: f64,
    /// Largest cable tension at the winch (N).
    pub peak_tension_winch_n: f64,
    /// Largest cable tension at the UAV (N).
    pub peak_tension_uav_n: f64,
    /// Largest `|y - y_h|` (m).
    pub max_altitude_excursion_m: f64,
    /// Whether `max_altitude_excursion_m <= ASSUMPTION3_THRESHOLD_M`.
    pub assumption3_met: bool,
    /// The sag ([`crate::planar_study::sag_m`]) of the cable's shape at the start (m); 0 for
    /// planar (straight).
    pub sag_m: f64,
    /// The sag of the last recorded shape (m).
    pub sag_end_m: f64,
    /// The time of that shape (s).
    pub sag_end_t_s: f64,
    /// How the run ended: `completed`, `error-bound` (the error left the bound, or the cable
    /// reached a limit of its length at the winch: `mesh.limit` says which) or `diverged`
    /// (non-finite numbers or the divergence bound).
    pub outcome: RunEnd,
    /// When the run ended early: its end (s).
    pub t_end_s: Option<f64>,
    /// Largest `|e|` (m).
    pub max_abs_error_m: f64,
    /// `|e|` at the last step simulated (m).
    pub final_abs_error_m: f64,
    /// The same winner's fitness on the reduced model (4) of the same scenario.
    pub reduced_fitness: f64,
    /// How that reduced run ended.
    pub reduced_outcome: RunEnd,
    /// The segment count at the winch over the run (`CableSystem::remesh`) and the cable's
    /// limit that ended it, if one did (the outcome is then `error-bound`).
    pub mesh: MeshReport,
}

/// The hover point of one model and length.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HoverRow {
    /// Horizontal distance of the UAV from the winch (m).
    pub x_m: f64,
    /// Altitude (m).
    pub y_m: f64,
    /// Tension at the UAV (N).
    pub tension_n: f64,
    /// The direction cosine `x / sqrt(x^2 + y^2)` of the chord (the emerging `g`).
    pub g: f64,
    /// `|dg/dy| = x y / r^3` (1/m): how much `g` moves per metre of altitude excursion.
    pub dg_dy_per_m: f64,
}

/// `summary.json`'s `planar_setup`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanarStudySetup {
    /// What ran.
    pub config: PlanarConfig,
    /// Segments of the lumped cable actually used.
    pub segments: usize,
    /// The tether file (path relative to `fixtures/`) and its values.
    pub tether_file: String,
    /// Its values (sources included).
    pub tether: TetherParams,
    /// The simulated scenarios (the transmission's included) whose own `tether` section
    /// overrides some of these values for their runs (`TetherParams::for_scenario`); absent from
    /// `summary.json` when none does (no shipped scenario has one).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tether_overridden_by: Vec<String>,
    /// Table 1's cable: linear density `mu` (kg/m).
    pub linear_density_kg_m: f64,
    /// Table 1's cable diameter (m).
    pub diameter_m: f64,
    /// Table 1's cable drag coefficient `C_LDx`.
    pub drag_coefficient: f64,
    /// The threshold of Assumption 3 (m).
    pub assumption3_threshold_m: f64,
    /// The rest length of the winch segment, as a fraction of a segment, below which a node is
    /// wound onto the drum (`CableSystem::MIN_REST_FRACTION`).
    pub min_rest_fraction: f64,
    /// `<scenario segment>` -> the scenario file it was simulated on.
    pub simulated_on: BTreeMap<String, String>,
    /// `<model>` -> `<length_m>` -> `<scenario segment>` -> its hover point.
    pub hover: BTreeMap<String, BTreeMap<String, BTreeMap<String, HoverRow>>>,
    /// The transmission bench's scenario.
    pub transmission_scenario: String,
    /// The command that prints `planar.transmission`.
    pub transmission_command: String,
    /// Wall time of the closed-loop runs (s).
    pub runs_wall_s: f64,
    /// Wall time of the transmission bench (s).
    pub transmission_wall_s: f64,
    /// The figure of planar-cable runs ([`RUNS_FIGURE`]), absent when no run was drawn.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub runs_figure: Option<RunsFigure>,
}

/// `planar_setup.runs_figure`: the planar-cable runs drawn in [`RUNS_FIGURE`]`-<L>m.svg`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunsFigure {
    /// The figure's file stem (in `figures/`; the CSVs of the same stem in `data/`).
    pub stem: String,
    /// The cable length of the runs (m): the longest closed-loop length.
    pub cable_length_m: f64,
    /// The runs drawn (`<scenario segment> <CONTROLLER>`): those that fail there on the elastic
    /// cable, or every winner when none fails.
    pub runs: Vec<String>,
}

/// The stem of the figure of planar-cable runs (`-<L>m` appended).
pub const RUNS_FIGURE: &str = "planar-cable-runs";

/// `<model>` -> `<length_m>` -> `<scenario segment>` -> `<controller>` -> entry.
pub type PlanarEntries =
    BTreeMap<String, BTreeMap<String, BTreeMap<String, BTreeMap<String, PlanarEntry>>>>;

/// `summary.json`'s `planar`: the entries by model, and `transmission`.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PlanarResults {
    /// `<model>` -> ... -> entry (flattened: `planar.planar...`, `planar.planar-cable...`).
    #[serde(flatten)]
    pub models: PlanarEntries,
    /// The transmission bench, exactly `tautline transmission --json`'s `runs`.
    pub transmission: Vec<TransmissionRun>,
}

impl PlanarResults {
    /// The entry of `model` at `length_m` for `scenario` (segment) and `controller`.
    pub fn get(
        &self,
        model: Model,
        length_m: f64,
        scenario: &str,
        controller: ControllerKind,
    ) -> Option<&PlanarEntry> {
        self.models
            .get(model.name())?
            .get(&length_key(length_m))?
            .get(scenario)?
            .get(controller.name())
    }
}

/// The section's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanarStudy {
    /// Its settings.
    pub setup: PlanarStudySetup,
    /// Its numbers.
    pub results: PlanarResults,
}

/// A cable length as a `summary.json` key: the shortest text that reads back as the same number
/// (`20`, `50`, `12.5`).
pub fn length_key(length_m: f64) -> String {
    if length_m.fract() == 0.0 && length_m.abs() < 1e15 {
        format!("{}", length_m as i64)
    } else {
        format!("{length_m}")
    }
}

/// The scenario segment of a winner: the scenario's name, with `:<objective>` for a robust one
/// (`unknown-delay:mean`).
pub fn scenario_segment(scenario: &str, objective: Option<&str>) -> String {
    match objective {
        Some(o) => format!("{scenario}:{o}"),
        None => scenario.to_owned(),
    }
}

/// The stem of the transmission figure.
pub const DELAY_FIGURE: &str = "planar-transmission-delay";
