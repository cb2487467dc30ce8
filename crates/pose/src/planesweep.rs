//! Plane-sweep triangulation: the geometric core of PlaneSweepPose (J. Lin and G. H. Lee,
//! *Multi-View Multi-Person 3D Pose Estimation with Plane Sweep Stereo*, CVPR 2021).
//!
//! For a reference view, each joint's 3D position is a depth along the ray through its 2D
//! keypoint. The sweep tries depth planes, projects the hypothesised point into every other
//! view and scores how well it lands on that view's keypoint of the same joint: the
//! confidence-weighted mean of `exp(-e^2 / (2 sigma^2))` over the other views, `e` the pixel
//! distance. As in the paper it runs twice: a *person-level* (coarse) sweep over the whole depth
//! range, all joints of the person on one plane, then a *joint-level* (fine) sweep of each
//! joint around the person's depth. Every view serves once as the reference and the per-view
//! estimates are fused, weighted by the reference keypoint's confidence and the peak score.
//!
//! How a depth is read off the scores is a [`DepthRegressor`]: [`PeakRegressor`] takes the
//! score's peak refined by a parabola through its neighbours (exact on noiseless views, see the
//! tests); [`SweepNet`] is the paper's pair of small 1D convolutional networks (person level:
//! the `joints x planes` score matrix to one depth distribution; joint level: to one per
//! joint), read out by soft-argmax, as `activepose train-planesweep` trains them
//! (`activepose_train::planesweep`). [`Sweeper`] exposes the score matrices and depths, so a
//! trainer builds its samples from the very sweep that runs at inference.
//!
//! Where this departs from the paper:
//! - Multi-person association is the caller's: the views hold one person's keypoints (the
//!   team's target, labelled by the detector model's ReID), as the DLT's do. The paper matches
//!   people across views through the reference view's 2D poses; with ReID labels that match
//!   is given, and its errors (identity swaps) are the detector model's.
//! - The per-view estimates are fused by a weighted mean (the reference keypoint's confidence
//!   times the score at the estimate), where the paper averages them.
//! - The networks are trained on the simulator's detector model (noise, outliers, misses by
//!   person size) instead of the paper's synthetic Gaussian noise on projected poses.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::PoseError;
use crate::error::check;
use crate::triangulation::View;

mod net;
pub use net::{ConvLayer, ConvStack, SWEEP_NET_FORMAT, SweepNet};

/// Settings of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepConfig {
    /// Nearest and farthest person depth swept, metres along the reference camera's axis.
    pub depth_range_m: [f64; 2],
    /// Depth planes of the person-level sweep.
    pub coarse_planes: usize,
    /// Width of the joint-level sweep, centred on the person's depth, metres.
    pub fine_range_m: f64,
    /// Depth planes of the joint-level sweep.
    pub fine_planes: usize,
    /// Width of the cross-view score, pixels.
    pub sigma_px: f64,
    /// Keypoints at or below this confidence are not used (the DLT's 0.3).
    pub min_confidence: f32,
}

impl Default for SweepConfig {
    fn default() -> Self {
        Self {
            depth_range_m: [0.5, 20.0],
            coarse_planes: 64,
            fine_range_m: 1.2,
            fine_planes: 96,
            sigma_px: 10.0,
            min_confidence: 0.3,
        }
    }
}

impl SweepConfig {
    /// Checks the ranges.
    ///
    /// # Errors
    /// [`PoseError::InvalidConfig`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), PoseError> {
        let [near, far] = self.depth_range_m;
        check(near > 0.0, "depth_range_m[0]", near, "> 0 m")?;
        check(
            far > near && far.is_finite(),
            "depth_range_m[1]",
            far,
            "finite, beyond depth_range_m[0]",
        )?;
        check(self.coarse_planes >= 3, "coarse_planes", self.coarse_planes as f64, ">= 3")?;
        check(self.fine_planes >= 3, "fine_planes", self.fine_planes as f64, ">= 3")?;
        check(
            self.fine_range_m > 0.0 && self.fine_range_m.is_finite(),
            "fine_range_m",
            self.fine_range_m,
            "> 0 m",
        )?;
        check(
            self.sigma_px > 0.0 && self.sigma_px.is_finite(),
            "sigma_px",
            self.sigma_px,
            "> 0 px",
        )?;
        check(
            (0.0..1.0).contains(&self.min_confidence),
            "min_confidence",
            f64::from(self.min_confidence),
            "[0, 1)",
        )
    }
}

/// A camera as the sweep uses it: `P = K [R | t]` (unscaled, so that a point's depth along
/// the camera's axis is the projection's third coordinate), its centre and `M^-1`, `M = K R`.
struct SweepCamera {
    p: [[f64; 4]; 3],
    centre: [f64; 3],
    m_inv: [[f64; 3]; 3],
}

impl SweepCamera {
    /// `None` for a projection whose left 3x3 block is singular.
    fn new(p: &[[f64; 4]; 3]) -> Option<Self> {
        let m =
            [[p[0][0], p[0][1], p[0][2]], [p[1][0], p[1][1], p[1][2]], [p[2][0], p[2][1], p[2][2]]];
        let m_inv = invert3(&m)?;
        let p4 = [p[0][3], p[1][3], p[2][3]];
        let centre = mul3(&m_inv, &p4).map(|x| -x);
        Some(Self { p: *p, centre, m_inv })
    }

    /// The point at depth `depth` on the ray through pixel `uv`.
    fn point(&self, uv: [f64; 2], depth: f64) -> [f64; 3] {
        let d = mul3(&self.m_inv, &[uv[0], uv[1], 1.0]);
        [0, 1, 2].map(|i| self.centre[i] + depth * d[i])
    }

    /// The pixel of `x`, `None` behind the camera.
    fn project(&self, x: [f64; 3]) -> Option<[f64; 2]> {
        let row = |r: &[f64; 4]| r[0] * x[0] + r[1] * x[1] + r[2] * x[2] + r[3];
        let w = row(&self.p[2]);
        (w > 1e-9).then(|| [row(&self.p[0]) / w, row(&self.p[1]) / w])
    }
}

fn mul3(m: &[[f64; 3]; 3], v: &[f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2])
}

fn invert3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |r: usize, k: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
        m[r1][k1] * m[r2][k2] - m[r1][k2] * m[r2][k1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    if det.abs() <= 1e-12 || !det.is_finite() {
        return None;
    }
    // The inverse is the transposed cofactor matrix over the determinant.
    Some([0, 1, 2].map(|i| [0, 1, 2].map(|k| c(k, i) / det)))
}

/// One view's usable keypoint of a joint: `(view, pixel, confidence)`.
type Seen = (usize, [f64; 2], f64);

/// A joint the reference view sweeps: its reference pixel and confidence, and the other views
/// that see it.
struct SweptJoint {
    joint: usize,
    uv: [f64; 2],
    confidence: f64,
    others: Vec<Seen>,
}

/// The views' keypoints of one joint that the sweep uses.
fn usable(views: &[View], joint: usize, min_confidence: f32) -> Vec<Seen> {
    views
        .iter()
        .enumerate()
        .filter_map(|(v, view)| {
            let k = view.keypoints[joint];
            (k.confidence > min_confidence && k.uv_px.is_finite())
                .then(|| (v, [f64::from(k.uv_px.x), f64::from(k.uv_px.y)], f64::from(k.confidence)))
        })
        .collect()
}

/// The cross-view score of `x` for one joint, seen by `others` (every usable view but the
/// reference): in `[0, 1]`, 1 when it projects onto every keypoint.
fn score(cameras: &[SweepCamera], others: &[Seen], x: [f64; 3], sigma_px: f64) -> f64 {
    let (mut sum, mut weight) = (0.0, 0.0);
    for &(v, uv, confidence) in others {
        weight += confidence;
        if let Some(p) = cameras[v].project(x) {
            let e2 = (p[0] - uv[0]).powi(2) + (p[1] - uv[1]).powi(2);
            sum += confidence * (-e2 / (2.0 * sigma_px * sigma_px)).exp();
        }
    }
    if weight > 0.0 { sum / weight } else { 0.0 }
}

/// A reference view's cross-view scores: `joints` rows of `planes` values (row-major), one row
/// per joint, the rows of joints it does not sweep zero.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoreMatrix {
    /// Rows (the skeleton's joints).
    pub joints: usize,
    /// Columns (depth planes, nearest first).
    pub planes: usize,
    /// `joints * planes` scores in `[0, 1]`.
    pub values: Vec<f32>,
    /// Per joint, whether it is swept: the reference and at least one other view see it.
    pub swept: Vec<bool>,
}

impl ScoreMatrix {
    /// Joint `joint`'s scores over the planes.
    pub fn row(&self, joint: usize) -> &[f32] {
        &self.values[joint * self.planes..(joint + 1) * self.planes]
    }

    /// Whether any joint is swept.
    pub fn any_swept(&self) -> bool {
        self.swept.iter().any(|&s| s)
    }
}

/// Reads depths off score matrices, as fractional plane indices (0: the nearest plane).
pub trait DepthRegressor {
    /// The person's plane from the person-level scores (every joint on one plane).
    fn person_plane(&self, scores: &ScoreMatrix) -> f64;

    /// Each joint's plane from the joint-level scores (entries of joints not swept are
    /// ignored).
    fn joint_planes(&self, scores: &ScoreMatrix) -> Vec<f64>;
}

/// The score's peak refined by a parabola through its neighbours: no learning; the person's
/// scores are averaged over the swept joints first.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PeakRegressor;

impl DepthRegressor for PeakRegressor {
    fn person_plane(&self, scores: &ScoreMatrix) -> f64 {
        let swept = scores.swept.iter().filter(|&&s| s).count().max(1) as f32;
        let mean: Vec<f32> = (0..scores.planes)
            .map(|k| {
                (0..scores.joints)
                    .filter(|&j| scores.swept[j])
                    .map(|j| scores.values[j * scores.planes + k])
                    .sum::<f32>()
                    / swept
            })
            .collect();
        peak_plane(&mean)
    }

    fn joint_planes(&self, scores: &ScoreMatrix) -> Vec<f64> {
        (0..scores.joints).map(|j| peak_plane(scores.row(j))).collect()
    }
}

/// The index of the best of `scores`, refined by a parabola through its neighbours.
pub fn peak_plane(scores: &[f32]) -> f64 {
    let (best, &top) =
        scores.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).expect("at least three planes");
    let mut offset = 0.0;
    if best > 0 && best + 1 < scores.len() {
        let (a, b, c) = (f64::from(scores[best - 1]), f64::from(top), f64::from(scores[best + 1]));
        let curvature = a - 2.0 * b + c;
        if curvature < 0.0 {
            offset = (0.5 * (a - c) / curvature).clamp(-0.5, 0.5);
        }
    }
    best as f64 + offset
}

/// The sweep of one set of views: their cameras and usable keypoints, the score matrices of
/// each reference view and the depths of their planes.
pub struct Sweeper {
    views: usize,
    cameras: Vec<SweepCamera>,
    usable_by_joint: Vec<Vec<Seen>>,
    config: SweepConfig,
}

impl Sweeper {
    /// Prepares the sweep of `views`.
    ///
    /// # Errors
    /// A bad config ([`PoseError::InvalidConfig`]), no view, views of different joint counts,
    /// or a projection whose left 3x3 block is singular.
    pub fn new(views: &[View], config: &SweepConfig) -> Result<Self, PoseError> {
        config.validate()?;
        let joints = views.first().map(|v| v.keypoints.len()).ok_or(PoseError::TooFew {
            what: "views",
            got: 0,
            min: 1,
        })?;
        if let Some((i, v)) = views.iter().enumerate().find(|(_, v)| v.keypoints.len() != joints) {
            return Err(PoseError::JointCountMismatch {
                what: format!("view {i}"),
                expected: joints,
                got: v.keypoints.len(),
            });
        }
        let cameras = views
            .iter()
            .map(|v| {
                SweepCamera::new(v.projection).ok_or(PoseError::Unsupported {
                    what: "a projection whose left 3x3 block is singular",
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let usable_by_joint =
            (0..joints).map(|j| usable(views, j, config.min_confidence)).collect();
        Ok(Self { views: views.len(), cameras, usable_by_joint, config: *config })
    }

    /// Views (each one a reference in turn).
    pub fn views(&self) -> usize {
        self.views
    }

    /// Joints per view.
    pub fn joints(&self) -> usize {
        self.usable_by_joint.len()
    }

    /// Every joint `reference` sees and another view too.
    fn swept_joints(&self, reference: usize) -> Vec<SweptJoint> {
        self.usable_by_joint
            .iter()
            .enumerate()
            .filter_map(|(joint, seen)| {
                let &(_, uv, confidence) = seen.iter().find(|(v, _, _)| *v == reference)?;
                let others: Vec<Seen> =
                    seen.iter().copied().filter(|(v, _, _)| *v != reference).collect();
                (!others.is_empty()).then_some(SweptJoint { joint, uv, confidence, others })
            })
            .collect()
    }

    /// The scores of `joints` from `reference` on the planes at `depth(k)`.
    fn scores(
        &self,
        reference: usize,
        joints: &[SweptJoint],
        planes: usize,
        depth: impl Fn(usize) -> f64,
    ) -> ScoreMatrix {
        let camera = &self.cameras[reference];
        let mut matrix = ScoreMatrix {
            joints: self.joints(),
            planes,
            values: vec![0.0; self.joints() * planes],
            swept: vec![false; self.joints()],
        };
        for j in joints {
            matrix.swept[j.joint] = true;
            for k in 0..planes {
                let x = camera.point(j.uv, depth(k));
                matrix.values[j.joint * planes + k] =
                    score(&self.cameras, &j.others, x, self.config.sigma_px) as f32;
            }
        }
        matrix
    }

    /// The person-level scores of `reference`: every joint on each of the coarse planes.
    pub fn person_scores(&self, reference: usize) -> ScoreMatrix {
        let joints = self.swept_joints(reference);
        self.scores(reference, &joints, self.config.coarse_planes, |k| self.coarse_depth(k as f64))
    }

    /// The joint-level scores of `reference`: each joint on the fine planes around
    /// `person_depth_m`.
    pub fn joint_scores(&self, reference: usize, person_depth_m: f64) -> ScoreMatrix {
        let joints = self.swept_joints(reference);
        self.scores(reference, &joints, self.config.fine_planes, |k| {
            self.fine_depth(person_depth_m, k as f64)
        })
    }

    /// The depth of coarse plane `plane` (fractional), metres.
    pub fn coarse_depth(&self, plane: f64) -> f64 {
        let [near, far] = self.config.depth_range_m;
        near + plane * (far - near) / (self.config.coarse_planes - 1) as f64
    }

    /// The fractional coarse plane of `depth_m`.
    pub fn coarse_plane(&self, depth_m: f64) -> f64 {
        let [near, far] = self.config.depth_range_m;
        (depth_m - near) * (self.config.coarse_planes - 1) as f64 / (far - near)
    }

    /// The depth of fine plane `plane` (fractional) around `person_depth_m`, metres.
    pub fn fine_depth(&self, person_depth_m: f64, plane: f64) -> f64 {
        let step = self.config.fine_range_m / (self.config.fine_planes - 1) as f64;
        person_depth_m - 0.5 * self.config.fine_range_m + plane * step
    }

    /// The fractional fine plane of `depth_m` around `person_depth_m`.
    pub fn fine_plane(&self, person_depth_m: f64, depth_m: f64) -> f64 {
        let step = self.config.fine_range_m / (self.config.fine_planes - 1) as f64;
        (depth_m - person_depth_m + 0.5 * self.config.fine_range_m) / step
    }

    /// The depth of `x` (metres, world frame) along `reference`'s axis, metres.
    pub fn depth_of(&self, reference: usize, x: Vec3) -> f64 {
        let p = &self.cameras[reference].p;
        p[2][0] * f64::from(x.x) + p[2][1] * f64::from(x.y) + p[2][2] * f64::from(x.z) + p[2][3]
    }

    /// Per joint, the estimate from `reference` with `regressor` and its weight (the
    /// reference confidence times the score at the estimate); `None` where the reference or
    /// every other view lacks the joint, or nothing agrees at the estimate.
    pub fn estimate_from(
        &self,
        reference: usize,
        regressor: &dyn DepthRegressor,
    ) -> Vec<Option<(Vec3, f64)>> {
        let mut estimates = vec![None; self.joints()];
        let joints = self.swept_joints(reference);
        if joints.is_empty() {
            return estimates;
        }
        let person = self
            .scores(reference, &joints, self.config.coarse_planes, |k| self.coarse_depth(k as f64));
        let person_depth = self.coarse_depth(regressor.person_plane(&person));
        let fine = self.scores(reference, &joints, self.config.fine_planes, |k| {
            self.fine_depth(person_depth, k as f64)
        });
        let planes = regressor.joint_planes(&fine);
        let camera = &self.cameras[reference];
        for j in &joints {
            // A regressor of fewer joints than the views (a model made for another skeleton)
            // gives no depth for the rest.
            let Some(&plane) = planes.get(j.joint) else {
                continue;
            };
            let x = camera.point(j.uv, self.fine_depth(person_depth, plane));
            let agreement = score(&self.cameras, &j.others, x, self.config.sigma_px);
            if agreement > 0.0 {
                estimates[j.joint] = Some((
                    Vec3::new(x[0] as f32, x[1] as f32, x[2] as f32),
                    j.confidence * agreement,
                ));
            }
        }
        estimates
    }

    /// Every joint's 3D position (metres, world frame; `None` when fewer than two views see
    /// it), each view the reference in turn, fused by weight.
    pub fn estimate(&self, regressor: &dyn DepthRegressor) -> Vec<Option<Vec3>> {
        let mut sums = vec![(Vec3::ZERO, 0.0f64); self.joints()];
        for reference in 0..self.views() {
            for (sum, estimate) in sums.iter_mut().zip(self.estimate_from(reference, regressor)) {
                if let Some((x, w)) = estimate {
                    sum.0 += x * w as f32;
                    sum.1 += w;
                }
            }
        }
        sums.into_iter().map(|(x, w)| (w > 0.0).then(|| x / w as f32)).collect()
    }
}

/// Every joint's 3D position (metres, world frame; `None` when fewer than two views see it)
/// by the person- and joint-level sweeps from every view as the reference, depths at the
/// scores' peaks ([`PeakRegressor`]), fused by weight.
///
/// # Errors
/// As [`Sweeper::new`].
pub fn plane_sweep(views: &[View], config: &SweepConfig) -> Result<Vec<Option<Vec3>>, PoseError> {
    plane_sweep_with(views, config, &PeakRegressor)
}

/// [`plane_sweep`] with the depths read off by `regressor` (a trained [`SweepNet`]).
///
/// # Errors
/// As [`Sweeper::new`].
pub fn plane_sweep_with(
    views: &[View],
    config: &SweepConfig,
    regressor: &dyn DepthRegressor,
) -> Result<Vec<Option<Vec3>>, PoseError> {
    Ok(Sweeper::new(views, config)?.estimate(regressor))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{SyntheticNoise, ring_scene};
    use crate::triangulation::{TriangulationConfig, triangulate};

    const CLEAN: SyntheticNoise = SyntheticNoise::NONE;

    #[test]
    fn noiseless_views_give_the_dlts_points_to_millimetres() {
        for cameras in [2, 3, 5] {
            let scene = ring_scene(cameras, 4.0, CLEAN, 1);
            let swept = plane_sweep(&scene.views(), &SweepConfig::default()).unwrap();
            let dlt =
                triangulate(&scene.views(), &TriangulationConfig::default()).unwrap().positions();
            for (j, (s, d)) in swept.iter().zip(&dlt).enumerate() {
                let (s, d) = (s.expect("every joint seen twice"), d.unwrap());
                assert!(
                    s.distance(scene.truth[j]) < 2e-3 && s.distance(d) < 2e-3,
                    "{cameras} cameras, joint {j}: sweep {s}, DLT {d}, truth {}",
                    scene.truth[j]
                );
            }
        }
    }

    #[test]
    fn a_confident_outlier_view_moves_the_sweep_less_than_the_dlt() {
        let mut scene = ring_scene(5, 4.0, CLEAN, 2);
        // Camera 0 is fooled on every joint: 60 px to the right, confidently.
        for k in &mut scene.keypoints[0] {
            k.uv_px.x += 60.0;
            k.confidence = 0.95;
        }
        let error = |points: Vec<Option<Vec3>>| {
            points.iter().zip(&scene.truth).map(|(p, t)| p.unwrap().distance(*t)).sum::<f32>()
                / 14.0
        };
        let swept = error(plane_sweep(&scene.views(), &SweepConfig::default()).unwrap());
        let dlt = error(
            triangulate(&scene.views(), &TriangulationConfig::default()).unwrap().positions(),
        );
        assert!(swept < 0.5 * dlt, "sweep {swept} m against DLT {dlt} m");
    }

    #[test]
    fn noiseless_scores_peak_at_the_true_depths() {
        let scene = ring_scene(4, 4.0, CLEAN, 4);
        let views = scene.views();
        let sweeper = Sweeper::new(&views, &SweepConfig::default()).unwrap();
        for reference in 0..4 {
            let depths: Vec<f64> =
                scene.truth.iter().map(|&x| sweeper.depth_of(reference, x)).collect();
            let person = sweeper.person_scores(reference);
            assert!(person.swept.iter().all(|&s| s));
            let mean = depths.iter().sum::<f64>() / depths.len() as f64;
            let plane = PeakRegressor.person_plane(&person);
            // Joints spread over about a body's depth; the person's plane lies among them.
            assert!(
                (sweeper.coarse_depth(plane) - mean).abs() < 0.4,
                "reference {reference}: plane {plane}, mean depth {mean}"
            );
            let fine = sweeper.joint_scores(reference, mean);
            for (j, plane) in PeakRegressor.joint_planes(&fine).into_iter().enumerate() {
                let want = sweeper.fine_plane(mean, depths[j]);
                assert!((plane - want).abs() < 0.05, "joint {j}: {plane} against {want}");
                assert!((sweeper.fine_depth(mean, want) - depths[j]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn a_joint_one_view_sees_is_lost_and_bad_configs_are_named() {
        let mut scene = ring_scene(3, 4.0, CLEAN, 3);
        for view in &mut scene.keypoints[1..] {
            view[5].confidence = 0.0;
        }
        let swept = plane_sweep(&scene.views(), &SweepConfig::default()).unwrap();
        assert!(swept[5].is_none() && swept[4].is_some());
        let bad = SweepConfig { depth_range_m: [2.0, 1.0], ..SweepConfig::default() };
        let error = plane_sweep(&scene.views(), &bad).unwrap_err().to_string();
        assert!(error.contains("depth_range_m[1]"), "{error}");
    }
}
