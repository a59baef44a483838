//! `report.md`: every result of the reproduction next to the paper's value, with a verdict.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use tautline_control::ControllerKind;
use tautline_control::metrics::RunEnd;
use tautline_control::params::significant;
use tautline_stability::report::describe_delay_margin;

use tautline_model::paper::PaperValues;
use tautline_model::scenario::ScenarioParams;

use crate::reproduce::{Summary, TunedEntry};

fn pct(ours: f64, paper: f64) -> f64 {
    100.0 * (ours - paper) / paper
}

fn opt(v: Option<f64>, digits: usize, unit: &str) -> String {
    v.map_or_else(
        || "not settled".to_string(),
        |x| format!("{x:.digits$} {unit}"),
    )
}

/// Same order of magnitude: within a factor of 3.
/// A fitness or cost for the tables: 4 significant digits below 1 (so 1.07e-4 does not print as
/// 0.0001), 2 decimals from 1 up (a failed run's cost moves by 0.01 per ms of failure time with
/// `K_error = 10 1/s`).
fn fit(v: f64) -> String {
    if v.abs() >= 1.0 {
        format!("{v:.2}")
    } else {
        significant(v, 4)
    }
}

/// What kind of cost a tuning's best is, with the scenario's fitness constants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CostKind {
    /// A run that stayed within the error bound: the paper's fitness (plus any GUUB penalty).
    Bounded,
    /// A run whose error left the bound (`J_max - K_error t_error`).
    Failed,
    /// A bounded run that breaks the stability constraint (`J_max + 1 + violation`).
    Violating,
}

/// The kind of a cost known only as a number (the optimiser's history), from the scenario's
/// fitness constants; `None` when the number cannot tell: no scenario, a GUUB penalty weight above
/// 0 (a bounded run's cost then reaches any size) or `K_error <= 0` (no failure band).
fn cost_kind(cost: f64, sc: Option<&ScenarioParams>) -> Option<CostKind> {
    let sc = sc?;
    let f = &sc.fitness;
    if sc.tuning.guub_penalty_weight > 0.0 || f.k_error <= 0.0 || !cost.is_finite() {
        return None;
    }
    Some(if cost > f.j_max {
        CostKind::Violating
    } else if cost >= sc.failed_run_floor() {
        CostKind::Failed
    } else {
        CostKind::Bounded
    })
}

/// The kind of a tuned winner's cost, from its own run (outcome and constraint), whatever the
/// weights.
fn entry_kind(e: &TunedEntry) -> CostKind {
    if e.metrics.outcome != RunEnd::Completed {
        CostKind::Failed
    } else if e.cost_parts.constraint_violated {
        CostKind::Violating
    } else {
        CostKind::Bounded
    }
}

/// A Table 2 value counts as reproduced when ours is within this factor of the paper's: the paper
/// reports one run of a stochastic optimiser, with no seed, so only the size of a value can be
/// compared, not its digits.
const TABLE2_FACTOR: f64 = 3.0;

fn same_order(a: f64, b: f64) -> bool {
    a > 0.0 && b > 0.0 && (a / b).max(b / a) <= TABLE2_FACTOR
}

/// The verdict on one Table 2 cell: ours `a` against the paper's `b`, with the failure time of
/// each when it is a failed run's cost (failed runs compare by that time, not by a ratio near 1).
fn table2_verdict(a: f64, b: f64, failed_a: Option<f64>, failed_b: Option<f64>) -> String {
    let factor = (a / b).max(b / a);
    match (failed_a, failed_b) {
        (Some(ta), Some(tb)) => format!(
            "both failed runs (the error left the bound at t = {ta:.2} s here, {tb:.2} s in the paper)"
        ),
        (Some(ta), None) => format!(
            "not reproduced: ours is a failed run (the error left the bound at t = {ta:.2} s), the paper's is not"
        ),
        (None, Some(tb)) => format!(
            "not reproduced: the paper's is a failed run (its error left the bound at t = {tb:.2} s), ours is not"
        ),
        (None, None) if same_order(a, b) => {
            format!("reproduced (within a factor {TABLE2_FACTOR}: {factor:.1})")
        }
        (None, None) => format!("not reproduced (factor {factor:.1})"),
    }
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

/// The gains of tuning run `key` (`scenario.controller`) in `--params` order (the map in
/// `summary.json` is alphabetical); the map's order for an unknown controller.
fn ordered_params<'a>(key: &str, map: &'a BTreeMap<String, f64>) -> Vec<(&'a str, f64)> {
    let kind = key
        .rsplit_once('.')
        .and_then(|(_, k)| ControllerKind::parse(k).ok());
    match kind {
        Some(kind) if kind.param_names().iter().all(|n| map.contains_key(*n)) => kind
            .param_names()
            .iter()
            .filter_map(|n| map.get_key_value(*n).map(|(k, v)| (k.as_str(), *v)))
            .collect(),
        _ => map.iter().map(|(k, v)| (k.as_str(), *v)).collect(),
    }
}

/// The entries of a map keyed `"<scenario>.<controller>"` (or `"<scenario>"`) in the order the
/// runs were made (`timing.runs`: the paper's scenario and controller first), then any key no run
/// names in key order. The maps themselves stay sorted, which keeps `summary.json` stable.
fn in_run_order<'a, T>(s: &Summary, map: &'a BTreeMap<String, T>) -> Vec<(&'a String, &'a T)> {
    let rank = |key: &str| {
        s.timing.runs.iter().position(|r| {
            r.label
                .strip_prefix(key)
                .is_some_and(|rest| rest.starts_with('.'))
        })
    };
    let mut entries: Vec<(&String, &T)> = map.iter().collect();
    // Stable: keys with the same rank (none) keep their sorted order.
    entries.sort_by_key(|(k, _)| rank(k).unwrap_or(usize::MAX));
    entries
}

/// The first line of every `report.md` (how `cargo xtask reproduce` knows an earlier output).
pub const REPORT_TITLE: &str = "# tautline reproduction report";

/// Renders the report; `scenarios` are the scenario files the runs used (for the fitness
/// constants, the initial state and the horizon the text quotes).
pub fn render(s: &Summary, p: &PaperValues, scenarios: &[&ScenarioParams]) -> String {
    let scenario = |name: &str| scenarios.iter().copied().find(|sc| sc.name == name);
    let mut o = String::new();
    let _ = writeln!(o, "{REPORT_TITLE}\n");
    let _ = writeln!(o, "Paper: {}.\n", s.paper);
    let _ = writeln!(
        o,
        "Run: {} scale, {} thread{}, {} lanes, {:.1} s wall time. Every number below is in `summary.json`; \
         every figure is under `figures/` with its data under `data/`; the scenarios and seeds used \
         are under `inputs/`. Regenerate with `cargo xtask reproduce{}{}` (the thread count and \
         the lanes do not change the results).\n",
        if s.config.quick {
            "quick (smoke-test)"
        } else {
            "paper"
        },
        s.timing.threads,
        if s.timing.threads == 1 { "" } else { "s" },
        s.timing.lanes,
        s.timing.total_wall_s,
        if s.config.quick { " --quick" } else { "" },
        s.config
            .seed
            .map_or(String::new(), |seed| format!(" --seed {seed}"))
    );
    if s.config.quick {
        let _ = writeln!(
            o,
            "> Quick mode: 16 hawks x 6 iterations. The tuning numbers are a smoke test, not a \
             reproduction; run without `--quick` for the paper's 1000 x 100.\n"
        );
    }

    // Section 2.
    let st = &s.statics;
    let _ = writeln!(o, "## Section 2: static wind resistance (Figures 2-4)\n");
    let _ = writeln!(
        o,
        "| quantity | paper | ours | verdict |\n|---|---|---|---|"
    );
    let free = st.untethered_max_drag_n;
    let _ = writeln!(
        o,
        "| free UAV maximum drag, eq. (1) | {} N | {:.3} N ({:+.2} %) | {} |",
        p.untethered_max_drag.value,
        free,
        pct(free, p.untethered_max_drag.value),
        if pct(free, p.untethered_max_drag.value).abs() <= 0.5 {
            "reproduced"
        } else {
            "not reproduced"
        }
    );
    let teth = st.tethered_max_drag_n;
    let teth_ok = pct(teth, p.tethered_max_drag.value).abs() <= 0.5;
    let _ = writeln!(
        o,
        "| tethered maximum drag, eq. (2) | {} N | {:.2} N ({:+.2} %) at alpha = {:.2}, theta = {:.2} rad, needing T = {:.1} N | {} |",
        p.tethered_max_drag.value,
        teth,
        pct(teth, p.tethered_max_drag.value),
        st.tethered_max_drag_pitch_rad,
        st.tethered_max_drag_cable_angle_rad,
        st.tethered_max_drag_tension_n,
        if teth_ok {
            format!(
                "reproduced with a caveat: D* grows without bound as theta -> 0, so this is the edge of a grid starting at theta = {} rad, and it needs T = {:.0} N (limit {:.0} N, break load {:.0} N); with 0 <= T <= {:.0} N the maximum is {:.1} N{}",
                st.theta_grid_start_rad,
                st.tethered_max_drag_tension_n,
                st.working_tension_max_n,
                st.break_tension_max_n,
                st.working_tension_max_n,
                st.tethered_max_drag_tension_limited_n,
                if st.tethered_max_drag_tension_limited_cable_angle_rad <= st.theta_grid_start_rad {
                    format!(
                        ", again at the theta = {} rad edge (supremum {:.1} N as theta -> 0)",
                        st.theta_grid_start_rad, st.tension_limited_supremum_n
                    )
                } else {
                    String::new()
                }
            )
        } else {
            "not reproduced (more than 0.5 % off)".to_string()
        }
    );
    let crit_ok = pct(
        st.critical_cable_angle_paper_rad,
        p.critical_cable_angle.value,
    )
    .abs()
        <= 0.5;
    let _ = writeln!(
        o,
        "| critical cable angle | {} rad | {:.4} rad where D* meets the rounded {} N ({:+.2} %); exactly {:.4} rad where the optimal tension reaches zero | {} |",
        p.critical_cable_angle.value,
        st.critical_cable_angle_paper_rad,
        p.untethered_max_drag.value,
        pct(
            st.critical_cable_angle_paper_rad,
            p.critical_cable_angle.value
        ),
        st.critical_cable_angle_rad,
        if crit_ok {
            format!(
                "reproduced with a caveat: the paper's value comes from the rounded free maximum; the exact angle is {:.4} rad",
                st.critical_cable_angle_rad
            )
        } else {
            "not reproduced (more than 0.5 % off)".to_string()
        }
    );
    let _ = writeln!(o);

    // Section 4: Table 2.
    let _ = writeln!(o, "## Section 4: tuning (Table 2, Figures 5-6)\n");
    let _ = writeln!(
        o,
        "The fitness (Section 4's fitness function) of one simulated run is `J_max - K_error t_error` \
         if the position error `e = x_d - x` leaves `|e| <= e_bound` at a grid node (the run stops at \
         that time `t_error`), and otherwise the sum over the grid nodes `t_i` of `K_e t_i e_i^2`: a \
         number without units, `K_e / step` times the rectangle rule for the time-weighted squared \
         error `integral of t e^2 dt` (m^2 s^2). The constants, from the scenario files:\n"
    );
    let _ = writeln!(
        o,
        "| scenario | K_e | K_e / step | J_max | K_error | e_bound | x(0) | x_d | horizon T_end | step | a failed run costs |\n|---|---|---|---|---|---|---|---|---|---|---|"
    );
    let g = |v: f64| significant(v, 6);
    for sc in scenarios {
        let f = &sc.fitness;
        let _ = writeln!(
            o,
            "| {} | {} | {} 1/s | {} | {} 1/s | {} m | {} m | {} m | {} s | {} s | {} to {} |",
            sc.name,
            g(f.k_e),
            g(f.k_e / sc.time.step_s),
            g(f.j_max),
            g(f.k_error),
            g(f.e_bound_m),
            g(sc.initial.x0_m),
            g(sc.initial.setpoint_m),
            g(sc.time.horizon_s),
            g(sc.time.step_s),
            g(sc.failed_run_floor()),
            g(f.j_max),
        );
    }
    let _ = writeln!(
        o,
        "\nSo a failed run costs between `J_max - K_error T_end` (a run that fails at its last node) \
         and `J_max`, and a bounded one far less. HHO runs with population x \
         iterations as in each scenario file; iteration k is the best cost after k iterations (0 = \
         initial population). The cost is the fitness, except for a run that stays within the bound but \
         breaks the stability constraint: it costs `J_max + 1 +` its violation (so it ranks after every \
         failed run); a failed run keeps its fitness whether or not it breaks the constraint (it \
         already ranks after every bounded run). Scenario `table2` is the paper's procedure as printed \
         (no stability constraint); `cable-20m` adds the constraint that the nominal linearised loop be \
         exponentially stable. A Table 2 value counts as reproduced when ours is within a factor {} \
         of the paper's, either way: the paper reports one run of a stochastic optimiser with no \
         seed, so only the size of a value can be compared.\n",
        TABLE2_FACTOR
    );
    let _ = writeln!(
        o,
        "| scenario.controller | iteration | paper | ours | verdict |\n|---|---|---|---|---|"
    );
    for (key, e) in in_run_order(s, &s.tuning) {
        let ctrl = key.rsplit('.').next().unwrap_or("");
        let sc_name = key.split('.').next().unwrap_or("");
        let sc = scenario(sc_name);
        // When the run failed: the time its error left the bound, from its cost.
        let failed_at = |cost: f64| {
            sc.filter(|_| cost_kind(cost, sc) == Some(CostKind::Failed))
                .map(|sc| (sc.fitness.j_max - cost) / sc.fitness.k_error)
        };
        for it in [1usize, 50, 100] {
            let ours = e.fitness_at_iteration.get(&it.to_string()).copied();
            let paper = if key.starts_with("table2.") {
                p.table2_fitness(ctrl, it)
            } else {
                None
            };
            let verdict = match (ours, paper) {
                (Some(a), Some(b)) => table2_verdict(a, b, failed_at(a), failed_at(b)),
                (None, _) => "not run at this scale".to_string(),
                (Some(_), None) => "beyond the paper".to_string(),
            };
            let _ = writeln!(
                o,
                "| {key} | {it} | {} | {} | {verdict} |",
                paper.map_or("-".to_string(), |v| format!("{v}")),
                ours.map_or("-".to_string(), fit)
            );
        }
    }
    let _ = writeln!(o);
    for sc in ["table2", "cable-20m"] {
        if let (Some(r), Some(c)) = (
            s.tuning.get(&format!("{sc}.rtdc")),
            s.tuning.get(&format!("{sc}.rc")),
        ) {
            let better = if r.best_cost < c.best_cost {
                "RTDC"
            } else {
                "RC"
            };
            // Only `table2` is the paper's setting; `cable-20m` has no counterpart in the paper.
            let paper = if sc == "table2" {
                format!(
                    "the paper's Table 2 gives RC/RTDC {:.1}",
                    p.table2.rc[2] / p.table2.rtdc[2]
                )
            } else {
                "no run of the paper to compare with".to_string()
            };
            let kinds = (entry_kind(r), entry_kind(c));
            let what = |k: CostKind| match k {
                CostKind::Bounded => "",
                CostKind::Failed => " (a failed run)",
                CostKind::Violating => " (breaks the stability constraint)",
            };
            let head = format!(
                "- `{sc}`: final fitness RTDC {}{} vs RC {}{}",
                significant(r.best_cost, 4),
                what(kinds.0),
                significant(c.best_cost, 4),
                what(kinds.1),
            );
            let _ = match kinds {
                (CostKind::Bounded, CostKind::Bounded)
                    if r.best_cost == c.best_cost || r.best_cost <= 0.0 || c.best_cost <= 0.0 =>
                {
                    writeln!(
                        o,
                        "{head}: no factor ({}; {paper}).",
                        if r.best_cost == c.best_cost {
                            "the two are equal"
                        } else {
                            "a cost of 0 has no ratio"
                        }
                    )
                }
                (CostKind::Bounded, CostKind::Bounded) => {
                    // The factor by which the better one wins (>= 1), in the paper's RC/RTDC terms too.
                    let factor = (c.best_cost / r.best_cost).max(r.best_cost / c.best_cost);
                    writeln!(
                        o,
                        "{head}: {better} is better by a factor {} (RC/RTDC {}; {paper}).",
                        significant(factor, 3),
                        significant(c.best_cost / r.best_cost, 4),
                    )
                }
                (CostKind::Bounded, _) => writeln!(
                    o,
                    "{head}: only RTDC found a run that stays within the bound and the constraint ({paper})."
                ),
                (_, CostKind::Bounded) => writeln!(
                    o,
                    "{head}: only RC found a run that stays within the bound and the constraint ({paper})."
                ),
                _ => writeln!(
                    o,
                    "{head}: neither tuning found a run that stays within the bound and the constraint, so no factor is given ({paper})."
                ),
            };
        }
    }
    let _ = writeln!(o);

    // Tuned loops.
    let _ = writeln!(o, "## The tuned loops (Figures 7-9, root plots)\n");
    let _ = writeln!(
        o,
        "| scenario.controller | parameters | fitness | from x(0)=0 | settle 0.1 m | settle 0.01 m | max abs e, 2nd half | peak T | slack | at limit | spectral abscissa | stable | delay margin |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (key, e) in in_run_order(s, &s.tuning) {
        let params: Vec<String> = ordered_params(key, &e.best_params)
            .iter()
            .map(|(k, v)| format!("{k} = {}", significant(*v, 6)))
            .collect();
        let m = &e.metrics;
        let _ = writeln!(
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
        );
    }
    let _ = writeln!(
        o,
        "\nDelay margin: how far the true input delay tau may grow before the linearised loop loses \
         stability (for RTDC with its window length tau_max held). For a loop stable at the true \
         delay the cell gives the delay at which a root first reaches the imaginary axis above it \
         (`crossing_above_s` in `summary.json`) and the extra delay as a share of the true one; \
         when a root also crosses below the true delay (`crossing_below_s`) the loop is stable only \
         in the window between the two. An unstable loop has no margin; its cell gives the nearest \
         crossings around the true delay, between which the loop stays unstable, and the smallest \
         delay with a root on the axis (`delay_margin_s`) when that is another one. The other columns: `from \
         x(0)=0`, the fitness of the same gains started at rest; `peak T`, the largest commanded \
         cable tension; `slack` and `at limit`, the time the commanded tension spends at or below \
         the cable's minimum (slack) and at or above its working maximum.\n"
    );
    let _ = writeln!(
        o,
        "Each winner again (gains in full, in `--params` order):\n"
    );
    for (key, e) in in_run_order(s, &s.tuning) {
        if let Some((scenario, controller)) = key.rsplit_once('.') {
            let gains: Vec<String> = ordered_params(key, &e.best_params)
                .iter()
                .map(|(_, v)| format!("{v}"))
                .collect();
            let _ = writeln!(
                o,
                "- `{key}`: `cargo run --release -p tautline-cli -- simulate --scenario {scenario} \
                 --controller {controller} --params {}`",
                gains.join(",")
            );
        }
    }
    let _ = writeln!(o);
    let unstable: Vec<&str> = s
        .tuning
        .iter()
        .filter(|(_, e)| !e.stable)
        .map(|(k, _)| k.as_str())
        .collect();
    if unstable.is_empty() {
        let _ = writeln!(
            o,
            "**Stability:** every tuned loop's nominal linearisation is exponentially stable.\n"
        );
    } else {
        let _ = writeln!(
            o,
            "**Stability:** the nominal linearised loops of {} are **not** exponentially stable: a \
             characteristic root has a non-negative real part (spectral abscissa above). A bounded \
             10 s fitness therefore does not mean a stable loop; for each, compare the fitness from \
             x(0) = 0 and the time spent slack or at the tension limit (the saturations are what the \
             linearisation leaves out).\n",
            unstable.join(", ")
        );
    }
    // Claims of Section 4's text.
    if let (Some(r), Some(c)) = (s.tuning.get("table2.rtdc"), s.tuning.get("table2.rc")) {
        let _ = writeln!(
            o,
            "| claim (Section 4 text) | paper | ours (table2) | verdict |\n|---|---|---|---|"
        );
        let st01 = r.metrics.settling_time_0p1_s;
        let _ = writeln!(
            o,
            "| RTDC within 0.1 m by | {} s | {} | {} |",
            p.rtdc_settling_time.value,
            opt(st01, 2, "s"),
            if st01.is_some_and(|t| t <= p.rtdc_settling_time.value) {
                "reproduced"
            } else {
                "not reproduced"
            }
        );
        let amp = r.metrics.max_abs_error_after_settling_0p1_m;
        let _ = writeln!(
            o,
            "| RTDC oscillation after settling below | {} m | {} | {} |",
            p.rtdc_residual_amplitude.value,
            opt(amp, 4, "m"),
            if amp.is_some_and(|a| a < p.rtdc_residual_amplitude.value) {
                "reproduced"
            } else {
                "not reproduced"
            }
        );
        let rc_amp = c.metrics.steady_state_max_abs_error_m;
        let rc_settles = c.metrics.settling_time_0p1_s.is_some();
        let _ = writeln!(
            o,
            "| RC fluctuation after stabilising | {} m | {} (max abs e over the second half) | {} |",
            p.rc_residual_amplitude.value,
            opt(rc_amp, 4, "m"),
            fluctuation_verdict(rc_amp, p.rc_residual_amplitude.value, rc_settles)
        );
        let _ = writeln!(o);
    }

    // GUUB.
    let _ = writeln!(o, "## Theorem 1: the GUUB conditions (14)-(17)\n");
    let _ = writeln!(
        o,
        "Each condition reads `lhs > rhs` in the gains (alpha, beta, gamma, K) and the scenario's \
         GUUB constants; its margin is `lhs - rhs` (in the units of the condition, which mix \
         gains; positive when it holds). A search over the RTDC box reports the largest smallest \
         margin `max over the box of min_i margin_i` (positive iff all four can hold at once) and the \
         smallest total violation `min over the box of sum_i max(0, -margin_i)`. The penalty of \
         Remark 5 is `sum over the failing conditions of ({} + ln(1 + violation_i))`: 0 when all four \
         hold, unweighted here (the tuner's weight is the scenario's `guub_penalty_weight`). \
         Margins per condition are in `summary.json` (`tuning.*.guub.margins`).\n",
        tautline_stability::guub::PENALTY_FLOOR
    );
    for (sc, f) in in_run_order(s, &s.guub_feasibility) {
        let _ = writeln!(
            o,
            "- `{sc}`: over the RTDC search box, the largest achievable smallest margin is {} and the smallest total violation {} ({} condition evaluations): the conditions {} be satisfied.",
            significant(f.best_min_margin, 5),
            significant(f.min_total_violation, 5),
            f.evaluations,
            if f.satisfiable {
                "**can**"
            } else {
                "**cannot**"
            }
        );
    }
    for (key, e) in in_run_order(s, &s.tuning) {
        if let Some(g) = &e.guub {
            let held: Vec<String> = g
                .margins
                .iter()
                .map(|m| format!("{} {}", m.name, if m.holds { "holds" } else { "fails" }))
                .collect();
            let _ = writeln!(
                o,
                "- winner of `{key}`: {}; penalty {}.",
                held.join(", "),
                significant(g.penalty, 5)
            );
        }
    }
    let any_sat = s.guub_feasibility.values().any(|f| f.satisfiable);
    let any_winner_holds = s
        .tuning
        .values()
        .any(|e| e.guub.as_ref().is_some_and(|g| g.all_hold));
    if any_sat {
        let _ = writeln!(
            o,
            "\nVerdict: the conditions can be satisfied in some scenario (above){}. See docs/math.md \
             for the reading of (14)-(17) and the gaps in the proof.\n",
            if any_winner_holds {
                ", and a tuned winner satisfies them"
            } else {
                ", but no tuned winner satisfies them"
            }
        );
    } else {
        let _ = writeln!(
            o,
            "\nVerdict: Theorem 1 is not reproduced as a usable design rule: no gain set in the search box \
             satisfies all four conditions in any scenario, so Remark 5's penalty can never reach zero and \
             the tuned controllers carry no GUUB certificate. See docs/math.md for the reading of (14)-(17) \
             and the gaps in the proof.\n"
        );
    }
    // Optimisers.
    let _ = writeln!(o, "## Is HHO the right tool? (same evaluation budget)\n");
    let _ = writeln!(
        o,
        "`hho` is the optimiser as published; `hho-code` the same with the Levy-flight scale of the \
         authors' MATLAB code (1.0 instead of the paper's 0.01; docs/math.md ch. 6); `de` and `pso` \
         run with their defaults. How to read a best fitness (constants in the table of Section 4): \
         from `J_max - K_error T_end` up to `J_max` it is a failed run, whose error left the bound \
         `e_bound` at `t = (J_max - cost) / K_error`; above \
         `J_max + 1` the best candidate breaks the stability constraint; below, it is the paper's \
         fitness of a run that stayed within the bound.\n"
    );
    let _ = writeln!(
        o,
        "| scenario.controller | optimiser | best fitness | evaluations | wall s |\n|---|---|---|---|---|"
    );
    for (key, list) in in_run_order(s, &s.optimizers) {
        for c in list {
            let _ = writeln!(
                o,
                "| {key} | {} | {} | {} | {:.1} |",
                c.optimizer,
                fit(c.best_cost),
                c.evaluations,
                c.wall_s
            );
        }
    }
    let _ = writeln!(o);
    let _ = writeln!(o, "## Timing\n");
    let _ = writeln!(
        o,
        "| run | wall s | evaluations | evaluations/s |\n|---|---|---|---|"
    );
    for r in &s.timing.runs {
        let _ = writeln!(
            o,
            "| {} | {:.2} | {} | {:.0} |",
            r.label, r.wall_s, r.evaluations, r.evals_per_s
        );
    }
    let _ = writeln!(
        o,
        "\nTotal {:.1} s on {} thread{}.",
        s.timing.total_wall_s,
        s.timing.threads,
        if s.timing.threads == 1 { "" } else { "s" }
    );
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gains_are_listed_in_params_order() {
        let map: BTreeMap<String, f64> = [
            ("k1", 4.0),
            ("k2", 5.0),
            ("kd", 3.0),
            ("ki", 2.0),
            ("kp", 1.0),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .collect();
        let names: Vec<&str> = ordered_params("cable-20m.rc", &map)
            .iter()
            .map(|p| p.0)
            .collect();
        assert_eq!(names, ["kp", "ki", "kd", "k1", "k2"]);
        let values: Vec<f64> = ordered_params("cable-20m.rc", &map)
            .iter()
            .map(|p| p.1)
            .collect();
        assert_eq!(values, [1.0, 2.0, 3.0, 4.0, 5.0]);
        // An unknown controller keeps the map's order.
        let names: Vec<&str> = ordered_params("x.pid", &map).iter().map(|p| p.0).collect();
        assert_eq!(names, ["k1", "k2", "kd", "ki", "kp"]);
    }

    #[test]
    fn a_cost_is_classified_only_when_its_number_can_tell() {
        let sc = tautline_model::fixtures::load_scenario("table2").unwrap();
        let mut p = sc.params().clone();
        // table2: J_max 1200, K_error 10 1/s, T_end 10 s: failed runs cost 1100..=1200.
        assert_eq!(cost_kind(0.0055, Some(&p)), Some(CostKind::Bounded));
        assert_eq!(cost_kind(1099.99, Some(&p)), Some(CostKind::Bounded));
        assert_eq!(cost_kind(1100.0, Some(&p)), Some(CostKind::Failed));
        assert_eq!(cost_kind(1187.9, Some(&p)), Some(CostKind::Failed));
        assert_eq!(cost_kind(1201.5, Some(&p)), Some(CostKind::Violating));
        assert_eq!(cost_kind(f64::NAN, Some(&p)), None);
        assert_eq!(cost_kind(0.0055, None), None);
        p.tuning.guub_penalty_weight = 0.1;
        assert_eq!(
            cost_kind(1150.0, Some(&p)),
            None,
            "a penalised bounded run can cost this"
        );
        p.tuning.guub_penalty_weight = 0.0;
        p.fitness.k_error = 0.0;
        assert_eq!(cost_kind(1200.0, Some(&p)), None, "no failure band");
    }

    #[test]
    fn table2_cells_compare_failed_runs_by_their_failure_time() {
        assert_eq!(
            table2_verdict(0.0055, 0.007, None, None),
            "reproduced (within a factor 3: 1.3)"
        );
        assert_eq!(
            table2_verdict(0.0113, 0.7207, None, None),
            "not reproduced (factor 63.8)"
        );
        assert!(
            table2_verdict(1186.68, 1187.8993, Some(1.33), Some(1.21)).starts_with("both failed")
        );
        assert!(table2_verdict(1150.3, 0.07, Some(4.97), None).contains("ours is a failed run"));
        assert!(table2_verdict(0.07, 1187.9, None, Some(1.21)).contains("the paper's is a failed"));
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
