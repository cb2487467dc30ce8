use super::*;
use crate::SimError;
use crate::body::BodyShape;
use crate::gait::{GaitConfig, walking_pose};
use activepose_geometry::{CameraPose, Intrinsics};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn person_at(id: usize, position: Vec2, scene: &Scene) -> Person {
    let shape = BodyShape::new(1.75);
    let pose =
        walking_pose(&shape, &GaitConfig::default(), 0.0, 0.0, position, 0.0, &scene.terrain);
    Person {
        id: HumanId(id),
        shape,
        position,
        velocity: Vec2::ZERO,
        heading: 0.0,
        goal: position,
        preferred_speed: 1.0,
        phase: 0.0,
        activity: crate::crowd::Activity::Walking,
        pose,
    }
}

fn camera_at(position: Vec3, target: Vec3) -> Camera {
    Camera::from_pose(Intrinsics::default(), &CameraPose::looking_at(position, target).unwrap())
}

/// The target at the origin, person 1 two metres in front of it, and a camera 5 m out at
/// chest height looking through person 1 at the target.
fn one_behind_the_other(scene: &Scene) -> ([Person; 2], Camera) {
    let people = [person_at(0, Vec2::ZERO, scene), person_at(1, Vec2::new(2.0, 0.0), scene)];
    let camera = camera_at(Vec3::new(5.0, 0.0, 1.2), Vec3::new(0.0, 0.0, 1.0));
    (people, camera)
}

#[test]
fn a_lone_person_in_view_is_seen_whole_with_small_noise() {
    let scene = Scene::builtin("blank").unwrap();
    let people = [person_at(0, Vec2::ZERO, &scene)];
    let camera = camera_at(Vec3::new(4.0, 0.0, 2.0), Vec3::new(0.0, 0.0, 1.0));
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    // The Gaussian part alone: the heavy tail is pinned by
    // `visible_joints_have_a_heavy_tail_of_confident_wrong_guesses`.
    let config = DetectorConfig {
        visible_outlier_probability: 0.0,
        small_outlier_probability: 0.0,
        swap_probability: 0.0,
        miss_half_height_px: 0.0,
        ..DetectorConfig::default()
    };
    let detections = detect(&camera, &people, &scene, &config, &mut rng);
    assert_eq!(detections.len(), 1);
    let d = &detections[0];
    assert!(d.visible.iter().all(|v| *v), "nothing hides anything");
    for (keypoint, joint) in d.keypoints.iter().zip(people[0].pose.joints) {
        let truth = camera.project(joint).unwrap();
        assert!(keypoint.confidence > 0.3);
        assert!(keypoint.uv_px.distance(truth) < 12.0, "noise within a few sigma");
    }
    assert!(d.bbox[3] > 60.0 && d.bbox[3] < 240.0, "box height {}", d.bbox[3]);
}

#[test]
fn a_person_in_front_hides_the_one_behind() {
    let scene = Scene::builtin("blank").unwrap();
    let (people, camera) = one_behind_the_other(&scene);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let config = DetectorConfig { occluded_miss_probability: 0.0, ..DetectorConfig::default() };
    let detections = detect(&camera, &people, &scene, &config, &mut rng);
    let target = detections.iter().find(|d| d.true_identity == HumanId(0)).unwrap();
    let front = detections.iter().find(|d| d.true_identity == HumanId(1)).unwrap();
    let hidden = target.visible.iter().filter(|v| !**v).count();
    assert!(hidden >= 8, "only {hidden} of 14 joints hidden");
    assert!(front.visible.iter().filter(|v| **v).count() >= 12);
    // Most hidden joints fall below the 0.3 threshold.
    let dropped = target
        .keypoints
        .iter()
        .zip(&target.visible)
        .filter(|(k, v)| !**v && k.confidence < 0.3)
        .count();
    assert!(dropped * 2 >= hidden, "{dropped} of {hidden} hidden joints dropped");
}

/// With self-occlusion on, a camera at a person's side loses some far-side limb joints behind
/// their own torso, never a torso joint and never a near-side one; with it off (the default)
/// it sees every joint.
#[test]
fn the_own_torso_hides_far_side_limbs_when_self_occlusion_is_on() {
    let scene = Scene::builtin("blank").unwrap();
    let people = [person_at(0, Vec2::ZERO, &scene)];
    let mut hidden_on = 0;
    for (side, camera_height) in [(4.0, 1.0), (-4.0, 1.0), (4.0, 1.4), (-4.0, 0.8)] {
        let camera = camera_at(Vec3::new(0.0, side, camera_height), Vec3::new(0.0, 0.0, 1.0));
        let visible = |self_occlusion: bool| {
            let config = DetectorConfig { self_occlusion, ..DetectorConfig::default() };
            let mut rng = ChaCha8Rng::seed_from_u64(2);
            detect(&camera, &people, &scene, &config, &mut rng)[0].visible
        };
        assert!(visible(false).iter().all(|v| *v), "off: every joint seen");
        let on = visible(true);
        for joint in Joint::ALL {
            if on[joint.index()] {
                continue;
            }
            hidden_on += 1;
            assert!(
                !matches!(
                    joint,
                    Joint::LeftShoulder | Joint::RightShoulder | Joint::LeftHip | Joint::RightHip
                ),
                "{joint:?}: a torso joint is never hidden by its own torso"
            );
            let y = people[0].pose.joints[joint.index()].y;
            assert!(y * side < 0.0, "{joint:?} at y = {y} is on the camera's side");
        }
    }
    assert!(hidden_on >= 4, "side views hide far limbs: {hidden_on}");
}

/// A confident guess for a joint another person hides lands on that person's same joint
/// when `occluder_outlier_share` is 1, and is displaced around the true pixel by the
/// configured share of the box height when it is 0.
#[test]
fn confident_guesses_for_hidden_joints_land_on_the_occluder() {
    let scene = Scene::builtin("blank").unwrap();
    let (people, camera) = one_behind_the_other(&scene);
    let guesses = |share: f32| {
        let config = DetectorConfig {
            occluded_miss_probability: 0.0,
            occluded_drop_share: 0.0,
            swap_probability: 0.0,
            reid_base_error: 0.0,
            reid_similarity_error: 0.0,
            occluder_outlier_share: share,
            ..DetectorConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let detections = detect(&camera, &people, &scene, &config, &mut rng);
        let target = detections.into_iter().find(|d| d.true_identity == HumanId(0)).unwrap();
        (0..JOINT_COUNT)
            .filter(|&j| !target.visible[j])
            .map(|j| {
                let own = camera.project(people[0].pose.joints[j]).unwrap();
                let occluder = camera.project(people[1].pose.joints[j]).unwrap();
                let guess = target.keypoints[j];
                assert!(guess.confidence >= 0.5, "confident: {guess:?}");
                (guess.uv_px.distance(own), guess.uv_px.distance(occluder), target.bbox[3])
            })
            .collect::<Vec<_>>()
    };
    let on_occluder = guesses(1.0);
    assert!(on_occluder.len() >= 8, "{} hidden joints", on_occluder.len());
    for (_, to_occluder, _) in &on_occluder {
        assert!(*to_occluder < 12.0, "{to_occluder} px from the occluder's joint");
    }
    // The two people's joints are far enough apart in the image to tell the guesses apart.
    let to_own: f32 = on_occluder.iter().map(|g| g.0).sum();
    let to_occluder: f32 = on_occluder.iter().map(|g| g.1).sum();
    assert!(to_own > 3.0 * to_occluder, "{to_own} vs {to_occluder}");
    for (to_own, _, box_height) in guesses(0.0) {
        assert!(
            (0.05 * box_height - 1e-3..=0.3 * box_height + 1e-3).contains(&to_own),
            "displaced {to_own} px in a box {box_height} px high"
        );
    }
}

#[test]
fn obstacles_hide_joints_behind_them() {
    let scene = Scene::builtin("school_gym").unwrap();
    // The vaulting box spans x in [1.9, 3.1], y in [-2.8, -2.2], 1.1 m high.
    let people = [person_at(0, Vec2::new(2.5, -1.2), &scene)];
    let camera = camera_at(Vec3::new(2.5, -5.0, 1.0), Vec3::new(2.5, -1.2, 0.8));
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let detections = detect(&camera, &people, &scene, &DetectorConfig::default(), &mut rng);
    let d = &detections[0];
    assert!(
        !d.visible[Joint::LeftAnkle.index()] && !d.visible[Joint::RightKnee.index()],
        "legs behind the box"
    );
    assert!(d.visible[Joint::LeftEye.index()], "the head is above it");
}

#[test]
fn error_grows_with_distance_and_tiny_people_are_missed() {
    let scene = Scene::builtin("blank").unwrap();
    let people = [person_at(0, Vec2::ZERO, &scene)];
    let mean_error_m = |distance: f32| {
        let camera = camera_at(Vec3::new(distance, 0.0, 1.5), Vec3::new(0.0, 0.0, 1.0));
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut sum = 0.0;
        let mut count = 0.0;
        for _ in 0..200 {
            for d in detect(&camera, &people, &scene, &DetectorConfig::default(), &mut rng) {
                for (k, joint) in d.keypoints.iter().zip(people[0].pose.joints) {
                    let depth = camera.to_camera(joint).z;
                    sum += k.uv_px.distance(camera.project(joint).unwrap()) * depth
                        / camera.intrinsics.fx;
                    count += 1.0;
                }
            }
        }
        sum / count
    };
    let (near, far) = (mean_error_m(2.5), mean_error_m(8.0));
    assert!(
        far > 1.3 * near,
        "metric error must grow with distance: {near} m at 2.5 m, {far} m at 8 m"
    );
    let far_camera = camera_at(Vec3::new(60.0, 0.0, 1.5), Vec3::new(0.0, 0.0, 1.0));
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    assert!(detect(&far_camera, &people, &scene, &DetectorConfig::default(), &mut rng).is_empty());
}

#[test]
fn reid_mislabels_more_when_people_look_alike() {
    let mut scene = Scene::builtin("blank").unwrap();
    let people: Vec<Person> = (0..5)
        // Staggered in depth, 30 cm apart sideways: their boxes overlap.
        .map(|i| person_at(i, Vec2::new(1.0 * i as f32 - 2.0, 0.3 * i as f32 - 0.6), &scene))
        .collect();
    let camera = camera_at(Vec3::new(6.0, 0.0, 3.0), Vec3::new(0.0, 0.0, 1.0));
    let mut mislabelled = |similarity: f32| {
        scene.config.perception.appearance_similarity = similarity;
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut wrong = 0;
        for _ in 0..200 {
            let config =
                DetectorConfig { occluded_miss_probability: 0.0, ..DetectorConfig::default() };
            let detections = detect(&camera, &people, &scene, &config, &mut rng);
            wrong += detections.iter().filter(|d| d.identity != d.true_identity).count();
            let mut ids: Vec<_> = detections.iter().map(|d| d.identity).collect();
            ids.sort();
            ids.dedup();
            assert_eq!(ids.len(), detections.len(), "labels stay unique");
        }
        wrong
    };
    let (distinct, alike) = (mislabelled(0.0), mislabelled(1.0));
    assert!(alike > 3 * distinct.max(1), "{distinct} vs {alike} mislabelled");
    assert!(
        DetectorConfig { swap_probability: 2.0, ..DetectorConfig::default() }.validate().is_err()
    );
}

#[test]
fn the_box_broadphase_changes_no_visibility() {
    let scene = Scene::builtin("blank").unwrap();
    let config = DetectorConfig {
        min_box_height_px: 0.0,
        min_visible_share: 0.0,
        ..DetectorConfig::default()
    };
    for seed in 0..20 {
        let mut crowd =
            crate::crowd::Crowd::new(&scene, 7, &crate::crowd::CrowdConfig::default(), seed)
                .unwrap();
        for _ in 0..5 {
            crowd.step(&scene, 0.2);
        }
        let people = crowd.people();
        let angle = seed as f32;
        let position = Vec3::new(6.0 * angle.cos(), 6.0 * angle.sin(), 0.9 + 0.1 * seed as f32);
        let camera = camera_at(position, Vec3::new(0.0, 0.0, 1.0));
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for detection in detect(&camera, people, &scene, &config, &mut rng) {
            let person = &people[detection.true_identity.0];
            for joint in Joint::ALL {
                let target = person.pose.joint(joint);
                let in_view = camera.sees(target).is_some();
                let hidden = people.iter().filter(|o| o.id != person.id).any(|o| {
                    o.pose
                        .capsules(&o.shape)
                        .iter()
                        .any(|c| c.intersects_segment(camera.center(), target))
                });
                assert_eq!(
                    detection.visible[joint.index()],
                    in_view && !hidden,
                    "seed {seed}, {joint:?}"
                );
            }
        }
    }
}

#[test]
fn keypoint_similarity_and_ap() {
    let truth: [Option<Vec2>; JOINT_COUNT] =
        std::array::from_fn(|j| Some(Vec2::new(10.0 * j as f32, 50.0)));
    let exact: [Keypoint; JOINT_COUNT] =
        std::array::from_fn(|j| Keypoint::detected(truth[j].unwrap(), 0.9));
    assert!((object_keypoint_similarity(&exact, &truth, 5000.0, 0.3) - 1.0).abs() < 1e-6);
    let missed: [Keypoint; JOINT_COUNT] =
        std::array::from_fn(|j| Keypoint::detected(truth[j].unwrap(), 0.1));
    assert_eq!(object_keypoint_similarity(&missed, &truth, 5000.0, 0.3), 0.0);
    let off: [Keypoint; JOINT_COUNT] =
        std::array::from_fn(|j| Keypoint::detected(truth[j].unwrap() + Vec2::new(20.0, 0.0), 0.9));
    let oks = object_keypoint_similarity(&off, &truth, 5000.0, 0.3);
    assert!(oks > 0.0 && oks < 1.0);
    assert_eq!(keypoint_ap(&[1.0, 1.0]), 1.0);
    assert!((keypoint_ap(&[0.72]) - 0.5).abs() < 1e-6, "passes 0.50..0.70: 5 of 10 thresholds");
}

#[test]
fn each_height_band_scores_inside_its_published_ranges() {
    // `activepose calibrate`'s figures per band of person height against the ranges of
    // docs/detector-model.md (HRNet-W32 at 384x288, 256x192, 128x96 and 64x48 input; the
    // miss curve fitted to CityPersons), for two people of different heights.
    let scene = Scene::builtin("blank").unwrap();
    for seed in [0, 1] {
        let setup = calibration::CalibrationSetup {
            views: 100,
            seed,
            ..calibration::CalibrationSetup::default()
        };
        let bands = calibration::calibrate(&scene, &DetectorConfig::default(), &setup).unwrap();
        for report in &bands {
            let band = &report.band;
            assert!(report.views >= 50, "{}: {} views", band.label, report.views);
            for (what, [lo, hi], value) in [
                ("keypoint AP", band.published_keypoint_ap, report.keypoint_ap),
                ("miss rate", band.published_miss_rate, report.miss_rate),
            ] {
                assert!(
                    (lo..=hi).contains(&value),
                    "seed {seed}, band {}: {what} {value} outside [{lo}, {hi}]",
                    band.label
                );
            }
        }
        for pair in bands.windows(2) {
            assert!(
                pair[0].keypoint_ap < pair[1].keypoint_ap
                    && pair[0].miss_rate > pair[1].miss_rate
                    && pair[0].median_error_share_of_height > pair[1].median_error_share_of_height
                    && pair[0].mean_visible_confidence < pair[1].mean_visible_confidence,
                "smaller people score worse on every figure: {pair:?}"
            );
        }
    }
}

#[test]
fn visible_joints_have_a_heavy_tail_of_confident_wrong_guesses() {
    // A large person in plain view: the share of confident joints more than 5 % of the box
    // height off is the base outlier rate (swaps and small-people outliers off), and the rest
    // stay within a few Gaussian sigma.
    let scene = Scene::builtin("blank").unwrap();
    let people = [person_at(0, Vec2::ZERO, &scene)];
    let camera = camera_at(Vec3::new(3.0, 0.0, 1.5), Vec3::new(0.0, 0.0, 1.0));
    let gross_share = |visible_outlier_probability: f32| {
        let config = DetectorConfig {
            visible_outlier_probability,
            small_outlier_probability: 0.0,
            swap_probability: 0.0,
            miss_half_height_px: 0.0,
            ..DetectorConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut gross, mut count) = (0, 0);
        for _ in 0..300 {
            for d in detect(&camera, &people, &scene, &config, &mut rng) {
                for (k, joint) in d.keypoints.iter().zip(people[0].pose.joints) {
                    let error = k.uv_px.distance(camera.project(joint).unwrap());
                    count += 1;
                    if error > 0.05 * d.bbox[3] {
                        gross += 1;
                        assert!(k.confidence >= 0.5, "a confident guess: {}", k.confidence);
                    }
                }
            }
        }
        gross as f32 / count as f32
    };
    let (none, some) = (gross_share(0.0), gross_share(0.07));
    assert!(none < 0.02, "only the Gaussian's own tail without outliers: {none}");
    assert!(
        (some - none - 0.07).abs() < 0.015,
        "tail share {some} over the Gaussian's {none}, expected 0.07 more"
    );
}

#[test]
fn reid_errors_per_band_follow_the_scene() {
    // calibrate's ReID views (a second person beside the first): each of the two overlapping
    // detections swaps labels with the other with the model's probability p, and a second swap
    // undoes the first, so the first person is mislabelled with probability 2 p (1 - p). It
    // grows with the scene's appearance similarity.
    let mut scene = Scene::builtin("blank").unwrap();
    scene.config.perception.appearance_similarity = 1.0;
    let config = DetectorConfig::default();
    let p = config.reid_base_error + config.reid_similarity_error;
    let expected = 2.0 * p * (1.0 - p);
    let setup =
        calibration::CalibrationSetup { views: 100, ..calibration::CalibrationSetup::default() };
    let mut pooled = (0.0, 0);
    for report in calibration::calibrate(&scene, &config, &setup).unwrap() {
        assert!(report.reid_views >= 20, "{}: {} views", report.band.label, report.reid_views);
        assert!(report.band.published_reid_error_rate.is_none());
        pooled.0 += report.reid_error_rate * report.reid_views as f32;
        pooled.1 += report.reid_views;
    }
    let rate = pooled.0 / pooled.1 as f32;
    let sd = (expected * (1.0 - expected) / pooled.1 as f32).sqrt();
    assert!(
        (rate - expected).abs() < 4.0 * sd,
        "pooled ReID error {rate} against the model's {expected}"
    );
    scene.config.perception.appearance_similarity = 0.0;
    let distinct = calibration::calibrate(&scene, &config, &setup).unwrap();
    let errors: f32 = distinct.iter().map(|r| r.reid_error_rate * r.reid_views as f32).sum();
    assert!(errors < 0.5 * rate * pooled.1 as f32, "fewer errors when people look unlike");
}

#[test]
fn the_size_independent_model_misses_nobody_above_the_cut() {
    // The model before issue 12, kept for before/after comparisons: no misses by size and
    // the same confidence at every size.
    let scene = Scene::builtin("blank").unwrap();
    let setup =
        calibration::CalibrationSetup { views: 40, ..calibration::CalibrationSetup::default() };
    let config = DetectorConfig::size_independent();
    for report in calibration::calibrate(&scene, &config, &setup).unwrap() {
        assert_eq!(report.miss_rate, 0.0, "{:?}", report.band.label);
        assert!((report.mean_visible_confidence - 0.8).abs() < 0.02);
    }
}

#[test]
fn hidden_joints_lower_the_confidence_of_the_visible_ones() {
    let scene = Scene::builtin("blank").unwrap();
    let (people, camera) = one_behind_the_other(&scene);
    let config = DetectorConfig {
        min_visible_share: 0.0,
        small_outlier_probability: 0.0,
        ..DetectorConfig::default()
    };
    let mean_visible_confidence = |people: &[Person]| {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (mut sum, mut count) = (0.0, 0.0);
        for _ in 0..100 {
            for d in detect(&camera, people, &scene, &config, &mut rng) {
                if d.true_identity != HumanId(0) {
                    continue;
                }
                for (k, visible) in d.keypoints.iter().zip(d.visible) {
                    if visible {
                        sum += k.confidence;
                        count += 1.0;
                    }
                }
            }
        }
        sum / count
    };
    let alone = mean_visible_confidence(&people[..1]);
    let behind = mean_visible_confidence(&people);
    assert!(
        behind < alone - 0.02,
        "visible joints of a half-hidden person are less confident: {behind} vs {alone} alone"
    );
}

#[test]
fn detector_config_errors_name_the_field_and_range() {
    for (config, field, allowed) in [
        (
            DetectorConfig { size_exponent: 0.0, ..DetectorConfig::default() },
            "size_exponent",
            "(0, 8]",
        ),
        (
            DetectorConfig { miss_half_height_px: -1.0, ..DetectorConfig::default() },
            "miss_half_height_px",
            "[0, inf)",
        ),
        (
            DetectorConfig { visible_outlier_probability: -0.1, ..DetectorConfig::default() },
            "visible_outlier_probability",
            "[0, 1]",
        ),
        (
            DetectorConfig { small_outlier_probability: 1.5, ..DetectorConfig::default() },
            "small_outlier_probability",
            "[0, 1]",
        ),
        (
            DetectorConfig { miss_slope: f32::NAN, ..DetectorConfig::default() },
            "miss_slope",
            "(0, 16]",
        ),
    ] {
        match config.validate() {
            Err(SimError::InvalidField { field: f, allowed: a, .. }) => {
                assert_eq!((f.as_str(), a.as_str()), (field, allowed));
            }
            other => panic!("{field}: {other:?}"),
        }
    }
    assert!(DetectorConfig::default().validate().is_ok());
    assert!(DetectorConfig::size_independent().validate().is_ok());
    assert!(DetectorConfig::crowd_pose_v2().validate().is_ok());
}
