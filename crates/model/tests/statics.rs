//! Section 2 headline numbers against `fixtures/paper/reported.json`, and invariants of eq. (2).

use proptest::prelude::*;
use tautline_model::fixtures;
use tautline_model::statics::{self, StaticModel, TensionBand};

/// The paper prints 3 significant figures: every headline number must agree within 0.5 %.
const PAPER_REL_TOL: f64 = 0.005;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn report() -> statics::StaticsReport {
    let t1 = fixtures::load_default_table1().unwrap();
    let setup = fixtures::load_statics_setup(&fixtures::default_statics_setup_path()).unwrap();
    let paper = fixtures::load_paper_values().unwrap();
    statics::analyse(&t1, &setup, paper.untethered_max_drag.value).unwrap()
}

fn model() -> StaticModel {
    StaticModel::from_table1(&fixtures::load_default_table1().unwrap())
}

#[test]
fn headline_numbers_match_the_paper() {
    let r = report();
    let p = fixtures::load_paper_values().unwrap();
    for (name, got, paper) in [
        (
            "untethered_max_drag_n",
            Some(r.untethered_max_drag_n),
            p.untethered_max_drag.value,
        ),
        (
            "tethered_max_drag_n",
            Some(r.tethered_max_drag_n),
            p.tethered_max_drag.value,
        ),
        (
            "critical_cable_angle_paper_rad",
            r.critical_cable_angle_paper_rad,
            p.critical_cable_angle.value,
        ),
        (
            "critical_cable_angle_paper_deg",
            r.critical_cable_angle_paper_deg,
            p.critical_cable_angle_deg.value,
        ),
    ] {
        let got = got.unwrap_or_else(|| panic!("{name} missing"));
        assert!(
            rel(got, paper) < PAPER_REL_TOL,
            "{name} = {got}, the paper's {paper}"
        );
    }
    // The exact critical angle is NOT the paper's 1.18 rad: it is 3 % larger.
    assert!(rel(r.critical_cable_angle_rad, p.critical_cable_angle.value) > 0.02);
}

#[test]
fn grid_maximum_sits_at_the_grid_edge_with_the_optimal_pitch() {
    let r = report();
    let m = model();
    // theta at the first grid angle, alpha the grid point nearest pi/2 - theta.
    assert_eq!(r.tethered_max_drag_cable_angle_rad, r.theta_grid_start_rad);
    let alpha_star = m.optimal_pitch_rad(r.theta_grid_start_rad);
    assert!((r.tethered_max_drag_pitch_rad - alpha_star).abs() <= 0.005 + 1e-12);
    // The grid maximum approaches the exact D* at that angle from below (flat optimum).
    assert!(r.tethered_max_drag_n <= r.tethered_max_drag_exact_n + 1e-9);
    assert!(r.tethered_max_drag_exact_n - r.tethered_max_drag_n < 1e-3);
    // It needs far more than the 150 N working limit and the 200 N break load.
    let p = fixtures::load_paper_values().unwrap();
    assert!(r.tethered_max_drag_tension_n > p.cable_break_load.value);
    assert!(
        (r.tethered_max_drag_tension_n - m.optimal_tension_n(r.theta_grid_start_rad)).abs() < 0.5
    );
}

#[test]
fn exact_critical_angle_is_where_optimal_tension_vanishes() {
    let r = report();
    let m = model();
    let tc = r.critical_cable_angle_rad;
    assert!(m.optimal_tension_n(tc).abs() < 1e-9);
    assert!((tc - (std::f64::consts::FRAC_PI_2 - r.untethered_critical_pitch_rad)).abs() < 1e-12);
    // ... and where D* touches the free maximum.
    assert!((m.tethered_max_drag_n(tc) - r.untethered_max_drag_n).abs() < 1e-9);
    // Bisection on T*(theta) = 0, independent of the closed form.
    let (mut lo, mut hi) = (0.1_f64, 1.5_f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if m.optimal_tension_n(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    assert!((lo - tc).abs() < 1e-12);
}

#[test]
fn tension_limited_maximum_agrees_with_brute_force() {
    let r = report();
    let m = model();
    // Analytic pitch optimum with 0 <= T <= 150 N versus brute-force grid points: within the
    // grid's pitch resolution (0.01 rad * |dD/dalpha| <= 0.01 * U1 / sin(theta)), i.e. < 0.5 %.
    assert!(
        r.tethered_max_drag_tension_limited_grid_n <= r.tethered_max_drag_tension_limited_n + 1e-9
    );
    assert!(
        rel(
            r.tethered_max_drag_tension_limited_grid_n,
            r.tethered_max_drag_tension_limited_n
        ) < PAPER_REL_TOL
    );
    // The bound is active: T = 150 N, and D = U1 cos(alpha) + 150 cos(theta).
    assert!((r.tethered_max_drag_tension_limited_tension_n - r.working_tension_max_n).abs() < 1e-9);
    let (a, t) = (
        r.tethered_max_drag_tension_limited_pitch_rad,
        r.tethered_max_drag_tension_limited_cable_angle_rad,
    );
    let expect = m.max_lift_n() * a.cos() + r.working_tension_max_n * t.cos();
    assert!((r.tethered_max_drag_tension_limited_n - expect).abs() < 1e-9);
    // Ordering: free < working-limited < break-limited < unlimited, and below the supremum.
    assert!(r.untethered_max_drag_n < r.tethered_max_drag_tension_limited_n);
    assert!(r.tethered_max_drag_tension_limited_n < r.tethered_max_drag_break_limited_n);
    assert!(r.tethered_max_drag_break_limited_n < r.tethered_max_drag_n);
    assert!(r.tethered_max_drag_tension_limited_n < r.tension_limited_supremum_n);
}

fn theta_c() -> f64 {
    model().critical_cable_angle_rad()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// D* is strictly decreasing in theta on (0, theta_c].
    #[test]
    fn optimal_drag_decreases_up_to_critical_angle(a in 1e-3f64..1.0, b in 1e-3f64..1.0) {
        let m = model();
        let tc = theta_c();
        let (t1, t2) = (a.min(b) * tc, a.max(b) * tc);
        prop_assume!(t2 - t1 > 1e-6);
        prop_assert!(m.tethered_max_drag_n(t1) > m.tethered_max_drag_n(t2));
    }

    /// The tension at the optimal pitch is non-negative exactly when theta <= theta_c.
    #[test]
    fn optimal_tension_sign_flips_at_critical_angle(theta in 1e-3f64..std::f64::consts::FRAC_PI_2) {
        let m = model();
        let tc = theta_c();
        prop_assume!((theta - tc).abs() > 1e-9);
        prop_assert_eq!(m.optimal_tension_n(theta) >= 0.0, theta <= tc);
    }

    /// The tethered maximum (pitch optimised) is never below the free maximum, for any weight
    /// and lift, and neither is the tension-limited one (a slack cable is a free UAV).
    #[test]
    fn tethered_never_below_free(
        theta in 1e-3f64..std::f64::consts::FRAC_PI_2,
        weight in 1.0f64..50.0,
        margin in 0.5f64..50.0,
        tmax in 1.0f64..300.0,
    ) {
        let m = StaticModel::new(weight, weight + margin).unwrap();
        let free = m.free_max_drag_n();
        prop_assert!(m.tethered_max_drag_n(theta) >= free * (1.0 - 1e-12));
        let lim = m.tension_limited_optimum(theta, TensionBand { min_n: 0.0, max_n: tmax }).unwrap();
        prop_assert!(lim.drag_n >= free * (1.0 - 1e-12));
        prop_assert!(lim.tension_n >= 0.0 && lim.tension_n <= tmax + 1e-9);
        prop_assert!(lim.drag_n <= m.tethered_max_drag_n(theta) + 1e-9);
    }

    /// No pitch beats the optimal one (eq. (2) at full lift).
    #[test]
    fn no_pitch_beats_the_optimum(theta in 1e-2f64..1.57, alpha in 0.0f64..std::f64::consts::FRAC_PI_2) {
        let m = model();
        prop_assert!(m.tethered_drag_n(alpha, theta) <= m.tethered_max_drag_n(theta) + 1e-9);
    }
}
