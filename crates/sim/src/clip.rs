//! Motion clips in the DeepMimic format (all twenty of the `pybullet` package's humanoid
//! clips, `humanoid3d_*` and `walker/*`, shipped in `crates/sim/motions/` with credit in
//! NOTICE; see [`SHIPPED`]): loading, forward kinematics of the DeepMimic humanoid, and poses
//! for the 14 evaluated joints at any time, scaled to a person's stature.
//!
//! A clip file is JSON: `{"Loop": "wrap" | "none", "Frames": [[duration, root position (3),
//! root rotation (w, x, y, z), chest, neck, right hip, right knee angle, right ankle, right
//! shoulder, right elbow angle, left hip, left knee angle, left ankle, left shoulder, left
//! elbow angle], ...]}` (44 numbers a frame; rotations are quaternions `w, x, y, z`, knees and
//! elbows one angle about their `z` axis), in the humanoid's `y`-up frame with `x` forward and
//! `z` to its right. Clips play in place: the root's horizontal travel and its starting yaw
//! are taken out, so a person can act at their own position and heading.

use glam::{Mat3, Quat, Vec2, Vec3};
use serde::Deserialize;

use activepose_pose::skeleton::{JOINT_COUNT, Joint, Side, from_sides};

use crate::SimError;
use crate::body::BodyPose;

/// Numbers per frame.
const FRAME_LEN: usize = 44;

/// The DeepMimic humanoid's joint offsets from its parent joint, metres (the URDF's values
/// times the 0.25 scale the clips were recorded at), in the humanoid's `y`-up frame.
mod offsets {
    use glam::Vec3;
    const S: f32 = 0.25;
    pub const CHEST: Vec3 = Vec3::new(0.0, 0.944604 * S, 0.0);
    pub const NECK: Vec3 = Vec3::new(0.0, 0.895576 * S, 0.0);
    pub const RIGHT_HIP: Vec3 = Vec3::new(0.0, 0.0, 0.339548 * S);
    pub const KNEE: Vec3 = Vec3::new(0.0, -1.686184 * S, 0.0);
    pub const ANKLE: Vec3 = Vec3::new(0.0, -1.63948 * S, 0.0);
    pub const RIGHT_SHOULDER: Vec3 = Vec3::new(-0.0962 * S, 0.974 * S, 0.73244 * S);
    pub const ELBOW: Vec3 = Vec3::new(0.0, -1.099152 * S, 0.0);
    pub const WRIST: Vec3 = Vec3::new(0.0, -1.035788 * S, 0.0);
    /// Eyes (and head top) from the neck joint, estimated from the head sphere (centre 0.175 m
    /// above the neck, radius 0.1 m).
    pub const RIGHT_EYE: Vec3 = Vec3::new(0.085, 0.19, 0.032);
    pub const HEAD_TOP: Vec3 = Vec3::new(0.0, 0.275, 0.0);
    /// Ankle joint above the sole.
    pub const ANKLE_HEIGHT: f32 = 0.055;
    /// The humanoid standing straight, sole to head top, metres: what a clip is scaled by to
    /// a person's stature (the same for every clip, lying or upright).
    pub const STATURE: f32 = ANKLE_HEIGHT - ANKLE.y - KNEE.y + CHEST.y + NECK.y + HEAD_TOP.y;
}

/// Every clip shipped with activepose (`crates/sim/motions/`, credited in NOTICE), by name:
/// the fifteen `humanoid3d_*` clips and the five of pybullet's `walker/` folder (a forward walk
/// and four turns, same skeleton and layout).
pub const SHIPPED: [(&str, &str); 20] = [
    ("walk", include_str!("../motions/walk.json")),
    ("run", include_str!("../motions/run.json")),
    ("jump", include_str!("../motions/jump.json")),
    ("kick", include_str!("../motions/kick.json")),
    ("punch", include_str!("../motions/punch.json")),
    ("spin", include_str!("../motions/spin.json")),
    ("spinkick", include_str!("../motions/spinkick.json")),
    ("dance_a", include_str!("../motions/dance_a.json")),
    ("dance_b", include_str!("../motions/dance_b.json")),
    ("backflip", include_str!("../motions/backflip.json")),
    ("cartwheel", include_str!("../motions/cartwheel.json")),
    ("crawl", include_str!("../motions/crawl.json")),
    ("roll", include_str!("../motions/roll.json")),
    ("getup_facedown", include_str!("../motions/getup_facedown.json")),
    ("getup_faceup", include_str!("../motions/getup_faceup.json")),
    ("walker_walk_forward", include_str!("../motions/walker_walk_forward.json")),
    ("walker_turn_left0", include_str!("../motions/walker_turn_left0.json")),
    ("walker_turn_left1", include_str!("../motions/walker_turn_left1.json")),
    ("walker_turn_right0", include_str!("../motions/walker_turn_right0.json")),
    ("walker_turn_right1", include_str!("../motions/walker_turn_right1.json")),
];

/// The shipped clips an upright crowd plays in place (the first nine of [`SHIPPED`]; the
/// acrobatics, floor moves and walks are left out: people walk with the gait model).
pub const BUILTIN: [&str; 9] =
    ["walk", "run", "jump", "kick", "punch", "spin", "spinkick", "dance_a", "dance_b"];

#[derive(Deserialize)]
struct ClipFile {
    #[serde(rename = "Loop")]
    looping: String,
    #[serde(rename = "Frames")]
    frames: Vec<Vec<f32>>,
}

/// Joint positions of one frame in the humanoid's frame, metres: the 14 joints, neck, head top
/// and root.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Skeleton {
    joints: [Vec3; JOINT_COUNT],
    neck: Vec3,
    head_top: Vec3,
    root: Vec3,
}

/// A loaded clip.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionClip {
    /// Its name.
    pub name: String,
    /// Whether it loops.
    pub looping: bool,
    /// Start time of each frame, seconds.
    times: Vec<f32>,
    /// Per frame, the skeleton in place (root over the origin, starting yaw removed), in the
    /// world convention (`x` forward, `y` left, `z` up), with the sole at `z = 0`.
    skeletons: Vec<Skeleton>,
}

/// `w, x, y, z` from a frame.
fn quat(values: &[f32]) -> Quat {
    Quat::from_xyzw(values[1], values[2], values[3], values[0]).normalize()
}

/// Forward kinematics of a leg or an arm: its first joint (hip, shoulder) at `offset` in its
/// parent's frame (`parent` at `parent_at`), turned by `rotation`; the middle joint (knee,
/// elbow) one bone on, bent by `bend` radians about its `z` axis; the last one bone further.
fn two_bone_chain(
    parent: Quat,
    parent_at: Vec3,
    offset: Vec3,
    rotation: Quat,
    bend: f32,
    bones: [Vec3; 2],
) -> [Vec3; 3] {
    let first_rotation = parent * rotation;
    let first_at = parent_at + parent * offset;
    let middle_rotation = first_rotation * Quat::from_rotation_z(bend);
    let middle_at = first_at + first_rotation * bones[0];
    let last_at = middle_at + middle_rotation * bones[1];
    [first_at, middle_at, last_at]
}

/// Forward kinematics of one frame, humanoid frame.
fn skeleton(frame: &[f32]) -> Skeleton {
    let root_position = Vec3::new(frame[1], frame[2], frame[3]);
    let root = quat(&frame[4..8]);
    let chest = root * quat(&frame[8..12]);
    let neck = chest * quat(&frame[12..16]);
    let chest_at = root_position + root * offsets::CHEST;
    let neck_at = chest_at + chest * offsets::NECK;
    let leg = |hip_offset: Vec3, hip: &[f32], knee: f32| {
        let bones = [offsets::KNEE, offsets::ANKLE];
        two_bone_chain(root, root_position, hip_offset, quat(hip), knee, bones)
    };
    let arm = |shoulder_offset: Vec3, shoulder: &[f32], elbow: f32| {
        let bones = [offsets::ELBOW, offsets::WRIST];
        two_bone_chain(chest, chest_at, shoulder_offset, quat(shoulder), elbow, bones)
    };
    let mirror = Vec3::new(1.0, 1.0, -1.0);
    let right = Side::from_limbs(
        arm(offsets::RIGHT_SHOULDER, &frame[25..29], frame[29]),
        leg(offsets::RIGHT_HIP, &frame[16..20], frame[20]),
        neck_at + neck * offsets::RIGHT_EYE,
    );
    let left = Side::from_limbs(
        arm(offsets::RIGHT_SHOULDER * mirror, &frame[39..43], frame[43]),
        leg(offsets::RIGHT_HIP * mirror, &frame[30..34], frame[34]),
        neck_at + neck * (offsets::RIGHT_EYE * mirror),
    );
    let joints = from_sides(left, right);
    Skeleton {
        joints,
        neck: neck_at,
        head_top: neck_at + neck * offsets::HEAD_TOP,
        root: root_position,
    }
}

/// The humanoid's `y`-up frame (`x` forward, `z` right) to the world convention (`x` forward,
/// `y` left, `z` up).
fn to_world(p: Vec3) -> Vec3 {
    Vec3::new(p.x, -p.z, p.y)
}

impl MotionClip {
    /// A shipped clip by name ([`SHIPPED`]).
    ///
    /// # Errors
    /// [`SimError::UnknownScene`]-style error listing the known clips.
    pub fn builtin(name: &str) -> Result<Self, SimError> {
        let (_, text) = SHIPPED.iter().find(|(n, _)| *n == name).ok_or_else(|| {
            SimError::invalid_field(
                "motion clips",
                "clip",
                name,
                SHIPPED.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
            )
        })?;
        Self::from_deepmimic(name, text)
    }

    /// A clip from DeepMimic JSON text.
    ///
    /// # Errors
    /// [`SimError::SceneParse`] for bad JSON, [`SimError::InvalidField`] for frames of the
    /// wrong length or non-finite numbers.
    pub fn from_deepmimic(name: &str, text: &str) -> Result<Self, SimError> {
        let file: ClipFile = serde_json::from_str(text).map_err(|e| SimError::SceneParse {
            source_name: format!("clip `{name}`"),
            message: e.to_string(),
        })?;
        let fail = |field: String, value: String, allowed: &str| {
            SimError::invalid_field(format!("clip `{name}`"), field, value, allowed)
        };
        if file.frames.len() < 2 {
            return Err(fail("Frames".into(), file.frames.len().to_string(), "at least 2 frames"));
        }
        let mut times = Vec::with_capacity(file.frames.len());
        let mut raw = Vec::with_capacity(file.frames.len());
        let mut t = 0.0;
        for (i, frame) in file.frames.iter().enumerate() {
            if frame.len() != FRAME_LEN {
                return Err(fail(
                    format!("Frames[{i}]"),
                    format!("{} numbers", frame.len()),
                    "44 numbers",
                ));
            }
            if !frame.iter().all(|x| x.is_finite()) || frame[0] < 0.0 {
                return Err(fail(
                    format!("Frames[{i}]"),
                    "a non-finite number or negative duration".into(),
                    "finite numbers",
                ));
            }
            times.push(t);
            t += frame[0];
            raw.push(skeleton(frame));
        }
        // In place: the root over the origin, the starting yaw removed, the sole on z = 0.
        let first_forward = (raw[0].joints[Joint::LeftHip.index()]
            - raw[0].joints[Joint::RightHip.index()])
        .cross(Vec3::Y);
        let yaw0 = Vec2::new(first_forward.x, -first_forward.z).to_angle();
        let unturn = Mat3::from_rotation_z(-yaw0);
        let lowest = raw
            .iter()
            .flat_map(|s| {
                [s.joints[Joint::LeftAnkle.index()].y, s.joints[Joint::RightAnkle.index()].y]
            })
            .fold(f32::INFINITY, f32::min)
            - offsets::ANKLE_HEIGHT;
        let skeletons: Vec<Skeleton> = raw
            .iter()
            .map(|s| {
                let origin = Vec3::new(s.root.x, lowest, s.root.z);
                let place = |p: Vec3| unturn * to_world(p - origin);
                Skeleton {
                    joints: s.joints.map(place),
                    neck: place(s.neck),
                    head_top: place(s.head_top),
                    root: place(s.root),
                }
            })
            .collect();
        Ok(Self { name: name.into(), looping: file.looping == "wrap", times, skeletons })
    }

    /// Length of the clip, seconds.
    pub fn duration(&self) -> f32 {
        *self.times.last().unwrap_or(&0.0)
    }

    /// The body at clip time `t_s` (looped or held at the end), for a person of stature
    /// `height_m` standing at `root` on ground height `ground_m` facing `heading` (radians).
    pub fn pose_at(
        &self,
        t_s: f32,
        height_m: f32,
        root: Vec2,
        ground_m: f32,
        heading: f32,
    ) -> BodyPose {
        let duration = self.duration();
        let t = if self.looping && duration > 0.0 {
            t_s.rem_euclid(duration)
        } else {
            t_s.clamp(0.0, duration)
        };
        let k = self.times.partition_point(|&start| start <= t).clamp(1, self.times.len() - 1);
        let (t0, t1) = (self.times[k - 1], self.times[k]);
        let w = if t1 > t0 { ((t - t0) / (t1 - t0)).clamp(0.0, 1.0) } else { 0.0 };
        let (a, b) = (&self.skeletons[k - 1], &self.skeletons[k]);
        let scale = height_m / offsets::STATURE;
        let turn = Mat3::from_rotation_z(heading);
        let place = |p: Vec3, q: Vec3| turn * (p.lerp(q, w) * scale) + root.extend(ground_m);
        let joints = std::array::from_fn(|j| place(a.joints[j], b.joints[j]));
        let hips = 0.5 * (a.joints[Joint::LeftHip.index()] + a.joints[Joint::RightHip.index()]);
        let hips_next =
            0.5 * (b.joints[Joint::LeftHip.index()] + b.joints[Joint::RightHip.index()]);
        BodyPose {
            joints,
            neck: place(a.neck, b.neck),
            head_top: place(a.head_top, b.head_top),
            pelvis: place(hips, hips_next),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_clip_loads_and_keeps_its_bones() {
        assert!(
            BUILTIN.iter().zip(SHIPPED).all(|(crowd, (shipped, _))| *crowd == shipped),
            "the crowd's clips lead SHIPPED"
        );
        for (name, _) in SHIPPED {
            let clip = MotionClip::builtin(name).unwrap();
            assert!(clip.duration() > 0.3, "{name}");
            let first = clip.pose_at(0.0, 1.75, Vec2::ZERO, 0.0, 0.0);
            let thigh = first.joint(Joint::LeftHip).distance(first.joint(Joint::LeftKnee));
            for k in 0..20 {
                let pose =
                    clip.pose_at(clip.duration() * k as f32 / 20.0, 1.75, Vec2::ZERO, 0.0, 0.0);
                let now = pose.joint(Joint::LeftHip).distance(pose.joint(Joint::LeftKnee));
                // Poses between frames blend joint positions linearly, which shortens bones a
                // little in fast rotations; the crowd's clips stay within 2 cm, the
                // acrobatics (a backflip turns 40 deg a frame) within 5 cm.
                let tolerance = if BUILTIN.contains(&name) { 0.02 } else { 0.05 };
                assert!(
                    (now - thigh).abs() < tolerance,
                    "{name}: bone length drifts {thigh} -> {now}"
                );
                assert!(pose.joints.iter().all(|p| p.is_finite()));
            }
        }
        assert!(MotionClip::builtin("moonwalk").is_err());
        assert!(
            MotionClip::from_deepmimic("x", r#"{"Loop": "wrap", "Frames": [[1, 2]]}"#).is_err()
        );
    }

    #[test]
    fn clips_scale_by_the_humanoid_standing_not_by_their_first_frame() {
        assert!((offsets::STATURE - 1.62).abs() < 0.01, "{}", offsets::STATURE);
        let lying = MotionClip::builtin("crawl").unwrap();
        let pose = lying.pose_at(0.0, 1.75, Vec2::ZERO, 0.0, 0.0);
        let shin = pose.joint(Joint::LeftKnee).distance(pose.joint(Joint::LeftAnkle));
        let expected = -offsets::ANKLE.y * 1.75 / offsets::STATURE;
        assert!((shin - expected).abs() < 0.01, "{shin} vs {expected}");
    }

    #[test]
    fn the_walker_turns_turn_their_way() {
        let facing_at = |clip: &MotionClip, t: f32| {
            let pose = clip.pose_at(t, 1.75, Vec2::ZERO, 0.0, 0.0);
            activepose_pose::estimate::facing(&pose.joints.map(Some)).unwrap()
        };
        for (name, left) in [
            ("walker_turn_left0", true),
            ("walker_turn_left1", true),
            ("walker_turn_right0", false),
            ("walker_turn_right1", false),
        ] {
            let clip = MotionClip::builtin(name).unwrap();
            // Looping clips wrap at their duration: look just before it.
            let end_s = clip.duration() * 0.99;
            let (start, end) = (facing_at(&clip, 0.0), facing_at(&clip, end_s));
            let turned = start.x * end.y - start.y * end.x;
            assert!(if left { turned > 0.1 } else { turned < -0.1 }, "{name}: {start} -> {end}");
        }
        let straight = MotionClip::builtin("walker_walk_forward").unwrap();
        let (start, end) =
            (facing_at(&straight, 0.0), facing_at(&straight, straight.duration() * 0.99));
        assert!(start.dot(end) > 0.95, "{start} -> {end}");
    }

    #[test]
    fn the_walk_clip_stands_upright_facing_forward_with_left_on_the_left() {
        let clip = MotionClip::builtin("walk").unwrap();
        let pose = clip.pose_at(0.4, 1.75, Vec2::new(1.0, 2.0), 0.5, 0.0);
        let z = |j: Joint| pose.joint(j).z - 0.5;
        assert!(
            z(Joint::LeftEye) > z(Joint::LeftShoulder)
                && z(Joint::LeftShoulder) > z(Joint::LeftHip)
        );
        assert!(z(Joint::LeftHip) > z(Joint::LeftKnee) && z(Joint::LeftKnee) > z(Joint::LeftAnkle));
        assert!(
            (pose.head_top.z - 0.5 - 1.75).abs() < 0.15,
            "scaled to the person: {}",
            pose.head_top.z
        );
        assert!(
            pose.joint(Joint::LeftHip).y > pose.joint(Joint::RightHip).y,
            "facing +x, left is +y"
        );
        let facing = activepose_pose::estimate::facing(&pose.joints.map(Some)).unwrap();
        assert!(facing.x > 0.8, "faces forward: {facing}");
        assert!(pose.pelvis.truncate().distance(Vec2::new(1.0, 2.0)) < 0.4, "in place");
    }
}
