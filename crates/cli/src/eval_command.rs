//! `activepose eval`: run a sweep from a config file and write its tables.

use std::path::PathBuf;

use activepose_eval::output::{SweepFiles, write_sweep};
use activepose_eval::{
    EpisodeRow, EvalConfig, EvalError, PolicyLoader, best_and_worst, record_episode,
    recording_name, run_sweep,
};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use crate::input::InputError;

/// Run every method x scene x team x people x seed of a sweep (episodes in parallel) and write
/// `episodes.csv`, `summary.csv`, `summary.md`, `histograms.csv`, the figures (PNG and SVG),
/// the resolved `config.toml` and the `command.txt` that made them into the output folder.
/// Configs: `configs/eval/`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The sweep (TOML; see `configs/eval/` and the `activepose_eval::EvalConfig` docs).
    #[arg(long)]
    pub config: PathBuf,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// How learned methods choose their actions: `greedy` (the most likely choice per
    /// component) or `sampled` (from the policy's distribution, seeded per episode).
    #[arg(long, value_enum, default_value_t = LearnedActions::Greedy)]
    pub learned_actions: LearnedActions,
    /// Keep recordings of each method's N best and N worst episodes (by target MPJPE; an
    /// episode that never reconstructed a joint is the worst): they are run again, recorded
    /// and written to `OUT/recordings/<method>-<best|worst>-<scene>-<team>-<people>h-seed<S>.json`
    /// (docs/recording.md), for `activepose view`.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub keep_recordings: usize,
}

/// `--learned-actions` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LearnedActions {
    /// The most likely choice per action component.
    Greedy,
    /// Sampled from the policy's distribution.
    Sampled,
}

/// Per scene and team, each method's MPJPE and success rate, each the mean over the sweep's
/// crowd sizes of the per-setting means (the full tables are in summary.md).
fn brief_table(summary: &[activepose_eval::SummaryRow], config: &EvalConfig) -> String {
    let mut out = String::new();
    let mut scenes: Vec<&str> = summary.iter().map(|s| s.scene.as_str()).collect();
    scenes.dedup();
    let width = config
        .methods
        .iter()
        .map(|m| m.name().len())
        .max()
        .unwrap_or(6)
        .max(6);
    for scene in scenes {
        for team in config.teams() {
            out.push_str(&format!(
                "{scene}, {} cameras, mean over {:?} people:\n  {:<width$}  MPJPE (mm)  success (200 mm)\n",
                team.label(),
                config.humans,
                "method"
            ));
            for method in &config.methods {
                let rows: Vec<_> = summary
                    .iter()
                    .filter(|s| s.scene == scene && s.team == team && s.method == *method)
                    .collect();
                let mean = |f: fn(&activepose_eval::SummaryRow) -> f64| {
                    let v: Vec<f64> = rows
                        .iter()
                        .map(|r| f(r))
                        .filter(|x| x.is_finite())
                        .collect();
                    v.iter().sum::<f64>() / v.len().max(1) as f64
                };
                out.push_str(&format!(
                    "  {:<width$}  {:>10.1}  {:>16.3}\n",
                    method.name(),
                    mean(|r| r.mpjpe_mm.0),
                    mean(|r| r.success_rate_200mm.0)
                ));
            }
        }
    }
    out
}

/// Runs the command.
///
/// # Errors
/// A bad config (exit 2) or a failure writing the outputs.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let name = args.config.display().to_string();
    let text = activepose_formats::read_text(&args.config)?;
    let config = EvalConfig::from_toml(&text, &name).map_err(|e| InputError {
        location: name.clone(),
        message: e.to_string(),
    })?;
    let total = config.episode_count();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} episodes, {elapsed} elapsed, eta {eta}")
            .expect("valid template"),
    );
    // Learned methods load checkpoints (paths relative to the working folder).
    let loader = activepose_train::policy::CheckpointLoader {
        choice: match args.learned_actions {
            LearnedActions::Greedy => activepose_train::policy::ActionChoice::Greedy,
            LearnedActions::Sampled => activepose_train::policy::ActionChoice::Sampled,
        },
    };
    let rows = run_sweep(&config, Some(&loader), |_| bar.inc(1)).map_err(|e| match e {
        // A failure while episodes run is the program's, not the config's (exit 1).
        EvalError::Env(_) => anyhow::Error::new(e).context(format!("running {name}")),
        _ => InputError {
            location: name.clone(),
            message: e.to_string(),
        }
        .into(),
    })?;
    bar.finish_and_clear();
    // The program as `activepose`, not the path it ran from, so the line reads the same on
    // every machine.
    let command = std::iter::once("activepose".to_owned())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let SweepFiles { summary, figures } = write_sweep(&args.out, &name, &command, &config, &rows)?;
    let kept = keep_recordings(args, &config, &loader, &rows, &command)?;
    print!("{}", brief_table(&summary, &config));
    println!(
        "{} episodes and {} figures written to {}",
        rows.len(),
        figures.len(),
        args.out.display()
    );
    if kept > 0 {
        println!(
            "{kept} recordings written to {} (view one with `activepose view FILE`)",
            args.out.join("recordings").display()
        );
    }
    Ok(())
}

/// Runs each method's `--keep-recordings` best and worst episodes again with a recorder and
/// writes their recordings; returns how many.
fn keep_recordings(
    args: &Args,
    config: &EvalConfig,
    loader: &dyn PolicyLoader,
    rows: &[EpisodeRow],
    command: &str,
) -> anyhow::Result<usize> {
    let chosen = best_and_worst(rows, args.keep_recordings);
    if chosen.is_empty() {
        return Ok(0);
    }
    let folder = args.out.join("recordings");
    std::fs::create_dir_all(&folder).with_context(|| format!("creating {}", folder.display()))?;
    for (rank, row) in &chosen {
        let recording = record_episode(config, Some(loader), row, command)
            .with_context(|| format!("running {} seed {} again", row.method.name(), row.seed))?;
        let path = folder.join(format!("{}.json", recording_name(*rank, row)));
        crate::output::write_atomically(&path, recording.to_json()?)?;
    }
    Ok(chosen.len())
}
