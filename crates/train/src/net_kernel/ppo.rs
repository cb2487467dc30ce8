//! PPO's loss terms (`crate::loss::ppo_loss`, the tensor reference) and their gradients with respect to the
//! logits and the values, in one sweep over the samples.
//!
//! Per sample, with `lp = log_softmax(logits + mask)` per action component, `p = exp(lp)`,
//! `A` the advantage and `w` the sample's weight:
//! - surrogate `min(r A, clip(r) A)` with `r = exp(sum_c lp[c, a_c] - old_log_prob)`; its
//!   derivative by `r` is `A` unless the clipped term is the smaller one and `r` is outside
//!   the clip range (then 0);
//! - KL `sum old_p (old_lp - lp)`, derivative `-old_p` by `lp`;
//! - entropy `-sum p lp`, derivative `-(p lp + p)` by `lp`;
//! - a gradient `g` by `lp` becomes `g_j - p_j sum_k g_k` by the logits (log-softmax);
//! - value error `max((v - R)^2, (v_clipped - R)^2)`, `v_clipped = old + clamp(v - old)`.

use crate::minibatch::{LossCoefficients, Minibatch};
use crate::shape::NetShape;

/// PPO's terms (before their coefficients) and the gradients of the weighted total.
#[derive(Debug, Clone, Default)]
pub(crate) struct PpoOutput {
    /// The clipped surrogate loss.
    pub policy: f32,
    /// Weighted mean KL from the behaviour policy.
    pub kl: f32,
    /// Weighted mean squared clipped value error.
    pub value: f32,
    /// Weighted mean entropy.
    pub entropy: f32,
    /// Weighted share of samples whose ratio left the clip range.
    pub clip_fraction: f32,
    /// `d total / d logits`, `[n, logits]`.
    pub grad_logits: Vec<f32>,
    /// `d total / d value`, `[n]`.
    pub grad_values: Vec<f32>,
}

/// `log_softmax` of one component's logits into `out` (stable: the maximum subtracted).
fn log_softmax(logits: &[f32], out: &mut [f32]) {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let sum: f32 = logits.iter().map(|l| (l - max).exp()).sum();
    let log_sum = sum.ln();
    for (o, l) in out.iter_mut().zip(logits) {
        *o = (l - max) - log_sum;
    }
}

/// PPO's loss terms of `batch` from the network's `logits` `[n, components * 3]` and
/// `values` `[n]`, and the gradients of `policy + kl KL + value V - entropy H`.
pub(crate) fn ppo_terms(
    logits: &[f32],
    values: &[f32],
    batch: &Minibatch,
    components: usize,
    c: &LossCoefficients,
) -> PpoOutput {
    let n = batch.len();
    let k = NetShape::CHOICES;
    let width = components * k;
    assert_eq!(logits.len(), n * width, "logits are [n, components * 3]");
    assert_eq!(values.len(), n, "values are [n]");
    let mut out = PpoOutput {
        grad_logits: vec![0.0; n * width],
        grad_values: vec![0.0; n],
        ..PpoOutput::default()
    };
    let (mut policy, mut kl, mut value, mut entropy, mut clipped) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut masked = vec![0.0f32; width];
    let mut lp = vec![0.0f32; width];
    let mut old_lp = vec![0.0f32; width];
    let mut g = vec![0.0f32; width];
    for (s, &v) in values.iter().enumerate() {
        let row = s * width..(s + 1) * width;
        let w = batch.weights[s];
        for ((m, l), mask) in
            masked.iter_mut().zip(&logits[row.clone()]).zip(&batch.logit_mask[row.clone()])
        {
            *m = l + mask;
        }
        let one_hot = &batch.action_one_hot[row.clone()];
        let mut log_p = 0.0f32;
        for comp in 0..components {
            let r = comp * k..(comp + 1) * k;
            log_softmax(&masked[r.clone()], &mut lp[r.clone()]);
            log_softmax(&batch.old_logits[s * width..][r.clone()], &mut old_lp[r.clone()]);
            log_p += (comp * k..(comp + 1) * k).map(|j| lp[j] * one_hot[j]).sum::<f32>();
        }
        // The clipped surrogate.
        let advantage = batch.advantages[s];
        let ratio = (log_p - batch.old_log_prob[s]).exp();
        let clip_ratio = ratio.clamp(1.0 - c.clip, 1.0 + c.clip);
        let (plain, cut) = (ratio * advantage, clip_ratio * advantage);
        policy -= w * plain.min(cut);
        let inside = (1.0 - c.clip..=1.0 + c.clip).contains(&ratio);
        let d_ratio = if plain <= cut || inside { advantage } else { 0.0 };
        let d_log_p = -w * d_ratio * ratio;
        if (ratio - 1.0).abs() > c.clip {
            clipped += w;
        }
        // KL(old || new), entropy and their gradients by lp.
        let (mut kl_s, mut entropy_s) = (0.0f32, 0.0f32);
        for j in 0..width {
            let old_p = old_lp[j].exp();
            let p = lp[j].exp();
            kl_s += old_p * (old_lp[j] - lp[j]);
            entropy_s -= p * lp[j];
            g[j] = one_hot[j] * d_log_p - c.kl * w * old_p + c.entropy * w * (p * lp[j] + p);
        }
        kl += w * kl_s;
        entropy += w * entropy_s;
        // Through each component's log-softmax.
        let grad = &mut out.grad_logits[row];
        for comp in 0..components {
            let r = comp * k..(comp + 1) * k;
            let total: f32 = g[r.clone()].iter().sum();
            for j in r {
                grad[j] = g[j] - lp[j].exp() * total;
            }
        }
        // The clipped value loss.
        let (target, old) = (batch.returns[s], batch.old_values[s]);
        let delta = v - old;
        let v_clipped = old + delta.clamp(-c.value_clip, c.value_clip);
        let (e_plain, e_cut) = ((v - target).powi(2), (v_clipped - target).powi(2));
        value += w * e_plain.max(e_cut);
        let d_value = if e_plain >= e_cut {
            2.0 * (v - target)
        } else if delta.abs() < c.value_clip {
            2.0 * (v_clipped - target)
        } else {
            0.0
        };
        out.grad_values[s] = c.value * w * d_value;
    }
    out.policy = policy;
    out.kl = kl;
    out.value = value;
    out.entropy = entropy;
    out.clip_fraction = clipped;
    out
}
