//! One evaluation episode: a method drives a team through 500 steps of one scene, and the
//! episode is scored with the paper's metrics and the behaviour statistics.

use std::sync::Arc;

use activepose_baselines::{Fixed, OneStepOracle, Policy, RandomMoves, RuleBasedFormation};
use activepose_env::{CrowdPoseEnv, EnvConfig, ResetOptions};
use activepose_formats::sweep_net;
use activepose_pose::filter::{OneEuroConfig, PoseSmoother};
use activepose_pose::metrics::{FrameMetrics, LostJoints, MetricAccumulator};
use activepose_pose::planesweep::{SweepNet, plane_sweep_with};
use activepose_pose::skeleton::JOINT_COUNT;
use activepose_pose::triangulation::{TriangulationConfig, views_of};
use activepose_sim::crowd::HumanId;
use activepose_sim::perception::labelled_keypoints;
use activepose_sim::scene::Scene;
use activepose_sim::world::{AimSource, StepReport, World, WorldConfig};
use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::behaviour::{Behaviour, BehaviourHistograms, CameraSample};
use crate::{EvalConfig, EvalError, Method, PolicyLoader, Team};

/// One episode's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    /// Method.
    pub method: Method,
    /// Scene name.
    pub scene: String,
    /// The team.
    pub team: Team,
    /// Team size.
    pub cameras: usize,
    /// People in the scene.
    pub humans: usize,
    /// Episode seed.
    pub seed: u64,
    /// What the episode gave: its metrics and behaviour statistics.
    #[serde(flatten)]
    pub score: EpisodeScore,
}

impl EpisodeRow {
    /// Mean of one behaviour statistic over the episode (NaN when it has no samples).
    pub fn behaviour_mean(&self, behaviour: Behaviour) -> f64 {
        self.score.behaviour.get(behaviour).mean()
    }
}

/// One step of an episode as it ran, handed to an observer (see [`crate::replay_episode`]):
/// enough to record it.
#[derive(Debug)]
pub struct ObservedStep<'a> {
    /// The world after the step.
    pub world: &'a World,
    /// The world's full report of the step (detections, rewards, ...).
    pub report: &'a StepReport,
    /// Each camera's action this step, one index per component.
    pub actions: &'a [Vec<usize>],
    /// What each camera received as its reward.
    pub rewards: &'a [f32],
    /// The target estimate the episode is scored on, metres (`None`: lost): the report's, its
    /// temporally smoothed version for [`Method::FixedRansacTs`], or the plane sweep's for
    /// [`Method::FixedPlanesweep`] (see [`Scoring`]).
    pub scored_estimate: &'a [Option<Vec3>],
    /// The paper's metrics of `scored_estimate` against the target's truth.
    pub frame: &'a FrameMetrics,
    /// The policy's prediction of the target's centre after this step, per camera, made when
    /// it chose `actions` (see [`activepose_baselines::Policy::predicted_target`]).
    pub predicted_target: Option<Vec<[f32; 2]>>,
}

/// Where one episode runs.
pub(crate) struct Setting<'a> {
    pub scene: &'a Arc<Scene>,
    pub method: &'a Method,
    pub team: Team,
    pub humans: usize,
    pub seed: u64,
}

fn policy_of(
    method: &Method,
    env: &CrowdPoseEnv,
    config: &EvalConfig,
    loader: Option<&dyn PolicyLoader>,
) -> Result<Box<dyn Policy>, EvalError> {
    Ok(match method {
        Method::Fixed
        | Method::FixedRansac
        | Method::FixedRansacTs
        | Method::FixedPlanesweep { .. } => Box::new(Fixed),
        Method::RuleBased => Box::new(RuleBasedFormation {
            radius_m: config.rule_based_radius_m,
            height_m: config.rule_based_height_m,
        }),
        Method::RuleBasedAt { radius_m, height_m, .. } => {
            Box::new(RuleBasedFormation { radius_m: *radius_m, height_m: *height_m })
        }
        Method::Random => Box::new(RandomMoves::default()),
        Method::Oracle => Box::new(OneStepOracle::new(config.oracle_samples)),
        Method::Learned { name, .. } | Method::LearnedPerTeam { name, .. } => {
            let cameras = env.config().world.cameras;
            let checkpoint =
                learned_checkpoint(method, cameras).ok_or_else(|| EvalError::Policy {
                    method: name.clone(),
                    message: format!("no policy for {cameras} cameras"),
                })?;
            load_learned(name, checkpoint, env, loader)?
        }
    })
}

/// The learned policy `name` stored at `checkpoint`, for the team of `env`.
fn load_learned(
    name: &str,
    checkpoint: &std::path::Path,
    env: &CrowdPoseEnv,
    loader: Option<&dyn PolicyLoader>,
) -> Result<Box<dyn Policy>, EvalError> {
    let loader = loader.ok_or_else(|| EvalError::Policy {
        method: name.to_owned(),
        message: "learned policies need a policy loader, and none was given".into(),
    })?;
    loader.load(checkpoint, env).map_err(|message| EvalError::Policy {
        method: name.to_owned(),
        message: format!("{}: {message}", checkpoint.display()),
    })
}

/// The checkpoint `method` flies a team of `cameras` with (`None`: a scripted method, or a
/// per-team method without a policy for that size).
fn learned_checkpoint(method: &Method, cameras: usize) -> Option<&std::path::Path> {
    match method {
        Method::Learned { checkpoint, .. } => Some(checkpoint),
        Method::LearnedPerTeam { checkpoints, .. } => {
            checkpoints.iter().find(|c| c.cameras == cameras).map(|c| c.checkpoint.as_path())
        }
        _ => None,
    }
}

/// The environment of one setting: passive cameras do not aim, RANSAC where the method says.
pub(crate) fn env_config(setting: &Setting<'_>, config: &EvalConfig) -> EnvConfig {
    let method = setting.method;
    let cameras = setting.team.cameras();
    let world = WorldConfig {
        cameras,
        humans: setting.humans,
        topology: match setting.team {
            Team::Topology(t) => Some(t),
            Team::Formation(_) => None,
        },
        aim: if method.is_fixed() { AimSource::Off } else { config.aim },
        triangulation: if method.uses_ransac() {
            TriangulationConfig::with_ransac()
        } else {
            TriangulationConfig::default()
        },
        motion: config.motion,
        ..WorldConfig::default()
    };
    EnvConfig {
        version: config.env_version,
        world,
        max_episode_steps: config.steps,
        lost_patience: config.steps + 1,
        max_cameras: cameras.max(8),
        action_masking: config.masking(),
        ..EnvConfig::default()
    }
}

/// What one episode gave, whatever ran it: the paper's metrics of the scored estimate and the
/// behaviour statistics (an [`EpisodeRow`] adds the setting).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeScore {
    /// Steps run.
    pub steps: usize,
    /// Mean per-frame MPJPE over frames with a reconstructed joint, mm (NaN: none).
    pub mpjpe_mm: f64,
    /// Share of frames with every joint found and MPJPE <= 200 mm.
    pub success_rate_200mm: f64,
    /// PCK3D at 150 mm.
    pub pck3d_150mm: f64,
    /// Lost joints over all joints.
    pub lost_joint_ratio: f64,
    /// Smallest camera-to-person distance of the episode, metres.
    pub min_camera_human_distance_m: f64,
    /// Mean team reward.
    pub team_reward_mean: f64,
    /// Per-step behaviour statistics (see [`crate::behaviour`]).
    pub behaviour: BehaviourHistograms,
}

/// The paper's metrics pooled over every step of one or more episodes, as `activepose
/// simulate` reports a run: fed the [`ObservedStep`]s of [`run_policy`], each step's scored
/// estimate as [`run_policy`] scored it.
#[derive(Debug, Clone)]
pub struct PooledMetrics {
    metrics: MetricAccumulator,
    closest_m: f32,
    reward_sum: f64,
    steps: usize,
}

/// What [`PooledMetrics`] gives: the order of its fields is the order of `simulate --json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PooledScore {
    /// Mean per-frame MPJPE over frames with at least one reconstructed joint, mm.
    pub mpjpe_mm: Option<f64>,
    /// Share of frames with every joint found and MPJPE <= 200 mm.
    pub success_rate_200mm: f64,
    /// PCK3D at 150 mm.
    pub pck3d_150mm: f64,
    /// Lost joints over all joints.
    pub lost_joint_ratio: f64,
    /// Smallest camera-to-person distance over every step, metres.
    pub min_camera_human_distance_m: f32,
    /// Mean team reward.
    pub team_reward_mean: f64,
}

impl Default for PooledMetrics {
    fn default() -> Self {
        Self {
            metrics: MetricAccumulator::default(),
            closest_m: f32::INFINITY,
            reward_sum: 0.0,
            steps: 0,
        }
    }
}

impl PooledMetrics {
    /// Adds one step: its scored estimate's metrics, its closest approach and its team reward.
    pub fn push(&mut self, step: &ObservedStep<'_>) {
        let report = step.report;
        self.metrics.push(step.frame);
        self.closest_m = self.closest_m.min(report.min_camera_human_distance_m);
        self.reward_sum += report.team_reward;
        self.steps += 1;
    }

    /// Steps pushed.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The metrics of every step pushed.
    pub fn score(&self) -> PooledScore {
        let summary = self.metrics.summary();
        PooledScore {
            mpjpe_mm: summary.mpjpe_mm,
            success_rate_200mm: summary.success_rate,
            pck3d_150mm: summary.pck3d_at(150.0),
            lost_joint_ratio: summary.lost_joint_ratio,
            min_camera_human_distance_m: self.closest_m,
            team_reward_mean: self.reward_sum / self.steps as f64,
        }
    }
}

/// What an episode is scored on, from each step.
#[derive(Debug, Clone, Default)]
pub enum Scoring {
    /// The team's estimate as the env reports it. **Default.**
    #[default]
    Report,
    /// The report's estimate, temporally smoothed (lost joints filled as the smoother says).
    Smoothed(PoseSmoother),
    /// The target triangulated again from the step's detections by PlaneSweepPose with this
    /// trained depth regressor, joints no person could have lost as the world loses them
    /// (with passive cameras the team's estimate steers nothing, so scoring this is flying
    /// with it).
    PlaneSweep(Arc<SweepNet>),
}

impl Scoring {
    /// The estimate to score for one step of `world`.
    fn estimate(
        &mut self,
        world: &World,
        report: &StepReport,
        dt_s: f32,
    ) -> Result<Vec<Option<Vec3>>, EvalError> {
        Ok(match self {
            Scoring::Report => report.target_estimate.to_vec(),
            Scoring::Smoothed(smoother) => {
                smoother.step(&report.target_estimate, dt_s).expect("14 joints, positive dt")
            }
            Scoring::PlaneSweep(net) => {
                let projections: Vec<_> =
                    world.drones().iter().map(|d| d.camera().projection_matrix()).collect();
                let keypoints = labelled_keypoints(&report.detections, HumanId(0));
                let views = views_of(&projections, &keypoints);
                let estimate = plane_sweep_with(&views, &net.sweep, net.as_ref()).map_err(|e| {
                    EvalError::Policy { method: "Fixed+PlaneSweep".into(), message: e.to_string() }
                })?;
                world.plausible(&estimate).to_vec()
            }
        })
    }
}

/// Runs one episode of `policy` in `env` until the env ends it (termination or truncation):
/// resets both with `seed` (and the env with `options`), scores each step's estimate as
/// `scoring` makes it and shows each step to `observe` when given.
/// Sweeps run their episodes through it, and so does `activepose simulate`.
///
/// # Errors
/// What the env reports (a crowd that cannot be placed, actions that do not fit).
pub fn run_policy(
    env: &mut CrowdPoseEnv,
    policy: &mut dyn Policy,
    seed: u64,
    options: Option<&ResetOptions>,
    mut scoring: Scoring,
    mut observe: Option<&mut dyn FnMut(&ObservedStep<'_>)>,
) -> Result<EpisodeScore, EvalError> {
    policy.reset(seed);
    let dt = env.config().world.dt_s;
    let (mut observations, _) = env.reset(Some(seed), options)?;
    let mut metrics = MetricAccumulator::default();
    let mut behaviour = BehaviourHistograms::default();
    let (mut closest, mut reward, mut steps) = (f32::INFINITY, 0.0, 0);
    loop {
        let actions = policy.act(env, &observations);
        let step = env.step(&actions)?;
        let report = &step.infos.report;
        let estimate = scoring.estimate(env.world(), report, dt)?;
        let frame = FrameMetrics::new(&estimate, &report.target_truth, LostJoints::Exclude)
            .expect("14 joints");
        metrics.push(&frame);
        if let Some(observe) = observe.as_mut() {
            observe(&ObservedStep {
                world: env.world(),
                report,
                actions: &actions,
                rewards: &step.rewards,
                scored_estimate: &estimate,
                frame: &frame,
                predicted_target: policy.predicted_target(),
            });
        }
        let cameras: Vec<CameraSample> = env
            .world()
            .drones()
            .iter()
            .map(|d| CameraSample {
                position: d.pose.position,
                forward: d.pose.forward(),
                pitch_rad: d.pose.pitch,
            })
            .collect();
        behaviour.push_step(&cameras, &report.target_truth, report.min_camera_human_distance_m);
        closest = closest.min(report.min_camera_human_distance_m);
        reward += report.team_reward;
        steps += 1;
        if step.terminations[0] || step.truncations[0] {
            break;
        }
        observations = step.observations;
    }
    let summary = metrics.summary();
    Ok(EpisodeScore {
        steps,
        mpjpe_mm: summary.mpjpe_mm.unwrap_or(f64::NAN),
        success_rate_200mm: summary.success_rate,
        pck3d_150mm: summary.pck3d_at(150.0),
        lost_joint_ratio: summary.lost_joint_ratio,
        min_camera_human_distance_m: f64::from(closest),
        team_reward_mean: reward / steps as f64,
        behaviour,
    })
}

/// Runs one episode of a sweep, showing each step to `observe` when given.
pub(crate) fn run_episode(
    setting: &Setting<'_>,
    config: &EvalConfig,
    loader: Option<&dyn PolicyLoader>,
    observe: Option<&mut dyn FnMut(&ObservedStep<'_>)>,
) -> Result<EpisodeRow, EvalError> {
    let seed = setting.seed;
    let mut env_settings = env_config(setting, config);
    let checkpoint = learned_checkpoint(setting.method, setting.team.cameras());
    if let (Some(loader), Some(checkpoint)) = (loader, checkpoint) {
        loader.observe_as_trained(checkpoint, &mut env_settings).map_err(|message| {
            EvalError::Policy {
                method: setting.method.name().to_owned(),
                message: format!("{}: {message}", checkpoint.display()),
            }
        })?;
    }
    let mut env = CrowdPoseEnv::new(setting.scene.clone(), env_settings, seed)?;
    let mut policy = policy_of(setting.method, &env, config, loader)?;
    let dt = env.config().world.dt_s;
    let scoring = match setting.method {
        Method::FixedRansacTs => Scoring::Smoothed(
            PoseSmoother::new(JOINT_COUNT, OneEuroConfig::authors_baseline(dt))
                .expect("the authors' filter is valid for a positive step")
                .fill_limit(config.ts_fill_frames),
        ),
        Method::FixedPlanesweep { model } => {
            let fail = |message: String| EvalError::Policy {
                method: setting.method.name().to_owned(),
                message,
            };
            let net = sweep_net::read(model).map_err(|e| fail(e.to_string()))?;
            if net.joints != JOINT_COUNT {
                return Err(fail(format!(
                    "{}: a model of {} joints, the skeleton has {JOINT_COUNT}",
                    model.display(),
                    net.joints
                )));
            }
            Scoring::PlaneSweep(Arc::new(net))
        }
        _ => Scoring::Report,
    };
    let score = run_policy(&mut env, policy.as_mut(), seed, None, scoring, observe)?;
    Ok(EpisodeRow {
        method: setting.method.clone(),
        scene: setting.scene.config.name.clone(),
        team: setting.team,
        cameras: setting.team.cameras(),
        humans: setting.humans,
        seed,
        score,
    })
}
