//! How fast whole world steps run (`activepose bench sim`): crowd, cameras, perception, the
//! team's triangulation and CTCR, one thread, under random actions.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use crate::core::median_call_us;
use activepose_pose::shapley::ShapleyMethod;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use activepose_sim::SimError;
use activepose_sim::scene::Scene;
use activepose_sim::world::{World, WorldConfig};

/// Steps per second of a world of `cameras` and `humans` in `scene`, CTCR by `shapley`, under
/// uniformly random actions, a new episode every 500 steps; measured for at least `min_time`.
///
/// # Errors
/// A team or crowd size the world rejects.
pub fn world_steps_per_s(
    scene: &Arc<Scene>,
    cameras: usize,
    humans: usize,
    shapley: ShapleyMethod,
    min_time: Duration,
) -> Result<f64, SimError> {
    let config = WorldConfig { cameras, humans, shapley, ..WorldConfig::default() };
    let mut world = World::new(scene.clone(), config, 0)?;
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut episode = 0;
    let us = median_call_us(min_time, || {
        if world.steps() >= 500 {
            episode += 1;
            world.reset(episode).expect("the crowd fits");
        }
        let choices: Vec<usize> = (0..cameras * 3).map(|_| rng.random_range(0..3)).collect();
        let actions = world.config().action_space.check(&choices, cameras).expect("in range");
        std::hint::black_box(world.step(&actions).expect("valid actions"));
    });
    Ok(1e6 / us)
}

/// World speed over team and crowd sizes.
#[derive(Debug, Clone, Serialize)]
pub struct SimReport {
    /// The scene's name.
    pub scene: String,
    /// The CTCR method of every measurement.
    pub shapley: ShapleyMethod,
    /// Steps per second at 5 cameras and 7 people: the headline figure.
    pub env_steps_per_s: f64,
    /// `table[cameras][humans]`: steps per second.
    pub table: BTreeMap<usize, BTreeMap<usize, f64>>,
}

/// [`world_steps_per_s`] at 5 cameras and 7 people, then at every pair of `cameras` and
/// `humans`.
///
/// # Errors
/// A team or crowd size the world rejects.
pub fn sim_report(
    scene: &Arc<Scene>,
    cameras: &[usize],
    humans: &[usize],
    shapley: ShapleyMethod,
    min_time: Duration,
) -> Result<SimReport, SimError> {
    let env_steps_per_s = world_steps_per_s(scene, 5, 7, shapley, min_time)?;
    let mut table = BTreeMap::new();
    for &c in cameras {
        let mut row = BTreeMap::new();
        for &h in humans {
            row.insert(h, world_steps_per_s(scene, c, h, shapley, min_time)?);
        }
        table.insert(c, row);
    }
    Ok(SimReport { scene: scene.config.name.clone(), shapley, env_steps_per_s, table })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_sim_report_fills_its_table() {
        let scene = Arc::new(Scene::builtin("blank").unwrap());
        let report =
            sim_report(&scene, &[2, 3], &[1], ShapleyMethod::default(), Duration::from_millis(1))
                .unwrap();
        assert_eq!(report.table.len(), 2);
        assert!(report.table.values().all(|row| row[&1] > 0.0));
        assert!(report.env_steps_per_s > 0.0);
        let too_many = world_steps_per_s(&scene, 2, 9, ShapleyMethod::default(), Duration::ZERO);
        assert!(too_many.is_err(), "nine people do not fit a world");
    }
}
