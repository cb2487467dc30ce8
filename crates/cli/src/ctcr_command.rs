//! `activepose ctcr`: each camera's contribution to a multi-view reconstruction.

use activepose_pose::ctcr::{TriangulationGame, ctcr};
use activepose_pose::metrics::{FrameMetrics, LostJoints};
use activepose_pose::reward::{RewardAggregation, RewardConfig};
use activepose_pose::shapley::{SamplingConfig, ShapleyMethod};
use activepose_pose::triangulation::triangulate;
use clap::ValueEnum;
use serde::Serialize;

use crate::input::InputError;
use crate::output;
use crate::triangulate_command::MultiviewArgs;
use activepose_formats::multiview;

/// Help text of the command (`--help`): what it reads and writes.
pub const LONG_ABOUT: &str = r#"Score every camera: the team reward r(N) of all cameras, each camera's Shapley value phi
of the team reward over all camera subsets, and its CTCR = n * phi (the paper's reward).

INPUT (JSON): as for `triangulate`, plus "ground_truth": [[x, y, z], ...] (metres, one per
joint).

OUTPUT (JSON): {"team_reward": r, "shapley": [...], "ctcr": [...], "mpjpe_mm": m | null,
"lost_joints": k, "method": "exact" | "sampled", "orders": o, "standard_error": [...] | null}.
r(X) = 1 - mean over joints of GM(error), GM(e) = 2 (e/c)^2 / ((e/c)^2 + 4), a lost joint
scoring 2, and r = 0 for fewer than two cameras. MPJPE is over the joints all cameras
reconstruct. Full description: docs/cli-formats.md.

A REAL RIG instead (no ground truth): --rig calibration.toml --keypoints DIR (as for
`triangulate`; --unit-mm gives the calibration's unit, 1 for millimetres) scores every frame
against the whole rig's RANSAC reconstruction (a camera is then paid for agreeing with the
rest) and gives each camera's held-out reprojection error (its detections against the point
the other cameras triangulate), which has no such bias: {"cameras": [...], "frames": [{"frame",
"team_reward", "shapley", "ctcr", "joints"}, ...], "mean_shapley", "mean_ctcr",
"held_out_reprojection_px": [...]}. docs/real-rigs.md."#;

/// Options of `ctcr` (its help text is [`LONG_ABOUT`]).
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub views: MultiviewArgs,
    /// Geman-McClure scale c, millimetres.
    #[arg(long, default_value_t = 50.0)]
    pub gm_scale_mm: f64,
    /// Per-joint GM (the authors' code) or GM of the MPJPE (the paper's formula).
    #[arg(long, value_enum, default_value_t = AggregationArg::PerJoint)]
    pub aggregation: AggregationArg,
    /// Teams up to this size are scored exactly (2^n subsets); larger ones are sampled.
    #[arg(long, default_value_t = 12)]
    pub max_exact: usize,
    /// Random orders drawn by the sampler for larger teams (at most, with --tolerance).
    #[arg(long, default_value_t = 16)]
    pub orders: usize,
    /// Stop sampling a joint's subset game once every camera's standard error in it is at
    /// most this (the team reward's are smaller still); 0 draws all --orders.
    #[arg(long, default_value_t = 0.0)]
    pub tolerance: f64,
    /// Seed of the sampler.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A real rig's recording instead of an `--input` file.
    #[command(flatten)]
    pub rig: crate::rig_triangulate::RigArgs,
    /// The rig calibration's unit of length in millimetres (1: millimetres, 1000: metres).
    #[arg(long, default_value_t = 1.0, requires = "rig")]
    pub unit_mm: f64,
}

/// `--aggregation` values.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum AggregationArg {
    /// 1 - mean_j GM(e_j).
    PerJoint,
    /// 1 - GM(MPJPE).
    Mpjpe,
}

#[derive(Debug, Serialize)]
struct Output {
    team_reward: f64,
    shapley: Vec<f64>,
    ctcr: Vec<f64>,
    mpjpe_mm: Option<f32>,
    lost_joints: usize,
    method: &'static str,
    orders: usize,
    standard_error: Option<Vec<f64>>,
}

/// Runs the command.
///
/// # Errors
/// Bad input or flags ([`InputError`]) and output failures.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let flag_error = |message: String| InputError { location: "flags".into(), message };
    let aggregation = match args.aggregation {
        AggregationArg::PerJoint => RewardAggregation::PerJoint,
        AggregationArg::Mpjpe => RewardAggregation::Mpjpe,
    };
    let reward = RewardConfig { gm_scale_mm: args.gm_scale_mm, aggregation };
    reward.validate().map_err(|e| flag_error(e.to_string()))?;
    if args.rig.rig.is_some() {
        if args.views.input.is_some() {
            return Err(flag_error(
                "give either --input or --rig with --keypoints, not both".into(),
            )
            .into());
        }
        if !(args.unit_mm.is_finite() && args.unit_mm > 0.0) {
            return Err(InputError {
                location: "--unit-mm".into(),
                message: format!("{} is not a positive length", args.unit_mm),
            }
            .into());
        }
        return crate::rig_triangulate::contributions(
            &args.rig,
            args.unit_mm,
            &reward,
            args.views.output.as_deref(),
        );
    }
    let input = multiview::read(args.views.input()?)?;
    let Some(truth) = input.ground_truth.as_deref() else {
        return Err(InputError {
            location: args.views.input()?.display().to_string(),
            message:
                "`ctcr` needs \"ground_truth\": [[x, y, z], ...] (one point per joint, metres)"
                    .into(),
        }
        .into());
    };
    if args.orders == 0 {
        return Err(flag_error("--orders must be at least 1".into()).into());
    }
    let triangulation = args.views.config();
    triangulation.validate().map_err(|e| flag_error(e.to_string()))?;
    let views = input.views();
    let mut game = TriangulationGame::new(&views, truth, &triangulation, &reward)?;
    let min_orders = if args.tolerance > 0.0 { 2.min(args.orders) } else { args.orders };
    let sampling = SamplingConfig {
        min_orders,
        max_orders: args.orders,
        tolerance: args.tolerance,
        seed: args.seed,
    };
    sampling.validate().map_err(|e| flag_error(e.to_string()))?;
    let method = ShapleyMethod::Auto { max_exact_players: args.max_exact, sampling };
    let scores = ctcr(&mut game, &method)?;
    let full = triangulate(&views, &triangulation)?;
    let frame = FrameMetrics::new(&full.positions(), truth, LostJoints::Exclude)?;
    let output = Output {
        team_reward: scores.team_reward,
        shapley: scores.shapley,
        ctcr: scores.ctcr,
        mpjpe_mm: frame.mpjpe_mm,
        lost_joints: frame.lost_joints,
        method: if scores.orders == 0 { "exact" } else { "sampled" },
        orders: scores.orders,
        standard_error: scores.standard_error,
    };
    output::write_json(&output, args.views.output.as_deref())
}
