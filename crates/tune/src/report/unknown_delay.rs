//! Under the unknown delay: the nominal and robust winners on the `unknown-delay` scenario's
//! realisations (Monte Carlo, certificate, delay sweeps) and a verdict in numbers.

use std::fmt::{self, Write as _};

use tautline_control::ControllerKind;
use tautline_model::format::significant;

use super::figures::embed;
use super::{Ctx, fit};
use crate::robust::Quantiles;
use crate::unknown_delay::{RobustnessEntry, label};

/// The rows in reading order: where the winner was tuned, and its objective.
const ROWS: [(&str, &str); 4] = [
    ("table2", "nominal"),
    ("cable-20m", "nominal"),
    ("unknown-delay", "mean"),
    ("unknown-delay", "worst"),
];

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
        "certified".to_owned()
    } else {
        match (c.worst_abscissa, c.at_tau_s) {
            (Some(a), Some(t)) if a > -c.margin => format!(
                "no: abscissa {} 1/s at tau = {} s",
                significant(a, 3),
                significant(t, 3)
            ),
            _ => "undecided".to_owned(),
        }
    }
}

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    let st = &s.robustness_setup;
    let r = &st.region;
    let entry = |tuned_on: &str, kind: ControllerKind, objective: &str| {
        s.robustness
            .get(tuned_on)
            .and_then(|m| m.get(kind.name()))
            .and_then(|m| m.get(objective))
    };
    writeln!(o, "## Under the unknown delay\n")?;
    writeln!(
        o,
        "The paper's title promises control under an *unknown* input delay. Scenario `{}` is the \
         `cable-20m` plant with the delay drawn uniformly in [{}, {}] s (on the 1 ms step grid), \
         the mass, the drag coefficient, the coupling offset (frozen g in [{}, {}]) and the \
         disturbance phases drawn, and a Dryden gust (its `description` says every choice). Each \
         winner below runs the full nonlinear loop (cable limits, anti-windup, stop at the error \
         bound) on the same {} realisations of seed {} (common random numbers); a *failure* is a \
         run whose error leaves the bound. The robust winners were tuned by HHO at {} hawks x {} \
         iterations (smaller than the paper's 1000 x 100, to keep the reproduction within its \
         time budget) over the first {} of those realisations with the margin {} 1/s required on a grid of the box \
         (docs/math.md ch. 10); the certificate column is the full certificate of that margin \
         over the box (docs/math.md s. 5c). The `unknown-delay` scenario's nominal realisation is \
         `cable-20m`, so its nominal winners are that scenario's.\n",
        st.scenario,
        r.tau_s[0],
        r.tau_s[1],
        significant(r.g[0], 3),
        significant(r.g[1], 3),
        st.mc_samples,
        st.seed,
        st.population,
        st.iterations,
        st.objective_samples,
        r.margin,
    )?;
    writeln!(
        o,
        "| tuned on, objective | controller | failure probability (95 % interval) | fitness p50 / p90 / max | peak tension p99 (N) | settling to 0.1 m, p90 (s) | certificate over the box |\n|---|---|---|---|---|---|---|"
    )?;
    for kind in ControllerKind::ALL {
        for (tuned_on, objective) in ROWS {
            let Some(e) = entry(tuned_on, kind, objective) else {
                continue;
            };
            writeln!(
                o,
                "| {} | {} | {} ({} to {}) | {} / {} / {} | {} | {} | {} |",
                label(tuned_on, objective),
                kind.name().to_uppercase(),
                pct(e.failure_probability),
                pct(e.failure_ci95[0]),
                pct(e.failure_ci95[1]),
                q(&e.fitness_quantiles, |q| finite(q.p50.0)),
                q(&e.fitness_quantiles, |q| finite(q.p90.0)),
                q(&e.fitness_quantiles, |q| finite(q.max.0)),
                q(&e.peak_tension_n_quantiles, |q| finite(q.p99.0)),
                q(&e.settle_time_s_quantiles, |q| finite(q.p90.0)),
                cert(e),
            )?;
        }
    }
    writeln!(o)?;

    // The verdict.
    let best = |kind: ControllerKind| {
        ROWS.iter()
            .filter_map(|(t, ob)| entry(t, kind, ob).map(|e| (label(t, ob), e)))
            .min_by(|a, b| a.1.failure_probability.total_cmp(&b.1.failure_probability))
    };
    let nominal = |kind| entry("cable-20m", kind, "nominal");
    if let (Some(nr), Some(nc)) = (nominal(ControllerKind::Rtdc), nominal(ControllerKind::Rc)) {
        writeln!(
            o,
            "**Verdict on the paper's claim.** Tuned as the paper tunes it (nominal delay 0.1 s), \
             RTDC fails {} of the realisations (95 % interval {} to {}) and RC {} ({} to {}).",
            pct(nr.failure_probability),
            pct(nr.failure_ci95[0]),
            pct(nr.failure_ci95[1]),
            pct(nc.failure_probability),
            pct(nc.failure_ci95[0]),
            pct(nc.failure_ci95[1]),
        )?;
    }
    if let (Some((lr, er)), Some((lc, ec))) = (best(ControllerKind::Rtdc), best(ControllerKind::Rc))
    {
        let (pick, pl, pe, other) = if er.failure_probability <= ec.failure_probability {
            ("RTDC", &lr, er, ec)
        } else {
            ("RC", &lc, ec, er)
        };
        // Overlapping 95 % intervals: the difference is not resolved by the samples.
        let overlap = pe.failure_ci95[1] >= other.failure_ci95[0];
        writeln!(
            o,
            "The most robust RTDC is the `{lr}` winner ({} failures, certificate: {}); the most \
             robust RC is the `{lc}` winner ({} failures, certificate: {}). **A practitioner \
             facing this delay range should pick {pick}, tuned `{pl}`**: {} of the realisations \
             fail, the least of all winners here{}.\n",
            pct(er.failure_probability),
            cert(er),
            pct(ec.failure_probability),
            cert(ec),
            pct(pe.failure_probability),
            if overlap {
                " (the two controllers' 95 % intervals overlap: the samples do not separate them; \
                 a tie goes to RTDC, the paper's controller)"
            } else {
                ""
            },
        )?;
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

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}
