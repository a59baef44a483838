//! Section 2: the static wind resistance (Figures 2-4) and Remark 1's cable numbers.

use std::fmt::{self, Write as _};

use tautline_control::ControllerKind;
use tautline_model::format::significant;

use super::{Ctx, pct};

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    // Section 2.
    let st = &c.s.statics;
    let p = c.p;
    writeln!(o, "## Section 2: static wind resistance (Figures 2-4)\n")?;
    writeln!(
        o,
        "| quantity | paper | ours | verdict |\n|---|---|---|---|"
    )?;
    let free = st.untethered_max_drag_n;
    writeln!(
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
    )?;
    let teth = st.tethered_max_drag_n;
    let teth_ok = pct(teth, p.tethered_max_drag.value).abs() <= 0.5;
    writeln!(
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
    )?;
    match st.critical_cable_angle_paper_rad {
        Some(paper_style) => {
            let off = pct(paper_style, p.critical_cable_angle.value);
            writeln!(
                o,
                "| critical cable angle | {} rad | {paper_style:.4} rad where D* meets the rounded {} N ({off:+.2} %); exactly {:.4} rad where the optimal tension reaches zero | {} |",
                p.critical_cable_angle.value,
                p.untethered_max_drag.value,
                st.critical_cable_angle_rad,
                if off.abs() <= 0.5 {
                    format!(
                        "reproduced with a caveat: the paper's value comes from the rounded free maximum; the exact angle is {:.4} rad",
                        st.critical_cable_angle_rad
                    )
                } else {
                    "not reproduced (more than 0.5 % off)".to_string()
                }
            )?;
        }
        None => writeln!(
            o,
            "| critical cable angle | {} rad | exactly {:.4} rad where the optimal tension reaches zero; D* never meets the rounded {} N (the free maximum is {:.3} N) | not comparable: this Table 1 is not the paper's |",
            p.critical_cable_angle.value,
            st.critical_cable_angle_rad,
            p.untethered_max_drag.value,
            st.untethered_max_drag_n
        )?,
    }
    remark1(o, c)?;
    writeln!(o)?;
    super::figures::embed(o, &["figure2", "figure3", "figure4"], None)
}

/// Remark 1: the cable's weight, its drag at the base wind speed, and the typical tension.
fn remark1(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let st = &c.s.statics;
    let p = c.p;
    let close = |ours: f64, paper: f64| pct(ours, paper).abs() <= 0.5;
    writeln!(
        o,
        "| Remark 1: cable weight (Table 1's cable: length times linear density times g) | about {} N | {:.3} N ({:+.2} %) | {} |",
        p.cable_weight.value,
        st.cable_weight_n,
        pct(st.cable_weight_n, p.cable_weight.value),
        if close(st.cable_weight_n, p.cable_weight.value) {
            "reproduced"
        } else {
            "not reproduced"
        }
    )?;
    writeln!(
        o,
        "| Remark 1: cable drag at {} m/s | {} N | {:.3} N with `C rho v^2 d l` (projected area {} m^2); the textbook `(1/2) C rho v^2 d l` gives {:.3} N | {} |",
        significant(st.reference_wind_speed_m_s, 3),
        p.cable_drag.value,
        st.cable_drag_n,
        significant(st.cable_projected_area_m2, 3),
        st.cable_drag_dynamic_pressure_n,
        if close(st.cable_drag_n, p.cable_drag.value) {
            "reproduced with a caveat: only without the 1/2 of the dynamic pressure (the paper's formula is not printed)"
        } else {
            "not reproduced"
        }
    )?;
    // The typical tension: the tuned loops' mean commanded tension, and the tension that holds
    // the mean disturbance.
    let mut means = Vec::new();
    for name in c.scenario_names() {
        for kind in ControllerKind::ALL {
            if let Some(e) = c.entry(name, kind) {
                means.push(format!(
                    "{}.{} {:.1} N",
                    name,
                    kind.name(),
                    e.metrics.mean_tension_n
                ));
            }
        }
    }
    let hover: Vec<String> = c
        .scenarios
        .iter()
        .map(|sc| {
            format!(
                "{} N in `{}`",
                significant(sc.hover_tension_n(), 4),
                sc.name
            )
        })
        .collect();
    let near = c.scenario_names().iter().all(|name| {
        ControllerKind::ALL.iter().all(|k| {
            c.entry(name, *k).is_none_or(|e| {
                (e.metrics.mean_tension_n / p.typical_tension.value - 1.0).abs() <= 0.2
            })
        })
    });
    writeln!(
        o,
        "| Remark 1: typical cable tension in simulation | about {} N | mean commanded tension of the tuned loops: {}; the tension that holds the mean disturbance at rest, `m d_mean / g0`: {} | {} |",
        p.typical_tension.value,
        means.join(", "),
        hover.join(", "),
        if near {
            "reproduced (every tuned loop's mean within 20 %)"
        } else {
            "reproduced for the equilibrium; some tuned loops' means are more than 20 % off"
        }
    )
}
