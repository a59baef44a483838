//! Data curves at sub-pixel precision on plotters charts, and tick labels without `-0`.
//!
//! plotters' backends take whole-pixel coordinates (`i32`), so a curve drawn as a `LineSeries`
//! is stair-stepped in the SVG. [`SubPixelCurves::draw`] instead draws a unique placeholder text
//! element where the series would have been drawn (so the curve keeps its place among the other
//! elements, the legend box above it, and gets its legend entry as any series does) and records
//! the curve as an SVG `<path>` whose pixel coordinates are computed, as floats, through the
//! chart's own axis mapping ([`SubPixelCurves::pixel`]); once the SVG is complete,
//! [`SubPixelCurves::splice`] replaces each placeholder by its path.
//!
//! Use it with `SVGBackend::with_string`, then [`SubPixelCurves::write`] the spliced text.

use std::fmt::Write as _;
use std::path::Path;

use plotters::chart::SeriesAnno;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::element::ComposedElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{FigureError, io_err};

/// The pixel span over which the chart's axis mapping is evaluated to get a point's fraction of
/// the axis: `2^24` steps, so a fraction is exact to `6e-8` (`6e-5` px on a 1000 px axis), and
/// points up to 127 axis lengths outside the axis range are still mapped (beyond, plotters' `i32`
/// arithmetic saturates and they are clamped there).
const SPAN: i32 = 1 << 24;

/// Text of every placeholder, followed by the curve's number and this marker again.
const MARK: &str = "@@tautline-curve-";

/// A legend mark of [`CurveStyle::legend`]: three segments of a 20 px line.
pub type LegendMark<DB> = ComposedElement<
    (i32, i32),
    DB,
    PathElement<(i32, i32)>,
    ComposedElement<(i32, i32), DB, PathElement<(i32, i32)>, PathElement<(i32, i32)>>,
>;

/// How a curve is stroked: colour with its opacity, width and an optional dash pattern (px).
#[derive(Clone, Copy, Debug)]
pub struct CurveStyle {
    color: RGBAColor,
    width_px: f64,
    dash_px: Option<(f64, f64)>,
}

impl CurveStyle {
    /// A solid line of `color` (its alpha is the line's opacity), `width_px` wide.
    pub fn solid<C: Color>(color: &C, width_px: f64) -> Self {
        Self {
            color: color.to_rgba(),
            width_px,
            dash_px: None,
        }
    }

    /// The same line dashed: `on_px` drawn, `off_px` gap.
    pub fn dashed(self, on_px: f64, off_px: f64) -> Self {
        Self {
            dash_px: Some((on_px, off_px)),
            ..self
        }
    }

    /// The legend mark of this style (a 20 px line, dashed if the curve is: 5 px dashes, 3 px
    /// gaps, which read as dashed at legend size whatever the curve's pattern), for
    /// `SeriesAnno::legend`.
    pub fn legend<DB: DrawingBackend>(&self) -> impl Fn((i32, i32)) -> LegendMark<DB> + 'static {
        let shape = ShapeStyle {
            color: self.color,
            filled: false,
            stroke_width: self.width_px.round().max(1.0) as u32,
        };
        let [a, b, c] = match self.dash_px {
            None => [(0, 7), (7, 14), (14, 20)],
            Some(_) => [(0, 5), (8, 13), (16, 20)],
        };
        move |at| {
            let seg = |(u, v): (i32, i32)| PathElement::new(vec![(u, 0), (v, 0)], shape);
            EmptyElement::at(at) + seg(a) + seg(b) + seg(c)
        }
    }

    fn svg_attributes(&self) -> String {
        let (r, g, b) = self.color.rgb();
        let mut s = format!(
            "fill=\"none\" opacity=\"{}\" stroke=\"#{r:02X}{g:02X}{b:02X}\" stroke-width=\"{}\" \
             stroke-linejoin=\"round\"",
            self.color.alpha(),
            self.width_px
        );
        if let Some((on, off)) = self.dash_px {
            let _ = write!(s, " stroke-dasharray=\"{on} {off}\"");
        }
        s
    }
}

/// The curves of one figure waiting to be spliced into its SVG (see the module docs).
#[derive(Debug, Default)]
pub struct SubPixelCurves {
    /// (placeholder, SVG element) per curve drawn.
    pending: Vec<(String, String)>,
}

impl SubPixelCurves {
    /// No curves yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The float pixel position of the data point `(x, y)` on `chart`: the chart's own axis
    /// mapping (linear, log, with key points: whatever the axes are), evaluated without rounding.
    /// At either end of an axis range it is the axis pixel itself; elsewhere it is within one
    /// pixel of where plotters would draw the point (plotters truncates).
    pub fn pixel<DB, X, Y>(
        chart: &ChartContext<'_, DB, Cartesian2d<X, Y>>,
        p: (f64, f64),
    ) -> (f64, f64)
    where
        DB: DrawingBackend,
        X: Ranged<ValueType = f64>,
        Y: Ranged<ValueType = f64>,
    {
        let (xr, yr) = (chart.x_range(), chart.y_range());
        let (x0, y0) = chart.backend_coord(&(xr.start, yr.start));
        let (x1, y1) = chart.backend_coord(&(xr.end, yr.end));
        let spec = chart.as_coord_spec();
        let fx = f64::from(spec.x_spec().map(&p.0, (0, SPAN))) / f64::from(SPAN);
        let fy = f64::from(spec.y_spec().map(&p.1, (0, SPAN))) / f64::from(SPAN);
        (
            f64::from(x0) + f64::from(x1 - x0) * fx,
            f64::from(y0) + f64::from(y1 - y0) * fy,
        )
    }

    /// Draws the curve through `points` (data coordinates; a non-finite coordinate, or one the
    /// axis cannot map such as `<= 0` on a log axis, breaks the curve there) in `style` on
    /// `chart`, at sub-pixel precision once spliced. Returns the series annotation, for its
    /// label and legend as with `draw_series`.
    ///
    /// # Errors
    /// plotters' error if the placeholder cannot be drawn.
    pub fn draw<'c, 'a, DB, X, Y>(
        &mut self,
        chart: &'c mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
        points: impl IntoIterator<Item = (f64, f64)>,
        style: &CurveStyle,
    ) -> Result<&'c mut SeriesAnno<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>>
    where
        DB: DrawingBackend + 'a,
        X: Ranged<ValueType = f64>,
        Y: Ranged<ValueType = f64>,
    {
        let log_x = is_log(chart.as_coord_spec().x_spec());
        let log_y = is_log(chart.as_coord_spec().y_spec());
        let mut d = String::new();
        let mut pen_down = false;
        for (x, y) in points {
            let mappable = |v: f64, log: bool| v.is_finite() && (!log || v > 0.0);
            if !(mappable(x, log_x) && mappable(y, log_y)) {
                pen_down = false;
                continue;
            }
            let (px, py) = Self::pixel(chart, (x, y));
            let _ = write!(d, "{}{px:.2} {py:.2} ", if pen_down { 'L' } else { 'M' });
            pen_down = true;
        }
        let token = format!("{MARK}{}@@", self.pending.len());
        let element = if d.is_empty() {
            String::new()
        } else {
            format!(
                "<path {} d=\"{}\"/>\n",
                style.svg_attributes(),
                d.trim_end()
            )
        };
        self.pending.push((token.clone(), element));
        let (xr, yr) = (chart.x_range(), chart.y_range());
        let font = ("sans-serif", 1)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Top));
        chart.draw_series(std::iter::once(Text::new(
            token,
            (xr.start, yr.start),
            font,
        )))
    }

    /// `svg` with every placeholder text element replaced by its curve.
    ///
    /// # Errors
    /// A message if a placeholder is missing, found twice, or not inside a `<text>` element.
    pub fn splice(&self, svg: &str) -> Result<String, String> {
        let mut out = svg.to_owned();
        for (token, element) in &self.pending {
            let at = out
                .find(token.as_str())
                .ok_or_else(|| format!("curve placeholder {token} not found"))?;
            if out[at + token.len()..].contains(token.as_str()) {
                return Err(format!("curve placeholder {token} found twice"));
            }
            let start = out[..at]
                .rfind("<text")
                .ok_or_else(|| format!("curve placeholder {token} is not in a <text> element"))?;
            let end = out[at..]
                .find("</text>")
                .map(|k| at + k + "</text>".len())
                .ok_or_else(|| format!("curve placeholder {token} is not in a <text> element"))?;
            let end = if out[end..].starts_with('\n') {
                end + 1
            } else {
                end
            };
            out.replace_range(start..end, element);
        }
        Ok(out)
    }

    /// Splices the curves into `svg` and writes the result to `path`.
    ///
    /// # Errors
    /// [`FigureError::Plot`] if the splice fails, [`FigureError::Io`] if the file cannot be
    /// written.
    pub fn write(&self, path: &Path, svg: &str) -> Result<(), FigureError> {
        let text = self.splice(svg).map_err(|message| FigureError::Plot {
            path: path.to_owned(),
            message,
        })?;
        std::fs::write(path, text).map_err(io_err(path))
    }
}

/// Whether `axis` is logarithmic: its mapping of the geometric mean of its range is the middle.
fn is_log<R: Ranged<ValueType = f64>>(axis: &R) -> bool {
    let r = axis.range();
    if !(r.start > 0.0 && r.end > 0.0 && r.start != r.end) {
        return false;
    }
    let geo = (r.start * r.end).sqrt();
    let arith = 0.5 * (r.start + r.end);
    let at = |v: f64| axis.map(&v, (0, SPAN));
    (at(geo) - SPAN / 2).abs() < (at(arith) - SPAN / 2).abs()
}

/// A tick label as plotters prints it by default for an `f64` axis, except that a value that
/// prints as a negative zero (`-0.0`, from a key point a rounding error below 0) prints without
/// its sign. For `configure_mesh().x_label_formatter(&tick_label)`.
pub fn tick_label(v: &f64) -> String {
    let s = RangedCoordf64::format(v);
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_owned(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Draws two curves on a 400 x 300 chart with the given axes and returns the spliced SVG,
    /// the chart's integer pixel of each point of `pts` and its float pixel.
    type Pixels = Vec<((i32, i32), (f64, f64))>;

    fn linear_chart(pts: &[(f64, f64)]) -> (String, String, Pixels) {
        let mut svg = String::new();
        let mut curves = SubPixelCurves::new();
        let mut pixels = Vec::new();
        {
            let root = SVGBackend::with_string(&mut svg, (400, 300)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            let mut chart = ChartBuilder::on(&root)
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(0.0..10.0, -1.0..1.0)
                .unwrap();
            chart.configure_mesh().draw().unwrap();
            for &p in pts {
                pixels.push((chart.backend_coord(&p), SubPixelCurves::pixel(&chart, p)));
            }
            let style = CurveStyle::solid(&BLUE, 2.0);
            curves
                .draw(&mut chart, pts.iter().copied(), &style)
                .unwrap()
                .label("first")
                .legend(style.legend());
            curves
                .draw(
                    &mut chart,
                    [(0.0, 0.0), (f64::NAN, 0.0), (10.0, 0.5)],
                    &style.dashed(6.0, 3.0),
                )
                .unwrap();
            chart
                .configure_series_labels()
                .background_style(WHITE)
                .draw()
                .unwrap();
            root.present().unwrap();
        }
        let spliced = curves.splice(&svg).unwrap();
        (svg, spliced, pixels)
    }

    #[test]
    fn axis_ends_land_on_the_axis_pixels_and_inner_points_between_pixels() {
        let pts: Vec<(f64, f64)> = (0..=100)
            .map(|k| (0.1 * k as f64, (0.1 * k as f64).sin()))
            .chain([(0.0, -1.0), (10.0, 1.0)])
            .collect();
        let (_, _, pixels) = linear_chart(&pts);
        for &((ix, iy), (fx, fy)) in &pixels {
            // plotters truncates towards the axis start: floor in x (left to right), ceil in
            // y (bottom to top); the float pixel lies within one pixel of it.
            let (dx, dy) = (fx - f64::from(ix), fy - f64::from(iy));
            assert!((-1e-3..1.0).contains(&dx), "x {fx} vs {ix}");
            assert!((-1.0..1e-3).contains(&dy), "y {fy} vs {iy}");
        }
        // The corners of the ranges are the axis pixels exactly.
        let (lo, hi) = (pixels[101], pixels[102]);
        assert_eq!((f64::from(lo.0.0), f64::from(lo.0.1)), lo.1);
        assert_eq!((f64::from(hi.0.0), f64::from(hi.0.1)), hi.1);
        // Sub-pixel: many points are not on whole pixels.
        let fractional = pixels[..101]
            .iter()
            .filter(|(_, (fx, fy))| fx.fract().abs() > 0.01 || fy.fract().abs() > 0.01)
            .count();
        assert!(fractional > 50, "{fractional} of 101");
    }

    #[test]
    fn the_splice_puts_each_curve_where_its_placeholder_was() {
        let pts: Vec<(f64, f64)> = (0..=50)
            .map(|k| (0.2 * k as f64, 0.9 * (0.37 * k as f64).cos()))
            .collect();
        let (raw, spliced, pixels) = linear_chart(&pts);
        assert!(raw.contains("@@tautline-curve-0@@") && raw.contains("@@tautline-curve-1@@"));
        assert!(!spliced.contains(MARK), "a placeholder left");
        assert_eq!(spliced.matches("<path ").count(), 2);
        // The first path goes through the float pixels, with decimals.
        let d = spliced
            .split("d=\"")
            .nth(1)
            .and_then(|s| s.split('"').next())
            .unwrap();
        let (x0, y0) = pixels[0].1;
        assert!(d.starts_with(&format!("M{x0:.2} {y0:.2} L")), "{d}");
        let coords: Vec<f64> = d
            .split([' ', 'M', 'L'])
            .filter(|s| !s.is_empty())
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(coords.len(), 2 * pts.len());
        assert!(coords.iter().any(|c| c.fract() != 0.0), "{d}");
        // The NaN point breaks the second curve into two moves; it is dashed.
        let second = spliced.split("<path ").nth(2).unwrap();
        assert_eq!(second.matches('M').count(), 2, "{second}");
        assert!(second.contains("stroke-dasharray=\"6 3\""));
        // Layering is kept: the curves come after the mesh and before the legend's box and its
        // label; nothing else changed.
        let first_path = spliced.find("<path ").unwrap();
        let legend_label = spliced.find(">\nfirst\n</text>").unwrap();
        assert!(first_path < legend_label);
        assert_eq!(
            raw.matches("<polyline").count(),
            spliced.matches("<polyline").count()
        );
        assert_eq!(
            raw.matches("<text").count(),
            spliced.matches("<text").count() + 2
        );
    }

    #[test]
    fn a_missing_or_repeated_placeholder_is_an_error() {
        let mut curves = SubPixelCurves::new();
        curves
            .pending
            .push(("@@tautline-curve-0@@".into(), "<path/>".into()));
        assert!(
            curves
                .splice("<svg></svg>")
                .unwrap_err()
                .contains("not found")
        );
        let twice =
            "<text>\n@@tautline-curve-0@@\n</text>\n<text>\n@@tautline-curve-0@@\n</text>\n";
        assert!(curves.splice(twice).unwrap_err().contains("twice"));
        let once = "<g><text x=\"1\">\n@@tautline-curve-0@@\n</text>\n</g>";
        assert_eq!(curves.splice(once).unwrap(), "<g><path/></g>");
    }

    #[test]
    fn log_axes_map_on_their_decades() {
        let mut svg = String::new();
        let mut curves = SubPixelCurves::new();
        {
            let root = SVGBackend::with_string(&mut svg, (400, 300)).into_drawing_area();
            let mut chart = ChartBuilder::on(&root)
                .build_cartesian_2d(0.0..1.0, (1e-3..1e1).log_scale())
                .unwrap();
            let (_, y_lo) = SubPixelCurves::pixel(&chart, (0.0, 1e-3));
            let (_, y_hi) = SubPixelCurves::pixel(&chart, (0.0, 1e1));
            let (_, y_mid) = SubPixelCurves::pixel(&chart, (0.0, 1e-1));
            assert_eq!(y_lo, f64::from(chart.backend_coord(&(0.0, 1e-3)).1));
            assert_eq!(y_hi, f64::from(chart.backend_coord(&(0.0, 1e1)).1));
            // 0.1 is two of four decades up.
            assert!((y_mid - 0.5 * (y_lo + y_hi)).abs() < 1e-4, "{y_mid}");
            assert!(is_log(chart.as_coord_spec().y_spec()));
            assert!(!is_log(chart.as_coord_spec().x_spec()));
            // A point at 0 cannot be drawn on a log axis: it breaks the curve.
            curves
                .draw(
                    &mut chart,
                    [(0.0, 1.0), (0.5, 0.0), (0.7, 0.1), (1.0, 0.01)],
                    &CurveStyle::solid(&RED, 1.0),
                )
                .unwrap();
            root.present().unwrap();
        }
        let spliced = curves.splice(&svg).unwrap();
        let path = spliced.split("<path ").nth(1).unwrap();
        assert_eq!(path.matches('M').count(), 2, "{path}");
        assert_eq!(path.matches('L').count(), 1, "{path}");
    }

    #[test]
    fn negative_zero_ticks_print_as_zero() {
        // What plotters prints by default for a key point just below 0.
        assert_eq!(RangedCoordf64::format(&-1e-17), "-0.0");
        assert_eq!(tick_label(&-0.0), "0.0");
        assert_eq!(tick_label(&-1e-17), "0.0");
        assert_eq!(tick_label(&0.0), "0.0");
        assert_eq!(tick_label(&-0.5), "-0.5");
        assert_eq!(tick_label(&-2.0), "-2.0");
        assert_eq!(tick_label(&250.0), "250.0");
    }
}
