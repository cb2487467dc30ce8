//! Learning curves of several methods, each over several training seeds: per method the mean
//! over its seeds of each run's running median, with the band from the lowest to the highest
//! seed, against env steps (cleanrl's way of showing a method's curve).
//!
//! Panels: the training episodes' MPJPE and success rate, the episodic return, the value
//! loss, the approximate KL and the WDL heads' losses (target NLL; own and peers' dynamics),
//! all read from each run's `metrics.csv`. A method whose column holds no finite, non-zero
//! value (the WDL losses of a run without WDL) draws nothing in that panel and keeps its
//! colour in the others.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use activepose_output::plot::{Curve, CurvePanel, write_curve_grid};

use crate::TrainError;
use crate::run::{quantile, smoothed};

/// One method: its legend name and its runs' folders (one per seed), each holding a
/// `metrics.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodRuns {
    /// Legend name.
    pub name: String,
    /// Run folders, one per seed.
    pub runs: Vec<PathBuf>,
}

/// The panels: `(metrics.csv column, title, axis title)`.
const PANELS: [(&str, &str, &str); 8] = [
    ("pose/mpjpe_mm", "Target MPJPE", "MPJPE (mm)"),
    ("pose/success_rate", "Success rate (MPJPE <= 200 mm)", "success rate"),
    ("charts/episodic_return", "Episodic return", "return"),
    ("losses/value_loss", "Value loss", "loss"),
    ("losses/approx_kl", "Approximate KL", "KL"),
    ("losses/wdl_target", "WDL: target-head NLL", "NLL"),
    ("losses/wdl_own", "WDL: own dynamics", "loss"),
    ("losses/wdl_peers", "WDL: peers' dynamics", "loss"),
];

/// Running-median window, iterations.
const WINDOW: usize = 10;

/// Every panel's column of one run, in [`PANELS`] order: `(global_step, value)` for each row
/// where the value is finite. The file is read once.
///
/// # Errors
/// [`TrainError::Io`] for a missing or unreadable `metrics.csv`, [`TrainError::Contents`] for
/// one without a column.
fn panel_columns(run: &Path) -> Result<Vec<Vec<(f64, f64)>>, TrainError> {
    let path = run.join("metrics.csv");
    let text = std::fs::read_to_string(&path).map_err(crate::checkpoint::io(&path))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let position = |key: &str| {
        header.iter().position(|h| *h == key).ok_or_else(|| TrainError::Contents {
            path: path.display().to_string(),
            problem: format!("no column `{key}` (columns: {})", header.join(", ")),
        })
    };
    let steps = position("global_step")?;
    let values = PANELS.iter().map(|(key, _, _)| position(key)).collect::<Result<Vec<_>, _>>()?;
    let mut columns = vec![Vec::new(); values.len()];
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let get = |i: usize| cells.get(i).and_then(|c| c.parse::<f64>().ok());
        let Some(x) = get(steps).filter(|x| x.is_finite()) else {
            continue;
        };
        for (column, &i) in columns.iter_mut().zip(&values) {
            if let Some(y) = get(i).filter(|y| y.is_finite()) {
                column.push((x, y));
            }
        }
    }
    Ok(columns)
}

/// The method's curve: the mean over runs of each run's running median, with its band from
/// the lowest to the highest run, at each env step some run reached; `None` when no run has a
/// finite, non-zero value.
fn method_curve(name: &str, runs: &[Vec<(f64, f64)>]) -> Option<Curve> {
    if !runs.iter().flatten().any(|(_, y)| *y != 0.0) {
        return None;
    }
    // Env steps are integers: the key keeps each step's runs together.
    let mut at: BTreeMap<u64, Vec<f64>> = BTreeMap::new();
    for run in runs {
        for (x, y) in smoothed(run, WINDOW) {
            if y.is_finite() {
                at.entry(x as u64).or_default().push(y);
            }
        }
    }
    let points =
        at.iter().map(|(x, ys)| (*x as f64, ys.iter().sum::<f64>() / ys.len() as f64)).collect();
    let band = at
        .iter()
        .map(|(x, ys)| {
            let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (*x as f64, lo, hi)
        })
        .collect();
    Some(Curve { name: method_curve_name(name, runs.len()), points, band })
}

/// A method's legend name: its name and how many seeds its curve holds.
fn method_curve_name(name: &str, seeds: usize) -> String {
    let unit = if seeds == 1 { "seed" } else { "seeds" };
    format!("{name} ({seeds} {unit})")
}

/// Draws `<figure>.png` and `<figure>.svg` into `dir` (created if missing) and returns the
/// files written.
///
/// # Errors
/// [`TrainError::Io`] for a run without a readable `metrics.csv`, a method without runs, or a
/// figure that cannot be written.
pub fn write_seed_curves(
    dir: &Path,
    figure: &str,
    methods: &[MethodRuns],
) -> Result<Vec<PathBuf>, TrainError> {
    if let Some(empty) = methods.iter().find(|m| m.runs.is_empty()) {
        return Err(TrainError::Contents {
            path: dir.display().to_string(),
            problem: format!("method `{}` has no runs", empty.name),
        });
    }
    // Per method, per run, per panel.
    let columns = methods
        .iter()
        .map(|m| m.runs.iter().map(|run| panel_columns(run)).collect())
        .collect::<Result<Vec<Vec<_>>, _>>()?;
    let mut panels = Vec::new();
    for (panel, (key, title, y_title)) in PANELS.into_iter().enumerate() {
        let mut curves = Vec::new();
        let mut all = Vec::new();
        for (method, method_columns) in methods.iter().zip(&columns) {
            let runs: Vec<Vec<(f64, f64)>> =
                method_columns.iter().map(|run| run[panel].clone()).collect();
            all.extend(runs.iter().flatten().map(|p| p.1));
            // An empty curve keeps the method's place, so its colour is the same in every panel.
            curves.push(method_curve(&method.name, &runs).unwrap_or_else(|| Curve {
                name: method_curve_name(&method.name, runs.len()),
                points: Vec::new(),
                band: Vec::new(),
            }));
        }
        if curves.iter().all(|c| c.points.is_empty()) {
            continue;
        }
        // MPJPE is heavy-tailed (a lost step puts an iteration metres off): its axis stops at
        // twice the 95th percentile; rates stop at 1.
        let y_cap = match key {
            "pose/mpjpe_mm" => quantile(all.into_iter(), 0.95).map(|q| 2.0 * q),
            "pose/success_rate" => Some(1.0),
            _ => None,
        };
        panels.push(CurvePanel {
            title: title.into(),
            x_title: "env steps".into(),
            y_title: y_title.into(),
            curves,
            y_cap,
        });
    }
    std::fs::create_dir_all(dir).map_err(crate::checkpoint::io(dir))?;
    Ok(write_curve_grid(dir, figure, &panels, 4)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_dir(tag: &str, rows: &[(u64, f64, f64)]) -> PathBuf {
        let dir = std::env::temp_dir()
            .join(format!("activepose-seed-curves-{}-{tag}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut text = String::from(
            "iteration,global_step,charts/episodic_return,pose/mpjpe_mm,pose/success_rate,losses/value_loss,losses/approx_kl,losses/wdl_target,losses/wdl_own,losses/wdl_peers\n",
        );
        for (i, (step, mpjpe, wdl)) in rows.iter().enumerate() {
            text += &format!("{i},{step},NaN,{mpjpe},0.5,1.0,0.01,{wdl},{wdl},{wdl}\n");
        }
        std::fs::write(dir.join("metrics.csv"), text).unwrap();
        dir
    }

    #[test]
    fn a_method_curve_is_the_mean_of_its_seeds_inside_their_band() {
        let a: Vec<(f64, f64)> = (0..30).map(|i| (700.0 * f64::from(i), 100.0)).collect();
        let b: Vec<(f64, f64)> = (0..30).map(|i| (700.0 * f64::from(i), 60.0)).collect();
        let curve = method_curve("Ours", &[a, b]).unwrap();
        assert_eq!(curve.name, "Ours (2 seeds)");
        assert_eq!(curve.points.len(), 30);
        for ((x, y), (bx, lo, hi)) in curve.points.iter().zip(&curve.band) {
            assert_eq!(x, bx);
            assert_eq!((*y, *lo, *hi), (80.0, 60.0, 100.0));
        }
        let zeros: Vec<(f64, f64)> = (0..5).map(|i| (f64::from(i), 0.0)).collect();
        assert!(method_curve("no WDL", &[zeros]).is_none());
    }

    #[test]
    fn the_figure_is_written_and_bad_runs_are_named() {
        let ours = [
            run_dir("s0", &[(700, 90.0, 2.0), (1400, 80.0, 1.5)]),
            run_dir("s1", &[(700, 70.0, 2.5), (1400, 60.0, 1.0)]),
        ];
        let mappo = run_dir("m0", &[(700, 120.0, 0.0), (1400, 110.0, 0.0)]);
        let methods = [
            MethodRuns { name: "Ours".into(), runs: ours.to_vec() },
            MethodRuns { name: "MAPPO".into(), runs: vec![mappo.clone()] },
        ];
        let out = ours[0].join("figure");
        let files = write_seed_curves(&out, "learning_curves", &methods).unwrap();
        assert_eq!(files.len(), 2);
        let svg = std::fs::read_to_string(out.join("learning_curves.svg")).unwrap();
        assert!(svg.contains("Ours (2 seeds)") && svg.contains("MAPPO (1 seed)"));
        assert!(svg.contains("WDL: target-head NLL"));

        let missing = MethodRuns { name: "gone".into(), runs: vec![mappo.join("nowhere")] };
        let error = write_seed_curves(&out, "x", &[missing]).unwrap_err().to_string();
        assert!(error.contains("nowhere") && error.contains("metrics.csv"), "{error}");
        for dir in ours.iter().chain([&mappo]) {
            std::fs::remove_dir_all(dir).unwrap();
        }
    }
}
