//! RANSAC over view pairs: hypotheses from two views, consensus by reprojection error,
//! refit on the inliers.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{
    TriangulatedJoint, TriangulationConfig, View, dlt, reprojection_error_px, triangulate_views,
    usable_views,
};
use crate::error::check;
use crate::{PoseError, ViewSet};

/// Settings of RANSAC triangulation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RansacConfig {
    /// A view is an inlier when the hypothesis reprojects within this many pixels of its
    /// keypoint. Paper: 5 px.
    pub reprojection_threshold_px: f32,
    /// Every pair of usable views is tried when a joint has at most this many; past it,
    /// `sampled_pairs` random pairs are. Default 8 (28 pairs).
    pub max_exhaustive_views: usize,
    /// Number of random pairs tried for joints seen by more than `max_exhaustive_views`.
    pub sampled_pairs: usize,
    /// Seed of the pair sampling (combined with the joint index, so results do not depend on
    /// the order joints are processed in).
    pub seed: u64,
}

impl Default for RansacConfig {
    fn default() -> Self {
        Self { reprojection_threshold_px: 5.0, max_exhaustive_views: 8, sampled_pairs: 64, seed: 0 }
    }
}

impl RansacConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`PoseError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), PoseError> {
        let threshold = self.reprojection_threshold_px;
        check(
            threshold > 0.0 && threshold.is_finite(),
            "ransac.reprojection_threshold_px",
            threshold.into(),
            "(0, inf) px",
        )?;
        let views = self.max_exhaustive_views;
        check(views >= 2, "ransac.max_exhaustive_views", views as f64, ">= 2")?;
        check(self.sampled_pairs >= 1, "ransac.sampled_pairs", 0.0, ">= 1")
    }
}

/// RANSAC triangulation of one joint.
///
/// When no pair reaches a consensus of two views, or the refit on the inliers fails, the
/// plain DLT over every usable view is returned, so RANSAC never loses a joint that the DLT
/// reconstructs.
pub(super) fn triangulate_joint(
    views: &[View],
    joint: usize,
    config: &TriangulationConfig,
    ransac: &RansacConfig,
) -> Option<TriangulatedJoint> {
    let usable = usable_views(views, joint, config);
    if usable.len() <= 2 {
        return triangulate_views(views, joint, usable, config);
    }
    let members: Vec<usize> = usable.iter().collect();
    let pairs: Vec<(usize, usize)> = if members.len() <= ransac.max_exhaustive_views {
        members
            .iter()
            .enumerate()
            .flat_map(|(k, &a)| members[k + 1..].iter().map(move |&b| (a, b)))
            .collect()
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(
            ransac.seed ^ (joint as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        (0..ransac.sampled_pairs)
            .map(|_| {
                let a = rng.random_range(0..members.len());
                let b = (a + rng.random_range(1..members.len())) % members.len();
                (members[a], members[b])
            })
            .collect()
    };
    let threshold = f64::from(ransac.reprojection_threshold_px);
    let mut best: Option<(ViewSet, f64)> = None;
    for (a, b) in pairs {
        let Some(point) = dlt(views, joint, ViewSet::single(a).with(b), config) else {
            continue;
        };
        let mut inliers = ViewSet::EMPTY;
        let mut total_error = 0.0;
        for v in usable.iter() {
            let error =
                reprojection_error_px(views[v].projection, point, views[v].keypoints[joint].uv_px);
            if let Some(error) = error.filter(|e| *e < threshold) {
                inliers = inliers.with(v);
                total_error += error;
            }
        }
        let better = match best {
            None => true,
            Some((set, error)) => {
                inliers.len() > set.len() || (inliers.len() == set.len() && total_error < error)
            }
        };
        if better {
            best = Some((inliers, total_error));
        }
    }
    match best {
        Some((inliers, _)) if inliers.len() >= 2 => {
            triangulate_views(views, joint, inliers, config)
                .or_else(|| triangulate_views(views, joint, usable, config))
        }
        _ => triangulate_views(views, joint, usable, config),
    }
}
