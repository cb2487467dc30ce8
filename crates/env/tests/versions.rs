//! Each env version replays its episodes bit for bit: a golden digest of a fixed episode's
//! observations, rewards, critic states, ends and action masks, per version.

use std::sync::Arc;

use activepose_env::{CrowdPoseEnv, EnvConfig};
use activepose_sim::comms::CommsConfig;
use activepose_sim::scene::Scene;
use activepose_sim::world::WorldConfig;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// FNV-1a over 64-bit words.
fn fnv(words: impl IntoIterator<Item = u64>) -> u64 {
    words.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, w| (h ^ w).wrapping_mul(0x0100_0000_01b3))
}

/// The digest of 80 steps of seeded random actions (urban_street, 3 cameras, 6 people, seed
/// 7), with perfect messages and with lossy ones.
fn episode_digest(config: &EnvConfig) -> u64 {
    let scene = Arc::new(Scene::builtin("urban_street").unwrap());
    let mut words = Vec::new();
    for comms in [CommsConfig::default(), CommsConfig { loss_probability: 0.3, delay_steps: 1 }] {
        let world = WorldConfig { cameras: 3, humans: 6, comms, ..config.world.clone() };
        let config = EnvConfig { world, ..config.clone() };
        let mut env = CrowdPoseEnv::new(scene.clone(), config, 7).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (observations, _) = env.reset(Some(7), None).unwrap();
        words.extend(observations.iter().flatten().map(|x| u64::from(x.to_bits())));
        for _ in 0..80 {
            let actions: Vec<Vec<usize>> =
                (0..3).map(|_| (0..3).map(|_| rng.random_range(0..3)).collect()).collect();
            let step = env.step(&actions).unwrap();
            words.extend(step.observations.iter().flatten().map(|x| u64::from(x.to_bits())));
            words.extend(step.rewards.iter().map(|x| u64::from(x.to_bits())));
            words.extend(env.state().iter().map(|x| u64::from(x.to_bits())));
            words.extend(step.infos.action_masks.iter().flatten().map(|&m| m as u64));
            words.push(u64::from(step.terminations[0]) + 2 * u64::from(step.truncations[0]));
            if step.terminations[0] || step.truncations[0] {
                env.reset(None, None).unwrap();
            }
        }
    }
    fnv(words)
}

/// crowd_pose_v4's config as it was: masking off by default.
fn crowd_pose_v4() -> EnvConfig {
    EnvConfig { action_masking: false, ..EnvConfig::default() }.crowd_pose_v4()
}

/// Golden digests of the fixed episodes, per version: they change whenever anything alters
/// what an agent sees or receives, which must then be deliberate (bump `ENV_ID` when it may
/// change learning). Regenerate with `GOLDEN_PRINT=1 cargo test -p activepose-env --test
/// versions -- --nocapture`. They hold on one machine kind (libm's sin/cos/exp may round
/// differently elsewhere), as the world's golden digests do.
#[test]
fn every_env_version_replays_its_golden_digest() {
    let v6 = episode_digest(&EnvConfig::default());
    let v5 = episode_digest(&EnvConfig::default().crowd_pose_v5());
    let v4 = episode_digest(&crowd_pose_v4());
    if std::env::var_os("GOLDEN_PRINT").is_some() {
        println!("crowd_pose_v6: {v6:#018x}\ncrowd_pose_v5: {v5:#018x}\ncrowd_pose_v4: {v4:#018x}");
    }
    assert_eq!(v4, GOLDEN_CROWD_POSE_V4, "crowd_pose_v4 no longer replays");
    assert_eq!(v5, GOLDEN_CROWD_POSE_V5, "crowd_pose_v5 no longer replays");
    assert_eq!(v6, GOLDEN_CROWD_POSE_V6, "crowd_pose_v6 changed; if on purpose, regenerate");
}

/// crowd_pose_v4's digest, made by the code of commit a617454 (before crowd_pose_v5).
const GOLDEN_CROWD_POSE_V4: u64 = 0xad4f_c3d3_5221_a2f3;

/// crowd_pose_v5's digest, made by the code of commit 1bc7064 (before crowd_pose_v6).
const GOLDEN_CROWD_POSE_V5: u64 = 0xb617_683d_a8c4_7d96;

const GOLDEN_CROWD_POSE_V6: u64 = 0x6a43_0c7a_789d_7f96;

/// A person one camera alone detects (the team cannot triangulate them) keeps that camera's
/// box and IoT in their slot with zero 3D values and depth in crowd_pose_v5; crowd_pose_v4
/// zeroes the whole slot. The 3D values of a reconstructed person are the world's estimate.
#[test]
fn a_person_one_camera_alone_sees_keeps_its_box_and_no_3d_values() {
    use activepose_env::observation::{CAMERA_FEATURES, HUMAN_FEATURES, denormalise};
    use activepose_sim::crowd::HumanId;
    let scene = Arc::new(Scene::builtin("urban_street").unwrap());
    let area = scene.config.area;
    let (mut lone, mut reconstructed, mut v4_differs) = (0, 0, 0);
    for version in [EnvConfig::default(), crowd_pose_v4()] {
        let world = WorldConfig { cameras: 3, humans: 6, ..version.world.clone() };
        let config = EnvConfig { world, ..version.clone() };
        let mut env = CrowdPoseEnv::new(scene.clone(), config, 4).unwrap();
        env.reset(Some(4), None).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..150 {
            let actions: Vec<Vec<usize>> =
                (0..3).map(|_| (0..3).map(|_| rng.random_range(0..3)).collect()).collect();
            let step = env.step(&actions).unwrap();
            let report = &step.infos.report;
            for (agent, observation) in step.observations.iter().enumerate() {
                for (h, estimate) in report.people_estimates[agent].iter().enumerate() {
                    let at = CAMERA_FEATURES + h * HUMAN_FEATURES;
                    let slot = &observation[at..at + HUMAN_FEATURES];
                    let seen = report.detections[agent].iter().any(|d| d.identity == HumanId(h));
                    match estimate {
                        None => {
                            assert!(slot[..12].iter().all(|&x| x == 0.0));
                            assert_eq!(slot[16], 0.0, "no depth without an estimate");
                            let v4 = config_is_v4(&env);
                            let box_kept = slot[12..16].iter().any(|&x| x != 0.0);
                            assert_eq!(box_kept, seen && !v4, "agent {agent}, person {h}");
                            lone += usize::from(seen && !v4);
                        }
                        Some(estimate) => {
                            let c = estimate.centre;
                            let x = denormalise(slot[0], area.min[0], area.max[0]);
                            let y = denormalise(slot[1], area.min[1], area.max[1]);
                            // (values beyond the bound are clamped to it)
                            let inside = slot[0].abs() < 2.0 && slot[1].abs() < 2.0;
                            let close = (x - c.x).abs() < 1e-4 && (y - c.y).abs() < 1e-4;
                            assert!(!inside || close, "{x}, {y} against {c}");
                            reconstructed += 1;
                        }
                    }
                }
            }
            // The observed target is the world's estimate of the target (crowd_pose_v4
            // triangulated it again without the filter, and could differ).
            let target = activepose_sim::world::PersonEstimate::of(&report.target_estimate);
            if config_is_v4(&env) {
                v4_differs += usize::from(report.people_estimates[0][0] != target);
            } else {
                assert_eq!(report.people_estimates[0][0], target);
            }
            if step.terminations[0] || step.truncations[0] {
                env.reset(None, None).unwrap();
            }
        }
    }
    assert!(lone > 20 && reconstructed > 200, "{lone} lone sightings, {reconstructed}");
    assert!(v4_differs > 0, "crowd_pose_v4's observed target differs from its estimate");
}

fn config_is_v4(env: &CrowdPoseEnv) -> bool {
    env.id() == "crowd_pose_v4"
}

/// crowd_pose_v6's defaults: action masking on, the deployed team's aiming with teammates'
/// sightings; each env says which version it is, and an older version brings its aiming.
#[test]
fn crowd_pose_v6_masks_by_default_and_names_itself() {
    use activepose_sim::world::AimSource;
    let config = EnvConfig::default();
    assert!(config.action_masking);
    assert_eq!(config.world.aim, AimSource::Estimate);
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    assert_eq!(CrowdPoseEnv::new(scene.clone(), config.clone(), 0).unwrap().id(), "crowd_pose_v6");
    // A config that says only its version (as a crowd_pose_v5 run's config.toml does) gets
    // that version's aiming when the env is built.
    let named = EnvConfig { version: activepose_env::EnvVersion::CrowdPoseV5, ..config };
    let v5 = CrowdPoseEnv::new(scene.clone(), named, 0).unwrap();
    assert_eq!((v5.id(), v5.config().world.aim), ("crowd_pose_v5", AimSource::EstimateOrOwnBox));
    assert!(v5.config().action_masking);
    // v5 and v6 observe alike (a policy of one can fly in the other's world); v4 does not.
    use activepose_env::EnvVersion::{CrowdPoseV4, CrowdPoseV5, CrowdPoseV6};
    assert!(CrowdPoseV5.observes_like(CrowdPoseV6) && CrowdPoseV6.observes_like(CrowdPoseV5));
    assert!(!CrowdPoseV4.observes_like(CrowdPoseV6) && !CrowdPoseV5.observes_like(CrowdPoseV4));
    assert!(CrowdPoseV4.observes_like(CrowdPoseV4));
    let v4 = CrowdPoseEnv::new(scene, crowd_pose_v4(), 0).unwrap();
    assert_eq!(v4.id(), "crowd_pose_v4");
    assert_eq!(v4.config().world.aim, AimSource::LatestEstimate);
}

/// With masking on (the default), no camera ever moves to within the safe distance of a
/// person (as people stood when it moved) or of another camera, whatever the actions; only
/// people walking into a hovering camera bring them closer.
#[test]
fn no_camera_ever_moves_inside_a_safe_distance() {
    for (scene_name, cameras, humans) in [("blank", 5, 7), ("school_gym", 4, 7), ("blank", 8, 3)] {
        let scene = Arc::new(Scene::builtin(scene_name).unwrap());
        let world = WorldConfig { cameras, humans, ..WorldConfig::default() };
        let config = EnvConfig { world, max_cameras: cameras.max(8), ..EnvConfig::default() };
        let mut env = CrowdPoseEnv::new(scene, config.clone(), 9).unwrap();
        env.reset(Some(9), None).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut moves = 0;
        for _ in 0..400 {
            let before: Vec<_> = env.world().drones().iter().map(|d| d.pose.position).collect();
            let people: Vec<_> = env.world().crowd().people().to_vec();
            // Random actions, biased to fly towards the others and the people.
            let actions: Vec<Vec<usize>> = (0..cameras)
                .map(|_| (0..3).map(|k| if k == 2 { 2 } else { rng.random_range(0..3) }).collect())
                .collect();
            let step = env.step(&actions).unwrap();
            let after: Vec<_> = env.world().drones().iter().map(|d| d.pose.position).collect();
            for (i, (p, q)) in before.iter().zip(&after).enumerate() {
                if p == q {
                    continue;
                }
                moves += 1;
                for person in &people {
                    let d = person.body_axis_distance(*q);
                    assert!(d >= config.human_safe_distance_m, "camera {i} moved to {d} m");
                }
                for (j, other) in after.iter().enumerate() {
                    let d = q.distance(*other);
                    assert!(j == i || d >= config.camera_safe_distance_m, "cameras {i}, {j}: {d}");
                }
            }
            if step.terminations[0] || step.truncations[0] {
                env.reset(None, None).unwrap();
            }
        }
        assert!(moves > 100 * cameras, "{moves} moves");
    }
}

/// `observe_reconstructed` ends every person's slot in a 0/1 value that says whether the team
/// triangulated them, and leaves the other 18 values of the slot as they were.
#[test]
fn the_reconstructed_value_marks_the_slots_the_team_triangulated() {
    use activepose_env::observation::{CAMERA_FEATURES, HUMAN_FEATURES, MAX_HUMANS};
    let scene = Arc::new(Scene::builtin("urban_street").unwrap());
    let world = WorldConfig { cameras: 3, humans: 6, ..WorldConfig::default() };
    let plain = EnvConfig { world, ..EnvConfig::default() };
    let flagged = EnvConfig { observe_reconstructed: true, ..plain.clone() };
    let mut a = CrowdPoseEnv::new(scene.clone(), plain, 2).unwrap();
    let mut b = CrowdPoseEnv::new(scene, flagged.clone(), 2).unwrap();
    let n = activepose_env::observation::observation_len_of(&flagged);
    assert_eq!(n, activepose_env::observation::observation_len(8) + MAX_HUMANS);
    assert_eq!(
        b.observation_space(0),
        activepose_env::Space::Box { low: vec![-2.0; n], high: vec![2.0; n] }
    );
    a.reset(Some(2), None).unwrap();
    b.reset(Some(2), None).unwrap();
    let (mut known, mut unknown) = (0, 0);
    for _ in 0..60 {
        let stay = vec![vec![1, 1, 1]; 3];
        let plain = a.step(&stay).unwrap();
        let flagged = b.step(&stay).unwrap();
        let report = &flagged.infos.report;
        for agent in 0..3 {
            let (x, y) = (&plain.observations[agent], &flagged.observations[agent]);
            assert_eq!(y.len(), n);
            for h in 0..MAX_HUMANS {
                let (p, q) = (
                    CAMERA_FEATURES + h * HUMAN_FEATURES,
                    CAMERA_FEATURES + h * (HUMAN_FEATURES + 1),
                );
                assert_eq!(x[p..p + HUMAN_FEATURES], y[q..q + HUMAN_FEATURES]);
                let reconstructed =
                    report.people_estimates[agent].get(h).is_some_and(Option::is_some);
                assert_eq!(y[q + HUMAN_FEATURES], f32::from(u8::from(reconstructed)));
                known += usize::from(reconstructed);
                unknown += usize::from(!reconstructed);
            }
            let teammates = CAMERA_FEATURES + MAX_HUMANS * HUMAN_FEATURES;
            assert_eq!(x[teammates..], y[teammates + MAX_HUMANS..]);
        }
    }
    assert!(known > 100 && unknown > 100, "{known} reconstructed, {unknown} not");
}
