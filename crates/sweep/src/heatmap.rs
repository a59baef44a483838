//! SVG heatmaps of one result over two axes (plotters): one figure per combination of the
//! other axes' values, each cell a rectangle coloured on a viridis-like scale from the
//! smallest (dark) to the largest (yellow) value of that figure; grey where the value is null.

use std::path::{Path, PathBuf};

use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;

use crate::error::SweepError;
use crate::spec::{HeatmapSpec, Sweep};
use crate::table::Table;

const SIZE: (u32, u32) = (760, 560);

/// Viridis at five stops, interpolated linearly (`t` in `[0, 1]`).
fn colour(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn file_part(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-=.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Draws the heatmaps of `h` into `dir` and returns the files written
/// (`heatmap-VALUE-X-Y[-AXIS=VALUE...].svg`).
///
/// # Errors
/// [`SweepError::Spec`] when the value is not a column; [`SweepError::Output`] when drawing or
/// writing fails.
pub fn heatmaps(
    dir: &Path,
    sweep: &Sweep,
    table: &Table,
    h: &HeatmapSpec,
) -> Result<Vec<PathBuf>, SweepError> {
    let col = table.column(&h.value).ok_or_else(|| {
        SweepError::spec(
            format!("heatmap of {:?}", h.value),
            format!("no such column (the columns: {})", table.columns.join(", ")),
        )
    })?;
    let ax = sweep.axes.iter().position(|a| a.path == h.x).unwrap_or(0);
    let ay = sweep.axes.iter().position(|a| a.path == h.y).unwrap_or(0);
    let (nx, ny) = (sweep.axes[ax].values.len(), sweep.axes[ay].values.len());
    // Group the cells by the other axes' choices, in cell order.
    let mut groups: Vec<(Vec<usize>, Vec<Option<f64>>)> = Vec::new();
    for (k, row) in table.rows.iter().enumerate() {
        let choice = sweep.choice(k as u64);
        let key: Vec<usize> = choice
            .iter()
            .enumerate()
            .filter(|&(i, _)| i != ax && i != ay)
            .map(|(_, &c)| c)
            .collect();
        let g = match groups.iter().position(|(gk, _)| *gk == key) {
            Some(g) => g,
            None => {
                groups.push((key, vec![None; nx * ny]));
                groups.len() - 1
            }
        };
        groups[g].1[choice[ay] * nx + choice[ax]] = row[col].as_f64().filter(|v| v.is_finite());
    }
    let others: Vec<usize> = (0..sweep.axes.len())
        .filter(|&i| i != ax && i != ay)
        .collect();
    let mut written = Vec::new();
    for (key, grid) in &groups {
        let fixed: Vec<String> = others
            .iter()
            .zip(key)
            .map(|(&i, &c)| format!("{}={}", sweep.axes[i].path, sweep.axes[i].values[c].text()))
            .collect();
        let mut name = format!(
            "heatmap-{}-{}-{}",
            file_part(&h.value),
            file_part(&h.x),
            file_part(&h.y)
        );
        for f in &fixed {
            name.push('-');
            name.push_str(&file_part(f));
        }
        let path = dir.join(format!("{name}.svg"));
        let (lo, hi) = grid
            .iter()
            .flatten()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let title = format!(
            "{}{}{} (dark {} .. yellow {})",
            h.value,
            if fixed.is_empty() { "" } else { ", " },
            fixed.join(", "),
            if lo.is_finite() {
                format!("{lo:.4}")
            } else {
                "-".into()
            },
            if hi.is_finite() {
                format!("{hi:.4}")
            } else {
                "-".into()
            },
        );
        let mut svg = String::new();
        let out = |e: String| SweepError::Output {
            path: path.clone(),
            message: e,
        };
        {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(|e| out(e.to_string()))?;
            let xl = sweep.axes[ax].values.clone();
            let yl = sweep.axes[ay].values.clone();
            let mut chart = ChartBuilder::on(&root)
                .caption(&title, ("sans-serif", 16))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(
                    // A segmented range `0..n` holds n + 1 segments (the end's own): `0..n - 1`.
                    (0..nx.saturating_sub(1)).into_segmented(),
                    (0..ny.saturating_sub(1)).into_segmented(),
                )
                .map_err(|e| out(e.to_string()))?;
            let label = |labels: &[crate::record::RecordValue], v: &SegmentValue<usize>| match v {
                SegmentValue::CenterOf(i) => labels.get(*i).map_or(String::new(), |s| s.text()),
                _ => String::new(),
            };
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(h.x.as_str())
                .y_desc(h.y.as_str())
                .x_labels(nx)
                .y_labels(ny)
                .x_label_formatter(&|v| label(&xl, v))
                .y_label_formatter(&|v| label(&yl, v))
                .draw()
                .map_err(|e| out(e.to_string()))?;
            let span = if hi > lo { hi - lo } else { 1.0 };
            chart
                .draw_series(
                    (0..ny)
                        .flat_map(|j| (0..nx).map(move |i| (i, j)))
                        .map(|(i, j)| {
                            let fill = match grid[j * nx + i] {
                                Some(v) => colour((v - lo) / span),
                                None => RGBColor(200, 200, 200),
                            };
                            Rectangle::new(
                                [
                                    (SegmentValue::Exact(i), SegmentValue::Exact(j)),
                                    (SegmentValue::Exact(i + 1), SegmentValue::Exact(j + 1)),
                                ],
                                fill.filled(),
                            )
                        }),
                )
                .map_err(|e| out(e.to_string()))?;
            root.present().map_err(|e| out(e.to_string()))?;
        }
        crate::run::write_atomic(&path, svg.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}
