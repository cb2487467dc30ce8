//! Rollouts: every env instance and camera runs one fragment of `T` steps through the vector
//! env (rayon), acting with the shared policy; the fragment of one camera in one instance is
//! one training sequence, stored with the LSTM state it started from.
//!
//! The vector env resets an instance on the step after its episode ended, ignoring that
//! step's actions: such steps are stored as *invalid* (no loss), and their value estimate, made
//! on the final observation, is what GAE bootstraps a truncated episode from.

use activepose_env::StreamState;
use activepose_env::observation::MAX_HUMANS;
use activepose_env::vector::{VecBuffers, VecEnv};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::learner::Network;
use crate::shape::NetShape;

/// What masks a logit out (added to it): large enough that its probability is 0 in f32.
pub const MASKED_LOGIT: f32 = -1e9;

/// One iteration's samples, sequence-major (`sequence = instance * agents + agent`, then
/// step).
#[derive(Debug, Clone, Default)]
pub struct Rollout {
    /// Sequences (`instances x agents`).
    pub sequences: usize,
    /// Steps per sequence.
    pub steps: usize,
    /// Agents per instance.
    pub agents: usize,
    /// `[n, observation]`.
    pub observations: Vec<f32>,
    /// `[n, state]` (the instance's state, repeated per agent).
    pub states: Vec<f32>,
    /// `[n]`: 0 where the observation is an episode's first.
    pub keep: Vec<f32>,
    /// `[n, logits]`: 0 or [`MASKED_LOGIT`].
    pub logit_mask: Vec<f32>,
    /// `[n, logits]`.
    pub action_one_hot: Vec<f32>,
    /// `[n, logits]` the behaviour policy's raw logits (before the mask).
    pub logits: Vec<f32>,
    /// `[n]`.
    pub log_prob: Vec<f32>,
    /// `[n]` the critic's values (its own units).
    pub values: Vec<f32>,
    /// `[n]` rewards the agents received.
    pub rewards: Vec<f32>,
    /// `[n]` team rewards.
    pub team_rewards: Vec<f32>,
    /// `[n]`.
    pub terminated: Vec<bool>,
    /// `[n]`.
    pub truncated: Vec<bool>,
    /// `[n]`: the action was applied.
    pub valid: Vec<bool>,
    /// `[sequences, hidden]`.
    pub initial_h: Vec<f32>,
    /// `[sequences, hidden]`.
    pub initial_c: Vec<f32>,
    /// `[sequences]` the critic's value of the observation after the last step.
    pub next_values: Vec<f32>,
    /// `[n, 2]` own camera's next position (normalised like the state).
    pub own_next: Vec<f32>,
    /// `[n, agents - 1, 2]` teammates' next positions.
    pub peers_next: Vec<f32>,
    /// `[n, 2]` the target's next position.
    pub target_next: Vec<f32>,
    /// `[n, MAX_HUMANS - 1, 2]` pedestrians' next positions.
    pub pedestrians_next: Vec<f32>,
    /// `[n, MAX_HUMANS - 1]` whether the pedestrian exists.
    pub pedestrians_present: Vec<bool>,
    /// Per env step of the iteration (`steps x instances`): the target's MPJPE, mm (NaN when
    /// every joint was lost or the step was a reset).
    pub step_mpjpe_mm: Vec<f32>,
    /// Episodes that ended during the iteration.
    pub episodes: Vec<EpisodeSummary>,
}

/// One finished training episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSummary {
    /// Steps.
    pub length: usize,
    /// Sum of rewards, averaged over the cameras.
    pub mean_return: f32,
    /// Mean per-step MPJPE over steps with a reconstruction, mm.
    pub mpjpe_mm: f32,
    /// Share of steps with MPJPE <= 200 mm (steps with every joint lost count as failures).
    pub success_rate: f32,
    /// People in the episode.
    pub humans: usize,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct EpisodeTracker {
    length: usize,
    return_sum: f64,
    mpjpe_sum: f64,
    mpjpe_count: usize,
    successes: usize,
}

/// What carries over from one iteration to the next (and into checkpoints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CollectorState {
    /// `[sequences, hidden]` LSTM hidden states.
    pub h: Vec<f32>,
    /// `[sequences, hidden]` LSTM cell states.
    pub c: Vec<f32>,
    /// Per instance: the current observation is an episode's first.
    pub starts: Vec<bool>,
    /// Per instance: the last step ended the episode (the next step resets).
    pub pending_reset: Vec<bool>,
    trackers: Vec<EpisodeTracker>,
    /// The action sampler's stream.
    pub sampler: StreamState,
}

/// Runs the vector env with the policy.
#[derive(Debug)]
pub struct Collector {
    envs: VecEnv,
    buffers: VecBuffers,
    shape: NetShape,
    agents: usize,
    mask_actions: bool,
    h: Vec<f32>,
    c: Vec<f32>,
    starts: Vec<bool>,
    pending_reset: Vec<bool>,
    trackers: Vec<EpisodeTracker>,
    sampler: ChaCha8Rng,
}

/// Picks an action per component from `logits` (`components x 3`, masked already): sampled
/// with `rng`, or the most likely choice.
pub fn choose(logits: &[f32], rng: Option<&mut ChaCha8Rng>) -> (Vec<usize>, f32) {
    let mut choices = Vec::with_capacity(logits.len() / 3);
    let mut log_prob = 0.0;
    let mut rng = rng;
    for component in logits.chunks(NetShape::CHOICES) {
        let max = component.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let exp: Vec<f32> = component.iter().map(|l| (l - max).exp()).collect();
        let total: f32 = exp.iter().sum();
        let choice = match rng.as_deref_mut() {
            Some(rng) => {
                let u: f32 = rng.random::<f32>() * total;
                let mut acc = 0.0;
                let mut pick = exp.len() - 1;
                for (k, e) in exp.iter().enumerate() {
                    acc += e;
                    if u < acc && *e > 0.0 {
                        pick = k;
                        break;
                    }
                }
                pick
            }
            None => {
                let mut best = 0;
                for k in 1..component.len() {
                    if component[k] > component[best] {
                        best = k;
                    }
                }
                best
            }
        };
        log_prob += component[choice] - max - total.ln();
        choices.push(choice);
    }
    (choices, log_prob)
}

impl Collector {
    /// A collector over `envs`, reset from `seed`.
    ///
    /// # Errors
    /// The env's reset errors.
    pub fn new(
        mut envs: VecEnv,
        shape: NetShape,
        seed: u64,
    ) -> Result<Self, activepose_env::EnvError> {
        let mask_actions = envs.envs()[0].config().action_masking;
        let mut buffers = envs.buffers();
        // The masks reach the policy only when the env masks actions.
        if !mask_actions {
            buffers.action_masks = None;
        }
        envs.reset(seed, &mut buffers)?;
        let instances = envs.instances();
        let agents = envs.agents();
        let mut sampler = ChaCha8Rng::seed_from_u64(seed);
        sampler.set_stream(activepose_sim::streams::ROLLOUT_ACTIONS);
        Ok(Self {
            h: vec![0.0; instances * agents * shape.hidden],
            c: vec![0.0; instances * agents * shape.hidden],
            starts: vec![true; instances],
            pending_reset: vec![false; instances],
            trackers: vec![EpisodeTracker::default(); instances],
            envs,
            buffers,
            shape,
            agents,
            mask_actions,
            sampler,
        })
    }

    /// The vector env.
    pub fn envs(&self) -> &VecEnv {
        &self.envs
    }

    /// The carried state (for checkpoints).
    pub fn state(&self) -> CollectorState {
        CollectorState {
            h: self.h.clone(),
            c: self.c.clone(),
            starts: self.starts.clone(),
            pending_reset: self.pending_reset.clone(),
            trackers: self.trackers.clone(),
            sampler: StreamState::of(&self.sampler),
        }
    }

    /// Puts back a carried state and the envs' snapshot.
    ///
    /// # Errors
    /// A state of other sizes, or the envs' restore errors.
    pub fn restore(
        &mut self,
        state: CollectorState,
        envs: &activepose_env::vector::VecEnvSnapshot,
    ) -> Result<(), crate::TrainError> {
        let bad = |what: &str| {
            crate::TrainError::Checkpoint(format!("collector state: {what} has the wrong size"))
        };
        if state.h.len() != self.h.len() || state.c.len() != self.c.len() {
            return Err(bad("LSTM state"));
        }
        if state.starts.len() != self.starts.len() || state.trackers.len() != self.trackers.len() {
            return Err(bad("instance flags"));
        }
        self.envs
            .restore(envs, self.buffers.as_mut())
            .map_err(|e| crate::TrainError::Checkpoint(format!("envs: {e}")))?;
        self.sampler = state
            .sampler
            .generator("collector.sampler")
            .map_err(|e| crate::TrainError::Checkpoint(e.to_string()))?;
        self.h = state.h;
        self.c = state.c;
        self.starts = state.starts;
        self.pending_reset = state.pending_reset;
        self.trackers = state.trackers;
        Ok(())
    }

    /// Each agent's critic state (its instance's, repeated) and LSTM keep flag (0 when the
    /// current observation starts an episode), from the env's buffers.
    fn agent_inputs(&self, states: &mut [f32], keep: &mut [f32]) {
        let state_len = self.shape.state;
        let a = self.agents;
        for (i, state) in self.buffers.states.chunks(state_len).enumerate() {
            for s in i * a..(i + 1) * a {
                states[s * state_len..(s + 1) * state_len].copy_from_slice(state);
                keep[s] = if self.starts[i] { 0.0 } else { 1.0 };
            }
        }
    }

    fn logit_mask(&self, out: &mut [f32]) {
        if !self.mask_actions {
            out.fill(0.0);
            return;
        }
        let masks = self.buffers.action_masks.as_deref().expect("masks are asked when masking");
        for (o, &allowed) in out.iter_mut().zip(masks) {
            *o = if allowed { 0.0 } else { MASKED_LOGIT };
        }
    }

    /// Runs `steps` steps of every instance with `learner`'s acting network.
    ///
    /// # Errors
    /// The env's step errors.
    pub fn collect(
        &mut self,
        learner: &dyn Network,
        steps: usize,
    ) -> Result<Rollout, crate::TrainError> {
        let mut r = self.empty_rollout(steps);
        let seqs = r.sequences;
        let mut inputs = ActingInputs {
            states: vec![0.0; seqs * self.shape.state],
            keep: vec![0.0; seqs],
            mask: vec![0.0; seqs * self.shape.logits()],
            actions: vec![1usize; seqs * self.shape.components],
        };
        // Each instance's crowd size (the target included) over the fragment.
        let humans: Vec<usize> =
            self.envs.envs().iter().map(|e| e.world().config().humans).collect();
        for t in 0..steps {
            self.act(learner, t, &mut inputs, &mut r);
            self.envs.step(&inputs.actions, &mut self.buffers).map_err(crate::TrainError::Env)?;
            self.record_outcomes(t, &humans, &mut r);
            self.track_episodes(&humans, &mut r);
        }
        // Bootstrap values of the observations after the fragment (the LSTM state is not
        // advanced: the next iteration acts on these observations again).
        self.agent_inputs(&mut inputs.states, &mut inputs.keep);
        let (mut h, mut c) = (self.h.clone(), self.c.clone());
        let out =
            learner.act(&self.buffers.observations, &inputs.states, &inputs.keep, &mut h, &mut c);
        r.next_values.copy_from_slice(&out.values);
        Ok(r)
    }

    /// A rollout of `steps` steps for every agent of every instance, zeroed, starting from the
    /// acting network's current LSTM state.
    fn empty_rollout(&self, steps: usize) -> Rollout {
        let a = self.agents;
        let seqs = self.envs.instances() * a;
        let (obs_len, state_len, logits_len) =
            (self.shape.observation, self.shape.state, self.shape.logits());
        let n = seqs * steps;
        let slots_peers = a.saturating_sub(1);
        let slots_ped = MAX_HUMANS - 1;
        Rollout {
            sequences: seqs,
            steps,
            agents: a,
            observations: vec![0.0; n * obs_len],
            states: vec![0.0; n * state_len],
            keep: vec![0.0; n],
            logit_mask: vec![0.0; n * logits_len],
            action_one_hot: vec![0.0; n * logits_len],
            logits: vec![0.0; n * logits_len],
            log_prob: vec![0.0; n],
            values: vec![0.0; n],
            rewards: vec![0.0; n],
            team_rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            valid: vec![false; n],
            initial_h: self.h.clone(),
            initial_c: self.c.clone(),
            next_values: vec![0.0; seqs],
            own_next: vec![0.0; n * 2],
            peers_next: vec![0.0; n * slots_peers * 2],
            target_next: vec![0.0; n * 2],
            pedestrians_next: vec![0.0; n * slots_ped * 2],
            pedestrians_present: vec![false; n * slots_ped],
            step_mpjpe_mm: Vec::with_capacity(steps * self.envs.instances()),
            episodes: Vec::new(),
        }
    }

    /// Acting at step `t`: every agent's action sampled from the masked logits into
    /// `inputs.actions`, and what the learner needs of the step (inputs, logits, log-prob,
    /// value) recorded in `r`.
    fn act(&mut self, learner: &dyn Network, t: usize, inputs: &mut ActingInputs, r: &mut Rollout) {
        let (obs_len, state_len, logits_len) =
            (self.shape.observation, self.shape.state, self.shape.logits());
        self.agent_inputs(&mut inputs.states, &mut inputs.keep);
        self.logit_mask(&mut inputs.mask);
        let out = learner.act(
            &self.buffers.observations,
            &inputs.states,
            &inputs.keep,
            &mut self.h,
            &mut self.c,
        );
        for s in 0..r.sequences {
            let k = s * r.steps + t;
            let lo = s * logits_len;
            let masked: Vec<f32> = out.logits[lo..lo + logits_len]
                .iter()
                .zip(&inputs.mask[lo..lo + logits_len])
                .map(|(l, m)| l + m)
                .collect();
            let (choice, log_prob) = choose(&masked, Some(&mut self.sampler));
            for (c, &ch) in choice.iter().enumerate() {
                inputs.actions[s * self.shape.components + c] = ch;
                r.action_one_hot[k * logits_len + c * 3 + ch] = 1.0;
            }
            r.log_prob[k] = log_prob;
            r.values[k] = out.values[s];
            r.keep[k] = inputs.keep[s];
            r.observations[k * obs_len..(k + 1) * obs_len]
                .copy_from_slice(&self.buffers.observations[s * obs_len..(s + 1) * obs_len]);
            r.states[k * state_len..(k + 1) * state_len]
                .copy_from_slice(&inputs.states[s * state_len..(s + 1) * state_len]);
            r.logits[k * logits_len..(k + 1) * logits_len]
                .copy_from_slice(&out.logits[lo..lo + logits_len]);
            r.logit_mask[k * logits_len..(k + 1) * logits_len]
                .copy_from_slice(&inputs.mask[lo..lo + logits_len]);
            r.valid[k] = !self.pending_reset[s / self.agents];
        }
    }

    /// Recording step `t`'s outcome: rewards, ends, and the WDL heads' targets (the next
    /// positions of each camera, its teammates, the target and the pedestrians, read from the
    /// next state by its layout).
    fn record_outcomes(&self, t: usize, humans: &[usize], r: &mut Rollout) {
        let a = self.agents;
        let state_len = self.shape.state;
        let slots_peers = a.saturating_sub(1);
        let slots_ped = MAX_HUMANS - 1;
        for (i, (env, &people)) in self.envs.envs().iter().zip(humans).enumerate() {
            let layout = env.state_layout();
            let next_state = &self.buffers.states[i * state_len..(i + 1) * state_len];
            let xy = |slot: usize| {
                let at = layout.camera_position(slot);
                [next_state[at], next_state[at + 1]]
            };
            let human_xy = |h: usize| {
                let at = layout.human_centre(h);
                [next_state[at], next_state[at + 1]]
            };
            for j in 0..a {
                let s = i * a + j;
                let k = s * r.steps + t;
                r.rewards[k] = self.buffers.rewards[s];
                r.team_rewards[k] = self.buffers.team_rewards[s];
                r.terminated[k] = self.buffers.terminations[s];
                r.truncated[k] = self.buffers.truncations[s];
                r.own_next[k * 2..k * 2 + 2].copy_from_slice(&xy(j));
                for (slot, peer) in (0..a).filter(|&p| p != j).enumerate() {
                    let at = (k * slots_peers + slot) * 2;
                    r.peers_next[at..at + 2].copy_from_slice(&xy(peer));
                }
                r.target_next[k * 2..k * 2 + 2].copy_from_slice(&human_xy(0));
                for p in 0..slots_ped {
                    let present = p + 1 < people;
                    r.pedestrians_present[k * slots_ped + p] = present;
                    if present {
                        let at = (k * slots_ped + p) * 2;
                        r.pedestrians_next[at..at + 2].copy_from_slice(&human_xy(p + 1));
                    }
                }
            }
        }
    }

    /// Episode tracking after a step: each instance's running episode grows by the step (or,
    /// on the step that reset it, the step is left out), and an episode that ended is
    /// summarised into `r.episodes`.
    fn track_episodes(&mut self, humans: &[usize], r: &mut Rollout) {
        let a = self.agents;
        for (i, &people) in humans.iter().enumerate() {
            let was_reset = self.pending_reset[i];
            let mpjpe = self.buffers.mpjpe_mm[i];
            if !was_reset {
                r.step_mpjpe_mm.push(mpjpe);
                let tracker = &mut self.trackers[i];
                tracker.length += 1;
                let rewards = &self.buffers.rewards[i * a..(i + 1) * a];
                tracker.return_sum += rewards.iter().map(|&x| x as f64).sum::<f64>() / a as f64;
                if mpjpe.is_finite() {
                    tracker.mpjpe_sum += mpjpe as f64;
                    tracker.mpjpe_count += 1;
                    if mpjpe <= 200.0 {
                        tracker.successes += 1;
                    }
                }
            } else {
                r.step_mpjpe_mm.push(f32::NAN);
            }
            let done =
                !was_reset && (self.buffers.terminations[i * a] || self.buffers.truncations[i * a]);
            if done {
                let tr = std::mem::take(&mut self.trackers[i]);
                r.episodes.push(EpisodeSummary {
                    length: tr.length,
                    mean_return: tr.return_sum as f32,
                    mpjpe_mm: if tr.mpjpe_count > 0 {
                        (tr.mpjpe_sum / tr.mpjpe_count as f64) as f32
                    } else {
                        f32::NAN
                    },
                    success_rate: tr.successes as f32 / tr.length.max(1) as f32,
                    humans: people,
                });
            }
            self.starts[i] = was_reset;
            self.pending_reset[i] = done;
        }
    }
}

/// The acting network's inputs and the chosen actions of one step, reused from step to step.
struct ActingInputs {
    /// `[agents, state]` each agent's copy of its instance's state.
    states: Vec<f32>,
    /// `[agents]` 0 where the agent's episode just started (the LSTM state is reset).
    keep: Vec<f32>,
    /// `[agents, logits]` the action mask, added to the logits.
    mask: Vec<f32>,
    /// `[agents, components]` the chosen actions.
    actions: Vec<usize>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_choices_are_never_picked() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let logits = [0.0, MASKED_LOGIT, 0.5, MASKED_LOGIT, MASKED_LOGIT, 2.0, 1.0, 1.0, 1.0];
        let mut seen = [[0usize; 3]; 3];
        for _ in 0..3000 {
            let (c, lp) = choose(&logits, Some(&mut rng));
            assert!(lp.is_finite());
            for (k, &ch) in c.iter().enumerate() {
                seen[k][ch] += 1;
            }
        }
        assert_eq!(seen[0][1], 0);
        assert_eq!(seen[1][0] + seen[1][1], 0);
        assert_eq!(seen[1][2], 3000);
        assert!(seen[2].iter().all(|&n| n > 800), "{seen:?}");
        let (greedy, _) = choose(&logits, None);
        assert_eq!(greedy, vec![2, 2, 0]);
    }
}
