//! `activepose eval`: run a sweep from a config file and write its tables.

use activepose_eval::output::{SweepFiles, write_sweep};
use activepose_eval::{
    EpisodeRow, EvalConfig, EvalError, PolicyLoader, best_and_worst, record_episode,
    recording_name, run_sweep,
};
use activepose_train::policy::ActionChoice;
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use crate::flags;
use crate::input::InputError;

/// Run a sweep of methods x scenes x team sizes x people x seeds into tables.
///
/// Runs every method x scene x team x people x seed of a sweep (episodes in parallel) and writes
/// `episodes.csv`, `summary.csv`, `summary.md`, `histograms.csv`, the figures (PNG and SVG),
/// the resolved `config.toml` and the `command.txt` that made them into the output folder.
/// Configs: `configs/eval/`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub paths: flags::ConfigAndOut,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// How learned methods choose their actions: `greedy` (the most likely choice per
    /// component) or `sampled` (from the policy's distribution, seeded per episode).
    #[arg(long, value_parser = crate::flags::serde_name::<ActionChoice>, default_value = "greedy")]
    pub learned_actions: ActionChoice,
    /// Keep recordings of each method's N best and N worst episodes (by target MPJPE; an
    /// episode that never reconstructed a joint is the worst): they are run again, recorded
    /// and written to `OUT/recordings/<method>-<best|worst>-<scene>-<team>-<people>h-seed<S>.json`
    /// (docs/recording.md), for `activepose view`.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub keep_recordings: usize,
}

/// Runs the command.
///
/// # Errors
/// A bad config (exit 2) or a failure writing the outputs.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let name = args.paths.config.display().to_string();
    let config = flags::config(&args.paths.config, EvalConfig::from_toml)?;
    let total = config.episode_count();
    let bar = if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(total as u64) };
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} episodes, {elapsed} elapsed, eta {eta}")
            .expect("valid template"),
    );
    // Learned methods load checkpoints (paths relative to the working folder).
    let loader = activepose_train::policy::CheckpointLoader { choice: args.learned_actions };
    let rows = run_sweep(&config, Some(&loader), |_| bar.inc(1)).map_err(|e| match e {
        // A failure while episodes run is the program's, not the config's (exit 1).
        EvalError::Env(_) => anyhow::Error::new(e).context(format!("running {name}")),
        _ => InputError { location: name.clone(), message: e.to_string() }.into(),
    })?;
    bar.finish_and_clear();
    let command = flags::command_line();
    let SweepFiles { summary, figures } =
        write_sweep(&args.paths.out, &name, &command, &config, &rows)?;
    let kept = keep_recordings(args, &config, &loader, &rows, &command)?;
    print!("{}", activepose_eval::console_table(&summary, &config));
    println!(
        "{} episodes and {} figures written to {}",
        rows.len(),
        figures.len(),
        args.paths.out.display()
    );
    if kept > 0 {
        println!(
            "{kept} recordings written to {} (view one with `activepose view FILE`)",
            args.paths.out.join("recordings").display()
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
    let folder = args.paths.out.join("recordings");
    std::fs::create_dir_all(&folder).with_context(|| format!("creating {}", folder.display()))?;
    for (rank, row) in &chosen {
        let recording = record_episode(config, Some(loader), row, command)
            .with_context(|| format!("running {} seed {} again", row.method.name(), row.seed))?;
        let path = folder.join(format!("{}.json", recording_name(*rank, row)));
        crate::output::write_atomically(&path, recording.to_json()?)?;
    }
    Ok(chosen.len())
}
