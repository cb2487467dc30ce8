//! Integration tests of the environment: the conformance kit, episode rules and rewards.

use std::sync::Arc;

use activepose_env::{CrowdPoseEnv, EnvConfig, RewardKind, conformance, observation};
use activepose_sim::drone::ActionSpace;
use activepose_sim::scene::Scene;
use activepose_sim::world::{Placement, WorldConfig};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn scene(name: &str) -> Arc<Scene> {
    Arc::new(Scene::builtin(name).unwrap())
}

#[test]
fn every_scene_passes_the_conformance_kit() {
    for name in ["blank", "urban_street"] {
        let config = EnvConfig { max_episode_steps: 25, ..EnvConfig::default() };
        let s = scene(name);
        conformance::check(|| CrowdPoseEnv::new(s.clone(), config.clone(), 0).unwrap(), 40)
            .unwrap();
    }
}

#[test]
fn the_time_limit_is_a_truncation() {
    let config = EnvConfig { max_episode_steps: 10, ..EnvConfig::default() };
    let mut env = CrowdPoseEnv::new(scene("blank"), config, 1).unwrap();
    env.reset(Some(1), None).unwrap();
    for k in 1..=10 {
        let step = env.step(&vec![vec![1, 1, 1]; 3]).unwrap();
        assert_eq!(step.truncations[0], k == 10);
        assert!(!step.terminations[0]);
    }
}

#[test]
fn losing_the_target_terminates_the_episode() {
    // One camera can never triangulate: every step is bad.
    let world = WorldConfig { cameras: 1, humans: 2, ..WorldConfig::default() };
    let config = EnvConfig { world, lost_patience: 5, ..EnvConfig::default() };
    let mut env = CrowdPoseEnv::new(scene("blank"), config, 0).unwrap();
    env.reset(Some(0), None).unwrap();
    let ends: Vec<bool> =
        (0..5).map(|_| env.step(&[vec![1, 1, 1]]).unwrap().terminations[0]).collect();
    assert_eq!(ends, vec![false, false, false, false, true]);
}

#[test]
fn agents_receive_the_chosen_reward_and_observations_pad_to_the_maximum_team() {
    for (kind, small) in [
        (RewardKind::Team, 2usize),
        (RewardKind::Ctcr, 4),
        (RewardKind::Shaped, 3),
        (RewardKind::TeamAndShaped, 3),
    ] {
        let world = WorldConfig { cameras: small, humans: 3, ..WorldConfig::default() };
        let config = EnvConfig { world, reward: kind, ..EnvConfig::default() };
        let mut env = CrowdPoseEnv::new(scene("blank"), config, 2).unwrap();
        env.reset(Some(2), None).unwrap();
        let step = env.step(&vec![vec![1, 1, 1]; small]).unwrap();
        let team = step.infos.report.team_reward;
        for (agent, reward) in step.rewards.iter().enumerate() {
            let shaped = f64::from(step.infos.shaped[agent].total);
            let expected = match kind {
                RewardKind::Team => team,
                RewardKind::Ctcr => step.infos.report.ctcr[agent],
                RewardKind::Shaped => shaped,
                RewardKind::TeamAndShaped => {
                    // The team term is there: the sum is not the shaped reward alone.
                    assert!(team.abs() > 1e-3);
                    team + shaped
                }
            };
            assert!((f64::from(*reward) - expected).abs() < 1e-6);
        }
        // Whatever the team size, the observation has 8 teammate slots; the unused are zero.
        assert_eq!(step.observations[0].len(), observation::observation_len(8));
        let teammates = &step.observations[0][observation::CAMERA_FEATURES
            + observation::MAX_HUMANS * observation::HUMAN_FEATURES..];
        assert!(teammates[small * observation::CAMERA_FEATURES..].iter().all(|x| *x == 0.0));
        assert!(teammates[..small * observation::CAMERA_FEATURES].iter().any(|x| *x != 0.0));
        // Own camera first.
        assert_eq!(
            &teammates[..observation::CAMERA_FEATURES],
            &step.observations[0][..observation::CAMERA_FEATURES]
        );
    }
}

#[test]
fn the_action_mask_blocks_leaving_the_box() {
    let mut env = CrowdPoseEnv::new(scene("blank"), EnvConfig::default(), 3).unwrap();
    env.reset(Some(3), None).unwrap();
    // The fixed formation flies at the box's ceiling (3 m): moving up must be masked when the
    // camera's up axis points into the ceiling.
    let step = env.step(&vec![vec![1, 1, 1]; 3]).unwrap();
    let mask = &step.infos.action_masks[0];
    assert!(!mask[3 + 2], "up at the ceiling is masked: {mask:?}");
    assert!(mask[3 + 1] && mask[1] && mask[7], "resting is allowed");
}

/// With action masking on, every move the environment applies keeps the camera in the box
/// and clear of every person (or rests), actions that are already safe pass unchanged, and
/// random flying comes within the safe distance far less often than without masking (people
/// still walk into resting cameras: the mask judges from where everyone stands now).
#[test]
fn action_masking_keeps_random_cameras_clear_of_people() {
    let run = |masking: bool| {
        let config = EnvConfig {
            world: WorldConfig { cameras: 4, humans: 7, ..WorldConfig::default() },
            action_masking: masking,
            ..EnvConfig::default()
        };
        let mut env = CrowdPoseEnv::new(scene("blank"), config.clone(), 5).unwrap();
        env.reset(Some(5), None).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let (mut close_steps, mut changed) = (0, 0);
        for _ in 0..400 {
            let actions: Vec<Vec<usize>> =
                (0..4).map(|_| (0..3).map(|_| rng.random_range(0..3)).collect()).collect();
            for (agent, action) in actions.iter().enumerate() {
                let drone = &env.world().drones()[agent];
                let safe = |action: &[usize]| {
                    let next = drone.pose.position + drone.move_of(action, &config.world.drone);
                    let bounds = env.world().camera_box();
                    (0..3).all(|k| next[k] >= bounds.min[k] && next[k] <= bounds.max[k])
                        && env
                            .world()
                            .crowd()
                            .people()
                            .iter()
                            .all(|p| p.body_axis_distance(next) >= config.human_safe_distance_m)
                        && env.world().drones().iter().enumerate().all(|(j, other)| {
                            j == agent
                                || next.distance(other.pose.position)
                                    >= config.camera_safe_distance_m
                        })
                };
                let masked = env.masked_action(agent, action).unwrap();
                assert!(masked == [1, 1, 1] || safe(&masked), "{action:?} -> {masked:?}");
                let mask = env.action_mask(agent).unwrap();
                if (0..3).all(|k| mask[3 * k + action[k]]) && masked != *action {
                    // Only a diagonal move that the single-axis mask lets through may change.
                    assert!(!safe(action), "{action:?} -> {masked:?}");
                }
                changed += usize::from(masked != *action);
            }
            let step = env.step(&actions).unwrap();
            close_steps += usize::from(step.infos.report.min_camera_human_distance_m < 0.8);
            if step.terminations[0] || step.truncations[0] {
                env.reset(None, None).unwrap();
            }
        }
        (close_steps, changed)
    };
    // Bad agents and actions are errors, in either action space.
    let full = EnvConfig {
        world: WorldConfig { action_space: ActionSpace::Full, ..WorldConfig::default() },
        action_masking: true,
        ..EnvConfig::default()
    };
    let mut env = CrowdPoseEnv::new(scene("blank"), full, 3).unwrap();
    env.reset(Some(3), None).unwrap();
    assert!(env.masked_action(9, &[1; 5]).is_err());
    assert!(env.masked_action(0, &[1; 3]).is_err());
    assert!(env.masked_action(0, &[1, 1, 1, 3, 1]).is_err());
    // The fixed formation flies at the ceiling: up is masked, the rotation is kept.
    let up = env.masked_action(0, &[1, 2, 1, 2, 0]).unwrap();
    assert_eq!(up, vec![1, 1, 1, 2, 0]);
    let (masked_close, changed) = run(true);
    let (unmasked_close, _) = run(false);
    assert!(changed > 0, "masking changed some actions");
    assert!(
        unmasked_close > 0 && masked_close * 2 < unmasked_close,
        "steps within 0.8 m of a person: {masked_close} masked, {unmasked_close} unmasked"
    );
}

/// Random placements put the cameras inside the camera box, clear of people and of each
/// other, differently for each seed and the same for the same seed, looking toward the area
/// within the pitch limit.
#[test]
fn random_placements_are_seeded_and_inside_the_box() {
    let config = EnvConfig {
        world: WorldConfig { placement: Placement::Random, cameras: 5, ..WorldConfig::default() },
        ..EnvConfig::default()
    };
    let positions = |seed: u64| {
        let mut env = CrowdPoseEnv::new(scene("blank"), config.clone(), seed).unwrap();
        env.reset(Some(seed), None).unwrap();
        let bounds = *env.world().camera_box();
        let limit = config.world.drone.pitch_limit_deg.to_radians() + 1e-6;
        env.world()
            .drones()
            .iter()
            .map(|d| {
                let p = d.pose.position;
                assert!((0..3).all(|k| p[k] >= bounds.min[k] && p[k] <= bounds.max[k]));
                // Clear of every person and every other camera.
                let people = env.world().crowd().people();
                assert!(people.iter().all(|h| h.body_axis_distance(p) >= 1.0));
                let others = env.world().drones().iter().filter(|o| o.pose.position != p);
                assert!(others.into_iter().all(|o| o.pose.position.distance(p) >= 1.0));
                assert!(d.pose.pitch.abs() <= limit);
                p.to_array().map(f32::to_bits)
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(positions(2), positions(2));
    assert_ne!(positions(2), positions(3));
    for seed in 4..40 {
        positions(seed);
    }
    let fixed = CrowdPoseEnv::new(scene("blank"), EnvConfig::default(), 2).unwrap();
    assert_ne!(
        fixed.world().drones()[0].pose.position.to_array().map(f32::to_bits),
        positions(2)[0]
    );
}

/// In the full action space the agent turns its own camera: components 3 and 4 step the
/// pitch and yaw by the configured steps (no rule-based aiming), and resting keeps them.
#[test]
fn the_full_action_space_turns_the_camera_by_its_steps() {
    let config = EnvConfig {
        world: WorldConfig { action_space: ActionSpace::Full, ..WorldConfig::default() },
        ..EnvConfig::default()
    };
    let mut env = CrowdPoseEnv::new(scene("blank"), config.clone(), 1).unwrap();
    env.reset(Some(1), None).unwrap();
    assert_eq!(
        env.action_space(0),
        activepose_env::Space::MultiDiscrete { nvec: vec![3, 3, 3, 3, 3] }
    );
    assert_eq!(env.action_mask(0).unwrap().len(), 15);
    let drone = config.world.drone;
    let pose = |env: &CrowdPoseEnv| env.world().drones()[0].pose;
    let before = pose(&env);
    // Camera 0 pitches up one step; the others rest.
    let mut actions = vec![vec![1; 5]; 3];
    actions[0] = vec![1, 1, 1, 2, 1];
    env.step(&actions).unwrap();
    let pitched = pose(&env);
    assert!((pitched.pitch - before.pitch - drone.pitch_step_deg.to_radians()).abs() < 1e-5);
    assert_eq!(pitched.yaw, before.yaw);
    actions[0] = vec![1, 1, 1, 1, 0];
    env.step(&actions).unwrap();
    let turned = pose(&env);
    assert_eq!(turned.pitch, pitched.pitch);
    let yaw_step = (turned.yaw - pitched.yaw + std::f32::consts::TAU) % std::f32::consts::TAU;
    assert!((yaw_step - (std::f32::consts::TAU - drone.yaw_step_deg.to_radians())).abs() < 1e-4);
    env.step(&vec![vec![1; 5]; 3]).unwrap();
    assert_eq!(pose(&env).pitch, turned.pitch);
    assert_eq!(pose(&env).yaw, turned.yaw);
}

/// Camera positions are normalised by the box the cameras fly in: the 24-camera topology's
/// outer rings (7.19 m out, 4 m up), beyond the scene's own box, stay inside `[-1, 1]` in
/// the observation and the state instead of clipping.
#[test]
fn camera_features_use_the_topologys_wider_box() {
    let config = EnvConfig {
        world: WorldConfig {
            cameras: 24,
            topology: Some(activepose_sim::drone::Topology::ThreeRings24),
            ..WorldConfig::default()
        },
        max_cameras: 24,
        ..EnvConfig::default()
    };
    let mut env = CrowdPoseEnv::new(scene("blank"), config, 0).unwrap();
    let (observations, _) = env.reset(Some(0), None).unwrap();
    let scene_box = env.world().scene().config.camera_box;
    let outside_scene_box = env
        .world()
        .drones()
        .iter()
        .filter(|d| (0..3).any(|k| d.pose.position[k] > scene_box.max[k]))
        .count();
    assert!(outside_scene_box >= 8, "{outside_scene_box}");
    let state = env.state();
    for (agent, observation) in observations.iter().enumerate() {
        let own = &observation[1..4];
        assert!(own.iter().all(|v| v.abs() <= 1.0), "agent {agent}: {own:?}");
        let in_state = &state[agent * observation::CAMERA_FEATURES..][1..4];
        assert_eq!(own, in_state);
    }
}

#[test]
fn a_bad_config_is_an_error() {
    let config = EnvConfig { max_cameras: 2, ..EnvConfig::default() };
    assert!(CrowdPoseEnv::new(scene("blank"), config, 0).is_err(), "3 cameras do not fit 2 slots");
    // A safe distance must be a distance: negative, NaN or absurd ones are refused by name.
    for bad in [-1.0, f32::NAN, f32::INFINITY, 11.0] {
        let config = EnvConfig { human_safe_distance_m: bad, ..EnvConfig::default() };
        let message = CrowdPoseEnv::new(scene("blank"), config, 0).unwrap_err().to_string();
        assert!(
            message.contains("human_safe_distance_m") && message.contains("[0, 10] m"),
            "{message}"
        );
        let config = EnvConfig { camera_safe_distance_m: bad, ..EnvConfig::default() };
        let message = CrowdPoseEnv::new(scene("blank"), config, 0).unwrap_err().to_string();
        assert!(message.contains("camera_safe_distance_m"), "{message}");
    }
}

mod vector {
    use super::*;
    use activepose_env::vector::VecEnv;

    fn run(threads: usize) -> activepose_env::vector::VecBuffers {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let config = EnvConfig { max_episode_steps: 7, ..EnvConfig::default() };
            let mut envs = VecEnv::new(scene("blank"), &config, 6, true).unwrap();
            let mut buffers = envs.buffers();
            envs.reset(11, &mut buffers).unwrap();
            let mut digest = buffers.clone();
            for k in 0..16 {
                let actions: Vec<usize> =
                    (0..envs.instances() * envs.agents() * 3).map(|i| (i * 7 + k) % 3).collect();
                envs.step(&actions, &mut buffers).unwrap();
                digest.observations.extend_from_slice(&buffers.observations);
                digest.rewards.extend_from_slice(&buffers.rewards);
                digest.truncations.extend_from_slice(&buffers.truncations);
            }
            digest
        })
    }

    #[test]
    fn threads_change_nothing_and_episodes_auto_reset() {
        let one = run(1);
        let two = run(2);
        let bits = |b: &activepose_env::vector::VecBuffers| {
            b.observations.iter().chain(&b.rewards).map(|x| x.to_bits()).collect::<Vec<_>>()
        };
        assert_eq!(bits(&one), bits(&two), "bit-identical with 1 and 2 threads");
        assert_eq!(one.truncations, two.truncations);
        // Episodes of 7 steps: step 7 truncates, step 8 resets (flags false), step 15 truncates.
        let per_step = 6 * 3;
        let flags = |step: usize| &one.truncations[(step) * per_step..(step + 1) * per_step];
        assert!(flags(7).iter().all(|t| *t), "step 7 truncates");
        assert!(flags(8).iter().all(|t| !*t), "step 8 is the auto-reset");
        assert!(flags(15).iter().all(|t| *t), "step 15 truncates again");
    }

    #[test]
    fn the_training_mix_holds_one_to_six_people() {
        let envs = VecEnv::new(scene("blank"), &EnvConfig::default(), 12, true).unwrap();
        let humans: Vec<usize> = envs.envs().iter().map(|e| e.config().world.humans).collect();
        assert_eq!(humans, vec![1, 2, 3, 4, 5, 6, 1, 2, 3, 4, 5, 6]);
        let mut buffers = envs.buffers();
        buffers.rewards.pop();
        let mut envs = envs;
        assert!(envs.reset(0, &mut buffers).is_err(), "wrong buffer sizes are an error");
    }
}

#[test]
fn lossy_messages_keep_the_api_contract() {
    let world = WorldConfig {
        comms: activepose_sim::comms::CommsConfig { loss_probability: 0.3, delay_steps: 1 },
        ..WorldConfig::default()
    };
    let config = EnvConfig { world, max_episode_steps: 20, ..EnvConfig::default() };
    let s = scene("blank");
    conformance::check(|| CrowdPoseEnv::new(s.clone(), config.clone(), 0).unwrap(), 25).unwrap();
}

#[test]
fn bad_env_settings_and_agents_are_refused() {
    assert!(
        CrowdPoseEnv::new(
            scene("blank"),
            EnvConfig { lost_patience: 0, ..EnvConfig::default() },
            0
        )
        .is_err()
    );
    assert!(
        CrowdPoseEnv::new(
            scene("blank"),
            EnvConfig { lost_share_threshold: 0.0, ..EnvConfig::default() },
            0
        )
        .is_err()
    );
    let shaped =
        activepose_env::shaped::ShapedConfig { obstruction_scale_m: 0.0, ..Default::default() };
    assert!(
        CrowdPoseEnv::new(scene("blank"), EnvConfig { shaped, ..EnvConfig::default() }, 0).is_err()
    );
    let mut env = CrowdPoseEnv::new(scene("blank"), EnvConfig::default(), 0).unwrap();
    env.reset(Some(0), None).unwrap();
    assert!(env.action_mask(99).is_none());
    assert_eq!(env.action_mask(0).unwrap().len(), 9);
}

#[test]
fn a_bad_action_moves_no_instance_and_does_not_jam_the_vector_env() {
    use activepose_env::vector::VecEnv;
    let mut envs = VecEnv::new(
        scene("blank"),
        &EnvConfig { max_episode_steps: 2, ..EnvConfig::default() },
        3,
        false,
    )
    .unwrap();
    let mut buffers = envs.buffers();
    envs.reset(0, &mut buffers).unwrap();
    let stay = vec![1usize; 3 * 3 * 3];
    envs.step(&stay, &mut buffers).unwrap();
    let before: Vec<_> = envs.envs().iter().map(|e| e.world().steps()).collect();
    let mut bad = stay.clone();
    bad[3 * 3 * 2] = 7;
    assert!(envs.step(&bad, &mut buffers).is_err());
    assert_eq!(
        envs.envs().iter().map(|e| e.world().steps()).collect::<Vec<_>>(),
        before,
        "nothing moved"
    );
    for _ in 0..4 {
        envs.step(&stay, &mut buffers).unwrap();
    }
}

/// One arena of floats and one of flags cut into a vector env's buffers.
fn arena_buffers<'a>(
    sizes: &activepose_env::vector::BufferSizes,
    floats: &'a mut [f32],
    flags: &'a mut [bool],
) -> activepose_env::vector::VecBuffersMut<'a> {
    let (observations, rest) = floats.split_at_mut(sizes.observations);
    let (states, rest) = rest.split_at_mut(sizes.states);
    let (rewards, rest) = rest.split_at_mut(sizes.rewards);
    let (team_rewards, mpjpe_mm) = rest.split_at_mut(sizes.team_rewards);
    let (terminations, rest) = flags.split_at_mut(sizes.terminations);
    let (truncations, action_masks) = rest.split_at_mut(sizes.truncations);
    activepose_env::vector::VecBuffersMut {
        observations,
        states,
        rewards,
        terminations,
        truncations,
        action_masks: Some(action_masks),
        team_rewards,
        mpjpe_mm,
    }
}

/// Buffers the caller brings (here carved out of one arena, as a Python caller's numpy arrays
/// would be) receive exactly what the env's own buffers do, and wrong sizes are refused by
/// name.
#[test]
fn the_vector_env_writes_into_memory_the_caller_brings() {
    use activepose_env::vector::{VecBuffersMut, VecEnv};
    let config = EnvConfig { max_episode_steps: 3, ..EnvConfig::default() };
    let mut own = VecEnv::new(scene("blank"), &config, 2, true).unwrap();
    let mut borrowed = own.clone();
    let mut buffers = own.buffers();
    let sizes = borrowed.buffer_sizes();
    let mut floats =
        vec![
            -1.0f32;
            sizes.observations + sizes.states + sizes.rewards + sizes.team_rewards + sizes.mpjpe_mm
        ];
    let mut flags = vec![true; sizes.terminations + sizes.truncations + sizes.action_masks];
    own.reset(4, &mut buffers).unwrap();
    borrowed.reset_into(4, arena_buffers(&sizes, &mut floats, &mut flags)).unwrap();
    let stay = vec![1usize; 2 * 3 * 3];
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    // Five steps of three-step episodes: auto-resets are written into the arena too.
    for _ in 0..5 {
        own.step(&stay, &mut buffers).unwrap();
        borrowed.step_into(&stay, arena_buffers(&sizes, &mut floats, &mut flags)).unwrap();
        let got = arena_buffers(&sizes, &mut floats, &mut flags);
        assert_eq!(bits(got.observations), bits(&buffers.observations));
        assert_eq!(bits(got.states), bits(&buffers.states));
        assert_eq!(bits(got.rewards), bits(&buffers.rewards));
        assert_eq!(bits(got.team_rewards), bits(&buffers.team_rewards));
        assert_eq!(bits(got.mpjpe_mm), bits(&buffers.mpjpe_mm));
        assert_eq!(got.terminations, &buffers.terminations[..]);
        assert_eq!(got.truncations, &buffers.truncations[..]);
        assert_eq!(got.action_masks.as_deref(), buffers.action_masks.as_deref());
    }
    let whole = arena_buffers(&sizes, &mut floats, &mut flags);
    let short = VecBuffersMut { observations: &mut whole.observations[1..], ..whole };
    let error = borrowed.step_into(&stay, short).unwrap_err();
    assert!(error.to_string().contains("buffers.observations"), "{error}");
}

/// Reset options change one episode's crowd size and camera placement; the next reset
/// without them goes back to the config, and a bad size is refused before anything changes.
#[test]
fn reset_options_apply_to_their_episode_only() {
    use activepose_env::ResetOptions;
    let mut env = CrowdPoseEnv::new(scene("blank"), EnvConfig::default(), 0).unwrap();
    let people = |env: &CrowdPoseEnv| env.world().crowd().people().len();
    let positions = |env: &CrowdPoseEnv| {
        env.world()
            .drones()
            .iter()
            .map(|d| d.pose.position.to_array().map(f32::to_bits))
            .collect::<Vec<_>>()
    };
    env.reset(Some(1), None).unwrap();
    let (config_people, fixed) = (people(&env), positions(&env));
    let options = ResetOptions { humans: Some(2), placement: Some(Placement::Random) };
    let (observations, _) = env.reset(Some(1), Some(&options)).unwrap();
    assert_eq!(people(&env), 2);
    assert_ne!(positions(&env), fixed);
    assert_eq!(observations[0].len(), observation::observation_len(8));
    env.step(&vec![vec![1, 1, 1]; 3]).unwrap();
    env.reset(Some(1), None).unwrap();
    assert_eq!((people(&env), positions(&env)), (config_people, fixed));
    let bad = ResetOptions { humans: Some(9), ..ResetOptions::default() };
    let error = env.reset(Some(1), Some(&bad)).unwrap_err();
    assert!(error.to_string().contains("humans"), "{error}");
    assert_eq!(people(&env), config_people, "refused before anything changed");

    // More people than the config's: every one of them reaches the observations.
    let config = EnvConfig {
        world: WorldConfig { humans: 2, ..WorldConfig::default() },
        ..EnvConfig::default()
    };
    let mut env = CrowdPoseEnv::new(scene("blank"), config, 0).unwrap();
    let more = ResetOptions { humans: Some(7), ..ResetOptions::default() };
    env.reset(Some(2), Some(&more)).unwrap();
    let mut seen = [false; 7];
    for _ in 0..20 {
        let step = env.step(&vec![vec![1, 1, 1]; 3]).unwrap();
        for observation in &step.observations {
            for (slot, seen) in seen.iter_mut().enumerate() {
                let start = observation::CAMERA_FEATURES + slot * observation::HUMAN_FEATURES;
                *seen |= observation[start..start + 3].iter().any(|v| *v != 0.0);
            }
        }
    }
    assert!(seen[2..].iter().any(|s| *s), "people past the config's 2 observed: {seen:?}");
}

#[test]
fn a_restored_snapshot_continues_bit_for_bit() {
    use activepose_env::vector::{VecEnv, VecEnvSnapshot};
    let config = EnvConfig {
        max_episode_steps: 6,
        world: WorldConfig { cameras: 3, placement: Placement::Random, ..WorldConfig::default() },
        ..EnvConfig::default()
    };
    let make = || VecEnv::new(scene("blank"), &config, 4, true).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut actions = |n: usize| -> Vec<usize> { (0..n).map(|_| rng.random_range(0..3)).collect() };
    let mut original = make();
    let mut buffers = original.buffers();
    original.reset(11, &mut buffers).unwrap();
    let n = original.instances() * original.agents() * 3;
    // Cross an episode end (6 steps) so the snapshot holds a pending reset somewhere.
    for _ in 0..6 {
        original.step(&actions(n), &mut buffers).unwrap();
    }
    assert!(buffers.truncations.iter().any(|&t| t), "an episode just ended");
    let json = serde_json::to_string(&original.snapshot()).unwrap();
    let snapshot: VecEnvSnapshot = serde_json::from_str(&json).unwrap();
    let mut restored = make();
    let mut restored_buffers = restored.buffers();
    restored.restore(&snapshot, restored_buffers.as_mut()).unwrap();
    // Bit patterns, so NaN MPJPEs compare equal.
    let bits = |b: &activepose_env::vector::VecBuffers| {
        let floats: Vec<u32> =
            [&b.observations, &b.states, &b.rewards, &b.team_rewards, &b.mpjpe_mm]
                .iter()
                .flat_map(|v| v.iter().map(|x| x.to_bits()))
                .collect();
        let masks = b.action_masks.as_ref().expect("asked for");
        let flags: Vec<bool> = [&b.terminations, &b.truncations, masks]
            .iter()
            .flat_map(|v| v.iter().copied())
            .collect();
        (floats, flags)
    };
    assert!(bits(&restored_buffers) == bits(&buffers), "the last outputs are rewritten");
    for step in 0..9 {
        let a = actions(n);
        original.step(&a, &mut buffers).unwrap();
        restored.step(&a, &mut restored_buffers).unwrap();
        assert!(bits(&restored_buffers) == bits(&buffers), "step {step} after the restore differs");
    }
    assert_eq!(restored.snapshot(), original.snapshot());
}

#[test]
fn the_state_layout_names_where_its_fields_are() {
    let mut env = CrowdPoseEnv::new(scene("blank"), EnvConfig::default(), 4).unwrap();
    env.reset(Some(4), None).unwrap();
    env.step(&[vec![0, 1, 2], vec![2, 1, 0], vec![1, 1, 1]]).unwrap();
    let state = env.state();
    let layout = env.state_layout();
    assert_eq!(layout.len(), state.len());
    let world = env.world();
    let area = &world.scene().config.area;
    for (slot, drone) in world.drones().iter().enumerate() {
        let features =
            observation::camera_features(drone, slot, layout.max_cameras, world.camera_box());
        let at = layout.camera_position(slot);
        assert_eq!(state[at..at + 3], features[1..4]);
        // The position reads back in metres.
        let b = world.camera_box();
        let x = observation::denormalise(state[at], b.min[0], b.max[0]);
        assert!((x - drone.pose.position.x).abs() < 1e-4, "{x}");
    }
    // Camera 0's last action (0, 1, 2): one choice per component.
    let action = layout.last_action(0);
    assert_eq!(state[action..action + 9], [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    let target = world.crowd().people()[0].pose.center();
    let at = layout.human_centre(0);
    let x = observation::denormalise(state[at], area.min[0], area.max[0]);
    let y = observation::denormalise(state[at + 1], area.min[1], area.max[1]);
    assert!((x - target.x).abs() < 1e-4 && (y - target.y).abs() < 1e-4);
}

/// The one basic step writes what `step` returns into the caller's slices, computes the state
/// and the masks only when asked (and the same either way), and refuses outputs of the wrong
/// sizes by name; the per-step information is the world's report.
#[test]
fn the_basic_step_writes_into_the_callers_slices_and_masks_only_when_asked() {
    use activepose_env::Outputs;
    let config = EnvConfig { reward: RewardKind::TeamAndShaped, ..EnvConfig::default() };
    let mut wrapped = CrowdPoseEnv::new(scene("urban_street"), config.clone(), 5).unwrap();
    let mut bare = wrapped.clone();
    let mut asked = wrapped.clone();
    let [observations, state, rewards, masks] = bare.output_sizes();
    let (mut obs_bare, mut rew_bare) = (vec![0.0; observations], vec![0.0; rewards]);
    let (mut obs_asked, mut rew_asked) = (vec![0.0; observations], vec![0.0; rewards]);
    let (mut state_asked, mut masks_asked) = (vec![0.0; state], vec![false; masks]);
    let (first, _) = wrapped.reset(Some(5), None).unwrap();
    fn none<'a>(observations: &'a mut [f32], rewards: &'a mut [f32]) -> Outputs<'a> {
        Outputs { observations, state: None, rewards, action_masks: None }
    }
    bare.reset_into(Some(5), None, none(&mut obs_bare, &mut rew_bare)).unwrap();
    asked
        .reset_into(
            Some(5),
            None,
            Outputs {
                observations: &mut obs_asked,
                state: Some(&mut state_asked),
                rewards: &mut rew_asked,
                action_masks: Some(&mut masks_asked),
            },
        )
        .unwrap();
    assert_eq!(first.concat(), obs_bare);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..60 {
        let choices: Vec<usize> = (0..9).map(|_| rng.random_range(0..3)).collect();
        let per_agent: Vec<Vec<usize>> = choices.chunks(3).map(<[usize]>::to_vec).collect();
        let step = wrapped.step(&per_agent).unwrap();
        let outcome = bare
            .step_into(bare.check_actions(&choices).unwrap(), none(&mut obs_bare, &mut rew_bare))
            .unwrap();
        let with_masks = asked
            .step_into(
                asked.check_actions(&choices).unwrap(),
                Outputs {
                    observations: &mut obs_asked,
                    state: Some(&mut state_asked),
                    rewards: &mut rew_asked,
                    action_masks: Some(&mut masks_asked),
                },
            )
            .unwrap();
        assert_eq!(step.observations.concat(), obs_bare);
        assert_eq!(step.rewards, rew_bare);
        assert_eq!((obs_bare.clone(), rew_bare.clone()), (obs_asked.clone(), rew_asked.clone()));
        assert_eq!(step.infos.report, outcome.report, "the infos are the world's report");
        assert_eq!(outcome, with_masks);
        assert_eq!(step.terminations[0], outcome.terminated);
        assert_eq!(state_asked, asked.state());
        let expected: Vec<bool> = (0..3).flat_map(|a| asked.action_mask(a).unwrap()).collect();
        assert_eq!(masks_asked, expected);
        assert_eq!(step.infos.action_masks.concat(), expected);
        let shaped = wrapped.shaped_terms(&step.infos.report);
        for (agent, reward) in step.rewards.iter().enumerate() {
            assert_eq!(*reward, step.infos.report.team_reward as f32 + shaped[agent].total);
        }
        if outcome.terminated || outcome.truncated {
            break;
        }
    }
    let mut short = vec![0.0; rewards - 1];
    let error =
        bare.step_into(bare.check_actions(&[1; 9]).unwrap(), none(&mut obs_bare, &mut short));
    assert_eq!(
        error.unwrap_err().to_string(),
        format!("rewards: got {}, expected {rewards}", rewards - 1)
    );
    let error = bare.check_actions(&[1, 1, 1, 1, 5, 1, 1, 1, 1]).unwrap_err().to_string();
    assert_eq!(error, "agent 1: action component 1 = 5 is outside 0..3");
}

/// A vector env asked for no masks writes the same observations, states and rewards as one
/// that is, with masking on (the env then computes what masking needs itself) and off.
#[test]
fn a_vector_env_without_masks_steps_the_same() {
    use activepose_env::vector::VecEnv;
    for action_masking in [true, false] {
        let config = EnvConfig { action_masking, max_episode_steps: 20, ..EnvConfig::default() };
        let mut with = VecEnv::new(scene("school_gym"), &config, 3, true).unwrap();
        let mut without = with.clone();
        let mut a = with.buffers();
        let mut b = without.buffers();
        b.action_masks = None;
        with.reset(9, &mut a).unwrap();
        without.reset(9, &mut b).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..45 {
            let actions: Vec<usize> = (0..3 * 3 * 3).map(|_| rng.random_range(0..3)).collect();
            with.step(&actions, &mut a).unwrap();
            without.step(&actions, &mut b).unwrap();
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a.observations), bits(&b.observations));
            assert_eq!(bits(&a.states), bits(&b.states));
            assert_eq!(bits(&a.rewards), bits(&b.rewards));
            assert_eq!((&a.terminations, &a.truncations), (&b.terminations, &b.truncations));
            assert!(b.action_masks.is_none());
        }
    }
}
