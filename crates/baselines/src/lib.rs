//! Scripted camera policies behind one [`Policy`] trait (learned policies implement it too).
//!
//! ```
//! use std::sync::Arc;
//! use activepose_baselines::{Policy, RuleBasedFormation};
//! use activepose_env::{CrowdPoseEnv, EnvConfig};
//! use activepose_sim::scene::Scene;
//!
//! let scene = Arc::new(Scene::builtin("blank").unwrap());
//! let mut env = CrowdPoseEnv::new(scene, EnvConfig::default(), 0).unwrap();
//! let (mut observations, _) = env.reset(Some(1), None).unwrap();
//! let mut policy = RuleBasedFormation::default();
//! policy.reset(1);
//! for _ in 0..5 {
//!     let actions = policy.act(&env, &observations);
//!     observations = env.step(&actions).unwrap().observations;
//! }
//! ```
//!
//! | policy | what it does |
//! |---|---|
//! | [`Fixed`] | never moves (run the env with `AimSource::Off` for passive cameras) |
//! | [`RandomMoves`] | uniformly random choices per component |
//! | [`RuleBasedFormation`] | spreads the cameras evenly around the team's estimate of the target at a set radius and height |
//! | [`OneStepOracle`] | tries joint actions on clones of the world (ground-truth access, including next step's noise) and takes the best next-step team reward: an upper reference, not a method |

use activepose_env::CrowdPoseEnv;
use activepose_sim::drone::Drone;
use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A camera team's policy: one action (an index per component) per agent, each step.
pub trait Policy {
    /// Short name for tables.
    fn name(&self) -> &str;
    /// Starts an episode (policies with randomness reseed here).
    fn reset(&mut self, seed: u64);
    /// The actions for the current step, from the environment (scripted policies read its
    /// world; learned ones read `observations`).
    fn act(&mut self, env: &CrowdPoseEnv, observations: &[Vec<f32>]) -> Vec<Vec<usize>>;
    /// Each camera's prediction, made by the last [`Policy::act`], of where the target's
    /// centre will be after the step those actions start: `(x, y)` in the world frame,
    /// metres, one per agent. `None` for policies that do not predict (every scripted one);
    /// learned policies answer from their target-MDN head.
    fn predicted_target(&self) -> Option<Vec<[f32; 2]>> {
        None
    }
}

/// Builds learned policies from checkpoints (the trainer provides one; the evaluation's sweeps
/// and `simulate` call it, once per episode, from their worker threads: cache what is
/// expensive to read). Beside [`Policy`], so that the evaluation and the trainer, which
/// implement and call it, need not depend on each other.
pub trait PolicyLoader: Sync {
    /// The policy stored at `checkpoint`, for the team of `env`.
    ///
    /// # Errors
    /// A message saying why the checkpoint cannot drive this team.
    fn load(
        &self,
        checkpoint: &std::path::Path,
        env: &CrowdPoseEnv,
    ) -> Result<Box<dyn Policy>, String>;

    /// Sets, in `env`, the settings of the env the policy at `checkpoint` was trained in that
    /// shape what it observes (`EnvConfig::observe_reconstructed`), before the episode's env
    /// is built. Default: none.
    ///
    /// # Errors
    /// A message saying why the checkpoint cannot be read.
    fn observe_as_trained(
        &self,
        _checkpoint: &std::path::Path,
        _env: &mut activepose_env::EnvConfig,
    ) -> Result<(), String> {
        Ok(())
    }
}

fn components(env: &CrowdPoseEnv) -> usize {
    env.config().world.action_space.nvec().len()
}

/// Cameras that never move.
#[derive(Debug, Clone, Copy, Default)]
pub struct Fixed;

impl Policy for Fixed {
    fn name(&self) -> &str {
        "fixed"
    }
    fn reset(&mut self, _seed: u64) {}
    fn act(&mut self, env: &CrowdPoseEnv, _observations: &[Vec<f32>]) -> Vec<Vec<usize>> {
        vec![vec![1; components(env)]; env.possible_agents().len()]
    }
}

/// Uniformly random choices per component.
#[derive(Debug, Clone)]
pub struct RandomMoves {
    rng: ChaCha8Rng,
}

impl Default for RandomMoves {
    fn default() -> Self {
        Self { rng: ChaCha8Rng::seed_from_u64(0) }
    }
}

impl Policy for RandomMoves {
    fn name(&self) -> &str {
        "random"
    }
    fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }
    fn act(&mut self, env: &CrowdPoseEnv, _observations: &[Vec<f32>]) -> Vec<Vec<usize>> {
        let nvec = env.config().world.action_space.nvec();
        (0..env.possible_agents().len())
            .map(|_| nvec.iter().map(|&n| self.rng.random_range(0..n)).collect())
            .collect()
    }
}

/// The translation choices (one per camera axis) that move `drone` towards `goal`: each
/// component steps when the goal is more than half a step away along that axis.
fn steer_towards(drone: &Drone, goal: Vec3, step_m: f32, components: usize) -> Vec<usize> {
    let d = goal - drone.pose.position;
    let along =
        [drone.pose.right(), -drone.pose.down(), drone.pose.forward()].map(|axis| axis.dot(d));
    let mut action = vec![1; components];
    for (slot, a) in action.iter_mut().zip(along) {
        if a > 0.5 * step_m {
            *slot = 2;
        } else if a < -0.5 * step_m {
            *slot = 0;
        }
    }
    action
}

/// Cameras spread evenly around the team's estimate of the target (120 deg apart for 3), at
/// `radius_m` and `height_m`, the slots turning with camera 0's bearing so the team keeps its
/// order. Until the team has seen the target it holds still.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RuleBasedFormation {
    /// Distance from the target, metres.
    pub radius_m: f32,
    /// Flying height, metres.
    pub height_m: f32,
}

impl Default for RuleBasedFormation {
    /// 2.5 m from the target (inside the 1.5-3 m band the paper's policies kept), 2.5 m high.
    fn default() -> Self {
        Self { radius_m: 2.5, height_m: 2.5 }
    }
}

impl Policy for RuleBasedFormation {
    fn name(&self) -> &str {
        "rule_based"
    }
    fn reset(&mut self, _seed: u64) {}
    fn act(&mut self, env: &CrowdPoseEnv, _observations: &[Vec<f32>]) -> Vec<Vec<usize>> {
        let world = env.world();
        let drones = world.drones();
        let n = drones.len();
        let step = env.config().world.drone.move_step_m;
        let k = components(env);
        let Some(target) = (0..n).find_map(|i| world.target_centre_estimate(i)) else {
            return vec![vec![1; k]; n];
        };
        let bearing0 = {
            let d = drones[0].pose.position.truncate() - target.truncate();
            d.y.atan2(d.x)
        };
        drones
            .iter()
            .enumerate()
            .map(|(i, drone)| {
                let angle = bearing0 + std::f32::consts::TAU * i as f32 / n as f32;
                let goal = (target.truncate()
                    + self.radius_m * Vec2::new(angle.cos(), angle.sin()))
                .extend(self.height_m);
                steer_towards(drone, goal, step, k)
            })
            .collect()
    }
}

/// One-step lookahead with ground-truth access: tries `samples` random joint actions (plus
/// standing still) on clones of the world and takes the one whose next step scores the
/// highest team reward. The clones carry the world's random streams, so the oracle even knows
/// the next step's detector noise: an upper reference of how much a policy could gain.
#[derive(Debug, Clone)]
pub struct OneStepOracle {
    /// Random joint actions tried per step.
    pub samples: usize,
    rng: ChaCha8Rng,
}

impl OneStepOracle {
    /// An oracle trying `samples` joint actions per step.
    pub fn new(samples: usize) -> Self {
        Self { samples, rng: ChaCha8Rng::seed_from_u64(0) }
    }
}

impl Policy for OneStepOracle {
    fn name(&self) -> &str {
        "oracle"
    }
    fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }
    fn act(&mut self, env: &CrowdPoseEnv, _observations: &[Vec<f32>]) -> Vec<Vec<usize>> {
        let nvec = env.config().world.action_space.nvec().to_vec();
        let n = env.possible_agents().len();
        let stay = vec![vec![1; nvec.len()]; n];
        let mut candidates = vec![stay];
        for _ in 0..self.samples {
            candidates.push(
                (0..n)
                    .map(|_| nvec.iter().map(|&c| self.rng.random_range(0..c)).collect())
                    .collect(),
            );
        }
        let space = env.config().world.action_space;
        let score = |actions: &Vec<Vec<usize>>| {
            let mut trial = env.world().clone();
            let Ok(actions) = space.check_per_camera(actions, n) else { return f64::NEG_INFINITY };
            trial.step(&actions).map_or(f64::NEG_INFINITY, |report| report.team_reward)
        };
        let scores: Vec<f64> = candidates.iter().map(score).collect();
        let best = scores
            .iter()
            .enumerate()
            // The first of equal scores: standing still wins ties.
            .fold(None::<(usize, &f64)>, |best, (i, score)| match best {
                Some((_, top)) if score <= top => best,
                _ => Some((i, score)),
            })
            .map_or(0, |(i, _)| i);
        candidates.swap_remove(best)
    }
}

#[cfg(test)]
mod tests;
