//! The linearised RTDC and RC loops: characteristic equations, the window's bookkeeping root,
//! residuals at every reported root, agreement with long simulations, delay margins.

mod common;

use tautline_stability::{
    C64, LinearLoop, LoopDelays, LoopGains, RcGains, RootOptions, RtdcGains, analyse,
    spectral_abscissa,
};

const D: LoopDelays = LoopDelays {
    tau_s: 0.1,
    tau_max_s: 0.2,
};

fn rtdc(alpha: f64, beta: f64, gamma: f64, k: f64) -> LinearLoop {
    LinearLoop::new(
        LoopGains::Rtdc(RtdcGains {
            alpha,
            beta,
            gamma,
            k,
        }),
        D,
        1.0,
    )
    .unwrap()
}

fn rc(kp: f64, ki: f64, kd: f64, k1: f64, k2: f64) -> LinearLoop {
    LinearLoop::new(LoopGains::Rc(RcGains { kp, ki, kd, k1, k2 }), D, 1.0).unwrap()
}

fn sample_points() -> Vec<C64> {
    vec![
        C64::new(0.3, 0.7),
        C64::new(-1.2, 2.5),
        C64::new(2.0, -0.4),
        C64::new(-0.05, 11.0),
        C64::new(0.0, 1.0),
    ]
}

#[test]
fn rtdc_det_over_s_is_the_characteristic_function() {
    for lp in [
        rtdc(1.0, 0.2, 1.0, 2.0),
        rtdc(7.0, 3.0, 0.4, 40.0),
        rtdc(2.0, 0.0, 0.0, 1.0),
    ] {
        let dde = lp.dde().unwrap();
        for s in sample_points() {
            let det = dde.char_det(s) / s;
            let (chi, scale) = lp.char_function(s);
            assert!(
                (det - chi).abs() <= 1e-12 * scale,
                "s={s:?}: {det:?} vs {chi:?}"
            );
        }
    }
}

#[test]
fn rc_det_is_the_characteristic_function() {
    for (lp, k2) in [
        (rc(1.0, 0.2, 1.5, 1.0, 0.05), 0.05),
        (rc(3.0, 1.0, 2.0, 4.0, 0.7), 0.7),
    ] {
        let dde = lp.dde().unwrap();
        assert_eq!(dde.dim(), 4);
        for s in sample_points() {
            let det = dde.char_det(s) * k2;
            let (chi, scale) = lp.char_function(s);
            assert!(
                (det - chi).abs() <= 1e-12 * scale,
                "s={s:?}: {det:?} vs {chi:?}"
            );
        }
    }
    // K2 = 0: u is algebraic, the state drops to [e, e', I] and det = chi.
    let lp = rc(1.0, 0.2, 1.5, 1.0, 0.0);
    let dde = lp.dde().unwrap();
    assert_eq!(dde.dim(), 3);
    for s in sample_points() {
        let (chi, scale) = lp.char_function(s);
        assert!((dde.char_det(s) - chi).abs() <= 1e-12 * scale);
    }
}

#[test]
fn window_root_at_zero_is_identified_and_left_out() {
    let lp = rtdc(1.0, 0.2, 1.0, 2.0);
    let dde = lp.dde().unwrap();
    // s = 0 is a root of det Delta ...
    assert!(dde.relative_residual(C64::ZERO) < 1e-15);
    // ... with the bookkeeping eigenvector beta I = gamma W (all else 0): (A0 + A1 + A2) v = 0.
    let v = [0.0, 0.0, 1.0, 0.2, 0.0]; // gamma = 1, beta = 0.2
    for i in 0..5 {
        let row: f64 = (0..5)
            .map(|j| (dde.a[0][(i, j)] + dde.a[1][(i, j)] + dde.a[2][(i, j)]) * v[j])
            .sum();
        assert!(row.abs() < 1e-15, "row {i}: {row}");
    }
    // ... but not of the loop: chi(0) = g0 K beta.
    let (chi0, _) = lp.char_function(C64::ZERO);
    assert!((chi0 - C64::real(2.0 * 0.2)).abs() < 1e-15);
    let sp = dde.rightmost_roots(&RootOptions::default()).unwrap();
    assert_eq!(sp.removed.len(), 1);
    assert!(sp.removed[0].abs() < 1e-8, "{:?}", sp.removed);
    assert!(
        sp.roots.iter().all(|r| r.s.abs() > 1e-3),
        "a root near 0 was kept"
    );
    // Without the deflation the same computation reports the window root as the rightmost root.
    let raw = dde.clone().with_bookkeeping_roots(vec![]);
    let sr = raw.rightmost_roots(&RootOptions::default()).unwrap();
    assert!(sr.roots.iter().any(|r| r.s.abs() < 1e-8));
    assert!(sr.spectral_abscissa() > sp.spectral_abscissa());

    // beta = 0: the integrator gives the loop a genuine root at 0; exactly one copy is kept.
    let lp0 = rtdc(1.0, 0.0, 1.0, 2.0);
    let r = analyse(&lp0, &RootOptions::default(), None).unwrap();
    let near0 = r
        .rightmost_roots
        .iter()
        .filter(|z| z[0].hypot(z[1]) < 1e-6)
        .count();
    assert_eq!(near0, 1, "{:?}", r.rightmost_roots);
    assert!(!r.stable);
}

#[test]
fn every_reported_root_solves_both_equations() {
    let opts = RootOptions::default();
    for lp in [
        rtdc(1.0, 0.2, 1.0, 2.0),
        rtdc(2.0, 0.5, 0.5, 3.0),
        rtdc(50.0, 50.0, 50.0, 500.0),
        rtdc(100.0, 100.0, 100.0, 1000.0),
        rc(1.0, 0.2, 1.5, 1.0, 0.05),
        rc(100.0, 100.0, 100.0, 100.0, 1.0),
        rc(1.0, 0.2, 1.5, 1.0, 0.0),
    ] {
        let r = analyse(&lp, &opts, None).unwrap();
        assert!(r.roots.len() >= 4);
        for d in &r.roots {
            assert!(d.det_residual < 1e-12, "{:?}: {d:?}", lp.controller);
            assert!(d.char_residual < 1e-12, "{:?}: {d:?}", lp.controller);
        }
        // N and 2N agree on the spectral abscissa
        let c = r.convergence;
        assert!(
            (c.abscissa_n - c.abscissa_2n).abs() < 1e-9 * (1.0 + c.abscissa_n.abs()),
            "{c:?}"
        );
        // rightmost first
        for w in r.rightmost_roots.windows(2) {
            assert!(w[0][0] >= w[1][0]);
        }
        assert_eq!(r.stable, r.spectral_abscissa < 0.0);
    }
}

#[test]
fn growth_rate_of_long_simulations_matches_the_abscissa() {
    let opts = RootOptions::default();
    let h = 1e-3;
    for (lp, t_end, t_start) in [
        // Stable, oscillatory dominant pair. The fit stops at 110 s: RK4 does not conserve
        // W - int u exactly, so an O(h^2) offset in the window's neutral mode (the bookkeeping root
        // s = 0) becomes a floor of the norm near 1e-6 and would bias a longer fit.
        (rtdc(1.0, 0.2, 1.0, 2.0), 110.0, 40.0),
        (rtdc(2.0, 0.5, 0.5, 3.0), 240.0, 40.0), // unstable, sigma ~ +0.018
        (rc(1.0, 0.2, 1.5, 1.0, 0.05), 60.0, 20.0), // stable, real dominant root
    ] {
        let sigma = spectral_abscissa(&lp, &opts).unwrap();
        let dde = lp.dde().unwrap();
        let mut z0 = vec![0.0; dde.dim()];
        z0[0] = 1.0; // e(0) = 1 m, zero history: W(0) = 0 is consistent with the window
        let steps = (t_end / h) as usize;
        let norms = common::simulate(&dde, &z0, h, steps);
        let rate = common::growth_rate(&norms, h, (t_start / h) as usize);
        assert!(
            (rate - sigma).abs() <= 0.02 * sigma.abs(),
            "{:?}: simulated {rate} vs abscissa {sigma}",
            lp.controller
        );
    }
}

#[test]
fn delay_margin_is_a_crossing() {
    let opts = RootOptions::default();
    for lp in [
        rtdc(1.0, 0.2, 1.0, 2.0),
        rc(1.0, 0.2, 1.5, 1.0, 0.05),
        rc(1.0, 0.2, 1.5, 1.0, 0.0),
    ] {
        let r = analyse(&lp, &opts, None).unwrap();
        assert!(r.stable);
        let tau = r.delay_margin_s.unwrap();
        let w = r.crossing_frequency_rad_s.unwrap();
        assert!(tau > lp.delays.tau_s);
        let at = lp.with_tau(tau).unwrap();
        let s = C64::new(0.0, w);
        assert!(at.char_residual(s) < 1e-10, "{:?}", lp.controller);
        assert!(at.dde().unwrap().relative_residual(s) < 1e-10);
        let below = spectral_abscissa(&lp.with_tau(tau * 0.99).unwrap(), &opts).unwrap();
        let above = spectral_abscissa(&lp.with_tau(tau * 1.01).unwrap(), &opts).unwrap();
        assert!(below < 0.0 && above > 0.0, "{below} {above}");
        // stable on the whole of [0, tau*): spot checks
        for f in [0.0, 0.3, 0.6, 0.9] {
            let a = spectral_abscissa(&lp.with_tau(tau * f).unwrap(), &opts).unwrap();
            assert!(a < 0.0, "tau = {} gives {a}", tau * f);
        }
    }
}

/// A loop stable at its delay with a root crossing below it (found by a review's random scan, on
/// `table2`'s delays): stable only in a window of delays, whose ends are crossings.
#[test]
fn a_stable_window_between_crossings_is_found_with_its_ends() {
    let opts = RootOptions::default();
    let lp = LinearLoop::new(
        LoopGains::Rtdc(RtdcGains {
            alpha: 9.91042,
            beta: 0.0108236,
            gamma: 11.2071,
            k: 82.4168,
        }),
        LoopDelays {
            tau_s: 0.5,
            tau_max_s: 1.0,
        },
        1.0,
    )
    .unwrap();
    let r = analyse(&lp, &opts, None).unwrap();
    assert!(r.stable);
    let first = r.delay_margin_s.unwrap();
    let (a, b) = (r.crossing_below_s.unwrap(), r.crossing_above_s.unwrap());
    assert!(first < a && a < 0.5 && 0.5 < b, "{first} {a} {b}");
    let abscissa = |tau: f64| spectral_abscissa(&lp.with_tau(tau).unwrap(), &opts).unwrap();
    // Stable inside the window, unstable just outside it and at the first crossing's far side.
    for f in [0.05, 0.3, 0.6, 0.95] {
        let tau = a + f * (b - a);
        assert!(abscissa(tau) < 0.0, "tau = {tau}");
    }
    assert!(abscissa(a - 0.01 * (b - a)) > 0.0);
    assert!(abscissa(b + 0.01 * (b - a)) > 0.0);
    assert!(abscissa(0.5 * (first + a)) > 0.0);
    // The stable loops of delay_margin_is_a_crossing have nothing below: the window starts at 0.
    for lp in [rtdc(1.0, 0.2, 1.0, 2.0), rc(1.0, 0.2, 1.5, 1.0, 0.05)] {
        let r = analyse(&lp, &opts, None).unwrap();
        assert_eq!(r.crossing_below_s, None);
        assert_eq!(r.crossing_above_s, r.delay_margin_s);
    }
}

#[test]
fn rc_k2_to_zero_is_continuous() {
    let opts = RootOptions::default();
    let a0 = spectral_abscissa(&rc(1.0, 0.2, 1.5, 1.0, 0.0), &opts).unwrap();
    let a1 = spectral_abscissa(&rc(1.0, 0.2, 1.5, 1.0, 1e-6), &opts).unwrap();
    assert!((a0 - a1).abs() < 1e-4, "{a0} vs {a1}");
}

#[test]
fn bad_loop_inputs_are_rejected_by_name() {
    let e = LinearLoop::new(
        LoopGains::Rtdc(RtdcGains {
            alpha: -1.0,
            beta: 0.0,
            gamma: 0.0,
            k: 1.0,
        }),
        D,
        1.0,
    )
    .unwrap_err();
    assert!(e.to_string().contains("alpha"), "{e}");
    let e = LinearLoop::new(
        LoopGains::Rc(RcGains {
            kp: 1.0,
            ki: 0.0,
            kd: 0.0,
            k1: 1.0,
            k2: f64::INFINITY,
        }),
        D,
        1.0,
    )
    .unwrap_err();
    assert!(e.to_string().contains("k2"), "{e}");
    let e = rtdc(1.0, 0.2, 1.0, 2.0).with_tau(-0.1).unwrap_err();
    assert!(e.to_string().contains("tau_s"), "{e}");
}

/// RTDC's low-frequency equivalent PID against its transfer function: `s C(s)` at `s = i w`,
/// `w = 1e-3 rad/s`, gives `Ki - Kd w^2 + i Kp w + O(w^3)`; the Taylor gains match it to 1e-4
/// (relative), the quasi-static gains are their leading order, and the quasi-static derivative
/// gain never exceeds 1 while the Taylor one can.
#[test]
fn rtdc_equivalent_pid_matches_the_transfer_function_at_low_frequency() {
    let cases = [
        // (alpha, beta, gamma, K, tau_max): the cable-20m winner (gamma = 0), others in the box.
        (
            6.002221064213644,
            1.127680525167323,
            0.0,
            413.70846574351214,
            0.2,
        ),
        (1.0, 0.2, 1.0, 2.0, 0.2),
        (3.0, 0.5, 2.0, 50.0, 1.0),
        (50.0, 0.0, 10.0, 100.0, 1.0),
        (0.0, 0.0, 5.0, 7.0, 0.5),
    ];
    let w = 1e-3;
    for (alpha, beta, gamma, k, tm) in cases {
        let g = RtdcGains {
            alpha,
            beta,
            gamma,
            k,
        };
        let s = C64::new(0.0, w);
        let f = s * g.transfer(s, tm);
        let t = g.low_frequency_taylor(tm);
        let close = |got: f64, want: f64| (got - want).abs() <= 1e-4 * (1.0 + want.abs());
        assert!(close(f.re, t.ki), "{g:?}: Ki {} vs {}", f.re, t.ki);
        assert!(close(f.im / w, t.kp), "{g:?}: Kp {} vs {}", f.im / w, t.kp);
        let kd_num = (t.ki - f.re) / (w * w);
        assert!(close(kd_num, t.kd), "{g:?}: Kd {kd_num} vs {}", t.kd);
        let q = g.low_frequency_pid(tm);
        let r = k / (k + gamma + k * gamma * tm);
        assert_eq!((q.kd, q.kp, q.ki), (r, r * alpha, r * beta));
        assert!(q.kd <= 1.0);
        assert_eq!(q.ki, t.ki);
        if gamma > 0.0 {
            assert!(q.kd < 1.0 / (1.0 + gamma * tm));
        }
        if alpha == 0.0 && beta == 0.0 {
            assert!((q.kd - t.kd).abs() < 1e-15);
        }
    }
    // gamma = 0: the quasi-static law is the unit-derivative PID e' + alpha e + beta int e.
    let g = RtdcGains {
        alpha: 6.0,
        beta: 1.1,
        gamma: 0.0,
        k: 400.0,
    };
    assert_eq!(g.low_frequency_pid(0.2).kd, 1.0);
    // The Taylor derivative gain is not bounded by 1.
    let g = RtdcGains {
        alpha: 50.0,
        beta: 0.0,
        gamma: 10.0,
        k: 100.0,
    };
    let t = g.low_frequency_taylor(1.0);
    assert!(t.kd > 2.0 && t.kd < 2.2, "{}", t.kd);
    assert!(g.low_frequency_pid(1.0).kd < 0.1);
}
