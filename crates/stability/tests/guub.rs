//! Properties of the GUUB conditions (14)-(17), the penalty, and the feasibility verdict.

mod common;

use common::worked::paper_settings;
use proptest::prelude::*;
use tautline_stability::RtdcGains;
use tautline_stability::guub::{
    self, GainBox, GuubSettings, analytic_certificate, evaluate, feasibility,
};

fn settings_strategy(g_max: f64) -> impl Strategy<Value = GuubSettings> {
    (
        0.0..10.0f64,
        0.0..10.0f64,
        0.01..50.0f64,
        0.001..2.0f64,
        0.05..1.0f64,
        0.01..50.0f64,
        0.05..g_max,
        0.0..2.0f64,
    )
        .prop_map(
            move |(mu1, mu2, eta, tau_max_s, frac, t_max_s, g_lo, width)| GuubSettings {
                mu1,
                mu2,
                eta,
                tau_hat_s: tau_max_s * frac,
                t_max_s,
                g_lo,
                g_hi: (g_lo + width).min(g_max),
                tau_max_s,
            },
        )
}

fn gains_in_box() -> impl Strategy<Value = RtdcGains> {
    (
        0.0..=100.0f64,
        0.0..=100.0f64,
        0.0..=100.0f64,
        0.0..=1000.0f64,
    )
        .prop_map(|(alpha, beta, gamma, k)| RtdcGains {
            alpha,
            beta,
            gamma,
            k,
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// Penalty: non-negative, finite, zero iff every margin is positive; never NaN in the box
    /// (including the faces gamma = 0, K = 0).
    #[test]
    fn penalty_is_sane(g in gains_in_box(), s in settings_strategy(20.0), face in 0u8..4) {
        let mut g = g;
        match face { 1 => g.gamma = 0.0, 2 => g.k = 0.0, 3 => g.alpha = 0.0, _ => {} }
        let r = evaluate(&g, &s.check().unwrap()).unwrap();
        prop_assert!(r.penalty.is_finite() && r.penalty >= 0.0);
        let all = r.margins.iter().all(|m| m.margin > 0.0);
        prop_assert_eq!(r.penalty == 0.0, all);
        prop_assert_eq!(r.all_hold, all);
        for m in &r.margins {
            prop_assert!(!m.margin.is_nan() && !m.lhs.is_nan() && !m.rhs.is_nan());
            prop_assert_eq!(m.holds, m.margin > 0.0);
        }
        prop_assert!(!r.theta1.is_nan());
        prop_assert_eq!(r.ultimate_bound.is_some(), all && r.theta1 > 0.0);
    }

    /// Penalty grows with the violation: raising beta raises every rhs that contains it.
    #[test]
    fn penalty_grows_with_violation(g in gains_in_box(), s in settings_strategy(20.0), db in 0.1..50.0f64) {
        let s = s.check().unwrap();
        let p0 = evaluate(&g, &s).unwrap().penalty;
        let p1 = evaluate(&RtdcGains { beta: g.beta + db, ..g }, &s).unwrap().penalty;
        prop_assert!(p1 >= p0);
    }

    /// Each margin moves as its formula says when one parameter changes.
    #[test]
    fn margins_move_as_their_formulas_say(
        g in gains_in_box(), s in settings_strategy(20.0), d in 0.01..10.0f64
    ) {
        let vs = s.check().unwrap();
        let m = |g: &RtdcGains, s: &GuubSettings| {
            evaluate(g, &s.check().unwrap()).unwrap().margins.map(|c| c.margin)
        };
        let base = evaluate(&g, &vs).unwrap().margins.map(|c| c.margin);
        // beta: (14) -1 per unit, (15) -1/2 - alpha (1 + alpha) 2 beta t_max ..., (16), (17) unaffected
        let b = m(&RtdcGains { beta: g.beta + d, ..g }, &s);
        prop_assert!(b[0] < base[0] || base[0] == f64::NEG_INFINITY);
        prop_assert!(b[1] < base[1]);
        prop_assert_eq!(b[2], base[2]);
        prop_assert_eq!(b[3], base[3]);
        // eta: (17) up by exactly d, (16) down (weakly: alpha or gamma may be 0), (14), (15) unchanged
        let e = m(&g, &GuubSettings { eta: s.eta + d, ..s });
        prop_assert!((e[3] - base[3] - d).abs() <= 1e-12 * (1.0 + base[3].abs()));
        prop_assert!(e[2] <= base[2]);
        prop_assert_eq!(e[0], base[0]);
        prop_assert_eq!(e[1], base[1]);
        // mu1: only (15), down
        let u = m(&g, &GuubSettings { mu1: s.mu1 + d, ..s });
        prop_assert!(u[1] < base[1]);
        prop_assert_eq!([u[0], u[2], u[3]], [base[0], base[2], base[3]]);
        // t_max: (15) down (weakly when alpha beta = 0)
        let t = m(&g, &GuubSettings { t_max_s: s.t_max_s + d, ..s });
        prop_assert!(t[1] <= base[1]);
        // tau_hat smaller: (14) and (16) up (weakly), others unchanged
        let th = m(&g, &GuubSettings { tau_hat_s: s.tau_hat_s * 0.5, ..s });
        prop_assert!(th[0] >= base[0] && th[2] >= base[2]);
        prop_assert_eq!([th[1], th[3]], [base[1], base[3]]);
        // widening [g_lo, g_hi] upward: (16) down (weakly), (14) down (weakly)
        let gh = m(&g, &GuubSettings { g_hi: s.g_hi + d, ..s });
        prop_assert!(gh[2] <= base[2] && gh[0] <= base[0]);
        // alpha up: (14) down, (17) down by 2 d; (16) down
        let a = m(&RtdcGains { alpha: g.alpha + d, ..g }, &s);
        prop_assert!(a[0] < base[0] || base[0] == f64::NEG_INFINITY);
        prop_assert!((a[3] - (base[3] - 2.0 * d)).abs() <= 1e-12 * (1.0 + base[3].abs()));
        prop_assert!(a[2] < base[2] || base[2] == f64::NEG_INFINITY);
    }

    /// The satisfiability analysis: whenever (14), (15) and (17) hold, (16) falls short by at least
    /// 57/8 - sup_gamma(gamma - G2/2) -- so for g_hi <= 6.625 the four never hold together.
    /// Points are constructed to satisfy (15) and (14), so the bound is exercised, not skipped.
    #[test]
    fn sixteen_fails_whenever_fourteen_and_fifteen_hold(
        s in settings_strategy(6.625),
        alpha in 1.5..30.0f64,
        beta_frac in 0.0..1.0f64,
        gamma in 0.01..100.0f64,
        k_extra in 0.0..5.0f64,
    ) {
        let mut s = s;
        s.mu1 = s.mu1.min(0.5);
        s.tau_max_s = s.tau_max_s.min(1e-4);
        s.tau_hat_s = s.tau_hat_s.min(s.tau_max_s);
        s.t_max_s = s.t_max_s.min(1.0);
        let vs = s.check().unwrap();
        // beta small enough for (15) to have room
        let beta = beta_frac * 0.1;
        let k = 3.0 + beta + 5.0 * alpha + 2.0 * (s.tau_max_s + s.tau_hat_s) / (s.tau_max_s * gamma * gamma) + 0.01 + k_extra;
        let g = RtdcGains { alpha, beta, gamma, k };
        let r = evaluate(&g, &vs).unwrap();
        prop_assume!(r.margins[0].holds && r.margins[1].holds);
        let cert = analytic_certificate(&vs);
        prop_assert!(cert.impossible);
        prop_assert!(r.margins[2].margin <= cert.sup_gamma_term - cert.required + 1e-9,
            "m16 = {} bound {}", r.margins[2].margin, cert.sup_gamma_term - cert.required);
        prop_assert!(!r.all_hold);
    }

    /// ...and the analysis is sharp enough to be falsifiable: for a single large g with a tiny
    /// tau_max an explicit point satisfies all four.
    #[test]
    fn large_g_admits_a_feasible_point(g0 in 8.0..20.0f64) {
        let s = GuubSettings {
            mu1: 0.1, mu2: 1.0, eta: 5.3, tau_hat_s: 1e-6, t_max_s: 1.0,
            g_lo: g0, g_hi: g0, tau_max_s: 1e-6,
        }.check().unwrap();
        let gamma = g0 + 1.0;
        let k = 11.7 + 4.0 / (gamma * gamma) + 0.1;
        let r = evaluate(&RtdcGains { alpha: 1.6, beta: 0.1, gamma, k }, &s).unwrap();
        prop_assert!(r.all_hold, "{:?}", r.margins);
        prop_assert!(r.penalty == 0.0 && r.theta1 > 0.0);
        prop_assert!(r.ultimate_bound.is_some());
        prop_assert!(!analytic_certificate(&s).impossible);
    }
}

#[test]
fn paper_box_is_infeasible_and_search_agrees() {
    for tau_max in [0.2, 1.0] {
        let s = paper_settings(tau_max).check().unwrap();
        let f = feasibility(&GainBox::paper_rtdc(), &s).unwrap();
        assert!(!f.satisfiable, "{f:?}");
        assert!(f.analytic.impossible);
        assert!((f.analytic.sup_gamma_term - 1.3).abs() < 1e-12);
        assert!(f.best_min_margin < 0.0 && f.min_total_violation > 0.0);
        // The refined optimum is a local optimum of the search: no grid point beats it.
        for alpha in [0.0, 1.0, 2.0, 10.0] {
            for gamma in [0.5, 1.0, 1.3, 2.0, 5.0] {
                for k in [1.0, 5.0, 10.0, 50.0] {
                    let r = evaluate(
                        &RtdcGains {
                            alpha,
                            beta: 0.0,
                            gamma,
                            k,
                        },
                        &s,
                    )
                    .unwrap();
                    let mm = r
                        .margins
                        .iter()
                        .map(|m| m.margin)
                        .fold(f64::INFINITY, f64::min);
                    assert!(mm <= f.best_min_margin + 1e-9, "{alpha} {gamma} {k}: {mm}");
                }
            }
        }
        let r = evaluate(&f.best_min_margin_at, &s).unwrap();
        assert!(!r.all_hold);
    }
}

#[test]
fn search_finds_the_feasible_region_when_it_exists() {
    let s = GuubSettings {
        mu1: 0.1,
        mu2: 1.0,
        eta: 5.3,
        tau_hat_s: 1e-6,
        t_max_s: 1.0,
        g_lo: 12.0,
        g_hi: 12.0,
        tau_max_s: 1e-6,
    }
    .check()
    .unwrap();
    let b = GainBox {
        alpha: (0.0, 5.0),
        beta: (0.0, 1.0),
        gamma: (0.0, 30.0),
        k: (0.0, 50.0),
    };
    let f = feasibility(&b, &s).unwrap();
    assert!(f.satisfiable, "{f:?}");
    assert_eq!(f.min_total_violation, 0.0);
    assert!(evaluate(&f.best_min_margin_at, &s).unwrap().all_hold);
}

#[test]
fn feasibility_rejects_a_bad_box() {
    let s = paper_settings(1.0).check().unwrap();
    let b = GainBox {
        alpha: (5.0, 1.0),
        ..GainBox::paper_rtdc()
    };
    let e = guub::feasibility(&b, &s).unwrap_err();
    assert!(e.to_string().contains("box.alpha"), "{e}");
}

/// The search is an optimiser, not a grid: at tau_max = 0.05 s the largest smallest margin of
/// the paper's box is -0.64055 at (alpha, beta, gamma, K) = (0, 0, 2.105, 3.4525) (where the
/// margins of (14) and (16) are equal; a 400 x 400 scan of (gamma, K) at alpha = beta = 0 gives
/// the same), which a compass search along the axes alone misses (-0.888). Tolerances: 1e-4 on
/// the margin, 0.01 on gamma and K, 1e-6 on alpha and beta.
#[test]
fn search_reaches_the_known_optimum_at_small_tau_max() {
    let s = paper_settings(0.05).check().unwrap();
    let f = feasibility(&GainBox::paper_rtdc(), &s).unwrap();
    assert!(!f.satisfiable);
    assert!(
        (f.best_min_margin - (-0.64055)).abs() < 1e-4,
        "{}",
        f.best_min_margin
    );
    let at = f.best_min_margin_at;
    assert!(at.alpha < 1e-6 && at.beta < 1e-6, "{at:?}");
    assert!(
        (at.gamma - 2.105).abs() < 0.01 && (at.k - 3.4525).abs() < 0.01,
        "{at:?}"
    );
    // The reported margins are those of the reported point, and (14) and (16) are balanced.
    let m = f.best_margins;
    assert!((m[0] - m[2]).abs() < 1e-4, "{m:?}");
    let mm = m.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(mm, f.best_min_margin);
    // No point of a fine scan around it does better (it is the largest found, and locally the
    // largest).
    for i in -20..=20 {
        for j in -20..=20 {
            let g = RtdcGains {
                alpha: 0.0,
                beta: 0.0,
                gamma: at.gamma + 0.005 * i as f64,
                k: at.k + 0.005 * j as f64,
            };
            let r = evaluate(&g, &s).unwrap();
            let v = r
                .margins
                .iter()
                .map(|m| m.margin)
                .fold(f64::INFINITY, f64::min);
            assert!(v <= f.best_min_margin + 1e-9, "{g:?}: {v}");
        }
    }
}

/// A penalty that contains the cap of an infinite violation says so: gamma = 0 makes the right
/// side of (14) infinite, its term is the cap (not a measured violation), and the finite part is
/// the rest.
#[test]
fn capped_penalty_terms_are_flagged() {
    use tautline_stability::guub::{PENALTY_FLOOR, PenaltyTerm};
    let s = paper_settings(1.0).check().unwrap();
    let g = RtdcGains {
        alpha: 2.0,
        beta: 1.0,
        gamma: 0.0,
        k: 4.0,
    };
    let r = evaluate(&g, &s).unwrap();
    assert!(r.margins[0].rhs_infinite && r.margins[0].margin == f64::NEG_INFINITY);
    assert!(!r.margins[2].rhs_infinite);
    let cap = PENALTY_FLOOR + f64::MAX.ln_1p();
    assert_eq!(r.penalty_terms[0], PenaltyTerm::Capped { value: cap });
    assert!(r.penalty_capped);
    assert!((cap - 710.78).abs() < 0.01, "{cap}");
    let finite: f64 = r.penalty_terms[1..].iter().map(PenaltyTerm::value).sum();
    assert_eq!(r.penalty_finite_part, finite);
    assert!((r.penalty - (cap + finite)).abs() < 1e-9);
    assert!(matches!(r.penalty_terms[2], PenaltyTerm::Violated { .. }));
    assert_eq!(r.penalty_terms[3], PenaltyTerm::Holds);
    // A finite point: nothing capped, the finite part is the penalty.
    let r = evaluate(&RtdcGains { gamma: 3.0, ..g }, &s).unwrap();
    assert!(!r.penalty_capped && r.margins.iter().all(|m| !m.rhs_infinite));
    assert_eq!(r.penalty_finite_part, r.penalty);
    // JSON: the kind is named.
    let v = serde_json::to_value(PenaltyTerm::Capped { value: cap }).unwrap();
    assert_eq!(v["kind"], "capped");
}
