use super::*;
use crate::synthetic::{SyntheticNoise, ring_scene};
use activepose_geometry::{Camera, CameraPose, Intrinsics};
use proptest::prelude::*;

fn camera_at(position: Vec3, target: Vec3) -> Camera {
    Camera::from_pose(Intrinsics::default(), &CameraPose::looking_at(position, target).unwrap())
}

/// Views of one point from cameras at `positions`, all aimed at `aim`, with exact pixels.
fn exact_views(
    positions: &[Vec3],
    aim: Vec3,
    point: Vec3,
) -> (Vec<ProjectionMatrix>, Vec<Vec<Keypoint>>) {
    let cameras: Vec<Camera> = positions.iter().map(|p| camera_at(*p, aim)).collect();
    let keypoints = cameras
        .iter()
        .map(|c| vec![c.project(point).map_or(Keypoint::MISSING, |uv| Keypoint::detected(uv, 1.0))])
        .collect();
    (cameras.iter().map(Camera::projection_matrix).collect(), keypoints)
}

/// Three cameras 3 m around a joint at 1 m height, 2 m up, each seeing it exactly.
fn three_exact_views() -> (Vec<ProjectionMatrix>, Vec<Vec<Keypoint>>) {
    let point = Vec3::new(0.0, 0.0, 1.0);
    let positions = [Vec3::new(3.0, 0.0, 2.0), Vec3::new(0.0, 3.0, 2.0), Vec3::new(-3.0, 0.0, 2.0)];
    exact_views(&positions, point, point)
}

fn views<'a>(projections: &'a [ProjectionMatrix], keypoints: &'a [Vec<Keypoint>]) -> Vec<View<'a>> {
    projections
        .iter()
        .zip(keypoints)
        .map(|(projection, k)| View { projection, keypoints: k })
        .collect()
}

/// Reference DLT: stack the rows and take nalgebra's SVD.
fn svd_dlt(views: &[View], joint: usize) -> DVec3 {
    let rows: Vec<[f64; 4]> = views
        .iter()
        .flat_map(|v| {
            let k = v.keypoints[joint];
            let (u, w) = (f64::from(k.uv_px.x), f64::from(k.uv_px.y));
            let p = v.projection;
            [
                std::array::from_fn(|c| u * p[2][c] - p[0][c]),
                std::array::from_fn(|c| w * p[2][c] - p[1][c]),
            ]
        })
        .collect();
    let a = nalgebra::DMatrix::from_fn(rows.len(), 4, |r, c| rows[r][c]);
    let svd = a.svd(false, true);
    let v_t = svd.v_t.unwrap();
    let smallest = svd.singular_values.imin();
    let x = v_t.row(smallest);
    DVec3::new(x[0] / x[3], x[1] / x[3], x[2] / x[3])
}

fn camera_positions() -> impl Strategy<Value = Vec<Vec3>> {
    prop::collection::vec(
        (0.0f32..std::f32::consts::TAU, 2.0f32..7.0, 0.9f32..3.0)
            .prop_map(|(a, r, z)| Vec3::new(r * a.cos(), r * a.sin(), z)),
        2..7,
    )
}

proptest! {
    #[test]
    fn noise_free_views_triangulate_exactly(
        positions in camera_positions(),
        point in prop::array::uniform3(-0.5f32..0.5),
    ) {
        let point = Vec3::from(point) + Vec3::new(0.0, 0.0, 1.0);
        let (p, k) = exact_views(&positions, Vec3::new(0.0, 0.0, 1.0), point);
        let result = triangulate(&views(&p, &k), &TriangulationConfig::default()).unwrap();
        // Two distinct cameras: lost only if degenerate (collinear with the point).
        if let Some(joint) = result.joints[0] {
            prop_assert!((joint.position - point).length() < 1e-4, "{} vs {point}", joint.position);
            prop_assert!(joint.reprojection_error_px < 0.01);
        } else {
            let rays: Vec<Vec3> = positions.iter().map(|c| (point - *c).normalize()).collect();
            prop_assert!(rays.iter().all(|r| r.cross(rays[0]).length() < 1e-3), "lost with a real baseline");
        }
    }

    #[test]
    fn fast_solver_matches_svd(scene_seed in 0u64..10_000, cameras in 2usize..8) {
        let noise = SyntheticNoise { pixel_sigma: 3.0, dropout: 0.0, outlier_rate: 0.1, outlier_px: 30.0 };
        let scene = ring_scene(cameras, 3.5, noise, scene_seed);
        let views = scene.views();
        // The solver's point itself (`triangulate` then drops the fits an outlier puts behind
        // a camera).
        let config = TriangulationConfig::default();
        for joint in 0..views[0].keypoints.len() {
            let reference = svd_dlt(&views, joint);
            let usable = usable_views(&views, joint, &config);
            let found = dlt(&views, joint, usable, &config).expect("a ring of cameras reconstructs every joint");
            prop_assert!((found - reference).length() < 1e-5 * (1.0 + reference.length()), "joint {joint}: {found} vs {reference}");
        }
    }

    #[test]
    fn degenerate_geometry_never_gives_nan(
        along in prop::array::uniform3(-1.0f32..1.0),
        distances in prop::array::uniform2(0.5f32..6.0),
        jitter in prop::array::uniform2(-1.0f32..1.0),
    ) {
        // Cameras on one line through the point (or at the same place): no baseline.
        let point = Vec3::new(0.0, 0.0, 1.0);
        let Some(direction) = Vec3::from(along).try_normalize() else { return Ok(()) };
        let positions = [point + distances[0] * direction, point + distances[1] * direction];
        let (p, mut k) = exact_views(&positions, point, point);
        for (view, j) in k.iter_mut().zip(jitter) {
            view[0].uv_px += Vec2::splat(j);
        }
        let result = triangulate(&views(&p, &k), &TriangulationConfig::default()).unwrap();
        if let Some(joint) = result.joints[0] {
            prop_assert!(joint.position.is_finite() && joint.reprojection_error_px.is_finite());
        }
        let ransac = triangulate(&views(&p, &k), &TriangulationConfig::with_ransac()).unwrap();
        if let Some(joint) = ransac.joints[0] {
            prop_assert!(joint.position.is_finite());
        }
    }
}

#[test]
fn coincident_cameras_lose_the_joint() {
    let c = Vec3::new(3.0, 0.0, 2.0);
    let point = Vec3::new(0.0, 0.0, 1.0);
    let (p, k) = exact_views(&[c, c, c], point, point + Vec3::new(0.1, 0.2, 0.0));
    let result = triangulate(&views(&p, &k), &TriangulationConfig::default()).unwrap();
    assert_eq!(result.joints[0], None);
}

#[test]
fn too_few_confident_views_lose_the_joint() {
    let (p, mut k) = three_exact_views();
    k[0][0].confidence = 0.3; // Not strictly above the threshold.
    k[1][0].confidence = 0.0;
    let result = triangulate(&views(&p, &k), &TriangulationConfig::default()).unwrap();
    assert_eq!(result.joints[0], None);
    k[0][0].confidence = 0.31;
    let result = triangulate(&views(&p, &k), &TriangulationConfig::default()).unwrap();
    let joint = result.joints[0].unwrap();
    assert_eq!(joint.views.iter().collect::<Vec<_>>(), vec![0, 2]);
    let none = triangulate(&[], &TriangulationConfig::default()).unwrap();
    assert!(none.joints.is_empty());
}

#[test]
fn weighting_by_confidence_trusts_confident_views() {
    let point = Vec3::new(0.0, 0.0, 1.0);
    let positions = [Vec3::new(3.0, 0.0, 2.0), Vec3::new(0.0, 3.0, 2.0), Vec3::new(-3.0, 0.5, 2.0)];
    let (p, mut k) = exact_views(&positions, point, point);
    // A barely confident view, 15 px off.
    k[2][0] = Keypoint::detected(k[2][0].uv_px + Vec2::new(15.0, 0.0), 0.35);
    let uniform = triangulate(&views(&p, &k), &TriangulationConfig::default()).unwrap();
    let weighted =
        TriangulationConfig { weighting: Weighting::Confidence, ..TriangulationConfig::default() };
    for view in k.iter_mut().take(2) {
        view[0].confidence = 1.0;
    }
    let weighted = triangulate(&views(&p, &k), &weighted).unwrap();
    let error = |t: &Triangulation| (t.joints[0].unwrap().position - point).length();
    assert!(
        error(&weighted) < 0.7 * error(&uniform),
        "{} vs {}",
        error(&weighted),
        error(&uniform)
    );
}

#[test]
fn ransac_rejects_a_confident_outlier() {
    let noise =
        SyntheticNoise { pixel_sigma: 1.0, dropout: 0.0, outlier_rate: 0.0, outlier_px: 0.0 };
    let mut scene = ring_scene(5, 4.0, noise, 3);
    for joint in 0..14 {
        scene.keypoints[joint % 5][joint].uv_px += Vec2::new(35.0, -20.0);
    }
    let plain = triangulate(&scene.views(), &TriangulationConfig::default()).unwrap();
    let ransac = triangulate(&scene.views(), &TriangulationConfig::with_ransac()).unwrap();
    let mean_error = |t: &Triangulation| {
        t.joints
            .iter()
            .zip(&scene.truth)
            .map(|(j, p)| (j.unwrap().position - *p).length())
            .sum::<f32>()
            / 14.0
    };
    assert!(
        mean_error(&ransac) < 0.5 * mean_error(&plain),
        "{} vs {}",
        mean_error(&ransac),
        mean_error(&plain)
    );
    for (joint, found) in ransac.joints.iter().enumerate() {
        assert!(!found.unwrap().views.contains(joint % 5), "joint {joint} kept the outlier view");
    }
}

#[test]
fn sampled_ransac_is_deterministic_and_keeps_clean_joints() {
    let scene = ring_scene(12, 4.0, SyntheticNoise::default(), 9);
    let config = TriangulationConfig {
        ransac: Some(RansacConfig {
            max_exhaustive_views: 4,
            sampled_pairs: 16,
            ..RansacConfig::default()
        }),
        ..TriangulationConfig::default()
    };
    let first = triangulate(&scene.views(), &config).unwrap();
    let second = triangulate(&scene.views(), &config).unwrap();
    assert_eq!(first, second);
    // 2 px noise seen from 4 m is about 5 cm per view; a dozen views bring it to 3 cm.
    let mean_error: f32 = first
        .joints
        .iter()
        .zip(&scene.truth)
        .map(|(j, t)| (j.unwrap().position - *t).length())
        .sum::<f32>()
        / 14.0;
    assert!(mean_error < 0.05, "mean error {mean_error} m");
    let other_seed = TriangulationConfig {
        ransac: Some(RansacConfig {
            max_exhaustive_views: 4,
            sampled_pairs: 16,
            seed: 1,
            ..RansacConfig::default()
        }),
        ..TriangulationConfig::default()
    };
    assert_ne!(
        first,
        triangulate(&scene.views(), &other_seed).unwrap(),
        "the seed drives the sampling"
    );
}

#[test]
fn inconsistent_input_is_an_error() {
    let scene = ring_scene(3, 4.0, SyntheticNoise::default(), 0);
    let mut views = scene.views();
    views[1].keypoints = &scene.keypoints[1][..5];
    assert!(matches!(
        triangulate(&views, &TriangulationConfig::default()),
        Err(PoseError::JointCountMismatch { expected: 14, got: 5, .. })
    ));
    let bad = TriangulationConfig { min_confidence: 1.5, ..TriangulationConfig::default() };
    assert!(matches!(
        bad.validate(),
        Err(PoseError::InvalidConfig { field: "min_confidence", .. })
    ));
    let bad = TriangulationConfig {
        ransac: Some(RansacConfig { reprojection_threshold_px: -1.0, ..RansacConfig::default() }),
        ..TriangulationConfig::default()
    };
    assert!(matches!(
        bad.validate(),
        Err(PoseError::InvalidConfig { field: "ransac.reprojection_threshold_px", .. })
    ));
}

#[test]
fn linear_least_squares_is_exact_without_noise_and_close_with_it() {
    let linear = TriangulationConfig {
        solver: DltSolver::LinearLeastSquares,
        ..TriangulationConfig::default()
    };
    let scene = ring_scene(4, 4.0, SyntheticNoise::NONE, 0);
    for (found, truth) in
        triangulate(&scene.views(), &linear).unwrap().joints.iter().zip(&scene.truth)
    {
        assert!((found.unwrap().position - *truth).length() < 1e-4);
    }
    let noise = SyntheticNoise { dropout: 0.0, outlier_rate: 0.0, ..SyntheticNoise::default() };
    let scene = ring_scene(4, 4.0, noise, 1);
    let svd = triangulate(&scene.views(), &TriangulationConfig::default()).unwrap();
    let fast = triangulate(&scene.views(), &linear).unwrap();
    for ((a, b), truth) in svd.joints.iter().zip(&fast.joints).zip(&scene.truth) {
        let (a, b) = (a.unwrap().position, b.unwrap().position);
        // Both are within the noise of the truth, and much closer to each other.
        assert!((a - b).length() < 0.2 * (a - *truth).length().max(1e-3), "{a} {b} {truth}");
    }
}

proptest! {
    #[test]
    fn pair_solver_matches_the_scalar_one_bit_for_bit(seed in 0u64..10_000, cameras in 2usize..6, subset in 0u64..64) {
        let noise = SyntheticNoise { pixel_sigma: 3.0, dropout: 0.2, outlier_rate: 0.1, outlier_px: 30.0 };
        let scene = ring_scene(cameras, 3.5, noise, seed);
        let views = scene.views();
        let config = TriangulationConfig::default();
        let block_of = |joint: usize, members: u64| {
            let mut block = NormalBlock::default();
            for (i, view) in views.iter().enumerate() {
                if members >> i & 1 == 1
                    && let Some(b) = view_block(view, joint, &config)
                {
                    block += b;
                }
            }
            block
        };
        for solver in [DltSolver::Svd, DltSolver::LinearLeastSquares] {
            for joint in 0..14 {
                let (a, b) = (block_of(joint, subset), block_of(joint, subset.rotate_left(1) | 1));
                let pair = NormalBlock::solve_pair([&a, &b], solver);
                let bits = |p: Option<DVec3>| p.map(|p| p.to_array().map(f64::to_bits));
                prop_assert_eq!(bits(pair[0]), bits(a.solve_with(solver)));
                prop_assert_eq!(bits(pair[1]), bits(b.solve_with(solver)));
            }
        }
    }
}

#[test]
fn non_finite_keypoints_are_not_used() {
    let (p, mut k) = three_exact_views();
    k[0][0].confidence = f32::NAN;
    k[1][0].uv_px.x = f32::INFINITY;
    for weighting in [Weighting::Uniform, Weighting::Confidence] {
        let config = TriangulationConfig { weighting, ..TriangulationConfig::default() };
        let result = triangulate(&views(&p, &k), &config).unwrap();
        assert_eq!(result.joints[0], None, "one usable view left");
    }
}

#[test]
fn a_fit_behind_the_cameras_is_lost() {
    // Two cameras whose keypoints agree on a point behind both of them.
    let behind = Vec3::new(0.0, 0.0, 1.0);
    let cameras = [Vec3::new(3.0, 0.0, 1.0), Vec3::new(0.0, 3.0, 1.0)]
        .map(|c| camera_at(c, c + 3.0 * (c - behind)));
    let projections: Vec<_> = cameras.iter().map(Camera::projection_matrix).collect();
    let keypoints: Vec<Vec<Keypoint>> = cameras
        .iter()
        .zip(&projections)
        .map(|(camera, m)| {
            // The mirrored pixel: where the projective formula puts the point.
            let h = behind.as_dvec3().extend(1.0);
            let row = |r: usize| h.dot(glam::DVec4::from_array(m[r]));
            assert!(camera.project(behind).is_none(), "behind the camera");
            vec![Keypoint::detected(
                Vec2::new((row(0) / row(2)) as f32, (row(1) / row(2)) as f32),
                0.9,
            )]
        })
        .collect();
    let result =
        triangulate(&views(&projections, &keypoints), &TriangulationConfig::default()).unwrap();
    assert_eq!(result.joints[0], None, "no camera sees a point behind it");
    let kept = triangulate(
        &views(&projections, &keypoints),
        &TriangulationConfig { reject_behind_cameras: false, ..TriangulationConfig::default() },
    )
    .unwrap();
    let joint = kept.joints[0].expect("kept when cheirality is off (crowd_pose_v1..v3)");
    assert!((joint.position - behind).length() < 1e-3);
    // The same keypoints with the cameras turned round: the point is in front, and found.
    let cameras = cameras.map(|c| {
        let centre = c.center();
        camera_at(centre, behind)
    });
    let projections: Vec<_> = cameras.iter().map(Camera::projection_matrix).collect();
    let keypoints: Vec<Vec<Keypoint>> = cameras
        .iter()
        .map(|camera| vec![Keypoint::detected(camera.project(behind).unwrap(), 0.9)])
        .collect();
    let joint = triangulate(&views(&projections, &keypoints), &TriangulationConfig::default())
        .unwrap()
        .joints[0]
        .expect("in front of both cameras");
    assert!((joint.position - behind).length() < 1e-3);
}

#[test]
fn an_outlier_pushing_the_point_far_away_still_matches_the_svd() {
    // Two views, one an outlier: the two smallest singular values nearly coincide and the DLT
    // point lies metres away, where inverse iteration crawls (found by proptest).
    let noise =
        SyntheticNoise { pixel_sigma: 3.0, dropout: 0.0, outlier_rate: 0.1, outlier_px: 30.0 };
    let scene = ring_scene(2, 3.5, noise, 2587);
    let views = scene.views();
    let config = TriangulationConfig::default();
    let found = dlt(&views, 10, usable_views(&views, 10, &config), &config).unwrap();
    let reference = svd_dlt(&views, 10);
    assert!(
        (found - reference).length() < 1e-5 * (1.0 + reference.length()),
        "{found} vs {reference}"
    );
}
