//! A training run's directory (`activepose train --out DIR`):
//!
//! | file | what |
//! |---|---|
//! | `config.toml` | the resolved config (every default written out) |
//! | `command.txt` | the command that made the run |
//! | `metrics.csv` | one row per iteration ([`IterationMetrics::csv_header`]) |
//! | `curves.png`, `curves.svg` | MPJPE and success rate against env steps (per iteration and a running median of 10) |
//! | `checkpoints/` | the newest checkpoints ([`crate::checkpoint`]) |
//! | `summary.json` | env, env steps, iterations, seed, wall time, machine and the trainer's commit, at the end |
//!
//! `--resume` continues from the newest whole checkpoint (a torn newest one is passed over for
//! the one before it, and stderr says so: [`crate::checkpoint`]): rows of `metrics.csv`
//! written after it are dropped (they will be made again, identically), so the run ends as an
//! uninterrupted one would (wall-time columns aside).

use std::fs;
use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use activepose_output::plot::{Curve, CurvePanel, write_curves};
use activepose_sim::scene::Scene;
use serde::Serialize;

use crate::TrainError;
use crate::checkpoint::{self, io};
use crate::config::TrainConfig;
use crate::trainer::{IterationMetrics, Trainer};

/// Checkpoints kept in a run's directory: the newest and one to fall back to should it be
/// torn ([`checkpoint::MIN_KEEP`]).
pub const KEEP_CHECKPOINTS: usize = checkpoint::MIN_KEEP;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The run's directory.
    pub out: PathBuf,
    /// Continue from the newest whole checkpoint in `out`.
    pub resume: bool,
    /// The command line, for `command.txt`.
    pub command: String,
    /// Stop after this many iterations in this invocation (the run stays resumable); `None`:
    /// run to the end.
    pub max_iterations: Option<u64>,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    /// The env id the run trained in (`crowd_pose_v6`).
    pub env: String,
    /// Env steps trained.
    pub env_steps: u64,
    /// Iterations done.
    pub iterations: u64,
    /// Whether the run reached `total_env_steps`.
    pub finished: bool,
    /// Seed.
    pub seed: u64,
    /// Wall time of this invocation, seconds.
    pub wall_time_s: f64,
    /// Wall time of every invocation together (from the metrics' rollout and update times),
    /// seconds.
    pub total_train_time_s: f64,
    /// Threads.
    pub threads: usize,
    /// The machine: CPU model and logical cores.
    pub machine: String,
    /// The commit the trainer was built from ([`BUILD_COMMIT`]).
    pub binary_commit: String,
    /// Mean MPJPE over the last 10 iterations, mm.
    pub final_mpjpe_mm: f32,
    /// Mean success rate over the last 10 iterations.
    pub final_success_rate: f32,
}

/// The commit this trainer was built from: 12 hex digits, `-dirty` when tracked files differed
/// from it at build time, `unknown` when built outside a git checkout (see `build.rs`).
pub const BUILD_COMMIT: &str = env!("ACTIVEPOSE_BUILD_COMMIT");

/// The CPU model and core count of this machine.
pub fn machine() -> String {
    let model = fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_owned())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_owned());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{model}, {cores} logical cores")
}

/// Rows of an existing `metrics.csv` up to iteration `last` (header included).
fn kept_rows(path: &Path, last: u64) -> Result<Vec<String>, TrainError> {
    if !path.exists() {
        return Ok(vec![IterationMetrics::csv_header()]);
    }
    let text = fs::read_to_string(path).map_err(io(path))?;
    let mut lines = text.lines();
    let mut rows = vec![lines.next().unwrap_or_default().to_owned()];
    for line in lines {
        let iteration: u64 =
            line.split(',').next().and_then(|c| c.parse().ok()).unwrap_or(u64::MAX);
        if iteration <= last {
            rows.push(line.to_owned());
        }
    }
    Ok(rows)
}

/// Parsed `(env steps, MPJPE, success rate, rollout s, update s)` of the metrics rows.
fn curve_points(rows: &[String]) -> Vec<[f64; 5]> {
    let header: Vec<&str> = rows.first().map_or(Vec::new(), |h| h.split(',').collect());
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(steps), Some(mpjpe), Some(success), Some(roll), Some(update)) = (
        col("global_step"),
        col("pose/mpjpe_mm"),
        col("pose/success_rate"),
        col("time/rollout_s"),
        col("time/update_s"),
    ) else {
        return Vec::new();
    };
    rows.iter()
        .skip(1)
        .filter_map(|r| {
            let cells: Vec<&str> = r.split(',').collect();
            let get = |i: usize| cells.get(i).and_then(|c| c.parse::<f64>().ok());
            Some([get(steps)?, get(mpjpe)?, get(success)?, get(roll)?, get(update)?])
        })
        .collect()
}

/// The `q` quantile (0..=1) of the finite values.
pub(crate) fn quantile(values: impl Iterator<Item = f64>, q: f64) -> Option<f64> {
    let mut v: Vec<f64> = values.filter(|y| y.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    Some(v[((v.len() - 1) as f64 * q).round() as usize])
}

/// A running median over `window` points, so the curves show the trend (MPJPE is
/// heavy-tailed: one lost step can put an iteration's mean metres off).
pub(crate) fn smoothed(points: &[(f64, f64)], window: usize) -> Vec<(f64, f64)> {
    (0..points.len())
        .map(|i| {
            let lo = i.saturating_sub(window - 1);
            let y = quantile(points[lo..=i].iter().map(|p| p.1), 0.5).unwrap_or(f64::NAN);
            (points[i].0, y)
        })
        .collect()
}

/// Draws `curves.png` and `curves.svg` from the metrics rows.
///
/// # Errors
/// A figure that cannot be written.
pub fn write_training_curves(dir: &Path, rows: &[String], name: &str) -> Result<(), TrainError> {
    let points = curve_points(rows);
    if points.is_empty() {
        return Ok(());
    }
    let series = |k: usize| -> Vec<(f64, f64)> { points.iter().map(|p| (p[0], p[k])).collect() };
    let window = 10;
    let panel = |title: &str, y: &str, k: usize, cap: Option<f64>| CurvePanel {
        title: title.into(),
        x_title: "env steps".into(),
        y_title: y.into(),
        curves: vec![
            Curve { name: format!("{name} (per iteration)"), points: series(k), band: Vec::new() },
            Curve {
                name: format!("{name} (median of {window})"),
                points: smoothed(&series(k), window),
                band: Vec::new(),
            },
        ],
        y_cap: cap,
    };
    // The MPJPE axis stops at twice the 95th percentile, so rare outliers do not flatten the
    // curve (they are still in metrics.csv).
    let mpjpe_cap = quantile(points.iter().map(|p| p[1]), 0.95).map(|q| 2.0 * q);
    write_curves(
        dir,
        "curves",
        &[
            panel("Target MPJPE", "MPJPE (mm)", 1, mpjpe_cap),
            panel("Success rate (MPJPE <= 200 mm)", "success rate", 2, Some(1.0)),
        ],
    )?;
    Ok(())
}

/// Draws a run folder's `curves.png` and `curves.svg` again from its `metrics.csv` (the
/// folder's name names the curves, as the run's own drawing does): a figure drawn by an
/// older version is redrawn without training.
///
/// # Errors
/// A folder without a readable `metrics.csv`, or a figure that cannot be written.
pub fn redraw_training_curves(dir: &Path) -> Result<(), TrainError> {
    let path = dir.join("metrics.csv");
    if !path.exists() {
        return Err(TrainError::Contents {
            path: path.display().to_string(),
            problem: "no such file (a run folder holds its metrics.csv)".into(),
        });
    }
    let rows = kept_rows(&path, u64::MAX)?;
    let name = dir
        .canonicalize()
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "run".to_owned());
    write_training_curves(dir, &rows, &name)
}

/// Runs (or resumes) a training run; `on_iteration` sees every iteration's metrics.
///
/// # Errors
/// A run directory that already holds a run (without `resume`), checkpoint and file errors,
/// env errors and non-finite losses (the newest checkpoint is then left as it was).
pub fn train(
    config: TrainConfig,
    scene: Arc<Scene>,
    options: &RunOptions,
    mut on_iteration: impl FnMut(&IterationMetrics),
) -> Result<RunSummary, TrainError> {
    train_until(config, scene, options, |m| {
        on_iteration(m);
        ControlFlow::Continue(())
    })
}

/// [`train`], with `on_iteration` able to stop the run after any iteration
/// ([`ControlFlow::Break`]): that iteration is checkpointed, as the last of an invocation is,
/// so the run continues from it with `resume` (what a Ctrl-C in Python does).
///
/// # Errors
/// As [`train`].
pub fn train_until(
    config: TrainConfig,
    scene: Arc<Scene>,
    options: &RunOptions,
    mut on_iteration: impl FnMut(&IterationMetrics) -> ControlFlow<()>,
) -> Result<RunSummary, TrainError> {
    let started = Instant::now();
    let out = &options.out;
    let metrics_path = out.join("metrics.csv");
    if !options.resume && metrics_path.exists() {
        return Err(TrainError::RunExists { path: out.display().to_string() });
    }
    fs::create_dir_all(out).map_err(io(out))?;
    let mut trainer = Trainer::new(config.clone(), scene)?;
    if options.resume {
        checkpoint::resume(out, &mut trainer)?;
    }
    let resolved = toml::to_string(&config).map_err(|e| TrainError::Checkpoint(e.to_string()))?;
    checkpoint::write_atomically(&out.join("config.toml"), resolved.as_bytes())?;
    checkpoint::write_atomically(
        &out.join("command.txt"),
        format!("{}\n", options.command).as_bytes(),
    )?;
    let mut rows = kept_rows(&metrics_path, trainer.iteration())?;
    checkpoint::write_atomically(&metrics_path, (rows.join("\n") + "\n").as_bytes())?;
    let mut metrics =
        fs::OpenOptions::new().append(true).open(&metrics_path).map_err(io(&metrics_path))?;
    let name =
        out.file_name().map_or_else(|| "run".to_owned(), |n| n.to_string_lossy().into_owned());
    let mut done_here = 0u64;
    while !trainer.finished() && options.max_iterations.is_none_or(|m| done_here < m) {
        let m = trainer.iterate()?;
        let row = m.csv_row();
        writeln!(metrics, "{row}").map_err(io(&metrics_path))?;
        metrics.flush().map_err(io(&metrics_path))?;
        rows.push(row);
        let stop = on_iteration(&m).is_break();
        done_here += 1;
        let due = trainer.iteration() % config.checkpoint_every as u64 == 0;
        let last =
            stop || trainer.finished() || options.max_iterations.is_some_and(|x| done_here >= x);
        if due || last {
            checkpoint::save(out, &trainer, KEEP_CHECKPOINTS)?;
        }
        if due && !last {
            write_training_curves(out, &rows, &name)?;
        }
        if stop {
            break;
        }
    }
    // Once more at the end of every invocation (a resumed finished run redraws them too).
    write_training_curves(out, &rows, &name)?;
    let points = curve_points(&rows);
    let tail: Vec<&[f64; 5]> = points.iter().rev().take(10).collect();
    let mean = |k: usize| {
        let v: Vec<f64> = tail.iter().map(|p| p[k]).filter(|x| x.is_finite()).collect();
        if v.is_empty() { f32::NAN } else { (v.iter().sum::<f64>() / v.len() as f64) as f32 }
    };
    let summary = RunSummary {
        env: config.env.version.id().to_owned(),
        env_steps: trainer.env_steps(),
        iterations: trainer.iteration(),
        finished: trainer.finished(),
        seed: config.seed,
        wall_time_s: started.elapsed().as_secs_f64(),
        total_train_time_s: points.iter().map(|p| p[3] + p[4]).sum(),
        threads: config.threads,
        machine: machine(),
        binary_commit: BUILD_COMMIT.to_owned(),
        final_mpjpe_mm: mean(1),
        final_success_rate: mean(2),
    };
    let json = serde_json::to_string_pretty(&summary)
        .map_err(|e| TrainError::Checkpoint(e.to_string()))?;
    checkpoint::write_atomically(&out.join("summary.json"), json.as_bytes())?;
    Ok(summary)
}
