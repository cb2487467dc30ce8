//! Evaluation sweeps (`activepose_eval::run_sweep`) from a config given as JSON or TOML, and
//! their tables and figures.

use std::path::PathBuf;

use activepose_eval::{
    EpisodeRow, EvalConfig, episodes_csv, histograms_csv, plots, pooled_behaviour, run_sweep,
    summarize, summary_csv, summary_markdown,
};
use activepose_train::policy::{ActionChoice, CheckpointLoader};
use pyo3::prelude::*;

use crate::errors::{EvalError, eval_err, parse_json, to_json};

/// The episodes of one sweep and its config (Rust: `Vec<activepose_eval::EpisodeRow>`), with
/// the tables `activepose eval` writes.
#[pyclass(module = "activepose._activepose", name = "EvalResult", frozen)]
pub struct PyEvalResult {
    config: EvalConfig,
    rows: Vec<EpisodeRow>,
}

fn sweep(py: Python<'_>, config: EvalConfig) -> PyResult<PyEvalResult> {
    // Learned methods load their checkpoints as `activepose eval` does (greedy actions).
    let loader = CheckpointLoader { choice: ActionChoice::Greedy };
    let rows = py.detach(|| run_sweep(&config, Some(&loader), |_| {})).map_err(eval_err)?;
    Ok(PyEvalResult { config, rows })
}

/// Runs the sweep of an `EvalConfig` given as JSON (rayon, every core; the GIL released).
/// Learned methods (`learned`, `learned_per_team`) load their checkpoints as `activepose eval`
/// does and act greedily: the same episodes, to the bit.
///
/// Raises `ConfigError` for JSON that does not parse, `EvalError` for a field out of range,
/// `SimError` for an unknown scene.
#[pyfunction]
pub fn evaluate_json(py: Python<'_>, config_json: &str) -> PyResult<PyEvalResult> {
    let config: EvalConfig = parse_json(config_json, "eval config")?;
    sweep(py, config)
}

/// Runs the sweep of an `EvalConfig` given as TOML text (the format of `configs/eval/`);
/// `source_name` names it in messages.
///
/// Raises `EvalError` for TOML that does not parse or a field out of range (the Rust
/// messages), `SimError` for an unknown scene.
#[pyfunction]
#[pyo3(signature = (text, source_name="eval config"))]
pub fn evaluate_toml(py: Python<'_>, text: &str, source_name: &str) -> PyResult<PyEvalResult> {
    let config = EvalConfig::from_toml(text, source_name).map_err(eval_err)?;
    sweep(py, config)
}

#[pymethods]
impl PyEvalResult {
    /// The resolved config as JSON.
    fn config_json(&self) -> PyResult<String> {
        to_json(&self.config, "eval config")
    }

    /// The episodes as JSON, one object per episode in the sweep's fixed order (NaN, e.g.
    /// the MPJPE of an episode that reconstructed nothing, is written as `null`).
    fn rows_json(&self) -> PyResult<String> {
        to_json(&self.rows, "episode rows")
    }

    /// Mean and standard deviation per setting as JSON (`[mean, std]` pairs).
    fn summary_json(&self) -> PyResult<String> {
        to_json(&summarize(&self.rows), "summary")
    }

    /// `episodes.csv`, as `activepose eval` writes it.
    fn episodes_csv(&self) -> String {
        episodes_csv(&self.rows)
    }

    /// `summary.csv`.
    fn summary_csv(&self) -> String {
        summary_csv(&summarize(&self.rows))
    }

    /// `summary.md`: the paper-style tables and the behaviour statistics.
    fn summary_markdown(&self) -> String {
        summary_markdown(&summarize(&self.rows), &pooled_behaviour(&self.rows), &self.config)
    }

    /// `histograms.csv`: the pooled behaviour histograms.
    fn histograms_csv(&self) -> String {
        histograms_csv(&pooled_behaviour(&self.rows))
    }

    /// Draws the sweep's figures (PNG and SVG) into the existing folder `dir`; returns the
    /// paths written.
    ///
    /// Raises `EvalError` for a figure that cannot be drawn or written.
    fn write_figures(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<PathBuf>> {
        py.detach(|| plots::write_figures(&dir, &self.rows, &self.config))
            .map_err(|e| EvalError::new_err(e.to_string()))
    }

    fn __len__(&self) -> usize {
        self.rows.len()
    }

    fn __repr__(&self) -> String {
        format!("EvalResult({} episodes)", self.rows.len())
    }
}
