//! Errors of the environment.

use thiserror::Error;

/// What went wrong with an environment call.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EnvError {
    /// An action component outside its range.
    #[error("agent {agent}: action component {component} = {got} is outside 0..{allowed}")]
    ActionOutOfRange {
        /// The agent.
        agent: usize,
        /// Which component.
        component: usize,
        /// The value given.
        got: usize,
        /// The number of choices.
        allowed: usize,
    },
    /// The wrong number of actions or components.
    #[error("{what}: got {got}, expected {expected}")]
    WrongShape {
        /// What was counted.
        what: String,
        /// How many were given.
        got: usize,
        /// How many are needed.
        expected: usize,
    },
    /// `step` was called before `reset`, or after the episode ended.
    #[error("the episode is over (or was never started): call reset first")]
    NeedsReset,
    /// A config value out of range, or a simulator error.
    #[error(transparent)]
    Sim(#[from] activepose_sim::SimError),
}
