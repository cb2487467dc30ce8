//! Figures as PNG and SVG in one style (plotters; text in the shipped DejaVu Sans, so that no
//! system font is needed): panels of series (lines with error bars, densities with bands,
//! bars), laid out in a grid under one legend, and curves over a continuous axis
//! ([`CurvePanel`], the training curves), and maps of values at places seen from above
//! ([`MapPanel`], where a camera would help most). The evaluation's figures (Figures 4 and 7, the
//! behaviour histograms) and the trainer's curves are built on it.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use thiserror::Error;

mod map;
pub use map::{MapFigure, MapPanel, write_map};

/// A figure that could not be drawn or written.
#[derive(Debug, Error)]
#[error("drawing {file}: {message}")]
pub struct PlotError {
    /// The file being written.
    pub file: PathBuf,
    /// What went wrong.
    pub message: String,
}

/// Pixels of one panel.
pub const PANEL_PX: (u32, u32) = (480, 340);

/// Colours of the methods, in config order (colour-blind-safe Okabe-Ito, then extras).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
    RGBColor(128, 128, 128),
    RGBColor(153, 51, 51),
];

/// One point of a series: `y` with a spread of `spread` either side (0: no bar).
#[derive(Debug, Clone, Copy)]
pub struct Point {
    /// Horizontal position (a category's index, a team size, an env step).
    pub x: f64,
    /// Value.
    pub y: f64,
    /// Half the error bar's length.
    pub spread: f64,
}

/// One method's points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend name.
    pub name: String,
    /// Colour (the same for a method in every panel of a figure).
    pub color: RGBColor,
    /// Points in order of `x`.
    pub points: Vec<Point>,
    /// `(x, low, high)` of a shaded band under the line (density panels; empty: none).
    pub band: Vec<(f64, f64, f64)>,
}

/// How a panel draws its series.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    /// Lines with markers and error bars.
    Lines,
    /// Lines only (densities).
    Density,
    /// Bars side by side per category, with error bars.
    Bars,
}

/// One chart of a figure.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Title.
    pub title: String,
    /// Horizontal axis title.
    pub x_title: String,
    /// Vertical axis title.
    pub y_title: String,
    /// Tick positions and their labels.
    pub ticks: Vec<(f64, String)>,
    /// How the series are drawn.
    pub style: Style,
    /// The series, one per method.
    pub series: Vec<Series>,
    /// Largest value the data can take (success rates: 1); error bars stop there.
    pub y_cap: Option<f64>,
}

/// A grid of panels saved under one name.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name without extension.
    pub name: String,
    /// Panels per row.
    pub columns: usize,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

/// Makes the shipped DejaVu Sans plotters' `sans-serif` font (once per process); every
/// figure is drawn after it.
pub fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_err() {
            unreachable!("the shipped font parses");
        }
    });
}

/// A linear axis with ticks exactly where a panel asks for them (categories, team sizes).
struct TickedAxis {
    range: Range<f64>,
    ticks: Vec<f64>,
}

impl Ranged for TickedAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.range.clone()).map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, _hint: Hint) -> Vec<f64> {
        self.ticks.clone()
    }

    fn range(&self) -> Range<f64> {
        self.range.clone()
    }
}

fn draw_error<E: std::fmt::Display>(file: &Path) -> impl Fn(E) -> PlotError + '_ {
    move |e| PlotError { file: file.to_owned(), message: e.to_string() }
}

/// Draws one panel into `area`.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    file: &Path,
) -> Result<(), PlotError> {
    let fail = draw_error(file);
    let xs = panel
        .ticks
        .iter()
        .map(|(x, _)| *x)
        .chain(panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.x)));
    let (x_min, x_max) =
        xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let pad = match panel.style {
        Style::Density => 0.0,
        _ => 0.5,
    };
    let y_max = panel
        .series
        .iter()
        .flat_map(|s| {
            let band = s.band.iter().map(|b| b.2);
            s.points.iter().map(|p| p.y + p.spread).chain(band)
        })
        .fold(0.0_f64, f64::max);
    let y_max = match panel.y_cap {
        Some(cap) => y_max.min(cap),
        None => y_max,
    };
    let y_max = if y_max > 0.0 { y_max * 1.08 } else { 1.0 };
    // Axes start at 0 unless the data go below it (a continuous NLL can be negative).
    let y_min = panel
        .series
        .iter()
        .flat_map(|s| {
            let band = s.band.iter().map(|b| b.1);
            s.points.iter().map(|p| p.y - p.spread).chain(band)
        })
        .filter(|y| y.is_finite())
        .fold(0.0_f64, f64::min);
    let y_min = if y_min < 0.0 { y_min - 0.08 * (y_max - y_min) } else { 0.0 };
    let tick_values: Vec<f64> = panel.ticks.iter().map(|(x, _)| *x).collect();
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 17))
        .margin(10)
        .x_label_area_size(42)
        .y_label_area_size(58)
        .build_cartesian_2d(
            TickedAxis { range: (x_min - pad)..(x_max + pad), ticks: tick_values },
            y_min..y_max,
        )
        .map_err(&fail)?;
    let label_of = |x: &f64| {
        panel
            .ticks
            .iter()
            .find(|(t, _)| (t - x).abs() < 1e-9)
            .map(|(_, l)| l.clone())
            .unwrap_or_default()
    };
    chart
        .configure_mesh()
        .x_desc(&panel.x_title)
        .y_desc(&panel.y_title)
        .x_label_formatter(&label_of)
        .y_label_formatter(&|v: &f64| {
            let range = y_max - y_min;
            if range >= 10.0 {
                format!("{v:.0}")
            } else if range >= 0.1 {
                format!("{v:.2}")
            } else {
                format!("{v:.3}")
            }
        })
        .light_line_style(RGBColor(240, 240, 240))
        .label_style(("sans-serif", 13))
        .disable_x_mesh()
        .draw()
        .map_err(&fail)?;
    let count = panel.series.len().max(1) as f64;
    // Values above a capped axis are drawn on its top edge: a line never leaves the plot.
    let clip = |y: f64| y.clamp(y_min, y_max);
    for (k, series) in panel.series.iter().enumerate() {
        let color = series.color;
        match panel.style {
            Style::Lines | Style::Density => {
                let width = if panel.style == Style::Lines { 2 } else { 1 };
                if !series.band.is_empty() {
                    let outline: Vec<(f64, f64)> = series
                        .band
                        .iter()
                        .map(|(x, _, hi)| (*x, clip(*hi)))
                        .chain(series.band.iter().rev().map(|(x, lo, _)| (*x, clip(*lo))))
                        .collect();
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            outline,
                            color.mix(0.18).filled(),
                        )))
                        .map_err(&fail)?;
                }
                chart
                    .draw_series(LineSeries::new(
                        series.points.iter().map(|p| (p.x, clip(p.y))),
                        color.stroke_width(width + 1),
                    ))
                    .map_err(&fail)?;
                if panel.style == Style::Lines {
                    chart
                        .draw_series(
                            series
                                .points
                                .iter()
                                .map(|p| Circle::new((p.x, clip(p.y)), 4, color.filled())),
                        )
                        .map_err(&fail)?;
                    chart
                        .draw_series(series.points.iter().filter(|p| p.spread > 0.0).map(|p| {
                            ErrorBar::new_vertical(
                                p.x,
                                clip(p.y - p.spread),
                                clip(p.y),
                                clip(p.y + p.spread),
                                color.stroke_width(1),
                                8,
                            )
                        }))
                        .map_err(&fail)?;
                }
            }
            Style::Bars => {
                let width = 0.8 / count;
                let offset = (k as f64 - (count - 1.0) / 2.0) * width;
                chart
                    .draw_series(series.points.iter().map(|p| {
                        let x = p.x + offset;
                        Rectangle::new(
                            [(x - width * 0.45, 0.0), (x + width * 0.45, clip(p.y))],
                            color.filled(),
                        )
                    }))
                    .map_err(&fail)?;
                chart
                    .draw_series(series.points.iter().filter(|p| p.spread > 0.0).map(|p| {
                        ErrorBar::new_vertical(
                            p.x + offset,
                            clip(p.y - p.spread),
                            clip(p.y),
                            clip(p.y + p.spread),
                            BLACK.stroke_width(1),
                            4,
                        )
                    }))
                    .map_err(&fail)?;
            }
        }
    }
    Ok(())
}

/// Height of one legend row, pixels.
const LEGEND_ROW_PX: u32 = 26;

/// Every method of a figure once, with its colour, in order of appearance.
fn legend_entries(figure: &Figure) -> Vec<(&str, RGBColor)> {
    let mut entries: Vec<(&str, RGBColor)> = Vec::new();
    for series in figure.panels.iter().flat_map(|p| &p.series) {
        if !entries.iter().any(|(name, _)| *name == series.name) {
            entries.push((&series.name, series.color));
        }
    }
    entries
}

/// Where each legend entry goes in a strip `width_px` wide (`(x, row)`), wrapping onto new
/// rows as needed, and how many rows that takes. Widths are estimated from the name's length
/// (the 15 px font is at most about 9 px a character), so the layout is known before drawing.
fn legend_layout(entries: &[(&str, RGBColor)], width_px: u32) -> (Vec<(i32, i32)>, u32) {
    let (mut x, mut row) = (12_i32, 0_i32);
    let mut places = Vec::with_capacity(entries.len());
    for (name, _) in entries {
        let entry = 24 + 9 * name.chars().count() as i32 + 24;
        if x > 12 && x + entry > width_px as i32 {
            (x, row) = (12, row + 1);
        }
        places.push((x, row));
        x += entry;
    }
    (places, row as u32 + 1)
}

/// One legend for the whole figure, in a strip along its top: every method's colour and name.
fn draw_legend<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    figure: &Figure,
    width_px: u32,
    file: &Path,
) -> Result<(), PlotError> {
    let fail = draw_error(file);
    let entries = legend_entries(figure);
    let (places, _) = legend_layout(&entries, width_px);
    let font: TextStyle = ("sans-serif", 15).into_font().into();
    for ((name, color), (x, row)) in entries.iter().zip(places) {
        let y = row * LEGEND_ROW_PX as i32;
        strip
            .draw(&Rectangle::new([(x, y + 9), (x + 18, y + 21)], color.filled()))
            .map_err(&fail)?;
        strip.draw(&Text::new(name.to_string(), (x + 24, y + 8), font.clone())).map_err(&fail)?;
    }
    Ok(())
}

fn draw_figure<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    figure: &Figure,
    file: &Path,
) -> Result<(), PlotError> {
    let fail = draw_error(file);
    root.fill(&WHITE).map_err(&fail)?;
    let width_px = root.dim_in_pixel().0;
    let (_, legend_rows) = legend_layout(&legend_entries(figure), width_px);
    let (strip, panels) = root.split_vertically(legend_rows * LEGEND_ROW_PX + 4);
    draw_legend(&strip, figure, width_px, file)?;
    let rows = figure.panels.len().div_ceil(figure.columns);
    for (area, panel) in panels.split_evenly((rows, figure.columns)).iter().zip(&figure.panels) {
        draw_panel(area, panel, file)?;
    }
    root.present().map_err(&fail)
}

/// Writes one figure as `<name>.png` and `<name>.svg` in `dir` (each first under a temporary
/// name, then renamed, so an interrupted run leaves no half-written figure).
pub fn write_figure(dir: &Path, figure: &Figure) -> Result<Vec<PathBuf>, PlotError> {
    let rows = figure.panels.len().div_ceil(figure.columns) as u32;
    let width_px = PANEL_PX.0 * figure.columns as u32;
    let (_, legend_rows) = legend_layout(&legend_entries(figure), width_px);
    let size = (width_px, PANEL_PX.1 * rows + legend_rows * LEGEND_ROW_PX + 4);
    write_png_and_svg(dir, &figure.name, size, figure)
}

/// Something drawn the same way on any plotters backend.
trait Drawing {
    /// Draws onto `root`; `file` names the file in errors.
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
        file: &Path,
    ) -> Result<(), PlotError>;
}

impl Drawing for Figure {
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
        file: &Path,
    ) -> Result<(), PlotError> {
        draw_figure(root, self, file)
    }
}

/// Draws `drawing` at `size` pixels as `<name>.png` and `<name>.svg` in `dir`, each first
/// under a temporary name, then renamed, so an interrupted run leaves no half-written figure.
fn write_png_and_svg(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    drawing: &impl Drawing,
) -> Result<Vec<PathBuf>, PlotError> {
    let mut written = Vec::new();
    for extension in ["png", "svg"] {
        let path = dir.join(format!("{name}.{extension}"));
        let partial = dir.join(format!(".{name}.partial.{extension}"));
        let drawn = if extension == "png" {
            drawing.draw(BitMapBackend::new(&partial, size).into_drawing_area(), &path)
        } else {
            drawing.draw(SVGBackend::new(&partial, size).into_drawing_area(), &path)
        };
        let renamed =
            drawn.and_then(|()| std::fs::rename(&partial, &path).map_err(draw_error(&path)));
        if let Err(error) = renamed {
            // Best effort: a failed figure leaves no temporary file behind.
            let _ = std::fs::remove_file(&partial);
            return Err(error);
        }
        written.push(path);
    }
    Ok(written)
}

/// One named curve of a [`CurvePanel`]: `(x, y)` points in order of `x`.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend name.
    pub name: String,
    /// Points (non-finite `y` values are left out).
    pub points: Vec<(f64, f64)>,
    /// `(x, low, high)` in order of `x`: a band shaded in the curve's colour (the spread
    /// over seeds, say); empty for none.
    pub band: Vec<(f64, f64, f64)>,
}

/// A chart of curves over a continuous axis (training curves), drawn in the figures' style.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvePanel {
    /// Title.
    pub title: String,
    /// Horizontal axis title.
    pub x_title: String,
    /// Vertical axis title.
    pub y_title: String,
    /// The curves, each in its own colour (the palette's order).
    pub curves: Vec<Curve>,
    /// Largest value the data can take (success rates: 1).
    pub y_cap: Option<f64>,
}

/// Round tick positions over `lo..=hi`: about five, at 1, 2 or 5 times a power of ten.
fn round_ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return vec![(lo, format_tick(lo))];
    }
    let raw = (hi - lo) / 5.0;
    let power = 10f64.powf(raw.log10().floor());
    let step =
        [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * power).find(|s| *s >= raw).unwrap_or(10.0 * power);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last)
        .map(|k| {
            let x = k as f64 * step;
            (x, format_tick(x))
        })
        .collect()
}

fn format_tick(x: f64) -> String {
    if x.abs() >= 1e6 {
        format!("{}M", x / 1e6)
    } else if x.abs() >= 1e3 {
        format!("{}k", x / 1e3)
    } else {
        format!("{x}")
    }
}

/// Draws `panels` side by side as `<name>.png` and `<name>.svg` in `dir` (which must exist),
/// each file written under a temporary name first; returns the files written.
///
/// # Errors
/// A figure that cannot be drawn or written.
pub fn write_curves(
    dir: &Path,
    name: &str,
    panels: &[CurvePanel],
) -> Result<Vec<PathBuf>, PlotError> {
    write_curve_grid(dir, name, panels, panels.len())
}

/// [`write_curves`] with the panels in rows of `columns`.
///
/// # Errors
/// A figure that cannot be drawn or written.
pub fn write_curve_grid(
    dir: &Path,
    name: &str,
    panels: &[CurvePanel],
    columns: usize,
) -> Result<Vec<PathBuf>, PlotError> {
    register_font();
    let panels = panels
        .iter()
        .map(|p| {
            let xs = p.curves.iter().flat_map(|c| c.points.iter().map(|q| q.0));
            let (lo, hi) =
                xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
            let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
            Panel {
                title: p.title.clone(),
                x_title: p.x_title.clone(),
                y_title: p.y_title.clone(),
                ticks: round_ticks(lo, hi),
                style: Style::Density,
                y_cap: p.y_cap,
                series: p
                    .curves
                    .iter()
                    .enumerate()
                    .map(|(i, c)| Series {
                        name: c.name.clone(),
                        color: PALETTE[i % PALETTE.len()],
                        band: c
                            .band
                            .iter()
                            .copied()
                            .filter(|(x, lo, hi)| x.is_finite() && lo.is_finite() && hi.is_finite())
                            .collect(),
                        points: c
                            .points
                            .iter()
                            .filter(|q| q.0.is_finite() && q.1.is_finite())
                            .map(|&(x, y)| Point { x, y, spread: 0.0 })
                            .collect(),
                    })
                    .collect(),
            }
        })
        .collect::<Vec<_>>();
    let figure =
        Figure { name: name.to_owned(), columns: columns.clamp(1, panels.len().max(1)), panels };
    write_figure(dir, &figure)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh temporary folder named for one test.
    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("activepose-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// A panel of one curve named "run" through `points`, against env steps (its y axis
    /// titled as the panel).
    fn panel_of(title: &str, points: Vec<(f64, f64)>, band: Vec<(f64, f64, f64)>) -> CurvePanel {
        CurvePanel {
            title: title.into(),
            x_title: "env steps".into(),
            y_title: title.into(),
            curves: vec![Curve { name: "run".into(), points, band }],
            y_cap: None,
        }
    }

    #[test]
    fn curve_ticks_are_round() {
        let ticks: Vec<f64> = round_ticks(0.0, 700_000.0).iter().map(|t| t.0).collect();
        assert_eq!(ticks, vec![0.0, 200e3, 400e3, 600e3]);
        assert_eq!(round_ticks(0.0, 700_000.0)[1].1, "200k");
    }

    #[test]
    fn curves_are_written_as_png_and_svg() {
        let dir = scratch("curves");
        let panel = panel_of(
            "MPJPE",
            (0..20).map(|i| (i as f64 * 700.0, 300.0 - i as f64)).collect(),
            (0..20).map(|i| (i as f64 * 700.0, 290.0 - i as f64, 310.0 - i as f64)).collect(),
        );
        let files = write_curves(&dir, "curves", &[panel.clone(), panel]).unwrap();
        assert_eq!(files.len(), 2);
        for f in &files {
            assert!(std::fs::metadata(f).unwrap().len() > 1000, "{f:?}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn values_above_a_capped_axis_stay_inside_the_plot() {
        let dir = scratch("clip");
        // One iteration metres off, as a lost step makes it.
        let points =
            (0..20).map(|i| (i as f64 * 700.0, if i == 7 { 3.5e6 } else { 80.0 })).collect();
        let panel = CurvePanel { y_cap: Some(200.0), ..panel_of("MPJPE", points, Vec::new()) };
        write_curves(&dir, "clipped", &[panel]).unwrap();
        let svg = std::fs::read_to_string(dir.join("clipped.svg")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let height: f64 = svg
            .split("height=\"")
            .nth(1)
            .and_then(|rest| rest.split('"').next())
            .and_then(|h| h.parse().ok())
            .unwrap();
        let ys: Vec<f64> = svg
            .split("<polyline")
            .skip(1)
            .filter_map(|line| line.split("points=\"").nth(1)?.split('"').next())
            .flat_map(|points| points.split_whitespace())
            .filter_map(|xy| xy.split(',').nth(1)?.parse().ok())
            .collect();
        assert!(ys.len() >= 20, "the curve is drawn ({} points)", ys.len());
        let top = ys.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(top >= 0.0 && ys.iter().all(|y| *y <= height), "{ys:?}");
        // The outlier sits on the axis's top edge, above every other point.
        let others = ys.iter().filter(|y| **y > top + 1.0).count();
        assert!(others >= ys.len() - 2, "{ys:?}");
    }

    #[test]
    fn negative_values_extend_the_axis_below_zero() {
        let dir = scratch("negative");
        let points = (0..20).map(|i| (f64::from(i), 1.0 - f64::from(i) * 0.4)).collect();
        let panel = panel_of("NLL", points, Vec::new());
        write_curve_grid(&dir, "negative", &[panel.clone(), panel], 1).unwrap();
        let svg = std::fs::read_to_string(dir.join("negative.svg")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let texts: Vec<&str> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| t.split('>').nth(1)?.split('<').next())
            .collect();
        let negative = texts.iter().filter(|t| t.trim().starts_with('-')).count();
        assert!(negative >= 2, "tick labels below zero: {texts:?}");
    }

    #[test]
    fn the_legend_wraps_to_fit_the_figure() {
        let names = ["Fixed", "Fixed+RANSAC", "Fixed+RANSAC+TS", "Rule-based", "Random", "Oracle"];
        let entries: Vec<(&str, RGBColor)> = names.iter().map(|n| (*n, BLACK)).collect();
        let (places, rows) = legend_layout(&entries, 480);
        assert!(rows >= 2, "six methods do not fit one 480 px row");
        for ((name, _), (x, _)) in entries.iter().zip(&places) {
            let end = x + 24 + 9 * name.len() as i32 + 24;
            assert!(end <= 480 || *x == 12, "{name} ends at {end}");
        }
        let (_, wide) = legend_layout(&entries, 1440);
        assert_eq!(wide, 1);
    }
}
