//! Per-agent observations and the centralised critic's state, normalised to about `[-1, 1]`.
//!
//! Layout of one agent's observation (all `f32`, values clamped to `[-2, 2]`):
//! - own camera, 9 values: id, world position (3), unit optical axis (3), cos pitch, cos yaw;
//! - [`MAX_HUMANS`] human slots of 18 values, slot `k` for the person the team labels `k`
//!   (slot 0 is the target): world centre (3), world facing (3), centre in this camera's frame
//!   (3), facing in this camera's frame (3), this camera's box `(xc, yc, w, h)` (4), depth of
//!   the centre (1), IoT (1: the box's overlap with the target's box over the target box's
//!   area). Centre, facing and depth come from the agent's estimate of the person in the
//!   world's step report (`StepReport::people_estimates`: the team's triangulation, never the
//!   ground truth) and are zero when the team did not reconstruct the person. The box and
//!   IoT come from this camera's own detection of the person (by its ReID label) and are zero
//!   when it did not detect them. crowd_pose_v5 keeps them whenever this camera detected the
//!   person, reconstructed or not (as the authors' code does); crowd_pose_v4
//!   ([`EnvVersion::CrowdPoseV4`]) zeroes the whole slot of a person not reconstructed;
//! - `max_cameras` teammate slots of 9 values (own camera first), zero-padded, so one policy
//!   serves every team size.
//!
//! Normalisation maps a range `[lo, hi]` to `[-1, 1]`: `(x - lo) / ((hi - lo) / 2) - 1`, with
//! the walking area (x, y), `[-1, 3]` m (z), the camera box the world uses (a larger
//! topology's wider one where there is one), the image, `+-10` m sideways and
//! `[0, 20]` m ahead in camera frames.

use activepose_geometry::Camera;
use activepose_sim::actions::Actions;
use activepose_sim::crowd::HumanId;
use activepose_sim::drone::Drone;
use activepose_sim::perception::Detection;
use activepose_sim::scene::BoxBounds;
use activepose_sim::world::{PersonEstimate, World};

use crate::EnvVersion;
use glam::Vec3;

/// Most people an observation holds.
pub const MAX_HUMANS: usize = 7;
/// Values per camera.
pub const CAMERA_FEATURES: usize = 9;
/// Values per human slot.
pub const HUMAN_FEATURES: usize = 18;
/// Largest magnitude of a normalised value.
pub const BOUND: f32 = 2.0;

/// Observation length for a padding of `max_cameras` (without the per-slot "reconstructed"
/// value: [`observation_len_of`] for a config's).
pub fn observation_len(max_cameras: usize) -> usize {
    let layout = ObservationLayout {
        version: EnvVersion::default(),
        max_cameras,
        reconstructed_value: false,
    };
    layout.len()
}

/// Observation length of `config`'s envs.
pub fn observation_len_of(config: &crate::EnvConfig) -> usize {
    ObservationLayout::of(config).len()
}

/// State length for a padding of `max_cameras` and `components` action components: every
/// camera's features, every camera's last action one-hot (`components x 3` choices), every
/// person's true centre.
pub fn state_len(max_cameras: usize, components: usize) -> usize {
    (CAMERA_FEATURES + 3 * components) * max_cameras + 3 * MAX_HUMANS
}

/// Where each field of the centralised critic's state lies (its length is [`state_len`]):
/// every camera's [`camera_features`] (`max_cameras` slots), then every camera's last action
/// one-hot, then every person's true centre (x, y, z), normalised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    /// Camera slots.
    pub max_cameras: usize,
    /// Action components.
    pub components: usize,
}

impl StateLayout {
    /// The state's length.
    pub fn len(&self) -> usize {
        state_len(self.max_cameras, self.components)
    }

    /// Whether the state holds nothing (no camera slot and no person: never for an env).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Where camera slot `slot`'s features start.
    pub fn camera(&self, slot: usize) -> usize {
        slot * CAMERA_FEATURES
    }

    /// Where camera slot `slot`'s normalised world position (x, y, z) starts.
    pub fn camera_position(&self, slot: usize) -> usize {
        self.camera(slot) + 1
    }

    /// Where camera slot `slot`'s last action one-hot (`components x 3`) starts.
    pub fn last_action(&self, slot: usize) -> usize {
        CAMERA_FEATURES * self.max_cameras + slot * 3 * self.components
    }

    /// Where person `human`'s normalised true centre (x, y, z) starts (0: the target).
    pub fn human_centre(&self, human: usize) -> usize {
        (CAMERA_FEATURES + 3 * self.components) * self.max_cameras + 3 * human
    }
}

#[inline]
fn normalise(x: f32, lo: f32, hi: f32) -> f32 {
    ((x - lo) / ((hi - lo) / 2.0) - 1.0).clamp(-BOUND, BOUND)
}

/// The inverse of the normalisation of a value within `[lo, hi]` (one not clamped):
/// `lo + (p + 1) (hi - lo) / 2`.
#[inline]
pub fn denormalise(p: f32, lo: f32, hi: f32) -> f32 {
    lo + (p + 1.0) * (hi - lo) / 2.0
}

/// The 9 features of a camera; its position is normalised by `camera_box`, the box the
/// cameras fly in (the scene's, or a larger topology's wider one).
pub fn camera_features(
    drone: &Drone,
    id: usize,
    max_cameras: usize,
    camera_box: &BoxBounds,
) -> [f32; CAMERA_FEATURES] {
    let b = camera_box;
    let p = drone.pose.position;
    let axis = drone.pose.forward();
    let id = if max_cameras > 1 { 2.0 * id as f32 / (max_cameras - 1) as f32 - 1.0 } else { 0.0 };
    [
        id,
        normalise(p.x, b.min[0], b.max[0]),
        normalise(p.y, b.min[1], b.max[1]),
        normalise(p.z, b.min[2], b.max[2]),
        axis.x,
        axis.y,
        axis.z,
        drone.pose.pitch.cos(),
        drone.pose.yaw.cos(),
    ]
}

/// How an env lays out its observations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObservationLayout {
    /// Which version's slot rule applies.
    pub version: EnvVersion,
    /// Teammate slots.
    pub max_cameras: usize,
    /// Whether each human slot ends in a 0/1 "reconstructed" value
    /// (`EnvConfig::observe_reconstructed`).
    pub reconstructed_value: bool,
}

impl ObservationLayout {
    /// The layout of `config`'s envs.
    pub fn of(config: &crate::EnvConfig) -> Self {
        Self {
            version: config.version,
            max_cameras: config.max_cameras,
            reconstructed_value: config.observe_reconstructed,
        }
    }

    /// Values per human slot: [`HUMAN_FEATURES`], plus the "reconstructed" value when there is
    /// one.
    pub fn slot_len(&self) -> usize {
        HUMAN_FEATURES + usize::from(self.reconstructed_value)
    }

    /// The observation's length: own camera, [`MAX_HUMANS`] slots, `max_cameras` teammates.
    pub fn len(&self) -> usize {
        CAMERA_FEATURES + MAX_HUMANS * self.slot_len() + CAMERA_FEATURES * self.max_cameras
    }

    /// Whether the observation holds nothing (never: it always holds the own camera).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Writes one agent's observation into `out` (length [`observation_len_of`]): `detections` are
/// its own camera's, `estimates` its estimate of every person by label
/// (`StepReport::people_estimates[agent]`).
///
/// # Panics
/// When `out` has the wrong length.
pub fn write_observation(
    out: &mut [f32],
    agent: usize,
    detections: &[Detection],
    estimates: &[Option<PersonEstimate>],
    layout: ObservationLayout,
    world: &World,
    camera: &Camera,
) {
    let ObservationLayout { version, max_cameras, reconstructed_value } = layout;
    let slot_len = layout.slot_len();
    let drones = world.drones();
    assert_eq!(out.len(), layout.len(), "observation buffer length");
    out.fill(0.0);
    out[..CAMERA_FEATURES].copy_from_slice(&camera_features(
        &drones[agent],
        agent,
        max_cameras,
        world.camera_box(),
    ));
    let area = &world.scene().config.area;
    let image = (camera.intrinsics.width_px as f32, camera.intrinsics.height_px as f32);
    let target_box = detections.iter().find(|d| d.identity == HumanId(0)).map(|d| d.bbox);
    for (h, estimate) in estimates.iter().enumerate().take(MAX_HUMANS) {
        if estimate.is_none() && version == EnvVersion::CrowdPoseV4 {
            continue;
        }
        let slot = &mut out[CAMERA_FEATURES + h * slot_len..CAMERA_FEATURES + (h + 1) * slot_len];
        // Depth in this camera's frame, when reconstructed (slot 16).
        let mut depth = None;
        if let Some(estimate) = estimate {
            let c = estimate.centre;
            let f = estimate.facing.unwrap_or(Vec3::ZERO);
            let c_cam = camera.to_camera(c);
            let f_cam = camera.camera_from_world.transform_vector(f);
            slot[..6].copy_from_slice(&[
                normalise(c.x, area.min[0], area.max[0]),
                normalise(c.y, area.min[1], area.max[1]),
                normalise(c.z, -1.0, 3.0),
                f.x,
                f.y,
                f.z,
            ]);
            slot[6..12].copy_from_slice(&[
                normalise(c_cam.x, -10.0, 10.0),
                normalise(c_cam.y, -10.0, 10.0),
                normalise(c_cam.z, 0.0, 20.0),
                f_cam.x,
                f_cam.y,
                f_cam.z,
            ]);
            depth = Some(normalise(c_cam.z, 0.0, 20.0));
            if reconstructed_value {
                slot[HUMAN_FEATURES] = 1.0;
            }
        }
        if let Some(d) = detections.iter().find(|d| d.identity == HumanId(h)) {
            let [xc, yc, w, hgt] = d.bbox;
            slot[12..18].copy_from_slice(&[
                normalise(xc, 0.0, image.0),
                normalise(yc, 0.0, image.1),
                normalise(w, 0.0, image.0),
                normalise(hgt, 0.0, image.1),
                depth.unwrap_or(0.0),
                target_box.map_or(0.0, |t| intersection_over_target(d.bbox, t)),
            ]);
        }
    }
    let teammates = CAMERA_FEATURES + MAX_HUMANS * slot_len;
    let order = std::iter::once(agent).chain((0..drones.len()).filter(|&j| j != agent));
    for (slot, j) in order.take(max_cameras).enumerate() {
        let start = teammates + slot * CAMERA_FEATURES;
        out[start..start + CAMERA_FEATURES].copy_from_slice(&camera_features(
            &drones[j],
            j,
            max_cameras,
            world.camera_box(),
        ));
    }
}

/// Area of the intersection of two `(xc, yc, w, h)` boxes over the area of `target`.
pub fn intersection_over_target(bbox: [f32; 4], target: [f32; 4]) -> f32 {
    let span =
        |b: [f32; 4]| (b[0] - b[2] / 2.0, b[1] - b[3] / 2.0, b[0] + b[2] / 2.0, b[1] + b[3] / 2.0);
    let (a, t) = (span(bbox), span(target));
    let w = (a.2.min(t.2) - a.0.max(t.0)).max(0.0);
    let h = (a.3.min(t.3) - a.1.max(t.1)).max(0.0);
    let area = target[2] * target[3];
    if area > 0.0 { (w * h / area).clamp(0.0, 1.0) } else { 0.0 }
}

/// Writes the centralised critic's state into `out` (length [`state_len`]): camera features,
/// then each camera's last action one-hot, then the people's true centres.
///
/// # Panics
/// When `out` has the wrong length.
pub fn write_state(
    out: &mut [f32],
    last_actions: &Actions,
    true_centres: &[Vec3],
    max_cameras: usize,
    components: usize,
    world: &World,
) {
    let drones = world.drones();
    assert_eq!(out.len(), state_len(max_cameras, components), "state buffer length");
    out.fill(0.0);
    let layout = StateLayout { max_cameras, components };
    for (j, drone) in drones.iter().enumerate().take(max_cameras) {
        let at = layout.camera(j);
        out[at..at + CAMERA_FEATURES].copy_from_slice(&camera_features(
            drone,
            j,
            max_cameras,
            world.camera_box(),
        ));
    }
    for (j, action) in last_actions.iter().enumerate().take(max_cameras) {
        for (k, &choice) in action.iter().take(components).enumerate() {
            out[layout.last_action(j) + k * 3 + choice.min(2)] = 1.0;
        }
    }
    let area = &world.scene().config.area;
    for (h, c) in true_centres.iter().enumerate().take(MAX_HUMANS) {
        let at = layout.human_centre(h);
        out[at..at + 3].copy_from_slice(&[
            normalise(c.x, area.min[0], area.max[0]),
            normalise(c.y, area.min[1], area.max[1]),
            normalise(c.z, -1.0, 3.0),
        ]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_of_boxes() {
        let target = [100.0, 100.0, 20.0, 40.0];
        assert_eq!(intersection_over_target(target, target), 1.0);
        assert_eq!(intersection_over_target([200.0, 100.0, 20.0, 40.0], target), 0.0);
        let half = intersection_over_target([110.0, 100.0, 20.0, 40.0], target);
        assert!((half - 0.5).abs() < 1e-6);
        assert_eq!(normalise(5.0, -5.0, 5.0), 1.0);
        assert_eq!(normalise(-5.0, -5.0, 5.0), -1.0);
        assert_eq!(normalise(100.0, -5.0, 5.0), BOUND, "clamped");
    }
}
