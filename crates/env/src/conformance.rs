//! API checks every environment build must pass, with messages that say what to fix (after
//! PettingZoo's `parallel_api_test`). Run them from a test:
//!
//! ```
//! use std::sync::Arc;
//! use activepose_env::{conformance, CrowdPoseEnv, EnvConfig};
//! use activepose_sim::scene::Scene;
//!
//! let scene = Arc::new(Scene::builtin("blank").unwrap());
//! let config = EnvConfig { max_episode_steps: 30, ..EnvConfig::default() };
//! conformance::check(|| CrowdPoseEnv::new(scene.clone(), config.clone(), 0).unwrap(), 40).unwrap();
//! ```

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use activepose_sim::actions::ActionError;

use crate::observation::state_len;
use crate::{CrowdPoseEnv, EnvError, Space, Step};

/// A failed check, with what to fix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConformanceError(pub String);

impl std::fmt::Display for ConformanceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ConformanceError {}

fn ensure(condition: bool, message: impl FnOnce() -> String) -> Result<(), ConformanceError> {
    if condition { Ok(()) } else { Err(ConformanceError(message())) }
}

fn random_actions(env: &CrowdPoseEnv, rng: &mut ChaCha8Rng) -> Vec<Vec<usize>> {
    env.agents()
        .iter()
        .map(|&agent| match env.action_space(agent) {
            Space::MultiDiscrete { nvec } => nvec.iter().map(|&n| rng.random_range(0..n)).collect(),
            Space::Box { .. } => Vec::new(),
        })
        .collect()
}

fn fingerprint(step: &Step) -> Vec<u32> {
    step.observations
        .iter()
        .flatten()
        .chain(&step.rewards)
        .map(|x| x.to_bits())
        .chain(step.terminations.iter().chain(&step.truncations).map(|b| u32::from(*b)))
        .collect()
}

/// Runs every check on environments from `make`, for up to `steps` steps.
///
/// # Errors
/// The first failed check, saying what is wrong and what to fix.
pub fn check(make: impl Fn() -> CrowdPoseEnv, steps: usize) -> Result<(), ConformanceError> {
    let mut env = make();
    ensure(env.agents().is_empty(), || "agents() must be empty before the first reset".into())?;
    ensure(matches!(env.step(&[]), Err(EnvError::NeedsReset)), || {
        "step before reset must return EnvError::NeedsReset, not run or panic".into()
    })?;
    let (observations, infos) =
        env.reset(Some(7), None).map_err(|e| ConformanceError(format!("reset failed: {e}")))?;
    let agents = env.agents();
    ensure(agents == env.possible_agents(), || {
        "after reset, agents() must list every possible agent".into()
    })?;
    ensure(
        observations.len() == agents.len()
            && infos.action_masks.len() == agents.len()
            && infos.shaped.len() == agents.len()
            && infos.report.ctcr.len() == agents.len(),
        || {
            format!(
                "reset must return one observation and one info per agent ({} agents)",
                agents.len()
            )
        },
    )?;
    for (&agent, observation) in agents.iter().zip(&observations) {
        ensure(env.observation_space(agent).contains_f32(observation), || {
            format!(
                "reset: agent {agent}'s observation is outside its observation_space (wrong length, NaN, or unclamped)"
            )
        })?;
    }
    let nvec = match env.action_space(0) {
        Space::MultiDiscrete { nvec } => nvec,
        Space::Box { .. } => {
            return Err(ConformanceError("action_space must be MultiDiscrete".into()));
        }
    };
    for mask in &infos.action_masks {
        ensure(mask.len() == nvec.iter().sum::<usize>(), || {
            "action_mask must hold one flag per component choice".into()
        })?;
        let resting: Vec<bool> = (0..3.min(nvec.len())).map(|k| mask[3 * k + 1]).collect();
        ensure(resting.iter().all(|b| *b), || "resting (choice 1) must never be masked".into())?;
    }
    let state = env.state();
    ensure(
        state.len() == state_len(env.config().max_cameras, nvec.len())
            && state.iter().all(|x| x.is_finite()),
        || "state() must have state_len(max_cameras) finite values".into(),
    )?;
    ensure(matches!(env.step(&[]), Err(EnvError::Action(ActionError::WrongShape { .. }))), || {
        "step with no actions must return WrongShape".into()
    })?;
    let mut bad = vec![vec![1; nvec.len()]; agents.len()];
    bad[0][0] = nvec[0];
    ensure(
        matches!(
            env.step(&bad),
            Err(EnvError::Action(ActionError::OutOfRange { agent: 0, component: 0, .. }))
        ),
        || {
            "an out-of-range action must return ActionError::OutOfRange naming the agent and component"
                .into()
        },
    )?;
    // Determinism: two fresh environments with the same seed and actions agree bit for bit.
    let mut other = make();
    let _ =
        other.reset(Some(7), None).map_err(|e| ConformanceError(format!("reset failed: {e}")))?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut ended = false;
    for k in 0..steps {
        let actions = random_actions(&env, &mut rng);
        let a = env
            .step(&actions)
            .map_err(|e| ConformanceError(format!("step {k} failed on valid actions: {e}")))?;
        let b = other
            .step(&actions)
            .map_err(|e| ConformanceError(format!("step {k} failed on valid actions: {e}")))?;
        ensure(fingerprint(&a) == fingerprint(&b), || {
            format!(
                "step {k}: the same seed and actions gave different results (a random stream is shared or unseeded)"
            )
        })?;
        ensure(a.rewards.iter().all(|r| r.is_finite()), || {
            format!("step {k}: rewards must be finite")
        })?;
        for (agent, observation) in a.observations.iter().enumerate() {
            ensure(env.observation_space(agent).contains_f32(observation), || {
                format!("step {k}: agent {agent}'s observation left its space")
            })?;
        }
        let done = a.terminations[0] || a.truncations[0];
        ensure(
            a.terminations.iter().all(|t| *t == a.terminations[0])
                && a.truncations.iter().all(|t| *t == a.truncations[0]),
            || "all agents of one team must end together".into(),
        )?;
        ensure(!(a.terminations[0] && a.truncations[0]), || {
            "a step is a termination or a truncation, not both".into()
        })?;
        if done {
            ensure(env.agents().is_empty(), || {
                "agents() must be empty once the episode is over".into()
            })?;
            ensure(matches!(env.step(&actions), Err(EnvError::NeedsReset)), || {
                "step after the end must return NeedsReset".into()
            })?;
            ended = true;
            break;
        }
    }
    ensure(ended || steps < env.config().max_episode_steps, || {
        format!(
            "no termination or truncation within {steps} steps, past max_episode_steps {}",
            env.config().max_episode_steps
        )
    })?;
    // reset(None) continues the seed stream: a new episode (new people), not a replay. The
    // state holds where everyone is; first observations can coincide (fixed cameras that
    // have seen nothing yet).
    env.reset(Some(3), None).map_err(|e| ConformanceError(e.to_string()))?;
    let first = env.state();
    env.reset(None, None).map_err(|e| ConformanceError(e.to_string()))?;
    ensure(first != env.state(), || {
        "reset(None) must start a new episode, not replay the last one".into()
    })?;
    env.reset(Some(3), None).map_err(|e| ConformanceError(e.to_string()))?;
    ensure(first == env.state(), || "reset(Some(seed)) must replay the same episode start".into())?;
    Ok(())
}
