//! PNG line charts (plotters, with the DejaVu Sans font embedded so that no system font is
//! needed).

use std::path::Path;
use std::sync::Once;

use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// One curve: its legend label, its (x, y) points and how they are drawn.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// How the points are drawn.
    pub style: Style,
    /// Its colour (default: the palette's, by its place in the panel).
    pub color: Option<(u8, u8, u8)>,
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Style {
    /// A line through the points.
    #[default]
    Line,
    /// A line, and a dot at each point: a curve through a few measured points.
    Markers,
    /// Small dots only: a scatter of many points.
    Dots,
    /// Large dots only: a few points that a line would wrongly join.
    Scatter,
}

/// One panel: a title, axis labels and its curves.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title above the panel.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// A logarithmic x axis (its values must be positive).
    pub log_x: bool,
    /// Names of the rows y = 1, 2, …, shown on the y axis instead of numbers (empty: a
    /// numeric axis).
    pub y_names: Vec<String>,
}

/// Why a chart could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("{file}: cannot draw the chart: {reason}")]
pub struct ChartError {
    /// The file.
    pub file: String,
    /// The reason.
    pub reason: String,
}

const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font always parses; if it did not, text would only be missing.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// Draws `panels` side by side into a PNG of `width` × `height` pixels.
pub fn draw(path: &Path, panels: &[Panel], width: u32, height: u32) -> Result<(), ChartError> {
    register_font();
    let error = |reason: String| ChartError {
        file: path.display().to_string(),
        reason,
    };
    let mut pixels = vec![0u8; 3 * width as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| error(e.to_string()))?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            draw_panel(panel, area).map_err(error)?;
        }
        root.present().map_err(|e| error(e.to_string()))?;
    }
    image::save_buffer_with_format(
        path,
        &pixels,
        width,
        height,
        image::ColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .map_err(|e| error(e.to_string()))
}

fn draw_panel(
    panel: &Panel,
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
) -> Result<(), String> {
    let points = panel.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in points.filter(|&&p| drawable(panel, p)) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 && !panel.log_x {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if y0 > y1 {
        (y0, y1) = (0.0, 1.0);
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a {
            0.05 * (b - a)
        } else {
            0.5 * a.abs().max(1.0)
        };
        (a - d, b + d)
    };
    let (y0, y1) = if panel.y_names.is_empty() {
        pad(y0, y1)
    } else {
        // A row's height of room above the top row, where the legend goes.
        (0.5, panel.y_names.len() as f64 + 1.5)
    };
    if panel.log_x {
        // A tenth of a decade of room each side (x0 is positive: only positive x are drawn).
        let (x0, x1) = if x0 <= x1 { (x0, x1) } else { (1.0, 10.0) };
        let (x0, x1) = (x0 / 10f64.powf(0.1), x1 * 10f64.powf(0.1));
        plot(panel, area, LogCoord::from((x0..x1).log_scale()), y0..y1)
    } else {
        let (x0, x1) = pad(x0, x1);
        plot(panel, area, RangedCoordf64::from(x0..x1), y0..y1)
    }
}

/// Whether a point can be drawn: finite, and on a logarithmic x axis at a positive x.
fn drawable(panel: &Panel, (x, y): (f64, f64)) -> bool {
    x.is_finite() && y.is_finite() && (!panel.log_x || x > 0.0)
}

fn plot<X>(
    panel: &Panel,
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    x: X,
    y: std::ops::Range<f64>,
) -> Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(if panel.y_names.is_empty() { 70 } else { 200 })
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())?;
    let name = |y: &f64| {
        let k = y.round();
        match panel.y_names.get((k as usize).wrapping_sub(1)) {
            Some(name) if (y - k).abs() < 1e-6 => name.clone(),
            _ => String::new(),
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17));
    if !panel.y_names.is_empty() {
        // Ticks every half row from 0.5 to n + 1.5: the whole rows carry the names. The names
        // leave the plot a third less width, so it has fewer x labels, or they run together.
        mesh.y_labels(2 * panel.y_names.len() + 3)
            .y_label_formatter(&name)
            .x_labels(6);
    }
    mesh.draw().map_err(|e| e.to_string())?;
    let finite = |s: &Series| {
        s.points
            .iter()
            .copied()
            .filter(|&p| drawable(panel, p))
            .collect::<Vec<_>>()
    };
    for (k, s) in panel.series.iter().enumerate() {
        let color = match s.color {
            Some((r, g, b)) => RGBColor(r, g, b).to_rgba(),
            None => Palette99::pick(k).to_rgba(),
        };
        let dots = |radius: i32| {
            finite(s)
                .into_iter()
                .map(move |p| Circle::new(p, radius, color.filled()))
        };
        let drawn = if s.style == Style::Dots {
            chart.draw_series(dots(2))
        } else if s.style == Style::Scatter {
            chart.draw_series(dots(7))
        } else {
            chart.draw_series(LineSeries::new(finite(s), color.stroke_width(2)))
        }
        .map_err(|e| e.to_string())?;
        if !s.label.is_empty() {
            drawn.label(&s.label).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        }
        if s.style == Style::Markers {
            chart.draw_series(dots(4)).map_err(|e| e.to_string())?;
        }
    }
    if panel.series.len() > 1 || panel.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(if panel.y_names.is_empty() {
                SeriesLabelPosition::MiddleRight
            } else {
                SeriesLabelPosition::UpperRight
            })
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT, 15))
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}
