//! Figures: line/scatter charts and heatmaps rendered to SVG or PNG with plotters.
//!
//! The module owns the drawing only; callers hand it plain data. A [`Figure`] is a list of
//! [`Series`] (lines, points, points with error bars, shaded bands) on linear or logarithmic
//! axes; a [`Heatmap`] is a grid of values with overlaid curves and markers (the paper's
//! Fig. 2a, b). The output format follows the file extension (`.svg` or `.png`). Text in PNGs
//! uses the bundled DejaVu Sans (assets/), so no system font library is needed.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{path}: {message}")]
    Draw { path: String, message: String },
    #[error("{path}: unsupported figure format (expected .svg or .png)")]
    Format { path: String },
    #[error("{path}: nothing to plot ({what})")]
    Empty { path: String, what: String },
}

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Style {
    Line,
    Dashed,
    Points,
    /// Small dots, for dense sampled recordings.
    Dots,
    /// Points with symmetric vertical error bars (the `Vec` holds the half-widths).
    ErrorBars(Vec<f64>),
    /// A shaded band between `points` (lower) and the given upper values.
    Band(Vec<f64>),
}

/// One data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Index into the palette.
    pub color: usize,
}

impl Series {
    pub fn new(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        style: Style,
        color: usize,
    ) -> Self {
        Series {
            label: label.into(),
            points,
            style,
            color,
        }
    }
}

/// A chart of series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    pub title: String,
    /// Axis labels, with units.
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
    /// Where the legend goes (default upper right).
    pub legend: Legend,
}

/// Legend placement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Legend {
    #[default]
    UpperRight,
    UpperLeft,
    LowerRight,
}

/// A grid of values `z[i][j]` at (`x[j]`, `y[i]`) with overlaid curves and markers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Heatmap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<Vec<f64>>,
    /// Colour by log10(z) (for objectives spanning decades).
    pub log_z: bool,
    pub curves: Vec<Series>,
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(0, 0, 0),
];

/// A palette colour by index.
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        // The bundled font is known to parse; a failure leaves plotters' default in place.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

fn err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

const SIZE: (u32, u32) = (960, 640);

/// Draws on an SVG or PNG backend chosen by the extension.
fn with_backend(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
    draw_png: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
) -> Result<(), PlotError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    // Both backends measure text with the registered font.
    register_font();
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(|e| err(path, e))?;
            draw(&root).map_err(|e| err(path, e))?;
            root.present().map_err(|e| err(path, e))
        }
        Some("png") => {
            let root = BitMapBackend::new(path, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(|e| err(path, e))?;
            draw_png(&root).map_err(|e| err(path, e))?;
            root.present().map_err(|e| err(path, e))
        }
        _ => Err(PlotError::Format {
            path: path.display().to_string(),
        }),
    }
}

/// Data range of all finite coordinates, padded by 5% (log axes: only positive values).
fn range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    if log {
        let f = (hi / lo).max(1.01).powf(0.05);
        Some((lo / f, hi * f))
    } else {
        let pad = if hi > lo {
            0.05 * (hi - lo)
        } else {
            0.5 * lo.abs().max(1.0)
        };
        Some((lo - pad, hi + pad))
    }
}

impl Figure {
    /// Writes the figure to `path` (.svg or .png).
    pub fn save(&self, path: &Path) -> Result<(), PlotError> {
        let fig = self.to_linear();
        let xs = fig.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
        let ys = fig.series.iter().flat_map(|s| {
            let extra: Vec<f64> = match &s.style {
                Style::ErrorBars(e) => s
                    .points
                    .iter()
                    .zip(e)
                    .flat_map(|(p, e)| [p.1 - e, p.1 + e])
                    .collect(),
                Style::Band(up) => up.clone(),
                _ => vec![],
            };
            s.points.iter().map(|p| p.1).chain(extra)
        });
        let empty = || PlotError::Empty {
            path: path.display().to_string(),
            what: "no finite data".into(),
        };
        let xr = range(xs, false).ok_or_else(empty)?;
        let yr = range(ys, false).ok_or_else(empty)?;
        with_backend(path, |r| fig.draw(r, xr, yr), |r| fig.draw(r, xr, yr))
    }

    /// The figure with logarithmic axes mapped to log10 (drawn on linear axes whose tick
    /// labels read 10^v: plotters' own log axes label nothing on a range under a decade).
    /// Non-positive values on a log axis are dropped.
    fn to_linear(&self) -> Figure {
        let lx = |x: f64| if self.log_x { x.log10() } else { x };
        let ly = |y: f64| if self.log_y { y.log10() } else { y };
        let ok = |p: &(f64, f64)| (!self.log_x || p.0 > 0.0) && (!self.log_y || p.1 > 0.0);
        let series = self
            .series
            .iter()
            .map(|s| {
                let keep: Vec<usize> = (0..s.points.len()).filter(|&i| ok(&s.points[i])).collect();
                let points = keep
                    .iter()
                    .map(|&i| (lx(s.points[i].0), ly(s.points[i].1)))
                    .collect();
                let style = match &s.style {
                    Style::ErrorBars(e) if self.log_y => Style::ErrorBars(
                        keep.iter()
                            .map(|&i| e[i] / (s.points[i].1 * std::f64::consts::LN_10))
                            .collect(),
                    ),
                    Style::ErrorBars(e) => Style::ErrorBars(keep.iter().map(|&i| e[i]).collect()),
                    Style::Band(up) => Style::Band(
                        keep.iter()
                            .map(|&i| ly(up[i].max(f64::MIN_POSITIVE)))
                            .collect(),
                    ),
                    other => other.clone(),
                };
                Series {
                    points,
                    style,
                    ..s.clone()
                }
            })
            .collect();
        Figure {
            series,
            ..self.clone()
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, Shift>,
        xr: (f64, f64),
        yr: (f64, f64),
    ) -> Result<(), String> {
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&|v| tick(*v, self.log_x))
            .y_label_formatter(&|v| tick(*v, self.log_y))
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .draw()
            .map_err(|e| e.to_string())?;
        for s in &self.series {
            let c = color(s.color);
            let pts = s.points.clone();
            let anno = match &s.style {
                Style::Line => chart.draw_series(LineSeries::new(pts, c.stroke_width(2))),
                Style::Dashed => {
                    chart.draw_series(DashedLineSeries::new(pts, 8, 5, c.stroke_width(2)))
                }
                Style::Points => {
                    chart.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, c.filled())))
                }
                Style::Dots => chart.draw_series(
                    pts.into_iter()
                        .map(|p| Circle::new(p, 1, c.mix(0.6).filled())),
                ),
                Style::ErrorBars(e) => chart.draw_series(pts.iter().zip(e).map(|(&(x, y), &e)| {
                    ErrorBar::new_vertical(x, y - e, y, y + e, c.filled(), 8)
                })),
                Style::Band(up) => {
                    let mut poly: Vec<(f64, f64)> = pts.clone();
                    poly.extend(pts.iter().zip(up).rev().map(|(p, u)| (p.0, *u)));
                    chart.draw_series(std::iter::once(Polygon::new(poly, c.mix(0.25).filled())))
                }
            }
            .map_err(|e| e.to_string())?;
            if !s.label.is_empty() {
                let lc = c;
                anno.label(&s.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], lc.stroke_width(3))
                });
            }
        }
        if self.series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .label_font(("sans-serif", 16))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(match self.legend {
                    Legend::UpperRight => SeriesLabelPosition::UpperRight,
                    Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
                    Legend::LowerRight => SeriesLabelPosition::LowerRight,
                })
                .draw()
                .map_err(|e| e.to_string())?;
        }
        Ok(())
    }
}

/// A tick label: the value, or 10^v on a log axis, to 3 significant figures (at most 6
/// decimals, trailing zeros dropped, so that a tick at rounding-level 1e-9 reads 0).
fn tick(v: f64, log: bool) -> String {
    let x = if log { 10f64.powf(v) } else { v };
    if x == 0.0 || !x.is_finite() {
        return "0".into();
    }
    let digits = (2 - x.abs().log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{x:.digits$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

/// Viridis-like colour ramp for t in [0, 1].
fn ramp(t: f64) -> RGBColor {
    let stops = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (t.floor() as usize).min(stops.len() - 2);
    let f = t - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |u: f64, v: f64| (u + f * (v - u)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

impl Heatmap {
    /// Writes the heatmap to `path` (.svg or .png).
    pub fn save(&self, path: &Path) -> Result<(), PlotError> {
        let bad = |what: &str| PlotError::Empty {
            path: path.display().to_string(),
            what: what.into(),
        };
        if self.x.len() < 2 || self.y.len() < 2 {
            return Err(bad("a grid needs at least 2 × 2 points"));
        }
        if self.z.len() != self.y.len() || self.z.iter().any(|r| r.len() != self.x.len()) {
            return Err(bad("z does not match the grid"));
        }
        with_backend(path, |r| self.draw(r), |r| self.draw(r))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (main, bar) = root.split_horizontally(SIZE.0 - 110);
        let tf = |v: f64| if self.log_z { v.max(1e-300).log10() } else { v };
        let vals: Vec<f64> = self
            .z
            .iter()
            .flatten()
            .map(|&v| tf(v))
            .filter(|v| v.is_finite())
            .collect();
        let lo = vals.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let span = if hi > lo { hi - lo } else { 1.0 };
        let half = |v: &[f64], i: usize| -> (f64, f64) {
            let l = if i == 0 {
                v[0] - 0.5 * (v[1] - v[0])
            } else {
                0.5 * (v[i - 1] + v[i])
            };
            let n = v.len();
            let r = if i == n - 1 {
                v[n - 1] + 0.5 * (v[n - 1] - v[n - 2])
            } else {
                0.5 * (v[i] + v[i + 1])
            };
            (l, r)
        };
        let (x0, _) = half(&self.x, 0);
        let (_, x1) = half(&self.x, self.x.len() - 1);
        let (y0, _) = half(&self.y, 0);
        let (_, y1) = half(&self.y, self.y.len() - 1);
        let mut chart = ChartBuilder::on(&main)
            .caption(&self.title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x0.min(x1)..x0.max(x1), y0.min(y1)..y0.max(y1))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .draw()
            .map_err(|e| e.to_string())?;
        let mut cells = Vec::new();
        for (i, row) in self.z.iter().enumerate() {
            let (ya, yb) = half(&self.y, i);
            for (j, &v) in row.iter().enumerate() {
                let (xa, xb) = half(&self.x, j);
                let c = if tf(v).is_finite() {
                    ramp((tf(v) - lo) / span)
                } else {
                    RGBColor(200, 200, 200)
                };
                cells.push(Rectangle::new([(xa, ya), (xb, yb)], c.filled()));
            }
        }
        chart.draw_series(cells).map_err(|e| e.to_string())?;
        for s in &self.curves {
            let c = color(s.color);
            let pts = s.points.clone();
            let anno = match s.style {
                Style::Points => {
                    chart.draw_series(pts.into_iter().map(|p| Cross::new(p, 9, c.stroke_width(3))))
                }
                Style::Dashed => {
                    chart.draw_series(DashedLineSeries::new(pts, 8, 5, c.stroke_width(3)))
                }
                _ => chart.draw_series(LineSeries::new(pts, c.stroke_width(3))),
            }
            .map_err(|e| e.to_string())?;
            if !s.label.is_empty() {
                anno.label(&s.label).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(3))
                });
            }
        }
        if self.curves.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font(("sans-serif", 16))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
        }
        // Colour bar.
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(56)
            .margin_bottom(66)
            .margin_right(10)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..1.0, lo..lo + span)
            .map_err(|e| e.to_string())?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(if self.log_z { "log10 value" } else { "value" })
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let a = lo + span * k as f64 / steps as f64;
            let b = lo + span * (k + 1) as f64 / steps as f64;
            Rectangle::new([(0.0, a), (1.0, b)], ramp(k as f64 / steps as f64).filled())
        }))
        .map_err(|e| e.to_string())?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("granfit-plot-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }

    #[test]
    fn figure_writes_svg_and_png_with_text() {
        let fig = Figure {
            title: "F_m along the chain".into(),
            x_label: "bead n".into(),
            y_label: "F_m (N)".into(),
            series: vec![
                Series::new("fit", vec![(1.0, 50.0), (70.0, 20.0)], Style::Line, 0),
                Series::new(
                    "data",
                    vec![(9.0, 51.0), (63.0, 21.0)],
                    Style::ErrorBars(vec![0.5, 0.5]),
                    1,
                ),
            ],
            ..Default::default()
        };
        let svg = tmp("f.svg");
        fig.save(&svg).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("F_m (N)") && text.contains("bead n") && text.contains("fit"));
        let png = tmp("f.png");
        fig.save(&png).unwrap();
        assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
        assert!(matches!(
            fig.save(&tmp("f.jpg")),
            Err(PlotError::Format { .. })
        ));
    }

    #[test]
    fn heatmap_checks_shape() {
        let mut h = Heatmap {
            title: "D".into(),
            x_label: "α".into(),
            y_label: "γ".into(),
            x: vec![1.0, 2.0, 3.0],
            y: vec![-6.0, -5.0],
            z: vec![vec![1.0, 2.0, 3.0], vec![4.0, 5.0, 6.0]],
            log_z: true,
            curves: vec![Series::new(
                "valley",
                vec![(1.0, -6.0), (3.0, -5.0)],
                Style::Line,
                1,
            )],
        };
        h.save(&tmp("h.svg")).unwrap();
        h.save(&tmp("h.png")).unwrap();
        h.z.pop();
        assert!(matches!(
            h.save(&tmp("h2.svg")),
            Err(PlotError::Empty { .. })
        ));
    }
}
