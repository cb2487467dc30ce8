use std::sync::Arc;

use super::*;
use activepose_env::EnvConfig;
use activepose_sim::scene::Scene;
use activepose_sim::world::{AimSource, WorldConfig};

fn env(world: WorldConfig) -> CrowdPoseEnv {
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    CrowdPoseEnv::new(scene, EnvConfig { world, ..EnvConfig::default() }, 0).unwrap()
}

/// Mean team reward of `policy` over `steps` steps.
fn run(policy: &mut dyn Policy, env: &mut CrowdPoseEnv, steps: usize) -> f64 {
    let (mut observations, _) = env.reset(Some(9), None).unwrap();
    policy.reset(9);
    let mut total = 0.0;
    for _ in 0..steps {
        let actions = policy.act(env, &observations);
        let step = env.step(&actions).unwrap();
        total += step.infos.report.team_reward;
        observations = step.observations;
    }
    total / steps as f64
}

#[test]
fn fixed_cameras_never_move() {
    let mut env = env(WorldConfig { aim: AimSource::Off, humans: 3, ..WorldConfig::default() });
    env.reset(Some(1), None).unwrap();
    let start: Vec<_> = env.world().drones().to_vec();
    let mut fixed = Fixed;
    for _ in 0..10 {
        let actions = fixed.act(&env, &[]);
        env.step(&actions).unwrap();
    }
    assert_eq!(env.world().drones(), &start[..]);
}

#[test]
fn the_formation_gathers_around_the_target() {
    let mut env = env(WorldConfig { cameras: 3, humans: 1, ..WorldConfig::default() });
    let mut policy = RuleBasedFormation::default();
    let (mut observations, _) = env.reset(Some(2), None).unwrap();
    for _ in 0..80 {
        let actions = policy.act(&env, &observations);
        observations = env.step(&actions).unwrap().observations;
    }
    let target = env.world().crowd().target().pose.center();
    let drones = env.world().drones();
    for drone in drones {
        let distance = drone.pose.position.truncate().distance(target.truncate());
        assert!((1.2..4.5).contains(&distance), "camera {distance} m from the target");
    }
    // Spread out: the bearings around the target are far apart.
    let bearing = |d: &Drone| {
        let v = d.pose.position.truncate() - target.truncate();
        v.y.atan2(v.x)
    };
    let (a, b) = (bearing(&drones[0]), bearing(&drones[1]));
    let gap = (a - b).rem_euclid(std::f32::consts::TAU);
    assert!(gap > 1.0 && gap < std::f32::consts::TAU - 1.0, "bearings {a} and {b}");
}

#[test]
fn the_oracle_beats_standing_still_and_random_moves_differ() {
    let world = WorldConfig { cameras: 3, humans: 4, ..WorldConfig::default() };
    let still = run(&mut Fixed, &mut env(world.clone()), 20);
    let oracle = run(&mut OneStepOracle::new(16), &mut env(world.clone()), 20);
    assert!(oracle > still, "oracle {oracle} vs still {still}");
    let mut a = RandomMoves::default();
    let mut b = RandomMoves::default();
    let e = env(world);
    a.reset(1);
    b.reset(2);
    assert_ne!(a.act(&e, &[]), b.act(&e, &[]));
    for action in a.act(&e, &[]) {
        assert!(action.iter().all(|c| *c < 3));
    }
}
