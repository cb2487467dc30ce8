//! The network behind a small interface of its own (forward for acting, one optimisation step
//! on a minibatch, save and load): what the training loop needs of a learner. Today's one
//! learner runs the hand-written kernel ([`crate::net_kernel`]) on the CPU; another (a second
//! kernel of the same mathematics on another device) would implement [`Network`] without
//! touching the loop.
//!
//! One minibatch step: the minibatch's sequences are split over the threads; each thread
//! computes its part's loss and every parameter's gradient by hand ([`crate::net_kernel`]),
//! with loss terms weighted by the *whole* minibatch's counts; [`crate::adam::Adam`] adds the
//! parts' gradients in a fixed order, clips them by their global norm and steps the network
//! once. The learner's parameters are plain values of its own ([`crate::params`]): nothing
//! of a step is recorded in an autodiff graph, so nothing can pile up over a run
//! (docs/training.md, "Why training with WDL off slowed down"; `tests/graph_growth.rs`).

use crate::TrainError;
use crate::adam::Adam;
pub use crate::adam::AdamSettings;
use crate::minibatch::{LossCoefficients, LossStats, Minibatch};
use crate::net_kernel;
use crate::params::NetParams;
use crate::shape::NetShape;

/// One minibatch part's gradients, per parameter in field order (`None`: none).
type PartGradients = Vec<Option<Vec<f32>>>;

/// What acting needs from one step: logits, values and the target prediction per agent.
#[derive(Debug, Clone, PartialEq)]
pub struct ActOutput {
    /// `[agents, logits]`.
    pub logits: Vec<f32>,
    /// `[agents]` critic values.
    pub values: Vec<f32>,
    /// `[agents, 80]` target MDN outputs.
    pub target_mdn: Vec<f32>,
}

/// What the training loop needs of a network and its optimizer: act for a batch of agents,
/// one optimisation step on a minibatch, and its state as bytes. [`Learner`] is the one
/// implementation (the hand-written kernel on the CPU, parameters in a burn module).
pub trait Network {
    /// The network's sizes.
    fn shape(&self) -> &NetShape;
    /// One acting step for `agents` agents: observations `[agents, obs]`, states `[agents,
    /// state]`, the carried LSTM state (`h`, `c`: `[agents, hidden]`, updated in place), and
    /// `keep` per agent (0 at an episode start, which zeroes the state first).
    fn act(
        &self,
        observations: &[f32],
        states: &[f32],
        keep: &[f32],
        h: &mut Vec<f32>,
        c: &mut Vec<f32>,
    ) -> ActOutput;
    /// One optimisation step on a minibatch: the loss split over `threads` parts of its
    /// sequences, gradients clipped to a global norm of `max_grad_norm`, then the optimizer
    /// with `learning_rate`; returns the loss terms and the gradient norm before clipping.
    ///
    /// # Errors
    /// [`TrainError::NonFinite`] when a loss term or the norm is NaN or infinite (the network
    /// is then left as it was).
    fn step(
        &mut self,
        batch: &Minibatch,
        coefficients: &LossCoefficients,
        learning_rate: f64,
        max_grad_norm: f32,
        threads: usize,
    ) -> Result<(LossStats, f32), TrainError>;
    /// The parameters as bytes.
    ///
    /// # Errors
    /// A record error.
    fn model_bytes(&self) -> Result<Vec<u8>, TrainError>;
    /// The optimizer's state as bytes.
    ///
    /// # Errors
    /// A record error.
    fn optimizer_bytes(&self) -> Result<Vec<u8>, TrainError>;
}

/// The policy network with its optimizer: the hand-written kernel's parameters as plain
/// values, stepped in place, and saved as a burnpack file.
pub struct Learner {
    shape: NetShape,
    /// The parameters in the network's field order.
    params: NetParams,
    optimizer: Adam,
}

impl std::fmt::Debug for Learner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Learner").field("shape", &self.shape).finish_non_exhaustive()
    }
}

impl Learner {
    /// A fresh network (initialised from `seed`) and optimizer.
    pub fn new(shape: NetShape, seed: u64, adam: AdamSettings) -> Self {
        Self { shape, params: NetParams::initial(&shape, seed), optimizer: Adam::new(adam) }
    }

    /// Parameters (values) in the network.
    pub fn parameters(&self) -> usize {
        self.params.count()
    }

    /// A learner of `shape` with the parameters (and, when given, optimizer state) saved by
    /// [`Network::model_bytes`] and [`Network::optimizer_bytes`].
    ///
    /// # Errors
    /// Bytes that are not a record of this network.
    pub fn from_bytes(
        shape: NetShape,
        adam: AdamSettings,
        model: &[u8],
        optimizer: Option<&[u8]>,
    ) -> Result<Self, TrainError> {
        let params = NetParams::from_burnpack(&shape, model)?;
        let optimizer = match optimizer {
            Some(bytes) => Adam::from_bytes(adam, bytes)?,
            None => Adam::new(adam),
        };
        Ok(Self { shape, params, optimizer })
    }

    /// The parameters, in the network's field order.
    pub fn params(&self) -> &NetParams {
        &self.params
    }
}

impl Network for Learner {
    fn shape(&self) -> &NetShape {
        &self.shape
    }

    fn act(
        &self,
        observations: &[f32],
        states: &[f32],
        keep: &[f32],
        h: &mut Vec<f32>,
        c: &mut Vec<f32>,
    ) -> ActOutput {
        let out =
            net_kernel::act(&self.params.views(), &self.shape, observations, states, keep, h, c);
        *h = out.h;
        *c = out.c;
        ActOutput { logits: out.logits, values: out.values, target_mdn: out.target_mdn }
    }

    fn step(
        &mut self,
        batch: &Minibatch,
        coefficients: &LossCoefficients,
        learning_rate: f64,
        max_grad_norm: f32,
        threads: usize,
    ) -> Result<(LossStats, f32), TrainError> {
        let parts = threads.clamp(1, batch.sequences.max(1));
        let bounds: Vec<std::ops::Range<usize>> = (0..parts)
            .map(|p| p * batch.sequences / parts..(p + 1) * batch.sequences / parts)
            .collect();
        let params = self.params.views();
        let run = |range: std::ops::Range<usize>| {
            let part = batch.sequences_range(range);
            let (stats, grads) =
                net_kernel::loss_and_gradients(&params, &self.shape, &part, coefficients);
            (grads.into_list(), stats)
        };
        let results: Vec<(PartGradients, LossStats)> =
            if parts == 1 { vec![run(bounds[0].clone())] } else { run_parts(&bounds, &run) };
        let mut stats = LossStats::default();
        for (_, part) in &results {
            stats.add(part);
        }
        if let Some(term) = stats.first_non_finite() {
            return Err(TrainError::NonFinite {
                what: format!("losses/{term}"),
                value: stats.total,
            });
        }
        // Each parameter's gradients, in part order.
        let mut grads: Vec<Vec<Vec<f32>>> = vec![Vec::new(); self.params.list().len()];
        for (part, _) in results {
            for (slot, grad) in grads.iter_mut().zip(part) {
                slot.extend(grad);
            }
        }
        let params =
            self.params.list_mut().iter_mut().map(|p| (p.id, p.values.as_mut_slice())).collect();
        let norm = self.optimizer.step_in_place(params, grads, learning_rate, max_grad_norm)?;
        Ok((stats, norm))
    }

    fn model_bytes(&self) -> Result<Vec<u8>, TrainError> {
        self.params.to_burnpack()
    }

    fn optimizer_bytes(&self) -> Result<Vec<u8>, TrainError> {
        Ok(self.optimizer.to_bytes())
    }
}

/// Runs `run` on every range, one thread each (rayon's pool), results in range order.
fn run_parts<F>(bounds: &[std::ops::Range<usize>], run: &F) -> Vec<(PartGradients, LossStats)>
where
    F: Fn(std::ops::Range<usize>) -> (PartGradients, LossStats) + Sync,
{
    match bounds {
        [] => Vec::new(),
        [one] => vec![run(one.clone())],
        _ => {
            let mid = bounds.len() / 2;
            let (a, b) =
                rayon::join(|| run_parts(&bounds[..mid], run), || run_parts(&bounds[mid..], run));
            a.into_iter().chain(b).collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{reference_coefficients, synthetic_minibatch};

    #[test]
    fn splitting_the_minibatch_over_threads_gives_the_same_step() {
        let shape = NetShape { observation: 6, state: 4, components: 3, hidden: 8 };
        let batch = synthetic_minibatch(&shape, 4, 3, 2);
        let mut one = Learner::new(shape, 3, AdamSettings::default());
        let mut two = Learner::new(shape, 3, AdamSettings::default());
        let (a, na) = one.step(&batch, &reference_coefficients(), 1e-3, 50.0, 1).unwrap();
        let (b, nb) = two.step(&batch, &reference_coefficients(), 1e-3, 50.0, 2).unwrap();
        assert!((a.total - b.total).abs() < 1e-5 * a.total.abs().max(1.0), "{a:?} vs {b:?}");
        assert!((na - nb).abs() < 1e-4 * na, "{na} vs {nb}");
        let obs = vec![0.1; shape.observation];
        let st = vec![0.2; shape.state];
        let out = |l: &Learner| {
            let (mut h, mut c) = (vec![0.0; 8], vec![0.0; 8]);
            l.act(&obs, &st, &[0.0], &mut h, &mut c).logits
        };
        for (x, y) in out(&one).iter().zip(out(&two)) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
    }

    #[test]
    fn a_saved_learner_loads_back_identically() {
        let shape = NetShape { observation: 6, state: 4, components: 3, hidden: 8 };
        let mut learner = Learner::new(shape, 4, AdamSettings::default());
        let batch = synthetic_minibatch(&shape, 2, 3, 5);
        learner.step(&batch, &reference_coefficients(), 1e-3, 50.0, 1).unwrap();
        let model = learner.model_bytes().unwrap();
        let optimizer = learner.optimizer_bytes().unwrap();
        let mut loaded =
            Learner::from_bytes(shape, AdamSettings::default(), &model, Some(&optimizer)).unwrap();
        learner.step(&batch, &reference_coefficients(), 1e-3, 50.0, 1).unwrap();
        loaded.step(&batch, &reference_coefficients(), 1e-3, 50.0, 1).unwrap();
        assert!(
            learner.model_bytes().unwrap() == loaded.model_bytes().unwrap(),
            "the optimizer state came back too"
        );
        assert!(
            Learner::from_bytes(shape, AdamSettings::default(), b"not a record", None).is_err()
        );
    }
}

#[cfg(test)]
mod record_tests {
    use super::*;

    /// Every committed policy (`results/train/*/checkpoint/model.bpk`, written by burn's
    /// recorder) loads, and saves back to the same bytes.
    #[test]
    fn every_committed_checkpoint_loads_and_saves_back_to_the_same_bytes() {
        let results = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results/train");
        let mut checked = 0;
        for run in std::fs::read_dir(&results).unwrap() {
            let dir = run.unwrap().path().join("checkpoint");
            if !dir.join("model.bpk").is_file() {
                continue;
            }
            let (learner, _) = crate::checkpoint::load_policy(&dir).expect("a committed policy");
            let saved = std::fs::read(dir.join("model.bpk")).unwrap();
            assert!(learner.model_bytes().unwrap() == saved, "{}: same bytes", dir.display());
            checked += 1;
        }
        assert!(checked >= 10, "{checked} committed policies");
    }

    /// A fresh network's file is what burn's recorder writes for the reference module of the
    /// same seed (`model::PolicyNet`, on plain and on autodiff tensors), byte for byte: the
    /// same values, names, ids and layout.
    #[test]
    fn a_fresh_learners_file_is_burns_record_of_the_reference_module() {
        use burn::module::Module;
        use burn::tensor::Device;
        let shape = NetShape { observation: 6, state: 4, components: 3, hidden: 8 };
        let ours = Learner::new(shape, 9, AdamSettings::default()).model_bytes().unwrap();
        for device in [Device::flex(), Device::flex().autodiff()] {
            let reference = crate::model::PolicyNet::new(&shape, 9, &device);
            let bytes = reference.into_record().into_bytes().unwrap().to_vec();
            assert!(ours == bytes, "our burnpack writer gives burn's bytes");
        }
    }
}

#[cfg(test)]
mod non_finite_tests {
    use super::*;
    use crate::fixtures::{reference_coefficients, synthetic_minibatch};

    #[test]
    fn a_nan_loss_is_refused_and_leaves_the_network_unchanged() {
        let shape = NetShape { observation: 6, state: 4, components: 3, hidden: 8 };
        let mut learner = Learner::new(shape, 1, AdamSettings::default());
        let before = learner.model_bytes().unwrap();
        let mut batch = synthetic_minibatch(&shape, 2, 3, 0);
        batch.returns[4] = f32::NAN;
        let err = learner.step(&batch, &reference_coefficients(), 1e-3, 50.0, 1).unwrap_err();
        assert!(err.to_string().contains("losses/"), "{err}");
        assert!(learner.model_bytes().unwrap() == before, "no update applied");
    }
}
