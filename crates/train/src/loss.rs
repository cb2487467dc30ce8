//! The training loss of one minibatch: PPO's clipped surrogate, the KL penalty, the clipped
//! value loss and the world-dynamics NLLs (docs/paper.md, "Training").
//!
//! Every per-sample term is weighted by the sample's share of the *whole* minibatch (invalid
//! samples weigh 0), so the losses of the halves that two threads compute add up to the loss
//! of the whole minibatch.

use burn::tensor::activation::log_softmax;
use burn::tensor::{Device, Tensor, TensorData};

use crate::mdn::weighted_nll;
pub use crate::minibatch::{LossCoefficients, LossStats, Minibatch, WdlTargets};
use crate::model::{Forward, LstmState, NetShape, PolicyNet, TargetOutput, WdlRequest};
use crate::wdl_head::{PerHead, WdlHead};

/// `values` as a `[rows, len / rows]` tensor.
pub(crate) fn tensor2(values: &[f32], rows: usize, device: &Device) -> Tensor<2> {
    let cols = values.len().checked_div(rows).unwrap_or(0);
    Tensor::from_data(TensorData::new(values.to_vec(), [rows, cols]), device)
}

fn tensor1(values: &[f32], device: &Device) -> Tensor<1> {
    Tensor::from_data(TensorData::new(values.to_vec(), [values.len()]), device)
}

/// PPO's terms of a minibatch from the network's `logits` `[n, components * 3]` and `values`
/// `[n]`: the clipped surrogate, the KL penalty, the clipped value loss and the entropy bonus.
/// Returns `policy + kl * KL + value * V - entropy * H` and the terms.
pub fn ppo_loss(
    logits: Tensor<2>,
    values: Tensor<1>,
    batch: &Minibatch,
    components: usize,
    coefficients: &LossCoefficients,
    device: &Device,
) -> (Tensor<1>, PpoTerms) {
    let n = batch.len();
    let (c, k) = (components, NetShape::CHOICES);
    let weights = tensor1(&batch.weights, device);
    let logits = (logits + tensor2(&batch.logit_mask, n, device)).reshape([n, c, k]);
    let log_p_all = log_softmax(logits, 2);
    let one_hot = tensor2(&batch.action_one_hot, n, device).reshape([n, c, k]);
    let log_p = (log_p_all.clone() * one_hot).sum_dim(2).sum_dim(1).reshape([n]);
    let old_log_p_all = log_softmax(tensor2(&batch.old_logits, n, device).reshape([n, c, k]), 2);
    let old_p = old_log_p_all.clone().exp();

    let ratio = (log_p - tensor1(&batch.old_log_prob, device)).exp();
    let advantages = tensor1(&batch.advantages, device);
    let clipped_ratio = ratio.clone().clamp(1.0 - coefficients.clip, 1.0 + coefficients.clip);
    let surrogate = (ratio.clone() * advantages.clone()).min_pair(clipped_ratio * advantages);
    let policy = (surrogate * weights.clone()).sum().neg();

    // KL(old || new); masked choices have old probability 0 and add nothing.
    let kl_per_sample =
        (old_p * (old_log_p_all - log_p_all.clone())).sum_dim(2).sum_dim(1).reshape([n]);
    let kl = (kl_per_sample * weights.clone()).sum();
    let entropy_per_sample =
        (log_p_all.clone().exp() * log_p_all).sum_dim(2).sum_dim(1).reshape([n]).neg();
    let entropy = (entropy_per_sample * weights.clone()).sum();

    let returns = tensor1(&batch.returns, device);
    let old_values = tensor1(&batch.old_values, device);
    let value_clipped = old_values.clone()
        + (values.clone() - old_values).clamp(-coefficients.value_clip, coefficients.value_clip);
    let value_error =
        (values - returns.clone()).square().max_pair((value_clipped - returns).square());
    let value = (value_error * weights).sum();

    let total = policy.clone()
        + kl.clone().mul_scalar(coefficients.kl)
        + value.clone().mul_scalar(coefficients.value)
        - entropy.clone().mul_scalar(coefficients.entropy);
    let clip_fraction: f32 = {
        let r: Vec<f32> = ratio.into_data().try_into_vec::<f32>().unwrap_or_default();
        r.iter()
            .zip(&batch.weights)
            .map(|(r, w)| if (r - 1.0).abs() > coefficients.clip { *w } else { 0.0 })
            .sum()
    };
    (total, PpoTerms { policy, kl, value, entropy, clip_fraction })
}

/// PPO's loss terms as tensors (before their coefficients).
#[derive(Debug, Clone)]
pub struct PpoTerms {
    /// The clipped surrogate loss.
    pub policy: Tensor<1>,
    /// Mean KL of the new policy from the behaviour policy.
    pub kl: Tensor<1>,
    /// Mean squared clipped value error.
    pub value: Tensor<1>,
    /// Mean entropy.
    pub entropy: Tensor<1>,
    /// Share of samples whose ratio left the clip range.
    pub clip_fraction: f32,
}

/// The loss of `batch` under `net`, as a tensor to differentiate, and its terms: the tensor
/// formulation, which training computes by hand ([`crate::net_kernel`], tested against this
/// one under burn's autodiff).
pub fn minibatch_loss(
    net: &PolicyNet,
    shape: &NetShape,
    batch: &Minibatch,
    coefficients: &LossCoefficients,
    device: &Device,
) -> (Tensor<1>, LossStats) {
    let (b, t, n) = (batch.sequences, batch.steps, batch.len());
    // The fused heads (own, peers, reward, pedestrians), then the target's.
    let active = WdlHead::FUSED.map(|head| coefficients.wdl[head] != 0.0);
    let forward: Forward = net.forward(
        tensor2(&batch.observations, n, device),
        tensor2(&batch.states, n, device),
        tensor2(&batch.keep, b, device),
        active.iter().any(|&on| on).then(|| WdlRequest {
            action_one_hot: tensor2(&batch.action_one_hot, n, device),
            heads: active,
        }),
        if coefficients.wdl[WdlHead::Target] != 0.0 {
            TargetOutput::Differentiable
        } else {
            TargetOutput::FeedbackOnly
        },
        LstmState {
            h: tensor2(&batch.initial_h, b, device),
            c: tensor2(&batch.initial_c, b, device),
        },
        b,
        t,
    );
    let (mut total, ppo) =
        ppo_loss(forward.logits, forward.value, batch, shape.components, coefficients, device);
    let mut wdl_terms: PerHead<Option<Tensor<1>>> = PerHead::default();
    let nll = |head: WdlHead, out: Tensor<2>| {
        let (slots, targets, weights) = batch.wdl[head].or_zeros(n);
        weighted_nll(out, &targets, &weights, slots, head.predicts_position())
    };
    if coefficients.wdl[WdlHead::Target] != 0.0 {
        wdl_terms[WdlHead::Target] = Some(nll(WdlHead::Target, forward.target));
    }
    for (out, head) in forward.wdl.into_iter().zip(WdlHead::FUSED) {
        if let Some(out) = out {
            wdl_terms[head] = Some(nll(head, out));
        }
    }
    for (head, term) in wdl_terms.iter() {
        if let Some(term) = term {
            total = total + term.clone().mul_scalar(coefficients.wdl[head]);
        }
    }
    let scalar = |x: &Tensor<1>| x.clone().into_scalar::<f32>();
    let stats = LossStats {
        total: scalar(&total),
        policy: scalar(&ppo.policy),
        value: scalar(&ppo.value),
        kl: scalar(&ppo.kl),
        entropy: scalar(&ppo.entropy),
        clip_fraction: ppo.clip_fraction,
        wdl: PerHead::from_fn(|head| wdl_terms[head].as_ref().map_or(0.0, scalar)),
    };
    (total, stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mdn::{MDN_OUTPUTS, weighted_nll};

    fn one_sample(old_logits: [f32; 3], action: usize, advantage: f32) -> Minibatch {
        let mut one_hot = vec![0.0; 3];
        one_hot[action] = 1.0;
        let max = old_logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let z: f32 = old_logits.iter().map(|l| (l - max).exp()).sum();
        Minibatch {
            sequences: 1,
            steps: 1,
            action_one_hot: one_hot,
            logit_mask: vec![0.0; 3],
            old_logits: old_logits.to_vec(),
            old_log_prob: vec![old_logits[action] - max - z.ln()],
            advantages: vec![advantage],
            returns: vec![0.0],
            old_values: vec![1.0],
            weights: vec![1.0],
            ..Minibatch::default()
        }
    }

    fn coefficients(value_clip: f32) -> LossCoefficients {
        LossCoefficients {
            clip: 0.3,
            kl: 0.2,
            value: 0.1,
            value_clip,
            entropy: 0.01,
            wdl: PerHead::default(),
        }
    }

    fn terms(batch: &Minibatch, logits: [f32; 3], value: f32, value_clip: f32) -> (f32, [f32; 5]) {
        let device = Device::flex();
        let (total, t) = ppo_loss(
            tensor2(&logits, 1, &device),
            tensor1(&[value], &device),
            batch,
            1,
            &coefficients(value_clip),
            &device,
        );
        let s = |x: Tensor<1>| x.into_scalar::<f32>();
        (s(total), [s(t.policy), s(t.kl), s(t.value), s(t.entropy), t.clip_fraction])
    }

    #[test]
    fn ppo_terms_match_hand_worked_values() {
        // Old policy uniform; new policy (0.5, 0.25, 0.25): ratio of action 0 is 1.5.
        let new = [2f32.ln(), 0.0, 0.0];
        let batch = one_sample([0.0; 3], 0, 1.0);
        let (total, [policy, kl, value, entropy, clipped]) = terms(&batch, new, 2.0, 1000.0);
        let want_kl = (1.0 / 3.0) * ((1.0f32 / 3.0).ln() - 0.5f32.ln())
            + (2.0 / 3.0) * ((1.0f32 / 3.0).ln() - 0.25f32.ln());
        let want_entropy = -(0.5 * 0.5f32.ln() + 0.5 * 0.25f32.ln());
        assert!((policy - -1.3).abs() < 1e-5, "clipped at 1 + 0.3: {policy}");
        assert!((kl - want_kl).abs() < 1e-6, "{kl} vs {want_kl}");
        assert!((value - 4.0).abs() < 1e-6, "(2 - 0)^2: {value}");
        assert!((entropy - want_entropy).abs() < 1e-5);
        assert_eq!(clipped, 1.0);
        let want_total = -1.3 + 0.2 * want_kl + 0.1 * 4.0 - 0.01 * want_entropy;
        assert!((total - want_total).abs() < 1e-5, "{total} vs {want_total}");
        // A negative advantage takes the unclipped (more pessimistic) ratio.
        let (_, [policy, ..]) = terms(&one_sample([0.0; 3], 0, -1.0), new, 2.0, 1000.0);
        assert!((policy - 1.5).abs() < 1e-5, "{policy}");
        // The value clip: old 1, new 2, clip 0.5 -> 1.5; max((2 - 0)^2, 1.5^2) = 4; with a
        // new value of 0.2 (inside the clip of old 1 +- 0.5 it is clipped to 0.5): max(0.04, 0.25).
        let (_, [_, _, value, ..]) = terms(&batch, new, 0.2, 0.5);
        assert!((value - 0.25).abs() < 1e-6, "{value}");
    }

    #[test]
    fn masked_actions_have_no_probability_and_add_no_kl() {
        let device = Device::flex();
        let mut batch = one_sample([0.3, 0.0, 0.0], 0, 1.0);
        batch.logit_mask = vec![0.0, crate::rollout::MASKED_LOGIT, 0.0];
        batch.old_logits = vec![0.3, crate::rollout::MASKED_LOGIT, 0.0];
        let logits = [0.1f32, 5.0, -0.2];
        let masked = tensor2(&logits, 1, &device) + tensor2(&batch.logit_mask, 1, &device);
        let p =
            burn::tensor::activation::softmax(masked, 1).into_data().try_into_vec::<f32>().unwrap();
        assert_eq!(p[1], 0.0, "a masked choice has probability 0: {p:?}");
        let (total, [_, kl, ..]) = terms(&batch, logits, 0.0, 1000.0);
        assert!(total.is_finite() && kl.is_finite() && kl >= 0.0, "{total} {kl}");
    }

    #[test]
    fn the_mdn_gradient_matches_finite_differences() {
        let device = Device::flex().autodiff();
        let n = 2;
        let out: Vec<f32> =
            (0..n * MDN_OUTPUTS).map(|i| ((i * 7919 % 101) as f32 / 101.0 - 0.5) * 2.0).collect();
        let targets: Vec<f32> = vec![0.3, -0.2, 0.1, 0.4, -0.5, 0.2, 0.05, -0.1];
        let weights = vec![0.25, 0.25, 0.5, 0.0];
        // Through the fused kernel (mdn_kernel), the path training takes.
        let loss = |values: &[f32], device: &Device| {
            weighted_nll(
                Tensor::from_data(TensorData::new(values.to_vec(), [n, MDN_OUTPUTS]), device),
                &targets,
                &weights,
                2,
                true,
            )
        };
        let x = Tensor::<2>::from_data(TensorData::new(out.clone(), [n, MDN_OUTPUTS]), &device)
            .require_grad();
        let y = weighted_nll(x.clone(), &targets, &weights, 2, true);
        let grads = y.backward();
        let analytic = crate::flex_kernel::gradient_values(&x, &grads);
        let plain = Device::flex();
        let eps = 1e-2;
        for i in 0..out.len() {
            let (mut up, mut down) = (out.clone(), out.clone());
            up[i] += eps;
            down[i] -= eps;
            let numeric = (loss(&up, &plain).into_scalar::<f32>()
                - loss(&down, &plain).into_scalar::<f32>())
                / (2.0 * eps);
            assert!(
                (numeric - analytic[i]).abs() < 2e-3 + 2e-2 * analytic[i].abs(),
                "d/d out[{i}]: {numeric} vs {}",
                analytic[i]
            );
        }
    }
}
