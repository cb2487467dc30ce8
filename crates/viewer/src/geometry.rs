//! The geometry the viewer draws, computed from the recording: where each camera is and how
//! it is turned, what of a person falls inside an image, and how close the cameras came.

use activepose_geometry::Camera;
use activepose_pose::skeleton::{BONES, Joint};
use glam::{Vec2, Vec3};

/// `world_from_camera` as Rerun's `Transform3D` takes it: the translation (the camera's
/// centre, metres) and the rotation's columns (the camera's right, down and forward axes in
/// the world frame).
pub fn world_from_camera(camera: &Camera) -> ([f32; 3], [[f32; 3]; 3]) {
    let world = camera.camera_from_world.inverse();
    (world.translation.to_array(), world.rotation.to_cols_array_2d())
}

/// The four corners of the image, seen `depth_m` in front of the camera, in the world frame
/// (top left, top right, bottom right, bottom left): the far end of the frustum the viewer
/// draws.
pub fn frustum_corners(camera: &Camera, depth_m: f32) -> [Vec3; 4] {
    let k = camera.intrinsics;
    let (w, h) = (k.width_px as f32, k.height_px as f32);
    let world_from_camera = camera.camera_from_world.inverse();
    [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]
        .map(|[u, v]| world_from_camera.transform_point(depth_m * k.unproject(Vec2::new(u, v))))
}

/// The part of the segment `a`-`b` (pixels) inside the image `[0, width] x [0, height]`
/// (Liang-Barsky clipping), `None` when none of it is.
pub fn clip_to_image(a: Vec2, b: Vec2, width: f32, height: f32) -> Option<[Vec2; 2]> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    for (p, q) in [(-d.x, a.x), (d.x, width - a.x), (-d.y, a.y), (d.y, height - a.y)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then(|| [a + t0 * d, a + t1 * d])
}

/// A person's bones as seen by `camera`: each bone with both joints in front of it,
/// projected and clipped to the image (pixels).
pub fn projected_bones(camera: &Camera, joints: &[Vec3]) -> Vec<[Vec2; 2]> {
    let k = camera.intrinsics;
    let pixels: Vec<Option<Vec2>> = joints.iter().map(|&j| camera.project(j)).collect();
    BONES
        .iter()
        .filter_map(|&(a, b)| {
            let (pa, pb) = (pixels.get(a).copied()??, pixels.get(b).copied()??);
            clip_to_image(pa, pb, k.width_px as f32, k.height_px as f32)
        })
        .collect()
}

/// The bones whose two joints are both known (`Some`), for a partly lost estimate.
pub fn known_bones(joints: &[Option<Vec3>]) -> Vec<[Vec3; 2]> {
    BONES
        .iter()
        .filter_map(|&(a, b)| Some([joints.get(a).copied()??, joints.get(b).copied()??]))
        .collect()
}

/// The bones of a complete skeleton.
pub fn bones(joints: &[Vec3]) -> Vec<[Vec3; 2]> {
    BONES.iter().filter_map(|&(a, b)| Some([*joints.get(a)?, *joints.get(b)?])).collect()
}

/// Smallest distance from a camera centre to a person, metres, estimated from joints alone
/// (recordings made before `min_camera_human_distance_m` was added lack the simulator's value): each person as a vertical line at
/// the middle of the hips from the lowest joint to the highest, as the simulator's body
/// centre line runs from the ground to the top of the head. `None` without cameras or people.
pub fn min_camera_person_distance(centres: &[Vec3], people: &[Vec<Vec3>]) -> Option<f32> {
    let hips = [Joint::LeftHip.index(), Joint::RightHip.index()];
    people
        .iter()
        .filter(|joints| !joints.is_empty())
        .flat_map(|joints| {
            let middle =
                hips.iter().filter_map(|&h| joints.get(h)).fold(Vec3::ZERO, |sum, &j| sum + j)
                    / hips.len() as f32;
            let low = joints.iter().map(|j| j.z).fold(f32::INFINITY, f32::min);
            let high = joints.iter().map(|j| j.z).fold(f32::NEG_INFINITY, f32::max);
            centres.iter().map(move |c| {
                let on_axis = middle.truncate().extend(c.z.clamp(low, high));
                c.distance(on_axis)
            })
        })
        .reduce(f32::min)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use activepose_geometry::{CameraPose, Intrinsics};

    /// A 320x240 camera at `(-5, 0, 1)` looking along `+x` at the origin (shared with the
    /// other viewer modules' tests).
    pub(crate) fn camera() -> Camera {
        let pose =
            CameraPose::looking_at(Vec3::new(-5.0, 0.0, 1.0), Vec3::new(0.0, 0.0, 1.0)).unwrap();
        Camera::from_pose(Intrinsics::default(), &pose)
    }

    #[test]
    fn the_camera_transform_puts_its_centre_and_axes_in_the_world() {
        let cam = camera();
        let (t, cols) = world_from_camera(&cam);
        assert!(Vec3::from(t).distance(Vec3::new(-5.0, 0.0, 1.0)) < 1e-5);
        // Forward (camera z, the third column) is world +x; down (camera y) is world -z.
        assert!(Vec3::from(cols[2]).distance(Vec3::X) < 1e-5, "{cols:?}");
        assert!(Vec3::from(cols[1]).distance(-Vec3::Z) < 1e-5, "{cols:?}");
    }

    #[test]
    fn frustum_corners_project_back_onto_the_image_corners() {
        let cam = camera();
        let corners = frustum_corners(&cam, 2.0);
        let k = cam.intrinsics;
        let expected = [
            [0.0, 0.0],
            [k.width_px as f32, 0.0],
            [k.width_px as f32, k.height_px as f32],
            [0.0, k.height_px as f32],
        ];
        for (corner, uv) in corners.iter().zip(expected) {
            let p = cam.project(*corner).unwrap();
            assert!(p.distance(Vec2::from(uv)) < 1e-3, "{p} vs {uv:?}");
            assert!((cam.to_camera(*corner).z - 2.0).abs() < 1e-5);
        }
        // Top left is up and to the camera's left (world +y when looking along +x).
        assert!(corners[0].z > 1.0 && corners[0].y > 0.0);
    }

    #[test]
    fn segments_are_clipped_to_the_image() {
        let (w, h) = (320.0, 240.0);
        let inside = [Vec2::new(10.0, 10.0), Vec2::new(100.0, 50.0)];
        assert_eq!(clip_to_image(inside[0], inside[1], w, h), Some(inside));
        let across = clip_to_image(Vec2::new(-100.0, 120.0), Vec2::new(400.0, 120.0), w, h);
        assert_eq!(across, Some([Vec2::new(0.0, 120.0), Vec2::new(320.0, 120.0)]));
        assert_eq!(clip_to_image(Vec2::new(-10.0, -10.0), Vec2::new(-1.0, 300.0), w, h), None);
        assert_eq!(
            clip_to_image(Vec2::new(10.0, 250.0), Vec2::new(300.0, 250.0), w, h),
            None,
            "parallel to the bottom edge, below it"
        );
    }

    #[test]
    fn only_bones_in_front_of_the_camera_are_projected() {
        let cam = camera();
        let person: Vec<Vec3> = activepose_pose::skeleton::rest_pose(1.75).to_vec();
        assert_eq!(projected_bones(&cam, &person).len(), BONES.len());
        let behind: Vec<Vec3> = person.iter().map(|j| *j - Vec3::new(10.0, 0.0, 0.0)).collect();
        assert!(projected_bones(&cam, &behind).is_empty());
        for [a, b] in projected_bones(&cam, &person) {
            for p in [a, b] {
                assert!((0.0..=320.0).contains(&p.x) && (0.0..=240.0).contains(&p.y));
            }
        }
    }

    #[test]
    fn lost_joints_drop_their_bones() {
        let person = activepose_pose::skeleton::rest_pose(1.75);
        let mut estimate: Vec<Option<Vec3>> = person.iter().map(|&j| Some(j)).collect();
        assert_eq!(known_bones(&estimate).len(), BONES.len());
        assert_eq!(bones(&person).len(), BONES.len());
        estimate[Joint::LeftElbow.index()] = None;
        // The upper and lower left arm go.
        assert_eq!(known_bones(&estimate).len(), BONES.len() - 2);
        assert!(known_bones(&[None; 14]).is_empty());
    }

    #[test]
    fn the_closest_camera_is_measured_to_the_body_line() {
        let person: Vec<Vec3> = activepose_pose::skeleton::rest_pose(1.75)
            .iter()
            .map(|j| *j + Vec3::new(2.0, 0.0, 0.0))
            .collect();
        let hip_x = (person[Joint::LeftHip.index()].x + person[Joint::RightHip.index()].x) / 2.0;
        // Level with the body: the horizontal distance to the hips' middle.
        let d =
            min_camera_person_distance(&[Vec3::new(-3.0, 0.0, 1.0)], std::slice::from_ref(&person));
        assert!((d.unwrap() - (hip_x + 3.0)).abs() < 1e-4, "{d:?}");
        // High above the head: measured to the highest joint.
        let top = person.iter().map(|j| j.z).fold(f32::MIN, f32::max);
        let above = Vec3::new(hip_x, 0.0, 10.0);
        let d = min_camera_person_distance(&[above, Vec3::new(50.0, 0.0, 1.0)], &[person]);
        assert!((d.unwrap() - (10.0 - top)).abs() < 1e-4, "{d:?}");
        assert_eq!(min_camera_person_distance(&[], &[]), None);
    }
}
