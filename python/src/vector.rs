//! `VecEnv`: many environments stepped in parallel by the Rust `VecEnv` (rayon), writing
//! straight into numpy arrays (`VecBuffers`): fresh ones per call by default, or arrays the
//! caller passes back in `out=` to be reused.

use activepose_env::EnvConfig;
use activepose_env::observation::{observation_len_of, state_len};
use activepose_env::vector::{VecBuffersMut, VecEnv, VecEnvSnapshot};
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyArray3, PyArray4, PyReadonlyArrayDyn};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

use crate::env::{load_scene, negative_message, to_indices};
use crate::errors::{WrongShapeError, env_err, parse_json, to_json};

/// The arrays a `VecEnv` writes, instance-major then agent-major (the Rust `VecBuffers`,
/// shaped). A `VecEnv` call given these in `out=` overwrites them in place; without `out=` it
/// returns new ones.
#[pyclass(module = "activepose._activepose", frozen, get_all)]
pub struct VecBuffers {
    /// `(instances, agents, observation_len)` float32.
    pub observations: Py<PyArray3<f32>>,
    /// `(instances, state_len)` float32: each instance's centralised-critic state.
    pub states: Py<PyArray2<f32>>,
    /// `(instances, agents)` float32 (0 on a reset).
    pub rewards: Py<PyArray2<f32>>,
    /// `(instances, agents)` bool.
    pub terminations: Py<PyArray2<bool>>,
    /// `(instances, agents)` bool.
    pub truncations: Py<PyArray2<bool>>,
    /// `(instances, agents, components, 3)` bool: which choices are safe.
    pub action_masks: Py<PyArray4<bool>>,
    /// `(instances, agents)` float32: the team reward (whatever the agents receive).
    pub team_rewards: Py<PyArray2<f32>>,
    /// `(instances,)` float32: the target's MPJPE, mm (NaN when every joint was lost).
    pub mpjpe_mm: Py<PyArray1<f32>>,
}

/// A batch of `crowd_pose_v6` environments (Rust: `activepose_env::vector::VecEnv`) with
/// Gymnasium's next-step auto-reset: an instance whose last step ended its episode is reset
/// by the next `step` (its actions ignored, reward 0, flags false).
///
/// `VecEnv(scene, config_json, instances, mix_humans=False, threads=None)`: instance `k` is
/// built with seed `k`; with `mix_humans` it holds `1 + k % 6` people. `threads` gives the
/// batch its own pool of that many threads (default: rayon's global pool, one thread per
/// core). Results never depend on the thread count.
#[pyclass(module = "activepose._activepose", name = "VecEnv")]
pub struct PyVecEnv {
    inner: VecEnv,
    pool: Option<rayon::ThreadPool>,
    observation_len: usize,
    state_len: usize,
    nvec: Vec<usize>,
}

impl PyVecEnv {
    fn zeroed(&self, py: Python<'_>) -> VecBuffers {
        let (n, a) = (self.inner.instances(), self.inner.agents());
        let k = self.nvec.len();
        let mpjpe = vec![f32::NAN; n].into_pyarray(py);
        VecBuffers {
            observations: PyArray3::zeros(py, [n, a, self.observation_len], false).unbind(),
            states: PyArray2::zeros(py, [n, self.state_len], false).unbind(),
            rewards: PyArray2::zeros(py, [n, a], false).unbind(),
            terminations: PyArray2::zeros(py, [n, a], false).unbind(),
            truncations: PyArray2::zeros(py, [n, a], false).unbind(),
            action_masks: PyArray4::zeros(py, [n, a, k, 3], false).unbind(),
            team_rewards: PyArray2::zeros(py, [n, a], false).unbind(),
            mpjpe_mm: mpjpe.unbind(),
        }
    }

    /// Runs `f` on the env with `out`'s arrays (new ones when `None`) lent as slices, the
    /// GIL released, in the batch's own pool when it has one.
    fn with_buffers(
        &mut self,
        py: Python<'_>,
        out: Option<Py<VecBuffers>>,
        f: impl FnOnce(&mut VecEnv, VecBuffersMut<'_>) -> Result<(), PyErr> + Send,
    ) -> PyResult<Py<VecBuffers>> {
        let out = match out {
            Some(out) => out,
            None => Py::new(py, self.zeroed(py))?,
        };
        {
            let buffers = out.get();
            let mut observations = buffers.observations.bind(py).try_readwrite()?;
            let mut states = buffers.states.bind(py).try_readwrite()?;
            let mut rewards = buffers.rewards.bind(py).try_readwrite()?;
            let mut terminations = buffers.terminations.bind(py).try_readwrite()?;
            let mut truncations = buffers.truncations.bind(py).try_readwrite()?;
            let mut action_masks = buffers.action_masks.bind(py).try_readwrite()?;
            let mut team_rewards = buffers.team_rewards.bind(py).try_readwrite()?;
            let mut mpjpe_mm = buffers.mpjpe_mm.bind(py).try_readwrite()?;
            let slices = VecBuffersMut {
                observations: observations.as_slice_mut()?,
                states: states.as_slice_mut()?,
                rewards: rewards.as_slice_mut()?,
                terminations: terminations.as_slice_mut()?,
                truncations: truncations.as_slice_mut()?,
                action_masks: Some(action_masks.as_slice_mut()?),
                team_rewards: team_rewards.as_slice_mut()?,
                mpjpe_mm: mpjpe_mm.as_slice_mut()?,
            };
            // One instance runs on the calling thread either way (rayon splits no work of
            // one item), so it skips the hand-off to the pool's thread, which costs about
            // 50-90 us per call on a 2-core VM.
            let pool = self.pool.as_ref().filter(|_| self.inner.instances() > 1);
            let inner = &mut self.inner;
            py.detach(move || match pool {
                Some(pool) => pool.install(|| f(inner, slices)),
                None => f(inner, slices),
            })?;
        }
        Ok(out)
    }
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (scene, config_json, instances, mix_humans=false, threads=None))]
    fn new(
        scene: &str,
        config_json: &str,
        instances: usize,
        mix_humans: bool,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let config: EnvConfig = parse_json(config_json, "env config")?;
        let scene = load_scene(scene)?;
        let pool = threads
            .map(|n| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .map_err(|e| PyRuntimeError::new_err(format!("thread pool of {n}: {e}")))
            })
            .transpose()?;
        let components = config.world.action_space.nvec().len();
        Ok(Self {
            observation_len: observation_len_of(&config),
            state_len: state_len(config.max_cameras, components),
            nvec: config.world.action_space.nvec().to_vec(),
            inner: VecEnv::new(scene, &config, instances, mix_humans).map_err(env_err)?,
            pool,
        })
    }

    /// Number of environments.
    #[getter]
    fn instances(&self) -> usize {
        self.inner.instances()
    }

    /// Agents (cameras) per environment.
    #[getter]
    fn agents(&self) -> usize {
        self.inner.agents()
    }

    /// Length of one agent's observation.
    #[getter]
    fn observation_len(&self) -> usize {
        self.observation_len
    }

    /// Length of one instance's state.
    #[getter]
    fn state_len(&self) -> usize {
        self.state_len
    }

    /// Choices per action component.
    #[getter]
    fn nvec(&self) -> Vec<usize> {
        self.nvec.clone()
    }

    /// New zeroed buffers of the right shapes (`mpjpe_mm` NaN), to pass as `out=`.
    fn buffers(&self, py: Python<'_>) -> VecBuffers {
        self.zeroed(py)
    }

    /// Resets every instance; instance `k` is seeded with `seed * 0x9E3779B9 + k` (mod
    /// 2**64). Writes into `out` when given, else into new buffers; returns them.
    ///
    /// Raises `WrongShapeError` for buffers of another batch, `SimError` for a crowd that
    /// cannot be placed.
    #[pyo3(signature = (seed, out=None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seed: u64,
        out: Option<Py<VecBuffers>>,
    ) -> PyResult<Py<VecBuffers>> {
        self.with_buffers(py, out, move |env, buffers| {
            env.reset_into(seed, buffers).map_err(env_err)
        })
    }

    /// Steps every instance. `actions`: int64, `(instances, agents, components)` or any
    /// shape with that many elements in that order. Every action is checked before any
    /// instance moves. Writes into `out` when given, else into new buffers; returns them.
    ///
    /// Raises `WrongShapeError` and `ActionOutOfRangeError` with the Rust messages.
    #[pyo3(signature = (actions, out=None))]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArrayDyn<'_, i64>,
        out: Option<Py<VecBuffers>>,
    ) -> PyResult<Py<VecBuffers>> {
        let (agents, components) = (self.inner.agents(), self.nvec.len());
        // Flat, one row per agent of every instance, or one block per instance: any other
        // shape is a mistake even when its size fits.
        let instances = self.inner.instances();
        let shape = actions.shape();
        let fits = match shape {
            [_] => true,
            [rows, cols] => *rows == instances * agents && *cols == components,
            [n, a, c] => *n == instances && *a == agents && *c == components,
            _ => false,
        };
        // A wrong count is the Rust check's to name; a right count in the wrong shape is ours.
        if !fits && actions.len() == instances * agents * components {
            return Err(WrongShapeError::new_err(format!(
                "actions: shape {shape:?}, expected [{instances}, {agents}, {components}], [{}, {components}] or flat",
                instances * agents
            )));
        }
        let given: Vec<i64> = match actions.as_slice() {
            Ok(slice) => slice.to_vec(),
            Err(_) => actions.as_array().iter().copied().collect(),
        };
        let indices = to_indices(given.iter().copied());
        self.with_buffers(py, out, move |env, buffers| {
            env.step_into(&indices, buffers).map_err(|e| {
                // The Rust check names the agent within its instance: find the first
                // negative component of that agent and component in any instance.
                negative_message(e, |agent, component| {
                    given
                        .chunks(components)
                        .enumerate()
                        .filter(|(i, _)| i % agents == agent)
                        .map(|(_, chunk)| chunk[component])
                        .find(|v| *v < 0)
                })
            })
        })
    }

    /// Every instance's snapshot as JSON (for checkpoints).
    fn snapshot_json(&self) -> PyResult<String> {
        to_json(&self.inner.snapshot(), "vector env snapshot")
    }

    /// Puts every instance back in the state of `snapshot_json` and writes what the last
    /// reset or step had written into `out` (new buffers when not given); returns them.
    ///
    /// Raises `ConfigError` for JSON that is not a snapshot, `WrongShapeError` for one of
    /// another batch.
    #[pyo3(signature = (snapshot_json, out=None))]
    fn restore_json(
        &mut self,
        py: Python<'_>,
        snapshot_json: &str,
        out: Option<Py<VecBuffers>>,
    ) -> PyResult<Py<VecBuffers>> {
        let snapshot: VecEnvSnapshot = parse_json(snapshot_json, "vector env snapshot")?;
        self.with_buffers(py, out, move |env, buffers| {
            env.restore(&snapshot, buffers).map_err(env_err)
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "VecEnv(instances={}, agents={}, threads={})",
            self.inner.instances(),
            self.inner.agents(),
            self.pool
                .as_ref()
                .map_or_else(|| "global".to_string(), |p| p.current_num_threads().to_string())
        )
    }
}
