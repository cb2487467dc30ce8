//! A minibatch of random data of the reference's shapes (those of
//! `scripts/torch_minibatch.py`) and the reference's loss coefficients: the input the
//! kernel's tests and the trainer's benchmarks (`activepose bench train`) share.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
