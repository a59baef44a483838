//! Test helpers: a complex Lambert W and a fixed-step simulator for linear DDEs.
#![allow(
    dead_code,
    clippy::needless_range_loop,
    reason = "shared test helpers: each test binary uses a part; matrices read clearer with indices"
)]

pub mod worked;

use tautline_stability::{C64, LinearDde};

/// Branch `k` of the Lambert W function by Halley's iteration (Corless et al. 1996 starting guesses).
pub fn lambert_w(z: C64, k: i32) -> C64 {
    let two_pi_k = C64::new(0.0, 2.0 * std::f64::consts::PI * f64::from(k));
    let mut w = if k == 0 && (z.abs() < 1.0 || (z + C64::real((-1.0f64).exp())).abs() < 0.3) {
        // series about the branch point -1/e, or small |z|
        if z.abs() < 0.3 {
            z
        } else {
            let p = (C64::real(2.0) * (z * std::f64::consts::E + C64::ONE))
                .ln()
                .scale(0.5)
                .exp();
            C64::real(-1.0) + p - p * p * (1.0 / 3.0)
        }
    } else {
        let l1 = z.ln() + two_pi_k;
        l1 - l1.ln()
    };
    for _ in 0..100 {
        let ew = w.exp();
        let f = w * ew - z;
        let wp1 = w + C64::ONE;
        let denom = ew * wp1 - (w + C64::real(2.0)) * f / (wp1 * 2.0);
        let step = f / denom;
        w -= step;
        if step.abs() < 1e-15 * (1.0 + w.abs()) {
            break;
        }
    }
    w
}

/// RK4 with step `h` for `z' = A0 z + sum A_k z(t - tau_k)`, zero history for `t < 0`, `z(0) = z0`;
/// every delay must be a multiple of `h`. Delayed values at half steps by linear interpolation.
/// Returns the state norm at every step.
pub fn simulate(dde: &LinearDde, z0: &[f64], h: f64, steps: usize) -> Vec<f64> {
    let n = dde.dim();
    let lags: Vec<usize> = dde
        .delays
        .iter()
        .map(|&t| {
            let m = (t / h).round();
            assert!(
                (m * h - t).abs() < 1e-9 * t.max(1.0),
                "delay {t} not a multiple of {h}"
            );
            m as usize
        })
        .collect();
    let mut hist: Vec<Vec<f64>> = vec![z0.to_vec()];
    let at = |hist: &Vec<Vec<f64>>, idx: isize| -> Vec<f64> {
        if idx < 0 {
            vec![0.0; n]
        } else {
            hist[idx as usize].clone()
        }
    };
    let rhs = |z: &[f64], delayed: &[Vec<f64>]| -> Vec<f64> {
        let mut out = vec![0.0; n];
        for i in 0..n {
            let mut v = 0.0;
            for j in 0..n {
                v += dde.a[0][(i, j)] * z[j];
                for (k, d) in delayed.iter().enumerate() {
                    v += dde.a[k + 1][(i, j)] * d[j];
                }
            }
            out[i] = v;
        }
        out
    };
    let mut norms = vec![z0.iter().map(|v| v * v).sum::<f64>().sqrt()];
    for step in 0..steps {
        let ni = step as isize;
        let z = hist[step].clone();
        let d0: Vec<Vec<f64>> = lags.iter().map(|&m| at(&hist, ni - m as isize)).collect();
        let d1: Vec<Vec<f64>> = lags
            .iter()
            .map(|&m| {
                if m == 0 {
                    vec![f64::NAN; n] // replaced below
                } else {
                    let a = at(&hist, ni - m as isize);
                    let b = at(&hist, ni - m as isize + 1);
                    a.iter().zip(&b).map(|(x, y)| 0.5 * (x + y)).collect()
                }
            })
            .collect();
        let d2: Vec<Vec<f64>> = lags
            .iter()
            .map(|&m| {
                if m == 0 {
                    vec![f64::NAN; n]
                } else {
                    at(&hist, ni - m as isize + 1)
                }
            })
            .collect();
        let fix = |d: &Vec<Vec<f64>>, cur: &[f64]| -> Vec<Vec<f64>> {
            d.iter()
                .zip(&lags)
                .map(|(v, &m)| if m == 0 { cur.to_vec() } else { v.clone() })
                .collect()
        };
        let k1 = rhs(&z, &fix(&d0, &z));
        let z2: Vec<f64> = (0..n).map(|i| z[i] + 0.5 * h * k1[i]).collect();
        let k2 = rhs(&z2, &fix(&d1, &z2));
        let z3: Vec<f64> = (0..n).map(|i| z[i] + 0.5 * h * k2[i]).collect();
        let k3 = rhs(&z3, &fix(&d1, &z3));
        let z4: Vec<f64> = (0..n).map(|i| z[i] + h * k3[i]).collect();
        let k4 = rhs(&z4, &fix(&d2, &z4));
        let zn: Vec<f64> = (0..n)
            .map(|i| z[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
            .collect();
        norms.push(zn.iter().map(|v| v * v).sum::<f64>().sqrt());
        hist.push(zn);
    }
    norms
}

/// Growth rate of `norms` (sampled every `h`) after step `start`: least-squares slope of
/// `ln(norm)` at the local maxima when there are at least 4 (oscillatory dominant mode: the peaks of
/// `e^{sigma t} p(t)` with `p` periodic grow exactly like `e^{sigma t}`), else of all samples.
pub fn growth_rate(norms: &[f64], h: f64, start: usize) -> f64 {
    let peaks: Vec<usize> = (start.max(1)..norms.len() - 1)
        .filter(|&i| norms[i] > norms[i - 1] && norms[i] >= norms[i + 1])
        .collect();
    let idx: Vec<usize> = if peaks.len() >= 4 {
        peaks
    } else {
        (start..norms.len()).collect()
    };
    let n = idx.len() as f64;
    let (mut st, mut sy, mut stt, mut sty) = (0.0, 0.0, 0.0, 0.0);
    for &i in &idx {
        let t = i as f64 * h;
        let y = norms[i].ln();
        st += t;
        sy += y;
        stt += t * t;
        sty += t * y;
    }
    (n * sty - st * sy) / (n * stt - st * st)
}
