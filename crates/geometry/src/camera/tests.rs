use super::*;
use proptest::prelude::*;

fn pose_strategy() -> impl Strategy<Value = CameraPose> {
    (-6.0f32..6.0, -6.0f32..6.0, 0.5f32..4.0, -1.5f32..1.5, -7.0f32..7.0)
        .prop_map(|(x, y, z, pitch, yaw)| CameraPose::new(Vec3::new(x, y, z), pitch, yaw).unwrap())
}

#[test]
fn default_intrinsics_match_the_paper() {
    let k = Intrinsics::default();
    assert_eq!((k.width_px, k.height_px), (320, 240));
    assert!((k.fx - 160.0).abs() < 1e-4 && (k.fy - 160.0).abs() < 1e-4);
    assert_eq!((k.cx, k.cy), (160.0, 120.0));
}

#[test]
fn camera_axes_are_a_right_handed_orthonormal_frame() {
    let pose = CameraPose::new(Vec3::ZERO, (-35f32).to_radians(), 0.8).unwrap();
    let (r, d, f) = (pose.right(), pose.down(), pose.forward());
    for axis in [r, d, f] {
        assert!((axis.length() - 1.0).abs() < 1e-6);
    }
    assert!(r.dot(d).abs() < 1e-6 && r.dot(f).abs() < 1e-6 && d.dot(f).abs() < 1e-6);
    assert!((r.cross(d) - f).length() < 1e-6, "x cross y must be z");
    assert!(f.z < 0.0, "negative pitch looks down");
    assert!(d.z < 0.0, "image down points towards the ground");
}

#[test]
fn image_directions_follow_the_world() {
    let pose = CameraPose::new(Vec3::new(0.0, 0.0, 2.0), 0.0, 0.0).unwrap();
    let camera = Camera::from_pose(Intrinsics::default(), &pose);
    let ahead = Vec3::new(5.0, 0.0, 2.0);
    // Looking along +x, world -y is to the right in the image and +z is up.
    let right = camera.project(ahead + Vec3::new(0.0, -1.0, 0.0)).unwrap();
    let up = camera.project(ahead + Vec3::new(0.0, 0.0, 1.0)).unwrap();
    assert!(right.x > 160.0 && (right.y - 120.0).abs() < 1e-3);
    assert!(up.y < 120.0 && (up.x - 160.0).abs() < 1e-3);
    // 45 degrees off axis lands on the image border (90 degree field of view).
    let border = camera.project(ahead + Vec3::new(0.0, -5.0, 0.0)).unwrap();
    assert!((border.x - 320.0).abs() < 1e-2);
    assert!(camera.sees(ahead + Vec3::new(0.0, -5.1, 0.0)).is_none());
    assert!(camera.sees(ahead + Vec3::new(0.0, -4.9, 0.0)).is_some());
}

#[test]
fn points_behind_or_not_finite_do_not_project() {
    let pose = CameraPose::new(Vec3::ZERO, 0.0, 0.0).unwrap();
    let camera = Camera::from_pose(Intrinsics::default(), &pose);
    assert!(camera.project(Vec3::new(-1.0, 0.0, 0.0)).is_none());
    assert!(camera.project(Vec3::new(0.0, 1.0, 0.0)).is_none(), "on the camera plane");
    assert!(camera.project(Vec3::new(f32::NAN, 0.0, 0.0)).is_none());
    assert!(camera.project(Vec3::new(f32::INFINITY, 0.0, 0.0)).is_none());
    assert!(camera.ray_through_pixel(glam::Vec2::new(f32::NAN, 1.0)).is_none());
}

#[test]
fn bad_numbers_are_rejected_with_the_field_name() {
    assert!(matches!(
        CameraPose::new(Vec3::ZERO, 2.0, 0.0),
        Err(GeometryError::OutOfRange { field: "pitch", .. })
    ));
    assert!(matches!(
        CameraPose::new(Vec3::new(0.0, f32::NAN, 0.0), 0.0, 0.0),
        Err(GeometryError::NonFinite { field: "position.y", .. })
    ));
    assert!(matches!(
        Intrinsics::try_new(-1.0, 160.0, 160.0, 120.0, 320, 240),
        Err(GeometryError::OutOfRange { field: "fx", .. })
    ));
    assert!(matches!(
        Intrinsics::from_horizontal_fov(320, 240, 3.2),
        Err(GeometryError::OutOfRange { field: "horizontal_fov", .. })
    ));
    assert!(CameraPose::looking_at(Vec3::ONE, Vec3::ONE).is_err());
    assert!(matches!(
        CameraPose::looking_at(Vec3::ONE, Vec3::new(f32::INFINITY, 0.0, 0.0)),
        Err(GeometryError::NonFinite { field: "target.x", .. })
    ));
}

#[test]
fn general_intrinsics_round_trip() {
    let k = Intrinsics::try_new(500.0, 450.0, 300.0, 200.0, 640, 400).unwrap();
    let pose = CameraPose::new(Vec3::new(1.0, 2.0, 2.5), -0.3, 2.0).unwrap();
    let camera = Camera::from_pose(k, &pose);
    for (u, v) in [(10.0, 20.0), (320.5, 199.0), (630.0, 390.0)] {
        let ray = camera.ray_through_pixel(glam::Vec2::new(u, v)).unwrap();
        let uv = camera.project(ray.point_at(3.0)).unwrap();
        assert!((uv - glam::Vec2::new(u, v)).length() < 1e-2, "{uv} vs ({u}, {v})");
    }
    let r = camera.camera_from_world.rotation;
    let expected =
        f64::from(k.fx) * f64::from(r.row(0).x) + f64::from(k.cx) * f64::from(r.row(2).x);
    assert!((camera.projection_matrix()[0][0] - expected).abs() < 1e-9);
}

#[test]
fn looking_at_puts_the_target_on_the_principal_point() {
    let pose = CameraPose::looking_at(Vec3::new(5.0, 5.0, 3.0), Vec3::new(0.0, 0.0, 1.0)).unwrap();
    let camera = Camera::from_pose(Intrinsics::default(), &pose);
    let uv = camera.project(Vec3::new(0.0, 0.0, 1.0)).unwrap();
    assert!((uv - glam::Vec2::new(160.0, 120.0)).length() < 1e-3);
    assert!((camera.center() - pose.position).length() < 1e-5);
}

proptest! {
    #[test]
    fn ray_through_projected_pixel_passes_through_the_point(
        pose in pose_strategy(),
        u in 0.0f32..320.0, v in 0.0f32..240.0, depth in 0.3f32..30.0,
    ) {
        let camera = Camera::from_pose(Intrinsics::default(), &pose);
        let ray = camera.ray_through_pixel(glam::Vec2::new(u, v)).unwrap();
        let p_world = ray.point_at(depth);
        let uv = camera.sees(p_world).unwrap();
        prop_assert!((uv - glam::Vec2::new(u, v)).length() < 2e-2, "{uv} vs ({u}, {v})");
        prop_assert!((ray.origin - pose.position).length() < 1e-4);
    }

    #[test]
    fn projection_matrix_agrees_with_project(
        pose in pose_strategy(),
        x in -8.0f32..8.0, y in -8.0f32..8.0, z in -1.0f32..4.0,
    ) {
        let camera = Camera::from_pose(Intrinsics::default(), &pose);
        let p = Vec3::new(x, y, z);
        let m = camera.projection_matrix();
        let h: Vec<f64> = m.iter()
            .map(|row| row[0] * x as f64 + row[1] * y as f64 + row[2] * z as f64 + row[3])
            .collect();
        match camera.project(p) {
            Some(uv) => {
                prop_assert!(h[2] > 0.0);
                // f32 projection loses relative precision as the depth goes to zero (the
                // depth itself carries ~1e-6 m of rounding): scale the tolerance with it.
                let rounding = 4e-6 * (1.0 + f64::from(p.length()) + f64::from(pose.position.length())) / h[2];
                let tolerance = |u: f64| 5e-2 * (1.0 + u.abs() / 1e3) + u.abs() * rounding;
                prop_assert!((h[0] / h[2] - uv.x as f64).abs() < tolerance(uv.x as f64));
                prop_assert!((h[1] / h[2] - uv.y as f64).abs() < tolerance(uv.y as f64));
            }
            None => prop_assert!(h[2] < 1e-4),
        }
    }
}

#[test]
fn deserialising_checks_the_values() {
    let pose: CameraPose =
        serde_json::from_str(r#"{"position": [0, 0, 2], "pitch": -0.5, "yaw": 1}"#).unwrap();
    assert_eq!(pose.pitch, -0.5);
    let error =
        serde_json::from_str::<CameraPose>(r#"{"position": [0, 0, 2], "pitch": 10, "yaw": 1}"#)
            .unwrap_err();
    assert!(error.to_string().contains("pitch"), "{error}");
    let k = r#"{"fx": 0, "fy": 160, "cx": 160, "cy": 120, "width_px": 320, "height_px": 240}"#;
    assert!(serde_json::from_str::<Intrinsics>(k).unwrap_err().to_string().contains("fx"));
    let scaled = r#"{"rotation": [2, 0, 0, 0, 1, 0, 0, 0, 1], "translation": [0, 0, 0]}"#;
    assert!(
        serde_json::from_str::<RigidTransform>(scaled)
            .unwrap_err()
            .to_string()
            .contains("rotation")
    );
}
