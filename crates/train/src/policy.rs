//! A checkpoint as a [`Policy`]: the shared network acting for every camera of a team, its
//! LSTM state carried through the episode, the env's action masks applied to its logits when
//! the env was trained with masking on; the most likely action (default, for evaluation) or a
//! sampled one.

use std::path::Path;

use activepose_baselines::Policy;
use activepose_baselines::PolicyLoader;
use activepose_env::CrowdPoseEnv;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::TrainError;
use crate::checkpoint::{PolicyInfo, locate, read_policy};
use crate::learner::{Learner, Network};
use crate::mdn::predict;
use crate::rollout::{MASKED_LOGIT, choose};
use crate::trainer::net_shape_for;

/// How a learned policy picks its actions (`greedy`, `sampled` by name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionChoice {
    /// The most likely choice per component (evaluation's default).
    #[default]
    Greedy,
    /// Sampled from the policy's distribution, seeded per episode.
    Sampled,
}

/// A trained camera policy.
#[derive(Debug)]
pub struct LearnedPolicy {
    name: String,
    learner: Learner,
    info: PolicyInfo,
    choice: ActionChoice,
    rng: ChaCha8Rng,
    h: Vec<f32>,
    c: Vec<f32>,
    first_step: bool,
    predictions: Vec<[f32; 2]>,
    /// `predictions` in the world frame, metres.
    predictions_m: Vec<[f32; 2]>,
}

impl LearnedPolicy {
    /// The policy of the checkpoint at `path` (a checkpoint directory, or a run directory
    /// whose newest whole checkpoint is used: [`crate::checkpoint::locate`]), named `name` in
    /// tables.
    ///
    /// # Errors
    /// No readable checkpoint there, or a torn one (naming the file).
    pub fn load(path: &Path, name: &str, choice: ActionChoice) -> Result<Self, TrainError> {
        let (learner, info) = read_policy(&locate(path)?)?;
        Ok(Self {
            name: name.to_owned(),
            learner,
            info,
            choice,
            rng: ChaCha8Rng::seed_from_u64(0),
            h: Vec::new(),
            c: Vec::new(),
            first_step: true,
            predictions: Vec::new(),
            predictions_m: Vec::new(),
        })
    }

    /// What the checkpoint was trained on.
    pub fn info(&self) -> &PolicyInfo {
        &self.info
    }

    /// Whether the policy can drive `env`'s team: the env version it was trained on, same
    /// observation, state and action sizes.
    ///
    /// # Errors
    /// A message naming the mismatch.
    pub fn check_fits(&self, env: &CrowdPoseEnv) -> Result<(), String> {
        let (trained, flown) = (self.info.env.version, env.config().version);
        if trained != flown {
            return Err(format!(
                "the policy was trained on {} but the env is {}: evaluate it with env_version = \"{}\"",
                trained.id(),
                flown.id(),
                trained.id()
            ));
        }
        self.check_sizes(env)
    }

    /// [`LearnedPolicy::check_fits`], but an env of another version that observes the same
    /// ([`activepose_env::EnvVersion::observes_like`]: a crowd_pose_v5 policy in crowd_pose_v6's
    /// world) fits too: what a policy does in the other version's world.
    ///
    /// # Errors
    /// As [`LearnedPolicy::check_fits`], for a version that observes differently.
    pub fn check_fits_observing(&self, env: &CrowdPoseEnv) -> Result<(), String> {
        let (trained, flown) = (self.info.env.version, env.config().version);
        if !trained.observes_like(flown) {
            return Err(format!(
                "the policy was trained on {} and observes differently in {}",
                trained.id(),
                flown.id()
            ));
        }
        self.check_sizes(env)
    }

    /// The env's observation, state and action sizes against the policy's.
    fn check_sizes(&self, env: &CrowdPoseEnv) -> Result<(), String> {
        let shape = &self.info.shape;
        let wanted = net_shape_for(env.config(), shape.hidden);
        let sizes = [
            ("observation length", wanted.observation, shape.observation),
            ("state length", wanted.state, shape.state),
            ("action components", wanted.components, shape.components),
        ];
        for (what, env_size, policy_size) in sizes {
            if env_size != policy_size {
                return Err(format!(
                    "the env's {what} is {env_size} but the policy's is {policy_size} (trained with max_cameras = {} and {} action components)",
                    self.info.env.max_cameras, shape.components
                ));
            }
        }
        Ok(())
    }

    /// Each camera's prediction of the target's next position (normalised `x, y` in the
    /// walking area, `[-1, 1]`), from the last step.
    pub fn target_predictions(&self) -> &[[f32; 2]] {
        &self.predictions
    }
}

/// A normalised position back in metres: the inverse of the state's normalisation
/// ([`activepose_env::observation::denormalise`]) per axis of the walking area `area`.
fn area_from_normalised(p: [f32; 2], area: &activepose_sim::scene::Rect) -> [f32; 2] {
    [0, 1].map(|axis| {
        activepose_env::observation::denormalise(p[axis], area.min[axis], area.max[axis])
    })
}

impl Policy for LearnedPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.h.clear();
        self.c.clear();
        self.first_step = true;
        self.predictions.clear();
        self.predictions_m.clear();
    }

    fn act(&mut self, env: &CrowdPoseEnv, observations: &[Vec<f32>]) -> Vec<Vec<usize>> {
        let agents = observations.len();
        let shape = *self.learner.shape();
        let hidden = shape.hidden;
        if self.h.len() != agents * hidden {
            self.h = vec![0.0; agents * hidden];
            self.c = vec![0.0; agents * hidden];
        }
        let flat: Vec<f32> = observations.iter().flatten().copied().collect();
        let state = env.state();
        let states: Vec<f32> = (0..agents).flat_map(|_| state.iter().copied()).collect();
        let keep = vec![if self.first_step { 0.0 } else { 1.0 }; agents];
        self.first_step = false;
        let out = self.learner.act(&flat, &states, &keep, &mut self.h, &mut self.c);
        let logits_len = shape.logits();
        let masking = env.config().action_masking;
        self.predictions = out.target_mdn.chunks(crate::mdn::MDN_OUTPUTS).map(predict).collect();
        let area = &env.world().scene().config.area;
        self.predictions_m =
            self.predictions.iter().map(|&p| area_from_normalised(p, area)).collect();
        (0..agents)
            .map(|agent| {
                let mut logits = out.logits[agent * logits_len..(agent + 1) * logits_len].to_vec();
                if masking && let Some(mask) = env.action_mask(agent) {
                    for (l, allowed) in logits.iter_mut().zip(mask) {
                        if !allowed {
                            *l += MASKED_LOGIT;
                        }
                    }
                }
                let rng = match self.choice {
                    ActionChoice::Greedy => None,
                    ActionChoice::Sampled => Some(&mut self.rng),
                };
                choose(&logits, rng).0
            })
            .collect()
    }

    fn predicted_target(&self) -> Option<Vec<[f32; 2]>> {
        (!self.predictions_m.is_empty()).then(|| self.predictions_m.clone())
    }
}

/// Builds [`LearnedPolicy`]s for `activepose eval` (`Method::Learned`).
#[derive(Debug, Clone, Copy, Default)]
pub struct CheckpointLoader {
    /// How the loaded policies choose actions.
    pub choice: ActionChoice,
}

impl PolicyLoader for CheckpointLoader {
    fn observe_as_trained(
        &self,
        checkpoint: &Path,
        env: &mut activepose_env::EnvConfig,
    ) -> Result<(), String> {
        let info = crate::checkpoint::policy_info(checkpoint).map_err(|e| e.to_string())?;
        env.observe_reconstructed = info.env.observe_reconstructed;
        Ok(())
    }

    fn load(&self, checkpoint: &Path, env: &CrowdPoseEnv) -> Result<Box<dyn Policy>, String> {
        let name = checkpoint.display().to_string();
        let policy =
            LearnedPolicy::load(checkpoint, &name, self.choice).map_err(|e| e.to_string())?;
        policy.check_fits(env)?;
        Ok(Box::new(policy))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use activepose_sim::scene::Rect;

    #[test]
    fn normalised_predictions_land_back_in_the_walking_area() {
        let area = Rect { min: [-4.0, -2.0], max: [6.0, 2.0] };
        assert_eq!(area_from_normalised([-1.0, -1.0], &area), [-4.0, -2.0]);
        assert_eq!(area_from_normalised([1.0, 1.0], &area), [6.0, 2.0]);
        assert_eq!(area_from_normalised([0.0, 0.5], &area), [1.0, 1.0]);
        // The inverse of the state's normalisation, (x - lo) / ((hi - lo) / 2) - 1.
        let x = 2.5f32;
        let p = (x - area.min[0]) / ((area.max[0] - area.min[0]) / 2.0) - 1.0;
        assert!((area_from_normalised([p, 0.0], &area)[0] - x).abs() < 1e-6);
    }
}
