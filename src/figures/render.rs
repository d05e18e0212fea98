//! Rendering: the output file (SVG or PNG, by extension), the font, the palette, the axes'
//! ranges and tick labels, the legend, shared by [`Figure`](super::Figure) and
//! [`Heatmap`](super::Heatmap). Text in PNGs uses the bundled DejaVu Sans (assets/), so no
//! system font library is needed.

use plotters::chart::SeriesAnno;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The backend failed to draw or write the file (or its folder could not be made).
    #[error("{path}: {message}")]
    Draw {
        /// The file (or folder).
        path: String,
        /// The backend's or the file system's message.
        message: String,
    },
    /// The file's extension is neither `.svg` nor `.png`.
    #[error("{path}: unsupported figure format (expected .svg or .png)")]
    Format {
        /// The file.
        path: String,
    },
    /// Nothing could be drawn (no finite data, or a grid that does not match its values).
    #[error("{path}: nothing to plot ({what})")]
    Empty {
        /// The file.
        path: String,
        /// What is missing.
        what: String,
    },
}

/// A chart on linear f64 axes, as both kinds of figure draw them.
pub(super) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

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
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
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

pub(super) const SIZE: (u32, u32) = (960, 640);

/// Draws on an SVG or PNG backend chosen by the extension.
pub(super) fn with_backend(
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
    // Drawn beside the figure, then renamed over it: never a partial figure.
    let (target, path) = (path, crate::io::files::temp_path(path));
    let path = path.as_path();
    let drawn = match ext.as_deref() {
        Some("svg") => (|| {
            let root = SVGBackend::new(path, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(|e| err(target, e))?;
            draw(&root).map_err(|e| err(target, e))?;
            root.present().map_err(|e| err(target, e))
        })(),
        Some("png") => (|| {
            let root = BitMapBackend::new(path, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(|e| err(target, e))?;
            draw_png(&root).map_err(|e| err(target, e))?;
            root.present().map_err(|e| err(target, e))
        })(),
        _ => {
            return Err(PlotError::Format {
                path: target.display().to_string(),
            })
        }
    };
    match drawn {
        Ok(()) => crate::io::files::commit(path, target).map_err(|e| err(target, e)),
        Err(e) => {
            let _ = std::fs::remove_file(path);
            Err(e)
        }
    }
}

/// Data range of all finite coordinates, padded by 5% (log axes: only positive values).
pub(super) fn range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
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

/// A tick label: the value, or 10^v on a log axis, to 3 significant figures (at most 6
/// decimals, trailing zeros dropped, so that a tick at rounding-level 1e-9 reads 0; on a log
/// axis values under 1e-3 are written in exponent form to 2 significant figures, `3.2e-5`,
/// narrow enough for the label area).
///
/// On a linear axis of `span` (its range; infinite: not known) at least the decimals that tell
/// ticks a tenth of the span apart (a narrow range about a large value, -5.5883 to -5.5805).
pub(super) fn tick_within(v: f64, log: bool, span: f64) -> String {
    let x = if log { 10f64.powf(v) } else { v };
    if x == 0.0 || !x.is_finite() {
        return "0".into();
    }
    if log && x.abs() < 1e-3 {
        let s = format!("{x:.1e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        return format!("{mantissa}e{exponent}");
    }
    let resolve = if !log && span.is_finite() && span > 0.0 {
        -(span / 10.0).log10().floor() as i32
    } else {
        0
    };
    let digits = (2 - x.abs().log10().floor() as i32)
        .max(resolve)
        .clamp(0, 8) as usize;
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

/// Draws the legend of the series that have a label (none when no series has one).
pub(super) fn draw_legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(position)
        .draw()
        .map_err(|e| e.to_string())
}

/// Labels a drawn series in the legend (a short line of its colour), if `label` is not empty.
pub(super) fn label<'a, DB: DrawingBackend + 'a>(
    anno: &mut SeriesAnno<'a, DB>,
    label: &str,
    color: RGBColor,
) {
    if !label.is_empty() {
        anno.label(label).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
        });
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::tick_within;

    fn tick(v: f64, log: bool) -> String {
        tick_within(v, log, f64::INFINITY)
    }

    #[test]
    fn log_ticks_under_a_thousandth_keep_their_digits() {
        assert_eq!(tick(-3.5, true), "3.2e-4");
        assert_eq!(tick(-6.0, true), "1e-6");
        assert_eq!(tick(-2.0, true), "0.01");
        assert_eq!(tick(1e-9, false), "0");
        assert_eq!(tick_within(-5.585, false, 0.02), "-5.585");
        assert_eq!(tick_within(1.80, false, 0.02), "1.8");
    }

    pub(crate) fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("granfit-plot-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d.join(name)
    }
}
