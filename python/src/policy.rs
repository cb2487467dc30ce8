//! `ScriptedPolicy`: the scripted baselines of `activepose_baselines` (fixed, random moves,
//! the rule-based formation, the one-step oracle), and `LearnedPolicy`: a trained camera
//! policy (`activepose_train::policy::LearnedPolicy`), each acting on an `Env`.

use std::path::PathBuf;

use activepose_baselines::{Fixed, OneStepOracle, Policy, RandomMoves, RuleBasedFormation};
use activepose_train::policy::{ActionChoice, LearnedPolicy};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::env::PyEnv;
use crate::errors::{ConfigError, PolicyError, env_err, to_json};

/// The names `ScriptedPolicy` knows, as the eval configs spell the methods.
pub const POLICIES: [&str; 4] = ["fixed", "random", "rule_based", "oracle"];

/// A scripted camera policy (Rust: `activepose_baselines`): `fixed` (never moves), `random`
/// (uniform choices, seeded by `reset`), `rule_based` (spreads the cameras around the team's
/// estimate of the target at `radius_m` and `height_m`) or `oracle` (one-step lookahead over
/// `samples` joint actions with ground-truth access: an upper reference, not a method).
///
/// `ScriptedPolicy(name, *, radius_m=2.5, height_m=2.5, samples=16)`.
#[pyclass(module = "activepose._activepose", name = "ScriptedPolicy")]
pub struct PyScriptedPolicy {
    inner: Box<dyn Policy + Send + Sync>,
}

#[pymethods]
impl PyScriptedPolicy {
    #[new]
    #[pyo3(signature = (name, *, radius_m=2.5, height_m=2.5, samples=16))]
    fn new(name: &str, radius_m: f32, height_m: f32, samples: usize) -> PyResult<Self> {
        let out_of_range = |field: &str, value: String, allowed: &str| {
            ConfigError::new_err(format!(
                "scripted policy `{name}`: `{field}` = {value} is outside the allowed range {allowed}"
            ))
        };
        for (field, value) in [("radius_m", radius_m), ("height_m", height_m)] {
            if name == "rule_based" && !(value.is_finite() && value > 0.0) {
                return Err(out_of_range(field, value.to_string(), "> 0 (metres)"));
            }
        }
        if name == "oracle" && samples == 0 {
            return Err(out_of_range("samples", samples.to_string(), ">= 1"));
        }
        let inner: Box<dyn Policy + Send + Sync> = match name {
            "fixed" => Box::new(Fixed),
            "random" => Box::new(RandomMoves::default()),
            "rule_based" => Box::new(RuleBasedFormation { radius_m, height_m }),
            "oracle" => Box::new(OneStepOracle::new(samples)),
            other => {
                return Err(ConfigError::new_err(format!(
                    "unknown scripted policy `{other}`; known: {}",
                    POLICIES.join(", ")
                )));
            }
        };
        Ok(Self { inner })
    }

    /// The policy's name (`fixed`, `random`, `rule_based`, `oracle`).
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_owned()
    }

    /// Starts an episode (the random policy and the oracle reseed here).
    fn reset(&mut self, seed: u64) {
        self.inner.reset(seed);
    }

    /// `(agents, components)` int64: every camera's action for `env`'s current step.
    ///
    /// Raises `NeedsResetError` when `env` has no running episode.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        env: PyRef<'py, PyEnv>,
    ) -> PyResult<Bound<'py, PyArray2<i64>>> {
        act_on(py, self.inner.as_mut(), &env)
    }

    fn __repr__(&self) -> String {
        format!("ScriptedPolicy({:?})", self.inner.name())
    }
}

/// The actions of `policy` for `env`'s current step, `(agents, components)` int64.
fn act_on<'py>(
    py: Python<'py>,
    policy: &mut (dyn Policy + Send),
    env: &PyEnv,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    if env.inner.agents().is_empty() {
        return Err(env_err(activepose_env::EnvError::NeedsReset));
    }
    let (world_env, observations) = (&env.inner, &env.last_observations);
    let actions = py.detach(|| policy.act(world_env, observations));
    let (agents, components) = (actions.len(), actions.first().map_or(0, Vec::len));
    let flat: Vec<i64> = actions.into_iter().flatten().map(|c| c as i64).collect();
    Ok(Array2::from_shape_vec((agents, components), flat)
        .expect("one action per agent")
        .into_pyarray(py))
}

/// A trained camera policy (Rust: `activepose_train::policy::LearnedPolicy`), the one network
/// every camera of a team shares, with each camera's LSTM state carried from step to step.
///
/// `LearnedPolicy(path, *, greedy=True, name=None)`: `path` is a checkpoint folder
/// (`results/train/NAME/checkpoint`) or a run folder (its newest whole checkpoint); `greedy`
/// picks each component's most likely choice (evaluation's default), otherwise samples, seeded
/// by `reset`. Raises `PolicyError` when there is no whole checkpoint there.
#[pyclass(module = "activepose._activepose", name = "LearnedPolicy")]
pub struct PyLearnedPolicy {
    inner: LearnedPolicy,
    path: PathBuf,
}

#[pymethods]
impl PyLearnedPolicy {
    #[new]
    #[pyo3(signature = (path, *, greedy=true, name=None))]
    fn new(path: PathBuf, greedy: bool, name: Option<String>) -> PyResult<Self> {
        let choice = if greedy { ActionChoice::Greedy } else { ActionChoice::Sampled };
        let name = name.unwrap_or_else(|| path.display().to_string());
        let inner = LearnedPolicy::load(&path, &name, choice)
            .map_err(|e| PolicyError::new_err(format!("{}: {e}", path.display())))?;
        Ok(Self { inner, path })
    }

    /// The policy's name in tables (its path unless given).
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_owned()
    }

    /// The env version the policy was trained in (`crowd_pose_v6`, ...): it flies only there.
    #[getter]
    fn env_version(&self) -> &'static str {
        self.inner.info().env.version.id()
    }

    /// What the checkpoint records besides the parameters (the network's sizes, the env
    /// settings of training, the scene, iterations and env steps) as JSON.
    fn info_json(&self) -> PyResult<String> {
        to_json(self.inner.info(), "policy info")
    }

    /// Starts an episode: clears every camera's LSTM state, and reseeds the sampling.
    fn reset(&mut self, seed: u64) {
        self.inner.reset(seed);
    }

    /// `(agents, components)` int64: every camera's action for `env`'s current step, from its
    /// latest observations (the LSTM states move on one step).
    ///
    /// Raises `NeedsResetError` when `env` has no running episode, `PolicyError` when the
    /// policy does not fit `env` (another env version, observation or team size).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        env: PyRef<'py, PyEnv>,
    ) -> PyResult<Bound<'py, PyArray2<i64>>> {
        self.inner
            .check_fits(&env.inner)
            .map_err(|e| PolicyError::new_err(format!("{}: {e}", self.path.display())))?;
        act_on(py, &mut self.inner, &env)
    }

    fn __repr__(&self) -> String {
        format!("LearnedPolicy({:?})", self.path.display().to_string())
    }
}
