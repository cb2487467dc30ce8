//! Each camera's contribution to a real rig's reconstruction when there is no ground truth:
//! the team reward of every subset of the cameras measured against the whole rig's RANSAC
//! reconstruction, its Shapley values and CTCR, and, free of that reference, each camera's
//! held-out reprojection error.
//!
//! **The reference's bias.** With the whole rig's reconstruction standing in for the truth, a
//! subset scores well for agreeing with the rest of the rig: a camera whose views the others
//! confirm is paid, and one that alone sees a joint the others get wrong is not. The
//! held-out score has no such bias: each camera's detections are compared with the point the
//! *other* cameras triangulate, projected into it, so it measures how well that camera's 2D
//! keypoints agree with the rest's geometry, not a share of the team's reward.

use crate::PoseError;
use crate::reward::RewardConfig;
use crate::rig::{RigCamera, triangulate};
use crate::shapley::shapley_from_values;

/// Most cameras whose subsets are all scored (2^12 subsets a frame).
pub const MAX_CAMERAS: usize = 12;

/// One frame's contributions.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameContributions {
    /// The team reward `r(N)` of every camera against the reference.
    pub team_reward: f64,
    /// Each camera's Shapley value of the team reward.
    pub shapley: Vec<f64>,
    /// Each camera's CTCR, `n * phi`.
    pub ctcr: Vec<f64>,
    /// Joints the reference holds this frame (the ones scored).
    pub joints: usize,
}

/// One frame's contributions: `undistorted[camera][joint]` (normalised image coordinates,
/// [`RigCamera::undistort`]; `None`: not detected), `reference[joint]` (the whole rig's
/// reconstruction; `None` where it has none, which leaves the joint out), `unit_mm` the
/// rig's unit of length in millimetres (1 for a calibration in millimetres, 1000 in metres).
/// A subset's worth is [`RewardConfig::team_reward`] of its per-joint errors against the
/// reference (a joint it cannot triangulate is lost). `None` when the reference holds no
/// joint.
///
/// # Errors
/// [`PoseError::TooMany`] for more than [`MAX_CAMERAS`] cameras.
///
/// # Panics
/// When the slices' lengths do not match.
pub fn frame_contributions(
    extrinsics: &[[[f64; 4]; 3]],
    undistorted: &[Vec<Option<[f64; 2]>>],
    reference: &[Option<[f64; 3]>],
    unit_mm: f64,
    reward: &RewardConfig,
) -> Result<Option<FrameContributions>, PoseError> {
    let n = extrinsics.len();
    if n > MAX_CAMERAS {
        return Err(PoseError::TooMany { what: "rig cameras", got: n, max: MAX_CAMERAS });
    }
    assert_eq!(undistorted.len(), n, "one detection list per camera");
    let joints: Vec<usize> = (0..reference.len()).filter(|&j| reference[j].is_some()).collect();
    if joints.is_empty() {
        return Ok(None);
    }
    let mut values = vec![0.0; 1 << n];
    let mut errors = vec![None; joints.len()];
    for (mask, value) in values.iter_mut().enumerate() {
        *value = subset_worth(
            mask,
            extrinsics,
            undistorted,
            reference,
            &joints,
            unit_mm,
            reward,
            &mut errors,
        );
    }
    let shapley = shapley_from_values(n, &values);
    Ok(Some(FrameContributions {
        team_reward: values[(1 << n) - 1],
        ctcr: shapley.iter().map(|phi| n as f64 * phi).collect(),
        shapley,
        joints: joints.len(),
    }))
}

/// The team reward of the cameras in `mask` (bit `i`: camera `i`) against `reference`, over
/// the `joints` it holds: each joint triangulated from the subset's views of it
/// ([`triangulate`] of `undistorted[camera][joint]`), its error against the reference in
/// millimetres (`unit_mm` per unit of the rig), a joint the subset cannot triangulate lost,
/// and [`RewardConfig::team_reward`] of those errors (0 for fewer than two cameras).
/// `errors` is scratch space of `joints.len()` slots, left holding the per-joint errors.
///
/// # Panics
/// When a joint of `joints` has no reference, or the slices' lengths do not match.
#[allow(clippy::too_many_arguments)]
pub fn subset_worth(
    mask: usize,
    extrinsics: &[[[f64; 4]; 3]],
    undistorted: &[Vec<Option<[f64; 2]>>],
    reference: &[Option<[f64; 3]>],
    joints: &[usize],
    unit_mm: f64,
    reward: &RewardConfig,
    errors: &mut [Option<f64>],
) -> f64 {
    let size = mask.count_ones() as usize;
    if size < 2 {
        errors.fill(None);
        return 0.0;
    }
    let n = extrinsics.len();
    let mut views = vec![None; n];
    for (slot, &j) in errors.iter_mut().zip(joints) {
        for (i, view) in views.iter_mut().enumerate() {
            *view = if mask & (1 << i) != 0 { undistorted[i][j] } else { None };
        }
        let truth = reference[j].expect("scored joints have a reference");
        *slot = triangulate(&views, extrinsics).map(|p| {
            let d: f64 = (0..3).map(|k| (p[k] - truth[k]).powi(2)).sum::<f64>().sqrt();
            d * unit_mm
        });
    }
    reward.team_reward(size, errors)
}

/// Each camera's held-out reprojection error over a recording, pixels: for every frame and
/// joint it detected that at least two other cameras also detected, the distance from its
/// detection to the projection into it of the point the others triangulate, averaged.
/// `pixels[camera][frame][joint]`; `None` for a camera with no such detection.
///
/// # Panics
/// When the tracks' shapes differ.
pub fn held_out_reprojection(
    cameras: &[RigCamera],
    pixels: &[Vec<Vec<Option<[f64; 2]>>>],
) -> Vec<Option<f64>> {
    let extrinsics: Vec<_> = cameras.iter().map(RigCamera::extrinsics).collect();
    let frames = pixels.first().map_or(0, Vec::len);
    // Every detection undistorted once, for every camera it is held out from.
    let undistorted: Vec<Vec<Vec<Option<[f64; 2]>>>> = cameras
        .iter()
        .zip(pixels)
        .map(|(c, track)| {
            track.iter().map(|f| f.iter().map(|p| p.map(|p| c.undistort(p))).collect()).collect()
        })
        .collect();
    (0..cameras.len())
        .map(|held| {
            let mut sum = 0.0;
            let mut count = 0usize;
            for (f, frame) in pixels[held].iter().enumerate().take(frames) {
                for (j, detection) in frame.iter().enumerate() {
                    let Some(seen) = *detection else { continue };
                    let others: Vec<Option<[f64; 2]>> = (0..cameras.len())
                        .map(|i| if i == held { None } else { undistorted[i][f][j] })
                        .collect();
                    let Some(point) = triangulate(&others, &extrinsics) else { continue };
                    let q = cameras[held].project(point);
                    sum += (seen[0] - q[0]).hypot(seen[1] - q[1]);
                    count += 1;
                }
            }
            (count > 0).then(|| sum / count as f64)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Distortion;

    fn ring(n: usize) -> Vec<RigCamera> {
        (0..n)
            .map(|k| {
                let angle = std::f64::consts::TAU * k as f64 / n as f64;
                // Looking at the origin from 2.5 m: rotation about z then a tilt to face it.
                let yaw = -angle - std::f64::consts::FRAC_PI_2;
                let r = crate::rig::rodrigues([0.0, 0.0, yaw]);
                let flip = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
                let rot = flip * r;
                let centre =
                    nalgebra::Vector3::new(2500.0 * angle.cos(), 2500.0 * angle.sin(), 0.0);
                let t = -(rot * centre);
                let rotation = nalgebra::Rotation3::from_matrix(&rot).scaled_axis();
                RigCamera {
                    name: format!("c{k}"),
                    size_px: [1280, 720],
                    focal_px: [1000.0, 1000.0],
                    principal_px: [640.0, 360.0],
                    distortion: Distortion::default(),
                    rotation: [rotation.x, rotation.y, rotation.z],
                    translation: [t.x, t.y, t.z],
                }
            })
            .collect()
    }

    #[test]
    fn a_camera_that_disagrees_with_the_rig_is_paid_least_and_held_out_worst() {
        let cams = ring(4);
        let points: Vec<[f64; 3]> =
            (0..5).map(|j| [30.0 * j as f64, -20.0, 10.0 * j as f64]).collect();
        let mut pixels: Vec<Vec<Vec<Option<[f64; 2]>>>> = cams
            .iter()
            .map(|c| vec![points.iter().map(|&p| Some(c.project(p))).collect()])
            .collect();
        // Camera 3's keypoints are 25 px off.
        for p in pixels[3][0].iter_mut().flatten() {
            p[0] += 25.0;
        }
        let extrinsics: Vec<_> = cams.iter().map(RigCamera::extrinsics).collect();
        let undistorted: Vec<Vec<Option<[f64; 2]>>> = cams
            .iter()
            .zip(&pixels)
            .map(|(c, t)| t[0].iter().map(|p| p.map(|p| c.undistort(p))).collect())
            .collect();
        let reference: Vec<Option<[f64; 3]>> = (0..5)
            .map(|j| {
                let views: Vec<_> = (0..4).map(|i| pixels[i][0][j]).collect();
                crate::rig::triangulate_ransac(&cams, &views, 2).map(|r| r.point)
            })
            .collect();
        let c = frame_contributions(
            &extrinsics,
            &undistorted,
            &reference,
            1.0,
            &RewardConfig::default(),
        )
        .unwrap()
        .unwrap();
        assert_eq!(c.joints, 5);
        let sum: f64 = c.shapley.iter().sum();
        assert!((sum - c.team_reward).abs() < 1e-12, "efficiency: {sum} against {}", c.team_reward);
        let worst = (0..4).min_by(|&a, &b| c.shapley[a].total_cmp(&c.shapley[b])).unwrap();
        assert_eq!(worst, 3, "{:?}", c.shapley);
        let held = held_out_reprojection(&cams, &pixels);
        let worst_held =
            (0..4).max_by(|&a, &b| held[a].unwrap().total_cmp(&held[b].unwrap())).unwrap();
        assert_eq!(worst_held, 3, "{held:?}");
        assert!(held[3].unwrap() > 20.0, "{held:?}");
        let too_many = vec![extrinsics[0]; 13];
        assert!(
            frame_contributions(
                &too_many,
                &vec![vec![None; 5]; 13],
                &reference,
                1.0,
                &RewardConfig::default()
            )
            .is_err()
        );
    }
}
