//! The team's estimate, made once per step: every agent's estimate of every person it holds
//! detections of, triangulated from those detections with the world's triangulation settings,
//! joints no person could have dropped ([`World::plausible`](super::World::plausible)). The
//! step report carries it; the observation, the aiming, the reward and evaluation read it.

use activepose_geometry::ProjectionMatrix;
use activepose_pose::estimate::{facing, human_center};
use activepose_pose::skeleton::JOINT_COUNT;
use activepose_pose::triangulation::{TriangulationConfig, triangulate, views_of};
use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::crowd::HumanId;
use crate::perception::{Detection, labelled_keypoints};

/// One agent's estimate of one person (the person the team labels `k`): the centre and facing
/// of the joints it triangulated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PersonEstimate {
    /// Per-axis median of the triangulated joints, metres (world frame).
    pub centre: Vec3,
    /// Unit horizontal facing direction, when the shoulders or hips were triangulated.
    pub facing: Option<Vec3>,
}

impl PersonEstimate {
    /// The estimate of a person from their triangulated joints (`None`: a lost joint);
    /// `None` when no joint was triangulated.
    pub fn of(joints: &[Option<Vec3>]) -> Option<Self> {
        Some(Self { centre: human_center(joints)?, facing: facing(joints) })
    }
}

/// Each camera's 3D joints of the person labelled `identity`, triangulated from the views in
/// `projections` and `detections` (every joint lost where fewer than two views hold it).
pub(crate) fn triangulate_labelled(
    projections: &[ProjectionMatrix],
    detections: &[Vec<Detection>],
    identity: HumanId,
    config: &TriangulationConfig,
) -> [Option<Vec3>; JOINT_COUNT] {
    let keypoints = labelled_keypoints(detections, identity);
    triangulate(&views_of(projections, &keypoints), config)
        .map(|t| {
            let positions = t.positions();
            std::array::from_fn(|j| positions[j])
        })
        .unwrap_or([None; JOINT_COUNT])
}

/// One agent's estimate of every person `0..humans` from the detections it holds: person 0
/// (the target) from `target` (its already triangulated joints), every other person
/// triangulated here; `filter` drops the joints no person could have (the world's
/// plausibility rule, or none).
pub(crate) fn people_estimates(
    projections: &[ProjectionMatrix],
    detections: &[Vec<Detection>],
    humans: usize,
    target: &[Option<Vec3>; JOINT_COUNT],
    config: &TriangulationConfig,
    filter: impl Fn(&[Option<Vec3>; JOINT_COUNT]) -> [Option<Vec3>; JOINT_COUNT],
) -> Vec<Option<PersonEstimate>> {
    (0..humans)
        .map(|h| {
            let joints = if h == 0 {
                *target
            } else {
                triangulate_labelled(projections, detections, HumanId(h), config)
            };
            PersonEstimate::of(&filter(&joints))
        })
        .collect()
}
