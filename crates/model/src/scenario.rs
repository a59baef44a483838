//! Simulation scenarios (`fixtures/scenarios/*.json`): every constant a simulation, a tuning run
//! or a stability check needs, named and stored; nothing hard-coded in code.
//!
//! [`ScenarioParams`] is the file as parsed (serde, unknown fields rejected);
//! [`ScenarioParams::check`] validates every range once and returns a [`Scenario`], which
//! dereferences to the parameters and adds derived quantities. The schema is documented field by
//! field below and in the crate docs.

use std::collections::BTreeMap;
use std::ops::Deref;
use std::sync::{Arc, OnceLock};

use serde::{Deserialize, Serialize};

use crate::drag::{DragForm, drag_c_per_m};
use crate::error::{Checker, ValidationError, shown};
use crate::signal::{Signal, SignalTable, Sine, SineBasis, StageSeries};
pub mod uncertainty;

use uncertainty::{GUST_COMPONENT, GustMapping, Uncertainty, UncertaintyParams};

/// The largest initial position or velocity (m, m/s) a scenario may start from: the divergence
/// bound of the simulation (`tautline_dynamics::DIVERGENCE_BOUND`, `SimSpec`'s default; `control`
/// tests that they agree). A drawn `initial.x0_m` range is held to it too.
pub const INITIAL_STATE_BOUND: f64 = 1e9;

/// The largest delay bound `controller_knowledge.tau_max_s` (s) a scenario may declare (the same
/// limit as the GUUB conditions'): the delay line holds `tau_max / step_s` nodes.
pub const MAX_TAU_MAX_S: f64 = 1e3;

/// The most components `disturbance.components` may list (each with at most
/// [`crate::signal::MAX_SINES`] sines): the signals are tabulated at every half step.
pub const MAX_DISTURBANCE_COMPONENTS: usize = 16;

/// The most segments a lumped-mass cable may have (`tether.segments`; every segment is evaluated
/// four times per sub-step of the planar-cable model).
pub const MAX_TETHER_SEGMENTS: usize = 2000;

/// Optional `tether` section: the cable parameters of the planar models that Table 1 does not
/// print. Every field present overrides the same field of the tether file
/// (`fixtures/planar/tether.json`, or the file given by `--tether`); absent fields keep the file's
/// value; command-line flags (`--segments`, `--cable-length`) override both. Ranges are checked
/// here, with the scenario (the cross-field checks, such as the cable reaching the hover point,
/// are the planar set-up's).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TetherSection {
    /// Axial stiffness `EA` (N), > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_stiffness_n: Option<f64>,
    /// Kelvin-Voigt internal damping `C` in `T = EA eps + C eps'` (N s), >= 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_damping_n_s: Option<f64>,
    /// Segments `N` of the lumped-mass cable, in `[1, MAX_TETHER_SEGMENTS]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segments: Option<usize>,
    /// Time constant of the winch's first-order force actuator (s), > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winch_time_constant_s: Option<f64>,
    /// Drum and motor inertia reflected to the cable (kg), > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winch_mass_kg: Option<f64>,
    /// Hover altitude above the winch (m), > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hover_altitude_m: Option<f64>,
    /// Bandwidth of the altitude loop (rad/s), > 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub altitude_bandwidth_rad_s: Option<f64>,
    /// Normal aerodynamic drag on the cable nodes on or off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cable_drag: Option<bool>,
    /// Where each overriding number comes from, keyed by field name.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub source: BTreeMap<String, String>,
}

impl TetherSection {
    /// The field names a `source` entry may name.
    pub const FIELDS: [&'static str; 8] = [
        "axial_stiffness_n",
        "axial_damping_n_s",
        "segments",
        "winch_time_constant_s",
        "winch_mass_kg",
        "hover_altitude_m",
        "altitude_bandwidth_rad_s",
        "cable_drag",
    ];

    fn check(&self, c: &Checker) -> Result<(), ValidationError> {
        let positive = [
            ("tether.axial_stiffness_n", self.axial_stiffness_n),
            ("tether.winch_time_constant_s", self.winch_time_constant_s),
            ("tether.winch_mass_kg", self.winch_mass_kg),
            ("tether.hover_altitude_m", self.hover_altitude_m),
            (
                "tether.altitude_bandwidth_rad_s",
                self.altitude_bandwidth_rad_s,
            ),
        ];
        for (field, v) in positive {
            if let Some(v) = v {
                c.positive(field, v)?;
            }
        }
        if let Some(v) = self.axial_damping_n_s {
            c.non_negative("tether.axial_damping_n_s", v)?;
        }
        if let Some(n) = self.segments
            && !(1..=MAX_TETHER_SEGMENTS).contains(&n)
        {
            return Err(c.fail(
                "tether.segments",
                n,
                format!("must be in [1, {MAX_TETHER_SEGMENTS}]"),
            ));
        }
        for key in self.source.keys() {
            if !Self::FIELDS.contains(&key.as_str()) {
                return Err(c.fail(
                    "tether.source",
                    format!("{key:?}"),
                    format!("must name a tether field ({})", Self::FIELDS.join(", ")),
                ));
            }
        }
        Ok(())
    }
}

/// Time grid of a simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Integration step `h` (s), > 0. Section 4 fitness uses 1 ms.
    pub step_s: f64,
    /// Simulated horizon `T_end` (s); a whole number of steps.
    pub horizon_s: f64,
}

/// The plant of eq. (4), x channel: `x'' = f(x') + g(t) u(t - tau) + d(t)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// UAV mass `m` (kg), Table 1.
    pub mass_kg: f64,
    /// Reading of the drag term (`"signed"`: `-c v|v|`, `"literal"`: `-c v^2`).
    pub drag_form: DragForm,
    /// UAV drag coefficient `C_Dx`, Table 1.
    pub drag_coefficient: f64,
    /// Air density `rho` (kg/m^3), Table 1.
    pub air_density_kg_m3: f64,
    /// UAV characteristic area `S` (m^2), Table 1.
    pub area_m2: f64,
    /// The plant's true input delay `tau` (s), unknown to the controller.
    pub delay_s: f64,
}

impl PlantSpec {
    /// Drag constant `c = C_Dx rho S / (2 m)` (1/m) of eq. (4); 0.174929 for Table 1.
    pub fn c_per_m(&self) -> f64 {
        drag_c_per_m(
            self.drag_coefficient,
            self.air_density_kg_m3,
            self.area_m2,
            self.mass_kg,
        )
    }

    /// Drag acceleration `f(v)` (m/s^2) at velocity `v_m_s`, eq. (4).
    pub fn drag_accel(&self, v_m_s: f64) -> f64 {
        self.drag_form.accel(self.c_per_m(), v_m_s)
    }
}

/// One named component of the disturbance, `offset + sum of sines` (m/s^2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NamedSignal {
    /// Component name, e.g. `d1`.
    pub name: String,
    /// What it models and where it comes from.
    pub description: String,
    /// Constant part.
    pub offset: f64,
    /// Sinusoidal parts.
    #[serde(default)]
    pub sines: Vec<Sine>,
    /// A part tabulated on the stage grid: only in a realised scenario's Dryden gust component
    /// ([`Scenario::sample`]); never read from or written to a file.
    #[serde(skip)]
    pub table: Option<StageSeries>,
}

impl NamedSignal {
    /// The component as a plain [`Signal`].
    pub fn signal(&self) -> Signal {
        Signal {
            offset: self.offset,
            sines: self.sines.clone(),
            table: self.table.clone(),
        }
    }
}

/// The external disturbance `d(t)` (m/s^2) of eq. (4), as a sum of named components.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// Components, summed (`d = d1 + d2` in Section 4).
    pub components: Vec<NamedSignal>,
}

impl Disturbance {
    /// The total disturbance as one [`Signal`].
    pub fn signal(&self) -> Signal {
        self.components.iter().fold(
            Signal {
                offset: 0.0,
                sines: Vec::new(),
                table: None,
            },
            |acc, c| acc.plus(&c.signal()),
        )
    }

    /// The component named `name`, if any.
    pub fn component(&self, name: &str) -> Option<&NamedSignal> {
        self.components.iter().find(|c| c.name == name)
    }
}

/// Initial state and setpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Initial position `x(0)` (m).
    pub x0_m: f64,
    /// Initial velocity `x'(0)` (m/s).
    pub v0_m_s: f64,
    /// Constant setpoint `x_d` (m); the error is `e = x_d - x`.
    pub setpoint_m: f64,
}

/// What the controller is allowed to know about the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerKnowledge {
    /// Known delay bound `tau_max` (s), Assumption 4; must be >= the plant's `delay_s`.
    pub tau_max_s: f64,
}

/// Whether the cable tension limits are enforced on the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TensionLimit {
    /// `u` is clipped to `[-tension_max/m, -tension_min/m]` (a cable cannot push).
    Limited,
    /// No clipping (the paper's design model).
    Unlimited,
}

/// Cable tension limits (Section 4: break load above 200 N, working maximum 150 N).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cable {
    /// Minimum tension (N), >= 0 (0: a slack cable).
    pub tension_min_n: f64,
    /// Working maximum tension (N).
    pub tension_max_n: f64,
    /// Break load (N), >= the working maximum.
    pub break_load_n: f64,
    /// Whether the limits act on the input.
    pub limit: TensionLimit,
}

impl Cable {
    /// Bounds on the input `u` (m/s^2) implied by the tension limits for mass `mass_kg`, using
    /// `T = -m u`: `[-tension_max/m, -tension_min/m]`; `None` when unlimited.
    pub fn input_bounds_m_s2(&self, mass_kg: f64) -> Option<(f64, f64)> {
        match self.limit {
            TensionLimit::Limited => {
                Some((-self.tension_max_n / mass_kg, -self.tension_min_n / mass_kg))
            }
            TensionLimit::Unlimited => None,
        }
    }
}

/// Fitness function of Section 4 (reading.md s.6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fitness {
    /// Weight `K_e` of `sum K_e t_i e_i^2`.
    pub k_e: f64,
    /// Upper bound `J_max` of the fitness.
    pub j_max: f64,
    /// Weight `K_error` of the failure time.
    pub k_error: f64,
    /// Error bound (m): a run with `|e| >` this fails at that time.
    pub e_bound_m: f64,
}

/// Search box of the RTDC parameters, each `[lo, hi]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtdcBox {
    /// Range of `alpha`.
    pub alpha: [f64; 2],
    /// Range of `beta`.
    pub beta: [f64; 2],
    /// Range of `gamma`.
    pub gamma: [f64; 2],
    /// Range of `K`.
    pub k: [f64; 2],
}

/// Search box of the RC parameters, each `[lo, hi]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RcBox {
    /// Range of `K_p`.
    pub kp: [f64; 2],
    /// Range of `K_I`.
    pub ki: [f64; 2],
    /// Range of `K_D`.
    pub kd: [f64; 2],
    /// Range of `K_1`.
    pub k1: [f64; 2],
    /// Range of `K_2`.
    pub k2: [f64; 2],
}

/// HHO search boxes of both controllers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchBoxes {
    /// RTDC box.
    pub rtdc: RtdcBox,
    /// RC box.
    pub rc: RcBox,
}

/// Optional linear-stability constraint on tuned gains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityConstraint {
    /// Whether tuning rejects gains whose nominal linearised loop is not stable.
    pub enabled: bool,
    /// Required decay rate (1/s): every characteristic root must have real part
    /// `< -min_decay_rate_1_s`.
    pub min_decay_rate_1_s: f64,
}

/// HHO tuning settings (Section 4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tuning {
    /// Number of hawks (paper: 1000).
    pub population: usize,
    /// Number of iterations (paper: 100).
    pub iterations: usize,
    /// Seed of the random stream.
    pub seed: u64,
    /// Stability constraint.
    pub stability_constraint: StabilityConstraint,
    /// Weight of the GUUB-condition penalty of Remark 5 (0 switches it off).
    pub guub_penalty_weight: f64,
}

/// Free constants of the GUUB conditions (14)-(17) that the paper leaves open.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Guub {
    /// `mu1` of condition (15).
    pub mu1: f64,
    /// `mu2` of `theta2 = mu2^2 / 2`.
    pub mu2: f64,
    /// `eta` of conditions (16)-(17) (a setting; (17) asks `eta > 2 + 2 alpha`).
    pub eta: f64,
    /// Horizon `t_max` (s) of the `V6` term.
    pub t_max_s: f64,
    /// Mean-value delay `tau_hat` (s) in `[tau, tau_max]`; `null` means `tau_max` (worst case).
    #[serde(default)]
    pub tau_hat_s: Option<f64>,
}

/// A scenario as stored in `fixtures/scenarios/<name>.json`, before validation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioParams {
    /// Short name; equals the file stem for files in `fixtures/scenarios/`.
    pub name: String,
    /// What the scenario is for.
    pub description: String,
    /// Provenance of its numbers.
    pub source: String,
    /// Time grid.
    pub time: TimeSpec,
    /// Plant constants.
    pub plant: PlantSpec,
    /// Coupling `g(t)`, dimensionless.
    pub coupling: Signal,
    /// Disturbance `d(t)` (m/s^2).
    pub disturbance: Disturbance,
    /// Initial state and setpoint.
    pub initial: Initial,
    /// Controller's knowledge.
    pub controller_knowledge: ControllerKnowledge,
    /// Cable limits.
    pub cable: Cable,
    /// Fitness constants.
    pub fitness: Fitness,
    /// HHO search boxes.
    pub search: SearchBoxes,
    /// HHO settings.
    pub tuning: Tuning,
    /// GUUB constants.
    pub guub: Guub,
    /// Optional: what is uncertain and how it is drawn ([`crate::scenario::uncertainty`]). Absent, the
    /// scenario is nominal; present, the fields above are the nominal values and
    /// [`Scenario::sample`] draws realisations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<UncertaintyParams>,
    /// Optional: the planar models' tether parameters that override the tether file field by
    /// field ([`TetherSection`]). Absent, the tether file's values are used (and the scenario
    /// serialises without the section).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tether: Option<TetherSection>,
}

/// A validated scenario; dereferences to its [`ScenarioParams`].
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    params: ScenarioParams,
    n_steps: usize,
    uncertainty: Option<Uncertainty>,
    basis: SharedBasis,
}

/// The [`SineBasis`] of an uncertain scenario (`None` for a nominal one), built on first use and
/// shared (`Arc`) by the scenario and every realisation [`Scenario::sample`] returns. A cache
/// only: tables are the same bits with or without it, so it takes no part in equality.
#[derive(Debug, Clone, Default)]
struct SharedBasis(Option<Arc<OnceLock<Option<SineBasis>>>>);

impl PartialEq for SharedBasis {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl Deref for Scenario {
    type Target = ScenarioParams;
    fn deref(&self) -> &ScenarioParams {
        &self.params
    }
}

impl ScenarioParams {
    /// The least cost of a failed run, `J_max - K_error T_end` (Section 4's fitness function with
    /// `t_error` at the end of the horizon): every failed run costs between this and `J_max`.
    pub fn failed_run_floor(&self) -> f64 {
        self.fitness.j_max - self.fitness.k_error * self.time.horizon_s
    }

    /// The largest cost of a run that stays within the error bound: Section 4's sum
    /// `sum_{n=1}^{N} K_e t_n e_n^2` with `t_n = n h`, `N = T_end / h` and every `|e_n|` at the
    /// bound, `K_e e_bound^2 h N (N + 1) / 2`. Every bounded run costs at most this.
    pub fn bounded_run_ceiling(&self) -> f64 {
        let n = (self.time.horizon_s / self.time.step_s).round();
        self.fitness.k_e * self.fitness.e_bound_m.powi(2) * self.time.step_s * n * (n + 1.0) / 2.0
    }

    /// The cable tension (N) that holds the mean disturbance at rest: `x'' = 0` in eq. (4) with
    /// `f(0) = 0` gives `g0 u = -d_mean`, so `T = -m u = m d_mean / g0` (the offsets of `d` and
    /// `g`).
    pub fn hover_tension_n(&self) -> f64 {
        let d_mean: f64 = self.disturbance.components.iter().map(|c| c.offset).sum();
        self.plant.mass_kg * d_mean / self.coupling.offset
    }

    /// Validates every field; errors read `scenario <name>: field <path> = <value> <requirement>`.
    pub fn check(self) -> Result<Scenario, ValidationError> {
        let c = Checker::new(format!("scenario {}", self.name));
        c.non_empty("name", &self.name)?;
        let (step, n_steps) = self.check_time(&c)?;
        let tau = self.check_plant(&c, step)?;
        self.check_signals(&c, step, n_steps)?;
        self.check_initial(&c)?;
        let tau_max = self.check_controller_knowledge(&c, tau)?;
        self.check_cable(&c)?;
        self.check_fitness(&c)?;
        self.check_search(&c)?;
        self.check_tuning(&c)?;
        self.check_guub(&c, tau, tau_max)?;

        // tether (the planar models' cable parameters), ranges only
        if let Some(t) = &self.tether {
            t.check(&c)?;
        }

        // uncertainty, against the nominal values just checked
        let uncertainty = match &self.uncertainty {
            Some(u) => Some(u.check(&c, &self, step, n_steps, tau_max)?),
            None => None,
        };

        let basis = SharedBasis(uncertainty.is_some().then(Default::default));
        Ok(Scenario {
            params: self,
            n_steps,
            uncertainty,
            basis,
        })
    }

    /// The `time` section: the step and a horizon of a whole number of steps (at most 1e9).
    /// Returns the step and the number of steps.
    fn check_time(&self, c: &Checker) -> Result<(f64, usize), ValidationError> {
        let step = c.positive("time.step_s", self.time.step_s)?;
        let horizon = c.positive("time.horizon_s", self.time.horizon_s)?;
        let steps = (horizon / step).round();
        if steps < 1.0 || (steps * step - horizon).abs() > 1e-9 * horizon.max(1.0) {
            return Err(c.fail(
                "time.horizon_s",
                horizon,
                format!("must be a whole number of steps of time.step_s = {step}"),
            ));
        }
        if steps > 1e9 {
            return Err(c.fail("time.horizon_s", horizon, "needs more than 1e9 steps"));
        }
        Ok((step, steps as usize))
    }

    /// The `plant` section, with a delay of at least one step `step`. Returns the delay.
    fn check_plant(&self, c: &Checker, step: f64) -> Result<f64, ValidationError> {
        let p = &self.plant;
        c.positive("plant.mass_kg", p.mass_kg)?;
        c.positive("plant.drag_coefficient", p.drag_coefficient)?;
        c.positive("plant.air_density_kg_m3", p.air_density_kg_m3)?;
        c.positive("plant.area_m2", p.area_m2)?;
        let tau = c.positive("plant.delay_s", p.delay_s)?;
        // A step longer than the delay cannot resolve it (the delayed input would be read
        // inside the step that produces it).
        if tau < step * (1.0 - 1e-9) {
            return Err(c.fail(
                "plant.delay_s",
                shown(tau),
                format!(
                    "must be at least one step, time.step_s = {step} s (a longer step cannot resolve the delay)"
                ),
            ));
        }
        Ok(tau)
    }

    /// The signals: the coupling (Assumption 5's positive lower bound) and the disturbance's
    /// components, named uniquely, each table holding the stage points of the grid.
    fn check_signals(&self, c: &Checker, step: f64, n_steps: usize) -> Result<(), ValidationError> {
        if self.disturbance.components.len() > MAX_DISTURBANCE_COMPONENTS {
            return Err(c.fail(
                "disturbance.components",
                format!("{} components", self.disturbance.components.len()),
                format!("must have at most {MAX_DISTURBANCE_COMPONENTS}"),
            ));
        }
        self.coupling.check(c, "coupling")?;
        if self.coupling.lower_bound() <= 0.0 {
            return Err(c.fail(
                "coupling",
                self.coupling.lower_bound(),
                "lower bound offset - sum|amplitude| must be > 0 (Assumption 5)",
            ));
        }
        if self.disturbance.components.is_empty() {
            return Err(c.fail(
                "disturbance.components",
                "[]",
                "must have at least one component",
            ));
        }
        for (i, comp) in self.disturbance.components.iter().enumerate() {
            let field = format!("disturbance.components[{i}]");
            c.non_empty(&format!("{field}.name"), &comp.name)?;
            if self.disturbance.components[..i]
                .iter()
                .any(|o| o.name == comp.name)
            {
                return Err(c.fail(&format!("{field}.name"), &comp.name, "must be unique"));
            }
            comp.signal().check(c, &field)?;
            if let Some(tab) = &comp.table
                && (tab.step_s() != step || tab.as_slice().len() != 2 * n_steps + 1)
            {
                return Err(c.fail(
                    &format!("{field}.table"),
                    format!(
                        "{} points {} s apart",
                        tab.as_slice().len(),
                        0.5 * tab.step_s()
                    ),
                    format!(
                        "must hold the {} stage points of time.step_s = {step} s",
                        2 * n_steps + 1
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The initial state, inside the simulation's divergence bound (a state past it has diverged
    /// before the first step), and a finite setpoint.
    fn check_initial(&self, c: &Checker) -> Result<(), ValidationError> {
        for (field, v) in [
            ("initial.x0_m", self.initial.x0_m),
            ("initial.v0_m_s", self.initial.v0_m_s),
        ] {
            c.finite(field, v)?;
            if v.abs() > INITIAL_STATE_BOUND {
                return Err(c.fail(
                    field,
                    shown(v),
                    format!(
                        "must be within +-{} (the simulation's divergence bound: a state past it has diverged at t = 0)",
                        shown(INITIAL_STATE_BOUND)
                    ),
                ));
            }
        }
        c.finite("initial.setpoint_m", self.initial.setpoint_m)?;
        Ok(())
    }

    /// The controller's knowledge: a delay bound `tau_max` in `[tau, MAX_TAU_MAX_S]`. Returns it.
    fn check_controller_knowledge(&self, c: &Checker, tau: f64) -> Result<f64, ValidationError> {
        let tau_max = c.at_least(
            "controller_knowledge.tau_max_s",
            self.controller_knowledge.tau_max_s,
            tau,
            "plant.delay_s",
        )?;
        if tau_max > MAX_TAU_MAX_S {
            return Err(c.fail(
                "controller_knowledge.tau_max_s",
                shown(tau_max),
                format!("must be <= {MAX_TAU_MAX_S} s"),
            ));
        }
        Ok(tau_max)
    }

    /// The cable: `0 <= tension_min < tension_max <= break_load`.
    fn check_cable(&self, c: &Checker) -> Result<(), ValidationError> {
        let cb = &self.cable;
        let tmin = c.non_negative("cable.tension_min_n", cb.tension_min_n)?;
        let tmax = c.greater_than(
            "cable.tension_max_n",
            cb.tension_max_n,
            tmin,
            "cable.tension_min_n",
        )?;
        c.at_least(
            "cable.break_load_n",
            cb.break_load_n,
            tmax,
            "cable.tension_max_n",
        )?;
        Ok(())
    }

    /// The fitness weights and bounds.
    fn check_fitness(&self, c: &Checker) -> Result<(), ValidationError> {
        c.positive("fitness.k_e", self.fitness.k_e)?;
        c.positive("fitness.j_max", self.fitness.j_max)?;
        c.non_negative("fitness.k_error", self.fitness.k_error)?;
        c.positive("fitness.e_bound_m", self.fitness.e_bound_m)?;
        Ok(())
    }

    /// The search boxes of both controllers.
    fn check_search(&self, c: &Checker) -> Result<(), ValidationError> {
        let r = &self.search.rtdc;
        c.interval("search.rtdc.alpha", r.alpha)?;
        c.interval("search.rtdc.beta", r.beta)?;
        c.interval("search.rtdc.gamma", r.gamma)?;
        c.interval("search.rtdc.k", r.k)?;
        let r = &self.search.rc;
        c.interval("search.rc.kp", r.kp)?;
        c.interval("search.rc.ki", r.ki)?;
        c.interval("search.rc.kd", r.kd)?;
        c.interval("search.rc.k1", r.k1)?;
        c.interval("search.rc.k2", r.k2)?;
        Ok(())
    }

    /// The tuning run: population, iterations and the constraint weights.
    fn check_tuning(&self, c: &Checker) -> Result<(), ValidationError> {
        let t = &self.tuning;
        if t.population < 2 {
            return Err(c.fail("tuning.population", t.population, "must be >= 2"));
        }
        if t.iterations < 1 {
            return Err(c.fail("tuning.iterations", t.iterations, "must be >= 1"));
        }
        c.non_negative(
            "tuning.stability_constraint.min_decay_rate_1_s",
            t.stability_constraint.min_decay_rate_1_s,
        )?;
        c.non_negative("tuning.guub_penalty_weight", t.guub_penalty_weight)?;
        Ok(())
    }

    /// The GUUB bound's parameters, with `guub.tau_hat_s` in `[tau, tau_max]` when set.
    fn check_guub(&self, c: &Checker, tau: f64, tau_max: f64) -> Result<(), ValidationError> {
        let g = &self.guub;
        c.finite("guub.mu1", g.mu1)?;
        c.finite("guub.mu2", g.mu2)?;
        c.positive("guub.eta", g.eta)?;
        c.positive("guub.t_max_s", g.t_max_s)?;
        if let Some(th) = g.tau_hat_s {
            c.at_least("guub.tau_hat_s", th, tau, "plant.delay_s")?;
            if th > tau_max {
                return Err(c.fail(
                    "guub.tau_hat_s",
                    th,
                    format!("must be <= controller_knowledge.tau_max_s = {tau_max}"),
                ));
            }
        }
        Ok(())
    }
}

impl Scenario {
    /// The validated parameters.
    pub fn params(&self) -> &ScenarioParams {
        &self.params
    }

    /// The validated `uncertainty` section, `None` for a nominal scenario (and for every
    /// realisation [`Scenario::sample`] returns).
    pub fn uncertainty(&self) -> Option<&Uncertainty> {
        self.uncertainty.as_ref()
    }

    /// The nominal scenario: this one with its `uncertainty` section removed (the file's point
    /// values; `self` unchanged when it has none).
    pub fn nominal(&self) -> Scenario {
        let mut params = self.params.clone();
        params.uncertainty = None;
        Scenario {
            params,
            n_steps: self.n_steps,
            uncertainty: None,
            basis: SharedBasis(None),
        }
    }

    /// Realisation `index` of seed `seed`: every uncertain quantity drawn from its own stream
    /// keyed by `(seed, index, its path)` ([`crate::scenario::uncertainty::stream`]), the Dryden gust (if
    /// any) added as the disturbance component `"gust"` tabulated on the stage grid, and the
    /// result validated like a file. The realisation has no uncertainty left, so every code path
    /// of a nominal scenario takes it unchanged. The same `(index, seed)` gives the same
    /// scenario whatever else was drawn before (common random numbers); a nominal scenario
    /// returns itself.
    ///
    /// The ranges were checked to keep every realisation valid, so the only error left is an
    /// overflow (a gust table past `f64` for a mass near 0); its message names the sample and
    /// the seed.
    pub fn sample(&self, index: u64, seed: u64) -> Result<Scenario, ValidationError> {
        let Some(unc) = &self.uncertainty else {
            return Ok(self.clone());
        };
        let (mut params, gust) = unc.realise(&self.params, self.n_steps, index, seed);
        if let (Some(values), Some(gust)) = (gust, unc.gust_model()) {
            let g = &gust.dryden;
            let mapping = match gust.mapping {
                GustMapping::Quadratic => {
                    "the drag of the relative wind W + u_g, f(-(W + u_g)) - f(-W)".to_owned()
                }
                GustMapping::Linear => format!(
                    "linearised: the drag slope -f'(-W) = {} 1/s times u_g",
                    shown(g.accel_gain(params.plant.drag_form, params.plant.c_per_m()))
                ),
            };
            params.disturbance.components.push(NamedSignal {
                name: GUST_COMPONENT.to_owned(),
                description: format!(
                    "Dryden longitudinal gust (MIL-F-8785C), sigma = {} m/s, L = {} m, mean wind W = {} m/s, \
                     drawn every {} s, as {mapping}; sample {index} of seed {seed}",
                    shown(g.sigma_m_s),
                    shown(g.length_m),
                    shown(g.airspeed_m_s),
                    shown(gust.knot_stride as f64 * 0.5 * params.time.step_s),
                ),
                offset: 0.0,
                sines: Vec::new(),
                table: StageSeries::new(params.time.step_s, values),
            });
        }
        let mut realised = params.check().map_err(|mut e| {
            e.context = format!("{} (sample {index} of seed {seed})", e.context);
            e
        })?;
        realised.basis = self.basis.clone();
        Ok(realised)
    }

    /// `signal` tabulated on this scenario's stage grid ([`SignalTable`]). An uncertain scenario
    /// and its realisations share one [`SineBasis`] of the nominal coupling's and disturbance's
    /// frequencies, built on first use, so that tabulating a realisation costs no `sin` per
    /// point; the values are the same bits as [`Signal::tabulate`]'s.
    pub fn tabulate(&self, signal: &Signal) -> SignalTable {
        SignalTable::with_basis(signal, self.time.step_s, self.n_steps, self.sine_basis())
    }

    /// Two signals tabulated side by side on this scenario's stage grid
    /// ([`SignalTable::pair_with_basis`]: each column the bits of [`Scenario::tabulate`]).
    pub fn tabulate_pair(&self, a: &Signal, b: &Signal) -> Vec<[f64; 2]> {
        SignalTable::pair_with_basis(a, b, self.time.step_s, self.n_steps, self.sine_basis())
    }

    /// The shared [`SineBasis`] of an uncertain scenario and its realisations, built on first
    /// use; `None` for a nominal scenario (or past [`crate::signal::MAX_BASIS_BYTES`]).
    fn sine_basis(&self) -> Option<&SineBasis> {
        let (h, n) = (self.time.step_s, self.n_steps);
        self.basis.0.as_ref().and_then(|b| {
            b.get_or_init(|| {
                let omegas = self
                    .coupling
                    .sines
                    .iter()
                    .chain(self.disturbance.components.iter().flat_map(|c| &c.sines))
                    .map(|s| s.omega_rad_s);
                SineBasis::new(h, n, omegas)
            })
            .as_ref()
        })
    }

    /// Number of integration steps `N = horizon_s / step_s`.
    pub fn n_steps(&self) -> usize {
        self.n_steps
    }

    /// The plant delay in whole steps, rounded to the nearest step.
    pub fn delay_steps(&self) -> usize {
        (self.plant.delay_s / self.time.step_s).round() as usize
    }

    /// The delay bound `tau_max` (the window's length) in whole steps, rounded to the nearest step.
    pub fn tau_max_steps(&self) -> usize {
        (self.controller_knowledge.tau_max_s / self.time.step_s).round() as usize
    }

    /// Lower bound `g_lo` of the coupling (Assumption 5): offset - sum |amplitudes|.
    pub fn g_lo(&self) -> f64 {
        self.coupling.lower_bound()
    }

    /// Upper bound `g_hi` of the coupling (Assumption 5): offset + sum |amplitudes|.
    pub fn g_hi(&self) -> f64 {
        self.coupling.upper_bound()
    }

    /// The total disturbance `d(t) = d1 + d2 + ...` as one signal.
    pub fn disturbance_signal(&self) -> Signal {
        self.disturbance.signal()
    }

    /// `tau_hat` of the GUUB conditions: `guub.tau_hat_s`, or `tau_max` when not given.
    pub fn tau_hat_s(&self) -> f64 {
        self.guub
            .tau_hat_s
            .unwrap_or(self.controller_knowledge.tau_max_s)
    }

    /// Bounds on the input `u` (m/s^2) from the cable limits, `None` when unlimited.
    pub fn input_bounds_m_s2(&self) -> Option<(f64, f64)> {
        self.cable.input_bounds_m_s2(self.plant.mass_kg)
    }
}
