//! What a PlaneSweepPose run writes: its checkpoint (model, optimizer moments, metrics),
//! `metrics.csv` and the learning curves.

use std::path::Path;

use activepose_pose::planesweep::SweepNet;
use serde::{Deserialize, Serialize};

use super::config::PlanesweepConfig;
use crate::TrainError;
use crate::checkpoint::write_atomically;

/// One epoch's measurements (a row of `metrics.csv`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EpochMetrics {
    /// Epochs done.
    pub epoch: usize,
    /// Mean training loss of the person level, metres of depth.
    pub train_person_m: f64,
    /// Mean training loss of the joint level, metres of depth.
    pub train_joint_m: f64,
    /// Held-out person-level depth error of the network, metres.
    pub held_out_person_m: f64,
    /// Held-out joint-level depth error of the network, metres.
    pub held_out_joint_m: f64,
    /// Held-out person-level depth error of the score's peak, metres.
    pub peak_person_m: f64,
    /// Held-out joint-level depth error of the score's peak, metres.
    pub peak_joint_m: f64,
    /// Held-out steps' 3D MPJPE with the network, mm (`None`: no joint found).
    pub held_out_mpjpe_mm: Option<f64>,
    /// Held-out steps' 3D MPJPE of the sweep with the peaks, mm.
    pub peak_mpjpe_mm: Option<f64>,
    /// Held-out steps' 3D MPJPE of the DLT, mm.
    pub dlt_mpjpe_mm: Option<f64>,
    /// Seconds since the run (this invocation) started.
    pub wall_time_s: f64,
}

impl EpochMetrics {
    /// Every `metrics.csv` column in order, its name beside its value (an MPJPE that was not
    /// measured is `NaN`): each column is defined here once.
    pub fn columns(&self) -> [(&'static str, String); 11] {
        let mm = |v: Option<f64>| v.map_or("NaN".to_owned(), |v| v.to_string());
        [
            ("epoch", self.epoch.to_string()),
            ("train_person_m", self.train_person_m.to_string()),
            ("train_joint_m", self.train_joint_m.to_string()),
            ("held_out_person_m", self.held_out_person_m.to_string()),
            ("held_out_joint_m", self.held_out_joint_m.to_string()),
            ("peak_person_m", self.peak_person_m.to_string()),
            ("peak_joint_m", self.peak_joint_m.to_string()),
            ("held_out_mpjpe_mm", mm(self.held_out_mpjpe_mm)),
            ("peak_mpjpe_mm", mm(self.peak_mpjpe_mm)),
            ("dlt_mpjpe_mm", mm(self.dlt_mpjpe_mm)),
            ("wall_time_s", self.wall_time_s.to_string()),
        ]
    }
}

pub(super) const CHECKPOINT_FORMAT: &str = "activepose-planesweep-checkpoint/1";
pub(super) const CHECKPOINT: &str = "checkpoint.json";

/// The saved state of a run: enough to continue it bit for bit.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Checkpoint {
    pub(super) format: String,
    pub(super) config: PlanesweepConfig,
    pub(super) epoch: usize,
    pub(super) model: SweepNet,
    /// The optimizer's moments ([`crate::adam::Adam::to_bytes`]), hexadecimal.
    pub(super) adam: String,
    pub(super) metrics: Vec<EpochMetrics>,
}

pub(super) fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

pub(super) fn unhex(text: &str) -> Result<Vec<u8>, TrainError> {
    let bad = || TrainError::Checkpoint("the optimizer state is not hexadecimal".into());
    if !text.len().is_multiple_of(2) {
        return Err(bad());
    }
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(text.get(i..i + 2).ok_or_else(bad)?, 16).map_err(|_| bad()))
        .collect()
}

/// Draws `curves.png` and `.svg`: depth errors (training, held out, the scores' peaks) and the
/// held-out MPJPE (the networks, the peaks, the DLT) against epochs.
pub(super) fn write_curves(out: &Path, metrics: &[EpochMetrics]) -> Result<(), TrainError> {
    use activepose_output::plot::{Curve, CurvePanel, write_curves};
    let curve = |name: &str, value: &dyn Fn(&EpochMetrics) -> Option<f64>| Curve {
        name: name.to_owned(),
        points: metrics.iter().filter_map(|m| Some((m.epoch as f64, value(m)?))).collect(),
        band: Vec::new(),
    };
    let depth = |title: &str,
                 train: fn(&EpochMetrics) -> f64,
                 held: fn(&EpochMetrics) -> f64,
                 peak: fn(&EpochMetrics) -> f64| CurvePanel {
        title: title.to_owned(),
        x_title: "epoch".into(),
        y_title: "depth error (m)".into(),
        curves: vec![
            curve("training loss", &|m| Some(train(m))),
            curve("held out", &|m| Some(held(m))),
            curve("held out, the scores' peak", &|m| Some(peak(m))),
        ],
        y_cap: None,
    };
    let panels = [
        depth("Person level", |m| m.train_person_m, |m| m.held_out_person_m, |m| m.peak_person_m),
        depth("Joint level", |m| m.train_joint_m, |m| m.held_out_joint_m, |m| m.peak_joint_m),
        CurvePanel {
            title: "Held-out MPJPE of the target".into(),
            x_title: "epoch".into(),
            y_title: "MPJPE (mm)".into(),
            curves: vec![
                curve("PlaneSweepPose", &|m| m.held_out_mpjpe_mm),
                curve("plane sweep, peaks", &|m| m.peak_mpjpe_mm),
                curve("DLT", &|m| m.dlt_mpjpe_mm),
            ],
            y_cap: None,
        },
    ];
    write_curves(out, "curves", &panels)?;
    Ok(())
}

/// Writes `metrics.csv` (one row per epoch, the columns of [`EpochMetrics::columns`]).
pub(super) fn write_metrics(out: &Path, metrics: &[EpochMetrics]) -> Result<(), TrainError> {
    let header: Vec<&str> =
        EpochMetrics::default().columns().into_iter().map(|(name, _)| name).collect();
    let mut csv = header.join(",") + "\n";
    for m in metrics {
        let values: Vec<String> = m.columns().into_iter().map(|(_, value)| value).collect();
        csv.push_str(&values.join(","));
        csv.push('\n');
    }
    write_atomically(&out.join("metrics.csv"), csv.as_bytes())
}
