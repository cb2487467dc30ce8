//! activepose's benchmarks, in one crate above the libraries they measure, so that a reader of
//! `pose`, `sim` or `train` meets the library and not a study of its speed. The CLI's `bench`
//! commands call them and print what they return:
//!
//! - [`core`] (`bench core`): triangulation, CTCR and the plane sweep on synthetic camera
//!   rings, and [`core::median_call_us`], the timer the others share;
//! - [`sim`] (`bench sim`): whole world steps per second under random actions;
//! - [`estimators`] (`bench ctcr`): each Shapley estimator's error against its time on the
//!   world's own reward games ([`activepose_sim::world::World::reward_game`]);
//! - [`train`] (`bench train`): the trainer's minibatch step and a 5-agent acting step;
//! - [`step`] (`bench step`): a deployed step split into its stages (the world's stage timer,
//!   `activepose_sim::world::stages`, the one hook a library keeps for its benchmarks).
//!
//! They measure the machine they run on, now: every figure that docs/benchmarks.md reports
//! is a ratio measured in one sitting, never a number a test asserts.

pub mod core;
pub mod estimators;
pub mod sim;
pub mod step;
pub mod train;
