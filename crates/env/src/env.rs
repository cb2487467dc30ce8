//! `CrowdPoseEnv` (`crowd_pose_v6`): the parallel multi-agent environment.

use std::sync::Arc;

use activepose_sim::actions::{Actions, REST};
use activepose_sim::drone::DroneConfig;
use activepose_sim::scene::{BoxBounds, Scene};
use activepose_sim::world::{Placement, StepReport, World, WorldConfig};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::observation::{self, MAX_HUMANS};
use crate::shaped::{ShapedConfig, ShapedTerms, shaped_terms};
use crate::{EnvError, EnvVersion, Space, StreamState};

/// Which reward the agents receive (all are computed and reported in the infos).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardKind {
    /// Every camera gets the team reward `r(N)` (the MAPPO baseline).
    Team,
    /// Each camera gets its CTCR, `n * phi(i)` (the paper's method). **Default.**
    #[default]
    Ctcr,
    /// Each camera gets its shaped reward alone: centring, distance, obstruction, overlap,
    /// anti-collision, height and the air wall, with no term for the reconstruction's
    /// accuracy.
    Shaped,
    /// Each camera gets the team reward `r(N)` plus its shaped reward: the AirCapRL-style
    /// baseline as the paper describes it, which "additionally employs" the shaped rewards
    /// on top of MAPPO's team reward.
    TeamAndShaped,
}

/// Settings of the environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// The env version whose rules apply (default crowd_pose_v6). `crowd_pose_v4` replays
    /// that version whole: its observation and masking rules, and its world
    /// ([`WorldConfig::crowd_pose_v4`], which the env applies to `world` when it is built).
    pub version: EnvVersion,
    /// The world (cameras, people, detector, reward).
    pub world: WorldConfig,
    /// Steps after which an episode is truncated. Paper: 500.
    pub max_episode_steps: usize,
    /// A step is *bad* when the target's lost-joint share is at least this. Paper: 0.55.
    pub lost_share_threshold: f32,
    /// The episode terminates once the bad-step counter (+1 on a bad step, -1 on a good one,
    /// floor 0) reaches this. Paper: 20.
    pub lost_patience: usize,
    /// The reward the agents receive.
    pub reward: RewardKind,
    /// Teammate slots of the observation (teams up to this size share one policy).
    pub max_cameras: usize,
    /// Masked actions would bring a camera closer than this to a person's centre line, metres.
    /// Default 0.8 m: the radius of the authors' anti-collision penalty (-5 per person closer
    /// than 0.8 m), the distance their code treats as a collision with a person.
    pub human_safe_distance_m: f32,
    /// Masked actions would bring two cameras closer than this, metres. Default 0.9 m: the
    /// camera-to-camera radius of the authors' avoidance force.
    pub camera_safe_distance_m: f32,
    /// Action masking (AM, the paper's safety module): when on, the environment applies the
    /// action mask to the actions it is given. A masked choice becomes resting (choice 1);
    /// if the allowed choices together would still break the box or a safe distance (a
    /// diagonal move past a person, or two cameras closing in on each other), moving
    /// components are set to rest, first to last, until the move is safe. The actions applied
    /// are what the critic's state shows as the last actions. **On by default** (crowd_pose_v5 and v6:
    /// the paper's safe distance is kept in training and evaluation, for every method, so
    /// accuracy is always compared at the same safety). Off (the authors' released
    /// experiment, and crowd_pose_v4's default), the mask is only reported in the infos, for a
    /// policy to apply to its own distribution; people can walk into a hovering camera either
    /// way.
    pub action_masking: bool,
    /// Whether each person's observation slot ends in a 0/1 "reconstructed" value (1 when
    /// the team triangulated the person), so that a policy can tell a person it knows nothing
    /// of in 3D from one at the area's centre (the observation grows by 7 values). Default
    /// off, as the authors' network reads the 18 values alone.
    pub observe_reconstructed: bool,
    /// The shaped rewards' settings.
    pub shaped: ShapedConfig,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            version: EnvVersion::CrowdPoseV6,
            world: WorldConfig::default(),
            max_episode_steps: 500,
            lost_share_threshold: 0.55,
            lost_patience: 20,
            reward: RewardKind::Ctcr,
            max_cameras: 8,
            human_safe_distance_m: 0.8,
            camera_safe_distance_m: 0.9,
            action_masking: EnvVersion::CrowdPoseV6.masks_by_default(),
            observe_reconstructed: false,
            shaped: ShapedConfig::default(),
        }
    }
}

impl EnvConfig {
    /// This config as crowd_pose_v4 ran it: its observation and masking rules, its world
    /// ([`WorldConfig::crowd_pose_v4`]: aiming at the latest estimate, people's estimates
    /// unfiltered). `action_masking` is left as it is (crowd_pose_v4's default was off).
    /// Replays crowd_pose_v4's episodes bit for bit.
    pub fn crowd_pose_v4(mut self) -> Self {
        self.version = EnvVersion::CrowdPoseV4;
        self.world = self.world.crowd_pose_v4();
        self
    }

    /// This config as crowd_pose_v5 ran it: its world ([`WorldConfig::crowd_pose_v5`]:
    /// cameras do not turn to a teammate's sighting). Replays crowd_pose_v5's episodes bit
    /// for bit.
    pub fn crowd_pose_v5(mut self) -> Self {
        self.version = EnvVersion::CrowdPoseV5;
        self.world = self.world.crowd_pose_v5();
        self
    }
}

/// Per-episode settings of [`CrowdPoseEnv::reset`] (Gymnasium's `options`). They apply to
/// the episode that reset starts; a later reset without them goes back to the config.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ResetOptions {
    /// People in this episode, the target included (`1..=7`); `None`: the config's.
    pub humans: Option<usize>,
    /// How the cameras start this episode; `None`: the config's.
    pub placement: Option<Placement>,
}

/// One env's outputs of a reset or a step, written into memory the caller owns (rows in agent
/// order). A vector env lends slices of its batch buffers, the Python package a numpy array's.
#[derive(Debug)]
pub struct Outputs<'a> {
    /// `agents x observation_len`: each agent's observation.
    pub observations: &'a mut [f32],
    /// `state_len`: the centralised critic's state ([`CrowdPoseEnv::state`]); `None`: not
    /// written.
    pub state: Option<&'a mut [f32]>,
    /// `agents`: each agent's reward (0 on a reset).
    pub rewards: &'a mut [f32],
    /// `agents x (sum of the action space's choices)`: each agent's action mask for the next
    /// step ([`CrowdPoseEnv::action_mask`]); `None`: not computed (the env computes what
    /// action masking itself needs).
    pub action_masks: Option<&'a mut [bool]>,
}

/// How a step ended, and the world's report of it: the step's information beside what
/// [`Outputs`] received (team reward, CTCR, the team's estimate, the truth, distances).
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutcome {
    /// The episode ended for a reason inside the task (the target was lost too long).
    pub terminated: bool,
    /// The episode was cut at the time limit.
    pub truncated: bool,
    /// The world's report of the step.
    pub report: StepReport,
}

/// What a reset or step reports beside the agents' outputs (PettingZoo's infos): the world's
/// report, which every agent shares, and what is each agent's own.
#[derive(Debug, Clone, PartialEq)]
pub struct StepInfo {
    /// The world's report (team reward, each camera's CTCR, the team's estimate of the target
    /// and its truth, detections, distances).
    pub report: StepReport,
    /// Per agent, per component and choice (`3 x 3`, row major), whether the choice is allowed
    /// in the next step.
    pub action_masks: Vec<Vec<bool>>,
    /// Per agent, its shaped reward term by term.
    pub shaped: Vec<ShapedTerms>,
}

/// What [`CrowdPoseEnv::step`] returns (PettingZoo's parallel API, one entry per agent).
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Each agent's observation.
    pub observations: Vec<Vec<f32>>,
    /// Each agent's reward.
    pub rewards: Vec<f32>,
    /// The episode ended for a reason inside the task (the target was lost too long).
    pub terminations: Vec<bool>,
    /// The episode was cut at the time limit.
    pub truncations: Vec<bool>,
    /// The step's information.
    pub infos: StepInfo,
}

/// The lost-target counter: +1 on a bad step, -1 on a good one, never below 0.
fn next_bad_steps(count: usize, bad: bool) -> usize {
    if bad { count + 1 } else { count.saturating_sub(1) }
}

/// The environment.
#[derive(Debug, Clone)]
pub struct CrowdPoseEnv {
    config: EnvConfig,
    world: World,
    seeds: ChaCha8Rng,
    last_actions: Actions,
    bad_steps: usize,
    running: bool,
    /// Every agent's action mask of the world as it stands (`agents x mask_len`), when
    /// computed since the world last changed: a step's masks for the next one serve action
    /// masking there.
    masks: Option<Vec<bool>>,
    /// How the running episode started and the actions applied since, for snapshots.
    episode: EpisodeLog,
}

/// How an episode started and what was applied since: enough to rebuild it by replay.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
struct EpisodeLog {
    seed: u64,
    humans: usize,
    placement: Placement,
    /// Applied actions, flat (`steps x cameras x components`).
    actions: Vec<u8>,
}

/// What [`CrowdPoseEnv::restore`] found the env had last returned.
#[derive(Debug, Clone, PartialEq)]
pub enum Restored {
    /// No episode had started.
    NotStarted,
    /// The episode had just been reset: its first observations and infos.
    Reset {
        /// Each agent's observation.
        observations: Vec<Vec<f32>>,
        /// The reset's information.
        infos: Box<StepInfo>,
    },
    /// The episode's last step.
    Stepped(Box<Step>),
}

/// What [`CrowdPoseEnv::restore_into`] found the env had last returned (its outputs written
/// into the caller's [`Outputs`]).
#[derive(Debug, Clone, PartialEq)]
pub enum RestoredOutcome {
    /// No episode had started (nothing written).
    NotStarted,
    /// The episode had just been reset: the reset's report.
    Reset(StepReport),
    /// The episode's last step.
    Stepped(StepOutcome),
}

/// A [`CrowdPoseEnv`]'s state, small enough for a training checkpoint: the running episode's
/// seed and start settings, the actions applied since, and the env's seed stream. The world
/// is rebuilt by replaying the actions ([`CrowdPoseEnv::restore`]), which the simulator's
/// determinism makes exact.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvSnapshot {
    /// Whether an episode is running (or has just ended and awaits a reset).
    pub started: bool,
    /// The running episode's world seed.
    pub episode_seed: u64,
    /// Its crowd size.
    pub humans: usize,
    /// Its camera placement.
    pub placement: Placement,
    /// Actions applied since its start, flat (`steps x cameras x components`).
    pub actions: Vec<u8>,
    /// The env's seed stream.
    pub seeds: StreamState,
}

impl CrowdPoseEnv {
    /// The environment in `scene`.
    ///
    /// # Errors
    /// An invalid config ([`EnvError::Sim`]).
    pub fn new(scene: Arc<Scene>, config: EnvConfig, seed: u64) -> Result<Self, EnvError> {
        let fail =
            |field: &str, value: String, allowed: &str| activepose_sim::SimError::InvalidField {
                source_name: "env config".into(),
                field: field.into(),
                value,
                allowed: allowed.into(),
            };
        if config.max_cameras < config.world.cameras {
            return Err(
                fail("max_cameras", config.max_cameras.to_string(), ">= world.cameras").into()
            );
        }
        if config.max_episode_steps == 0 {
            return Err(fail("max_episode_steps", "0".into(), ">= 1").into());
        }
        if config.lost_patience == 0 {
            return Err(fail("lost_patience", "0".into(), ">= 1").into());
        }
        config.shaped.validate()?;
        for (field, value) in [
            ("human_safe_distance_m", config.human_safe_distance_m),
            ("camera_safe_distance_m", config.camera_safe_distance_m),
        ] {
            if !(0.0..=10.0).contains(&value) {
                return Err(fail(field, value.to_string(), "[0, 10] m").into());
            }
        }
        if !(config.lost_share_threshold > 0.0 && config.lost_share_threshold <= 1.0) {
            return Err(fail(
                "lost_share_threshold",
                config.lost_share_threshold.to_string(),
                "(0, 1]",
            )
            .into());
        }
        let mut config = config;
        // An older version's world rules come with it.
        match config.version {
            EnvVersion::CrowdPoseV4 => config.world = config.world.crowd_pose_v4(),
            EnvVersion::CrowdPoseV5 => config.world = config.world.crowd_pose_v5(),
            EnvVersion::CrowdPoseV6 => {}
        }
        let world = World::new(scene, config.world.clone(), seed)?;
        let cameras = config.world.cameras;
        Ok(Self {
            last_actions: Actions::resting(config.world.action_space, cameras),
            config,
            world,
            seeds: ChaCha8Rng::seed_from_u64(seed),
            bad_steps: 0,
            running: false,
            masks: None,
            episode: EpisodeLog::default(),
        })
    }

    /// The environment id of this env's version (`crowd_pose_v6`); bumped whenever a change
    /// could alter learning results.
    pub fn id(&self) -> &'static str {
        self.config.version.id()
    }

    /// Every agent that can appear (all cameras).
    pub fn possible_agents(&self) -> Vec<usize> {
        (0..self.config.world.cameras).collect()
    }

    /// The agents of the running episode.
    pub fn agents(&self) -> Vec<usize> {
        if self.running { self.possible_agents() } else { Vec::new() }
    }

    /// The same for every agent: a Box of [`observation::observation_len_of`] values in
    /// `[-2, 2]`.
    pub fn observation_space(&self, _agent: usize) -> Space {
        let n = observation::observation_len_of(&self.config);
        Space::Box { low: vec![-observation::BOUND; n], high: vec![observation::BOUND; n] }
    }

    /// The action space of the world's setting (`MultiDiscrete [3, 3, 3]` by default).
    pub fn action_space(&self, _agent: usize) -> Space {
        Space::MultiDiscrete { nvec: self.config.world.action_space.nvec().to_vec() }
    }

    /// The config.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The world (for viewers, planners and tests).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Checks every agent's action given flat (`agents x components`, agent-major) against
    /// the action space: what [`CrowdPoseEnv::step_into`] takes.
    ///
    /// # Errors
    /// [`EnvError::Action`]: the wrong number of choices, or one out of range.
    pub fn check_actions(&self, choices: &[usize]) -> Result<Actions, EnvError> {
        Ok(self.config.world.action_space.check(choices, self.config.world.cameras)?)
    }

    /// The length of each of [`Outputs`]' slices: observations, state, rewards, action masks.
    pub fn output_sizes(&self) -> [usize; 4] {
        let agents = self.config.world.cameras;
        let nvec = self.config.world.action_space.nvec();
        [
            agents * observation::observation_len_of(&self.config),
            observation::state_len(self.config.max_cameras, nvec.len()),
            agents,
            agents * nvec.iter().sum::<usize>(),
        ]
    }

    /// Starts an episode, writing each agent's first observation (and the state and masks
    /// when asked) into `out`, zero rewards, and returning the world's first report.
    /// `Some(seed)` reseeds; `None` continues with the next seed of the environment's own
    /// stream. `options` change the crowd size or the cameras' placement for this episode
    /// only.
    ///
    /// # Errors
    /// Outputs of the wrong sizes, a crowd size outside `1..=7`, or a crowd that cannot be
    /// placed.
    pub fn reset_into(
        &mut self,
        seed: Option<u64>,
        options: Option<&ResetOptions>,
        mut out: Outputs<'_>,
    ) -> Result<StepReport, EnvError> {
        self.check_outputs(&out)?;
        let options = options.copied().unwrap_or_default();
        let humans = options.humans.unwrap_or(self.config.world.humans);
        let placement = options.placement.unwrap_or(self.config.world.placement);
        if let Some(seed) = seed {
            self.seeds = ChaCha8Rng::seed_from_u64(seed);
        }
        let episode_seed = self.seeds.random::<u64>();
        self.start_episode(episode_seed, humans, placement)?;
        let report = self.world.observe()?;
        out.rewards.fill(0.0);
        self.write_outputs(&report, &mut out);
        Ok(report)
    }

    /// Advances every agent by one action (checked by [`CrowdPoseEnv::check_actions`]):
    /// applies action masking when it is on, steps the world, and writes each agent's
    /// observation and reward (and the state and next masks when asked) into `out`. Returns
    /// how the step ended and the world's report of it. Every other step and reset of the
    /// env, its vector env's and the Python package's, goes through here.
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] outside an episode, [`EnvError::WrongShape`] for outputs of
    /// the wrong sizes.
    pub fn step_into(
        &mut self,
        mut actions: Actions,
        mut out: Outputs<'_>,
    ) -> Result<StepOutcome, EnvError> {
        if !self.running {
            return Err(EnvError::NeedsReset);
        }
        self.check_outputs(&out)?;
        if actions.cameras() != self.config.world.cameras
            || actions.components() != self.config.world.action_space.nvec().len()
        {
            return Err(activepose_sim::actions::ActionError::WrongShape {
                what: "actions".into(),
                got: actions.as_flat().len(),
                expected: self.config.world.cameras * self.config.world.action_space.nvec().len(),
            }
            .into());
        }
        if self.config.action_masking {
            self.mask(&mut actions);
        }
        let report = self.world.step(&actions)?;
        self.masks = None;
        self.episode.actions.extend(actions.as_flat().iter().map(|&c| c as u8));
        self.last_actions = actions;
        let lost = report.lost_joints();
        let bad =
            lost as f32 / report.joint_errors_mm.len() as f32 >= self.config.lost_share_threshold;
        self.bad_steps = next_bad_steps(self.bad_steps, bad);
        let terminated = self.bad_steps >= self.config.lost_patience;
        let truncated = !terminated && self.world.steps() >= self.config.max_episode_steps;
        self.running = !(terminated || truncated);
        let team = report.team_reward as f32;
        match self.config.reward {
            RewardKind::Team => out.rewards.fill(team),
            RewardKind::Ctcr => {
                for (r, &c) in out.rewards.iter_mut().zip(&report.ctcr) {
                    *r = c as f32;
                }
            }
            RewardKind::Shaped | RewardKind::TeamAndShaped => {
                let base = if self.config.reward == RewardKind::Shaped { None } else { Some(team) };
                for (agent, r) in out.rewards.iter_mut().enumerate() {
                    let shaped = self.shaped_terms_of(agent, &report).total;
                    *r = base.map_or(shaped, |team| team + shaped);
                }
            }
        }
        self.write_outputs(&report, &mut out);
        Ok(StepOutcome { terminated, truncated, report })
    }

    /// Starts an episode: [`CrowdPoseEnv::reset_into`] into fresh buffers, with each agent's
    /// observation, masks and shaped terms.
    ///
    /// # Errors
    /// As [`CrowdPoseEnv::reset_into`].
    pub fn reset(
        &mut self,
        seed: Option<u64>,
        options: Option<&ResetOptions>,
    ) -> Result<(Vec<Vec<f32>>, StepInfo), EnvError> {
        let mut buffers = OwnedOutputs::of(self);
        let report = self.reset_into(seed, options, buffers.lend())?;
        let (observations, _, infos) = buffers.into_parts(self, report);
        Ok((observations, infos))
    }

    /// Advances every agent by one action (one index per component):
    /// [`CrowdPoseEnv::step_into`] into fresh buffers, with each agent's masks and shaped
    /// terms in the infos.
    ///
    /// # Errors
    /// [`EnvError::NeedsReset`] outside an episode, [`EnvError::Action`] for bad actions.
    pub fn step(&mut self, actions: &[Vec<usize>]) -> Result<Step, EnvError> {
        if !self.running {
            return Err(EnvError::NeedsReset);
        }
        let actions =
            self.config.world.action_space.check_per_camera(actions, self.config.world.cameras)?;
        let mut buffers = OwnedOutputs::of(self);
        let outcome = self.step_into(actions, buffers.lend())?;
        Ok(buffers.into_step(self, outcome))
    }

    /// Resets the world to an episode's start and clears the episode's counters.
    fn start_episode(
        &mut self,
        episode_seed: u64,
        humans: usize,
        placement: Placement,
    ) -> Result<(), EnvError> {
        self.masks = None;
        self.world.set_episode_start(humans, placement)?;
        self.world.reset(episode_seed)?;
        self.episode = EpisodeLog {
            seed: episode_seed,
            humans,
            placement,
            actions: Vec::with_capacity(
                self.config.max_episode_steps
                    * self.config.world.cameras
                    * self.config.world.action_space.nvec().len(),
            ),
        };
        self.last_actions =
            Actions::resting(self.config.world.action_space, self.config.world.cameras);
        self.bad_steps = 0;
        self.running = true;
        Ok(())
    }

    /// Checks that `out`'s slices have [`CrowdPoseEnv::output_sizes`].
    fn check_outputs(&self, out: &Outputs<'_>) -> Result<(), EnvError> {
        let [observations, state, rewards, masks] = self.output_sizes();
        let given = [
            ("observations", out.observations.len(), observations),
            ("state", out.state.as_ref().map_or(state, |s| s.len()), state),
            ("rewards", out.rewards.len(), rewards),
            ("action_masks", out.action_masks.as_ref().map_or(masks, |m| m.len()), masks),
        ];
        match given.into_iter().find(|(_, got, expected)| got != expected) {
            Some((what, got, expected)) => {
                Err(EnvError::WrongShape { what: what.into(), got, expected })
            }
            None => Ok(()),
        }
    }

    /// Writes the observations, and the state and masks when asked, of the world as `report`
    /// left it.
    fn write_outputs(&mut self, report: &StepReport, out: &mut Outputs<'_>) {
        let layout = observation::ObservationLayout::of(&self.config);
        let drones = self.world.drones();
        for (agent, slot) in out.observations.chunks_mut(layout.len()).enumerate() {
            observation::write_observation(
                slot,
                agent,
                &report.detections[agent],
                &report.people_estimates[agent],
                layout,
                &self.world,
                &drones[agent].camera(),
            );
        }
        if let Some(state) = out.state.as_deref_mut() {
            self.write_state(state);
        }
        if let Some(masks) = out.action_masks.as_deref_mut() {
            masks.copy_from_slice(self.current_masks());
        }
    }

    /// Every agent's mask of the world as it stands, computed once per world state.
    fn current_masks(&mut self) -> &[bool] {
        if self.masks.is_none() {
            let agents = self.config.world.cameras;
            let masks = (0..agents).flat_map(|agent| self.mask_of(agent)).collect();
            self.masks = Some(masks);
        }
        self.masks.as_deref().expect("just computed")
    }

    /// Switches the timing of the world's step stages on (from zero) or off
    /// ([`World::time_stages`]; read them with `world().stage_times()`). Changes no output.
    pub fn time_stages(&mut self, on: bool) {
        self.world.time_stages(on);
    }

    /// The env's state as an [`EnvSnapshot`] (for training checkpoints).
    pub fn snapshot(&self) -> EnvSnapshot {
        EnvSnapshot {
            started: self.world.steps() > 0 || self.running,
            episode_seed: self.episode.seed,
            humans: self.episode.humans,
            placement: self.episode.placement,
            actions: self.episode.actions.clone(),
            seeds: StreamState::of(&self.seeds),
        }
    }

    /// Puts the env in the state `snapshot` was taken in: the episode is restarted from its
    /// seed and its actions replayed through [`CrowdPoseEnv::step_into`], each step's outputs
    /// written into `out`, then the seed stream is restored. Returns what the env last
    /// returned: the last step, or the reset when no step followed it.
    ///
    /// # Errors
    /// Outputs of the wrong sizes, a snapshot that does not fit this env (bad stream position,
    /// actions of the wrong shape or out of range), or what [`CrowdPoseEnv::step_into`]
    /// reports.
    pub fn restore_into(
        &mut self,
        snapshot: &EnvSnapshot,
        mut out: Outputs<'_>,
    ) -> Result<RestoredOutcome, EnvError> {
        self.check_outputs(&out)?;
        let seeds = snapshot.seeds.generator("seeds")?;
        let mut last = RestoredOutcome::NotStarted;
        if snapshot.started {
            self.start_episode(snapshot.episode_seed, snapshot.humans, snapshot.placement)?;
            let report = self.world.observe()?;
            out.rewards.fill(0.0);
            self.write_outputs(&report, &mut out);
            last = RestoredOutcome::Reset(report);
            let components = self.config.world.action_space.nvec().len();
            let per_step = self.config.world.cameras * components;
            if !snapshot.actions.len().is_multiple_of(per_step) {
                return Err(EnvError::WrongShape {
                    what: "snapshot actions".into(),
                    got: snapshot.actions.len(),
                    expected: per_step,
                });
            }
            for step in snapshot.actions.chunks(per_step) {
                let choices: Vec<usize> = step.iter().map(|&c| usize::from(c)).collect();
                let actions = self.check_actions(&choices)?;
                let out = Outputs {
                    observations: &mut *out.observations,
                    state: out.state.as_deref_mut(),
                    rewards: &mut *out.rewards,
                    action_masks: out.action_masks.as_deref_mut(),
                };
                last = RestoredOutcome::Stepped(self.step_into(actions, out)?);
            }
        } else {
            self.running = false;
        }
        self.seeds = seeds;
        Ok(last)
    }

    /// [`CrowdPoseEnv::restore_into`] into fresh buffers: what the env last returned, as
    /// [`CrowdPoseEnv::reset`] and [`CrowdPoseEnv::step`] return it.
    ///
    /// # Errors
    /// As [`CrowdPoseEnv::restore_into`].
    pub fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<Restored, EnvError> {
        let mut buffers = OwnedOutputs::of(self);
        Ok(match self.restore_into(snapshot, buffers.lend())? {
            RestoredOutcome::NotStarted => Restored::NotStarted,
            RestoredOutcome::Reset(report) => {
                let (observations, _, infos) = buffers.into_parts(self, report);
                Restored::Reset { observations, infos: Box::new(infos) }
            }
            RestoredOutcome::Stepped(outcome) => {
                Restored::Stepped(Box::new(buffers.into_step(self, outcome)))
            }
        })
    }

    /// Where each field of [`CrowdPoseEnv::state`] lies.
    pub fn state_layout(&self) -> observation::StateLayout {
        observation::StateLayout {
            max_cameras: self.config.max_cameras,
            components: self.config.world.action_space.nvec().len(),
        }
    }

    /// The centralised critic's state: every camera's true features, the last actions and
    /// every person's true centre ([`observation::state_len`] values).
    pub fn state(&self) -> Vec<f32> {
        let mut out = vec![0.0; self.state_layout().len()];
        self.write_state(&mut out);
        out
    }

    /// Writes [`CrowdPoseEnv::state`] into `out`.
    fn write_state(&self, out: &mut [f32]) {
        let centres: Vec<_> =
            self.world.crowd().people().iter().take(MAX_HUMANS).map(|p| p.pose.center()).collect();
        observation::write_state(
            out,
            &self.last_actions,
            &centres,
            self.config.max_cameras,
            self.config.world.action_space.nvec().len(),
            &self.world,
        );
    }

    /// Every agent's shaped reward, term by term, for the step `report` reports (the world
    /// as it stands after it).
    pub fn shaped_terms(&self, report: &StepReport) -> Vec<ShapedTerms> {
        (0..self.world.drones().len()).map(|agent| self.shaped_terms_of(agent, report)).collect()
    }

    fn shaped_terms_of(&self, agent: usize, report: &StepReport) -> ShapedTerms {
        shaped_terms(
            &self.world.drones()[agent],
            self.world.crowd().people(),
            &report.detections[agent],
            report.box_overshoot_m.get(agent).copied().unwrap_or(0.0),
            self.world.camera_box(),
            &self.config.shaped,
        )
    }

    /// Per component and choice, whether moving by that choice alone (other components at
    /// rest) keeps the camera inside the box and at the safe distances. Resting is always
    /// allowed.
    ///
    /// `None` for an agent that does not exist.
    pub fn action_mask(&self, agent: usize) -> Option<Vec<bool>> {
        self.world.drones().get(agent)?;
        Some(self.mask_of(agent))
    }

    /// [`CrowdPoseEnv::action_mask`] of an agent that exists.
    fn mask_of(&self, agent: usize) -> Vec<bool> {
        let nvec = self.config.world.action_space.nvec();
        let cameras = self.camera_positions();
        let mut mask = Vec::with_capacity(nvec.iter().sum());
        for (component, &choices) in nvec.iter().enumerate() {
            for choice in 0..choices {
                let allowed = component >= 3 || choice == REST || {
                    let mut action = vec![REST; nvec.len()];
                    action[component] = choice;
                    self.move_is_safe(agent, &action, &cameras)
                };
                mask.push(allowed);
            }
        }
        mask
    }

    /// What [`EnvConfig::action_masking`] makes of `action` for `agent`: masked choices rest,
    /// and then moving components rest, first to last, until the whole move is safe. Rotation
    /// components are never changed.
    ///
    /// # Errors
    /// [`EnvError::WrongShape`] for an agent that does not exist, [`EnvError::Action`] for an
    /// action of the wrong length or a choice out of range.
    pub fn masked_action(&self, agent: usize, action: &[usize]) -> Result<Vec<usize>, EnvError> {
        if agent >= self.config.world.cameras {
            return Err(EnvError::WrongShape {
                what: "agents".into(),
                got: agent.saturating_add(1),
                expected: self.config.world.cameras,
            });
        }
        self.config.world.action_space.check_camera(agent, action)?;
        Ok(self.masked_choices(agent, action, &self.mask_of(agent), &self.camera_positions()))
    }

    /// What [`EnvConfig::action_masking`] makes of every agent's action. crowd_pose_v5 and v6
    /// judge the cameras in order, each against where the cameras before it will be once they
    /// have made their allowed moves and where the later ones stand now, so no two cameras end
    /// a step inside their safe distance through moving; crowd_pose_v4 judged each against
    /// where the others stood.
    fn mask(&mut self, actions: &mut Actions) {
        let mask_len: usize = self.config.world.action_space.nvec().iter().sum();
        let masks = self.current_masks().to_vec();
        let mut cameras = self.camera_positions();
        let drone_config = &self.config.world.drone;
        for (agent, mask) in masks.chunks(mask_len).enumerate() {
            let allowed = self.masked_choices(agent, actions.of(agent), mask, &cameras);
            for (component, (&given, &kept)) in
                actions.of(agent).to_vec().iter().zip(&allowed).enumerate()
            {
                if given != kept {
                    actions.rest(agent, component);
                }
            }
            if self.config.version != EnvVersion::CrowdPoseV4 {
                let drone = &self.world.drones()[agent];
                cameras[agent] = drone.pose.position + drone.move_of(&allowed, drone_config);
            }
        }
    }

    /// Every camera's position now.
    fn camera_positions(&self) -> Vec<glam::Vec3> {
        self.world.drones().iter().map(|d| d.pose.position).collect()
    }

    /// `agent`'s `action` (in range) with its masked choices at rest (`mask`: its action mask)
    /// and then its moving components at rest, first to last, until the move is safe with the
    /// other cameras at `cameras`.
    fn masked_choices(
        &self,
        agent: usize,
        action: &[usize],
        mask: &[bool],
        cameras: &[glam::Vec3],
    ) -> Vec<usize> {
        let nvec = self.config.world.action_space.nvec();
        let mut offset = 0;
        let mut masked: Vec<usize> = action
            .iter()
            .zip(nvec)
            .map(|(&choice, &choices)| {
                let allowed = mask[offset + choice];
                offset += choices;
                if allowed { choice } else { REST }
            })
            .collect();
        for component in 0..3 {
            if self.move_is_safe(agent, &masked, cameras) {
                break;
            }
            masked[component] = REST;
        }
        masked
    }

    /// Whether `agent`'s translation by `action` (the world's nominal move, before smoothing,
    /// noise and avoidance) ends inside the camera box, at least
    /// [`EnvConfig::human_safe_distance_m`] from every person's centre line and
    /// [`EnvConfig::camera_safe_distance_m`] from every other camera at `cameras`.
    fn move_is_safe(&self, agent: usize, action: &[usize], cameras: &[glam::Vec3]) -> bool {
        let drone = &self.world.drones()[agent];
        let drone_config: &DroneConfig = &self.config.world.drone;
        let bounds: &BoxBounds = self.world.camera_box();
        let next = drone.pose.position + drone.move_of(action, drone_config);
        let inside = (0..3).all(|k| next[k] >= bounds.min[k] && next[k] <= bounds.max[k]);
        let clear_of_people = self
            .world
            .crowd()
            .people()
            .iter()
            .all(|p| p.body_axis_distance(next) >= self.config.human_safe_distance_m);
        let clear_of_cameras = cameras.iter().enumerate().all(|(j, &other)| {
            j == agent || next.distance(other) >= self.config.camera_safe_distance_m
        });
        inside && clear_of_people && clear_of_cameras
    }
}

/// Fresh buffers for the wrappers [`CrowdPoseEnv::reset`], [`CrowdPoseEnv::step`] and
/// [`CrowdPoseEnv::restore`]: every output asked for but the state.
struct OwnedOutputs {
    observations: Vec<f32>,
    rewards: Vec<f32>,
    action_masks: Vec<bool>,
}

impl OwnedOutputs {
    fn of(env: &CrowdPoseEnv) -> Self {
        let [observations, _, rewards, masks] = env.output_sizes();
        Self {
            observations: vec![0.0; observations],
            rewards: vec![0.0; rewards],
            action_masks: vec![false; masks],
        }
    }

    fn lend(&mut self) -> Outputs<'_> {
        Outputs {
            observations: &mut self.observations,
            state: None,
            rewards: &mut self.rewards,
            action_masks: Some(&mut self.action_masks),
        }
    }

    /// Each agent's observation, the rewards and the infos of the step `report` reports.
    fn into_parts(
        self,
        env: &CrowdPoseEnv,
        report: StepReport,
    ) -> (Vec<Vec<f32>>, Vec<f32>, StepInfo) {
        let agents = self.rewards.len();
        let rows = |len: usize| len / agents.max(1);
        let observations =
            self.observations.chunks(rows(self.observations.len())).map(<[f32]>::to_vec).collect();
        let action_masks =
            self.action_masks.chunks(rows(self.action_masks.len())).map(<[bool]>::to_vec).collect();
        let shaped = env.shaped_terms(&report);
        (observations, self.rewards, StepInfo { report, action_masks, shaped })
    }

    fn into_step(self, env: &CrowdPoseEnv, outcome: StepOutcome) -> Step {
        let agents = self.rewards.len();
        let StepOutcome { terminated, truncated, report } = outcome;
        let (observations, rewards, infos) = self.into_parts(env, report);
        Step {
            observations,
            rewards,
            terminations: vec![terminated; agents],
            truncations: vec![truncated; agents],
            infos,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::next_bad_steps;

    #[test]
    fn the_lost_target_counter_rises_falls_and_stops_at_zero() {
        let steps = [true, true, false, true, false, false, false, true];
        let counts: Vec<usize> = steps
            .iter()
            .scan(0, |c, &bad| {
                *c = next_bad_steps(*c, bad);
                Some(*c)
            })
            .collect();
        assert_eq!(counts, vec![1, 2, 1, 2, 1, 0, 0, 1]);
    }
}
