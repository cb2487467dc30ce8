//! The paper's pose metrics (`activepose_pose::metrics`): one frame's, and an accumulator
//! over frames.

use activepose_pose::metrics::{FrameMetrics, LostJoints, MetricAccumulator};
use glam::Vec3;
use numpy::prelude::*;
use numpy::{PyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::pose_err;

/// Rows of a `(joints, 3)` float32 array as points; a row with a NaN is a lost joint.
fn joints(array: &PyReadonlyArray2<'_, f32>, what: &str) -> PyResult<Vec<Option<Vec3>>> {
    let shape = array.shape();
    if shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "{what}: expected shape (joints, 3), got ({}, {})",
            shape[0], shape[1]
        )));
    }
    let view = array.as_array();
    Ok(view
        .rows()
        .into_iter()
        .map(|r| {
            let p = Vec3::new(r[0], r[1], r[2]);
            (!p.is_nan()).then_some(p)
        })
        .collect())
}

fn truth(array: &PyReadonlyArray2<'_, f32>) -> PyResult<Vec<Vec3>> {
    joints(array, "truth")?
        .into_iter()
        .enumerate()
        .map(|(j, p)| p.ok_or_else(|| PyValueError::new_err(format!("truth: joint {j} is NaN"))))
        .collect()
}

fn lost_rule(lost_penalty_mm: Option<f32>) -> LostJoints {
    lost_penalty_mm.map_or(LostJoints::Exclude, |error_mm| LostJoints::Penalty { error_mm })
}

fn frame(
    estimate: &PyReadonlyArray2<'_, f32>,
    truth_joints: &PyReadonlyArray2<'_, f32>,
    lost_penalty_mm: Option<f32>,
) -> PyResult<FrameMetrics> {
    FrameMetrics::new(
        &joints(estimate, "estimate")?,
        &truth(truth_joints)?,
        lost_rule(lost_penalty_mm),
    )
    .map_err(pose_err)
}

/// One frame's metrics: `estimate` and `truth` are `(joints, 3)` float32 in metres, a NaN
/// row in `estimate` a lost joint. Returns a dict: `joint_errors_mm` (float32 array, NaN for
/// lost joints), `mpjpe_mm` (float, or `None` when every joint is lost and lost joints are
/// excluded), `lost_joints`, `success` (every joint found and MPJPE <= `success_threshold_mm`)
/// and `pck3d` (`{threshold_mm: fraction of all joints within it}`). With `lost_penalty_mm`,
/// each lost joint counts at that error in the MPJPE instead of being left out.
///
/// Raises `PoseError` when the joint counts differ (the Rust message), `ValueError` for a
/// shape that is not `(joints, 3)` or a NaN in `truth`.
#[pyfunction]
#[pyo3(signature = (estimate, truth, *, lost_penalty_mm=None, success_threshold_mm=200.0, pck_thresholds_mm=vec![50.0, 75.0, 100.0, 125.0, 150.0]))]
pub fn frame_metrics<'py>(
    py: Python<'py>,
    estimate: PyReadonlyArray2<'py, f32>,
    truth: PyReadonlyArray2<'py, f32>,
    lost_penalty_mm: Option<f32>,
    success_threshold_mm: f32,
    pck_thresholds_mm: Vec<f32>,
) -> PyResult<Bound<'py, PyDict>> {
    let metrics = frame(&estimate, &truth, lost_penalty_mm)?;
    let errors: Vec<f32> = metrics.joint_errors_mm.iter().map(|e| e.unwrap_or(f32::NAN)).collect();
    let pck = PyDict::new(py);
    for t in &pck_thresholds_mm {
        pck.set_item(*t, metrics.pck3d(*t))?;
    }
    let out = PyDict::new(py);
    out.set_item("joint_errors_mm", PyArray1::from_vec(py, errors))?;
    out.set_item("mpjpe_mm", metrics.mpjpe_mm)?;
    out.set_item("lost_joints", metrics.lost_joints)?;
    out.set_item("success", metrics.success(success_threshold_mm))?;
    out.set_item("pck3d", pck)?;
    Ok(out)
}

/// Aggregates frames into the paper's numbers (Rust:
/// `activepose_pose::metrics::MetricAccumulator`): mean MPJPE over frames that have one,
/// success rate, lost-joint ratio and PCK3D.
///
/// `MetricAccumulator(success_threshold_mm=200.0, pck_thresholds_mm=[50, 75, 100, 125, 150],
/// *, lost_penalty_mm=None)`.
#[pyclass(module = "activepose._activepose", name = "MetricAccumulator")]
pub struct PyMetricAccumulator {
    inner: MetricAccumulator,
    lost_penalty_mm: Option<f32>,
}

#[pymethods]
impl PyMetricAccumulator {
    #[new]
    #[pyo3(signature = (success_threshold_mm=200.0, pck_thresholds_mm=vec![50.0, 75.0, 100.0, 125.0, 150.0], *, lost_penalty_mm=None))]
    fn new(
        success_threshold_mm: f32,
        pck_thresholds_mm: Vec<f32>,
        lost_penalty_mm: Option<f32>,
    ) -> Self {
        Self {
            inner: MetricAccumulator::new(success_threshold_mm, pck_thresholds_mm),
            lost_penalty_mm,
        }
    }

    /// Adds one frame (`estimate` and `truth` as in `frame_metrics`).
    ///
    /// Raises `PoseError` or `ValueError` like `frame_metrics`.
    fn push(
        &mut self,
        estimate: PyReadonlyArray2<'_, f32>,
        truth: PyReadonlyArray2<'_, f32>,
    ) -> PyResult<()> {
        let metrics = frame(&estimate, &truth, self.lost_penalty_mm)?;
        self.inner.push(&metrics);
        Ok(())
    }

    /// The summary so far: a dict of `frames`, `mpjpe_mm` (`None` before any frame with a
    /// reconstructed joint), `success_rate`, `lost_joint_ratio` and `pck3d`
    /// (`{threshold_mm: value}`).
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let summary = self.inner.summary();
        let pck = PyDict::new(py);
        for (t, v) in &summary.pck3d {
            pck.set_item(*t, *v)?;
        }
        let out = PyDict::new(py);
        out.set_item("frames", summary.frames)?;
        out.set_item("mpjpe_mm", summary.mpjpe_mm)?;
        out.set_item("success_rate", summary.success_rate)?;
        out.set_item("lost_joint_ratio", summary.lost_joint_ratio)?;
        out.set_item("pck3d", pck)?;
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!("MetricAccumulator(frames={})", self.inner.summary().frames)
    }
}
