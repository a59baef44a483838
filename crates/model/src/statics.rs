//! Section 2: static wind resistance of the free and the tethered UAV (eqs. (1)-(2),
//! Figures 2-4).
//!
//! Angles: `alpha` is the thrust-vector (pitch) angle above the horizontal, `theta` the cable
//! angle above the horizontal, both in rad. `G = m g0` is the weight, `U1` the maximum lift; all
//! equilibria use full lift `U1 = U1_bar`, as the paper's maxima do.
//!
//! * Free UAV, eq. (1): `D = G cot(alpha)` for `alpha >= alpha_c = asin(G / U1)`, so
//!   `D_max = G cot(alpha_c) = sqrt(U1^2 - G^2)`.
//! * Tethered UAV, eq. (2): `D = U1 cos(alpha) + T cos(theta)` and
//!   `U1 sin(alpha) = G + T sin(theta)`, so `T = (U1 sin(alpha) - G) / sin(theta)` and
//!   `D(alpha, theta) = U1 cos(alpha) + (U1 sin(alpha) - G) cot(theta)`.
//! * Best pitch for a given cable angle: `D = (U1 / sin(theta)) cos(alpha - (pi/2 - theta)) -
//!   G cot(theta)`, so `alpha* = pi/2 - theta` and `D*(theta) = (U1 - G cos(theta)) / sin(theta)`,
//!   with tension `T*(theta) = (U1 cos(theta) - G) / sin(theta)`.
//! * `dD*/dtheta = (G - U1 cos(theta)) / sin(theta)^2`: `D*` falls on `(0, theta_c]` and rises
//!   after, with its minimum `D*(theta_c) = sqrt(U1^2 - G^2)` (the free maximum) at
//!   `theta_c = acos(G / U1) = pi/2 - alpha_c`, exactly where `T*` changes sign.
//!
//! ```
//! use tautline_model::statics::StaticModel;
//!
//! // Table 1: m = 1.4 kg (G = 1.4 * 9.81 N), maximum lift 40 N.
//! let model = StaticModel::new(1.4 * 9.81, 40.0).expect("lift exceeds weight");
//! assert!((model.free_max_drag_n() - 37.568).abs() < 1e-3);
//! assert!((model.critical_cable_angle_rad() - 1.2203).abs() < 1e-4);
//! // Best pitch at a 0.1 rad cable: about 263.8 N, needing about 261 N of tension.
//! let best = model.tethered_optimum(0.1);
//! assert!((best.drag_n - 263.79).abs() < 0.01);
//! assert!((best.tension_n - 261.1).abs() < 0.1);
//! ```

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};

use crate::constants::GRAVITY_M_S2;
use crate::drag::CableDragForm;
use crate::error::{Checker, ValidationError, shown};
use crate::table1::Table1;

/// Weight and maximum lift: all that Section 2 needs. Build it with [`StaticModel::new`] or
/// [`StaticModel::from_table1`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StaticModel {
    weight_n: f64,
    max_lift_n: f64,
}

/// An equilibrium: pitch, cable angle, wind drag held and the tension it needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Equilibrium {
    /// Pitch `alpha` (rad).
    pub alpha_rad: f64,
    /// Cable angle `theta` (rad).
    pub theta_rad: f64,
    /// Horizontal wind drag held `D` (N).
    pub drag_n: f64,
    /// Cable tension `T` (N); negative means the cable would have to push.
    pub tension_n: f64,
}

/// A tension band `[min_n, max_n]` (N). Infinite ends are allowed for "no limit".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TensionBand {
    /// Minimum tension (N).
    pub min_n: f64,
    /// Maximum tension (N).
    pub max_n: f64,
}

impl TensionBand {
    /// Whether `t` lies in the band.
    pub fn contains(&self, t: f64) -> bool {
        t >= self.min_n && t <= self.max_n
    }
}

impl StaticModel {
    /// A model with weight `G` and maximum lift `U1` (N); needs `0 < G < U1`, both finite.
    pub fn new(weight_n: f64, max_lift_n: f64) -> Result<Self, ValidationError> {
        let c = Checker::new("static model");
        c.positive("weight_n", weight_n)?;
        c.greater_than("max_lift_n", max_lift_n, weight_n, "weight_n")?;
        Ok(Self {
            weight_n,
            max_lift_n,
        })
    }

    /// `G = m_UAV g0` and `U1 = U1_bar` from Table 1 (validated there, so this cannot fail).
    pub fn from_table1(t: &Table1) -> Self {
        Self {
            weight_n: t.weight_n(),
            max_lift_n: t.uav_max_lift_n,
        }
    }

    /// Weight `G` (N).
    pub fn weight_n(&self) -> f64 {
        self.weight_n
    }

    /// Maximum lift `U1` (N).
    pub fn max_lift_n(&self) -> f64 {
        self.max_lift_n
    }

    /// Critical pitch of the free UAV `alpha_c = asin(G / U1)` (rad), eq. (1).
    pub fn free_critical_pitch_rad(&self) -> f64 {
        (self.weight_n / self.max_lift_n).asin()
    }

    /// Free UAV's drag held at pitch `alpha`: `G cot(alpha)` (N), eq. (1); `None` below
    /// `alpha_c` (the lift cannot carry the weight) or above `pi/2`.
    pub fn free_drag_n(&self, alpha_rad: f64) -> Option<f64> {
        let ac = self.free_critical_pitch_rad();
        (alpha_rad >= ac && alpha_rad <= FRAC_PI_2).then(|| self.weight_n / alpha_rad.tan())
    }

    /// Free UAV's maximum drag `sqrt(U1^2 - G^2)` (N), eq. (1) at `alpha_c`.
    pub fn free_max_drag_n(&self) -> f64 {
        (self.max_lift_n * self.max_lift_n - self.weight_n * self.weight_n).sqrt()
    }

    /// Tethered drag held at full lift, `U1 cos(alpha) + (U1 sin(alpha) - G) cot(theta)` (N),
    /// eq. (2). `theta` must be in `(0, pi/2]`.
    pub fn tethered_drag_n(&self, alpha_rad: f64, theta_rad: f64) -> f64 {
        self.max_lift_n * alpha_rad.cos()
            + (self.max_lift_n * alpha_rad.sin() - self.weight_n) / theta_rad.tan()
    }

    /// Tension that the equilibrium of eq. (2) needs, `(U1 sin(alpha) - G) / sin(theta)` (N).
    pub fn tethered_tension_n(&self, alpha_rad: f64, theta_rad: f64) -> f64 {
        (self.max_lift_n * alpha_rad.sin() - self.weight_n) / theta_rad.sin()
    }

    /// The equilibrium of eq. (2) at `(alpha, theta)`.
    pub fn equilibrium(&self, alpha_rad: f64, theta_rad: f64) -> Equilibrium {
        Equilibrium {
            alpha_rad,
            theta_rad,
            drag_n: self.tethered_drag_n(alpha_rad, theta_rad),
            tension_n: self.tethered_tension_n(alpha_rad, theta_rad),
        }
    }

    /// Best pitch for cable angle `theta`: `alpha* = pi/2 - theta` (rad).
    pub fn optimal_pitch_rad(&self, theta_rad: f64) -> f64 {
        FRAC_PI_2 - theta_rad
    }

    /// `D*(theta) = (U1 - G cos(theta)) / sin(theta)` (N): eq. (2) maximised over pitch
    /// (Figure 4).
    pub fn tethered_max_drag_n(&self, theta_rad: f64) -> f64 {
        (self.max_lift_n - self.weight_n * theta_rad.cos()) / theta_rad.sin()
    }

    /// Tension at the best pitch, `T*(theta) = (U1 cos(theta) - G) / sin(theta)` (N).
    pub fn optimal_tension_n(&self, theta_rad: f64) -> f64 {
        (self.max_lift_n * theta_rad.cos() - self.weight_n) / theta_rad.sin()
    }

    /// The pitch-optimal equilibrium at `theta` (no tension limit; the cable may push).
    pub fn tethered_optimum(&self, theta_rad: f64) -> Equilibrium {
        Equilibrium {
            alpha_rad: self.optimal_pitch_rad(theta_rad),
            theta_rad,
            drag_n: self.tethered_max_drag_n(theta_rad),
            tension_n: self.optimal_tension_n(theta_rad),
        }
    }

    /// Exact critical cable angle `theta_c = acos(G / U1) = pi/2 - alpha_c` (rad): `T* >= 0`
    /// exactly for `theta <= theta_c`, and `D*(theta_c)` equals the free maximum.
    pub fn critical_cable_angle_rad(&self) -> f64 {
        (self.weight_n / self.max_lift_n).acos()
    }

    /// The cable angle in `(0, theta_c]` where `D*(theta) = target_n`, i.e. the angle below which
    /// the tethered UAV holds more than `target_n`. `None` if `target_n` is below the minimum
    /// of `D*` (the free maximum) or not finite.
    ///
    /// Closed form: `D sin(theta) + G cos(theta) = U1`, i.e.
    /// `theta = asin(U1 / sqrt(D^2 + G^2)) - atan2(G, D)`.
    pub fn cable_angle_for_drag_rad(&self, target_n: f64) -> Option<f64> {
        if !target_n.is_finite() || target_n < self.free_max_drag_n() {
            return None;
        }
        let r = target_n.hypot(self.weight_n);
        let s = (self.max_lift_n / r).min(1.0);
        Some(s.asin() - self.weight_n.atan2(target_n))
    }

    /// The other root of `D*(theta) = target_n`, in `[theta_c, pi/2]`, where `D*` climbs back
    /// (with negative tension: the cable would push). `None` if there is none.
    pub fn cable_angle_for_drag_upper_rad(&self, target_n: f64) -> Option<f64> {
        if !target_n.is_finite() || target_n < self.free_max_drag_n() {
            return None;
        }
        let r = target_n.hypot(self.weight_n);
        let s = (self.max_lift_n / r).min(1.0);
        let theta = std::f64::consts::PI - s.asin() - self.weight_n.atan2(target_n);
        (theta <= FRAC_PI_2).then_some(theta)
    }

    /// Best equilibrium at cable angle `theta` with the tension kept in `band`, pitch in
    /// `[0, pi/2]`. `None` if no pitch gives a tension in the band.
    ///
    /// `D(alpha) = (U1 / sin(theta)) cos(alpha - alpha*) - G cot(theta)` is unimodal around
    /// `alpha* = pi/2 - theta` and `T(alpha)` is increasing on `[0, pi/2]`, so the band is a
    /// pitch interval and the optimum is `alpha*` clamped to it.
    pub fn tension_limited_optimum(
        &self,
        theta_rad: f64,
        band: TensionBand,
    ) -> Option<Equilibrium> {
        let (u1, g, s) = (self.max_lift_n, self.weight_n, theta_rad.sin());
        // T(alpha) in [min, max]  <=>  sin(alpha) in [(G + min s)/U1, (G + max s)/U1]
        let lo = (g + band.min_n * s) / u1;
        let hi = (g + band.max_n * s) / u1;
        if lo > 1.0 || hi < 0.0 || lo > hi {
            return None;
        }
        let a_lo = lo.clamp(0.0, 1.0).asin();
        let a_hi = hi.clamp(0.0, 1.0).asin();
        let alpha = self.optimal_pitch_rad(theta_rad).clamp(a_lo, a_hi);
        let mut eq = self.equilibrium(alpha, theta_rad);
        // Where the tension bound is active, report the bound itself (not its rounding).
        if alpha == a_hi && hi <= 1.0 && eq.tension_n > band.max_n {
            eq.tension_n = band.max_n;
        }
        if alpha == a_lo && lo >= 0.0 && eq.tension_n < band.min_n {
            eq.tension_n = band.min_n;
        }
        Some(eq)
    }

    /// Supremum over cable angles of the tension-limited maximum: as `theta -> 0` (a horizontal
    /// cable) the full `max_n` adds to the free maximum, `sqrt(U1^2 - G^2) + max_n` (N).
    pub fn tension_limited_supremum_n(&self, band: TensionBand) -> f64 {
        self.free_max_drag_n() + band.max_n
    }
}

/// A uniform angle grid `start, start + step, ...` up to and including `end` (within 1e-9 steps).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AngleRange {
    /// First angle (rad).
    pub start_rad: f64,
    /// Spacing (rad), > 0.
    pub step_rad: f64,
    /// Last angle (rad), inclusive.
    pub end_rad: f64,
}

impl AngleRange {
    fn check(
        &self,
        c: &Checker,
        field: &str,
        min_start: f64,
        open_start: bool,
    ) -> Result<Vec<f64>, ValidationError> {
        let start = c.finite(&format!("{field}.start_rad"), self.start_rad)?;
        if open_start {
            c.greater_than(
                &format!("{field}.start_rad"),
                start,
                min_start,
                "its lower limit",
            )?;
        } else {
            c.at_least(
                &format!("{field}.start_rad"),
                start,
                min_start,
                "its lower limit",
            )?;
        }
        let step = c.positive(&format!("{field}.step_rad"), self.step_rad)?;
        c.greater_than(
            &format!("{field}.end_rad"),
            self.end_rad,
            start,
            &format!("{field}.start_rad"),
        )?;
        if self.end_rad > FRAC_PI_2 + 1e-12 {
            return Err(c.fail(&format!("{field}.end_rad"), self.end_rad, "must be <= pi/2"));
        }
        let n = ((self.end_rad - start) / step + 1e-9).floor() + 1.0;
        if n > 1e6 {
            return Err(c.fail(
                &format!("{field}.step_rad"),
                shown(step),
                "gives more than 1e6 points",
            ));
        }
        Ok((0..n as usize).map(|i| start + i as f64 * step).collect())
    }
}

/// The most points the alpha x theta grid of [`StaticsSetup`] may have (the paper's grid has
/// 158 x 148 = 23,384): bounds the analysis and the size of `figure2.csv`, which lists every point.
pub const MAX_GRID_POINTS: usize = 1_000_000;

/// The most cable angles Figure 2 may draw as curves.
pub const MAX_FIGURE2_CURVES: usize = 32;

/// Settings of the Section 2 analysis (`fixtures/paper/statics.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticsSetup {
    /// What the settings are and where they come from.
    pub description: String,
    /// Pitch grid of Figures 2 and 3, within `[0, pi/2]`.
    pub alpha: AngleRange,
    /// Cable-angle grid of Figures 2 and 4, within `(0, pi/2]` (the paper's 263 N implies a
    /// start of 0.1 rad).
    pub theta: AngleRange,
    /// Working tension band (Section 4: at most 150 N; a cable cannot push, so at least 0).
    pub working_tension: TensionBand,
    /// Break-load band (Section 4: the cable breaks above 200 N).
    pub break_tension: TensionBand,
    /// Cable angles (rad) drawn as curves in Figure 2.
    pub figure2_cable_angles_rad: Vec<f64>,
    /// Which formula the cable drag of Remark 1 uses in the report.
    pub cable_drag_form: CableDragForm,
}

/// A validated [`StaticsSetup`] with its grids expanded.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidStaticsSetup {
    /// The settings as given.
    pub setup: StaticsSetup,
    /// Pitch grid points (rad).
    pub alphas_rad: Vec<f64>,
    /// Cable-angle grid points (rad).
    pub thetas_rad: Vec<f64>,
}

impl StaticsSetup {
    /// Validates grids (inside their domains, positive steps), bands (`0 <= min < max`) and the
    /// Figure 2 angles (in `(0, pi/2]`).
    pub fn check(self, context: &str) -> Result<ValidStaticsSetup, ValidationError> {
        let c = Checker::new(context);
        let alphas_rad = self.alpha.check(&c, "alpha", 0.0, false)?;
        let thetas_rad = self.theta.check(&c, "theta", 0.0, true)?;
        let points = alphas_rad.len() as f64 * thetas_rad.len() as f64;
        if points > MAX_GRID_POINTS as f64 {
            return Err(c.fail(
                "alpha.step_rad/theta.step_rad",
                format!("{} x {} points", alphas_rad.len(), thetas_rad.len()),
                format!("the alpha x theta grid must have at most {MAX_GRID_POINTS} points"),
            ));
        }
        if self.figure2_cable_angles_rad.len() > MAX_FIGURE2_CURVES {
            return Err(c.fail(
                "figure2_cable_angles_rad",
                format!("{} angles", self.figure2_cable_angles_rad.len()),
                format!("must list at most {MAX_FIGURE2_CURVES}"),
            ));
        }
        for (name, b) in [
            ("working_tension", self.working_tension),
            ("break_tension", self.break_tension),
        ] {
            c.non_negative(&format!("{name}.min_n"), b.min_n)?;
            c.greater_than(
                &format!("{name}.max_n"),
                b.max_n,
                b.min_n,
                &format!("{name}.min_n"),
            )?;
        }
        for (i, &t) in self.figure2_cable_angles_rad.iter().enumerate() {
            let f = format!("figure2_cable_angles_rad[{i}]");
            c.positive(&f, t)?;
            if t > FRAC_PI_2 {
                return Err(c.fail(&f, t, "must be <= pi/2"));
            }
        }
        Ok(ValidStaticsSetup {
            setup: self,
            alphas_rad,
            thetas_rad,
        })
    }
}

/// The numbers of Section 2. The first nine field names are a contract of
/// `tautline statics --json`; keep them exactly.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StaticsReport {
    /// Free UAV's maximum drag `sqrt(U1^2 - G^2)` (N); paper 37.6 N.
    pub untethered_max_drag_n: f64,
    /// Free UAV's critical pitch `asin(G / U1)` (rad).
    pub untethered_critical_pitch_rad: f64,
    /// Largest `D(alpha, theta)` on the grid, no tension limit (N); paper 263 N.
    pub tethered_max_drag_n: f64,
    /// Pitch of that grid maximum (rad).
    pub tethered_max_drag_pitch_rad: f64,
    /// Cable angle of that grid maximum (rad).
    pub tethered_max_drag_cable_angle_rad: f64,
    /// Tension that maximum needs (N).
    pub tethered_max_drag_tension_n: f64,
    /// Largest drag over the cable-angle grid with the pitch optimised and the tension kept in
    /// the working band `[0, 150]` N (N).
    pub tethered_max_drag_tension_limited_n: f64,
    /// Exact critical cable angle `acos(G / U1)` (rad), where `T*` reaches zero.
    pub critical_cable_angle_rad: f64,
    /// The paper's critical angle: where `D*` meets the rounded free maximum (rad); paper 1.18.
    /// Null when the model's free maximum is above the rounded value (`D*` never meets it).
    pub critical_cable_angle_paper_rad: Option<f64>,

    /// Gravity used (m/s^2).
    pub gravity_m_s2: f64,
    /// Weight `G` (N).
    pub weight_n: f64,
    /// Maximum lift `U1` (N).
    pub max_lift_n: f64,
    /// Number of pitch grid points.
    pub alpha_grid_points: usize,
    /// Number of cable-angle grid points.
    pub theta_grid_points: usize,
    /// First cable angle of the grid (rad).
    pub theta_grid_start_rad: f64,
    /// `D*` at the first grid cable angle, exact pitch (N): the grid maximum's limit.
    pub tethered_max_drag_exact_n: f64,
    /// Pitch of the tension-limited maximum (rad).
    pub tethered_max_drag_tension_limited_pitch_rad: f64,
    /// Cable angle of the tension-limited maximum (rad).
    pub tethered_max_drag_tension_limited_cable_angle_rad: f64,
    /// Tension of the tension-limited maximum (N).
    pub tethered_max_drag_tension_limited_tension_n: f64,
    /// Brute-force check: largest `D` over grid points whose tension is in `[0, 150]` N (N).
    pub tethered_max_drag_tension_limited_grid_n: f64,
    /// Same as the tension-limited maximum but with the break-load band `[0, 200]` N (N).
    pub tethered_max_drag_break_limited_n: f64,
    /// Supremum of the working-band maximum as `theta -> 0`: free maximum + 150 N (N).
    pub tension_limited_supremum_n: f64,
    /// Working band's upper limit used (N).
    pub working_tension_max_n: f64,
    /// Break band's upper limit used (N).
    pub break_tension_max_n: f64,
    /// The exact critical angle in degrees.
    pub critical_cable_angle_deg: f64,
    /// The paper-style critical angle in degrees; paper 67.6.
    pub critical_cable_angle_paper_deg: Option<f64>,
    /// The rounded free maximum used for the paper-style angle (N), from `reported.json`.
    pub paper_rounded_free_drag_n: f64,
    /// Second root of `D* = ` rounded free maximum, above `theta_c`, where the cable would push
    /// (rad).
    pub critical_cable_angle_paper_upper_rad: Option<f64>,
    /// Remark 1: weight of the 20 m cable (N); paper about 2.45 N.
    pub cable_weight_n: f64,
    /// Remark 1: cable drag at the base wind speed with the setup's formula (N); paper 2.12 N.
    pub cable_drag_n: f64,
    /// Remark 1: the textbook `(1/2) C rho v^2 d l` for comparison (N).
    pub cable_drag_dynamic_pressure_n: f64,
    /// Projected cable area `d l` used (m^2).
    pub cable_projected_area_m2: f64,
    /// Base wind speed (m/s).
    pub reference_wind_speed_m_s: f64,
}

/// Runs the Section 2 analysis on `table1` with grids and bands from `setup`;
/// `paper_rounded_free_drag_n` is the paper's printed free maximum (37.6 N), used for the
/// paper-style critical angle.
pub fn analyse(
    table1: &Table1,
    setup: &ValidStaticsSetup,
    paper_rounded_free_drag_n: f64,
) -> Result<StaticsReport, ValidationError> {
    let c = Checker::new("statics analysis");
    let model = StaticModel::from_table1(table1);
    let free = model.free_max_drag_n();
    let best = grid_maximum(&model, &setup.alphas_rad, &setup.thetas_rad, None)
        .ok_or_else(|| c.fail("alpha/theta grids", "empty", "must not be empty"))?;
    let working = setup.setup.working_tension;
    let limited = best_limited(&model, &setup.thetas_rad, working).ok_or_else(|| {
        c.fail(
            "working_tension",
            format!("{working:?}"),
            "admits no equilibrium",
        )
    })?;
    let brk = setup.setup.break_tension;
    let broken = best_limited(&model, &setup.thetas_rad, brk)
        .ok_or_else(|| c.fail("break_tension", format!("{brk:?}"), "admits no equilibrium"))?;
    let limited_grid = grid_maximum(&model, &setup.alphas_rad, &setup.thetas_rad, Some(working))
        .ok_or_else(|| {
            c.fail(
                "working_tension",
                format!("{working:?}"),
                "admits no grid point",
            )
        })?;

    let theta_c = model.critical_cable_angle_rad();
    // D* falls from +inf to the free maximum: it meets the rounded value only when that is at
    // least the model's free maximum (a stronger or lighter UAV than the paper's has none).
    let theta_paper = if paper_rounded_free_drag_n >= free {
        model.cable_angle_for_drag_rad(paper_rounded_free_drag_n)
    } else {
        None
    };
    let theta0 = setup.thetas_rad[0];
    let form = setup.setup.cable_drag_form;
    Ok(StaticsReport {
        untethered_max_drag_n: free,
        untethered_critical_pitch_rad: model.free_critical_pitch_rad(),
        tethered_max_drag_n: best.drag_n,
        tethered_max_drag_pitch_rad: best.alpha_rad,
        tethered_max_drag_cable_angle_rad: best.theta_rad,
        tethered_max_drag_tension_n: best.tension_n,
        tethered_max_drag_tension_limited_n: limited.drag_n,
        critical_cable_angle_rad: theta_c,
        critical_cable_angle_paper_rad: theta_paper,
        gravity_m_s2: GRAVITY_M_S2,
        weight_n: model.weight_n(),
        max_lift_n: model.max_lift_n(),
        alpha_grid_points: setup.alphas_rad.len(),
        theta_grid_points: setup.thetas_rad.len(),
        theta_grid_start_rad: theta0,
        tethered_max_drag_exact_n: model.tethered_max_drag_n(theta0),
        tethered_max_drag_tension_limited_pitch_rad: limited.alpha_rad,
        tethered_max_drag_tension_limited_cable_angle_rad: limited.theta_rad,
        tethered_max_drag_tension_limited_tension_n: limited.tension_n,
        tethered_max_drag_tension_limited_grid_n: limited_grid.drag_n,
        tethered_max_drag_break_limited_n: broken.drag_n,
        tension_limited_supremum_n: model.tension_limited_supremum_n(working),
        working_tension_max_n: working.max_n,
        break_tension_max_n: brk.max_n,
        critical_cable_angle_deg: theta_c.to_degrees(),
        critical_cable_angle_paper_deg: theta_paper.map(f64::to_degrees),
        paper_rounded_free_drag_n,
        critical_cable_angle_paper_upper_rad: model
            .cable_angle_for_drag_upper_rad(paper_rounded_free_drag_n),
        cable_weight_n: table1.cable_weight_n(),
        cable_drag_n: table1.cable_drag_n(table1.reference_wind_speed_m_s, form),
        cable_drag_dynamic_pressure_n: table1.cable_drag_n(
            table1.reference_wind_speed_m_s,
            CableDragForm::DynamicPressure,
        ),
        cable_projected_area_m2: table1.cable_projected_area_m2(),
        reference_wind_speed_m_s: table1.reference_wind_speed_m_s,
    })
}

/// Largest `D(alpha, theta)` over the grid points, optionally only those whose tension lies in
/// `band`. Ties keep the first point in (theta-major, alpha-minor) order. `None` if no point
/// qualifies.
pub fn grid_maximum(
    model: &StaticModel,
    alphas_rad: &[f64],
    thetas_rad: &[f64],
    band: Option<TensionBand>,
) -> Option<Equilibrium> {
    let mut best: Option<Equilibrium> = None;
    for &theta in thetas_rad {
        for &alpha in alphas_rad {
            let eq = model.equilibrium(alpha, theta);
            if band.is_some_and(|b| !b.contains(eq.tension_n)) {
                continue;
            }
            if best.is_none_or(|b| eq.drag_n > b.drag_n) {
                best = Some(eq);
            }
        }
    }
    best
}

/// Largest tension-limited optimum over the cable angles (pitch optimised exactly).
pub fn best_limited(
    model: &StaticModel,
    thetas_rad: &[f64],
    band: TensionBand,
) -> Option<Equilibrium> {
    thetas_rad
        .iter()
        .filter_map(|&t| model.tension_limited_optimum(t, band))
        .fold(None, |best: Option<Equilibrium>, eq| match best {
            Some(b) if b.drag_n >= eq.drag_n => Some(b),
            _ => Some(eq),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> StaticModel {
        StaticModel::new(1.4 * GRAVITY_M_S2, 40.0).unwrap()
    }

    #[test]
    fn free_maximum_is_cot_at_critical_pitch() {
        let m = model();
        let ac = m.free_critical_pitch_rad();
        let d = m.free_drag_n(ac).unwrap();
        assert!((d - m.free_max_drag_n()).abs() < 1e-10);
        assert!(m.free_drag_n(ac - 1e-6).is_none());
        // D = G cot(alpha) decreases with pitch.
        assert!(m.free_drag_n(ac + 0.1).unwrap() < d);
    }

    #[test]
    fn equilibrium_satisfies_both_force_balances() {
        let m = model();
        for (a, t) in [(0.3, 0.2), (1.2, 0.9), (0.8, 1.4)] {
            let e = m.equilibrium(a, t);
            // horizontal: D = U1 cos a + T cos t; vertical: U1 sin a = G + T sin t
            assert!((e.drag_n - (40.0 * a.cos() + e.tension_n * t.cos())).abs() < 1e-9);
            assert!((40.0 * a.sin() - (m.weight_n() + e.tension_n * t.sin())).abs() < 1e-9);
        }
    }

    #[test]
    fn optimal_pitch_beats_neighbours() {
        let m = model();
        for theta in [0.1, 0.5, 1.0, 1.4] {
            let a = m.optimal_pitch_rad(theta);
            let d = m.tethered_drag_n(a, theta);
            assert!((d - m.tethered_max_drag_n(theta)).abs() < 1e-9);
            assert!(m.tethered_drag_n(a + 1e-3, theta) < d);
            assert!(m.tethered_drag_n(a - 1e-3, theta) < d);
            assert!((m.tethered_tension_n(a, theta) - m.optimal_tension_n(theta)).abs() < 1e-9);
        }
    }

    #[test]
    fn paper_angle_root_solves_the_equation() {
        let m = model();
        let target = 37.6;
        let lo = m.cable_angle_for_drag_rad(target).unwrap();
        let hi = m.cable_angle_for_drag_upper_rad(target).unwrap();
        assert!((m.tethered_max_drag_n(lo) - target).abs() < 1e-9);
        assert!((m.tethered_max_drag_n(hi) - target).abs() < 1e-9);
        assert!(lo < m.critical_cable_angle_rad() && hi > m.critical_cable_angle_rad());
        assert!(m.cable_angle_for_drag_rad(37.0).is_none());
        assert!(m.cable_angle_for_drag_rad(f64::NAN).is_none());
    }

    #[test]
    fn tension_limited_optimum_respects_band_and_matches_free_when_slack() {
        let m = model();
        let band = TensionBand {
            min_n: 0.0,
            max_n: 150.0,
        };
        // Small angle: unconstrained needs > 150 N, so the bound is active.
        let e = m.tension_limited_optimum(0.1, band).unwrap();
        assert!(m.optimal_tension_n(0.1) > 150.0);
        assert!((e.tension_n - 150.0).abs() < 1e-9);
        assert!((m.tethered_tension_n(e.alpha_rad, 0.1) - 150.0).abs() < 1e-6);
        // Beyond theta_c the cable goes slack and the free maximum is recovered.
        let e = m.tension_limited_optimum(1.4, band).unwrap();
        assert!(e.tension_n.abs() < 1e-9);
        assert!((e.drag_n - m.free_max_drag_n()).abs() < 1e-9);
        // An impossible band.
        assert!(
            m.tension_limited_optimum(
                1.0,
                TensionBand {
                    min_n: 1e4,
                    max_n: 2e4
                }
            )
            .is_none()
        );
    }
}
