//! Training PlaneSweepPose's depth networks (`activepose train-planesweep`): the paper's
//! learned fixed-camera baseline (J. Lin and G. H. Lee, CVPR 2021), on 2D poses the
//! simulator's detector model makes for fixed cameras.
//!
//! A run: simulate the training and held-out episodes (fixed cameras in the scene's formation,
//! every team size and crowd size of the config; seeds of their own, never the evaluation
//! seeds), turn every `sample_every`-th step into one sample per reference view ([`data`]),
//! then train both networks (`network`, feature `planesweep`) with Adam on the L1 error of their depths in metres
//! (person level: the swept joints' mean true depth; joint level: each joint's, on planes
//! centred on the person's true depth moved by a jitter), in epochs of shuffled minibatches.
//! After every epoch the held-out samples' depth errors and the held-out steps' 3D MPJPE are
//! measured against the sweep's peaks and the DLT. A checkpoint (model, optimizer moments,
//! metrics) is written atomically every `checkpoint_every` epochs and at the end, and a run
//! continues from it bit for bit; the trained model is `model.json`
//! (`activepose-planesweep/1`), its learning curves `curves.png`.

pub mod config;
pub mod data;
#[cfg(feature = "planesweep")]
pub mod network;
// Only the training loop writes records; without it only `EpochMetrics` is read.
#[cfg_attr(not(feature = "planesweep"), allow(dead_code))]
mod record;
#[cfg(feature = "planesweep")]
mod training;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

#[cfg(not(feature = "planesweep"))]
use crate::TrainError;
pub use config::{HELD_OUT_SEEDS, NetworkShape, PlanesweepConfig, TRAINING_SEEDS};
pub use record::EpochMetrics;

/// What a finished (or stopped) run reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanesweepSummary {
    /// Epochs done.
    pub epochs: usize,
    /// Whether every epoch of the config is done.
    pub finished: bool,
    /// Training samples (reference views).
    pub training_samples: usize,
    /// Held-out samples (reference views).
    pub held_out_samples: usize,
    /// Held-out steps scored in 3D.
    pub held_out_steps: usize,
    /// The last epoch's metrics.
    pub last: Option<EpochMetrics>,
    /// The command that made the run.
    pub command: String,
}

/// Where a run writes and how far it goes.
#[derive(Debug, Clone)]
pub struct PlanesweepOptions {
    /// The run's folder (created; a run already there is continued when its config matches).
    pub out: PathBuf,
    /// Stop after this many epochs of this invocation (checkpointed).
    pub max_epochs: Option<usize>,
    /// The command line, recorded in the summary.
    pub command: String,
}

#[cfg(feature = "planesweep")]
pub use training::train_planesweep;

/// Without the feature `planesweep` there is no training: burn's autodiff, which trains these
/// networks, is not in the build. Evaluating a trained model (`model.json`) needs no feature.
///
/// # Errors
/// Always [`TrainError::Unavailable`], naming the feature.
#[cfg(not(feature = "planesweep"))]
pub fn train_planesweep(
    _config: &PlanesweepConfig,
    _scene: std::sync::Arc<activepose_sim::scene::Scene>,
    _options: &PlanesweepOptions,
    _progress: impl FnMut(&EpochMetrics),
) -> Result<PlanesweepSummary, TrainError> {
    Err(TrainError::Unavailable(
        "this build trains no PlaneSweepPose networks: build with `--features planesweep`".into(),
    ))
}
