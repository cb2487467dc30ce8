//! The rule-based aiming's choice of what each camera turns to, step by step.
//!
//! With [`AimSource::Estimate`] (crowd_pose_v6's default) a camera turns, in order of
//! preference, to
//! 1. the team's estimate of the target's centre made at the last perception, when there is
//!    one;
//! 2. otherwise the target's box in its own image at the last perception: it turns to centre
//!    the box (the ray through the box's centre, with the same gain and per-step limit);
//! 3. otherwise a teammate's sighting of the target at the last perception: the point on the
//!    ray through the centre of the target's box in that teammate's image, at the depth at
//!    which a person of the crowd's mean stature fills the box's height (one view fixes a
//!    direction; the known size of people fixes the range);
//! 4. otherwise its last estimate of the target's centre, while that is at most
//!    [`WorldConfig::aim_memory_steps`](super::WorldConfig::aim_memory_steps) steps old;
//! 5. otherwise nothing: it holds its orientation.
//!
//! [`AimSource::EstimateOrOwnBox`] is crowd_pose_v5's rule: the same without step 3.
//! [`AimSource::LatestEstimate`] is crowd_pose_v4's rule: the latest estimate however old,
//! nothing before the first.

use activepose_geometry::{Intrinsics, ProjectionMatrix};
use glam::{DMat3, DVec3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::AimSource;

/// What a camera's rule-based aiming turned it to in a step (recorded per camera and step).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AimedAt {
    /// The team's estimate of the target made at the last perception.
    Estimate,
    /// The target's box in this camera's own image (no estimate at the last perception).
    OwnBox,
    /// A teammate's sighting of the target: its box, ranged by people's stature (neither an
    /// estimate nor a box of its own).
    TeammateBox,
    /// An older estimate of the target (neither of the above).
    LastEstimate,
    /// Nothing to turn to: the camera held its orientation.
    #[default]
    Held,
    /// The target's true centre of the previous step (the authors' protocol).
    GroundTruth,
    /// No rule-based aiming: passive cameras, or the full action space's own rotation.
    Off,
}

/// What one camera remembers for its aiming from the perceptions so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct AimMemory {
    /// Its latest estimate of the target's centre and the step it was made at.
    pub estimate: Option<(Vec3, usize)>,
    /// The target's box `(xc, yc, w, h)` in its own image at the last perception, pixels.
    pub target_box: Option<[f32; 4]>,
    /// Where a teammate's box of the target at the last perception puts it ([`sighting`]),
    /// world metres.
    pub teammate_sighting: Option<Vec3>,
}

/// What a camera turns to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum AimTarget {
    /// A point in the world, metres.
    Point(Vec3),
    /// A direction in the camera's frame.
    Direction(Vec3),
}

/// The aim of one camera at the start of a step: `now` is the step index of the last
/// perception, `truth` the target's true centre (for [`AimSource::GroundTruth`]).
pub(crate) fn choose(
    source: AimSource,
    memory: &AimMemory,
    now: usize,
    memory_steps: usize,
    truth: Option<Vec3>,
    intrinsics: &Intrinsics,
) -> (Option<AimTarget>, AimedAt) {
    let fresh = memory.estimate.filter(|&(_, at)| at == now).map(|(c, _)| c);
    let last = |limit: usize| {
        memory.estimate.filter(|&(_, at)| now - at <= limit).map(|(c, _)| AimTarget::Point(c))
    };
    match source {
        AimSource::Off => (None, AimedAt::Off),
        AimSource::GroundTruth => (truth.map(AimTarget::Point), AimedAt::GroundTruth),
        AimSource::LatestEstimate => match (fresh, last(usize::MAX)) {
            (Some(c), _) => (Some(AimTarget::Point(c)), AimedAt::Estimate),
            (None, Some(old)) => (Some(old), AimedAt::LastEstimate),
            (None, None) => (None, AimedAt::Held),
        },
        AimSource::Estimate | AimSource::EstimateOrOwnBox => {
            let teammates = source == AimSource::Estimate;
            if let Some(c) = fresh {
                (Some(AimTarget::Point(c)), AimedAt::Estimate)
            } else if let Some([xc, yc, _, _]) = memory.target_box {
                let ray = intrinsics.unproject(Vec2::new(xc, yc));
                (Some(AimTarget::Direction(ray)), AimedAt::OwnBox)
            } else if let Some(point) = memory.teammate_sighting.filter(|_| teammates) {
                (Some(AimTarget::Point(point)), AimedAt::TeammateBox)
            } else if let Some(old) = last(memory_steps) {
                (Some(old), AimedAt::LastEstimate)
            } else {
                (None, AimedAt::Held)
            }
        }
    }
}

/// Where one camera's box of a person puts them: the point on the ray through the box's
/// centre at the depth (along the optical axis) at which a person of `stature_m` metres fills
/// the box's height, `depth = focal_y_px * stature_m / box_height_px`. `projection` is the
/// camera's `K [R | t]`, so `M^-1 (u, v, 1)` has unit depth, with `M` its left 3x3 block.
/// `None` for a box without height or a projection with no inverse (a message that did not
/// arrive is all zeros).
pub(crate) fn sighting(
    projection: &ProjectionMatrix,
    bbox: [f32; 4],
    focal_y_px: f32,
    stature_m: f32,
) -> Option<Vec3> {
    let [xc, yc, _, height_px] = bbox;
    if height_px <= 0.0 {
        return None;
    }
    let row = |r: usize| DVec3::new(projection[r][0], projection[r][1], projection[r][2]);
    let m = DMat3::from_cols(row(0), row(1), row(2)).transpose();
    if m.determinant().abs() < 1e-12 {
        return None;
    }
    let inverse = m.inverse();
    let translation = DVec3::new(projection[0][3], projection[1][3], projection[2][3]);
    let centre = -(inverse * translation);
    let unit_depth_ray = inverse * DVec3::new(f64::from(xc), f64::from(yc), 1.0);
    let depth = f64::from(focal_y_px) * f64::from(stature_m) / f64::from(height_px);
    Some((centre + depth * unit_depth_ray).as_vec3())
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: usize = 40;

    fn memory(estimate_at: Option<usize>, with_box: bool) -> AimMemory {
        AimMemory {
            estimate: estimate_at.map(|at| (Vec3::new(1.0, 2.0, 1.0), at)),
            target_box: with_box.then_some([200.0, 60.0, 20.0, 50.0]),
            teammate_sighting: None,
        }
    }

    fn sighted(memory: AimMemory) -> AimMemory {
        AimMemory { teammate_sighting: Some(Vec3::new(4.0, -1.0, 0.9)), ..memory }
    }

    fn aim(source: AimSource, memory: &AimMemory) -> (Option<AimTarget>, AimedAt) {
        choose(source, memory, NOW, 10, Some(Vec3::X), &Intrinsics::default())
    }

    #[test]
    fn the_fallback_order_is_estimate_own_box_teammates_box_last_estimate_then_hold() {
        let source = AimSource::Estimate;
        // A fresh estimate wins over the box.
        assert_eq!(aim(source, &memory(Some(NOW), true)).1, AimedAt::Estimate);
        // Without one, the box in the camera's own image, even with an older estimate.
        let (target, used) = aim(source, &memory(Some(NOW - 3), true));
        assert_eq!(used, AimedAt::OwnBox);
        let intrinsics = Intrinsics::default();
        let ray = intrinsics.unproject(Vec2::new(200.0, 60.0));
        assert_eq!(target, Some(AimTarget::Direction(ray)));
        // Without a box, a teammate's sighting, before an older estimate; its own box first.
        assert_eq!(aim(source, &sighted(memory(Some(NOW - 3), true))).1, AimedAt::OwnBox);
        let (target, used) = aim(source, &sighted(memory(Some(NOW - 3), false)));
        assert_eq!(target, Some(AimTarget::Point(Vec3::new(4.0, -1.0, 0.9))));
        assert_eq!(used, AimedAt::TeammateBox);
        assert_eq!(aim(source, &sighted(memory(Some(NOW), false))).1, AimedAt::Estimate);
        // Without a box or a sighting, the last estimate while it is at most 10 steps old.
        assert_eq!(aim(source, &memory(Some(NOW - 10), false)).1, AimedAt::LastEstimate);
        assert_eq!(aim(source, &memory(Some(NOW - 11), false)), (None, AimedAt::Held));
        assert_eq!(aim(source, &memory(None, false)), (None, AimedAt::Held));
    }

    #[test]
    fn crowd_pose_v5s_rule_is_the_same_without_teammates_sightings() {
        let source = AimSource::EstimateOrOwnBox;
        let (old, with_box) = (sighted(memory(Some(NOW - 3), false)), memory(Some(NOW - 3), true));
        assert_eq!(aim(source, &old).1, AimedAt::LastEstimate);
        assert_eq!(aim(source, &sighted(memory(None, false))), (None, AimedAt::Held));
        assert_eq!(aim(source, &with_box), aim(AimSource::Estimate, &with_box));
        assert_eq!(aim(source, &memory(Some(NOW), false)).1, AimedAt::Estimate);
    }

    /// A person of the assumed stature whose box is exactly as tall as the stature projects
    /// is put back where they stand; a taller box is nearer along the same ray.
    #[test]
    fn a_sighting_ranges_the_box_by_stature_along_its_ray() {
        use activepose_geometry::{Camera, CameraPose};
        let pose = CameraPose::looking_at(Vec3::new(-3.0, 2.0, 2.5), Vec3::new(1.0, 0.5, 1.0));
        let camera = Camera::from_pose(Intrinsics::default(), &pose.unwrap());
        let projection = camera.projection_matrix();
        let (stature, fy) = (1.75, camera.intrinsics.fy);
        for centre in [Vec3::new(1.0, 0.5, 1.0), Vec3::new(2.5, -0.5, 0.9)] {
            let uv = camera.project(centre).unwrap();
            let depth = camera.to_camera(centre).z;
            let bbox = [uv.x, uv.y, 30.0, fy * stature / depth];
            let point = sighting(&projection, bbox, fy, stature).unwrap();
            assert!(point.distance(centre) < 1e-3, "{point} for {centre}");
            let twice = sighting(&projection, [uv.x, uv.y, 30.0, 2.0 * bbox[3]], fy, stature);
            let nearer = twice.unwrap();
            assert!(
                (nearer.distance(camera.center()) - 0.5 * centre.distance(camera.center())).abs()
                    < 1e-3
            );
            assert!(camera.project(nearer).unwrap().distance(uv) < 1e-2);
        }
        // A box without height, or a message that never arrived (all zeros), places nothing.
        assert_eq!(sighting(&projection, [100.0, 80.0, 10.0, 0.0], fy, stature), None);
        assert_eq!(sighting(&[[0.0; 4]; 3], [100.0, 80.0, 10.0, 40.0], fy, stature), None);
    }

    #[test]
    fn crowd_pose_v4s_rule_keeps_the_latest_estimate_however_old_and_ignores_boxes() {
        let source = AimSource::LatestEstimate;
        assert_eq!(aim(source, &memory(Some(NOW), true)).1, AimedAt::Estimate);
        assert_eq!(aim(source, &memory(Some(0), true)).1, AimedAt::LastEstimate);
        assert_eq!(aim(source, &memory(None, true)), (None, AimedAt::Held));
        assert_eq!(aim(AimSource::Off, &memory(Some(NOW), true)), (None, AimedAt::Off));
        let truth = aim(AimSource::GroundTruth, &memory(None, false));
        assert_eq!(truth, (Some(AimTarget::Point(Vec3::X)), AimedAt::GroundTruth));
    }
}
