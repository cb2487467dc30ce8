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

use crate::observation::{observation_len_of, state_len};
use crate::{CrowdPoseEnv, EnvConfig, EnvError, EnvSnapshot, Restored};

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
    /// `instances x agents x (sum of the action space's choices)`.
    pub action_masks: Vec<bool>,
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
    /// `instances x agents x (sum of the action space's choices)`.
    pub action_masks: &'a mut [bool],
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
            action_masks: &mut self.action_masks,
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

    /// Buffers of the right sizes, zeroed.
    pub fn buffers(&self) -> VecBuffers {
        let sizes = self.buffer_sizes();
        VecBuffers {
            observations: vec![0.0; sizes.observations],
            states: vec![0.0; sizes.states],
            rewards: vec![0.0; sizes.rewards],
            terminations: vec![false; sizes.terminations],
            truncations: vec![false; sizes.truncations],
            action_masks: vec![false; sizes.action_masks],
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
                let (observations, infos) =
                    env.reset(Some(seed.wrapping_mul(0x9E37_79B9).wrapping_add(k as u64)), None)?;
                out.write_reset(env, &observations, &infos);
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
        let components = self.mask_len / 3;
        let expected = self.instances() * self.agents * components;
        if actions.len() != expected {
            return Err(EnvError::WrongShape {
                what: "actions".into(),
                got: actions.len(),
                expected,
            });
        }
        // Check every action before stepping anything, so a bad one moves no instance.
        let nvec = self.envs[0].config().world.action_space.nvec();
        for (i, chunk) in actions.chunks(components).enumerate() {
            if let Some((component, &got)) = chunk.iter().enumerate().find(|(k, v)| **v >= nvec[*k])
            {
                return Err(EnvError::ActionOutOfRange {
                    agent: i % self.agents,
                    component,
                    got,
                    allowed: nvec[component],
                });
            }
        }
        let layout = self.layout();
        let per_instance = self.agents * components;
        let results: Vec<Result<bool, EnvError>> = self
            .envs
            .par_iter_mut()
            .zip(self.needs_reset.par_iter())
            .zip(split(buffers, &layout))
            .zip(actions.par_chunks(per_instance))
            .map(|(((env, &needs_reset), mut out), actions)| {
                if needs_reset {
                    let (observations, infos) = env.reset(None, None)?;
                    out.write_reset(env, &observations, &infos);
                    return Ok(false);
                }
                let actions: Vec<Vec<usize>> =
                    actions.chunks(components).map(<[usize]>::to_vec).collect();
                let step = env.step(&actions)?;
                out.write_step(env, &step);
                Ok(step.terminations[0] || step.truncations[0])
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
                match env.restore(snap)? {
                    Restored::NotStarted => {}
                    Restored::Reset { observations, infos } => {
                        out.write_reset(env, &observations, &infos)
                    }
                    Restored::Stepped(step) => out.write_step(env, &step),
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
            ("action_masks", buffers.action_masks.len(), expected.action_masks),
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
    action_masks: &'a mut [bool],
    team_rewards: &'a mut [f32],
    mpjpe_mm: &'a mut f32,
}

fn split<'a>(
    buffers: VecBuffersMut<'a>,
    layout: &Layout,
) -> impl IndexedParallelIterator<Item = Slot<'a>> {
    let a = layout.agents;
    buffers
        .observations
        .par_chunks_mut(a * layout.observation_len)
        .zip(buffers.states.par_chunks_mut(layout.state_len))
        .zip(buffers.rewards.par_chunks_mut(a))
        .zip(buffers.terminations.par_chunks_mut(a))
        .zip(buffers.truncations.par_chunks_mut(a))
        .zip(buffers.action_masks.par_chunks_mut(a * layout.mask_len))
        .zip(buffers.team_rewards.par_chunks_mut(a))
        .zip(buffers.mpjpe_mm.par_iter_mut())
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
}

impl Slot<'_> {
    fn write_common(
        &mut self,
        env: &CrowdPoseEnv,
        observations: &[Vec<f32>],
        infos: &[crate::AgentInfo],
    ) {
        for (out, observation) in
            self.observations.chunks_mut(observations[0].len()).zip(observations)
        {
            out.copy_from_slice(observation);
        }
        self.state.copy_from_slice(&env.state());
        let mask_len = infos[0].action_mask.len();
        for (out, info) in self.action_masks.chunks_mut(mask_len).zip(infos) {
            out.copy_from_slice(&info.action_mask);
        }
        for (out, info) in self.team_rewards.iter_mut().zip(infos) {
            *out = info.team_reward as f32;
        }
        *self.mpjpe_mm = infos[0].mpjpe_mm.unwrap_or(f32::NAN);
    }

    fn write_reset(
        &mut self,
        env: &CrowdPoseEnv,
        observations: &[Vec<f32>],
        infos: &[crate::AgentInfo],
    ) {
        self.write_common(env, observations, infos);
        self.rewards.fill(0.0);
        self.terminations.fill(false);
        self.truncations.fill(false);
    }

    fn write_step(&mut self, env: &CrowdPoseEnv, step: &crate::Step) {
        self.write_common(env, &step.observations, &step.infos);
        self.rewards.copy_from_slice(&step.rewards);
        self.terminations.copy_from_slice(&step.terminations);
        self.truncations.copy_from_slice(&step.truncations);
    }
}
