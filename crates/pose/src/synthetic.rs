//! Synthetic multi-view observations of one person, for tests, benchmarks and examples.
//!
//! Not the simulator: no crowd, no occlusion geometry. Cameras sit on a ring around a
//! standing person and see every joint with Gaussian pixel noise; a configurable share of
//! keypoints is dropped (confidence 0) or replaced by a confident outlier.

use std::f32::consts::{FRAC_PI_2, TAU};

use activepose_geometry::{Camera, CameraPose, Intrinsics, ProjectionMatrix};
use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::PoseError;
use crate::ctcr::TriangulationGame;
use crate::reward::RewardConfig;
use crate::skeleton::{JOINT_COUNT, rest_pose};
use crate::triangulation::{Keypoint, TriangulationConfig, View, views_of};

/// Detector imperfections of [`ring_scene`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticNoise {
    /// Standard deviation of the pixel noise per axis, pixels.
    pub pixel_sigma: f32,
    /// Probability that a keypoint is not detected (confidence 0).
    pub dropout: f32,
    /// Probability that a detected keypoint is a confident outlier.
    pub outlier_rate: f32,
    /// Largest displacement of an outlier, pixels (uniform in each axis).
    pub outlier_px: f32,
}

impl SyntheticNoise {
    /// Exact detections: no noise, none dropped, no outliers.
    pub const NONE: Self =
        Self { pixel_sigma: 0.0, dropout: 0.0, outlier_rate: 0.0, outlier_px: 0.0 };
}

impl Default for SyntheticNoise {
    /// 2 px noise, 10 % dropped, 5 % outliers up to 40 px.
    fn default() -> Self {
        Self { pixel_sigma: 2.0, dropout: 0.1, outlier_rate: 0.05, outlier_px: 40.0 }
    }
}

/// Cameras, their detections and the truth.
#[derive(Debug, Clone)]
pub struct SyntheticScene {
    /// The cameras.
    pub cameras: Vec<Camera>,
    /// Each camera's projection matrix.
    pub projections: Vec<ProjectionMatrix>,
    /// Each camera's keypoints, one per joint.
    pub keypoints: Vec<Vec<Keypoint>>,
    /// True joint positions, metres.
    pub truth: [Vec3; JOINT_COUNT],
}

impl SyntheticScene {
    /// The views, borrowing from the scene.
    pub fn views(&self) -> Vec<View<'_>> {
        views_of(&self.projections, &self.keypoints)
    }

    /// The scene's reward game with the default triangulation and reward (what the CTCR tests
    /// and benchmarks score).
    ///
    /// # Errors
    /// As [`TriangulationGame::new`].
    pub fn game(&self) -> Result<TriangulationGame, PoseError> {
        TriangulationGame::new(
            &self.views(),
            &self.truth,
            &TriangulationConfig::default(),
            &RewardConfig::default(),
        )
    }
}

/// `cameras` cameras evenly on a circle (two: at a right angle) of `radius_m` around a 1.75 m person at the origin,
/// alternately at 2.5 m and 1.5 m height, each aimed at the person's middle, with detections
/// drawn from `noise` with `seed`.
///
/// # Panics
/// When `radius_m` is not positive (a camera would sit on the aim point).
pub fn ring_scene(
    cameras: usize,
    radius_m: f32,
    noise: SyntheticNoise,
    seed: u64,
) -> SyntheticScene {
    assert!(radius_m > 0.0, "the ring radius must be positive");
    let truth = rest_pose(1.75);
    let aim = Vec3::new(0.0, 0.0, 1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pixel = Normal::new(0.0, noise.pixel_sigma.max(0.0)).expect("finite sigma");
    let cameras: Vec<Camera> = (0..cameras)
        .map(|i| {
            // Two cameras at a right angle (the paper's pair), more evenly around.
            let spacing = if cameras == 2 { FRAC_PI_2 } else { TAU / cameras as f32 };
            let angle = spacing * i as f32 + 0.1;
            let height = if i % 2 == 0 { 2.5 } else { 1.5 };
            let position = Vec3::new(radius_m * angle.cos(), radius_m * angle.sin(), height);
            let pose =
                CameraPose::looking_at(position, aim).expect("camera away from the aim point");
            Camera::from_pose(Intrinsics::default(), &pose)
        })
        .collect();
    let keypoints = cameras
        .iter()
        .map(|camera| {
            truth
                .iter()
                .map(|p| {
                    let Some(uv) = camera.project(*p) else {
                        return Keypoint::MISSING;
                    };
                    if rng.random::<f32>() < noise.dropout {
                        return Keypoint::MISSING;
                    }
                    let jitter = Vec2::new(pixel.sample(&mut rng), pixel.sample(&mut rng));
                    if rng.random::<f32>() < noise.outlier_rate {
                        let shift = Vec2::new(
                            rng.random_range(-1.0..=1.0f32),
                            rng.random_range(-1.0..=1.0f32),
                        ) * noise.outlier_px;
                        return Keypoint::detected(uv + shift, 0.8);
                    }
                    Keypoint::detected(uv + jitter, 0.9)
                })
                .collect()
        })
        .collect();
    let projections = cameras.iter().map(Camera::projection_matrix).collect();
    SyntheticScene { cameras, projections, keypoints, truth }
}
