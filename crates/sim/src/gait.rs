//! A walking gait whose phase follows the distance walked: hip flexion, knee bend in swing,
//! opposite arm swing, pelvis twist and a forward lean, all growing with speed. The stance
//! foot is placed on the terrain, which gives the body its natural bob.

use std::f32::consts::{PI, TAU};

#[cfg(test)]
use activepose_pose::skeleton::Joint;
use activepose_pose::skeleton::{JOINT_COUNT, Side, from_sides};
use glam::{Mat3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::body::{BodyPose, BodyShape};
use crate::terrain::Terrain;

/// Gait parameters. Angles in degrees (as in config files), converted here.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaitConfig {
    /// Stride (two steps) as a multiple of stature. About 0.8 at a normal walk.
    pub stride_per_height: f32,
    /// Speed at which the swing amplitudes below are reached, metres per second.
    pub reference_speed: f32,
    /// Peak hip flexion and extension, degrees.
    pub hip_swing_deg: f32,
    /// Peak extra knee bend in the swing phase, degrees.
    pub knee_swing_deg: f32,
    /// Knee bend when standing, degrees.
    pub knee_rest_deg: f32,
    /// Peak shoulder swing, degrees.
    pub arm_swing_deg: f32,
    /// Elbow bend, degrees.
    pub elbow_bend_deg: f32,
    /// Peak pelvis twist about the vertical, degrees.
    pub pelvis_twist_deg: f32,
    /// Forward lean of the trunk at the reference speed, degrees.
    pub lean_deg: f32,
}

impl Default for GaitConfig {
    fn default() -> Self {
        Self {
            stride_per_height: 0.8,
            reference_speed: 1.3,
            hip_swing_deg: 25.0,
            knee_swing_deg: 50.0,
            knee_rest_deg: 4.0,
            arm_swing_deg: 22.0,
            elbow_bend_deg: 15.0,
            pelvis_twist_deg: 6.0,
            lean_deg: 4.0,
        }
    }
}

impl GaitConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`crate::SimError::InvalidField`] naming the first bad field.
    pub fn validate(&self) -> Result<(), crate::SimError> {
        for (field, value) in [
            ("gait.stride_per_height", self.stride_per_height),
            ("gait.reference_speed", self.reference_speed),
        ] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(crate::SimError::invalid_field(
                    "crowd config",
                    field,
                    value,
                    "(0, inf)",
                ));
            }
        }
        Ok(())
    }

    /// How much the gait phase advances (radians) for `distance_m` walked by a person of
    /// stature `height_m`.
    pub fn phase_advance(&self, distance_m: f32, height_m: f32) -> f32 {
        TAU * distance_m / (self.stride_per_height * height_m)
    }
}

/// The body of a person walking at `speed` (m/s) with gait `phase` (radians), standing at
/// `root` (x, y) on `terrain`, facing `heading` (radians, zero along `+x`).
pub fn walking_pose(
    shape: &BodyShape,
    config: &GaitConfig,
    phase: f32,
    speed: f32,
    root: Vec2,
    heading: f32,
    terrain: &Terrain,
) -> BodyPose {
    let s = (speed / config.reference_speed).clamp(0.0, 1.2);
    let rad = |deg: f32| deg.to_radians() * s;
    let h = shape.height;
    // Body frame: x forward, y left, z up, pelvis at the origin.
    let twist = Mat3::from_rotation_z(rad(config.pelvis_twist_deg) * phase.sin());
    let counter_twist = Mat3::from_rotation_z(-0.5 * rad(config.pelvis_twist_deg) * phase.sin());
    let sagittal = |angle: f32| Vec3::new(angle.sin(), 0.0, -angle.cos());
    let leg = |side: f32, leg_phase: f32| {
        let hip = twist * Vec3::new(0.0, side * shape.hip_half_width(), 0.0);
        let flexion = rad(config.hip_swing_deg) * leg_phase.sin();
        let knee_bend = config.knee_rest_deg.to_radians()
            + rad(config.knee_swing_deg) * leg_phase.cos().max(0.0).powi(2);
        let knee = hip + shape.thigh() * sagittal(flexion);
        let ankle = knee + shape.shank() * sagittal(flexion - knee_bend);
        [hip, knee, ankle]
    };
    let lean = rad(config.lean_deg);
    let neck =
        (shape.shoulder_height() - shape.hip_height()) * Vec3::new(lean.sin(), 0.0, lean.cos());
    let arm = |side: f32, arm_phase: f32| {
        let shoulder =
            neck + counter_twist * Vec3::new(0.0, side * shape.shoulder_half_width(), 0.0);
        let swing = rad(config.arm_swing_deg) * arm_phase.sin();
        let abduction = Vec3::new(0.0, side * 0.12, 0.0);
        let elbow = shoulder + shape.upper_arm() * (sagittal(swing) + abduction).normalize();
        let bend = swing + config.elbow_bend_deg.to_radians() + 0.5 * rad(config.elbow_bend_deg);
        let wrist = elbow + shape.forearm() * (sagittal(bend) + abduction).normalize();
        [shoulder, elbow, wrist]
    };
    // Left leg leads at phase 0; each arm swings with the opposite leg.
    let face = neck + Vec3::new(0.05 * h, 0.0, shape.eye_height() - shape.shoulder_height());
    let eye = |side: f32| face + Vec3::new(0.0, side * 0.018 * h, 0.0);
    let left = Side::from_limbs(arm(1.0, phase + PI), leg(1.0, phase), eye(1.0));
    let right = Side::from_limbs(arm(-1.0, phase), leg(-1.0, phase + PI), eye(-1.0));
    let local: [Vec3; JOINT_COUNT] = from_sides(left, right);
    let head_top = neck + Vec3::new(0.02 * h, 0.0, h - shape.shoulder_height());
    // To the world: turn to the heading, then lift the pelvis until the lower foot stands on
    // the ground under it.
    let turn = Mat3::from_rotation_z(heading);
    let place = |p: Vec3| turn * p + root.extend(0.0);
    let pelvis_height = [left.ankle, right.ankle]
        .iter()
        .map(|a| {
            let world = place(*a);
            terrain.height(world.truncate()) + shape.ankle_height() - a.z
        })
        .fold(f32::NEG_INFINITY, f32::max);
    let lift = Vec3::new(0.0, 0.0, pelvis_height);
    BodyPose {
        joints: local.map(|p| place(p) + lift),
        neck: place(neck) + lift,
        head_top: place(head_top) + lift,
        pelvis: place(Vec3::ZERO) + lift,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::TerrainConfig;

    /// [`walking_pose`] with the default gait on flat ground.
    fn on_flat(shape: &BodyShape, phase: f32, speed: f32, root: Vec2, heading: f32) -> BodyPose {
        let flat = Terrain::new(&TerrainConfig::Flat);
        walking_pose(shape, &GaitConfig::default(), phase, speed, root, heading, &flat)
    }

    #[test]
    fn standing_matches_the_anthropometric_heights() {
        let shape = BodyShape::new(1.8);
        let pose = on_flat(&shape, 0.3, 0.0, Vec2::new(1.0, 2.0), 0.0);
        let z = |j: Joint| pose.joint(j).z;
        assert!((z(Joint::LeftAnkle) - shape.ankle_height()).abs() < 0.01);
        assert!((z(Joint::LeftHip) - shape.hip_height()).abs() < 0.02);
        assert!((z(Joint::LeftShoulder) - shape.shoulder_height()).abs() < 0.02);
        assert!((z(Joint::LeftEye) - shape.eye_height()).abs() < 0.02);
        assert!((pose.head_top.z - 1.8).abs() < 0.03);
        // Facing +x, the left side is +y.
        assert!(pose.joint(Joint::LeftShoulder).y > pose.joint(Joint::RightShoulder).y);
        assert!(pose.joint(Joint::LeftEye).x > pose.pelvis.x, "the eyes are at the front");
        // Segment lengths are kept.
        let d = |a: Joint, b: Joint| pose.joint(a).distance(pose.joint(b));
        assert!((d(Joint::LeftHip, Joint::LeftKnee) - shape.thigh()).abs() < 1e-4);
        assert!((d(Joint::RightElbow, Joint::RightWrist) - shape.forearm()).abs() < 1e-4);
    }

    #[test]
    fn walking_swings_opposite_limbs_and_keeps_a_foot_on_the_ground() {
        let shape = BodyShape::new(1.7);
        let config = GaitConfig::default();
        let terrain = Terrain::new(&TerrainConfig::HeightField {
            amplitude_m: 0.2,
            wavelength_m: 5.0,
            seed: 4,
        });
        let mut pelvis_heights = Vec::new();
        for k in 0..32 {
            let phase = TAU * k as f32 / 32.0;
            let root = Vec2::new(0.1 * k as f32, 0.0);
            let pose = walking_pose(&shape, &config, phase, 1.3, root, 0.0, &terrain);
            let ground = |j: Joint| {
                pose.joint(j).z - terrain.height(pose.joint(j).truncate()) - shape.ankle_height()
            };
            let lowest = ground(Joint::LeftAnkle).min(ground(Joint::RightAnkle));
            assert!(lowest.abs() < 1e-4, "a foot stands on the ground: {lowest}");
            if (phase - PI / 2.0).abs() < 1e-3 {
                // Left thigh forward, left arm back (opposite).
                assert!(pose.joint(Joint::LeftKnee).x > pose.joint(Joint::RightKnee).x);
                assert!(pose.joint(Joint::LeftWrist).x < pose.joint(Joint::RightWrist).x);
            }
            pelvis_heights.push(pose.pelvis.z - terrain.height(pose.pelvis.truncate()));
        }
        let bob = pelvis_heights.iter().fold(f32::NEG_INFINITY, |a, &b| a.max(b))
            - pelvis_heights.iter().fold(f32::INFINITY, |a, &b| a.min(b));
        assert!(bob > 0.01 && bob < 0.12, "vertical bob {bob} m");
        assert!((config.phase_advance(0.8 * 1.7, 1.7) - TAU).abs() < 1e-5, "one stride, one cycle");
    }

    #[test]
    fn the_heading_turns_the_whole_body() {
        let shape = BodyShape::new(1.75);
        let pose = on_flat(&shape, 1.0, 1.0, Vec2::ZERO, std::f32::consts::FRAC_PI_2);
        // Facing +y: the left side is -x.
        assert!(pose.joint(Joint::LeftHip).x < pose.joint(Joint::RightHip).x);
        let facing = activepose_pose::estimate::facing(&pose.joints.map(Some)).unwrap();
        assert!((facing - Vec3::Y).length() < 0.15, "{facing}");
    }
}
