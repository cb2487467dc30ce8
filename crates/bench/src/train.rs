//! Speed measurements of the trainer (`activepose bench train`): one PPO + WDL minibatch step
//! on the shapes of `scripts/torch_minibatch.py`, one acting step for 5 agents.

use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use activepose_train::TrainError;
use activepose_train::fixtures::{reference_coefficients, reference_shape, synthetic_minibatch};
use activepose_train::learner::{AdamSettings, Learner, Network};

/// Results of [`minibatch_and_inference`].
#[derive(Debug, Clone, Serialize)]
pub struct NetworkTimings {
    /// Parameters of the network.
    pub parameters: usize,
    /// Median of one minibatch step (forward, backward, clipping, Adam), milliseconds.
    pub minibatch_step_ms: f64,
    /// Minibatch steps timed (after 5 warm-up steps).
    pub minibatch_steps_timed: usize,
    /// Threads the minibatch was split over.
    pub threads: usize,
    /// Median of one acting step for 5 agents (LSTM state carried), microseconds.
    pub inference_5_agents_us: f64,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[v.len() / 2]
}

/// Times `steps` minibatch steps (after 5 warm-ups) of 14 x 25 samples split over `threads`,
/// and 600 acting steps of 5 agents (median of the last 500).
///
/// # Errors
/// A non-finite loss (a bug: the data are well scaled).
pub fn minibatch_and_inference(steps: usize, threads: usize) -> Result<NetworkTimings, TrainError> {
    let shape = reference_shape();
    let mut learner = Learner::new(shape, 0, AdamSettings::default());
    let batch = synthetic_minibatch(&shape, 14, 25, 1);
    let coefficients = reference_coefficients();
    let mut times = Vec::new();
    for i in 0..steps + 5 {
        let start = Instant::now();
        learner.step(&batch, &coefficients, 5e-4, 50.0, threads)?;
        if i >= 5 {
            times.push(start.elapsed().as_secs_f64() * 1e3);
        }
    }
    let agents = 5;
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let obs: Vec<f32> =
        (0..agents * shape.observation).map(|_| rng.random_range(-1.0..1.0)).collect();
    let states: Vec<f32> = (0..agents * shape.state).map(|_| rng.random_range(-1.0..1.0)).collect();
    let (mut h, mut c) = (vec![0.0; agents * shape.hidden], vec![0.0; agents * shape.hidden]);
    let keep = vec![1.0; agents];
    let mut latencies = Vec::new();
    for i in 0..600 {
        let start = Instant::now();
        let out = learner.act(&obs, &states, &keep, &mut h, &mut c);
        std::hint::black_box(out);
        if i >= 100 {
            latencies.push(start.elapsed().as_secs_f64() * 1e6);
        }
    }
    Ok(NetworkTimings {
        parameters: learner.parameters(),
        minibatch_step_ms: median(times),
        minibatch_steps_timed: steps,
        threads,
        inference_5_agents_us: median(latencies),
    })
}

/// Results of [`end_to_end`].
#[derive(Debug, Clone, Serialize)]
pub struct EndToEnd {
    /// Env steps per second of whole iterations (rollout and update), 3 cameras, the paper's
    /// batch (28 instances x 25 steps, 16 passes of 14-sequence minibatches).
    pub end_to_end_env_steps_per_s: f64,
    /// Minutes a 700k-step run would take at that rate.
    pub projected_minutes_700k: f64,
    /// Iterations timed (after one warm-up iteration).
    pub iterations_timed: u64,
}

/// Times `iterations` training iterations (after one warm-up) of the default config (3
/// cameras, CTCR, WDL, random starts) in the blank scene.
///
/// # Errors
/// Env or training errors.
pub fn end_to_end(iterations: u64, threads: usize) -> Result<EndToEnd, TrainError> {
    let mut config = activepose_train::config::TrainConfig { threads, ..Default::default() };
    config.env.world.placement = activepose_sim::world::Placement::Random;
    let scene = std::sync::Arc::new(
        activepose_sim::scene::Scene::builtin("blank").map_err(|e| TrainError::Env(e.into()))?,
    );
    let mut trainer = activepose_train::trainer::Trainer::new(config.clone(), scene)?;
    trainer.iterate()?;
    let start = Instant::now();
    for _ in 0..iterations {
        trainer.iterate()?;
    }
    let seconds = start.elapsed().as_secs_f64();
    let rate = (iterations * config.steps_per_iteration()) as f64 / seconds;
    Ok(EndToEnd {
        end_to_end_env_steps_per_s: rate,
        projected_minutes_700k: 700_000.0 / rate / 60.0,
        iterations_timed: iterations,
    })
}

/// Results of [`trained_against_fresh`].
#[derive(Debug, Clone, Serialize)]
pub struct TrainedAgainstFresh {
    /// Median minibatch step of a fresh network, milliseconds.
    pub fresh_step_ms: f64,
    /// Median minibatch step of the checkpoint's network with its Adam state, milliseconds.
    pub trained_step_ms: f64,
    /// Median minibatch step of the checkpoint's network with a fresh Adam state.
    pub trained_fresh_adam_step_ms: f64,
}

/// Times minibatch steps (the same synthetic minibatch, a learning rate too small to change
/// anything) of a fresh network and of a trained checkpoint's (of the reference shape), in
/// alternating rounds: the data are the same, so a difference comes from the parameters'
/// and Adam's values (for example denormal numbers, which CPUs compute slowly).
///
/// # Errors
/// A checkpoint that is not of the reference shape, or unreadable.
pub fn trained_against_fresh(
    checkpoint: &std::path::Path,
    steps: usize,
    threads: usize,
) -> Result<TrainedAgainstFresh, TrainError> {
    let dir = activepose_train::checkpoint::locate(checkpoint)?;
    let read = |name: &str| {
        let path = dir.join(name);
        std::fs::read(&path)
            .map_err(|source| TrainError::Io { path: path.display().to_string(), source })
    };
    let (model, optimizer) = (read("model.bpk")?, read("optimizer.bin")?);
    let shape = reference_shape();
    let adam = AdamSettings::default();
    let mut fresh = Learner::new(shape, 0, adam);
    let mut trained = Learner::from_bytes(shape, adam, &model, Some(&optimizer))?;
    let mut trained_fresh_adam = Learner::from_bytes(shape, adam, &model, None)?;
    let batch = synthetic_minibatch(&shape, 14, 25, 1);
    let coefficients = reference_coefficients();
    let mut times = [Vec::new(), Vec::new(), Vec::new()];
    for round in 0..steps + 2 {
        for (k, learner) in
            [&mut fresh, &mut trained, &mut trained_fresh_adam].into_iter().enumerate()
        {
            let start = Instant::now();
            learner.step(&batch, &coefficients, 1e-12, 50.0, threads)?;
            if round >= 2 {
                times[k].push(start.elapsed().as_secs_f64() * 1e3);
            }
        }
    }
    let [a, b, c] = times;
    Ok(TrainedAgainstFresh {
        fresh_step_ms: median(a),
        trained_step_ms: median(b),
        trained_fresh_adam_step_ms: median(c),
    })
}
