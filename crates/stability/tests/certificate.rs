//! The robust certificate against exact answers: a closed-form delay margin (RC with `K2 = 0`),
//! crossings constructed exactly on a shifted line, direct rightmost-root computations at random
//! points of certified boxes, and the crate's own crossings.

use proptest::prelude::*;
use tautline_stability::certificate::Witness;
use tautline_stability::{
    C64, CertificateBox, CertificateOptions, LinearLoop, LoopDelays, LoopGains, RcGains,
    RootOptions, RtdcGains, certify, proven_roots_right_of, roots_right_of, spectral_abscissa,
};

/// The `cable-20m` RC winner (fixtures/golden/reproduce-paper.json), `K2 = 0`.
fn rc_winner() -> RcGains {
    RcGains {
        kp: 18.530155413587387,
        ki: 13.892182343699655,
        kd: 10.353577929973191,
        k1: 1.350455085859656,
        k2: 0.0,
    }
}

/// The `cable-20m` RTDC winner.
fn rtdc_winner() -> RtdcGains {
    RtdcGains {
        alpha: 6.002221064213644,
        beta: 1.127680525167323,
        gamma: 0.0,
        k: 413.70846574351214,
    }
}

/// The loop of docs/math.md chapter 4 (abscissa -0.0915 at tau = 0.1 s, delay margin 0.356 s).
fn rtdc_doc() -> RtdcGains {
    RtdcGains {
        alpha: 1.0,
        beta: 0.2,
        gamma: 1.0,
        k: 2.0,
    }
}

fn lp(c: LoopGains) -> LinearLoop {
    LinearLoop::new(
        c,
        LoopDelays {
            tau_s: 0.1,
            tau_max_s: 0.2,
        },
        1.0,
    )
    .unwrap()
}

fn at(c: LoopGains, tau: f64, g: f64) -> LinearLoop {
    LinearLoop::new(
        c,
        LoopDelays {
            tau_s: tau,
            tau_max_s: 0.2,
        },
        g,
    )
    .unwrap()
}

fn region(tau: [f64; 2], g: [f64; 2], margin: f64) -> CertificateBox {
    CertificateBox {
        tau_s: tau,
        g,
        margin,
    }
}

/// Options whose sampling sees only the centre of the box: the crossing exclusion alone must
/// then find what lies elsewhere.
fn centre_only() -> CertificateOptions {
    CertificateOptions {
        grid_tau: 1,
        grid_g: 1,
        refine_steps: 0,
        ..CertificateOptions::default()
    }
}

/// Closed form for `chi = s^3 + a e^{-s tau} (Kd s^2 + Kp s + Ki)`, `a = g K1`: a root `i w` needs
/// `x = w^2` to solve `x^3 = a^2 ((Ki - Kd x)^2 + Kp^2 x)`, and then
/// `e^{-i w tau} = -(i w)^3 / (a N(i w))`. Returns the smallest such `tau >= 0` and its `w`,
/// from every positive root of the cubic (sign scan on a log grid, then bisection).
fn rc_delay_margin(g: &RcGains, gc: f64) -> (f64, f64) {
    let a = gc * g.k1;
    let f = |x: f64| {
        let r = g.ki - g.kd * x;
        x * x * x - a * a * (r * r + g.kp * g.kp * x)
    };
    let mut best = (f64::INFINITY, 0.0);
    let n = 20_000;
    let (lo, hi) = (1e-8_f64, 1e8_f64);
    let xs: Vec<f64> = (0..=n)
        .map(|i| lo * (hi / lo).powf(i as f64 / n as f64))
        .collect();
    for w in xs.windows(2) {
        let (mut x0, mut x1) = (w[0], w[1]);
        if (f(x0) < 0.0) == (f(x1) < 0.0) {
            continue;
        }
        for _ in 0..200 {
            let xm = 0.5 * (x0 + x1);
            if (f(xm) < 0.0) == (f(x0) < 0.0) {
                x0 = xm;
            } else {
                x1 = xm;
            }
        }
        let om = (0.5 * (x0 + x1)).sqrt();
        let s = C64::new(0.0, om);
        let nn = C64::new(g.ki - g.kd * om * om, g.kp * om) * a;
        let z = -(s * s * s) / nn;
        let tau = (-z.arg()).rem_euclid(2.0 * std::f64::consts::PI) / om;
        if tau < best.0 {
            best = (tau, om);
        }
    }
    best
}

#[test]
fn the_rc_winner_is_certified_below_its_closed_form_delay_margin_and_not_across_it() {
    let g = rc_winner();
    let (tau_c, om_c) = rc_delay_margin(&g, 1.0);
    // The reference fact: the RC winner keeps stability up to 0.103 s.
    assert!((tau_c - 0.103).abs() < 5e-4, "{tau_c}");
    let c = LoopGains::Rc(g);
    let ok = certify(
        &lp(c),
        &region([0.0, 0.98 * tau_c], [1.0, 1.0], 0.0),
        &CertificateOptions::default(),
    )
    .unwrap();
    assert!(ok.certificate.certified, "{:?}", ok.certificate);
    assert!(ok.certificate.undecided.is_empty());
    assert!(ok.evidence.no_crossing_proven);
    assert_eq!(ok.evidence.anchor.unwrap().roots_right, Some(0));
    let worst = ok.certificate.worst_abscissa.unwrap();
    assert!(worst < 0.0, "{worst}");
    // Across the margin, found by the exclusion alone (the sample at the centre is stable): the
    // witness is the closed-form crossing.
    let across = certify(
        &lp(c),
        &region([0.0, 1.02 * tau_c], [1.0, 1.0], 0.0),
        &centre_only(),
    )
    .unwrap();
    assert!(!across.certificate.certified);
    let Witness { tau_s, g, root } = across
        .evidence
        .witness
        .expect("a root on or right of the axis");
    assert!(root[0] >= -1e-9 && root[0] < 1e-4, "{root:?}");
    // The witness sits on the closed-form crossing: its frequency and delay are w_c and tau_c
    // (the box holds no repeat of it, 2 pi / w_c being far larger than the box).
    assert!(
        (root[1].abs() - om_c).abs() < 1e-3 * om_c,
        "{root:?} vs {om_c}"
    );
    assert!((tau_s - tau_c).abs() < 1e-3 * tau_c, "{tau_s} vs {tau_c}");
    let direct = spectral_abscissa(&at(c, tau_s, g), &RootOptions::default()).unwrap();
    assert!(direct >= -1e-9, "{direct}");
}

#[test]
fn the_cable_20m_winners_reference_margins() {
    // RTDC keeps stability up to 0.130 s, RC up to 0.103 s at g = 1 (docs/math.md).
    let o = CertificateOptions::default();
    let cases = [
        (LoopGains::Rtdc(rtdc_winner()), 0.125, true),
        (LoopGains::Rtdc(rtdc_winner()), 0.135, false),
        (LoopGains::Rc(rc_winner()), 0.1, true),
        (LoopGains::Rc(rc_winner()), 0.106, false),
    ];
    for (c, hi, expect) in cases {
        let r = certify(&lp(c), &region([0.05, hi], [1.0, 1.0], 0.0), &o).unwrap();
        assert_eq!(r.certificate.certified, expect, "{} {hi}: {r:?}", c.name());
        if !expect {
            // A sure no: a confirmed root right of the axis.
            assert!(r.certificate.undecided.is_empty());
            assert!(r.evidence.witness.unwrap().root[0] > 0.0);
        }
    }
    // Over the unknown-delay box [0.05, 0.2] s neither is certified, with a witness at 0.2 s.
    for c in [LoopGains::Rtdc(rtdc_winner()), LoopGains::Rc(rc_winner())] {
        let r = certify(&lp(c), &region([0.05, 0.2], [1.0, 1.0], 0.1), &o).unwrap();
        assert!(!r.certificate.certified);
        assert_eq!(r.certificate.at_tau_s, Some(0.2));
        assert!(r.certificate.worst_abscissa.unwrap() > 0.0);
    }
}

#[test]
fn the_certificate_agrees_with_the_crossings_around_the_true_delay() {
    // Margin 0, g fixed: the certified delays are the window of crossings_around.
    let c = LoopGains::Rtdc(rtdc_doc());
    let l = lp(c);
    let (below, above) = l
        .dde()
        .unwrap()
        .crossings_around(0, l.omega_max(), 0.1)
        .unwrap();
    assert!(below.is_none());
    let above = above.unwrap();
    assert!((above - 0.356).abs() < 2e-3, "{above}");
    let inside = certify(
        &l,
        &region([0.0, (0.97 * above).min(0.2)], [1.0, 1.0], 0.0),
        &CertificateOptions::default(),
    )
    .unwrap();
    assert!(inside.certificate.certified, "{inside:?}");
    // The RC winner: its crossing above 0.1 s bounds the certified box.
    let l = lp(LoopGains::Rc(rc_winner()));
    let (_, above) = l
        .dde()
        .unwrap()
        .crossings_around(0, l.omega_max(), 0.1)
        .unwrap();
    let above = above.unwrap();
    for (hi, expect) in [(0.99 * above, true), (1.01 * above, false)] {
        let r = certify(&l, &region([0.08, hi], [1.0, 1.0], 0.0), &centre_only()).unwrap();
        assert_eq!(r.certificate.certified, expect, "{hi}: {r:?}");
    }
}

#[test]
fn an_open_loop_is_never_certified() {
    let c = LoopGains::Rtdc(RtdcGains {
        k: 0.0,
        ..rtdc_doc()
    });
    let r = certify(
        &lp(c),
        &region([0.0, 0.1], [1.0, 1.0], 0.0),
        &CertificateOptions::default(),
    )
    .unwrap();
    assert!(!r.certificate.certified);
    assert_eq!(r.evidence.witness.unwrap().root, [0.0, 0.0]);
}

#[test]
fn bad_boxes_are_refused_naming_the_value() {
    let l = lp(LoopGains::Rtdc(rtdc_doc()));
    let o = CertificateOptions::default();
    let cases = [
        (region([-0.1, 0.1], [1.0, 1.0], 0.0), "tau_lo"),
        (region([0.2, 0.1], [1.0, 1.0], 0.0), "tau_hi"),
        (region([0.0, f64::NAN], [1.0, 1.0], 0.0), "tau_hi"),
        // RTDC is designed for tau <= tau_max = 0.2 s.
        (region([0.0, 0.25], [1.0, 1.0], 0.0), "tau_hi"),
        (region([0.0, 0.1], [0.0, 1.0], 0.0), "g_lo"),
        (region([0.0, 0.1], [1.2, 1.0], 0.0), "g_hi"),
        (region([0.0, 0.1], [1.0, f64::INFINITY], 0.0), "g_hi"),
        (region([0.0, 0.1], [1.0, 1.0], -0.1), "margin"),
    ];
    for (b, field) in cases {
        let e = certify(&l, &b, &o).unwrap_err();
        assert!(e.to_string().contains(field), "{b:?}: {e}");
    }
    // RC has no window: a delay beyond tau_max is allowed.
    let rc = lp(LoopGains::Rc(rc_winner()));
    assert!(certify(&rc, &region([0.0, 0.25], [1.0, 1.0], 0.0), &o).is_ok());
}

/// The roots with `Re s > sigma` among the confirmed rightmost roots, when the list reaches
/// left of the line (otherwise `None`).
fn collocation_count(l: &LinearLoop, sigma: f64) -> Option<usize> {
    let opts = RootOptions {
        nodes: 40,
        max_roots: 30,
        ..RootOptions::default()
    };
    let sp = l.dde().unwrap().rightmost_roots(&opts).unwrap();
    (sp.roots.last()?.s.re < sigma).then(|| sp.roots.iter().filter(|r| r.s.re > sigma).count())
}

#[test]
fn the_proven_count_agrees_with_the_collocation_and_the_heuristic_count() {
    let loops = [
        at(LoopGains::Rtdc(rtdc_doc()), 0.1, 1.0),
        at(LoopGains::Rtdc(rtdc_doc()), 0.5, 1.0),
        at(LoopGains::Rtdc(rtdc_winner()), 0.1, 1.0),
        at(LoopGains::Rtdc(rtdc_winner()), 0.2, 1.0),
        at(LoopGains::Rc(rc_winner()), 0.1, 1.0),
        at(LoopGains::Rc(rc_winner()), 0.3, 1.2),
        at(
            LoopGains::Rc(RcGains {
                k2: 0.05,
                ..rc_winner()
            }),
            0.15,
            0.9,
        ),
    ];
    let mut nonzero = 0;
    for l in &loops {
        for sigma in [0.0, -0.05, -0.3] {
            let Some(p) = proven_roots_right_of(l, sigma) else {
                panic!("the proven count did not close for {l:?} at {sigma}");
            };
            if let Some(c) = collocation_count(l, sigma) {
                assert_eq!(p, c, "{l:?} at {sigma}");
            }
            if let Some(h) = roots_right_of(l, sigma) {
                assert_eq!(p, h, "{l:?} at {sigma}");
            }
            nonzero += usize::from(p > 0);
        }
    }
    assert!(nonzero >= 3, "some lines must have roots right of them");
}

/// `P` and `N` of `chi = P + g e^{-s tau} N` for the two controllers, written out here from
/// docs/math.md (independently of the crate's code).
fn p_n(c: LoopGains, s: C64) -> (C64, C64) {
    let s2 = s * s;
    let s3 = s2 * s;
    match c {
        LoopGains::Rtdc(RtdcGains {
            alpha,
            beta,
            gamma,
            k,
        }) => (
            s3 * (s + C64::real(gamma + k)) + s2 * (k * gamma) * (C64::ONE - (-s * 0.2).exp()),
            (s2 + s * alpha + C64::real(beta)) * k,
        ),
        LoopGains::Rc(RcGains { kp, ki, kd, k1, k2 }) => (
            s3 * (s * k2 + C64::ONE),
            (s2 * kd + s * kp + C64::real(ki)) * k1,
        ),
    }
}

/// The exact crossing of the line `Re s = -m` at frequency `w`: `g e^{m tau} = |P / N|` and
/// `w tau = -arg(-P / N) mod 2 pi` (the smallest such tau, or the next repeat).
fn crossing_at(c: LoopGains, m: f64, w: f64, repeat: f64) -> (f64, f64) {
    let s = C64::new(-m, w);
    let (p, n) = p_n(c, s);
    let z = -(p / n);
    let tau = ((-z.arg()).rem_euclid(2.0 * std::f64::consts::PI)
        + 2.0 * std::f64::consts::PI * repeat)
        / w;
    (tau, z.abs() * (-m * tau).exp())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// A box around an exactly constructed crossing of `Re s = -m` is never certified, even when
    /// the sampling sees only the box's centre.
    #[test]
    fn a_box_around_a_constructed_crossing_is_not_certified(
        which in 0usize..3,
        m in 0.0f64..0.3,
        w in 0.2f64..6.0,
        dt in 0.001f64..0.05,
        dg in 0.01f64..0.3,
    ) {
        let c = [
            LoopGains::Rtdc(rtdc_doc()),
            LoopGains::Rc(rc_winner()),
            LoopGains::Rc(RcGains { k2: 0.05, ..rc_winner() }),
        ][which];
        let (tau, g) = crossing_at(c, m, w, 0.0);
        let tau_hi_limit = if which == 0 { 0.2 } else { 2.0 };
        prop_assume!(tau <= tau_hi_limit && g > 0.05 && g < 20.0);
        // The construction is a root of the crate's characteristic function.
        let l = at(c, tau, g);
        prop_assert!(l.char_residual(C64::new(-m, w)) < 1e-10);
        let b = region(
            [(tau - dt).max(0.0), (tau + dt).min(tau_hi_limit)],
            [(g - dg).max(0.01), g + dg],
            m,
        );
        let r = certify(&l, &b, &centre_only()).unwrap();
        prop_assert!(!r.certificate.certified, "{b:?}: {r:?}");
    }

    /// At random points of a certified box, the direct rightmost-root abscissa (collocation with
    /// 32 nodes, Newton-confirmed) is below `-margin` (tolerance 1e-7 1/s); a sure "no" has a
    /// witness whose direct abscissa is at or right of the line (same tolerance).
    #[test]
    fn certified_boxes_hold_at_random_points_and_refusals_have_witnesses(
        which in 0usize..3,
        t0 in 0.0f64..0.2,
        wt in 0.0f64..0.15,
        g0 in 0.5f64..1.5,
        wg in 0.0f64..0.5,
        m in 0.0f64..0.12,
        u in proptest::collection::vec((0.0f64..=1.0, 0.0f64..=1.0), 4),
    ) {
        let c = [
            LoopGains::Rtdc(rtdc_doc()),
            LoopGains::Rc(rc_winner()),
            LoopGains::Rtdc(rtdc_winner()),
        ][which];
        let t1 = (t0 + wt).min(0.2);
        let b = region([t0, t1], [g0, g0 + wg], m);
        let opts = CertificateOptions { grid_tau: 5, grid_g: 3, refine_steps: 8, ..CertificateOptions::default() };
        let r = certify(&lp(c), &b, &opts).unwrap();
        let direct = RootOptions { nodes: 32, ..RootOptions::default() };
        if r.certificate.certified {
            prop_assert!(r.certificate.undecided.is_empty());
            for (a, bb) in u {
                let (tau, g) = (t0 + a * (t1 - t0), g0 + bb * wg);
                let sa = spectral_abscissa(&at(c, tau, g), &direct).unwrap();
                prop_assert!(sa < -m + 1e-7, "{b:?} at ({tau}, {g}): {sa}");
            }
        } else if r.certificate.undecided.is_empty() {
            let wit = r.evidence.witness.expect("a sure no has a witness");
            prop_assert!(wit.tau_s >= t0 && wit.tau_s <= t1 && wit.g >= g0 && wit.g <= g0 + wg);
            let sa = spectral_abscissa(&at(c, wit.tau_s, wit.g), &direct).unwrap();
            prop_assert!(sa >= -m - 1e-7, "{b:?}: witness {wit:?}, direct {sa}");
        }
    }
}

#[test]
fn a_g_range_is_certified_where_every_frozen_g_is_and_refused_where_one_is_not() {
    // The docs loop at tau = 0.1: stable for g = 0.8..1.2; the RC winner loses stability above
    // g ~ 1.03 at tau = 0.1 s (README).
    let o = CertificateOptions::default();
    let r = certify(
        &lp(LoopGains::Rtdc(rtdc_doc())),
        &region([0.05, 0.15], [0.8, 1.2], 0.02),
        &o,
    )
    .unwrap();
    assert!(r.certificate.certified, "{r:?}");
    let r = certify(
        &lp(LoopGains::Rc(rc_winner())),
        &region([0.1, 0.1], [1.0, 1.2], 0.0),
        &centre_only(),
    )
    .unwrap();
    assert!(!r.certificate.certified, "{r:?}");
    assert!(r.evidence.witness.is_some() || !r.certificate.undecided.is_empty());
}

#[test]
fn what_cannot_be_decided_is_said_and_never_certified() {
    let l = lp(LoopGains::Rc(rc_winner()));
    // A budget of one cell cannot cover the line: the rest is listed as undecided.
    let tiny = CertificateOptions {
        max_cells: 1,
        ..CertificateOptions::default()
    };
    let r = certify(&l, &region([0.05, 0.1], [1.0, 1.0], 0.0), &tiny).unwrap();
    assert!(!r.certificate.certified);
    assert!(!r.evidence.no_crossing_proven);
    let u = &r.certificate.undecided;
    assert!(!u.is_empty());
    assert!(
        u.iter()
            .all(|x| x.omega_rad_s.is_some() && x.tau_s.is_some())
    );
    // The same box with the default budget is certified.
    let full = certify(
        &l,
        &region([0.05, 0.1], [1.0, 1.0], 0.0),
        &CertificateOptions::default(),
    )
    .unwrap();
    assert!(full.certificate.certified);
    // A margin equal to the loop's decay rate: its rightmost root sits on the line, within the
    // root precision, so neither side can be claimed.
    let a = spectral_abscissa(
        &at(LoopGains::Rc(rc_winner()), 0.1, 1.0),
        &RootOptions::default(),
    )
    .unwrap();
    let r = certify(
        &l,
        &region([0.1, 0.1], [1.0, 1.0], -a),
        &CertificateOptions::default(),
    )
    .unwrap();
    assert!(!r.certificate.certified);
    assert_eq!(r.certificate.undecided.len(), 1, "{r:?}");
    assert!(r.certificate.undecided[0].reason.contains("within"));
    // A box hugging the closed-form margin from below is still certified.
    let (tau_c, _) = rc_delay_margin(&rc_winner(), 1.0);
    let r = certify(
        &l,
        &region([0.05, tau_c - 1e-4], [1.0, 1.0], 0.0),
        &CertificateOptions::default(),
    )
    .unwrap();
    assert!(r.certificate.certified, "{r:?}");
}

#[test]
fn the_sampled_worst_of_a_wide_range_does_not_understate_a_sub_range() {
    // Over [0.05, 1e6] s an even 9-point grid stepped from 0.05 s to 125,000 s and reported
    // +0.0088 at 1953 s, while [0.05, 0.2] inside it shows +2.6: a range over a decade is
    // sampled geometrically, so the wide range's worst is at least the sub-range's.
    let o = CertificateOptions::default();
    let c = LoopGains::Rc(rc_winner());
    let sub = certify(&lp(c), &region([0.05, 0.2], [1.0, 1.0], 0.0), &o).unwrap();
    let wide = certify(&lp(c), &region([0.05, 1e6], [1.0, 1.0], 0.0), &o).unwrap();
    let (s, w) = (
        sub.certificate.worst_abscissa.unwrap(),
        wide.certificate.worst_abscissa.unwrap(),
    );
    assert!(s > 1.0, "{s}");
    assert!(w >= s - 1e-6, "wide {w} < sub-range {s}");
    assert!(!wide.certificate.certified);
}
