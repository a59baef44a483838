//! The figures embedded in `report.md`, each with a caption that says what to see in it.

use std::fmt::{self, Write as _};

/// The caption of a figure by its file stem (`figure8-table2`, `roots-cable-20m-rc`, ...).
pub(crate) fn caption(stem: &str) -> String {
    let (base, scenario) = match stem.split_once('-') {
        Some((b, rest)) => (b, rest),
        None => (stem, ""),
    };
    match base {
        "figure2" => {
            "Figure 2: the wind drag a tethered UAV holds at full lift against its pitch, \
            one curve per cable angle, eq. (2). Only the solid parts are physical: left of alpha_c \
            (shaded, curves dashed) the equilibrium needs T < 0, a cable that pushes. The grid \
            maximum next to the paper's 263 N sits at the theta = 0.1 rad edge of the grid and \
            needs a tension above the 150 N limit."
                .to_owned()
        }
        "figure3" => "Figure 3: the free UAV's drag G cot(alpha), eq. (1), falls from its maximum \
            (the paper's 37.6 N) at the critical pitch alpha_c to 0 at pi/2; below alpha_c the UAV \
            cannot hover."
            .to_owned(),
        "figure4" => {
            "Figure 4: the best tethered drag D*(theta) against the cable angle. It falls \
            steeply from small angles to the free UAV's 37.6 N near theta = 1.18-1.22 rad (the \
            paper's critical angle where it meets the rounded value, 1.2203 rad exactly); the \
            working (150 N) and break (200 N) tension limits cut its small-angle peak."
                .to_owned()
        }
        "figure5" | "figure6" => {
            let ctrl = if base == "figure5" { "RTDC" } else { "RC" };
            format!(
                "{} ({ctrl}, scenario `{scenario}`): the best fitness per iteration on a log axis, \
                 with the paper's Table 2 values as triangles where it prints them, and below it \
                 each gain of the best hawk on its own axis. See where the fitness stops falling, \
                 how far the paper's points sit from our curve, and which gains end at an edge of \
                 their box (a term switched off).",
                if base == "figure5" {
                    "Figure 5"
                } else {
                    "Figure 6"
                }
            )
        }
        "figure7" => format!(
            "Figure 7 (scenario `{scenario}`): the disturbance d = d1 + d2 the loops ride out, a \
             slow 7 + sin(2t) gust plus a small fast term; its 7 m/s^2 mean is what the cable \
             holds with about 10 N."
        ),
        "figure8" => format!(
            "Figure 8 (scenario `{scenario}`): the position error of the tuned RTDC and RC loops \
             against the 0.1 m and 0.01 m bands and the 2 s mark the paper cites. See whether a \
             curve enters a band and stays there; the paper claims RTDC is within 0.1 m by 2 s \
             and within 0.01 m after."
        ),
        "figure9" => format!(
            "Figure 9 (scenario `{scenario}`): the commanded (bold) and delayed applied (faint) \
             cable tension of each loop between the 0 N floor (a cable cannot push; black dotted) \
             and the 150 N working maximum (purple dashed). See how long each loop sits on a \
             limit: what the linearised analysis leaves out."
        ),
        "roots" => format!(
            "Rightmost characteristic roots of the tuned loop `{}`, linearised at g = 1. A root \
             right of Re s = 0 means the loop is linearly unstable.",
            scenario
                .rsplit_once('-')
                .map_or(scenario.to_owned(), |(sc, c)| format!("{sc}.{c}"))
        ),
        "unknown" if scenario.starts_with("delay-fitness-vs-tau-") => format!(
            "The {} winners on the unknown-delay plant at its nominal values, the plant delay \
             swept up to the controller's bound tau_max: the fitness of the nonlinear loop on a \
             log axis (a failed run sits near J_max). See which winner stays low across the \
             whole range, and where each one starts to fail.",
            scenario.rsplit('-').next().unwrap_or("").to_uppercase()
        ),
        "unknown" if scenario.starts_with("delay-abscissa-vs-tau-") => format!(
            "The {} winners: the spectral abscissa of the linearised loop (g at its nominal \
             offset) for plant delays up to twice tau_max. Below 0 the linear loop is stable; \
             see where each curve crosses 0 (its delay margin) and how far below -0.1 1/s (the \
             certificate's margin) it stays over [0.05, 0.2] s.",
            scenario.rsplit('-').next().unwrap_or("").to_uppercase()
        ),
        "planar" if scenario == "transmission-delay" => "The winch-to-UAV tension delay of \
            the lumped elastic cable against its length (the UAV end clamped at the hover point, a \
            step in winch force): the dead time to 10 % of the step (blue), the FOPDT dead time \
            (red), the axial wave's travel time L sqrt(mu/EA) (black, short dashes), the input \
            delay the scenarios model (magenta, long dashes) and the paper's measured lower bound \
            at 50 m (green triangle). See whether the cable's own delay follows the axial wave and \
            how far below the triangle it stays at 50 m: what it lacks is not the cable's."
            .to_owned(),
        "planar" if scenario.starts_with("cable-runs-") => format!(
            "The winners run on the lumped elastic cable at {} (those that fail there, or every \
             winner when none fails): the position error (top), the cable's tension at the winch \
             (solid) and at the UAV (faint) (middle), and the first run's cable shape at the \
             recorded instants (bottom). See when each run leaves the error bound, whether the \
             two ends' tensions part before it, and how far the cable sags.",
            scenario
                .strip_prefix("cable-runs-")
                .and_then(|l| l.strip_suffix('m'))
                .map_or("its length".to_owned(), |l| format!("{l} m"))
        ),
        _ => format!("Figure `{stem}`."),
    }
}

/// Embeds `stems` (SVG files under `figures/`) with their captions; `lead` is written first.
pub(super) fn embed(o: &mut String, stems: &[&str], lead: Option<&str>) -> fmt::Result {
    if let Some(l) = lead {
        writeln!(o, "{l}\n")?;
    }
    for stem in stems {
        let cap = caption(stem);
        writeln!(o, "![{stem}](figures/{stem}.svg)\n")?;
        writeln!(o, "*{cap}*\n")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_reproduced_figure_has_its_own_caption() {
        for stem in [
            "planar-cable-runs-50m",
            "figure2",
            "figure3",
            "figure4",
            "figure5-table2",
            "figure6-cable-20m",
            "figure7-table2",
            "figure8-cable-20m",
            "figure9-table2",
            "roots-cable-20m-rc",
            "unknown-delay-fitness-vs-tau-rtdc",
            "unknown-delay-abscissa-vs-tau-rc",
            "planar-transmission-delay",
        ] {
            assert!(!caption(stem).starts_with("Figure `"), "{stem}");
        }
        assert!(caption("figure6-cable-20m").contains("RC, scenario `cable-20m`"));
        assert!(caption("roots-cable-20m-rc").contains("`cable-20m.rc`"));
        let mut o = String::new();
        embed(&mut o, &["figure2"], None).unwrap();
        assert!(o.starts_with("![figure2](figures/figure2.svg)"));
    }
}
