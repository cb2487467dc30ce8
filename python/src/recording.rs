//! Recordings (`activepose_formats::recording`): read and checked by the Rust reader, each episode's
//! steps stacked into numpy arrays for the pure-Python `activepose.read_recording`.

use std::path::PathBuf;

use activepose_formats::recording::{EpisodeRecord, Recording};
use activepose_pose::skeleton::JOINT_COUNT;
use numpy::IntoPyArray;
use numpy::ndarray::{ArrayD, IxDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A flat buffer of `shape`, filled with `fill`.
struct Stack<T> {
    shape: Vec<usize>,
    values: Vec<T>,
}

impl<T: Clone + numpy::Element> Stack<T> {
    fn new(shape: &[usize], fill: T) -> Self {
        Self { shape: shape.to_vec(), values: vec![fill; shape.iter().product()] }
    }

    /// The slot of `index` (its leading coordinates; the rest of the shape follows it).
    fn at(&mut self, index: &[usize]) -> &mut [T] {
        let inner: usize = self.shape[index.len()..].iter().product();
        let mut offset = 0;
        for (i, (&k, &n)) in index.iter().zip(&self.shape).enumerate() {
            debug_assert!(k < n, "index {i} out of range");
            offset = offset * n + k;
        }
        &mut self.values[offset * inner..(offset + 1) * inner]
    }

    fn into_py<'py>(self, py: Python<'py>) -> Bound<'py, PyAny> {
        ArrayD::from_shape_vec(IxDyn(&self.shape), self.values)
            .expect("the buffer holds the shape")
            .into_pyarray(py)
            .into_any()
    }
}

/// The same length in every step, or an error naming the field.
fn uniform(episode: usize, field: &str, lengths: impl Iterator<Item = usize>) -> PyResult<usize> {
    let mut seen = None;
    for (s, len) in lengths.enumerate() {
        match seen {
            None => seen = Some(len),
            Some(first) if first != len => {
                return Err(PyValueError::new_err(format!(
                    "episodes[{episode}].steps[{s}].{field}: has {len} entries, expected {first} as in the first step (numpy arrays need the same size in every step)"
                )));
            }
            Some(_) => {}
        }
    }
    Ok(seen.unwrap_or(0))
}

/// One episode's steps as arrays, keyed as `activepose.recording.EpisodeRecording`'s fields.
fn episode_arrays<'py>(
    py: Python<'py>,
    e: usize,
    episode: &EpisodeRecord,
) -> PyResult<Bound<'py, PyDict>> {
    let steps = &episode.steps;
    let t = steps.len();
    let c = steps[0].cameras.len();
    let h = uniform(e, "people", steps.iter().map(|s| s.people.len()))?;
    let components =
        uniform(e, "actions[0]", steps.iter().map(|s| s.actions.first().map_or(0, Vec::len)))?;
    uniform(e, "actions", steps.iter().map(|s| s.actions.len()))?;
    let d = steps.iter().flat_map(|s| s.detections.iter().map(Vec::len)).max().unwrap_or(0);
    let mut step = Stack::new(&[t], 0i64);
    let mut actions = Stack::new(&[t, c, components], 0i64);
    let (mut k, mut r) = (Stack::new(&[t, c, 3, 3], 0.0f64), Stack::new(&[t, c, 3, 3], 0.0));
    let mut translation = Stack::new(&[t, c, 3], 0.0f64);
    let mut people = Stack::new(&[t, h, JOINT_COUNT, 3], 0.0f32);
    let mut estimate = Stack::new(&[t, JOINT_COUNT, 3], f64::NAN);
    let mut team_reward = Stack::new(&[t], 0.0f64);
    let [mut rewards, mut shapley, mut ctcr] = [0; 3].map(|_| Stack::new(&[t, c], 0.0f64));
    let mut det_count = Stack::new(&[t, c], 0i64);
    let mut identity = Stack::new(&[t, c, d], -1i64);
    let mut true_identity = Stack::new(&[t, c, d], -1i64);
    let mut keypoints = Stack::new(&[t, c, d, JOINT_COUNT, 3], f32::NAN);
    let mut visible = Stack::new(&[t, c, d, JOINT_COUNT], false);
    let mut bbox = Stack::new(&[t, c, d, 4], f32::NAN);
    for (i, s) in steps.iter().enumerate() {
        step.at(&[i])[0] = s.step as i64;
        team_reward.at(&[i])[0] = s.team_reward;
        for (joint, point) in s.target_estimate.iter().enumerate() {
            if let Some(p) = point {
                for (slot, v) in estimate.at(&[i, joint]).iter_mut().zip(p) {
                    *slot = f64::from(*v);
                }
            }
        }
        for (person, joints) in s.people.iter().enumerate() {
            let flat = joints.iter().flatten().copied();
            for (slot, v) in people.at(&[i, person]).iter_mut().zip(flat) {
                *slot = v;
            }
        }
        for cam in 0..c {
            for (slot, &a) in actions.at(&[i, cam]).iter_mut().zip(&s.actions[cam]) {
                *slot = a as i64;
            }
            let camera = &s.cameras[cam];
            k.at(&[i, cam]).copy_from_slice(camera.k.as_flattened());
            r.at(&[i, cam]).copy_from_slice(camera.r.as_flattened());
            translation.at(&[i, cam]).copy_from_slice(&camera.t);
            rewards.at(&[i, cam])[0] = s.rewards[cam];
            shapley.at(&[i, cam])[0] = s.shapley[cam];
            ctcr.at(&[i, cam])[0] = s.ctcr[cam];
            det_count.at(&[i, cam])[0] = s.detections[cam].len() as i64;
            for (j, det) in s.detections[cam].iter().enumerate() {
                identity.at(&[i, cam, j])[0] = det.identity as i64;
                true_identity.at(&[i, cam, j])[0] = det.true_identity as i64;
                let flat = det.keypoints.iter().flatten().copied();
                for (slot, v) in keypoints.at(&[i, cam, j]).iter_mut().zip(flat) {
                    *slot = v;
                }
                visible.at(&[i, cam, j]).copy_from_slice(&det.visible);
                bbox.at(&[i, cam, j]).copy_from_slice(&det.bbox);
            }
        }
    }
    let dict = PyDict::new(py);
    dict.set_item("seed", episode.seed)?;
    for (name, array) in [
        ("step", step.into_py(py)),
        ("actions", actions.into_py(py)),
        ("K", k.into_py(py)),
        ("R", r.into_py(py)),
        ("t", translation.into_py(py)),
        ("people", people.into_py(py)),
        ("target_estimate", estimate.into_py(py)),
        ("team_reward", team_reward.into_py(py)),
        ("rewards", rewards.into_py(py)),
        ("shapley", shapley.into_py(py)),
        ("ctcr", ctcr.into_py(py)),
        ("det_count", det_count.into_py(py)),
        ("det_identity", identity.into_py(py)),
        ("det_true_identity", true_identity.into_py(py)),
        ("det_keypoints", keypoints.into_py(py)),
        ("det_visible", visible.into_py(py)),
        ("det_bbox", bbox.into_py(py)),
    ] {
        dict.set_item(name, array)?;
    }
    Ok(dict)
}

/// Reads and checks the recording at `path` with the Rust reader: a dict of its `format`,
/// `scene`, `command`, `world_json` (the resolved world config, JSON) and `episodes`, each a
/// dict of numpy arrays stacked over its steps (see `activepose.recording`).
///
/// Raises `ValueError` naming the file, the field and what was expected.
#[pyfunction]
pub fn read_recording<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let recording: Recording = py
        .detach(|| activepose_formats::recording::read(&path))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let dict = PyDict::new(py);
    dict.set_item("format", &recording.format)?;
    dict.set_item("scene", &recording.scene)?;
    dict.set_item("command", &recording.command)?;
    dict.set_item("world_json", recording.world.to_string())?;
    let episodes = recording
        .episodes
        .iter()
        .enumerate()
        .map(|(e, episode)| episode_arrays(py, e, episode))
        .collect::<PyResult<Vec<_>>>()?;
    dict.set_item("episodes", episodes)?;
    Ok(dict)
}
