//! The tuned loops: metrics, stability, delay margins and frozen-g scans of each winner, the
//! Section 4 claims about them, Figures 7-9 and the root plots.

use std::fmt::{self, Write as _};

use tautline_control::ControllerKind;
use tautline_model::format::significant;
use tautline_stability::report::describe_delay_margin;

use super::{Ctx, fit, in_run_order, opt, ordered_params};
use crate::entries::TABLE2_SCENARIO;

/// A claimed amplitude counts as the same order as ours within this factor either way: the paper
/// reads it off a figure.
const SAME_ORDER_FACTOR: f64 = 3.0;

fn same_order(a: f64, b: f64) -> bool {
    a > 0.0 && b > 0.0 && (a / b).max(b / a) <= SAME_ORDER_FACTOR
}

/// The verdict on Section 4's claim that RC "fluctuates by about `paper_m` after stabilising",
/// from our RC loop's largest error over the second half (`amp_m`) and whether it settles to
/// 0.1 m at all: an error of the same order about a loop that never settles does not reproduce a
/// claim about a settled one.
fn fluctuation_verdict(amp_m: Option<f64>, paper_m: f64, settles: bool) -> &'static str {
    match amp_m {
        Some(a) if same_order(a, paper_m) && settles => "reproduced (same order)",
        Some(a) if same_order(a, paper_m) => {
            "not reproduced: of the same order, but the loop never settles to 0.1 m, so it is no \
             fluctuation after stabilising"
        }
        _ => "not reproduced",
    }
}

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    writeln!(o, "## The tuned loops (Figures 7-9, root plots)\n")?;
    writeln!(
        o,
        "| scenario.controller | parameters | fitness | from x(0)=0 | settle 0.1 m | settle 0.01 m | max abs e, 2nd half | peak T | slack | at limit | spectral abscissa | stable | delay margin |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    for (key, e) in in_run_order(s, &s.tuning) {
        let params: Vec<String> = ordered_params(key.controller, &e.best_params)
            .iter()
            .map(|(k, v)| format!("{k} = {}", significant(*v, 6)))
            .collect();
        let m = &e.metrics;
        writeln!(
            o,
            "| {key} | {} | {} | {} | {} | {} | {} | {:.1} N | {:.2} s | {:.2} s | {:.4} 1/s | {} | {} |",
            params.join(", "),
            fit(m.fitness),
            fit(e.fitness_from_rest),
            opt(m.settling_time_0p1_s, 2, "s"),
            opt(m.settling_time_0p01_s, 2, "s"),
            opt(m.steady_state_max_abs_error_m, 4, "m"),
            m.peak_tension_n,
            m.time_slack_s,
            m.time_at_limit_s,
            e.spectral_abscissa,
            if e.stable { "yes" } else { "**no**" },
            describe_delay_margin(
                e.stable,
                e.delay_margin_s,
                e.crossing_below_s,
                e.crossing_above_s,
                e.tau_s,
                4
            )
        )?;
    }
    writeln!(
        o,
        "\nDelay margin: how far the true input delay tau may grow before the linearised loop loses \
         stability (for RTDC with its window length tau_max held). For a loop stable at the true \
         delay the cell gives the delay at which a root first reaches the imaginary axis above it \
         (`crossing_above_s` in `summary.json`) and the extra delay as a share of the true one; \
         when a root also crosses below the true delay (`crossing_below_s`) the loop is stable only \
         in the window between the two. An unstable loop has no margin; its cell gives the nearest \
         crossings around the true delay, between which the loop stays unstable, and the smallest \
         delay with a root on the axis (`delay_margin_s`) when that is another one. The other columns: `from \
         x(0)=0`, the fitness of the same gains started at rest; `settle`, the time at which `|e|` \
         enters the band for good (it stays inside to the end of the run), counted only with at \
         least {}% of the horizon left after it (with 10 s: inside by 9 s), else \"not settled\"; `peak T`, the largest commanded cable tension; `slack` and `at limit`, the time the \
         commanded tension spends at or below the cable's minimum (slack) and at or above its \
         working maximum.\n",
        tautline_control::metrics::SETTLING_MIN_DWELL_FRACTION * 100.0
    )?;
    writeln!(
        o,
        "Each winner again (gains in full, in `--params` order):\n"
    )?;
    for (key, e) in in_run_order(s, &s.tuning) {
        let gains: Vec<String> = ordered_params(key.controller, &e.best_params)
            .iter()
            .map(|(_, v)| format!("{v}"))
            .collect();
        writeln!(
            o,
            "- `{key}`: `cargo run --release -p tautline-cli -- simulate --scenario {} \
             --controller {} --params {}`",
            key.scenario,
            key.controller.name(),
            gains.join(",")
        )?;
    }
    writeln!(o)?;
    let unstable: Vec<String> = in_run_order(s, &s.tuning)
        .into_iter()
        .filter(|(_, e)| !e.stable)
        .map(|(k, _)| k.to_string())
        .collect();
    if unstable.is_empty() {
        writeln!(
            o,
            "**Stability:** every tuned loop's nominal linearisation is exponentially stable.\n"
        )?;
    } else {
        writeln!(
            o,
            "**Stability:** the nominal linearised loops of {} are **not** exponentially stable: a \
             characteristic root has a non-negative real part (spectral abscissa above). A bounded \
             10 s fitness therefore does not mean a stable loop; for each, compare the fitness from \
             x(0) = 0 and the time spent slack or at the tension limit (the saturations are what the \
             linearisation leaves out).\n",
            unstable.join(", ")
        )?;
    }
    frozen_g(o, c)?;
    equivalent_pid(o, c)?;
    claims(o, c)?;
    let mut figs = Vec::new();
    for name in c.scenario_names() {
        for f in ["figure7", "figure8", "figure9"] {
            figs.push(format!("{f}-{name}"));
        }
        for k in ControllerKind::ALL {
            figs.push(format!("roots-{name}-{}", k.name()));
        }
    }
    let figs: Vec<&str> = figs.iter().map(String::as_str).collect();
    super::figures::embed(o, &figs, None)
}

/// The nominal verdicts freeze g at its offset: the scan over Assumption 5's range.
fn frozen_g(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    writeln!(
        o,
        "**Stability with g frozen over Assumption 5's range.** The verdicts above freeze the \
         coupling at g = 1; Assumption 5 only bounds it, g in [g_lo, g_hi]. Each winner's spectral \
         abscissa with g frozen on a grid of that range (a frozen-g verdict is necessary for the \
         time-varying loop, not sufficient):\n"
    )?;
    writeln!(
        o,
        "| scenario.controller | g range | abscissa at g_lo | at g_hi | largest | stable for frozen g in |\n|---|---|---|---|---|---|"
    )?;
    for (key, e) in in_run_order(s, &s.tuning) {
        let a = &e.frozen_g.abscissa;
        let (Some(first), Some(last)) = (a.first(), a.last()) else {
            continue;
        };
        let worst = a
            .iter()
            .copied()
            .max_by(|x, y| x[1].total_cmp(&y[1]))
            .unwrap_or(*first);
        writeln!(
            o,
            "| {key} | [{}, {}] | {:.4} 1/s | {:.4} 1/s | {:.4} 1/s at g = {} | {} |",
            significant(first[0], 3),
            significant(last[0], 3),
            first[1],
            last[1],
            worst[1],
            significant(worst[0], 3),
            match (e.frozen_g.stable_everywhere, e.frozen_g.stable_range) {
                (true, _) => "the whole range".to_owned(),
                (false, Some([lo, hi])) => format!(
                    "[{}, {}] only (grid step {})",
                    significant(lo, 3),
                    significant(hi, 3),
                    significant((last[0] - first[0]) / (a.len().max(2) - 1) as f64, 2)
                ),
                (false, None) => match stable_stretches(a).as_slice() {
                    [] => "none".to_owned(),
                    runs => format!(
                        "{} only, not at the nominal g",
                        runs.iter()
                            .map(|[lo, hi]| format!(
                                "[{}, {}]",
                                significant(*lo, 3),
                                significant(*hi, 3)
                            ))
                            .collect::<Vec<_>>()
                            .join(" and ")
                    ),
                },
            }
        )?;
    }
    writeln!(o)
}

/// The stretches `[lo, hi]` of grid points `[g, abscissa]` with a negative abscissa, in order.
fn stable_stretches(a: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut runs: Vec<[f64; 2]> = Vec::new();
    let mut open = false;
    for p in a {
        if p[1] < 0.0 {
            match (open, runs.last_mut()) {
                (true, Some(r)) => r[1] = p[0],
                _ => runs.push([p[0], p[0]]),
            }
            open = true;
        } else {
            open = false;
        }
    }
    runs
}

/// RTDC's low-frequency equivalent PID: why the tuned RTDC loops are slow.
fn equivalent_pid(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    let rows: Vec<String> = in_run_order(s, &s.tuning)
        .into_iter()
        .filter_map(|(key, e)| {
            let q = e.equivalent_pid?;
            let t = e.equivalent_pid_taylor?;
            let g0 = c.scenario(&key.scenario)?.coupling.offset;
            Some(format!(
                "| {key} | {} | {} | {} | {} 1/s | {} |",
                significant(q.kd, 4),
                significant(q.kp, 4),
                significant(q.ki, 4),
                significant(-g0 * q.kd / 3.0, 4),
                significant(t.kd, 4)
            ))
        })
        .collect();
    if rows.is_empty() {
        return Ok(());
    }
    writeln!(
        o,
        "**RTDC at low frequency is a PID with a derivative gain of at most 1.** With the filter \
         (12) at equilibrium and the window of a slowly varying input `W = tau_max u`, eq. (8) \
         gives `u = r (e' + alpha e + beta int e)` with `r = K / (K + gamma + K gamma tau_max) <= 1` \
         (docs/math.md ch. 4): `Kd = r`, `Kp = r alpha`, `Ki = r beta`. In this quasi-static \
         picture, with the plant `g0 / s^2` and no delay, the three roots of \
         `s^3 + g0 (Kd s^2 + Kp s + Ki)` sum to `-g0 Kd`, so the slowest has a real part of at \
         least `-g0 Kd / 3`: the loop cannot be fast whatever alpha and beta are. It is an \
         approximation for slow signals only: the exact Taylor coefficient of `s C(s)` at `s^2` \
         (last column) adds the filter's and the window's lag and is not bounded by 1, and the \
         delay is left out, so for a loop the exact roots call unstable the bound says nothing.\n"
    )?;
    writeln!(
        o,
        "| scenario.controller | Kd = r | Kp | Ki | real part of the slowest mode, at least | Taylor Kd |\n|---|---|---|---|---|---|"
    )?;
    for r in rows {
        writeln!(o, "{r}")?;
    }
    writeln!(o)
}

/// Section 4's claims about the tuned `table2` loops.
fn claims(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let p = c.p;
    let (Some(r), Some(rc)) = (
        c.entry(TABLE2_SCENARIO, ControllerKind::Rtdc),
        c.entry(TABLE2_SCENARIO, ControllerKind::Rc),
    ) else {
        return Ok(());
    };
    writeln!(
        o,
        "| claim (Section 4 text) | paper | ours ({TABLE2_SCENARIO}) | verdict |\n|---|---|---|---|"
    )?;
    let st01 = r.metrics.settling_time_0p1_s;
    writeln!(
        o,
        "| RTDC within 0.1 m by | {} s | {} | {} |",
        p.rtdc_settling_time.value,
        opt(st01, 2, "s"),
        if st01.is_some_and(|t| t <= p.rtdc_settling_time.value) {
            "reproduced"
        } else {
            "not reproduced"
        }
    )?;
    let amp = r.metrics.max_abs_error_after_settling_0p1_m;
    writeln!(
        o,
        "| RTDC oscillation after settling below | {} m | {} | {} |",
        p.rtdc_residual_amplitude.value,
        opt(amp, 4, "m"),
        if amp.is_some_and(|a| a < p.rtdc_residual_amplitude.value) {
            "reproduced"
        } else {
            "not reproduced"
        }
    )?;
    let rc_amp = rc.metrics.steady_state_max_abs_error_m;
    let rc_settles = rc.metrics.settling_time_0p1_s.is_some();
    writeln!(
        o,
        "| RC fluctuation after stabilising | {} m | {} (max abs e over the second half) | {} |",
        p.rc_residual_amplitude.value,
        opt(rc_amp, 4, "m"),
        fluctuation_verdict(rc_amp, p.rc_residual_amplitude.value, rc_settles)
    )?;
    let onset = rc.metrics.settling_time_0p5_s;
    writeln!(
        o,
        "| RC only starts to converge after | {} s | {} (the time from which `|e|` stays within the paper's {} m RC fluctuation) | {} |",
        p.rc_convergence_onset.value,
        opt(onset, 2, "s"),
        p.rc_residual_amplitude.value,
        match onset {
            Some(t)
                if t >= 0.75 * p.rc_convergence_onset.value
                    && t <= 1.25 * p.rc_convergence_onset.value =>
                "reproduced (within 25 %)",
            Some(t) if t < 0.75 * p.rc_convergence_onset.value => {
                "not reproduced: ours converges earlier"
            }
            Some(_) => "not reproduced: ours converges later",
            None => "not reproduced: ours never stays within the band",
        }
    )?;
    let limit = p.cable_max_tension.value;
    let peak = r.metrics.peak_tension_n.max(rc.metrics.peak_tension_n);
    let at_limit = r.metrics.time_at_limit_s.max(rc.metrics.time_at_limit_s);
    writeln!(
        o,
        "| Figure 9: cable tension stays below | {limit} N | peak commanded tension RTDC {:.1} N, RC {:.1} N; at the limit RTDC {:.2} s, RC {:.2} s | {} |",
        r.metrics.peak_tension_n,
        rc.metrics.peak_tension_n,
        r.metrics.time_at_limit_s,
        rc.metrics.time_at_limit_s,
        if peak > limit {
            "not reproduced: the command exceeds the limit"
        } else if at_limit > 0.0 {
            "holds only by construction: the cable limit clips the command at the working maximum, and the loops ride it"
        } else {
            "reproduced: the command never reaches the limit"
        }
    )?;
    writeln!(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stable_stretches_are_the_runs_of_negative_abscissae() {
        let a = [
            [0.8, -0.1],
            [0.9, -0.05],
            [1.0, 0.2],
            [1.1, -0.01],
            [1.2, 0.3],
        ];
        assert_eq!(stable_stretches(&a), vec![[0.8, 0.9], [1.1, 1.1]]);
        assert!(stable_stretches(&[[1.0, 0.0]]).is_empty());
    }

    #[test]
    fn a_fluctuation_counts_only_about_a_settled_loop() {
        assert_eq!(
            fluctuation_verdict(Some(1.1), 0.5, true),
            "reproduced (same order)"
        );
        assert!(
            fluctuation_verdict(Some(1.1), 0.5, false).starts_with("not reproduced: of the same")
        );
        assert_eq!(fluctuation_verdict(Some(5.0), 0.5, true), "not reproduced");
        assert_eq!(fluctuation_verdict(None, 0.5, true), "not reproduced");
    }
}
