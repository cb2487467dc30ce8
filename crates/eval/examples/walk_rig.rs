//! A small rig's recording of one person walking, in anipose's files, made with the simulator
//! so that its truth is known: `examples/walk-rig/` (docs/real-rigs.md, "From an anipose
//! project to the ranking and the placement").
//!
//! Four cameras (1280 x 720, OpenCV distortion) stand bunched on one side of a 3 x 3 m room,
//! three within 100 degrees of each other and one across, so one side is open. One person (the
//! world's crowd of one, walking to random goals in the room) is seen by each camera through
//! the simulator's detector model; the detected pixels are bent by the camera's lens as a real
//! image would be. The calibration's frame is camera A's, in millimetres, as aniposelib's is
//! when it calibrates without a board on the floor.
//!
//! Writes into OUT (default `examples/walk-rig`): `calibration.toml` (aniposelib's
//! `CameraGroup.dump` layout), `pose-2d/vid-cam<NAME>.csv` (DeepLabCut's CSV, activepose's 14
//! joints under their COCO names, the detector's confidence as the likelihood) and `truth.csv`
//! (`frame,joint,x,y,z`, millimetres in the calibration's frame).
//!
//! Run: `cargo run --release -p activepose-eval --example walk_rig [OUT] [STEPS] [SEED]`
//! (defaults examples/walk-rig, 200, 0).

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

use activepose_eval::placement::{rig_camera, rig_extrinsics};
use activepose_formats::anipose::calibration_toml;
use activepose_formats::keypoints2d::Keypoints2d;
use activepose_geometry::{Camera, CameraPose, Intrinsics};
use activepose_pose::rig::{Distortion, RigCamera, rodrigues_vector};
use activepose_pose::skeleton::Joint;
use activepose_sim::actions::Actions;
use activepose_sim::perception::{DetectorConfig, Occluders, detect_people};
use activepose_sim::scene::Scene;
use activepose_sim::world::{AimSource, World, WorldConfig};
use glam::{DMat3, DVec3, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The room: a 3 x 3 m walking area, flat, even light.
const ROOM: &str = r#"
name = "capture_room"
description = "A 3 x 3 m capture room."
[area]
min = [-1.5, -1.5]
max = [1.5, 1.5]
[camera_box]
min = [-4.0, -4.0, 0.5]
max = [4.0, 4.0, 3.0]
[terrain]
kind = "flat"
[perception]
quality = 1.0
appearance_similarity = 0.1
"#;

/// Each camera: name, azimuth (degrees), distance (m), height (m), focal length (px) and its
/// lens' `k1`.
const CAMERAS: [(&str, f32, f32, f32, f32, f64); 4] = [
    ("A", 0.0, 3.2, 2.3, 1000.0, -0.12),
    ("B", 50.0, 3.0, 1.4, 950.0, -0.20),
    ("C", 100.0, 3.4, 2.0, 1050.0, -0.08),
    ("D", 200.0, 3.0, 1.8, 1000.0, -0.15),
];

fn rows(m: DMat3) -> [[f64; 3]; 3] {
    [m.row(0).to_array(), m.row(1).to_array(), m.row(2).to_array()]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = PathBuf::from(args.first().map_or("examples/walk-rig", String::as_str));
    let steps: usize = args.get(1).map_or(200, |s| s.parse().expect("STEPS: a whole number"));
    let seed: u64 = args.get(2).map_or(0, |s| s.parse().expect("SEED: a whole number"));
    let scene = Arc::new(Scene::from_toml(ROOM, "capture_room").expect("a valid room"));
    let config = WorldConfig {
        cameras: 1,
        humans: 1,
        aim: AimSource::Off,
        dt_s: 0.1,
        ..WorldConfig::default()
    };
    let mut world = World::new(scene.clone(), config.clone(), seed).expect("a valid world");
    let rest = Actions::resting(config.action_space, 1);

    // The cameras in the room's frame (metres, z up), looking at the room's centre 1 m up.
    let ground: Vec<(Camera, Distortion)> = CAMERAS
        .iter()
        .map(|&(_, azimuth, distance, height, focal, k1)| {
            let a = azimuth.to_radians();
            let pose = CameraPose::looking_at(
                Vec3::new(distance * a.cos(), distance * a.sin(), height),
                Vec3::new(0.0, 0.0, 1.0),
            )
            .expect("a camera off the centre");
            let intrinsics = Intrinsics::try_new(focal, focal, 640.0, 360.0, 1280, 720)
                .expect("valid intrinsics");
            (
                Camera::from_pose(intrinsics, &pose),
                Distortion { k1, k2: 0.02, ..Distortion::default() },
            )
        })
        .collect();
    // The calibration's frame: camera A's, millimetres. `p_rig = 1000 (R_A p + t_A)`.
    let a = rig_camera(&ground[0].0, "A".into());
    let (r_a, t_a) = rig_extrinsics(&a);
    let to_rig = |p: Vec3| (1000.0 * (r_a * p.as_dvec3() + t_a)).to_array();
    let rig: Vec<RigCamera> = ground
        .iter()
        .zip(CAMERAS)
        .map(|((camera, distortion), (name, ..))| {
            let g = rig_camera(camera, name.into());
            let (r_i, _) = rig_extrinsics(&g);
            let r = r_i * r_a.transpose();
            let t = 1000.0 * (DVec3::from(g.translation) - r * t_a);
            RigCamera {
                rotation: rodrigues_vector(rows(r)),
                translation: t.to_array(),
                distortion: *distortion,
                ..g
            }
        })
        .collect();

    let detector = DetectorConfig::default();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let joint_names: Vec<String> = Joint::ALL.iter().map(|j| j.name().to_owned()).collect();
    let mut tracks: Vec<Vec<Vec<Option<[f64; 3]>>>> = vec![Vec::new(); rig.len()];
    let mut truth = String::from("frame,joint,x,y,z\n");
    for frame in 0..steps {
        world.step(&rest).expect("resting is valid");
        let people = world.crowd().people();
        let person = &people[0];
        for joint in Joint::ALL {
            let p = to_rig(person.pose.joints[joint.index()]);
            let _ = writeln!(truth, "{frame},{},{:.2},{:.2},{:.2}", joint.name(), p[0], p[1], p[2]);
        }
        let occluders = Occluders::new(people);
        for ((camera, _), (rig_camera, track)) in ground.iter().zip(rig.iter().zip(&mut tracks)) {
            let detections = detect_people(camera, people, &occluders, &scene, &detector, &mut rng);
            let k = camera.intrinsics;
            track.push(match detections.first() {
                None => vec![None; Joint::ALL.len()],
                Some(d) => d
                    .keypoints
                    .iter()
                    .map(|kp| {
                        if kp.confidence <= 0.0 {
                            return None;
                        }
                        // The pinhole pixel bent by the lens, as the real image shows it.
                        let x = f64::from((kp.uv_px.x - k.cx) / k.fx);
                        let y = f64::from((kp.uv_px.y - k.cy) / k.fy);
                        let (x, y) = rig_camera.distortion.distort(x, y);
                        let u = rig_camera.focal_px[0] * x + rig_camera.principal_px[0];
                        let v = rig_camera.focal_px[1] * y + rig_camera.principal_px[1];
                        let inside = (0.0..f64::from(k.width_px)).contains(&u)
                            && (0.0..f64::from(k.height_px)).contains(&v);
                        // Written to a thousandth of a pixel, as detectors' files hold them.
                        let round = |v: f64, places: i32| {
                            let scale = 10f64.powi(places);
                            (v * scale).round() / scale
                        };
                        inside
                            .then(|| [round(u, 3), round(v, 3), round(f64::from(kp.confidence), 4)])
                    })
                    .collect(),
            });
        }
    }
    std::fs::create_dir_all(out.join("pose-2d")).expect("the output folder");
    std::fs::write(out.join("calibration.toml"), calibration_toml(&rig)).expect("calibration");
    for (camera, frames) in rig.iter().zip(tracks) {
        let keypoints = Keypoints2d { joints: joint_names.clone(), frames };
        let file = out.join("pose-2d").join(format!("vid-cam{}.csv", camera.name));
        std::fs::write(file, keypoints.to_deeplabcut_csv("activepose_detector_model"))
            .expect("keypoints");
    }
    std::fs::write(out.join("truth.csv"), truth).expect("truth");
    println!("{steps} frames of {} cameras written to {}", rig.len(), out.display());
}
