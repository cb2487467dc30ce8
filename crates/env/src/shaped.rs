//! The shaped per-camera rewards of the AirCapRL-style baseline: centring, distance,
//! obstruction, overlap with pedestrians, anti-collision, height and the air wall. Computed
//! every step from the ground truth and reported in the infos whichever reward is trained on.

use activepose_sim::crowd::{HumanId, Person};
use activepose_sim::drone::Drone;
use activepose_sim::perception::Detection;
use activepose_sim::scene::BoxBounds;
use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::observation::intersection_over_target;

/// Shaped-reward settings (defaults: the values of docs/paper.md, "Rewards").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShapedConfig {
    /// Half-angle of the cone the target should be in, degrees: centring is
    /// `min(0, cos a - cos cone)`.
    pub centring_cone_deg: f32,
    /// Distances earning the full distance reward, metres.
    pub distance_range_m: [f32; 2],
    /// Fall of the distance reward per relative unit outside the range.
    pub distance_slope: f32,
    /// Scale of the obstruction term, metres: `1 - 1 / ((d / scale)^2 + 1)`.
    pub obstruction_scale_m: f32,
    /// People closer than this to a camera cost `collision_penalty` each, metres.
    pub collision_radius_m: f32,
    /// Penalty per person too close.
    pub collision_penalty: f32,
    /// Weight of the height term `w exp(-decay (z - z_lo) / (z_hi - z_lo))`.
    pub height_weight: f32,
    /// Decay of the height term.
    pub height_decay: f32,
}

impl Default for ShapedConfig {
    fn default() -> Self {
        Self {
            centring_cone_deg: 30.0,
            distance_range_m: [1.5, 3.0],
            distance_slope: 5.0,
            obstruction_scale_m: 4.0,
            collision_radius_m: 0.8,
            collision_penalty: 5.0,
            height_weight: 0.5,
            height_decay: 5.0,
        }
    }
}

impl ShapedConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`activepose_sim::SimError::InvalidField`] naming the first bad field.
    pub fn validate(&self) -> Result<(), activepose_sim::SimError> {
        let fail =
            |field: &str, value: f32, allowed: &str| activepose_sim::SimError::InvalidField {
                source_name: "shaped reward config".into(),
                field: field.into(),
                value: value.to_string(),
                allowed: allowed.into(),
            };
        let [near, far] = self.distance_range_m;
        if !(near > 0.0 && near <= far && far.is_finite()) {
            return Err(fail("distance_range_m", near, "0 < near <= far"));
        }
        for (field, value) in [
            ("obstruction_scale_m", self.obstruction_scale_m),
            ("collision_radius_m", self.collision_radius_m),
        ] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(fail(field, value, "(0, inf) m"));
            }
        }
        if !(0.0..90.0).contains(&self.centring_cone_deg) {
            return Err(fail("centring_cone_deg", self.centring_cone_deg, "[0, 90) deg"));
        }
        Ok(())
    }
}

/// One camera's shaped reward, term by term.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ShapedTerms {
    /// `min(0, cos a - cos 30 deg)`, `a` the angle between the optical axis and the target.
    pub centring: f32,
    /// 1 inside the distance range, falling outside, floor -1.
    pub distance: f32,
    /// `1 - 1 / ((d / 4 m)^2 + 1)` for the pedestrian between camera and target nearest the line
    /// of sight (`d` its distance from it); 1 when nobody stands between.
    pub obstruction: f32,
    /// Minus the sum of the pedestrians' overlap with the target's box in this camera.
    pub iot: f32,
    /// Minus the penalty per person within the collision radius.
    pub collision: f32,
    /// The height term.
    pub height: f32,
    /// Minus how far the attempted move would have left the camera box, metres.
    pub out_of_box: f32,
    /// The sum of the terms.
    pub total: f32,
}

/// Distance from `p` to the segment `a b`, and where along it (`0..1`) the nearest point is.
fn to_segment(p: Vec3, a: Vec3, b: Vec3) -> (f32, f32) {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p.distance(a + t * ab), t)
}

/// The shaped terms of `drone` this step.
pub fn shaped_terms(
    drone: &Drone,
    people: &[Person],
    detections: &[Detection],
    box_overshoot_m: f32,
    camera_box: &BoxBounds,
    config: &ShapedConfig,
) -> ShapedTerms {
    let camera = drone.pose.position;
    let target = people[0].pose.center();
    let to_target = target - camera;
    let distance_m = to_target.length();
    let cos_angle = drone.pose.forward().dot(to_target.normalize_or_zero());
    let centring = (cos_angle - config.centring_cone_deg.to_radians().cos()).min(0.0);
    let [near, far] = config.distance_range_m;
    let distance = if distance_m < near {
        1.0 - config.distance_slope * (near - distance_m) / near
    } else if distance_m > far {
        1.0 - config.distance_slope * (distance_m - far) / far
    } else {
        1.0
    }
    .max(-1.0);
    let obstruction = people[1..]
        .iter()
        .filter_map(|p| {
            let (d, t) = to_segment(p.pose.center(), camera, target);
            (t > 0.0 && t < 1.0)
                .then(|| 1.0 - 1.0 / ((d / config.obstruction_scale_m).powi(2) + 1.0))
        })
        .fold(1.0f32, f32::min);
    let target_box = detections.iter().find(|d| d.true_identity == HumanId(0)).map(|d| d.bbox);
    let iot = target_box.map_or(0.0, |t| {
        -detections
            .iter()
            .filter(|d| d.true_identity != HumanId(0))
            .map(|d| intersection_over_target(d.bbox, t))
            .sum::<f32>()
    });
    let too_close =
        people.iter().filter(|p| p.body_axis_distance(camera) < config.collision_radius_m).count();
    let collision = -config.collision_penalty * too_close as f32;
    let (lo, hi) = (camera_box.min[2], camera_box.max[2]);
    let height = config.height_weight * (-config.height_decay * (camera.z - lo) / (hi - lo)).exp();
    let out_of_box = -box_overshoot_m;
    let total = centring + distance + obstruction + iot + collision + height + out_of_box;
    ShapedTerms { centring, distance, obstruction, iot, collision, height, out_of_box, total }
}

#[cfg(test)]
mod tests {
    use super::*;
    use activepose_geometry::{CameraPose, Intrinsics};
    use activepose_sim::crowd::{Crowd, CrowdConfig};
    use activepose_sim::scene::Scene;

    #[test]
    fn the_terms_follow_their_definitions() {
        let scene = Scene::builtin("blank").unwrap();
        let crowd = Crowd::new(&scene, 1, &CrowdConfig::default(), 0).unwrap();
        let target = crowd.target().pose.center();
        let config = ShapedConfig::default();
        let bounds = scene.config.camera_box;
        // 2 m away at the target's height, looking straight at it: full distance and centring.
        let at = target + Vec3::new(2.0, 0.0, 0.0);
        let drone = Drone {
            pose: CameraPose::looking_at(at, target).unwrap(),
            intrinsics: Intrinsics::default(),
        };
        let terms = shaped_terms(&drone, crowd.people(), &[], 0.0, &bounds, &config);
        assert_eq!(terms.distance, 1.0);
        assert!(terms.centring.abs() < 1e-6);
        assert_eq!(terms.obstruction, 1.0, "nobody in between");
        assert_eq!(terms.collision, 0.0);
        // Looking away costs centring; 6 m away costs distance (1 - 5 * 3 / 3, floored at -1).
        let away = Drone {
            pose: CameraPose::looking_at(at, at + Vec3::new(1.0, 0.0, 0.0)).unwrap(),
            ..drone
        };
        assert!(shaped_terms(&away, crowd.people(), &[], 0.0, &bounds, &config).centring < -1.0);
        let far = Drone {
            pose: CameraPose::looking_at(target + Vec3::new(6.0, 0.0, 0.0), target).unwrap(),
            ..drone
        };
        assert_eq!(shaped_terms(&far, crowd.people(), &[], 0.0, &bounds, &config).distance, -1.0);
        // Too close: the collision penalty; trying to leave the box: the overshoot.
        let close = Drone {
            pose: CameraPose::looking_at(target + Vec3::new(0.5, 0.0, 0.0), target).unwrap(),
            ..drone
        };
        let terms = shaped_terms(&close, crowd.people(), &[], 0.25, &bounds, &config);
        assert_eq!(terms.collision, -5.0);
        assert_eq!(terms.out_of_box, -0.25);
        let sum = terms.centring
            + terms.distance
            + terms.obstruction
            + terms.iot
            + terms.collision
            + terms.height
            + terms.out_of_box;
        assert!((terms.total - sum).abs() < 1e-6);
    }
}
