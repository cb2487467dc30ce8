//! The training loop of PlaneSweepPose's depth networks on burn's autodiff (feature
//! `planesweep`; see the parent module).

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use activepose_formats::sweep_net;
use activepose_pose::metrics::{FrameMetrics, LostJoints, MetricAccumulator};
use activepose_pose::planesweep::{DepthRegressor, PeakRegressor, SweepConfig, Sweeper};
use activepose_pose::skeleton::JOINT_COUNT;
use activepose_pose::triangulation::{TriangulationConfig, triangulate, views_of};
use activepose_sim::scene::Scene;
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::data::{self, Sample, StepViews};
use super::network::SweepModule;
use super::record::{
    CHECKPOINT, CHECKPOINT_FORMAT, Checkpoint, hex, unhex, write_curves, write_metrics,
};
use super::{EpochMetrics, PlanesweepConfig, PlanesweepOptions, PlanesweepSummary};
use crate::TrainError;
use crate::adam::{Adam, AdamSettings};
use crate::checkpoint::write_atomically;

/// The batch of `samples[indices]` as tensors: person scores, person planes, joint scores,
/// joint planes, joint mask.
struct Batch {
    person: Tensor<3>,
    person_planes: Tensor<2>,
    joint: Tensor<3>,
    joint_planes: Tensor<2>,
    joint_mask: Tensor<2>,
}

impl Batch {
    fn new(samples: &[Sample], indices: &[usize], sweep: &SweepConfig, device: &Device) -> Self {
        let b = indices.len();
        let gather = |f: &dyn Fn(&Sample) -> &[f32]| -> Vec<f32> {
            indices.iter().flat_map(|&i| f(&samples[i]).iter().copied()).collect()
        };
        let t3 = |v: Vec<f32>, planes: usize| {
            Tensor::<3>::from_data(TensorData::new(v, [b, JOINT_COUNT, planes]), device)
        };
        let t2 = |v: Vec<f32>, cols: usize| {
            Tensor::<2>::from_data(TensorData::new(v, [b, cols]), device)
        };
        Self {
            person: t3(gather(&|s| &s.person), sweep.coarse_planes),
            person_planes: t2(indices.iter().map(|&i| samples[i].person_plane).collect(), 1),
            joint: t3(gather(&|s| &s.joint), sweep.fine_planes),
            joint_planes: t2(gather(&|s| &s.joint_planes), JOINT_COUNT),
            joint_mask: t2(gather(&|s| &s.joint_mask), JOINT_COUNT),
        }
    }
}

/// Metres per coarse and per fine plane.
fn plane_steps(sweep: &SweepConfig) -> (f64, f64) {
    let [near, far] = sweep.depth_range_m;
    (
        (far - near) / (sweep.coarse_planes - 1) as f64,
        sweep.fine_range_m / (sweep.fine_planes - 1) as f64,
    )
}

/// The losses of one batch, metres of depth: `(person, joint)`, each a one-value tensor.
fn losses(module: &SweepModule, batch: Batch, sweep: &SweepConfig) -> (Tensor<1>, Tensor<1>) {
    let (coarse, fine) = plane_steps(sweep);
    let person = (module.person_planes(batch.person) - batch.person_planes)
        .abs()
        .mean()
        .mul_scalar(coarse as f32);
    let count = batch.joint_mask.clone().sum().clamp_min(1.0);
    let joint = ((module.joint_planes(batch.joint) - batch.joint_planes).abs() * batch.joint_mask)
        .sum()
        .div(count)
        .mul_scalar(fine as f32);
    (person, joint)
}

/// Mean depth errors of `regressor` on `samples`, metres: `(person, joint)`.
fn depth_errors(
    regressor: &dyn DepthRegressor,
    samples: &[Sample],
    sweep: &SweepConfig,
) -> (f64, f64) {
    use activepose_pose::planesweep::ScoreMatrix;
    let (coarse, fine) = plane_steps(sweep);
    let matrix = |values: &[f32], planes| ScoreMatrix {
        joints: JOINT_COUNT,
        planes,
        values: values.to_vec(),
        swept: vec![true; JOINT_COUNT],
    };
    let (mut person, mut joint, mut joints) = (0.0, 0.0, 0.0);
    for s in samples {
        person += (regressor.person_plane(&matrix(&s.person, sweep.coarse_planes))
            - f64::from(s.person_plane))
        .abs();
        let planes = regressor.joint_planes(&matrix(&s.joint, sweep.fine_planes));
        for ((p, t), m) in planes.iter().zip(&s.joint_planes).zip(&s.joint_mask) {
            joint += f64::from(*m) * (p - f64::from(*t)).abs();
            joints += f64::from(*m);
        }
    }
    (coarse * person / samples.len().max(1) as f64, fine * joint / f64::max(joints, 1.0))
}

/// The held-out steps' MPJPE (mm) of one estimator of the target's joints.
fn mpjpe_mm(
    steps: &[StepViews],
    estimate: impl Fn(&StepViews) -> Vec<Option<glam::Vec3>> + Sync,
) -> Option<f64> {
    use rayon::prelude::*;
    let frames: Vec<FrameMetrics> = steps
        .par_iter()
        .map(|s| FrameMetrics::new(&estimate(s), &s.truth, LostJoints::Exclude).expect("14 joints"))
        .collect();
    let mut metrics = MetricAccumulator::default();
    frames.iter().for_each(|f| metrics.push(f));
    metrics.summary().mpjpe_mm
}

fn sweep_estimate(
    s: &StepViews,
    sweep: &SweepConfig,
    regressor: &dyn DepthRegressor,
) -> Vec<Option<glam::Vec3>> {
    let views = views_of(&s.projections, &s.keypoints);
    Sweeper::new(&views, sweep).map_or_else(|_| vec![None; JOINT_COUNT], |w| w.estimate(regressor))
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> TrainError + '_ {
    move |source| TrainError::Io { path: path.display().to_string(), source }
}

/// Trains (or continues) the run in `options.out`, calling `progress` after every epoch.
///
/// # Errors
/// A folder whose checkpoint was made by another config ([`TrainError::Checkpoint`]), the
/// env's errors, a non-finite loss (the last checkpoint is kept), file errors.
pub fn train_planesweep(
    config: &PlanesweepConfig,
    scene: Arc<Scene>,
    options: &PlanesweepOptions,
    mut progress: impl FnMut(&EpochMetrics),
) -> Result<PlanesweepSummary, TrainError> {
    let out = &options.out;
    std::fs::create_dir_all(out).map_err(io(out))?;
    let device = Device::flex().autodiff();
    let adam_settings = AdamSettings::default();
    let (mut module, mut adam, mut epoch, mut metrics) = match std::fs::read_to_string(
        out.join(CHECKPOINT),
    ) {
        Ok(text) => {
            let saved: Checkpoint = serde_json::from_str(&text).map_err(|e| {
                TrainError::Checkpoint(format!("{}: {e}", out.join(CHECKPOINT).display()))
            })?;
            let same = PlanesweepConfig { epochs: config.epochs, ..saved.config.clone() };
            if saved.format != CHECKPOINT_FORMAT || same != *config {
                return Err(TrainError::Checkpoint(format!(
                    "{} holds a run of another config (only `epochs` may change when a run continues)",
                    out.display()
                )));
            }
            let adam = Adam::from_bytes(adam_settings, &unhex(&saved.adam)?)?;
            (SweepModule::from_net(&saved.model, &device), adam, saved.epoch, saved.metrics)
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => (
            SweepModule::new(JOINT_COUNT, &config.network, config.seed, &device),
            Adam::new(adam_settings),
            0,
            Vec::new(),
        ),
        Err(e) => return Err(io(out)(e)),
    };
    write_atomically(
        &out.join("config.toml"),
        toml::to_string(config).expect("a config serialises").as_bytes(),
    )?;
    let sweep = config.sweep;
    // The training (`held_out` false) or held-out episodes' steps and samples.
    let make = |held_out: bool| {
        let episodes = config.episodes(held_out);
        data::make(&scene, &episodes, config.steps, config.sample_every, &sweep, config.jitter_m)
    };
    let (_, samples) = make(false)?;
    let (held_steps, held_samples) = make(true)?;
    if samples.is_empty() || held_samples.is_empty() {
        return Err(TrainError::Contents {
            path: config.scene.clone(),
            problem: "no view of the target made a sample".into(),
        });
    }
    let (peak_person_m, peak_joint_m) = depth_errors(&PeakRegressor, &held_samples, &sweep);
    let peak_mpjpe_mm = mpjpe_mm(&held_steps, |s| sweep_estimate(s, &sweep, &PeakRegressor));
    let dlt_mpjpe_mm = mpjpe_mm(&held_steps, |s| {
        triangulate(&views_of(&s.projections, &s.keypoints), &TriangulationConfig::default())
            .map_or_else(|_| vec![None; JOINT_COUNT], |t| t.positions())
    });
    let started = Instant::now();
    let stop_at = options.max_epochs.map_or(config.epochs, |m| config.epochs.min(epoch + m));
    while epoch < stop_at {
        let mut order: Vec<usize> = (0..samples.len()).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(
            config.seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ epoch as u64,
        );
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let (mut person_sum, mut joint_sum, mut batches) = (0.0, 0.0, 0usize);
        for chunk in order.chunks(config.batch) {
            let batch = Batch::new(&samples, chunk, &sweep, &device);
            let (person, joint) = losses(&module, batch, &sweep);
            let (p, j) = (person.clone().into_scalar::<f32>(), joint.clone().into_scalar::<f32>());
            if !(p.is_finite() && j.is_finite()) {
                return Err(TrainError::NonFinite {
                    what: format!("plane-sweep loss at epoch {}", epoch + 1),
                    value: p + j,
                });
            }
            let grads = GradientsParams::from_grads((person + joint).backward(), &module);
            let (next, _) =
                adam.step(&module, vec![grads], config.learning_rate, config.max_grad_norm)?;
            module = next;
            person_sum += f64::from(p);
            joint_sum += f64::from(j);
            batches += 1;
        }
        epoch += 1;
        let net = module.to_net(JOINT_COUNT, &sweep);
        let (held_out_person_m, held_out_joint_m) = depth_errors(&net, &held_samples, &sweep);
        let row = EpochMetrics {
            epoch,
            train_person_m: person_sum / batches as f64,
            train_joint_m: joint_sum / batches as f64,
            held_out_person_m,
            held_out_joint_m,
            peak_person_m,
            peak_joint_m,
            held_out_mpjpe_mm: mpjpe_mm(&held_steps, |s| sweep_estimate(s, &sweep, &net)),
            peak_mpjpe_mm,
            dlt_mpjpe_mm,
            wall_time_s: started.elapsed().as_secs_f64(),
        };
        progress(&row);
        metrics.push(row);
        if epoch % config.checkpoint_every == 0 || epoch == stop_at {
            let checkpoint = Checkpoint {
                format: CHECKPOINT_FORMAT.into(),
                config: config.clone(),
                epoch,
                model: net.clone(),
                adam: hex(&adam.to_bytes()),
                metrics: metrics.clone(),
            };
            let text = serde_json::to_string(&checkpoint).expect("a checkpoint serialises");
            write_atomically(&out.join(CHECKPOINT), text.as_bytes())?;
            write_metrics(out, &metrics)?;
            write_curves(out, &metrics)?;
            write_atomically(&out.join("model.json"), sweep_net::to_json(&net).as_bytes())?;
        }
    }
    let summary = PlanesweepSummary {
        epochs: epoch,
        finished: epoch >= config.epochs,
        training_samples: samples.len(),
        held_out_samples: held_samples.len(),
        held_out_steps: held_steps.len(),
        last: metrics.last().cloned(),
        command: options.command.clone(),
    };
    write_atomically(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary).expect("a summary serialises").as_bytes(),
    )?;
    Ok(summary)
}

#[cfg(test)]
#[path = "tests.rs"]
mod tests;
