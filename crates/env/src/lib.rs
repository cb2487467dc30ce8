//! The multi-agent environment `crowd_pose_v6`: camera drones capturing a target walking in a
//! crowd, with the parallel API of PettingZoo.
//!
//! ```
//! use std::sync::Arc;
//! use activepose_env::{CrowdPoseEnv, EnvConfig};
//! use activepose_sim::scene::Scene;
//!
//! let scene = Arc::new(Scene::builtin("blank").unwrap());
//! let mut env = CrowdPoseEnv::new(scene, EnvConfig::default(), 0).unwrap();
//! let (observations, infos) = env.reset(Some(42), None).unwrap();
//! assert_eq!(observations.len(), env.possible_agents().len());
//! let stay = vec![vec![1, 1, 1]; env.agents().len()];
//! let step = env.step(&stay).unwrap();
//! assert_eq!(step.rewards.len(), 3);
//! assert!(env.observation_space(0).contains_f32(&step.observations[0]));
//! # let _ = infos;
//! ```
//!
//! Episodes last 500 steps (a truncation) unless the target's lost-joint share stays at 0.55
//! or more for too long (a termination). `reset(Some(seed))` reseeds, `reset(None)` goes on
//! with the environment's own stream of episode seeds; the same seed gives the same episode
//! bit for bit. [`conformance::check`] runs the API checks every implementation must pass.

mod env;
mod error;
mod spaces;
mod stream;

pub mod conformance;
pub mod observation;
pub mod shaped;
pub mod vector;

pub use env::{
    CrowdPoseEnv, EnvConfig, EnvSnapshot, Outputs, ResetOptions, Restored, RestoredOutcome,
    RewardKind, Step, StepInfo, StepOutcome,
};
pub use error::EnvError;
pub use spaces::Space;
pub use stream::StreamState;

/// The environment id of the default config; the version is bumped whenever a change could
/// alter learning results ([`EnvVersion`] replays the previous one).
/// v6: a camera that neither the team's estimate nor its own image tells where the target
/// is turns to a teammate's sighting (the teammate's box, ranged by people's stature:
/// `AimedAt::TeammateBox`) before an older estimate; v5: what a deployed team can do: a camera keeps its own box of a person the team did not
/// reconstruct in its observation, turns to centre the target's box when the team has no
/// estimate (`AimSource::Estimate`), one estimate per step serves observation, aiming, reward
/// and evaluation, and action masking keeps the safe distances by default; v4: the team's
/// estimate drops joints no person could have (behind a camera that saw them,
/// or metres outside the scene: `WorldConfig::reject_implausible_joints`); v3: the detector
/// refitted to the corrected evidence; v2: the detector's fit of issue 12.
pub const ENV_ID: &str = "crowd_pose_v6";

/// The env version whose rules an [`EnvConfig`] follows where versions differ inside the env
/// (the world's own differences are world settings, which [`EnvConfig::crowd_pose_v4`] sets
/// too).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum EnvVersion {
    /// crowd_pose_v4: a person the team did not reconstruct has an all-zero observation slot,
    /// and action masking judges every camera's move against where the others stand now.
    #[serde(rename = "crowd_pose_v4")]
    CrowdPoseV4,
    /// crowd_pose_v5: this camera's box and IoT of a person stay in the slot whenever it
    /// detected them (the 3D values and the depth are zero when not reconstructed), and
    /// action masking judges the cameras' moves in order, each against the moves already
    /// allowed to the cameras before it, so that no two cameras can close in on each other in
    /// one step. Its world aims without teammates' sightings ([`EnvConfig::crowd_pose_v5`]).
    #[serde(rename = "crowd_pose_v5")]
    CrowdPoseV5,
    /// crowd_pose_v6 (**default**): crowd_pose_v5's observation and masking, in a world whose
    /// cameras also turn to a teammate's sighting of the target
    /// (`activepose_sim::world::AimSource::Estimate`).
    #[default]
    #[serde(rename = "crowd_pose_v6")]
    CrowdPoseV6,
}

impl EnvVersion {
    /// Whether this version's envs mask actions unless told otherwise (crowd_pose_v5 and
    /// v6: yes, crowd_pose_v4: no).
    pub fn masks_by_default(self) -> bool {
        self != EnvVersion::CrowdPoseV4
    }

    /// Whether an agent observes the same in envs of `self` and `other` (crowd_pose_v5 and v6
    /// differ only in their world's aiming; crowd_pose_v4's observation differs from both), so
    /// that a policy trained in one can fly in the other.
    pub fn observes_like(self, other: EnvVersion) -> bool {
        let v4 = EnvVersion::CrowdPoseV4;
        (self == v4) == (other == v4)
    }

    /// The env id of this version (`crowd_pose_v6` for the default).
    pub fn id(self) -> &'static str {
        match self {
            EnvVersion::CrowdPoseV4 => "crowd_pose_v4",
            EnvVersion::CrowdPoseV5 => "crowd_pose_v5",
            EnvVersion::CrowdPoseV6 => ENV_ID,
        }
    }
}
