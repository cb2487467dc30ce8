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
//! Where this departs from the paper: the paper regresses depth from the score vectors with
//! small 1D convolutional networks trained on synthetic 2D poses; here the depth is the
//! score's peak refined by a parabola through its neighbours (exact on noiseless views, see the
//! tests), which is the estimate the networks are trained to improve on. Multi-person
//! association is the caller's: the views hold one person's keypoints (the team's labelled
//! target), as the DLT's do.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::PoseError;
use crate::triangulation::View;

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
        let check = |ok: bool, field: &'static str, value: f64, allowed: &'static str| {
            if ok {
                Ok(())
            } else {
                Err(PoseError::InvalidConfig {
                    field,
                    value,
                    allowed,
                })
            }
        };
        let [near, far] = self.depth_range_m;
        check(near > 0.0, "depth_range_m[0]", near, "> 0 m")?;
        check(
            far > near && far.is_finite(),
            "depth_range_m[1]",
            far,
            "finite, beyond depth_range_m[0]",
        )?;
        check(
            self.coarse_planes >= 3,
            "coarse_planes",
            self.coarse_planes as f64,
            ">= 3",
        )?;
        check(
            self.fine_planes >= 3,
            "fine_planes",
            self.fine_planes as f64,
            ">= 3",
        )?;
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
        let m = [
            [p[0][0], p[0][1], p[0][2]],
            [p[1][0], p[1][1], p[1][2]],
            [p[2][0], p[2][1], p[2][2]],
        ];
        let m_inv = invert3(&m)?;
        let p4 = [p[0][3], p[1][3], p[2][3]];
        let centre = mul3(&m_inv, &p4).map(|x| -x);
        Some(Self {
            p: *p,
            centre,
            m_inv,
        })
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
            (k.confidence > min_confidence && k.uv_px.is_finite()).then(|| {
                (
                    v,
                    [f64::from(k.uv_px.x), f64::from(k.uv_px.y)],
                    f64::from(k.confidence),
                )
            })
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

/// Depths `start + k * step`, `k < planes`, and the index and parabola-refined position of the
/// best of `scores` over them: `(depth, peak score)`.
fn peak(scores: &[f64], start: f64, step: f64) -> (f64, f64) {
    let (best, &top) = scores
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("at least three planes");
    let mut offset = 0.0;
    if best > 0 && best + 1 < scores.len() {
        let (a, b, c) = (scores[best - 1], top, scores[best + 1]);
        let curvature = a - 2.0 * b + c;
        if curvature < 0.0 {
            offset = (0.5 * (a - c) / curvature).clamp(-0.5, 0.5);
        }
    }
    (start + (best as f64 + offset) * step, top)
}

/// Per joint, the estimate from `reference` and its weight (the reference confidence times
/// the peak score); `None` where the reference or every other view lacks the joint.
fn sweep_from(
    reference: usize,
    views: &[View],
    cameras: &[SweepCamera],
    usable_by_joint: &[Vec<Seen>],
    config: &SweepConfig,
) -> Vec<Option<(Vec3, f64)>> {
    let camera = &cameras[reference];
    // Every joint the reference sees and another view too.
    let joints: Vec<SweptJoint> = usable_by_joint
        .iter()
        .enumerate()
        .filter_map(|(joint, seen)| {
            let &(_, uv, confidence) = seen.iter().find(|(v, _, _)| *v == reference)?;
            let others: Vec<Seen> = seen
                .iter()
                .copied()
                .filter(|(v, _, _)| *v != reference)
                .collect();
            (!others.is_empty()).then_some(SweptJoint {
                joint,
                uv,
                confidence,
                others,
            })
        })
        .collect();
    let mut estimates = vec![None; views[reference].keypoints.len()];
    if joints.is_empty() {
        return estimates;
    }
    // Person level: every joint on the same plane, scores averaged over the joints.
    let [near, far] = config.depth_range_m;
    let coarse_step = (far - near) / (config.coarse_planes - 1) as f64;
    let person: Vec<f64> = (0..config.coarse_planes)
        .map(|k| {
            let depth = near + k as f64 * coarse_step;
            joints
                .iter()
                .map(|j| {
                    score(
                        cameras,
                        &j.others,
                        camera.point(j.uv, depth),
                        config.sigma_px,
                    )
                })
                .sum::<f64>()
                / joints.len() as f64
        })
        .collect();
    let (person_depth, _) = peak(&person, near, coarse_step);
    // Joint level: each joint around the person's depth.
    let fine_start = person_depth - 0.5 * config.fine_range_m;
    let fine_step = config.fine_range_m / (config.fine_planes - 1) as f64;
    for j in &joints {
        let scores: Vec<f64> = (0..config.fine_planes)
            .map(|k| {
                let depth = fine_start + k as f64 * fine_step;
                score(
                    cameras,
                    &j.others,
                    camera.point(j.uv, depth),
                    config.sigma_px,
                )
            })
            .collect();
        let (depth, top) = peak(&scores, fine_start, fine_step);
        if top > 0.0 {
            let x = camera.point(j.uv, depth);
            estimates[j.joint] = Some((
                Vec3::new(x[0] as f32, x[1] as f32, x[2] as f32),
                j.confidence * top,
            ));
        }
    }
    estimates
}

/// Every joint's 3D position (metres, world frame; `None` when fewer than two views see it)
/// by the person- and joint-level sweeps from every view as the reference, fused by weight.
///
/// # Errors
/// A bad config ([`PoseError::InvalidConfig`]), no view, views of different joint counts,
/// or a projection whose left 3x3 block is singular.
pub fn plane_sweep(views: &[View], config: &SweepConfig) -> Result<Vec<Option<Vec3>>, PoseError> {
    config.validate()?;
    let joints = views
        .first()
        .map(|v| v.keypoints.len())
        .ok_or(PoseError::TooFew {
            what: "views",
            got: 0,
            min: 1,
        })?;
    if let Some((i, v)) = views
        .iter()
        .enumerate()
        .find(|(_, v)| v.keypoints.len() != joints)
    {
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
    let usable_by_joint: Vec<_> = (0..joints)
        .map(|j| usable(views, j, config.min_confidence))
        .collect();
    let mut sums = vec![(Vec3::ZERO, 0.0f64); joints];
    for reference in 0..views.len() {
        let from = sweep_from(reference, views, &cameras, &usable_by_joint, config);
        for (sum, estimate) in sums.iter_mut().zip(from) {
            if let Some((x, w)) = estimate {
                sum.0 += x * w as f32;
                sum.1 += w;
            }
        }
    }
    Ok(sums
        .into_iter()
        .map(|(x, w)| (w > 0.0).then(|| x / w as f32))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{SyntheticNoise, ring_scene};
    use crate::triangulation::{TriangulationConfig, triangulate};

    const CLEAN: SyntheticNoise = SyntheticNoise {
        pixel_sigma: 0.0,
        dropout: 0.0,
        outlier_rate: 0.0,
        outlier_px: 0.0,
    };

    #[test]
    fn noiseless_views_give_the_dlts_points_to_millimetres() {
        for cameras in [2, 3, 5] {
            let scene = ring_scene(cameras, 4.0, CLEAN, 1);
            let swept = plane_sweep(&scene.views(), &SweepConfig::default()).unwrap();
            let dlt = triangulate(&scene.views(), &TriangulationConfig::default())
                .unwrap()
                .positions();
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
            points
                .iter()
                .zip(&scene.truth)
                .map(|(p, t)| p.unwrap().distance(*t))
                .sum::<f32>()
                / 14.0
        };
        let swept = error(plane_sweep(&scene.views(), &SweepConfig::default()).unwrap());
        let dlt = error(
            triangulate(&scene.views(), &TriangulationConfig::default())
                .unwrap()
                .positions(),
        );
        assert!(swept < 0.5 * dlt, "sweep {swept} m against DLT {dlt} m");
    }

    #[test]
    fn a_joint_one_view_sees_is_lost_and_bad_configs_are_named() {
        let mut scene = ring_scene(3, 4.0, CLEAN, 3);
        for view in &mut scene.keypoints[1..] {
            view[5].confidence = 0.0;
        }
        let swept = plane_sweep(&scene.views(), &SweepConfig::default()).unwrap();
        assert!(swept[5].is_none() && swept[4].is_some());
        let bad = SweepConfig {
            depth_range_m: [2.0, 1.0],
            ..SweepConfig::default()
        };
        let error = plane_sweep(&scene.views(), &bad).unwrap_err().to_string();
        assert!(error.contains("depth_range_m[1]"), "{error}");
    }
}
