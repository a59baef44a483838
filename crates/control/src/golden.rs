//! The golden trajectories of `fixtures/golden/` (`table2_rtdc.csv`, `table2_rc.csv`): RTDC and
//! RC on `table2` with fixed hand-found gains, every [`GOLDEN_STRIDE`]th node, and the fitness.
//!
//! The files are written by `cargo xtask reproduce --bless` (the project's one bless mechanism)
//! and compared by `tests/golden.rs` (tolerance 1e-9 m and 1e-9 relative on x, v, u and the
//! fitness; the runs are deterministic, so only a change of the numerics, or of libm's `sin`, can
//! move them).

use std::fmt::Write as _;

use tautline_model::scenario::Scenario;

use crate::error::ControlError;
use crate::eval::{EvalOptions, Evaluator, Trajectory};
use crate::params::{ControllerKind, ControllerSpec};

/// Every how many nodes a golden trajectory keeps a row.
pub const GOLDEN_STRIDE: usize = 100;

/// RTDC gains `(alpha, beta, gamma, K)` for which the loop completes `table2` (bounded for
/// 10 s), found by hand.
pub const GOLDEN_RTDC: [f64; 4] = [5.0, 1.0, 1.0, 200.0];

/// RC gains `(Kp, Ki, Kd, K1, K2)` for which the loop completes `table2`, found by hand.
pub const GOLDEN_RC: [f64; 5] = [1.0, 0.3, 1.0, 2.0, 0.01];

/// The golden runs: file stem and controller.
pub fn golden_specs() -> Result<[(&'static str, ControllerSpec); 2], ControlError> {
    Ok([
        ("table2_rtdc", ControllerKind::Rtdc.spec(&GOLDEN_RTDC)?),
        ("table2_rc", ControllerKind::Rc.spec(&GOLDEN_RC)?),
    ])
}

/// The trajectory of `spec` on `scenario` (the `table2` fixture for the goldens).
pub fn golden_trajectory(
    scenario: &Scenario,
    spec: &ControllerSpec,
) -> Result<Trajectory, ControlError> {
    let ev = Evaluator::new(scenario, EvalOptions::default())?;
    let mut ws = ev.workspace();
    Ok(ev.trajectory(&mut ws, spec))
}

/// A trajectory as its golden file: a comment line with the label and the fitness, a header,
/// and every [`GOLDEN_STRIDE`]th node (shortest round-trip float text).
pub fn golden_csv(spec: &ControllerSpec, tr: &Trajectory) -> String {
    let mut text = format!(
        "# {} on table2, every {GOLDEN_STRIDE}th node; fitness {}\n",
        spec.label(),
        tr.metrics.fitness
    );
    text.push_str("t_s,x_m,v_m_s,u_cmd_m_s2\n");
    for p in tr.points.iter().step_by(GOLDEN_STRIDE) {
        let _ = writeln!(text, "{},{},{},{}", p.t_s, p.x_m, p.v_m_s, p.u_cmd_m_s2);
    }
    text
}
