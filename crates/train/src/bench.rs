//! Speed measurements of the trainer (`activepose bench train`): one PPO + WDL minibatch step
//! on the shapes of `scripts/torch_minibatch.py`, one acting step for 5 agents.

use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::learner::{AdamSettings, Learner, Network};
use crate::minibatch::{LossCoefficients, Minibatch, WdlTargets};
use crate::shape::NetShape;
use crate::wdl_head::PerHead;

/// The reference's shapes: 3 cameras padded to 8 slots, 7 human slots.
pub fn reference_shape() -> NetShape {
    NetShape { observation: 207, state: 165, components: 3, hidden: 128 }
}

/// A minibatch of random data of the reference's sizes (`sequences x steps` samples).
pub fn synthetic_minibatch(
    shape: &NetShape,
    sequences: usize,
    steps: usize,
    seed: u64,
) -> Minibatch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = sequences * steps;
    let mut uniform = |count: usize, lo: f32, hi: f32| -> Vec<f32> {
        (0..count).map(|_| rng.random_range(lo..hi)).collect()
    };
    let observations = uniform(n * shape.observation, -1.0, 1.0);
    let states = uniform(n * shape.state, -1.0, 1.0);
    let old_logits = uniform(n * shape.logits(), -0.2, 0.2);
    let advantages = uniform(n, -1.5, 1.5);
    let returns = uniform(n, -1.5, 1.5);
    let old_values: Vec<f32> = returns.iter().map(|r| r + 0.05).collect();
    let mut action_one_hot = vec![0.0; n * shape.logits()];
    let mut old_log_prob = vec![0.0; n];
    let mut pick = ChaCha8Rng::seed_from_u64(seed + 1);
    for s in 0..n {
        for c in 0..shape.components {
            let a = pick.random_range(0..NetShape::CHOICES);
            action_one_hot[s * shape.logits() + c * 3 + a] = 1.0;
            let l = &old_logits[s * shape.logits() + c * 3..s * shape.logits() + c * 3 + 3];
            let max = l.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let z: f32 = l.iter().map(|x| (x - max).exp()).sum();
            old_log_prob[s] += l[a] - max - z.ln();
        }
    }
    let head = |slots: usize, rng: &mut ChaCha8Rng| WdlTargets {
        slots,
        values: (0..n * slots * 2).map(|_| rng.random_range(-1.0..1.0)).collect(),
        weights: vec![1.0 / (n * slots) as f32; n * slots],
    };
    let mut targets_rng = ChaCha8Rng::seed_from_u64(seed + 2);
    let wdl = PerHead([1, 2, 1, 1, 6].map(|slots| head(slots, &mut targets_rng)));
    Minibatch {
        sequences,
        steps,
        observations,
        states,
        keep: vec![1.0; n],
        initial_h: vec![0.0; sequences * shape.hidden],
        initial_c: vec![0.0; sequences * shape.hidden],
        action_one_hot,
        logit_mask: vec![0.0; n * shape.logits()],
        old_logits,
        old_log_prob,
        advantages,
        returns,
        old_values,
        weights: vec![1.0 / n as f32; n],
        wdl,
    }
}

/// The reference's loss coefficients (the defaults of docs/paper.md, the KL coefficient at its
/// start).
pub fn reference_coefficients() -> LossCoefficients {
    LossCoefficients {
        clip: 0.3,
        kl: 0.2,
        value: 0.1,
        value_clip: 1000.0,
        entropy: 0.0,
        wdl: PerHead([1.0, 1.0, 1.0, 1.0, 0.1]),
    }
}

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
pub fn minibatch_and_inference(
    steps: usize,
    threads: usize,
) -> Result<NetworkTimings, crate::TrainError> {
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
pub fn end_to_end(iterations: u64, threads: usize) -> Result<EndToEnd, crate::TrainError> {
    let mut config = crate::config::TrainConfig { threads, ..Default::default() };
    config.env.world.placement = activepose_sim::world::Placement::Random;
    let scene = std::sync::Arc::new(
        activepose_sim::scene::Scene::builtin("blank")
            .map_err(|e| crate::TrainError::Env(e.into()))?,
    );
    let mut trainer = crate::trainer::Trainer::new(config.clone(), scene)?;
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
) -> Result<TrainedAgainstFresh, crate::TrainError> {
    let dir = crate::checkpoint::locate(checkpoint)?;
    let read =
        |name: &str| std::fs::read(dir.join(name)).map_err(crate::checkpoint::io(&dir.join(name)));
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
