//! The planar tethered UAV of eq. (3) as physics, with the straight massless cable: the UAV a
//! point mass in `(x, y)`, the delayed cable tension along the line to the winch at the origin.
//! With `x` and `y` the deviations from the hover point `(x_h, y_h)` (reading.md s.2 signs):
//!
//! ```text
//! x'' = f(x') + d(t) + g u(t - tau),     g  = (x_h + x) / r,  r = sqrt((x_h + x)^2 + (y_h + y)^2)
//! y'' = U1 / m - g0 + f(y') + g_y u(t - tau),   g_y = (y_h + y) / r
//! ```
//!
//! with `u = -T/m` the controller's input (the tension `T >= 0` pulls towards the winch), `f` the
//! scenario's drag, `d(t)` its disturbance, and the lift `U1 in [0, U1_max]` from a PID altitude
//! loop much faster than the tension loop (Assumption 3). `g` is no longer prescribed: it emerges.

use tautline_control::TuavPlant;
use tautline_dynamics::{Controller, Plant, SampledController, Stage, StageValues};
use tautline_model::constants::GRAVITY_M_S2;

/// The hover point and the tension that holds the mean wind there.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Hover {
    /// Horizontal distance from the winch (m).
    pub x_m: f64,
    /// Altitude (m).
    pub y_m: f64,
    /// Cable tension at the UAV (N).
    pub tension_n: f64,
    /// Cable angle above the horizontal at the UAV (rad).
    pub cable_angle_rad: f64,
    /// Lift needed (N).
    pub lift_n: f64,
}

/// The altitude loop: `U1 = clamp(m (g0 + kp e + kd e' + ki int e), 0, U1_max)`, `e = -y`, with
/// the gains of a triple pole at `-omega` (`kd = 3 omega`, `kp = 3 omega^2`, `ki = omega^3`) and
/// the integral frozen while the lift is saturated in the direction of the error; or the altitude
/// held exactly (`y'' = 0`, the reduction of Assumption 3 to its limit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AltitudeLoop {
    /// Hold the altitude exactly instead of flying the loop.
    pub held: bool,
    /// Proportional gain (1/s^2).
    pub kp: f64,
    /// Derivative gain (1/s).
    pub kd: f64,
    /// Integral gain (1/s^3).
    pub ki: f64,
    /// Maximum lift (N).
    pub max_lift_n: f64,
}

impl AltitudeLoop {
    /// The loop with a triple pole at `-omega_rad_s`.
    pub fn with_bandwidth(omega_rad_s: f64, max_lift_n: f64) -> Self {
        Self {
            held: false,
            kp: 3.0 * omega_rad_s * omega_rad_s,
            kd: 3.0 * omega_rad_s,
            ki: omega_rad_s.powi(3),
            max_lift_n,
        }
    }

    /// The lift (N) for mass `m` at altitude deviation `y`, rate `vy`, integral `iy`, and the
    /// integral's rate (anti-windup).
    #[inline(always)]
    pub fn lift(&self, mass_kg: f64, y: f64, vy: f64, iy: f64) -> (f64, f64) {
        let e = -y;
        let raw = mass_kg * (GRAVITY_M_S2 + self.kp * e - self.kd * vy + self.ki * iy);
        let u1 = raw.clamp(0.0, self.max_lift_n);
        let di = if (raw >= self.max_lift_n && e > 0.0) || (raw <= 0.0 && e < 0.0) {
            0.0
        } else {
            e
        };
        (u1, di)
    }
}

/// Eq. (3) with the straight massless cable. State `[x, x', y, y', int e_y]` (m, m/s, m, m/s, m s),
/// `x, y` deviations from the hover point.
#[derive(Debug, Clone)]
pub struct PlanarPlant {
    reduced: TuavPlant,
    hover: Hover,
    mass_kg: f64,
    altitude: AltitudeLoop,
}

impl PlanarPlant {
    /// The plant around `hover`, with the scenario's drag and disturbance (tabulated by
    /// [`TuavPlant`], whose coupling table is not used).
    pub fn new(reduced: TuavPlant, hover: Hover, mass_kg: f64, altitude: AltitudeLoop) -> Self {
        Self {
            reduced,
            hover,
            mass_kg,
            altitude,
        }
    }

    /// The hover point.
    pub fn hover(&self) -> Hover {
        self.hover
    }

    /// The direction cosines `(g, g_y)` of the cable at the state `y`.
    #[inline(always)]
    pub fn direction(&self, y: &[f64; 5]) -> (f64, f64) {
        let xa = self.hover.x_m + y[0];
        let ya = self.hover.y_m + y[2];
        let r = xa.hypot(ya);
        (xa / r, ya / r)
    }

    /// The lift (N) at the state `y`.
    pub fn lift_n(&self, y: &[f64; 5]) -> f64 {
        if self.altitude.held {
            self.mass_kg * GRAVITY_M_S2
        } else {
            self.altitude.lift(self.mass_kg, y[2], y[3], y[4]).0
        }
    }
}

impl Plant<5> for PlanarPlant {
    /// Eq. (3): see the module documentation.
    #[inline(always)]
    fn rhs(&self, stage: Stage, y: &[f64; 5], u_delayed: f64) -> [f64; 5] {
        let (g, gy) = self.direction(y);
        let d = self.reduced.disturbance_at(stage);
        let ax = self.reduced.drag_accel(y[1]) + d + g * u_delayed;
        if self.altitude.held {
            return [y[1], ax, 0.0, 0.0, 0.0];
        }
        let (u1, di) = self.altitude.lift(self.mass_kg, y[2], y[3], y[4]);
        let ay = u1 / self.mass_kg - GRAVITY_M_S2 + self.reduced.drag_accel(y[3]) + gy * u_delayed;
        [y[1], ax, y[3], ay, di]
    }
}

/// A controller of the x channel (`Controller<2, NC>`, the paper's RTDC or RC) run on a plant with
/// more states: it measures `y[0]` and `y[1]` (the horizontal deviation and its rate) and nothing
/// else. The laws are the `control` crate's, unchanged.
#[derive(Debug, Clone, Copy)]
pub struct Channel<C>(pub C);

#[inline(always)]
fn first2<const NP: usize>(y: &[f64; NP]) -> [f64; 2] {
    const { assert!(NP >= 2, "the x channel needs two plant states") };
    [y[0], y[1]]
}

impl<const NP: usize, const NC: usize, C: Controller<2, NC>> Controller<NP, NC> for Channel<C> {
    fn initial_state(&self, y0: &[f64; NP]) -> [f64; NC] {
        self.0.initial_state(&first2(y0))
    }
    fn decay_rates(&self) -> [f64; NC] {
        self.0.decay_rates()
    }
    const DECAYING: [bool; NC] = C::DECAYING;
    #[inline(always)]
    fn rhs(&self, stage: Stage, y: &[f64; NP], xc: &[f64; NC], w: f64) -> [f64; NC] {
        self.0.rhs(stage, &first2(y), xc, w)
    }
    #[inline(always)]
    fn output(&self, t: f64, y: &[f64; NP], xc: &[f64; NC], w: f64) -> f64 {
        self.0.output(t, &first2(y), xc, w)
    }
    #[inline(always)]
    fn output_rate(&self, at: &StageValues<'_, NP, NC>) -> f64 {
        let y = first2(at.y);
        let dy = first2(at.dy);
        self.0.output_rate(&StageValues {
            t: at.t,
            y: &y,
            dy: &dy,
            xc: at.xc,
            dxc: at.dxc,
            w: at.w,
            dw: at.dw,
        })
    }
    fn project(&self, xc: &mut [f64; NC]) {
        self.0.project(xc)
    }
}

impl<const NP: usize, const NC: usize, C: SampledController<2, NC>> SampledController<NP, NC>
    for Channel<C>
{
    fn initial_state(&self, y0: &[f64; NP]) -> [f64; NC] {
        self.0.initial_state(&first2(y0))
    }
    fn sample(&self, t: f64, y: &[f64; NP], xc: &mut [f64; NC], w: f64, period: f64) -> f64 {
        self.0.sample(t, &first2(y), xc, w, period)
    }
}
