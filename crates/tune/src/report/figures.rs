//! The figures embedded in `report.md`, each with a caption that says what to see in it.

use std::fmt::{self, Write as _};

/// The caption of a figure by its file stem (`figure8-table2`, `roots-cable-20m-rc`, ...).
pub(crate) fn caption(stem: &str) -> String {
    let (base, scenario) = match stem.split_once('-') {
        Some((b, rest)) => (b, rest),
        None => (stem, ""),
    };
    match base {
        "figure2" => "Figure 2: the drag a tethered UAV can hold against its pitch, one curve per \
            cable angle. See the drag grow as the cable flattens (small theta) and the grey \
            stretch left of alpha_c, where the cable would have to push (T < 0): the algebra of \
            eq. (2), not a state the cable can hold. The grid maximum sits at the theta = 0.1 rad \
            edge and needs a tension above the 150 N limit."
            .to_owned(),
        "figure3" => "Figure 3: the free UAV's drag against its pitch, eq. (1). See the curve end at \
            the critical pitch alpha_c, where lift is spent on weight, at the 37.6 N maximum."
            .to_owned(),
        "figure4" => "Figure 4: the best tethered drag against the cable angle, with and without the \
            tension limits. See where it crosses the free UAV's 37.6 N: the critical cable angle \
            (1.18 rad in the paper where it meets the rounded value, 1.2203 rad exactly)."
            .to_owned(),
        "figure5" | "figure6" => {
            let ctrl = if base == "figure5" { "RTDC" } else { "RC" };
            format!(
                "{} ({ctrl}, scenario `{scenario}`): the best fitness per iteration on a log axis \
                 (the paper's Table 2 points where it prints them) and each gain of the best hawk \
                 on its own axis. See how early the fitness stops falling and which gains settle \
                 at an end of their box.",
                if base == "figure5" { "Figure 5" } else { "Figure 6" }
            )
        }
        "figure7" => format!(
            "Figure 7 (scenario `{scenario}`): the disturbance d(t) = d1 + d2 and the coupling \
             g(t) the loops ride out. See the 7 m/s^2 mean that the cable must hold with about \
             10 N."
        ),
        "figure8" => format!(
            "Figure 8 (scenario `{scenario}`): the position error of both tuned loops, with the \
             0.1 m and 0.01 m bands and the paper's 2 s mark. See whether a curve enters a band \
             and stays there, and compare with the paper's claim that RTDC is within 0.1 m by \
             2 s."
        ),
        "figure9" => format!(
            "Figure 9 (scenario `{scenario}`): the commanded cable tension of both loops, with \
             the 0 N floor (a cable cannot push) and the 150 N working limit. See how long each \
             loop sits on a limit: what the linearised analysis leaves out."
        ),
        "roots" => format!(
            "Rightmost characteristic roots of the tuned loop `{}` (linearised at g = 1). See \
             whether any root lies right of the imaginary axis: that loop is linearly unstable.",
            scenario.rsplit_once('-').map_or(scenario.to_owned(), |(sc, c)| format!("{sc}.{c}"))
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
            "figure2",
            "figure3",
            "figure4",
            "figure5-table2",
            "figure6-cable-20m",
            "figure7-table2",
            "figure8-cable-20m",
            "figure9-table2",
            "roots-cable-20m-rc",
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
