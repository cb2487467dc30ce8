//! The activepose world: scenes, terrain, human bodies and their motion, and the crowd.
//!
//! ```
//! use activepose_sim::crowd::{Crowd, CrowdConfig};
//! use activepose_sim::scene::Scene;
//!
//! let scene = Scene::builtin("blank").unwrap();
//! let mut crowd = Crowd::new(&scene, 6, &CrowdConfig::default(), 7).unwrap();
//! for _ in 0..50 {
//!     crowd.step(&scene, 0.2);
//! }
//! // Everyone stays in the walking area and nobody walks through anybody.
//! assert!(crowd.people().iter().all(|p| scene.config.area.scaled(1.01).contains(p.position)));
//! ```
//!
//! Units and frames are those of `activepose_geometry`: metres, seconds, radians, world
//! `z` up. Randomness comes from separate seeded streams per purpose (spawn, goals, bodies),
//! so the same seed gives the same world bit for bit.

mod error;

pub mod actions;
pub mod body;
pub mod clip;
pub mod comms;
pub mod crowd;
pub mod drone;
pub mod gait;
pub mod motion;
pub mod perception;
pub mod scene;
pub mod streams;
pub mod terrain;
pub mod world;

pub use error::SimError;
