//! What a minibatch step reads and reports, shared by the hand-written kernel
//! ([`crate::net_kernel`]), its tensor reference (`crate::loss`, feature `reference`) and the training loop: the
//! minibatch itself ([`Minibatch`], with its world-dynamics targets), the loss coefficients
//! and the loss terms. It sits below all three, so none of them imports another for these.
//!
//! Every per-sample term is weighted by the sample's share of the *whole* minibatch (invalid
//! samples weigh 0), so the losses of the parts that the threads compute add up to the loss
//! of the whole minibatch.

use std::borrow::Cow;

use activepose_geometry::named_fields;
use serde::{Deserialize, Serialize};

use crate::wdl_head::PerHead;

/// The coefficients of the loss terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossCoefficients {
    /// PPO's clip parameter (the authors' code: 0.3).
    pub clip: f32,
    /// The KL penalty's current coefficient (adaptive).
    pub kl: f32,
    /// Value-loss coefficient (paper: 0.1).
    pub value: f32,
    /// Value clipping (paper: 1000).
    pub value_clip: f32,
    /// Entropy bonus (paper: 0).
    pub entropy: f32,
    /// `lambda_WDL` times each head's coefficient (0 switches a head off).
    pub wdl: PerHead<f32>,
}

/// One WDL head's targets: `[n, slots, 2]` positions (or `(r, 0)` for the reward) and
/// `[n, slots]` weights (masks and normalisation folded in).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WdlTargets {
    /// Target slots per sample.
    pub slots: usize,
    /// `n * slots * 2` values.
    pub values: Vec<f32>,
    /// `n * slots` weights.
    pub weights: Vec<f32>,
}

impl WdlTargets {
    /// Slots (at least 1), values and weights of this head for `n` samples; a head without
    /// recorded targets gets zeros (it scores nothing).
    pub(crate) fn or_zeros(&self, n: usize) -> (usize, Cow<'_, [f32]>, Cow<'_, [f32]>) {
        let slots = self.slots.max(1);
        fn filled(v: &[f32], len: usize) -> Cow<'_, [f32]> {
            if v.is_empty() { Cow::Owned(vec![0.0; len]) } else { Cow::Borrowed(v) }
        }
        (slots, filled(&self.values, n * slots * 2), filled(&self.weights, n * slots))
    }
}

/// A minibatch of `sequences` sequences of `steps` steps, as flat row-major arrays.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Minibatch {
    /// Sequences.
    pub sequences: usize,
    /// Steps per sequence.
    pub steps: usize,
    /// `[n, observation]`.
    pub observations: Vec<f32>,
    /// `[n, state]`.
    pub states: Vec<f32>,
    /// `[sequences, steps]`: 0 where an episode starts.
    pub keep: Vec<f32>,
    /// `[sequences, hidden]` LSTM hidden state before the first step.
    pub initial_h: Vec<f32>,
    /// `[sequences, hidden]` LSTM cell state before the first step.
    pub initial_c: Vec<f32>,
    /// `[n, logits]` one-hot of the actions taken.
    pub action_one_hot: Vec<f32>,
    /// `[n, logits]` additive logit masks (0 allowed, a large negative number masked).
    pub logit_mask: Vec<f32>,
    /// `[n, logits]` the behaviour policy's (masked) logits.
    pub old_logits: Vec<f32>,
    /// `[n]` the behaviour policy's log-probability of the action.
    pub old_log_prob: Vec<f32>,
    /// `[n]` advantages.
    pub advantages: Vec<f32>,
    /// `[n]` value targets (in the critic's units: normalised when value normalisation is on).
    pub returns: Vec<f32>,
    /// `[n]` the behaviour critic's values (same units).
    pub old_values: Vec<f32>,
    /// `[n]` each sample's weight: `1 / (valid samples of the whole minibatch)` or 0.
    pub weights: Vec<f32>,
    /// Each WDL head's targets.
    pub wdl: PerHead<WdlTargets>,
}

impl Minibatch {
    /// Samples (`sequences * steps`).
    pub fn len(&self) -> usize {
        self.sequences * self.steps
    }

    /// Whether it holds no sample.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Sequences `range` of this minibatch (weights unchanged, so halves add up).
    pub fn sequences_range(&self, range: std::ops::Range<usize>) -> Minibatch {
        let t = self.steps;
        let per =
            |v: &[f32], width: usize| v[range.start * t * width..range.end * t * width].to_vec();
        let n = self.len().max(1);
        let width = |v: &[f32]| v.len() / n;
        let seq = |v: &[f32], width: usize| v[range.start * width..range.end * width].to_vec();
        let wdl = PerHead::from_fn(|k| {
            let head = &self.wdl[k];
            WdlTargets {
                slots: head.slots,
                values: per(&head.values, head.slots * 2),
                weights: per(&head.weights, head.slots),
            }
        });
        let hidden = self.initial_h.len() / self.sequences.max(1);
        Minibatch {
            sequences: range.len(),
            steps: t,
            observations: per(&self.observations, width(&self.observations)),
            states: per(&self.states, width(&self.states)),
            keep: seq(&self.keep, t),
            initial_h: seq(&self.initial_h, hidden),
            initial_c: seq(&self.initial_c, hidden),
            action_one_hot: per(&self.action_one_hot, width(&self.action_one_hot)),
            logit_mask: per(&self.logit_mask, width(&self.logit_mask)),
            old_logits: per(&self.old_logits, width(&self.old_logits)),
            old_log_prob: per(&self.old_log_prob, 1),
            advantages: per(&self.advantages, 1),
            returns: per(&self.returns, 1),
            old_values: per(&self.old_values, 1),
            weights: per(&self.weights, 1),
            wdl,
        }
    }
}

/// The loss terms of a minibatch (or part of one), as numbers.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LossStats {
    /// The total loss.
    pub total: f32,
    /// PPO's clipped surrogate loss.
    pub policy: f32,
    /// Mean squared (clipped) value error.
    pub value: f32,
    /// Mean KL divergence of the new policy from the behaviour policy.
    pub kl: f32,
    /// Mean entropy of the policy.
    pub entropy: f32,
    /// Share of samples whose ratio was clipped.
    pub clip_fraction: f32,
    /// Each WDL head's NLL (before its coefficient).
    pub wdl: PerHead<f32>,
}

impl LossStats {
    /// Adds another part's terms (parts carry whole-minibatch weights).
    pub fn add(&mut self, other: &LossStats) {
        let mut other = *other;
        for (a, b) in self.terms_mut().zip(other.terms_mut()) {
            *a += *b;
        }
    }

    /// Multiplies every term by `factor` (sums of minibatch steps into means).
    pub fn scale(&mut self, factor: f32) {
        for v in self.terms_mut() {
            *v *= factor;
        }
    }

    /// Every term, in a fixed order.
    fn terms_mut(&mut self) -> impl Iterator<Item = &mut f32> {
        [
            &mut self.total,
            &mut self.policy,
            &mut self.value,
            &mut self.kl,
            &mut self.entropy,
            &mut self.clip_fraction,
        ]
        .into_iter()
        .chain(self.wdl.values_mut())
    }

    /// The first term that is not finite, by name.
    pub fn first_non_finite(&self) -> Option<String> {
        let named = named_fields!(self; total, policy, value, kl, entropy);
        named.iter().find(|(_, v)| !v.is_finite()).map(|(n, _)| n.to_string()).or_else(|| {
            self.wdl
                .iter()
                .find(|(_, v)| !v.is_finite())
                .map(|(head, _)| format!("wdl_{}", head.name()))
        })
    }
}
