//! Section 4's Figures 7 (disturbance), 8 (position error) and 9 (cable tension) as SVG, and the
//! trajectories as one CSV. Several runs overlay in one figure, as in Figure 8.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::eval::{Evaluator, Trajectory};

pub use tautline_model::figures::FigureError;
use tautline_model::figures::{
    CurveStyle, SubPixelCurves, io_err, padded_range, plot_err, tick_label,
};

const SIZE: (u32, u32) = (900, 560);

/// Points drawn per curve at most (the CSV keeps every node).
const MAX_POINTS: usize = 4000;

fn thin<T: Copy>(v: &[T]) -> impl Iterator<Item = T> + '_ {
    let stride = v.len().div_ceil(MAX_POINTS).max(1);
    v.iter().step_by(stride).copied().chain(v.last().copied())
}

/// The legend corner that hides the fewest drawn points: of the upper right (the default), upper
/// left, lower right, lower left and middle right, the first whose box, `rows` legend rows high and
/// 45% of the plot wide (the labels are long), covers the fewest points of `curves` (in plot
/// coordinates over the ranges `x` and `y`).
fn legend_corner<'a>(
    curves: impl Iterator<Item = &'a [(f64, f64)]> + Clone,
    x: (f64, f64),
    y: (f64, f64),
    rows: usize,
) -> SeriesLabelPosition {
    // About 18 px a row plus the border, of about 460 px of plot height.
    let tall = (0.03 + 0.04 * rows as f64).min(0.5);
    let wide = 0.45;
    let boxes = [
        (
            SeriesLabelPosition::UpperRight,
            (1.0 - wide, 1.0),
            (1.0 - tall, 1.0),
        ),
        (
            SeriesLabelPosition::UpperLeft,
            (0.0, wide),
            (1.0 - tall, 1.0),
        ),
        (
            SeriesLabelPosition::LowerRight,
            (1.0 - wide, 1.0),
            (0.0, tall),
        ),
        (SeriesLabelPosition::LowerLeft, (0.0, wide), (0.0, tall)),
        (
            SeriesLabelPosition::MiddleRight,
            (1.0 - wide, 1.0),
            (0.5 - tall / 2.0, 0.5 + tall / 2.0),
        ),
    ];
    let frac = |v: f64, (lo, hi): (f64, f64)| (v - lo) / (hi - lo);
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, bx, by) in boxes {
        let covered = curves
            .clone()
            .flat_map(|c| c.iter())
            .filter(|&&(px, py)| {
                let (fx, fy) = (frac(px, x), frac(py, y));
                (bx.0..=bx.1).contains(&fx) && (by.0..=by.1).contains(&fy)
            })
            .count();
        if covered < best.0 {
            best = (covered, pos);
        }
    }
    best.1
}

/// A horizontal line across `[0, horizon]` at `level`, as points for [`legend_corner`].
fn level_points(level: f64, horizon: f64) -> Vec<(f64, f64)> {
    (0..=200)
        .map(|k| (horizon * k as f64 / 200.0, level))
        .collect()
}

/// Writes `trajectory.csv`, `figure7.svg`, `figure8.svg` and `figure9.svg` into `dir` (created if
/// missing) and returns the paths written.
pub fn write_all(
    dir: &Path,
    ev: &Evaluator,
    runs: &[Trajectory],
) -> Result<Vec<PathBuf>, FigureError> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let mut out = vec![write_csv(dir, ev, runs)?];
    out.push(figure7(dir, ev)?);
    out.push(figure8(dir, ev, runs)?);
    out.push(figure9(dir, ev, runs)?);
    Ok(out)
}

/// The CSV header of `trajectory.csv`.
pub const CSV_HEADER: &str = "run,controller,t_s,x_m,v_m_s,e_m,w_m_s,u_cmd_m_s2,u_applied_m_s2,tension_cmd_n,tension_applied_n,g,d_m_s2";

fn write_csv(dir: &Path, ev: &Evaluator, runs: &[Trajectory]) -> Result<PathBuf, FigureError> {
    let path = dir.join("trajectory.csv");
    let m = ev.scenario().plant.mass_kg;
    let xd = ev.scenario().initial.setpoint_m;
    let (g, d) = (ev.plant().coupling(), ev.plant().disturbance());
    let mut s = String::with_capacity(runs.iter().map(|r| r.points.len()).sum::<usize>() * 160);
    s.push_str(CSV_HEADER);
    s.push('\n');
    for (i, r) in runs.iter().enumerate() {
        let name = r.spec.kind().name();
        for p in &r.points {
            let _ = writeln!(
                s,
                "{},{name},{},{},{},{},{},{},{},{},{},{},{}",
                i + 1,
                p.t_s,
                p.x_m,
                p.v_m_s,
                xd - p.x_m,
                p.w_m_s,
                p.u_cmd_m_s2,
                p.u_applied_m_s2,
                -m * p.u_cmd_m_s2,
                -m * p.u_applied_m_s2,
                g.value(p.t_s),
                d.value(p.t_s),
            );
        }
    }
    std::fs::write(&path, s).map_err(io_err(&path))?;
    Ok(path.clone())
}

fn figure7(dir: &Path, ev: &Evaluator) -> Result<PathBuf, FigureError> {
    let path = dir.join("figure7.svg");
    let sc = ev.scenario();
    let h = sc.time.step_s;
    let n = sc.n_steps();
    let stride = n.div_ceil(MAX_POINTS).max(1);
    let ts: Vec<f64> = (0..=n).step_by(stride).map(|i| i as f64 * h).collect();
    let total = sc.disturbance_signal();
    let mut signals: Vec<(String, Vec<(f64, f64)>)> = vec![(
        "d = total".to_owned(),
        ts.iter().map(|&t| (t, total.value(t))).collect(),
    )];
    for c in &sc.disturbance.components {
        let sig = c.signal();
        signals.push((
            c.name.clone(),
            ts.iter().map(|&t| (t, sig.value(t))).collect(),
        ));
    }
    let (ylo, yhi) = padded_range(signals.iter().flat_map(|c| c.1.iter().map(|p| p.1)), 1.0);
    let e = plot_err(&path);
    let mut svg = String::new();
    let mut curves = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Fig. 7: composite disturbance d(t), scenario {}", sc.name),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..sc.time.horizon_s, ylo..yhi)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("d (m/s²)")
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .draw()
            .map_err(&e)?;
        for (i, (name, pts)) in signals.iter().enumerate() {
            let style = CurveStyle::solid(&Palette99::pick(i).to_rgba(), 2.0);
            curves
                .draw(&mut chart, pts.iter().copied(), &style)
                .map_err(&e)?
                .label(name.as_str())
                .legend(style.legend());
        }
        let corner = legend_corner(
            signals.iter().map(|c| c.1.as_slice()),
            (0.0, sc.time.horizon_s),
            (ylo, yhi),
            signals.len(),
        );
        chart
            .configure_series_labels()
            .position(corner)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;
        root.present().map_err(&e)?;
    }
    curves.write(&path, &svg)?;
    Ok(path.clone())
}

fn figure8(dir: &Path, ev: &Evaluator, runs: &[Trajectory]) -> Result<PathBuf, FigureError> {
    let path = dir.join("figure8.svg");
    let sc = ev.scenario();
    let xd = sc.initial.setpoint_m;
    let (ylo, yhi) = padded_range(
        runs.iter()
            .flat_map(|r| r.points.iter().map(move |p| xd - p.x_m)),
        0.2,
    );
    let e = plot_err(&path);
    let mut svg = String::new();
    let mut curves = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Fig. 8: position error e = x_d - x, scenario {}", sc.name),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..sc.time.horizon_s, ylo..yhi)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("e (m)")
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .draw()
            .map_err(&e)?;
        let horizon = sc.time.horizon_s;
        let mut drawn: Vec<Vec<(f64, f64)>> = Vec::new();
        // The paper: "the system converges within 2 s to within 0.1 m, [...] the oscillation
        // amplitude after stabilization is less than 0.01 m" (RTDC, Section 4).
        for (band, what, style) in [
            (
                0.1,
                "the paper's RTDC is inside it by 2 s",
                CurveStyle::solid(&BLACK.mix(0.55), 1.0).dashed(8.0, 4.0),
            ),
            (
                0.01,
                "the paper's RTDC oscillation after settling",
                CurveStyle::solid(&BLUE.mix(0.6), 1.0).dashed(2.0, 2.0),
            ),
        ] {
            curves
                .draw(&mut chart, [(0.0, band), (horizon, band)], &style)
                .map_err(&e)?
                .label(format!("|e| = {band} m: {what}"))
                .legend(style.legend());
            curves
                .draw(&mut chart, [(0.0, -band), (horizon, -band)], &style)
                .map_err(&e)?;
            drawn.extend([band, -band].map(|b| level_points(b, horizon)));
        }
        let mark_s = 2.0;
        if mark_s < horizon {
            let style = CurveStyle::solid(&RGBColor(150, 90, 0), 1.0).dashed(4.0, 3.0);
            curves
                .draw(&mut chart, [(mark_s, ylo), (mark_s, yhi)], &style)
                .map_err(&e)?
                .label(format!("t = {mark_s} s"))
                .legend(style.legend());
            drawn.push(
                (0..=200)
                    .map(|k| (mark_s, ylo + (yhi - ylo) * f64::from(k) / 200.0))
                    .collect(),
            );
        }
        for (i, r) in runs.iter().enumerate() {
            let style = CurveStyle::solid(&Palette99::pick(i).to_rgba(), 2.0);
            let pts: Vec<(f64, f64)> = thin(&r.points).map(|p| (p.t_s, xd - p.x_m)).collect();
            curves
                .draw(&mut chart, pts.iter().copied(), &style)
                .map_err(&e)?
                .label(format!(
                    "{} (fitness {})",
                    r.spec.short_label(),
                    tautline_model::format::significant(r.metrics.fitness, 4)
                ))
                .legend(style.legend());
            drawn.push(pts);
        }
        let corner = legend_corner(
            drawn.iter().map(Vec::as_slice),
            (0.0, sc.time.horizon_s),
            (ylo, yhi),
            runs.len() + 3,
        );
        chart
            .configure_series_labels()
            .position(corner)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;
        root.present().map_err(&e)?;
    }
    curves.write(&path, &svg)?;
    Ok(path.clone())
}

fn figure9(dir: &Path, ev: &Evaluator, runs: &[Trajectory]) -> Result<PathBuf, FigureError> {
    let path = dir.join("figure9.svg");
    let sc = ev.scenario();
    let m = sc.plant.mass_kg;
    let (tmin, tmax) = (sc.cable.tension_min_n, sc.cable.tension_max_n);
    let (ylo, yhi) = padded_range(
        runs.iter()
            .flat_map(|r| r.points.iter().map(move |p| -m * p.u_cmd_m_s2))
            .chain([tmin, tmax]),
        10.0,
    );
    let e = plot_err(&path);
    let mut svg = String::new();
    let mut curves = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Fig. 9: cable tension T = -m u, scenario {}", sc.name),
                ("sans-serif", 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..sc.time.horizon_s, ylo..yhi)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("T (N)")
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .draw()
            .map_err(&e)?;
        let mut drawn = vec![
            level_points(tmin, sc.time.horizon_s),
            level_points(tmax, sc.time.horizon_s),
        ];
        for (lvl, name, style) in [
            (
                tmin,
                "minimum (slack)",
                CurveStyle::solid(&BLACK.mix(0.8), 1.5).dashed(3.0, 3.0),
            ),
            (
                tmax,
                "working maximum",
                CurveStyle::solid(&RGBColor(110, 0, 170), 1.5).dashed(10.0, 5.0),
            ),
        ] {
            curves
                .draw(&mut chart, [(0.0, lvl), (sc.time.horizon_s, lvl)], &style)
                .map_err(&e)?
                .label(format!("{name} {lvl} N"))
                .legend(style.legend());
        }
        for (i, r) in runs.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let cmd: Vec<(f64, f64)> = thin(&r.points)
                .map(|p| (p.t_s, -m * p.u_cmd_m_s2))
                .collect();
            let app: Vec<(f64, f64)> = thin(&r.points)
                .map(|p| (p.t_s, -m * p.u_applied_m_s2))
                .collect();
            let style = CurveStyle::solid(&color, 2.0);
            curves
                .draw(&mut chart, cmd.iter().copied(), &style)
                .map_err(&e)?
                .label(format!("{}: commanded T(t)", r.spec.short_label()))
                .legend(style.legend());
            let faint = CurveStyle::solid(&color.mix(0.45), 1.0);
            curves
                .draw(&mut chart, app.iter().copied(), &faint)
                .map_err(&e)?
                .label(format!("{}: applied T(t - tau)", r.spec.kind().name()))
                .legend(faint.legend());
            drawn.push(cmd);
            drawn.push(app);
        }
        let corner = legend_corner(
            drawn.iter().map(Vec::as_slice),
            (0.0, sc.time.horizon_s),
            (ylo, yhi),
            2 + 2 * runs.len(),
        );
        chart
            .configure_series_labels()
            .position(corner)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;
        root.present().map_err(&e)?;
    }
    curves.write(&path, &svg)?;
    Ok(path.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_legend_goes_where_no_curve_is() {
        let x = (0.0, 10.0);
        let y = (-1.0, 1.0);
        // A curve along the top edge: the upper corners are covered, the lower right is free.
        let top: Vec<(f64, f64)> = (0..=100).map(|k| (0.1 * k as f64, 0.95)).collect();
        let corner = legend_corner([top.as_slice()].into_iter(), x, y, 2);
        assert!(
            matches!(corner, SeriesLabelPosition::LowerRight),
            "{corner:?}"
        );
        // Curves along the top and the bottom: the middle right is the free one.
        let bottom: Vec<(f64, f64)> = (0..=100).map(|k| (0.1 * k as f64, -0.95)).collect();
        let corner = legend_corner([top.as_slice(), bottom.as_slice()].into_iter(), x, y, 2);
        assert!(
            matches!(corner, SeriesLabelPosition::MiddleRight),
            "{corner:?}"
        );
        // Nothing drawn: the default corner.
        let corner = legend_corner(core::iter::empty::<&[(f64, f64)]>(), x, y, 2);
        assert!(
            matches!(corner, SeriesLabelPosition::UpperRight),
            "{corner:?}"
        );
        // A curve only in the upper right corner: the upper left is next in line.
        let corner_only: Vec<(f64, f64)> = (0..=10).map(|k| (9.0 + 0.1 * k as f64, 0.9)).collect();
        let corner = legend_corner([corner_only.as_slice()].into_iter(), x, y, 2);
        assert!(
            matches!(corner, SeriesLabelPosition::UpperLeft),
            "{corner:?}"
        );
    }
}
