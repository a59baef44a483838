//! The planar runs' files: `trajectory.csv` (the UAV's `(x, y)`, the commanded, winch-end and
//! UAV-end tensions, the lift and the emerging `g` at every node), `cable.csv` with `cable.svg`
//! (the cable's shape at [`crate::run::SHAPE_TIMES_S`]) and `tension.svg` (winch vs UAV-end
//! tension). Curves go through `model::figures::SubPixelCurves` like every figure of the
//! workspace.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
pub use tautline_model::figures::FigureError;
use tautline_model::figures::{
    CurveStyle, SubPixelCurves, io_err, padded_range, plot_err, tick_label, write_text,
};

use crate::run::{Model, PlanarRun};

const SIZE: (u32, u32) = (900, 560);
const MAX_POINTS: usize = 4000;

/// One curve to draw: label, colour, width, points.
struct Curve {
    label: String,
    color: RGBAColor,
    width: f64,
    points: Vec<(f64, f64)>,
}

fn line_chart(
    path: &Path,
    title: &str,
    (xd, yd): (&str, &str),
    curves_in: &[Curve],
    equal_aspect: bool,
    legend: SeriesLabelPosition,
) -> Result<(), FigureError> {
    let (mut xlo, mut xhi) = padded_range(
        curves_in.iter().flat_map(|c| c.points.iter().map(|p| p.0)),
        1e-3,
    );
    let (mut ylo, mut yhi) = padded_range(
        curves_in.iter().flat_map(|c| c.points.iter().map(|p| p.1)),
        1.0,
    );
    if equal_aspect {
        // The plot area is about 800 x 470 px: widen the shorter span.
        let (w, h) = (xhi - xlo, yhi - ylo);
        let ratio = 800.0 / 470.0;
        if w / h < ratio {
            let extra = 0.5 * (h * ratio - w);
            xlo -= extra;
            xhi += extra;
        } else {
            let extra = 0.5 * (w / ratio - h);
            ylo -= extra;
            yhi += extra;
        }
    }
    let e = plot_err(path);
    let mut svg = String::new();
    let mut curves = SubPixelCurves::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(&e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(xlo..xhi, ylo..yhi)
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc(xd)
            .y_desc(yd)
            .x_label_formatter(&tick_label)
            .y_label_formatter(&tick_label)
            .draw()
            .map_err(&e)?;
        for c in curves_in {
            let style = CurveStyle::solid(&c.color, c.width);
            let stride = c.points.len().div_ceil(MAX_POINTS).max(1);
            let pts = c
                .points
                .iter()
                .step_by(stride)
                .copied()
                .chain(c.points.last().copied());
            curves
                .draw(&mut chart, pts, &style)
                .map_err(&e)?
                .label(c.label.clone())
                .legend(style.legend());
        }
        chart
            .configure_series_labels()
            .position(legend)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(&e)?;
        root.present().map_err(&e)?;
    }
    curves.write(path, &svg)
}

/// Writes the files of `runs` (one model, one scenario) into `dir` and returns their paths.
pub fn write_all(
    dir: &Path,
    scenario: &str,
    model: Model,
    runs: &[PlanarRun],
) -> Result<Vec<PathBuf>, FigureError> {
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let mut out = Vec::new();

    let path = dir.join("trajectory.csv");
    let mut csv = String::from(
        "run,controller,model,t_s,x_m,y_m,e_m,v_m_s,tension_cmd_n,tension_winch_n,tension_uav_n,lift_n,g\n",
    );
    for (i, r) in runs.iter().enumerate() {
        let c = r.spec.kind().name();
        for p in &r.trace {
            let _ = writeln!(
                csv,
                "{i},{c},{},{},{},{},{},{},{},{},{},{},{}",
                model.name(),
                p.t_s,
                p.x_m,
                p.y_m,
                p.e_m,
                p.v_m_s,
                p.tension_cmd_n,
                p.tension_winch_n,
                p.tension_uav_n,
                p.lift_n,
                p.g
            );
        }
    }
    write_text(&path, &csv)?;
    out.push(path);

    let path = dir.join("cable.csv");
    let mut csv = String::from("run,controller,t_s,node,x_m,y_m\n");
    for (i, r) in runs.iter().enumerate() {
        for s in &r.shapes {
            for (j, p) in s.nodes.iter().enumerate() {
                let _ = writeln!(
                    csv,
                    "{i},{},{},{j},{},{}",
                    r.spec.kind().name(),
                    s.t_s,
                    p[0],
                    p[1]
                );
            }
        }
    }
    write_text(&path, &csv)?;
    out.push(path);

    if let Some(r) = runs.first() {
        let path = dir.join("cable.svg");
        let curves: Vec<Curve> = r
            .shapes
            .iter()
            .enumerate()
            .map(|(k, s)| Curve {
                label: format!("t = {} s", s.t_s),
                color: Palette99::pick(k).to_rgba(),
                width: 2.0,
                points: s.nodes.iter().map(|p| (p[0], p[1])).collect(),
            })
            .collect();
        line_chart(
            &path,
            &format!(
                "cable shape, {} on {scenario} ({}, run 0)",
                r.spec.kind().name(),
                model.name()
            ),
            ("x (m)", "y (m)"),
            &curves,
            true,
            // The cable rises from the lower left to the UAV at the upper right.
            SeriesLabelPosition::UpperLeft,
        )?;
        out.push(path);
    }

    let path = dir.join("tension.svg");
    let mut curves = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        curves.push(Curve {
            label: format!("run {i} {}: at the winch", r.spec.kind().name()),
            color,
            width: 2.0,
            points: r.trace.iter().map(|p| (p.t_s, p.tension_winch_n)).collect(),
        });
        curves.push(Curve {
            label: format!("run {i} {}: at the UAV", r.spec.kind().name()),
            color: color.mix(0.45),
            width: 1.2,
            points: r.trace.iter().map(|p| (p.t_s, p.tension_uav_n)).collect(),
        });
    }
    line_chart(
        &path,
        &format!(
            "cable tension, winch vs UAV end, {scenario} ({})",
            model.name()
        ),
        ("t (s)", "T (N)"),
        &curves,
        false,
        SeriesLabelPosition::LowerRight,
    )?;
    out.push(path);
    Ok(out)
}
