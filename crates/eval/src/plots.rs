//! The paper's figures from a sweep, as PNG and SVG (plotters; text in the shipped DejaVu Sans):
//!
//! | file | what | paper |
//! |---|---|---|
//! | `figure4_<scene>` | MPJPE and success rate against the team and against the number of people (each point the mean over the episodes of the other axis's settings; bars: their standard deviation over the square root of their number, which includes the spread between the pooled settings) | Figure 4 |
//! | `figure7_scenes` | MPJPE per scene and method, one panel per team (bars: standard deviation over the square root of the episodes) | Figure 7 |
//! | `behaviour_<statistic>` | probability density of each [`Behaviour`] per method, one panel per team | appendix histograms |
//!
//! A figure is drawn only when its axis varies in the sweep (two teams or crowd sizes for
//! Figure 4, two scenes for Figure 7).

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use thiserror::Error;

use crate::behaviour::{Behaviour, BehaviourHistograms};
use crate::summary::{group_by, pooled_behaviour, stat};
use crate::{EpisodeRow, EvalConfig, Method, Team};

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
const PANEL_PX: (u32, u32) = (480, 340);

/// Colours of the methods, in config order (colour-blind-safe Okabe-Ito, then extras).
const PALETTE: [RGBColor; 10] = [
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
struct Point {
    x: f64,
    y: f64,
    spread: f64,
}

/// One method's points.
#[derive(Debug, Clone)]
struct Series {
    name: String,
    color: RGBColor,
    points: Vec<Point>,
    /// `(x, low, high)` of a shaded band under the line (density panels; empty: none).
    band: Vec<(f64, f64, f64)>,
}

/// How a panel draws its series.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Style {
    /// Lines with markers and error bars.
    Lines,
    /// Lines only (densities).
    Density,
    /// Bars side by side per category, with error bars.
    Bars,
}

/// One chart of a figure.
#[derive(Debug, Clone)]
struct Panel {
    title: String,
    x_title: String,
    y_title: String,
    /// Tick positions and their labels.
    ticks: Vec<(f64, String)>,
    style: Style,
    series: Vec<Series>,
    /// Largest value the data can take (success rates: 1); error bars stop there.
    y_cap: Option<f64>,
}

/// A grid of panels saved under one name.
#[derive(Debug, Clone)]
struct Figure {
    name: String,
    columns: usize,
    panels: Vec<Panel>,
}

fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../assets/DejaVuSans.ttf");
        if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_err() {
            unreachable!("the shipped font parses");
        }
    });
}

/// A method's colour, the same in every figure: built-in methods have their own, learned ones
/// take the rest in config order.
fn color_of(method: &Method, config: &EvalConfig) -> RGBColor {
    let index = match method {
        Method::Fixed => 0,
        Method::FixedRansac => 1,
        Method::FixedRansacTs => 2,
        Method::RuleBased => 3,
        Method::Random => 4,
        Method::Oracle => 5,
        Method::FixedPlanesweep { .. } => PALETTE.len() - 1,
        Method::RuleBasedAt { .. } | Method::Learned { .. } | Method::LearnedPerTeam { .. } => {
            6 + config
                .methods
                .iter()
                .filter(|m| matches!(m, Method::RuleBasedAt { .. }) || m.is_learned())
                .position(|m| m == method)
                .unwrap_or(0)
        }
    };
    PALETTE[index % PALETTE.len()]
}

/// One series per method: at tick `i`, the mean of `metric` over the method's rows that
/// `in_tick(row, i)` accepts, with their standard deviation over the square root of their
/// number (ticks without any rows are left out).
fn series_per_method(
    rows: &[&EpisodeRow],
    config: &EvalConfig,
    ticks: &[(f64, String)],
    in_tick: impl Fn(&EpisodeRow, usize) -> bool,
    metric: fn(&EpisodeRow) -> f64,
) -> Vec<Series> {
    config
        .methods
        .iter()
        .map(|method| Series {
            name: method.name().to_owned(),
            band: Vec::new(),
            color: color_of(method, config),
            points: ticks
                .iter()
                .enumerate()
                .filter_map(|(i, (x, _))| {
                    let group: Vec<&EpisodeRow> = rows
                        .iter()
                        .copied()
                        .filter(|r| r.method == *method && in_tick(r, i))
                        .collect();
                    let (y, std) = stat(&group, metric);
                    let finite = group.iter().filter(|r| metric(r).is_finite()).count();
                    let spread = std / (finite.max(1) as f64).sqrt();
                    y.is_finite().then_some(Point { x: *x, y, spread })
                })
                .collect(),
        })
        .collect()
}

/// MPJPE or success rate per method against one axis, each point pooled over the rest.
fn metric_panel(
    rows: &[&EpisodeRow],
    config: &EvalConfig,
    axis: Axis,
    metric: Metric,
    scene: &str,
) -> Panel {
    let categories: Vec<(f64, String)> = match axis {
        Axis::Team => {
            config.teams().iter().enumerate().map(|(i, t)| (i as f64, t.label())).collect()
        }
        Axis::People => config.humans.iter().map(|&h| (h as f64, h.to_string())).collect(),
    };
    let teams = config.teams();
    let series = series_per_method(
        rows,
        config,
        &categories,
        |r, i| match axis {
            Axis::Team => r.team == teams[i],
            Axis::People => r.humans == config.humans[i],
        },
        metric.value(),
    );
    Panel {
        title: format!("{scene}: {} vs {}", metric.short(), axis.title()),
        x_title: axis.title().into(),
        y_title: metric.title().into(),
        ticks: categories,
        style: Style::Lines,
        series,
        y_cap: metric.cap(),
    }
}

#[derive(Debug, Clone, Copy)]
enum Axis {
    Team,
    People,
}

impl Axis {
    fn title(self) -> &'static str {
        match self {
            Axis::Team => "cameras",
            Axis::People => "people",
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Metric {
    Mpjpe,
    Success,
}

impl Metric {
    fn value(self) -> fn(&EpisodeRow) -> f64 {
        match self {
            Metric::Mpjpe => |r| r.score.mpjpe_mm,
            Metric::Success => |r| r.score.success_rate_200mm,
        }
    }
    fn cap(self) -> Option<f64> {
        match self {
            Metric::Mpjpe => None,
            Metric::Success => Some(1.0),
        }
    }
    fn short(self) -> &'static str {
        match self {
            Metric::Mpjpe => "MPJPE",
            Metric::Success => "success rate",
        }
    }
    fn title(self) -> &'static str {
        match self {
            Metric::Mpjpe => "MPJPE (mm)",
            Metric::Success => "success rate (200 mm)",
        }
    }
}

/// Figure 4 of one scene: metrics (rows) against team and people (columns, where they vary).
fn figure4(rows: &[&EpisodeRow], config: &EvalConfig, scene: &str) -> Option<Figure> {
    let axes: Vec<Axis> = [(Axis::Team, config.teams().len()), (Axis::People, config.humans.len())]
        .into_iter()
        .filter(|(_, n)| *n >= 2)
        .map(|(a, _)| a)
        .collect();
    if axes.is_empty() {
        return None;
    }
    let panels = [Metric::Mpjpe, Metric::Success]
        .into_iter()
        .flat_map(|metric| {
            axes.iter().map(move |&axis| metric_panel(rows, config, axis, metric, scene))
        })
        .collect();
    Some(Figure { name: format!("figure4_{scene}"), columns: axes.len(), panels })
}

/// Figure 7: MPJPE per scene (bars per method), one panel per team.
fn figure7(rows: &[EpisodeRow], config: &EvalConfig) -> Option<Figure> {
    let scenes = group_by(rows, |r| r.scene.clone());
    if scenes.len() < 2 {
        return None;
    }
    let all: Vec<&EpisodeRow> = rows.iter().collect();
    let ticks: Vec<(f64, String)> =
        scenes.iter().enumerate().map(|(i, (name, _))| (i as f64, name.clone())).collect();
    let panels: Vec<Panel> = config
        .teams()
        .iter()
        .map(|team| Panel {
            title: team.title(),
            x_title: "scene".into(),
            y_title: Metric::Mpjpe.title().into(),
            series: series_per_method(
                &all,
                config,
                &ticks,
                |r, i| r.scene == scenes[i].0 && r.team == *team,
                Metric::Mpjpe.value(),
            ),
            ticks: ticks.clone(),
            style: Style::Bars,
            y_cap: None,
        })
        .collect();
    Some(Figure { name: "figure7_scenes".into(), columns: panels.len().min(3), panels })
}

/// One behaviour statistic's densities, one panel per team.
fn behaviour_figure(
    pooled: &[((Method, Team), BehaviourHistograms)],
    config: &EvalConfig,
    behaviour: Behaviour,
) -> Figure {
    let (low, high, _) = behaviour.bins();
    let step = behaviour.tick_step();
    let ticks = (0..)
        .map(|i| low + step * f64::from(i))
        .take_while(|x| *x <= high + 1e-9)
        .map(|x| (x, format!("{x:.0}")))
        .collect::<Vec<_>>();
    let panels: Vec<Panel> = config
        .teams()
        .iter()
        .map(|team| Panel {
            title: team.title(),
            x_title: behaviour.title().into(),
            y_title: "density".into(),
            ticks: ticks.clone(),
            style: Style::Density,
            y_cap: None,
            series: pooled
                .iter()
                .filter(|((_, t), h)| t == team && h.get(behaviour).total() > 0)
                .map(|((method, _), h)| Series {
                    name: method.name().to_owned(),
                    band: Vec::new(),
                    color: color_of(method, config),
                    points: h
                        .get(behaviour)
                        .density()
                        .into_iter()
                        .map(|(x, y)| Point { x, y, spread: 0.0 })
                        .collect(),
                })
                .collect(),
        })
        .collect();
    Figure { name: format!("behaviour_{}", behaviour.key()), columns: panels.len().min(3), panels }
}

/// Every figure of the sweep.
fn figures(rows: &[EpisodeRow], config: &EvalConfig) -> Vec<Figure> {
    let pooled = pooled_behaviour(rows);
    let mut out: Vec<Figure> = group_by(rows, |r| r.scene.clone())
        .into_iter()
        .filter_map(|(scene, group)| figure4(&group, config, &scene))
        .collect();
    out.extend(figure7(rows, config));
    out.extend(Behaviour::ALL.iter().map(|&b| behaviour_figure(&pooled, config, b)));
    out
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
fn write_figure(dir: &Path, figure: &Figure) -> Result<Vec<PathBuf>, PlotError> {
    let rows = figure.panels.len().div_ceil(figure.columns) as u32;
    let width_px = PANEL_PX.0 * figure.columns as u32;
    let (_, legend_rows) = legend_layout(&legend_entries(figure), width_px);
    let size = (width_px, PANEL_PX.1 * rows + legend_rows * LEGEND_ROW_PX + 4);
    let mut written = Vec::new();
    for extension in ["png", "svg"] {
        let path = dir.join(format!("{}.{extension}", figure.name));
        let partial = dir.join(format!(".{}.partial.{extension}", figure.name));
        let drawn = if extension == "png" {
            draw_figure(BitMapBackend::new(&partial, size).into_drawing_area(), figure, &path)
        } else {
            draw_figure(SVGBackend::new(&partial, size).into_drawing_area(), figure, &path)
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

/// Draws every figure of a sweep into `dir` (which must exist) and returns the files written.
///
/// # Errors
/// A figure that cannot be drawn or written.
pub fn write_figures(
    dir: &Path,
    rows: &[EpisodeRow],
    config: &EvalConfig,
) -> Result<Vec<PathBuf>, PlotError> {
    register_font();
    let mut written = Vec::new();
    for figure in figures(rows, config) {
        written.extend(write_figure(dir, &figure)?);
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

/// `activepose bench ctcr --figure`: one team size's Shapley estimators
/// ([`activepose_sim::reward_bench::team_report`]) as curves of log10 relative RMSE (%) against log10 time per
/// step (us), budgets in increasing order.
pub fn error_against_time(team: &activepose_sim::reward_bench::TeamReport) -> CurvePanel {
    let mut curves: Vec<Curve> = Vec::new();
    for m in &team.estimators {
        let point = (m.us_per_step.log10(), (100.0 * m.relative_rmse).log10());
        match curves.iter_mut().find(|c| c.name == m.family) {
            Some(curve) => curve.points.push(point),
            None => {
                curves.push(Curve { name: m.family.clone(), points: vec![point], band: Vec::new() })
            }
        }
    }
    CurvePanel {
        title: format!("{} cameras ({})", team.cameras, team.reference.method),
        x_title: "time per step, log10 us".into(),
        y_title: "relative RMSE, log10 %".into(),
        curves,
        y_cap: None,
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
    use crate::run_sweep;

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

    #[test]
    fn a_sweep_draws_its_figures_as_png_and_svg() {
        let config = EvalConfig {
            methods: vec![Method::Fixed, Method::RuleBased],
            scenes: vec!["blank".into(), "school_gym".into()],
            cameras: vec![2, 3],
            humans: vec![1, 3],
            episodes: 1,
            steps: 6,
            ..EvalConfig::default()
        };
        let rows = run_sweep(&config, None, |_| {}).unwrap();
        let dir = scratch("plots");
        let files = write_figures(&dir, &rows, &config).unwrap();
        let names: Vec<String> =
            files.iter().map(|f| f.file_name().unwrap().to_string_lossy().into_owned()).collect();
        for expected in [
            "figure4_blank.png",
            "figure4_school_gym.svg",
            "figure7_scenes.png",
            "behaviour_pitch_deg.svg",
            "behaviour_min_camera_angle_deg.png",
        ] {
            assert!(names.iter().any(|n| n == expected), "{expected} in {names:?}");
        }
        assert_eq!(files.len(), 2 * (2 + 1 + Behaviour::ALL.len()));
        let png = std::fs::read(dir.join("figure7_scenes.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.join("figure4_blank.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("Rule-based"), "legend text");
        assert!(
            std::fs::read_dir(&dir).unwrap().all(|e| !e
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains("partial")),
            "no temporary files left"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
