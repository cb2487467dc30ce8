//! `activepose triangulate --rig calibration.toml --keypoints DIR`: a real rig's recording
//! (anipose's calibration, each camera's 2D keypoints) triangulated frame by frame as
//! aniposelib 0.8 does it, written as anipose's `pose-3d` CSV columns.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use activepose_formats::anipose::read_calibration;
use activepose_formats::keypoints2d::{Keypoints2d, camera_files};
use activepose_pose::reward::RewardConfig;
use activepose_pose::rig::contributions::{frame_contributions, held_out_reprojection};
use activepose_pose::rig::{RigCamera, RigPoint, triangulate_frames};
use serde::Serialize;

use crate::input::InputError;

/// The flags of a rig's recording.
#[derive(Debug, clap::Args)]
pub struct RigArgs {
    /// A real rig's calibration: anipose's (or FreeMoCap's) `calibration.toml`. Triangulates
    /// the recording in `--keypoints` instead of an `--input` file.
    #[arg(long, requires = "keypoints")]
    pub rig: Option<PathBuf>,
    /// The rig's 2D keypoints: a folder with one CSV per camera (DeepLabCut's, or
    /// `frame,joint,x,y[,score]`), each file's name ending with its camera's name.
    #[arg(long, requires = "rig")]
    pub keypoints: Option<PathBuf>,
    /// A TOML table renaming joints, `file_name = "new_name"` (e.g. onto activepose's
    /// 14-joint skeleton); joints it does not name are left out. Default: every joint as named.
    #[arg(long, requires = "rig")]
    pub joints: Option<PathBuf>,
    /// A detection counts only with a score at least this (anipose's `score_threshold`).
    #[arg(long, default_value_t = 0.5, requires = "rig")]
    pub min_score: f64,
}

/// One camera's detections by frame and joint, pixels, thresholded.
type Track = Vec<Vec<Option<[f64; 2]>>>;

/// The rig's cameras, the joint names and every camera's track, frames cut to the shortest
/// camera's (said on standard error when they differ).
///
/// # Errors
/// Unreadable or malformed files, a camera without its keypoint file, or cameras whose files
/// name different joints.
pub fn load(args: &RigArgs) -> anyhow::Result<(Vec<RigCamera>, Vec<String>, Vec<Track>)> {
    let (calibration, dir) =
        (args.rig.as_deref().expect("--rig"), args.keypoints.as_deref().expect("--keypoints"));
    if !(0.0..=1.0).contains(&args.min_score) {
        return Err(InputError {
            location: "--min-score".into(),
            message: format!("{} is outside [0, 1]", args.min_score),
        }
        .into());
    }
    let cameras = read_calibration(calibration)?;
    let names: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
    let files = camera_files(dir, &names)?;
    let map = args.joints.as_deref().map(joint_map).transpose()?;
    let mut joints: Option<(Vec<String>, &Path)> = None;
    let mut tracks = Vec::new();
    for (camera, file) in names.iter().zip(&files) {
        let mut keypoints = Keypoints2d::read(file)?;
        if let Some(map) = &map {
            keypoints = keypoints
                .renamed(map)
                .map_err(|message| InputError { location: file.display().to_string(), message })?;
        }
        match &joints {
            None => joints = Some((keypoints.joints.clone(), file)),
            Some((first, first_file)) if *first != keypoints.joints => {
                return Err(InputError {
                    location: file.display().to_string(),
                    message: format!(
                        "camera `{camera}` has the joints {:?}, {} has {first:?}",
                        keypoints.joints,
                        first_file.display()
                    ),
                }
                .into());
            }
            Some(_) => {}
        }
        let min = args.min_score;
        tracks.push(
            keypoints
                .frames
                .iter()
                .map(|f| {
                    f.iter().map(|d| d.filter(|d| d[2] >= min).map(|d| [d[0], d[1]])).collect()
                })
                .collect::<Track>(),
        );
    }
    let frames = tracks.iter().map(Vec::len).min().unwrap_or(0);
    if tracks.iter().any(|t| t.len() != frames) {
        let counts: Vec<String> =
            names.iter().zip(&tracks).map(|(n, t)| format!("{n}: {}", t.len())).collect();
        eprintln!(
            "the cameras' files hold different numbers of frames ({}); using the first {frames}",
            counts.join(", ")
        );
        for track in &mut tracks {
            track.truncate(frames);
        }
    }
    Ok((cameras, joints.map(|(j, _)| j).unwrap_or_default(), tracks))
}

/// A `--joints` file: a TOML table of strings.
fn joint_map(path: &Path) -> Result<BTreeMap<String, String>, InputError> {
    let text = activepose_formats::read_text(path)?;
    let table: toml::Table = text.parse().map_err(|e| InputError {
        location: path.display().to_string(),
        message: format!("not valid TOML: {e}"),
    })?;
    table
        .into_iter()
        .map(|(from, to)| match to {
            toml::Value::String(to) => Ok((from, to)),
            other => Err(InputError {
                location: format!("{}: {from}", path.display()),
                message: format!("expected the new joint name as a string, got {other}"),
            }),
        })
        .collect()
}

/// anipose's `pose-3d` CSV columns: per joint `{joint}_x, _y, _z` (the rig's unit), `_error`
/// (mean reprojection error, pixels) and `_ncams` (cameras used), then `fnum`; `NaN` and 0 for a
/// joint not triangulated.
pub fn pose_3d_csv(joints: &[String], points: &[Vec<Option<RigPoint>>]) -> String {
    let mut out = String::new();
    for joint in joints {
        let _ = write!(out, "{joint}_x,{joint}_y,{joint}_z,{joint}_error,{joint}_ncams,");
    }
    out.push_str("fnum\n");
    for (frame, row) in points.iter().enumerate() {
        for point in row {
            match point {
                Some(p) => {
                    let _ = write!(
                        out,
                        "{:?},{:?},{:?},{:?},{},",
                        p.point[0],
                        p.point[1],
                        p.point[2],
                        p.error_px,
                        p.cameras.len()
                    );
                }
                None => out.push_str("NaN,NaN,NaN,NaN,0,"),
            }
        }
        let _ = writeln!(out, "{frame}");
    }
    out
}

/// Triangulates the rig's recording and writes the CSV to `output` (standard output when
/// `None`).
///
/// # Errors
/// As [`load`], and output failures.
pub fn run(args: &RigArgs, ransac: bool, output: Option<&Path>) -> anyhow::Result<()> {
    let (cameras, joints, tracks) = load(args)?;
    let points = triangulate_frames(&cameras, &tracks, ransac);
    let csv = pose_3d_csv(&joints, &points);
    match output {
        Some(path) => crate::output::write_atomically(path, csv),
        None => {
            print!("{csv}");
            Ok(())
        }
    }
}

/// One frame's scores in `ctcr --rig`'s output.
#[derive(Debug, Serialize)]
struct FrameScores {
    frame: usize,
    team_reward: f64,
    shapley: Vec<f64>,
    ctcr: Vec<f64>,
    joints: usize,
}

/// `ctcr --rig`'s output.
#[derive(Debug, Serialize)]
struct Contributions {
    cameras: Vec<String>,
    reference: &'static str,
    unit_mm: f64,
    frames: Vec<FrameScores>,
    mean_team_reward: Option<f64>,
    mean_shapley: Vec<Option<f64>>,
    mean_ctcr: Vec<Option<f64>>,
    held_out_reprojection_px: Vec<Option<f64>>,
}

/// Each camera's contribution to the rig's recording (`ctcr --rig`): per frame against the
/// whole rig's RANSAC reconstruction, the mean over the frames that have one, and each
/// camera's held-out reprojection error; JSON to `output` (standard output when `None`).
///
/// # Errors
/// As [`load`], a rig of more cameras than are scored exactly, and output failures.
pub fn contributions(
    args: &RigArgs,
    unit_mm: f64,
    reward: &RewardConfig,
    output: Option<&Path>,
) -> anyhow::Result<()> {
    let (cameras, _, tracks) = load(args)?;
    let reference = triangulate_frames(&cameras, &tracks, true);
    let extrinsics: Vec<_> = cameras.iter().map(RigCamera::extrinsics).collect();
    let mut frames = Vec::new();
    for (f, reference) in reference.iter().enumerate() {
        let undistorted: Vec<Vec<Option<[f64; 2]>>> = cameras
            .iter()
            .zip(&tracks)
            .map(|(c, t)| t[f].iter().map(|p| p.map(|p| c.undistort(p))).collect())
            .collect();
        let points: Vec<Option<[f64; 3]>> =
            reference.iter().map(|r| r.as_ref().map(|r| r.point)).collect();
        if let Some(c) = frame_contributions(&extrinsics, &undistorted, &points, unit_mm, reward)? {
            frames.push(FrameScores {
                frame: f,
                team_reward: c.team_reward,
                shapley: c.shapley,
                ctcr: c.ctcr,
                joints: c.joints,
            });
        }
    }
    let mean = |value: &dyn Fn(&FrameScores) -> f64| -> Option<f64> {
        (!frames.is_empty()).then(|| frames.iter().map(value).sum::<f64>() / frames.len() as f64)
    };
    let result = Contributions {
        cameras: cameras.iter().map(|c| c.name.clone()).collect(),
        reference: "the whole rig's RANSAC reconstruction (aniposelib's triangulate_ransac)",
        unit_mm,
        mean_team_reward: mean(&|f| f.team_reward),
        mean_shapley: (0..cameras.len()).map(|i| mean(&|f| f.shapley[i])).collect(),
        mean_ctcr: (0..cameras.len()).map(|i| mean(&|f| f.ctcr[i])).collect(),
        held_out_reprojection_px: held_out_reprojection(&cameras, &tracks),
        frames,
    };
    crate::output::write_json(&result, output)
}
