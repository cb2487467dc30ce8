//! `activepose._activepose`, the native module of the `activepose` Python package: the
//! `crowd_pose_v6` environment (`Env`), its vector env (`VecEnv`, numpy buffers written in
//! place), the scripted baselines, the pose metrics, evaluation sweeps and the Rust errors as
//! Python exceptions with the same messages. The Python package (`python/pkg/activepose`)
//! builds the PettingZoo, Gymnasium and RLlib views on top; `_activepose.pyi` documents
//! every name for type checkers.
//!
//! Built by maturin (`pip install ./python`); never part of the root cargo workspace.

mod env;
mod errors;
mod eval;
mod metrics;
mod policy;
mod recording;
mod train;
mod vector;

use std::time::Instant;

use activepose_env::vector::VecEnv;
use activepose_env::{CrowdPoseEnv, EnvConfig, Space};
use activepose_sim::scene::Scene;
use pyo3::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::env::load_scene;
use crate::errors::{ActivePoseError, env_err, parse_json, to_json};

/// The built-in scene names (`blank`, `school_gym`, `urban_street`, `wilderness`).
#[pyfunction]
fn builtin_scenes() -> Vec<String> {
    Scene::builtin_names().map(str::to_owned).collect()
}

/// The default `EnvConfig` (the paper's settings) as JSON: every field, with its value.
#[pyfunction]
fn default_env_config_json() -> PyResult<String> {
    to_json(&EnvConfig::default(), "env config")
}

/// Runs the environment conformance checks of `activepose_env::conformance` (the API
/// contract every build must keep) on envs of `config_json` in `scene`, for up to `steps`
/// steps.
///
/// Raises `ActivePoseError` with what to fix when a check fails, `ConfigError`, `SimError`
/// for a config that does not build.
#[pyfunction]
#[pyo3(signature = (scene, config_json, steps=50))]
fn conformance_check(py: Python<'_>, scene: &str, config_json: &str, steps: usize) -> PyResult<()> {
    let config: EnvConfig = parse_json(config_json, "env config")?;
    let scene = load_scene(scene)?;
    // Build once here so a bad config is an error, not a panic inside the checks.
    CrowdPoseEnv::new(scene.clone(), config.clone(), 0).map_err(env_err)?;
    py.detach(|| {
        activepose_env::conformance::check(
            || CrowdPoseEnv::new(scene.clone(), config.clone(), 0).expect("built above"),
            steps,
        )
    })
    .map_err(|e| ActivePoseError::new_err(e.to_string()))
}

fn random_actions(rng: &mut ChaCha8Rng, nvec: &[usize], count: usize) -> Vec<usize> {
    (0..count)
        .flat_map(|_| nvec.iter().map(|&n| rng.random_range(0..n)).collect::<Vec<_>>())
        .collect()
}

/// Env steps per second of one `CrowdPoseEnv` in a Rust loop (no Python in the loop, the
/// GIL released, one thread), uniformly random actions, resetting when an episode ends:
/// the ceiling for the bindings. Runs `steps` steps after 50 warm-up steps.
///
/// Raises like `Env(...)` for a config that does not build.
#[pyfunction]
#[pyo3(signature = (scene, config_json, steps=5000, seed=0))]
fn bench_rust_env(
    py: Python<'_>,
    scene: &str,
    config_json: &str,
    steps: usize,
    seed: u64,
) -> PyResult<f64> {
    let config: EnvConfig = parse_json(config_json, "env config")?;
    let scene = load_scene(scene)?;
    let mut env = CrowdPoseEnv::new(scene, config, seed).map_err(env_err)?;
    let Space::MultiDiscrete { nvec } = env.action_space(0) else {
        unreachable!("crowd_pose_v6 acts in a MultiDiscrete space");
    };
    let agents = env.possible_agents().len();
    py.detach(|| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        env.reset(Some(seed), None)?;
        let mut run = |n: usize| -> Result<(), activepose_env::EnvError> {
            for _ in 0..n {
                let flat = random_actions(&mut rng, &nvec, agents);
                let actions: Vec<Vec<usize>> =
                    flat.chunks(nvec.len()).map(<[usize]>::to_vec).collect();
                let step = env.step(&actions)?;
                if step.terminations[0] || step.truncations[0] {
                    env.reset(None, None)?;
                }
            }
            Ok(())
        };
        run(50)?;
        let start = Instant::now();
        run(steps)?;
        Ok(steps as f64 / start.elapsed().as_secs_f64())
    })
    .map_err(env_err)
}

/// Env steps per second (instances x steps / time) of a Rust `VecEnv` of `instances` in a
/// Rust loop (random actions, its own buffers, the GIL released), on `threads` threads
/// (default: rayon's global pool). Runs `steps` batched steps after 5 warm-up steps.
///
/// Raises like `VecEnv(...)` for a config that does not build.
#[pyfunction]
#[pyo3(signature = (scene, config_json, instances, steps=200, threads=None, seed=0))]
fn bench_rust_vec_env(
    py: Python<'_>,
    scene: &str,
    config_json: &str,
    instances: usize,
    steps: usize,
    threads: Option<usize>,
    seed: u64,
) -> PyResult<f64> {
    let config: EnvConfig = parse_json(config_json, "env config")?;
    let scene = load_scene(scene)?;
    let nvec = config.world.action_space.nvec().to_vec();
    let mut envs = VecEnv::new(scene, &config, instances, false).map_err(env_err)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    py.detach(|| {
        pool.install(|| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut buffers = envs.buffers();
            envs.reset(seed, &mut buffers)?;
            let count = envs.instances() * envs.agents();
            let mut run = |n: usize| -> Result<(), activepose_env::EnvError> {
                for _ in 0..n {
                    let actions = random_actions(&mut rng, &nvec, count);
                    envs.step(&actions, &mut buffers)?;
                }
                Ok(())
            };
            run(5)?;
            let start = Instant::now();
            run(steps)?;
            Ok((instances * steps) as f64 / start.elapsed().as_secs_f64())
        })
    })
    .map_err(env_err)
}

/// The native module.
#[pymodule]
fn _activepose(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ENV_ID", activepose_env::ENV_ID)?;
    m.add("OBSERVATION_BOUND", activepose_env::observation::BOUND)?;
    m.add("SHAPED_TERMS", env::SHAPED_TERMS.to_vec())?;
    m.add("SCRIPTED_POLICIES", policy::POLICIES.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<env::PyEnv>()?;
    m.add_class::<env::StepResult>()?;
    m.add_class::<vector::PyVecEnv>()?;
    m.add_class::<vector::VecBuffers>()?;
    m.add_class::<policy::PyScriptedPolicy>()?;
    m.add_class::<policy::PyLearnedPolicy>()?;
    m.add_class::<metrics::PyMetricAccumulator>()?;
    m.add_class::<eval::PyEvalResult>()?;
    m.add_function(wrap_pyfunction!(builtin_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(default_env_config_json, m)?)?;
    m.add_function(wrap_pyfunction!(conformance_check, m)?)?;
    m.add_function(wrap_pyfunction!(bench_rust_env, m)?)?;
    m.add_function(wrap_pyfunction!(bench_rust_vec_env, m)?)?;
    m.add_function(wrap_pyfunction!(metrics::frame_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(eval::evaluate_json, m)?)?;
    m.add_function(wrap_pyfunction!(eval::evaluate_toml, m)?)?;
    m.add_function(wrap_pyfunction!(train::train, m)?)?;
    m.add_function(wrap_pyfunction!(recording::read_recording, m)?)?;
    m.add("ActivePoseError", py.get_type::<errors::ActivePoseError>())?;
    m.add("EnvError", py.get_type::<errors::EnvError>())?;
    m.add("ActionOutOfRangeError", py.get_type::<errors::ActionOutOfRangeError>())?;
    m.add("WrongShapeError", py.get_type::<errors::WrongShapeError>())?;
    m.add("NeedsResetError", py.get_type::<errors::NeedsResetError>())?;
    m.add("SimError", py.get_type::<errors::SimError>())?;
    m.add("PoseError", py.get_type::<errors::PoseError>())?;
    m.add("EvalError", py.get_type::<errors::EvalError>())?;
    m.add("ConfigError", py.get_type::<errors::ConfigError>())?;
    m.add("PolicyError", py.get_type::<errors::PolicyError>())?;
    m.add("TrainError", py.get_type::<errors::TrainError>())?;
    Ok(())
}
