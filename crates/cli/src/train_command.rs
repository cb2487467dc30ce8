//! `activepose train`: train the camera policy (MAPPO with CTCR and WDL) from a config.

use activepose_train::TrainError;
use activepose_train::config::TrainConfig;
use activepose_train::run::{RunOptions, train};
use indicatif::{ProgressBar, ProgressStyle};

use crate::flags;

/// Train the camera policy (MAPPO with CTCR and world-dynamics learning) from a config.
///
/// Train the shared camera policy with MAPPO (rewards: team, CTCR or shaped; with or without
/// the world-dynamics heads) and write metrics.csv, training curves, checkpoints and the
/// resolved config into the output folder. Configs: `configs/train/`. A run can be stopped at
/// any time (Ctrl-C) and continued with `--resume`; it then ends as an uninterrupted run
/// would.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub paths: flags::ConfigAndOut,
    /// Continue the run in `--out` from its newest whole checkpoint (a torn one is passed over
    /// for the one before it, saying so on stderr).
    #[arg(long)]
    pub resume: bool,
    /// Stop after this many iterations of this invocation (checkpointed; continue with
    /// `--resume`).
    #[arg(long)]
    pub iterations: Option<u64>,
    /// Train with this seed instead of the config's `seed` (how one config gives several
    /// training seeds; the run's resolved `config.toml` records it). A resumed run must be
    /// given the same seed it started with.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Hide the progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the command.
///
/// # Errors
/// A bad config (exit 2), a run folder that already holds a run (exit 2), or a failure while
/// training (exit 1, the newest checkpoint intact).
pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut config = flags::config(&args.paths.config, TrainConfig::from_toml)?;
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(0) = args.iterations {
        return Err(flags::out_of_range("iterations", 0, ">= 1").into());
    }
    let scene = flags::config_scene(&args.paths.config, &config.scene)?;
    if config.threads > 0 {
        // Rollouts and the split minibatch run on rayon's global pool.
        let _ = rayon::ThreadPoolBuilder::new().num_threads(config.threads).build_global();
    }
    let command = flags::command_line();
    let total = config.iterations();
    let bar =
        if args.quiet { ProgressBar::hidden() } else { ProgressBar::new(config.total_env_steps) };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} steps, {msg}, {elapsed} elapsed, {eta} left",
        )
        .expect("valid template"),
    );
    let options = RunOptions {
        out: args.paths.out.clone(),
        resume: args.resume,
        command,
        max_iterations: args.iterations,
    };
    let result = train(config, scene, &options, |m| {
        bar.set_position(m.env_steps);
        bar.set_message(format!(
            "iter {}/{total}, {:.0} env steps/s, return {:.2}, MPJPE {:.1} mm, success {:.2}",
            m.iteration, m.sps, m.episodic_return, m.mpjpe_mm, m.success_rate
        ));
    });
    bar.finish_and_clear();
    let summary = result.map_err(|e| {
        let users = matches!(e, TrainError::RunExists { .. })
            || (args.resume && matches!(e, TrainError::Checkpoint(_)));
        flags::training_error(e, users, &args.paths.out, &args.paths.config)
    })?;
    println!(
        "{} env steps in {} iterations ({}; {:.0} s this run): MPJPE {:.1} mm, success rate {:.3} over the last 10 iterations; files in {}",
        summary.env_steps,
        summary.iterations,
        if summary.finished { "finished" } else { "resumable" },
        summary.wall_time_s,
        summary.final_mpjpe_mm,
        summary.final_success_rate,
        args.paths.out.display()
    );
    Ok(())
}
