//! `activepose place`: where one more camera would help a real rig most (eval's
//! `placement`): a grid of candidate places around the subject, each scored by the CTCR a
//! camera there would earn on the rig's recording, simulated with the detector model.

use std::path::PathBuf;

use activepose_eval::placement::{PlacementConfig, PlacementReport, place};
use activepose_pose::reward::RewardConfig;
use activepose_pose::rig::triangulate_frames;
use activepose_pose::skeleton::{JOINT_COUNT, Joint};
use anyhow::Context;

use crate::input::InputError;
use crate::rig_triangulate::RigArgs;

/// Help text of the command (`--help`).
pub const LONG_ABOUT: &str = r#"Where would one more camera help this rig most? Reads a rig's calibration and 2D keypoints
(as `triangulate --rig`), reconstructs the recording with RANSAC, and stands a simulated
subject in every frame where all 14 of activepose's joints are reconstructed (map your
detector's names onto left_shoulder ... right_eye with --joints; COCO's names already match).
Up is found from the cameras' image rows (or the subject, or --up); the ground frame's x
points at the first camera. Every candidate place of a grid (azimuths every --azimuth-step
degrees around the subject, at --radii metres and --heights metres above the ground; by
default 0.7, 1 and 1.3 times the rig's median distance and its median height +- 1 m) gets a
camera with the intrinsics of --like, looking at the subject's mean centre. The rig's cameras
and the candidate see the subject through the simulator's detector model (--draws noise
draws per frame, the rig's the same for every candidate), every subset triangulates, and the
candidate's CTCR in the rig plus it is its score.

OUTPUT in --out: placement.csv (every candidate, best first: place in the ground frame and in
the rig's, CTCR, Shapley value, the whole rig's team reward, MPJPE and lost joints with it and
their change from the rig alone), placement.json (the same with the ground frame, the rig
alone and the settings), placement.png and .svg (the candidates seen from above, one panel
per height, coloured by CTCR, the best ringed, the rig's cameras and the subject's path).
The best few are printed. docs/real-rigs.md."#;

/// Options of `place` (its help text is [`LONG_ABOUT`]).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The rig's recording (--rig and --keypoints are required).
    #[command(flatten)]
    pub rig: RigArgs,
    /// The rig calibration's unit of length in millimetres (1: millimetres, 1000: metres).
    #[arg(long, default_value_t = 1.0)]
    pub unit_mm: f64,
    /// Degrees between candidate azimuths.
    #[arg(long, default_value_t = 15.0)]
    pub azimuth_step: f64,
    /// Candidate distances from the subject, metres, comma-separated (default: 0.7, 1 and 1.3
    /// times the rig's median).
    #[arg(long, value_delimiter = ',')]
    pub radii: Vec<f64>,
    /// Candidate heights above the ground, metres, comma-separated (default: the rig's median
    /// height and 1 m either side).
    #[arg(long, value_delimiter = ',')]
    pub heights: Vec<f64>,
    /// Noise draws of the detector model per frame.
    #[arg(long, default_value_t = 4)]
    pub draws: usize,
    /// At most this many frames, evenly spread over the recording, are simulated.
    #[arg(long, default_value_t = 100)]
    pub frames: usize,
    /// Seed of the detector model's noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// The camera whose intrinsics the candidate has (default: the first).
    #[arg(long)]
    pub like: Option<String>,
    /// Up in the rig's frame, `x,y,z` (default: found from the cameras and the subject).
    #[arg(long, value_delimiter = ',', num_args = 3)]
    pub up: Option<Vec<f64>>,
    /// How many of the best places to print and ring in the figure.
    #[arg(long, default_value_t = 5)]
    pub best: usize,
    /// Geman-McClure scale of the team reward, millimetres.
    #[arg(long, default_value_t = 50.0)]
    pub gm_scale_mm: f64,
    /// Folder for placement.csv, placement.json and the figure (made if missing).
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs the command.
///
/// # Errors
/// Bad input or flags ([`InputError`]), a recording without whole frames, and output failures.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let flag = |location: &str, message: String| InputError { location: location.into(), message };
    if args.rig.rig.is_none() || args.rig.keypoints.is_none() {
        return Err(flag(
            "flags",
            "`place` needs --rig calibration.toml and --keypoints DIR".into(),
        )
        .into());
    }
    let reward = RewardConfig { gm_scale_mm: args.gm_scale_mm, ..RewardConfig::default() };
    reward.validate().map_err(|e| flag("--gm-scale-mm", e.to_string()))?;
    let (cameras, joints, tracks) = crate::rig_triangulate::load(&args.rig)?;
    let missing: Vec<&str> =
        Joint::ALL.iter().map(|j| j.name()).filter(|n| !joints.iter().any(|j| j == n)).collect();
    if !missing.is_empty() {
        return Err(flag(
            &args.rig.keypoints.as_deref().expect("checked").display().to_string(),
            format!(
                "the keypoint files name no {} (they name {}); map the detector's joint names onto activepose's 14 with --joints map.toml",
                missing.join(", "),
                joints.join(", ")
            ),
        )
        .into());
    }
    let like = match &args.like {
        None => 0,
        Some(name) => cameras.iter().position(|c| &c.name == name).ok_or_else(|| {
            let names: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
            flag("--like", format!("no camera `{name}` in the rig (it has {})", names.join(", ")))
        })?,
    };
    let index: Vec<usize> = Joint::ALL
        .iter()
        .map(|j| joints.iter().position(|n| n == j.name()).expect("checked above"))
        .collect();
    let reconstruction = triangulate_frames(&cameras, &tracks, true);
    let skeletons: Vec<[Option<[f64; 3]>; JOINT_COUNT]> = reconstruction
        .iter()
        .map(|frame| std::array::from_fn(|j| frame[index[j]].as_ref().map(|p| p.point)))
        .collect();
    let config = PlacementConfig {
        azimuth_step_deg: args.azimuth_step,
        radii_m: args.radii.clone(),
        heights_m: args.heights.clone(),
        draws: args.draws,
        max_frames: args.frames,
        seed: args.seed,
        like,
        up: args.up.as_ref().map(|u| [u[0], u[1], u[2]]),
        unit_mm: args.unit_mm,
        reward,
        ..PlacementConfig::default()
    };
    let report = place(&cameras, &skeletons, &config).map_err(|e| flag("place", e.to_string()))?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("making {}", args.out.display()))?;
    crate::output::write_atomically(&args.out.join("placement.csv"), report.csv())?;
    let json = serde_json::json!({
        "command": std::iter::once("activepose".to_owned())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" "),
        "settings": {
            "azimuth_step_deg": config.azimuth_step_deg,
            "draws": config.draws,
            "max_frames": config.max_frames,
            "seed": config.seed,
            "like": report.like,
            "unit_mm": config.unit_mm,
            "gm_scale_mm": config.reward.gm_scale_mm,
            "min_score": args.rig.min_score,
        },
        "report": report,
        "ranking": report.ranking(),
    });
    crate::output::write_json(&json, Some(&args.out.join("placement.json")))?;
    report.write_figure(&args.out, "placement", args.best)?;
    print!("{}", summary(&report, args.best, reconstruction.len(), config.draws));
    println!("written: {}/placement.{{csv,json,png,svg}}", args.out.display());
    Ok(())
}

/// What the command prints: the frame, the rig alone, and the best places.
fn summary(report: &PlacementReport, best: usize, frames: usize, draws: usize) -> String {
    use std::fmt::Write as _;
    let mm = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.1}"));
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{} of {frames} frames simulated ({} noise draws each against the {} candidates); up from {}, subject {:.2} m tall",
        report.frames.len(),
        draws,
        report.candidates.len(),
        report.up_source,
        report.stature_m
    );
    let _ = writeln!(
        out,
        "the rig alone: team reward {:.3}, MPJPE {} mm, {:.1} % of joints lost",
        report.rig.team_reward,
        mm(report.rig.mpjpe_mm),
        100.0 * report.rig.lost_share
    );
    let _ = writeln!(
        out,
        "rank  azimuth  radius  height     x      y      z  (ground frame, m)   CTCR   team reward   MPJPE (mm)"
    );
    for (rank, &k) in report.ranking().iter().take(best).enumerate() {
        let c = &report.candidates[k];
        let _ = writeln!(
            out,
            "{:>4}  {:>5.0} deg {:>5.2} m {:>5.2} m {:>6.2} {:>6.2} {:>6.2}                   {:>6.3}  {:>6.3} ({:+.3})  {} ({:+.1})",
            rank + 1,
            c.azimuth_deg,
            c.radius_m,
            c.height_m,
            c.position_m[0],
            c.position_m[1],
            c.position_m[2],
            c.ctcr,
            c.with_it.team_reward,
            c.with_it.team_reward - report.rig.team_reward,
            mm(c.with_it.mpjpe_mm),
            c.with_it.mpjpe_mm.zip(report.rig.mpjpe_mm).map_or(0.0, |(a, b)| a - b),
        );
    }
    out
}
