//! What one camera's image shows of its detections: the keypoints sorted by how they were
//! reported, the bones between reported joints, the boxes with their identities.

use activepose_geometry::Camera;
use activepose_pose::skeleton::BONES;
use glam::{Vec2, Vec3};

use super::palette::{self, Rgb};
use activepose_formats::recording::DetectionRecord;
use activepose_sim::world::AimedAt;

/// Camera `i`'s label beside its frustum: its id and, where the recording says, what its
/// aiming turned it to this step (`cam 1 · own box`).
pub fn camera_label(i: usize, aimed: Option<AimedAt>) -> String {
    let what = match aimed {
        None => return format!("cam {i}"),
        Some(AimedAt::Estimate) => "estimate",
        Some(AimedAt::OwnBox) => "own box",
        Some(AimedAt::TeammateBox) => "teammate's box",
        Some(AimedAt::LastEstimate) => "last estimate",
        Some(AimedAt::Held) => "held",
        Some(AimedAt::GroundTruth) => "ground truth",
        Some(AimedAt::Off) => return format!("cam {i}"),
    };
    format!("cam {i} · {what}")
}

/// How a detection reported one joint, as triangulation sees it: a keypoint counts only when
/// its confidence is above the triangulation threshold (`TriangulationConfig::min_confidence`,
/// the paper's 0.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// Used (confident) and really visible.
    Seen,
    /// Used although the camera did not really see the joint: a confident guess through an
    /// occluder, which triangulation takes as it comes.
    Occluded,
    /// Not used: a low-confidence guess (most occluded joints) or nothing at all (confidence
    /// 0: outside the image or behind the camera).
    Dropped,
}

impl Mark {
    /// The mark of a joint with confidence `confidence` and true visibility `visible` when
    /// triangulation uses keypoints above `threshold`.
    pub fn of(confidence: f32, visible: bool, threshold: f32) -> Self {
        match (confidence > threshold, visible) {
            (false, _) => Mark::Dropped,
            (true, true) => Mark::Seen,
            (true, false) => Mark::Occluded,
        }
    }
}

/// Everything one camera's image draws for its detections at one step, batched by kind
/// (pixels).
#[derive(Debug, Default, PartialEq)]
pub struct ImageMarks {
    /// Seen keypoints and their identity colours.
    pub seen: Vec<(Vec2, Rgb)>,
    /// Confident keypoints of joints the camera did not really see.
    pub occluded: Vec<Vec2>,
    /// Joints triangulation does not use: where the detector put its low-confidence guess, or,
    /// when it reported nothing, where the joint really was (when that is inside the image).
    pub dropped: Vec<Vec2>,
    /// Bones between two used joints, in the identity colour.
    pub bones: Vec<([Vec2; 2], Rgb)>,
    /// Boxes: centre, size, label, colour (red when the identity is wrong).
    pub boxes: Vec<([f32; 2], [f32; 2], String, Rgb)>,
}

/// The marks of `detections` in `camera` when triangulation uses keypoints above
/// `threshold`; `people` are the true joints (for where unreported joints really were).
pub fn image_marks(
    camera: &Camera,
    detections: &[DetectionRecord],
    people: &[Vec<Vec3>],
    threshold: f32,
) -> ImageMarks {
    let mut marks = ImageMarks::default();
    for d in detections {
        let colour = palette::person(d.identity);
        let uv = |j: usize| Vec2::new(d.keypoints[j][0], d.keypoints[j][1]);
        let used = |j: usize| d.keypoints[j][2] > threshold;
        for (j, (keypoint, &visible)) in d.keypoints.iter().zip(&d.visible).enumerate() {
            match Mark::of(keypoint[2], visible, threshold) {
                Mark::Seen => marks.seen.push((uv(j), colour)),
                Mark::Occluded => marks.occluded.push(uv(j)),
                Mark::Dropped if keypoint[2] > 0.0 => marks.dropped.push(uv(j)),
                Mark::Dropped => {
                    let truth = people.get(d.true_identity).and_then(|p| p.get(j));
                    if let Some(uv) = truth.and_then(|&p| camera.sees(p)) {
                        marks.dropped.push(uv);
                    }
                }
            }
        }
        marks.bones.extend(
            BONES
                .iter()
                .filter(|&&(a, b)| used(a) && used(b))
                .map(|&(a, b)| ([uv(a), uv(b)], colour)),
        );
        let [xc, yc, w, h] = d.bbox;
        let (label, box_colour) = if d.identity == d.true_identity {
            (format!("id {}", d.identity), colour)
        } else {
            (format!("id {} (is {})", d.identity, d.true_identity), palette::DROPPED)
        };
        marks.boxes.push(([xc, yc], [w, h], label, box_colour));
    }
    marks
}

/// A small cross (two segments of half-size `half_px`) centred on `p`.
pub fn cross(p: Vec2, half_px: f32) -> [[Vec2; 2]; 2] {
    [
        [p - Vec2::splat(half_px), p + Vec2::splat(half_px)],
        [p + Vec2::new(-half_px, half_px), p + Vec2::new(half_px, -half_px)],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::tests::camera;

    #[test]
    fn a_cameras_label_says_what_it_aimed_at() {
        assert_eq!(camera_label(2, None), "cam 2");
        assert_eq!(camera_label(1, Some(AimedAt::OwnBox)), "cam 1 · own box");
        assert_eq!(camera_label(0, Some(AimedAt::GroundTruth)), "cam 0 · ground truth");
        assert_eq!(camera_label(0, Some(AimedAt::Off)), "cam 0");
    }

    #[test]
    fn joints_are_marked_by_the_triangulation_threshold_then_visibility() {
        assert_eq!(Mark::of(0.8, true, 0.3), Mark::Seen);
        assert_eq!(Mark::of(0.6, false, 0.3), Mark::Occluded);
        // At the threshold a keypoint is not used (triangulation takes those strictly above).
        assert_eq!(Mark::of(0.3, false, 0.3), Mark::Dropped);
        assert_eq!(Mark::of(0.2, true, 0.3), Mark::Dropped);
        assert_eq!(Mark::of(0.0, false, 0.3), Mark::Dropped);
    }

    #[test]
    fn a_detection_splits_into_seen_occluded_and_dropped_joints() {
        let cam = camera();
        let person: Vec<Vec3> = activepose_pose::skeleton::rest_pose(1.75).to_vec();
        let mut keypoints: Vec<[f32; 3]> = person
            .iter()
            .map(|&p| {
                let uv = cam.project(p).unwrap();
                [uv.x, uv.y, 0.9]
            })
            .collect();
        let mut visible = vec![true; 14];
        visible[3] = false; // right elbow occluded but guessed confidently
        keypoints[4][2] = 0.0; // left wrist not reported at all
        visible[6] = false; // left hip occluded, a low-confidence guess beside it
        keypoints[6] = [keypoints[6][0] + 5.0, keypoints[6][1], 0.1];
        let detection = DetectionRecord {
            identity: 0,
            true_identity: 0,
            keypoints: keypoints.clone(),
            visible,
            bbox: [160.0, 120.0, 40.0, 100.0],
        };
        let marks =
            image_marks(&cam, std::slice::from_ref(&detection), std::slice::from_ref(&person), 0.3);
        assert_eq!(marks.seen.len(), 11);
        assert!(marks.seen.iter().all(|(_, c)| *c == palette::TARGET));
        assert_eq!(marks.occluded, vec![Vec2::new(keypoints[3][0], keypoints[3][1])]);
        // The unreported wrist is drawn where it really was, the hip's weak guess where the
        // detector put it.
        let truth = cam.project(person[4]).unwrap();
        assert_eq!(marks.dropped.len(), 2);
        assert!(marks.dropped[0].distance(truth) < 1e-3);
        assert_eq!(marks.dropped[1], Vec2::new(keypoints[6][0], keypoints[6][1]));
        // The bones of unused joints go: left elbow-wrist, and the left hip's three
        // (shoulder, other hip, knee); the other 11 stay.
        assert_eq!(marks.bones.len(), BONES.len() - 4);
        assert_eq!(marks.boxes[0].2, "id 0");

        let wrong = DetectionRecord { identity: 0, true_identity: 1, ..detection };
        let marks = image_marks(&cam, &[wrong], &[person.clone(), person], 0.3);
        assert_eq!(marks.boxes[0].2, "id 0 (is 1)");
        assert_eq!(marks.boxes[0].3, palette::DROPPED);
    }

    #[test]
    fn a_simulated_crowd_gives_every_kind_of_mark() {
        // The detector's own output, not made-up keypoints: over a crowded episode every kind
        // of mark occurs (occluded joints mostly get low-confidence guesses, some confident
        // wrong ones).
        use activepose_formats::recording::{StepRecord, camera_of, centred_image_size};
        use activepose_sim::scene::Scene;
        use activepose_sim::world::{World, WorldConfig};
        let scene = std::sync::Arc::new(Scene::builtin("blank").unwrap());
        let config = WorldConfig { cameras: 3, humans: 7, ..WorldConfig::default() };
        let mut world = World::new(scene, config, 2).unwrap();
        let (mut seen, mut occluded, mut dropped) = (0, 0, 0);
        for _ in 0..40 {
            let actions = vec![vec![1; 3]; 3];
            let checked = world.config().action_space.check_per_camera(&actions, 3).unwrap();
            let report = world.step(&checked).unwrap();
            let record = StepRecord::new(&world, &report, &actions, vec![], &[], None);
            let people: Vec<Vec<Vec3>> =
                record.people.iter().map(|p| p.iter().map(|&j| Vec3::from(j)).collect()).collect();
            for (raw, detections) in record.cameras.iter().zip(&record.detections) {
                let camera = camera_of(raw, centred_image_size(raw)).unwrap();
                let marks = image_marks(&camera, detections, &people, 0.3);
                seen += marks.seen.len();
                occluded += marks.occluded.len();
                dropped += marks.dropped.len();
            }
        }
        assert!(seen > 0 && occluded > 0 && dropped > 0, "{seen} {occluded} {dropped}");
    }

    #[test]
    fn a_cross_is_centred_on_its_point() {
        let [a, b] = cross(Vec2::new(10.0, 20.0), 4.0);
        assert_eq!(a, [Vec2::new(6.0, 16.0), Vec2::new(14.0, 24.0)]);
        assert_eq!((b[0] + b[1]) / 2.0, Vec2::new(10.0, 20.0));
    }
}
