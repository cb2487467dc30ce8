//! What the cameras did: the safety metric and the behaviour statistics of the paper's
//! appendix, binned per step into fixed histograms so episodes merge by adding counts.
//!
//! | metric | sample | unit | bins |
//! |---|---|---|---|
//! | [`Behaviour::MinCameraHumanDistance`] | per step: the smallest distance of any camera to any person's body axis | m | 0..10, 0.25 |
//! | [`Behaviour::Pitch`] | per camera and step; negative looks down | deg | -90..90, 5 |
//! | [`Behaviour::CameraTargetDistance`] | per camera and step: to the target's true centre (joint median) | m | 0..14, 0.25 |
//! | [`Behaviour::MinCameraAngle`] | per step: the mean over cameras of the smallest angle between its optical axis and another camera's (needs 2 cameras) | deg | 0..180, 5 |
//!
//! Samples outside the range count in the nearest end bin.

use activepose_pose::estimate::human_center;
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// A behaviour statistic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Behaviour {
    /// Smallest camera-to-human distance per step (safety), metres.
    MinCameraHumanDistance,
    /// Camera pitch per camera and step, degrees.
    Pitch,
    /// Camera-to-target distance per camera and step, metres.
    CameraTargetDistance,
    /// Per-step mean of the min-camera angle, degrees.
    MinCameraAngle,
}

impl Behaviour {
    /// Every statistic, in table order.
    pub const ALL: [Behaviour; 4] = [
        Behaviour::MinCameraHumanDistance,
        Behaviour::Pitch,
        Behaviour::CameraTargetDistance,
        Behaviour::MinCameraAngle,
    ];

    /// Column and file name.
    pub fn key(self) -> &'static str {
        match self {
            Behaviour::MinCameraHumanDistance => "min_camera_human_distance_m",
            Behaviour::Pitch => "pitch_deg",
            Behaviour::CameraTargetDistance => "camera_target_distance_m",
            Behaviour::MinCameraAngle => "min_camera_angle_deg",
        }
    }

    /// Axis title of plots.
    pub fn title(self) -> &'static str {
        match self {
            Behaviour::MinCameraHumanDistance => "smallest camera-to-human distance (m)",
            Behaviour::Pitch => "camera pitch (deg)",
            Behaviour::CameraTargetDistance => "camera-to-target distance (m)",
            Behaviour::MinCameraAngle => "per-frame mean of min-camera angle (deg)",
        }
    }

    /// `(low, high, bin width)` of the histogram.
    pub fn bins(self) -> (f64, f64, f64) {
        match self {
            Behaviour::MinCameraHumanDistance => (0.0, 10.0, 0.25),
            Behaviour::Pitch => (-90.0, 90.0, 5.0),
            Behaviour::CameraTargetDistance => (0.0, 14.0, 0.25),
            Behaviour::MinCameraAngle => (0.0, 180.0, 5.0),
        }
    }

    /// Spacing of the axis ticks in plots (round numbers of the statistic's unit).
    pub fn tick_step(self) -> f64 {
        match self {
            Behaviour::MinCameraHumanDistance => 1.0,
            Behaviour::Pitch | Behaviour::MinCameraAngle => 30.0,
            Behaviour::CameraTargetDistance => 2.0,
        }
    }

    /// An empty histogram with this statistic's bins.
    pub fn histogram(self) -> Histogram {
        let (low, high, width) = self.bins();
        Histogram { low, width, counts: vec![0; ((high - low) / width).round() as usize], sum: 0.0 }
    }
}

/// Counts in equal bins from `low`, plus the sum of the samples (for the mean).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// Lower edge of the first bin.
    pub low: f64,
    /// Bin width.
    pub width: f64,
    /// Samples per bin.
    pub counts: Vec<u64>,
    /// Sum of the samples (unclamped).
    pub sum: f64,
}

impl Histogram {
    /// Adds one sample; non-finite samples are skipped, out-of-range ones go to the end bins.
    pub fn push(&mut self, value: f64) {
        if !value.is_finite() {
            return;
        }
        let bin = ((value - self.low) / self.width).floor();
        let last = self.counts.len() - 1;
        let bin = if bin < 0.0 { 0 } else { (bin as usize).min(last) };
        self.counts[bin] += 1;
        self.sum += value;
    }

    /// Adds another histogram's counts (same bins).
    ///
    /// # Panics
    /// If the bins differ.
    pub fn merge(&mut self, other: &Histogram) {
        assert!(
            self.low == other.low
                && self.width == other.width
                && self.counts.len() == other.counts.len(),
            "histograms with different bins"
        );
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        self.sum += other.sum;
    }

    /// Samples counted.
    pub fn total(&self) -> u64 {
        self.counts.iter().sum()
    }

    /// Mean of the samples (NaN when empty).
    pub fn mean(&self) -> f64 {
        self.sum / self.total() as f64
    }

    /// `(bin centre, probability density)` per bin; zeros when empty.
    pub fn density(&self) -> Vec<(f64, f64)> {
        let total = self.total().max(1) as f64;
        self.counts
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                (self.low + (i as f64 + 0.5) * self.width, c as f64 / (total * self.width))
            })
            .collect()
    }
}

/// One episode's histograms, one per [`Behaviour`] in [`Behaviour::ALL`] order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BehaviourHistograms(pub Vec<Histogram>);

impl Default for BehaviourHistograms {
    fn default() -> Self {
        Self(Behaviour::ALL.iter().map(|b| b.histogram()).collect())
    }
}

/// A camera as the statistics need it.
#[derive(Debug, Clone, Copy)]
pub struct CameraSample {
    /// Optical centre, metres.
    pub position: Vec3,
    /// Unit optical axis.
    pub forward: Vec3,
    /// Pitch, radians; negative looks down.
    pub pitch_rad: f32,
}

impl BehaviourHistograms {
    /// Where a statistic's histogram sits (its place in [`Behaviour::ALL`]).
    fn slot(behaviour: Behaviour) -> usize {
        Behaviour::ALL.iter().position(|b| *b == behaviour).expect("every behaviour is in ALL")
    }

    /// The histogram of one statistic.
    pub fn get(&self, behaviour: Behaviour) -> &Histogram {
        &self.0[Self::slot(behaviour)]
    }

    /// Adds one sample of a statistic.
    fn push(&mut self, behaviour: Behaviour, value: f64) {
        self.0[Self::slot(behaviour)].push(value);
    }

    /// Adds one step: the cameras, the target's true joints and the step's smallest
    /// camera-to-human distance (metres).
    pub fn push_step(
        &mut self,
        cameras: &[CameraSample],
        target_truth: &[Vec3],
        min_camera_human_distance_m: f32,
    ) {
        self.push(Behaviour::MinCameraHumanDistance, f64::from(min_camera_human_distance_m));
        let centre = human_center(&target_truth.iter().copied().map(Some).collect::<Vec<_>>());
        for camera in cameras {
            self.push(Behaviour::Pitch, f64::from(camera.pitch_rad.to_degrees()));
            if let Some(centre) = centre {
                self.push(
                    Behaviour::CameraTargetDistance,
                    f64::from(camera.position.distance(centre)),
                );
            }
        }
        if cameras.len() >= 2 {
            let mean_min_angle = cameras
                .iter()
                .enumerate()
                .map(|(i, a)| {
                    cameras
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != i)
                        .map(|(_, b)| f64::from(a.forward.dot(b.forward).clamp(-1.0, 1.0)).acos())
                        .fold(f64::INFINITY, f64::min)
                })
                .sum::<f64>()
                / cameras.len() as f64;
            self.push(Behaviour::MinCameraAngle, mean_min_angle.to_degrees());
        }
    }

    /// Adds another episode's counts.
    pub fn merge(&mut self, other: &BehaviourHistograms) {
        for (a, b) in self.0.iter_mut().zip(&other.0) {
            a.merge(b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_fall_in_their_bins_and_the_density_integrates_to_one() {
        let mut h = Behaviour::Pitch.histogram();
        assert_eq!(h.counts.len(), 36);
        for v in [-35.0, -34.9, -90.5, 120.0, f64::NAN] {
            h.push(v);
        }
        assert_eq!(h.total(), 4, "NaN is skipped");
        assert_eq!(h.counts[11], 2, "-35 and -34.9 share [-35, -30)");
        assert_eq!((h.counts[0], h.counts[35]), (1, 1), "clamped to the ends");
        let area: f64 = h.density().iter().map(|(_, d)| d * h.width).sum();
        assert!((area - 1.0).abs() < 1e-12);
        let mut twice = h.clone();
        twice.merge(&h);
        assert_eq!(twice.total(), 8);
        assert_eq!(twice.mean(), h.mean());
    }

    #[test]
    fn a_step_gives_pitch_distance_and_min_angle() {
        let down =
            CameraSample { position: Vec3::new(0.0, -3.0, 1.0), forward: Vec3::Y, pitch_rad: 0.0 };
        let across =
            CameraSample { position: Vec3::new(-4.0, 0.0, 1.0), forward: Vec3::X, pitch_rad: -0.5 };
        let target = vec![Vec3::new(0.0, 0.0, 1.0); 14];
        let mut h = BehaviourHistograms::default();
        h.push_step(&[down, across], &target, 2.0);
        assert_eq!(h.get(Behaviour::MinCameraHumanDistance).mean(), 2.0);
        assert!((h.get(Behaviour::CameraTargetDistance).mean() - 3.5).abs() < 1e-6);
        assert!((h.get(Behaviour::Pitch).mean() - (-0.5f64).to_degrees() / 2.0).abs() < 1e-5);
        assert!((h.get(Behaviour::MinCameraAngle).mean() - 90.0).abs() < 1e-4);
        let mut single = BehaviourHistograms::default();
        single.push_step(&[down], &target, 2.0);
        assert_eq!(single.get(Behaviour::MinCameraAngle).total(), 0);
    }
}
