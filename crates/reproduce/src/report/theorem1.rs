//! Theorem 1: the analytic certificate that (14)-(17) cannot hold together, the search over the
//! RTDC box that confirms it, and the conditions at each RTDC winner.

use std::fmt::{self, Write as _};

use tautline_model::format::significant;
use tautline_stability::FeasibilityReport;
use tautline_stability::guub::{PENALTY_FLOOR, PenaltyTerm};

use super::{Ctx, in_run_order, scenarios_in_run_order};

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    writeln!(o, "## Theorem 1: the GUUB conditions (14)-(17)\n")?;
    writeln!(
        o,
        "Each condition reads `lhs > rhs` in the gains (alpha, beta, gamma, K) and the scenario's \
         GUUB constants; its margin is `lhs - rhs` (positive when it holds).\n"
    )?;
    // One certificate per distinct outcome (scenarios with the same g range share it).
    let mut groups: Vec<(String, &FeasibilityReport, Vec<&str>)> = Vec::new();
    for (name, f) in scenarios_in_run_order(s, &s.guub_feasibility) {
        let g = c.scenario(name).map_or(String::new(), |sc| {
            format!(
                " for g in [{}, {}]",
                significant(sc.coupling.lower_bound(), 3),
                significant(sc.coupling.upper_bound(), 3)
            )
        });
        match groups
            .iter_mut()
            .find(|(gg, ff, _)| *gg == g && ff.analytic == f.analytic)
        {
            Some(group) => group.2.push(name),
            None => groups.push((g, f, vec![name])),
        }
    }
    for (g, f, names) in &groups {
        let names: Vec<String> = names.iter().map(|n| format!("`{n}`")).collect();
        writeln!(
            o,
            "The certificate ({}): (15) reads `alpha^3 > 3 alpha^2 / 2 + (terms >= 0)`, so \
             alpha > 3/2; (14) then needs K > 3 + 5 alpha > 10.5; and (16) then needs \
             `gamma - G2(gamma)/2 > 3/2 + 3 alpha + alpha^2/2 > {}`, where `G2` is `(gamma - g)^2` \
             at its worst g, while the largest value of its left side over gamma is {}{g}. {}\n",
            names.join(", "),
            significant(f.analytic.required, 4),
            significant(f.analytic.sup_gamma_term, 4),
            if f.analytic.impossible {
                "So the four conditions **cannot** hold together, whatever the gains and the free \
                 constants mu1, mu2, eta, tau_hat, tau_max, t_max (every dropped term is >= 0; \
                 docs/math.md ch. 4)."
            } else {
                "The certificate does not rule the conditions out here."
            }
        )?;
    }
    writeln!(
        o,
        "A search over the RTDC box confirms the certificate: it reports the largest smallest \
         margin it found, `max over the box of min_i margin_i` (positive iff all four hold at \
         once), and the smallest total violation it found, `min over the box of sum_i max(0, \
         -margin_i)`. Both are the best a search found, not proven optima.\n"
    )?;
    for (name, f) in scenarios_in_run_order(s, &s.guub_feasibility) {
        writeln!(
            o,
            "- `{name}`: over the RTDC search box, the largest smallest margin found is {} at \
             (alpha, beta, gamma, K) = ({}, {}, {}, {}), and the smallest total violation found {} \
             ({} condition evaluations): {}.",
            significant(f.best_min_margin, 5),
            significant(f.best_min_margin_at.alpha, 4),
            significant(f.best_min_margin_at.beta, 4),
            significant(f.best_min_margin_at.gamma, 4),
            significant(f.best_min_margin_at.k, 4),
            significant(f.min_total_violation, 5),
            f.evaluations,
            if f.satisfiable {
                "a point where all four hold was **found**"
            } else {
                "no point where all four hold, as the certificate says"
            }
        )?;
    }
    writeln!(
        o,
        "\nThe penalty of Remark 5 is `sum over the failing conditions of ({PENALTY_FLOOR} + ln(1 + \
         violation_i))`: 0 only when all four hold, unweighted here (the tuner's weight is the \
         scenario's `guub_penalty_weight`). Margins per condition are in `summary.json` \
         (`tuning.*.guub.margins`). At the RTDC winners:\n"
    )?;
    for (key, e) in in_run_order(s, &s.tuning) {
        let Some(g) = &e.guub else {
            continue;
        };
        let held: Vec<String> = g
            .margins
            .iter()
            .zip(g.penalty_terms.iter())
            .map(|(m, term)| match term {
                PenaltyTerm::Holds => format!("{} holds", m.name),
                PenaltyTerm::Violated { violation, .. } => {
                    format!("{} fails by {}", m.name, significant(*violation, 4))
                }
                PenaltyTerm::Capped { value } => format!(
                    "{} fails {} (its penalty term is the cap {}: an artefact that keeps the \
                     penalty finite, not a size)",
                    m.name,
                    if m.rhs_infinite {
                        "with an infinite right side (a gain at 0 divides it)"
                    } else {
                        "by more than f64::MAX"
                    },
                    significant(*value, 5)
                ),
            })
            .collect();
        writeln!(
            o,
            "- winner of `{key}`: {}; penalty {}{}.",
            held.join(", "),
            significant(g.penalty, 5),
            if g.penalty_capped {
                format!(
                    " (with the cap; from the finite violations alone {})",
                    significant(g.penalty_finite_part, 5)
                )
            } else {
                String::new()
            }
        )?;
    }
    writeln!(o)
}
