//! Readings of a step response `y(t)` (the UAV-end tension change of the transmission bench, from
//! `y(0) = 0` to a final value `y_f`): the crossing times a tension rig would report, the
//! overshoot and the ringing about `y_f`, and how far a first-order-plus-dead-time model is from
//! the record. docs/math.md ch. 11 s.4 says which of them the report reads and why.

use serde::Serialize;

/// The first time `y` reaches `fraction y_f` (linear between samples), NaN if it never does.
pub fn crossing(series: &[(f64, f64)], fraction: f64, final_value: f64) -> f64 {
    let target = fraction * final_value;
    for w in series.windows(2) {
        let (a, b) = (w[0], w[1]);
        if (a.1 - target) * (b.1 - target) <= 0.0 && b.1 != a.1 {
            return a.0 + (target - a.1) / (b.1 - a.1) * (b.0 - a.0);
        }
    }
    f64::NAN
}

/// The ringing of a step response about its final value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ringing {
    /// The largest value over the step (`max y / step`): above 1 the response overshoots.
    pub peak_over_step: f64,
    /// The least value after the first peak, over the step: negative when the far end's tension
    /// falls below its value before the step.
    pub low_after_front_over_step: f64,
    /// Mean time between successive upward crossings of the final value over the first
    /// [`RINGING_CYCLES`] cycles (s); NaN with fewer than two crossings.
    pub period_s: f64,
    /// Damping ratio `zeta = delta / sqrt(4 pi^2 + delta^2)` from the logarithmic decrement
    /// `delta` of the cycles' peak excursions above the final value; NaN with fewer than two
    /// cycles or a non-decaying ringing.
    pub damping_ratio: f64,
}

/// The cycles of the ringing that [`ringing`] reads: the first ones, before the slow sag modes
/// and the record's end blur them.
pub const RINGING_CYCLES: usize = 6;

/// The ringing of `series` (time, value) about `final_value`, relative to `step`: a cycle runs
/// from one upward crossing of the final value to the next, its excursion is its largest
/// `y - y_f`.
pub fn ringing(series: &[(f64, f64)], step: f64, final_value: f64) -> Ringing {
    let peak = series.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    // The first peak: the first sample after which the response falls.
    let first_peak = series
        .windows(2)
        .position(|w| w[1].1 < w[0].1 && w[0].1 > final_value)
        .unwrap_or(series.len().saturating_sub(1));
    let low = series[first_peak.min(series.len().saturating_sub(1))..]
        .iter()
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min);
    let mut ups = Vec::with_capacity(RINGING_CYCLES + 1);
    for w in series.windows(2) {
        let (a, b) = (w[0].1 - final_value, w[1].1 - final_value);
        if a < 0.0 && b >= 0.0 {
            ups.push(w[0].0 + (-a) / (b - a) * (w[1].0 - w[0].0));
            if ups.len() > RINGING_CYCLES {
                break;
            }
        }
    }
    let period = if ups.len() >= 2 {
        (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64
    } else {
        f64::NAN
    };
    let excursions: Vec<f64> = ups
        .windows(2)
        .map(|c| {
            series
                .iter()
                .filter(|p| p.0 >= c[0] && p.0 <= c[1])
                .map(|p| p.1 - final_value)
                .fold(0.0, f64::max)
        })
        .collect();
    let damping = match (excursions.first(), excursions.last()) {
        (Some(&a), Some(&b)) if excursions.len() >= 2 && a > 0.0 && b > 0.0 && a > b => {
            let delta = (a / b).ln() / (excursions.len() - 1) as f64;
            delta / (4.0 * std::f64::consts::PI.powi(2) + delta * delta).sqrt()
        }
        _ => f64::NAN,
    };
    Ringing {
        peak_over_step: peak / step,
        low_after_front_over_step: low / step,
        period_s: period,
        damping_ratio: damping,
    }
}

/// How far the first-order-plus-dead-time model `K s (1 - exp(-(t - theta) / T))` (zero before
/// `theta`) is from `series` over the whole record: the root-mean-square and the largest
/// absolute difference, each over the final change `|y_f|` (so 0.1 is 10 % of the step's effect).
pub fn fopdt_error(
    series: &[(f64, f64)],
    final_value: f64,
    time_constant_s: f64,
    dead_time_s: f64,
) -> (f64, f64) {
    let model = |t: f64| {
        if t <= dead_time_s {
            0.0
        } else {
            final_value * (1.0 - (-(t - dead_time_s) / time_constant_s).exp())
        }
    };
    let (mut sq, mut max) = (0.0, 0.0_f64);
    for &(t, y) in series {
        let e = y - model(t);
        sq += e * e;
        max = max.max(e.abs());
    }
    let scale = final_value.abs();
    (
        (sq / series.len().max(1) as f64).sqrt() / scale,
        max / scale,
    )
}

/// The root `beta` in `(0, pi / 2)` of `beta tan beta = ratio` (`ratio` = the rod's mass over
/// the mass at its free end, > 0): the fundamental `omega = beta c / L` of an elastic rod fixed
/// at one end with a point mass at the other (`ratio -> inf`: `pi / 2`, the bare quarter wave;
/// `ratio -> 0`: `sqrt(ratio)`, the spring-mass `sqrt(EA / (M L))`). NaN for a ratio that is not
/// finite and > 0.
pub fn loaded_rod_beta(ratio: f64) -> f64 {
    if !(ratio.is_finite() && ratio > 0.0) {
        return f64::NAN;
    }
    // beta tan beta rises from 0 to infinity on (0, pi / 2): bisection to the last bit.
    let (mut lo, mut hi) = (0.0, std::f64::consts::FRAC_PI_2);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if mid * mid.tan() < ratio {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A band-limited test input: the multisine `sum_k cos(2 pi k f0 t + phi_k) / K` over the
/// harmonics `k = k_lo..=k_hi` of `f0`, with Schroeder's phases `phi_k = -pi k (k - 1) / K`
/// (a low crest factor; M. R. Schroeder, "Synthesis of low-peak-factor signals and binary
/// sequences with low autocorrelation", IEEE Trans. Inf. Theory 16(1), 1970), faded in over
/// `ramp_s` by a raised cosine. Its magnitude never exceeds 1; it repeats every `1 / f0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Multisine {
    /// Fundamental `f0` (Hz).
    pub f0_hz: f64,
    /// Lowest harmonic.
    pub k_lo: usize,
    /// Highest harmonic.
    pub k_hi: usize,
    /// Fade-in time (s).
    pub ramp_s: f64,
}

impl Multisine {
    /// The value at `t` (s), in `[-1, 1]`.
    pub fn value(&self, t: f64) -> f64 {
        let kk = (self.k_hi + 1 - self.k_lo) as f64;
        let mut sum = 0.0;
        for k in self.k_lo..=self.k_hi {
            let kf = k as f64;
            let phase = -std::f64::consts::PI * kf * (kf - 1.0) / kk;
            sum += (2.0 * std::f64::consts::PI * kf * self.f0_hz * t + phase).cos();
        }
        let fade = if t >= self.ramp_s {
            1.0
        } else {
            0.5 * (1.0 - (std::f64::consts::PI * t.max(0.0) / self.ramp_s).cos())
        };
        fade * sum / kk
    }
}

/// The lag (s) at which the cross-correlation `R(l) = sum_i x_i y_(i+l)` of the mean-removed
/// records peaks, for lags `-max_lag..=max_lag` samples of `dt_s`, refined by the parabola through
/// the peak and its neighbours: the delay a rig with sensors at both ends reads from `x` (the
/// near end) to `y` (the far end). `y` holds `max_lag` samples more than `x` at each side:
/// `y[j]` is at the time of `x[j - max_lag]`, so every lag sums over all of `x`. NaN when the
/// records are too short, constant or not finite, or the peak is at an end of the lag range.
pub fn xcorr_lag(x: &[f64], y: &[f64], dt_s: f64, max_lag: usize) -> f64 {
    if x.len() < 2 || y.len() != x.len() + 2 * max_lag {
        return f64::NAN;
    }
    let mean = |a: &[f64]| a.iter().sum::<f64>() / a.len() as f64;
    let (mx, my) = (mean(x), mean(y));
    let r: Vec<f64> = (0..=2 * max_lag)
        .map(|o| {
            x.iter()
                .zip(&y[o..o + x.len()])
                .map(|(a, b)| (a - mx) * (b - my))
                .sum::<f64>()
        })
        .collect();
    let Some((best, _)) = r
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.total_cmp(b.1))
    else {
        return f64::NAN;
    };
    if best == 0 || best == 2 * max_lag || r[best] <= 0.0 {
        return f64::NAN;
    }
    let (a, b, c) = (r[best - 1], r[best], r[best + 1]);
    let den = a - 2.0 * b + c;
    let frac = if den < 0.0 { 0.5 * (a - c) / den } else { 0.0 };
    (best as f64 - max_lag as f64 + frac) * dt_s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    /// A test problem with its exact readings: the unit step response of a second-order system,
    /// `y = 1 - exp(-zeta w t) (cos(wd t) + zeta / sqrt(1 - zeta^2) sin(wd t))`, `wd = w sqrt(1 -
    /// zeta^2)`: peak `1 + exp(-pi zeta / sqrt(1 - zeta^2))`, period `2 pi / wd`, and the
    /// decrement of its excursions gives `zeta` back.
    fn second_order(zeta: f64, w: f64, dt: f64, t_end: f64) -> Vec<(f64, f64)> {
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let r = zeta / (1.0 - zeta * zeta).sqrt();
        (0..=(t_end / dt) as usize)
            .map(|k| {
                let t = k as f64 * dt;
                (
                    t,
                    1.0 - (-zeta * w * t).exp() * ((wd * t).cos() + r * (wd * t).sin()),
                )
            })
            .collect()
    }

    #[test]
    fn a_second_order_step_gives_its_exact_peak_period_and_damping() {
        let (zeta, w) = (0.05, 2.0 * PI / 0.028);
        let s = second_order(zeta, w, 1e-6, 0.5);
        let r = ringing(&s, 1.0, 1.0);
        let peak = 1.0 + (-PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        // Sampled at 1 us against a 28 ms period: the peak within 1e-6 of its value, the period
        // within 1e-6 relative (linear crossings), zeta within 1e-3 relative.
        assert!((r.peak_over_step - peak).abs() < 1e-6, "{r:?}");
        let wd = w * (1.0 - zeta * zeta).sqrt();
        assert!((r.period_s / (2.0 * PI / wd) - 1.0).abs() < 1e-6, "{r:?}");
        assert!((r.damping_ratio / zeta - 1.0).abs() < 1e-3, "{r:?}");
        // The least value after the first peak is the first trough, 1 - exp(-2 pi zeta / ...).
        let trough = 1.0 - (-2.0 * PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        assert!((r.low_after_front_over_step - trough).abs() < 1e-6, "{r:?}");
        // Crossing 50 %: y(t) = 0.5 solved by bisection.
        let y = |t: f64| {
            let r = zeta / (1.0 - zeta * zeta).sqrt();
            1.0 - (-zeta * w * t).exp() * ((wd * t).cos() + r * (wd * t).sin())
        };
        let (mut lo, mut hi) = (0.0, 0.014);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if y(mid) < 0.5 { lo = mid } else { hi = mid }
        }
        assert!((crossing(&s, 0.5, 1.0) - lo).abs() < 1e-9);
    }

    #[test]
    fn the_loaded_rod_root_solves_its_equation_and_meets_both_limits() {
        for r in [1e-6, 0.01, 1.0, 2.5, 6.25, 1e3, 1e5] {
            let b = loaded_rod_beta(r);
            assert!(b > 0.0 && b < FRAC_PI_2);
            assert!((b * b.tan() / r - 1.0).abs() < 1e-9, "ratio {r}: beta {b}");
        }
        assert!((loaded_rod_beta(1e-8) / 1e-4 - 1.0).abs() < 1e-8);
        assert!((loaded_rod_beta(1e12) - FRAC_PI_2).abs() < 1e-11);
        assert!(loaded_rod_beta(0.0).is_nan() && loaded_rod_beta(f64::NAN).is_nan());
    }

    #[test]
    fn a_first_order_record_fits_its_own_model_and_a_ringing_one_does_not() {
        let (k, tc, th) = (2.0, 0.01, 0.003);
        let s: Vec<(f64, f64)> = (0..=2000)
            .map(|i| {
                let t = i as f64 * 1e-4;
                (
                    t,
                    if t <= th {
                        0.0
                    } else {
                        k * (1.0 - (-(t - th) / tc).exp())
                    },
                )
            })
            .collect();
        let (rms, max) = fopdt_error(&s, k, tc, th);
        assert!(rms < 1e-15 && max < 1e-15, "{rms} {max}");
        let r = ringing(&s, k, k);
        assert!(r.peak_over_step <= 1.0 && r.period_s.is_nan() && r.damping_ratio.is_nan());
        // The lightly damped record against a first-order model of its rise: off by tens of %.
        let ring = second_order(0.05, 2.0 * PI / 0.028, 1e-5, 0.5);
        let (rms, max) = fopdt_error(&ring, 1.0, 0.003, 0.002);
        assert!(rms > 0.1 && max > 0.5, "{rms} {max}");
    }

    #[test]
    fn the_multisine_is_bounded_periodic_and_faded_in() {
        let m = Multisine {
            f0_hz: 0.2,
            k_lo: 1,
            k_hi: 25,
            ramp_s: 1.0,
        };
        let peak = (0..50_000)
            .map(|j| m.value(j as f64 * 1e-4).abs())
            .fold(0.0, f64::max);
        assert!(peak <= 1.0 && peak > 0.2, "peak {peak}");
        assert_eq!(m.value(0.0), 0.0);
        for t in [1.3, 2.71, 4.0] {
            assert!(
                (m.value(t) - m.value(t + 5.0)).abs() < 1e-12,
                "period at {t}"
            );
        }
    }

    #[test]
    fn the_cross_correlation_recovers_a_known_fractional_delay() {
        // y is x delayed by 7.3 samples of 0.25 ms (1.825 ms): the band-limited multisine
        // evaluated at shifted times, so the delay is exact.
        let m = Multisine {
            f0_hz: 0.2,
            k_lo: 1,
            k_hi: 25,
            ramp_s: 1.0,
        };
        let (dt, lag, max_lag, n) = (2.5e-4, 7.3, 400, 20_000);
        // From t = 10 s, past the fade-in.
        let at = |j: f64| m.value(10.0 + j * dt);
        let x: Vec<f64> = (0..n).map(|j| at(j as f64)).collect();
        let y: Vec<f64> = (0..n + 2 * max_lag)
            .map(|j| at(j as f64 - max_lag as f64 - lag))
            .collect();
        let got = xcorr_lag(&x, &y, dt, max_lag);
        // The parabola's bias on a 5 Hz band sampled at 4 kHz is far below a sample.
        assert!(
            (got - lag * dt).abs() < 0.02 * dt,
            "got {got}, want {}",
            lag * dt
        );
        // A negative delay is read as one, and bad records give NaN.
        let y_ahead: Vec<f64> = (0..n + 2 * max_lag)
            .map(|j| at(j as f64 - max_lag as f64 + 3.0))
            .collect();
        assert!((xcorr_lag(&x, &y_ahead, dt, max_lag) + 3.0 * dt).abs() < 0.02 * dt);
        assert!(xcorr_lag(&x, &y[1..], dt, max_lag).is_nan());
        assert!(xcorr_lag(&vec![1.0; n], &vec![1.0; n + 2 * max_lag], dt, max_lag).is_nan());
    }
}
