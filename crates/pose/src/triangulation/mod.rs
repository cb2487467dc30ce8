//! Multi-view triangulation of 2D keypoints: DLT, confidence-weighted DLT and RANSAC.
//!
//! ```
//! use activepose_geometry::{Camera, CameraPose, Intrinsics};
//! use activepose_pose::triangulation::{triangulate, Keypoint, TriangulationConfig, View};
//! use glam::Vec3;
//!
//! let truth = Vec3::new(0.2, -0.1, 1.4);
//! let cameras: Vec<Camera> = [Vec3::new(4.0, 0.0, 2.5), Vec3::new(0.0, 4.0, 2.5)]
//!     .map(|c| Camera::from_pose(Intrinsics::default(), &CameraPose::looking_at(c, Vec3::Z).unwrap()))
//!     .to_vec();
//! let projections: Vec<_> = cameras.iter().map(Camera::projection_matrix).collect();
//! let keypoints: Vec<[Keypoint; 1]> = cameras
//!     .iter()
//!     .map(|c| [Keypoint::detected(c.project(truth).unwrap(), 0.9)])
//!     .collect();
//! let views: Vec<View> = projections.iter().zip(&keypoints)
//!     .map(|(p, k)| View { projection: p, keypoints: k })
//!     .collect();
//! let result = triangulate(&views, &TriangulationConfig::default()).unwrap();
//! let joint = result.joints[0].unwrap();
//! assert!((joint.position - truth).length() < 1e-3);
//! assert_eq!(joint.views.len(), 2);
//! ```
//!
//! A joint is *lost* (`None`) when fewer than two views see it with confidence above the
//! threshold, when those views are degenerate (rays on one line), or when the fit lands
//! behind a camera it used (no camera sees a point behind it: the keypoints disagree, as when
//! one view holds another person's joint; [`TriangulationConfig::reject_behind_cameras`]);
//! it is never NaN. The reward's subset fits
//! ([`crate::ctcr::TriangulationGame`]) keep such a point: its error of metres saturates the
//! Geman-McClure term at a lost joint's value, so rejecting it there changes nothing.

mod normal;
mod ransac;
#[cfg(test)]
mod tests;

use glam::{DVec3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use activepose_geometry::ProjectionMatrix;

pub use normal::NormalBlock;
pub use ransac::RansacConfig;

use crate::error::check;
use crate::{PoseError, ViewSet};

/// One detected 2D joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Keypoint {
    /// Pixel position, image frame (see `activepose_geometry`).
    pub uv_px: Vec2,
    /// Detector confidence in `[0, 1]`; `0` means not detected.
    pub confidence: f32,
}

impl Keypoint {
    /// A keypoint that was not detected.
    pub const MISSING: Self = Self { uv_px: Vec2::ZERO, confidence: 0.0 };

    /// A keypoint detected at `uv_px` with `confidence`.
    pub const fn detected(uv_px: Vec2, confidence: f32) -> Self {
        Self { uv_px, confidence }
    }
}

/// What one camera contributes: its projection matrix and one keypoint per joint.
#[derive(Debug, Clone, Copy)]
pub struct View<'a> {
    /// `image_from_world`, 3x4.
    pub projection: &'a ProjectionMatrix,
    /// One keypoint per joint, in skeleton order.
    pub keypoints: &'a [Keypoint],
}

/// How views are weighted in the DLT.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// Every usable view counts the same (the paper's triangulation). **Default.**
    #[default]
    Uniform,
    /// Each view's rows are multiplied by its confidence.
    Confidence,
}

/// Which solution of the DLT's normal equations is returned.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DltSolver {
    /// The right singular vector of the smallest singular value of the stacked rows
    /// (homogeneous DLT, the paper's and the authors' code), to within 1e-6 m. **Default.**
    #[default]
    Svd,
    /// Linear least squares with the homogeneous coordinate fixed to 1 (Hartley and Sturm's
    /// "linear-LS": affine invariant, about twice as fast). Differs from `Svd` by a fraction
    /// of the noise.
    LinearLeastSquares,
}

/// Settings of [`triangulate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TriangulationConfig {
    /// A keypoint is used only when its confidence is strictly above this. Paper: 0.3.
    pub min_confidence: f32,
    /// Row weighting of the DLT.
    pub weighting: Weighting,
    /// Which solution of the DLT is returned.
    pub solver: DltSolver,
    /// RANSAC over view pairs; `None` runs a single DLT over every usable view.
    pub ransac: Option<RansacConfig>,
    /// Whether a fit that lands behind a camera it used is lost (cheirality). **Default:
    /// true**; false keeps it with the mirrored projection's large reprojection error, as
    /// crowd_pose_v1..v3 did.
    pub reject_behind_cameras: bool,
}

impl Default for TriangulationConfig {
    fn default() -> Self {
        Self {
            min_confidence: 0.3,
            weighting: Weighting::Uniform,
            solver: DltSolver::Svd,
            ransac: None,
            reject_behind_cameras: true,
        }
    }
}

impl TriangulationConfig {
    /// The default with RANSAC switched on at its default settings.
    pub fn with_ransac() -> Self {
        Self { ransac: Some(RansacConfig::default()), ..Self::default() }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`PoseError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), PoseError> {
        let confidence = self.min_confidence;
        check((0.0..1.0).contains(&confidence), "min_confidence", confidence.into(), "[0, 1)")?;
        self.ransac.as_ref().map_or(Ok(()), RansacConfig::validate)
    }

    /// The DLT row weight of a keypoint, or `None` when it is not usable.
    #[inline]
    pub(crate) fn weight(&self, keypoint: &Keypoint) -> Option<f64> {
        // NaN confidences compare false: not usable.
        let usable = keypoint.confidence > self.min_confidence
            && keypoint.confidence.is_finite()
            && keypoint.uv_px.is_finite();
        usable.then(|| match self.weighting {
            Weighting::Uniform => 1.0,
            Weighting::Confidence => f64::from(keypoint.confidence),
        })
    }
}

/// One reconstructed joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TriangulatedJoint {
    /// World position, metres.
    pub position: Vec3,
    /// The views the final fit used (all usable views, or RANSAC's inliers).
    pub views: ViewSet,
    /// Mean reprojection error over those views, pixels.
    pub reprojection_error_px: f32,
}

/// The result of [`triangulate`]: one entry per joint, `None` for a lost joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Triangulation {
    /// Per joint, in skeleton order.
    pub joints: Vec<Option<TriangulatedJoint>>,
}

impl Triangulation {
    /// Joint positions, `None` where lost.
    pub fn positions(&self) -> Vec<Option<Vec3>> {
        self.joints.iter().map(|j| j.map(|j| j.position)).collect()
    }
}

/// Checks that the views agree on the joint count and fit in a [`ViewSet`]; returns the
/// joint count.
///
/// # Errors
/// [`PoseError::TooMany`] for more than [`ViewSet::MAX_VIEWS`] views and
/// [`PoseError::JointCountMismatch`] when views disagree.
pub fn joint_count(views: &[View]) -> Result<usize, PoseError> {
    if views.len() > ViewSet::MAX_VIEWS {
        return Err(PoseError::TooMany {
            what: "views",
            got: views.len(),
            max: ViewSet::MAX_VIEWS,
        });
    }
    let expected = views.first().map_or(0, |v| v.keypoints.len());
    for (i, view) in views.iter().enumerate() {
        if view.keypoints.len() != expected {
            return Err(PoseError::JointCountMismatch {
                what: format!("view {i}"),
                expected,
                got: view.keypoints.len(),
            });
        }
    }
    Ok(expected)
}

/// Triangulates every joint from every view.
///
/// # Errors
/// An invalid `config` ([`TriangulationConfig::validate`]) or inconsistent views
/// ([`joint_count`]).
pub fn triangulate(
    views: &[View],
    config: &TriangulationConfig,
) -> Result<Triangulation, PoseError> {
    config.validate()?;
    let joints = joint_count(views)?;
    let joints = (0..joints)
        .map(|joint| match &config.ransac {
            None => {
                let usable = usable_views(views, joint, config);
                triangulate_views(views, joint, usable, config)
            }
            Some(ransac) => ransac::triangulate_joint(views, joint, config, ransac),
        })
        .collect();
    Ok(Triangulation { joints })
}

/// The views in which `joint` is usable under `config`.
pub(crate) fn usable_views(views: &[View], joint: usize, config: &TriangulationConfig) -> ViewSet {
    views
        .iter()
        .enumerate()
        .filter(|(_, view)| config.weight(&view.keypoints[joint]).is_some())
        .map(|(i, _)| i)
        .collect()
}

/// The DLT block of `joint` in view `view`, or `None` when that keypoint is not usable.
#[inline]
pub(crate) fn view_block(
    view: &View,
    joint: usize,
    config: &TriangulationConfig,
) -> Option<NormalBlock> {
    let keypoint = &view.keypoints[joint];
    let weight = config.weight(keypoint)?;
    Some(NormalBlock::from_view(
        view.projection,
        f64::from(keypoint.uv_px.x),
        f64::from(keypoint.uv_px.y),
        weight,
    ))
}

/// DLT of `joint` over the views in `subset` (all assumed usable); `None` when fewer than
/// two or degenerate.
pub(crate) fn dlt(
    views: &[View],
    joint: usize,
    subset: ViewSet,
    config: &TriangulationConfig,
) -> Option<DVec3> {
    if subset.len() < 2 {
        return None;
    }
    let mut block = NormalBlock::default();
    for i in subset.iter() {
        block += view_block(&views[i], joint, config)?;
    }
    block.solve_with(config.solver)
}

/// DLT over `subset` with the reprojection error filled in.
pub(crate) fn triangulate_views(
    views: &[View],
    joint: usize,
    subset: ViewSet,
    config: &TriangulationConfig,
) -> Option<TriangulatedJoint> {
    let point = dlt(views, joint, subset, config)?;
    triangulated_joint(views, joint, subset, point, config.reject_behind_cameras)
}

/// [`triangulate_views`] from the DLT `point` of `subset` (computed elsewhere): the point
/// with its mean reprojection error; `None` where no view can measure one, or, with
/// `reject_behind_cameras`, where the point lies behind one of the cameras of `subset`.
pub(crate) fn triangulated_joint(
    views: &[View],
    joint: usize,
    subset: ViewSet,
    point: DVec3,
    reject_behind_cameras: bool,
) -> Option<TriangulatedJoint> {
    let mut count = 0usize;
    let mut sum = 0.0;
    for i in subset.iter() {
        let Some((depth, error)) =
            projected_error(views[i].projection, point, views[i].keypoints[joint].uv_px)
        else {
            continue;
        };
        if reject_behind_cameras && depth < 0.0 {
            return None;
        }
        count += 1;
        sum += error;
    }
    if count == 0 {
        return None;
    }
    Some(TriangulatedJoint {
        position: point.as_vec3(),
        views: subset,
        reprojection_error_px: (sum / count as f64) as f32,
    })
}

/// The views (borrowing) of `projections` and their `keypoints`, camera by camera.
pub fn views_of<'a>(
    projections: &'a [ProjectionMatrix],
    keypoints: &'a [impl AsRef<[Keypoint]>],
) -> Vec<View<'a>> {
    projections
        .iter()
        .zip(keypoints)
        .map(|(projection, k)| View { projection, keypoints: k.as_ref() })
        .collect()
}

/// `(depth, pixel distance)` between `uv_px` and the projection of `point`: the depth is the
/// camera-frame `z` (negative behind the camera, where the projection is mirrored). `None`
/// on the camera plane or for non-finite numbers.
fn projected_error(projection: &ProjectionMatrix, point: DVec3, uv_px: Vec2) -> Option<(f64, f64)> {
    let h = point.extend(1.0);
    let row = |r: usize| h.dot(glam::DVec4::from_array(projection[r]));
    let depth = row(2);
    if depth.is_nan() || depth == 0.0 {
        return None;
    }
    let du = row(0) / depth - f64::from(uv_px.x);
    let dv = row(1) / depth - f64::from(uv_px.y);
    let error = (du * du + dv * dv).sqrt();
    error.is_finite().then_some((depth, error))
}

/// Pixel distance between `uv_px` and the projection of `point`; `None` when the point is
/// not in front of the camera.
#[inline]
pub fn reprojection_error_px(
    projection: &ProjectionMatrix,
    point: DVec3,
    uv_px: Vec2,
) -> Option<f64> {
    projected_error(projection, point, uv_px)
        .and_then(|(depth, error)| (depth > 0.0).then_some(error))
}
