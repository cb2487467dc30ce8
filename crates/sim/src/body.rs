//! Human bodies: segment lengths from stature, the 14 evaluated joints plus head and neck,
//! and the capsules that occlude other people's joints.
//!
//! Proportions are standard anthropometric fractions of stature `H` (Drillis and Contini, as
//! tabulated by Winter, *Biomechanics and Motor Control of Human Movement*): upper arm
//! 0.186 H, forearm 0.146 H, thigh 0.245 H, shank 0.246 H, shoulder height 0.818 H, hip height
//! 0.530 H, ankle height 0.039 H, eye height 0.936 H, shoulder breadth 0.259 H. Capsule radii
//! scale with `H` too.

use activepose_geometry::{Capsule, Sphere};
use activepose_pose::skeleton::{JOINT_COUNT, Joint};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Segment lengths and radii of one person, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyShape {
    /// Stature, metres.
    pub height: f32,
}

/// Number of capsules in a body: head, torso, two upper arms, two forearms, two thighs,
/// two shins.
pub const CAPSULE_COUNT: usize = 10;

impl BodyShape {
    /// A body of stature `height` metres.
    pub fn new(height: f32) -> Self {
        Self { height }
    }

    /// Upper-arm length, metres.
    pub fn upper_arm(&self) -> f32 {
        0.186 * self.height
    }

    /// Forearm length (elbow to wrist), metres.
    pub fn forearm(&self) -> f32 {
        0.146 * self.height
    }

    /// Thigh length (hip to knee), metres.
    pub fn thigh(&self) -> f32 {
        0.245 * self.height
    }

    /// Shank length (knee to ankle), metres.
    pub fn shank(&self) -> f32 {
        0.246 * self.height
    }

    /// Height of the ankle joint above the sole, metres.
    pub fn ankle_height(&self) -> f32 {
        0.039 * self.height
    }

    /// Height of the hip joints above the ground when standing, metres.
    pub fn hip_height(&self) -> f32 {
        self.ankle_height() + self.thigh() + self.shank()
    }

    /// Height of the shoulder joints when standing, metres.
    pub fn shoulder_height(&self) -> f32 {
        0.818 * self.height
    }

    /// Half the distance between the shoulder joints, metres.
    pub fn shoulder_half_width(&self) -> f32 {
        0.129 * self.height
    }

    /// Half the distance between the hip joint centres, metres.
    pub fn hip_half_width(&self) -> f32 {
        0.052 * self.height
    }

    /// Eye height when standing, metres.
    pub fn eye_height(&self) -> f32 {
        0.936 * self.height
    }

    /// Radius of each capsule, metres, in the order of [`BodyPose::capsules`].
    pub fn capsule_radii(&self) -> [f32; CAPSULE_COUNT] {
        let h = self.height;
        [
            0.058 * h,
            0.095 * h,
            0.028 * h,
            0.028 * h,
            0.022 * h,
            0.022 * h,
            0.042 * h,
            0.042 * h,
            0.032 * h,
            0.032 * h,
        ]
    }
}

/// Where a body's joints are, world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyPose {
    /// The 14 evaluated joints, in skeleton order.
    pub joints: [Vec3; JOINT_COUNT],
    /// Base of the neck (between the shoulders).
    pub neck: Vec3,
    /// Top of the head.
    pub head_top: Vec3,
    /// Middle of the pelvis (between the hips).
    pub pelvis: Vec3,
}

impl BodyPose {
    /// One joint.
    #[inline]
    pub fn joint(&self, joint: Joint) -> Vec3 {
        self.joints[joint.index()]
    }

    /// The body's capsules: head, torso, upper arms (left, right), forearms, thighs, shins.
    pub fn capsules(&self, shape: &BodyShape) -> [Capsule; CAPSULE_COUNT] {
        use Joint::*;
        let j = |joint: Joint| self.joint(joint);
        let radii = shape.capsule_radii();
        // The head capsule runs from just above the neck to just below the crown.
        let head_bottom = self.neck.lerp(self.head_top, 0.35);
        let head_top = self
            .neck
            .lerp(self.head_top, 1.0 - radii[0] / self.neck.distance(self.head_top).max(1e-3));
        // The torso from the pelvis to the neck, ends pulled in by its radius.
        let torso_axis = (self.neck - self.pelvis).normalize_or_zero();
        let segments = [
            (head_bottom, head_top),
            (self.pelvis + 0.5 * radii[1] * torso_axis, self.neck - 0.6 * radii[1] * torso_axis),
            (j(LeftShoulder), j(LeftElbow)),
            (j(RightShoulder), j(RightElbow)),
            (j(LeftElbow), j(LeftWrist)),
            (j(RightElbow), j(RightWrist)),
            (j(LeftHip), j(LeftKnee)),
            (j(RightHip), j(RightKnee)),
            (j(LeftKnee), j(LeftAnkle)),
            (j(RightKnee), j(RightAnkle)),
        ];
        std::array::from_fn(|k| Capsule { a: segments[k].0, b: segments[k].1, radius: radii[k] })
    }

    /// A sphere holding every capsule (a cheap first test for occlusion).
    pub fn bounding_sphere(&self, shape: &BodyShape) -> Sphere {
        enclosing_sphere(&self.capsules(shape))
    }

    /// The body's centre: the per-axis median of its 14 joints (the paper's definition, see
    /// docs/paper.md; the same the team computes from its estimate), metres.
    pub fn center(&self) -> Vec3 {
        activepose_pose::estimate::human_center(&self.joints.map(Some)).unwrap_or(self.pelvis)
    }
}

/// A sphere holding every one of `capsules`, centred on the middle of their extent.
pub fn enclosing_sphere(capsules: &[Capsule]) -> Sphere {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for c in capsules {
        lo = lo.min(c.a.min(c.b));
        hi = hi.max(c.a.max(c.b));
    }
    let center = 0.5 * (lo + hi);
    let radius = capsules
        .iter()
        .map(|c| c.a.distance(center).max(c.b.distance(center)) + c.radius)
        .fold(0.0, f32::max);
    Sphere { center, radius }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legs_reach_the_hip_height_and_proportions_scale() {
        for height in [1.55, 1.75, 1.95] {
            let shape = BodyShape::new(height);
            assert!((shape.hip_height() / height - 0.53).abs() < 0.01);
            assert!(shape.shoulder_height() > shape.hip_height());
            assert!(shape.eye_height() < height);
            assert!(shape.capsule_radii().iter().all(|r| *r > 0.02 && *r < 0.2));
            let pose = crate::gait::walking_pose(
                &shape,
                &crate::gait::GaitConfig::default(),
                1.0,
                1.2,
                glam::Vec2::ZERO,
                0.3,
                &crate::terrain::Terrain::new(&crate::terrain::TerrainConfig::Flat),
            );
            let sphere = pose.bounding_sphere(&shape);
            for capsule in pose.capsules(&shape) {
                for end in [capsule.a, capsule.b] {
                    assert!(end.distance(sphere.center) + capsule.radius <= sphere.radius + 1e-5);
                }
            }
        }
    }
}
