//! The argument-principle count agrees with the collocation + Newton roots: for random gains of
//! both controllers at both scenario delay pairs, the number of roots right of each test line equals
//! the number of refined roots there (lines within 1e-6 of a root are skipped).

mod common;

use common::worked::DELAYS;
use tautline_stability::{
    LinearLoop, LoopDelays, LoopGains, RcGains, RootOptions, RtdcGains, abscissa_by_count,
    roots_right_of,
};

fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6_364_136_223_846_793_005)
        .wrapping_add(1_442_695_040_888_963_407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

fn gains(kind: usize, st: &mut u64) -> LoopGains {
    // Log-uniform over the tuner's boxes (small gains matter), with some exact zeros.
    let mut g = |hi: f64| {
        let r = lcg(st);
        if r < 0.05 {
            0.0
        } else {
            hi * 10f64.powf(-4.0 * lcg(st))
        }
    };
    if kind == 0 {
        LoopGains::Rtdc(RtdcGains {
            alpha: g(100.0),
            beta: g(100.0),
            gamma: g(100.0),
            k: g(1000.0),
        })
    } else {
        LoopGains::Rc(RcGains {
            kp: g(100.0),
            ki: g(100.0),
            kd: g(100.0),
            k1: g(100.0),
            k2: g(1.0),
        })
    }
}

#[test]
fn count_matches_the_refined_roots() {
    let mut st = 617u64;
    let opts = RootOptions {
        nodes: 24,
        max_roots: 16,
        ..RootOptions::default()
    };
    let (mut compared, mut inconclusive, mut bisected) = (0usize, 0usize, 0usize);
    for &(tau, tau_max) in &[(0.1, 0.2), (0.5, 1.0)] {
        for kind in 0..2 {
            for _ in 0..60 {
                let c = gains(kind, &mut st);
                let Ok(lp) = LinearLoop::new(
                    c,
                    LoopDelays {
                        tau_s: tau,
                        tau_max_s: tau_max,
                    },
                    1.0,
                ) else {
                    continue;
                };
                let Ok(spec) = lp.dde().and_then(|d| d.rightmost_roots(&opts)) else {
                    continue;
                };
                let roots: Vec<f64> = spec.roots.iter().map(|r| r.s.re).collect();
                // Only lines right of the 16th root are covered by the refined set.
                let floor = if roots.len() == opts.max_roots {
                    roots[roots.len() - 1]
                } else {
                    f64::NEG_INFINITY
                };
                // The located abscissa matches the refined one (for loops violating -0.1).
                if let (Some(&a), Some(b)) = (roots.first(), abscissa_by_count(&lp, -0.1, 1e-7))
                    && a > -0.1 + 1e-6
                {
                    assert!(
                        b >= a - 1e-8 * (1.0 + a.abs()) && b - a <= 1e-7 + 1e-8 * (1.0 + a.abs()),
                        "{c:?}: located {b}, refined {a}"
                    );
                    bisected += 1;
                }
                for sigma in [-0.1, 0.05, 0.5, -1.0, -5.0] {
                    if sigma <= floor || roots.iter().any(|r| (r - sigma).abs() < 1e-6) {
                        continue;
                    }
                    let want = roots.iter().filter(|&&r| r > sigma).count();
                    match roots_right_of(&lp, sigma) {
                        Some(n) => {
                            // A zero gain leaves a multiple root at 0, which the refined set lists
                            // once: there only the verdict (any root right of the line) is compared.
                            let degenerate = match c {
                                LoopGains::Rtdc(g) => {
                                    [g.alpha, g.beta, g.gamma, g.k].contains(&0.0)
                                }
                                LoopGains::Rc(g) => [g.kp, g.ki, g.kd, g.k1].contains(&0.0),
                            };
                            if degenerate {
                                assert_eq!(
                                    n == 0,
                                    want == 0,
                                    "{c:?} tau {tau} sigma {sigma}: {roots:?}"
                                );
                            } else {
                                assert_eq!(
                                    n, want,
                                    "{c:?} tau {tau} sigma {sigma}: roots {roots:?}"
                                );
                            }
                            compared += 1;
                        }
                        None => inconclusive += 1,
                    }
                }
            }
        }
    }
    assert!(compared > 300, "only {compared} comparisons");
    assert!(bisected > 30, "only {bisected} bisections");
    assert!(
        inconclusive * 20 < compared,
        "{inconclusive} inconclusive of {compared}"
    );
}

#[test]
fn a_pole_of_the_delay_free_part_on_the_line_is_inconclusive() {
    let lp = LinearLoop::new(
        LoopGains::Rtdc(RtdcGains {
            alpha: 1.0,
            beta: 0.2,
            gamma: 0.1,
            k: 2.0,
        }),
        DELAYS,
        1.0,
    )
    .unwrap();
    assert_eq!(roots_right_of(&lp, -0.1), None);
    assert_eq!(roots_right_of(&lp, f64::NAN), None);
}
