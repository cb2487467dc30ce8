//! The world: a scene, a crowd, a team of camera drones and their detectors, stepped
//! together. Each step the cameras move, the crowd walks, every camera detects, the team
//! triangulates the target from the broadcast detections, and the step's team reward and
//! CTCR are computed.
//!
//! ```
//! use std::sync::Arc;
//! use activepose_sim::scene::Scene;
//! use activepose_sim::world::{World, WorldConfig};
//!
//! let scene = Arc::new(Scene::builtin("blank").unwrap());
//! let mut world = World::new(scene, WorldConfig { cameras: 3, humans: 4, ..WorldConfig::default() }, 1).unwrap();
//! let stay = world.config().action_space.check(&[1; 9], 3).unwrap();
//! let report = world.step(&stay).unwrap();
//! assert_eq!(report.ctcr.len(), 3);
//! ```

use std::sync::Arc;

use activepose_geometry::{CameraPose, Intrinsics, ProjectionMatrix};
use activepose_pose::ctcr::{TriangulationGame, ctcr};
use activepose_pose::estimate::human_center;
use activepose_pose::reward::RewardConfig;
use activepose_pose::shapley::ShapleyMethod;
use activepose_pose::skeleton::JOINT_COUNT;
use activepose_pose::triangulation::{TriangulationConfig, triangulate, views_of};
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::actions::Actions;
use crate::comms::{Comms, CommsConfig, Message};
use crate::crowd::{Crowd, CrowdConfig, HumanId, Person};
use crate::drone::{ActionSpace, Drone, DroneConfig, Topology, fixed_formation};
use crate::motion::{Motion, MotionConfig};
use crate::perception::{
    Detection, DetectorConfig, Occluders, detect_people, labelled_keypoints, reid_relabel,
};
use crate::scene::{BoxBounds, Scene};

mod aim;
mod estimate;
mod stages;
pub use aim::AimedAt;
use aim::{AimMemory, AimTarget};

/// The projection of a camera whose message did not arrive.
const ZERO_PROJECTION: ProjectionMatrix = [[0.0; 4]; 3];
pub use estimate::PersonEstimate;
use estimate::{people_estimates, triangulate_labelled};
pub use stages::StageTimes;
use stages::Stopwatch;

/// Where cameras start.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// The paper's fixed formation for 2..5 cameras, a ring for other sizes. **Default.**
    #[default]
    Fixed,
    /// Uniformly in the camera box, looking at the centre of the area, at least
    /// [`RANDOM_START_CLEARANCE_M`] from every person's centre line and from the cameras
    /// placed before (a position is redrawn until it is, up to 100 draws).
    Random,
}

/// Largest team a world holds: 32 cameras (a ring of 32 at 5 m keeps them 0.98 m apart, beyond
/// the env's 0.9 m between cameras).
pub const MAX_CAMERAS: usize = 32;

/// Clearance of a random start from people and other cameras, metres: above the env's safe
/// distances (0.8 m to people, 0.9 m between cameras), so no episode starts inside them.
pub const RANDOM_START_CLEARANCE_M: f32 = 1.0;

/// Draws of a random start before the last one is kept whatever its clearance (a box too
/// crowded to clear).
const RANDOM_START_DRAWS: usize = 100;

/// What the rule-based aiming points cameras at (translation action space; see
/// [`AimedAt`] for what each camera turned to in a step).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AimSource {
    /// What a deployed team can do (crowd_pose_v6, **default**): the team's estimate of the
    /// target's centre when the last perception made one; otherwise the target's box in the
    /// camera's own image (it turns to centre it); otherwise a teammate's sighting (the point
    /// its box of the target puts the target at, ranged by the crowd's mean stature);
    /// otherwise its last estimate, for at most [`WorldConfig::aim_memory_steps`] steps;
    /// otherwise it holds.
    #[default]
    Estimate,
    /// crowd_pose_v5's aiming: [`AimSource::Estimate`] without teammates' sightings (a camera
    /// that neither an estimate nor its own image tells where the target is holds).
    EstimateOrOwnBox,
    /// crowd_pose_v4's aiming: the team's latest estimate however old, holding before the
    /// first (a camera that alone sees the target does not turn to it).
    LatestEstimate,
    /// The previous step's true centre of the target: the authors' protocol, in their
    /// training and evaluation alike (`rule_based_rot` with `use_gt3d`), which a deployed team
    /// cannot follow.
    GroundTruth,
    /// No aiming: cameras keep their orientation (passive, fixed cameras).
    Off,
}

/// Everything that shapes a world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// People in the scene, target included (1..=7).
    pub humans: usize,
    /// Camera drones (1..=[`MAX_CAMERAS`]).
    pub cameras: usize,
    /// Where cameras start.
    pub placement: Placement,
    /// The fixed formation's horizontal distances from the area's centre are multiplied by
    /// this, cameras re-aimed at the centre (1: the paper's formations).
    pub formation_scale: f32,
    /// A larger fixed topology instead of the formation (its size must equal `cameras`).
    pub topology: Option<Topology>,
    /// The actions cameras take.
    pub action_space: ActionSpace,
    /// What the rule-based aiming follows (translation action space).
    pub aim: AimSource,
    /// With [`AimSource::Estimate`], how many steps after its last estimate of the target a
    /// camera that neither has a new one nor sees the target still turns to that estimate
    /// (0..=1000). Default 10 (2 s at 5 Hz: a walker at the crowd's top speed, 1.5 m/s, is
    /// 3 m from it by then).
    pub aim_memory_steps: usize,
    /// Seconds per step (the control rate's inverse). Default 0.2 s (5 Hz).
    pub dt_s: f32,
    /// Camera motion.
    pub drone: DroneConfig,
    /// How commanded moves are executed (smoothing, noise, delay, OCA; all off by default).
    pub motion: MotionConfig,
    /// Message loss and delay between cameras (default: lossless and immediate).
    pub comms: CommsConfig,
    /// The crowd.
    pub crowd: CrowdConfig,
    /// The detector model.
    pub detector: DetectorConfig,
    /// The team's triangulation.
    pub triangulation: TriangulationConfig,
    /// Whether a triangulated joint that no person could have (see
    /// [`Scene::could_hold_joint`]: metres outside the area or under the ground, where two
    /// disagreeing views put it) is lost in the team's estimate: what is scored, what cameras
    /// aim at and what they observe. **Default: true**; false keeps every point, as the paper's
    /// pipeline does. The reward's subset fits keep such points: their error saturates the
    /// Geman-McClure term at a lost joint's value.
    pub reject_implausible_joints: bool,
    /// crowd_pose_v4 and earlier: the people's estimates in the report (what observations
    /// show) keep the implausible joints that the target's estimate drops, as those versions
    /// triangulated them a second time without the filter. Default false: one estimate.
    pub people_keep_implausible_joints: bool,
    /// The team reward.
    pub reward: RewardConfig,
    /// How CTCR is computed.
    pub shapley: ShapleyMethod,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            humans: 6,
            cameras: 3,
            placement: Placement::Fixed,
            formation_scale: 1.0,
            topology: None,
            action_space: ActionSpace::Translation,
            aim: AimSource::Estimate,
            aim_memory_steps: 10,
            dt_s: 0.2,
            drone: DroneConfig::default(),
            motion: MotionConfig::default(),
            comms: CommsConfig::default(),
            crowd: CrowdConfig::default(),
            detector: DetectorConfig::default(),
            triangulation: TriangulationConfig::default(),
            reject_implausible_joints: true,
            people_keep_implausible_joints: false,
            reward: RewardConfig::default(),
            shapley: ShapleyMethod::default(),
        }
    }
}

impl WorldConfig {
    /// This config with the world of crowd_pose_v4: cameras aim at the team's latest estimate
    /// however old ([`AimSource::LatestEstimate`] for [`AimSource::Estimate`]) and the
    /// people's estimates keep the implausible joints ([`WorldConfig::people_keep_implausible_joints`]).
    /// It replays crowd_pose_v4's episodes bit for bit.
    pub fn crowd_pose_v4(mut self) -> Self {
        if matches!(self.aim, AimSource::Estimate | AimSource::EstimateOrOwnBox) {
            self.aim = AimSource::LatestEstimate;
        }
        self.people_keep_implausible_joints = true;
        self
    }

    /// This config with the world of crowd_pose_v5: cameras do not turn to a teammate's
    /// sighting ([`AimSource::EstimateOrOwnBox`] for [`AimSource::Estimate`]). It replays
    /// crowd_pose_v5's episodes bit for bit.
    pub fn crowd_pose_v5(mut self) -> Self {
        if self.aim == AimSource::Estimate {
            self.aim = AimSource::EstimateOrOwnBox;
        }
        self
    }

    /// This config with the team's estimate made as crowd_pose_v1..v3 made it: every DLT point
    /// kept, behind a camera or outside the scene (with [`WorldConfig::crowd_pose_v4`] and the
    /// detector of its version, this replays those versions' episodes bit for bit).
    pub fn keeping_implausible_joints(mut self) -> Self {
        self.triangulation.reject_behind_cameras = false;
        self.reject_implausible_joints = false;
        self
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] naming the first bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        let fail = |field: &str, value: String, allowed: &str| {
            SimError::invalid_field("world config", field, value, allowed)
        };
        check_humans(self.humans)?;
        if !(1..=MAX_CAMERAS).contains(&self.cameras) {
            return Err(fail("cameras", self.cameras.to_string(), "1..=32"));
        }
        if let Some(topology) = self.topology {
            let size = topology.cameras();
            if size != self.cameras {
                return Err(fail(
                    "topology",
                    format!("{topology:?} ({size} cameras)"),
                    "a topology of `cameras` cameras",
                ));
            }
        }
        if !(self.formation_scale > 0.0 && self.formation_scale <= 3.0) {
            return Err(fail("formation_scale", self.formation_scale.to_string(), "(0, 3]"));
        }
        if self.aim_memory_steps > 1000 {
            return Err(fail("aim_memory_steps", self.aim_memory_steps.to_string(), "0..=1000"));
        }
        if !(self.dt_s > 0.0 && self.dt_s <= 2.0) {
            return Err(fail("dt_s", self.dt_s.to_string(), "(0, 2] s"));
        }
        self.drone.validate()?;
        self.motion.validate()?;
        self.comms.validate()?;
        self.crowd.validate()?;
        self.detector.validate()?;
        self.triangulation
            .validate()
            .map_err(|e| fail("triangulation", e.to_string(), "a valid triangulation config"))?;
        self.reward
            .validate()
            .map_err(|e| fail("reward", e.to_string(), "a valid reward config"))?;
        self.shapley
            .validate()
            .map_err(|e| fail("shapley", e.to_string(), "a valid CTCR method"))?;
        Ok(())
    }
}

/// Checks a crowd size (the target included) against `1..=7`, as a world config field.
fn check_humans(humans: usize) -> Result<(), SimError> {
    if (1..=7).contains(&humans) {
        Ok(())
    } else {
        Err(SimError::invalid_field("world config", "humans", humans, "1..=7"))
    }
}

/// What happened in one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepReport {
    /// Step index since the last reset (1 after the first step).
    pub step: usize,
    /// Each camera's detections.
    pub detections: Vec<Vec<Detection>>,
    /// The team's triangulated target: what every agent computes from the broadcast (with
    /// lossy or late messages, agent 0's local estimate), joints no person could have
    /// dropped ([`World::plausible`]).
    pub target_estimate: [Option<Vec3>; JOINT_COUNT],
    /// Per agent, its estimate of every person by label (`0..humans`, the target first;
    /// `None`: not triangulated), made from the detections it holds with the same rule as
    /// `target_estimate`: slot 0 is the centre and facing of `target_estimate` for agent 0,
    /// and of each agent's own target estimate for the others. What observations show.
    pub people_estimates: Vec<Vec<Option<PersonEstimate>>>,
    /// Per camera, what its rule-based aiming turned it to at the start of this step
    /// ([`AimedAt::Held`] in the first observation, before any step).
    pub aimed_at: Vec<AimedAt>,
    /// With imperfect messages, per agent and per camera the message it held this step
    /// (`None`: lost or late); empty when every message arrives at once.
    pub agent_messages: Vec<Vec<Option<Message>>>,
    /// The target's true joints.
    pub target_truth: [Vec3; JOINT_COUNT],
    /// Per-joint error of the estimate, millimetres (`None`: lost).
    pub joint_errors_mm: [Option<f32>; JOINT_COUNT],
    /// Team reward `r(N)` of all cameras.
    pub team_reward: f64,
    /// Each camera's Shapley value of the team reward.
    pub shapley: Vec<f64>,
    /// Each camera's CTCR, `n * phi`.
    pub ctcr: Vec<f64>,
    /// Smallest distance between any camera and any person's body centre line, metres.
    pub min_camera_human_distance_m: f32,
    /// Per camera, how far this step's attempted move would have left the camera box, metres.
    pub box_overshoot_m: Vec<f32>,
}

impl StepReport {
    /// The target's joints the team lost this step (of [`JOINT_COUNT`]).
    pub fn lost_joints(&self) -> usize {
        self.joint_errors_mm.iter().filter(|e| e.is_none()).count()
    }

    /// The target's MPJPE over the joints the team reconstructed, mm (`None`: every joint
    /// lost).
    pub fn target_mpjpe_mm(&self) -> Option<f32> {
        let found: Vec<f32> = self.joint_errors_mm.iter().flatten().copied().collect();
        (!found.is_empty()).then(|| found.iter().sum::<f32>() / found.len() as f32)
    }
}

/// The world.
#[derive(Debug, Clone)]
pub struct World {
    scene: Arc<Scene>,
    config: WorldConfig,
    crowd: Crowd,
    drones: Vec<Drone>,
    /// Detector noise stream (separate, so that switching noise off leaves the crowd alone).
    detector_rng: ChaCha8Rng,
    steps: usize,
    /// Per agent, what its aiming remembers: its latest estimate of the target's centre and
    /// the target's box in its own image at the last perception.
    aim_memory: Vec<AimMemory>,
    game: Option<TriangulationGame>,
    motion: Motion,
    comms: Comms,
    /// Where cameras may fly: the scene's box, or a larger topology's.
    camera_box: BoxBounds,
    /// Each stage's time summed over the steps since timing was switched on (`None`: off).
    stage_times: Option<StageTimes>,
}

impl World {
    /// A world in `scene` from `seed`.
    ///
    /// # Errors
    /// An invalid config, or a crowd that cannot be placed.
    pub fn new(scene: Arc<Scene>, config: WorldConfig, seed: u64) -> Result<Self, SimError> {
        config.validate()?;
        let crowd = Crowd::new(&scene, config.humans, &config.crowd, seed)?;
        let camera_box = config_box(&scene, &config);
        let mut world = Self {
            drones: Vec::new(),
            detector_rng: ChaCha8Rng::seed_from_u64(seed),
            crowd,
            scene,
            config,
            steps: 0,
            aim_memory: Vec::new(),
            game: None,
            comms: Comms::new(CommsConfig::default(), seed),
            motion: Motion::new(MotionConfig::default(), 0, seed),
            camera_box,
            stage_times: None,
        };
        world.reset(seed)?;
        Ok(world)
    }

    /// Sets the crowd size (the target included) and the cameras' placement that every
    /// [`World::reset`] from now on starts from (until they are set again).
    ///
    /// # Errors
    /// [`SimError::InvalidField`] for a size outside `1..=7`.
    pub fn set_episode_start(
        &mut self,
        humans: usize,
        placement: Placement,
    ) -> Result<(), SimError> {
        check_humans(humans)?;
        self.config.humans = humans;
        self.config.placement = placement;
        Ok(())
    }

    /// Starts a new episode from `seed`: a new crowd, cameras at their start.
    ///
    /// # Errors
    /// A crowd that cannot be placed.
    pub fn reset(&mut self, seed: u64) -> Result<(), SimError> {
        self.crowd = Crowd::new(&self.scene, self.config.humans, &self.config.crowd, seed)?;
        let mut placement = ChaCha8Rng::seed_from_u64(seed);
        placement.set_stream(crate::streams::CAMERA_PLACEMENT);
        self.detector_rng = ChaCha8Rng::seed_from_u64(seed);
        self.detector_rng.set_stream(crate::streams::DETECTOR);
        self.drones = start_drones(&self.scene, &self.config, self.crowd.people(), &mut placement);
        self.motion = Motion::new(self.config.motion, self.config.cameras, seed);
        self.comms = Comms::new(self.config.comms, seed);
        self.steps = 0;
        self.aim_memory = vec![AimMemory::default(); self.config.cameras];
        Ok(())
    }

    /// Where cameras may fly (the air wall): the scene's camera box, or the larger
    /// topologies' wider one.
    pub fn camera_box(&self) -> &BoxBounds {
        &self.camera_box
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The config.
    pub fn config(&self) -> &WorldConfig {
        &self.config
    }

    /// The crowd.
    pub fn crowd(&self) -> &Crowd {
        &self.crowd
    }

    /// The cameras.
    pub fn drones(&self) -> &[Drone] {
        &self.drones
    }

    /// The last step's reward game: every camera's view of the target (its normal-equation
    /// blocks) against the target's true joints. `None` before the first step. Cloned, it is
    /// what `activepose bench ctcr` scores Shapley estimators on.
    pub fn reward_game(&self) -> Option<&TriangulationGame> {
        self.game.as_ref()
    }

    /// Steps since the last reset.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Agent `agent`'s latest local estimate of the target's centre (what its rule-based
    /// aiming follows); `None` before it first reconstructed the target.
    pub fn target_centre_estimate(&self, agent: usize) -> Option<Vec3> {
        self.aim_memory.get(agent).and_then(|m| m.estimate).map(|(centre, _)| centre)
    }

    /// `joints` with every joint no person could have lost ([`Scene::could_hold_joint`]) when
    /// [`WorldConfig::reject_implausible_joints`] is on: the filter of the team's estimate,
    /// for any estimate of the target made from this world's views.
    pub fn plausible(&self, joints: &[Option<Vec3>]) -> [Option<Vec3>; JOINT_COUNT] {
        plausible(joints, &self.scene, self.config.reject_implausible_joints)
    }

    /// Switches the timing of [`World::step`]'s stages on (from zero) or off. Timing changes
    /// no output of a step.
    pub fn time_stages(&mut self, on: bool) {
        self.stage_times = on.then(StageTimes::default);
    }

    /// Each stage's time summed over the steps since [`World::time_stages`] switched timing
    /// on; `None` while it is off.
    pub fn stage_times(&self) -> Option<&StageTimes> {
        self.stage_times.as_ref()
    }

    /// Advances the world by one step: each camera applies its action (checked against the
    /// world's action space by [`ActionSpace::check`]), the crowd walks `dt_s`, and the
    /// cameras perceive.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] for actions of another number of cameras or another action
    /// space, or on internal inconsistencies.
    pub fn step(&mut self, actions: &Actions) -> Result<StepReport, SimError> {
        let components = self.config.action_space.nvec().len();
        if actions.cameras() != self.drones.len() || actions.components() != components {
            return Err(SimError::invalid_field(
                "actions",
                "actions",
                format!("{} cameras x {} components", actions.cameras(), actions.components()),
                format!("{} cameras x {components} components", self.drones.len()),
            ));
        }
        let mut watch = Stopwatch::start(self.stage_times.is_some());
        let truth_centre =
            (self.config.aim == AimSource::GroundTruth).then(|| self.crowd.target().pose.center());
        let source = match self.config.action_space {
            ActionSpace::Translation => self.config.aim,
            ActionSpace::Full => AimSource::Off,
        };
        let (aims, aimed_at): (Vec<Option<AimTarget>>, Vec<AimedAt>) = self
            .aim_memory
            .iter()
            .zip(&self.drones)
            .map(|(memory, drone)| {
                aim::choose(
                    source,
                    memory,
                    self.steps,
                    self.config.aim_memory_steps,
                    truth_centre,
                    &drone.intrinsics,
                )
            })
            .unzip();
        let commanded: Vec<Vec3> = self
            .drones
            .iter()
            .zip(actions.iter())
            .map(|(d, a)| d.move_of(a, &self.config.drone))
            .collect();
        let positions: Vec<Vec3> = self.drones.iter().map(|d| d.pose.position).collect();
        let executed = self.motion.execute(
            &commanded,
            &positions,
            self.crowd.people(),
            self.config.drone.move_step_m,
        );
        let mut overshoots = Vec::with_capacity(self.drones.len());
        for (((drone, action), step), aim) in
            self.drones.iter_mut().zip(actions.iter()).zip(executed).zip(aims)
        {
            let overshoot = drone.translate(step, &self.camera_box);
            overshoots.push(overshoot);
            match (self.config.action_space, aim) {
                (ActionSpace::Full, _) => drone.rotate_by_action(action, &self.config.drone),
                (ActionSpace::Translation, Some(AimTarget::Point(p))) => {
                    drone.aim_at(p, &self.config.drone);
                }
                (ActionSpace::Translation, Some(AimTarget::Direction(d))) => {
                    drone.aim_along(d, &self.config.drone);
                }
                (ActionSpace::Translation, None) => {}
            }
        }
        self.crowd.step(&self.scene, self.config.dt_s);
        self.steps += 1;
        let motion_s = watch.lap();
        if let Some(times) = &mut self.stage_times {
            times.motion_s += motion_s;
            times.steps += 1;
        }
        let mut report = self.perceive(&mut watch)?;
        report.box_overshoot_m = overshoots;
        report.aimed_at = aimed_at;
        Ok(report)
    }

    /// Detection, team triangulation and rewards of the current state, without moving
    /// anything (the first observation of an episode). Draws from the detector's stream.
    ///
    /// # Errors
    /// Only on internal inconsistencies (reported as [`SimError::InvalidField`]).
    pub fn observe(&mut self) -> Result<StepReport, SimError> {
        self.perceive(&mut Stopwatch::start(false))
    }

    /// Detection, team triangulation and rewards of the current state; with timing on, the
    /// stages' times (read from `watch`) are added to [`World::stage_times`].
    fn perceive(&mut self, watch: &mut Stopwatch) -> Result<StepReport, SimError> {
        let people = self.crowd.people();
        let cameras: Vec<_> = self.drones.iter().map(Drone::camera).collect();
        // One set of bodies serves every camera's sight lines.
        let occluders = Occluders::new(people);
        let (mut detection_s, mut reid_s) = (0.0, 0.0);
        let detections: Vec<Vec<Detection>> = cameras
            .iter()
            .map(|camera| {
                let mut detections = detect_people(
                    camera,
                    people,
                    &occluders,
                    &self.scene,
                    &self.config.detector,
                    &mut self.detector_rng,
                );
                detection_s += watch.lap();
                reid_relabel(
                    &mut detections,
                    &self.scene,
                    &self.config.detector,
                    &mut self.detector_rng,
                );
                reid_s += watch.lap();
                detections
            })
            .collect();
        let projections: Vec<ProjectionMatrix> =
            cameras.iter().map(|c| c.projection_matrix()).collect();
        // Each camera's keypoints for the person it labels as the target.
        let target_keypoints = labelled_keypoints(&detections, HumanId(0));
        let views = views_of(&projections, &target_keypoints);
        let truth = self.crowd.target().pose.joints;
        let internal = |e: activepose_pose::PoseError| {
            SimError::invalid_field("world", "triangulation", e, "consistent views")
        };
        // The reward's subsets use the DLT (RANSAC is for the team's estimate).
        let subset_config = TriangulationConfig { ransac: None, ..self.config.triangulation };
        let game = match &mut self.game {
            Some(game) => {
                game.load(&views, &truth, &subset_config).map_err(internal)?;
                game
            }
            None => self.game.insert(
                TriangulationGame::new(&views, &truth, &subset_config, &self.config.reward)
                    .map_err(internal)?,
            ),
        };
        // Without RANSAC the team's estimate is the game's whole-team DLT: the same numbers
        // as `triangulate`, from the blocks the game has built.
        let estimate = if self.config.triangulation.ransac.is_none() {
            game.team_triangulation(&views).positions()
        } else {
            triangulate(&views, &self.config.triangulation).map_err(internal)?.positions()
        };
        let target: [Option<Vec3>; JOINT_COUNT] = std::array::from_fn(|j| estimate[j]);
        let (scene, reject) = (&self.scene, self.config.reject_implausible_joints);
        let keep_people = self.config.people_keep_implausible_joints;
        let filter = |joints: &[Option<Vec3>; JOINT_COUNT]| plausible(joints, scene, reject);
        let people_filter = |joints: &[Option<Vec3>; JOINT_COUNT]| {
            if keep_people { *joints } else { plausible(joints, scene, reject) }
        };
        let humans = self.config.humans;
        let triangulation = &self.config.triangulation;
        // What each agent holds: everything at once with perfect messages, else what arrived.
        let agent_messages = if self.config.comms.is_perfect() {
            Vec::new()
        } else {
            let broadcast = projections
                .iter()
                .zip(&detections)
                .map(|(projection, detections)| Message {
                    projection: *projection,
                    detections: detections.clone(),
                })
                .collect();
            self.comms.deliver(broadcast)
        };
        // Each agent's estimate of the target, then of every person.
        let everyone = |projections: &[ProjectionMatrix],
                        detections: &[Vec<Detection>],
                        target: &[Option<Vec3>; JOINT_COUNT]| {
            people_estimates(projections, detections, humans, target, triangulation, people_filter)
        };
        let (agent_targets, people_estimates): (Vec<_>, Vec<_>) = if agent_messages.is_empty() {
            // Every agent holds the same broadcast: one estimate serves them all.
            let people = everyone(&projections, &detections, &target);
            (vec![filter(&target)], vec![people; cameras.len()])
        } else {
            agent_messages
                .iter()
                .map(|messages| {
                    let (projections, detections) = crate::comms::received(messages);
                    let target =
                        triangulate_labelled(&projections, &detections, HumanId(0), triangulation);
                    (filter(&target), everyone(&projections, &detections, &target))
                })
                .unzip()
        };
        // With imperfect messages the reported estimate is agent 0's.
        let target_estimate = agent_targets[0];
        // Each agent's target centre (one shared by all with perfect messages).
        let centres: Vec<Option<Vec3>> = agent_targets.iter().map(|t| human_center(t)).collect();
        let stature_m = 0.5 * (self.config.crowd.height_min + self.config.crowd.height_max);
        for (agent, memory) in self.aim_memory.iter_mut().enumerate() {
            if let Some(centre) = centres.get(agent).unwrap_or(&centres[0]) {
                memory.estimate = Some((*centre, self.steps));
            }
            memory.target_box =
                detections[agent].iter().find(|d| d.identity == HumanId(0)).map(|d| d.bbox);
            // Only crowd_pose_v6's aiming reads a teammate's sighting: no other spends on it.
            if self.config.aim != AimSource::Estimate {
                continue;
            }
            // The teammates' boxes this agent holds: all with perfect messages, else those
            // that arrived; the tallest box (the nearest sighting) ranges the target.
            let held: Vec<(&ProjectionMatrix, &[Detection])> = match agent_messages.get(agent) {
                None => projections.iter().zip(detections.iter().map(Vec::as_slice)).collect(),
                Some(messages) => messages
                    .iter()
                    .map(|m| m.as_ref().map(|m| (&m.projection, m.detections.as_slice())))
                    .map(|m| m.unwrap_or((&ZERO_PROJECTION, &[])))
                    .collect(),
            };
            memory.teammate_sighting = held
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != agent)
                .filter_map(|(j, (projection, seen))| {
                    let bbox = seen.iter().find(|d| d.identity == HumanId(0))?.bbox;
                    Some((bbox[3], *projection, bbox, self.drones[j].intrinsics.fy))
                })
                .max_by(|a, b| a.0.total_cmp(&b.0))
                .and_then(|(_, projection, bbox, fy)| {
                    aim::sighting(projection, bbox, fy, stature_m)
                });
        }
        let joint_errors_mm =
            std::array::from_fn(|j| target_estimate[j].map(|p| 1000.0 * p.distance(truth[j])));
        // Sampled Shapley values (large teams) draw fresh orders each step.
        let method = self.config.shapley.reseeded(self.steps as u64);
        let triangulation_s = watch.lap();
        let scores = ctcr(game, &method).map_err(internal)?;
        let reward_s = watch.lap();
        if let Some(times) = &mut self.stage_times {
            times.detection_s += detection_s;
            times.reid_s += reid_s;
            times.triangulation_s += triangulation_s;
            times.reward_s += reward_s;
        }
        let min_camera_human_distance_m = self
            .drones
            .iter()
            .flat_map(|d| people.iter().map(move |p| p.body_axis_distance(d.pose.position)))
            .fold(f32::INFINITY, f32::min);
        Ok(StepReport {
            step: self.steps,
            detections,
            target_estimate,
            people_estimates,
            aimed_at: vec![AimedAt::Held; self.drones.len()],
            agent_messages,
            target_truth: truth,
            joint_errors_mm,
            team_reward: scores.team_reward,
            shapley: scores.shapley,
            ctcr: scores.ctcr,
            min_camera_human_distance_m,
            box_overshoot_m: vec![0.0; self.drones.len()],
        })
    }
}

/// `joints` with the joints no person could have lost, when `reject` ([`World::plausible`]).
fn plausible(joints: &[Option<Vec3>], scene: &Scene, reject: bool) -> [Option<Vec3>; JOINT_COUNT] {
    std::array::from_fn(|j| joints[j].filter(|&p| !reject || scene.could_hold_joint(p)))
}

/// The camera box a config flies in.
fn config_box(scene: &Scene, config: &WorldConfig) -> BoxBounds {
    let area = &scene.config.area;
    let centre =
        glam::Vec2::new(0.5 * (area.min[0] + area.max[0]), 0.5 * (area.min[1] + area.max[1]));
    config.topology.map_or(scene.config.camera_box, |t| t.camera_box(centre))
}

/// The cameras at the start of an episode.
fn start_drones(
    scene: &Scene,
    config: &WorldConfig,
    people: &[Person],
    rng: &mut ChaCha8Rng,
) -> Vec<Drone> {
    let intrinsics = Intrinsics::default();
    let area = &scene.config.area;
    let centre =
        Vec3::new(0.5 * (area.min[0] + area.max[0]), 0.5 * (area.min[1] + area.max[1]), 1.0);
    match config.placement {
        Placement::Fixed if config.topology.is_some() => {
            config.topology.map(|t| t.drones(centre.truncate(), intrinsics)).unwrap_or_default()
        }
        Placement::Fixed => {
            let drones = fixed_formation(config.cameras, intrinsics)
                .unwrap_or_else(|| ring(config.cameras, centre, intrinsics));
            if config.formation_scale == 1.0 {
                drones
            } else {
                drones
                    .into_iter()
                    .map(|mut drone| {
                        let p = drone.pose.position;
                        let scaled = (p.truncate() - centre.truncate()) * config.formation_scale
                            + centre.truncate();
                        let position = scaled.extend(p.z);
                        drone.pose = CameraPose::looking_at(position, centre).unwrap_or(drone.pose);
                        drone
                    })
                    .collect()
            }
        }
        Placement::Random => {
            let b = &scene.config.camera_box;
            let mut placed: Vec<Vec3> = Vec::with_capacity(config.cameras);
            (0..config.cameras)
                .map(|_| {
                    let mut draw = || {
                        Vec3::new(
                            rng.random_range(b.min[0]..b.max[0]),
                            rng.random_range(b.min[1]..b.max[1]),
                            rng.random_range(b.min[2]..b.max[2]),
                        )
                    };
                    let clear = |p: Vec3| {
                        people.iter().all(|h| h.body_axis_distance(p) >= RANDOM_START_CLEARANCE_M)
                            && placed.iter().all(|q| q.distance(p) >= RANDOM_START_CLEARANCE_M)
                    };
                    let mut position = draw();
                    for _ in 1..RANDOM_START_DRAWS {
                        if clear(position) {
                            break;
                        }
                        position = draw();
                    }
                    placed.push(position);
                    let limit = config.drone.pitch_limit_deg.to_radians();
                    let pose = CameraPose::looking_at(position, centre)
                        .map(|p| CameraPose { pitch: p.pitch.clamp(-limit, limit), ..p })
                        .unwrap_or(CameraPose { position, pitch: 0.0, yaw: 0.0 });
                    Drone { pose, intrinsics }
                })
                .collect()
        }
    }
}

/// `n` cameras on a ring of radius 5 m at 3 m, pitch -35 deg, facing the centre.
fn ring(n: usize, centre: Vec3, intrinsics: Intrinsics) -> Vec<Drone> {
    (0..n)
        .map(|k| {
            let angle = -std::f32::consts::FRAC_PI_2 + std::f32::consts::TAU * k as f32 / n as f32;
            let position =
                Vec3::new(centre.x + 5.0 * angle.cos(), centre.y + 5.0 * angle.sin(), 3.0);
            let yaw = (centre.y - position.y).atan2(centre.x - position.x);
            Drone { pose: CameraPose { position, pitch: (-35f32).to_radians(), yaw }, intrinsics }
        })
        .collect()
}

#[cfg(test)]
mod tests;
