//! The MAPPO trainer of activepose: camera agents sharing one recurrent policy with a
//! centralised critic, paid by CTCR (or the team or shaped reward), with the five
//! world-dynamics (WDL) auxiliary losses, differentiated by hand on the CPU.
//!
//! Read in the paper's order: [`config`] (the TOML config, docs/paper.md's values as defaults),
//! [`shape`] (the network's sizes), [`params`] (its parameters: names, shapes, values, the
//! burnpack file of [`burnpack`]), [`net_kernel`] (encoder, LSTM, target MDN, actor, critic,
//! WDL heads and every loss, forward and backward by hand, with [`lstm_kernel`],
//! [`mdn_kernel`] and [`products`]), [`mdn`] (an MDN's prediction), [`learner`] (the network behind a
//! small interface: act, step, save, load; global-norm clipping), [`adam`] (Adam with its moments kept out of the subnormal range), [`rollout`] (sequences from the vector env), [`gae`], [`trainer`] (the
//! loop), [`checkpoint`] (atomic save and resume), [`run`] (a run's directory: metrics,
//! plots, checkpoints), [`policy`] (a checkpoint as a `baselines::Policy`), [`fixtures`] (a synthetic minibatch, the
//! tests' and benchmarks' input); [`planesweep`] trains PlaneSweepPose's depth networks, the
//! learned fixed-camera baseline (feature `planesweep`).
//!
//! Features: `reference` builds `model` and `loss`, the network and its losses written a second
//! time with burn's tensor operations, which the tests compare the kernel's outputs and
//! gradients with (the crate's tests turn it on); `planesweep` builds PlaneSweepPose's
//! training on burn's autodiff. Without them the crate does not depend on burn.

pub mod adam;
pub mod burnpack;
pub mod checkpoint;
pub mod config;
pub mod fixtures;
#[cfg(feature = "reference")]
mod flex_kernel;
pub mod gae;
pub mod learner;
#[cfg(feature = "reference")]
pub mod loss;
pub mod lstm_kernel;
pub mod mdn;
pub mod mdn_kernel;
pub mod minibatch;
#[cfg(feature = "reference")]
pub mod model;
pub mod net_kernel;
pub mod params;
pub mod planesweep;
pub mod policy;
pub mod products;
pub mod rollout;
pub mod run;
pub mod seed_curves;
pub mod shape;
pub mod trainer;
pub mod wdl_head;

/// What can go wrong while training or loading a policy.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A config file that is not valid TOML or has unknown or mistyped fields.
    #[error("{source_name}: {message}")]
    Parse {
        /// The file.
        source_name: String,
        /// The parser's message (with the field's path).
        message: String,
    },
    /// A config field out of its range.
    #[error("{source_name}: field `{field}` = {value} is outside the allowed range {allowed}")]
    InvalidConfig {
        /// The file.
        source_name: String,
        /// The field's path.
        field: String,
        /// Its value.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The environment refused a setting or an action.
    #[error("environment: {0}")]
    Env(#[from] activepose_env::EnvError),
    /// A plane sweep that cannot run (views that do not fit each other).
    #[error("plane sweep: {0}")]
    Pose(#[from] activepose_pose::PoseError),
    /// A policy that cannot drive an env's team (its observation, state or action sizes differ).
    #[error("policy: {0}")]
    PolicyMismatch(String),
    /// A loss or the gradient norm became NaN or infinite.
    #[error("{what} is {value} (not finite); the last good checkpoint is kept")]
    NonFinite {
        /// The metric's name and iteration (e.g. `losses/value at iteration 12`).
        what: String,
        /// Its value.
        value: f32,
    },
    /// A burn record could not be written or read.
    #[error("record: {0}")]
    Record(String),
    /// What this build leaves out (a feature it was built without).
    #[error("{0}")]
    Unavailable(String),
    /// A checkpoint that does not fit, is missing, or is torn (a file missing, empty, or not
    /// as its `digest.json` records).
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// The run folder already holds a run.
    #[error("{path} already holds a run: continue it with --resume, or pick another folder")]
    RunExists {
        /// The folder.
        path: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// A file or folder that was read is not what it should be (a run folder without its
    /// metrics, a metrics file without a column, a method without runs).
    #[error("{path}: {problem}")]
    Contents {
        /// The file or folder.
        path: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A figure could not be drawn or written.
    #[error("{0}")]
    Plot(#[from] activepose_output::plot::PlotError),
}
