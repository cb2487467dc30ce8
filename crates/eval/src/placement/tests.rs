use super::*;
use activepose_sim::gait::{GaitConfig, walking_pose};

/// The rig's frame: the ground frame turned (up becomes the rig's `-y`, as in a camera's frame)
/// and moved, in millimetres: `p_rig = 1000 (Q p_ground + o)`.
fn rig_from_ground() -> (DMat3, DVec3) {
    let q = DMat3::from_rotation_x(-std::f64::consts::FRAC_PI_2) * DMat3::from_rotation_z(0.4);
    (q, DVec3::new(0.3, -1.2, 2.5))
}

fn to_rig(p: Vec3) -> [f64; 3] {
    let (q, o) = rig_from_ground();
    (1000.0 * (q * p.as_dvec3() + o)).to_array()
}

/// A simulated camera at `azimuth_deg` around the origin, 3 m out and `height` m up, as a rig
/// camera in the rig's frame and millimetres.
fn rig_camera_at(name: &str, azimuth_deg: f64, height: f32) -> RigCamera {
    let a = azimuth_deg.to_radians() as f32;
    let pose = CameraPose::looking_at(
        Vec3::new(3.0 * a.cos(), 3.0 * a.sin(), height),
        Vec3::new(0.0, 0.0, 1.0),
    )
    .unwrap();
    let intrinsics = Intrinsics::try_new(1000.0, 1000.0, 640.0, 360.0, 1280, 720).unwrap();
    let ground = rig_camera(&Camera::from_pose(intrinsics, &pose), name.into());
    let (q, o) = rig_from_ground();
    let (r_g, _) = rig_extrinsics(&ground);
    let r = r_g * q.transpose();
    let t = 1000.0 * (DVec3::from(ground.translation) - r * o);
    let rows = [r.row(0).to_array(), r.row(1).to_array(), r.row(2).to_array()];
    RigCamera { rotation: rodrigues_vector(rows), translation: t.to_array(), ..ground }
}

/// A person 1.75 m tall walking on the spot at the origin, `frames` poses, in the rig's frame.
fn walker(frames: usize) -> Vec<[Option<[f64; 3]>; JOINT_COUNT]> {
    let shape = BodyShape::new(1.75);
    let terrain = Scene::builtin("blank").unwrap().terrain;
    (0..frames)
        .map(|f| {
            let phase = std::f32::consts::TAU * f as f32 / frames as f32;
            let pose =
                walking_pose(&shape, &GaitConfig::default(), phase, 1.0, Vec2::ZERO, 0.3, &terrain);
            pose.joints.map(|p| Some(to_rig(p)))
        })
        .collect()
}

/// Three cameras bunched at 0, 40 and 80 degrees: the other side is open.
fn bunched_rig() -> Vec<RigCamera> {
    vec![rig_camera_at("A", 0.0, 2.0), rig_camera_at("B", 40.0, 1.6), rig_camera_at("C", 80.0, 2.2)]
}

fn config() -> PlacementConfig {
    PlacementConfig {
        azimuth_step_deg: 45.0,
        radii_m: vec![3.0],
        heights_m: vec![1.8],
        draws: 2,
        max_frames: 6,
        unit_mm: 1.0,
        ..PlacementConfig::default()
    }
}

#[test]
fn the_ground_frame_is_found_from_the_subject_and_the_first_camera() {
    let report = place(&bunched_rig(), &walker(6), &config()).unwrap();
    let (q, _) = rig_from_ground();
    let up = DVec3::from(report.frame.axes_in_rig[2]);
    assert_eq!(report.up_source, UpSource::CameraRows);
    assert!(up.dot(q * DVec3::Z) > 1.0 - 1e-9, "up {up:?} against {:?}", q * DVec3::Z);
    assert!((report.stature_m - 1.75).abs() < 0.1, "stature {}", report.stature_m);
    assert!((report.frame.metres_per_unit - 1e-3).abs() < 1e-15);
    // Camera A is 3 m out along x, 2 m up; the ground's origin under the subject.
    let (_, a) = &report.cameras[0];
    assert!(a[1].abs() < 0.05 && (a[0] - 3.0).abs() < 0.1 && (a[2] - 2.0).abs() < 0.1, "{a:?}");
    // The subject alone leans its walk's way, a few degrees; a rolled camera is not used.
    let mut rolled = bunched_rig();
    rolled[1].rotation = rodrigues_vector({
        let r = DMat3::from_rotation_z(1.2) * rig_extrinsics(&rolled[1]).0;
        [r.row(0).to_array(), r.row(1).to_array(), r.row(2).to_array()]
    });
    let leaning = place(&rolled, &walker(6), &config()).unwrap();
    assert_eq!(leaning.up_source, UpSource::Subject);
    let up = DVec3::from(leaning.frame.axes_in_rig[2]);
    assert!(up.dot(q * DVec3::Z) > 0.99, "up {up:?} against {:?}", q * DVec3::Z);
    let given = place(
        &bunched_rig(),
        &walker(3),
        &PlacementConfig { up: Some((q * DVec3::Z).to_array()), ..config() },
    )
    .unwrap();
    assert_eq!(given.up_source, UpSource::Given);
    // Round trip through the two frames.
    let p = DVec3::new(0.4, -1.1, 1.3);
    let back = report.frame.to_ground(report.frame.to_rig(p));
    assert!((back - p).length() < 1e-9, "{back:?}");
}

#[test]
fn the_best_place_for_one_more_camera_is_on_the_open_side() {
    let cameras = bunched_rig();
    let report = place(&cameras, &walker(6), &config()).unwrap();
    assert_eq!(report.candidates.len(), 8);
    let ranking = report.ranking();
    let best = &report.candidates[ranking[0]];
    // The frame's x points at camera A, so azimuths are the rig's own up to the subject's
    // offset from the origin (centimetres).
    assert!(
        (135.0..=315.0).contains(&best.azimuth_deg),
        "best at {} deg: {:?}",
        best.azimuth_deg,
        report.csv()
    );
    let worst = &report.candidates[*ranking.last().unwrap()];
    assert!(
        worst.azimuth_deg <= 90.0 || worst.azimuth_deg >= 360.0 - 45.0,
        "worst at {}",
        worst.azimuth_deg
    );
    assert!(best.ctcr > worst.ctcr && best.ctcr > 0.0);
    assert!(best.with_it.team_reward > report.rig.team_reward, "one more camera helps");
    let (with, without) = (best.with_it.mpjpe_mm.unwrap(), report.rig.mpjpe_mm.unwrap());
    assert!(with < without, "{with} mm with it, {without} without");
    // The CSV is ranked, one row per candidate.
    let csv = report.csv();
    assert_eq!(csv.lines().count(), 9);
    assert!(csv.lines().nth(1).unwrap().starts_with(&format!("1,{},", best.azimuth_deg)), "{csv}");
    // The candidate's place in the rig's frame is where the rig's frame puts it.
    let back = report.frame.to_ground(best.position_rig);
    assert!((back - DVec3::from(best.position_m)).length() < 1e-9);
}

#[test]
fn the_search_is_deterministic_in_its_seed() {
    let (cameras, walker) = (bunched_rig(), walker(4));
    let a = place(&cameras, &walker, &config()).unwrap();
    let b = place(&cameras, &walker, &config()).unwrap();
    assert_eq!(a, b);
    let c = place(&cameras, &walker, &PlacementConfig { seed: 7, ..config() }).unwrap();
    assert_ne!(a.candidates, c.candidates, "another seed draws other noise");
}

#[test]
fn default_grids_follow_the_rig() {
    let report = place(
        &bunched_rig(),
        &walker(3),
        &PlacementConfig {
            radii_m: Vec::new(),
            heights_m: Vec::new(),
            azimuth_step_deg: 90.0,
            draws: 1,
            ..config()
        },
    )
    .unwrap();
    let mut radii: Vec<f64> = report.candidates.iter().map(|c| c.radius_m).collect();
    radii.sort_by(f64::total_cmp);
    radii.dedup();
    let mut heights: Vec<f64> = report.candidates.iter().map(|c| c.height_m).collect();
    heights.sort_by(f64::total_cmp);
    heights.dedup();
    assert_eq!(radii.len(), 3);
    assert!((radii[1] - 3.0).abs() < 0.1, "the rig's median distance: {radii:?}");
    assert_eq!(heights.len(), 3);
    assert!((heights[1] - 2.0).abs() < 0.1, "the rig's median height: {heights:?}");
    assert_eq!(report.candidates.len(), 3 * 3 * 4);
    let figure = report.figure("placement", 3);
    assert_eq!(figure.panels.len(), 3, "one panel per height");
    assert_eq!(figure.panels.iter().map(|p| p.ringed.len()).sum::<usize>(), 3);
}

#[test]
fn bad_input_is_named() {
    let cameras = bunched_rig();
    let mut no_eyes = walker(3);
    for frame in &mut no_eyes {
        frame[Joint::LeftEye.index()] = None;
        frame[Joint::RightEye.index()] = None;
    }
    let error = place(&cameras, &no_eyes, &config()).unwrap_err().to_string();
    assert!(
        error.contains("left_eye") && error.contains("right_eye") && error.contains("--joints"),
        "{error}"
    );
    let error = place(&cameras, &walker(3), &PlacementConfig { like: 3, ..config() }).unwrap_err();
    assert!(error.to_string().contains("`like` = 3"), "{error}");
    let error =
        place(&cameras, &walker(3), &PlacementConfig { unit_mm: 1000.0, ..config() }).unwrap_err();
    assert!(error.to_string().contains("--unit-mm"), "a subject 1750 m tall: {error}");
    let many: Vec<RigCamera> =
        (0..12).map(|k| rig_camera_at("X", f64::from(k) * 30.0, 2.0)).collect();
    assert!(matches!(
        place(&many, &walker(3), &config()),
        Err(PlacementError::TooManyCameras { cameras: 12, .. })
    ));
}
