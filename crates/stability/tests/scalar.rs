//! Scalar DDE `x' = -a x(t - tau)`: roots `s = W_k(-a tau) / tau` (Lambert W), stable iff
//! `a tau < pi / 2`, crossing at `omega = a`.

mod common;

use common::lambert_w;
use faer::Mat;
use tautline_stability::{C64, LinearDde, RootOptions};

fn scalar(a: f64, tau: f64) -> LinearDde {
    LinearDde::new(
        vec![Mat::zeros(1, 1), Mat::from_fn(1, 1, |_, _| -a)],
        vec![tau],
    )
    .unwrap()
}

#[test]
fn lambert_w_is_an_inverse() {
    for &(z, k) in &[
        (C64::real(-0.2), 0),
        (C64::real(-1.5), 0),
        (C64::real(-1.5), -1),
        (C64::real(-3.0), 2),
        (C64::new(0.5, 1.0), 1),
    ] {
        let w = lambert_w(z, k);
        assert!((w * w.exp() - z).abs() < 1e-12 * (1.0 + z.abs()), "k={k}");
    }
}

#[test]
fn roots_match_lambert_w() {
    let opts = RootOptions::default();
    for &(a, tau) in &[
        (0.5, 0.4),
        (1.0, 1.0),
        (1.5, 1.0),
        (2.0, 0.5),
        (3.0, 1.0),
        (40.0, 0.1),
    ] {
        let sp = scalar(a, tau).rightmost_roots(&opts).unwrap();
        // every reported root is some W_k(-a tau)/tau
        let exact: Vec<C64> = (-8..=8)
            .map(|k| lambert_w(C64::real(-a * tau), k).scale(1.0 / tau))
            .collect();
        for r in &sp.roots {
            let best = exact
                .iter()
                .map(|e| (*e - r.s).abs() / (1.0 + e.abs()))
                .fold(f64::INFINITY, f64::min);
            assert!(
                best < 1e-10,
                "a={a} tau={tau}: root {:?} off by {best}",
                r.s
            );
            assert!(r.relative_residual < 1e-9);
        }
        // the rightmost is the principal branch (Shinozaki-Mori)
        let w0 = exact[8];
        assert!(
            (sp.spectral_abscissa() - w0.re).abs() < 1e-10 * (1.0 + w0.abs()),
            "a={a} tau={tau}: {} vs {}",
            sp.spectral_abscissa(),
            w0.re
        );
        // the first few branches k = 0, +-1, +-2 are all found
        for k in [-2, -1, 0, 1, 2] {
            let e = lambert_w(C64::real(-a * tau), k).scale(1.0 / tau);
            assert!(
                sp.roots
                    .iter()
                    .any(|r| (r.s - e).abs() < 1e-9 * (1.0 + e.abs())),
                "a={a} tau={tau}: branch {k} = {e:?} missing"
            );
        }
    }
}

#[test]
fn stability_limit_is_a_tau_half_pi() {
    let opts = RootOptions::default();
    let a = 2.0;
    let lim = std::f64::consts::FRAC_PI_2 / a;
    assert!(
        scalar(a, lim * 0.99)
            .rightmost_roots(&opts)
            .unwrap()
            .spectral_abscissa()
            < 0.0
    );
    assert!(
        scalar(a, lim * 1.01)
            .rightmost_roots(&opts)
            .unwrap()
            .spectral_abscissa()
            > 0.0
    );
    let d = scalar(a, 0.3);
    let m = d.delay_margin(0, d.omega_bound()).unwrap().unwrap();
    assert!((m.delay_s - lim).abs() < 1e-10, "{m:?}");
    assert!((m.omega_rad_s - a).abs() < 1e-10, "{m:?}");
    // at the margin, i omega is a root
    let at = scalar(a, m.delay_s);
    assert!(at.relative_residual(C64::new(0.0, m.omega_rad_s)) < 1e-12);
}

#[test]
fn n_and_2n_agree() {
    let d = scalar(1.3, 0.8);
    let s1 = d
        .rightmost_roots(&RootOptions {
            nodes: 16,
            ..RootOptions::default()
        })
        .unwrap();
    let s2 = d
        .rightmost_roots(&RootOptions {
            nodes: 32,
            ..RootOptions::default()
        })
        .unwrap();
    for (a, b) in s1.roots.iter().zip(&s2.roots).take(4) {
        assert!((a.s - b.s).abs() < 1e-10, "{:?} vs {:?}", a.s, b.s);
    }
    // collocation estimate itself is spectrally accurate for the rightmost root
    let est = s2.roots[0].collocation_estimate;
    assert!((est - s2.roots[0].s).abs() < 1e-8, "{est:?}");
}

/// `x' = -a x(t - tau)`: `i a` is a root at `tau_k = (pi/2 + 2 pi k)/a` for every `k >= 0`, so the
/// crossings around a delay are the repeats of the one crossing, not only its smallest delay.
#[test]
fn crossings_around_a_delay_count_the_repeats() {
    use std::f64::consts::PI;
    let a = 1.7;
    let tau_k = |k: f64| (0.5 * PI + 2.0 * PI * k) / a;
    let d = scalar(a, 0.3);
    let w = d.omega_bound();
    for (tau, below, above) in [
        (0.1, None, Some(tau_k(0.0))),
        (
            0.5 * (tau_k(0.0) + tau_k(1.0)),
            Some(tau_k(0.0)),
            Some(tau_k(1.0)),
        ),
        (
            0.5 * (tau_k(3.0) + tau_k(4.0)),
            Some(tau_k(3.0)),
            Some(tau_k(4.0)),
        ),
    ] {
        let (b, c) = d.crossings_around(0, w, tau).unwrap();
        let close = |x: Option<f64>, y: Option<f64>| match (x, y) {
            (Some(x), Some(y)) => (x - y).abs() < 1e-9,
            (None, None) => true,
            _ => false,
        };
        assert!(close(b, below) && close(c, above), "tau {tau}: {b:?} {c:?}");
    }
    // At a crossing (to rounding), it is one end of the pair, and the pair is one period long.
    let (b, c) = d.crossings_around(0, w, tau_k(2.0)).unwrap();
    let (b, c) = (b.unwrap(), c.unwrap());
    assert!((c - b - 2.0 * PI / a).abs() < 1e-9, "{b} {c}");
    assert!(
        (b - tau_k(2.0)).abs() < 1e-9 || (c - tau_k(2.0)).abs() < 1e-9,
        "{b} {c}"
    );
}
