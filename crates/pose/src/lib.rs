//! Skeleton, multi-view triangulation, pose metrics and the CTCR reward.
//!
//! Free of simulator types, so it runs on real multi-camera data: give it projection
//! matrices and 2D keypoints, get 3D joints, errors and each camera's contribution.
//!
//! ```
//! use activepose_pose::synthetic::{ring_scene, SyntheticNoise};
//! use activepose_pose::triangulation::{triangulate, TriangulationConfig};
//! use activepose_pose::metrics::{FrameMetrics, LostJoints};
//!
//! let scene = ring_scene(4, 4.0, SyntheticNoise::default(), 0);
//! let result = triangulate(&scene.views(), &TriangulationConfig::with_ransac()).unwrap();
//! let frame = FrameMetrics::new(&result.positions(), &scene.truth, LostJoints::Exclude).unwrap();
//! assert!(frame.mpjpe_mm.unwrap() < 100.0);
//! ```
//!
//! Modules, in the order data flows: [`skeleton`] (the 14 joints),
//! [`triangulation`] (DLT, weighted DLT, RANSAC), [`estimate`] (centre and facing),
//! [`filter`] (One Euro smoothing), [`metrics`] (MPJPE, PCK3D, success rate), [`reward`]
//! (the team reward), [`shapley`] (exact and sampled Shapley values) and [`ctcr`] (the team
//! reward of every camera subset as a game, and each camera's CTCR).

mod error;
mod viewset;

pub mod ctcr;
pub mod estimate;
pub mod filter;
pub mod metrics;
pub mod planesweep;
pub mod reward;
pub mod rig;
pub mod shapley;
pub mod skeleton;
pub mod synthetic;
pub mod triangulation;

pub use error::PoseError;
pub use viewset::ViewSet;

/// The README's Rust example, compiled and run as a doctest so it cannot rot.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeDoctests;
