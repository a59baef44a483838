//! Runs of the two models above (4) with the paper's controllers: the set-up (hover point from
//! Section 2's statics at the mean wind, the cable's constants from Table 1 and the tether file),
//! one closed-loop run with its metrics and records, and the tension-transmission bench.

use serde::Serialize;
use tautline_control::{
    ControllerSpec, EvalOptions, Evaluator, InputLimit, Metrics, MetricsObserver, Rc, Rtdc,
};
use tautline_dynamics::{
    Controller, DelayLine, Flow, Interpolation, Observer, Outcome, SampledController, Simulation,
    StepView, ZeroHistory,
};
use tautline_model::constants::GRAVITY_M_S2;
use tautline_model::format::significant;
use tautline_model::scenario::Scenario;
use tautline_model::table1::Table1;

use crate::cable::CableConsts;
use crate::catenary::ChainStatics;
use crate::error::PlanarError;
use crate::planar::{AltitudeLoop, Channel, Hover, PlanarPlant};
use crate::response::{self, Multisine, Ringing};
use crate::system::{
    CableSystem, FarEnd, Integrator, MeshBooks, MeshChange, Scratch, State, UavBody, WinchEnd, Wind,
};
use crate::tether::Tether;

/// Which plant a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// The design model (4) of the `control` crate (g prescribed).
    Reduced,
    /// Eq. (3) with a straight massless cable (g emerges).
    Planar,
    /// Eq. (3) on the lumped-mass elastic cable.
    PlanarCable,
}

impl Model {
    /// Parses `reduced`, `planar` or `planar-cable`, in any case, blanks around ignored.
    pub fn parse(s: &str) -> Result<Self, PlanarError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "reduced" => Ok(Self::Reduced),
            "planar" => Ok(Self::Planar),
            "planar-cable" => Ok(Self::PlanarCable),
            _ => Err(PlanarError::invalid(
                "--model",
                s,
                "must be reduced, planar or planar-cable",
            )),
        }
    }

    /// The name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Reduced => "reduced",
            Self::Planar => "planar",
            Self::PlanarCable => "planar-cable",
        }
    }
}

/// The metrics a planar run adds to [`Metrics`] (the `simulate --json` contract keys).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanarMetrics {
    /// Largest `|y - y_h|` over the run (m): how well Assumption 3 holds.
    pub max_altitude_excursion_m: f64,
    /// Largest cable tension at the winch (N).
    pub peak_tension_winch_n: f64,
    /// Largest cable tension at the UAV (N).
    pub peak_tension_uav_n: f64,
}

impl PlanarMetrics {
    /// Before the first step: no excursion, no tension seen.
    const START: PlanarMetrics = PlanarMetrics {
        max_altitude_excursion_m: 0.0,
        peak_tension_winch_n: f64::NEG_INFINITY,
        peak_tension_uav_n: f64::NEG_INFINITY,
    };

    /// One node: the altitude excursion `|y - y_h|` (m) and the tensions at the winch and at the
    /// UAV (N).
    #[inline]
    fn observe(&mut self, altitude_excursion_m: f64, tension_winch_n: f64, tension_uav_n: f64) {
        self.max_altitude_excursion_m = self.max_altitude_excursion_m.max(altitude_excursion_m);
        self.peak_tension_winch_n = self.peak_tension_winch_n.max(tension_winch_n);
        self.peak_tension_uav_n = self.peak_tension_uav_n.max(tension_uav_n);
    }
}

/// One recorded node of a planar run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanarPoint {
    /// Time (s).
    pub t_s: f64,
    /// UAV horizontal position from the winch (m).
    pub x_m: f64,
    /// UAV altitude (m).
    pub y_m: f64,
    /// Error `x_d - (x - x_h)` (m).
    pub e_m: f64,
    /// Horizontal velocity (m/s).
    pub v_m_s: f64,
    /// Commanded tension `-m u(t)` (N).
    pub tension_cmd_n: f64,
    /// Cable tension at the winch (N).
    pub tension_winch_n: f64,
    /// Cable tension at the UAV (N).
    pub tension_uav_n: f64,
    /// Lift (N).
    pub lift_n: f64,
    /// Direction cosine of the cable at the UAV, `x / r` (the emerging g).
    pub g: f64,
}

/// A cable shape at one time.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CableShape {
    /// Time (s).
    pub t_s: f64,
    /// Node positions from the winch to the UAV (m).
    pub nodes: Vec<[f64; 2]>,
}

/// A physical limit of the variable-length cable that ended a planar-cable run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MeshLimit {
    /// The winch wound the whole cable onto the drum (one segment left, reeling in further).
    ReeledIn,
    /// The winch paid out beyond [`PlanarSetup::max_segments`] segments.
    PaidOut,
}

/// The variable mesh of a planar-cable run: how the segment count moved at the winch
/// ([`CableSystem::remesh`]) and, when the run ended at a limit of the cable, which one (the
/// metrics' outcome is then `error-bound`, a failed run stopped early, not `diverged`, which is
/// kept for numbers that became non-finite or left the divergence bound).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeshReport {
    /// Segments at the start.
    pub segments_start: usize,
    /// Segments at the end.
    pub segments_end: usize,
    /// Fewest segments during the run.
    pub segments_min: usize,
    /// Most segments during the run.
    pub segments_max: usize,
    /// Nodes wound onto the drum.
    pub nodes_removed: usize,
    /// Nodes paid out.
    pub nodes_inserted: usize,
    /// The limit that ended the run, if one did.
    pub limit: Option<MeshLimit>,
}

impl MeshReport {
    /// A fixed mesh of `n` segments (planar's straight cable: 1).
    pub fn fixed(n: usize) -> Self {
        Self {
            segments_start: n,
            segments_end: n,
            segments_min: n,
            segments_max: n,
            nodes_removed: 0,
            nodes_inserted: 0,
            limit: None,
        }
    }
}

/// A planar run: the metrics of eq. (4)'s runs, the planar ones, and (when asked) the records.
#[derive(Debug, Clone)]
pub struct PlanarRun {
    /// The controller.
    pub spec: ControllerSpec,
    /// The `control` crate's metrics of the x channel.
    pub metrics: Metrics,
    /// The planar metrics.
    pub planar: PlanarMetrics,
    /// Every node (empty unless recorded).
    pub trace: Vec<PlanarPoint>,
    /// Cable shapes at [`SHAPE_TIMES_S`] (empty unless recorded).
    pub shapes: Vec<CableShape>,
    /// The segment count at the winch (planar: the one straight segment).
    pub mesh: MeshReport,
}

/// The times (s) at which `cable.csv` holds the cable's shape (those within the horizon).
pub const SHAPE_TIMES_S: [f64; 7] = [0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 10.0];

/// The cable's constants from Table 1 (linear density, diameter, drag coefficient, air density,
/// maximum lift).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableTable {
    /// `mu` (kg/m).
    pub linear_density_kg_m: f64,
    /// `d` (m).
    pub diameter_m: f64,
    /// `C_LDx`.
    pub drag_coefficient: f64,
    /// `rho` (kg/m^3).
    pub air_density_kg_m3: f64,
    /// `U1_max` (N).
    pub max_lift_n: f64,
}

impl CableTable {
    /// From Table 1.
    pub fn from_table1(t: &Table1) -> Self {
        Self {
            linear_density_kg_m: t.cable_linear_density_kg_m,
            diameter_m: t.cable_diameter_m,
            drag_coefficient: t.cable_drag_coefficient,
            air_density_kg_m3: t.air_density_kg_m3,
            max_lift_n: t.uav_max_lift_n,
        }
    }
}

/// A validated planar set-up: the scenario's evaluator (grid, delays, limits, metrics), the
/// hover point, the cable.
#[derive(Debug, Clone)]
pub struct PlanarSetup {
    model: Model,
    ev: Evaluator,
    tether: Tether,
    table: CableTable,
    hover: Hover,
    /// The lumped cable's hover shape (planar-cable).
    hover_shape: Option<ChainStatics>,
    integrator: Integrator,
    substep_factor: usize,
    remesh: bool,
    /// The planar-cable run's divergence bound on the UAV's position (m).
    divergence_bound_m: f64,
}

/// The planar-cable run's default divergence bound (m): the run has diverged when the UAV's
/// position leaves it or the cable's state becomes non-finite. The driver's bound, on every
/// state, is [`tautline_dynamics::DIVERGENCE_BOUND`] (1e9). A run that blows up numerically
/// passes the two at different steps (a fixed mesh, a semi-implicit integrator and a gust
/// amplitude of 1e8 m/s^2 with a wide error bound: diverged after 84 steps at 1e6 m, 85 at
/// 1e9), so the cable run keeps its own bound, and its outcomes; set another with
/// [`PlanarSetup::with_divergence_bound`].
pub const CABLE_DIVERGENCE_BOUND_M: f64 = 1e6;

/// The horizontal force (N) of the mean disturbance on the UAV, `m d_mean`.
pub fn mean_wind_force_n(scenario: &Scenario) -> f64 {
    let d_mean: f64 = scenario
        .disturbance
        .components
        .iter()
        .map(|c| c.offset)
        .sum();
    scenario.plant.mass_kg * d_mean
}

impl PlanarSetup {
    /// Validates the set-up of `model` (planar or planar-cable) on `scenario`.
    pub fn new(
        model: Model,
        scenario: &Scenario,
        table: CableTable,
        tether: Tether,
        options: EvalOptions,
    ) -> Result<Self, PlanarError> {
        if model == Model::Reduced {
            return Err(PlanarError::invalid(
                "--model",
                "reduced",
                "is run by the control crate, not the planar set-up",
            ));
        }
        let ev = Evaluator::new(scenario, options)
            .map_err(|e| PlanarError::Setup(format!("scenario {}: {e}", scenario.name)))?;
        let h_force = mean_wind_force_n(scenario);
        if h_force.is_nan() || h_force <= 0.0 {
            return Err(PlanarError::invalid(
                "disturbance (sum of offsets)",
                significant(h_force / scenario.plant.mass_kg, 6),
                "must be > 0 m/s^2: the hover point needs a mean wind towards +x",
            ));
        }
        let m = scenario.plant.mass_kg;
        let l = tether.cable_length_m;
        let y_h = tether.hover_altitude_m;
        let (hover, hover_shape) = match model {
            Model::Planar | Model::Reduced => {
                let x_h = (l * l - y_h * y_h).sqrt();
                let theta = (y_h / l).asin();
                let t = h_force / theta.cos();
                (
                    Hover {
                        x_m: x_h,
                        y_m: y_h,
                        tension_n: t,
                        cable_angle_rad: theta,
                        lift_n: m * GRAVITY_M_S2 + t * theta.sin(),
                    },
                    None,
                )
            }
            Model::PlanarCable => {
                let w = table.linear_density_kg_m * GRAVITY_M_S2;
                let shape = ChainStatics::at_altitude(
                    y_h,
                    h_force,
                    tether.segments,
                    l,
                    w,
                    tether.axial_stiffness_n,
                )?;
                let n = tether.segments;
                let end = shape.nodes[n];
                let v_end = shape.vertical0_n + (n - 1) as f64 * w * l / n as f64;
                let extra = 0.5 * table.linear_density_kg_m * l / n as f64;
                (
                    Hover {
                        x_m: end[0],
                        y_m: end[1],
                        tension_n: shape.tensions_n[n - 1],
                        cable_angle_rad: v_end.atan2(h_force),
                        lift_n: (m + extra) * GRAVITY_M_S2 + v_end,
                    },
                    Some(shape),
                )
            }
        };
        if hover.lift_n > table.max_lift_n {
            return Err(PlanarError::invalid(
                "tether.hover_altitude_m",
                significant(y_h, 6),
                format!(
                    "with cable_length_m = {} needs {} N of lift to hover in the mean wind, above U1_max = {} N (Table 1)",
                    significant(l, 6),
                    significant(hover.lift_n, 5),
                    significant(table.max_lift_n, 5)
                ),
            ));
        }
        if hover.tension_n > scenario.cable.tension_max_n {
            return Err(PlanarError::invalid(
                "tether.hover_altitude_m",
                significant(y_h, 6),
                format!(
                    "needs a hover tension of {} N, above cable.tension_max_n = {} N",
                    significant(hover.tension_n, 5),
                    significant(scenario.cable.tension_max_n, 5)
                ),
            ));
        }
        if model == Model::PlanarCable {
            let h = scenario.time.step_s;
            for (field, v) in [
                ("plant.delay_s", scenario.plant.delay_s),
                (
                    "controller_knowledge.tau_max_s",
                    scenario.controller_knowledge.tau_max_s,
                ),
            ] {
                let k = (v / h).round();
                if (k * h - v).abs() > 1e-9 * v {
                    return Err(PlanarError::invalid(
                        field,
                        significant(v, 6),
                        format!(
                            "must be a whole number of steps of time.step_s = {h} s for planar-cable"
                        ),
                    ));
                }
            }
            if options
                .sampling_period_s
                .is_some_and(|p| (p - h).abs() > 1e-12 * h)
            {
                return Err(PlanarError::invalid(
                    "--sampled",
                    significant(options.sampling_period_s.unwrap_or(0.0), 6),
                    "planar-cable samples its controller at every step (time.step_s) only",
                ));
            }
        }
        Ok(Self {
            model,
            ev,
            tether,
            table,
            hover,
            hover_shape,
            integrator: Integrator::Rk4,
            substep_factor: 1,
            remesh: true,
            divergence_bound_m: CABLE_DIVERGENCE_BOUND_M,
        })
    }

    /// The same set-up with the planar-cable run's divergence bound on the UAV's position at
    /// `bound_m` (m, > 0; default [`CABLE_DIVERGENCE_BOUND_M`]; the driver's is
    /// [`tautline_dynamics::DIVERGENCE_BOUND`]).
    pub fn with_divergence_bound(mut self, bound_m: f64) -> Result<Self, PlanarError> {
        if bound_m.is_nan() || bound_m <= 0.0 {
            return Err(PlanarError::invalid(
                "divergence_bound_m",
                bound_m,
                "must be > 0 m",
            ));
        }
        self.divergence_bound_m = bound_m;
        Ok(self)
    }

    /// The same set-up with another integrator for planar-cable.
    pub fn with_integrator(mut self, integrator: Integrator) -> Self {
        self.integrator = integrator;
        self
    }

    /// The same set-up with `factor` (>= 1) times the sub-steps of the stability limit (for the
    /// integrator comparison of docs/math.md); for the semi-implicit integrators, `factor`
    /// sub-steps per grid step (1: one step of `time.step_s`).
    pub fn with_substep_factor(mut self, factor: usize) -> Self {
        self.substep_factor = factor.max(1);
        self
    }

    /// The same set-up with the winch re-meshing on (the default) or off. Off, the mesh is fixed:
    /// the winch segment stretches without bound on pay-out
    /// and a run that reels it in below [`CableSystem::MIN_REST_FRACTION`] ends as diverged.
    pub fn with_remesh(mut self, on: bool) -> Self {
        self.remesh = on;
        self
    }

    /// The hover point.
    pub fn hover(&self) -> Hover {
        self.hover
    }

    /// The model.
    pub fn model(&self) -> Model {
        self.model
    }

    /// The scenario's evaluator (grid, limits, metrics set-up).
    pub fn evaluator(&self) -> &Evaluator {
        &self.ev
    }

    /// The tether.
    pub fn tether(&self) -> &Tether {
        &self.tether
    }

    fn altitude_loop(&self) -> AltitudeLoop {
        AltitudeLoop::with_bandwidth(self.tether.altitude_bandwidth_rad_s, self.table.max_lift_n)
    }

    /// The planar plant (eq. (3), straight cable).
    pub fn planar_plant(&self, altitude_held: bool) -> PlanarPlant {
        let mut alt = self.altitude_loop();
        alt.held = altitude_held;
        PlanarPlant::new(
            self.ev.plant().clone(),
            self.hover,
            self.ev.scenario().plant.mass_kg,
            alt,
        )
    }

    /// The lumped cable's constants.
    pub fn cable_consts(&self) -> CableConsts {
        let n = self.tether.segments;
        let l = self.tether.cable_length_m / n as f64;
        let t = &self.table;
        CableConsts {
            segments: n,
            segment_m: l,
            axial_stiffness_n: self.tether.axial_stiffness_n,
            axial_damping_n_s: self.tether.axial_damping_n_s,
            node_mass_kg: t.linear_density_kg_m * l,
            gravity_m_s2: GRAVITY_M_S2,
            drag_kg_m: if self.tether.cable_drag {
                0.5 * t.air_density_kg_m3 * t.drag_coefficient * t.diameter_m * l
            } else {
                0.0
            },
        }
    }

    /// The planar-cable system with the UAV at the far end.
    pub fn cable_system(&self) -> CableSystem<2> {
        let s = self.ev.scenario();
        let consts = self.cable_consts();
        let p = &s.plant;
        CableSystem {
            consts,
            winch: WinchEnd::Driven {
                mass_kg: self.tether.winch_mass_kg,
                time_constant_s: self.tether.winch_time_constant_s,
            },
            far: FarEnd::Uav(UavBody {
                mass_kg: p.mass_kg,
                extra_mass_kg: 0.5 * consts.node_mass_kg,
                drag_c_per_m: p.c_per_m(),
                drag_form: p.drag_form,
                disturbance: s.disturbance_signal(),
                altitude: self.altitude_loop(),
                hover_altitude_m: self.hover.y_m,
            }),
            wind: Wind::FromDisturbance {
                disturbance: s.disturbance_signal(),
                scale_m: 2.0 * p.mass_kg / (p.drag_coefficient * p.air_density_kg_m3 * p.area_m2),
            },
        }
    }

    /// Sub-steps per grid step of the planar-cable integrator (the stability limit with a
    /// margin: the explicit methods need `h omega <= 2.8`; we keep 2).
    /// The semi-implicit integrators take `factor` steps per grid step whatever the limit.
    pub fn substeps(&self, sys: &CableSystem<2>) -> usize {
        if !self.integrator.is_explicit() {
            return self.substep_factor;
        }
        let h = self.ev.scenario().time.step_s;
        (h / sys.stable_step_s()).ceil().max(1.0) as usize * self.substep_factor
    }

    /// Refuses a planar-cable run of `sys` whose explicit integrator would take more than
    /// [`MAX_NODE_STEPS`] (the semi-implicit ones take a fixed count a step).
    fn check_run_work(&self, sys: &CableSystem<2>) -> Result<(), PlanarError> {
        if !self.integrator.is_explicit() {
            return Ok(());
        }
        let s = self.ev.scenario();
        let steps = (s.time.step_s / sys.stable_step_s()).ceil().max(1.0)
            * self.substep_factor as f64
            * s.n_steps() as f64;
        check_work(sys, steps, self.max_segments(), s.time.horizon_s)
    }

    /// The most segments a planar-cable run may pay out to: twice the tether's (at most
    /// [`crate::tether::MAX_SEGMENTS`], at least the tether's).
    pub fn max_segments(&self) -> usize {
        let n = self.tether.segments;
        (2 * n).min(crate::tether::MAX_SEGMENTS).max(n)
    }

    /// One closed-loop run of `spec`; records every node and the cable shapes when `record`.
    pub fn run(&self, spec: &ControllerSpec, record: bool) -> Result<PlanarRun, PlanarError> {
        let s = self.ev.scenario();
        let h = s.time.step_s;
        let limit = InputLimit::from_bounds(s.input_bounds_m_s2());
        let sp = s.initial.setpoint_m;
        match (self.model, spec) {
            (Model::Planar, ControllerSpec::Rtdc(p)) => {
                Ok(self.run_planar(*spec, &Rtdc::new(*p, sp, limit, h), record))
            }
            (Model::Planar, ControllerSpec::Rc(p)) => {
                Ok(self.run_planar(*spec, &Rc::new(*p, sp, limit, h), record))
            }
            (Model::PlanarCable, ControllerSpec::Rtdc(p)) => {
                self.run_cable(*spec, &Rtdc::new(*p, sp, limit, h), record)
            }
            (Model::PlanarCable, ControllerSpec::Rc(p)) => {
                self.run_cable(*spec, &Rc::new(*p, sp, limit, h), record)
            }
            (Model::Reduced, _) => Err(PlanarError::invalid(
                "--model",
                "reduced",
                "is run by the control crate",
            )),
        }
    }

    fn run_planar<C>(&self, spec: ControllerSpec, ctrl: &C, record: bool) -> PlanarRun
    where
        C: Controller<2, 2> + SampledController<2, 2> + Copy,
    {
        let plant = self.planar_plant(false);
        let s = self.ev.scenario();
        let y0 = self.ev.initial_state();
        let y0 = [y0[0], y0[1], 0.0, 0.0, 0.0];
        let mut obs = PlanarObserver {
            metrics: MetricsObserver::new(*self.ev.metrics_setup()),
            plant: &plant,
            mass_kg: s.plant.mass_kg,
            setpoint_m: s.initial.setpoint_m,
            record,
            step_s: s.time.step_s,
            extra: PlanarMetrics::START,
            trace: Vec::with_capacity(if record { s.n_steps() + 1 } else { 0 }),
            shapes: Vec::new(),
        };
        let mut ws = self.ev.workspace();
        let c = Channel(*ctrl);
        let summary = match self.ev.simulation() {
            Simulation::Continuous(sim) => sim.run(&mut ws, &plant, &c, y0, &ZeroHistory, &mut obs),
            Simulation::Sampled(sim) => sim.run(&mut ws, &plant, &c, y0, &ZeroHistory, &mut obs),
        };
        PlanarRun {
            spec,
            metrics: obs.metrics.finish(summary.outcome),
            planar: finite_peaks(obs.extra),
            trace: obs.trace,
            shapes: obs.shapes,
            mesh: MeshReport::fixed(1),
        }
    }

    /// The cable's initial state: the UAV at its initial position, the lumped cable in its static
    /// shape (no drag) with the hover's horizontal tension (the winch has paid out or reeled in
    /// the difference from the hover shape), at rest, held by the winch; the altitude integral
    /// that holds the cable's vertical pull.
    pub fn initial_cable_state(&self, sys: &mut CableSystem<2>) -> Result<State<2>, PlanarError> {
        let n = sys.segments();
        let y0 = self.ev.initial_state();
        let end = [self.hover.x_m + y0[0], self.hover.y_m];
        let w = self.table.linear_density_kg_m * GRAVITY_M_S2;
        let h_force = mean_wind_force_n(self.ev.scenario());
        let l = self.tether.cable_length_m / n as f64;
        let through = |segments: usize| {
            ChainStatics::through_with_tension(
                end,
                h_force,
                segments,
                segments as f64 * l,
                w,
                self.tether.axial_stiffness_n,
            )
        };
        let (shape, payout) = if y0[0] == 0.0 {
            let s = self
                .hover_shape
                .clone()
                .ok_or_else(|| PlanarError::Setup("no hover shape".into()))?;
            (s, 0.0)
        } else {
            through(n)?
        };
        // With re-meshing on, a start whose winch segment lies outside the re-mesh window
        // `[REMOVE_BELOW, INSERT_ABOVE] l` moves into it by whole segments: the same airborne
        // cable `N l + s` as `N' = N + round(s / l)` segments of `l`, so that no paid-out length
        // beyond half a segment starts without its mass, and the first step does not re-mesh a
        // shape at rest.
        let rest = (l + payout) / l;
        let (shape, payout, n) = if self.remesh
            && !(CableSystem::<2>::REMOVE_BELOW..=CableSystem::<2>::INSERT_ABOVE).contains(&rest)
        {
            let moved = n as f64 + (payout / l).round();
            if !(1.0..=self.max_segments() as f64).contains(&moved) {
                return Err(PlanarError::invalid(
                    "initial.x0_m",
                    significant(y0[0], 6),
                    format!(
                        "needs {} m of cable paid out at the start, {} segments of {} m, outside \
                         the run's 1..={} segments",
                        significant(payout, 4),
                        moved,
                        significant(l, 4),
                        self.max_segments()
                    ),
                ));
            }
            let n2 = moved as usize;
            let (shape, payout) = through(n2)?;
            (shape, payout, n2)
        } else {
            (shape, payout, n)
        };
        sys.consts.segments = n;
        let mut z = State::zeros(n);
        for i in 0..n {
            z.pos[i] = shape.nodes[i + 1];
        }
        z.payout_m = payout;
        if l + payout < CableSystem::<2>::MIN_REST_FRACTION * l {
            return Err(PlanarError::invalid(
                "initial.x0_m",
                significant(y0[0], 6),
                format!(
                    "would reel in {} m of cable, more than the winch segment's stability margin ({} m of its {} m)",
                    significant(-payout, 4),
                    significant((1.0 - CableSystem::<2>::MIN_REST_FRACTION) * l, 4),
                    significant(l, 4)
                ),
            ));
        }
        z.vel[n - 1] = [y0[1], 0.0];
        z.winch_force_n = shape.tensions_n[0];
        if let FarEnd::Uav(u) = &sys.far {
            let v_end = shape.vertical0_n + (n - 1) as f64 * w * l;
            z.altitude_integral_m_s = v_end / ((u.mass_kg + u.extra_mass_kg) * u.altitude.ki);
        }
        Ok(z)
    }

    fn run_cable<C>(
        &self,
        spec: ControllerSpec,
        ctrl: &C,
        record: bool,
    ) -> Result<PlanarRun, PlanarError>
    where
        C: SampledController<2, 2>,
    {
        let s = self.ev.scenario();
        let h = s.time.step_s;
        let n_steps = s.n_steps();
        let m = s.plant.mass_kg;
        let mut sys = self.cable_system();
        let max_segments = self.max_segments();
        self.check_run_work(&sys)?;
        let mut z = self.initial_cable_state(&mut sys)?;
        let n0 = sys.segments();
        z.reserve_nodes(max_segments);
        let mut sc = Scratch::with_capacity(n0, max_segments);
        let mut books = MeshBooks::default();
        let mut mesh = MeshReport::fixed(n0);
        let m_sub = self.substeps(&sys);
        let dt = h / m_sub as f64;
        // The held inputs u_k (m/s^2), one a step: the applied input is u_{k - n_tau} (the plant
        // delay, eq. (4)'s `u(t - tau)`), and W = int_{t - tau_max}^t u the held window of the
        // last n_max (both whole steps, checked by `PlanarSetup::new`).
        let (n_tau, n_max) = (s.delay_steps(), s.tau_max_steps());
        let mut held = DelayLine::new(
            s.controller_knowledge.tau_max_s,
            h,
            None,
            Interpolation::ZeroOrderHold,
        )
        .map_err(|e| PlanarError::Setup(format!("scenario {}: {e}", s.name)))?;
        let mut w = 0.0;
        let mut xc = ctrl.initial_state(&[self.ev.initial_state()[0], self.ev.initial_state()[1]]);
        let mut metrics = MetricsObserver::new(*self.ev.metrics_setup());
        let mut extra = PlanarMetrics::START;
        let mut trace = Vec::with_capacity(if record { n_steps + 1 } else { 0 });
        let mut shapes = Vec::new();
        let mut next_shape = 0;
        let mut outcome = Outcome::Completed;
        let mut lift = 0.0;
        let bound = self.divergence_bound_m;
        for k in 0..=n_steps {
            let t = k as f64 * h;
            let n = sys.segments();
            let uav = z.pos[n - 1];
            let vel = z.vel[n - 1];
            let y = [uav[0] - self.hover.x_m, vel[0]];
            let u_k = ctrl.sample(t, &y, &mut xc, w, h);
            held.push(u_k);
            let u_delayed = held.lagged(n_tau, &ZeroHistory);
            sys.tensions(t, &z, &mut sc);
            let t_w = sc.tension_n[0];
            let t_u = sc.tension_n[n - 1];
            let alt = uav[1] - self.hover.y_m;
            extra.observe(alt.abs(), t_w, t_u);
            if k == 0 {
                lift = initial_lift(&sys, &z);
            }
            let flow = metrics.observe(&StepView {
                n: k,
                t,
                y: &y,
                xc: &xc,
                w,
                u_cmd: u_k,
                u_applied: u_delayed,
            });
            if record {
                let prev = if n >= 2 { z.pos[n - 2] } else { [0.0, 0.0] };
                let dx = uav[0] - prev[0];
                let dy = uav[1] - prev[1];
                trace.push(PlanarPoint {
                    t_s: t,
                    x_m: uav[0],
                    y_m: uav[1],
                    e_m: s.initial.setpoint_m - y[0],
                    v_m_s: vel[0],
                    tension_cmd_n: -m * u_k,
                    tension_winch_n: t_w,
                    tension_uav_n: t_u,
                    lift_n: lift,
                    g: dx / dx.hypot(dy),
                });
                record_shapes(&mut shapes, &mut next_shape, (t, h), &z.pos);
            }
            if flow == Flow::Stop {
                outcome = Outcome::Stopped { t_s: t };
                break;
            }
            if k == n_steps {
                break;
            }
            let cmd_n = -m * u_delayed;
            for j in 0..m_sub {
                lift = sys.step(
                    self.integrator,
                    t + j as f64 * dt,
                    dt,
                    &mut z,
                    cmd_n,
                    &mut sc,
                );
            }
            // W over [t_{k+1} - tau_max, t_{k+1}]: u_k enters, u_{k - n_max} leaves.
            w = held.held_window_step(w, n_max, &ZeroHistory);
            let finite = z.is_finite();
            if !finite || z.pos[n - 1][0].abs() > bound || z.pos[n - 1][1].abs() > bound {
                outcome = Outcome::Diverged {
                    t_s: (k + 1) as f64 * h,
                    non_finite: !finite,
                };
                break;
            }
            // The winch segment's window: wind a node on or pay one out (at most one per step:
            // a step moves the drum by millimetres, a segment is a metre).
            let window = WinchWindow {
                max_segments,
                books: &mut books,
                mesh: &mut mesh,
            };
            if let Some(end) =
                self.winch_window(&mut sys, &mut z, &mut sc, window, (k + 1) as f64 * h)
            {
                outcome = end;
                break;
            }
        }
        mesh.segments_end = sys.segments();
        mesh.nodes_removed = books.removed;
        mesh.nodes_inserted = books.inserted;
        Ok(PlanarRun {
            spec,
            metrics: metrics.finish(outcome),
            planar: finite_peaks(extra),
            trace,
            shapes,
            mesh,
        })
    }
}

/// The winch segment's books a planar-cable run keeps over its steps.
struct WinchWindow<'a> {
    max_segments: usize,
    books: &'a mut MeshBooks<2>,
    mesh: &'a mut MeshReport,
}

impl PlanarSetup {
    /// After a step ending at `t_next_s`: on a re-meshed cable, a node wound onto the drum or
    /// paid out when the winch segment leaves its window, and the run's end when the cable is
    /// wound in to its last segment or paid out to its most; on a fixed mesh, the run's end
    /// (diverged) when the winch segment's rest length falls below its minimum.
    fn winch_window(
        &self,
        sys: &mut CableSystem<2>,
        z: &mut State<2>,
        sc: &mut Scratch<2>,
        w: WinchWindow<'_>,
        t_next_s: f64,
    ) -> Option<Outcome> {
        if !self.remesh {
            return (z.payout_m
                < -(1.0 - CableSystem::<2>::MIN_REST_FRACTION) * sys.consts.segment_m)
                .then_some(Outcome::Diverged {
                    t_s: t_next_s,
                    non_finite: false,
                });
        }
        let limit = match sys.remesh(z, sc, w.max_segments, w.books) {
            MeshChange::ReeledIn => Some(MeshLimit::ReeledIn),
            MeshChange::PaidOut => Some(MeshLimit::PaidOut),
            MeshChange::None | MeshChange::Removed | MeshChange::Inserted => None,
        };
        let n = sys.segments();
        w.mesh.segments_min = w.mesh.segments_min.min(n);
        w.mesh.segments_max = w.mesh.segments_max.max(n);
        limit.map(|l| {
            w.mesh.limit = Some(l);
            Outcome::Stopped { t_s: t_next_s }
        })
    }
}

/// The cable's shape at `t` (step `h`) when `t` is the nearest step to the next of
/// [`SHAPE_TIMES_S`]: the winch at the origin, then the nodes `pos`.
fn record_shapes(
    shapes: &mut Vec<CableShape>,
    next_shape: &mut usize,
    (t, h): (f64, f64),
    pos: &[[f64; 2]],
) {
    while *next_shape < SHAPE_TIMES_S.len() && SHAPE_TIMES_S[*next_shape] <= t + 0.5 * h {
        if (SHAPE_TIMES_S[*next_shape] - t).abs() <= 0.5 * h {
            let mut nodes = Vec::with_capacity(pos.len() + 1);
            nodes.push([0.0, 0.0]);
            nodes.extend_from_slice(pos);
            shapes.push(CableShape { t_s: t, nodes });
        }
        *next_shape += 1;
    }
}

fn initial_lift(sys: &CableSystem<2>, z: &State<2>) -> f64 {
    match &sys.far {
        FarEnd::Uav(u) => {
            let p = z.pos[sys.segments() - 1];
            let v = z.vel[sys.segments() - 1];
            u.altitude
                .lift(
                    u.mass_kg + u.extra_mass_kg,
                    p[1] - u.hover_altitude_m,
                    v[1],
                    z.altitude_integral_m_s,
                )
                .0
        }
        FarEnd::Fixed(_) => 0.0,
    }
}

fn finite_peaks(mut e: PlanarMetrics) -> PlanarMetrics {
    if !e.peak_tension_winch_n.is_finite() {
        e.peak_tension_winch_n = 0.0;
    }
    if !e.peak_tension_uav_n.is_finite() {
        e.peak_tension_uav_n = 0.0;
    }
    e
}

/// The observer of a planar run on the driver: the `control` crate's metrics of the x channel,
/// the planar peaks and the records.
struct PlanarObserver<'a> {
    metrics: MetricsObserver,
    plant: &'a PlanarPlant,
    mass_kg: f64,
    setpoint_m: f64,
    record: bool,
    step_s: f64,
    extra: PlanarMetrics,
    trace: Vec<PlanarPoint>,
    shapes: Vec<CableShape>,
}

impl<const NC: usize> Observer<5, NC> for PlanarObserver<'_> {
    fn observe(&mut self, v: &StepView<'_, 5, NC>) -> Flow {
        let flow = self.metrics.observe(v);
        // The straight massless cable: the winch end carries the command now, the UAV end the
        // command of tau ago.
        let t_w = -self.mass_kg * v.u_cmd;
        let t_u = -self.mass_kg * v.u_applied;
        let e = &mut self.extra;
        e.observe(v.y[2].abs(), t_w, t_u);
        if self.record {
            let hv = self.plant.hover();
            let (g, _) = self.plant.direction(v.y);
            let (x, y) = (hv.x_m + v.y[0], hv.y_m + v.y[2]);
            self.trace.push(PlanarPoint {
                t_s: v.t,
                x_m: x,
                y_m: y,
                e_m: self.setpoint_m - v.y[0],
                v_m_s: v.y[1],
                tension_cmd_n: t_w,
                tension_winch_n: t_w,
                tension_uav_n: t_u,
                lift_n: self.plant.lift_n(v.y),
                g,
            });
            if SHAPE_TIMES_S
                .iter()
                .any(|&ts| (ts - v.t).abs() <= 0.5 * self.step_s)
            {
                self.shapes.push(CableShape {
                    t_s: v.t,
                    nodes: vec![[0.0, 0.0], [x, y]],
                });
            }
        }
        flow
    }
}

/// The most node-steps (segments times integrator steps) one planar-cable run or transmission
/// bench may take: about a minute of one core at the lumped cable's 10-30 ns a node-step. A
/// stiffer, more damped or finer cable than that is refused before it runs, naming the field.
pub const MAX_NODE_STEPS: f64 = 2e9;

/// The transmission bench's most recorded points: beyond, every `ceil(steps / N)`-th step is
/// recorded (the tension's crossings are then read on that coarser series).
pub const MAX_TRANSMISSION_POINTS: usize = 2_000_000;

/// Refuses a run of `steps` integrator steps over `segments` segments above [`MAX_NODE_STEPS`],
/// naming the parameter that sets the explicit step (the stiffness or the damping) or, when the
/// step is not the reason, the segments.
fn check_work(
    sys: &CableSystem<2>,
    steps: f64,
    segments: usize,
    horizon_s: f64,
) -> Result<(), PlanarError> {
    let work = steps * segments as f64;
    if work <= MAX_NODE_STEPS {
        return Ok(());
    }
    let c = &sys.consts;
    let (omega, lambda) = sys.stable_rates();
    let (field, value) = if segments as f64 >= steps {
        ("tether.segments", segments.to_string())
    } else if omega >= lambda {
        (
            "tether.axial_stiffness_n",
            significant(c.axial_stiffness_n, 6),
        )
    } else {
        (
            "tether.axial_damping_n_s",
            significant(c.axial_damping_n_s, 6),
        )
    };
    Err(PlanarError::invalid(
        field,
        value,
        format!(
            "with axial_stiffness_n = {}, axial_damping_n_s = {} and {segments} segments needs {} \
             node-steps (segments x integrator steps of at most {} s, the explicit integrator's \
             stability limit) over {} s, more than {MAX_NODE_STEPS:e} (about a minute): lower \
             the stiffness, the damping or the segments",
            significant(c.axial_stiffness_n, 6),
            significant(c.axial_damping_n_s, 6),
            significant(work, 3),
            significant(sys.stable_step_s(), 3),
            significant(horizon_s, 6),
        ),
    ))
}

/// One length of the transmission bench (the `tautline transmission --json` contract).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TransmissionRun {
    /// Cable length (m).
    pub cable_length_m: f64,
    /// Static tension of the last segment before the step (N): the lumped cable's tension near
    /// `s = L - l/2`, first order in `1/N` (the key is kept for scripts; see `uav_force_n`).
    pub mean_tension_n: f64,
    /// The static force the cable exerts on the UAV end before the step (N): the last segment's
    /// pull plus the half segment the end carries ([`ChainStatics::far_end_force_n`]), the
    /// continuous cable's end tension to second order in `1/N`.
    pub uav_force_n: f64,
    /// Time from the step in winch force to 10 % of the UAV-end tension's final change (s).
    pub dead_time_s: f64,
    /// Time from the step to 50 % of the final change (s): the delay a rig with a tension sensor
    /// at each end reads by the half-way definition.
    pub delay_50_s: f64,
    /// The lag at which the cross-correlation of the winch-end and UAV-end tensions peaks under
    /// the band-limited winch input [`TRANSMISSION_XCORR_INPUT`] (s): the delay a rig reads by
    /// correlating its two sensors ([`crate::response::xcorr_lag`]).
    pub xcorr_delay_s: f64,
    /// First-order-plus-dead-time fit.
    pub fopdt: Fopdt,
    /// The overshoot and the ringing about the final change ([`crate::response::ringing`]).
    pub ringing: Ringing,
    /// The axial quarter-wave period `4 L sqrt(mu / EA)` (s): the period an elastic rod fixed at
    /// one end and forced at the other by a force alone rings at.
    pub quarter_wave_period_s: f64,
    /// The period of the same rod's fundamental with the winch mass `M` at its forced end (s):
    /// `2 pi L / (beta c)`, `c = sqrt(EA / mu)`, `beta tan beta = mu L / M`
    /// ([`crate::response::loaded_rod_beta`]); the bench's ringing is this mode.
    pub winch_loaded_period_s: f64,
}

/// `K (1 - exp(-(t - theta) / T))` for `t > theta`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fopdt {
    /// Static gain `K`: final UAV-end change over the winch step.
    pub gain: f64,
    /// `T` (s).
    pub time_constant_s: f64,
    /// `theta` (s).
    pub dead_time_s: f64,
    /// Root-mean-square difference between the fit and the record over the whole run, over the
    /// final change ([`crate::response::fopdt_error`]).
    pub rms_error: f64,
    /// The largest absolute difference, over the final change.
    pub max_error: f64,
}

/// The largest UAV-end tension change of a valid transmission run, in steps: beyond, the run is
/// refused (a cable's overshoot is about 2).
pub const TRANSMISSION_SPIKE_LIMIT: f64 = 10.0;

/// The step of the transmission bench, as a fraction of the winch-end static tension.
pub const TRANSMISSION_STEP_FRACTION: f64 = 0.2;

/// The band-limited winch input of the transmission bench's correlation run: 0.2-5 Hz (the
/// harmonics 1-25 of 0.2 Hz, a period of 5 s), faded in over 1 s; a winch drive's band, below
/// the cable's axial ringing (12-26 Hz at 20-50 m).
pub const TRANSMISSION_XCORR_INPUT: Multisine = Multisine {
    f0_hz: 0.2,
    k_lo: 1,
    k_hi: 25,
    ramp_s: 1.0,
};

/// The correlation run's input amplitude, as a fraction of the winch-end static tension.
pub const TRANSMISSION_XCORR_FRACTION: f64 = 0.05;

/// The correlation run: settle for this long after the start (s), then record one period of the
/// input (5 s) at [`TRANSMISSION_XCORR_SAMPLE_S`], with lags up to 0.5 s either side.
const TRANSMISSION_XCORR_SETTLE_S: f64 = 3.0;
const TRANSMISSION_XCORR_RECORD_S: f64 = 5.0;
const TRANSMISSION_XCORR_MAX_LAG_S: f64 = 0.5;
/// The correlation run's sampling interval (s), at least one integration step.
pub const TRANSMISSION_XCORR_SAMPLE_S: f64 = 2.5e-4;

/// The tension-transmission bench: the lumped cable of `tether` (its length) in still air, the
/// UAV end clamped at the hover point of the scenario's mean wind, the winch end driven by a force
/// that steps at `t = 0` from the static winch-end tension by
/// [`TRANSMISSION_STEP_FRACTION`]; the UAV-end tension's response gives the dead time to 10 % and
/// a first-order-plus-dead-time fit (two-point method of Sundaresan and Krishnaswamy, 1977: the
/// times `t1`, `t2` at 35.3 % and 85.3 % give `T = 0.67 (t2 - t1)`, `theta = 1.3 t1 - 0.29 t2`).
pub fn transmission(
    scenario: &Scenario,
    table: CableTable,
    tether: Tether,
) -> Result<TransmissionRun, PlanarError> {
    let setup = PlanarSetup::new(
        Model::PlanarCable,
        scenario,
        table,
        tether,
        EvalOptions::default(),
    )?;
    let shape = setup
        .hover_shape
        .clone()
        .ok_or_else(|| PlanarError::Setup("no hover shape".into()))?;
    let n = tether.segments;
    let consts = setup.cable_consts();
    let end = shape.nodes[n];
    let sys = CableSystem {
        consts,
        winch: WinchEnd::Direct {
            mass_kg: tether.winch_mass_kg,
        },
        far: FarEnd::Fixed(end),
        wind: Wind::Calm,
    };
    let mut z = State::zeros(n);
    for i in 0..n {
        z.pos[i] = shape.nodes[i + 1];
    }
    let t0 = shape.tensions_n[0];
    let tu0 = shape.tensions_n[n - 1];
    let step = TRANSMISSION_STEP_FRACTION * t0;
    let mu = table.linear_density_kg_m;
    let transverse_s = tether.cable_length_m * (mu / tu0).sqrt();
    let horizon = (2.0 + 6.0 * transverse_s).min(60.0);
    let dt = sys.stable_step_s().min(1e-3) * 0.99;
    check_work(&sys, (horizon / dt).ceil(), n, horizon)?;
    let steps = (horizon / dt).ceil() as usize;
    let stride = steps.div_ceil(MAX_TRANSMISSION_POINTS).max(1);
    let mut sc = Scratch::new(n);
    let mut series = Vec::with_capacity(steps / stride + 2);
    series.push((0.0, 0.0));
    // The drum may reel in at most this much: below a quarter of its rest length the winch
    // segment's axial mode passes RK4's stability limit (h omega = 2 sqrt 2 at the step sized for
    // half a segment), and the lumped chain no longer represents the cable.
    let reel_in_limit = 0.75 * consts.segment_m;
    // A response beyond this many steps is no cable's: the overshoot is 1.8-2.3 (quarter-wave
    // ringing), a collapsing segment gives 1e2-1e3.
    let spike_limit = TRANSMISSION_SPIKE_LIMIT * step;
    for k in 0..steps {
        sys.step(
            Integrator::Rk4,
            k as f64 * dt,
            dt,
            &mut z,
            t0 + step,
            &mut sc,
        );
        if !z.is_finite() {
            return Err(PlanarError::Setup(format!(
                "the transmission run of a {} m cable diverged at t = {} s",
                tether.cable_length_m,
                k as f64 * dt
            )));
        }
        let t = (k + 1) as f64 * dt;
        sys.tensions(t, &z, &mut sc);
        let change = sc.tension_n[n - 1] - tu0;
        let reason = if z.payout_m < -reel_in_limit {
            Some(format!(
                "reels the drum in {} m by t = {} s, past three quarters of the winch segment's {} m",
                significant(-z.payout_m, 4),
                significant(t, 4),
                significant(consts.segment_m, 4)
            ))
        } else if change.abs() > spike_limit {
            Some(format!(
                "makes the UAV-end tension change by {} N at t = {} s, {} times the step",
                significant(change, 4),
                significant(t, 4),
                significant(change / step, 3)
            ))
        } else {
            None
        };
        if let Some(reason) = reason {
            return Err(PlanarError::invalid(
                "disturbance (sum of offsets)",
                significant(mean_wind_force_n(scenario) / scenario.plant.mass_kg, 6),
                format!(
                    "gives a hover tension of {} N at the UAV of a {} m cable, too slack for the \
                     bench: its step of {} N {reason}, so the lumped cable no longer represents it",
                    significant(tu0, 4),
                    significant(tether.cable_length_m, 6),
                    significant(step, 4),
                ),
            ));
        }
        if (k + 1) % stride == 0 || k + 1 == steps {
            series.push((t, change));
        }
    }
    let mut zx = State::zeros(n);
    for i in 0..n {
        zx.pos[i] = shape.nodes[i + 1];
    }
    let xcorr_delay_s = xcorr_run(&sys, zx, t0, dt, reel_in_limit)?;
    // The final change: the mean over the last quarter (the sag modes ring, lightly damped).
    let tail = &series[series.len() * 3 / 4..];
    let fin = tail.iter().map(|p| p.1).sum::<f64>() / tail.len() as f64;
    let crossing = |frac: f64| response::crossing(&series, frac, fin);
    let dead = crossing(0.1);
    let t1 = crossing(0.353);
    let t2 = crossing(0.853);
    let (time_constant_s, dead_time_s) = (0.67 * (t2 - t1), (1.3 * t1 - 0.29 * t2).max(0.0));
    // The axial wave's transit time L / c, c = sqrt(EA / mu).
    let wave_s = tether.cable_length_m * (mu / tether.axial_stiffness_n).sqrt();
    let (rms_error, max_error) = response::fopdt_error(&series, fin, time_constant_s, dead_time_s);
    Ok(TransmissionRun {
        cable_length_m: tether.cable_length_m,
        mean_tension_n: tu0,
        uav_force_n: shape.far_end_force_n(),
        dead_time_s: dead,
        delay_50_s: crossing(0.5),
        xcorr_delay_s,
        fopdt: Fopdt {
            gain: fin / step,
            time_constant_s,
            dead_time_s,
            rms_error,
            max_error,
        },
        ringing: response::ringing(&series, step, fin),
        quarter_wave_period_s: 4.0 * wave_s,
        winch_loaded_period_s: 2.0 * std::f64::consts::PI * wave_s
            / response::loaded_rod_beta(mu * tether.cable_length_m / tether.winch_mass_kg),
    })
}

/// The transmission bench's correlation run from the static state `z` (winch-end tension `t0`):
/// the winch force `t0 (1 + a m(t))` with `m` = [`TRANSMISSION_XCORR_INPUT`] and
/// `a` = [`TRANSMISSION_XCORR_FRACTION`], both ends' tensions recorded after the settling time,
/// and the lag of their cross-correlation's peak (s).
fn xcorr_run(
    sys: &CableSystem<2>,
    mut z: State<2>,
    t0: f64,
    dt: f64,
    reel_in_limit: f64,
) -> Result<f64, PlanarError> {
    let n = sys.segments();
    let stride = ((TRANSMISSION_XCORR_SAMPLE_S / dt).round() as usize).max(1);
    let ts = stride as f64 * dt;
    let max_lag = (TRANSMISSION_XCORR_MAX_LAG_S / ts).round() as usize;
    let len = (TRANSMISSION_XCORR_RECORD_S / ts).round() as usize;
    // y (the UAV end) runs max_lag samples either side of x (the winch end).
    let y_from = ((TRANSMISSION_XCORR_SETTLE_S / ts).round() as usize).max(max_lag);
    let x_from = y_from + max_lag;
    let samples = x_from + len + max_lag;
    check_work(
        sys,
        (samples * stride) as f64,
        n,
        (samples * stride) as f64 * dt,
    )?;
    let mut sc = Scratch::new(n);
    let (mut x, mut y) = (
        Vec::with_capacity(len),
        Vec::with_capacity(len + 2 * max_lag),
    );
    let amp = TRANSMISSION_XCORR_FRACTION * t0;
    for k in 0..samples * stride {
        let t = k as f64 * dt;
        sys.step(
            Integrator::Rk4,
            t,
            dt,
            &mut z,
            t0 + amp * TRANSMISSION_XCORR_INPUT.value(t),
            &mut sc,
        );
        if !z.is_finite() || z.payout_m < -reel_in_limit {
            return Err(PlanarError::Setup(format!(
                "the transmission bench's correlation run of a {} m cable {} at t = {} s",
                significant(sys.consts.segment_m * n as f64, 6),
                if z.is_finite() {
                    "reeled the drum in past three quarters of the winch segment"
                } else {
                    "diverged"
                },
                significant(t, 4)
            )));
        }
        if (k + 1) % stride == 0 {
            let j = (k + 1) / stride;
            sys.tensions((k + 1) as f64 * dt, &z, &mut sc);
            if (x_from..x_from + len).contains(&j) {
                x.push(sc.tension_n[0]);
            }
            if (y_from..y_from + len + 2 * max_lag).contains(&j) {
                y.push(sc.tension_n[n - 1]);
            }
        }
    }
    Ok(response::xcorr_lag(&x, &y, ts, max_lag))
}
