//! Where one step of the whole pipeline goes (`activepose bench step`): a learned policy
//! flies a team through episodes while every stage of each step is timed, split as the
//! paper's real-time table (human detection, ReID, 2D pose, triangulation, observation
//! processing, RL inference), with the simulator's own stages beside them.
//!
//! The detector model stands in for the paper's image models: it computes boxes, visibility
//! and noisy keypoints from the ground truth, so its time is the simulator's, not what a
//! detector on images would take. Triangulation, observation processing and the policy are
//! the code a deployed team would run.

use std::sync::Arc;
use std::time::Instant;

use activepose_baselines::Policy;
use activepose_env::CrowdPoseEnv;
use activepose_sim::scene::Scene;
use serde::Serialize;

use activepose_train::TrainError;
use activepose_train::policy::LearnedPolicy;

/// Mean time per step of each stage, milliseconds, over the steps timed.
#[derive(Debug, Clone, Serialize)]
pub struct StepTiming {
    /// Cameras flying.
    pub cameras: usize,
    /// People in the scene (the target included).
    pub humans: usize,
    /// Steps timed.
    pub steps: u64,
    /// Episodes they span (an episode that loses the target ends early).
    pub episodes: u64,
    /// The cameras' moves and the crowd's walk (the simulator's physics).
    pub motion_ms: f64,
    /// The detector model, every camera: boxes, visibility and 2D keypoints (the paper's
    /// human detection and 2D pose estimation).
    pub detection_ms: f64,
    /// The ReID model, every camera.
    pub reid_ms: f64,
    /// The team's triangulation of the target.
    pub triangulation_ms: f64,
    /// The reward: every coalition's fit and the Shapley values (CTCR; needed in training,
    /// not in deployment).
    pub reward_ms: f64,
    /// The env's own work: observations, the critic's state, masks, shaped terms and infos
    /// (the paper's observation processing).
    pub env_ms: f64,
    /// The policy, every agent: encoder, LSTM, heads and the choice of actions (the paper's
    /// RL model inference).
    pub policy_ms: f64,
    /// All of it: the env's step and the policy.
    pub total_ms: f64,
}

/// The paper's real-time table: the whole pipeline's step on its hardware, milliseconds.
pub const PAPER_TOTAL_MS: f64 = 126.25;

impl StepTiming {
    /// Each stage as the paper's real-time table lists it: `(stage, ms here, the paper's ms)`
    /// (`"-"` where the paper has no such stage: it ran in Unreal Engine and trained
    /// elsewhere).
    pub fn stages(&self) -> [(&'static str, f64, &'static str); 7] {
        [
            (
                "detector model (the paper's human detection + 2D pose)",
                self.detection_ms,
                "20.05 + 31.16",
            ),
            ("ReID", self.reid_ms, "28.88"),
            ("triangulation", self.triangulation_ms, "1.43"),
            (
                "observation processing (observations, state, masks, shaped terms, infos)",
                self.env_ms,
                "3.97",
            ),
            ("policy inference, every agent", self.policy_ms, "40.76"),
            ("camera moves and the crowd's walk (simulator only)", self.motion_ms, "-"),
            ("reward: every coalition and CTCR (training only)", self.reward_ms, "-"),
        ]
    }
}

/// Flies `policy` for `steps` steps in `scene` with `cameras` cameras and `humans` people
/// (the policy's training env otherwise; greedy or sampled as loaded), episodes from `seed`
/// on, and times each stage.
///
/// # Errors
/// An env the policy cannot drive, or an env error.
pub fn time_steps(
    policy: &mut LearnedPolicy,
    scene: Arc<Scene>,
    cameras: usize,
    humans: usize,
    steps: u64,
    seed: u64,
) -> Result<StepTiming, TrainError> {
    let mut config = policy.info().env.clone();
    config.world.cameras = cameras;
    config.world.humans = humans;
    let mut env = CrowdPoseEnv::new(scene, config, seed)?;
    policy.check_fits(&env).map_err(TrainError::PolicyMismatch)?;
    env.time_stages(true);
    let (mut env_s, mut policy_s) = (0.0, 0.0);
    let mut episodes = 0;
    let mut observations = Vec::new();
    let mut running = false;
    for _ in 0..steps {
        if !running {
            observations = env.reset(Some(seed + episodes), None)?.0;
            policy.reset(seed + episodes);
            episodes += 1;
        }
        let start = Instant::now();
        let actions = policy.act(&env, &observations);
        let acted = Instant::now();
        let step = env.step(&actions)?;
        env_s += acted.elapsed().as_secs_f64();
        policy_s += acted.duration_since(start).as_secs_f64();
        running = !(step.terminations[0] || step.truncations[0]);
        observations = step.observations;
    }
    let stages = *env.world().stage_times().expect("timing was switched on above");
    let per_step_ms = |seconds: f64| 1000.0 * seconds / steps.max(1) as f64;
    Ok(StepTiming {
        cameras,
        humans,
        steps,
        episodes,
        motion_ms: per_step_ms(stages.motion_s),
        detection_ms: per_step_ms(stages.detection_s),
        reid_ms: per_step_ms(stages.reid_s),
        triangulation_ms: per_step_ms(stages.triangulation_s),
        reward_ms: per_step_ms(stages.reward_s),
        env_ms: per_step_ms((env_s - stages.total_s()).max(0.0)),
        policy_ms: per_step_ms(policy_s),
        total_ms: per_step_ms(env_s + policy_s),
    })
}
