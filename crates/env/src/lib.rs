//! The multi-agent environment `crowd_pose_v4`: camera drones capturing a target walking in a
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
    AgentInfo, CrowdPoseEnv, EnvConfig, EnvSnapshot, ResetOptions, Restored, RewardKind, Step,
};
pub use error::EnvError;
pub use spaces::Space;
pub use stream::StreamState;

/// The environment id; the version is bumped whenever a change could alter learning results.
/// v4: the team's estimate drops joints no person could have (behind a camera that saw them,
/// or metres outside the scene: `WorldConfig::reject_implausible_joints`); v3: the detector
/// refitted to the corrected evidence; v2: the detector's fit of issue 12.
pub const ENV_ID: &str = "crowd_pose_v4";
