//! Pose-accuracy metrics: MPJPE, PCK3D and success rate, with an explicit rule for lost
//! joints.
//!
//! # How lost joints count
//! A *lost* joint is one the triangulation could not reconstruct (`None`).
//! - **MPJPE** of a frame is the mean error over the *reconstructed* joints by default
//!   ([`LostJoints::Exclude`]); a frame with every joint lost has no MPJPE and is left out of
//!   the mean over frames. [`LostJoints::Penalty`] instead counts each lost joint at a fixed
//!   error. Either way the share of lost joints is reported next to it
//!   ([`MetricSummary::lost_joint_ratio`]).
//! - **Success**: a frame succeeds when *every* joint is reconstructed and its MPJPE is at
//!   most `tau`; a lost joint fails the frame.
//! - **PCK3D(t)**: the fraction of *all* joints (lost ones included, as misses) whose error
//!   is at most `t`.
//!
//! ```
//! use activepose_pose::metrics::{FrameMetrics, LostJoints};
//! use glam::Vec3;
//!
//! let truth = [Vec3::ZERO, Vec3::X];
//! let estimate = [Some(Vec3::new(0.0, 0.0, 0.1)), None];
//! let frame = FrameMetrics::new(&estimate, &truth, LostJoints::Exclude).unwrap();
//! assert!((frame.mpjpe_mm.unwrap() - 100.0).abs() < 1e-3);
//! assert_eq!(frame.lost_joints, 1);
//! assert!(!frame.success(200.0), "a lost joint fails the frame");
//! assert_eq!(frame.pck3d(150.0), 0.5);
//! ```

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::PoseError;

/// How a lost joint enters the MPJPE.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LostJoints {
    /// Left out of the mean; reported as the lost-joint ratio. **Default.**
    #[default]
    Exclude,
    /// Counted at this error, millimetres.
    Penalty {
        /// Error given to each lost joint, millimetres.
        error_mm: f32,
    },
}

/// Per-joint Euclidean errors in millimetres, `None` for lost joints.
///
/// # Errors
/// [`PoseError::JointCountMismatch`] when the lengths differ.
pub fn joint_errors_mm(
    estimate: &[Option<Vec3>],
    truth: &[Vec3],
) -> Result<Vec<Option<f32>>, PoseError> {
    if estimate.len() != truth.len() {
        return Err(PoseError::JointCountMismatch {
            what: "estimate".into(),
            expected: truth.len(),
            got: estimate.len(),
        });
    }
    Ok(estimate.iter().zip(truth).map(|(e, t)| e.map(|e| 1000.0 * e.distance(*t))).collect())
}

/// The metrics of one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameMetrics {
    /// Per-joint errors, millimetres (`None`: lost).
    pub joint_errors_mm: Vec<Option<f32>>,
    /// MPJPE under the chosen [`LostJoints`] rule; `None` when every joint is lost under
    /// `Exclude` (or there are no joints).
    pub mpjpe_mm: Option<f32>,
    /// Number of lost joints.
    pub lost_joints: usize,
}

impl FrameMetrics {
    /// Metrics of `estimate` against `truth`.
    ///
    /// # Errors
    /// [`PoseError::JointCountMismatch`] when the lengths differ.
    pub fn new(
        estimate: &[Option<Vec3>],
        truth: &[Vec3],
        lost: LostJoints,
    ) -> Result<Self, PoseError> {
        let joint_errors_mm = joint_errors_mm(estimate, truth)?;
        let lost_joints = joint_errors_mm.iter().filter(|e| e.is_none()).count();
        let counted: Vec<f32> = match lost {
            LostJoints::Exclude => joint_errors_mm.iter().flatten().copied().collect(),
            LostJoints::Penalty { error_mm } => {
                joint_errors_mm.iter().map(|e| e.unwrap_or(error_mm)).collect()
            }
        };
        let mpjpe_mm =
            (!counted.is_empty()).then(|| counted.iter().sum::<f32>() / counted.len() as f32);
        Ok(Self { joint_errors_mm, mpjpe_mm, lost_joints })
    }

    /// Whether every joint is reconstructed and the MPJPE is at most `tau_mm`.
    pub fn success(&self, tau_mm: f32) -> bool {
        self.lost_joints == 0 && self.mpjpe_mm.is_some_and(|m| m <= tau_mm)
    }

    /// Fraction of all joints within `threshold_mm` (lost joints are misses); `0` with no
    /// joints.
    pub fn pck3d(&self, threshold_mm: f32) -> f32 {
        if self.joint_errors_mm.is_empty() {
            return 0.0;
        }
        let hits =
            self.joint_errors_mm.iter().filter(|e| e.is_some_and(|e| e <= threshold_mm)).count();
        hits as f32 / self.joint_errors_mm.len() as f32
    }
}

/// Aggregates frames into the reported numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricAccumulator {
    /// Success threshold `tau`, millimetres (paper: 200).
    pub success_threshold_mm: f32,
    /// PCK3D thresholds, millimetres (paper: 50..150).
    pub pck_thresholds_mm: Vec<f32>,
    frames: usize,
    frames_with_mpjpe: usize,
    mpjpe_sum: f64,
    successes: usize,
    joints: usize,
    lost_joints: usize,
    pck_hits: Vec<f64>,
}

impl Default for MetricAccumulator {
    /// `tau = 200 mm`, PCK3D at 50, 75, 100, 125 and 150 mm.
    fn default() -> Self {
        Self::new(200.0, vec![50.0, 75.0, 100.0, 125.0, 150.0])
    }
}

impl MetricAccumulator {
    /// An empty accumulator.
    pub fn new(success_threshold_mm: f32, pck_thresholds_mm: Vec<f32>) -> Self {
        let pck_hits = vec![0.0; pck_thresholds_mm.len()];
        Self {
            success_threshold_mm,
            pck_thresholds_mm,
            frames: 0,
            frames_with_mpjpe: 0,
            mpjpe_sum: 0.0,
            successes: 0,
            joints: 0,
            lost_joints: 0,
            pck_hits,
        }
    }

    /// Adds one frame.
    pub fn push(&mut self, frame: &FrameMetrics) {
        self.frames += 1;
        if let Some(m) = frame.mpjpe_mm {
            self.frames_with_mpjpe += 1;
            self.mpjpe_sum += f64::from(m);
        }
        self.successes += usize::from(frame.success(self.success_threshold_mm));
        self.joints += frame.joint_errors_mm.len();
        self.lost_joints += frame.lost_joints;
        for (hits, t) in self.pck_hits.iter_mut().zip(&self.pck_thresholds_mm) {
            *hits += f64::from(frame.pck3d(*t)) * frame.joint_errors_mm.len() as f64;
        }
    }

    /// The summary so far.
    pub fn summary(&self) -> MetricSummary {
        let ratio = |a: f64, b: usize| if b == 0 { 0.0 } else { a / b as f64 };
        MetricSummary {
            frames: self.frames,
            mpjpe_mm: (self.frames_with_mpjpe > 0)
                .then(|| self.mpjpe_sum / self.frames_with_mpjpe as f64),
            success_rate: ratio(self.successes as f64, self.frames),
            lost_joint_ratio: ratio(self.lost_joints as f64, self.joints),
            pck3d: self
                .pck_thresholds_mm
                .iter()
                .zip(&self.pck_hits)
                .map(|(t, hits)| (*t, ratio(*hits, self.joints)))
                .collect(),
        }
    }
}

/// Aggregated metrics over frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricSummary {
    /// Frames seen.
    pub frames: usize,
    /// Mean per-frame MPJPE over the frames that have one, millimetres.
    pub mpjpe_mm: Option<f64>,
    /// Fraction of frames that succeed at the threshold.
    pub success_rate: f64,
    /// Lost joints over all joints of all frames.
    pub lost_joint_ratio: f64,
    /// `(threshold_mm, PCK3D)` pairs.
    pub pck3d: Vec<(f32, f64)>,
}

impl MetricSummary {
    /// PCK3D at `threshold_mm` (0 when it was not among the accumulator's thresholds).
    pub fn pck3d_at(&self, threshold_mm: f32) -> f64 {
        self.pck3d.iter().find(|(t, _)| *t == threshold_mm).map_or(0.0, |(_, v)| *v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lost_joints_count_as_documented() {
        let truth = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let estimate = [Some(Vec3::new(0.0, 0.0, 0.05)), Some(Vec3::X), None];
        let exclude = FrameMetrics::new(&estimate, &truth, LostJoints::Exclude).unwrap();
        assert!((exclude.mpjpe_mm.unwrap() - 25.0).abs() < 1e-3);
        let penalty =
            FrameMetrics::new(&estimate, &truth, LostJoints::Penalty { error_mm: 1000.0 }).unwrap();
        assert!((penalty.mpjpe_mm.unwrap() - 350.0).abs() < 1e-2);
        assert!(!exclude.success(200.0));
        assert!((exclude.pck3d(60.0) - 2.0 / 3.0).abs() < 1e-6);
        assert!((exclude.pck3d(10.0) - 1.0 / 3.0).abs() < 1e-6);
        let all_lost = FrameMetrics::new(&[None, None, None], &truth, LostJoints::Exclude).unwrap();
        assert_eq!(all_lost.mpjpe_mm, None);
        assert!(FrameMetrics::new(&estimate[..2], &truth, LostJoints::Exclude).is_err());
    }

    #[test]
    fn accumulator_averages_frames() {
        let truth = [Vec3::ZERO, Vec3::X];
        let mut acc = MetricAccumulator::default();
        let good = FrameMetrics::new(
            &[Some(Vec3::new(0.1, 0.0, 0.0)), Some(Vec3::X)],
            &truth,
            LostJoints::Exclude,
        )
        .unwrap();
        let bad =
            FrameMetrics::new(&[Some(Vec3::new(0.5, 0.0, 0.0)), None], &truth, LostJoints::Exclude)
                .unwrap();
        let empty = FrameMetrics::new(&[None, None], &truth, LostJoints::Exclude).unwrap();
        for frame in [&good, &bad, &empty] {
            acc.push(frame);
        }
        let summary = acc.summary();
        assert_eq!(summary.frames, 3);
        // Frames with an MPJPE: 50 mm and 500 mm.
        assert!((summary.mpjpe_mm.unwrap() - 275.0).abs() < 1e-3);
        assert!((summary.success_rate - 1.0 / 3.0).abs() < 1e-9);
        assert!((summary.lost_joint_ratio - 0.5).abs() < 1e-9);
        let pck150 = summary.pck3d.iter().find(|(t, _)| *t == 150.0).unwrap().1;
        assert!((pck150 - 2.0 / 6.0).abs() < 1e-9);
    }
}
