//! What one camera's image shows of its detections: the keypoints sorted by how they were
//! reported, the bones between reported joints, the boxes with their identities.

use activepose_geometry::Camera;
use activepose_pose::skeleton::BONES;
use glam::{Vec2, Vec3};

use super::palette::{self, Rgb};
use crate::recording::DetectionRecord;

/// How a detection reported one joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// Reported and really visible.
    Seen,
    /// Reported although the camera did not really see it (occluded, guessed).
    Occluded,
    /// Nothing reported (confidence 0): e.g. outside the image or dropped by the detector.
    Dropped,
}

impl Mark {
    /// The mark of a joint with confidence `confidence` and true visibility `visible`.
    pub fn of(confidence: f32, visible: bool) -> Self {
        match (confidence > 0.0, visible) {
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
    /// Occluded but reported keypoints.
    pub occluded: Vec<Vec2>,
    /// Where the dropped joints really were (their true projection, when inside the image).
    pub dropped: Vec<Vec2>,
    /// Bones between two reported joints, in the identity colour.
    pub bones: Vec<([Vec2; 2], Rgb)>,
    /// Boxes: centre, size, label, colour (red when the identity is wrong).
    pub boxes: Vec<([f32; 2], [f32; 2], String, Rgb)>,
}

/// The marks of `detections` in `camera`; `people` are the true joints (for where dropped
/// joints really were).
pub fn image_marks(
    camera: &Camera,
    detections: &[DetectionRecord],
    people: &[Vec<Vec3>],
) -> ImageMarks {
    let mut marks = ImageMarks::default();
    for d in detections {
        let colour = palette::person(d.identity);
        let uv = |j: usize| Vec2::new(d.keypoints[j][0], d.keypoints[j][1]);
        let reported = |j: usize| d.keypoints[j][2] > 0.0;
        for (j, (keypoint, &visible)) in d.keypoints.iter().zip(&d.visible).enumerate() {
            match Mark::of(keypoint[2], visible) {
                Mark::Seen => marks.seen.push((uv(j), colour)),
                Mark::Occluded => marks.occluded.push(uv(j)),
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
                .filter(|&&(a, b)| reported(a) && reported(b))
                .map(|&(a, b)| ([uv(a), uv(b)], colour)),
        );
        let [xc, yc, w, h] = d.bbox;
        let (label, box_colour) = if d.identity == d.true_identity {
            (format!("id {}", d.identity), colour)
        } else {
            (
                format!("id {} (is {})", d.identity, d.true_identity),
                palette::DROPPED,
            )
        };
        marks.boxes.push(([xc, yc], [w, h], label, box_colour));
    }
    marks
}

/// A small cross (two segments of half-size `half_px`) centred on `p`.
pub fn cross(p: Vec2, half_px: f32) -> [[Vec2; 2]; 2] {
    [
        [p - Vec2::splat(half_px), p + Vec2::splat(half_px)],
        [
            p + Vec2::new(-half_px, half_px),
            p + Vec2::new(half_px, -half_px),
        ],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use activepose_geometry::{CameraPose, Intrinsics};

    fn camera() -> Camera {
        let pose =
            CameraPose::looking_at(Vec3::new(-5.0, 0.0, 1.0), Vec3::new(0.0, 0.0, 1.0)).unwrap();
        Camera::from_pose(Intrinsics::default(), &pose)
    }

    #[test]
    fn joints_are_marked_by_confidence_then_visibility() {
        assert_eq!(Mark::of(0.8, true), Mark::Seen);
        assert_eq!(Mark::of(0.3, false), Mark::Occluded);
        assert_eq!(Mark::of(0.0, true), Mark::Dropped);
        assert_eq!(Mark::of(0.0, false), Mark::Dropped);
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
        visible[3] = false; // right elbow occluded but reported
        keypoints[4][2] = 0.0; // left wrist dropped
        let detection = DetectionRecord {
            identity: 0,
            true_identity: 0,
            keypoints: keypoints.clone(),
            visible,
            bbox: [160.0, 120.0, 40.0, 100.0],
        };
        let marks = image_marks(
            &cam,
            std::slice::from_ref(&detection),
            std::slice::from_ref(&person),
        );
        assert_eq!(marks.seen.len(), 12);
        assert!(marks.seen.iter().all(|(_, c)| *c == palette::TARGET));
        assert_eq!(
            marks.occluded,
            vec![Vec2::new(keypoints[3][0], keypoints[3][1])]
        );
        // The dropped wrist is drawn where it really was.
        let truth = cam.project(person[4]).unwrap();
        assert_eq!(marks.dropped.len(), 1);
        assert!(marks.dropped[0].distance(truth) < 1e-3);
        // The left elbow-wrist bone goes; the other 14 stay.
        assert_eq!(marks.bones.len(), BONES.len() - 1);
        assert_eq!(marks.boxes[0].2, "id 0");

        let wrong = DetectionRecord {
            identity: 0,
            true_identity: 1,
            ..detection
        };
        let marks = image_marks(&cam, &[wrong], &[person.clone(), person]);
        assert_eq!(marks.boxes[0].2, "id 0 (is 1)");
        assert_eq!(marks.boxes[0].3, palette::DROPPED);
    }

    #[test]
    fn a_cross_is_centred_on_its_point() {
        let [a, b] = cross(Vec2::new(10.0, 20.0), 4.0);
        assert_eq!(a, [Vec2::new(6.0, 16.0), Vec2::new(14.0, 24.0)]);
        assert_eq!((b[0] + b[1]) / 2.0, Vec2::new(10.0, 20.0));
    }
}
