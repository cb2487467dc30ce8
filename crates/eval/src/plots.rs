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

use std::path::{Path, PathBuf};

pub use activepose_output::plot::{Curve, CurvePanel, PlotError, write_curve_grid, write_curves};
use activepose_output::plot::{
    Figure, PALETTE, Panel, Point, Series, Style, register_font, write_figure,
};
use plotters::prelude::*;

use crate::behaviour::{Behaviour, BehaviourHistograms};
use crate::summary::{group_by, pooled_behaviour, stat};
use crate::{EpisodeRow, EvalConfig, Method, Team};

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
