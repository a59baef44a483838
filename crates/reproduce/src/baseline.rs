//! A baseline controller tuned by a published rule: the SIMC PID (Skogestad, "Simple analytic
//! rules for model reduction and PID controller tuning", J. Process Control 13 (2003) 291-309,
//! Table 1, the double-integrating process) for eq. (4) linearised at hover (`docs/math.md`
//! ch. 10, "Baselines").
//!
//! At rest `f'(0) = 0`, so from the cable input `u` to the error `e = x_d - x` eq. (4) is
//! `-g0 e^(-theta s) / s^2`: a double integrator with gain `k'' = g0` (the coupling's nominal
//! offset) and delay `theta`. The controller knows only the bound `tau_max` (Assumption 4), so
//! the rule takes `theta = tau_max`, and SIMC's recommended closed-loop time constant
//! `tau_c = theta` ("tight control"). SIMC's cascade PID
//!
//! ```text
//! K_c = 1 / (k'' 4 (tau_c + theta)^2),  tau_I = 4 (tau_c + theta),  tau_D = 4 (tau_c + theta),
//! C(s) = K_c (1 + 1 / (tau_I s)) (1 + tau_D s)
//! ```
//!
//! is, multiplied out, the parallel PID `Kp = K_c (1 + tau_D / tau_I)`, `Ki = K_c / tau_I`,
//! `Kd = K_c tau_D`, which RC runs exactly with `K1 = 1` and `K2 = 0` (its algebraic law
//! `u = K1 (Kd e' + Kp e + Ki int e)`, the cable limit and anti-windup as for every controller).

use serde::Serialize;
use tautline_control::{ControllerKind, ControllerSpec};
use tautline_model::scenario::Scenario;

use tautline_tune::TuneError;

/// The SIMC PID of a scenario, with every number of the rule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimcPid {
    /// The process gain `k'' = g0` (the coupling's nominal offset).
    pub process_gain: f64,
    /// The delay the rule assumes, `theta = tau_max` (s).
    pub theta_s: f64,
    /// The closed-loop time constant `tau_c = theta` (s).
    pub tau_c_s: f64,
    /// The cascade gain `K_c`.
    pub kc: f64,
    /// The cascade integral time `tau_I` (s).
    pub tau_i_s: f64,
    /// The cascade derivative time `tau_D` (s).
    pub tau_d_s: f64,
    /// RC's gains `[Kp, Ki, Kd, K1, K2]` that run it.
    pub rc_params: [f64; 5],
}

impl SimcPid {
    /// The rule applied to `scenario`'s nominal model.
    pub fn of(scenario: &Scenario) -> Self {
        Self::from_model(
            scenario.coupling.offset,
            scenario.controller_knowledge.tau_max_s,
        )
    }

    /// The rule for a double integrator of gain `process_gain` and delay `theta_s`, with
    /// `tau_c = theta`.
    pub fn from_model(process_gain: f64, theta_s: f64) -> Self {
        let tau_c = theta_s;
        let t = 4.0 * (tau_c + theta_s);
        let kc = 1.0 / (process_gain * 4.0 * (tau_c + theta_s).powi(2));
        let (tau_i, tau_d) = (t, t);
        Self {
            process_gain,
            theta_s,
            tau_c_s: tau_c,
            kc,
            tau_i_s: tau_i,
            tau_d_s: tau_d,
            rc_params: [kc * (1.0 + tau_d / tau_i), kc / tau_i, kc * tau_d, 1.0, 0.0],
        }
    }

    /// The RC controller that runs it.
    ///
    /// # Errors
    /// Gains RC refuses (a non-finite rule from a degenerate scenario).
    pub fn spec(&self) -> Result<ControllerSpec, TuneError> {
        Ok(ControllerKind::Rc.spec(&self.rc_params)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form at theta = tau_c = 0.2 s, k'' = 1: K_c = 1 / (4 x 0.16) = 1.5625,
    /// tau_I = tau_D = 1.6 s, so Kp = 3.125, Ki = 0.9765625, Kd = 2.5.
    #[test]
    fn simc_for_the_unknown_delay_bound() {
        let sc = tautline_model::fixtures::load_scenario("unknown-delay").unwrap();
        let p = SimcPid::of(&sc);
        assert_eq!((p.theta_s, p.process_gain), (0.2, 1.0));
        let want = [3.125, 0.9765625, 2.5, 1.0, 0.0];
        for (a, b) in p.rc_params.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{:?}", p.rc_params);
        }
        assert!((p.kc - 1.5625).abs() < 1e-12 && (p.tau_i_s - 1.6).abs() < 1e-12);
        assert!(p.spec().is_ok());
    }

    /// The series form multiplied out equals the parallel gains at any frequency.
    #[test]
    fn parallel_gains_are_the_series_form() {
        let p = SimcPid::from_model(0.8, 0.37);
        let [kp, ki, kd, _, _] = p.rc_params;
        for w in [0.1_f64, 1.0, 7.0] {
            // C(jw) = Kc (1 + 1/(tau_I jw)) (1 + tau_D jw), compared in real and imaginary parts.
            let (a_re, a_im) = (1.0, -1.0 / (p.tau_i_s * w));
            let (b_re, b_im) = (1.0, p.tau_d_s * w);
            let series = (
                p.kc * (a_re * b_re - a_im * b_im),
                p.kc * (a_re * b_im + a_im * b_re),
            );
            let parallel = (kp, kd * w - ki / w);
            assert!((series.0 - parallel.0).abs() < 1e-12);
            assert!((series.1 - parallel.1).abs() < 1e-12);
        }
    }
}
