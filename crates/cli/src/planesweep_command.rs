//! `activepose train-planesweep`: train PlaneSweepPose's depth networks (the learned
//! fixed-camera baseline) on the detector model's 2D poses of fixed cameras.

use activepose_train::TrainError;
use activepose_train::planesweep::{PlanesweepConfig, PlanesweepOptions, train_planesweep};

use crate::flags;

/// Train PlaneSweepPose's depth networks (the learned fixed-camera baseline).
///
/// Train PlaneSweepPose (Lin and Lee, CVPR 2021): its person- and joint-level 1D
/// convolutional depth networks, on the plane-sweep scores of 2D poses that the simulator's
/// detector model makes for fixed cameras. Writes `model.json` (read by `activepose eval`'s
/// `fixed_planesweep` method), `metrics.csv` (training and held-out depth errors, held-out
/// MPJPE beside the sweep's peaks and the DLT), `config.toml`, `summary.json` and a
/// checkpoint; run the same command again to continue a stopped run (only `epochs` may
/// change). Configs: `configs/planesweep/`. Needs a build with the `planesweep` feature
/// (`cargo build --release -p activepose-cli --features planesweep`: burn's autodiff).
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub paths: flags::ConfigAndOut,
    /// Stop after this many epochs of this invocation (checkpointed).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Print nothing but the final line.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the command.
///
/// # Errors
/// A bad config or a folder holding another config's run (exit 2), or a failure while
/// training (exit 1, the last checkpoint intact).
pub fn run(args: &Args) -> anyhow::Result<()> {
    let config = flags::config(&args.paths.config, PlanesweepConfig::from_toml)?;
    if let Some(0) = args.epochs {
        return Err(flags::out_of_range("epochs", 0, ">= 1").into());
    }
    let scene = flags::config_scene(&args.paths.config, &config.scene)?;
    let command = flags::command_line();
    let options =
        PlanesweepOptions { out: args.paths.out.clone(), max_epochs: args.epochs, command };
    let total = config.epochs;
    let mm = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.1}"));
    let summary = train_planesweep(&config, scene, &options, |m| {
        if !args.quiet {
            // The rest of the epoch's measurements go to metrics.csv.
            eprintln!(
                "epoch {}/{total}: loss {:.3} / {:.3} m (person / joint); held-out MPJPE {} mm (DLT {}); {:.0} s",
                m.epoch,
                m.train_person_m,
                m.train_joint_m,
                mm(m.held_out_mpjpe_mm),
                mm(m.dlt_mpjpe_mm),
                m.wall_time_s
            );
        }
    })
    .map_err(|e| {
        let users = matches!(e, TrainError::Checkpoint(_));
        flags::training_error(e, users, &args.paths.out, &args.paths.config)
    })?;
    println!(
        "{} of {total} epochs ({}) on {} samples, {} held out: files in {}",
        summary.epochs,
        if summary.finished { "finished" } else { "resumable" },
        summary.training_samples,
        summary.held_out_samples,
        args.paths.out.display()
    );
    Ok(())
}
