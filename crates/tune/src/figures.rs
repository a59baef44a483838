//! Figures 5 and 6: the convergence of a tuning run (best fitness per iteration, log scale) and
//! the history of every parameter, as SVG with the CSV behind them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use tautline_model::figures::{CurveStyle, SubPixelCurves, tick_label};
use tautline_model::format::significant;
use tautline_model::paper::PaperValues;

use crate::TuneError;
use crate::run::{TABLE2_ITERATIONS, TuningResult};

fn werr(path: &Path, e: impl std::fmt::Display) -> TuneError {
    TuneError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Ticks of a log axis over `[lo, hi]` (`0 < lo < hi`), the values `m 10^k` inside the range:
/// every `m` from 1 to 9 when the range spans at most 1.3 decades (a few labelled ticks in each
/// decade), `m` in 1, 2, 5 up to 3 decades, and beyond only the powers of ten, every one of
/// them up to 12 (beyond, every second, third, ... decade). The caller's range spans at least a
/// factor of 4 (half the smallest value to twice the largest), which always holds two or more
/// ticks; a narrower one may hold none. Each tick is parsed from its decimal text, so it prints
/// as written (`0.3`, not `0.30000000000000004`).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Vec::new();
    }
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let ticks = |mantissas: &[u32]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| mantissas.iter().map(move |m| format!("{m}e{k}")))
            .filter_map(|t| t.parse::<f64>().ok())
            .filter(|t| (lo..=hi).contains(t))
            .collect()
    };
    let decades_spanned = (hi / lo).log10();
    if decades_spanned <= 1.3 {
        ticks(&[1, 2, 3, 4, 5, 6, 7, 8, 9])
    } else if decades_spanned <= 3.0 {
        ticks(&[1, 2, 5])
    } else {
        let decades = ticks(&[1]);
        let stride = decades.len().div_ceil(12).max(1);
        decades.into_iter().step_by(stride).collect()
    }
}

/// Points of a published record drawn over the fitness panel of [`convergence_figure`]:
/// `(iteration, best fitness)` pairs and their legend label.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferencePoints {
    /// Legend label.
    pub label: String,
    /// `(iteration, best fitness)`.
    pub points: Vec<(usize, f64)>,
}

impl ReferencePoints {
    /// The paper's Table 2 fitness of `controller` (`"rtdc"` or `"rc"`) at the iterations it
    /// prints (1, 50, 100); `None` if it prints none for that controller.
    pub fn table2(paper: &PaperValues, controller: &str) -> Option<Self> {
        let points: Vec<(usize, f64)> = TABLE2_ITERATIONS
            .iter()
            .filter_map(|&k| paper.table2_fitness(controller, k).map(|v| (k, v)))
            .collect();
        let iterations: Vec<String> = points.iter().map(|p| p.0.to_string()).collect();
        (!points.is_empty()).then(|| Self {
            label: format!("paper, Table 2 (iterations {})", iterations.join(", ")),
            points,
        })
    }
}

/// Unit (or meaning) of a tuned parameter, for its panel's title.
fn unit_of(name: &str) -> &'static str {
    match name {
        "alpha" | "gamma" | "k" => "1/s",
        "beta" => "1/s²",
        "kp" => "K1·Kp in 1/s²",
        "ki" => "K1·Ki in 1/s³",
        "kd" => "K1·Kd in 1/s",
        "k1" => "common gain",
        "k2" => "s",
        _ => "",
    }
}

/// Writes `<stem>.svg` (best fitness against iteration, log scale, with `reference` drawn over
/// it where given; below, one panel per parameter, each on its own axis) and `<stem>.csv` into
/// `figures` and `data`. Reference points beyond the last iteration of the runs are left out.
/// Returns the files written.
pub fn convergence_figure(
    figures: &Path,
    data: &Path,
    stem: &str,
    title: &str,
    runs: &[(&str, &TuningResult)],
    reference: Option<&ReferencePoints>,
) -> Result<Vec<PathBuf>, TuneError> {
    let svg = figures.join(format!("{stem}.svg"));
    let csv = data.join(format!("{stem}.csv"));
    let names = runs
        .first()
        .map(|r| r.1.param_names.clone())
        .unwrap_or_default();
    let text = convergence_csv(runs, &names);
    std::fs::write(&csv, text).map_err(|e| werr(&csv, e))?;

    let last_iter = runs
        .iter()
        .filter_map(|r| r.1.history.last().map(|h| h.iter))
        .max()
        .unwrap_or(1)
        .max(1);
    let iters = last_iter as f64;
    let shown: Vec<(usize, f64)> = reference
        .map(|r| {
            r.points
                .iter()
                .copied()
                .filter(|&(k, v)| k <= last_iter && v.is_finite() && v > 0.0)
                .collect()
        })
        .unwrap_or_default();
    let pos: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.1.history.iter().map(|h| h.best_cost))
        .chain(shown.iter().map(|p| p.1))
        .filter(|c| c.is_finite() && *c > 0.0)
        .collect();
    let (lo, hi) = pos
        .iter()
        .fold((f64::INFINITY, 0.0f64), |a, &c| (a.0.min(c), a.1.max(c)));
    let (lo, hi) = if pos.is_empty() {
        (1e-3, 1.0)
    } else {
        (lo * 0.5, hi * 2.0)
    };
    // Parameter panels: two rows, as many columns as needed.
    let n_params = names.len();
    let cols = n_params.div_ceil(2).max(1);
    let rows = if n_params > cols { 2 } else { 1 };
    let top_px = 380u32;
    let panel_px = 250u32;
    let size = (1000u32, top_px + panel_px * rows as u32);

    let mut out = String::new();
    let mut curves = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| werr(&svg, e))?;
        let (top, bottom) = root.split_vertically(top_px);
        let mut chart = ChartBuilder::on(&top)
            .caption(format!("{title}: best fitness"), ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(
                0.0..iters,
                (lo..hi).log_scale().with_key_points(log_ticks(lo, hi)),
            )
            .map_err(|e| werr(&svg, e))?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_desc("best fitness (log scale)")
            .y_label_formatter(&|v| format!("{v}"))
            .draw()
            .map_err(|e| werr(&svg, e))?;
        for (i, (label, r)) in runs.iter().enumerate() {
            let style = CurveStyle::solid(&Palette99::pick(i).to_rgba(), 2.0);
            curves
                .draw(
                    &mut chart,
                    r.history.iter().map(|h| (h.iter as f64, h.best_cost)),
                    &style,
                )
                .map_err(|e| werr(&svg, e))?
                .label(format!("{label}: best fitness so far"))
                .legend(style.legend());
        }
        if let (Some(reference), false) = (reference, shown.is_empty()) {
            let mark = RGBColor(0, 0, 0);
            chart
                .draw_series(shown.iter().map(|&(k, v)| {
                    // The value beside its marker, on the left in the right fifth of the panel
                    // (where it would run off the edge).
                    let (dx, h) = if k as f64 > 0.8 * iters {
                        (-9, HPos::Right)
                    } else {
                        (9, HPos::Left)
                    };
                    let font = ("sans-serif", 13)
                        .into_font()
                        .color(&BLACK)
                        .pos(Pos::new(h, VPos::Center));
                    EmptyElement::at((k as f64, v))
                        + TriangleMarker::new((0, 0), 7, mark.filled())
                        + Text::new(significant(v, 5), (dx, -6), font)
                }))
                .map_err(|e| werr(&svg, e))?
                .label(if shown.len() < reference.points.len() {
                    format!(
                        "{}; points after iteration {last_iter} not drawn",
                        reference.label
                    )
                } else {
                    reference.label.clone()
                })
                .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 6, mark.filled()));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| werr(&svg, e))?;

        // One panel per parameter, every run in its fitness colour, each on its own axis.
        let panels = bottom.split_evenly((rows, cols));
        for (j, (name, area)) in names.iter().zip(panels.iter()).enumerate() {
            parameter_panel(area, &mut curves, runs, (j, name), iters)
                .map_err(|e| werr(&svg, e))?;
        }
        root.present().map_err(|e| werr(&svg, e))?;
    }
    curves.write(&svg, &out).map_err(|e| werr(&svg, e))?;
    Ok(vec![svg.clone(), csv])
}

/// The convergence figure's CSV: one row per (run, iteration), the parameters `names` last.
fn convergence_csv(runs: &[(&str, &TuningResult)], names: &[&str]) -> String {
    let mut text = String::from("run,iteration,evaluations,best_fitness");
    for n in names {
        let _ = write!(text, ",{n}");
    }
    text.push('\n');
    for (label, r) in runs {
        for row in &r.history {
            let _ = write!(
                text,
                "{label},{},{},{:e}",
                row.iter, row.evals, row.best_cost
            );
            for v in &row.best_params {
                let _ = write!(text, ",{v:e}");
            }
            text.push('\n');
        }
    }
    text
}

/// One parameter's panel of the convergence figure: parameter `j` (`name`) of every run against
/// the iteration, in the run's fitness colour, on its own axis.
fn parameter_panel(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    curves: &mut SubPixelCurves,
    runs: &[(&str, &TuningResult)],
    (j, name): (usize, &str),
    iters: f64,
) -> Result<(), String> {
    let values = runs
        .iter()
        .flat_map(|r| r.1.history.iter().filter_map(move |h| h.best_params.get(j)))
        .copied()
        .filter(|v| v.is_finite());
    let (vlo, vhi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
        (a.0.min(v), a.1.max(v))
    });
    let (vlo, vhi) = if vlo.is_finite() {
        // Gains are >= 0: the axis starts at 0 unless the values sit far above it.
        let base = if vlo >= 0.0 && vlo < 0.5 * vhi {
            0.0
        } else {
            vlo
        };
        let pad = 0.08 * (vhi - base).max(1e-12 * vhi.abs().max(1.0));
        (base - if base == 0.0 { 0.0 } else { pad }, vhi + pad)
    } else {
        (0.0, 1.0)
    };
    let fin = runs
        .first()
        .and_then(|r| r.1.history.last())
        .and_then(|h| h.best_params.get(j))
        .copied();
    let unit = unit_of(name);
    let caption = match (unit.is_empty(), fin) {
        (false, Some(f)) => format!("{name} ({unit}): final {}", significant(f, 4)),
        (true, Some(f)) => format!("{name}: final {}", significant(f, 4)),
        (false, None) => format!("{name} ({unit})"),
        (true, None) => name.to_string(),
    };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..iters, vlo..vhi)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("iteration")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&tick_label)
        .x_labels(6)
        .y_labels(6)
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, (_, r)) in runs.iter().enumerate() {
        let style = CurveStyle::solid(&Palette99::pick(i).to_rgba(), 2.0);
        curves
            .draw(
                &mut chart,
                r.history
                    .iter()
                    .filter_map(|h| h.best_params.get(j).map(|&v| (h.iter as f64, v))),
                &style,
            )
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;
    use crate::run::{IterationRow, Optimizer, TuningConfig};
    use tautline_control::{ControllerKind, LaneWidth};
    use tautline_hho::Parallelism;

    #[test]
    fn log_ticks_cover_the_range_and_print_as_written() {
        // table2's RTDC run: the data lie in 0.0055..0.0113, the axis in half and twice that
        // (0.9 decades): every mantissa, several ticks in each decade.
        let t = log_ticks(0.0028, 0.0226);
        assert_eq!(
            t,
            vec![0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009, 0.01, 0.02]
        );
        // 2.5 decades: 1, 2, 5.
        assert_eq!(
            log_ticks(0.004, 1.3),
            vec![0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0]
        );
        // Seven decades: every power of ten.
        assert_eq!(
            log_ticks(0.006, 2200.0),
            vec![0.01, 0.1, 1.0, 10.0, 100.0, 1000.0]
        );
        // Less than a factor of 5: every mantissa, printed as written.
        let labels: Vec<String> = log_ticks(0.21, 0.84)
            .iter()
            .map(|v| format!("{v}"))
            .collect();
        assert_eq!(labels, ["0.3", "0.4", "0.5", "0.6", "0.7", "0.8"]);
        assert!(log_ticks(0.0, 1.0).is_empty() && log_ticks(2.0, 1.0).is_empty());
        // Many decades: at most 12 ticks, still powers of ten.
        let wide = log_ticks(1e-30, 1e30);
        assert!(wide.len() <= 12 && wide.len() >= 6, "{wide:?}");
        assert_eq!(wide[0], 1e-30);
        // Every range of a factor 4 has at least two ticks; every range of up to 1.3 decades
        // at least one tick in each decade it covers fully, and at least three in all from a
        // factor of 10.
        for k in 0..200 {
            let lo = 10f64.powf(-3.0 + 0.03 * k as f64);
            assert!(log_ticks(lo, 4.0 * lo).len() >= 2, "{lo}");
            assert!(log_ticks(lo, 10.0 * lo).len() >= 9, "{lo}");
            assert!(log_ticks(lo, 30.0 * lo).len() >= 3, "{lo}");
        }
    }

    fn result(history: &[(usize, f64, [f64; 2])]) -> TuningResult {
        let cfg = TuningConfig {
            controller: ControllerKind::Rtdc,
            optimizer: Optimizer::Hho,
            population: 4,
            iterations: history.len().saturating_sub(1),
            seed: 1,
            max_evals: None,
            guub_weight: 0.0,
            stability: None,
            parallelism: Parallelism::Sequential,
            lanes: LaneWidth::Scalar,
        };
        TuningResult {
            config: cfg,
            param_names: vec!["alpha", "k"],
            fitness_at_iteration: BTreeMap::new(),
            history: history
                .iter()
                .map(|&(iter, best_cost, p)| IterationRow {
                    iter,
                    evals: 4 * (iter as u64 + 1),
                    best_cost,
                    best_params: p.to_vec(),
                })
                .collect(),
            best_params: BTreeMap::new(),
            best_position: history.last().map(|h| h.2.to_vec()).unwrap_or_default(),
            best_cost: history.last().map_or(f64::NAN, |h| h.1),
            evaluations: 4 * history.len() as u64,
            wall_s: 0.0,
            evals_per_s: 0.0,
        }
    }

    #[test]
    fn the_convergence_figure_overlays_the_reference_and_gives_each_gain_a_panel() {
        let dir = tempfile::tempdir().unwrap();
        let r = result(&[
            (0, 2.0, [1.0, 300.0]),
            (1, 0.5, [2.0, 200.0]),
            (2, 0.1, [2.5, 150.0]),
            (3, 0.05, [2.5, 140.0]),
        ]);
        let reference = ReferencePoints {
            label: "published".into(),
            points: vec![(1, 0.7), (3, 0.09), (50, 0.01)],
        };
        let files = convergence_figure(
            dir.path(),
            dir.path(),
            "conv",
            "T",
            &[("hho", &r)],
            Some(&reference),
        )
        .unwrap();
        let svg = std::fs::read_to_string(&files[0]).unwrap();
        // The reference label and the values of the points within the run; iteration 50 lies
        // beyond the run's last iteration and is left out.
        assert!(svg.contains("published; points after iteration 3 not drawn"));
        assert!(svg.contains(">\n0.7\n</text>") && svg.contains(">\n0.09\n</text>"));
        assert!(!svg.contains(">\n0.01\n</text>"));
        // One panel per gain, each titled with its unit and final value, on its own axis
        // (alpha's ticks stay below 3, k's reach 300).
        assert!(svg.contains("alpha (1/s): final 2.5"), "{svg}");
        assert!(svg.contains("k (1/s): final 140"));
        assert!(svg.contains(">\n300.0\n</text>") || svg.contains(">\n300\n</text>"));
        // Fitness + two gains: three sub-pixel curves, no placeholder left.
        assert_eq!(svg.matches("<path ").count(), 3);
        assert!(!svg.contains("@@"));
        // The CSV is the record, unchanged by the drawing.
        let csv = std::fs::read_to_string(&files[1]).unwrap();
        assert_eq!(csv.lines().count(), 5);
        assert!(
            csv.starts_with(
                "run,iteration,evaluations,best_fitness,alpha,k\nhho,0,4,2e0,1e0,3e2\n"
            ),
            "{csv}"
        );
    }

    #[test]
    fn table2_reference_points_are_the_papers() {
        let paper = tautline_model::fixtures::load_paper_values().unwrap();
        for c in ["rtdc", "rc"] {
            let r = ReferencePoints::table2(&paper, c).unwrap();
            assert_eq!(r.points.len(), 3, "{c}");
            for (k, v) in &r.points {
                assert_eq!(Some(*v), paper.table2_fitness(c, *k));
            }
            assert!(r.label.contains("1, 50, 100"), "{}", r.label);
        }
        assert!(ReferencePoints::table2(&paper, "pid").is_none());
    }
}
