//! PlaneSweepPose's training samples, made by the simulator: fixed cameras watch the crowd,
//! the detector model gives each camera's 2D keypoints of the target, and every view that
//! sweeps at least one joint gives one sample of each level, with the true depths as targets.

use std::sync::Arc;

use activepose_baselines::{Fixed, Policy};
use activepose_env::{CrowdPoseEnv, EnvConfig};
use activepose_pose::planesweep::{SweepConfig, Sweeper};
use activepose_pose::triangulation::views_of;
use activepose_sim::crowd::HumanId;
use activepose_sim::perception::labelled_keypoints;
use activepose_sim::scene::Scene;
use activepose_sim::world::{AimSource, WorldConfig};
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::TrainError;

/// One reference view's training sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Person-level scores, `[joints][coarse planes]`.
    pub person: Vec<f32>,
    /// The person's true plane (fractional): the mean true depth of the swept joints.
    pub person_plane: f32,
    /// Joint-level scores around the person's true depth moved by the jitter,
    /// `[joints][fine planes]`.
    pub joint: Vec<f32>,
    /// Each joint's true plane (fractional) among the fine planes.
    pub joint_planes: Vec<f32>,
    /// 1 where the joint is swept and its true plane inside the fine range, else 0.
    pub joint_mask: Vec<f32>,
}

/// One simulated step's views of the target, for held-out scoring in 3D.
#[derive(Debug, Clone)]
pub struct StepViews {
    /// Each camera's `P = K [R | t]`.
    pub projections: Vec<activepose_geometry::ProjectionMatrix>,
    /// Each camera's keypoints of the target.
    pub keypoints:
        Vec<[activepose_pose::triangulation::Keypoint; activepose_pose::skeleton::JOINT_COUNT]>,
    /// The target's true joints, metres.
    pub truth: [Vec3; activepose_pose::skeleton::JOINT_COUNT],
}

/// Where the samples come from.
#[derive(Debug, Clone, Copy)]
pub struct Episode {
    /// Fixed cameras in the scene's formation.
    pub cameras: usize,
    /// People, target included.
    pub humans: usize,
    /// The episode's seed.
    pub seed: u64,
}

/// The env of fixed, passive cameras (as `activepose eval`'s fixed methods have).
fn fixed_env(episode: &Episode, steps: usize) -> EnvConfig {
    EnvConfig {
        world: WorldConfig {
            cameras: episode.cameras,
            humans: episode.humans,
            aim: AimSource::Off,
            ..WorldConfig::default()
        },
        max_episode_steps: steps,
        lost_patience: steps + 1,
        max_cameras: episode.cameras.max(8),
        ..EnvConfig::default()
    }
}

/// Every `every`-th step of an episode of `steps` steps.
///
/// # Errors
/// What the env reports (a crowd that cannot be placed).
pub fn episode_views(
    scene: &Arc<Scene>,
    episode: &Episode,
    steps: usize,
    every: usize,
) -> Result<Vec<StepViews>, TrainError> {
    let mut env = CrowdPoseEnv::new(scene.clone(), fixed_env(episode, steps), episode.seed)?;
    let (mut observations, _) = env.reset(Some(episode.seed), None)?;
    let mut policy = Fixed;
    let mut out = Vec::new();
    for step in 1..=steps {
        let actions = policy.act(&env, &observations);
        let result = env.step(&actions)?;
        let report = &result.infos.report;
        if step % every == 0 {
            out.push(StepViews {
                projections: env
                    .world()
                    .drones()
                    .iter()
                    .map(|d| d.camera().projection_matrix())
                    .collect(),
                keypoints: labelled_keypoints(&report.detections, HumanId(0)),
                truth: report.target_truth,
            });
        }
        if result.terminations[0] || result.truncations[0] {
            break;
        }
        observations = result.observations;
    }
    Ok(out)
}

/// The samples of one step's views: one per reference view that sweeps a joint. The
/// joint-level sweep is centred on the true person depth moved by `U(-jitter_m, jitter_m)`
/// (drawn from `rng`), as the person-level estimate would put it.
///
/// # Errors
/// Views the sweep cannot use (a singular projection).
pub fn samples_of(
    step: &StepViews,
    sweep: &SweepConfig,
    jitter_m: f64,
    rng: &mut ChaCha8Rng,
) -> Result<Vec<Sample>, TrainError> {
    let views = views_of(&step.projections, &step.keypoints);
    let sweeper = Sweeper::new(&views, sweep)?;
    let mut samples = Vec::new();
    for reference in 0..sweeper.views() {
        let person = sweeper.person_scores(reference);
        // The jitter is drawn for every reference, so one view's absence moves no other's.
        let jitter = if jitter_m > 0.0 { rng.random_range(-jitter_m..jitter_m) } else { 0.0 };
        if !person.any_swept() {
            continue;
        }
        let depths: Vec<f64> = step.truth.iter().map(|&x| sweeper.depth_of(reference, x)).collect();
        let swept: Vec<f64> =
            depths.iter().zip(&person.swept).filter(|(_, s)| **s).map(|(d, _)| *d).collect();
        let person_depth = swept.iter().sum::<f64>() / swept.len() as f64;
        let person_plane = sweeper.coarse_plane(person_depth);
        if !(0.0..=(sweep.coarse_planes - 1) as f64).contains(&person_plane) {
            continue;
        }
        let centre = person_depth + jitter;
        let joint = sweeper.joint_scores(reference, centre);
        let last = (sweep.fine_planes - 1) as f64;
        let joint_planes: Vec<f64> =
            depths.iter().map(|&d| sweeper.fine_plane(centre, d)).collect();
        let joint_mask = joint_planes
            .iter()
            .zip(&joint.swept)
            .map(|(&p, &s)| f32::from(u8::from(s && (0.0..=last).contains(&p))))
            .collect();
        samples.push(Sample {
            person: person.values,
            person_plane: person_plane as f32,
            joint: joint.values,
            joint_planes: joint_planes.iter().map(|&p| p.clamp(0.0, last) as f32).collect(),
            joint_mask,
        });
    }
    Ok(samples)
}

/// The steps of `episodes` (in order; episodes run in parallel) and their samples, each
/// episode's jitter drawn from its own stream.
///
/// # Errors
/// What the env reports.
pub fn make(
    scene: &Arc<Scene>,
    episodes: &[Episode],
    steps: usize,
    every: usize,
    sweep: &SweepConfig,
    jitter_m: f64,
) -> Result<(Vec<StepViews>, Vec<Sample>), TrainError> {
    let per_episode: Vec<(Vec<StepViews>, Vec<Sample>)> = episodes
        .par_iter()
        .map(|episode| {
            let views = episode_views(scene, episode, steps, every)?;
            let mut rng = ChaCha8Rng::seed_from_u64(episode.seed ^ 0x5eed_5eed);
            let mut samples = Vec::new();
            for step in &views {
                samples.extend(samples_of(step, sweep, jitter_m, &mut rng)?);
            }
            Ok((views, samples))
        })
        .collect::<Result<_, TrainError>>()?;
    let mut views = Vec::new();
    let mut samples = Vec::new();
    for (v, s) in per_episode {
        views.extend(v);
        samples.extend(s);
    }
    Ok((views, samples))
}
