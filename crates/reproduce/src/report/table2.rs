//! Section 4's tuning: the fitness and its constants, Table 2 over several seeds beside the
//! paper's values, the paper values that cannot occur, Remark 5's penalty, RTDC against RC, and
//! Figures 5-6.

use std::fmt::{self, Write as _};

use tautline_control::ControllerKind;
use tautline_model::format::significant;
use tautline_model::scenario::ScenarioParams;

use super::{CostKind, Ctx, cost_kind, entry_kind, fit, in_run_order, ordered_params, spread_text};
use crate::entries::TABLE2_SCENARIO;

/// What a value printed in Table 2 can be under a scenario's fitness constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum PaperCell {
    /// At most the bounded-run ceiling: a run that stayed within the error bound.
    Bounded,
    /// A failed run whose error left the bound at `t_error` (s), a grid node.
    Failed(f64),
    /// In the failed-run band, but `t_error` (s) is no grid node, within the printed digits.
    OffGrid(f64),
    /// Above the bounded ceiling and below the failed floor, or above `J_max`: no run scores it.
    Gap,
}

/// The decimals a printed value shows (its shortest round-trip text).
fn decimals_of(v: f64) -> usize {
    let t = format!("{v}");
    t.split_once('.').map_or(0, |(_, d)| d.len())
}

/// Classifies a printed Table 2 value with `sc`'s constants: the bounded ceiling
/// ([`ScenarioParams::bounded_run_ceiling`]), the failed band `[J_max - K_error T_end, J_max]`, and
/// the failure grid `J_max - K_error n h` (a node `n` within half a unit of the value's last
/// printed digit).
pub(crate) fn classify_paper_value(v: f64, sc: &ScenarioParams) -> PaperCell {
    let f = &sc.fitness;
    if v <= sc.bounded_run_ceiling() {
        return PaperCell::Bounded;
    }
    if v < sc.failed_run_floor() || v > f.j_max || f.k_error <= 0.0 {
        return PaperCell::Gap;
    }
    let t = (f.j_max - v) / f.k_error;
    let n = t / sc.time.step_s;
    // Half a unit of the last printed digit, in steps.
    let half_unit = 0.5 * 10f64.powi(-(decimals_of(v) as i32));
    let tol_steps = half_unit / (f.k_error * sc.time.step_s);
    if (n - n.round()).abs() <= tol_steps {
        PaperCell::Failed(n.round() * sc.time.step_s)
    } else {
        PaperCell::OffGrid(t)
    }
}

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    writeln!(o, "## Section 4: tuning (Table 2, Figures 5-6)\n")?;
    constants(o, c)?;
    table(o, c)?;
    impossible(o, c)?;
    ratio(o, c)?;
    penalty(o, c)?;
    versus(o, c)?;
    let mut figs = Vec::new();
    for name in c.scenario_names() {
        figs.push(format!("figure5-{name}"));
        figs.push(format!("figure6-{name}"));
    }
    let figs: Vec<&str> = figs.iter().map(String::as_str).collect();
    super::figures::embed(o, &figs, None)
}

fn constants(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    writeln!(
        o,
        "The fitness (Section 4's fitness function) of one simulated run is `J_max - K_error t_error` \
         if the position error `e = x_d - x` leaves `|e| <= e_bound` at a grid node (the run stops at \
         that time `t_error`), and otherwise the sum over the grid nodes `t_i` of `K_e t_i e_i^2`: a \
         number without units, `K_e / step` times the rectangle rule for the time-weighted squared \
         error `integral of t e^2 dt` (m^2 s^2). The constants, from the scenario files:\n"
    )?;
    writeln!(
        o,
        "| scenario | K_e | K_e / step | J_max | K_error | e_bound | x(0) | x_d | horizon T_end | step | a bounded run costs | a failed run costs |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    let g = |v: f64| significant(v, 6);
    for sc in c.scenarios {
        let f = &sc.fitness;
        writeln!(
            o,
            "| {} | {} 1/(m^2 s) | {} 1/(m^2 s^2) | {} | {} 1/s | {} m | {} m | {} m | {} s | {} s | 0 to {} | {} to {} in steps of {} |",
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
            g(sc.bounded_run_ceiling()),
            g(sc.failed_run_floor()),
            g(f.j_max),
            g(f.k_error * sc.time.step_s),
        )?;
    }
    writeln!(
        o,
        "\nA bounded run costs at most `K_e e_bound^2 sum_i t_i` (every node at the bound), a failed \
         one `J_max - K_error t_error` with `t_error` a grid node. HHO runs with population x \
         iterations as in each scenario file; iteration k is the best cost after k iterations (0 = \
         initial population). The cost is the fitness, except for a run that stays within the bound \
         but breaks the stability constraint: it costs `J_max + 1 +` its violation (so it ranks after \
         every failed run); a failed run keeps its fitness whether or not it breaks the constraint. \
         Scenario `table2` is the paper's procedure as printed (no stability constraint); `cable-20m` \
         adds the constraint that the nominal linearised loop be exponentially stable.\n"
    )
}

/// Table 2: each cell's value at the scenario's seed and over the seed study, beside the paper's.
fn table(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    let study = &s.table2_seeds;
    let n_seeds = study.seeds.len();
    writeln!(
        o,
        "Table 2. The paper reports one run of a stochastic optimiser without a seed, so each cell \
         gives ours at the scenario's seed and, for `{}`, the median and range over {} seeds ({}); \
         a cell marked *calibrated* is one our constants were chosen to land near (see Inputs), so \
         agreement there is not evidence. {}\n",
        study.scenario,
        n_seeds,
        seeds_text(&study.seeds),
        s.calibration.why
    )?;
    writeln!(
        o,
        "| scenario.controller | iteration | paper | ours (seed) | ours over {n_seeds} seeds: median (min-max) | note |\n|---|---|---|---|---|---|"
    )?;
    for (key, e) in in_run_order(s, &s.tuning) {
        let sc = c.scenario(&key.scenario);
        let in_study = key.scenario == study.scenario;
        for it in tautline_tune::run::TABLE2_ITERATIONS {
            let ours = e.fitness_at_iteration.get(&it.to_string()).copied();
            let paper = (key.scenario == TABLE2_SCENARIO)
                .then(|| c.p.table2_fitness(key.controller.name(), it))
                .flatten();
            let over = in_study
                .then(|| {
                    study
                        .spread
                        .get(key.controller.name())
                        .and_then(|m| m.get(&it.to_string()))
                })
                .flatten();
            let mut notes = Vec::new();
            if ours.is_none() {
                notes.push("not run at this scale".to_owned());
            }
            if paper.is_some()
                && s.calibration.scenario == key.scenario
                && s.calibration.iterations.contains(&it)
            {
                notes.push("*calibrated*".to_owned());
            }
            if let (Some(v), Some(sc)) = (ours, sc)
                && cost_kind(v, Some(sc)) == Some(CostKind::Failed)
            {
                notes.push(format!(
                    "ours a failed run (error left the bound at t = {:.3} s)",
                    (sc.fitness.j_max - v) / sc.fitness.k_error
                ));
            }
            if let (Some(v), Some(sc)) = (paper, sc) {
                notes.push(paper_note(v, sc));
            }
            if paper.is_none() && ours.is_some() {
                notes.push("beyond the paper".to_owned());
            }
            let values = in_study
                .then(|| {
                    study
                        .fitness
                        .get(key.controller.name())
                        .and_then(|m| m.get(&it.to_string()))
                })
                .flatten();
            let failed = values.map_or(0, |v| {
                v.iter()
                    .filter(|c| cost_kind(**c, sc) == Some(CostKind::Failed))
                    .count()
            });
            let over_text = match (over, values) {
                (Some(sp), Some(v)) if failed > 0 && failed < v.len() => {
                    format!("{} ({failed} of {} failed runs)", spread_text(sp), v.len())
                }
                (Some(sp), _) => spread_text(sp),
                _ => "-".to_string(),
            };
            writeln!(
                o,
                "| {key} | {it} | {} | {} | {over_text} | {} |",
                paper.map_or("-".to_string(), |v| format!("{v}")),
                ours.map_or("-".to_string(), fit),
                notes.join("; ")
            )?;
        }
    }
    writeln!(o)
}

fn seeds_text(seeds: &[u64]) -> String {
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if seeds.len() > 2 => format!("seeds {a} to {b}"),
        _ => format!(
            "seeds {}",
            seeds
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// What the paper's value is under our constants.
fn paper_note(v: f64, sc: &ScenarioParams) -> String {
    match classify_paper_value(v, sc) {
        PaperCell::Bounded => "the paper's is a bounded run".to_owned(),
        PaperCell::Failed(t) => format!("the paper's is a failed run (t_error = {t:.3} s)"),
        PaperCell::OffGrid(t) => format!(
            "the paper's **cannot occur**: it would be a run failed at t_error = {} s, not a multiple of the {} s step",
            significant(t, 6),
            significant(sc.time.step_s, 3)
        ),
        PaperCell::Gap => format!(
            "the paper's **cannot occur**: above the bounded ceiling {} and below the failed floor {}",
            significant(sc.bounded_run_ceiling(), 4),
            significant(sc.failed_run_floor(), 6)
        ),
    }
}

/// The paper values no run can score under constants consistent with the others, and what that
/// says about the paper's set-up.
fn impossible(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let Some(sc) = c.scenario(TABLE2_SCENARIO) else {
        return Ok(());
    };
    let t2 = &c.p.table2;
    let mut bad = Vec::new();
    for (name, values) in [("RTDC", &t2.rtdc), ("RC", &t2.rc)] {
        for (it, v) in t2.iterations.iter().zip(values.iter()) {
            match classify_paper_value(*v, sc) {
                PaperCell::Gap => bad.push(format!(
                    "{name}'s iteration-{it} value {v} lies between the bounded ceiling {} and the failed floor {}",
                    significant(sc.bounded_run_ceiling(), 4),
                    significant(sc.failed_run_floor(), 6)
                )),
                PaperCell::OffGrid(t) => bad.push(format!(
                    "{name}'s iteration-{it} value {v} would be a run failed at t_error = {} s, which is not a node of the {} s grid (the failure grid is `{} - {} k`)",
                    significant(t, 6),
                    significant(sc.time.step_s, 3),
                    significant(sc.fitness.j_max, 6),
                    significant(sc.fitness.k_error * sc.time.step_s, 3)
                )),
                PaperCell::Bounded | PaperCell::Failed(_) => {}
            }
        }
    }
    if bad.is_empty() {
        return writeln!(
            o,
            "Every value of the paper's Table 2 can occur under our `{TABLE2_SCENARIO}` constants.\n"
        );
    }
    writeln!(
        o,
        "**Paper values that cannot occur under our constants.** {}. The paper's other final and \
         failed values fall where these constants put them (a bounded run below 1.25, a failed one \
         between 1100 and 1200), so its fitness is not exactly this one for these cells: another \
         step, `K_error` or `J_max`, or an added term. Remark 5's GUUB penalty, which the paper \
         says it tuned with, is such a term, but (14)-(17) are conditions on RTDC's gains, so it \
         cannot explain RC's cells (our RC cost has no penalty). The paper prints none of this.\n",
        bad.join("; ")
    )
}

/// The ranking and the RC/RTDC ratio over the seeds.
fn ratio(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let study = &c.s.table2_seeds;
    let Some(sp) = &study.ratio_spread else {
        return Ok(());
    };
    let rtdc_wins = study
        .ratio_rc_over_rtdc
        .iter()
        .filter(|r| **r > 1.0)
        .count();
    let paper_ratio = super::paper_final_ratio(c.p).map_or("-".to_owned(), |r| significant(r, 3));
    writeln!(
        o,
        "**Ranking and ratio** (`{}`, final best costs paired by seed): RC/RTDC {} at the scenario's \
         seed, median {} (range {}-{}) over {} seeds; RTDC ranks first in {} of {}. The paper's \
         ratio is {}.\n",
        study.scenario,
        study
            .ratio_rc_over_rtdc
            .first()
            .map_or("-".to_owned(), |r| significant(*r, 3)),
        significant(sp.median, 3),
        significant(sp.min, 3),
        significant(sp.max, 3),
        study.seeds.len(),
        rtdc_wins,
        study.seeds.len(),
        paper_ratio
    )
}

/// Remark 5's penalty at positive weights: what it does to the optimum.
fn penalty(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    for (key, runs) in in_run_order(s, &s.penalty) {
        let Some(base) = s.tuning.get(key) else {
            continue;
        };
        writeln!(
            o,
            "**Remark 5's penalty.** The paper tunes with (14)-(17) as a penalty but prints no weight; \
             the scenarios use 0. `{key}` tuned again with positive weights (cost = fitness + weight x \
             penalty; the penalty is `sum over failing conditions of (1 + ln(1 + violation))`, never 0 \
             because the conditions cannot all hold, see Theorem 1):\n"
        )?;
        writeln!(
            o,
            "| weight | gains | fitness | penalty | cost | spectral abscissa | stable | fitness from x(0)=0 | conditions failing |\n|---|---|---|---|---|---|---|---|---|"
        )?;
        let row = |o: &mut String, w: f64, e: &crate::entries::TunedEntry| -> fmt::Result {
            let gains: Vec<String> = ordered_params(key.controller, &e.best_params)
                .iter()
                .map(|(k, v)| format!("{k} = {}", significant(*v, 4)))
                .collect();
            let failing: Vec<&str> = e.guub.as_ref().map_or(Vec::new(), |g| {
                g.margins
                    .iter()
                    .filter(|m| !m.holds)
                    .map(|m| m.name)
                    .collect()
            });
            writeln!(
                o,
                "| {} | {} | {} | {} | {} | {:.4} 1/s | {} | {} | {} |",
                significant(w, 3),
                gains.join(", "),
                fit(e.cost_parts.fitness),
                significant(e.cost_parts.guub_penalty, 5),
                fit(e.best_cost),
                e.spectral_abscissa,
                if e.stable { "yes" } else { "no" },
                fit(e.fitness_from_rest),
                if failing.is_empty() {
                    "none".to_owned()
                } else {
                    failing.join(", ")
                }
            )
        };
        row(o, base.cost_parts.guub_weight, base)?;
        for r in runs {
            row(o, r.weight, &r.entry)?;
        }
        let last = runs.last().map(|r| &r.entry);
        if let Some(e) = last {
            writeln!(
                o,
                "\nWith the largest weight the fitness is {} times the unpenalised optimum's and the \
                 penalty {} instead of {}: the optimiser buys a smaller violation of conditions that \
                 can never hold with a worse fit, and the loop is {}.\n",
                significant(e.cost_parts.fitness / base.cost_parts.fitness, 3),
                significant(e.cost_parts.guub_penalty, 4),
                significant(base.cost_parts.guub_penalty, 4),
                if e.stable {
                    "linearly stable"
                } else {
                    "still linearly unstable"
                }
            )?;
        }
    }
    Ok(())
}

/// RTDC against RC per scenario.
fn versus(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    for sc in c.scenario_names() {
        let (Some(r), Some(rc)) = (
            c.entry(sc, ControllerKind::Rtdc),
            c.entry(sc, ControllerKind::Rc),
        ) else {
            continue;
        };
        let better = if r.best_cost < rc.best_cost {
            "RTDC"
        } else {
            "RC"
        };
        // Only the paper's scenario has a counterpart in the paper.
        let paper = if sc == TABLE2_SCENARIO {
            super::paper_final_ratio(c.p).map_or_else(
                || "the paper gives no final values".to_owned(),
                |r| format!("the paper's Table 2 gives RC/RTDC {r:.1}"),
            )
        } else {
            "no run of the paper to compare with".to_string()
        };
        let kinds = (entry_kind(r), entry_kind(rc));
        let what = |k: CostKind| match k {
            CostKind::Bounded => "",
            CostKind::Failed => " (a failed run)",
            CostKind::Violating => " (breaks the stability constraint)",
        };
        let head = format!(
            "- `{sc}`: final fitness RTDC {}{} vs RC {}{}",
            significant(r.best_cost, 4),
            what(kinds.0),
            significant(rc.best_cost, 4),
            what(kinds.1),
        );
        match kinds {
            (CostKind::Bounded, CostKind::Bounded)
                if r.best_cost == rc.best_cost || r.best_cost <= 0.0 || rc.best_cost <= 0.0 =>
            {
                writeln!(
                    o,
                    "{head}: no factor ({}; {paper}).",
                    if r.best_cost == rc.best_cost {
                        "the two are equal"
                    } else {
                        "a cost of 0 has no ratio"
                    }
                )?;
            }
            (CostKind::Bounded, CostKind::Bounded) => {
                // The factor by which the better one wins (>= 1), in the paper's RC/RTDC terms too.
                let factor = (rc.best_cost / r.best_cost).max(r.best_cost / rc.best_cost);
                writeln!(
                    o,
                    "{head}: {better} is better by a factor {} (RC/RTDC {}; {paper}).",
                    significant(factor, 3),
                    significant(rc.best_cost / r.best_cost, 4),
                )?;
            }
            (CostKind::Bounded, _) => writeln!(
                o,
                "{head}: only RTDC found a run that stays within the bound and the constraint ({paper})."
            )?,
            (_, CostKind::Bounded) => writeln!(
                o,
                "{head}: only RC found a run that stays within the bound and the constraint ({paper})."
            )?,
            _ => writeln!(
                o,
                "{head}: neither tuning found a run that stays within the bound and the constraint, so no factor is given ({paper})."
            )?,
        }
    }
    writeln!(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table2() -> ScenarioParams {
        tautline_model::fixtures::load_scenario("table2")
            .unwrap()
            .params()
            .clone()
    }

    #[test]
    fn the_bounded_ceiling_is_every_node_at_the_bound() {
        // 1e-6 * 25 m^2 * 1 ms * 10000 * 10001 / 2.
        let c = table2().bounded_run_ceiling();
        assert!((c - 1.250125).abs() < 1e-12, "{c}");
    }

    #[test]
    fn paper_values_are_classified_with_the_constants() {
        let sc = table2();
        assert_eq!(classify_paper_value(0.0070, &sc), PaperCell::Bounded);
        assert_eq!(classify_paper_value(0.7207, &sc), PaperCell::Bounded);
        // RC's iteration-50 value: between 1.25 and 1100.
        assert_eq!(classify_paper_value(1.8044, &sc), PaperCell::Gap);
        // RC's iteration-1 value: t_error = 1.21007 s, 1210.07 steps.
        match classify_paper_value(1187.8993, &sc) {
            PaperCell::OffGrid(t) => assert!((t - 1.21007).abs() < 1e-9, "{t}"),
            other => panic!("{other:?}"),
        }
        // On the grid: 1200 - 0.01 * 1210.
        match classify_paper_value(1187.9, &sc) {
            PaperCell::Failed(t) => assert!((t - 1.21).abs() < 1e-12, "{t}"),
            other => panic!("{other:?}"),
        }
        assert_eq!(classify_paper_value(1200.5, &sc), PaperCell::Gap);
    }

    #[test]
    fn printed_decimals_are_counted() {
        assert_eq!(decimals_of(1187.8993), 4);
        assert_eq!(decimals_of(0.007), 3);
        assert_eq!(decimals_of(1200.0), 0);
    }
}
