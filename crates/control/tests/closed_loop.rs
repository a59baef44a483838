//! The closed loop against theory: the lambda-dot identity (9)/(13), the RC/RTDC equivalences of
//! reading.md s.4, the continuous vs sampled-data models, and the tau -> 0, K -> infinity limits.

mod common;

use common::*;
use tautline_control::{ControllerSpec, EvalOptions, Evaluator, Rtdc, RunEnd};
use tautline_dynamics::{Recorder, SimSpec, ZeroHistory};

/// Recomputes lambda (8) from recorded states, differentiates it with a 5-point stencil, and
/// compares with the paper's lambda-dot (13) (= (9) with u' = -gamma u + K lambda), with
/// omega = x_d'' - d(t) - f(x') (x_d constant) and the true f, g, d.
#[test]
fn lambda_dot_matches_the_papers_expression() {
    let s = table2_with(unlimited);
    let ev = evaluator(&s);
    let (alpha, beta, gamma, k) = (2.0, 0.5, 0.8, 40.0);
    let spec = rtdc([alpha, beta, gamma, k]);
    let ControllerSpec::Rtdc(p) = spec else {
        unreachable!()
    };
    let ctrl = Rtdc::new(p, 0.0, ev.limit(), s.time.step_s);
    let mut ws = ev.workspace();
    let mut rec = Recorder::<2, 2>::with_capacity(s.n_steps() + 1);
    let out = ev.run_with(&mut ws, &ctrl, &mut rec);
    let n = rec.samples.len();
    assert!(n > 3000, "run too short to test: {out:?}");
    let h = s.time.step_s;
    let (tau_steps, tau_max_steps) = (500usize, 1000usize);
    let lam: Vec<f64> = rec
        .samples
        .iter()
        .map(|q| ctrl.lambda(&q.y, q.xc[0], q.xc[1], q.w))
        .collect();
    let (g, d) = (ev.plant().coupling(), ev.plant().disturbance());
    let (mut worst, mut scale, mut checked) = (0.0f64, 0.0f64, 0usize);
    let mut worst_e0 = 0.0f64;
    let e0 = -s.initial.x0_m;
    for i in 2..n - 2 {
        let t = i as f64 * h;
        // Skip the nodes next to the breakpoints (multiples of tau = 0.5 s), where lambda'' jumps.
        if (0..=20).any(|j| (i as i64 - (j * tau_steps) as i64).abs() <= 3) {
            continue;
        }
        let fd = (-lam[i + 2] + 8.0 * lam[i + 1] - 8.0 * lam[i - 1] + lam[i - 2]) / (12.0 * h);
        let q = &rec.samples[i];
        let (x, v, int_e, u, w) = (q.y[0], q.y[1], q.xc[0], q.xc[1], q.w);
        let e = -x;
        let u_tau = q.u_applied;
        assert_eq!(
            u_tau,
            if i >= tau_steps {
                rec.samples[i - tau_steps].u_cmd
            } else {
                0.0
            }
        );
        let u_tau_max = if i >= tau_max_steps {
            rec.samples[i - tau_max_steps].u_cmd
        } else {
            0.0
        };
        let (gt, dt) = (g.value(t), d.value(t));
        let omega = -dt - ev.plant().drag_accel(v);
        let l = lam[i];
        let paper =
            omega + gt * (u_tau_max - u_tau) - k * l + alpha * l + (beta - alpha * alpha) * e
                - alpha * beta * int_e
                + alpha * gamma * w
                + alpha * u
                + (gamma - gt) * u_tau_max;
        worst = worst.max((fd - paper).abs());
        // The printed omega of (9) and (13) also carries a `beta e(0)` term: with it the identity
        // fails by |beta e(0)|, so it must be absent (or cancel) for (8) as defined.
        worst_e0 = worst_e0.max((fd - (paper - beta * e0)).abs());
        scale = scale.max(paper.abs());
        checked += 1;
    }
    assert!(checked as f64 > 0.9 * n as f64, "checked {checked} of {n}");
    // 5-point stencil error h^4/30 |lambda^(5)| with rates ~ gamma + K = 41 1/s: ~1e-7 relative.
    assert!(
        worst < 1e-6 * scale.max(1.0),
        "worst {worst:e}, scale {scale}"
    );
    assert!(worst_e0 > 0.9 * beta * e0.abs(), "{worst_e0}");
}

/// reading.md s.4: RC contains "RTDC without the W term": with gamma = 0, RTDC is
/// u' = -K u + K (e' + alpha e + beta I), which is RC with K2 = 1/K, K1 Kd = 1, K1 Kp = alpha,
/// K1 Ki = beta, for any split of K1; and for any gamma, RTDC with W removed is RC with
/// K2 = 1/(gamma + K), K1 = K/(gamma + K), Kd = 1, Kp = alpha, Ki = beta.
#[test]
fn rc_equals_rtdc_without_the_window() {
    for s in [table2(), table2_with(unlimited)] {
        let ev = evaluator(&s);
        let mut ws = ev.workspace();
        let (a, b, k) = (5.0, 1.0, 200.0);
        let base = ev.trajectory(&mut ws, &rtdc([a, b, 0.0, k]));
        for k1 in [1.0, 2.0, 0.25] {
            let r = ev.trajectory(&mut ws, &rc([a / k1, b / k1, 1.0 / k1, k1, 1.0 / k]));
            assert_eq!(r.points.len(), base.points.len());
            let dx = max_dx(&base, &r);
            assert!(dx < 1e-9, "K1 = {k1}: max |dx| = {dx:e}");
            assert!((r.metrics.fitness - base.metrics.fitness).abs() < 1e-9);
        }
        // gamma > 0: RTDC without W.
        let gamma = 3.0;
        let ControllerSpec::Rtdc(p) = rtdc([a, b, gamma, k]) else {
            unreachable!()
        };
        let no_w = Rtdc::new(p, 0.0, ev.limit(), s.time.step_s).without_window();
        // A bare recorder does not stop at the error bound: compare over the RC run's nodes.
        let mut rec = tautline_control::TraceRecorder::default();
        ev.run_with(&mut ws, &no_w, &mut rec);
        let c = gamma + k;
        let r = ev.trajectory(&mut ws, &rc([a, b, 1.0, k / c, 1.0 / c]));
        let dx = rec
            .points
            .iter()
            .zip(&r.points)
            .map(|(p, q)| (p.x_m - q.x_m).abs())
            .fold(0.0, f64::max);
        assert!(rec.points.len() >= r.points.len());
        assert!(dx < 1e-9, "gamma = {gamma}: max |dx| = {dx:e}");
        // ... and the window does change the loop (the test above is not vacuous).
        let with_w = ev.trajectory(&mut ws, &rtdc([a, b, gamma, k]));
        assert!(max_dx(&with_w, &r) > 1e-3);
    }
}

/// The sampled-data model (zero-order hold, exact filter step) converges to the continuous one
/// at first order in the period.
#[test]
fn sampled_model_converges_to_continuous() {
    let s = table2();
    let cont = evaluator(&s);
    let mut ws = cont.workspace();
    for spec in [rtdc(RTDC_OK), rc(RC_OK)] {
        let reference = cont.trajectory(&mut ws, &spec);
        assert_eq!(reference.metrics.outcome, RunEnd::Completed);
        let mut errs = Vec::new();
        for steps in [8usize, 4, 2, 1] {
            let opts = EvalOptions {
                sampling_period_s: Some(steps as f64 * s.time.step_s),
                x0_m: None,
            };
            let ev = Evaluator::new(&s, opts).unwrap();
            let mut ws2 = ev.workspace();
            let tr = ev.trajectory(&mut ws2, &spec);
            assert_eq!(
                tr.metrics.outcome,
                RunEnd::Completed,
                "{spec:?} T = {steps} h"
            );
            errs.push(max_dx(&reference, &tr));
        }
        for w in errs.windows(2) {
            let ratio = w[0] / w[1];
            assert!(
                (1.6..2.6).contains(&ratio),
                "{spec:?}: errors {errs:?}, ratio {ratio}"
            );
        }
        // At T = h the ZOH loop is within a few cm of the continuous one (error ~ T |u'| / 2 ...).
        assert!(errs[3] < 0.05, "{spec:?}: {errs:?}");
    }
}

/// tau -> 0 and K -> infinity: RTDC with gamma = 0 tends to the algebraic PID
/// u = e' + alpha e + beta I, i.e. RC with K2 = 0, and the gap closes like 1/K. Both tend to the
/// undelayed PID loop (integrated here independently) as tau -> 0. Started at the setpoint
/// (x0 = 0, so u jumps nowhere: see `stiff_filters_are_stable_and_accurate` for the jump).
#[test]
fn large_k_and_small_tau_limits() {
    let tau = 1e-3; // one step, the shortest delay the driver accepts
    let s = table2_with(|p| {
        p.time.step_s = tau;
        p.plant.delay_s = tau;
        p.controller_knowledge.tau_max_s = 1e-3;
        p.cable.limit = tautline_model::scenario::TensionLimit::Unlimited;
        p.initial.x0_m = 0.0;
    });
    let ev = evaluator(&s);
    let mut ws = ev.workspace();
    let (a, b) = (3.0, 1.0);
    let pid = ev.trajectory(&mut ws, &rc([a, b, 1.0, 1.0, 0.0]));
    assert_eq!(pid.metrics.outcome, RunEnd::Completed);
    let mut gaps = Vec::new();
    for k in [1e3, 1e4, 1e5, 1e6] {
        let r = ev.trajectory(&mut ws, &rtdc([a, b, 0.0, k]));
        gaps.push(max_dx(&pid, &r));
    }
    for w in gaps.windows(2) {
        let ratio = w[0] / w[1];
        assert!((8.0..12.0).contains(&ratio), "gaps {gaps:?}");
    }
    // Independent reference: x'' = f(v) + g(t) u(t) + d(t), u = -v - a x + b I, I' = -x, RK4 at
    // h/10 with no delay.
    let plant = ev.plant();
    let rhs = |t: f64, z: [f64; 3]| {
        let u = -z[1] - a * z[0] + b * z[2];
        [
            z[1],
            plant.drag_accel(z[1]) + plant.coupling().value(t) * u + plant.disturbance().value(t),
            -z[0],
        ]
    };
    let hh = s.time.step_s / 10.0;
    let mut z = [s.initial.x0_m, 0.0, 0.0];
    let (mut worst, mut scale) = (0.0f64, 0.0f64);
    for n in 0..s.n_steps() * 10 {
        let t = n as f64 * hh;
        let add =
            |z: [f64; 3], k: [f64; 3], c: f64| [z[0] + c * k[0], z[1] + c * k[1], z[2] + c * k[2]];
        let k1 = rhs(t, z);
        let k2 = rhs(t + hh / 2.0, add(z, k1, hh / 2.0));
        let k3 = rhs(t + hh / 2.0, add(z, k2, hh / 2.0));
        let k4 = rhs(t + hh, add(z, k3, hh));
        for i in 0..3 {
            z[i] += hh / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        if (n + 1) % 10 == 0 {
            worst = worst.max((z[0] - pid.points[(n + 1) / 10].x_m).abs());
            scale = scale.max(z[0].abs());
        }
    }
    // The delay shifts the response by about tau: |dx| ~ tau |x'|, a few 1e-4 m here.
    assert!(scale > 0.1, "the disturbance moves the loop: {scale}");
    assert!(
        worst < 5.0 * tau * scale.max(1.0),
        "PID with tau = {tau} vs undelayed: {worst:e}"
    );
}

/// Stiff filters (gamma + K = 1100 1/s, K2 -> 0) stay stable and accurate at h = 1 ms: halving the
/// step changes the trajectory by little, and RC's filter tends to the algebraic law as K2 -> 0.
/// Started away from the setpoint, u jumps from 0 to K/(gamma+K) m(0) within 1/(gamma+K) << h
/// at t = 0: the grid resolves that jump only to O(h), so the agreement there is looser.
#[test]
fn stiff_filters_are_stable_and_accurate() {
    let stiff = [
        rtdc([5.0, 1.0, 1.0, 1000.0]),
        rtdc([5.0, 1.0, 100.0, 1000.0]),
        rc([1.0, 0.3, 1.0, 2.0, 1e-6]),
    ];
    for (x0, tol) in [(0.0, 2e-5), (1.0, 5e-4)] {
        let s = table2_with(|p| p.initial.x0_m = x0);
        let fine = table2_with(|p| {
            p.time.step_s = 0.5e-3;
            p.initial.x0_m = x0;
        });
        let (ev, evf) = (evaluator(&s), evaluator(&fine));
        let (mut ws, mut wsf) = (ev.workspace(), evf.workspace());
        for spec in &stiff {
            let a = ev.trajectory(&mut ws, spec);
            let b = evf.trajectory(&mut wsf, spec);
            let worst = a
                .points
                .iter()
                .zip(b.points.iter().step_by(2))
                .map(|(p, q)| (p.x_m - q.x_m).abs())
                .fold(0.0, f64::max);
            assert!(a.points.len() > 1000, "{spec:?}: {:?}", a.metrics);
            assert!(
                a.points
                    .iter()
                    .all(|p| p.x_m.is_finite() && p.u_cmd_m_s2.is_finite())
            );
            assert!(
                worst < tol,
                "x0 = {x0}, {spec:?}: h vs h/2 differ by {worst:e}"
            );
        }
    }
    let s = table2_with(|p| p.initial.x0_m = 0.0);
    let ev = evaluator(&s);
    let mut ws = ev.workspace();
    let alg = ev.trajectory(&mut ws, &rc([1.0, 0.3, 1.0, 2.0, 0.0]));
    let mut prev = f64::INFINITY;
    for k2 in [1e-3, 1e-4, 1e-5, 1e-6] {
        let r = ev.trajectory(&mut ws, &rc([1.0, 0.3, 1.0, 2.0, k2]));
        let gap = max_dx(&alg, &r);
        assert!(gap < prev * 0.2, "K2 = {k2}: gap {gap:e} after {prev:e}");
        prev = gap;
    }
    assert!(prev < 1e-5, "K2 = 1e-6 vs algebraic: {prev:e}");
}

/// The cable limit: the commanded input never leaves [-T_max/m, 0]; an unlimited cable lets the
/// same loop ask for a push, which the slack-time metric counts.
#[test]
fn cable_limit_is_respected_and_reported() {
    let lim = table2();
    let unl = table2_with(unlimited);
    for spec in [rtdc(RTDC_OK), rc(RC_OK), rc([3.0, 1.0, 3.0, 3.0, 0.01])] {
        let ev = evaluator(&lim);
        let mut ws = ev.workspace();
        let t = ev.trajectory(&mut ws, &spec);
        let (lo, hi) = (ev.limit().lo(), ev.limit().hi());
        assert!(
            t.points
                .iter()
                .all(|p| p.u_cmd_m_s2 >= lo && p.u_cmd_m_s2 <= hi)
        );
        assert!(t.metrics.min_tension_n >= 0.0 && t.metrics.peak_tension_n <= 150.0 + 1e-9);
        let tol_u = 1e-9 * 150.0 / lim.plant.mass_kg;
        // The trace also holds the node at which a failed run stopped; the metrics do not.
        let end = if t.metrics.outcome == RunEnd::Completed {
            t.points.len()
        } else {
            t.points.len() - 1
        };
        let slack_nodes = t.points[1..end]
            .iter()
            .filter(|p| p.u_cmd_m_s2 >= -tol_u)
            .count();
        assert!((t.metrics.time_slack_s - slack_nodes as f64 * 1e-3).abs() < 1e-9);
        let evu = evaluator(&unl);
        let mut wsu = evu.workspace();
        let tu = evu.trajectory(&mut wsu, &spec);
        if t.metrics.time_slack_s > 0.0 {
            // The limited loop hit the slack bound, so the unconstrained one asked for a push.
            assert!(tu.metrics.min_tension_n < 0.0, "{spec:?}");
        }
    }
    // The aggressive RC reaches the slack bound (the push the paper's model allows).
    let ev = evaluator(&lim);
    let mut ws = ev.workspace();
    let t = ev.trajectory(&mut ws, &rc([3.0, 1.0, 3.0, 3.0, 0.01]));
    assert!(t.metrics.time_slack_s > 0.1, "{:?}", t.metrics);
}

/// Carrying W as the driver's state agrees with the integral of the stored input.
#[test]
fn window_state_matches_the_delay_line() {
    let s = table2();
    let ev = evaluator(&s);
    let mut ws = ev.workspace();
    let t = ev.trajectory(&mut ws, &rtdc(RTDC_OK));
    let w_state = t.points.last().unwrap().w_m_s;
    let w_line = ws
        .delay_line()
        .window_integral(s.controller_knowledge.tau_max_s, &ZeroHistory);
    assert!(
        (w_state - w_line).abs() < 1e-6 * w_line.abs().max(1.0),
        "{w_state} vs {w_line}"
    );
    let _ = SimSpec::new(1e-3, 1.0, 0.5, 1.0);
}
