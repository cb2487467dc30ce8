//! `activepose triangulate`: 3D joints from calibrated multi-view keypoints.

use std::path::PathBuf;

use activepose_pose::triangulation::{
    DltSolver, RansacConfig, TriangulationConfig, Weighting, triangulate,
};
use clap::ValueEnum;
use serde::Serialize;

use crate::{input, output};

/// Help text of the command (`--help`): what it reads and writes.
pub const LONG_ABOUT: &str = r#"Triangulate every joint from every camera's 2D keypoints.

INPUT (JSON): {"cameras": [{"K": 3x3, "R": 3x3, "t": [3]}, ...], "views": [{"keypoints":
[[u, v, conf], ...]}, ...]} with x_cam = R x_world + t in metres, one view per camera, the
same joints in every view, conf 0 for "not detected".

A REAL RIG instead: --rig calibration.toml (anipose's or FreeMoCap's) --keypoints DIR (one CSV
per camera, DeepLabCut's or frame,joint,x,y[,score], each file's name ending with its camera's
name) triangulates every frame as aniposelib 0.8 does (points undistorted with OpenCV's model,
the homogeneous DLT on normalised coordinates; with --ransac its triangulate_ransac) and writes
anipose's pose-3d CSV columns ({joint}_x, _y, _z, _error, _ncams, ..., fnum). docs/real-rigs.md.

OUTPUT (JSON): {"joints": [[x, y, z] | null, ...], "reprojection_error_px": [e | null, ...],
"views_used": [[i, ...], ...]}; null marks a lost joint (fewer than two usable views, or
degenerate geometry). Full description: docs/cli-formats.md."#;

/// Triangulate every joint from every camera's 2D keypoints.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub views: MultiviewArgs,
    /// Reject outlier views with RANSAC over view pairs.
    #[arg(long)]
    pub ransac: bool,
    /// RANSAC inlier threshold, pixels (of the `--input` file's RANSAC; a rig's is
    /// aniposelib's, which keeps the cameras' subset of smallest reprojection error).
    #[arg(long, default_value_t = 5.0, requires = "ransac")]
    pub ransac_threshold_px: f32,
    /// A real rig's recording instead of an `--input` file.
    #[command(flatten)]
    pub rig: crate::rig_triangulate::RigArgs,
}

/// Options of the commands that triangulate a multi-view file (`triangulate`, `ctcr`): where
/// they read it, how they triangulate it and where they write their result.
#[derive(Debug, clap::Args)]
pub struct MultiviewArgs {
    /// Input JSON file (`-` for standard input).
    #[arg(long)]
    pub input: Option<PathBuf>,
    /// Write the result here instead of standard output.
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Keypoints are used only with a confidence strictly above this.
    #[arg(long, default_value_t = 0.3)]
    pub min_confidence: f32,
    /// Row weighting of the DLT.
    #[arg(long, value_enum, default_value_t = WeightingArg::Uniform)]
    pub weighting: WeightingArg,
    /// Which DLT solution: the smallest singular vector, or linear least squares (w = 1).
    #[arg(long, value_enum, default_value_t = SolverArg::Svd)]
    pub solver: SolverArg,
}

/// `--solver` values.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum SolverArg {
    /// Right singular vector of the smallest singular value (the paper's DLT).
    Svd,
    /// Linear least squares with the homogeneous coordinate fixed to 1 (faster).
    LinearLs,
}

/// `--weighting` values.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum WeightingArg {
    /// Every usable view counts the same.
    Uniform,
    /// Each view's rows are scaled by its confidence.
    Confidence,
}

impl MultiviewArgs {
    /// The `--input` file, which the command needs.
    ///
    /// # Errors
    /// When `--input` was not given.
    pub fn input(&self) -> Result<&std::path::Path, input::InputError> {
        self.input.as_deref().ok_or_else(|| input::InputError {
            location: "--input".into(),
            message: "missing: give the multi-view JSON file, or --rig with --keypoints".into(),
        })
    }

    /// The triangulation settings these flags describe (without RANSAC).
    pub fn config(&self) -> TriangulationConfig {
        let weighting = match self.weighting {
            WeightingArg::Uniform => Weighting::Uniform,
            WeightingArg::Confidence => Weighting::Confidence,
        };
        let solver = match self.solver {
            SolverArg::Svd => DltSolver::Svd,
            SolverArg::LinearLs => DltSolver::LinearLeastSquares,
        };
        TriangulationConfig {
            min_confidence: self.min_confidence,
            weighting,
            solver,
            ransac: None,
            ..TriangulationConfig::default()
        }
    }
}

#[derive(Debug, Serialize)]
struct Output {
    joints: Vec<Option<[f32; 3]>>,
    reprojection_error_px: Vec<Option<f32>>,
    views_used: Vec<Vec<usize>>,
}

/// Runs the command.
///
/// # Errors
/// Bad input or flags ([`input::InputError`]) and output failures.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if args.rig.rig.is_some() {
        if args.views.input.is_some() {
            return Err(input::InputError {
                location: "--input".into(),
                message: "give either --input or --rig with --keypoints, not both".into(),
            }
            .into());
        }
        return crate::rig_triangulate::run(&args.rig, args.ransac, args.views.output.as_deref());
    }
    let input = activepose_formats::multiview::read(args.views.input()?)?;
    let mut config = args.views.config();
    if args.ransac {
        config.ransac = Some(RansacConfig {
            reprojection_threshold_px: args.ransac_threshold_px,
            ..RansacConfig::default()
        });
    }
    config
        .validate()
        .map_err(|e| input::InputError { location: "flags".into(), message: e.to_string() })?;
    let result = triangulate(&input.views(), &config)?;
    let output = Output {
        joints: result.joints.iter().map(|j| j.map(|j| j.position.to_array())).collect(),
        reprojection_error_px: result
            .joints
            .iter()
            .map(|j| j.map(|j| j.reprojection_error_px))
            .collect(),
        views_used: result
            .joints
            .iter()
            .map(|j| j.map_or_else(Vec::new, |j| j.views.iter().collect()))
            .collect(),
    };
    output::write_json(&output, args.views.output.as_deref())
}
