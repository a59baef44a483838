//! Under the unknown delay: the nominal, robust and rule-tuned winners on the `unknown-delay`
//! scenario's realisations. The section leads with the oracle's share of survivable draws and the
//! failure probabilities on them; every verdict between two winners is a paired test on the same
//! draws (McNemar on the failures, the sign test on the fitness); the front shows what the
//! certified margin costs; one line gives the numbers under the linearised gust
//! (`unknown-delay-linear`).

use std::fmt::{self, Write as _};

use tautline_control::ControllerKind;
use tautline_model::format::significant;

use super::figures::embed;
use super::{Ctx, fit};
use crate::entries::{
    BASELINE_OBJECTIVE, BASELINE_TUNED_ON, FRONT_MARGINS, LinearGustLine, NOMINAL_SCENARIO,
    PairedEntry, RobustnessEntry, entry_key, front_objective, label,
};
use tautline_tune::robust::Quantiles;

/// A paired difference counts at this level.
const ALPHA: f64 = 0.05;

/// A p-value as text: below `f64`'s range it is 0, which the text says as a bound.
fn pv(p: f64) -> String {
    if p < 1e-300 {
        "< 1e-300".to_owned()
    } else {
        format!("= {}", significant(p, 2))
    }
}

fn pct(p: f64) -> String {
    format!("{} %", significant(100.0 * p, 3))
}

fn q(q: &Option<Quantiles>, f: impl Fn(&Quantiles) -> Option<f64>) -> String {
    match q.as_ref().map(f) {
        Some(Some(v)) => fit(v),
        Some(None) => "never".to_owned(),
        None => "-".to_owned(),
    }
}

fn cert(e: &RobustnessEntry) -> String {
    let c = &e.certificate;
    if c.certified {
        format!("certified at {} 1/s", c.margin)
    } else {
        match (c.worst_abscissa, c.at_tau_s) {
            (Some(a), Some(t)) if a > -c.margin => format!(
                "no at {} 1/s: abscissa {} 1/s at tau = {} s",
                c.margin,
                significant(a, 3),
                significant(t, 3)
            ),
            _ => format!("undecided at {} 1/s", c.margin),
        }
    }
}

/// The winners in reading order: `(tuned on, controller, objective)`.
fn rows(c: &Ctx<'_>) -> Vec<(String, ControllerKind, String)> {
    let s = c.s;
    let own = s.robustness_setup.region.margin;
    let mut out = Vec::new();
    for kind in ControllerKind::ALL {
        let mut objectives: Vec<(String, String)> = vec![
            ("table2".to_owned(), "nominal".to_owned()),
            (NOMINAL_SCENARIO.to_owned(), "nominal".to_owned()),
            ("unknown-delay".to_owned(), "mean".to_owned()),
            ("unknown-delay".to_owned(), "worst".to_owned()),
        ];
        for m in FRONT_MARGINS {
            objectives.push(("unknown-delay".to_owned(), front_objective(m, own)));
        }
        for (t, o) in objectives {
            if get(c, &t, kind, &o).is_some() {
                out.push((t, kind, o));
            }
        }
    }
    if get(c, BASELINE_TUNED_ON, ControllerKind::Rc, BASELINE_OBJECTIVE).is_some() {
        out.push((
            BASELINE_TUNED_ON.to_owned(),
            ControllerKind::Rc,
            BASELINE_OBJECTIVE.to_owned(),
        ));
    }
    out
}

fn get<'a>(
    c: &Ctx<'a>,
    tuned_on: &str,
    kind: ControllerKind,
    objective: &str,
) -> Option<&'a RobustnessEntry> {
    c.s.robustness
        .get(tuned_on)
        .and_then(|m| m.get(kind.name()))
        .and_then(|m| m.get(objective))
}

/// The name of a winner in the text: `RC cable-20m nominal`, `the SIMC PID`.
fn name(tuned_on: &str, kind: ControllerKind, objective: &str) -> String {
    if tuned_on == BASELINE_TUNED_ON {
        "the SIMC PID".to_owned()
    } else {
        format!(
            "{} `{}`",
            kind.name().to_uppercase(),
            label(tuned_on, objective)
        )
    }
}

/// The verdict of a paired failure test, `a` and `b` named.
fn failure_verdict(a: &str, b: &str, p: &PairedEntry) -> String {
    let f = &p.feasible;
    let counts = format!(
        "{} feasible draws only {a} fails, {} only {b} (p {})",
        f.only_a_fails,
        f.only_b_fails,
        pv(f.p_value)
    );
    match f.winner_a(ALPHA) {
        Some(true) => format!("{a} beats {b} on failures: {counts}"),
        Some(false) => format!("{b} beats {a} on failures: {counts}"),
        None => format!("{a} and {b} are not separated on failures: {counts}"),
    }
}

/// The verdict of a paired fitness sign test.
fn fitness_verdict(a: &str, b: &str, p: &PairedEntry) -> String {
    let t = &p.fitness_feasible;
    let counts = format!(
        "lower fitness on {} feasible draws for {a}, {} for {b} (p {})",
        t.a_better,
        t.b_better,
        pv(t.p_value)
    );
    if t.p_value < ALPHA && t.a_better != t.b_better {
        let (w, l) = if t.a_better > t.b_better {
            (a, b)
        } else {
            (b, a)
        };
        format!("{w} regulates better than {l}: {counts}")
    } else {
        format!("{a} and {b} are not separated on fitness: {counts}")
    }
}

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    let st = &s.robustness_setup;
    let r = &st.region;
    writeln!(o, "## Under the unknown delay\n")?;
    writeln!(
        o,
        "The paper's title promises control under an *unknown* input delay. Scenario `{}` is the \
         `cable-20m` plant with the delay drawn uniformly in [{}, {}] s (on the 1 ms step grid), \
         the mass, the drag coefficient, the coupling offset (frozen g in [{}, {}]) and the \
         disturbance phases drawn, and a Dryden gust whose push is the drag of the relative wind \
         (kept quadratic) at an intensity consistent with the mean wind (its `description` says \
         every choice). Each winner runs the full nonlinear loop (cable limits, anti-windup, stop \
         at the error bound) on the same {} realisations of seed {} (common random numbers); a \
         *failure* is a run whose error leaves the bound. The **oracle** (docs/math.md ch. 10) \
         asks of each realisation whether *any* admissible cable input, chosen knowing the future \
         and the true delay, keeps the bound: only failures on the draws it proves feasible are \
         the controller's.\n",
        st.scenario,
        r.tau_s[0],
        r.tau_s[1],
        significant(r.g[0], 3),
        significant(r.g[1], 3),
        st.mc_samples,
        st.seed,
    )?;
    let rows = rows(c);
    if let Some(o_s) = rows
        .iter()
        .find_map(|(t, k, ob)| get(c, t, *k, ob).and_then(|e| e.oracle))
    {
        writeln!(
            o,
            "**The oracle:** {} of the {} realisations are survivable by some admissible input \
             ({} feasible), {} are not ({} infeasible: every winner fails them), {} are undecided.\n",
            pct(o_s.feasible as f64 / st.mc_samples.max(1) as f64),
            st.mc_samples,
            o_s.feasible,
            o_s.infeasible,
            pct(o_s.infeasible as f64 / st.mc_samples.max(1) as f64),
            o_s.undecided,
        )?;
    }
    let f = &st.front;
    writeln!(
        o,
        "The winners: the nominal ones (`table2`: the paper's procedure on the nominal plant; \
         `cable-20m`: the same with a decay-rate constraint the paper does not have, so not tuned \
         as the paper tunes); `mean` and `worst` over the first {} realisations (all of them, whether \
         the oracle proves them feasible or not) at {} hawks x {} iterations with the margin {} 1/s required \
         on a grid of the box; `failures` over the first {} realisations the oracle proves \
         feasible (indices 0 to {} examined), ranked by failures first and then by the fitness of \
         the completed runs (a failure costs the same however late it comes), at {} hawks x {} \
         iterations for each certified margin of the front ({} 1/s); and the SIMC PID, tuned by \
         Skogestad's rule for the double integrator with the delay bound tau_max = {} s \
         (Kp = {}, Ki = {}, Kd = {}; docs/math.md ch. 10). The population and iterations are \
         smaller than the paper's 1000 x 100 to keep the reproduction within its time budget. \
         The certificate column is the full certificate over the box at the margin the winner was \
         tuned for (docs/math.md s. 5c); \"delay only\" is the exact failure probability with only \
         the delay drawn (every grid delay with its weight).\n",
        st.objective_samples,
        st.population,
        st.iterations,
        r.margin,
        f.samples,
        f.scanned.saturating_sub(1),
        f.population,
        f.iterations,
        f.margins_1_s
            .iter()
            .map(|m| m.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        st.baseline.theta_s,
        significant(st.baseline.rc_params[0], 4),
        significant(st.baseline.rc_params[1], 4),
        significant(st.baseline.rc_params[2], 4),
    )?;
    winners_table(o, c, &rows)?;
    writeln!(o)?;
    for line in verdicts(c) {
        writeln!(o, "* {line}")?;
    }
    writeln!(o, "\nAgainst the rule-tuned baseline:\n")?;
    for line in baseline_verdicts(c) {
        writeln!(o, "* {line}")?;
    }
    writeln!(o)?;
    front(o, c)?;
    if let Some(l) = &st.linear_gust {
        linear_gust(o, l)?;
    }
    embed(
        o,
        &[
            "unknown-delay-fitness-vs-tau-rtdc",
            "unknown-delay-fitness-vs-tau-rc",
            "unknown-delay-abscissa-vs-tau-rtdc",
            "unknown-delay-abscissa-vs-tau-rc",
        ],
        None,
    )
}

/// The winners' table: failures on the feasible and on all draws, the delay-only share,
/// settling, errors, fitness and tension quantiles, the certificate.
fn winners_table(
    o: &mut String,
    c: &Ctx<'_>,
    rows: &[(String, ControllerKind, String)],
) -> fmt::Result {
    writeln!(
        o,
        "| winner | failures on feasible draws (95 % interval) | failures, all draws | delay only | settled to 0.1 m | second-half max \\|e\\| of completed runs, p50 / p90 (m) | fitness p50 / p90 | peak tension p99 (N) | certificate |\n|---|---|---|---|---|---|---|---|---|"
    )?;
    for (t, k, ob) in rows {
        let Some(e) = get(c, t, *k, ob) else { continue };
        let feas = e.oracle.map_or("-".to_owned(), |o| {
            format!(
                "{} ({} to {})",
                pct(o.p_fail_feasible),
                pct(o.p_fail_feasible_ci95[0]),
                pct(o.p_fail_feasible_ci95[1])
            )
        });
        writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} / {} | {} / {} | {} | {} |",
            name(t, *k, ob),
            feas,
            pct(e.failure_probability),
            e.delay_only
                .map_or("-".to_owned(), |d| pct(d.failure_probability)),
            pct(e.settled_share),
            q(&e.completed_second_half_max_abs_error_m_quantiles, |q| {
                finite(q.p50.0)
            }),
            q(&e.completed_second_half_max_abs_error_m_quantiles, |q| {
                finite(q.p90.0)
            }),
            q(&e.fitness_quantiles, |q| finite(q.p50.0)),
            q(&e.fitness_quantiles, |q| finite(q.p90.0)),
            q(&e.peak_tension_n_quantiles, |q| finite(q.p99.0)),
            cert(e),
        )?;
    }
    Ok(())
}

/// The paragraph on the linearised gust's study (scenario `unknown-delay-linear`).
fn linear_gust(o: &mut String, l: &LinearGustLine) -> fmt::Result {
    let mut parts = Vec::new();
    for kind in ControllerKind::ALL {
        if let Some(e) = l
            .entries
            .get(&entry_key(NOMINAL_SCENARIO, kind.name(), "nominal"))
        {
            let infeasible = e.oracle.map_or(0, |o| o.infeasible);
            parts.push(format!(
                "{} `cable-20m nominal` fails {} ({} on the feasible ones; {} of the draws infeasible)",
                kind.name().to_uppercase(),
                pct(e.failure_probability),
                e.oracle
                    .map_or("-".to_owned(), |o| pct(o.p_fail_feasible)),
                pct(infeasible as f64 / l.samples.max(1) as f64),
            ));
        }
    }
    writeln!(
        o,
        "**With the gust linearised** (scenario `{}`: the drag linearised about the mean \
         wind, moderate intensity, {} samples): {}. There most failures are the \
         disturbance's, not the controllers'.\n",
        l.scenario,
        l.samples,
        parts.join("; ")
    )?;
    Ok(())
}

/// The paired verdicts: each controller's failures-first winners against its nominal winner, and
/// RTDC against RC.
/// A winner: where it was tuned, its controller, its objective.
type Who<'a> = (&'a str, ControllerKind, &'a str);

/// The paired verdict line of `a` against `b` (failures, then fitness), if both were compared.
fn verdict_line(c: &Ctx<'_>, a: Who<'_>, b: Who<'_>) -> Option<String> {
    let p = get(c, a.0, a.1, a.2)?
        .paired
        .get(&entry_key(b.0, b.1.name(), b.2))?;
    let (na, nb) = (name(a.0, a.1, a.2), name(b.0, b.1, b.2));
    Some(format!(
        "{}; {}.",
        failure_verdict(&na, &nb, p),
        fitness_verdict(&na, &nb, p)
    ))
}

pub(super) fn verdicts(c: &Ctx<'_>) -> Vec<String> {
    let own = c.s.robustness_setup.region.margin;
    let robust = front_objective(own, own);
    let mut out = Vec::new();
    // Each controller's failures-first winner at each certified margin (largest first) against
    // its nominal winner; a margin whose winner was carried from a larger one repeats nothing.
    for kind in ControllerKind::ALL {
        for &m in FRONT_MARGINS.iter().rev() {
            let ob = front_objective(m, own);
            let carried = get(c, "unknown-delay", kind, &ob)
                .and_then(|e| e.tuning.as_ref())
                .is_some_and(|r| r.found_at_margin_1_s.is_some() && r.found_by_objective.is_none());
            if !carried {
                out.extend(verdict_line(
                    c,
                    ("unknown-delay", kind, &ob),
                    (NOMINAL_SCENARIO, kind, "nominal"),
                ));
            }
        }
    }
    for (t, ob) in [
        (NOMINAL_SCENARIO, "nominal"),
        ("unknown-delay", robust.as_str()),
    ] {
        out.extend(verdict_line(
            c,
            (t, ControllerKind::Rtdc, ob),
            (t, ControllerKind::Rc, ob),
        ));
    }
    out
}

/// Every tuned winner against the SIMC PID, paired.
pub(super) fn baseline_verdicts(c: &Ctx<'_>) -> Vec<String> {
    let own = c.s.robustness_setup.region.margin;
    let robust = front_objective(own, own);
    let pid = (BASELINE_TUNED_ON, ControllerKind::Rc, BASELINE_OBJECTIVE);
    let mut out = Vec::new();
    for kind in ControllerKind::ALL {
        for (t, ob) in [
            ("table2", "nominal"),
            (NOMINAL_SCENARIO, "nominal"),
            ("unknown-delay", robust.as_str()),
        ] {
            out.extend(verdict_line(c, (t, kind, ob), pid));
        }
    }
    out
}

/// The front: for each controller, the failures-first winner at each certified margin.
fn front(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let own = c.s.robustness_setup.region.margin;
    writeln!(
        o,
        "**What the certificate costs** (the front: the best failures-first winner certified at \
         each margin or above, tuned on the same feasible draws; a winner certified at a larger \
         margin keeps every smaller one, so each margin's tuning is compared with the last, and \
         the largest with the `mean` and `worst` winners, ranked by the same cost):\n"
    )?;
    writeln!(
        o,
        "| controller | margin (1/s) | failures on feasible draws (all draws) | settled to 0.1 m | fitness p50 | found by the tuning at margin | certificate |\n|---|---|---|---|---|---|---|"
    )?;
    for kind in ControllerKind::ALL {
        for m in FRONT_MARGINS {
            let ob = front_objective(m, own);
            let Some(e) = get(c, "unknown-delay", kind, &ob) else {
                continue;
            };
            let run = e.tuning.as_ref();
            let found_at = run.and_then(|r| r.found_at_margin_1_s).unwrap_or(m);
            let found = match run.and_then(|r| r.found_by_objective.as_deref()) {
                Some(by) => format!("{found_at} (`{by}`)"),
                None => found_at.to_string(),
            };
            writeln!(
                o,
                "| {} | {} | {} ({}) | {} | {} | {} | {} |",
                kind.name().to_uppercase(),
                m,
                e.oracle.map_or("-".to_owned(), |o| pct(o.p_fail_feasible)),
                pct(e.failure_probability),
                pct(e.settled_share),
                q(&e.fitness_quantiles, |q| finite(q.p50.0)),
                found,
                cert(e),
            )?;
        }
    }
    writeln!(o)
}

/// The section's conclusions for the Findings at the top.
pub(super) fn findings(c: &Ctx<'_>) -> Vec<String> {
    let st = &c.s.robustness_setup;
    let mut out = Vec::new();
    let rows = rows(c);
    if let Some(o_s) = rows
        .iter()
        .find_map(|(t, k, ob)| get(c, t, *k, ob).and_then(|e| e.oracle))
    {
        let mut worst: Option<(String, f64)> = None;
        let mut best: Option<(String, f64)> = None;
        for (t, k, ob) in &rows {
            if let Some(p) = get(c, t, *k, ob)
                .and_then(|e| e.oracle)
                .map(|o| o.p_fail_feasible)
            {
                let n = name(t, *k, ob);
                if worst.as_ref().is_none_or(|w| p > w.1) {
                    worst = Some((n.clone(), p));
                }
                if best.as_ref().is_none_or(|b| p < b.1) {
                    best = Some((n, p));
                }
            }
        }
        if let (Some((bn, bp)), Some((wn, wp))) = (best, worst) {
            out.push(format!(
                "**Under the unknown delay** (`{}`, {} realisations): the oracle proves {} of them \
                 survivable by some admissible cable input ({} infeasible, {} undecided); on those, \
                 the winners fail between {} ({bn}) and {} ({wn}).",
                st.scenario,
                st.mc_samples,
                o_s.feasible,
                o_s.infeasible,
                o_s.undecided,
                pct(bp),
                pct(wp),
            ));
        }
    }
    out.extend(certificate_cost(c));
    // The robust-against-nominal and RTDC-against-RC verdicts; the baselines' are in the section.
    let v = verdicts(c);
    if !v.is_empty() {
        out.push(format!(
            "Paired on the same draws (McNemar on the failures, the sign test on the fitness, \
             p < {ALPHA}): {}",
            v.join(" ")
        ));
    }
    out
}

/// The front read against the nominal winner, per controller: what a certified margin costs on
/// the feasible draws, and whether the nominal winner itself holds a certificate.
fn certificate_cost(c: &Ctx<'_>) -> Vec<String> {
    let own = c.s.robustness_setup.region.margin;
    let mut parts = Vec::new();
    for kind in ControllerKind::ALL {
        let Some(nom) = get(c, NOMINAL_SCENARIO, kind, "nominal") else {
            continue;
        };
        let p = |e: &RobustnessEntry| e.oracle.map_or("-".to_owned(), |o| pct(o.p_fail_feasible));
        let front: Vec<String> = FRONT_MARGINS
            .iter()
            .filter_map(|&m| {
                get(c, "unknown-delay", kind, &front_objective(m, own))
                    .map(|e| format!("{} at {m} 1/s", p(e)))
            })
            .collect();
        if front.is_empty() {
            continue;
        }
        let cert_c = &nom.certificate;
        let unstable = match (cert_c.worst_abscissa, cert_c.at_tau_s) {
            (Some(a), Some(t)) if !cert_c.certified && a > 0.0 => format!(
                ", its linear loop unstable at tau = {} s (abscissa +{} 1/s), so its record \
                 rests on the horizon ending before the instability grows",
                significant(t, 3),
                significant(a, 3),
            ),
            _ => String::new(),
        };
        parts.push(format!(
            "{} `cable-20m nominal` fails {} of the feasible draws ({}{unstable}); the best \
             certified winners found fail {}",
            kind.name().to_uppercase(),
            p(nom),
            cert(nom),
            front.join(", ")
        ));
    }
    if parts.is_empty() {
        return Vec::new();
    }
    vec![format!(
        "**What the certificate costs:** {}. A certified winner can beat a nominal one only where \
         the nominal one fails feasible draws: one that fails none is a floor no winner can go \
         below.",
        parts.join("; ")
    )]
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}
