//! The config of a PlaneSweepPose training run (`configs/planesweep/*.toml`) and the episodes
//! it simulates.

use activepose_geometry::named_fields;
use activepose_pose::planesweep::SweepConfig;
use serde::{Deserialize, Serialize};

use super::data::Episode;
use crate::TrainError;

/// First seed of the training episodes (plus `100_000 * seed`); the held-out episodes start at
/// [`HELD_OUT_SEEDS`]. Both are far from the evaluation seeds (0, 1, ...).
pub const TRAINING_SEEDS: u64 = 1_000_000;
/// First seed of the held-out episodes (plus `100_000 * seed`).
pub const HELD_OUT_SEEDS: u64 = 5_000_000;

/// A PlaneSweepPose training run, as written in `configs/planesweep/*.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanesweepConfig {
    /// Seed of the network's initialisation, the shuffling and the episodes.
    #[serde(default)]
    pub seed: u64,
    /// The scene (a built-in name or a TOML path).
    pub scene: String,
    /// Team sizes of the fixed cameras.
    pub cameras: Vec<usize>,
    /// Crowd sizes, target included (1..=7).
    pub humans: Vec<usize>,
    /// Training episodes per team and crowd size.
    pub episodes: usize,
    /// Held-out episodes per team and crowd size.
    pub held_out_episodes: usize,
    /// Steps per episode.
    pub steps: usize,
    /// Every this many steps is one sample step.
    pub sample_every: usize,
    /// Half-width of the jitter of the joint-level sweep's centre, metres.
    pub jitter_m: f64,
    /// The sweep (planes, depth ranges, score width).
    #[serde(default)]
    pub sweep: SweepConfig,
    /// The networks' sizes.
    #[serde(default)]
    pub network: NetworkShape,
    /// Passes over the training samples.
    pub epochs: usize,
    /// Samples per minibatch.
    pub batch: usize,
    /// Adam's learning rate.
    pub learning_rate: f64,
    /// Global gradient-norm clip.
    pub max_grad_norm: f32,
    /// Epochs between checkpoints.
    pub checkpoint_every: usize,
}

impl PlanesweepConfig {
    /// Parses and checks a config; `name` is used in messages.
    ///
    /// # Errors
    /// [`TrainError::Parse`] or [`TrainError::InvalidConfig`] naming the field.
    pub fn from_toml(text: &str, name: &str) -> Result<Self, TrainError> {
        let config: Self = crate::config::parse_toml(text, name)?;
        config.validate(name)?;
        Ok(config)
    }

    /// Checks every field's range.
    ///
    /// # Errors
    /// [`TrainError::InvalidConfig`] naming the first field out of range.
    pub fn validate(&self, name: &str) -> Result<(), TrainError> {
        let fail = |field: &str, value: String, allowed: &str| TrainError::InvalidConfig {
            source_name: name.to_owned(),
            field: field.to_owned(),
            value,
            allowed: allowed.to_owned(),
        };
        let max_cameras = activepose_sim::world::MAX_CAMERAS;
        if self.cameras.is_empty() || self.cameras.iter().any(|c| !(2..=max_cameras).contains(c)) {
            return Err(fail(
                "cameras",
                format!("{:?}", self.cameras),
                "at least one, each 2..=32",
            ));
        }
        if self.humans.is_empty() || self.humans.iter().any(|h| !(1..=7).contains(h)) {
            return Err(fail("humans", format!("{:?}", self.humans), "at least one, each 1..=7"));
        }
        let positive = named_fields!(self; episodes, held_out_episodes, steps, sample_every,
            epochs, batch, checkpoint_every)
        .into_iter()
        .chain(named_fields!(self.network => "network."; channels, layers));
        if let Some((field, value)) = positive.into_iter().find(|(_, v)| *v == 0) {
            return Err(fail(field, value.to_string(), ">= 1"));
        }
        if self.episodes >= 100_000 || self.held_out_episodes >= 100_000 {
            return Err(fail("episodes", self.episodes.to_string(), "< 100000 (seed blocks)"));
        }
        if self.network.kernel.is_multiple_of(2) {
            return Err(fail("network.kernel", self.network.kernel.to_string(), "odd"));
        }
        if !(self.jitter_m >= 0.0 && self.jitter_m < 0.5 * self.sweep.fine_range_m) {
            return Err(fail(
                "jitter_m",
                self.jitter_m.to_string(),
                "[0, half of sweep.fine_range_m)",
            ));
        }
        if !(self.learning_rate > 0.0 && self.learning_rate < 1.0) {
            return Err(fail("learning_rate", self.learning_rate.to_string(), "(0, 1)"));
        }
        if self.max_grad_norm.is_nan() || self.max_grad_norm <= 0.0 {
            return Err(fail("max_grad_norm", self.max_grad_norm.to_string(), "> 0"));
        }
        self.sweep.validate().map_err(|e| fail("sweep", e.to_string(), "a valid sweep"))
    }

    /// The training (or held-out) episodes: every team size, crowd size and episode index.
    pub fn episodes(&self, held_out: bool) -> Vec<Episode> {
        let (first, count) = if held_out {
            (HELD_OUT_SEEDS, self.held_out_episodes)
        } else {
            (TRAINING_SEEDS, self.episodes)
        };
        let mut seed = first + 100_000 * self.seed;
        let mut out = Vec::new();
        for &cameras in &self.cameras {
            for &humans in &self.humans {
                for _ in 0..count {
                    out.push(Episode { cameras, humans, seed });
                    seed += 1;
                }
            }
        }
        out
    }
}

/// The networks' sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkShape {
    /// Channels of every hidden layer.
    pub channels: usize,
    /// Convolutions per network (the last one gives the logits), at least 1.
    pub layers: usize,
    /// Kernel width in planes (odd).
    pub kernel: usize,
}

impl Default for NetworkShape {
    fn default() -> Self {
        Self { channels: 16, layers: 3, kernel: 5 }
    }
}
