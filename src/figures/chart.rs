//! Line and scatter charts: a [`Figure`] is a list of [`Series`] (lines, points, points with
//! error bars, shaded bands) on linear or logarithmic axes, optionally with text [`Note`]s at
//! data points ([`Figure::save_with_notes`]).

use super::render::{color, draw_legend, label, range, tick_within, with_backend, PlotError};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// How a series is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Style {
    /// A solid line through the points.
    Line,
    /// A dashed line through the points.
    Dashed,
    /// Filled circles at the points.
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
    /// Its legend entry (empty: not in the legend).
    pub label: String,
    /// The data points `(x, y)`, in the axes' units.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
    /// Index into the palette.
    pub color: usize,
}

impl Series {
    /// A series of `points` drawn in `style` and palette colour `color`, labelled `label`.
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

/// A text label at a data point (e.g. a marker's tolerance), drawn `offset` pixels right
/// and down of the point, in the palette colour `color`.
#[derive(Debug, Clone, PartialEq)]
pub struct Note {
    /// The data point `(x, y)` it labels.
    pub at: (f64, f64),
    /// The text.
    pub text: String,
    /// Pixels right and down of the point.
    pub offset: (i32, i32),
    /// Index into the palette.
    pub color: usize,
}

/// A chart of series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    /// The caption above the chart.
    pub title: String,
    /// A second, smaller line under the title (empty: none), e.g. the conditions of the model.
    pub subtitle: String,
    /// The x axis' label, with its unit.
    pub x_label: String,
    /// The y axis' label, with its unit.
    pub y_label: String,
    /// Logarithmic x axis (non-positive x values are dropped).
    pub log_x: bool,
    /// Logarithmic y axis (non-positive y values are dropped).
    pub log_y: bool,
    /// The series, drawn in order (later ones on top).
    pub series: Vec<Series>,
    /// Where the legend goes (default upper right).
    pub legend: Legend,
}

/// Legend placement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Legend {
    /// Upper right corner (default).
    #[default]
    UpperRight,
    /// Upper left corner.
    UpperLeft,
    /// Lower right corner.
    LowerRight,
}

impl Figure {
    /// Writes the figure to `path` (.svg or .png).
    pub fn save(&self, path: &Path) -> Result<(), PlotError> {
        self.save_with_notes(path, &[])
    }

    /// Writes the figure to `path` (.svg or .png) with text `notes` at data points (notes at
    /// non-positive coordinates on a log axis are dropped; they do not widen the axes).
    pub fn save_with_notes(&self, path: &Path, notes: &[Note]) -> Result<(), PlotError> {
        let fig = self.to_linear();
        let notes: Vec<Note> = notes.iter().filter_map(|n| self.linear_note(n)).collect();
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
        with_backend(
            path,
            |r| fig.draw(r, xr, yr, &notes),
            |r| fig.draw(r, xr, yr, &notes),
        )
    }

    /// A note placed as [`to_linear`](Self::to_linear) places the data.
    fn linear_note(&self, n: &Note) -> Option<Note> {
        let (x, y) = n.at;
        if (self.log_x && x <= 0.0) || (self.log_y && y <= 0.0) {
            return None;
        }
        let at = (
            if self.log_x { x.log10() } else { x },
            if self.log_y { y.log10() } else { y },
        );
        Some(Note { at, ..n.clone() })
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
        notes: &[Note],
    ) -> Result<(), String> {
        let body;
        let area = if self.subtitle.is_empty() {
            root
        } else {
            // The title, and the subtitle under it, centred above the chart.
            let (w, _) = root.dim_in_pixel();
            let centred = |size: i32| {
                ("sans-serif", size)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Center, VPos::Top))
            };
            let x = w as i32 / 2;
            root.draw(&Text::new(self.title.clone(), (x, 10), centred(24)))
                .map_err(|e| e.to_string())?;
            root.draw(&Text::new(self.subtitle.clone(), (x, 42), centred(16)))
                .map_err(|e| e.to_string())?;
            body = root.split_vertically(64).1;
            &body
        };
        let mut builder = ChartBuilder::on(area);
        if self.subtitle.is_empty() {
            builder.caption(&self.title, ("sans-serif", 24));
        }
        let mut chart = builder
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&|v| tick_within(*v, self.log_x, xr.1 - xr.0))
            .y_label_formatter(&|v| tick_within(*v, self.log_y, yr.1 - yr.0))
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
            label(anno, &s.label, c);
        }
        chart
            .draw_series(notes.iter().map(|n| {
                let style = ("sans-serif", 14).into_font().color(&color(n.color));
                EmptyElement::at(n.at) + Text::new(n.text.clone(), n.offset, style)
            }))
            .map_err(|e| e.to_string())?;
        if self.series.iter().any(|s| !s.label.is_empty()) {
            let position = match self.legend {
                Legend::UpperRight => SeriesLabelPosition::UpperRight,
                Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
                Legend::LowerRight => SeriesLabelPosition::LowerRight,
            };
            draw_legend(&mut chart, position)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::render::tests::tmp;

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
}
