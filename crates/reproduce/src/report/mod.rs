//! `report.md`: the findings first, then every result of the reproduction next to the paper's
//! value, section by section. Each section is one function writing into the report; all of them
//! read only the [`Summary`] (and the paper's values and the scenario files the run used).

use std::collections::BTreeMap;
use std::fmt::{self, Write as _};

use tautline_control::ControllerKind;
use tautline_control::metrics::RunEnd;
use tautline_model::format::significant;
use tautline_model::paper::PaperValues;
use tautline_model::scenario::ScenarioParams;

use crate::entries::{RunKey, Spread, Summary, TunedEntry};

mod figures;
mod findings;
mod inputs;
mod loops;
mod optimizers;
mod planar;
mod statics;
mod table2;
mod theorem1;
mod unknown_delay;

/// The first line of every `report.md` (how `cargo xtask reproduce` knows an earlier output).
pub const REPORT_TITLE: &str = "# tautline reproduction report";

/// What every section reads.
pub(crate) struct Ctx<'a> {
    pub s: &'a Summary,
    pub p: &'a PaperValues,
    pub scenarios: &'a [&'a ScenarioParams],
}

impl<'a> Ctx<'a> {
    /// The scenario file a run used, by name.
    pub fn scenario(&self, name: &str) -> Option<&'a ScenarioParams> {
        self.scenarios.iter().copied().find(|sc| sc.name == name)
    }

    /// A tuned winner by scenario and controller.
    pub fn entry(&self, scenario: &str, kind: ControllerKind) -> Option<&'a TunedEntry> {
        self.s.tuning.get(&RunKey::new(scenario, kind))
    }

    /// The scenarios in run order (the paper's first).
    pub fn scenario_names(&self) -> Vec<&'a str> {
        let mut names: Vec<&str> = Vec::new();
        for (k, _) in in_run_order(self.s, &self.s.tuning) {
            if !names.contains(&k.scenario.as_str()) {
                names.push(&k.scenario);
            }
        }
        names
    }
}

/// Renders the report; `scenarios` are the scenario files the runs used (for the fitness
/// constants, the initial state and the horizon the text quotes).
pub fn render(s: &Summary, p: &PaperValues, scenarios: &[&ScenarioParams]) -> String {
    let c = Ctx { s, p, scenarios };
    let mut o = String::new();
    // Writing into a String cannot fail.
    let _ = render_into(&mut o, &c);
    o
}

fn render_into(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    header(o, c)?;
    findings::write(o, c)?;
    inputs::write(o, c)?;
    statics::write(o, c)?;
    table2::write(o, c)?;
    loops::write(o, c)?;
    theorem1::write(o, c)?;
    optimizers::write(o, c)?;
    unknown_delay::write(o, c)?;
    planar::write(o, c)?;
    timing(o, c)
}

fn header(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    writeln!(o, "{REPORT_TITLE}\n")?;
    writeln!(o, "Paper: {}.\n", s.paper)?;
    writeln!(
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
        plural(s.timing.threads),
        s.timing.lanes,
        s.timing.total_wall_s,
        if s.config.quick { " --quick" } else { "" },
        s.config
            .seed
            .map_or(String::new(), |seed| format!(" --seed {seed}"))
    )?;
    if s.config.quick {
        writeln!(
            o,
            "> Quick mode: 16 hawks x 6 iterations. The tuning numbers are a smoke test, not a \
             reproduction; run without `--quick` for the paper's 1000 x 100.\n"
        )?;
    }
    Ok(())
}

fn timing(o: &mut String, c: &Ctx<'_>) -> fmt::Result {
    let s = c.s;
    writeln!(o, "## Timing\n")?;
    writeln!(
        o,
        "| run | wall s | evaluations | evaluations/s |\n|---|---|---|---|"
    )?;
    for r in &s.timing.runs {
        writeln!(
            o,
            "| {} | {:.2} | {} | {:.0} |",
            r.label, r.wall_s, r.evaluations, r.evals_per_s
        )?;
    }
    writeln!(
        o,
        "\nTotal {:.1} s on {} thread{}.",
        s.timing.total_wall_s,
        s.timing.threads,
        plural(s.timing.threads)
    )
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

pub(crate) fn pct(ours: f64, paper: f64) -> f64 {
    100.0 * (ours - paper) / paper
}

/// An optional time or length with its unit, `not settled` when absent.
pub(crate) fn opt(v: Option<f64>, digits: usize, unit: &str) -> String {
    v.map_or_else(
        || "not settled".to_string(),
        |x| format!("{x:.digits$} {unit}"),
    )
}

/// A fitness or cost for the tables: 4 significant digits below 1 (so 1.07e-4 does not print as
/// 0.0001), 2 decimals from 1 up (a failed run's cost moves by 0.01 per ms of failure time with
/// `K_error = 10 1/s`).
pub(crate) fn fit(v: f64) -> String {
    if v.abs() >= 1.0 {
        format!("{v:.2}")
    } else {
        significant(v, 4)
    }
}

/// The paper's final RC/RTDC ratio (Table 2's last column), if it prints both.
pub(crate) fn paper_final_ratio(p: &PaperValues) -> Option<f64> {
    Some(p.table2.rc.last()? / p.table2.rtdc.last()?)
}

/// `median (min-max)` of a spread, each with [`fit`].
pub(crate) fn spread_text(sp: &Spread) -> String {
    format!("{} ({}-{})", fit(sp.median), fit(sp.min), fit(sp.max))
}

/// What kind of cost a tuning's best is, with the scenario's fitness constants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CostKind {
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
pub(crate) fn cost_kind(cost: f64, sc: Option<&ScenarioParams>) -> Option<CostKind> {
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
pub(crate) fn entry_kind(e: &TunedEntry) -> CostKind {
    if e.metrics.outcome != RunEnd::Completed {
        CostKind::Failed
    } else if e.cost_parts.constraint_violated {
        CostKind::Violating
    } else {
        CostKind::Bounded
    }
}

/// The gains of a tuned winner in `--params` order (the map in `summary.json` is alphabetical);
/// the map's order when a name is missing.
pub(crate) fn ordered_params(
    kind: ControllerKind,
    map: &BTreeMap<String, f64>,
) -> Vec<(&str, f64)> {
    if kind.param_names().iter().all(|n| map.contains_key(*n)) {
        kind.param_names()
            .iter()
            .filter_map(|n| map.get_key_value(*n).map(|(k, v)| (k.as_str(), *v)))
            .collect()
    } else {
        map.iter().map(|(k, v)| (k.as_str(), *v)).collect()
    }
}

/// The entries of a map keyed by run in the order the runs were made (`timing.runs`: the
/// paper's scenario and controller first), then any key no run names in key order. The maps
/// themselves stay sorted, which keeps `summary.json` stable.
pub(crate) fn in_run_order<'a, T>(
    s: &Summary,
    map: &'a BTreeMap<RunKey, T>,
) -> Vec<(&'a RunKey, &'a T)> {
    let mut entries: Vec<(&RunKey, &T)> = map.iter().collect();
    entries.sort_by_key(|(k, _)| run_rank(s, &k.to_string()).unwrap_or(usize::MAX));
    entries
}

/// The same for maps keyed by scenario name.
pub(crate) fn scenarios_in_run_order<'a, T>(
    s: &Summary,
    map: &'a BTreeMap<String, T>,
) -> Vec<(&'a String, &'a T)> {
    let mut entries: Vec<(&String, &T)> = map.iter().collect();
    entries.sort_by_key(|(k, _)| run_rank(s, k).unwrap_or(usize::MAX));
    entries
}

/// The index of the first run whose label starts with `key.`.
fn run_rank(s: &Summary, key: &str) -> Option<usize> {
    s.timing.runs.iter().position(|r| {
        r.label
            .strip_prefix(key)
            .is_some_and(|rest| rest.starts_with('.'))
    })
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
        let names: Vec<&str> = ordered_params(ControllerKind::Rc, &map)
            .iter()
            .map(|p| p.0)
            .collect();
        assert_eq!(names, ["kp", "ki", "kd", "k1", "k2"]);
        let values: Vec<f64> = ordered_params(ControllerKind::Rc, &map)
            .iter()
            .map(|p| p.1)
            .collect();
        assert_eq!(values, [1.0, 2.0, 3.0, 4.0, 5.0]);
        // Names of another controller keep the map's order.
        let names: Vec<&str> = ordered_params(ControllerKind::Rtdc, &map)
            .iter()
            .map(|p| p.0)
            .collect();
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
    fn spreads_print_median_and_range() {
        let sp = Spread::of(&[0.0055, 0.0052, 0.0061, 0.0058]).unwrap();
        assert_eq!(spread_text(&sp), "0.00565 (0.0052-0.0061)");
        assert!(Spread::of(&[]).is_none());
        assert!(Spread::of(&[1.0, f64::NAN]).is_none());
        let sp = Spread::of(&[3.0, 1.0, 2.0]).unwrap();
        assert_eq!((sp.median, sp.min, sp.max), (2.0, 1.0, 3.0));
    }
}
