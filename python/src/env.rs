//! `Env`: one `CrowdPoseEnv`, and `StepResult`: what its `reset` and `step` return, as fresh
//! numpy arrays (never a buffer that a later call overwrites).

use std::sync::Arc;

use activepose_env::observation::{self, observation_len, state_len};
use activepose_env::{CrowdPoseEnv, EnvConfig, EnvError, Restored, Step, StepInfo};
use activepose_sim::actions::ActionError;
use activepose_sim::scene::Scene;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;

use crate::errors::{env_err, parse_json, sim_err, to_json};

/// The names of the shaped reward's terms, in the order of `StepResult.shaped`'s columns.
pub const SHAPED_TERMS: [&str; 8] =
    ["centring", "distance", "obstruction", "iot", "collision", "height", "out_of_box", "total"];

/// `(K, R, t)` of every camera (see `Env.cameras`).
type CameraArrays<'py> =
    (Bound<'py, PyArray3<f32>>, Bound<'py, PyArray3<f32>>, Bound<'py, PyArray2<f32>>);

/// A scene by built-in name or TOML path.
pub fn load_scene(scene: &str) -> PyResult<Arc<Scene>> {
    Scene::by_name_or_path(scene).map(Arc::new).map_err(sim_err)
}

/// Marks a negative action component: out of every range, so the env's own checks (in their
/// own order) report it, and [`negative_message`] puts the value given back in the message.
const NEGATIVE: usize = usize::MAX;

/// Python's integers as the env's indices; negatives become [`NEGATIVE`].
pub fn to_indices(values: impl IntoIterator<Item = i64>) -> Vec<usize> {
    values.into_iter().map(|v| usize::try_from(v).unwrap_or(NEGATIVE)).collect()
}

/// The env's error, with a negative component's value written as given (the Rust env holds
/// indices, which cannot be negative, but its message format is kept).
pub fn negative_message(error: EnvError, given: impl Fn(usize, usize) -> Option<i64>) -> PyErr {
    if let EnvError::Action(ActionError::OutOfRange { agent, component, got: NEGATIVE, allowed }) =
        error
        && let Some(value) = given(agent, component)
    {
        return crate::errors::ActionOutOfRangeError::new_err(format!(
            "agent {agent}: action component {component} = {value} is outside 0..{allowed}"
        ));
    }
    env_err(error)
}

/// What `Env.reset` and `Env.step` return: every agent's outputs as fresh numpy arrays (rows
/// in agent order) and the team's scalars. `reset` gives zero rewards and false flags.
#[pyclass(module = "activepose._activepose", frozen, get_all)]
pub struct StepResult {
    /// `(agents, observation_len)` float32, each row in `[-2, 2]`.
    pub observations: Py<PyArray2<f32>>,
    /// `(agents,)` float32: the reward each agent receives (CTCR, team or shaped).
    pub rewards: Py<PyArray1<f32>>,
    /// The episode ended inside the task (the target was lost too long); true for every agent.
    pub terminated: bool,
    /// The episode was cut at `max_episode_steps`; true for every agent.
    pub truncated: bool,
    /// `(agents, components, 3)` bool: which choice of each action component is safe.
    pub action_masks: Py<PyArray3<bool>>,
    /// The team reward `r(N)`.
    pub team_reward: f64,
    /// `(agents,)` float64: each camera's CTCR, `n * phi`.
    pub ctcr: Py<PyArray1<f64>>,
    /// The target's MPJPE over reconstructed joints, mm; `None` when every joint is lost.
    pub mpjpe_mm: Option<f32>,
    /// Lost joints of the target (of 14).
    pub lost_joints: usize,
    /// Smallest camera-to-person distance, metres.
    pub min_camera_human_distance_m: f32,
    /// `(agents, 8)` float32: each camera's shaped reward by term (`SHAPED_TERMS` order).
    pub shaped: Py<PyArray2<f32>>,
    /// `(14, 3)` float32: the team's estimate of the target's joints, metres, NaN rows for
    /// lost joints; `None` after `reset` (nothing has been triangulated yet).
    pub target_estimate: Option<Py<PyArray2<f32>>>,
    /// `(14, 3)` float32: the target's true joints, metres.
    pub target_truth: Py<PyArray2<f32>>,
}

fn joints_array<'py>(py: Python<'py>, joints: impl Iterator<Item = [f32; 3]>) -> Py<PyArray2<f32>> {
    let flat: Vec<f32> = joints.flatten().collect();
    let rows = flat.len() / 3;
    Array2::from_shape_vec((rows, 3), flat)
        .expect("three values per joint")
        .into_pyarray(py)
        .unbind()
}

/// Builds a [`StepResult`] from the env's outputs: a reset's (`step` `None`) or a step's.
fn step_result(
    py: Python<'_>,
    env: &CrowdPoseEnv,
    observations: &[Vec<f32>],
    infos: &StepInfo,
    step: Option<&Step>,
) -> StepResult {
    let agents = observations.len();
    let components = env.config().world.action_space.nvec().len();
    let len = observation_len(env.config().max_cameras);
    let flat: Vec<f32> = observations.iter().flatten().copied().collect();
    let masks: Vec<bool> = infos.action_masks.iter().flatten().copied().collect();
    let shaped: Vec<f32> = infos
        .shaped
        .iter()
        .flat_map(|s| {
            [
                s.centring,
                s.distance,
                s.obstruction,
                s.iot,
                s.collision,
                s.height,
                s.out_of_box,
                s.total,
            ]
        })
        .collect();
    let report = &infos.report;
    let rewards = step.map_or_else(|| vec![0.0; agents], |s| s.rewards.clone());
    let truth: Vec<[f32; 3]> = match step {
        Some(_) => report.target_truth.iter().map(|j| j.to_array()).collect(),
        None => env.world().crowd().people()[0].pose.joints.iter().map(|j| j.to_array()).collect(),
    };
    StepResult {
        observations: Array2::from_shape_vec((agents, len), flat)
            .expect("one observation per agent")
            .into_pyarray(py)
            .unbind(),
        rewards: Array1::from_vec(rewards).into_pyarray(py).unbind(),
        terminated: step.is_some_and(|s| s.terminations[0]),
        truncated: step.is_some_and(|s| s.truncations[0]),
        action_masks: Array3::from_shape_vec((agents, components, 3), masks)
            .expect("3 choices per component")
            .into_pyarray(py)
            .unbind(),
        team_reward: report.team_reward,
        ctcr: Array1::from_vec(report.ctcr.clone()).into_pyarray(py).unbind(),
        mpjpe_mm: report.target_mpjpe_mm(),
        lost_joints: report.lost_joints(),
        min_camera_human_distance_m: report.min_camera_human_distance_m,
        shaped: Array2::from_shape_vec((agents, SHAPED_TERMS.len()), shaped)
            .expect("8 terms per agent")
            .into_pyarray(py)
            .unbind(),
        target_estimate: step.map(|_| {
            joints_array(
                py,
                report.target_estimate.iter().map(|j| j.map_or([f32::NAN; 3], |j| j.to_array())),
            )
        }),
        target_truth: joints_array(py, truth.into_iter()),
    }
}

/// One `crowd_pose_v6` environment (Rust: `activepose_env::CrowdPoseEnv`): the engine behind
/// `activepose.parallel_env` and the single-agent Gymnasium env.
///
/// `Env(scene, config_json, seed)`: `scene` is a built-in name or a TOML path, `config_json`
/// an `EnvConfig` as JSON (fields left out take the paper's values), `seed` seeds the world
/// and the env's stream of episode seeds.
#[pyclass(module = "activepose._activepose", name = "Env")]
pub struct PyEnv {
    pub(crate) inner: CrowdPoseEnv,
    /// What the last reset or step observed (scripted policies are handed these).
    pub(crate) last_observations: Vec<Vec<f32>>,
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (scene, config_json, seed))]
    fn new(scene: &str, config_json: &str, seed: u64) -> PyResult<Self> {
        let config: EnvConfig = parse_json(config_json, "env config")?;
        let scene = load_scene(scene)?;
        Ok(Self {
            inner: CrowdPoseEnv::new(scene, config, seed).map_err(env_err)?,
            last_observations: Vec::new(),
        })
    }

    /// The environment id, `crowd_pose_v6`.
    #[getter]
    fn id(&self) -> &'static str {
        self.inner.id()
    }

    /// Number of agents (cameras).
    #[getter]
    fn num_agents(&self) -> usize {
        self.inner.possible_agents().len()
    }

    /// Length of one agent's observation.
    #[getter]
    fn observation_len(&self) -> usize {
        observation_len(self.inner.config().max_cameras)
    }

    /// Length of the centralised critic's state.
    #[getter]
    fn state_len(&self) -> usize {
        let config = self.inner.config();
        state_len(config.max_cameras, config.world.action_space.nvec().len())
    }

    /// Largest magnitude of an observation or state value (the Box spaces' bound).
    #[getter]
    fn bound(&self) -> f32 {
        observation::BOUND
    }

    /// Choices per action component (`[3, 3, 3]`, or `[3, 3, 3, 3, 3]` for the full space).
    #[getter]
    fn nvec(&self) -> Vec<usize> {
        self.inner.config().world.action_space.nvec().to_vec()
    }

    /// Whether an episode is running (false before the first reset and after the end).
    #[getter]
    fn running(&self) -> bool {
        !self.inner.agents().is_empty()
    }

    /// Steps taken in the running (or just finished) episode.
    #[getter]
    fn steps(&self) -> usize {
        self.inner.world().steps()
    }

    /// Name of the scene.
    #[getter]
    fn scene(&self) -> String {
        self.inner.world().scene().config.name.clone()
    }

    /// The resolved config as JSON (every field, defaults filled in).
    fn config_json(&self) -> PyResult<String> {
        to_json(self.inner.config(), "env config")
    }

    /// Starts an episode: `seed` reseeds, `None` continues the env's own seed stream;
    /// `options_json` is a `ResetOptions` as JSON (`humans`, `placement`) for this episode.
    ///
    /// Raises `SimError` for a crowd size outside 1..=7, `ConfigError` for options that do
    /// not parse.
    #[pyo3(signature = (seed=None, options_json=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: Option<u64>,
        options_json: Option<&str>,
    ) -> PyResult<StepResult> {
        let options: Option<activepose_env::ResetOptions> =
            options_json.map(|t| parse_json(t, "reset options")).transpose()?;
        let inner = &mut self.inner;
        let (observations, infos) =
            py.detach(|| inner.reset(seed, options.as_ref())).map_err(env_err)?;
        let result = step_result(py, &self.inner, &observations, &infos, None);
        self.last_observations = observations;
        Ok(result)
    }

    /// Advances every agent: `actions` holds one sequence of component indices per agent
    /// (lists or numpy rows).
    ///
    /// Raises `NeedsResetError` outside an episode, `WrongShapeError` and
    /// `ActionOutOfRangeError` for bad actions, with the Rust messages.
    fn step(&mut self, py: Python<'_>, actions: Vec<Vec<i64>>) -> PyResult<StepResult> {
        let indices: Vec<Vec<usize>> =
            actions.iter().map(|a| to_indices(a.iter().copied())).collect();
        let inner = &mut self.inner;
        let step = py.detach(|| inner.step(&indices)).map_err(|e| {
            negative_message(e, |agent, component| {
                actions.get(agent).and_then(|a| a.get(component)).copied()
            })
        })?;
        let result = step_result(py, &self.inner, &step.observations, &step.infos, Some(&step));
        self.last_observations = step.observations;
        Ok(result)
    }

    /// `(state_len,)` float32: the centralised critic's state (every camera's true features,
    /// the last actions, every person's true centre), fresh on every call.
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        self.inner.state().into_pyarray(py)
    }

    /// `(components, 3)` bool: the action mask of `agent` (as in the step's `action_masks`).
    ///
    /// Raises `WrongShapeError` for an agent that does not exist.
    fn action_mask<'py>(
        &self,
        py: Python<'py>,
        agent: usize,
    ) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let agents = self.num_agents();
        let mask = self.inner.action_mask(agent).ok_or_else(|| {
            env_err(EnvError::WrongShape {
                what: "agents".into(),
                got: agent.saturating_add(1),
                expected: agents,
            })
        })?;
        let components = mask.len() / 3;
        Ok(Array2::from_shape_vec((components, 3), mask)
            .expect("3 choices per component")
            .into_pyarray(py))
    }

    /// What the env applies for `agent`'s `action` when `action_masking` is on: masked
    /// choices rest, then moving components rest until the move is safe.
    ///
    /// Raises `WrongShapeError` and `ActionOutOfRangeError` like `step`.
    fn masked_action(&self, agent: usize, action: Vec<i64>) -> PyResult<Vec<usize>> {
        self.inner
            .masked_action(agent, &to_indices(action.iter().copied()))
            .map_err(|e| negative_message(e, |_, component| action.get(component).copied()))
    }

    /// `(people, 14, 3)` float32: every person's true joints now, metres (person 0 is the
    /// target).
    fn people<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f32>> {
        let people = self.inner.world().crowd().people();
        let flat: Vec<f32> =
            people.iter().flat_map(|p| p.pose.joints.iter().flat_map(|j| j.to_array())).collect();
        let joints = activepose_pose::skeleton::JOINT_COUNT;
        Array3::from_shape_vec((people.len(), joints, 3), flat)
            .expect("14 joints per person")
            .into_pyarray(py)
    }

    /// Every camera now as `(K, R, t)`: `(cameras, 3, 3)` intrinsics in pixels, and the
    /// `camera_from_world` rotation `(cameras, 3, 3)` and translation `(cameras, 3)` in
    /// metres, float32 (`x_cam = R x_world + t`, as in recordings).
    fn cameras<'py>(&self, py: Python<'py>) -> CameraArrays<'py> {
        let drones = self.inner.world().drones();
        let n = drones.len();
        let (mut k, mut r, mut t) = (Vec::new(), Vec::new(), Vec::new());
        for drone in drones {
            let camera = drone.camera();
            // glam is column-major: the transpose's columns are the matrix's rows.
            k.extend(camera.intrinsics.image_from_camera().transpose().to_cols_array());
            r.extend(camera.camera_from_world.rotation.transpose().to_cols_array());
            t.extend(camera.camera_from_world.translation.to_array());
        }
        (
            Array3::from_shape_vec((n, 3, 3), k).expect("3x3").into_pyarray(py),
            Array3::from_shape_vec((n, 3, 3), r).expect("3x3").into_pyarray(py),
            Array2::from_shape_vec((n, 3), t).expect("3").into_pyarray(py),
        )
    }

    /// The env's state as JSON (an `EnvSnapshot`: the episode's seed and start settings, the
    /// actions applied since, the seed stream), for checkpoints.
    fn snapshot_json(&self) -> PyResult<String> {
        to_json(&self.inner.snapshot(), "env snapshot")
    }

    /// Puts the env back in the state of `snapshot_json` (by replaying the episode) and
    /// returns what it had last returned: the last step's or reset's result, or `None` when
    /// no episode had started.
    ///
    /// Raises `ConfigError` for JSON that is not a snapshot, `WrongShapeError`,
    /// `ActionOutOfRangeError` or `SimError` for a snapshot of another env.
    fn restore_json(
        &mut self,
        py: Python<'_>,
        snapshot_json: &str,
    ) -> PyResult<Option<StepResult>> {
        let snapshot: activepose_env::EnvSnapshot = parse_json(snapshot_json, "env snapshot")?;
        let inner = &mut self.inner;
        let restored = py.detach(|| inner.restore(&snapshot)).map_err(env_err)?;
        Ok(match restored {
            Restored::NotStarted => {
                self.last_observations.clear();
                None
            }
            Restored::Reset { observations, infos } => {
                let result = step_result(py, &self.inner, &observations, &infos, None);
                self.last_observations = observations;
                Some(result)
            }
            Restored::Stepped(step) => {
                let result =
                    step_result(py, &self.inner, &step.observations, &step.infos, Some(&*step));
                self.last_observations = step.observations;
                Some(result)
            }
        })
    }

    fn __repr__(&self) -> String {
        let config = self.inner.config();
        format!(
            "Env({}, scene={:?}, cameras={}, humans={}, reward={:?})",
            self.inner.id(),
            self.inner.world().scene().config.name,
            config.world.cameras,
            config.world.humans,
            config.reward
        )
    }
}
