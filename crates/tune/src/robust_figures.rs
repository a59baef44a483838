//! The figures of a Monte Carlo run (`tautline robustness --out`): the empirical CDF of the
//! fitness, a histogram of the peak cable tension, and the fitness against the drawn delay.
//! Each SVG has its CSV beside it (the figure's data; the drawing never changes it).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use tautline_model::figures::{CurveStyle, SubPixelCurves, tick_label};

use crate::TuneError;
use crate::robust::SampleOutcome;

fn werr(path: &Path, e: impl std::fmt::Display) -> TuneError {
    TuneError::Write {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// The most points a figure draws (its CSV has them all): beyond, the scatter of the fitness
/// against the delay draws every `ceil(N / SCATTER_POINTS)`-th sample by index and the CDF every
/// as many-th step, so a run of a million samples gives SVGs of a few MB.
const SCATTER_POINTS: usize = 20_000;

/// Bins of the peak-tension histogram.
const BINS: usize = 40;

/// Writes a CSV of `header` and `rows` (one a sample, so buffered rather than built in memory).
fn write_csv(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = String>,
) -> Result<(), TuneError> {
    use std::io::Write as _;
    let file = std::fs::File::create(path).map_err(|e| werr(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(w, "{header}").map_err(|e| werr(path, e))?;
    for row in rows {
        writeln!(w, "{row}").map_err(|e| werr(path, e))?;
    }
    w.flush().map_err(|e| werr(path, e))
}

/// `[lo, hi]` of finite `values` with a little room, or `[0, 1]` when there are none.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(v), a.1.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.04 * (hi - lo).max(1e-9 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

/// Writes `fitness_cdf.svg/.csv`, `peak_tension_hist.svg/.csv` and (when the delay is uncertain)
/// `fitness_vs_delay.svg/.csv` into `dir`; `title` names the controller and scenario. Returns
/// the files written.
pub fn monte_carlo_figures(
    dir: &Path,
    title: &str,
    results: &[SampleOutcome],
) -> Result<Vec<PathBuf>, TuneError> {
    let mut written = Vec::new();
    written.extend(fitness_cdf(dir, title, results)?);
    written.extend(tension_histogram(dir, title, results)?);
    if results.iter().any(|r| r.delay_s.is_some()) {
        written.extend(fitness_vs_delay(dir, title, results)?);
    }
    Ok(written)
}

/// The empirical CDF of the fitness, log x axis: `F(f) = #{fitness <= f} / N`.
fn fitness_cdf(
    dir: &Path,
    title: &str,
    results: &[SampleOutcome],
) -> Result<Vec<PathBuf>, TuneError> {
    let svg = dir.join("fitness_cdf.svg");
    let csv = dir.join("fitness_cdf.csv");
    let mut f: Vec<f64> = results.iter().map(|r| r.fitness).collect();
    f.sort_by(f64::total_cmp);
    let n = f.len().max(1) as f64;
    let pts: Vec<(f64, f64)> = f
        .iter()
        .enumerate()
        .map(|(i, &v)| (v, (i + 1) as f64 / n))
        .collect();
    write_csv(
        &csv,
        "fitness,cdf",
        pts.iter().map(|(v, p)| format!("{v:e},{p}")),
    )?;
    let positive = || pts.iter().map(|p| p.0).filter(|v| *v > 0.0);
    let lo = positive().fold(f64::INFINITY, f64::min);
    let hi = positive().fold(0.0, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo * 0.5, hi * 2.0)
    } else {
        (1e-3, 1e4)
    };
    let mut out = String::new();
    let mut curves = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| werr(&svg, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: fitness over the samples"),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((lo..hi).log_scale(), 0.0..1.0)
            .map_err(|e| werr(&svg, e))?;
        chart
            .configure_mesh()
            .x_desc("fitness (log scale)")
            .y_desc("fraction of samples with fitness <= x")
            .x_label_formatter(&|v| format!("{v:e}"))
            .y_label_formatter(&tick_label)
            .draw()
            .map_err(|e| werr(&svg, e))?;
        // Steps of the empirical CDF (a sample of fitness 0 sits at the left edge).
        // Beyond SCATTER_POINTS samples, every k-th step (and the last): the drawn CDF is then
        // off by at most k / N, under a pixel.
        let k = pts.len().div_ceil(SCATTER_POINTS).max(1);
        let kept = pts
            .iter()
            .enumerate()
            .filter(|(i, _)| (i + 1) % k == 0 || i + 1 == pts.len())
            .map(|(_, p)| p);
        let mut steps = Vec::with_capacity(2 * pts.len().min(SCATTER_POINTS + 1));
        let mut prev = 0.0;
        for &(v, p) in kept {
            let x = v.max(lo);
            steps.push((x, prev));
            steps.push((x, p));
            prev = p;
        }
        let style = CurveStyle::solid(&BLUE.to_rgba(), 2.0);
        curves
            .draw(&mut chart, steps, &style)
            .map_err(|e| werr(&svg, e))?
            .label(format!("{} samples", pts.len()))
            .legend(style.legend());
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| werr(&svg, e))?;
        root.present().map_err(|e| werr(&svg, e))?;
    }
    curves.write(&svg, &out).map_err(|e| werr(&svg, e))?;
    Ok(vec![svg, csv])
}

/// A histogram of the peak commanded tension (N).
fn tension_histogram(
    dir: &Path,
    title: &str,
    results: &[SampleOutcome],
) -> Result<Vec<PathBuf>, TuneError> {
    let svg = dir.join("peak_tension_hist.svg");
    let csv = dir.join("peak_tension_hist.csv");
    let t: Vec<f64> = results.iter().map(|r| r.peak_tension_n).collect();
    let (lo, hi) = range(t.iter().copied());
    let width = (hi - lo) / BINS as f64;
    let mut counts = [0u64; BINS];
    for v in t.iter().filter(|v| v.is_finite()) {
        let b = (((v - lo) / width) as usize).min(BINS - 1);
        counts[b] += 1;
    }
    let mut text = String::from("bin_lo_n,bin_hi_n,count\n");
    for (i, c) in counts.iter().enumerate() {
        let a = lo + i as f64 * width;
        let _ = writeln!(text, "{a},{},{c}", a + width);
    }
    std::fs::write(&csv, text).map_err(|e| werr(&csv, e))?;
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.08;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| werr(&svg, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(format!("{title}: peak cable tension"), ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(lo..hi, 0.0..top)
            .map_err(|e| werr(&svg, e))?;
        chart
            .configure_mesh()
            .x_desc("peak commanded tension (N)")
            .y_desc("samples")
            .x_label_formatter(&tick_label)
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()
            .map_err(|e| werr(&svg, e))?;
        chart
            .draw_series(counts.iter().enumerate().map(|(i, &c)| {
                let a = lo + i as f64 * width;
                Rectangle::new([(a, 0.0), (a + width, c as f64)], BLUE.mix(0.6).filled())
            }))
            .map_err(|e| werr(&svg, e))?;
        root.present().map_err(|e| werr(&svg, e))?;
    }
    std::fs::write(&svg, out).map_err(|e| werr(&svg, e))?;
    Ok(vec![svg, csv])
}

/// The fitness of each sample against its drawn delay (s), log y axis.
fn fitness_vs_delay(
    dir: &Path,
    title: &str,
    results: &[SampleOutcome],
) -> Result<Vec<PathBuf>, TuneError> {
    let svg = dir.join("fitness_vs_delay.svg");
    let csv = dir.join("fitness_vs_delay.csv");
    let pts: Vec<(f64, f64)> = results
        .iter()
        .filter_map(|r| r.delay_s.map(|d| (d, r.fitness)))
        .collect();
    write_csv(
        &csv,
        "delay_s,fitness",
        pts.iter().map(|(d, f)| format!("{d},{f:e}")),
    )?;
    let (dlo, dhi) = range(pts.iter().map(|p| p.0));
    let positive = || pts.iter().map(|p| p.1).filter(|v| *v > 0.0);
    let flo = positive().fold(f64::INFINITY, f64::min);
    let fhi = positive().fold(0.0, f64::max);
    let (flo, fhi) = if flo.is_finite() && fhi > flo {
        (flo * 0.5, fhi * 2.0)
    } else {
        (1e-3, 1e4)
    };
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| werr(&svg, e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("{title}: fitness against the drawn delay"),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(dlo..dhi, (flo..fhi).log_scale())
            .map_err(|e| werr(&svg, e))?;
        chart
            .configure_mesh()
            .x_desc("drawn input delay tau (s)")
            .y_desc("fitness (log scale)")
            .x_label_formatter(&tick_label)
            .y_label_formatter(&|v| format!("{v:e}"))
            .draw()
            .map_err(|e| werr(&svg, e))?;
        chart
            .draw_series(
                pts.iter()
                    .step_by(pts.len().div_ceil(SCATTER_POINTS).max(1))
                    .map(|&(d, f)| Circle::new((d, f.max(flo)), 2, BLUE.mix(0.5).filled())),
            )
            .map_err(|e| werr(&svg, e))?;
        root.present().map_err(|e| werr(&svg, e))?;
    }
    std::fs::write(&svg, out).map_err(|e| werr(&svg, e))?;
    Ok(vec![svg, csv])
}
