//! `activepose simulate`: scripted cameras in a simulated crowd, with the paper's metrics.

use std::sync::Arc;

use activepose_baselines::{Fixed, Policy, RandomMoves, RuleBasedFormation};
use activepose_env::{CrowdPoseEnv, EnvConfig, EnvVersion};
use activepose_eval::{ObservedStep, PooledMetrics, PooledScore, Scoring, run_policy};
use activepose_formats::recording::{EpisodeRecord, Recording, StepRecord};
use activepose_pose::triangulation::TriangulationConfig;
use activepose_sim::drone::Topology;
use activepose_sim::world::{AimSource, MAX_CAMERAS, Placement, WorldConfig};
use activepose_train::policy::{ActionChoice, LearnedPolicy};
use serde::Serialize;

use crate::flags;
use crate::input::InputError;
use activepose_sim::perception::DetectorModel;

/// Run scripted cameras for whole episodes and report the paper's metrics for the target.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in scene (blank, school_gym, urban_street, wilderness) or a scene TOML file.
    #[arg(long, default_value = "blank")]
    pub scene: String,
    /// Number of cameras (1..=32; default 5, or the size of `--topology`).
    #[arg(long)]
    pub cams: Option<usize>,
    /// Number of people, the target included (1..=7).
    #[arg(long, default_value_t = 6)]
    pub humans: usize,
    /// The cameras' policy: `fixed` (the paper's formation, never moving or turning),
    /// `random` (uniformly random moves, aiming by the rule), `rule-based` (the paper's
    /// formation following the team's estimate, 2.5 m away and 2.5 m high), or the path of a
    /// trained checkpoint (`activepose train`'s folder or one of its checkpoints), flown
    /// through the environment it was trained in with its most likely actions.
    #[arg(long, default_value = "fixed")]
    pub policy: String,
    /// Episodes to run: episode k runs with seed + k, as `eval` runs its episodes (the
    /// environment derives the world's seed from it), so a scripted episode here is the one
    /// `eval` scores for the same seed and settings.
    #[arg(long, default_value_t = 2)]
    pub episodes: usize,
    /// Steps per episode. Every episode runs them all, with no early end on a lost target.
    #[arg(long, default_value_t = 500)]
    pub steps: usize,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A larger fixed topology of the paper (sets the camera count; `--cams`, if given, must
    /// match it): two-rings6, octagon8, double-octagon16, two-octagons16, high-outer-ring16,
    /// three-rings24.
    #[arg(long, value_parser = flags::serde_name::<Topology>)]
    pub topology: Option<Topology>,
    /// Scale the fixed formation's distances from the area's centre (cameras re-aimed at it),
    /// in (0, 3].
    #[arg(long, default_value_t = 1.0)]
    pub formation_scale: f32,
    /// Triangulate the team's estimate with RANSAC.
    #[arg(long)]
    pub ransac: bool,
    /// The env version the cameras fly in: `crowd-pose-v6` (scripted cameras' default: masking
    /// on, the deployed team's aiming), `crowd-pose-v5` or `crowd-pose-v4`. A checkpoint flies
    /// in its own unless this names another version with the same observation (v5 and v6
    /// differ only in the aiming), to fly a policy in the other version's world.
    #[arg(long, value_parser = flags::serde_name::<EnvVersion>)]
    pub env_version: Option<EnvVersion>,
    /// The detector model: `fitted` (the default), `crowd-pose-v2` (issue 12's fit) or
    /// `size-independent` (crowd_pose_v1's), for before/after comparisons.
    #[arg(long, value_parser = flags::serde_name::<DetectorModel>, default_value = "fitted")]
    pub detector_model: DetectorModel,
    /// Print one JSON object instead of a summary line.
    #[arg(long)]
    pub json: bool,
    /// Write a recording of every step here (format: docs/recording.md).
    #[arg(long)]
    pub record: Option<std::path::PathBuf>,
    /// Open the first episode in the Rerun viewer when the run ends (as `activepose view`
    /// would open the recording; needs a build with the `viewer` feature). The viewer flags
    /// below apply only with `--view`.
    #[arg(long)]
    pub view: bool,
    /// With `--view`: how to show it.
    #[command(flatten)]
    pub viewer: crate::view_command::ViewerFlags,
}

/// `--policy` values.
/// What `--policy` names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PolicyArg {
    /// The paper's fixed formation (a ring past 5 cameras); cameras never move or turn.
    Fixed,
    /// Uniformly random moves, aiming by the rule at the team's estimate of the target.
    Random,
    /// The rule-based formation at the paper's distance and height.
    RuleBased,
    /// A trained checkpoint.
    Learned(std::path::PathBuf),
}

impl PolicyArg {
    fn parse(value: &str) -> Self {
        match value {
            "fixed" => PolicyArg::Fixed,
            "random" => PolicyArg::Random,
            "rule-based" | "rule_based" => PolicyArg::RuleBased,
            path => PolicyArg::Learned(path.into()),
        }
    }
}

#[derive(Debug, Serialize)]
struct Report {
    /// The env id the episodes ran in.
    env: String,
    scene: String,
    cams: usize,
    humans: usize,
    policy: String,
    episodes: usize,
    steps: usize,
    seed: u64,
    ransac: bool,
    #[serde(flatten)]
    score: PooledScore,
}

/// The env the cameras fly in and their policy: a scripted policy in an env over this
/// command's world, or a learned one in its checkpoint's env settings (padding, masking,
/// reward) over this command's world. Episodes run whole, for every policy: `args.steps`
/// steps, no early end on a lost target.
fn flight(
    scene: &Arc<activepose_sim::scene::Scene>,
    choice: &PolicyArg,
    args: &Args,
    world: WorldConfig,
) -> anyhow::Result<(CrowdPoseEnv, Box<dyn Policy>)> {
    let new_env = |config: EnvConfig| {
        let config =
            EnvConfig { max_episode_steps: args.steps, lost_patience: usize::MAX, ..config };
        CrowdPoseEnv::new(scene.clone(), config, args.seed)
            .map_err(|e| InputError { location: "flags".into(), message: e.to_string() })
    };
    let policy_error = |message: String| InputError { location: "--policy".into(), message };
    Ok(match choice {
        PolicyArg::Learned(path) => {
            let learned = LearnedPolicy::load(path, &args.policy, ActionChoice::Greedy)
                .map_err(|e| policy_error(e.to_string()))?;
            let trained = learned.info().env.version;
            let version = args.env_version.unwrap_or(trained);
            if !version.observes_like(trained) {
                return Err(InputError {
                    location: "--env-version".into(),
                    message: format!(
                        "{} observes differently from {}, which the policy was trained in \
                         (allowed: {1} or, for a v5 or v6 policy, crowd-pose-v5 or crowd-pose-v6)",
                        version.id(),
                        trained.id()
                    ),
                }
                .into());
            }
            let env = new_env(EnvConfig {
                version,
                world: WorldConfig {
                    aim: learned.info().env.world.aim,
                    action_space: learned.info().env.world.action_space,
                    ..world
                },
                ..learned.info().env.clone()
            })?;
            learned.check_fits_observing(&env).map_err(policy_error)?;
            (env, Box::new(learned))
        }
        PolicyArg::Random | PolicyArg::Fixed | PolicyArg::RuleBased => {
            // The baselines' policies, as `eval` flies them.
            let policy: Box<dyn Policy> = match choice {
                PolicyArg::Random => Box::new(RandomMoves::default()),
                PolicyArg::RuleBased => Box::new(RuleBasedFormation::default()),
                _ => Box::new(Fixed),
            };
            let max_cameras = world.cameras.max(EnvConfig::default().max_cameras);
            let version = args.env_version.unwrap_or_default();
            let action_masking = version.masks_by_default();
            let env = new_env(EnvConfig {
                version,
                world,
                max_cameras,
                action_masking,
                ..EnvConfig::default()
            })?;
            (env, policy)
        }
    })
}

/// Runs the command.
///
/// # Errors
/// Bad flags or scene files.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let scene = Arc::new(flags::scene(&args.scene)?);
    let policy = PolicyArg::parse(&args.policy);
    flags::check_range("humans", [args.humans], 1..=7)?;
    if args.view {
        // Before the run, not after it: a build without the viewer says so at once.
        crate::view_command::check_available()?;
    } else {
        args.viewer.check_unused("--view")?;
    }
    flags::check_at_least("episodes", [args.episodes], 1)?;
    flags::check_at_least("steps", [args.steps], 1)?;
    flags::check_positive_at_most("formation-scale", args.formation_scale, 3.0)?;
    let triangulation = if args.ransac {
        TriangulationConfig::with_ransac()
    } else {
        TriangulationConfig::default()
    };
    let topology = args.topology;
    let cams = match (topology, args.cams) {
        (None, cams) => cams.unwrap_or(5),
        (Some(topology), cams) => {
            let size = topology.cameras();
            if let Some(cams) = cams.filter(|&cams| cams != size) {
                let name = flags::flag_name(&topology);
                let allowed = format_args!("{size}, the size of --topology {name}");
                return Err(flags::out_of_range("cams", cams, allowed).into());
            }
            size
        }
    };
    flags::check_range("cams", [cams], 1..=MAX_CAMERAS)?;
    let config = WorldConfig {
        cameras: cams,
        topology,
        humans: args.humans,
        placement: Placement::Fixed,
        formation_scale: args.formation_scale,
        aim: if policy == PolicyArg::Fixed { AimSource::Off } else { AimSource::Estimate },
        triangulation,
        detector: args.detector_model.config(),
        ..WorldConfig::default()
    };
    let (mut env, mut flown) = flight(&scene, &policy, args, config)?;
    let mut pooled = PooledMetrics::default();
    let mut recording = if args.record.is_some() || args.view {
        Some(Recording::new(
            env.world(),
            std::env::args().collect::<Vec<_>>().join(" "),
            args.policy.clone(),
        )?)
    } else {
        None
    };
    for episode in 0..args.episodes {
        let seed = args.seed + episode as u64;
        let mut steps = Vec::new();
        let mut observe = |step: &ObservedStep<'_>| {
            if recording.is_some() {
                // Every run records CTCR as each camera's reward.
                let report = step.report;
                steps.push(StepRecord::new(
                    step.world,
                    report,
                    step.actions,
                    report.ctcr.clone(),
                    &report.target_estimate,
                    step.predicted_target.clone(),
                ));
            }
            pooled.push(step);
        };
        run_policy(&mut env, flown.as_mut(), seed, None, Scoring::Report, Some(&mut observe))?;
        if let Some(recording) = &mut recording {
            recording.episodes.push(EpisodeRecord { seed, steps });
        }
    }
    if let (Some(recording), Some(path)) = (&recording, &args.record) {
        crate::output::write_atomically(path, recording.to_json()?)?;
    }
    let viewer = match (&recording, args.view) {
        (Some(recording), true) => Some(recording),
        _ => None,
    };
    let report = Report {
        env: env.id().to_owned(),
        scene: env.world().scene().config.name.clone(),
        cams,
        humans: args.humans,
        policy: args.policy.clone(),
        episodes: args.episodes,
        steps: pooled.steps(),
        seed: args.seed,
        ransac: args.ransac,
        score: pooled.score(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} cams, {} humans, {} on {}: MPJPE {:.1} mm, success(200 mm) {:.3}, PCK3D(150 mm) {:.3}, lost joints {:.3}, closest camera {:.2} m ({} steps)",
            report.cams,
            report.humans,
            report.policy,
            report.scene,
            report.score.mpjpe_mm.unwrap_or(f64::NAN),
            report.score.success_rate_200mm,
            report.score.pck3d_150mm,
            report.score.lost_joint_ratio,
            report.score.min_camera_human_distance_m,
            report.steps
        );
    }
    if let Some(recording) = viewer {
        crate::view_command::show(recording, 0, &args.viewer)?;
    }
    Ok(())
}
