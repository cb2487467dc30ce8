use super::*;
use crate::drone::Topology;

fn world(scene: &str, cameras: usize, humans: usize, seed: u64) -> World {
    let scene = Arc::new(Scene::builtin(scene).unwrap());
    World::new(scene, WorldConfig { cameras, humans, ..WorldConfig::default() }, seed).unwrap()
}

/// The default world config with `cameras` cameras flying `topology`.
fn in_topology(cameras: usize, topology: Topology) -> WorldConfig {
    WorldConfig { cameras, topology: Some(topology), ..WorldConfig::default() }
}

fn stay(cameras: usize) -> Actions {
    Actions::resting(ActionSpace::Translation, cameras)
}

/// One translation action per camera, checked.
fn moves(actions: &[Vec<usize>]) -> Actions {
    ActionSpace::Translation.check_per_camera(actions, actions.len()).unwrap()
}

/// Mean MPJPE (lost joints left out) and lost-joint share over `steps` steps.
fn run(world: &mut World, steps: usize) -> (f64, f64) {
    let (mut sum, mut count, mut lost) = (0.0, 0usize, 0usize);
    for _ in 0..steps {
        let report = world.step(&stay(world.drones().len())).unwrap();
        for e in report.joint_errors_mm {
            match e {
                Some(e) => {
                    sum += f64::from(e);
                    count += 1;
                }
                None => lost += 1,
            }
        }
    }
    (sum / count.max(1) as f64, lost as f64 / (steps * JOINT_COUNT) as f64)
}

/// The bits of a step's team reward, CTCR and target estimate, appended to `bits`.
fn push_report_bits(report: &StepReport, bits: &mut Vec<u64>) {
    bits.push(report.team_reward.to_bits());
    bits.extend(report.ctcr.iter().map(|c| c.to_bits()));
    bits.extend(
        report
            .target_estimate
            .iter()
            .flatten()
            .flat_map(|p| p.to_array())
            .map(|x| u64::from(x.to_bits())),
    );
}

#[test]
fn the_same_seed_gives_the_same_episode_bit_for_bit() {
    let digest = |seed: u64| {
        let mut w = world("urban_street", 4, 5, seed);
        let mut bits = Vec::new();
        for k in 0..40 {
            let actions: Vec<Vec<usize>> =
                (0..4).map(|i| vec![(k + i) % 3, (k * 7 + i) % 3, (k * 3 + 2 * i) % 3]).collect();
            push_report_bits(&w.step(&moves(&actions)).unwrap(), &mut bits);
        }
        bits
    };
    assert_eq!(digest(3), digest(3));
    assert_ne!(digest(3), digest(4));
}

#[test]
fn more_fixed_cameras_see_the_target_better() {
    let (two, two_lost) = run(&mut world("blank", 2, 6, 1), 150);
    let (five, five_lost) = run(&mut world("blank", 5, 6, 1), 150);
    assert!(five < two, "5 cameras {five:.1} mm vs 2 cameras {two:.1} mm");
    assert!(five_lost <= two_lost, "lost joints: {five_lost} vs {two_lost}");
}

#[test]
fn cameras_stay_in_the_box_and_keep_the_target_in_view() {
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    let config = WorldConfig {
        cameras: 3,
        humans: 3,
        aim: AimSource::GroundTruth,
        ..WorldConfig::default()
    };
    let mut world = World::new(scene.clone(), config, 2).unwrap();
    let b = scene.config.camera_box;
    for k in 0..120 {
        let push_out = vec![vec![2, 2, k % 3]; 3];
        world.step(&moves(&push_out)).unwrap();
        for drone in world.drones() {
            let p = drone.pose.position;
            for axis in 0..3 {
                assert!(
                    p[axis] >= b.min[axis] - 1e-4 && p[axis] <= b.max[axis] + 1e-4,
                    "left the box: {p}"
                );
            }
            assert!(drone.pose.pitch.abs() <= 85f32.to_radians() + 1e-6);
        }
    }
    let target = world.crowd().target().pose.center();
    for drone in world.drones() {
        let uv = drone.camera().project(target);
        assert!(uv.is_some_and(|uv| drone.intrinsics.contains(uv)), "target out of view: {uv:?}");
    }
}

#[test]
fn rewards_are_consistent() {
    let mut world = world("blank", 4, 2, 9);
    for _ in 0..20 {
        let report = world.step(&stay(4)).unwrap();
        let sum: f64 = report.shapley.iter().sum();
        assert!((sum - report.team_reward).abs() < 1e-9);
        assert!(report.team_reward <= 1.0 && report.team_reward >= -1.0);
        assert!(report.min_camera_human_distance_m > 0.0);
    }
}

#[test]
fn bad_actions_and_configs_are_errors() {
    let mut world = world("blank", 3, 2, 0);
    assert!(matches!(world.step(&stay(2)), Err(SimError::InvalidField { .. })));
    // Actions of another action space (checked for it) are refused too, naming both shapes.
    let error = world.step(&Actions::resting(ActionSpace::Full, 3)).unwrap_err().to_string();
    assert!(
        error.contains("3 cameras x 5 components") && error.contains("x 3 components"),
        "{error}"
    );
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    assert!(
        World::new(scene.clone(), WorldConfig { humans: 8, ..WorldConfig::default() }, 0).is_err()
    );
    // A CTCR estimator's bad setting is refused when the world is made, not at its first step.
    let kernel = activepose_pose::shapley::kernel::KernelConfig { pairs: 0, ..Default::default() };
    let config = WorldConfig {
        shapley: activepose_pose::shapley::ShapleyMethod::Kernel(kernel),
        ..WorldConfig::default()
    };
    let error = World::new(scene, config, 0).err().unwrap().to_string();
    assert!(error.contains("shapley") && error.contains("kernel.pairs"), "{error}");
}

#[test]
fn a_cloned_world_can_try_actions_and_come_back() {
    let mut world = world("blank", 3, 4, 8);
    world.step(&stay(3)).unwrap();
    let mut trial = world.clone();
    let push = moves(&vec![vec![2, 0, 2]; 3]);
    let tried = trial.step(&push).unwrap();
    // The trial moved the clone's cameras, not the original's.
    assert_ne!(world.drones(), trial.drones());
    // Replaying the same action from the original gives the trial's result exactly, and then
    // the two worlds agree again.
    let replayed = world.step(&push).unwrap();
    assert_eq!(tried, replayed);
    assert_eq!(world.drones(), trial.drones());
    assert_eq!(world.steps(), trial.steps());
}

#[test]
fn lost_messages_leave_each_agent_with_its_own_view() {
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    let run = |comms: crate::comms::CommsConfig| {
        let config = WorldConfig { cameras: 4, humans: 1, comms, ..WorldConfig::default() };
        let mut world = World::new(scene.clone(), config, 4).unwrap();
        (0..10).map(|_| world.step(&stay(4)).unwrap()).collect::<Vec<_>>()
    };
    let lossless = run(crate::comms::CommsConfig::default());
    assert!(lossless.iter().all(|r| r.agent_messages.is_empty()));
    assert!(lossless.iter().any(|r| r.target_estimate.iter().any(Option::is_some)));
    // Every teammate's message lost: one view cannot triangulate anything.
    let deaf = run(crate::comms::CommsConfig { loss_probability: 1.0, delay_steps: 0 });
    assert!(deaf.iter().all(|r| r.target_estimate.iter().all(Option::is_none)));
    // The reward is the simulator's: it still sees every camera.
    assert_eq!(deaf[0].team_reward, lossless[0].team_reward);
    // Late messages: on the first step nothing from teammates has arrived yet.
    let late = run(crate::comms::CommsConfig { loss_probability: 0.0, delay_steps: 2 });
    assert!(late[0].target_estimate.iter().all(Option::is_none));
    assert!(late[5].target_estimate.iter().any(Option::is_some));
}

#[test]
fn a_topology_must_match_the_team_size() {
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    let config = in_topology(5, Topology::Octagon8);
    let error = World::new(scene.clone(), config, 0).unwrap_err().to_string();
    assert!(error.contains("topology"), "{error}");
    let config = in_topology(8, Topology::Octagon8);
    assert_eq!(World::new(scene, config, 0).unwrap().drones().len(), 8);
}

#[test]
fn the_larger_topologies_fly_in_their_wider_box() {
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    let config = in_topology(16, Topology::HighOuterRing16);
    let mut world = World::new(scene, config, 0).unwrap();
    let b = *world.camera_box();
    assert_eq!((b.min[0], b.max[2]), (-10.0, 4.0));
    for drone in world.drones() {
        let p = drone.pose.position;
        assert!((0..3).all(|k| p[k] >= b.min[k] && p[k] <= b.max[k]), "{p} outside");
    }
    let report = world.step(&stay(16)).unwrap();
    assert!(report.box_overshoot_m.iter().all(|o| *o == 0.0));
}

#[test]
fn a_bad_gait_is_refused() {
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    let gait = crate::gait::GaitConfig { stride_per_height: 0.0, ..Default::default() };
    let crowd = crate::crowd::CrowdConfig { gait, ..Default::default() };
    let error = World::new(scene, WorldConfig { crowd, ..WorldConfig::default() }, 0)
        .unwrap_err()
        .to_string();
    assert!(error.contains("stride_per_height"), "{error}");
}

/// FNV-1a over 64-bit words.
fn fnv(words: impl IntoIterator<Item = u64>) -> u64 {
    words.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, w| (h ^ w).wrapping_mul(0x0100_0000_01b3))
}

/// The digest of one fixed episode (urban_street, 3 cameras, 4 people, seed 7, 25 steps of
/// fixed actions) in a world of `config` (its team and crowd set here).
fn episode_digest(config: WorldConfig) -> u64 {
    let scene = Arc::new(Scene::builtin("urban_street").unwrap());
    let config = WorldConfig { cameras: 3, humans: 4, ..config };
    let mut world = World::new(scene, config, 7).unwrap();
    let mut words = Vec::new();
    for k in 0..25usize {
        let actions: Vec<Vec<usize>> =
            (0..3).map(|i| vec![(k + i) % 3, (2 * k + i) % 3, (k / 2 + i) % 3]).collect();
        push_report_bits(&world.step(&moves(&actions)).unwrap(), &mut words);
        words.extend(
            world
                .crowd()
                .people()
                .iter()
                .flat_map(|p| p.pose.joints)
                .flat_map(|j| j.to_array())
                .map(|x| u64::from(x.to_bits())),
        );
    }
    fnv(words)
}

/// A golden digest of a fixed episode: it changes whenever anything alters the simulation
/// (crowd, bodies, clips, cameras, detector, triangulation, rewards), which must then be a
/// deliberate change (bump `activepose_env::ENV_ID` if it affects learning). Regenerate with
/// `GOLDEN_PRINT=1 cargo test -p activepose-sim golden -- --nocapture` and paste the printed
/// value. It holds on one machine kind (libm's sin/cos/exp may round differently elsewhere).
#[test]
fn golden_episode_digest() {
    let digest = episode_digest(WorldConfig::default());
    if std::env::var_os("GOLDEN_PRINT").is_some() {
        println!("golden digest: {digest:#018x}");
    }
    assert_eq!(
        digest, GOLDEN,
        "the simulation changed; if on purpose, regenerate (see the doc comment)"
    );
}

/// Each earlier version's world replays its episodes bit for bit: crowd_pose_v5's
/// ([`WorldConfig::crowd_pose_v5`]) gives the value `GOLDEN` had before crowd_pose_v6,
/// crowd_pose_v4's
/// ([`WorldConfig::crowd_pose_v4`]) gives its golden digest (the value `GOLDEN` had before
/// crowd_pose_v5); with the estimate of crowd_pose_v1..v3
/// ([`WorldConfig::keeping_implausible_joints`]) the default detector gives crowd_pose_v3's,
/// which this episode shares with v4 (none of its joints is implausible), and
/// `DetectorConfig::crowd_pose_v2()` crowd_pose_v2's (the value `GOLDEN` had before issue 18).
#[test]
fn golden_digests_of_earlier_versions() {
    assert_eq!(episode_digest(WorldConfig::default().crowd_pose_v5()), GOLDEN_CROWD_POSE_V5);
    let v4 = WorldConfig::default().crowd_pose_v4();
    assert_eq!(episode_digest(v4.clone()), GOLDEN_CROWD_POSE_V4);
    assert_eq!(episode_digest(v4.clone().keeping_implausible_joints()), GOLDEN_CROWD_POSE_V4);
    let detector = DetectorConfig::crowd_pose_v2();
    let v2 = WorldConfig { detector, ..v4 }.keeping_implausible_joints();
    assert_eq!(episode_digest(v2), GOLDEN_CROWD_POSE_V2);
}

/// Fixed cameras, Blank, 3 cameras, 6 people: two views that disagree (one holds a
/// neighbour's joint, or a guess at an occluded one) put joints metres away, behind cameras
/// or under the ground. The team's estimate drops exactly those and keeps every other joint.
#[test]
fn implausible_joints_are_lost_and_the_others_kept() {
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    let config =
        WorldConfig { cameras: 3, humans: 6, aim: AimSource::Off, ..WorldConfig::default() };
    let (mut dropped, mut kept) = (0, 0);
    for seed in 0..6 {
        let mut checked = World::new(scene.clone(), config.clone(), seed).unwrap();
        let mut unchecked =
            World::new(scene.clone(), config.clone().keeping_implausible_joints(), seed).unwrap();
        for _ in 0..150 {
            let a = checked.step(&stay(3)).unwrap();
            let b = unchecked.step(&stay(3)).unwrap();
            assert_eq!(a.team_reward.to_bits(), b.team_reward.to_bits(), "the reward is unchanged");
            for (x, y) in a.target_estimate.iter().zip(&b.target_estimate) {
                match (x, y) {
                    (Some(x), Some(y)) => {
                        assert_eq!(x, y);
                        assert!(scene.could_hold_joint(*x), "{x}");
                        kept += 1;
                    }
                    (None, Some(y)) => {
                        assert!(
                            !scene.could_hold_joint(*y) || !in_front_of_all(&unchecked, *y),
                            "{y} dropped"
                        );
                        dropped += 1;
                    }
                    (Some(x), None) => panic!("{x} found only by the checked world"),
                    (None, None) => {}
                }
            }
        }
    }
    assert!(dropped > 0, "these episodes hold implausible joints ({kept} kept)");
    assert!(dropped * 100 < kept, "{dropped} dropped, {kept} kept");
}

/// Whether `p` is in front of every camera of `world`.
fn in_front_of_all(world: &World, p: Vec3) -> bool {
    world.drones().iter().all(|d| d.camera().to_camera(p).z > 0.0)
}

const GOLDEN: u64 = 0xdd1d_0b3a_b62c_d461;

/// crowd_pose_v5's golden digest (commit 1bc7064, before crowd_pose_v6).
const GOLDEN_CROWD_POSE_V5: u64 = 0x6a23_a309_09b2_f8b2;

/// crowd_pose_v4's golden digest (commit a617454), which crowd_pose_v3 shares here.
const GOLDEN_CROWD_POSE_V4: u64 = 0x574b_56d3_8570_ac18;

/// crowd_pose_v2's golden digest (commit 3f49980).
const GOLDEN_CROWD_POSE_V2: u64 = 0x0630_5ad0_6818_7780;

#[test]
fn timing_the_stages_changes_no_step_and_counts_every_stage() {
    let steps = |timed: bool| {
        let mut w = world("urban_street", 4, 6, 5);
        w.time_stages(timed);
        let reports: Vec<StepReport> = (0..30).map(|_| w.step(&stay(4)).unwrap()).collect();
        (reports, w.stage_times().copied())
    };
    let (plain, none) = steps(false);
    let (timed, times) = steps(true);
    assert_eq!(plain, timed);
    assert!(none.is_none());
    let times = times.unwrap();
    assert_eq!(times.steps, 30);
    for (stage, seconds) in [
        ("motion", times.motion_s),
        ("detection", times.detection_s),
        ("reid", times.reid_s),
        ("triangulation", times.triangulation_s),
        ("reward", times.reward_s),
    ] {
        assert!(seconds > 0.0, "{stage}: {seconds}");
    }
    assert!(
        (times.total_s()
            - (times.motion_s
                + times.detection_s
                + times.reid_s
                + times.triangulation_s
                + times.reward_s))
            .abs()
            < 1e-12
    );
}

#[test]
fn a_world_holds_up_to_32_cameras_on_its_ring() {
    let mut large = world("blank", MAX_CAMERAS, 7, 2);
    let report = large.step(&stay(MAX_CAMERAS)).unwrap();
    assert_eq!(report.detections.len(), MAX_CAMERAS);
    use activepose_pose::shapley::CoalitionGame;
    assert_eq!(large.reward_game().map(|g| g.players()), Some(MAX_CAMERAS));
    // The ring keeps the cameras apart.
    let drones = large.drones();
    for (i, a) in drones.iter().enumerate() {
        for b in &drones[i + 1..] {
            assert!(a.pose.position.distance(b.pose.position) > 0.9);
        }
    }
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    let config = WorldConfig { cameras: MAX_CAMERAS + 1, ..WorldConfig::default() };
    let error = World::new(scene, config, 0).unwrap_err().to_string();
    assert!(error.contains("cameras") && error.contains("1..=32"), "{error}");
}

/// The camera of a one-camera team (it can never triangulate) that sees the target at the
/// start, holding its position, in Blank with the target alone, from `seed`: whether the
/// target stayed in its image (a true joint inside it) at each of 100 steps, and what it
/// aimed at.
fn lone_camera_keeps_in_view(aim: AimSource, seed: u64) -> (Vec<bool>, Vec<AimedAt>) {
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    let config = WorldConfig { cameras: 1, humans: 1, aim, ..WorldConfig::default() };
    let mut world = World::new(scene, config, seed).unwrap();
    let mut in_view = Vec::new();
    let mut aimed = Vec::new();
    for _ in 0..100 {
        let report = world.step(&stay(1)).unwrap();
        let camera = world.drones()[0].camera();
        in_view.push(world.crowd().target().pose.joints.iter().any(|&j| camera.sees(j).is_some()));
        aimed.push(report.aimed_at[0]);
        assert!(report.target_estimate.iter().all(Option::is_none), "one camera triangulates");
    }
    (in_view, aimed)
}

/// A camera that alone sees the target turns to centre its box and keeps it in view for 100
/// steps while it walks (no policy: the camera only rests); crowd_pose_v4's aiming, which has
/// no estimate to turn to, loses it from view in the same episodes.
#[test]
fn a_camera_that_alone_sees_the_target_keeps_it_in_view() {
    let scene = Arc::new(Scene::builtin("blank").unwrap());
    let (mut checked, mut lost_by_v4) = (0, 0);
    for seed in 0..12 {
        let config = WorldConfig { cameras: 1, humans: 1, ..WorldConfig::default() };
        let first = World::new(scene.clone(), config, seed).unwrap().observe().unwrap();
        if first.detections[0].iter().all(|d| d.identity != HumanId(0)) {
            continue;
        }
        let (v5, aimed) = lone_camera_keeps_in_view(AimSource::Estimate, seed);
        assert!(v5.iter().all(|&seen| seen), "seed {seed}: lost from view at {:?}", v5);
        assert!(aimed.contains(&AimedAt::OwnBox), "seed {seed}: {aimed:?}");
        assert!(aimed.iter().all(|a| matches!(a, AimedAt::OwnBox | AimedAt::Held)));
        let (v4, aimed) = lone_camera_keeps_in_view(AimSource::LatestEstimate, seed);
        assert!(aimed.iter().all(|&a| a == AimedAt::Held), "v4 has nothing to aim at");
        lost_by_v4 += usize::from(v4.iter().any(|&seen| !seen));
        checked += 1;
    }
    assert!(checked >= 4, "{checked} episodes start with the camera seeing the target");
    assert!(lost_by_v4 >= 1, "v4's aiming loses the target from view in {lost_by_v4}");
}

/// The report's estimate of person 0 is the target's estimate, and every agent's list holds
/// one entry per person; a person's entry is the centre of their triangulated joints.
#[test]
fn the_reports_people_estimates_are_the_one_estimate() {
    for comms in [CommsConfig::default(), CommsConfig { loss_probability: 0.3, delay_steps: 1 }] {
        let scene = Arc::new(Scene::builtin("urban_street").unwrap());
        let config = WorldConfig { cameras: 4, humans: 6, comms, ..WorldConfig::default() };
        let mut world = World::new(scene, config, 3).unwrap();
        let mut reconstructed = 0;
        for _ in 0..60 {
            let report = world.step(&stay(4)).unwrap();
            assert_eq!(report.people_estimates.len(), 4);
            assert!(report.people_estimates.iter().all(|people| people.len() == 6));
            let target = PersonEstimate::of(&report.target_estimate);
            assert_eq!(report.people_estimates[0][0], target);
            reconstructed += usize::from(target.is_some());
            for people in &report.people_estimates {
                for estimate in people.iter().flatten() {
                    assert!(world.scene().could_hold_joint(estimate.centre));
                }
            }
        }
        assert!(reconstructed > 30, "{reconstructed}");
    }
}
