//! Figures 2-4 of Section 2 as SVG (plotters), each with the CSV of the data behind it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::paper::PaperValues;
use crate::statics::{StaticModel, StaticsReport, ValidStaticsSetup};

pub mod curves;

pub use curves::{CurveStyle, SubPixelCurves, tick_label};

/// Failure while writing a figure or its data.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FigureError {
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// File being written.
        path: PathBuf,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// Plotters failed while drawing.
    #[error("cannot draw {path}: {message}")]
    Plot {
        /// Figure being drawn.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
}

const SIZE: (u32, u32) = (900, 620);

/// Maps a plotters error while drawing `path` into [`FigureError::Plot`] (shared by the figure
/// modules of the other crates).
pub fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> FigureError + '_ {
    move |e| FigureError::Plot {
        path: path.to_owned(),
        message: e.to_string(),
    }
}

/// Maps an I/O error while writing `path` into [`FigureError::Io`].
pub fn io_err(path: &Path) -> impl Fn(std::io::Error) -> FigureError + '_ {
    move |source| FigureError::Io {
        path: path.to_owned(),
        source,
    }
}

/// Writes a figure's text file (SVG or CSV) at `path`, an error naming it.
pub fn write_text(path: &Path, text: &str) -> Result<(), FigureError> {
    std::fs::write(path, text).map_err(io_err(path))
}

/// The range of the finite `values` padded by 5 % of its span (at least `min_span`) on each side:
/// an axis range for the figures of the other crates; `(-1, 1)` when no value is finite.
pub fn padded_range(values: impl Iterator<Item = f64>, min_span: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(min_span);
    (lo - pad, hi + pad)
}

fn range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let pad = 0.05 * (hi - lo).max(1.0);
    (lo - pad, hi + pad)
}

/// Writes `figure2.svg/.csv`, `figure3.svg/.csv` and `figure4.svg/.csv` into `dir` (created if
/// missing) and returns the paths written. `paper` supplies the reference values marked on the
/// figures (263 N, 37.6 N, 1.18 rad).
pub fn write_all(
    dir: &Path,
    model: &StaticModel,
    setup: &ValidStaticsSetup,
    report: &StaticsReport,
    paper: &PaperValues,
) -> Result<Vec<PathBuf>, FigureError> {
    std::fs::create_dir_all(dir).map_err(|source| FigureError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let mut out = Vec::new();
    out.extend(figure2(dir, model, setup, report, paper)?);
    out.extend(figure3(dir, model, setup, report, paper)?);
    out.extend(figure4(dir, model, setup, report, paper)?);
    Ok(out)
}

/// A curve of Figure 2: cable angle (rad), the part with `T >= 0`, the part with `T < 0`.
type SplitCurve = (f64, Vec<(f64, f64)>, Vec<(f64, f64)>);

/// Figure 2: `D(alpha, theta)` of eq. (2). The CSV holds the whole grid, with `cable_pulls`
/// false where the equilibrium needs `T < 0` (pitch below `alpha_c`: the cable would have to push,
/// so that drag and tension are the algebra of eq. (2), not a physical state); the SVG draws one
/// curve per cable angle of `figure2_cable_angles_rad`, marks `alpha_c`, the grid maximum and the
/// paper's 263 N.
fn figure2(
    dir: &Path,
    model: &StaticModel,
    setup: &ValidStaticsSetup,
    r: &StaticsReport,
    paper: &PaperValues,
) -> Result<Vec<PathBuf>, FigureError> {
    let csv_path = dir.join("figure2.csv");
    let mut csv = String::from("alpha_rad,theta_rad,drag_n,tension_n,cable_pulls\n");
    for &theta in &setup.thetas_rad {
        for &alpha in &setup.alphas_rad {
            let e = model.equilibrium(alpha, theta);
            let _ = writeln!(
                csv,
                "{alpha},{theta},{},{},{}",
                e.drag_n,
                e.tension_n,
                e.tension_n >= 0.0
            );
        }
    }
    write_text(&csv_path, &csv)?;

    let svg_path = dir.join("figure2.svg");
    let thetas = &setup.setup.figure2_cable_angles_rad;
    // T = (U1 sin(alpha) - G) / sin(theta) changes sign at alpha_c = asin(G / U1) whatever theta:
    // each curve is split there, the part with T < 0 drawn dashed, both parts sharing the point
    // at alpha_c so that they meet on its line.
    let ac = r.untethered_critical_pitch_rad;
    let drag_curves: Vec<SplitCurve> = thetas
        .iter()
        .map(|&t| {
            let at = |a: f64| (a, model.tethered_drag_n(a, t));
            let pushes = |a: f64| model.tethered_tension_n(a, t) < 0.0;
            let grid = setup.alphas_rad.iter().copied();
            let mut physical: Vec<(f64, f64)> =
                grid.clone().filter(|&a| !pushes(a)).map(at).collect();
            let mut pushing: Vec<(f64, f64)> = grid.filter(|&a| pushes(a)).map(at).collect();
            if !physical.is_empty() && !pushing.is_empty() {
                physical.insert(0, at(ac));
                pushing.push(at(ac));
            }
            (t, physical, pushing)
        })
        .collect();
    let (ylo, yhi) = range_of(
        drag_curves
            .iter()
            .flat_map(|(_, c, d)| c.iter().chain(d).map(|p| p.1))
            .chain([r.tethered_max_drag_n, 0.0]),
    );
    let (xlo, xhi) = (
        setup.alphas_rad[0],
        *setup.alphas_rad.last().unwrap_or(&1.6),
    );
    let e = plot_err(&svg_path);
    let mut svg = String::new();
    let mut curves = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Fig. 2: tethered wind drag D(α, θ) at full lift, eq. (2)",
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(xlo..xhi, ylo..yhi)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("UAV pitch α (rad)")
            .y_desc("wind drag held D (N)")
            .y_label_formatter(&tick_label)
            .draw()
            .map_err(&e)?;
        let shade = RGBColor(120, 120, 120).mix(0.15);
        if ac > xlo {
            chart
                .draw_series([Rectangle::new(
                    [(xlo, ylo), (ac.min(xhi), yhi)],
                    shade.filled(),
                )])
                .map_err(&e)?
                .label("α < α_c (shaded, curves dashed): T < 0, the cable would push: not physical")
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], shade.filled())
                });
        }
        for (i, (theta, physical, pushing)) in drag_curves.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            curves
                .draw(
                    &mut chart,
                    pushing.iter().copied(),
                    &CurveStyle::solid(&color.mix(0.8), 1.5).dashed(6.0, 4.0),
                )
                .map_err(&e)?;
            let style = CurveStyle::solid(&color, 2.0);
            curves
                .draw(&mut chart, physical.iter().copied(), &style)
                .map_err(&e)?
                .label(format!("θ = {theta:.3} rad"))
                .legend(style.legend());
        }
        curves
            .draw(
                &mut chart,
                [(ac, ylo), (ac, yhi)],
                &CurveStyle::solid(&BLACK.mix(0.5), 1.0),
            )
            .map_err(&e)?
            .label(format!("α_c = asin(G/U1) = {ac:.4} rad: T = 0"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
        let p = paper.tethered_max_drag.value;
        curves
            .draw(
                &mut chart,
                [(xlo, p), (xhi, p)],
                &CurveStyle::solid(&RED.mix(0.6), 1.0),
            )
            .map_err(&e)?
            .label(format!("paper: {p} N"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.mix(0.6)));
        let (bx, by) = (r.tethered_max_drag_pitch_rad, r.tethered_max_drag_n);
        chart
            .draw_series([Circle::new((bx, by), 5, RED.filled())])
            .map_err(&e)?
            .label(format!(
                "grid max {by:.1} N at α = {bx:.3}, θ = {:.3} rad (T = {:.0} N)",
                r.tethered_max_drag_cable_angle_rad, r.tethered_max_drag_tension_n
            ))
            .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;
        root.present().map_err(&e)?;
    }
    curves.write(&svg_path, &svg)?;
    Ok(vec![svg_path.clone(), csv_path])
}

/// Figure 3: the free UAV's `D = G cot(alpha)` for `alpha >= alpha_c`, eq. (1).
fn figure3(
    dir: &Path,
    model: &StaticModel,
    setup: &ValidStaticsSetup,
    r: &StaticsReport,
    paper: &PaperValues,
) -> Result<Vec<PathBuf>, FigureError> {
    let ac = r.untethered_critical_pitch_rad;
    let pts: Vec<(f64, f64)> = std::iter::once(ac)
        .chain(setup.alphas_rad.iter().copied().filter(|&a| a > ac))
        .filter_map(|a| model.free_drag_n(a).map(|d| (a, d)))
        .collect();
    let csv_path = dir.join("figure3.csv");
    let mut csv = String::from("alpha_rad,drag_n\n");
    for (a, d) in &pts {
        let _ = writeln!(csv, "{a},{d}");
    }
    write_text(&csv_path, &csv)?;

    let svg_path = dir.join("figure3.svg");
    let e = plot_err(&svg_path);
    let (xlo, xhi) = (
        setup.alphas_rad[0],
        *setup.alphas_rad.last().unwrap_or(&1.6),
    );
    let yhi = 1.1 * r.untethered_max_drag_n;
    let mut svg = String::new();
    let mut curves = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Fig. 3: free UAV wind drag D = G cot α, eq. (1)",
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(xlo..xhi, 0.0..yhi)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("UAV pitch α (rad)")
            .y_desc("wind drag held D (N)")
            .draw()
            .map_err(&e)?;
        curves
            .draw(
                &mut chart,
                pts.iter().copied(),
                &CurveStyle::solid(&BLUE, 2.0),
            )
            .map_err(&e)?
            .label(format!("G cot α, G = {:.3} N", r.weight_n))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        curves
            .draw(
                &mut chart,
                [(ac, 0.0), (ac, yhi)],
                &CurveStyle::solid(&BLACK.mix(0.5), 1.0),
            )
            .map_err(&e)?
            .label(format!(
                "α_c = asin(G/U1) = {ac:.4} rad (less lift cannot hover)"
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.5)));
        let p = paper.untethered_max_drag.value;
        curves
            .draw(
                &mut chart,
                [(xlo, p), (xhi, p)],
                &CurveStyle::solid(&RED.mix(0.6), 1.0),
            )
            .map_err(&e)?
            .label(format!("paper: {p} N"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.mix(0.6)));
        chart
            .draw_series([Circle::new((ac, r.untethered_max_drag_n), 5, RED.filled())])
            .map_err(&e)?
            .label(format!("max {:.2} N at α_c", r.untethered_max_drag_n))
            .legend(|(x, y)| Circle::new((x + 10, y), 4, RED.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;
        root.present().map_err(&e)?;
    }
    curves.write(&svg_path, &svg)?;
    Ok(vec![svg_path.clone(), csv_path])
}

/// Figure 4: `D*(theta)` (pitch optimised), with the working and break-load tension limits, the
/// free maximum and both critical angles.
fn figure4(
    dir: &Path,
    model: &StaticModel,
    setup: &ValidStaticsSetup,
    r: &StaticsReport,
    paper: &PaperValues,
) -> Result<Vec<PathBuf>, FigureError> {
    let work = setup.setup.working_tension;
    let brk = setup.setup.break_tension;
    let csv_path = dir.join("figure4.csv");
    let mut csv = String::from(
        "theta_rad,optimal_pitch_rad,drag_n,tension_n,working_limited_pitch_rad,\
         working_limited_drag_n,working_limited_tension_n,break_limited_drag_n,\
         break_limited_tension_n\n",
    );
    let mut opt = Vec::new();
    let mut lim = Vec::new();
    let mut lim_b = Vec::new();
    for &t in &setup.thetas_rad {
        let o = model.tethered_optimum(t);
        let w = model.tension_limited_optimum(t, work);
        let b = model.tension_limited_optimum(t, brk);
        let f = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
        let _ = writeln!(
            csv,
            "{t},{},{},{},{},{},{},{},{}",
            o.alpha_rad,
            o.drag_n,
            o.tension_n,
            f(w.map(|e| e.alpha_rad)),
            f(w.map(|e| e.drag_n)),
            f(w.map(|e| e.tension_n)),
            f(b.map(|e| e.drag_n)),
            f(b.map(|e| e.tension_n)),
        );
        opt.push((t, o.drag_n));
        if let Some(w) = w {
            lim.push((t, w.drag_n));
        }
        if let Some(b) = b {
            lim_b.push((t, b.drag_n));
        }
    }
    write_text(&csv_path, &csv)?;

    let svg_path = dir.join("figure4.svg");
    let e = plot_err(&svg_path);
    let (xlo, xhi) = (0.0, *setup.thetas_rad.last().unwrap_or(&1.6));
    let (_, yhi) = range_of(opt.iter().map(|p| p.1));
    let mut svg = String::new();
    let mut curves = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Fig. 4: best wind drag D*(θ) = (U1 − G cos θ)/sin θ over pitch",
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(xlo..xhi, 0.0..yhi)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("cable angle θ (rad)")
            .y_desc("wind drag held D* (N)")
            .draw()
            .map_err(&e)?;
        curves
            .draw(
                &mut chart,
                opt.iter().copied(),
                &CurveStyle::solid(&BLUE, 2.0),
            )
            .map_err(&e)?
            .label("no tension limit (paper)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        curves
            .draw(
                &mut chart,
                lim.iter().copied(),
                &CurveStyle::solid(&GREEN, 2.0),
            )
            .map_err(&e)?
            .label(format!(
                "{} ≤ T ≤ {} N (working limit)",
                work.min_n, work.max_n
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
        curves
            .draw(
                &mut chart,
                lim_b.iter().copied(),
                &CurveStyle::solid(&MAGENTA, 2.0),
            )
            .map_err(&e)?
            .label(format!("{} ≤ T ≤ {} N (break load)", brk.min_n, brk.max_n))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], MAGENTA));
        let p = paper.untethered_max_drag.value;
        curves
            .draw(
                &mut chart,
                [(xlo, p), (xhi, p)],
                &CurveStyle::solid(&RED.mix(0.6), 1.0),
            )
            .map_err(&e)?
            .label(format!("paper: free maximum {p} N"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.mix(0.6)));
        if let Some(tp) = r.critical_cable_angle_paper_rad {
            curves
                .draw(
                    &mut chart,
                    [(tp, 0.0), (tp, yhi)],
                    &CurveStyle::solid(&RED.mix(0.6), 1.0),
                )
                .map_err(&e)?
                .label(format!(
                    "θ = {tp:.4} rad: D* = {p} N (paper prints {} rad)",
                    paper.critical_cable_angle.value
                ))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.mix(0.6)));
        }
        let tc = r.critical_cable_angle_rad;
        curves
            .draw(
                &mut chart,
                [(tc, 0.0), (tc, yhi)],
                &CurveStyle::solid(&BLACK.mix(0.6), 1.0),
            )
            .map_err(&e)?
            .label(format!(
                "θ_c = acos(G/U1) = {tc:.4} rad: T* = 0, D* = {:.2} N",
                r.untethered_max_drag_n
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.6)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;
        root.present().map_err(&e)?;
    }
    curves.write(&svg_path, &svg)?;
    Ok(vec![svg_path.clone(), csv_path])
}
