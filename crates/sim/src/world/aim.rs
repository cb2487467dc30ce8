//! The rule-based aiming's choice of what each camera turns to, step by step.
//!
//! With [`AimSource::Estimate`] (crowd_pose_v5's default) a camera turns, in order of
//! preference, to
//! 1. the team's estimate of the target's centre made at the last perception, when there is
//!    one;
//! 2. otherwise the target's box in its own image at the last perception: it turns to centre
//!    the box (the ray through the box's centre, with the same gain and per-step limit);
//! 3. otherwise its last estimate of the target's centre, while that is at most
//!    [`WorldConfig::aim_memory_steps`](super::WorldConfig::aim_memory_steps) steps old;
//! 4. otherwise nothing: it holds its orientation.
//!
//! [`AimSource::LatestEstimate`] is crowd_pose_v4's rule: the latest estimate however old,
//! nothing before the first.

use activepose_geometry::Intrinsics;
use glam::{Vec2, Vec3};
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
        AimSource::Estimate => {
            if let Some(c) = fresh {
                (Some(AimTarget::Point(c)), AimedAt::Estimate)
            } else if let Some([xc, yc, _, _]) = memory.target_box {
                let ray = intrinsics.unproject(Vec2::new(xc, yc));
                (Some(AimTarget::Direction(ray)), AimedAt::OwnBox)
            } else if let Some(old) = last(memory_steps) {
                (Some(old), AimedAt::LastEstimate)
            } else {
                (None, AimedAt::Held)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: usize = 40;

    fn memory(estimate_at: Option<usize>, with_box: bool) -> AimMemory {
        AimMemory {
            estimate: estimate_at.map(|at| (Vec3::new(1.0, 2.0, 1.0), at)),
            target_box: with_box.then_some([200.0, 60.0, 20.0, 50.0]),
        }
    }

    fn aim(source: AimSource, memory: &AimMemory) -> (Option<AimTarget>, AimedAt) {
        choose(source, memory, NOW, 10, Some(Vec3::X), &Intrinsics::default())
    }

    #[test]
    fn the_fallback_order_is_estimate_own_box_last_estimate_then_hold() {
        let source = AimSource::Estimate;
        // A fresh estimate wins over the box.
        assert_eq!(aim(source, &memory(Some(NOW), true)).1, AimedAt::Estimate);
        // Without one, the box in the camera's own image, even with an older estimate.
        let (target, used) = aim(source, &memory(Some(NOW - 3), true));
        assert_eq!(used, AimedAt::OwnBox);
        let intrinsics = Intrinsics::default();
        let ray = intrinsics.unproject(Vec2::new(200.0, 60.0));
        assert_eq!(target, Some(AimTarget::Direction(ray)));
        // Without a box, the last estimate while it is at most 10 steps old.
        assert_eq!(aim(source, &memory(Some(NOW - 10), false)).1, AimedAt::LastEstimate);
        assert_eq!(aim(source, &memory(Some(NOW - 11), false)), (None, AimedAt::Held));
        assert_eq!(aim(source, &memory(None, false)), (None, AimedAt::Held));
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
