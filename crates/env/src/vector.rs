//! Many environments stepped in parallel (rayon), writing into contiguous buffers the caller
//! owns, with Gymnasium's next-step auto-reset.
//!
//! [`VecEnv::step`] writes into a [`VecBuffers`]; [`VecEnv::step_into`] and
//! [`VecEnv::reset_into`] write into any memory of the right sizes ([`VecEnv::buffer_sizes`])
//! lent as slices ([`VecBuffersMut`]), such as a numpy array's, so a reader in another
//! runtime finds the outputs in its own memory with no copy out of the env's buffers.
//!
//! ```
//! use std::sync::Arc;
//! use activepose_env::vector::{VecBuffers, VecEnv};
//! use activepose_env::EnvConfig;
//! use activepose_sim::scene::Scene;
//!
//! let scene = Arc::new(Scene::builtin("blank").unwrap());
//! let mut envs = VecEnv::new(scene, &EnvConfig::default(), 4, true).unwrap();
//! let mut buffers = envs.buffers();
//! envs.reset(7, &mut buffers).unwrap();
//! let stay = vec![1usize; envs.instances() * envs.agents() * 3];
//! envs.step(&stay, &mut buffers).unwrap();
//! assert_eq!(buffers.rewards.len(), 4 * 3);
//! ```

use std::sync::Arc;

use rayon::prelude::*;

use activepose_sim::scene::Scene;

use activepose_sim::actions::{ActionError, Actions};
use activepose_sim::world::StepReport;

use crate::observation::{observation_len_of, state_len};
use crate::{CrowdPoseEnv, EnvConfig, EnvError, EnvSnapshot, Outputs, RestoredOutcome};

/// Contiguous per-step outputs, instance-major then agent-major (`[instance][agent][...]`).
#[derive(Debug, Clone, PartialEq)]
pub struct VecBuffers {
    /// `instances x agents x observation_len`.
    pub observations: Vec<f32>,
    /// `instances x state_len`.
    pub states: Vec<f32>,
    /// `instances x agents`.
    pub rewards: Vec<f32>,
    /// `instances x agents`.
    pub terminations: Vec<bool>,
    /// `instances x agents`.
    pub truncations: Vec<bool>,
    /// `instances x agents x (sum of the action space's choices)`: each agent's action mask
    /// for the next step; `None`: not computed (a caller that flies without masks).
    pub action_masks: Option<Vec<bool>>,
    /// `instances x agents`: the team reward (for logging whatever the agents receive).
    pub team_rewards: Vec<f32>,
    /// `instances`: the target's MPJPE this step, mm (NaN when every joint was lost).
    pub mpjpe_mm: Vec<f32>,
}

/// The same outputs as [`VecBuffers`], borrowed: slices of memory the caller owns, e.g. a
/// [`VecBuffers`] ([`VecBuffers::as_mut`]) or another runtime's arrays (numpy's, for Python
/// bindings) viewed as slices, so the outputs land where the reader wants them with no copy
/// out of the env's buffers. Same layout and sizes as [`VecBuffers`].
#[derive(Debug)]
pub struct VecBuffersMut<'a> {
    /// `instances x agents x observation_len`.
    pub observations: &'a mut [f32],
    /// `instances x state_len`.
    pub states: &'a mut [f32],
    /// `instances x agents`.
    pub rewards: &'a mut [f32],
    /// `instances x agents`.
    pub terminations: &'a mut [bool],
    /// `instances x agents`.
    pub truncations: &'a mut [bool],
    /// `instances x agents x (sum of the action space's choices)`; `None`: not computed.
    pub action_masks: Option<&'a mut [bool]>,
    /// `instances x agents`.
    pub team_rewards: &'a mut [f32],
    /// `instances`.
    pub mpjpe_mm: &'a mut [f32],
}

impl VecBuffers {
    /// The buffers as borrowed slices.
    pub fn as_mut(&mut self) -> VecBuffersMut<'_> {
        VecBuffersMut {
            observations: &mut self.observations,
            states: &mut self.states,
            rewards: &mut self.rewards,
            terminations: &mut self.terminations,
            truncations: &mut self.truncations,
            action_masks: self.action_masks.as_deref_mut(),
            team_rewards: &mut self.team_rewards,
            mpjpe_mm: &mut self.mpjpe_mm,
        }
    }
}

/// A batch of environments.
#[derive(Debug, Clone)]
pub struct VecEnv {
    envs: Vec<CrowdPoseEnv>,
    /// Per instance: the last step ended its episode, so the next step resets it.
    needs_reset: Vec<bool>,
    agents: usize,
    observation_len: usize,
    state_len: usize,
    mask_len: usize,
}

impl VecEnv {
    /// `instances` environments of `config`. With `mix_humans`, instance `k` holds
    /// `1 + k mod 6` people (the paper's training mix); otherwise all hold `config`'s.
    ///
    /// # Errors
    /// An invalid config, or zero instances.
    pub fn new(
        scene: Arc<Scene>,
        config: &EnvConfig,
        instances: usize,
        mix_humans: bool,
    ) -> Result<Self, EnvError> {
        if instances == 0 {
            return Err(EnvError::WrongShape { what: "instances".into(), got: 0, expected: 1 });
        }
        let envs = (0..instances)
            .map(|k| {
                let mut config = config.clone();
                if mix_humans {
                    config.world.humans = 1 + k % 6;
                }
                CrowdPoseEnv::new(scene.clone(), config, k as u64)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::from_envs(envs)
    }

    /// A batch of given environments (each with its own config, e.g. its own crowd size or
    /// start placement), which must share their team size, padding and action space.
    ///
    /// # Errors
    /// No environment, or environments whose observations, states or actions differ in size.
    pub fn from_envs(envs: Vec<CrowdPoseEnv>) -> Result<Self, EnvError> {
        let Some(first) = envs.first() else {
            return Err(EnvError::WrongShape { what: "instances".into(), got: 0, expected: 1 });
        };
        let sizes = |e: &CrowdPoseEnv| {
            let c = e.config();
            (c.world.cameras, c.max_cameras, c.world.action_space, c.observe_reconstructed)
        };
        let (agents, max_cameras, action_space, _) = sizes(first);
        if let Some(k) = envs.iter().position(|e| sizes(e) != sizes(first)) {
            return Err(EnvError::WrongShape {
                what: format!(
                    "instance {k}'s cameras, max_cameras, action space or observe_reconstructed"
                ),
                got: envs[k].config().world.cameras,
                expected: agents,
            });
        }
        Ok(Self {
            needs_reset: vec![false; envs.len()],
            observation_len: observation_len_of(first.config()),
            state_len: state_len(max_cameras, action_space.nvec().len()),
            mask_len: action_space.nvec().iter().sum(),
            agents,
            envs,
        })
    }

    /// Number of environments.
    pub fn instances(&self) -> usize {
        self.envs.len()
    }

    /// Agents per environment.
    pub fn agents(&self) -> usize {
        self.agents
    }

    /// The environments.
    pub fn envs(&self) -> &[CrowdPoseEnv] {
        &self.envs
    }

    /// Buffers of the right sizes, zeroed, with action masks (set `action_masks` to `None` to
    /// have none computed).
    pub fn buffers(&self) -> VecBuffers {
        let sizes = self.buffer_sizes();
        VecBuffers {
            observations: vec![0.0; sizes.observations],
            states: vec![0.0; sizes.states],
            rewards: vec![0.0; sizes.rewards],
            terminations: vec![false; sizes.terminations],
            truncations: vec![false; sizes.truncations],
            action_masks: Some(vec![false; sizes.action_masks]),
            team_rewards: vec![0.0; sizes.team_rewards],
            mpjpe_mm: vec![f32::NAN; sizes.mpjpe_mm],
        }
    }

    /// The length each buffer must have (for callers that bring their own memory).
    pub fn buffer_sizes(&self) -> BufferSizes {
        let (n, a) = (self.instances(), self.agents);
        BufferSizes {
            observations: n * a * self.observation_len,
            states: n * self.state_len,
            rewards: n * a,
            terminations: n * a,
            truncations: n * a,
            action_masks: n * a * self.mask_len,
            team_rewards: n * a,
            mpjpe_mm: n,
        }
    }

    /// Resets every instance; instance `k` is seeded from `seed` and `k`.
    ///
    /// # Errors
    /// Buffers of the wrong size, or a crowd that cannot be placed.
    pub fn reset(&mut self, seed: u64, buffers: &mut VecBuffers) -> Result<(), EnvError> {
        self.reset_into(seed, buffers.as_mut())
    }

    /// [`VecEnv::reset`] into borrowed buffers.
    ///
    /// # Errors
    /// As [`VecEnv::reset`].
    pub fn reset_into(&mut self, seed: u64, buffers: VecBuffersMut<'_>) -> Result<(), EnvError> {
        self.check(&buffers)?;
        let layout = self.layout();
        let results: Vec<Result<(), EnvError>> = self
            .envs
            .par_iter_mut()
            .zip(split(buffers, &layout))
            .enumerate()
            .map(|(k, (env, mut out))| {
                let seed = seed.wrapping_mul(0x9E37_79B9).wrapping_add(k as u64);
                let report = env.reset_into(Some(seed), None, out.outputs())?;
                out.finish(false, false, &report);
                Ok(())
            })
            .collect();
        let mut first_error = None;
        for (flag, result) in self.needs_reset.iter_mut().zip(results) {
            *flag = result.is_err();
            if let Err(error) = result {
                first_error.get_or_insert(error);
            }
        }
        first_error.map_or(Ok(()), Err)
    }

    /// Steps every instance with its agents' actions (`instances x agents x components`,
    /// flat). An instance whose previous step ended its episode is reset instead (its actions
    /// are ignored, its reward is 0 and its flags are false), as Gymnasium's vector envs do.
    ///
    /// # Errors
    /// Actions or buffers of the wrong size, or invalid actions.
    pub fn step(&mut self, actions: &[usize], buffers: &mut VecBuffers) -> Result<(), EnvError> {
        self.step_into(actions, buffers.as_mut())
    }

    /// [`VecEnv::step`] into borrowed buffers.
    ///
    /// # Errors
    /// As [`VecEnv::step`].
    pub fn step_into(
        &mut self,
        actions: &[usize],
        buffers: VecBuffersMut<'_>,
    ) -> Result<(), EnvError> {
        self.check(&buffers)?;
        let components = self.envs[0].config().world.action_space.nvec().len();
        let per_instance = self.agents * components;
        let expected = self.instances() * per_instance;
        if actions.len() != expected {
            return Err(ActionError::WrongShape {
                what: "actions".into(),
                got: actions.len(),
                expected,
            }
            .into());
        }
        // Check every action before stepping anything, so a bad one moves no instance (an
        // instance about to reset ignores its actions, but they are checked all the same).
        let checked: Vec<Actions> = self
            .envs
            .iter()
            .zip(actions.chunks(per_instance))
            .map(|(env, actions)| env.check_actions(actions))
            .collect::<Result<_, _>>()?;
        let layout = self.layout();
        let results: Vec<Result<bool, EnvError>> = self
            .envs
            .par_iter_mut()
            .zip(self.needs_reset.par_iter())
            .zip(split(buffers, &layout))
            .zip(checked)
            .map(|(((env, &needs_reset), mut out), actions)| {
                if needs_reset {
                    let report = env.reset_into(None, None, out.outputs())?;
                    out.finish(false, false, &report);
                    return Ok(false);
                }
                let step = env.step_into(actions, out.outputs())?;
                out.finish(step.terminated, step.truncated, &step.report);
                Ok(step.terminated || step.truncated)
            })
            .collect();
        // Store every instance's flag before reporting the first error (an instance that
        // failed is reset on the next step).
        let mut first_error = None;
        for (flag, result) in self.needs_reset.iter_mut().zip(results) {
            match result {
                Ok(done) => *flag = done,
                Err(error) => {
                    *flag = true;
                    first_error.get_or_insert(error);
                }
            }
        }
        first_error.map_or(Ok(()), Err)
    }

    /// Every instance's [`EnvSnapshot`] and which instances reset on the next step: a
    /// training checkpoint's copy of the envs.
    pub fn snapshot(&self) -> VecEnvSnapshot {
        VecEnvSnapshot {
            envs: self.envs.iter().map(CrowdPoseEnv::snapshot).collect(),
            needs_reset: self.needs_reset.clone(),
        }
    }

    /// Puts every instance back in the state of `snapshot` (by replay, in parallel) and
    /// writes into `buffers` what the last reset or step had written.
    ///
    /// # Errors
    /// A snapshot of another number of instances, buffers of the wrong size, or what
    /// [`CrowdPoseEnv::restore`] reports.
    pub fn restore(
        &mut self,
        snapshot: &VecEnvSnapshot,
        buffers: VecBuffersMut<'_>,
    ) -> Result<(), EnvError> {
        self.check(&buffers)?;
        if snapshot.envs.len() != self.instances() || snapshot.needs_reset.len() != self.instances()
        {
            return Err(EnvError::WrongShape {
                what: "snapshot instances".into(),
                got: snapshot.envs.len(),
                expected: self.instances(),
            });
        }
        let layout = self.layout();
        let results: Vec<Result<(), EnvError>> = self
            .envs
            .par_iter_mut()
            .zip(split(buffers, &layout))
            .zip(snapshot.envs.par_iter())
            .map(|((env, mut out), snap)| {
                match env.restore_into(snap, out.outputs())? {
                    RestoredOutcome::NotStarted => {}
                    RestoredOutcome::Reset(report) => out.finish(false, false, &report),
                    RestoredOutcome::Stepped(step) => {
                        out.finish(step.terminated, step.truncated, &step.report);
                    }
                }
                Ok(())
            })
            .collect();
        results.into_iter().collect::<Result<Vec<()>, _>>()?;
        self.needs_reset.clone_from(&snapshot.needs_reset);
        Ok(())
    }

    fn layout(&self) -> Layout {
        Layout {
            agents: self.agents,
            observation_len: self.observation_len,
            state_len: self.state_len,
            mask_len: self.mask_len,
        }
    }

    fn check(&self, buffers: &VecBuffersMut<'_>) -> Result<(), EnvError> {
        let expected = self.buffer_sizes();
        let sizes = [
            ("observations", buffers.observations.len(), expected.observations),
            ("states", buffers.states.len(), expected.states),
            ("rewards", buffers.rewards.len(), expected.rewards),
            ("terminations", buffers.terminations.len(), expected.terminations),
            ("truncations", buffers.truncations.len(), expected.truncations),
            (
                "action_masks",
                buffers.action_masks.as_ref().map_or(expected.action_masks, |m| m.len()),
                expected.action_masks,
            ),
            ("team_rewards", buffers.team_rewards.len(), expected.team_rewards),
            ("mpjpe_mm", buffers.mpjpe_mm.len(), expected.mpjpe_mm),
        ];
        for (what, got, expected) in sizes {
            if got != expected {
                return Err(EnvError::WrongShape {
                    what: format!("buffers.{what}"),
                    got,
                    expected,
                });
            }
        }
        Ok(())
    }
}

/// A [`VecEnv`]'s state ([`VecEnv::snapshot`]).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VecEnvSnapshot {
    /// Each instance's snapshot.
    pub envs: Vec<EnvSnapshot>,
    /// Which instances reset on the next step (their last step ended an episode).
    pub needs_reset: Vec<bool>,
}

/// The length of each of [`VecBuffers`]' buffers, in elements.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BufferSizes {
    /// `instances x agents x observation_len`.
    pub observations: usize,
    /// `instances x state_len`.
    pub states: usize,
    /// `instances x agents`.
    pub rewards: usize,
    /// `instances x agents`.
    pub terminations: usize,
    /// `instances x agents`.
    pub truncations: usize,
    /// `instances x agents x (sum of the action space's choices)`.
    pub action_masks: usize,
    /// `instances x agents`.
    pub team_rewards: usize,
    /// `instances`.
    pub mpjpe_mm: usize,
}

#[derive(Debug, Clone, Copy)]
struct Layout {
    agents: usize,
    observation_len: usize,
    state_len: usize,
    mask_len: usize,
}

/// One instance's slices of the buffers.
struct Slot<'a> {
    observations: &'a mut [f32],
    state: &'a mut [f32],
    rewards: &'a mut [f32],
    terminations: &'a mut [bool],
    truncations: &'a mut [bool],
    action_masks: Option<&'a mut [bool]>,
    team_rewards: &'a mut [f32],
    mpjpe_mm: &'a mut f32,
}

/// Each instance's slices of `buffers`, in instance order.
fn split<'a>(buffers: VecBuffersMut<'a>, layout: &Layout) -> Vec<Slot<'a>> {
    let a = layout.agents;
    let instances = buffers.mpjpe_mm.len();
    let mut masks: Vec<Option<&'a mut [bool]>> = match buffers.action_masks {
        Some(masks) => masks.chunks_mut(a * layout.mask_len).map(Some).collect(),
        None => (0..instances).map(|_| None).collect(),
    };
    buffers
        .observations
        .chunks_mut(a * layout.observation_len)
        .zip(buffers.states.chunks_mut(layout.state_len))
        .zip(buffers.rewards.chunks_mut(a))
        .zip(buffers.terminations.chunks_mut(a))
        .zip(buffers.truncations.chunks_mut(a))
        .zip(masks.drain(..))
        .zip(buffers.team_rewards.chunks_mut(a))
        .zip(buffers.mpjpe_mm.iter_mut())
        .map(
            |(
                (
                    (((((observations, state), rewards), terminations), truncations), action_masks),
                    team_rewards,
                ),
                mpjpe_mm,
            )| Slot {
                observations,
                state,
                rewards,
                terminations,
                truncations,
                action_masks,
                team_rewards,
                mpjpe_mm,
            },
        )
        .collect()
}

impl Slot<'_> {
    /// The env's own outputs, written by its reset or step.
    fn outputs(&mut self) -> Outputs<'_> {
        Outputs {
            observations: self.observations,
            state: Some(self.state),
            rewards: self.rewards,
            action_masks: self.action_masks.as_deref_mut(),
        }
    }

    /// The batch's own outputs of a reset or step that ended as the flags say and that the
    /// world reported as `report`.
    fn finish(&mut self, terminated: bool, truncated: bool, report: &StepReport) {
        self.terminations.fill(terminated);
        self.truncations.fill(truncated);
        self.team_rewards.fill(report.team_reward as f32);
        *self.mpjpe_mm = report.target_mpjpe_mm().unwrap_or(f32::NAN);
    }
}
