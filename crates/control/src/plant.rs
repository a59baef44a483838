//! The design model of eq. (4), x channel: `x'' = f(x') + g(t) u(t - tau) + d(t)`, and the cable's
//! tension limit acting on the input.

use tautline_dynamics::lane::Scalar;
use tautline_dynamics::{Plant, Stage, StageNode};
use tautline_model::drag::DragForm;
use tautline_model::scenario::Scenario;
use tautline_model::signal::Signal;

use crate::law::{self, LawConsts};

/// Eq. (4) with the scenario's drag, coupling `g(t)` and disturbance `d(t)`. State `y = [x_m, v_m_s]`.
///
/// The signals are tabulated once on the RK4 stage grid of the scenario (index `2 n + k`); stages off
/// that grid (steps split at a delay breakpoint) evaluate the signals directly from `t`. The delay
/// `tau` belongs to the plant: the driver reads `u(t - tau)` and passes it in as `u_delayed`.
#[derive(Debug, Clone)]
pub struct TuavPlant {
    c_per_m: f64,
    drag: DragForm,
    coupling: Signal,
    disturbance: Signal,
    /// `[g, d]` at stage-grid point `2 n + k`: both signals of a stage in one lookup.
    gd_table: Vec<[f64; 2]>,
}

impl TuavPlant {
    /// Builds the plant of `scenario` (allocates the `[g, d]` table).
    pub fn new(scenario: &Scenario) -> Self {
        let coupling = scenario.coupling.clone();
        let disturbance = scenario.disturbance_signal();
        // Each column the bits of `scenario.tabulate` of its signal.
        let gd_table = scenario.tabulate_pair(&coupling, &disturbance);
        Self {
            c_per_m: scenario.plant.c_per_m(),
            drag: scenario.plant.drag_form,
            gd_table,
            coupling,
            disturbance,
        }
    }

    /// `(g(t), d(t))` at a stage: one table lookup when on the grid, the signals otherwise.
    #[inline(always)]
    fn signals_at(&self, stage: Stage) -> (f64, f64) {
        if let Some((n, k)) = stage.grid
            && let Some(&[g, d]) = self.gd_table.get(2 * n + node_index(k))
        {
            return (g, d);
        }
        (
            self.coupling.value(stage.t),
            self.disturbance.value(stage.t),
        )
    }

    /// `g(t)` at a stage (from the table when on the grid).
    #[inline(always)]
    pub fn coupling_at(&self, stage: Stage) -> f64 {
        match stage.grid {
            Some((n, k)) => match self.gd_table.get(2 * n + node_index(k)) {
                Some(&[g, _]) => g,
                None => self.coupling.value(stage.t),
            },
            None => self.coupling.value(stage.t),
        }
    }

    /// `d(t)` (m/s^2) at a stage (from the table when on the grid).
    #[inline(always)]
    pub fn disturbance_at(&self, stage: Stage) -> f64 {
        match stage.grid {
            Some((n, k)) => match self.gd_table.get(2 * n + node_index(k)) {
                Some(&[_, d]) => d,
                None => self.disturbance.value(stage.t),
            },
            None => self.disturbance.value(stage.t),
        }
    }

    /// `[g, d]` at every stage-grid point `2 n + k` (k = 0, 1, 2 for the start, middle and end of
    /// step n), as the lane-batched evaluator reads them (and the C reference loop of
    /// `benches/c_reference/rtdc_loop.c`, through the `rtdc_reference` example).
    pub fn stage_table(&self) -> &[[f64; 2]] {
        &self.gd_table
    }

    /// The drag constant `c` (1/m) and the drag form.
    pub fn drag_parts(&self) -> (f64, DragForm) {
        (self.c_per_m, self.drag)
    }

    /// The drag acceleration `f(v)` (m/s^2).
    #[inline(always)]
    pub fn drag_accel(&self, v_m_s: f64) -> f64 {
        self.drag.accel(self.c_per_m, v_m_s)
    }

    /// The coupling signal `g(t)`.
    pub fn coupling(&self) -> &Signal {
        &self.coupling
    }

    /// The disturbance signal `d(t)`.
    pub fn disturbance(&self) -> &Signal {
        &self.disturbance
    }
}

#[inline(always)]
fn node_index(k: StageNode) -> usize {
    match k {
        StageNode::Start => 0,
        StageNode::Mid => 1,
        StageNode::End => 2,
    }
}

impl Plant<2> for TuavPlant {
    /// Eq. (4): `[x', x''] = [v, f(v) + g(t) u(t - tau) + d(t)]`.
    #[inline(always)]
    fn rhs(&self, stage: Stage, y: &[f64; 2], u_delayed: f64) -> [f64; 2] {
        let (g, d) = self.signals_at(stage);
        let a = match self.drag {
            DragForm::Signed => law::accel(Scalar, -self.c_per_m, y[1], g, u_delayed, d),
            DragForm::Literal => self.drag_accel(y[1]) + g * u_delayed + d,
        };
        [y[1], a]
    }
}

/// The cable's limit on the input `u` (m/s^2): `u` in `[lo, hi] = [-T_max/m, -T_min/m]`
/// (`T = -m u`), or no limit (the paper's unconstrained analysis).
///
/// It acts on the controller's filter state (anti-windup): the continuous model freezes `u'` at a
/// bound when it points outward and clamps the state after each step; the sampled model clamps
/// the state after each update. The commanded input is therefore always inside the bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputLimit {
    lo: f64,
    hi: f64,
}

impl InputLimit {
    /// No limit.
    pub const NONE: InputLimit = InputLimit {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// From the scenario's cable (`None` for an unlimited cable).
    pub fn from_bounds(bounds: Option<(f64, f64)>) -> Self {
        match bounds {
            Some((lo, hi)) => Self { lo, hi },
            None => Self::NONE,
        }
    }

    /// Lower bound of `u` (m/s^2), `-T_max/m`.
    pub fn lo(&self) -> f64 {
        self.lo
    }

    /// Upper bound of `u` (m/s^2), `-T_min/m` (0 for a slack cable).
    pub fn hi(&self) -> f64 {
        self.hi
    }

    /// `u` clamped into the bounds.
    #[inline(always)]
    pub fn clamp(&self, u: f64) -> f64 {
        law::clamp(Scalar, &self.consts(), u)
    }

    /// The rate `du` with its outward part removed at a bound (conditional integration):
    /// `0` where `(u >= hi && du > 0) || (u <= lo && du < 0)`, else `du`.
    #[inline(always)]
    pub fn freeze(&self, u: f64, du: f64) -> f64 {
        law::freeze(Scalar, &self.consts(), u, du)
    }

    /// The bounds as [`crate::law`] reads them (the set-point is not used by clamp or freeze).
    #[inline(always)]
    fn consts(&self) -> LawConsts<Scalar> {
        law::scalar_consts(self.lo, self.hi, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The branchy definition of the freeze and `f64::clamp`, bit for bit (NaN and signed zeros
    /// included): the shared law is the scalar code it replaced.
    #[test]
    fn limit_is_the_branchy_freeze_and_clamp_bit_for_bit() {
        let vals = [
            -3.0,
            -2.0,
            -1.0,
            -0.0,
            0.0,
            0.5,
            2.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for (lo, hi) in [
            (-2.0, 0.0),
            (-2.0, -0.0),
            (-1.0, 1.0),
            (f64::NEG_INFINITY, f64::INFINITY),
        ] {
            let l = InputLimit::from_bounds(Some((lo, hi)));
            for u in vals {
                let want = if u.is_nan() { u } else { u.clamp(lo, hi) };
                assert_eq!(
                    l.clamp(u).to_bits(),
                    want.to_bits(),
                    "clamp({u}) in [{lo}, {hi}]"
                );
                for du in vals {
                    let want = if (u >= hi && du > 0.0) || (u <= lo && du < 0.0) {
                        0.0
                    } else {
                        du
                    };
                    assert_eq!(
                        l.freeze(u, du).to_bits(),
                        want.to_bits(),
                        "freeze({u}, {du}) in [{lo}, {hi}]"
                    );
                }
            }
        }
    }

    #[test]
    fn limit_freezes_outward_rates_only() {
        let l = InputLimit::from_bounds(Some((-2.0, 0.0)));
        assert_eq!(l.freeze(0.0, 1.0), 0.0);
        assert_eq!(l.freeze(0.0, -1.0), -1.0);
        assert_eq!(l.freeze(-2.0, -1.0), 0.0);
        assert_eq!(l.freeze(-2.0, 1.0), 1.0);
        assert_eq!(l.freeze(-1.0, 5.0), 5.0);
        assert_eq!(l.clamp(3.0), 0.0);
        assert_eq!(l.clamp(-3.0), -2.0);
        assert_eq!(InputLimit::NONE.clamp(1e300), 1e300);
        assert_eq!(InputLimit::NONE.freeze(1e300, 1.0), 1.0);
    }
}
