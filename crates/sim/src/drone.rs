//! Camera drones: pose, the discrete move actions of the paper, the air wall, pitch limits,
//! the rule-based aiming of the trained setting, and the fixed formations.

use activepose_geometry::{Camera, CameraPose, Intrinsics};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::scene::BoxBounds;

/// Which actions a camera takes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionSpace {
    /// `MultiDiscrete [3, 3, 3]`: moves along the camera's right, up and forward axes; the
    /// camera turns by the rule-based aiming. The paper's trained setting. **Default.**
    #[default]
    Translation,
    /// `MultiDiscrete [3, 3, 3, 3, 3]`: the moves plus pitch and yaw steps.
    Full,
}

impl ActionSpace {
    /// Number of discrete choices per action component (`3` each).
    pub fn nvec(self) -> &'static [usize] {
        match self {
            ActionSpace::Translation => &[3, 3, 3],
            ActionSpace::Full => &[3, 3, 3, 3, 3],
        }
    }
}

/// Camera motion settings. Angles in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DroneConfig {
    /// Length of one move along an axis, metres (choices `-step, 0, +step`).
    pub move_step_m: f32,
    /// Pitch step of the full action space, degrees.
    pub pitch_step_deg: f32,
    /// Yaw step of the full action space, degrees.
    pub yaw_step_deg: f32,
    /// Largest pitch magnitude, degrees.
    pub pitch_limit_deg: f32,
    /// Gain of the rule-based aiming (share of the angle to the aim point turned per step).
    pub aim_gain: f32,
    /// Largest turn of the rule-based aiming per step and axis, degrees.
    pub aim_max_step_deg: f32,
}

impl Default for DroneConfig {
    fn default() -> Self {
        Self {
            move_step_m: 0.3,
            pitch_step_deg: 3.0,
            yaw_step_deg: 5.0,
            pitch_limit_deg: 85.0,
            aim_gain: 0.8,
            aim_max_step_deg: 30.0,
        }
    }
}

impl DroneConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] naming the first bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        let fail = |field: &str, value: f32, allowed: &str| {
            SimError::invalid_field("drone config", field, value, allowed)
        };
        if !(self.move_step_m > 0.0 && self.move_step_m <= 2.0) {
            return Err(fail("move_step_m", self.move_step_m, "(0, 2] m"));
        }
        if !(0.0..=90.0).contains(&self.pitch_limit_deg) {
            return Err(fail("pitch_limit_deg", self.pitch_limit_deg, "[0, 90] deg"));
        }
        if !(0.0..=1.0).contains(&self.aim_gain) {
            return Err(fail("aim_gain", self.aim_gain, "[0, 1]"));
        }
        for (field, value) in [
            ("pitch_step_deg", self.pitch_step_deg),
            ("yaw_step_deg", self.yaw_step_deg),
            ("aim_max_step_deg", self.aim_max_step_deg),
        ] {
            if !(0.0..=180.0).contains(&value) {
                return Err(fail(field, value, "[0, 180] deg"));
            }
        }
        Ok(())
    }
}

/// One camera agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Drone {
    /// Where it is and where it looks.
    pub pose: CameraPose,
    /// Its lens.
    pub intrinsics: Intrinsics,
}

/// Decodes an action component `0, 1, 2` into `-1, 0, +1`.
fn signed(choice: usize) -> f32 {
    choice as f32 - 1.0
}

impl Drone {
    /// The calibrated camera at the drone's pose.
    pub fn camera(&self) -> Camera {
        Camera::from_pose(self.intrinsics, &self.pose)
    }

    /// The world-frame move of an action's translation part (before the air wall): the
    /// choices along the camera's right, up and forward axes.
    pub fn move_of(&self, action: &[usize], config: &DroneConfig) -> Vec3 {
        let step = config.move_step_m;
        let up = -self.pose.down();
        step * (signed(action[0]) * self.pose.right()
            + signed(action[1]) * up
            + signed(action[2]) * self.pose.forward())
    }

    /// Applies a move in the world frame, zeroing each world axis that would leave `bounds`
    /// (the air wall).
    ///
    /// Returns how far the attempted position lay outside the box, metres (0 inside).
    pub fn translate(&mut self, step: Vec3, bounds: &BoxBounds) -> f32 {
        let next = self.pose.position + step;
        let mut applied = step;
        let mut overshoot = Vec3::ZERO;
        for axis in 0..3 {
            let outside = (bounds.min[axis] - next[axis]).max(next[axis] - bounds.max[axis]);
            if outside > 0.0 {
                applied[axis] = 0.0;
                overshoot[axis] = outside;
            }
        }
        self.pose.position += applied;
        overshoot.length()
    }

    /// Turns by `d_pitch` and `d_yaw` (radians), keeping the pitch within the limit.
    pub fn turn(&mut self, d_pitch: f32, d_yaw: f32, config: &DroneConfig) {
        let limit = config.pitch_limit_deg.to_radians();
        self.pose.pitch = (self.pose.pitch + d_pitch).clamp(-limit, limit);
        self.pose.yaw = wrap(self.pose.yaw + d_yaw);
    }

    /// The rule-based aiming: turn towards `aim` by `aim_gain` of the angle, at most
    /// `aim_max_step_deg` per axis. In the camera frame `(x, y, z)` of the aim point,
    /// the yaw error is `atan2(x, z)` (to the right) and the pitch error
    /// `atan2(y, sqrt(x^2 + z^2))` (downwards). Returns `(d_pitch, d_yaw)` applied, radians.
    pub fn aim_at(&mut self, aim: Vec3, config: &DroneConfig) -> (f32, f32) {
        self.aim_along(self.camera().to_camera(aim), config)
    }

    /// The rule-based aiming towards a direction `p` given in this camera's frame (`x` right,
    /// `y` down, `z` forward; any length), with the gain and per-step limit of
    /// [`Drone::aim_at`]: what turning to centre a pixel is, with `p` the pixel's ray.
    /// Returns `(d_pitch, d_yaw)` applied, radians.
    pub fn aim_along(&mut self, p: Vec3, config: &DroneConfig) -> (f32, f32) {
        if !p.is_finite() || p.length_squared() < 1e-12 {
            return (0.0, 0.0);
        }
        let max = config.aim_max_step_deg.to_radians();
        // Right is negative yaw and down negative pitch in the world convention.
        let d_yaw = (-config.aim_gain * p.x.atan2(p.z)).clamp(-max, max);
        let d_pitch = (-config.aim_gain * p.y.atan2(Vec2::new(p.x, p.z).length())).clamp(-max, max);
        self.turn(d_pitch, d_yaw, config);
        (d_pitch, d_yaw)
    }

    /// Applies a full-space action's rotation part (components 3 and 4: pitch, yaw).
    pub fn rotate_by_action(&mut self, action: &[usize], config: &DroneConfig) {
        let d_pitch = signed(action[3]) * config.pitch_step_deg.to_radians();
        let d_yaw = signed(action[4]) * config.yaw_step_deg.to_radians();
        self.turn(d_pitch, d_yaw, config);
    }
}

fn wrap(angle: f32) -> f32 {
    (angle + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI
}

/// The paper's fixed formations (3 m high, pitch -35 deg): 2 cameras at (1.5, 5) and
/// (-1.5, 5) with optical axes crossing at a right angle (over (0, 3.5)), 3 adds (0, -3)
/// facing +y, 4 at the corners (+-5, +-5) and 5 on a pentagon of radius 5 from (0, -5), these
/// aimed at the area's centre. `None` for other team sizes (see the larger topologies).
pub fn fixed_formation(cameras: usize, intrinsics: Intrinsics) -> Option<Vec<Drone>> {
    let height = 3.0;
    let pitch = (-35f32).to_radians();
    let facing = |position: Vec2, yaw: f32| Drone {
        pose: CameraPose { position: position.extend(height), pitch, yaw },
        intrinsics,
    };
    let toward_centre = |position: Vec2| facing(position, (-position.y).atan2(-position.x));
    let right_angle_pair = || {
        // Optical axes crossing at 90 degrees: each turned 45 degrees off the -y direction.
        let down_y = -std::f32::consts::FRAC_PI_2;
        [
            facing(Vec2::new(1.5, 5.0), down_y - std::f32::consts::FRAC_PI_4),
            facing(Vec2::new(-1.5, 5.0), down_y + std::f32::consts::FRAC_PI_4),
        ]
    };
    match cameras {
        2 => Some(right_angle_pair().to_vec()),
        3 => {
            let mut drones = right_angle_pair().to_vec();
            drones.push(facing(Vec2::new(0.0, -3.0), std::f32::consts::FRAC_PI_2));
            Some(drones)
        }
        4 => Some(
            [(5.0, 5.0), (-5.0, 5.0), (-5.0, -5.0), (5.0, -5.0)]
                .map(|(x, y)| toward_centre(Vec2::new(x, y)))
                .to_vec(),
        ),
        5 => Some(
            (0..5)
                .map(|k| {
                    let angle =
                        -std::f32::consts::FRAC_PI_2 + std::f32::consts::TAU * k as f32 / 5.0;
                    toward_centre(5.0 * Vec2::new(angle.cos(), angle.sin()))
                })
                .collect(),
        ),
        _ => None,
    }
}

/// The larger fixed topologies of the paper's appendix (more passive cameras than the active
/// team), all facing the area's centre. Ring radii the paper leaves out are 5 m (inner) and
/// 7.19 m (outer); `pitch -35 deg at 3 m` is the standard ring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Topology {
    /// 6: two rings of 3, the outer at 1.5 m height and pitch 0, turned 60 deg.
    TwoRings6,
    /// 8: an octagon.
    Octagon8,
    /// 16: a double octagon, radius 5 m at 3 m (pitch -35 deg) and 7.19 m at 1.5 m (pitch 0).
    DoubleOctagon16,
    /// 16: two octagons, the second at 2.5 m, pitch -45 deg, turned 22.5 deg.
    TwoOctagons16,
    /// 16: an octagon and an outer octagon at 4 m, pitch -30 deg.
    HighOuterRing16,
    /// 24: the double octagon plus a third octagon at 4 m, pitch -50 deg.
    ThreeRings24,
}

impl Topology {
    /// Every topology.
    pub const ALL: [Topology; 6] = [
        Topology::TwoRings6,
        Topology::Octagon8,
        Topology::DoubleOctagon16,
        Topology::TwoOctagons16,
        Topology::HighOuterRing16,
        Topology::ThreeRings24,
    ];

    /// Number of cameras.
    pub fn cameras(self) -> usize {
        match self {
            Topology::TwoRings6 => 6,
            Topology::Octagon8 => 8,
            Topology::DoubleOctagon16 | Topology::TwoOctagons16 | Topology::HighOuterRing16 => 16,
            Topology::ThreeRings24 => 24,
        }
    }

    /// The camera box of the larger topologies (docs/paper.md: x, y in `[-10, 10]` m around the
    /// centre, z in `[0.9, 4.0]` m), wider than the scenes' own.
    pub fn camera_box(self, centre: Vec2) -> BoxBounds {
        BoxBounds {
            min: [centre.x - 10.0, centre.y - 10.0, 0.9],
            max: [centre.x + 10.0, centre.y + 10.0, 4.0],
        }
    }

    /// The cameras, around `centre` (x, y).
    pub fn drones(self, centre: Vec2, intrinsics: Intrinsics) -> Vec<Drone> {
        // (count, radius m, height m, pitch deg, turn deg)
        let rings: &[(usize, f32, f32, f32, f32)] = match self {
            Topology::TwoRings6 => &[(3, 5.0, 3.0, -35.0, 0.0), (3, 7.19, 1.5, 0.0, 60.0)],
            Topology::Octagon8 => &[(8, 5.0, 3.0, -35.0, 0.0)],
            Topology::DoubleOctagon16 => &[(8, 5.0, 3.0, -35.0, 0.0), (8, 7.19, 1.5, 0.0, 22.5)],
            Topology::TwoOctagons16 => &[(8, 5.0, 3.0, -35.0, 0.0), (8, 5.0, 2.5, -45.0, 22.5)],
            Topology::HighOuterRing16 => &[(8, 5.0, 3.0, -35.0, 0.0), (8, 7.19, 4.0, -30.0, 22.5)],
            Topology::ThreeRings24 => &[
                (8, 5.0, 3.0, -35.0, 0.0),
                (8, 7.19, 1.5, 0.0, 22.5),
                (8, 7.19, 4.0, -50.0, 11.25),
            ],
        };
        rings
            .iter()
            .flat_map(|&(count, radius, height, pitch, turn)| {
                (0..count).map(move |k| {
                    let angle = -std::f32::consts::FRAC_PI_2
                        + (turn.to_radians())
                        + std::f32::consts::TAU * k as f32 / count as f32;
                    let position = centre + radius * Vec2::new(angle.cos(), angle.sin());
                    let yaw = (centre.y - position.y).atan2(centre.x - position.x);
                    Drone {
                        pose: CameraPose {
                            position: position.extend(height),
                            pitch: pitch.to_radians(),
                            yaw,
                        },
                        intrinsics,
                    }
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera_box() -> BoxBounds {
        BoxBounds { min: [-6.5, -6.5, 0.9], max: [6.5, 6.5, 3.0] }
    }

    #[test]
    fn moves_follow_the_camera_axes_and_stop_at_the_air_wall() {
        let config = DroneConfig::default();
        let mut drone = Drone {
            pose: CameraPose::new(Vec3::new(0.0, 0.0, 2.0), 0.0, 0.0).unwrap(),
            intrinsics: Intrinsics::default(),
        };
        // Forward along +x, right is -y, up is +z.
        assert!((drone.move_of(&[1, 1, 2], &config) - Vec3::new(0.3, 0.0, 0.0)).length() < 1e-6);
        assert!((drone.move_of(&[2, 1, 1], &config) - Vec3::new(0.0, -0.3, 0.0)).length() < 1e-6);
        assert!((drone.move_of(&[1, 2, 1], &config) - Vec3::new(0.0, 0.0, 0.3)).length() < 1e-6);
        assert_eq!(drone.move_of(&[1, 1, 1], &config), Vec3::ZERO);
        drone.pose.position = Vec3::new(6.4, 0.0, 2.9);
        drone.translate(Vec3::new(0.3, 0.3, 0.3), &camera_box());
        assert_eq!(drone.pose.position, Vec3::new(6.4, 0.3, 2.9), "x and z would leave the box");
    }

    #[test]
    fn aiming_turns_towards_the_target_within_limits() {
        let config = DroneConfig::default();
        let mut drone = Drone {
            pose: CameraPose::new(Vec3::new(-4.0, 0.0, 3.0), 0.0, 0.0).unwrap(),
            intrinsics: Intrinsics::default(),
        };
        let target = Vec3::new(0.0, 2.0, 1.0);
        let before = drone.camera().to_camera(target);
        for _ in 0..20 {
            drone.aim_at(target, &config);
        }
        let after = drone.camera().to_camera(target);
        assert!(after.x.abs() < 1e-3 && after.y.abs() < 1e-3, "centred: {after}");
        assert!(before.x.abs() > 0.5, "it had to turn");
        // One step turns at most 30 degrees.
        let mut sharp = Drone {
            pose: CameraPose::new(Vec3::ZERO, 0.0, 0.0).unwrap(),
            intrinsics: Intrinsics::default(),
        };
        let (_, d_yaw) = sharp.aim_at(Vec3::new(0.0, 5.0, 0.0), &config);
        assert!((d_yaw - 30f32.to_radians()).abs() < 1e-5, "left turn, clipped: {d_yaw}");
        sharp.turn(2.0, 0.0, &config);
        assert!((sharp.pose.pitch - 85f32.to_radians()).abs() < 1e-6, "pitch limit");
    }

    #[test]
    fn fixed_formations_look_at_the_area() {
        for cameras in 2..=5 {
            let drones = fixed_formation(cameras, Intrinsics::default()).unwrap();
            assert_eq!(drones.len(), cameras);
            for drone in &drones {
                assert_eq!(drone.pose.position.z, 3.0);
                assert!(
                    drone.camera().sees(Vec3::new(0.0, 0.0, 1.0)).is_some(),
                    "{cameras} cameras: centre in view"
                );
            }
        }
        let pair = fixed_formation(2, Intrinsics::default()).unwrap();
        let (a, b) = (
            pair[0].pose.forward().truncate().normalize(),
            pair[1].pose.forward().truncate().normalize(),
        );
        assert!(a.dot(b).abs() < 1e-5, "the pair's axes cross at a right angle");
        assert!(fixed_formation(6, Intrinsics::default()).is_none());
    }

    #[test]
    fn the_larger_topologies_have_their_sizes_and_face_the_centre() {
        let sizes: Vec<usize> = Topology::ALL
            .iter()
            .map(|t| t.drones(Vec2::ZERO, Intrinsics::default()).len())
            .collect();
        assert_eq!(sizes, vec![6, 8, 16, 16, 16, 24]);
        let declared: Vec<usize> = Topology::ALL.iter().map(|t| t.cameras()).collect();
        assert_eq!(declared, sizes);
        for topology in Topology::ALL {
            for drone in topology.drones(Vec2::ZERO, Intrinsics::default()) {
                let towards = (-drone.pose.position.truncate()).normalize();
                assert!(
                    drone.pose.forward().truncate().normalize().dot(towards) > 0.999,
                    "{topology:?}"
                );
            }
        }
    }
}
