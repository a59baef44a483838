//! Beyond the reduced model: the tuned winners on the planar model (3) and on the lumped elastic
//! cable, the cable's tension transmission against its length, and a verdict in numbers.

use std::fmt::{self, Write as _};

use tautline_control::ControllerKind;
use tautline_control::metrics::RunEnd;
use tautline_model::format::significant;
use tautline_planar::{MeshLimit, Model};

use super::figures::embed;
use super::{Ctx, fit};
use crate::entries::{
    DELAY_FIGURE, MODELS, PlanarEntry, PlanarResults, PlanarStudySetup, length_key,
};

/// The winners in reading order (scenario segment, label).
const ROWS: [(&str, &str); 4] = [
    ("table2", "table2 nominal"),
    ("cable-20m", "cable-20m nominal"),
    ("unknown-delay:mean", "unknown-delay mean"),
    ("unknown-delay:worst", "unknown-delay worst"),
];

fn n(v: f64) -> String {
    // + 0.0 turns a negative zero (a cable that never pulled) into 0.
    significant(v + 0.0, 3)
}

/// A run's peak tensions at the winch and at the UAV (N).
fn peaks(e: &PlanarEntry) -> String {
    format!(
        "{} / {}",
        n(e.peak_tension_winch_n),
        n(e.peak_tension_uav_n)
    )
}

/// A fitness with how the run ended.
fn outcome(e: &PlanarEntry) -> String {
    let t = e.t_end_s.map_or(String::new(), |t| {
        format!(" at t = {} s", significant(t, 4))
    });
    match e.outcome {
        RunEnd::Completed => fit(e.fitness),
        RunEnd::ErrorBound => match e.mesh.limit {
            Some(limit) => format!(
                "{} (cable {}{t}, last abs e = {} m)",
                fit(e.fitness),
                match limit {
                    MeshLimit::ReeledIn => "wound in to its last segment",
                    MeshLimit::PaidOut => "paid out to its most segments",
                },
                n(e.final_abs_error_m)
            ),
            None => format!("{} (left the error bound{t})", fit(e.fitness)),
        },
        RunEnd::Diverged => format!(
            "{} (diverged{t}, last abs e = {} m)",
            fit(e.fitness),
            n(e.final_abs_error_m)
        ),
    }
}

fn excursion(e: &PlanarEntry) -> String {
    format!(
        "{}{}",
        n(e.max_altitude_excursion_m),
        if e.assumption3_met { "" } else { " (no)" }
    )
}

/// The largest change of the fitness (relative) from planar to planar-cable at which the pure
/// delay of planar (the straight massless cable) counts as an adequate model of the elastic cable.
const ADEQUATE_FITNESS_CHANGE: f64 = 0.1;

/// `lo % to hi % (n pairs)`, one value when they agree.
fn range(v: &[f64]) -> String {
    if v.is_empty() {
        return "no pair".to_owned();
    }
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (a, b) = (significant(100.0 * lo, 2), significant(100.0 * hi, 2));
    let span = if a == b {
        format!("{a} %")
    } else {
        format!("{a} % to {b} %")
    };
    format!(
        "{span} ({} pair{})",
        v.len(),
        if v.len() == 1 { "" } else { "s" }
    )
}

fn word(o: RunEnd) -> &'static str {
    match o {
        RunEnd::Completed => "completed",
        RunEnd::ErrorBound => "left the error bound",
        RunEnd::Diverged => "diverged",
    }
}

/// How far the threshold moves the emerging g at the planar hover points, as a fraction of g.
fn g_shift(st: &crate::entries::PlanarStudySetup) -> String {
    let rows: Vec<(String, f64)> = st
        .hover
        .get(Model::Planar.name())
        .into_iter()
        .flat_map(|by_len| by_len.iter())
        .filter_map(|(l, by_sc)| {
            by_sc
                .values()
                .next()
                .map(|h| (l.clone(), st.assumption3_threshold_m * h.dg_dy_per_m / h.g))
        })
        .collect();
    if rows.is_empty() {
        return String::new();
    }
    let parts: Vec<String> = rows
        .iter()
        .map(|(l, f)| format!("{} % at {l} m", significant(100.0 * f, 2)))
        .collect();
    format!(
        "; on the straight cable it moves g = x / r by {}",
        parts.join(", ")
    )
}

pub(super) fn write(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    writeln!(o, "## Beyond the reduced model\n")?;
    let Some(st) = &s.planar_setup else {
        return writeln!(o, "Not run.\n");
    };
    let r = &s.planar;
    intro(o, st)?;
    for &l in &st.config.lengths_m {
        length_table(o, r, l)?;
    }
    runs_figure(o, st)?;
    transmission(o, r, st)?;
    transmission_readings(o, r)?;
    verdict(o, c)
}

/// The section's opening: the two models, the cable's parameters and the readings' terms.
fn intro(o: &mut String, st: &PlanarStudySetup) -> fmt::Result {
    let t = &st.tether;
    let lengths: Vec<String> = st
        .config
        .lengths_m
        .iter()
        .map(|l| format!("{} m", length_key(*l)))
        .collect();
    writeln!(
        o,
        "Everything above simulates the reduced model (4), where the cable is a pure input delay and \
         g(t) is prescribed. Here the same winners drive the two models of `crates/planar` \
         (docs/math.md ch. 11) **unchanged**: *planar*, eq. (3) as physics with a straight \
         massless cable, so g = x / sqrt(x^2 + y^2) emerges (the lift from an altitude loop, \
         Assumption 3), and *planar-cable*, the same UAV on a lumped-mass elastic cable of {} \
         segments (EA = {} N, internal damping {} N s; Table 1's {} kg/m, {} mm and drag \
         coefficient {}), driven by a winch with a {} s force lag and the input delay. Cable \
         lengths {}, hover altitude {} m, all from `fixtures/{}`{}. The nominal winners run on \
         their own tuning scenario; the robust winners of `unknown-delay` on that scenario's \
         nominal realisation (its file's point values, no samples drawn), which equals \
         `cable-20m`. Fitness is the paper's, on the x channel; the reduced (4) column is the same \
         winner on the same scenario. Peak tensions are the cable's own at the winch and at the \
         UAV (planar: the command now and tau ago). Assumption 3 counts as met when the altitude \
         excursion stays within {} m (the 0.1 m band the paper judges x against), marked (no) \
         otherwise{}. The sag is the largest perpendicular \
         distance of a cable node from the winch-UAV chord, at the start shape and at the last \
         recorded shape (planar: 0, the cable is straight). The cable's length at the winch varies: a node is \
         wound onto the drum when the winch segment's rest length falls below {} of a segment and \
         paid out past {} segments (docs/math.md ch. 11 s.2); a run that winds the cable in to \
         its last segment or pays it out to twice its segments ends there as a failed run (named, \
         with the last |e|). *Diverged* is a non-finite state or a position beyond the run's \
         divergence bound. *Left the error bound* is the paper's failed run.\n",
        st.segments,
        n(t.axial_stiffness_n),
        n(t.axial_damping_n_s),
        n(st.linear_density_kg_m),
        n(1e3 * st.diameter_m),
        n(st.drag_coefficient),
        n(t.winch_time_constant_s),
        lengths.join(" and "),
        n(t.hover_altitude_m),
        st.tether_file,
        if st.tether_overridden_by.is_empty() {
            String::new()
        } else {
            format!(
                " (the runs on {} take some values from their scenario's own tether section instead)",
                st.tether_overridden_by.join(", ")
            )
        },
        n(st.assumption3_threshold_m),
        g_shift(st),
        n(st.min_rest_fraction),
        n(tautline_planar::CableSystem::<2>::INSERT_ABOVE),
    )?;
    Ok(())
}

/// One cable length's table: every winner on reduced (4), planar and planar-cable.
fn length_table(o: &mut String, r: &PlanarResults, l: f64) -> fmt::Result {
    let lk = length_key(l);
    writeln!(o, "### Cable length {lk} m\n")?;
    writeln!(
        o,
        "| winner | controller | reduced (4) fitness | planar fitness | planar peak tension winch / UAV (N) | planar altitude excursion (m) | planar-cable fitness | planar-cable peak tension winch / UAV (N) | planar-cable altitude excursion (m) | sag start / end (m) |\n|---|---|---|---|---|---|---|---|---|---|"
    )?;
    for kind in ControllerKind::ALL {
        for (seg, lab) in ROWS {
            let p = r.get(Model::Planar, l, seg, kind);
            let pc = r.get(Model::PlanarCable, l, seg, kind);
            let Some(any) = p.or(pc) else { continue };
            let cell = |e: Option<&PlanarEntry>, f: &dyn Fn(&PlanarEntry) -> String| {
                e.map_or("-".to_owned(), f)
            };
            writeln!(
                o,
                "| {lab} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                kind.name().to_uppercase(),
                fit(any.reduced_fitness),
                cell(p, &outcome),
                cell(p, &peaks),
                cell(p, &excursion),
                cell(pc, &outcome),
                cell(pc, &peaks),
                cell(pc, &excursion),
                cell(pc, &|e| format!(
                    "{} / {} (t = {} s)",
                    n(e.sag_m),
                    n(e.sag_end_m),
                    significant(e.sag_end_t_s, 3)
                )),
            )?;
        }
    }
    writeln!(o)?;
    Ok(())
}

/// The figure of the runs on the elastic cable, when the reproduction drew one.
fn runs_figure(o: &mut String, st: &PlanarStudySetup) -> fmt::Result {
    if let Some(f) = &st.runs_figure {
        writeln!(
            o,
            "### The runs on the elastic cable at {} m\n\n{}: {} (time series in `data/{}.csv`, \
             shapes in `data/{}-shapes.csv`).\n",
            length_key(f.cable_length_m),
            if f.runs.len() == 1 {
                "The run drawn"
            } else {
                "The runs drawn"
            },
            f.runs.join(", "),
            f.stem,
            f.stem,
        )?;
        embed(o, &[f.stem.as_str()], None)?;
    }
    Ok(())
}

/// The transmission bench's first table: forces, dead time and the FOPDT fit.
fn transmission(o: &mut String, r: &PlanarResults, st: &PlanarStudySetup) -> fmt::Result {
    let t = &st.tether;
    writeln!(o, "### The cable's tension transmission\n")?;
    writeln!(
        o,
        "`{}` (the bench of docs/math.md ch. 11 s.4: the UAV end clamped at the hover point, a \
         step of 20 % in winch force, no winch lag: the cable's own transmission):\n",
        st.transmission_command
    )?;
    let mu = st.linear_density_kg_m;
    let wave = |l: f64| l * (mu / t.axial_stiffness_n).sqrt();
    writeln!(
        o,
        "| length (m) | force on the UAV (N) | last segment's tension (N) | dead time to 10 % (s) | FOPDT gain | T (s) | theta (s) | L sqrt(mu/EA) (s) |\n|---|---|---|---|---|---|---|---|"
    )?;
    for x in &r.transmission {
        writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            length_key(x.cable_length_m),
            n(x.uav_force_n),
            n(x.mean_tension_n),
            n(x.dead_time_s),
            n(x.fopdt.gain),
            n(x.fopdt.time_constant_s),
            n(x.fopdt.dead_time_s),
            n(wave(x.cable_length_m)),
        )?;
    }
    let low: Vec<String> = r
        .transmission
        .iter()
        .map(|x| format!("{} %", n(100.0 * (1.0 - x.mean_tension_n / x.uav_force_n))))
        .collect();
    writeln!(
        o,
        "\nThe force on the UAV is the last segment's pull plus the weight of the half segment \
         the UAV carries: the continuous cable's end tension to second order in 1/N. The last \
         segment's own tension is the tension near s = L - l/2, first order, here {} below it \
         (docs/math.md ch. 11 s.4).",
        low.join(" / ")
    )?;
    writeln!(o)?;
    Ok(())
}

/// The transmission's response read as it is: delays, ringing and the fit's error, and its
/// figure.
fn transmission_readings(o: &mut String, r: &PlanarResults) -> fmt::Result {
    writeln!(
        o,
        "The response is not a first-order lag: the UAV-end tension overshoots and rings at the \
         axial fundamental of the cable loaded by the winch mass at its driven end (period \
         2 pi L / (beta c), beta tan beta = mu L / M; the bare quarter wave 4 L / c is the limit \
         of a massless drum), and the FOPDT fit's error is given with it (the root-mean-square \
         and largest difference over the whole record, as fractions of the final change). The \
         delay to 50 % of the final change is the half-way definition a rig with a tension \
         sensor at each end would use on a step; the cross-correlation delay is the lag at which \
         the two ends' tensions correlate best under a band-limited winch force (0.2-5 Hz, 5 % \
         of the winch tension): below the ringing the cable moves as one standing wave, the two \
         ends nearly in phase, so it reads a fraction of a millisecond, not the front's transit \
         (docs/math.md ch. 11 s.4).\n"
    )?;
    writeln!(
        o,
        "| length (m) | delay to 50 % (s) | cross-correlation delay, 0.2-5 Hz (s) | peak / step | least after the front / step | ringing period (s) | loaded-rod period (s) | 4 L / c (s) | damping ratio | FOPDT rms error | FOPDT max error |\n|---|---|---|---|---|---|---|---|---|---|---|"
    )?;
    for x in &r.transmission {
        let g = &x.ringing;
        writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            length_key(x.cable_length_m),
            n(x.delay_50_s),
            n(x.xcorr_delay_s),
            n(g.peak_over_step),
            n(g.low_after_front_over_step),
            n(g.period_s),
            n(x.winch_loaded_period_s),
            n(x.quarter_wave_period_s),
            n(g.damping_ratio),
            format_args!("{} %", significant(100.0 * x.fopdt.rms_error, 2)),
            format_args!("{} %", significant(100.0 * x.fopdt.max_error, 2)),
        )?;
    }
    writeln!(o)?;
    // Where the crossing period is the loaded fundamental's, and where the record is no longer
    // one mode.
    let one_mode = |x: &&tautline_planar::TransmissionRun| {
        (x.ringing.period_s / x.winch_loaded_period_s - 1.0).abs() < 0.1
    };
    let longest_one_mode = r
        .transmission
        .iter()
        .take_while(one_mode)
        .last()
        .map(|x| x.cable_length_m);
    if let Some(l) = longest_one_mode {
        writeln!(
            o,
            "Up to {} m the ringing period (the mean time between upward crossings of the final \
             value over the first {} cycles) is within 10 % of the loaded rod's fundamental{}. \
             The damping ratio is the logarithmic decrement of those cycles' peaks, NaN where they \
             do not decay (the sag modes beat with the axial one).\n",
            length_key(l),
            tautline_planar::response::RINGING_CYCLES,
            if r.transmission.iter().any(|x| x.cable_length_m > l) {
                "; beyond, the record is no longer one mode (the crossings also count higher \
                 modes of the longer segments and the sagging cable), and the column is not the \
                 fundamental's period"
            } else {
                ""
            }
        )?;
    }
    embed(o, &[DELAY_FIGURE], None)?;
    Ok(())
}

/// What the winners do at one cable length: relative fitness changes of the completed runs
/// (planar-cable against planar, planar against reduced (4)), the UAV-end peak tension against
/// the winch end's on planar-cable, and the winners that complete on planar but not on
/// planar-cable (label, controller, how the run ended).
struct LengthSummary {
    winners: usize,
    pc_vs_p: Vec<f64>,
    p_vs_red: Vec<f64>,
    tension_gap: Vec<f64>,
    broken: Vec<String>,
}

fn length_summary(r: &crate::entries::PlanarResults, l: f64) -> LengthSummary {
    let mut out = LengthSummary {
        winners: 0,
        pc_vs_p: Vec::new(),
        p_vs_red: Vec::new(),
        tension_gap: Vec::new(),
        broken: Vec::new(),
    };
    for kind in ControllerKind::ALL {
        for (seg, lab) in ROWS {
            let p = r.get(Model::Planar, l, seg, kind);
            let pc = r.get(Model::PlanarCable, l, seg, kind);
            if p.is_some() || pc.is_some() {
                out.winners += 1;
            }
            let Some(p) = p.filter(|e| e.outcome == RunEnd::Completed) else {
                continue;
            };
            if p.reduced_outcome == RunEnd::Completed {
                out.p_vs_red.push(p.fitness / p.reduced_fitness - 1.0);
            }
            match pc {
                Some(pc) if pc.outcome == RunEnd::Completed => {
                    out.pc_vs_p.push(pc.fitness / p.fitness - 1.0);
                    if pc.peak_tension_winch_n > 0.0 {
                        out.tension_gap
                            .push(pc.peak_tension_uav_n / pc.peak_tension_winch_n - 1.0);
                    }
                }
                Some(pc) => out.broken.push(format!(
                    "{lab} {} ({})",
                    kind.name().to_uppercase(),
                    word(pc.outcome)
                )),
                None => {}
            }
        }
    }
    out
}

/// How many of the changes are within [`ADEQUATE_FITNESS_CHANGE`].
fn close_count(changes: &[f64]) -> usize {
    changes
        .iter()
        .filter(|v| v.abs() <= ADEQUATE_FITNESS_CHANGE)
        .count()
}

/// The section's conclusions for the Findings at the top: the cable's own delay and response,
/// and at each length how many winners the elastic cable leaves as they were.
pub(super) fn findings(c: &Ctx<'_>) -> Vec<String> {
    let s = c.s;
    let Some(st) = &s.planar_setup else {
        return Vec::new();
    };
    let r = &s.planar;
    let mut out = Vec::new();
    let paper = c.p.delay_50m_cable.value;
    if let Some(x) = r
        .transmission
        .iter()
        .find(|x| (x.cable_length_m - 50.0).abs() < 1e-9)
    {
        out.push(format!(
            "**Beyond the reduced model, the cable's delay:** at 50 m the lumped elastic cable \
             delays the UAV-end tension by {} s to 10 % and {} s to 50 % of a winch step, {} of \
             the paper's measured \"more than {} s\"; the response is no first-order lag (it \
             overshoots to {} times the step and rings at the winch-loaded axial mode, period {} \
             s; a FOPDT fit is off by {} rms of the final change), so the cable explains neither \
             the paper's delay nor a pure lag (docs/math.md ch. 11 s.4).",
            n(x.dead_time_s),
            n(x.delay_50_s),
            format_args!("{} %", significant(100.0 * x.delay_50_s / paper, 2)),
            n(paper),
            n(x.ringing.peak_over_step),
            n(x.winch_loaded_period_s),
            format_args!("{} %", significant(100.0 * x.fopdt.rms_error, 2)),
        ));
    }
    let per_length: Vec<String> = st
        .config
        .lengths_m
        .iter()
        .map(|&l| {
            let m = length_summary(r, l);
            format!(
                "at {} m {} of {} winners complete on both planar and planar-cable, {} within {} % \
                 of planar's fitness (planar against (4): {}){}",
                length_key(l),
                m.pc_vs_p.len(),
                m.winners,
                close_count(&m.pc_vs_p),
                significant(100.0 * ADEQUATE_FITNESS_CHANGE, 2),
                range(&m.p_vs_red),
                if m.broken.is_empty() {
                    String::new()
                } else {
                    format!(
                        ", and {} lose the UAV only on the elastic cable ({})",
                        m.broken.len(),
                        m.broken.join(", ")
                    )
                }
            )
        })
        .collect();
    if !per_length.is_empty() {
        out.push(format!(
            "**Beyond the reduced model, the closed loop:** {}. The planar models' fitness against \
             (4) rests on a choice: the hover altitude of {} m makes the straight cable's g = x / L \
             = {} at 20 m, the floor g_lo of Assumption 5 that (4)'s g(t) only touches.",
            per_length.join("; "),
            n(st.tether.hover_altitude_m),
            n(((20.0f64).powi(2) - st.tether.hover_altitude_m.powi(2)).max(0.0).sqrt() / 20.0),
        ));
    }
    out
}

fn verdict(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    let Some(st) = &s.planar_setup else {
        return Ok(());
    };
    let r = &s.planar;
    writeln!(o, "**Verdict in numbers.**\n")?;
    verdict_delay(o, c, st)?;
    for &l in &st.config.lengths_m {
        verdict_fitness(o, r, l)?;
    }
    verdict_snap_loads(o, c, r)?;
    for kind in ControllerKind::ALL {
        verdict_survivors(o, r, st, kind)?;
    }
    verdict_assumption3(o, r, st)
}

/// The verdict's delay: the cable's own at 50 m against the paper's measured one.
fn verdict_delay(o: &mut String, c: &Ctx<'_>, st: &PlanarStudySetup) -> fmt::Result {
    let r = &c.s.planar;
    let paper = c.p.delay_50m_cable.value;
    let tau = c.scenario("cable-20m").map_or(paper, |sc| sc.plant.delay_s);
    let at50 = r
        .transmission
        .iter()
        .find(|x| (x.cable_length_m - 50.0).abs() < 1e-9);
    let longest = r
        .transmission
        .iter()
        .max_by(|a, b| a.cable_length_m.total_cmp(&b.cable_length_m));
    if let Some(x) = at50 {
        writeln!(
            o,
            "* *The delay.* At 50 m the cable itself delays the tension by {} s to 10 % (FOPDT \
             dead time {} s, time constant {} s, gain {}): {} of the paper's measured \"more than \
             {} s\" and of the {} s input delay the scenarios give (4).{} {}",
            n(x.dead_time_s),
            n(x.fopdt.dead_time_s),
            n(x.fopdt.time_constant_s),
            n(x.fopdt.gain),
            format_args!("{} %", significant(100.0 * x.dead_time_s / paper, 2)),
            n(paper),
            n(tau),
            longest.map_or(String::new(), |y| format!(
                " Even at {} m it is {} s.",
                length_key(y.cable_length_m),
                n(y.dead_time_s)
            )),
            if x.dead_time_s < paper {
                format!(
                    "The cable's delay is of the order of its axial wave, L sqrt(mu/EA) = {} s at \
                     50 m, and it overshoots to {} times the step (a FOPDT fit is off by {} rms). \
                     The rest of the paper's sensor-to-sensor delay is not the cable's, nor the \
                     winch drive's (upstream of both sensors): sensor lag, low-tension and sag \
                     dynamics could carry it (docs/math.md ch. 11 s.4); the models carry it as \
                     the input delay, a choice.",
                    n(50.0 * (st.linear_density_kg_m / st.tether.axial_stiffness_n).sqrt()),
                    n(x.ringing.peak_over_step),
                    format_args!("{} %", significant(100.0 * x.fopdt.rms_error, 2)),
                )
            } else {
                "The cable alone accounts for the paper's measured delay.".to_owned()
            },
        )?;
    }
    Ok(())
}

/// The verdict's fitness changes at one length: planar against reduced (4), planar-cable
/// against planar, for the completed runs.
fn verdict_fitness(o: &mut String, r: &PlanarResults, l: f64) -> fmt::Result {
    let LengthSummary {
        winners,
        pc_vs_p,
        p_vs_red,
        tension_gap,
        broken,
    } = length_summary(r, l);
    let close = close_count(&pc_vs_p);
    writeln!(
        o,
        "* *The fitness at {lk} m.* Of {winners} winners, {both} complete on both planar and \
         planar-cable; for {close} of them planar-cable's fitness is within {pct} % of planar's \
         (the change: {}){}. Planar against reduced (4), where both complete: {}. The \
         UAV-end peak tension against the winch end's on planar-cable: {}.",
        range(&pc_vs_p),
        if broken.is_empty() {
            String::new()
        } else {
            format!(
                "; {} complete{} on planar but not on planar-cable: {}",
                broken.len(),
                if broken.len() == 1 { "s" } else { "" },
                broken.join(", ")
            )
        },
        range(&p_vs_red),
        range(&tension_gap),
        lk = length_key(l),
        both = pc_vs_p.len(),
        pct = significant(100.0 * ADEQUATE_FITNESS_CHANGE, 2),
    )?;
    Ok(())
}

/// The verdict's snap loads: the cable's own peaks against its break load.
fn verdict_snap_loads(o: &mut String, c: &Ctx<'_>, r: &PlanarResults) -> fmt::Result {
    if let Some(break_n) = c.scenario("cable-20m").map(|sc| sc.cable.break_load_n) {
        let over: Vec<String> = r
            .models
            .iter()
            .flat_map(|(m, by_len)| {
                by_len.iter().flat_map(move |(l, by_sc)| {
                    by_sc.iter().flat_map(move |(sc, by_c)| {
                        by_c.iter().filter_map(move |(ctl, e)| {
                            let peak = e.peak_tension_winch_n.max(e.peak_tension_uav_n);
                            (peak > break_n).then(|| {
                                format!("{m} {l} m {sc} {} ({} N)", ctl.to_uppercase(), n(peak))
                            })
                        })
                    })
                })
            })
            .collect();
        writeln!(
            o,
            "* *Snap loads.* {} of the runs load the cable above its {} N break load{}; the \
             reduced model (4) cannot show these: its tension is the command, clipped at the \
             cable limit.",
            over.len(),
            n(break_n),
            if over.is_empty() {
                String::new()
            } else {
                format!(": {}", over.join(", "))
            }
        )?;
    }
    Ok(())
}

/// The verdict's survivors: which runs of one controller complete on the richer models.
fn verdict_survivors(
    o: &mut String,
    r: &PlanarResults,
    st: &PlanarStudySetup,
    kind: ControllerKind,
) -> fmt::Result {
    let mut parts = Vec::new();
    for &l in &st.config.lengths_m {
        for m in MODELS {
            let ends: Vec<(&str, RunEnd)> = ROWS
                .iter()
                .filter_map(|(seg, lab)| r.get(m, l, seg, kind).map(|e| (*lab, e.outcome)))
                .collect();
            if ends.is_empty() {
                continue;
            }
            let ok = ends.iter().filter(|e| e.1 == RunEnd::Completed).count();
            let bad: Vec<String> = ends
                .iter()
                .filter(|e| e.1 != RunEnd::Completed)
                .map(|(lab, end)| format!("{lab}: {}", word(*end)))
                .collect();
            parts.push(format!(
                "{} at {} m: {ok} of {} completed{}",
                m.name(),
                length_key(l),
                ends.len(),
                if bad.is_empty() {
                    String::new()
                } else {
                    format!(" ({})", bad.join("; "))
                }
            ));
        }
    }
    if !parts.is_empty() {
        writeln!(
            o,
            "* *{} on the richer models.* {}.",
            kind.name().to_uppercase(),
            parts.join("; ")
        )?;
    }
    Ok(())
}

/// The verdict's Assumption 3: the altitude excursions of every run.
fn verdict_assumption3(o: &mut String, r: &PlanarResults, st: &PlanarStudySetup) -> fmt::Result {
    let a3: Vec<f64> = r
        .models
        .values()
        .flat_map(|by_len| by_len.values())
        .flat_map(|by_sc| by_sc.values())
        .flat_map(|by_c| by_c.values())
        .map(|e| e.max_altitude_excursion_m)
        .collect();
    if let Some(worst) = a3.iter().copied().reduce(f64::max) {
        let met = a3
            .iter()
            .filter(|v| **v <= st.assumption3_threshold_m)
            .count();
        writeln!(
            o,
            "* *Assumption 3.* The altitude excursion is at most {} m over all {} runs; {} of them \
             stay within {} m.",
            n(worst),
            a3.len(),
            met,
            n(st.assumption3_threshold_m)
        )?;
    }
    writeln!(o)
}
