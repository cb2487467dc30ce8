//! Errors of the environment.

use thiserror::Error;

/// What went wrong with an environment call.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EnvError {
    /// An action that does not fit the action space (checked once, by
    /// `activepose_sim::drone::ActionSpace::check`).
    #[error(transparent)]
    Action(#[from] activepose_sim::actions::ActionError),
    /// The wrong number of instances, or buffers or a snapshot of the wrong size.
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
