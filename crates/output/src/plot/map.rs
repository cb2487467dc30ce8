//! Maps seen from above: a value at each of many places drawn as a disc on one colour scale
//! (viridis, shared by every panel so colours compare across them), with labelled markers,
//! ringed places and a path, axes in metres at equal scale. `activepose place` draws where one
//! more camera would help a rig most with it.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

use super::{Drawing, PANEL_PX, PlotError, draw_error, register_font, write_png_and_svg};

/// One map: what sits where, seen from above.
#[derive(Debug, Clone, PartialEq)]
pub struct MapPanel {
    /// Title.
    pub title: String,
    /// `(x, y, value)` of each place, metres; drawn as a disc in the value's colour.
    pub values: Vec<(f64, f64, f64)>,
    /// Places ringed in black (the best ones), metres.
    pub ringed: Vec<(f64, f64)>,
    /// Labelled markers (triangles), metres.
    pub markers: Vec<(f64, f64, String)>,
    /// A path drawn as a grey line, metres.
    pub path: Vec<(f64, f64)>,
}

/// Several maps under one colour bar and one key, saved under one name.
#[derive(Debug, Clone, PartialEq)]
pub struct MapFigure {
    /// File name without extension.
    pub name: String,
    /// Panels per row.
    pub columns: usize,
    /// The maps, row by row.
    pub panels: Vec<MapPanel>,
    /// Horizontal axis title.
    pub x_title: String,
    /// Vertical axis title.
    pub y_title: String,
    /// What the colours mean (the colour bar's caption).
    pub value_title: String,
    /// What the markers are (the key's entry).
    pub marker_title: String,
    /// What a ring means.
    pub ring_title: String,
    /// What the path is.
    pub path_title: String,
}

/// Height of the strip holding the colour bar and the key, pixels.
const KEY_PX: u32 = 56;

/// Draws `figure` as `<name>.png` and `<name>.svg` in `dir` (which must exist), each file
/// written under a temporary name first; returns the files written.
///
/// # Errors
/// A figure that cannot be drawn or written.
pub fn write_map(dir: &Path, figure: &MapFigure) -> Result<Vec<PathBuf>, PlotError> {
    register_font();
    let columns = figure.columns.clamp(1, figure.panels.len().max(1));
    let rows = figure.panels.len().div_ceil(columns).max(1) as u32;
    let size = (PANEL_PX.0 * columns as u32, PANEL_PX.1 * rows + KEY_PX);
    write_png_and_svg(dir, &figure.name, size, &MapDrawing { figure, columns })
}

struct MapDrawing<'a> {
    figure: &'a MapFigure,
    columns: usize,
}

impl MapFigure {
    /// The lowest and highest value of every panel (`(0, 1)` when there is none).
    fn value_range(&self) -> (f64, f64) {
        let values = self.panels.iter().flat_map(|p| p.values.iter().map(|v| v.2));
        let (lo, hi) = values
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if lo.is_finite() { (lo, if hi > lo { hi } else { lo + 1.0 }) } else { (0.0, 1.0) }
    }

    /// One extent for every panel, metres: everything drawn, padded, at equal scale in a
    /// plotting area `aspect` times wider than tall.
    fn extent(&self, aspect: f64) -> ((f64, f64), (f64, f64)) {
        let points = self.panels.iter().flat_map(|p| {
            p.values
                .iter()
                .map(|v| (v.0, v.1))
                .chain(p.ringed.iter().copied())
                .chain(p.markers.iter().map(|m| (m.0, m.1)))
                .chain(p.path.iter().copied())
        });
        let (mut x0, mut x1, mut y0, mut y1) =
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for (x, y) in points.filter(|p| p.0.is_finite() && p.1.is_finite()) {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
        }
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let half_height = (0.5 * (y1 - y0)).max(0.5 * (x1 - x0) / aspect).max(0.5) * 1.12;
        let half_width = half_height * aspect;
        ((cx - half_width, cx + half_width), (cy - half_height, cy + half_height))
    }
}

/// The colour of `value` on the figure's scale.
fn colour(value: f64, (lo, hi): (f64, f64)) -> RGBColor {
    ViridisRGB::get_color_normalized(value as f32, lo as f32, hi as f32)
}

impl Drawing for MapDrawing<'_> {
    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, Shift>,
        file: &Path,
    ) -> Result<(), PlotError> {
        let fail = draw_error(file);
        let figure = self.figure;
        root.fill(&WHITE).map_err(&fail)?;
        let (key, panels) = root.split_vertically(KEY_PX);
        let range = figure.value_range();
        draw_key(&key, figure, range, file)?;
        // The plotting area of a panel: the panel less its margins, caption and label areas.
        let (panel_w, panel_h) =
            (PANEL_PX.0 as f64 - 20.0 - 58.0, PANEL_PX.1 as f64 - 20.0 - 42.0 - 27.0);
        let ((x0, x1), (y0, y1)) = figure.extent(panel_w / panel_h);
        let rows = figure.panels.len().div_ceil(self.columns).max(1);
        for (area, panel) in panels.split_evenly((rows, self.columns)).iter().zip(&figure.panels) {
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 17))
                .margin(10)
                .x_label_area_size(42)
                .y_label_area_size(58)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(&fail)?;
            chart
                .configure_mesh()
                .x_desc(&figure.x_title)
                .y_desc(&figure.y_title)
                .label_style(("sans-serif", 13))
                .light_line_style(WHITE)
                .draw()
                .map_err(&fail)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    panel.path.clone(),
                    RGBColor(150, 150, 150).stroke_width(2),
                )))
                .map_err(&fail)?;
            chart
                .draw_series(
                    panel
                        .values
                        .iter()
                        .filter(|v| v.2.is_finite())
                        .map(|&(x, y, v)| Circle::new((x, y), 6, colour(v, range).filled())),
                )
                .map_err(&fail)?;
            chart
                .draw_series(
                    panel
                        .ringed
                        .iter()
                        .map(|&(x, y)| Circle::new((x, y), 9, BLACK.stroke_width(2))),
                )
                .map_err(&fail)?;
            // Each marker with its label beside it (offsets in pixels).
            chart
                .draw_series(panel.markers.iter().map(|(x, y, label)| {
                    EmptyElement::at((*x, *y))
                        + TriangleMarker::new((0, 0), 8, RED.filled())
                        + Text::new(
                            label.clone(),
                            (9, -7),
                            ("sans-serif", 14).into_font().color(&RED),
                        )
                }))
                .map_err(&fail)?;
        }
        root.present().map_err(&fail)
    }
}

/// The colour bar with its caption and ends, and the key of markers, rings and path.
fn draw_key<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    figure: &MapFigure,
    (lo, hi): (f64, f64),
    file: &Path,
) -> Result<(), PlotError> {
    let fail = draw_error(file);
    let font: TextStyle = ("sans-serif", 14).into_font().into();
    let (bar_x, bar_w, bar_y) = (70_i32, 200_i32, 30_i32);
    strip.draw(&Text::new(figure.value_title.clone(), (12, 6), font.clone())).map_err(&fail)?;
    for k in 0..bar_w {
        let value = lo + (hi - lo) * f64::from(k) / f64::from(bar_w - 1);
        strip
            .draw(&Rectangle::new(
                [(bar_x + k, bar_y), (bar_x + k + 1, bar_y + 14)],
                colour(value, (lo, hi)).filled(),
            ))
            .map_err(&fail)?;
    }
    strip.draw(&Text::new(format!("{lo:.3}"), (12, bar_y), font.clone())).map_err(&fail)?;
    strip
        .draw(&Text::new(format!("{hi:.3}"), (bar_x + bar_w + 8, bar_y), font.clone()))
        .map_err(&fail)?;
    let mut x = bar_x + bar_w + 90;
    let y = bar_y + 7;
    strip.draw(&TriangleMarker::new((x, y), 8, RED.filled())).map_err(&fail)?;
    strip
        .draw(&Text::new(figure.marker_title.clone(), (x + 14, y - 8), font.clone()))
        .map_err(&fail)?;
    x += 30 + 8 * figure.marker_title.chars().count() as i32;
    strip.draw(&Circle::new((x, y), 9, BLACK.stroke_width(2))).map_err(&fail)?;
    strip
        .draw(&Text::new(figure.ring_title.clone(), (x + 14, y - 8), font.clone()))
        .map_err(&fail)?;
    x += 30 + 8 * figure.ring_title.chars().count() as i32;
    strip
        .draw(&PathElement::new(
            vec![(x - 10, y), (x + 10, y)],
            RGBColor(150, 150, 150).stroke_width(2),
        ))
        .map_err(&fail)?;
    strip.draw(&Text::new(figure.path_title.clone(), (x + 16, y - 8), font)).map_err(&fail)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure(values: Vec<(f64, f64, f64)>) -> MapFigure {
        MapFigure {
            name: "map".into(),
            columns: 2,
            panels: vec![
                MapPanel {
                    title: "at 1 m".into(),
                    values: values.clone(),
                    ringed: vec![(2.0, 0.0)],
                    markers: vec![(-3.0, 0.0, "A".into())],
                    path: vec![(0.0, 0.0), (0.5, 0.2)],
                },
                MapPanel {
                    title: "at 2 m".into(),
                    values: values.iter().map(|v| (v.0, v.1, v.2 + 1.0)).collect(),
                    ringed: Vec::new(),
                    markers: Vec::new(),
                    path: Vec::new(),
                },
            ],
            x_title: "x (m)".into(),
            y_title: "y (m)".into(),
            value_title: "CTCR".into(),
            marker_title: "rig camera".into(),
            ring_title: "best".into(),
            path_title: "subject".into(),
        }
    }

    #[test]
    fn a_map_is_written_with_one_colour_scale_and_equal_axes() {
        let values: Vec<(f64, f64, f64)> = (0..12)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 12.0;
                (2.0 * a.cos(), 2.0 * a.sin(), f64::from(k))
            })
            .collect();
        let f = figure(values);
        assert_eq!(f.value_range(), (0.0, 12.0), "one scale over both panels");
        let ((x0, x1), (y0, y1)) = f.extent(1.5);
        assert!(((x1 - x0) / (y1 - y0) - 1.5).abs() < 1e-9, "equal scale");
        assert!(x0 < -3.0 && x1 > 2.0 && y0 < -2.0 && y1 > 2.0, "everything drawn is inside");
        let dir = std::env::temp_dir().join(format!("activepose-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = write_map(&dir, &f).unwrap();
        assert_eq!(files.len(), 2);
        let svg = std::fs::read_to_string(dir.join("map.svg")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        // The lowest value is viridis' dark purple, the highest its yellow.
        assert!(svg.contains("#440154"), "the scale's low end is drawn");
        assert!(svg.contains("#FEE825"), "the scale's high end is drawn");
        assert!(svg.contains("fill=\"#FF0000\">\nA\n"), "the marker is labelled in red");
    }
}
