//! Figures 5 and 6: the convergence of a tuning run (best fitness per iteration, log scale) and
//! the history of every parameter, as SVG with the CSV behind them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::TuneError;
use crate::run::TuningResult;

fn werr(path: &Path, e: impl std::fmt::Display) -> TuneError {
    TuneError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Ticks of a log axis over `[lo, hi]` (`0 < lo < hi`): the values `m 10^k` with `m` in 1, 2, 5
/// inside the range; only the powers of ten when those are more than 12 and at least two of them
/// fall inside (thinned to at most 12); every `m` from 1 to 9 when 1, 2, 5 give fewer than 3.
/// The caller's range spans at least a factor of 4 (half the smallest value to twice the
/// largest), which always holds two or more ticks; a narrower one may hold none. Each tick is
/// parsed from its decimal text, so it prints as written (`0.3`, not `0.30000000000000004`).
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
    let all = ticks(&[1, 2, 5]);
    let decades = ticks(&[1]);
    if all.len() > 12 && decades.len() >= 2 {
        // Every decade up to 12 of them; beyond, every second, third, ... decade.
        let stride = decades.len().div_ceil(12);
        decades.into_iter().step_by(stride).collect()
    } else if all.len() < 3 {
        ticks(&[1, 2, 3, 4, 5, 6, 7, 8, 9])
    } else {
        all
    }
}

/// Writes `<stem>.svg` (fitness and normalised parameters against iteration, one panel each) and
/// `<stem>.csv` into `figures` and `data`. Returns the files written.
pub fn convergence_figure(
    figures: &Path,
    data: &Path,
    stem: &str,
    title: &str,
    runs: &[(&str, &TuningResult)],
) -> Result<Vec<PathBuf>, TuneError> {
    let svg = figures.join(format!("{stem}.svg"));
    let csv = data.join(format!("{stem}.csv"));
    // CSV: one row per (run, iteration).
    let mut text = String::from("run,iteration,evaluations,best_fitness");
    let names = runs
        .first()
        .map(|r| r.1.param_names.clone())
        .unwrap_or_default();
    for n in &names {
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
    std::fs::write(&csv, text).map_err(|e| werr(&csv, e))?;

    let root = SVGBackend::new(&svg, (1000, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| werr(&svg, e))?;
    let (top, bottom) = root.split_vertically(360);
    let iters = runs
        .iter()
        .map(|r| r.1.history.len())
        .max()
        .unwrap_or(1)
        .max(2) as f64
        - 1.0;
    let pos: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.1.history.iter().map(|h| h.best_cost))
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
        .y_desc("fitness (log)")
        .y_label_formatter(&|v| format!("{v}"))
        .draw()
        .map_err(|e| werr(&svg, e))?;
    for (i, (label, r)) in runs.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                r.history
                    .iter()
                    .filter(|h| h.best_cost.is_finite() && h.best_cost > 0.0)
                    .map(|h| (h.iter as f64, h.best_cost)),
                color.stroke_width(2),
            ))
            .map_err(|e| werr(&svg, e))?
            .label(label.to_string())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(|e| werr(&svg, e))?;
    // Parameters of the first run, each divided by its final value.
    if let Some((_, r)) = runs.first() {
        let last = r
            .history
            .last()
            .map(|h| h.best_params.clone())
            .unwrap_or_default();
        let mut chart = ChartBuilder::on(&bottom)
            .caption(
                format!(
                    "{title}: best parameters / final value ({}; clipped to [0, 3])",
                    runs[0].0
                ),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..iters, 0.0..3.0)
            .map_err(|e| werr(&svg, e))?;
        chart
            .configure_mesh()
            .x_desc("iteration")
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_desc("parameter / final")
            .draw()
            .map_err(|e| werr(&svg, e))?;
        for (j, name) in r.param_names.iter().enumerate() {
            let fin = last.get(j).copied().unwrap_or(1.0);
            let scale = if fin.abs() > 1e-12 { fin } else { 1.0 };
            let color = Palette99::pick(j + 3).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    r.history
                        .iter()
                        .map(|h| (h.iter as f64, (h.best_params[j] / scale).clamp(0.0, 3.0))),
                    color.stroke_width(2),
                ))
                .map_err(|e| werr(&svg, e))?
                .label(if fin.abs() > 1e-12 {
                    format!("{name} (final {fin:.4})")
                } else {
                    // Nothing to divide by: the values themselves.
                    format!("{name} (final 0: drawn as is)")
                })
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(|e| werr(&svg, e))?;
    }
    root.present().map_err(|e| werr(&svg, e))?;
    drop(root);
    Ok(vec![svg.clone(), csv])
}

#[cfg(test)]
mod tests {
    use super::log_ticks;

    #[test]
    fn log_ticks_cover_the_range_and_print_as_written() {
        // table2's RTDC run: the data lie in 0.0055..0.0113, the axis in half and twice that.
        let t = log_ticks(0.0028, 0.0226);
        assert_eq!(t, vec![0.005, 0.01, 0.02]);
        assert!(t.iter().any(|&v| v < 0.01), "a tick below 0.01: {t:?}");
        // Seven decades: only the powers of ten.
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
        // Every range of a factor 4 has at least two ticks.
        for k in 0..200 {
            let lo = 10f64.powf(-3.0 + 0.03 * k as f64);
            assert!(log_ticks(lo, 4.0 * lo).len() >= 2, "{lo}");
        }
    }
}
