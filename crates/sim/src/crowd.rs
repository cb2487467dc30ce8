//! The crowd: people walking to random goals at their own speed, avoiding each other and the
//! obstacles with ORCA (the `dodgy_2d` port of RVO2). Person 0 is the target.

use std::borrow::Cow;

use activepose_geometry::named_fields;
use glam::Vec2;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::body::{BodyPose, BodyShape};
use crate::clip::MotionClip;
use crate::gait::{GaitConfig, walking_pose};
use crate::scene::Scene;

/// Index of a person in the crowd; `HumanId(0)` is the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct HumanId(pub usize);

/// How people are made and how they walk.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CrowdConfig {
    /// Slowest preferred walking speed, m/s.
    pub speed_min: f32,
    /// Fastest preferred walking speed, m/s.
    pub speed_max: f32,
    /// Shortest person, metres.
    pub height_min: f32,
    /// Tallest person, metres.
    pub height_max: f32,
    /// People spawn in the walking area shrunk about its centre by this factor.
    pub spawn_shrink: f32,
    /// Smallest distance between two people at spawn, metres.
    pub spawn_min_gap_m: f32,
    /// Radius each person keeps clear in the crowd steering, metres.
    pub personal_radius_m: f32,
    /// A goal counts as reached within this distance, metres.
    pub goal_tolerance_m: f32,
    /// How far ahead ORCA looks for collisions with people, seconds.
    pub time_horizon_s: f32,
    /// How far ahead ORCA looks for collisions with obstacles, seconds.
    pub obstacle_time_horizon_s: f32,
    /// Fastest turn of the body towards the walking direction, degrees per second.
    pub turn_rate_deg_s: f32,
    /// The walking gait.
    pub gait: GaitConfig,
    /// Share of people who, instead of walking, perform one of the shipped motion clips in
    /// place (kicks, punches, spins, dances, ...; `clip::BUILTIN`).
    pub clip_share: f32,
}

impl Default for CrowdConfig {
    fn default() -> Self {
        Self {
            speed_min: 0.5,
            speed_max: 1.5,
            height_min: 1.55,
            height_max: 1.95,
            spawn_shrink: 0.9,
            spawn_min_gap_m: 0.6,
            personal_radius_m: 0.3,
            goal_tolerance_m: 0.5,
            time_horizon_s: 2.0,
            obstacle_time_horizon_s: 1.0,
            turn_rate_deg_s: 360.0,
            gait: GaitConfig::default(),
            clip_share: 0.2,
        }
    }
}

impl CrowdConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] naming the first bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        let fail = |field: &str, value: f32, allowed: &str| {
            SimError::invalid_field("crowd config", field, value, allowed)
        };
        // Each bound on its own, so the message names the field that is wrong.
        if !(self.speed_min > 0.0 && self.speed_min <= 5.0) {
            return Err(fail("speed_min", self.speed_min, "(0, 5] m/s"));
        }
        if !(self.speed_max >= self.speed_min && self.speed_max <= 5.0) {
            return Err(fail(
                "speed_max",
                self.speed_max,
                &format!("[speed_min = {}, 5] m/s", self.speed_min),
            ));
        }
        if !(self.height_min >= 0.5 && self.height_min <= 2.5) {
            return Err(fail("height_min", self.height_min, "[0.5, 2.5] m"));
        }
        if !(self.height_max >= self.height_min && self.height_max <= 2.5) {
            return Err(fail(
                "height_max",
                self.height_max,
                &format!("[height_min = {}, 2.5] m", self.height_min),
            ));
        }
        self.gait.validate()?;
        if !(0.0..=1.0).contains(&self.clip_share) {
            return Err(fail("clip_share", self.clip_share, "[0, 1]"));
        }
        if !(self.spawn_shrink > 0.0 && self.spawn_shrink <= 1.0) {
            return Err(fail("spawn_shrink", self.spawn_shrink, "(0, 1]"));
        }
        for (field, value) in named_fields!(self; spawn_min_gap_m, personal_radius_m,
            goal_tolerance_m, time_horizon_s, obstacle_time_horizon_s, turn_rate_deg_s)
        {
            if !(value > 0.0 && value.is_finite()) {
                return Err(fail(field, value, "(0, inf)"));
            }
        }
        Ok(())
    }
}

/// One person.
#[derive(Debug, Clone, PartialEq)]
pub struct Person {
    /// Who.
    pub id: HumanId,
    /// Body proportions.
    pub shape: BodyShape,
    /// Ground position, metres.
    pub position: Vec2,
    /// Ground velocity, m/s.
    pub velocity: Vec2,
    /// Facing direction, radians (zero along `+x`).
    pub heading: f32,
    /// Where the person is walking to.
    pub goal: Vec2,
    /// Preferred walking speed, m/s.
    pub preferred_speed: f32,
    /// Gait phase, radians.
    pub phase: f32,
    /// What the person is doing.
    pub activity: Activity,
    /// The body this step.
    pub pose: BodyPose,
}

/// What a person does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Activity {
    /// Walking to goals with the gait model.
    Walking,
    /// Performing a motion clip in place.
    Performing {
        /// Index into `clip::BUILTIN`.
        clip: usize,
        /// Time into the clip, seconds.
        time_s: f32,
    },
}

/// The shipped clips, parsed once.
fn clips() -> &'static [MotionClip] {
    static CLIPS: std::sync::OnceLock<Vec<MotionClip>> = std::sync::OnceLock::new();
    CLIPS.get_or_init(|| {
        crate::clip::BUILTIN
            .iter()
            .map(|name| MotionClip::builtin(name).expect("shipped clips parse"))
            .collect()
    })
}

impl Person {
    /// Distance from `point` to the person's vertical centre line (from the ground under
    /// them to the top of the head), metres: how close a camera is to them.
    pub fn body_axis_distance(&self, point: glam::Vec3) -> f32 {
        let base = self.position.extend(self.pose.head_top.z - self.shape.height);
        let top = base.with_z(self.pose.head_top.z);
        let t = ((point.z - base.z) / (top.z - base.z)).clamp(0.0, 1.0);
        point.distance(base.lerp(top, t))
    }
}

/// Everyone in the scene and the random streams that move them.
#[derive(Debug, Clone)]
pub struct Crowd {
    people: Vec<Person>,
    config: CrowdConfig,
    goals: ChaCha8Rng,
    obstacles: Vec<dodgy_2d::Obstacle>,
}

/// Tries at placing a person before giving up.
const PLACEMENT_TRIES: usize = 10_000;

fn to_dodgy(v: Vec2) -> dodgy_2d::Vec2 {
    dodgy_2d::Vec2::new(v.x, v.y)
}

impl Crowd {
    /// `count` people spawned in `scene` from `seed`.
    ///
    /// # Errors
    /// An invalid config, `count` outside `1..=64`, or no room to place everyone.
    pub fn new(
        scene: &Scene,
        count: usize,
        config: &CrowdConfig,
        seed: u64,
    ) -> Result<Self, SimError> {
        config.validate()?;
        if !(1..=64).contains(&count) {
            return Err(SimError::invalid_field("crowd", "humans", count, "1..=64"));
        }
        // Separate streams: changing how goals are drawn leaves the spawn unchanged.
        let mut spawn = ChaCha8Rng::seed_from_u64(seed);
        spawn.set_stream(crate::streams::CROWD_SPAWN);
        let mut goals = ChaCha8Rng::seed_from_u64(seed);
        goals.set_stream(crate::streams::CROWD_GOALS);
        let region = scene.config.area.scaled(config.spawn_shrink);
        let clear = |p: Vec2| {
            scene.obstacles().iter().all(|o| o.ground_distance(p) > config.personal_radius_m)
        };
        let mut people: Vec<Person> = Vec::with_capacity(count);
        for id in 0..count {
            let position = (0..PLACEMENT_TRIES)
                .map(|_| random_point(&mut spawn, &region))
                .find(|p| {
                    clear(*p)
                        && people.iter().all(|q| q.position.distance(*p) >= config.spawn_min_gap_m)
                })
                .ok_or_else(|| {
                    SimError::invalid_field(
                        scene.config.name.clone(),
                        "humans",
                        count,
                        "few enough to place them all apart in the walking area",
                    )
                })?;
            let heading = spawn.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let shape = BodyShape::new(spawn.random_range(config.height_min..=config.height_max));
            let preferred_speed = spawn.random_range(config.speed_min..=config.speed_max);
            let phase = spawn.random_range(0.0..std::f32::consts::TAU);
            let goal = pick_goal(&mut goals, scene, config);
            // The target always walks; others may perform a clip.
            let activity = if id > 0 && spawn.random::<f32>() < config.clip_share {
                let clip = spawn.random_range(0..clips().len());
                Activity::Performing {
                    clip,
                    time_s: spawn.random_range(0.0..clips()[clip].duration()),
                }
            } else {
                Activity::Walking
            };
            let mut person = Person {
                id: HumanId(id),
                shape,
                position,
                velocity: Vec2::ZERO,
                heading,
                goal,
                preferred_speed,
                phase,
                activity,
                pose: walking_pose(
                    &shape,
                    &config.gait,
                    phase,
                    0.0,
                    position,
                    heading,
                    &scene.terrain,
                ),
            };
            person.pose = body_of(&person, 0.0, &config.gait, scene);
            people.push(person);
        }
        let obstacles = scene
            .obstacles()
            .iter()
            .map(|o| dodgy_2d::Obstacle::Closed {
                vertices: o.footprint().into_iter().map(to_dodgy).collect(),
            })
            .collect();
        Ok(Self { people, config: *config, goals, obstacles })
    }

    /// Everyone, target first.
    pub fn people(&self) -> &[Person] {
        &self.people
    }

    /// The target (person 0).
    pub fn target(&self) -> &Person {
        &self.people[0]
    }

    /// Moves everyone by `dt_s` seconds: new velocities from ORCA (all from the same
    /// previous state), then positions, headings, gait phases and bodies.
    pub fn step(&mut self, scene: &Scene, dt_s: f32) {
        let agents: Vec<dodgy_2d::Agent> = self
            .people
            .iter()
            .map(|p| dodgy_2d::Agent {
                position: to_dodgy(p.position),
                velocity: to_dodgy(p.velocity),
                radius: self.config.personal_radius_m,
                avoidance_responsibility: 1.0,
            })
            .collect();
        let obstacles: Vec<Cow<'_, dodgy_2d::Obstacle>> =
            self.obstacles.iter().map(Cow::Borrowed).collect();
        let options = dodgy_2d::AvoidanceOptions {
            obstacle_margin: self.config.personal_radius_m,
            time_horizon: self.config.time_horizon_s,
            obstacle_time_horizon: self.config.obstacle_time_horizon_s,
        };
        let velocities: Vec<Vec2> = self
            .people
            .iter()
            .enumerate()
            .map(|(i, person)| {
                let neighbours: Vec<Cow<'_, dodgy_2d::Agent>> = agents
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, a)| Cow::Borrowed(a))
                    .collect();
                if matches!(person.activity, Activity::Performing { .. }) {
                    return Vec2::ZERO;
                }
                let to_goal = person.goal - person.position;
                let preferred = to_goal.normalize_or_zero()
                    * person.preferred_speed.min(to_goal.length() / dt_s);
                let v = agents[i].compute_avoiding_velocity(
                    &neighbours,
                    &obstacles,
                    to_dodgy(preferred),
                    person.preferred_speed,
                    dt_s,
                    &options,
                );
                Vec2::new(v.x, v.y)
            })
            .collect();
        let area = scene.config.area;
        let max_turn = self.config.turn_rate_deg_s.to_radians() * dt_s;
        for (person, velocity) in self.people.iter_mut().zip(velocities) {
            let velocity = if velocity.is_finite() { velocity } else { Vec2::ZERO };
            let next = area.clamp(person.position + velocity * dt_s);
            let moved = next - person.position;
            person.velocity = moved / dt_s;
            person.position = next;
            let speed = person.velocity.length();
            if speed > 0.05 {
                let wanted = person.velocity.y.atan2(person.velocity.x);
                let turn = wrap_angle(wanted - person.heading).clamp(-max_turn, max_turn);
                person.heading = wrap_angle(person.heading + turn);
            }
            person.phase = (person.phase
                + self.config.gait.phase_advance(moved.length(), person.shape.height))
            .rem_euclid(std::f32::consts::TAU);
            if let Activity::Performing { time_s, .. } = &mut person.activity {
                *time_s += dt_s;
            } else if person.position.distance(person.goal) < self.config.goal_tolerance_m {
                person.goal = pick_goal(&mut self.goals, scene, &self.config);
            }
            person.pose = body_of(person, speed, &self.config.gait, scene);
        }
    }
}

/// The body of `person` now: the walking gait at `speed`, or their clip's current frame.
fn body_of(person: &Person, speed: f32, gait: &GaitConfig, scene: &Scene) -> BodyPose {
    match person.activity {
        Activity::Walking => walking_pose(
            &person.shape,
            gait,
            person.phase,
            speed,
            person.position,
            person.heading,
            &scene.terrain,
        ),
        // Clips loop in the crowd (some files say "none": a kick, then standing frozen).
        Activity::Performing { clip, time_s } => clips()[clip].pose_at(
            time_s.rem_euclid(clips()[clip].duration().max(1e-3)),
            person.shape.height,
            person.position,
            scene.terrain.height(person.position),
            person.heading,
        ),
    }
}

/// A uniformly random point of `region`.
fn random_point(rng: &mut ChaCha8Rng, region: &crate::scene::Rect) -> Vec2 {
    Vec2::new(
        rng.random_range(region.min[0]..=region.max[0]),
        rng.random_range(region.min[1]..=region.max[1]),
    )
}

/// A random goal in the walking area away from obstacles.
fn pick_goal(rng: &mut ChaCha8Rng, scene: &Scene, config: &CrowdConfig) -> Vec2 {
    let region = scene.config.area.scaled(config.spawn_shrink);
    let mut goal = random_point(rng, &region);
    for _ in 0..PLACEMENT_TRIES {
        if scene
            .obstacles()
            .iter()
            .all(|o| o.ground_distance(goal) > 2.0 * config.personal_radius_m)
        {
            break;
        }
        goal = random_point(rng, &region);
    }
    goal
}

/// An angle in `(-pi, pi]`.
fn wrap_angle(angle: f32) -> f32 {
    let wrapped =
        (angle + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
    if wrapped <= -std::f32::consts::PI { wrapped + std::f32::consts::TAU } else { wrapped }
}

#[cfg(test)]
mod tests;
