//! The camera policy network of the paper (docs/paper.md, "Controller"), shared by every camera:
//! an encoder MLP, an LSTM, the target-prediction MDN whose output (gradient stopped) is fed
//! back into the embedding, the actor's categorical heads, the centralised critic, and the
//! four other world-dynamics MDN heads.
//!
//! Shapes (`N` samples, `B` sequences of `T` steps, `N = B * T`, `H` = 128):
//! - `z = encoder(obs)`: `[N, H]`; `h = lstm(z)`: `[N, H]`;
//! - `target = target_mdn(h)`: `[N, 80]`; `m = relu(embed(detach(target)))`: `[N, H]`;
//! - `e = [z, h, m]`: `[N, 3H]`; `logits = actor(e)`: `[N, components * 3]`;
//! - `value = critic([e, state])`: `[N]`;
//! - WDL heads (own next camera position given the own action, teammates' next positions,
//!   team reward, pedestrians' next positions): `[4, N, 80]`, their first layers fused into
//!   one matmul and the later ones batched.
//!
//! Parameters are initialised from the trainer's own seeded stream (PyTorch's default
//! `U(-1/sqrt(fan_in), 1/sqrt(fan_in))`), not burn's global generator, so two models built with
//! one seed are identical whatever else runs in the process.

use burn::module::{Module, Param, ParamId};
#[cfg(feature = "reference")]
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use burn::backend::Flex;
use burn::backend::flex::FlexTensor;

use crate::net_kernel::{Layer, NetParts};
use crate::shape::MDN_OUTPUTS;

pub use crate::shape::{NetShape, WDL_HEADS};

/// A dense layer `y = x W + b` with `W: [in, out]`.
#[derive(Module, Debug)]
pub struct Dense {
    /// `[in, out]`.
    pub weight: Param<Tensor<2>>,
    /// `[out]`.
    pub bias: Param<Tensor<1>>,
}

#[cfg(feature = "reference")]
impl Dense {
    /// `x W + b`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        x.matmul(self.weight.val()) + self.bias.val().unsqueeze()
    }

    /// `x W + b` on the plain tensors under the parameters (no autodiff: nothing is recorded,
    /// no gradient flows); the same values as [`Dense::forward`] to the bit.
    pub fn forward_constant(&self, x: Tensor<2>) -> Tensor<2> {
        x.without_autodiff().matmul(self.weight.val().without_autodiff())
            + self.bias.val().without_autodiff().unsqueeze()
    }
}

/// An LSTM cell layer (PyTorch's gate order i, f, g, o): the input projection of every step
/// is one matmul, the recurrent one a single `[B, H] x [H, 4H]` matmul per step.
#[derive(Module, Debug)]
pub struct Lstm {
    /// Input projection `[H_in, 4H]` with both of PyTorch's biases folded in.
    pub input: Dense,
    /// Recurrent weights `[H, 4H]`.
    pub recurrent: Param<Tensor<2>>,
}

/// The LSTM's carried state for `B` sequences.
#[cfg(feature = "reference")]
#[derive(Debug, Clone)]
pub struct LstmState {
    /// Hidden state `[B, H]`.
    pub h: Tensor<2>,
    /// Cell state `[B, H]`.
    pub c: Tensor<2>,
}

#[cfg(feature = "reference")]
impl Lstm {
    /// Runs `b` sequences of `t` steps; `x` is `[b * t, in]` (sequence-major), `keep` is
    /// `[b, t]`: 0 where an episode starts (the state is zeroed before that step), else 1.
    /// Returns the hidden states `[b * t, H]` and the final state.
    ///
    /// On burn's Flex backend the time loop is [`crate::lstm_kernel`]'s single operation with
    /// its hand-written backward pass (the final state then carries no gradient); elsewhere it
    /// is [`Lstm::forward_tensor_ops`]. Both give the same outputs to the bit.
    pub fn forward(
        &self,
        x: Tensor<2>,
        b: usize,
        t: usize,
        keep: Tensor<2>,
        state: LstmState,
    ) -> (Tensor<2>, LstmState) {
        let projected = self.input.forward(x);
        let keep_values = keep.clone().into_data().try_into_vec::<f32>().expect("f32 tensor");
        let recurrent = self.recurrent.val();
        match crate::lstm_kernel::lstm_sequence(
            &projected,
            &recurrent,
            &keep_values,
            &state.h,
            &state.c,
            b,
            t,
        ) {
            Some(out) => (out.hidden, LstmState { h: out.final_h, c: out.final_c }),
            None => {
                crate::flex_kernel::note_fallback(crate::flex_kernel::Fallback::Lstm);
                Self::forward_tensor_ops(projected, recurrent, b, t, keep, state)
            }
        }
    }

    /// The time loop written with burn's tensor operations (any backend): `projected` is the
    /// input projection of every step `[b * t, 4H]`, `recurrent` the recurrent weights
    /// `[H, 4H]`; the rest as [`Lstm::forward`].
    pub fn forward_tensor_ops(
        projected: Tensor<2>,
        recurrent: Tensor<2>,
        b: usize,
        t: usize,
        keep: Tensor<2>,
        mut state: LstmState,
    ) -> (Tensor<2>, LstmState) {
        let hidden = recurrent.dims()[0];
        let projected = projected.reshape([b, t, 4 * hidden]);
        // Each step's projection is cut out of a block of about sqrt(t) steps, not out of the
        // whole: a cut's backward pass writes a zero tensor of its parent's size, so this
        // costs 2 sqrt(t) parent sizes instead of t.
        let block = (t as f64).sqrt().ceil().max(1.0) as usize;
        let blocks: Vec<Tensor<3>> = (0..t)
            .step_by(block)
            .map(|start| projected.clone().narrow(1, start, block.min(t - start)))
            .collect();
        // Steps where no sequence starts an episode skip the two multiplications by `keep`
        // (x * 1 = x exactly; most steps are such steps).
        let keep_values = keep.clone().into_data().try_into_vec::<f32>().expect("f32 tensor");
        let mut outputs = Vec::with_capacity(t);
        for step in 0..t {
            let (h, c) = if (0..b).all(|s| keep_values[s * t + step] == 1.0) {
                (state.h, state.c)
            } else {
                let k = keep.clone().narrow(1, step, 1);
                (state.h * k.clone(), state.c * k)
            };
            let gates =
                blocks[step / block].clone().narrow(1, step % block, 1).reshape([b, 4 * hidden])
                    + h.matmul(recurrent.clone());
            let mut chunks = gates.chunk(4, 1).into_iter();
            let (i, f, g, o) = (
                chunks.next().expect("4 gates"),
                chunks.next().expect("4 gates"),
                chunks.next().expect("4 gates"),
                chunks.next().expect("4 gates"),
            );
            let c = burn::tensor::activation::sigmoid(f) * c
                + burn::tensor::activation::sigmoid(i) * g.tanh();
            let h = burn::tensor::activation::sigmoid(o) * c.clone().tanh();
            outputs.push(h.clone());
            state = LstmState { h, c };
        }
        let hs: Tensor<3> = Tensor::stack(outputs, 1);
        (hs.reshape([b * t, hidden]), state)
    }
}

/// The four WDL heads besides the target MDN, fused: first layers as one `[3H, 4H]` matmul
/// (plus the own head's action one-hot), later layers as batched matmuls over the heads.
#[derive(Module, Debug)]
pub struct WdlHeads {
    /// First layers on the embedding, heads side by side: `[3H, 4 * H]`.
    pub first_embedding: Param<Tensor<2>>,
    /// The own-camera head's first layer on the action one-hot: `[components * 3, H]`.
    pub first_action: Param<Tensor<2>>,
    /// First layers' biases `[4 * H]`.
    pub first_bias: Param<Tensor<1>>,
    /// Second layers `[4, H, H]`.
    pub second: Param<Tensor<3>>,
    /// Second layers' biases `[4, 1, H]`.
    pub second_bias: Param<Tensor<3>>,
    /// Output layers `[4, H, 80]`.
    pub output: Param<Tensor<3>>,
    /// Output layers' biases `[4, 1, 80]`.
    pub output_bias: Param<Tensor<3>>,
}

#[cfg(feature = "reference")]
impl WdlHeads {
    /// The MDN outputs `[N, 80]` of the heads that `active` selects, in [`WDL_HEADS`] order
    /// (own, peers, reward, pedestrians); `None` for the others.
    ///
    /// With every head active the fused layers run whole. Otherwise only the active heads'
    /// slices of them run (a switched-off head costs no product and no gradient bookkeeping
    /// of its own; its parameters get zero gradients through the slices).
    pub fn forward(
        &self,
        e: Tensor<2>,
        action_one_hot: Tensor<2>,
        active: [bool; WDL_HEADS],
    ) -> [Option<Tensor<2>>; WDL_HEADS] {
        let heads: Vec<usize> = (0..WDL_HEADS).filter(|&k| active[k]).collect();
        let mut outputs: [Option<Tensor<2>>; WDL_HEADS] = Default::default();
        if heads.is_empty() {
            return outputs;
        }
        let n = e.dims()[0];
        let hidden = self.first_action.val().dims()[1];
        let m = heads.len();
        let (first_embedding, first_bias, second, second_bias, output, output_bias) =
            if m == WDL_HEADS {
                (
                    self.first_embedding.val(),
                    self.first_bias.val(),
                    self.second.val(),
                    self.second_bias.val(),
                    self.output.val(),
                    self.output_bias.val(),
                )
            } else {
                (
                    head_slices(self.first_embedding.val(), 1, &heads, hidden),
                    head_slices(self.first_bias.val(), 0, &heads, hidden),
                    head_slices(self.second.val(), 0, &heads, 1),
                    head_slices(self.second_bias.val(), 0, &heads, 1),
                    head_slices(self.output.val(), 0, &heads, 1),
                    head_slices(self.output_bias.val(), 0, &heads, 1),
                )
            };
        let first = e.matmul(first_embedding) + first_bias.unsqueeze();
        // The own head (always the first of the active ones when active) also sees the action.
        let first = if active[0] {
            let own =
                first.clone().narrow(1, 0, hidden) + action_one_hot.matmul(self.first_action.val());
            if m == 1 {
                own
            } else {
                let rest = first.narrow(1, hidden, (m - 1) * hidden);
                Tensor::cat(vec![own, rest], 1)
            }
        } else {
            first
        };
        // [N, mH] -> [m, N, H]
        let first = relu(first).reshape([n, m, hidden]).swap_dims(0, 1);
        let second = relu(first.matmul(second) + second_bias);
        let out = second.matmul(output) + output_bias;
        for (slot, &k) in heads.iter().enumerate() {
            outputs[k] = Some(out.clone().narrow(0, slot, 1).reshape([n, crate::mdn::MDN_OUTPUTS]));
        }
        outputs
    }
}

/// The slices of a fused tensor that belong to `heads`, side by side along `dim` (each head's
/// slice `width` wide).
#[cfg(feature = "reference")]
fn head_slices<const D: usize>(
    fused: Tensor<D>,
    dim: usize,
    heads: &[usize],
    width: usize,
) -> Tensor<D> {
    Tensor::cat(heads.iter().map(|&k| fused.clone().narrow(dim, k * width, width)).collect(), dim)
}

/// Which of the four fused WDL heads a forward pass computes, and what they read.
#[cfg(feature = "reference")]
#[derive(Debug, Clone)]
pub struct WdlRequest {
    /// `[N, logits]` one-hot of the actions taken (the own-camera head reads it).
    pub action_one_hot: Tensor<2>,
    /// The heads to compute, in [`WDL_HEADS`] order (own, peers, reward, pedestrians).
    pub heads: [bool; WDL_HEADS],
}

/// Whether the target MDN's output is read by a loss ([`PolicyNet::forward`]).
#[cfg(feature = "reference")]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetOutput {
    /// A loss reads it: computed with autodiff, gradients flow into the target MDN.
    Differentiable,
    /// Only the detached feedback into the embedding reads it: computed without autodiff.
    FeedbackOnly,
}

/// What one forward pass gives.
#[cfg(feature = "reference")]
#[derive(Debug, Clone)]
pub struct Forward {
    /// Action logits `[N, components * 3]`.
    pub logits: Tensor<2>,
    /// Critic values `[N]`.
    pub value: Tensor<1>,
    /// The target MDN's output `[N, 80]` (next target position).
    pub target: Tensor<2>,
    /// The other WDL heads' outputs `[N, 80]` in [`WDL_HEADS`] order (own, peers, reward,
    /// pedestrians); `None` for a head not asked for.
    pub wdl: [Option<Tensor<2>>; WDL_HEADS],
    /// The LSTM state after the last step.
    pub state: LstmState,
}

/// The shared camera policy with its critic and world-dynamics heads.
#[derive(Module, Debug)]
pub struct PolicyNet {
    encoder: Vec<Dense>,
    lstm: Lstm,
    target_mdn: Vec<Dense>,
    mdn_embed: Dense,
    actor: Vec<Dense>,
    critic: Vec<Dense>,
    wdl: WdlHeads,
}

/// Builds parameters from one seeded stream (deterministic).
struct Init<'a> {
    rng: ChaCha8Rng,
    next_id: u64,
    device: &'a Device,
}

impl Init<'_> {
    fn uniform(&mut self, shape: &[usize], fan_in: usize) -> TensorData {
        let bound = 1.0 / (fan_in as f32).sqrt();
        let count = shape.iter().product();
        let values: Vec<f32> = (0..count).map(|_| self.rng.random_range(-bound..bound)).collect();
        TensorData::new(values, shape.to_vec())
    }

    fn param<const D: usize>(&mut self, shape: [usize; D], fan_in: usize) -> Param<Tensor<D>> {
        let data = self.uniform(&shape, fan_in);
        let tensor = Tensor::<D>::from_data(data, self.device);
        // Sequential ids, so two networks of one seed are identical to the byte in their
        // records too, on any device.
        self.next_id += 1;
        let tensor = if self.device.is_autodiff() { tensor.require_grad() } else { tensor };
        Param::initialized(ParamId::from(self.next_id), tensor)
    }

    fn dense(&mut self, input: usize, output: usize) -> Dense {
        Dense { weight: self.param([input, output], input), bias: self.param([output], input) }
    }

    fn mlp(&mut self, sizes: &[usize]) -> Vec<Dense> {
        sizes.windows(2).map(|w| self.dense(w[0], w[1])).collect()
    }
}

/// Runs an MLP with ReLU after every layer but the last (and after the last with `last_relu`).
#[cfg(feature = "reference")]
fn mlp_forward(layers: &[Dense], x: Tensor<2>, last_relu: bool) -> Tensor<2> {
    mlp_forward_with(layers, x, last_relu, Dense::forward)
}

/// [`mlp_forward`] with each layer run by `layer_forward` ([`Dense::forward`], or
/// [`Dense::forward_constant`] to record nothing).
#[cfg(feature = "reference")]
fn mlp_forward_with(
    layers: &[Dense],
    mut x: Tensor<2>,
    last_relu: bool,
    layer_forward: impl Fn(&Dense, Tensor<2>) -> Tensor<2>,
) -> Tensor<2> {
    let n = layers.len();
    for (i, layer) in layers.iter().enumerate() {
        x = layer_forward(layer, x);
        if i + 1 < n || last_relu {
            x = relu(x);
        }
    }
    x
}

impl PolicyNet {
    /// A fresh network of `shape` on `device`, initialised from `seed`.
    pub fn new(shape: &NetShape, seed: u64, device: &Device) -> Self {
        let h = shape.hidden;
        let e = 3 * h;
        let mut init = Init { rng: ChaCha8Rng::seed_from_u64(seed), next_id: 0, device };
        let encoder = init.mlp(&[shape.observation, h, h, h]);
        let lstm = Lstm { input: init.dense(h, 4 * h), recurrent: init.param([h, 4 * h], h) };
        let target_mdn = init.mlp(&[h, h, h, MDN_OUTPUTS]);
        let mdn_embed = init.dense(MDN_OUTPUTS, h);
        let actor = init.mlp(&[e, h, shape.logits()]);
        let critic = init.mlp(&[e + shape.state, h, 1]);
        let own_fan_in = e + shape.logits();
        let wdl = WdlHeads {
            first_embedding: init.param([e, WDL_HEADS * h], own_fan_in),
            first_action: init.param([shape.logits(), h], own_fan_in),
            first_bias: init.param([WDL_HEADS * h], e),
            second: init.param([WDL_HEADS, h, h], h),
            second_bias: init.param([WDL_HEADS, 1, h], h),
            output: init.param([WDL_HEADS, h, MDN_OUTPUTS], h),
            output_bias: init.param([WDL_HEADS, 1, MDN_OUTPUTS], h),
        };
        Self { encoder, lstm, target_mdn, mdn_embed, actor, critic, wdl }
    }

    /// The parameters as plain burn-flex tensors (shared, not copied) and their ids, for
    /// [`crate::net_kernel`]; `None` when the network is not on burn's Flex backend.
    pub fn kernel_parts(&self) -> Option<(NetParts<FlexTensor>, NetParts<ParamId>)> {
        fn plain<const D: usize>(p: &Param<Tensor<D>>) -> Option<FlexTensor> {
            p.val().without_autodiff().try_into_primitive::<Flex>().ok()
        }
        fn layer(d: &Dense) -> Option<Layer<FlexTensor>> {
            Some(Layer { weight: plain(&d.weight)?, bias: plain(&d.bias)? })
        }
        fn layers(ds: &[Dense]) -> Option<Vec<Layer<FlexTensor>>> {
            ds.iter().map(layer).collect()
        }
        let id = |d: &Dense| Layer { weight: d.weight.id, bias: d.bias.id };
        let ids = |ds: &[Dense]| ds.iter().map(id).collect();
        let w = &self.wdl;
        let tensors = NetParts {
            encoder: layers(&self.encoder)?,
            lstm_input: layer(&self.lstm.input)?,
            lstm_recurrent: plain(&self.lstm.recurrent)?,
            target_mdn: layers(&self.target_mdn)?,
            mdn_embed: layer(&self.mdn_embed)?,
            actor: layers(&self.actor)?,
            critic: layers(&self.critic)?,
            wdl: [
                plain(&w.first_embedding)?,
                plain(&w.first_action)?,
                plain(&w.first_bias)?,
                plain(&w.second)?,
                plain(&w.second_bias)?,
                plain(&w.output)?,
                plain(&w.output_bias)?,
            ],
        };
        let param_ids = NetParts {
            encoder: ids(&self.encoder),
            lstm_input: id(&self.lstm.input),
            lstm_recurrent: self.lstm.recurrent.id,
            target_mdn: ids(&self.target_mdn),
            mdn_embed: id(&self.mdn_embed),
            actor: ids(&self.actor),
            critic: ids(&self.critic),
            wdl: [
                w.first_embedding.id,
                w.first_action.id,
                w.first_bias.id,
                w.second.id,
                w.second_bias.id,
                w.output.id,
                w.output_bias.id,
            ],
        };
        Some((tensors, param_ids))
    }

    /// Hidden width (LSTM cells).
    pub fn hidden(&self) -> usize {
        self.lstm.recurrent.val().dims()[0]
    }
}

/// The network's forward pass written with burn's tensor operations: the tests' reference
/// for [`crate::net_kernel`], which is what trains and acts.
#[cfg(feature = "reference")]
impl PolicyNet {
    /// Runs `b` sequences of `t` steps. `observations` `[b * t, obs]`, `states` `[b * t,
    /// state]`, `keep` `[b, t]` (0 at episode starts); `wdl` asks for the four other WDL heads
    /// (which of them, and the actions taken, `[b * t, logits]`), `None` for none.
    ///
    /// `target` says whether a loss will read [`Forward::target`]. When none will (the target
    /// head's coefficient is 0), the target MDN runs on the plain tensors under the autodiff
    /// ones: its output still feeds the embedding (detached, as always, so the values are the
    /// same to the bit), but nothing of it is recorded in the autodiff graph.
    #[allow(clippy::too_many_arguments)]
    pub fn forward(
        &self,
        observations: Tensor<2>,
        states: Tensor<2>,
        keep: Tensor<2>,
        wdl: Option<WdlRequest>,
        target: TargetOutput,
        initial: LstmState,
        b: usize,
        t: usize,
    ) -> Forward {
        let z = mlp_forward(&self.encoder, observations, true);
        let (h, state) = self.lstm.forward(z.clone(), b, t, keep, initial);
        let target = match target {
            TargetOutput::Differentiable => mlp_forward(&self.target_mdn, h.clone(), false),
            TargetOutput::FeedbackOnly => {
                mlp_forward_with(&self.target_mdn, h.clone(), false, Dense::forward_constant)
            }
        };
        let m = relu(self.mdn_embed.forward(target.clone().detach()));
        let e = Tensor::cat(vec![z, h, m], 1);
        let logits = mlp_forward(&self.actor, e.clone(), false);
        let value = mlp_forward(&self.critic, Tensor::cat(vec![e.clone(), states], 1), false);
        let n = value.dims()[0];
        let wdl = match wdl {
            Some(request) => self.wdl.forward(e, request.action_one_hot, request.heads),
            None => Default::default(),
        };
        Forward { logits, value: value.reshape([n]), target, wdl, state }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape() -> NetShape {
        NetShape { observation: 11, state: 7, components: 3, hidden: 8 }
    }

    fn run(net: &PolicyNet, b: usize, t: usize, keep: Vec<f32>) -> Vec<f32> {
        let device = Device::flex();
        let s = shape();
        let obs: Vec<f32> =
            (0..b * t * s.observation).map(|i| ((i * 37 % 17) as f32 / 17.0) - 0.5).collect();
        let st: Vec<f32> =
            (0..b * t * s.state).map(|i| ((i * 11 % 13) as f32 / 13.0) - 0.5).collect();
        let zeros = LstmState {
            h: Tensor::zeros([b, s.hidden], &device),
            c: Tensor::zeros([b, s.hidden], &device),
        };
        let out = net.forward(
            Tensor::from_data(TensorData::new(obs, [b * t, s.observation]), &device),
            Tensor::from_data(TensorData::new(st, [b * t, s.state]), &device),
            Tensor::from_data(TensorData::new(keep, [b, t]), &device),
            None,
            TargetOutput::Differentiable,
            zeros,
            b,
            t,
        );
        out.logits.into_data().try_into_vec::<f32>().expect("f32")
    }

    #[test]
    fn same_seed_same_network_and_episode_starts_cut_the_memory() {
        let device = Device::flex();
        let a = PolicyNet::new(&shape(), 3, &device);
        let b = PolicyNet::new(&shape(), 3, &device);
        let c = PolicyNet::new(&shape(), 4, &device);
        let keep = vec![1.0; 6];
        assert_eq!(run(&a, 2, 3, keep.clone()), run(&b, 2, 3, keep.clone()));
        assert_ne!(run(&a, 2, 3, keep.clone()), run(&c, 2, 3, keep.clone()));
        // Zeroing the state at the third step makes that step's output independent of the
        // first two: compare with a one-step run of the same observation.
        let cut = run(&a, 1, 3, vec![1.0, 1.0, 0.0]);
        let full = run(&a, 1, 3, vec![1.0, 1.0, 1.0]);
        assert_eq!(cut[..18], full[..18], "steps before the cut are unchanged");
        assert_ne!(cut[18..], full[18..], "the cut step forgets the past");
    }
}

#[cfg(test)]
mod gradient_tests {
    use super::*;

    fn shape() -> NetShape {
        NetShape { observation: 5, state: 3, components: 3, hidden: 4 }
    }

    /// `sum(w * forward(x))` over every output the losses read (logits, value, target MDN,
    /// WDL heads), for fixed weights `w`.
    fn scalar(net: &PolicyNet, obs: Tensor<2>, device: &Device, b: usize, t: usize) -> Tensor<1> {
        let s = shape();
        let n = b * t;
        let states = Tensor::from_data(
            TensorData::new(
                (0..n * s.state).map(|i| (i as f32 * 0.3).sin()).collect(),
                [n, s.state],
            ),
            device,
        );
        let one_hot = Tensor::from_data(
            TensorData::new(
                (0..n * 9).map(|i| if i % 4 == 0 { 1.0 } else { 0.0 }).collect(),
                [n, 9],
            ),
            device,
        );
        let keep =
            Tensor::from_data(TensorData::new(vec![1.0, 1.0, 0.0, 1.0, 1.0, 1.0], [b, t]), device);
        let zeros = LstmState {
            h: Tensor::zeros([b, s.hidden], device),
            c: Tensor::zeros([b, s.hidden], device),
        };
        let out = net.forward(
            obs,
            states,
            keep,
            Some(WdlRequest { action_one_hot: one_hot, heads: [true; WDL_HEADS] }),
            TargetOutput::Differentiable,
            zeros,
            b,
            t,
        );
        let w = |len: usize, k: f32| {
            Tensor::<1>::from_data(
                TensorData::new((0..len).map(|i| ((i as f32 + k) * 0.77).cos()).collect(), [len]),
                device,
            )
        };
        let logits = out.logits.reshape([n * 9]);
        let target = out.target.reshape([n * 80]);
        let wdl = Tensor::cat(out.wdl.map(|head| head.unwrap()).to_vec(), 0).reshape([4 * n * 80]);
        (logits * w(n * 9, 1.0)).sum()
            + (out.value * w(n, 2.0)).sum()
            + (target * w(n * 80, 3.0)).sum()
            + (wdl * w(4 * n * 80, 4.0)).sum()
    }

    #[test]
    fn the_network_gradient_matches_finite_differences() {
        // Through the encoder, the LSTM (with an episode start inside a sequence), the MDN
        // feedback, the actor, the critic and the fused WDL heads.
        let (b, t) = (2, 3);
        let s = shape();
        let ad = Device::flex().autodiff();
        let plain = Device::flex();
        let net = PolicyNet::new(&s, 7, &ad);
        let obs: Vec<f32> =
            (0..b * t * s.observation).map(|i| ((i * 13 % 7) as f32 / 7.0) - 0.4).collect();
        let x = Tensor::<2>::from_data(TensorData::new(obs.clone(), [b * t, s.observation]), &ad)
            .require_grad();
        let grads = scalar(&net, x.clone(), &ad, b, t).backward();
        let analytic = crate::flex_kernel::gradient_values(&x, &grads);
        let valid = net.valid();
        let eval = |v: &[f32]| {
            scalar(
                &valid,
                Tensor::from_data(TensorData::new(v.to_vec(), [b * t, s.observation]), &plain),
                &plain,
                b,
                t,
            )
            .into_scalar::<f32>()
        };
        let eps = 1e-2;
        for i in 0..obs.len() {
            let (mut up, mut down) = (obs.clone(), obs.clone());
            up[i] += eps;
            down[i] -= eps;
            let numeric = (eval(&up) - eval(&down)) / (2.0 * eps);
            assert!(
                (numeric - analytic[i]).abs() < 5e-3 + 2e-2 * analytic[i].abs(),
                "d/d obs[{i}]: {numeric} vs {}",
                analytic[i]
            );
        }
    }

    #[test]
    fn a_feedback_only_target_gives_the_same_outputs_and_no_target_mdn_gradient() {
        let (b, t) = (2, 3);
        let s = shape();
        let ad = Device::flex().autodiff();
        let net = PolicyNet::new(&s, 5, &ad);
        let n = b * t;
        let run = |target: TargetOutput| {
            let obs = Tensor::<2>::from_data(
                TensorData::new(
                    (0..n * s.observation).map(|i| (i as f32 * 0.37).sin()).collect(),
                    [n, s.observation],
                ),
                &ad,
            );
            let states = Tensor::<2>::from_data(
                TensorData::new(
                    (0..n * s.state).map(|i| (i as f32 * 0.21).cos()).collect(),
                    [n, s.state],
                ),
                &ad,
            );
            let keep = Tensor::from_data(TensorData::new(vec![1.0; n], [b, t]), &ad);
            let zeros = LstmState {
                h: Tensor::zeros([b, s.hidden], &ad),
                c: Tensor::zeros([b, s.hidden], &ad),
            };
            net.forward(obs, states, keep, None, target, zeros, b, t)
        };
        let read = |t: Tensor<2>| t.into_data().try_into_vec::<f32>().unwrap();
        let tracked = run(TargetOutput::Differentiable);
        let constant = run(TargetOutput::FeedbackOnly);
        assert_eq!(read(tracked.logits.clone()), read(constant.logits.clone()));
        assert_eq!(read(tracked.target), read(constant.target.clone()));
        assert!(!constant.target.is_autodiff(), "nothing of it is recorded");
        let grads = (constant.logits.sum() + constant.value.sum()).backward();
        assert!(net.target_mdn[0].weight.val().grad(&grads).is_none());
        assert!(net.mdn_embed.weight.val().grad(&grads).is_some(), "the feedback still trains");
    }

    #[test]
    fn the_fused_wdl_heads_equal_four_separate_mlps() {
        let s = shape();
        let device = Device::flex();
        let net = PolicyNet::new(&s, 2, &device);
        let h = s.hidden;
        let n = 3;
        let e = Tensor::<2>::from_data(
            TensorData::new((0..n * 3 * h).map(|i| (i as f32 * 0.1).sin()).collect(), [n, 3 * h]),
            &device,
        );
        let a = Tensor::<2>::from_data(
            TensorData::new(
                (0..n * 9).map(|i| if i % 3 == 1 { 1.0 } else { 0.0 }).collect(),
                [n, 9],
            ),
            &device,
        );
        let fused = net.wdl.forward(e.clone(), a.clone(), [true; WDL_HEADS]);
        let w = &net.wdl;
        for head in 0..WDL_HEADS {
            let mut first = e.clone().matmul(w.first_embedding.val().narrow(1, head * h, h))
                + w.first_bias.val().narrow(0, head * h, h).unsqueeze();
            if head == 0 {
                first = first + a.clone().matmul(w.first_action.val());
            }
            let second = relu(
                relu(first).matmul(w.second.val().narrow(0, head, 1).reshape([h, h]))
                    + w.second_bias.val().narrow(0, head, 1).reshape([1, h]),
            );
            let out = second.matmul(w.output.val().narrow(0, head, 1).reshape([h, MDN_OUTPUTS]))
                + w.output_bias.val().narrow(0, head, 1).reshape([1, MDN_OUTPUTS]);
            let separate = out.into_data().try_into_vec::<f32>().unwrap();
            let part = fused[head].clone().unwrap().into_data().try_into_vec::<f32>().unwrap();
            for (x, y) in separate.iter().zip(&part) {
                assert!((x - y).abs() < 1e-5, "head {head}: {x} vs {y}");
            }
            // Any subset of the heads computes the same outputs for its members.
            for mask in 1..(1 << WDL_HEADS) - 1 {
                let active: [bool; WDL_HEADS] = std::array::from_fn(|k| mask & (1 << k) != 0);
                let subset = net.wdl.forward(e.clone(), a.clone(), active);
                assert_eq!(subset[head].is_some(), active[head], "mask {mask:04b}");
                if let Some(out) = subset[head].clone() {
                    let values = out.into_data().try_into_vec::<f32>().unwrap();
                    for (x, y) in values.iter().zip(&part) {
                        assert!((x - y).abs() < 1e-5, "mask {mask:04b}, head {head}: {x} vs {y}");
                    }
                }
            }
        }
    }
}
