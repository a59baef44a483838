//! Physical model of the tethered UAV of Liang, Bai & Meng, "HHO-Based Cable Tension Control of
//! Tethered UAV with Unknown Input Time Delay" (Drones 2025, 9(9), 617), and the static
//! wind-resistance analysis of its Section 2.
//!
//! * [`table1`]: Table 1 with provenance, validated once ([`table1::Table1File::check`]).
//! * [`constants`]: gravity ([`constants::GRAVITY_M_S2`] = 9.81 m/s^2).
//! * [`drag`]: UAV drag of eq. (4) (`"signed"` `-c v|v|`, default, or `"literal"` `-c v^2`) and the
//!   cable drag of Remark 1.
//! * [`signal`]: `offset + sum of sines` signals and their one-off tabulation on the RK4 grid.
//! * [`scenario`]: the simulation scenario schema (below); [`scenario::Scenario::sample`] draws
//!   a realisation of a scenario with an `uncertainty` section.
//! * [`scenario::uncertainty`]: that section, a part of the scenario (a field of it, whose draws
//!   set its fields): distributions over scenario numbers, the Dryden gust (MIL-F-8785C), the
//!   keyed random streams (common random numbers).
//! * [`statics`]: Section 2 (eqs. (1)-(2), Figures 2-4); [`figures`] draws them.
//! * [`fixtures`]: the one loader for everything under `fixtures/`.
//! * [`field_path`]: the one grammar of a path to a scenario field (uncertainty keys, sweep axes).
//! * [`paper`]: the numbers the paper prints, for comparison.
//! * [`choices`]: the constants the paper does not print, each with its origin.
//!
//! # Sign conventions
//! `x` is horizontal position (m), `+x` downwind; `e = x_d - x`; `u` is the cable input (m/s^2);
//! the tension is `T = -m u >= 0`, so a limited cable has `u` in `[-T_max/m, -T_min/m]`;
//! `d ~ +7 m/s^2` pushes toward `+x`.
//!
//! # Scenario schema (`fixtures/scenarios/<name>.json`)
//! Every field is required unless marked optional; unknown fields are rejected.
//!
//! | field | unit | meaning / check |
//! |---|---|---|
//! | `name`, `description`, `source` | text | name = file stem; provenance of the numbers |
//! | `time.step_s` | s | RK4 step `h` > 0 |
//! | `time.horizon_s` | s | `T_end`, a whole number of steps |
//! | `plant.mass_kg` | kg | `m` > 0 (Table 1) |
//! | `plant.drag_form` | - | `"signed"` or `"literal"` |
//! | `plant.drag_coefficient`, `plant.air_density_kg_m3`, `plant.area_m2` | -, kg/m^3, m^2 | > 0; `c = C rho S / (2 m)` via [`scenario::PlantSpec::c_per_m`] |
//! | `plant.delay_s` | s | true delay `tau` > 0 (unknown to the controller) |
//! | `coupling` | - | `g(t)`: `{offset, sines: [{amplitude, omega_rad_s, phase_rad}]}`; `g_lo = offset - sum|a|` > 0 |
//! | `disturbance.components` | m/s^2 | named `{name, description, offset, sines}`; summed into `d(t)` |
//! | `initial.x0_m`, `initial.v0_m_s`, `initial.setpoint_m` | m, m/s, m | finite |
//! | `controller_knowledge.tau_max_s` | s | `tau_max >= tau` (Assumption 4) |
//! | `cable.tension_min_n`, `cable.tension_max_n`, `cable.break_load_n` | N | `0 <= min < max <= break` |
//! | `cable.limit` | - | `"limited"` (clip `u`) or `"unlimited"` |
//! | `fitness.k_e`, `fitness.j_max`, `fitness.k_error`, `fitness.e_bound_m` | -, -, 1/s, m | Section 4 fitness; `k_error >= 0`, others > 0 |
//! | `search.rtdc.{alpha,beta,gamma,k}`, `search.rc.{kp,ki,kd,k1,k2}` | - | `[lo, hi]`, finite, `lo < hi` |
//! | `tuning.population`, `tuning.iterations`, `tuning.seed` | - | >= 2, >= 1, u64 |
//! | `tuning.stability_constraint.{enabled, min_decay_rate_1_s}` | -, 1/s | rate >= 0 |
//! | `tuning.guub_penalty_weight` | - | >= 0 (0: off) |
//! | `guub.mu1`, `guub.mu2`, `guub.eta`, `guub.t_max_s` | -, -, -, s | finite; `eta`, `t_max` > 0 |
//! | `guub.tau_hat_s` (optional) | s | in `[tau, tau_max]`; absent means `tau_max` |
//! | `uncertainty` (optional) | - | absent: nominal. Present: the fields above are nominal values; [`scenario::Scenario::sample`] draws realisations ([`scenario::uncertainty`]) |
//! | `uncertainty.samples` (optional) | - | realisations `M` for a robust evaluation, in `[1, 1e6]` |
//! | `uncertainty.quantities` | - | map path -> distribution; paths `plant.delay_s`, `plant.mass_kg`, `plant.drag_coefficient`, `initial.x0_m`, `coupling.offset`, `coupling.sines[J].amplitude`, `disturbance.components[I].offset`, `disturbance.components[I].sines[J].{amplitude,phase_rad}` (`J` = `*`: each sine on its own); each path once |
//! | distribution | unit of its field | `{"uniform": [lo, hi]}`, `{"normal": {mean, sd, lo, hi}}` (truncated), `{"list": [..]}` (<= 1024); finite, `lo <= hi`, `sd >= 0`, `lo <= mean <= hi`, contains the nominal value |
//! | range checks | - | delay in `[time.step_s, tau_max]` (and `<= guub.tau_hat_s` if given); mass, drag coefficient `> 0`; `min offset - sum max|amplitude| > 0` for the coupling (Assumption 5 on every draw) |
//! | `uncertainty.gust.dryden.{sigma_m_s, length_m, airspeed_m_s}` (optional) | m/s, m, m/s | Dryden longitudinal gust: `0 <= sigma <= 100`, `L > 0`, `0 < V <= 343`; added as the disturbance component `gust`, `2 c V u_g` |
//! | `tether` (optional) | - | the planar models' cable parameters over the tether file, field by field ([`scenario::TetherSection`]): `axial_stiffness_n` (N, > 0), `axial_damping_n_s` (N s, >= 0), `segments` (`[1, 2000]`), `winch_time_constant_s` (s, > 0), `winch_mass_kg` (kg, > 0), `hover_altitude_m` (m, > 0), `altitude_bandwidth_rad_s` (rad/s, > 0), `cable_drag` (bool), `source` (field -> text); absent: the file's values, and the scenario serialises without the section |
//!
//! # Invariants
//! This crate knows nothing of controllers, integrators or optimisers: it holds constants,
//! closed-form statics and signals. It never panics on file contents, never returns a silent
//! NaN from validated inputs, and physical constants have no `Default`.

pub mod choices;
pub mod constants;
pub mod drag;
pub mod error;
pub mod field_path;
pub mod figures;
pub mod fixtures;
pub mod format;
pub mod paper;
pub mod scenario;
pub mod signal;
pub mod statics;
pub mod table1;

pub use constants::GRAVITY_M_S2;
pub use drag::{CableDragForm, DragForm};
pub use error::{FixtureError, ValidationError};
pub use paper::PaperValues;
pub use scenario::uncertainty::{
    Distribution, DrydenParams, DrydenSpec, Gust, GustIntensity, GustMapping, Uncertainty,
    UncertaintyParams,
};
pub use scenario::{Scenario, ScenarioParams};
pub use signal::{Signal, SignalTable, Sine, StageSeries};
pub use statics::{StaticModel, StaticsReport};
pub use table1::Table1;
