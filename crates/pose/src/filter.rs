//! Temporal smoothing: the One Euro filter (Casiez, Roussel and Vogel, CHI 2012) per joint
//! coordinate, filling lost joints with their last value.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::PoseError;
use crate::error::check;

/// One Euro filter parameters. Defaults: 1.0, 1.0, 1.0, the numbers the authors' code
/// gives; in that code they acted on centimetres at a nominal 120 Hz, which
/// [`OneEuroConfig::authors_baseline`] converts to metres at the real step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OneEuroConfig {
    /// Cutoff frequency at zero speed, hertz. Lower smooths more.
    pub min_cutoff_hz: f32,
    /// How fast the cutoff rises with speed, hertz per (unit per second). Higher lags less.
    pub beta: f32,
    /// Cutoff of the speed estimate, hertz.
    pub derivative_cutoff_hz: f32,
}

impl Default for OneEuroConfig {
    fn default() -> Self {
        Self { min_cutoff_hz: 1.0, beta: 1.0, derivative_cutoff_hz: 1.0 }
    }
}

impl OneEuroConfig {
    /// The authors' temporal-smoothing filter in this crate's units, for steps of `dt_s`
    /// seconds. Their code ran `mincutoff = beta = dcutoff = 1` on Unreal's centimetres and
    /// stamped step `k` at `k / 120` s whatever the real step. A low-pass factor depends only
    /// on `cutoff * dt`, so the same filter here has `min_cutoff = d_cutoff = 1 / (120 dt)` Hz
    /// and, since its speed term is `beta * |dx| / dt * dt`, `beta = 100` per metre (one per
    /// centimetre). At 5 Hz that is 0.042 Hz: strong smoothing at rest, almost none at
    /// walking speed. One difference remains across gaps: their code feeds the copied last
    /// value every step, so its speed estimate decays while a joint is lost, where
    /// [`PoseSmoother`] lets the time pass and treats the gap as one long step.
    pub fn authors_baseline(dt_s: f32) -> Self {
        let cutoff_hz = 1.0 / (120.0 * dt_s);
        Self { min_cutoff_hz: cutoff_hz, beta: 100.0, derivative_cutoff_hz: cutoff_hz }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`PoseError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), PoseError> {
        for (field, value) in [
            ("min_cutoff_hz", self.min_cutoff_hz),
            ("derivative_cutoff_hz", self.derivative_cutoff_hz),
        ] {
            check(value > 0.0 && value.is_finite(), field, value.into(), "(0, inf) Hz")?;
        }
        let beta = self.beta;
        check(beta >= 0.0 && beta.is_finite(), "beta", beta.into(), "[0, inf)")
    }
}

/// Smoothing factor of a first-order low-pass filter with `cutoff_hz` at time step `dt_s`.
fn alpha(cutoff_hz: f32, dt_s: f32) -> f32 {
    let tau = 1.0 / (2.0 * std::f32::consts::PI * cutoff_hz);
    1.0 / (1.0 + tau / dt_s)
}

/// A One Euro filter of a 3D point (each axis filtered, the cutoff driven by the speed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OneEuroFilter {
    config: OneEuroConfig,
    state: Option<(Vec3, Vec3)>,
    /// Time since the last sample, seconds (grows while the joint is lost).
    unseen_s: f32,
}

impl OneEuroFilter {
    /// A filter that has seen nothing yet.
    pub fn new(config: OneEuroConfig) -> Self {
        Self { config, state: None, unseen_s: 0.0 }
    }

    /// Filters `x` observed `dt_s` seconds after the previous sample (or the previous
    /// [`OneEuroFilter::skip`]).
    pub fn filter(&mut self, x: Vec3, dt_s: f32) -> Vec3 {
        let dt_s = dt_s + std::mem::take(&mut self.unseen_s);
        let Some((previous, previous_speed)) = self.state else {
            self.state = Some((x, Vec3::ZERO));
            return x;
        };
        let c = &self.config;
        let speed = (x - previous) / dt_s;
        let speed = previous_speed.lerp(speed, alpha(c.derivative_cutoff_hz, dt_s));
        let cutoff = Vec3::splat(c.min_cutoff_hz) + c.beta * speed.abs();
        let a = Vec3::new(alpha(cutoff.x, dt_s), alpha(cutoff.y, dt_s), alpha(cutoff.z, dt_s));
        let smoothed = previous + a * (x - previous);
        self.state = Some((smoothed, speed));
        smoothed
    }

    /// Lets `dt_s` seconds pass without a sample; returns the last output, if any.
    pub fn skip(&mut self, dt_s: f32) -> Option<Vec3> {
        self.unseen_s += dt_s;
        self.last()
    }

    /// The last output, if any.
    pub fn last(&self) -> Option<Vec3> {
        self.state.map(|(x, _)| x)
    }
}

/// Smooths a whole pose over time; a lost (or non-finite) joint is filled with its last
/// smoothed value (and stays lost until it has been seen once), for at most
/// [`PoseSmoother::fill_limit`] frames in a row if one is set. When it comes back, the time
/// since it was last seen is used, so the gap does not look like a jump.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseSmoother {
    filters: Vec<OneEuroFilter>,
    /// Frames each joint has been lost in a row.
    missed: Vec<usize>,
    /// Longest run of lost frames that is filled (`None`: every run).
    fill_limit: Option<usize>,
}

impl PoseSmoother {
    /// A smoother for `joints` joints.
    ///
    /// # Errors
    /// An invalid `config`.
    pub fn new(joints: usize, config: OneEuroConfig) -> Result<Self, PoseError> {
        config.validate()?;
        Ok(Self {
            filters: vec![OneEuroFilter::new(config); joints],
            missed: vec![0; joints],
            fill_limit: None,
        })
    }

    /// Fills a lost joint only for its first `frames` lost frames in a row (0: never; the
    /// paper's temporal fusion fills from the last frame, i.e. 1); `None` fills every gap.
    pub fn fill_limit(mut self, frames: Option<usize>) -> Self {
        self.fill_limit = frames;
        self
    }

    /// Filters one frame observed `dt_s` seconds after the previous one.
    ///
    /// # Errors
    /// [`PoseError::JointCountMismatch`] for a frame of the wrong size, and
    /// [`PoseError::InvalidConfig`] for a non-positive `dt_s`.
    pub fn step(
        &mut self,
        frame: &[Option<Vec3>],
        dt_s: f32,
    ) -> Result<Vec<Option<Vec3>>, PoseError> {
        if frame.len() != self.filters.len() {
            return Err(PoseError::JointCountMismatch {
                what: "frame".into(),
                expected: self.filters.len(),
                got: frame.len(),
            });
        }
        check(dt_s > 0.0 && dt_s.is_finite(), "dt_s", dt_s.into(), "(0, inf) s")?;
        let limit = self.fill_limit.unwrap_or(usize::MAX);
        Ok(self
            .filters
            .iter_mut()
            .zip(&mut self.missed)
            .zip(frame)
            .map(|((filter, missed), joint)| match joint {
                // A non-finite position counts as lost, so it cannot poison the filter.
                Some(x) if x.is_finite() => {
                    *missed = 0;
                    Some(filter.filter(*x, dt_s))
                }
                _ => {
                    *missed = missed.saturating_add(1);
                    filter.skip(dt_s).filter(|_| *missed <= limit)
                }
            })
            .collect())
    }

    /// Forgets every joint (start of a new episode).
    pub fn reset(&mut self) {
        for filter in &mut self.filters {
            filter.state = None;
            filter.unseen_s = 0.0;
        }
        self.missed.fill(0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The authors' filter on one axis: centimetres, step `k` stamped `k / 120` s, speed from
    /// the previous smoothed value (as here).
    fn authors_filter(samples_cm: &[f32]) -> Vec<f32> {
        let te = 1.0 / 120.0;
        let (mut x, mut dx) = (samples_cm[0], 0.0);
        let mut out = vec![x];
        for &v in &samples_cm[1..] {
            dx += alpha(1.0, te) * ((v - x) / te - dx);
            x += alpha(1.0 + dx.abs(), te) * (v - x);
            out.push(x);
        }
        out
    }

    #[test]
    fn the_authors_baseline_is_their_filter_in_metres_at_the_real_step() {
        let dt = 0.2;
        let samples_cm: Vec<f32> =
            (0..40).map(|k| 120.0 * k as f32 * dt + if k % 3 == 0 { 4.0 } else { -2.0 }).collect();
        let mut ours = OneEuroFilter::new(OneEuroConfig::authors_baseline(dt));
        for (k, expected_cm) in authors_filter(&samples_cm).into_iter().enumerate() {
            let got = ours.filter(Vec3::splat(samples_cm[k] / 100.0), dt);
            assert!(
                (got.x * 100.0 - expected_cm).abs() < 1e-3 * expected_cm.abs().max(1.0),
                "step {k}: {} cm vs {expected_cm} cm",
                got.x * 100.0
            );
        }
    }

    #[test]
    fn smooths_noise_and_follows_a_step_and_fills_gaps() {
        let mut smoother = PoseSmoother::new(1, OneEuroConfig::default()).unwrap();
        let dt = 0.2;
        // Alternating noise of +-5 cm around 1 m is damped.
        let mut last = None;
        for k in 0..50 {
            let x = Vec3::splat(1.0 + if k % 2 == 0 { 0.05 } else { -0.05 });
            last = smoother.step(&[Some(x)], dt).unwrap()[0];
        }
        let deviation = (last.unwrap() - Vec3::ONE).abs().max_element();
        assert!(deviation < 0.05, "deviation {deviation}");
        // A lost joint keeps its last value.
        assert_eq!(smoother.step(&[None], dt).unwrap()[0], last);
        // A step is followed within a few frames.
        let mut y = Vec3::ZERO;
        for _ in 0..15 {
            y = smoother.step(&[Some(Vec3::splat(3.0))], dt).unwrap()[0].unwrap();
        }
        assert!((y - Vec3::splat(3.0)).length() < 0.05, "{y}");
        // A NaN is a lost joint, not a poison.
        assert_eq!(smoother.step(&[Some(Vec3::NAN)], dt).unwrap()[0], Some(y));
        let back = smoother.step(&[Some(Vec3::splat(3.0))], dt).unwrap()[0].unwrap();
        assert!(back.is_finite());
        // After a long gap the filter uses the whole gap: a slow drift is followed, not damped
        // as a jump.
        let mut filter = OneEuroFilter::new(OneEuroConfig::default());
        filter.filter(Vec3::ZERO, dt);
        for _ in 0..10 {
            filter.skip(dt);
        }
        let after_gap = filter.filter(Vec3::X, dt);
        let mut no_gap = OneEuroFilter::new(OneEuroConfig::default());
        no_gap.filter(Vec3::ZERO, dt);
        let immediate = no_gap.filter(Vec3::X, dt);
        assert!(after_gap.x > immediate.x, "{after_gap} vs {immediate}");
        smoother.reset();
        assert_eq!(smoother.step(&[None], dt).unwrap()[0], None, "never seen since reset");
        assert!(smoother.step(&[None, None], dt).is_err());
        // With a fill limit, a joint is filled for that many lost frames in a row, then lost,
        // and filled again after it is seen.
        let mut limited =
            PoseSmoother::new(1, OneEuroConfig::default()).unwrap().fill_limit(Some(2));
        limited.step(&[Some(Vec3::ONE)], dt).unwrap();
        let filled: Vec<bool> =
            (0..4).map(|_| limited.step(&[None], dt).unwrap()[0].is_some()).collect();
        assert_eq!(filled, [true, true, false, false]);
        limited.step(&[Some(Vec3::ONE)], dt).unwrap();
        assert!(limited.step(&[None], dt).unwrap()[0].is_some());
        let mut never = PoseSmoother::new(1, OneEuroConfig::default()).unwrap().fill_limit(Some(0));
        never.step(&[Some(Vec3::ONE)], dt).unwrap();
        assert_eq!(never.step(&[None], dt).unwrap()[0], None);
        assert!(
            PoseSmoother::new(1, OneEuroConfig { beta: -1.0, ..OneEuroConfig::default() }).is_err()
        );
    }
}
