//! How commanded moves become executed moves (the paper's robustness settings): smoothing by
//! an exponential moving average, multiplicative action noise, a control delay, and obstacle
//! collision avoidance (OCA). All off by default.

use std::collections::VecDeque;

use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::crowd::Person;

/// Obstacle collision avoidance settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OcaConfig {
    /// OCA acts while a camera is lower than this times the highest joint of anyone.
    pub height_factor: f32,
    /// People within this horizontal distance push the camera away and up, metres.
    pub human_radius_m: f32,
    /// Cameras within this distance push each other away, metres.
    pub camera_radius_m: f32,
}

impl Default for OcaConfig {
    fn default() -> Self {
        Self { height_factor: 1.5, human_radius_m: 1.5, camera_radius_m: 0.9 }
    }
}

/// Motion settings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    /// Smoothing `m_hat = m_hat + eta (m - m_hat)` of the moves, `eta` in `(0, 1]` (paper: 0.5).
    pub ema_eta: Option<f32>,
    /// Moves multiplied by a factor drawn uniformly from `[lo, hi)` (paper: `[0.8, 1.2)`).
    pub noise_range: Option<[f32; 2]>,
    /// Steps between a command and its execution.
    pub delay_steps: usize,
    /// Obstacle collision avoidance.
    pub oca: Option<OcaConfig>,
}

impl MotionConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] naming the first bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        let fail = |field: &str, value: String, allowed: &str| {
            SimError::invalid_field("motion config", field, value, allowed)
        };
        if let Some(eta) = self.ema_eta
            && !(eta > 0.0 && eta <= 1.0)
        {
            return Err(fail("ema_eta", eta.to_string(), "(0, 1]"));
        }
        if let Some([lo, hi]) = self.noise_range
            && !(0.0 <= lo && lo < hi && hi <= 3.0)
        {
            return Err(fail("noise_range", format!("[{lo}, {hi})"), "0 <= lo < hi <= 3"));
        }
        if self.delay_steps > 50 {
            return Err(fail("delay_steps", self.delay_steps.to_string(), "0..=50"));
        }
        Ok(())
    }
}

/// The executed-move state of a team.
#[derive(Debug, Clone)]
pub struct Motion {
    config: MotionConfig,
    smoothed: Vec<Vec3>,
    pending: VecDeque<Vec<Vec3>>,
    rng: ChaCha8Rng,
}

impl Motion {
    /// The motion state of `cameras` cameras, noise drawn from `seed`.
    pub fn new(config: MotionConfig, cameras: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(crate::streams::MOTION);
        Self { config, smoothed: vec![Vec3::ZERO; cameras], pending: VecDeque::new(), rng }
    }

    /// The moves executed this step for the commanded `moves` (world frame, metres), given the
    /// cameras' positions and the people. `step_m` is the usual move length.
    pub fn execute(
        &mut self,
        moves: &[Vec3],
        positions: &[Vec3],
        people: &[Person],
        step_m: f32,
    ) -> Vec<Vec3> {
        self.pending.push_back(moves.to_vec());
        let due = if self.pending.len() > self.config.delay_steps {
            self.pending.pop_front().unwrap_or_default()
        } else {
            vec![Vec3::ZERO; moves.len()]
        };
        let highest = people.iter().map(|p| p.pose.head_top.z).fold(f32::NEG_INFINITY, f32::max);
        due.iter()
            .enumerate()
            .map(|(i, &m)| {
                let mut m = m;
                if let Some(eta) = self.config.ema_eta {
                    let previous = self.smoothed[i];
                    self.smoothed[i] = previous + eta * (m - previous);
                    m = self.smoothed[i];
                }
                if let Some([lo, hi]) = self.config.noise_range {
                    m *= self.rng.random_range(lo..hi);
                }
                if let Some(oca) = self.config.oca {
                    m = avoid(m, i, positions, people, highest, step_m, &oca);
                }
                m
            })
            .collect()
    }
}

/// OCA: below `height_factor` times the highest joint, people within `human_radius_m`
/// (horizontally) push the camera away and up, cameras within `camera_radius_m` push it
/// away; the move is then rescaled to its usual length.
fn avoid(
    m: Vec3,
    i: usize,
    positions: &[Vec3],
    people: &[Person],
    highest: f32,
    step_m: f32,
    oca: &OcaConfig,
) -> Vec3 {
    let p = positions[i];
    if p.z.is_nan() || p.z >= oca.height_factor * highest {
        return m;
    }
    let mut push = Vec3::ZERO;
    for person in people {
        let away = p.truncate() - person.position;
        let d = away.length();
        if d < oca.human_radius_m {
            let horizontal = away.try_normalize().unwrap_or(Vec2::X);
            push += (1.0 - d / oca.human_radius_m) * (horizontal.extend(0.0) + Vec3::Z).normalize();
        }
    }
    for (j, other) in positions.iter().enumerate() {
        let away = p - *other;
        let d = away.length();
        if j != i && d < oca.camera_radius_m {
            push += (1.0 - d / oca.camera_radius_m) * away.try_normalize().unwrap_or(Vec3::Z);
        }
    }
    if push == Vec3::ZERO {
        return m;
    }
    let length = m.length().max(step_m);
    (m + push * step_m).try_normalize().map_or(m, |d| d * length)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_delay_and_noise() {
        let step = Vec3::new(0.3, 0.0, 0.0);
        let ema = MotionConfig { ema_eta: Some(0.5), ..MotionConfig::default() };
        let mut motion = Motion::new(ema, 1, 0);
        assert_eq!(motion.execute(&[step], &[Vec3::ZERO], &[], 0.3), vec![0.5 * step]);
        assert_eq!(motion.execute(&[step], &[Vec3::ZERO], &[], 0.3), vec![0.75 * step]);
        let delayed = MotionConfig { delay_steps: 1, ..MotionConfig::default() };
        let mut motion = Motion::new(delayed, 1, 0);
        assert_eq!(motion.execute(&[step], &[Vec3::ZERO], &[], 0.3), vec![Vec3::ZERO]);
        assert_eq!(
            motion.execute(&[-step], &[Vec3::ZERO], &[], 0.3),
            vec![step],
            "last step's command"
        );
        let noisy = MotionConfig { noise_range: Some([0.8, 1.2]), ..MotionConfig::default() };
        let mut motion = Motion::new(noisy, 1, 0);
        for _ in 0..100 {
            let x = motion.execute(&[step], &[Vec3::ZERO], &[], 0.3)[0].x;
            assert!((0.24..0.36).contains(&x));
        }
        assert!(MotionConfig { ema_eta: Some(0.0), ..MotionConfig::default() }.validate().is_err());
    }

    #[test]
    fn oca_pushes_a_low_camera_away_from_people() {
        let scene = crate::scene::Scene::builtin("blank").unwrap();
        let crowd =
            crate::crowd::Crowd::new(&scene, 1, &crate::crowd::CrowdConfig::default(), 0).unwrap();
        let person = crowd.target();
        let camera = person.position.extend(1.0) + Vec3::new(0.5, 0.0, 0.0);
        let oca = MotionConfig { oca: Some(OcaConfig::default()), ..MotionConfig::default() };
        let mut motion = Motion::new(oca, 1, 0);
        // Commanded towards the person; executed away and up, at the usual length.
        let executed =
            motion.execute(&[Vec3::new(-0.3, 0.0, 0.0)], &[camera], crowd.people(), 0.3)[0];
        assert!(executed.z > 0.0, "{executed}");
        assert!((executed.length() - 0.3).abs() < 1e-5);
        let after = camera + executed;
        assert!(
            after.truncate().distance(person.position)
                >= camera.truncate().distance(person.position) - 0.3 + 0.05
        );
        // High above everyone, OCA does nothing.
        let high = person.position.extend(3.0);
        let mut motion = Motion::new(oca, 1, 0);
        assert_eq!(
            motion.execute(&[Vec3::new(-0.3, 0.0, 0.0)], &[high], crowd.people(), 0.3)[0],
            Vec3::new(-0.3, 0.0, 0.0)
        );
    }
}
