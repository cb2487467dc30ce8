//! `activepose simulate`: scripted cameras in a simulated crowd, with the paper's metrics.

use std::sync::Arc;

use activepose_pose::metrics::{FrameMetrics, LostJoints, MetricAccumulator};
use activepose_pose::triangulation::TriangulationConfig;
use activepose_sim::drone::Topology;
use activepose_sim::world::{AimSource, MAX_CAMERAS, Placement, World, WorldConfig};
use clap::ValueEnum;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::recording::{EpisodeRecord, Recording, StepRecord};

use crate::calibrate_command::DetectorModel;
use activepose_baselines::Policy;
use activepose_env::{CrowdPoseEnv, EnvConfig};
use activepose_train::policy::{ActionChoice, LearnedPolicy};

use crate::flags;
use crate::input::InputError;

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
    /// `random` (uniformly random moves, aiming by the rule), or the path of a trained
    /// checkpoint (`activepose train`'s folder or one of its checkpoints), flown through the
    /// environment with its most likely actions.
    #[arg(long, default_value = "fixed")]
    pub policy: String,
    /// Episodes to run (episode k is seeded with seed + k).
    #[arg(long, default_value_t = 2)]
    pub episodes: usize,
    /// Steps per episode. Every episode runs them all: `simulate` steps the world itself, with
    /// no early end on a lost target (`eval` applies the environment's episode rules).
    #[arg(long, default_value_t = 500)]
    pub steps: usize,
    /// Seed of the first episode.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A larger fixed topology of the paper (sets the camera count; `--cams`, if given, must
    /// match it): two-rings6, octagon8, double-octagon16, two-octagons16, high-outer-ring16,
    /// three-rings24.
    #[arg(long, value_enum)]
    pub topology: Option<TopologyArg>,
    /// Scale the fixed formation's distances from the area's centre (cameras re-aimed at it),
    /// in (0, 3].
    #[arg(long, default_value_t = 1.0)]
    pub formation_scale: f32,
    /// Triangulate the team's estimate with RANSAC.
    #[arg(long)]
    pub ransac: bool,
    /// The detector model: the fitted default, or crowd_pose_v2's or crowd_pose_v1's that it
    /// replaced (for before/after comparisons).
    #[arg(long, value_enum, default_value_t = DetectorModel::Fitted)]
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

/// `--topology` values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TopologyArg {
    /// 6 cameras.
    TwoRings6,
    /// 8 cameras.
    Octagon8,
    /// 16 cameras.
    DoubleOctagon16,
    /// 16 cameras.
    TwoOctagons16,
    /// 16 cameras.
    HighOuterRing16,
    /// 24 cameras.
    ThreeRings24,
}

impl TopologyArg {
    fn topology(self) -> Topology {
        match self {
            TopologyArg::TwoRings6 => Topology::TwoRings6,
            TopologyArg::Octagon8 => Topology::Octagon8,
            TopologyArg::DoubleOctagon16 => Topology::DoubleOctagon16,
            TopologyArg::TwoOctagons16 => Topology::TwoOctagons16,
            TopologyArg::HighOuterRing16 => Topology::HighOuterRing16,
            TopologyArg::ThreeRings24 => Topology::ThreeRings24,
        }
    }
}

/// `--policy` values.
/// What `--policy` names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PolicyArg {
    /// The paper's fixed formation (a ring past 5 cameras); cameras never move or turn.
    Fixed,
    /// Uniformly random moves, aiming by the rule at the team's estimate of the target.
    Random,
    /// A trained checkpoint.
    Learned(std::path::PathBuf),
}

impl PolicyArg {
    fn parse(value: &str) -> Self {
        match value {
            "fixed" => PolicyArg::Fixed,
            "random" => PolicyArg::Random,
            path => PolicyArg::Learned(path.into()),
        }
    }
}

#[derive(Debug, Serialize)]
struct Report {
    scene: String,
    cams: usize,
    humans: usize,
    policy: String,
    episodes: usize,
    steps: usize,
    seed: u64,
    ransac: bool,
    /// Mean per-frame MPJPE over frames with at least one reconstructed joint, mm.
    mpjpe_mm: Option<f64>,
    success_rate_200mm: f64,
    pck3d_150mm: f64,
    lost_joint_ratio: f64,
    /// Smallest camera-to-person distance over the whole run, metres.
    min_camera_human_distance_m: f32,
    team_reward_mean: f64,
}

/// One step as driven: the actions taken, the world's report, and the policy's prediction of
/// the target's centre after the step (learned policies only).
struct Stepped {
    actions: Vec<Vec<usize>>,
    report: activepose_sim::world::StepReport,
    predicted: Option<Vec<[f32; 2]>>,
}

/// What steps the world: scripted cameras on the world itself, or a learned policy through
/// the environment (which builds its observations).
enum Driver {
    Scripted(Box<World>),
    Learned {
        env: Box<CrowdPoseEnv>,
        policy: Box<LearnedPolicy>,
        observations: Vec<Vec<f32>>,
    },
}

impl Driver {
    fn world(&self) -> &World {
        match self {
            Driver::Scripted(world) => world,
            Driver::Learned { env, .. } => env.world(),
        }
    }

    fn reset(&mut self, seed: u64) -> anyhow::Result<()> {
        match self {
            Driver::Scripted(world) => world.reset(seed)?,
            Driver::Learned {
                env,
                policy,
                observations,
            } => {
                *observations = env.reset(Some(seed), None)?.0;
                policy.reset(seed);
            }
        }
        Ok(())
    }

    /// Steps the world.
    fn step(
        &mut self,
        choice: &PolicyArg,
        cams: usize,
        rng: &mut ChaCha8Rng,
    ) -> anyhow::Result<Stepped> {
        match self {
            Driver::Scripted(world) => {
                let actions: Vec<Vec<usize>> = (0..cams)
                    .map(|_| match choice {
                        PolicyArg::Random => (0..3).map(|_| rng.random_range(0..3)).collect(),
                        _ => vec![1, 1, 1],
                    })
                    .collect();
                let report = world.step(&actions)?;
                Ok(Stepped {
                    actions,
                    report,
                    predicted: None,
                })
            }
            Driver::Learned {
                env,
                policy,
                observations,
            } => {
                let actions = policy.act(env, observations);
                let predicted = policy.predicted_target();
                let (step, report) = env.step_with_report(&actions)?;
                *observations = step.observations;
                Ok(Stepped {
                    actions,
                    report,
                    predicted,
                })
            }
        }
    }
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
    let topology = args.topology.map(TopologyArg::topology);
    let cams = match (args.topology, args.cams) {
        (None, cams) => cams.unwrap_or(5),
        (Some(topology), cams) => {
            let size = topology.topology().cameras();
            if let Some(cams) = cams.filter(|&cams| cams != size) {
                let name = topology
                    .to_possible_value()
                    .map(|v| v.get_name().to_owned());
                return Err(flags::out_of_range(
                    "cams",
                    cams,
                    format_args!(
                        "{size}, the size of --topology {}",
                        name.unwrap_or_default()
                    ),
                )
                .into());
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
        aim: if policy == PolicyArg::Fixed {
            AimSource::Off
        } else {
            AimSource::Estimate
        },
        triangulation,
        detector: args.detector_model.config(),
        ..WorldConfig::default()
    };
    let flag_error = |e: &dyn std::fmt::Display| InputError {
        location: "flags".into(),
        message: e.to_string(),
    };
    let mut driver =
        match &policy {
            PolicyArg::Learned(path) => {
                let learned = LearnedPolicy::load(path, &args.policy, ActionChoice::Greedy)
                    .map_err(|e| InputError {
                        location: "--policy".into(),
                        message: e.to_string(),
                    })?;
                // The checkpoint's env settings (padding, masking, reward), this command's world;
                // episodes run whole, as for scripted cameras.
                let env_config = EnvConfig {
                    world: WorldConfig {
                        aim: learned.info().env.world.aim,
                        action_space: learned.info().env.world.action_space,
                        ..config
                    },
                    max_episode_steps: args.steps,
                    lost_patience: usize::MAX,
                    ..learned.info().env.clone()
                };
                let env =
                    CrowdPoseEnv::new(scene, env_config, args.seed).map_err(|e| flag_error(&e))?;
                learned.check_fits(&env).map_err(|e| InputError {
                    location: "--policy".into(),
                    message: e,
                })?;
                Driver::Learned {
                    env: Box::new(env),
                    policy: Box::new(learned),
                    observations: Vec::new(),
                }
            }
            _ => Driver::Scripted(Box::new(
                World::new(scene, config, args.seed).map_err(|e| flag_error(&e))?,
            )),
        };
    let mut metrics = MetricAccumulator::default();
    let mut closest = f32::INFINITY;
    let mut reward_sum = 0.0;
    let mut frames = 0usize;
    let mut recording = if args.record.is_some() || args.view {
        Some(Recording::new(
            driver.world(),
            std::env::args().collect::<Vec<_>>().join(" "),
            args.policy.clone(),
        )?)
    } else {
        None
    };
    for episode in 0..args.episodes {
        let seed = args.seed + episode as u64;
        driver.reset(seed)?;
        if let Some(recording) = &mut recording {
            recording.episodes.push(EpisodeRecord {
                seed,
                steps: Vec::new(),
            });
        }
        let mut policy_rng = ChaCha8Rng::seed_from_u64(seed);
        policy_rng.set_stream(activepose_sim::streams::SIMULATE_MOVES);
        for _ in 0..args.steps {
            let Stepped {
                actions,
                report,
                predicted,
            } = driver.step(&policy, cams, &mut policy_rng)?;
            if let Some(recording) = &mut recording {
                // Scripted runs report CTCR as each camera's reward.
                let record = StepRecord::new(
                    driver.world(),
                    &report,
                    &actions,
                    report.ctcr.clone(),
                    &report.target_estimate,
                    predicted,
                );
                if let Some(episode) = recording.episodes.last_mut() {
                    episode.steps.push(record);
                }
            }
            let frame = FrameMetrics::new(
                &report.target_estimate,
                &report.target_truth,
                LostJoints::Exclude,
            )?;
            metrics.push(&frame);
            closest = closest.min(report.min_camera_human_distance_m);
            reward_sum += report.team_reward;
            frames += 1;
        }
    }
    if let (Some(recording), Some(path)) = (&recording, &args.record) {
        crate::output::write_json_compact(recording, path)?;
    }
    let viewer = match (&recording, args.view) {
        (Some(recording), true) => Some(recording),
        _ => None,
    };
    let summary = metrics.summary();
    let pck150 = summary
        .pck3d
        .iter()
        .find(|(t, _)| *t == 150.0)
        .map_or(0.0, |(_, v)| *v);
    let report = Report {
        scene: driver.world().scene().config.name.clone(),
        cams,
        humans: args.humans,
        policy: args.policy.clone(),
        episodes: args.episodes,
        steps: frames,
        seed: args.seed,
        ransac: args.ransac,
        mpjpe_mm: summary.mpjpe_mm,
        success_rate_200mm: summary.success_rate,
        pck3d_150mm: pck150,
        lost_joint_ratio: summary.lost_joint_ratio,
        min_camera_human_distance_m: closest,
        team_reward_mean: reward_sum / frames as f64,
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
            report.mpjpe_mm.unwrap_or(f64::NAN),
            report.success_rate_200mm,
            report.pck3d_150mm,
            report.lost_joint_ratio,
            report.min_camera_human_distance_m,
            report.steps
        );
    }
    if let Some(recording) = viewer {
        crate::view_command::show(recording, 0, &args.viewer)?;
    }
    Ok(())
}
