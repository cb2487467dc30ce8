//! The Python exceptions, one per Rust error type (and variant, for the environment's), each
//! raised with the Rust error's own message (`Display`), so Python users read what Rust users
//! read.

use pyo3::PyErr;
use pyo3::create_exception;
use pyo3::exceptions::PyException;

create_exception!(
    activepose,
    ActivePoseError,
    PyException,
    "Base class of every error activepose raises."
);
create_exception!(
    activepose,
    EnvError,
    ActivePoseError,
    "An environment call failed (Rust: `activepose_env::EnvError`)."
);
create_exception!(
    activepose,
    ActionOutOfRangeError,
    EnvError,
    "An action component outside its range (`ActionError::OutOfRange`)."
);
create_exception!(
    activepose,
    WrongShapeError,
    EnvError,
    "The wrong number of actions, components, agents or buffer elements (`ActionError::WrongShape`, `EnvError::WrongShape`)."
);
create_exception!(
    activepose,
    NeedsResetError,
    EnvError,
    "`step` before `reset`, or after the episode ended (`EnvError::NeedsReset`)."
);
create_exception!(
    activepose,
    SimError,
    ActivePoseError,
    "A scene or config value the simulator rejects, or an unknown scene (Rust: `activepose_sim::SimError`, also when an environment call wraps it)."
);
create_exception!(
    activepose,
    PoseError,
    ActivePoseError,
    "Bad input to a metric or triangulation (Rust: `activepose_pose::PoseError`)."
);
create_exception!(
    activepose,
    EvalError,
    ActivePoseError,
    "A sweep that cannot run (Rust: `activepose_eval::EvalError`)."
);
create_exception!(
    activepose,
    PolicyError,
    ActivePoseError,
    "A learned policy that cannot be loaded (no whole checkpoint there, a torn one) or does not fit an environment (another env version, observation or team size) (Rust: `activepose_train::TrainError`)."
);
create_exception!(
    activepose,
    TrainError,
    ActivePoseError,
    "A training run that cannot start or go on: a bad config, a folder that already holds a run, a torn checkpoint, a non-finite loss (Rust: `activepose_train::TrainError`)."
);
create_exception!(
    activepose,
    ConfigError,
    ActivePoseError,
    "A config or option that does not parse: an unknown field or name, a value of the wrong type."
);

/// The Python exception for an environment error, with the same message.
pub fn env_err(error: activepose_env::EnvError) -> PyErr {
    use activepose_env::EnvError as E;
    let message = error.to_string();
    match error {
        E::Action(activepose_sim::actions::ActionError::OutOfRange { .. }) => {
            ActionOutOfRangeError::new_err(message)
        }
        E::Action(activepose_sim::actions::ActionError::WrongShape { .. })
        | E::WrongShape { .. } => WrongShapeError::new_err(message),
        E::NeedsReset => NeedsResetError::new_err(message),
        E::Sim(_) => SimError::new_err(message),
    }
}

/// The Python exception for a simulator error, with the same message.
pub fn sim_err(error: activepose_sim::SimError) -> PyErr {
    SimError::new_err(error.to_string())
}

/// The Python exception for a pose error, with the same message.
pub fn pose_err(error: activepose_pose::PoseError) -> PyErr {
    PoseError::new_err(error.to_string())
}

/// The Python exception for a sweep error, with the same message (the environment's and the
/// simulator's errors keep their own classes).
pub fn eval_err(error: activepose_eval::EvalError) -> PyErr {
    use activepose_eval::EvalError as E;
    match error {
        E::Env(e) => env_err(e),
        E::Sim(e) => sim_err(e),
        other => EvalError::new_err(other.to_string()),
    }
}

/// Parses JSON text into `T` (a config); errors name the path of the bad field, e.g.
/// `env config: world.cameras: invalid type: string "3", expected usize at line 1 column 25`.
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> Result<T, PyErr> {
    let mut deserializer = serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(&mut deserializer)
        .map_err(|e| ConfigError::new_err(format!("{what}: {e}")))
}

/// Serialises `value` to JSON (state that Python hands back later, or reads as dicts).
pub fn to_json<T: serde::Serialize>(value: &T, what: &str) -> Result<String, PyErr> {
    serde_json::to_string(value).map_err(|e| ActivePoseError::new_err(format!("{what}: {e}")))
}
