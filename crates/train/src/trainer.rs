//! The training loop, read top to bottom like cleanrl's: collect a rollout, compute
//! advantages, update for each pass and minibatch, adapt the KL coefficient, log.

use std::sync::Arc;
use std::time::Instant;

use activepose_env::StreamState;
use activepose_env::observation::{MAX_HUMANS, observation_len_of, state_len};
use activepose_env::vector::VecEnv;
use activepose_sim::scene::Scene;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::config::TrainConfig;
use crate::gae::{GaeStep, advantages};
use crate::learner::{AdamSettings, Learner, Network};
use crate::minibatch::{LossStats, Minibatch, WdlTargets};
use crate::rollout::{Collector, Rollout};
use crate::shape::NetShape;
use crate::wdl_head::PerHead;

/// Running mean and variance of value targets (MAPPO's value normalisation).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ValueNorm {
    /// Targets seen.
    pub count: f64,
    /// Their mean.
    pub mean: f64,
    /// Sum of squared deviations (Welford).
    pub m2: f64,
}

impl ValueNorm {
    /// Adds targets.
    pub fn update(&mut self, values: impl Iterator<Item = f32>) {
        for v in values {
            self.count += 1.0;
            let d = v as f64 - self.mean;
            self.mean += d / self.count;
            self.m2 += d * (v as f64 - self.mean);
        }
    }

    /// Standard deviation (at least 1e-2, 1 before any target).
    pub fn std(&self) -> f32 {
        if self.count < 2.0 {
            1.0
        } else {
            ((self.m2 / (self.count - 1.0)).sqrt() as f32).max(1e-2)
        }
    }

    /// A value in the critic's units.
    pub fn normalise(&self, v: f32) -> f32 {
        (v - self.mean as f32) / self.std()
    }

    /// A critic output in return units.
    pub fn denormalise(&self, v: f32) -> f32 {
        v * self.std() + self.mean as f32
    }
}

/// RLlib's adaptive KL coefficient: x1.5 when the KL is above twice the target, x0.5 below
/// half of it.
pub fn adapt_kl(coefficient: f32, kl: f32, target: f32) -> f32 {
    if kl > 2.0 * target {
        coefficient * 1.5
    } else if kl < 0.5 * target {
        coefficient * 0.5
    } else {
        coefficient
    }
}

/// One iteration's log line (the `metrics.csv` columns).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct IterationMetrics {
    /// Iteration (1-based).
    pub iteration: u64,
    /// Env steps so far.
    pub env_steps: u64,
    /// Mean return of the episodes that ended this iteration (NaN if none did).
    pub episodic_return: f32,
    /// Mean length of those episodes.
    pub episodic_length: f32,
    /// Episodes that ended this iteration.
    pub episodes: usize,
    /// Env steps per second of this iteration (rollout and update).
    pub sps: f32,
    /// Mean per-step MPJPE of the target over the iteration's steps with a reconstruction, mm.
    pub mpjpe_mm: f32,
    /// Share of the iteration's steps with MPJPE <= 200 mm.
    pub success_rate: f32,
    /// Mean reward per agent-step.
    pub mean_reward: f32,
    /// Mean team reward per step.
    pub mean_team_reward: f32,
    /// Learning rate used.
    pub learning_rate: f64,
    /// The KL coefficient used in this iteration's updates.
    pub kl_coeff: f32,
    /// Mean loss terms over the iteration's minibatch steps.
    pub losses: LossStats,
    /// Mean gradient norm before clipping.
    pub grad_norm: f32,
    /// Explained variance of the value targets by the critic.
    pub explained_variance: f32,
    /// Seconds in the rollout.
    pub rollout_s: f32,
    /// Seconds in the update.
    pub update_s: f32,
}

impl IterationMetrics {
    /// Every `metrics.csv` column in order, its name (the keys cleanrl logs, so that its users
    /// know them at a glance) beside its value: each column is defined here once.
    pub fn columns(&self) -> Vec<(String, String)> {
        let l = &self.losses;
        let mut columns: Vec<(String, String)> = [
            ("iteration", self.iteration.to_string()),
            ("global_step", self.env_steps.to_string()),
            ("charts/episodic_return", self.episodic_return.to_string()),
            ("charts/episodic_length", self.episodic_length.to_string()),
            ("charts/episodes", self.episodes.to_string()),
            ("charts/SPS", format!("{:.1}", self.sps)),
            ("charts/learning_rate", self.learning_rate.to_string()),
            ("pose/mpjpe_mm", self.mpjpe_mm.to_string()),
            ("pose/success_rate", self.success_rate.to_string()),
            ("charts/mean_reward", self.mean_reward.to_string()),
            ("charts/mean_team_reward", self.mean_team_reward.to_string()),
            ("losses/loss", l.total.to_string()),
            ("losses/policy_loss", l.policy.to_string()),
            ("losses/value_loss", l.value.to_string()),
            ("losses/entropy", l.entropy.to_string()),
            ("losses/approx_kl", l.kl.to_string()),
            ("losses/clipfrac", l.clip_fraction.to_string()),
            ("losses/explained_variance", self.explained_variance.to_string()),
            ("losses/kl_coeff", self.kl_coeff.to_string()),
            ("losses/grad_norm", self.grad_norm.to_string()),
        ]
        .into_iter()
        .map(|(name, value)| (name.to_string(), value))
        .collect();
        columns.extend(
            l.wdl.iter().map(|(head, w)| (format!("losses/wdl_{}", head.name()), w.to_string())),
        );
        columns.push(("time/rollout_s".into(), format!("{:.3}", self.rollout_s)));
        columns.push(("time/update_s".into(), format!("{:.3}", self.update_s)));
        columns
    }

    /// The CSV header: the names of [`IterationMetrics::columns`].
    pub fn csv_header() -> String {
        let names: Vec<String> =
            IterationMetrics::default().columns().into_iter().map(|(name, _)| name).collect();
        names.join(",")
    }

    /// One CSV row: the values of [`IterationMetrics::columns`].
    pub fn csv_row(&self) -> String {
        let values: Vec<String> = self.columns().into_iter().map(|(_, v)| v).collect();
        values.join(",")
    }
}

/// What a rollout's episodes and steps came to: the `charts/*` and `pose/*` metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RolloutSummary {
    episodic_return: f32,
    episodic_length: f32,
    episodes: usize,
    mpjpe_mm: f32,
    success_rate: f32,
    mean_reward: f32,
    mean_team_reward: f32,
}

impl RolloutSummary {
    fn of(rollout: &Rollout) -> Self {
        let finite: Vec<f32> =
            rollout.step_mpjpe_mm.iter().copied().filter(|m| m.is_finite()).collect();
        let counted = rollout.valid.iter().step_by(rollout.agents).filter(|&&v| v).count().max(1);
        let success = finite.iter().filter(|&&m| m <= 200.0).count();
        let valid_rewards: Vec<(f32, f32)> = rollout
            .valid
            .iter()
            .zip(rollout.rewards.iter().zip(&rollout.team_rewards))
            .filter(|(v, _)| **v)
            .map(|(_, (r, t))| (*r, *t))
            .collect();
        let mean = |v: &[f32]| {
            if v.is_empty() { f32::NAN } else { v.iter().sum::<f32>() / v.len() as f32 }
        };
        let episodes = &rollout.episodes;
        Self {
            episodic_return: mean(&episodes.iter().map(|e| e.mean_return).collect::<Vec<_>>()),
            episodic_length: mean(&episodes.iter().map(|e| e.length as f32).collect::<Vec<_>>()),
            episodes: episodes.len(),
            mpjpe_mm: mean(&finite),
            success_rate: success as f32 / counted as f32,
            mean_reward: mean(&valid_rewards.iter().map(|p| p.0).collect::<Vec<_>>()),
            mean_team_reward: mean(&valid_rewards.iter().map(|p| p.1).collect::<Vec<_>>()),
        }
    }
}

/// The trainer's own state besides the network, the optimizer and the envs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainerState {
    /// Iterations done.
    pub iteration: u64,
    /// Env steps done.
    pub env_steps: u64,
    /// The KL coefficient.
    pub kl_coeff: f32,
    /// Value normalisation statistics.
    pub value_norm: ValueNorm,
    /// The minibatch shuffler's stream.
    pub shuffler: StreamState,
}

/// A training run in memory.
#[derive(Debug)]
pub struct Trainer {
    config: TrainConfig,
    shape: NetShape,
    learner: Learner,
    collector: Collector,
    shuffler: ChaCha8Rng,
    iteration: u64,
    env_steps: u64,
    kl_coeff: f32,
    value_norm: ValueNorm,
}

/// The network shape a config trains.
pub fn net_shape(config: &TrainConfig) -> NetShape {
    net_shape_for(&config.env, config.hidden)
}

/// The shape of a network of width `hidden` acting in envs of `env`'s settings.
pub fn net_shape_for(env: &activepose_env::EnvConfig, hidden: usize) -> NetShape {
    let components = env.world.action_space.nvec().len();
    NetShape {
        observation: observation_len_of(env),
        state: state_len(env.max_cameras, components),
        components,
        hidden,
    }
}

/// The config's env instances: instance `k` holds `1 + k mod 6` people (with `mix_humans`)
/// and starts with `placements[(k / 6) mod len]` (when given), seeded with `k`.
///
/// # Errors
/// An env config the simulator refuses.
pub fn training_envs(config: &TrainConfig, scene: Arc<Scene>) -> Result<VecEnv, TrainError> {
    let envs = (0..config.ppo.instances)
        .map(|k| {
            let mut env = config.env.clone();
            if config.mix_humans {
                env.world.humans = 1 + k % 6;
            }
            if !config.placements.is_empty() {
                env.world.placement = config.placements[(k / 6) % config.placements.len()];
            }
            activepose_env::CrowdPoseEnv::new(scene.clone(), env, k as u64)
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(TrainError::Env)?;
    VecEnv::from_envs(envs).map_err(TrainError::Env)
}

/// Adam's settings of a config.
pub fn adam_settings(config: &TrainConfig) -> AdamSettings {
    AdamSettings { epsilon: config.ppo.adam_epsilon, ..AdamSettings::default() }
}

impl Trainer {
    /// A fresh run of `config` in `scene`.
    ///
    /// # Errors
    /// An env config the simulator refuses.
    pub fn new(config: TrainConfig, scene: Arc<Scene>) -> Result<Self, TrainError> {
        let shape = net_shape(&config);
        let learner = Learner::new(shape, config.seed, adam_settings(&config));
        let envs = training_envs(&config, scene)?;
        let collector = Collector::new(envs, shape, config.seed).map_err(TrainError::Env)?;
        let mut shuffler = ChaCha8Rng::seed_from_u64(config.seed);
        shuffler.set_stream(activepose_sim::streams::MINIBATCH_SHUFFLE);
        Ok(Self {
            kl_coeff: config.ppo.kl_initial,
            config,
            shape,
            learner,
            collector,
            shuffler,
            iteration: 0,
            env_steps: 0,
            value_norm: ValueNorm::default(),
        })
    }

    /// The config.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// The network and optimizer.
    pub fn learner(&self) -> &Learner {
        &self.learner
    }

    /// Iterations done.
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// Env steps done.
    pub fn env_steps(&self) -> u64 {
        self.env_steps
    }

    /// Whether the run has reached its length.
    pub fn finished(&self) -> bool {
        self.env_steps >= self.config.total_env_steps
    }

    /// The trainer's own state (for checkpoints).
    pub fn state(&self) -> TrainerState {
        TrainerState {
            iteration: self.iteration,
            env_steps: self.env_steps,
            kl_coeff: self.kl_coeff,
            value_norm: self.value_norm,
            shuffler: StreamState::of(&self.shuffler),
        }
    }

    /// The collector (envs and carried LSTM state).
    pub fn collector(&self) -> &Collector {
        &self.collector
    }

    /// Puts a checkpoint's parts back.
    ///
    /// # Errors
    /// Parts of another run's sizes.
    pub fn restore(
        &mut self,
        learner: Learner,
        state: TrainerState,
        collector: crate::rollout::CollectorState,
        envs: &activepose_env::vector::VecEnvSnapshot,
    ) -> Result<(), TrainError> {
        if *learner.shape() != self.shape {
            return Err(TrainError::Checkpoint(format!(
                "the checkpoint's network {:?} is not this config's {:?}",
                learner.shape(),
                self.shape
            )));
        }
        self.collector.restore(collector, envs)?;
        self.shuffler = state
            .shuffler
            .generator("trainer.shuffler")
            .map_err(|e| TrainError::Checkpoint(e.to_string()))?;
        self.learner = learner;
        self.iteration = state.iteration;
        self.env_steps = state.env_steps;
        self.kl_coeff = state.kl_coeff;
        self.value_norm = state.value_norm;
        Ok(())
    }

    /// One iteration: rollout, advantages, `epochs` passes of minibatch updates, KL
    /// adaptation.
    ///
    /// # Errors
    /// Env errors and non-finite losses ([`TrainError::NonFinite`], naming the loss and the
    /// iteration).
    pub fn iterate(&mut self) -> Result<IterationMetrics, TrainError> {
        let start = Instant::now();
        // Collect: every instance steps `fragment_steps` with the acting network.
        let rollout = self.collector.collect(&self.learner, self.config.ppo.fragment_steps)?;
        let rollout_s = start.elapsed().as_secs_f32();
        // Advantages (GAE) and value targets.
        let learning_rate = self.config.learning_rate(self.env_steps);
        let (advantages, returns, explained_variance) = self.advantages(&rollout);
        // Minibatch passes over shuffled sequences.
        let update_start = Instant::now();
        let (losses, grad_norm) =
            self.minibatch_passes(&rollout, &advantages, &returns, learning_rate)?;
        // The KL rule for the next iteration.
        let kl_used = self.kl_coeff;
        self.kl_coeff = adapt_kl(self.kl_coeff, losses.kl, self.config.ppo.kl_target);
        self.iteration += 1;
        self.env_steps += self.config.steps_per_iteration();
        let update_s = update_start.elapsed().as_secs_f32();
        // Metrics.
        let episodes = RolloutSummary::of(&rollout);
        Ok(IterationMetrics {
            iteration: self.iteration,
            env_steps: self.env_steps,
            episodic_return: episodes.episodic_return,
            episodic_length: episodes.episodic_length,
            episodes: episodes.episodes,
            sps: self.config.steps_per_iteration() as f32 / start.elapsed().as_secs_f32(),
            mpjpe_mm: episodes.mpjpe_mm,
            success_rate: episodes.success_rate,
            mean_reward: episodes.mean_reward,
            mean_team_reward: episodes.mean_team_reward,
            learning_rate,
            kl_coeff: kl_used,
            losses,
            grad_norm,
            explained_variance,
            rollout_s,
            update_s,
        })
    }

    /// `epochs` passes over the rollout's sequences in shuffled minibatches, one learner step
    /// each; the mean loss terms and the mean gradient norm before clipping.
    fn minibatch_passes(
        &mut self,
        rollout: &Rollout,
        advantages: &[f32],
        returns: &[f32],
        learning_rate: f64,
    ) -> Result<(LossStats, f32), TrainError> {
        let mut order: Vec<usize> = (0..rollout.sequences).collect();
        let mut total = LossStats::default();
        let mut grad_norm = 0.0;
        let mut updates = 0usize;
        let coefficients = self.config.coefficients(self.kl_coeff);
        for _ in 0..self.config.ppo.epochs {
            order.shuffle(&mut self.shuffler);
            for chunk in order.chunks(self.config.ppo.minibatch_sequences) {
                let batch = assemble(rollout, chunk, advantages, returns, &self.shape);
                if batch.weights.iter().all(|&w| w == 0.0) {
                    continue;
                }
                let (stats, norm) = self
                    .learner
                    .step(
                        &batch,
                        &coefficients,
                        learning_rate,
                        self.config.ppo.max_grad_norm,
                        self.config.threads.max(1),
                    )
                    .map_err(|e| match e {
                        TrainError::NonFinite { what, value } => TrainError::NonFinite {
                            what: format!("{what} at iteration {}", self.iteration + 1),
                            value,
                        },
                        other => other,
                    })?;
                total.add(&stats);
                grad_norm += norm;
                updates += 1;
            }
        }
        let scale = 1.0 / updates.max(1) as f32;
        let mut losses = total;
        losses.scale(scale);
        Ok((losses, grad_norm * scale))
    }

    /// Advantages and value targets (in the critic's units) of every sample, and the
    /// explained variance of the targets by the critic.
    fn advantages(&mut self, r: &Rollout) -> (Vec<f32>, Vec<f32>, f32) {
        let (gamma, lambda) = (self.config.ppo.gamma, self.config.ppo.gae_lambda);
        let norm = self.config.ppo.value_normalization.then_some(self.value_norm);
        let denorm = |v: f32| norm.map_or(v, |n| n.denormalise(v));
        let n = r.sequences * r.steps;
        let mut adv = vec![0.0; n];
        let mut ret = vec![0.0; n];
        for s in 0..r.sequences {
            let range = s * r.steps..(s + 1) * r.steps;
            let steps: Vec<GaeStep> = range
                .clone()
                .map(|k| GaeStep {
                    reward: r.rewards[k],
                    value: denorm(r.values[k]),
                    terminated: r.terminated[k],
                    truncated: r.truncated[k],
                    valid: r.valid[k],
                })
                .collect();
            let (a, t) = advantages(&steps, denorm(r.next_values[s]), gamma, lambda);
            adv[range.clone()].copy_from_slice(&a);
            ret[range].copy_from_slice(&t);
        }
        // Explained variance in return units, over valid samples.
        let pairs: Vec<(f32, f32)> =
            (0..n).filter(|&k| r.valid[k]).map(|k| (ret[k], denorm(r.values[k]))).collect();
        let explained = explained_variance(&pairs);
        if self.config.ppo.value_normalization {
            self.value_norm.update((0..n).filter(|&k| r.valid[k]).map(|k| ret[k]));
            let updated = self.value_norm;
            for (k, v) in ret.iter_mut().enumerate() {
                if r.valid[k] {
                    *v = updated.normalise(*v);
                }
            }
        }
        (adv, ret, explained)
    }
}

/// `1 - Var(target - prediction) / Var(target)` over `(target, prediction)` pairs.
pub fn explained_variance(pairs: &[(f32, f32)]) -> f32 {
    if pairs.len() < 2 {
        return f32::NAN;
    }
    let n = pairs.len() as f64;
    let mean_t = pairs.iter().map(|p| p.0 as f64).sum::<f64>() / n;
    let var_t = pairs.iter().map(|p| (p.0 as f64 - mean_t).powi(2)).sum::<f64>() / n;
    let diffs: Vec<f64> = pairs.iter().map(|p| (p.0 - p.1) as f64).collect();
    let mean_d = diffs.iter().sum::<f64>() / n;
    let var_d = diffs.iter().map(|d| (d - mean_d).powi(2)).sum::<f64>() / n;
    if var_t == 0.0 { f32::NAN } else { (1.0 - var_d / var_t) as f32 }
}

/// The minibatch of sequences `chunk` of a rollout, with its sample weights and WDL targets.
pub fn assemble(
    r: &Rollout,
    chunk: &[usize],
    adv: &[f32],
    returns: &[f32],
    shape: &NetShape,
) -> Minibatch {
    let t = r.steps;
    let n = chunk.len() * t;
    let hidden = shape.hidden;
    let logits = shape.logits();
    let samples: Vec<usize> = chunk.iter().flat_map(|&s| s * t..(s + 1) * t).collect();
    let gather = |v: &[f32], width: usize| -> Vec<f32> {
        let mut out = Vec::with_capacity(n * width);
        for &k in &samples {
            out.extend_from_slice(&v[k * width..(k + 1) * width]);
        }
        out
    };
    let gather_seq = |v: &[f32], width: usize| -> Vec<f32> {
        let mut out = Vec::with_capacity(chunk.len() * width);
        for &s in chunk {
            out.extend_from_slice(&v[s * width..(s + 1) * width]);
        }
        out
    };
    let valid: Vec<bool> = samples.iter().map(|&k| r.valid[k]).collect();
    let count = valid.iter().filter(|&&v| v).count();
    let per_valid = if count > 0 { 1.0 / count as f32 } else { 0.0 };
    let weights: Vec<f32> = valid.iter().map(|&v| if v { per_valid } else { 0.0 }).collect();
    let old_log_prob = gather(&r.log_prob, 1);
    let raw_logits = gather(&r.logits, logits);
    let mask = gather(&r.logit_mask, logits);
    let old_logits: Vec<f32> = raw_logits.iter().zip(&mask).map(|(l, m)| l + m).collect();

    let one_slot = |values: Vec<f32>| WdlTargets { slots: 1, values, weights: weights.clone() };
    let peers_slots = r.agents.saturating_sub(1);
    let peers = if peers_slots == 0 {
        WdlTargets { slots: 1, values: vec![0.0; n * 2], weights: vec![0.0; n] }
    } else {
        WdlTargets {
            slots: peers_slots,
            values: gather(&r.peers_next, peers_slots * 2),
            weights: weights
                .iter()
                .flat_map(|&w| std::iter::repeat_n(w / peers_slots as f32, peers_slots))
                .collect(),
        }
    };
    let reward_values: Vec<f32> = samples.iter().flat_map(|&k| [r.team_rewards[k], 0.0]).collect();
    let slots_ped = MAX_HUMANS - 1;
    let present: Vec<usize> = samples
        .iter()
        .map(|&k| {
            r.pedestrians_present[k * slots_ped..(k + 1) * slots_ped].iter().filter(|&&p| p).count()
        })
        .collect();
    let with_pedestrians =
        samples.iter().zip(&present).filter(|(k, p)| r.valid[**k] && **p > 0).count();
    let mut ped_weights = vec![0.0; n * slots_ped];
    for (row, &k) in samples.iter().enumerate() {
        if r.valid[k] && present[row] > 0 {
            let w = 1.0 / (with_pedestrians as f32 * present[row] as f32);
            for p in 0..slots_ped {
                if r.pedestrians_present[k * slots_ped + p] {
                    ped_weights[row * slots_ped + p] = w;
                }
            }
        }
    }
    let pedestrians = WdlTargets {
        slots: slots_ped,
        values: gather(&r.pedestrians_next, slots_ped * 2),
        weights: ped_weights,
    };
    Minibatch {
        sequences: chunk.len(),
        steps: t,
        observations: gather(&r.observations, shape.observation),
        states: gather(&r.states, shape.state),
        keep: gather(&r.keep, 1),
        initial_h: gather_seq(&r.initial_h, hidden),
        initial_c: gather_seq(&r.initial_c, hidden),
        action_one_hot: gather(&r.action_one_hot, logits),
        logit_mask: mask,
        old_logits,
        old_log_prob,
        advantages: gather(adv, 1),
        returns: gather(returns, 1),
        old_values: gather(&r.values, 1),
        weights: weights.clone(),
        wdl: PerHead([
            one_slot(gather(&r.own_next, 2)),
            peers,
            one_slot(reward_values),
            one_slot(gather(&r.target_next, 2)),
            pedestrians,
        ]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kl_coefficient_adapts_as_rllib() {
        assert_eq!(adapt_kl(0.2, 0.03, 0.01), 0.2 * 1.5);
        assert_eq!(adapt_kl(0.2, 0.004, 0.01), 0.1);
        assert_eq!(adapt_kl(0.2, 0.01, 0.01), 0.2);
    }

    #[test]
    fn value_normalisation_round_trips() {
        let mut n = ValueNorm::default();
        n.update([1.0f32, 3.0, 5.0, 7.0].into_iter());
        assert!((n.mean - 4.0).abs() < 1e-12);
        assert!((n.std() - (20.0f32 / 3.0).sqrt()).abs() < 1e-5);
        assert!((n.denormalise(n.normalise(2.5)) - 2.5).abs() < 1e-5);
    }

    #[test]
    fn explained_variance_of_a_perfect_and_a_constant_critic() {
        let pairs: Vec<(f32, f32)> = (0..10).map(|i| (i as f32, i as f32)).collect();
        assert!((explained_variance(&pairs) - 1.0).abs() < 1e-6);
        let flat: Vec<(f32, f32)> = (0..10).map(|i| (i as f32, 4.5)).collect();
        assert!(explained_variance(&flat).abs() < 1e-6);
    }
}
