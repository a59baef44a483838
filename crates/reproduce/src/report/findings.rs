//! The findings: what the reproduction adds up to, each a sentence with its numbers, computed from
//! the summary (a finding whose premise does not hold in a run says what does hold instead).

use std::fmt::{self, Write as _};

use tautline_control::ControllerKind;
use tautline_model::format::significant;

use super::{CostKind, Ctx, entry_kind, fit, in_run_order};
use crate::entries::TABLE2_SCENARIO;
use crate::entries::TunedEntry;

/// A gain at most this share of its box's width above the box's lower bound counts as switched
/// off.
const OFF_SHARE: f64 = 1e-3;

/// A constrained winner whose spectral abscissa is within this share of the required decay rate
/// sits on the constraint.
const ON_CONSTRAINT_SHARE: f64 = 0.01;

/// What a gain at its lower bound switches off.
fn meaning(gain: &str) -> &'static str {
    match gain {
        "gamma" => "RTDC's history term (gamma W and the filter pole)",
        "beta" => "RTDC's integral term",
        "alpha" => "RTDC's proportional term",
        "k2" => "RC's filter (u becomes algebraic)",
        "ki" => "RC's integral term",
        "kd" => "RC's derivative term",
        "kp" => "RC's proportional term",
        _ => "a term of the controller",
    }
}

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    writeln!(o, "## Findings\n")?;
    let mut n = 0usize;
    let mut item = |o: &mut String, text: String| -> fmt::Result {
        n += 1;
        writeln!(o, "{n}. {text}")
    };
    if let Some(t) = table2_ranking(c) {
        item(o, t)?;
    }
    for name in c.scenario_names() {
        if name == TABLE2_SCENARIO {
            continue;
        }
        if let Some(t) = constrained_ranking(c, name) {
            item(o, t)?;
        }
    }
    if let Some(t) = theorem1(c) {
        item(o, t)?;
    }
    for t in switched_off(c) {
        item(o, t)?;
    }
    for t in on_constraint(c) {
        item(o, t)?;
    }
    for t in frozen_g(c) {
        item(o, t)?;
    }
    if let Some(t) = delay_margins(c) {
        item(o, t)?;
    }
    if let Some(t) = paper_values(c) {
        item(o, t)?;
    }
    if let Some(t) = penalty(c) {
        item(o, t)?;
    }
    for t in super::unknown_delay::findings(c) {
        item(o, t)?;
    }
    for t in super::planar::findings(c) {
        item(o, t)?;
    }
    writeln!(o)
}

fn abscissa(e: &TunedEntry) -> String {
    format!("{:+.2} 1/s", e.spectral_abscissa)
}

/// `table2`: who wins, whether the loops are stable, and the ranking from rest.
fn table2_ranking(c: &Ctx<'_>) -> Option<String> {
    let r = c.entry(TABLE2_SCENARIO, ControllerKind::Rtdc)?;
    let rc = c.entry(TABLE2_SCENARIO, ControllerKind::Rc)?;
    let study = &c.s.table2_seeds;
    let rtdc_wins = r.best_cost < rc.best_cost;
    let (w, l) = if rtdc_wins {
        ("RTDC", "RC")
    } else {
        ("RC", "RTDC")
    };
    let stability = match (r.stable, rc.stable) {
        (false, false) => format!(
            "only with linearly unstable loops (spectral abscissae RTDC {}, RC {}): the 10 s \
             fitness stays bounded through the cable's tension limits and the finite horizon",
            abscissa(r),
            abscissa(rc)
        ),
        (true, true) => format!(
            "with linearly stable loops (spectral abscissae RTDC {}, RC {})",
            abscissa(r),
            abscissa(rc)
        ),
        (rs, _) => format!(
            "with {} loop linearly unstable (spectral abscissae RTDC {}, RC {})",
            if rs { "RC's" } else { "RTDC's" },
            abscissa(r),
            abscissa(rc)
        ),
    };
    let seeds = study.ratio_spread.map_or(String::new(), |sp| {
        format!(
            "; RC/RTDC {} at the scenario's seed, median {} (range {}-{}) over {} seeds, against the paper's {}",
            study
                .ratio_rc_over_rtdc
                .first()
                .map_or("-".to_owned(), |v| significant(*v, 3)),
            significant(sp.median, 3),
            significant(sp.min, 3),
            significant(sp.max, 3),
            study.seeds.len(),
            super::paper_final_ratio(c.p).map_or("-".to_owned(), |r| significant(r, 3))
        )
    });
    let rest_rtdc_wins = r.fitness_from_rest < rc.fitness_from_rest;
    let rest = if rest_rtdc_wins == rtdc_wins {
        format!(
            "From rest (x(0) = 0) the ranking holds ({} vs {}).",
            fit(r.fitness_from_rest),
            fit(rc.fitness_from_rest)
        )
    } else {
        format!(
            "From rest (x(0) = 0) the ranking reverses: RTDC {} vs RC {}.",
            fit(r.fitness_from_rest),
            fit(rc.fitness_from_rest)
        )
    };
    let as_paper = if rtdc_wins {
        "as in the paper"
    } else {
        "unlike the paper"
    };
    Some(format!(
        "In `{TABLE2_SCENARIO}` (the paper's procedure as printed) {w} beats {l}, {as_paper} \
         (final fitness RTDC {} vs RC {}{seeds}), {} {stability}. {rest}",
        fit(r.best_cost),
        fit(rc.best_cost),
        if r.stable && rc.stable { "and" } else { "but" },
    ))
}

/// A constrained scenario: who wins and by how much.
fn constrained_ranking(c: &Ctx<'_>, name: &str) -> Option<String> {
    let r = c.entry(name, ControllerKind::Rtdc)?;
    let rc = c.entry(name, ControllerKind::Rc)?;
    let what = if r.stability_constraint {
        "with a stability constraint"
    } else {
        "without a stability constraint"
    };
    Some(match (entry_kind(r), entry_kind(rc)) {
        (CostKind::Bounded, CostKind::Bounded) if r.best_cost > 0.0 && rc.best_cost > 0.0 => {
            let (w, factor) = if rc.best_cost < r.best_cost {
                ("RC", r.best_cost / rc.best_cost)
            } else {
                ("RTDC", rc.best_cost / r.best_cost)
            };
            format!(
                "In `{name}` ({what}) {w} wins by a factor {} (RTDC {} vs RC {}).",
                significant(factor, 3),
                fit(r.best_cost),
                fit(rc.best_cost)
            )
        }
        _ => format!(
            "In `{name}` ({what}) not both tunings found a run within the bound and the constraint \
             (RTDC {}, RC {}), so no factor is given.",
            fit(r.best_cost),
            fit(rc.best_cost)
        ),
    })
}

/// Theorem 1's analytic certificate and the search that confirms it.
fn theorem1(c: &Ctx<'_>) -> Option<String> {
    let (name, f) = c.s.guub_feasibility.iter().next()?;
    let sc = c.scenario(name)?;
    let all_impossible = c.s.guub_feasibility.values().all(|f| f.analytic.impossible);
    let none_found = c.s.guub_feasibility.values().all(|f| !f.satisfiable);
    Some(if all_impossible {
        format!(
            "Theorem 1 cannot be satisfied: (15) forces alpha > 3/2, (14) then K > 10.5, and (16) \
             then needs gamma - G2/2 > {} while its largest value over gamma is {} for g in [{}, {}] \
             (every scenario's GUUB constants; docs/math.md ch. 4). The search over the RTDC box \
             confirms it{}: Remark 5's penalty never reaches 0 and no tuned controller carries a \
             GUUB certificate.",
            significant(f.analytic.required, 4),
            significant(f.analytic.sup_gamma_term, 4),
            significant(sc.coupling.lower_bound(), 3),
            significant(sc.coupling.upper_bound(), 3),
            if none_found {
                " (no point found where all four hold)"
            } else {
                " only in part (the search reports a satisfying point: see Theorem 1 below)"
            }
        )
    } else {
        "Theorem 1's analytic obstruction does not apply to every scenario's constants; see the \
         Theorem 1 section for the search."
            .to_owned()
    })
}

/// Gains a tuner drove to the lower end of their box.
fn switched_off(c: &Ctx<'_>) -> Vec<String> {
    let mut out = Vec::new();
    for (key, e) in in_run_order(c.s, &c.s.tuning) {
        let Some(sc) = c.scenario(&key.scenario) else {
            continue;
        };
        let boxes: Vec<(&str, [f64; 2])> = match key.controller {
            ControllerKind::Rtdc => {
                let b = &sc.search.rtdc;
                vec![
                    ("alpha", b.alpha),
                    ("beta", b.beta),
                    ("gamma", b.gamma),
                    ("k", b.k),
                ]
            }
            ControllerKind::Rc => {
                let b = &sc.search.rc;
                vec![
                    ("kp", b.kp),
                    ("ki", b.ki),
                    ("kd", b.kd),
                    ("k1", b.k1),
                    ("k2", b.k2),
                ]
            }
        };
        let off: Vec<String> = boxes
            .iter()
            .filter_map(|(name, [lo, hi])| {
                let v = *e.best_params.get(*name)?;
                (v <= lo + OFF_SHARE * (hi - lo)).then(|| {
                    format!(
                        "{} ({name} = {} in [{}, {}])",
                        meaning(name),
                        significant(v, 3),
                        significant(*lo, 3),
                        significant(*hi, 3)
                    )
                })
            })
            .collect();
        if let Some((last, rest)) = off.split_last() {
            let list = if rest.is_empty() {
                last.clone()
            } else {
                format!("{} and {last}", rest.join(", "))
            };
            out.push(format!("The `{key}` tuner switches off {list}."));
        }
    }
    out
}

/// Constrained winners whose spectral abscissa sits at the required decay rate.
fn on_constraint(c: &Ctx<'_>) -> Vec<String> {
    let mut out = Vec::new();
    for (key, e) in in_run_order(c.s, &c.s.tuning) {
        let Some(sc) = c.scenario(&key.scenario) else {
            continue;
        };
        let sc_c = &sc.tuning.stability_constraint;
        if !(e.stability_constraint && sc_c.enabled && sc_c.min_decay_rate_1_s > 0.0) {
            continue;
        }
        let rate = sc_c.min_decay_rate_1_s;
        if (e.spectral_abscissa + rate).abs() <= ON_CONSTRAINT_SHARE * rate {
            out.push(format!(
                "The `{key}` winner sits on the decay-rate constraint: its spectral abscissa is {:.6} \
                 1/s against the required -{} 1/s, so the optimum lies on the constraint's edge and \
                 the constraint, not the fitness alone, shapes it.",
                e.spectral_abscissa,
                significant(rate, 3)
            ));
        }
    }
    out
}

/// Winners stable at the nominal g that lose stability elsewhere in Assumption 5's range.
fn frozen_g(c: &Ctx<'_>) -> Vec<String> {
    let mut out = Vec::new();
    for (key, e) in in_run_order(c.s, &c.s.tuning) {
        if !e.stable || e.frozen_g.stable_everywhere {
            continue;
        }
        let (Some(first), Some(last)) = (e.frozen_g.abscissa.first(), e.frozen_g.abscissa.last())
        else {
            continue;
        };
        let where_ = match e.frozen_g.stable_range {
            Some([lo, hi]) if hi < last[0] && lo > first[0] => {
                format!("outside [{}, {}]", significant(lo, 3), significant(hi, 3))
            }
            Some([_, hi]) if hi < last[0] => format!("above about {}", significant(hi, 3)),
            Some([lo, _]) => format!("below about {}", significant(lo, 3)),
            None => "near the nominal g".to_owned(),
        };
        out.push(format!(
            "The `{key}` winner is stable at the nominal g = {} but not over Assumption 5's \
             range [{}, {}]: it loses stability for frozen g {where_} (a robust certificate over \
             g in the tuner's constraint would prevent it).",
            c.scenario(&key.scenario)
                .map_or("g0".to_owned(), |sc| significant(sc.coupling.offset, 3)),
            significant(first[0], 3),
            significant(last[0], 3)
        ));
    }
    out
}

/// The delay margins of the stable winners against their true delays.
fn delay_margins(c: &Ctx<'_>) -> Option<String> {
    let parts: Vec<String> = in_run_order(c.s, &c.s.tuning)
        .into_iter()
        .filter(|(_, e)| e.stable && e.crossing_below_s.is_none())
        .filter_map(|(k, e)| {
            e.crossing_above_s.map(|b| {
                format!(
                    "`{k}` up to tau = {} s ({:+.0} % over the true {} s)",
                    significant(b, 4),
                    100.0 * (b - e.tau_s) / e.tau_s,
                    significant(e.tau_s, 3)
                )
            })
        })
        .collect();
    (!parts.is_empty()).then(|| {
        format!(
            "The delay the paper calls unknown: the stable winners keep stability only up to a \
             little more than their true delay: {}.",
            parts.join(", ")
        )
    })
}

/// Paper values of Table 2 no run can score under our constants.
fn paper_values(c: &Ctx<'_>) -> Option<String> {
    use super::table2::{PaperCell, classify_paper_value};
    let sc = c.scenario(TABLE2_SCENARIO)?;
    let t2 = &c.p.table2;
    let bad: Vec<String> = [("RTDC", &t2.rtdc), ("RC", &t2.rc)]
        .iter()
        .flat_map(|(name, values)| {
            t2.iterations
                .iter()
                .zip(values.iter())
                .filter_map(move |(it, v)| match classify_paper_value(*v, sc) {
                    PaperCell::Gap | PaperCell::OffGrid(_) => {
                        Some(format!("{name}'s iteration-{it} {v}"))
                    }
                    _ => None,
                })
        })
        .collect();
    (!bad.is_empty()).then(|| {
        format!(
            "Table 2 prints values no run can score under constants consistent with its other cells \
             ({}): bounded runs score at most {}, failed ones {} - {} k. The paper's fitness or \
             constants differ from the ones it prints (see the Table 2 section of this report).",
            bad.join(", "),
            significant(sc.bounded_run_ceiling(), 4),
            significant(sc.fitness.j_max, 6),
            significant(sc.fitness.k_error * sc.time.step_s, 3)
        )
    })
}

/// What Remark 5's penalty does at the largest weight studied.
fn penalty(c: &Ctx<'_>) -> Option<String> {
    let (key, runs) = c.s.penalty.iter().next()?;
    let base = c.s.tuning.get(key)?;
    let last = runs.last()?;
    Some(format!(
        "Remark 5's penalty (weight 0 in the scenarios, the paper prints none): tuning `{key}` with \
         weight {} gives a fitness {} times the unpenalised optimum's ({} vs {}), a loop that is \
         {} and, from rest, a fitness of {}{}; the penalty falls only from {} to {}, since the \
         conditions cannot hold.",
        significant(last.weight, 3),
        significant(last.entry.cost_parts.fitness / base.cost_parts.fitness, 3),
        fit(last.entry.cost_parts.fitness),
        fit(base.cost_parts.fitness),
        if last.entry.stable {
            "linearly stable"
        } else {
            "linearly unstable"
        },
        fit(last.entry.fitness_from_rest),
        if last.entry.metrics_from_rest.outcome != tautline_control::metrics::RunEnd::Completed {
            " (a failed run: the error leaves the bound)"
        } else {
            ""
        },
        significant(base.cost_parts.guub_penalty, 4),
        significant(last.entry.cost_parts.guub_penalty, 4)
    ))
}
