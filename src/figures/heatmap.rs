//! Heatmaps: a grid of values with overlaid curves and markers (the paper's Fig. 2a, b), and a
//! colour bar; colours from plotters' viridis colormap.

use super::chart::{Series, Style};
use super::render::{color, draw_legend, label, with_backend, PlotError, SIZE};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use std::path::Path;

/// A grid of values `z[i][j]` at (`x[j]`, `y[i]`) with overlaid curves and markers.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Heatmap {
    /// The caption above the map.
    pub title: String,
    /// The x axis' label, with its unit.
    pub x_label: String,
    /// The y axis' label, with its unit.
    pub y_label: String,
    /// The grid's x values (the columns; at least 2).
    pub x: Vec<f64>,
    /// The grid's y values (the rows; at least 2).
    pub y: Vec<f64>,
    /// The values, `z[i][j]` at (`x[j]`, `y[i]`); non-finite cells are grey.
    pub z: Vec<Vec<f64>>,
    /// Colour by log10(z) (for objectives spanning decades).
    pub log_z: bool,
    /// Curves and markers drawn over the map: [`Style::Points`] as crosses, [`Style::Dashed`]
    /// dashed, every other style as a line.
    pub curves: Vec<Series>,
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

    /// The colour value of `v`: log10 for a `log_z` map.
    fn value(&self, v: f64) -> f64 {
        if self.log_z {
            v.max(1e-300).log10()
        } else {
            v
        }
    }

    /// The colour scale: the range of the finite colour values (a span of 1 when flat).
    fn scale(&self) -> (f64, f64) {
        let (lo, hi) = self
            .z
            .iter()
            .flatten()
            .map(|&v| self.value(v))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        (lo, if hi > lo { hi - lo } else { 1.0 })
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let (main, bar) = root.split_horizontally(SIZE.0 - 110);
        let (lo, span) = self.scale();
        let (x0, _) = cell_edges(&self.x, 0);
        let (_, x1) = cell_edges(&self.x, self.x.len() - 1);
        let (y0, _) = cell_edges(&self.y, 0);
        let (_, y1) = cell_edges(&self.y, self.y.len() - 1);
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
            let (ya, yb) = cell_edges(&self.y, i);
            for (j, &v) in row.iter().enumerate() {
                let (xa, xb) = cell_edges(&self.x, j);
                let c = if self.value(v).is_finite() {
                    ramp((self.value(v) - lo) / span)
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
            label(anno, &s.label, c);
        }
        if self.curves.iter().any(|s| !s.label.is_empty()) {
            draw_legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        self.draw_colour_bar(&bar, lo, span)
    }

    /// The colour bar: the scale from `lo` to `lo + span`, in 100 steps.
    fn draw_colour_bar<DB: DrawingBackend>(
        &self,
        bar: &DrawingArea<DB, Shift>,
        lo: f64,
        span: f64,
    ) -> Result<(), String> {
        let mut cb = ChartBuilder::on(bar)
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

/// The edges of grid cell `i` of the axis `v` (at least 2 points): halfway to its neighbours,
/// the outer cells as wide as their inner halves.
fn cell_edges(v: &[f64], i: usize) -> (f64, f64) {
    let n = v.len();
    let l = if i == 0 {
        v[0] - 0.5 * (v[1] - v[0])
    } else {
        0.5 * (v[i - 1] + v[i])
    };
    let r = if i == n - 1 {
        v[n - 1] + 0.5 * (v[n - 1] - v[n - 2])
    } else {
        0.5 * (v[i] + v[i + 1])
    };
    (l, r)
}

/// The colour of `t` in [0, 1] (clamped): plotters' viridis.
fn ramp(t: f64) -> RGBColor {
    ViridisRGB::get_color(t.clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::figures::render::tests::tmp;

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
