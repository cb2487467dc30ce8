//! `train`: the Rust trainer (`activepose_train::run`) from Python, the GIL released while it
//! runs; every iteration's metrics row goes to an optional callback, and a Ctrl-C stops the
//! run after the iteration under way, checkpointed and resumable.

use std::ops::ControlFlow;
use std::path::PathBuf;

use activepose_train::config::TrainConfig;
use activepose_train::run::{RunOptions, train_until};
use activepose_train::trainer::IterationMetrics;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::env::load_scene;
use crate::errors::{ConfigError, TrainError, to_json};

/// Trains (or, with `resume`, continues) the run of the TOML config `config_text` into `out`,
/// as `activepose train --config ... --out OUT` does; returns the run's `summary.json` as JSON.
///
/// `iterations` stops after that many iterations of this call (checkpointed, resumable);
/// `seed` replaces the config's. `on_iteration(row)` is called after every iteration with its
/// metrics row as a dict (the columns of `metrics.csv`, as floats); an exception it raises, or a
/// Ctrl-C, stops the run after that iteration with a checkpoint, and is raised here.
///
/// Raises `TrainError` with the Rust message for a bad config, a folder that already holds a
/// run (without `resume`), a torn or mismatched checkpoint or a non-finite loss, `SimError`
/// for an unknown scene, `ConfigError` for `iterations=0`.
#[pyfunction]
#[pyo3(signature = (config_text, source_name, out, *, resume=false, iterations=None, seed=None, on_iteration=None))]
#[allow(clippy::too_many_arguments)]
pub fn train(
    py: Python<'_>,
    config_text: &str,
    source_name: &str,
    out: PathBuf,
    resume: bool,
    iterations: Option<u64>,
    seed: Option<u64>,
    on_iteration: Option<Py<PyAny>>,
) -> PyResult<String> {
    let train_err = |e: activepose_train::TrainError| TrainError::new_err(e.to_string());
    let mut config = TrainConfig::from_toml(config_text, source_name).map_err(train_err)?;
    if let Some(seed) = seed {
        config.seed = seed;
    }
    if iterations == Some(0) {
        return Err(ConfigError::new_err("iterations: 0 is outside the allowed range >= 1"));
    }
    let scene = load_scene(&config.scene)?;
    let options = RunOptions {
        command: format!("activepose.train({source_name:?}, {:?})", out.display().to_string()),
        out,
        resume,
        max_iterations: iterations,
    };
    let header: Vec<String> =
        IterationMetrics::csv_header().split(',').map(str::to_owned).collect();
    let mut stopped_by: Option<PyErr> = None;
    let result = py.detach(|| {
        train_until(config, scene, &options, |metrics| {
            Python::attach(|py| {
                let called = on_iteration.as_ref().map_or(Ok(()), |callback| {
                    let row = PyDict::new(py);
                    for (name, value) in header.iter().zip(metrics.csv_row().split(',')) {
                        row.set_item(name, value.parse::<f64>().unwrap_or(f64::NAN))?;
                    }
                    callback.call1(py, (row,)).map(drop)
                });
                match called.and_then(|()| py.check_signals()) {
                    Ok(()) => ControlFlow::Continue(()),
                    Err(error) => {
                        stopped_by = Some(error);
                        ControlFlow::Break(())
                    }
                }
            })
        })
    });
    let summary = result.map_err(train_err)?;
    if let Some(error) = stopped_by {
        return Err(error);
    }
    to_json(&summary, "run summary")
}
