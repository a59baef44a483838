//! The nominal loop's stability with the coupling `g` frozen at each value of a range.
//!
//! The nominal verdict freezes `g(t)` at its offset `g0`; Assumption 5 only bounds it,
//! `g in [g_lo, g_hi]`. A loop stable at `g0` may lose stability elsewhere in that range. A frozen-g
//! scan does not certify the time-varying loop (a loop stable for every frozen g can still be
//! destabilised by a varying one); it shows where the nominal verdict already fails.

use serde::Serialize;

use crate::dde::RootOptions;
use crate::error::StabilityError;
use crate::loops::LinearLoop;
use crate::report::spectral_abscissa;

/// The spectral abscissa on an even grid of frozen `g`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrozenGScan {
    /// `[g, spectral abscissa (1/s)]` for each grid point, `g` increasing.
    pub abscissa: Vec<[f64; 2]>,
    /// Whether every grid point is exponentially stable (abscissa < 0).
    pub stable_everywhere: bool,
    /// The stretch of grid points around the loop's own `g0` that are stable, `[lo, hi]` (the
    /// outermost stable grid points of it); `None` when the grid point nearest `g0` is unstable.
    pub stable_range: Option<[f64; 2]>,
}

/// Scans `lp` with `g` frozen at `points` (>= 2) even steps over `[g_lo, g_hi]` (`0 < g_lo <=
/// g_hi`), every other input held.
///
/// # Errors
/// [`StabilityError::InvalidParameter`] for a bad range or count; root computation failures.
pub fn frozen_g_scan(
    lp: &LinearLoop,
    g_lo: f64,
    g_hi: f64,
    points: usize,
    opts: &RootOptions,
) -> Result<FrozenGScan, StabilityError> {
    if !(g_lo > 0.0 && g_hi >= g_lo && g_hi.is_finite()) {
        return Err(StabilityError::InvalidParameter {
            field: if g_lo > 0.0 { "g_hi" } else { "g_lo" },
            value: if g_lo > 0.0 { g_hi } else { g_lo },
            reason: "the frozen-g range must satisfy 0 < g_lo <= g_hi, both finite",
        });
    }
    if points < 2 {
        return Err(StabilityError::InvalidParameter {
            field: "points",
            value: points as f64,
            reason: "a frozen-g scan needs at least 2 grid points",
        });
    }
    let mut abscissa = Vec::with_capacity(points);
    for i in 0..points {
        let g = g_lo + (g_hi - g_lo) * i as f64 / (points - 1) as f64;
        let at = LinearLoop::new(lp.controller, lp.delays, g)?;
        abscissa.push([g, spectral_abscissa(&at, opts)?]);
    }
    let stable = |i: usize| abscissa[i][1] < 0.0;
    let stable_everywhere = (0..points).all(stable);
    // The grid point nearest g0 (the first of two equally near).
    let near = (0..points)
        .min_by(|&a, &b| {
            (abscissa[a][0] - lp.g0)
                .abs()
                .total_cmp(&(abscissa[b][0] - lp.g0).abs())
        })
        .unwrap_or(0);
    let stable_range = stable(near).then(|| {
        let lo = (0..=near)
            .rev()
            .take_while(|&i| stable(i))
            .last()
            .unwrap_or(near);
        let hi = (near..points)
            .take_while(|&i| stable(i))
            .last()
            .unwrap_or(near);
        [abscissa[lo][0], abscissa[hi][0]]
    });
    Ok(FrozenGScan {
        abscissa,
        stable_everywhere,
        stable_range,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::loops::{LoopDelays, LoopGains, RcGains};

    #[test]
    fn a_loop_stable_at_g0_and_unstable_at_high_g_gives_the_stretch() {
        // An RC loop with a large loop gain: its margin shrinks as g scales the gain up.
        let lp = LinearLoop::new(
            LoopGains::Rc(RcGains {
                kp: 2.0,
                ki: 0.2,
                kd: 2.0,
                k1: 1.0,
                k2: 0.01,
            }),
            LoopDelays {
                tau_s: 0.3,
                tau_max_s: 0.6,
            },
            1.0,
        )
        .unwrap();
        let opts = RootOptions::default();
        let scan = frozen_g_scan(&lp, 0.2, 5.0, 25, &opts).unwrap();
        assert_eq!(scan.abscissa.len(), 25);
        assert!((scan.abscissa[0][0] - 0.2).abs() < 1e-15);
        assert!((scan.abscissa[24][0] - 5.0).abs() < 1e-15);
        // Each point agrees with a direct computation.
        for p in &scan.abscissa {
            let direct = spectral_abscissa(
                &LinearLoop::new(lp.controller, lp.delays, p[0]).unwrap(),
                &opts,
            )
            .unwrap();
            assert_eq!(p[1], direct);
        }
        let at1 = spectral_abscissa(&lp, &opts).unwrap();
        let at5 = scan.abscissa[24][1];
        assert!(at1 < 0.0, "stable at g0: {at1}");
        assert!(at5 > 0.0, "unstable at g = 5: {at5}");
        assert!(!scan.stable_everywhere);
        let [lo, hi] = scan.stable_range.unwrap();
        assert!(lo <= 1.0 && (1.0..5.0).contains(&hi), "{lo} {hi}");
    }

    #[test]
    fn bad_ranges_are_refused() {
        let lp = LinearLoop::new(
            LoopGains::Rc(RcGains {
                kp: 1.0,
                ki: 0.1,
                kd: 1.0,
                k1: 1.0,
                k2: 0.01,
            }),
            LoopDelays {
                tau_s: 0.1,
                tau_max_s: 0.2,
            },
            1.0,
        )
        .unwrap();
        let opts = RootOptions::default();
        assert!(frozen_g_scan(&lp, 0.0, 1.0, 5, &opts).is_err());
        assert!(frozen_g_scan(&lp, 1.2, 0.8, 5, &opts).is_err());
        assert!(frozen_g_scan(&lp, 0.8, 1.2, 1, &opts).is_err());
    }
}
