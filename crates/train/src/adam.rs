//! The optimizer step: the minibatch parts' gradients added, clipped to a global norm, and
//! Adam, in one pass over each parameter's values, parameters in parallel.
//!
//! Element for element this is burn's `GradientsAccumulator`, a global-norm clip as PyTorch's
//! `clip_grad_norm_` and burn's (= PyTorch's) `Adam`, with two differences:
//! - **One fused pass instead of about twenty tensor operations.** Through burn's optimizer
//!   every operation of the update (scale, add, square, sqrt, divide, ...) is its own pass
//!   over all 671,514 values on one thread: 4.6 ms of a 21 ms minibatch step (`TIMING`
//!   instrumentation, 2026-12-15), here about a millisecond.
//! - **Moments are kept out of the subnormal range.** A parameter whose gradient stays near
//!   zero (an input slot that no camera of a small team fills) has its moments decay by
//!   `beta_1` and `beta_2` each step until they are subnormal floats, and every multiplication
//!   on a subnormal costs a microcode assist on x86: after the 700k-step run, Adam's
//!   multiplications took a third of the step (`activepose bench train --checkpoint`,
//!   23 -> 44 ms). A moment below [`FLUSH_BELOW`] in magnitude is set to zero, which changes
//!   an update by at most `lr * 1e-30 / epsilon`.
//!
//! The state is saved in a small binary format of its own ([`Adam::to_bytes`]).

use std::collections::BTreeMap;

use rayon::prelude::*;
// Adam over a burn module (`Adam::step`: PlaneSweepPose's training and the tests).
#[cfg(feature = "burn")]
use {
    burn::module::{Module, ModuleMapper, ModuleVisitor, Param, ParamId},
    burn::optim::GradientsParams,
    burn::tensor::{Tensor, TensorData},
    std::collections::HashMap,
};

use crate::TrainError;

/// Moments smaller than this in magnitude are set to zero (the smallest normal f32 is about
/// 1.2e-38).
pub const FLUSH_BELOW: f32 = 1e-30;

/// Adam's settings (the paper's RLlib defaults, docs/paper.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamSettings {
    /// `beta_1`.
    pub beta_1: f32,
    /// `beta_2`.
    pub beta_2: f32,
    /// `epsilon` (PyTorch's and RLlib's 1e-8; burn's default is 1e-5).
    pub epsilon: f32,
}

impl Default for AdamSettings {
    fn default() -> Self {
        Self { beta_1: 0.9, beta_2: 0.999, epsilon: 1e-8 }
    }
}

/// One parameter's moments.
#[derive(Debug, Clone, PartialEq)]
struct Moments {
    /// Steps taken.
    time: u64,
    /// First moment, one per value.
    first: Vec<f32>,
    /// Second moment, one per value.
    second: Vec<f32>,
}

/// Adam with its moments per parameter id.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    settings: AdamSettings,
    moments: BTreeMap<u64, Moments>,
}

/// A parameter's values and its summed gradient.
struct Slot<'a> {
    id: u64,
    values: &'a mut [f32],
    grad: Vec<f32>,
    /// The gradient's squared L2 norm.
    square: f64,
}

/// Values per parallel piece of the update.
const CHUNK: usize = 16_384;

/// One minibatch part's gradients, taken out parameter by parameter: burn's
/// [`GradientsParams`], or plain vectors by id ([`PlainGradients`], from
/// [`crate::net_kernel`]).
#[cfg(feature = "burn")]
pub trait PartGradients {
    /// Takes the gradient of parameter `id` (a `D`-dimensional tensor) out, flat in row-major
    /// order; `None` when this part has none.
    fn take<const D: usize>(&mut self, id: ParamId) -> Option<Vec<f32>>;
}

#[cfg(feature = "burn")]
impl PartGradients for GradientsParams {
    fn take<const D: usize>(&mut self, id: ParamId) -> Option<Vec<f32>> {
        // Taken out, not cloned: a tensor nobody else holds reads out without a copy.
        self.remove::<D>(id).map(|g| read(g.flatten(0, D - 1)))
    }
}

/// Gradients as plain vectors by parameter id.
#[cfg(feature = "burn")]
#[derive(Debug, Clone, Default)]
pub struct PlainGradients(pub HashMap<ParamId, Vec<f32>>);

#[cfg(feature = "burn")]
impl PartGradients for PlainGradients {
    fn take<const D: usize>(&mut self, id: ParamId) -> Option<Vec<f32>> {
        self.0.remove(&id)
    }
}

/// Reads every parameter that has a gradient in some part (a parameter without one is left
/// as it is, as burn's optimizers do).
#[cfg(feature = "burn")]
struct Gather<'a, G> {
    parts: &'a mut [G],
    slots: Vec<(ParamId, Tensor<1>, Vec<Vec<f32>>)>,
}

#[cfg(feature = "burn")]
impl<G: PartGradients> ModuleVisitor for Gather<'_, G> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let grads: Vec<Vec<f32>> =
            self.parts.iter_mut().filter_map(|part| part.take::<D>(param.id)).collect();
        if !grads.is_empty() {
            let values = param.val().inner().flatten(0, D - 1);
            self.slots.push((param.id, values, grads));
        }
    }
}

/// Puts the updated values back, keeping each parameter's id and settings.
#[cfg(feature = "burn")]
struct Replace {
    updated: HashMap<ParamId, Vec<f32>>,
}

#[cfg(feature = "burn")]
impl ModuleMapper for Replace {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let Some(values) = self.updated.remove(&param.id) else {
            return param;
        };
        let (id, tensor, mapper) = param.consume();
        let require_grad = tensor.is_require_grad();
        let shape = tensor.shape();
        let mut tensor = Tensor::<D>::from_data(TensorData::new(values, shape), &tensor.device());
        if require_grad {
            tensor = tensor.require_grad();
        }
        Param::from_mapped_value(id, tensor, mapper)
    }
}

#[cfg(feature = "burn")]
fn read(t: Tensor<1>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32 tensor")
}

/// The factor that brings a gradient of L2 norm `norm` to at most `max_norm`, as PyTorch's
/// `clip_grad_norm_` (`max_norm / (norm + 1e-6)`, 1 when the norm is within the limit).
pub fn clip_factor(norm: f32, max_norm: f32) -> f32 {
    if norm > max_norm { max_norm / (norm + 1e-6) } else { 1.0 }
}

const MAGIC: &[u8; 8] = b"APADAM01";

impl Adam {
    /// A fresh optimizer (no moments yet).
    pub fn new(settings: AdamSettings) -> Self {
        Self { settings, moments: BTreeMap::new() }
    }

    /// One step from `module`: the gradients of `parts` added in order, clipped to a global L2
    /// norm of `max_norm` (all parameters together), then Adam with `learning_rate`. Returns
    /// the updated module and the norm before clipping; a non-finite norm returns
    /// [`TrainError::NonFinite`] and changes no moment.
    ///
    /// # Errors
    /// A non-finite gradient norm, or saved moments that do not fit a parameter.
    #[cfg(feature = "burn")]
    pub fn step<M: Module, G: PartGradients>(
        &mut self,
        module: &M,
        mut parts: Vec<G>,
        learning_rate: f64,
        max_grad_norm: f32,
    ) -> Result<(M, f32), TrainError> {
        let mut gather = Gather { parts: &mut parts, slots: Vec::new() };
        module.visit(&mut gather);
        let (mut ids, mut values, mut grads) = (Vec::new(), Vec::new(), Vec::new());
        for (id, tensor, part_grads) in gather.slots {
            ids.push(id);
            values.push(read(tensor));
            grads.push(part_grads);
        }
        let params: Vec<(u64, &mut [f32])> =
            ids.iter().map(|id| id.val()).zip(values.iter_mut().map(Vec::as_mut_slice)).collect();
        let norm = self.step_in_place(params, grads, learning_rate, max_grad_norm)?;
        let updated = ids.into_iter().zip(values).collect();
        Ok((module.clone().map(&mut Replace { updated }), norm))
    }

    /// One step on parameters held as plain values, updated in place: `params[i]` with the
    /// gradients `grads[i]` of the parts that gave it one (in part order; a parameter without
    /// any is left as it is and not counted in the norm). The same arithmetic as
    /// `Adam::step` (feature `burn`), which calls it, in the same order; returns the norm before clipping.
    ///
    /// # Errors
    /// A non-finite gradient norm (nothing is changed then), or saved moments that do not fit
    /// a parameter.
    pub fn step_in_place(
        &mut self,
        params: Vec<(u64, &mut [f32])>,
        grads: Vec<Vec<Vec<f32>>>,
        learning_rate: f64,
        max_grad_norm: f32,
    ) -> Result<f32, TrainError> {
        let mut slots: Vec<Slot<'_>> = params
            .into_par_iter()
            .zip(grads)
            .filter(|(_, grads)| !grads.is_empty())
            .map(|((id, values), grads)| {
                let mut grads = grads.into_iter();
                let mut grad = grads.next().unwrap_or_default();
                for other in grads {
                    for (g, o) in grad.iter_mut().zip(other) {
                        *g += o;
                    }
                }
                let square = grad.iter().map(|g| f64::from(*g).powi(2)).sum();
                Slot { id, values, grad, square }
            })
            .collect();
        let norm = slots.iter().map(|s| s.square).sum::<f64>().sqrt() as f32;
        if !norm.is_finite() {
            return Err(TrainError::NonFinite { what: "losses/grad_norm".into(), value: norm });
        }
        for slot in &slots {
            if let Some(m) = self.moments.get(&slot.id)
                && m.first.len() != slot.values.len()
            {
                return Err(TrainError::Checkpoint(format!(
                    "the optimizer's moments for parameter {} hold {} values, the parameter {}",
                    slot.id,
                    m.first.len(),
                    slot.values.len()
                )));
            }
        }
        let clip = clip_factor(norm, max_grad_norm);
        let mut states: Vec<Moments> = slots
            .iter()
            .map(|s| {
                let mut m = self.moments.remove(&s.id).unwrap_or(Moments {
                    time: 0,
                    first: vec![0.0; s.values.len()],
                    second: vec![0.0; s.values.len()],
                });
                m.time += 1;
                m
            })
            .collect();
        let mut pieces = Vec::new();
        for (slot, state) in slots.iter_mut().zip(&mut states) {
            let constants = Constants::new(&self.settings, learning_rate as f32, clip, state.time);
            let chunks = slot
                .values
                .chunks_mut(CHUNK)
                .zip(slot.grad.chunks(CHUNK))
                .zip(state.first.chunks_mut(CHUNK))
                .zip(state.second.chunks_mut(CHUNK));
            pieces.extend(chunks.map(|(((p, g), m), v)| (constants, p, g, m, v)));
        }
        pieces.into_par_iter().for_each(|(constants, p, g, m, v)| constants.apply(p, g, m, v));
        for (slot, state) in slots.into_iter().zip(states) {
            self.moments.insert(slot.id, state);
        }
        Ok(norm)
    }

    /// The moments as bytes (`APADAM01`, then per parameter: id, steps, length, first and
    /// second moments; little-endian).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.extend((self.moments.len() as u64).to_le_bytes());
        for (id, m) in &self.moments {
            out.extend(id.to_le_bytes());
            out.extend(m.time.to_le_bytes());
            out.extend((m.first.len() as u64).to_le_bytes());
            for v in m.first.iter().chain(&m.second) {
                out.extend(v.to_le_bytes());
            }
        }
        out
    }

    /// Reads moments written by [`Adam::to_bytes`].
    ///
    /// # Errors
    /// Bytes that are not such a record (wrong header, truncated, trailing bytes).
    pub fn from_bytes(settings: AdamSettings, bytes: &[u8]) -> Result<Self, TrainError> {
        let bad = |what: &str| {
            TrainError::Record(format!(
                "optimizer state: {what} (not written by this version's optimizer)"
            ))
        };
        let mut reader = Reader {
            rest: bytes.strip_prefix(MAGIC.as_slice()).ok_or_else(|| bad("no APADAM01 header"))?,
        };
        let count = reader.word().ok_or_else(|| bad("truncated"))?;
        let mut moments = BTreeMap::new();
        for _ in 0..count {
            let entry = (|| {
                let (id, time, len) = (reader.word()?, reader.word()?, reader.word()?);
                let len = usize::try_from(len).ok()?;
                let floats: Vec<f32> = reader
                    .take(len.checked_mul(8)?)?
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
                    .collect();
                let (first, second) = floats.split_at(len);
                Some((id, Moments { time, first: first.to_vec(), second: second.to_vec() }))
            })()
            .ok_or_else(|| bad("truncated"))?;
            moments.insert(entry.0, entry.1);
        }
        if !reader.rest.is_empty() {
            return Err(bad("trailing bytes"));
        }
        Ok(Self { settings, moments })
    }
}

/// Reads little-endian words and byte runs off the front of a slice.
struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.rest.len() < n {
            return None;
        }
        let (head, tail) = self.rest.split_at(n);
        self.rest = tail;
        Some(head)
    }

    fn word(&mut self) -> Option<u64> {
        Some(u64::from_le_bytes(self.take(8)?.try_into().ok()?))
    }
}

/// What Adam's update of one parameter at one step multiplies and adds.
#[derive(Debug, Clone, Copy)]
struct Constants {
    beta_1: f32,
    beta_2: f32,
    /// `sqrt(1 - beta_2^t) / (1 - beta_1^t)`.
    factor: f32,
    /// `epsilon * sqrt(1 - beta_2^t)`.
    offset: f32,
    learning_rate: f32,
    clip: f32,
}

impl Constants {
    /// For step `time` (1 for the first).
    fn new(settings: &AdamSettings, learning_rate: f32, clip: f32, time: u64) -> Self {
        let t = i32::try_from(time).unwrap_or(i32::MAX);
        let correction_2 = (1.0 - settings.beta_2.powi(t)).sqrt();
        Self {
            beta_1: settings.beta_1,
            beta_2: settings.beta_2,
            factor: correction_2 / (1.0 - settings.beta_1.powi(t)),
            offset: settings.epsilon * correction_2,
            learning_rate,
            clip,
        }
    }

    /// Adam on a run of values, element by element in the order of burn's tensor
    /// operations (fresh moments are zeros, so the first step needs no case of its own).
    fn apply(&self, values: &mut [f32], grad: &[f32], first: &mut [f32], second: &mut [f32]) {
        let flush = |x: f32| if x.abs() < FLUSH_BELOW { 0.0 } else { x };
        for (((p, g), m), v) in values.iter_mut().zip(grad).zip(first).zip(second) {
            let g = g * self.clip;
            *m = flush(*m * self.beta_1 + g * (1.0 - self.beta_1));
            *v = flush(*v * self.beta_2 + (g * g) * (1.0 - self.beta_2));
            *p -= (*m * self.factor) / (v.sqrt() + self.offset) * self.learning_rate;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::Module;
    use burn::optim::{AdamConfig, GradientsAccumulator};
    use burn::tensor::Device;

    /// A two-parameter module.
    #[derive(Module, Debug)]
    struct Tiny {
        w: Param<Tensor<2>>,
        b: Param<Tensor<1>>,
    }

    fn device() -> Device {
        Device::flex().autodiff()
    }

    fn tiny(d: &Device) -> Tiny {
        Tiny {
            w: Param::from_tensor(Tensor::from_floats([[0.5, -1.0], [2.0, 0.25]], d)),
            b: Param::from_tensor(Tensor::from_floats([0.1, -0.3], d)),
        }
    }

    /// Gradients of `scale * sum((x w + b)^2)` for a fixed `x`.
    fn grads(net: &Tiny, scale: f32, d: &Device) -> GradientsParams {
        let x = Tensor::<2>::from_floats([[1.0, 2.0], [-0.5, 0.3]], d);
        let y = x.matmul(net.w.val()) + net.b.val().unsqueeze();
        let loss = y.square().sum().mul_scalar(scale);
        GradientsParams::from_grads(loss.backward(), net)
    }

    /// One step of `adam` on the fixed loss (`scale` 1, learning rate 1e-2, clip at 50).
    fn step_once(adam: &mut Adam, net: &Tiny, d: &Device) -> Tiny {
        adam.step(net, vec![grads(net, 1.0, d)], 1e-2, 50.0).unwrap().0
    }

    fn values(net: &Tiny) -> Vec<f32> {
        let mut v = net.w.val().into_data().try_into_vec::<f32>().unwrap();
        v.extend(net.b.val().into_data().try_into_vec::<f32>().unwrap());
        v
    }

    /// burn's path: accumulate, clip by the global norm (plain loop), burn's Adam.
    fn burn_step(
        net: Tiny,
        optim: &mut burn::optim::ModuleOptimizer,
        parts: Vec<GradientsParams>,
        max_norm: f32,
    ) -> (Tiny, f32) {
        let mut acc = GradientsAccumulator::<Tiny>::new();
        for p in parts {
            acc.accumulate(&net, p);
        }
        let mut grads = acc.grads();
        let (gw, gb) = (grads.remove::<2>(net.w.id).unwrap(), grads.remove::<1>(net.b.id).unwrap());
        let squares: f64 = [gw.clone().flatten::<1>(0, 1), gb.clone()]
            .into_iter()
            .flat_map(|g| g.into_data().try_into_vec::<f32>().unwrap())
            .map(|g| f64::from(g).powi(2))
            .sum();
        let norm = squares.sqrt() as f32;
        let c = clip_factor(norm, max_norm);
        grads.register(net.w.id, gw.mul_scalar(c));
        grads.register(net.b.id, gb.mul_scalar(c));
        (optim.step(1e-2, net, grads), norm)
    }

    #[test]
    fn the_fused_step_is_accumulate_clip_and_burns_adam() {
        let d = device();
        let (mut ours, mut theirs) = (tiny(&d), tiny(&d));
        let mut adam = Adam::new(AdamSettings::default());
        let mut optim = AdamConfig::new().with_epsilon(1e-8).init();
        for k in 0..6 {
            // Two parts, and a limit that clips on some steps and not on others.
            let scale = 1.0 + k as f32;
            let parts = |n: &Tiny| vec![grads(n, scale, &d), grads(n, 0.5, &d)];
            let max_norm = 20.0;
            let (a, na) = adam.step(&ours, parts(&ours), 1e-2, max_norm).unwrap();
            let their_parts = parts(&theirs);
            let (b, nb) = burn_step(theirs, &mut optim, their_parts, max_norm);
            assert!((na - nb).abs() <= 1e-6 * nb, "norm {na} vs {nb}");
            for (x, y) in values(&a).iter().zip(values(&b)) {
                assert!((x - y).abs() <= 1e-6, "step {k}: {x} vs {y}");
            }
            (ours, theirs) = (a, b);
        }
        assert!(ours.w.val().is_require_grad(), "parameters stay trainable");
    }

    #[test]
    fn clipping_scales_the_whole_gradient_to_the_limit() {
        assert_eq!(clip_factor(3.0, 5.0), 1.0);
        let f = clip_factor(20.0, 5.0);
        assert!((20.0 * f - 5.0).abs() < 1e-5, "{f}");
        // A clipped second step equals an unclipped one on gradients scaled by the factor
        // (the first step is unclipped, so Adam's scale invariance does not hide it).
        let d = device();
        let run = |second_scale: f32, max_norm: f32| {
            let net = tiny(&d);
            let mut adam = Adam::new(AdamSettings::default());
            let (net, _) = adam.step(&net, vec![grads(&net, 1.0, &d)], 1e-2, 1e9).unwrap();
            let (net, norm) =
                adam.step(&net, vec![grads(&net, second_scale, &d)], 1e-2, max_norm).unwrap();
            (values(&net), norm)
        };
        let (_, norm) = run(1.0, 1e9);
        let limit = norm / 4.0;
        let (clipped, reported) = run(1.0, limit);
        assert_eq!(reported, norm, "the norm before clipping");
        let (scaled, _) = run(clip_factor(norm, limit), 1e9);
        let (unclipped, _) = run(1.0, 1e9);
        for ((c, s), u) in clipped.iter().zip(&scaled).zip(&unclipped) {
            assert!((c - s).abs() < 1e-6, "{c} vs {s}");
            assert!((c - u).abs() > 1e-5, "clipping changes the step: {c} vs {u}");
        }
    }

    #[test]
    fn decaying_moments_become_zero_not_subnormal() {
        let settings = AdamSettings::default();
        let (mut values, mut grad) = (vec![1.0; 3], vec![1e-6, 1e-18, 1.0]);
        let (mut first, mut second) = (vec![0.0; 3], vec![0.0; 3]);
        // The first gradient vanishes after one step (its first moment decays by 0.9 per
        // step into the subnormal range within 700 steps); the second's square is subnormal.
        for k in 0..700 {
            Constants::new(&settings, 1e-3, 1.0, k + 1).apply(
                &mut values,
                &grad,
                &mut first,
                &mut second,
            );
            if k == 0 {
                grad[0] = 0.0;
            }
        }
        for v in first.iter().chain(&second) {
            assert!(*v == 0.0 || v.abs() >= FLUSH_BELOW, "{v:e}");
        }
        assert!(
            (1e-6f32 * 0.1 * 0.9f32.powi(699)).is_subnormal() && (1e-36f32 * 1e-3).is_subnormal(),
            "without flushing these moments would be subnormal"
        );
        assert!(values.iter().all(|v| v.is_finite()));
    }

    /// A device, and an optimizer after one step of a tiny network, with the network it made.
    fn after_one_step() -> (Device, Adam, Tiny) {
        let d = device();
        let net = tiny(&d);
        let mut adam = Adam::new(AdamSettings::default());
        let net = step_once(&mut adam, &net, &d);
        (d, adam, net)
    }

    #[test]
    fn moments_round_trip_through_bytes_and_bad_bytes_are_refused() {
        let (d, mut adam, net) = after_one_step();
        let bytes = adam.to_bytes();
        let back = Adam::from_bytes(AdamSettings::default(), &bytes).unwrap();
        assert_eq!(back, adam);
        // The next step from the reloaded state is the same step.
        let a = step_once(&mut adam, &net, &d);
        let mut back = back;
        let b = step_once(&mut back, &net, &d);
        assert_eq!(values(&a), values(&b));
        for bad in [&bytes[..bytes.len() - 1], &bytes[1..], b"APADAM01"] {
            let err = Adam::from_bytes(AdamSettings::default(), bad).unwrap_err();
            assert!(err.to_string().contains("optimizer state"), "{err}");
        }
    }

    #[test]
    fn a_non_finite_gradient_changes_nothing() {
        let (d, mut adam, net) = after_one_step();
        let before = adam.clone();
        let err = adam.step(&net, vec![grads(&net, f32::NAN, &d)], 1e-2, 50.0).unwrap_err();
        assert!(err.to_string().contains("grad_norm"), "{err}");
        assert_eq!(adam, before);
    }
}
