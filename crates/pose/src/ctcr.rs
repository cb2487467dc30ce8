//! CTCR: the Collaborative Triangulation Contribution Reward of each camera, `n * phi(i)`,
//! where `phi` is the Shapley value of the team reward of the target triangulated from each
//! camera subset.
//!
//! ```
//! use activepose_geometry::{Camera, CameraPose, Intrinsics};
//! use activepose_pose::{ctcr::{ctcr, TriangulationGame}, reward::RewardConfig};
//! use activepose_pose::shapley::ShapleyMethod;
//! use activepose_pose::triangulation::{Keypoint, TriangulationConfig, View};
//! use glam::Vec3;
//!
//! let truth = activepose_pose::skeleton::rest_pose(1.75);
//! let cameras: Vec<Camera> = [(4.0, 0.0), (0.0, 4.0), (-4.0, 0.0)]
//!     .map(|(x, y)| {
//!         let pose = CameraPose::looking_at(Vec3::new(x, y, 2.5), Vec3::new(0.0, 0.0, 1.0)).unwrap();
//!         Camera::from_pose(Intrinsics::default(), &pose)
//!     })
//!     .to_vec();
//! let projections: Vec<_> = cameras.iter().map(Camera::projection_matrix).collect();
//! let detections: Vec<Vec<Keypoint>> = cameras
//!     .iter()
//!     .map(|c| truth.iter().map(|p| Keypoint::detected(c.project(*p).unwrap(), 0.9)).collect())
//!     .collect();
//! let views: Vec<View> = projections.iter().zip(&detections)
//!     .map(|(p, k)| View { projection: p, keypoints: k })
//!     .collect();
//! let mut game = TriangulationGame::new(&views, &truth, &TriangulationConfig::default(), &RewardConfig::default()).unwrap();
//! let result = ctcr(&mut game, &ShapleyMethod::Exact).unwrap();
//! // Noise-free views reconstruct exactly: r = 1, shared equally.
//! assert!((result.team_reward - 1.0).abs() < 1e-6);
//! assert!(result.ctcr.iter().all(|c| (c - 1.0).abs() < 1e-6));
//! ```

use glam::{DVec3, Vec3};
use serde::{Deserialize, Serialize};

use crate::reward::{RewardAggregation, RewardConfig};
use crate::shapley::{CoalitionGame, ShapleyEstimate, ShapleyMethod, shapley};
use crate::triangulation::{
    DltSolver, NormalBlock, Triangulation, TriangulationConfig, View, joint_count,
    triangulated_joint, view_block,
};
use crate::{PoseError, ViewSet};

/// Views whose partial block sums [`SplitSums`] tables directly; the rest get a second
/// table, and a coalition's block is the sum of one entry of each.
const LOW_TABLE_BITS: usize = 12;

/// The team reward of every camera subset as a coalition game.
///
/// Holds each view's DLT normal-equation block per joint, so a subset's triangulation is
/// the solution of the sum of its members' blocks. Subsets use the DLT of
/// [`TriangulationConfig`] (uniform or confidence-weighted), not RANSAC.
#[derive(Debug, Clone)]
pub struct TriangulationGame {
    views: usize,
    joints: usize,
    /// `blocks[joint * views + view]`; zero where the keypoint is not usable.
    blocks: Vec<NormalBlock>,
    /// Per joint, the views whose keypoint is usable.
    usable: Vec<ViewSet>,
    ground_truth: Vec<DVec3>,
    reward: RewardConfig,
    solver: DltSolver,
    /// [`TriangulationConfig::reject_behind_cameras`] of the loaded views.
    reject_behind_cameras: bool,
    /// Scratch: per-joint error of the coalition being valued, millimetres.
    errors: Vec<Option<f64>>,
    /// The whole team's DLT point per joint, once solved since the last load.
    team: Option<Vec<Option<DVec3>>>,
    /// Scratch: per-joint running block sums.
    running: Vec<NormalBlock>,
    /// Scratch of the per-joint Shapley computation.
    scratch: per_joint::Scratch,
}

impl TriangulationGame {
    /// The game of `views` (one per camera) against the target's true joints.
    ///
    /// # Errors
    /// Invalid configs, views that disagree on joints or with the ground truth, a non-finite
    /// ground truth, more than 64 views, and a triangulation config asking for RANSAC
    /// ([`PoseError::Unsupported`]).
    pub fn new(
        views: &[View],
        ground_truth: &[Vec3],
        triangulation: &TriangulationConfig,
        reward: &RewardConfig,
    ) -> Result<Self, PoseError> {
        let mut game = Self {
            views: 0,
            joints: 0,
            blocks: Vec::new(),
            usable: Vec::new(),
            ground_truth: Vec::new(),
            reward: *reward,
            solver: triangulation.solver,
            reject_behind_cameras: triangulation.reject_behind_cameras,
            errors: Vec::new(),
            team: None,
            running: Vec::new(),
            scratch: per_joint::Scratch::default(),
        };
        game.load(views, ground_truth, triangulation)?;
        Ok(game)
    }

    /// Refills the game with a new step's views and ground truth, reusing its buffers.
    ///
    /// # Errors
    /// As [`TriangulationGame::new`].
    pub fn load(
        &mut self,
        views: &[View],
        ground_truth: &[Vec3],
        triangulation: &TriangulationConfig,
    ) -> Result<(), PoseError> {
        triangulation.validate()?;
        self.reward.validate()?;
        if triangulation.ransac.is_some() {
            return Err(PoseError::Unsupported {
                what: "RANSAC in subset rewards (subsets are triangulated with the DLT)",
            });
        }
        let joints = joint_count(views)?;
        if views.is_empty() {
            return Err(PoseError::TooFew { what: "views", got: 0, min: 1 });
        }
        if let Some(joint) = ground_truth.iter().position(|p| !p.is_finite()) {
            return Err(PoseError::NonFinite { what: format!("ground truth of joint {joint}") });
        }
        if ground_truth.len() != joints {
            return Err(PoseError::JointCountMismatch {
                what: "ground truth".into(),
                expected: joints,
                got: ground_truth.len(),
            });
        }
        self.views = views.len();
        self.joints = joints;
        self.solver = triangulation.solver;
        self.reject_behind_cameras = triangulation.reject_behind_cameras;
        self.blocks.clear();
        self.usable.clear();
        for joint in 0..joints {
            let mut usable = ViewSet::EMPTY;
            for (i, view) in views.iter().enumerate() {
                let block = view_block(view, joint, triangulation);
                if block.is_some() {
                    usable = usable.with(i);
                }
                self.blocks.push(block.unwrap_or_default());
            }
            self.usable.push(usable);
        }
        self.ground_truth.clear();
        self.ground_truth.extend(ground_truth.iter().map(|p| p.as_dvec3()));
        self.errors.resize(joints, None);
        self.team = None;
        self.running.resize(joints, NormalBlock::default());
        Ok(())
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// The reward settings.
    pub fn reward_config(&self) -> &RewardConfig {
        &self.reward
    }

    #[inline]
    fn block(&self, joint: usize, view: usize) -> &NormalBlock {
        &self.blocks[joint * self.views + view]
    }

    /// The joint's error in millimetres from a summed block over `usable_count` views.
    #[inline]
    fn joint_error_mm(
        &self,
        joint: usize,
        block: &NormalBlock,
        usable_count: usize,
    ) -> Option<f64> {
        if usable_count < 2 {
            return None;
        }
        block.solve_with(self.solver).map(|p| 1000.0 * p.distance(self.ground_truth[joint]))
    }

    /// Per-joint errors (millimetres, `None` for lost) of the target triangulated from
    /// `coalition`.
    pub fn joint_errors_mm(&mut self, coalition: ViewSet) -> &[Option<f64>] {
        // The whole team's points are solved once per load (the same sums, so the same
        // numbers) and shared with `team_triangulation`.
        let whole_team = coalition == ViewSet::all(self.views);
        if whole_team {
            self.solve_team();
        }
        for joint in 0..self.joints {
            let point = match &self.team {
                Some(team) if whole_team => team[joint],
                _ => self.point_of(joint, coalition.intersection(self.usable[joint])),
            };
            self.errors[joint] = point.map(|p| 1000.0 * p.distance(self.ground_truth[joint]));
        }
        &self.errors
    }

    /// The DLT point of `joint` from the views `members` (all usable): `None` for fewer than
    /// two, or degenerate views.
    fn point_of(&self, joint: usize, members: ViewSet) -> Option<DVec3> {
        if members.len() < 2 {
            return None;
        }
        let mut block = NormalBlock::default();
        for view in members.iter() {
            block += *self.block(joint, view);
        }
        block.solve_with(self.solver)
    }

    /// Solves the whole team's DLT point of each joint from the loaded blocks, once per load.
    fn solve_team(&mut self) {
        if self.team.is_none() {
            let points =
                (0..self.joints).map(|joint| self.point_of(joint, self.usable[joint])).collect();
            self.team = Some(points);
        }
    }

    /// The whole team's triangulation of the loaded views: bit for bit what
    /// [`crate::triangulation::triangulate`] returns for `views` with the (DLT) config they
    /// were loaded with, from the blocks already built. The whole team's reward then reuses
    /// the same points. `views` must be the views last loaded.
    pub fn team_triangulation(&mut self, views: &[View]) -> Triangulation {
        self.solve_team();
        let team = self.team.as_deref().unwrap_or_default();
        Triangulation {
            joints: team
                .iter()
                .zip(&self.usable)
                .enumerate()
                .map(|(joint, (point, usable))| {
                    point.and_then(|p| {
                        triangulated_joint(views, joint, *usable, p, self.reject_behind_cameras)
                    })
                })
                .collect(),
        }
    }
}

impl CoalitionGame for TriangulationGame {
    fn players(&self) -> usize {
        self.views
    }

    fn value(&mut self, coalition: ViewSet) -> f64 {
        if coalition.len() < 2 {
            return 0.0;
        }
        self.joint_errors_mm(coalition);
        self.reward.team_reward(coalition.len(), &self.errors)
    }

    fn growing_values(&mut self, base: ViewSet, order: &[usize], out: &mut [f64]) {
        for joint in 0..self.joints {
            let mut sum = NormalBlock::default();
            for view in base.intersection(self.usable[joint]).iter() {
                sum += *self.block(joint, view);
            }
            self.running[joint] = sum;
        }
        let mut coalition = base;
        for (k, &player) in order.iter().enumerate() {
            coalition = coalition.with(player);
            for joint in 0..self.joints {
                if self.usable[joint].contains(player) {
                    let block = *self.block(joint, player);
                    self.running[joint] += block;
                }
                let count = coalition.intersection(self.usable[joint]).len();
                self.errors[joint] = self.joint_error_mm(joint, &self.running[joint], count);
            }
            out[k] = self.reward.team_reward(coalition.len(), &self.errors);
        }
    }

    fn all_values(&mut self, out: &mut Vec<f64>) {
        let sums: Vec<SplitSums> = (0..self.joints)
            .map(|joint| SplitSums::new(&self.blocks[joint * self.views..(joint + 1) * self.views]))
            .collect();
        out.clear();
        out.reserve(1 << self.views);
        for bits in 0..1u64 << self.views {
            let coalition = ViewSet(bits);
            if coalition.len() < 2 {
                out.push(0.0);
                continue;
            }
            for (joint, sums) in sums.iter().enumerate() {
                let count = coalition.intersection(self.usable[joint]).len();
                self.errors[joint] = self.joint_error_mm(joint, &sums.sum(bits), count);
            }
            out.push(self.reward.team_reward(coalition.len(), &self.errors));
        }
    }
}

/// The sum of the blocks of any subset of up to 64 views in one addition: partial sums over
/// the low [`LOW_TABLE_BITS`] views and over the rest, `2^low + 2^high` entries in all.
struct SplitSums {
    low: Vec<NormalBlock>,
    high: Vec<NormalBlock>,
    low_bits: usize,
}

impl SplitSums {
    fn new(blocks: &[NormalBlock]) -> Self {
        let low_bits = blocks.len().min(LOW_TABLE_BITS);
        let table = |blocks: &[NormalBlock]| {
            let mut sums = vec![NormalBlock::default(); 1 << blocks.len()];
            for s in 1..sums.len() {
                sums[s] = sums[s & (s - 1)] + blocks[s.trailing_zeros() as usize];
            }
            sums
        };
        Self { low: table(&blocks[..low_bits]), high: table(&blocks[low_bits..]), low_bits }
    }

    #[inline]
    fn sum(&self, bits: u64) -> NormalBlock {
        let low_mask = (1u64 << self.low_bits) - 1;
        self.low[(bits & low_mask) as usize] + self.high[(bits >> self.low_bits) as usize]
    }
}

/// Team reward, Shapley values and CTCR of every camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ctcr {
    /// `r(N)`, the team reward of all cameras together.
    pub team_reward: f64,
    /// `phi(i)` per camera; they sum to `r(N)` (exactly, or in expectation when sampled).
    pub shapley: Vec<f64>,
    /// `n * phi(i)` per camera, on the scale of the team reward.
    pub ctcr: Vec<f64>,
    /// Standard error of each Shapley value when sampled with two orders or more.
    pub standard_error: Option<Vec<f64>>,
    /// Random orders used by the sampler (`0`: exact).
    pub orders: usize,
}

impl TriangulationGame {
    /// Shapley values of the team reward by `method`.
    ///
    /// With per-joint aggregation the team reward splits into per-joint games (see
    /// `per_joint`), and `method` applies to each joint's game among the views that see it:
    /// exact results are identical, sampled ones have far less variance at the same cost.
    /// With MPJPE aggregation the whole-team game is used.
    ///
    /// # Errors
    /// See [`shapley`].
    pub fn shapley(&mut self, method: &ShapleyMethod) -> Result<ShapleyEstimate, PoseError> {
        match self.reward.aggregation {
            RewardAggregation::PerJoint => {
                let mut scratch = std::mem::take(&mut self.scratch);
                let result = per_joint::per_joint_shapley(self, method, &mut scratch);
                self.scratch = scratch;
                result
            }
            RewardAggregation::Mpjpe => shapley(self, method),
        }
    }
}

/// CTCR of every camera of `game`.
///
/// # Errors
/// See [`shapley`].
pub fn ctcr(game: &mut TriangulationGame, method: &ShapleyMethod) -> Result<Ctcr, PoseError> {
    let estimate = game.shapley(method)?;
    Ok(ctcr_from_shapley(estimate, game.value(ViewSet::all(game.players()))))
}

/// CTCR from Shapley values and the grand coalition's value `team_reward`.
pub fn ctcr_from_shapley(estimate: ShapleyEstimate, team_reward: f64) -> Ctcr {
    let n = estimate.values.len();
    Ctcr {
        team_reward,
        ctcr: estimate.values.iter().map(|phi| n as f64 * phi).collect(),
        shapley: estimate.values,
        standard_error: estimate.standard_error,
        orders: estimate.orders,
    }
}

mod per_joint;
#[cfg(test)]
mod tests;
