//! The 14 evaluated joints (COCO keypoints 5..16 then the eyes) and a reference rest pose.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Number of joints in the evaluated skeleton.
pub const JOINT_COUNT: usize = 14;

/// One evaluated joint, in skeleton order (the index is the position in every joint array).
///
/// Left and right are the person's own: for a person facing world `+x`, the left side is `+y`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[expect(missing_docs, reason = "the variant names are the joint names")]
pub enum Joint {
    LeftShoulder = 0,
    RightShoulder,
    LeftElbow,
    RightElbow,
    LeftWrist,
    RightWrist,
    LeftHip,
    RightHip,
    LeftKnee,
    RightKnee,
    LeftAnkle,
    RightAnkle,
    LeftEye,
    RightEye,
}

impl Joint {
    /// Every joint in skeleton order.
    pub const ALL: [Joint; JOINT_COUNT] = [
        Joint::LeftShoulder,
        Joint::RightShoulder,
        Joint::LeftElbow,
        Joint::RightElbow,
        Joint::LeftWrist,
        Joint::RightWrist,
        Joint::LeftHip,
        Joint::RightHip,
        Joint::LeftKnee,
        Joint::RightKnee,
        Joint::LeftAnkle,
        Joint::RightAnkle,
        Joint::LeftEye,
        Joint::RightEye,
    ];

    /// Position in joint arrays.
    #[inline]
    pub const fn index(self) -> usize {
        self as usize
    }

    /// snake_case name, as in files.
    pub const fn name(self) -> &'static str {
        match self {
            Joint::LeftShoulder => "left_shoulder",
            Joint::RightShoulder => "right_shoulder",
            Joint::LeftElbow => "left_elbow",
            Joint::RightElbow => "right_elbow",
            Joint::LeftWrist => "left_wrist",
            Joint::RightWrist => "right_wrist",
            Joint::LeftHip => "left_hip",
            Joint::RightHip => "right_hip",
            Joint::LeftKnee => "left_knee",
            Joint::RightKnee => "right_knee",
            Joint::LeftAnkle => "left_ankle",
            Joint::RightAnkle => "right_ankle",
            Joint::LeftEye => "left_eye",
            Joint::RightEye => "right_eye",
        }
    }

    /// Index of this joint in the 17 COCO keypoints.
    pub const fn coco_index(self) -> usize {
        match self {
            Joint::LeftEye => 1,
            Joint::RightEye => 2,
            other => other as usize + 5,
        }
    }

    /// The COCO keypoint-similarity constant `k_j` (the per-keypoint sigma of the COCO
    /// evaluation), dimensionless. Larger for joints annotators place less precisely.
    pub const fn coco_sigma(self) -> f32 {
        match self {
            Joint::LeftShoulder | Joint::RightShoulder => 0.079,
            Joint::LeftElbow | Joint::RightElbow => 0.072,
            Joint::LeftWrist | Joint::RightWrist => 0.062,
            Joint::LeftHip | Joint::RightHip => 0.107,
            Joint::LeftKnee | Joint::RightKnee => 0.087,
            Joint::LeftAnkle | Joint::RightAnkle => 0.089,
            Joint::LeftEye | Joint::RightEye => 0.025,
        }
    }

    /// The same joint on the other side (what a left/right swap of the detector reports).
    pub const fn mirrored(self) -> Joint {
        let i = self as usize;
        Joint::ALL[i ^ 1]
    }
}

/// The skeleton's bones as pairs of joint indices (for drawing): shoulders, arms, torso
/// sides, hips, legs, eyes, and each shoulder to the eye on its side.
pub const BONES: [(usize, usize); 15] = {
    use Joint::*;
    let pairs = [
        (LeftShoulder, RightShoulder),
        (LeftShoulder, LeftElbow),
        (LeftElbow, LeftWrist),
        (RightShoulder, RightElbow),
        (RightElbow, RightWrist),
        (LeftShoulder, LeftHip),
        (RightShoulder, RightHip),
        (LeftHip, RightHip),
        (LeftHip, LeftKnee),
        (LeftKnee, LeftAnkle),
        (RightHip, RightKnee),
        (RightKnee, RightAnkle),
        (LeftEye, RightEye),
        (LeftShoulder, LeftEye),
        (RightShoulder, RightEye),
    ];
    let mut out = [(0, 0); 15];
    let mut i = 0;
    while i < pairs.len() {
        out[i] = (pairs[i].0 as usize, pairs[i].1 as usize);
        i += 1;
    }
    out
};

/// The evaluated joints of one side of the body.
#[derive(Debug, Clone, Copy, PartialEq)]
#[expect(missing_docs, reason = "the field names are the joint names")]
pub struct Side<T> {
    pub shoulder: T,
    pub elbow: T,
    pub wrist: T,
    pub hip: T,
    pub knee: T,
    pub ankle: T,
    pub eye: T,
}

impl<T> Side<T> {
    /// A side from its arm (shoulder, elbow, wrist), its leg (hip, knee, ankle) and its eye.
    pub fn from_limbs(
        [shoulder, elbow, wrist]: [T; 3],
        [hip, knee, ankle]: [T; 3],
        eye: T,
    ) -> Self {
        Self { shoulder, elbow, wrist, hip, knee, ankle, eye }
    }
}

/// The 14 joints in skeleton order from the person's left and right sides.
pub fn from_sides<T: Copy>(left: Side<T>, right: Side<T>) -> [T; JOINT_COUNT] {
    Joint::ALL.map(|joint| {
        let side = if joint.index().is_multiple_of(2) { &left } else { &right };
        match joint {
            Joint::LeftShoulder | Joint::RightShoulder => side.shoulder,
            Joint::LeftElbow | Joint::RightElbow => side.elbow,
            Joint::LeftWrist | Joint::RightWrist => side.wrist,
            Joint::LeftHip | Joint::RightHip => side.hip,
            Joint::LeftKnee | Joint::RightKnee => side.knee,
            Joint::LeftAnkle | Joint::RightAnkle => side.ankle,
            Joint::LeftEye | Joint::RightEye => side.eye,
        }
    })
}

/// Joint positions of a person of `height_m` standing upright at the origin with the feet on
/// `z = 0`, facing world `+x`, arms hanging slightly away from the body.
///
/// Heights above the ground and widths are standard anthropometric fractions of stature
/// (Drillis and Contini, as tabulated by Winter, *Biomechanics and Motor Control of Human
/// Movement*): shoulder 0.818, elbow 0.630, wrist 0.485, hip 0.530, knee 0.285, ankle 0.039,
/// eye 0.936; shoulder breadth 0.259, hip breadth 0.191. Metres.
pub fn rest_pose(height_m: f32) -> [Vec3; JOINT_COUNT] {
    let h = height_m;
    let side = |joint: Joint| {
        if joint.index().is_multiple_of(2) { 1.0 } else { -1.0 }
    };
    Joint::ALL.map(|joint| {
        let (forward, half_width, up) = match joint {
            Joint::LeftShoulder | Joint::RightShoulder => (0.0, 0.129, 0.818),
            Joint::LeftElbow | Joint::RightElbow => (0.0, 0.145, 0.630),
            Joint::LeftWrist | Joint::RightWrist => (0.02, 0.150, 0.485),
            Joint::LeftHip | Joint::RightHip => (0.0, 0.095, 0.530),
            Joint::LeftKnee | Joint::RightKnee => (0.01, 0.070, 0.285),
            Joint::LeftAnkle | Joint::RightAnkle => (0.0, 0.065, 0.039),
            Joint::LeftEye | Joint::RightEye => (0.055, 0.018, 0.936),
        };
        Vec3::new(forward * h, side(joint) * half_width * h, up * h)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_names_and_mirrors_are_consistent() {
        for (i, joint) in Joint::ALL.iter().enumerate() {
            assert_eq!(joint.index(), i);
            assert_eq!(joint.mirrored().mirrored(), *joint);
            assert_ne!(joint.mirrored(), *joint);
            assert_eq!(joint.mirrored().coco_sigma(), joint.coco_sigma());
            let (name, mirror) = (joint.name(), joint.mirrored().name());
            assert_eq!(name.replace("left", "right"), mirror.replace("left", "right"));
        }
        assert_eq!(Joint::LeftShoulder.coco_index(), 5);
        assert_eq!(Joint::RightAnkle.coco_index(), 16);
        assert_eq!(Joint::RightEye.coco_index(), 2);
    }

    #[test]
    fn bones_connect_every_joint_and_mirror_onto_each_other() {
        let mut reached = [false; JOINT_COUNT];
        reached[0] = true;
        for _ in 0..JOINT_COUNT {
            for &(a, b) in &BONES {
                if reached[a] || reached[b] {
                    reached[a] = true;
                    reached[b] = true;
                }
            }
        }
        assert!(reached.iter().all(|&r| r), "one connected skeleton");
        for &(a, b) in &BONES {
            assert_ne!(a, b);
            let (ma, mb) = (Joint::ALL[a].mirrored().index(), Joint::ALL[b].mirrored().index());
            assert!(
                BONES.contains(&(ma, mb)) || BONES.contains(&(mb, ma)),
                "the mirror of bone ({a}, {b})"
            );
        }
    }

    #[test]
    fn sides_land_in_skeleton_order() {
        let side = |base: usize| Side {
            shoulder: base,
            elbow: base + 1,
            wrist: base + 2,
            hip: base + 3,
            knee: base + 4,
            ankle: base + 5,
            eye: base + 6,
        };
        let joints = from_sides(side(0), side(10));
        assert_eq!(joints[Joint::LeftShoulder.index()], 0);
        assert_eq!(joints[Joint::RightWrist.index()], 12);
        assert_eq!(joints[Joint::LeftAnkle.index()], 5);
        assert_eq!(joints[Joint::RightEye.index()], 16);
    }

    #[test]
    fn rest_pose_is_upright_and_left_is_plus_y_when_facing_plus_x() {
        let pose = rest_pose(1.75);
        let z = |j: Joint| pose[j.index()].z;
        assert!(z(Joint::LeftEye) > z(Joint::LeftShoulder));
        assert!(z(Joint::LeftShoulder) > z(Joint::LeftElbow));
        assert!(z(Joint::LeftHip) > z(Joint::LeftKnee) && z(Joint::LeftKnee) > z(Joint::LeftAnkle));
        for joint in Joint::ALL {
            let p = pose[joint.index()];
            assert!(p.z > 0.0 && p.z < 1.75);
            assert_eq!(p.y > 0.0, joint.name().starts_with("left"));
            assert!((p + pose[joint.mirrored().index()]).y.abs() < 1e-6, "symmetric");
        }
    }
}
