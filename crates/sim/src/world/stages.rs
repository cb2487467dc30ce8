//! Where a world step's time goes (`activepose bench step`): wall time per stage of
//! [`super::World::step`], summed while timing is on. Timing only reads the clock between
//! stages; every output of the step stays the same to the bit.

use std::time::Instant;

use serde::Serialize;

/// Wall time of each stage of the steps timed, summed, seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StageTimes {
    /// The cameras' moves (motion model, box, aiming) and the crowd's walk.
    pub motion_s: f64,
    /// The detector model: every camera's boxes, visibility and noisy 2D keypoints (a real
    /// pipeline's human detector and 2D pose estimator).
    pub detection_s: f64,
    /// The ReID model relabelling every camera's detections.
    pub reid_s: f64,
    /// The target's triangulation: the team's views, the per-view blocks every coalition
    /// reuses, the team's fit, the plausibility filter and, with imperfect messages, each
    /// agent's own fit.
    pub triangulation_s: f64,
    /// The reward: every coalition's fit, the team reward and the Shapley values (CTCR).
    pub reward_s: f64,
    /// Steps timed.
    pub steps: u64,
}

impl StageTimes {
    /// The stages' sum, seconds.
    pub fn total_s(&self) -> f64 {
        self.motion_s + self.detection_s + self.reid_s + self.triangulation_s + self.reward_s
    }
}

/// Reads the clock between stages when timing is on, and nothing when it is off.
#[derive(Debug)]
pub(crate) struct Stopwatch {
    last: Option<Instant>,
}

impl Stopwatch {
    /// A stopwatch started now when `on`, or one that always reads 0.
    pub(crate) fn start(on: bool) -> Self {
        Self { last: on.then(Instant::now) }
    }

    /// Seconds since the previous lap (or the start); 0 when off.
    pub(crate) fn lap(&mut self) -> f64 {
        match &mut self.last {
            Some(last) => {
                let now = Instant::now();
                let seconds = now.duration_since(*last).as_secs_f64();
                *last = now;
                seconds
            }
            None => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stopwatch_that_is_off_reads_zero_and_one_that_is_on_advances() {
        let mut off = Stopwatch::start(false);
        std::thread::sleep(std::time::Duration::from_millis(2));
        assert_eq!(off.lap(), 0.0);
        let mut on = Stopwatch::start(true);
        std::thread::sleep(std::time::Duration::from_millis(2));
        assert!(on.lap() >= 0.002);
    }
}
