//! What a training run does (`configs/train/*.toml`): the environment, PPO's and WDL's
//! hyper-parameters (docs/paper.md, "Training", as defaults) and the run's length,
//! threads and checkpoints.

use activepose_env::{EnvConfig, RewardKind};
use activepose_geometry::named_fields;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::minibatch::LossCoefficients;
use crate::wdl_head::{PerHead, WdlHead};

/// PPO's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Parallel env instances (paper: 28). Instance `k` holds `1 + k mod 6` people.
    pub instances: usize,
    /// Steps per rollout fragment and training sequence (paper: 25).
    pub fragment_steps: usize,
    /// Sequences per minibatch (14 x 25 = the paper's 350 samples).
    pub minibatch_sequences: usize,
    /// Passes over each batch (paper: 16).
    pub epochs: usize,
    /// Discount (paper: 0.99).
    pub gamma: f32,
    /// GAE's lambda (paper: 1.0).
    pub gae_lambda: f32,
    /// The surrogate's clip (the authors' code: 0.3).
    pub clip: f32,
    /// The KL penalty's first coefficient (paper: 0.2).
    pub kl_initial: f32,
    /// The KL the adaptive coefficient aims at (paper: 0.01): x1.5 above twice this, x0.5 below
    /// half of it (RLlib's rule), after every iteration.
    pub kl_target: f32,
    /// Entropy bonus (paper: 0).
    pub entropy: f32,
    /// Value-loss coefficient (paper: 0.1).
    pub value_coefficient: f32,
    /// Value clip (paper: 1000).
    pub value_clip: f32,
    /// Global gradient-norm clip (paper: 50).
    pub max_grad_norm: f32,
    /// Learning-rate schedule: `[env_steps, rate]` points, linear in between, the last rate
    /// after the last point (paper: 5e-4 to 200k, 1e-4 to 400k, down to 5e-5 at 600k).
    pub learning_rate: Vec<[f64; 2]>,
    /// Adam's epsilon (PyTorch's 1e-8).
    pub adam_epsilon: f32,
    /// Normalise value targets by running statistics (MAPPO's ValueNorm); off in the paper's
    /// RLlib runs.
    pub value_normalization: bool,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            instances: 28,
            fragment_steps: 25,
            minibatch_sequences: 14,
            epochs: 16,
            gamma: 0.99,
            gae_lambda: 1.0,
            clip: 0.3,
            kl_initial: 0.2,
            kl_target: 0.01,
            entropy: 0.0,
            value_coefficient: 0.1,
            value_clip: 1000.0,
            max_grad_norm: 50.0,
            learning_rate: vec![
                [0.0, 5e-4],
                [200e3, 5e-4],
                [200e3, 1e-4],
                [400e3, 1e-4],
                [600e3, 5e-5],
            ],
            adam_epsilon: 1e-8,
            value_normalization: false,
        }
    }
}

/// World-dynamics learning: `lambda_WDL` and each head's coefficient (0 switches it off).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WdlConfig {
    /// `lambda_WDL` (paper table: 1.0; the authors' code used 5.0).
    pub lambda: f32,
    /// Own camera's next position given its action.
    pub own: f32,
    /// Teammates' next positions.
    pub peers: f32,
    /// Team reward.
    pub reward: f32,
    /// The target's next position.
    pub target: f32,
    /// Pedestrians' next positions (paper: 0.1).
    pub pedestrians: f32,
}

impl Default for WdlConfig {
    fn default() -> Self {
        Self { lambda: 1.0, own: 1.0, peers: 1.0, reward: 1.0, target: 1.0, pedestrians: 0.1 }
    }
}

impl WdlConfig {
    /// Every head off (the MAPPO and MAPPO+CTCR baselines).
    pub fn off() -> Self {
        Self { lambda: 0.0, own: 0.0, peers: 0.0, reward: 0.0, target: 0.0, pedestrians: 0.0 }
    }

    /// `lambda * coefficient` per head.
    pub fn weights(&self) -> PerHead<f32> {
        PerHead::from_fn(|head| self.coefficient(head) * self.lambda)
    }

    /// A head's coefficient (before `lambda`).
    pub fn coefficient(&self, head: WdlHead) -> f32 {
        match head {
            WdlHead::Own => self.own,
            WdlHead::Peers => self.peers,
            WdlHead::Reward => self.reward,
            WdlHead::Target => self.target,
            WdlHead::Pedestrians => self.pedestrians,
        }
    }
}

/// A training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Seed of the network, the envs and the action sampling.
    pub seed: u64,
    /// Built-in scene name or path of a scene TOML.
    pub scene: String,
    /// Environment steps to train for (each step moves every camera once).
    pub total_env_steps: u64,
    /// Threads for rollouts and updates (0: every core).
    pub threads: usize,
    /// A checkpoint every this many iterations (and at the end).
    pub checkpoint_every: usize,
    /// Instance `k` holds `1 + k mod 6` people (the paper's mix); off: all hold `env`'s.
    pub mix_humans: bool,
    /// Start placements cycled over blocks of six instances: instance `k` starts its episodes
    /// with `placements[(k / 6) mod len]`, so every crowd size of the mix meets every
    /// placement. Empty: every instance uses `env.world.placement`.
    pub placements: Vec<activepose_sim::world::Placement>,
    /// Hidden width (paper: 128).
    pub hidden: usize,
    /// The environment (cameras, reward, action space, masking, triangulation, ...).
    pub env: EnvConfig,
    /// PPO.
    pub ppo: PpoConfig,
    /// World-dynamics learning.
    pub wdl: WdlConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        let mut env = EnvConfig::default();
        env.world.cameras = 3;
        env.reward = RewardKind::Ctcr;
        Self {
            seed: 0,
            scene: "blank".into(),
            total_env_steps: 700_000,
            threads: 2,
            checkpoint_every: 20,
            mix_humans: true,
            placements: Vec::new(),
            hidden: 128,
            env,
            ppo: PpoConfig::default(),
            wdl: WdlConfig::default(),
        }
    }
}

/// `text` parsed as a `T` ([`TrainError::Parse`], with the field's path, naming `source_name`
/// when it does not parse); the config types' `from_toml` then check their ranges.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    source_name: &str,
) -> Result<T, TrainError> {
    toml::from_str(text)
        .map_err(|e| TrainError::Parse { source_name: source_name.into(), message: e.to_string() })
}

impl TrainConfig {
    /// A config from TOML text (`source_name` names it in errors), validated.
    ///
    /// # Errors
    /// [`TrainError::Parse`] (with the field's path) and [`TrainError::InvalidConfig`].
    pub fn from_toml(text: &str, source_name: &str) -> Result<Self, TrainError> {
        let config: Self = parse_toml(text, source_name)?;
        config.validate(source_name)?;
        Ok(config)
    }

    /// Env steps per iteration (`instances x fragment_steps`).
    pub fn steps_per_iteration(&self) -> u64 {
        (self.ppo.instances * self.ppo.fragment_steps) as u64
    }

    /// Iterations the run takes (the last one may pass `total_env_steps`).
    pub fn iterations(&self) -> u64 {
        self.total_env_steps.div_ceil(self.steps_per_iteration())
    }

    /// The loss coefficients with the KL penalty's coefficient `kl`.
    pub fn coefficients(&self, kl: f32) -> LossCoefficients {
        LossCoefficients {
            clip: self.ppo.clip,
            kl,
            value: self.ppo.value_coefficient,
            value_clip: self.ppo.value_clip,
            entropy: self.ppo.entropy,
            wdl: self.wdl.weights(),
        }
    }

    /// The learning rate after `env_steps` steps.
    pub fn learning_rate(&self, env_steps: u64) -> f64 {
        piecewise(&self.ppo.learning_rate, env_steps as f64)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`TrainError::InvalidConfig`] naming the first bad field, its value and the allowed
    /// range.
    pub fn validate(&self, source_name: &str) -> Result<(), TrainError> {
        let fail = |field: &str, value: String, allowed: &str| TrainError::InvalidConfig {
            source_name: source_name.into(),
            field: field.into(),
            value,
            allowed: allowed.into(),
        };
        let p = &self.ppo;
        let at_least_one = [("total_env_steps", self.total_env_steps as usize)]
            .into_iter()
            .chain(named_fields!(self; checkpoint_every, hidden))
            .chain(
                named_fields!(p => "ppo."; instances, fragment_steps, minibatch_sequences, epochs),
            );
        if let Some((field, value)) = at_least_one.into_iter().find(|(_, v)| *v == 0) {
            return Err(fail(field, value.to_string(), ">= 1"));
        }
        let sequences = p.instances * self.env.world.cameras;
        if p.minibatch_sequences > sequences {
            return Err(fail(
                "ppo.minibatch_sequences",
                p.minibatch_sequences.to_string(),
                &format!("1..={sequences} (instances x cameras sequences per batch)"),
            ));
        }
        let unit = named_fields!(p => "ppo."; gamma, gae_lambda);
        if let Some((field, v)) = unit.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
            return Err(fail(field, v.to_string(), "0..=1"));
        }
        if !(p.clip > 0.0 && p.clip < 1.0) {
            return Err(fail("ppo.clip", p.clip.to_string(), "(0, 1)"));
        }
        let non_negative = named_fields!(p => "ppo."; kl_initial, kl_target, entropy, value_coefficient)
            .into_iter()
            .chain(named_fields!(self.wdl => "wdl."; lambda, own, peers, reward, target, pedestrians));
        if let Some((field, v)) =
            non_negative.into_iter().find(|(_, v)| !(v.is_finite() && *v >= 0.0))
        {
            return Err(fail(field, v.to_string(), ">= 0 (finite)"));
        }
        let positive = named_fields!(p => "ppo."; value_clip, max_grad_norm, adam_epsilon);
        if let Some((field, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Err(fail(field, v.to_string(), "> 0 (finite)"));
        }
        if p.learning_rate.is_empty() {
            return Err(fail(
                "ppo.learning_rate",
                "[]".into(),
                "at least one [env_steps, rate] point",
            ));
        }
        for (i, [steps, rate]) in p.learning_rate.iter().enumerate() {
            if !(rate.is_finite() && *rate > 0.0 && *rate < 1.0) {
                return Err(fail(
                    &format!("ppo.learning_rate[{i}]"),
                    rate.to_string(),
                    "a rate in (0, 1)",
                ));
            }
            if i > 0 && *steps < p.learning_rate[i - 1][0] || *steps < 0.0 {
                return Err(fail(
                    &format!("ppo.learning_rate[{i}]"),
                    steps.to_string(),
                    "env steps >= 0, in non-decreasing order",
                ));
            }
        }
        if !(1..=activepose_sim::world::MAX_CAMERAS).contains(&self.env.world.cameras) {
            return Err(fail("env.world.cameras", self.env.world.cameras.to_string(), "1..=32"));
        }
        if self.env.max_cameras < self.env.world.cameras {
            return Err(fail(
                "env.max_cameras",
                self.env.max_cameras.to_string(),
                &format!(">= env.world.cameras ({})", self.env.world.cameras),
            ));
        }
        Ok(())
    }
}

/// A piecewise-linear schedule through `points` (`[x, y]`, x non-decreasing), constant
/// outside them; at a repeated `x` the later point wins from `x` on.
pub fn piecewise(points: &[[f64; 2]], x: f64) -> f64 {
    let Some(first) = points.first() else {
        return f64::NAN;
    };
    if x < first[0] {
        return first[1];
    }
    for pair in points.windows(2) {
        let ([x0, y0], [x1, y1]) = (pair[0], pair[1]);
        if x >= x0 && x < x1 {
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
        }
    }
    points[points.len() - 1][1]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Training runs on crowd_pose_v6 and keeps the safe distances by default: the env masks
    /// and enforces every action of the collector's envs (the env's tests check that no
    /// camera then moves inside a safe distance).
    #[test]
    fn training_keeps_the_safe_distance_by_default() {
        let c = TrainConfig::default();
        assert!(c.env.action_masking);
        assert_eq!(c.env.version, activepose_env::EnvVersion::CrowdPoseV6);
        let parsed: TrainConfig = toml::from_str("seed = 1").unwrap();
        assert!(parsed.env.action_masking, "a config that says nothing masks");
    }

    #[test]
    fn the_learning_rate_follows_spec() {
        let c = TrainConfig::default();
        assert_eq!(c.learning_rate(0), 5e-4);
        assert_eq!(c.learning_rate(199_999), 5e-4);
        assert_eq!(c.learning_rate(200_000), 1e-4);
        assert!((c.learning_rate(500_000) - 7.5e-5).abs() < 1e-12);
        assert_eq!(c.learning_rate(600_000), 5e-5);
        assert_eq!(c.learning_rate(900_000), 5e-5);
    }

    #[test]
    fn bad_fields_are_named_with_their_range() {
        let err = TrainConfig::from_toml("[ppo]\nclip = 1.5\n", "x.toml").unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("x.toml")
                && text.contains("ppo.clip")
                && text.contains("1.5")
                && text.contains("(0, 1)"),
            "{text}"
        );
        let err =
            TrainConfig::from_toml("[ppo]\nminibatch_sequences = 200\n", "x.toml").unwrap_err();
        assert!(err.to_string().contains("1..=84"), "{err}");
        let err = TrainConfig::from_toml("[ppo]\nclipp = 0.2\n", "x.toml").unwrap_err();
        assert!(err.to_string().contains("clipp"), "{err}");
        let err =
            TrainConfig::from_toml("[ppo]\nlearning_rate = [[0, 1e-3], [10, 2.0]]\n", "x.toml")
                .unwrap_err();
        assert!(err.to_string().contains("ppo.learning_rate[1]"), "{err}");
        assert!(TrainConfig::from_toml("", "x.toml").is_ok());
    }
}
