//! The team reward `r(X)` of a camera set: 1 minus the Geman-McClure-smoothed error of the
//! target triangulated from those cameras alone.

use serde::{Deserialize, Serialize};

use crate::PoseError;
use crate::error::check;

/// Geman-McClure value of a lost joint (the function's supremum).
pub const LOST_JOINT_GM: f64 = 2.0;

/// How joint errors are folded into the team reward.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RewardAggregation {
    /// `1 - mean_j GM(e_j)`: Geman-McClure of each joint's error, then the mean (the
    /// authors' code). **Default.**
    #[default]
    PerJoint,
    /// `1 - GM(MPJPE)` over the reconstructed joints (the paper's formula). Lost joints enter
    /// with weight `lost / joints` at `GM = 2`, so the two options agree on lost joints.
    Mpjpe,
}

/// Settings of the team reward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Scale `c` of the Geman-McClure function, millimetres. Paper: 50 mm.
    pub gm_scale_mm: f64,
    /// Per-joint or MPJPE aggregation.
    pub aggregation: RewardAggregation,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self { gm_scale_mm: 50.0, aggregation: RewardAggregation::PerJoint }
    }
}

impl RewardConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`PoseError::InvalidConfig`] for a non-positive or non-finite `gm_scale_mm`.
    pub fn validate(&self) -> Result<(), PoseError> {
        let scale = self.gm_scale_mm;
        check(scale > 0.0 && scale.is_finite(), "gm_scale_mm", scale, "(0, inf) mm")
    }

    /// `GM(e) = 2 (e/c)^2 / ((e/c)^2 + 4)` for an error in millimetres; in `[0, 2)`.
    #[inline]
    pub fn geman_mcclure(&self, error_mm: f64) -> f64 {
        self.geman_mcclure_of_squared(error_mm * error_mm)
    }

    /// [`RewardConfig::geman_mcclure`] of an error given as its square, `mm^2` (saves the
    /// square root on hot paths).
    #[inline]
    pub fn geman_mcclure_of_squared(&self, error_squared_mm2: f64) -> f64 {
        let x2 = error_squared_mm2 / (self.gm_scale_mm * self.gm_scale_mm);
        if x2.is_finite() { 2.0 * x2 / (x2 + 4.0) } else { LOST_JOINT_GM }
    }

    /// The team reward from per-joint errors (millimetres, `None` for a lost joint) of a set
    /// of `cameras` cameras: `0` for fewer than two cameras, else `1 - aggregate GM`, in
    /// `(-1, 1]`. With no joints at all the reward is `0`.
    pub fn team_reward(&self, cameras: usize, joint_errors_mm: &[Option<f64>]) -> f64 {
        if cameras <= 1 || joint_errors_mm.is_empty() {
            return 0.0;
        }
        let joints = joint_errors_mm.len() as f64;
        match self.aggregation {
            RewardAggregation::PerJoint => {
                let sum: f64 = joint_errors_mm
                    .iter()
                    .map(|e| e.map_or(LOST_JOINT_GM, |e| self.geman_mcclure(e)))
                    .sum();
                1.0 - sum / joints
            }
            RewardAggregation::Mpjpe => {
                let found: Vec<f64> = joint_errors_mm.iter().flatten().copied().collect();
                let lost = joints - found.len() as f64;
                let found_gm = if found.is_empty() {
                    0.0
                } else {
                    self.geman_mcclure(found.iter().sum::<f64>() / found.len() as f64)
                };
                1.0 - (found.len() as f64 * found_gm + lost * LOST_JOINT_GM) / joints
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geman_mcclure_matches_the_formula() {
        let config = RewardConfig::default();
        assert_eq!(config.geman_mcclure(0.0), 0.0);
        // e = c: 2 * 1 / (1 + 4) = 0.4; e = 2c: 2 * 4 / 8 = 1.
        assert!((config.geman_mcclure(50.0) - 0.4).abs() < 1e-12);
        assert!((config.geman_mcclure(100.0) - 1.0).abs() < 1e-12);
        assert!(config.geman_mcclure(1e9) < 2.0 && config.geman_mcclure(1e9) > 1.999);
        assert_eq!(config.geman_mcclure(f64::INFINITY), LOST_JOINT_GM);
    }

    #[test]
    fn team_reward_rules() {
        let config = RewardConfig::default();
        assert_eq!(config.team_reward(1, &[Some(0.0); 14]), 0.0, "one camera scores zero");
        assert_eq!(config.team_reward(3, &[Some(0.0); 14]), 1.0);
        assert_eq!(config.team_reward(3, &[None; 14]), -1.0, "all lost");
        let mixed = [Some(50.0), None];
        assert!((config.team_reward(2, &mixed) - (1.0 - (0.4 + 2.0) / 2.0)).abs() < 1e-12);
        let mpjpe = RewardConfig { aggregation: RewardAggregation::Mpjpe, ..config };
        // Errors 0 and 100 mm: per joint 1 - (0 + 1) / 2 = 0.5; MPJPE 50 mm gives 1 - 0.4.
        assert!((config.team_reward(2, &[Some(0.0), Some(100.0)]) - 0.5).abs() < 1e-12);
        assert!((mpjpe.team_reward(2, &[Some(0.0), Some(100.0)]) - 0.6).abs() < 1e-12);
        assert!((mpjpe.team_reward(2, &mixed) - config.team_reward(2, &mixed)).abs() < 1e-12);
        assert!(RewardConfig { gm_scale_mm: 0.0, ..config }.validate().is_err());
    }
}
