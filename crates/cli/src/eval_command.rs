//! `activepose eval`: run a sweep from a config file and write its tables.

use std::path::PathBuf;

use activepose_eval::plots::write_figures;
use activepose_eval::{
    EvalConfig, EvalError, episodes_csv, histograms_csv, pooled_behaviour, run_sweep, summarize,
    summary_csv, summary_markdown,
};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use crate::input::InputError;
use crate::output::write_atomically;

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
}

/// Runs the command.
///
/// # Errors
/// A bad config (exit 2) or a failure writing the outputs.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let name = args.config.display().to_string();
    let text = std::fs::read_to_string(&args.config).map_err(|e| InputError {
        location: name.clone(),
        message: format!("cannot read the file: {e}"),
    })?;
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
    let rows = run_sweep(&config, None, |_| bar.inc(1)).map_err(|e| match e {
        // A failure while episodes run is the program's, not the config's (exit 1).
        EvalError::Env(_) => anyhow::Error::new(e).context(format!("running {name}")),
        _ => InputError {
            location: name.clone(),
            message: e.to_string(),
        }
        .into(),
    })?;
    bar.finish_and_clear();
    let summary = summarize(&rows);
    let pooled = pooled_behaviour(&rows);
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    // The program as `activepose`, not the path it ran from, so the line reads the same on
    // every machine.
    let command = std::iter::once("activepose".to_owned())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let files = [
        ("episodes.csv", episodes_csv(&rows)),
        ("summary.csv", summary_csv(&summary)),
        (
            "summary.md",
            format!(
                "# Evaluation: {name}\n\nMade by `{command}`. Mean ± standard deviation over {} episodes of {} steps per setting (seeds {} to {}).\n\n{}",
                config.episodes,
                config.steps,
                config.seed,
                config.seed + config.episodes as u64 - 1,
                summary_markdown(&summary, &pooled, &config)
            ),
        ),
        ("histograms.csv", histograms_csv(&pooled)),
        ("config.toml", toml::to_string(&config)?),
        ("command.txt", format!("{command}\n")),
    ];
    for (file, content) in files {
        write_atomically(&args.out.join(file), content)?;
    }
    let figures = write_figures(&args.out, &rows, &config)?;
    println!(
        "{} episodes and {} figures written to {}",
        rows.len(),
        figures.len(),
        args.out.display()
    );
    Ok(())
}
