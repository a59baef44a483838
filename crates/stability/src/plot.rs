//! SVG figures: a root plot and a stability map over two parameters.

use crate::complex::C64;
use crate::dde::RootOptions;
use crate::error::StabilityError;
use crate::loops::LinearLoop;
use crate::report::spectral_abscissa;
use plotters::prelude::*;
use rayon::prelude::*;
use serde::Serialize;
use std::path::Path;

fn plot_err(path: &Path, e: impl std::fmt::Display) -> StabilityError {
    StabilityError::Plot {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// A tick label as plotters prints an `f64` axis by default, except that a value printing as a
/// negative zero (`-0.0`, a key point a rounding error below 0) loses its sign. (The figure
/// modules of the other crates share `tautline_model::figures::tick_label`; this crate depends on
/// no other workspace crate, so it keeps its own.)
fn tick_label(v: &f64) -> String {
    use plotters::coord::ranged1d::ValueFormatter;
    let s = plotters::coord::types::RangedCoordf64::format(v);
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_owned(),
        _ => s,
    }
}

/// Scatter plot of characteristic roots in the complex plane, with the imaginary axis.
///
/// # Errors
/// [`StabilityError::Plot`] if the file cannot be written.
pub fn plot_roots(path: &Path, roots: &[C64], title: &str) -> Result<(), StabilityError> {
    let finite: Vec<C64> = roots.iter().copied().filter(|z| z.is_finite()).collect();
    let (mut x0, mut x1, mut y0, mut y1) = (-1.0f64, 0.5f64, -1.0f64, 1.0f64);
    for z in &finite {
        x0 = x0.min(z.re);
        x1 = x1.max(z.re);
        y0 = y0.min(z.im);
        y1 = y1.max(z.im);
    }
    let px = 0.1 * (x1 - x0);
    let py = 0.1 * (y1 - y0);
    let root = SVGBackend::new(path, (800, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(20)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((x0 - px)..(x1 + px), (y0 - py)..(y1 + py))
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("Re s (1/s)")
        .y_desc("Im s (rad/s)")
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    chart
        .draw_series(LineSeries::new(
            vec![(0.0, y0 - py), (0.0, y1 + py)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| plot_err(path, e))?;
    for (stable, color, label) in [
        (true, BLUE, "root with Re s < 0 (decays)"),
        (false, RED, "root with Re s >= 0 (does not decay)"),
    ] {
        chart
            .draw_series(
                finite
                    .iter()
                    .filter(|z| (z.re < 0.0) == stable)
                    .map(|z| Cross::new((z.re, z.im), 5, color.stroke_width(2))),
            )
            .map_err(|e| plot_err(path, e))?
            .label(label)
            .legend(move |(x, y)| Cross::new((x + 10, y), 5, color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}

/// Spectral abscissa on a grid of (true delay `tau`, loop gain) values.
#[derive(Clone, Debug, Serialize)]
pub struct StabilityMap {
    /// Name of the x parameter.
    pub x_name: String,
    /// Name of the y parameter.
    pub y_name: String,
    /// x values.
    pub xs: Vec<f64>,
    /// y values.
    pub ys: Vec<f64>,
    /// `abscissa[iy][ix]`; `None` where the computation failed.
    pub abscissa: Vec<Vec<Option<f64>>>,
}

/// Spectral abscissa over `tau in [0, tau_hi]` x gain factor in `[0.05, gain_hi]`, where the gain
/// factor multiplies `K` (RTDC) or `K1` (RC) of `lp`. Cells run in parallel (rayon); faer runs
/// sequentially inside each cell, so the result does not depend on the thread count.
///
/// # Errors
/// [`StabilityError::InvalidParameter`] for a malformed range or grid.
pub fn stability_map(
    lp: &LinearLoop,
    opts: &RootOptions,
    tau_hi_s: f64,
    gain_hi: f64,
    nx: usize,
    ny: usize,
) -> Result<StabilityMap, StabilityError> {
    crate::error::check(
        "tau_hi_s",
        tau_hi_s,
        tau_hi_s > 0.0,
        "must be finite and > 0",
    )?;
    crate::error::check(
        "gain_hi",
        gain_hi,
        gain_hi > 0.05,
        "must be finite and > 0.05",
    )?;
    crate::error::check(
        "nx",
        nx as f64,
        (2..=400).contains(&nx),
        "must be in 2..=400",
    )?;
    crate::error::check(
        "ny",
        ny as f64,
        (2..=400).contains(&ny),
        "must be in 2..=400",
    )?;
    let xs: Vec<f64> = (0..nx)
        .map(|i| tau_hi_s * i as f64 / (nx - 1) as f64)
        .collect();
    let ys: Vec<f64> = (0..ny)
        .map(|j| 0.05 + (gain_hi - 0.05) * j as f64 / (ny - 1) as f64)
        .collect();
    let cell = |tau: f64, f: f64| -> Option<f64> {
        let c = lp.controller.with_loop_gain_scaled(f);
        let mut d = lp.delays;
        d.tau_s = tau;
        let l = LinearLoop::new(c, d, lp.g0).ok()?;
        spectral_abscissa(&l, opts).ok()
    };
    let abscissa: Vec<Vec<Option<f64>>> = ys
        .par_iter()
        .map(|&f| xs.iter().map(|&t| cell(t, f)).collect())
        .collect();
    let gain = lp.controller.loop_gain_ratio_name();
    Ok(StabilityMap {
        x_name: "tau (s)".into(),
        y_name: gain.into(),
        xs,
        ys,
        abscissa,
    })
}

/// Draws a [`StabilityMap`]: blue where stable, red where unstable (darker = further from 0),
/// grey where the computation failed, and a marker at `(x_mark, y_mark)`.
///
/// # Errors
/// [`StabilityError::Plot`] if the file cannot be written.
pub fn plot_stability_map(
    path: &Path,
    map: &StabilityMap,
    mark: Option<(f64, f64)>,
    title: &str,
) -> Result<(), StabilityError> {
    let nx = map.xs.len();
    let ny = map.ys.len();
    if nx < 2 || ny < 2 {
        return Err(plot_err(path, "map needs at least 2x2 cells"));
    }
    let dx = map.xs[1] - map.xs[0];
    let dy = map.ys[1] - map.ys[0];
    let root = SVGBackend::new(path, (800, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(20)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(
            (map.xs[0] - dx / 2.0)..(map.xs[nx - 1] + dx / 2.0),
            (map.ys[0] - dy / 2.0)..(map.ys[ny - 1] + dy / 2.0),
        )
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc(map.x_name.as_str())
        .y_desc(map.y_name.as_str())
        .x_label_formatter(&tick_label)
        .y_label_formatter(&tick_label)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    let mut cells = Vec::with_capacity(nx * ny);
    for (j, row) in map.abscissa.iter().enumerate() {
        for (i, v) in row.iter().enumerate() {
            let color = match v {
                None => RGBColor(180, 180, 180),
                Some(a) => {
                    let t = (a.abs() / (0.2 + a.abs())).clamp(0.0, 1.0);
                    let shade = (200.0 - 160.0 * t) as u8;
                    if *a < 0.0 {
                        RGBColor(shade, shade, 255)
                    } else {
                        RGBColor(255, shade, shade)
                    }
                }
            };
            let (x, y) = (map.xs[i], map.ys[j]);
            cells.push(Rectangle::new(
                [(x - dx / 2.0, y - dy / 2.0), (x + dx / 2.0, y + dy / 2.0)],
                color.filled(),
            ));
        }
    }
    chart.draw_series(cells).map_err(|e| plot_err(path, e))?;
    // The key: the colours, with "darker" for a larger |abscissa|.
    for (color, label) in [
        (
            RGBColor(40, 40, 255),
            "spectral abscissa < 0: decays (darker: faster)",
        ),
        (
            RGBColor(255, 40, 40),
            "spectral abscissa >= 0: grows (darker: faster)",
        ),
        (RGBColor(180, 180, 180), "not computed"),
    ] {
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
            .map_err(|e| plot_err(path, e))?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.filled()));
    }
    if let Some((x, y)) = mark {
        chart
            .draw_series(std::iter::once(Cross::new(
                (x, y),
                8,
                BLACK.stroke_width(3),
            )))
            .map_err(|e| plot_err(path, e))?
            .label("the loop analysed")
            .legend(|(x, y)| Cross::new((x + 7, y), 6, BLACK.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.85))
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::tick_label;

    #[test]
    fn negative_zero_ticks_print_as_zero() {
        assert_eq!(tick_label(&-1e-17), "0.0");
        assert_eq!(tick_label(&-0.0), "0.0");
        assert_eq!(tick_label(&-0.2), "-0.2");
        assert_eq!(tick_label(&30.0), "30.0");
    }
}
