//! One minibatch part's loss and every parameter's gradient, by hand: the whole network
//! (`crate::model::PolicyNet` in the reference) and the whole loss (`crate::loss::minibatch_loss`, the tensor reference) forward
//! and backward on plain row-major `f32` matrices, with no autodiff graph.
//!
//! Through burn's autodiff, a minibatch step records about 150 nodes per thread, allocates a
//! tensor for every intermediate of every node (bias adds, ReLUs, the concatenation of the
//! embedding and its cut in the backward pass, which writes a zero tensor of the whole
//! embedding's size per consumer), and sums each parameter's gradient contributions one
//! tensor at a time. Here each block (encoder, LSTM, target MDN and its feedback, actor,
//! critic, the four WDL heads) is a few products with its elementwise work done in place,
//! the LSTM's time loop and the MDN NLL are [`crate::lstm_kernel`]'s and
//! [`crate::mdn_kernel`]'s sweeps, and PPO's terms are one sweep over the samples
//! (`ppo`).
//!
//! The mathematics is that of the tensor formulation (`model` and `loss`): forward products
//! on the same shapes ([`crate::products`]: one thread, each element summed in one fixed
//! order, so the same bits on every CPU), so the forward outputs agree with it to float
//! tolerance (tested; the LSTM's `tanh` is its own, within 3 units in the last place, and
//! without it the outputs were the same to the bit), and every parameter's gradient equal to burn's
//! autodiff of the tensor formulation to float tolerance (tested for every block and the
//! whole network). Which parameters get a gradient is also the same: the target MDN only when
//! its loss is on, the fused WDL heads only when one of them is (an inactive head's slices
//! then get zeros), the own head's action weights only when the own head is on.

mod dense;
mod ppo;

use crate::products::zeroed;

use crate::minibatch::{LossCoefficients, LossStats, Minibatch};
use crate::products::MatRef;
use crate::shape::{MDN_OUTPUTS, NetShape, WDL_HEADS};
use crate::wdl_head::WdlHead;
use dense::{
    DenseGrads, Mat, add_bias, add_into, column_sums, columns, concat_columns, dense_forward,
    matmul, matmul_nt, matmul_tn, mlp_backward, mlp_forward, relu_backward,
};

/// A dense layer's two parameters (tensors, ids or gradients).
#[derive(Debug, Clone, PartialEq)]
pub struct Layer<T> {
    /// `[in, out]`.
    pub weight: T,
    /// `[out]`.
    pub bias: T,
}

/// Something per parameter of the network ([`crate::params`]: its tensors, views of its values,
/// its ids or its gradients), field for field. As views ([`MatRef`]) a bias is `[1, out]` and
/// a fused `[4, a, b]` parameter is `[4 a, b]`.
#[derive(Debug, Clone, PartialEq)]
pub struct NetParts<T> {
    /// The encoder's three layers.
    pub encoder: Vec<Layer<T>>,
    /// The LSTM's input projection `[H, 4H]`, `[4H]`.
    pub lstm_input: Layer<T>,
    /// The LSTM's recurrent weights `[H, 4H]`.
    pub lstm_recurrent: T,
    /// The target MDN's three layers.
    pub target_mdn: Vec<Layer<T>>,
    /// The target prediction's embedding `[80, H]`, `[H]`.
    pub mdn_embed: Layer<T>,
    /// The actor's two layers.
    pub actor: Vec<Layer<T>>,
    /// The critic's two layers.
    pub critic: Vec<Layer<T>>,
    /// The fused WDL heads: first layer on the embedding `[3H, 4H]`, on the action one-hot
    /// `[logits, H]`, first biases `[4H]`, second layers `[4, H, H]` and biases `[4, 1, H]`,
    /// output layers `[4, H, 80]` and biases `[4, 1, 80]`.
    pub wdl: [T; 7],
}

impl<T> NetParts<T> {
    /// `f` of every part, field for field.
    pub fn map<'a, U>(&'a self, f: impl Fn(&'a T) -> U) -> NetParts<U> {
        let layer = |l: &'a Layer<T>| Layer { weight: f(&l.weight), bias: f(&l.bias) };
        let layers = |ls: &'a [Layer<T>]| ls.iter().map(layer).collect();
        NetParts {
            encoder: layers(&self.encoder),
            lstm_input: layer(&self.lstm_input),
            lstm_recurrent: f(&self.lstm_recurrent),
            target_mdn: layers(&self.target_mdn),
            mdn_embed: layer(&self.mdn_embed),
            actor: layers(&self.actor),
            critic: layers(&self.critic),
            wdl: std::array::from_fn(|i| f(&self.wdl[i])),
        }
    }

    /// Every part, in the network's field order.
    pub fn into_list(self) -> Vec<T> {
        let mut list = Vec::new();
        let layers = |layers: Vec<Layer<T>>, list: &mut Vec<T>| {
            for layer in layers {
                list.push(layer.weight);
                list.push(layer.bias);
            }
        };
        layers(self.encoder, &mut list);
        layers(vec![self.lstm_input], &mut list);
        list.push(self.lstm_recurrent);
        layers(self.target_mdn, &mut list);
        layers(vec![self.mdn_embed], &mut list);
        layers(self.actor, &mut list);
        layers(self.critic, &mut list);
        list.extend(self.wdl);
        list
    }
}

/// A burn-flex parameter as the kernel's view: `[n]` as `[1, n]`, `[a, b]` as it is,
/// `[h, a, b]` as `[h a, b]`.
///
/// # Panics
/// When the tensor is not a contiguous `f32` tensor (a parameter always is).
#[cfg(feature = "reference")]
pub fn view(tensor: &burn::backend::flex::FlexTensor) -> MatRef<'_> {
    let shape = tensor.layout().shape();
    let values = tensor.as_slice::<f32>().expect("a parameter is a contiguous f32 tensor");
    let cols = shape.last().copied().unwrap_or(1);
    MatRef::new(values, values.len() / cols.max(1), cols)
}

/// Indices of the fused WDL parameters in [`NetParts::wdl`].
const FIRST_EMBEDDING: usize = 0;
const FIRST_ACTION: usize = 1;
const FIRST_BIAS: usize = 2;
const SECOND: usize = 3;
const SECOND_BIAS: usize = 4;
const OUTPUT: usize = 5;
const OUTPUT_BIAS: usize = 6;

/// The loss terms of `batch` (a part of a minibatch, weights those of the whole) under the
/// parameters `p`, and the gradient of its total for every parameter that gets one (`None`
/// for those that do not, as burn's autodiff leaves them).
pub fn loss_and_gradients(
    p: &NetParts<MatRef<'_>>,
    shape: &NetShape,
    batch: &Minibatch,
    c: &LossCoefficients,
) -> (LossStats, NetParts<Option<Vec<f32>>>) {
    let forward = Forward::run(p, shape, batch, c);
    let (stats, output_grads) = forward.loss(shape, batch, c);
    let grads = forward.backward(p, shape, output_grads);
    (stats, grads)
}

/// The inputs of the policy's part of the network: `sequences` sequences of `steps` steps,
/// flat row-major (`[sequences * steps, observation]`, `[sequences * steps, state]`,
/// `[sequences, steps]` keep, `[sequences, H]` initial LSTM state).
struct PolicyInputs<'a> {
    observations: &'a [f32],
    states: &'a [f32],
    keep: &'a [f32],
    h0: &'a [f32],
    c0: &'a [f32],
    sequences: usize,
    steps: usize,
}

/// What one acting step gives per agent (flat, row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct ActOutputs {
    /// `[agents, logits]`.
    pub logits: Vec<f32>,
    /// `[agents]` critic values.
    pub values: Vec<f32>,
    /// `[agents, 80]` target MDN outputs.
    pub target_mdn: Vec<f32>,
    /// `[agents, H]` the LSTM's hidden state after the step.
    pub h: Vec<f32>,
    /// `[agents, H]` its cell state.
    pub c: Vec<f32>,
}

/// One acting step of `keep.len()` agents: observations `[agents, observation]`, critic
/// states `[agents, state]`, `keep` per agent (0 at an episode start, which zeroes the LSTM
/// state first) and the carried LSTM state `h`, `c` (`[agents, H]`). The same values as
/// `crate::model::PolicyNet::forward` (the tensor reference) to float tolerance (tested), with fewer operations, and
/// the same to the bit as the training step's forward pass (one code path).
pub fn act(
    p: &NetParts<MatRef<'_>>,
    shape: &NetShape,
    observations: &[f32],
    states: &[f32],
    keep: &[f32],
    h: &[f32],
    c: &[f32],
) -> ActOutputs {
    let inputs =
        PolicyInputs { observations, states, keep, h0: h, c0: c, sequences: keep.len(), steps: 1 };
    let (forward, final_h, final_c) = Forward::policy(p, shape, &inputs, false);
    let Forward { mut actor, mut critic, mut target_mdn, .. } = forward;
    let last = |outputs: &mut Vec<Mat>| outputs.pop().expect("two or more layers").data;
    ActOutputs {
        logits: last(&mut actor),
        values: last(&mut critic),
        target_mdn: last(&mut target_mdn),
        h: final_h,
        c: final_c,
    }
}

/// The activations of one forward pass that the backward pass reads.
struct Forward {
    /// `[n, observation]`.
    observations: Mat,
    /// Every encoder layer's output; the last is `z` `[n, H]`.
    encoder: Vec<Mat>,
    /// The LSTM's saved gate activations.
    lstm: crate::lstm_kernel::Saved,
    /// The hidden states `[n, H]`.
    hidden: Mat,
    /// Every target-MDN layer's output; the last is the prediction `[n, 80]`.
    target_mdn: Vec<Mat>,
    /// `relu(embed(prediction))` `[n, H]`.
    feedback: Mat,
    /// `[z, h, feedback]` `[n, 3H]`.
    embedding: Mat,
    /// `[embedding, state]` `[n, 3H + state]`.
    critic_input: Mat,
    /// The actor's layer outputs; the last is the logits.
    actor: Vec<Mat>,
    /// The critic's layer outputs; the last is the values `[n, 1]`.
    critic: Vec<Mat>,
    /// The active fused heads' first layers on the embedding, side by side `[3H, mH]` (`None`
    /// when all four are active: the parameter itself is read), and their output after ReLU
    /// `[n, mH]`; the outer `None` when no head is active.
    wdl_first: Option<(Option<Mat>, Mat)>,
    /// Per active fused head: its index (0..4), second-layer output (after ReLU) and MDN
    /// output `[n, 80]`.
    wdl: Vec<(usize, Mat, Mat)>,
    /// `[n, logits]` one-hot of the actions (read by the own head; `None` when acting).
    action_one_hot: Option<Mat>,
}

/// A `[heads * a, b]` view of a fused parameter: head `k`'s `[a, b]`.
fn head<'a>(fused: MatRef<'a>, k: usize) -> MatRef<'a> {
    let a = fused.rows() / WDL_HEADS;
    fused.rows_range(k * a, a)
}

/// A fused bias `[heads, b]`: head `k`'s values.
fn head_bias<'a>(fused: MatRef<'a>, k: usize) -> &'a [f32] {
    head(fused, k).as_contiguous().expect("a parameter is contiguous")
}

/// The gradients of the loss with respect to the network's outputs.
struct OutputGrads {
    /// `[n, logits]`.
    logits: Mat,
    /// `[n, 1]`.
    values: Mat,
    /// The target MDN's `[n, 80]`, when its loss is on.
    target: Option<Mat>,
    /// Per entry of [`Forward::wdl`], its head's `[n, 80]`.
    wdl: Vec<Mat>,
}

impl Forward {
    fn run(
        p: &NetParts<MatRef<'_>>,
        shape: &NetShape,
        batch: &Minibatch,
        c: &LossCoefficients,
    ) -> Self {
        let inputs = PolicyInputs {
            observations: &batch.observations,
            states: &batch.states,
            keep: &batch.keep,
            h0: &batch.initial_h,
            c0: &batch.initial_c,
            sequences: batch.sequences,
            steps: batch.steps,
        };
        let (mut forward, _, _) = Self::policy(p, shape, &inputs, true);
        let action_one_hot = Mat::new(batch.action_one_hot.clone(), batch.len(), shape.logits());
        let active: Vec<usize> =
            (0..WDL_HEADS).filter(|&k| c.wdl[WdlHead::FUSED[k]] != 0.0).collect();
        if !active.is_empty() {
            let (first, heads) =
                Self::wdl_forward(p, shape.hidden, &active, &forward.embedding, &action_one_hot);
            forward.wdl_first = first;
            forward.wdl = heads;
        }
        forward.action_one_hot = Some(action_one_hot);
        forward
    }

    /// The policy's part of the network (everything but the WDL heads), with the LSTM's
    /// activations saved for a backward pass when `save`; also returns the LSTM's final state
    /// (`[sequences, H]` each).
    fn policy(
        p: &NetParts<MatRef<'_>>,
        shape: &NetShape,
        x: &PolicyInputs<'_>,
        save: bool,
    ) -> (Self, Vec<f32>, Vec<f32>) {
        let (b, t) = (x.sequences, x.steps);
        let n = b * t;
        let mut observations = Mat::zeros(n, shape.observation);
        observations.data.copy_from_slice(x.observations);
        let encoder = mlp_forward(&p.encoder, observations.view(), true);
        let z = encoder.last().expect("three encoder layers");
        let projected = dense_forward(&p.lstm_input, z.view(), false);
        let (lstm, hidden, final_h, final_c) = crate::lstm_kernel::forward(
            &projected.data,
            p.lstm_recurrent,
            x.h0,
            x.c0,
            x.keep,
            b,
            t,
            save,
        );
        let hidden = Mat::new(hidden, n, shape.hidden);
        let target_mdn = mlp_forward(&p.target_mdn, hidden.view(), false);
        let prediction = target_mdn.last().expect("three target-MDN layers");
        let feedback = dense_forward(&p.mdn_embed, prediction.view(), true);
        let embedding = concat_columns(&[z, &hidden, &feedback]);
        let actor = mlp_forward(&p.actor, embedding.view(), false);
        let mut states = Mat::zeros(n, shape.state);
        states.data.copy_from_slice(x.states);
        let critic_input = concat_columns(&[&embedding, &states]);
        let critic = mlp_forward(&p.critic, critic_input.view(), false);
        let forward = Self {
            observations,
            encoder,
            lstm,
            hidden,
            target_mdn,
            feedback,
            embedding,
            critic_input,
            actor,
            critic,
            wdl_first: None,
            wdl: Vec::new(),
            action_one_hot: None,
        };
        (forward, final_h, final_c)
    }

    /// The active fused heads (indices `active`, ascending), as the tensor formulation runs
    /// them: one product for all their first layers, `(e W + b) + a W_a` for the own head,
    /// then each head's second and output layers.
    #[allow(clippy::type_complexity)]
    fn wdl_forward(
        p: &NetParts<MatRef<'_>>,
        h: usize,
        active: &[usize],
        embedding: &Mat,
        action_one_hot: &Mat,
    ) -> (Option<(Option<Mat>, Mat)>, Vec<(usize, Mat, Mat)>) {
        let w = &p.wdl;
        let m = active.len();
        let all_bias = w[FIRST_BIAS].as_contiguous().expect("a parameter is contiguous");
        let (weights, bias): (Option<Mat>, Vec<f32>) = if m == WDL_HEADS {
            (None, all_bias.to_vec())
        } else {
            let e = w[FIRST_EMBEDDING].rows();
            let mut weights = Vec::with_capacity(e * m * h);
            let all = w[FIRST_EMBEDDING].as_contiguous().expect("a parameter is contiguous");
            for row in all.chunks_exact(WDL_HEADS * h) {
                for &k in active {
                    weights.extend_from_slice(&row[k * h..(k + 1) * h]);
                }
            }
            let bias = active.iter().flat_map(|&k| all_bias[k * h..(k + 1) * h].to_vec()).collect();
            (Some(Mat::new(weights, e, m * h)), bias)
        };
        let first_weights = weights.as_ref().map_or(w[FIRST_EMBEDDING], Mat::view);
        let mut first = matmul(embedding.view(), first_weights);
        if active[0] == 0 {
            add_bias(&mut first, &bias, false);
            let own = matmul(action_one_hot.view(), w[FIRST_ACTION]);
            for (row, o) in first.data.chunks_exact_mut(m * h).zip(own.data.chunks_exact(h)) {
                for (x, o) in row[..h].iter_mut().zip(o) {
                    *x += *o;
                }
                for x in row.iter_mut() {
                    *x = x.max(0.0);
                }
            }
        } else {
            add_bias(&mut first, &bias, true);
        }
        let heads = active
            .iter()
            .enumerate()
            .map(|(slot, &k)| {
                let mut second = matmul(first.view().columns(slot * h, h), head(w[SECOND], k));
                add_bias(&mut second, head_bias(w[SECOND_BIAS], k), true);
                let mut out = matmul(second.view(), head(w[OUTPUT], k));
                add_bias(&mut out, head_bias(w[OUTPUT_BIAS], k), false);
                (k, second, out)
            })
            .collect();
        (Some((weights, first)), heads)
    }

    /// The loss terms and the gradients of the total with respect to the outputs.
    fn loss(
        &self,
        shape: &NetShape,
        batch: &Minibatch,
        c: &LossCoefficients,
    ) -> (LossStats, OutputGrads) {
        let n = batch.len();
        let logits = self.actor.last().expect("two actor layers");
        let value = self.critic.last().expect("two critic layers");
        let ppo = ppo::ppo_terms(&logits.data, &value.data, batch, shape.components, c);
        let mut stats = LossStats {
            policy: ppo.policy,
            value: ppo.value,
            kl: ppo.kl,
            entropy: ppo.entropy,
            clip_fraction: ppo.clip_fraction,
            ..LossStats::default()
        };
        let mut total = ppo.policy + c.kl * ppo.kl + c.value * ppo.value - c.entropy * ppo.entropy;
        // One head's NLL and its gradient scaled by the head's coefficient.
        let mut nll = |head: WdlHead, out: &Mat| {
            let (slots, targets, weights) = batch.wdl[head].or_zeros(n);
            let (loss, mut grad) = crate::mdn_kernel::loss_and_gradient(
                &out.data,
                &targets,
                &weights,
                slots,
                head.predicts_position(),
            );
            stats.wdl[head] = loss;
            total += c.wdl[head] * loss;
            grad.iter_mut().for_each(|g| *g *= c.wdl[head]);
            Mat::new(grad, n, MDN_OUTPUTS)
        };
        let target = (c.wdl[WdlHead::Target] != 0.0)
            .then(|| nll(WdlHead::Target, self.target_mdn.last().expect("three layers")));
        let wdl = self.wdl.iter().map(|(k, _, out)| nll(WdlHead::FUSED[*k], out)).collect();
        stats.total = total;
        let grads = OutputGrads {
            logits: Mat::new(ppo.grad_logits, n, shape.logits()),
            values: Mat::new(ppo.grad_values, n, 1),
            target,
            wdl,
        };
        (stats, grads)
    }

    fn backward(
        &self,
        p: &NetParts<MatRef<'_>>,
        shape: &NetShape,
        g: OutputGrads,
    ) -> NetParts<Option<Vec<f32>>> {
        let h = shape.hidden;
        let e = 3 * h;
        // The embedding's gradient from its three readers: actor, critic, WDL heads.
        let (actor, d_embedding) =
            mlp_backward(&p.actor, self.embedding.view(), &self.actor, g.logits, false, true);
        let mut d_embedding = d_embedding.expect("asked for");
        let (critic, d_critic_input) =
            mlp_backward(&p.critic, self.critic_input.view(), &self.critic, g.values, false, true);
        add_into(&mut d_embedding, &columns(&d_critic_input.expect("asked for"), 0, e));
        let wdl = self.wdl_backward(p, shape, g.wdl, &mut d_embedding);
        // The embedding's three blocks.
        let mut d_z = columns(&d_embedding, 0, h);
        let mut d_hidden = columns(&d_embedding, h, h);
        let mut d_feedback = columns(&d_embedding, 2 * h, h);
        // The feedback: its input (the prediction) is detached, so only the embed layer learns.
        relu_backward(&mut d_feedback, &self.feedback.data);
        let prediction = self.target_mdn.last().expect("three layers");
        let mdn_embed = Layer {
            weight: Some(matmul_tn(prediction.view(), d_feedback.view()).data),
            bias: Some(column_sums(&d_feedback)),
        };
        let target_mdn = match g.target {
            Some(d_target) => {
                let (grads, d_in) = mlp_backward(
                    &p.target_mdn,
                    self.hidden.view(),
                    &self.target_mdn,
                    d_target,
                    false,
                    true,
                );
                add_into(&mut d_hidden, &d_in.expect("asked for"));
                grads.into_iter().map(some).collect()
            }
            None => (0..p.target_mdn.len()).map(|_| Layer { weight: None, bias: None }).collect(),
        };
        // The LSTM, then its input projection.
        let (d_projected, d_recurrent, _, _) =
            crate::lstm_kernel::backward(&self.lstm, &d_hidden.data);
        let d_projected = Mat::new(d_projected, d_hidden.rows, 4 * h);
        let z = self.encoder.last().expect("three layers");
        let lstm_input = Layer {
            weight: Some(matmul_tn(z.view(), d_projected.view()).data),
            bias: Some(column_sums(&d_projected)),
        };
        add_into(&mut d_z, &matmul_nt(d_projected.view(), p.lstm_input.weight));
        let (encoder, _) =
            mlp_backward(&p.encoder, self.observations.view(), &self.encoder, d_z, true, false);
        NetParts {
            encoder: encoder.into_iter().map(some).collect(),
            lstm_input,
            lstm_recurrent: Some(d_recurrent),
            target_mdn,
            mdn_embed,
            actor: actor.into_iter().map(some).collect(),
            critic: critic.into_iter().map(some).collect(),
            wdl,
        }
    }

    /// The fused heads' gradients (zeros in an inactive head's slices; `None` for all when
    /// no head is active), adding their share to `d_embedding`.
    fn wdl_backward(
        &self,
        p: &NetParts<MatRef<'_>>,
        shape: &NetShape,
        d_outputs: Vec<Mat>,
        d_embedding: &mut Mat,
    ) -> [Option<Vec<f32>>; 7] {
        let Some((first_weights, first)) = &self.wdl_first else {
            return Default::default();
        };
        let w = &p.wdl;
        let first_weights = first_weights.as_ref().map_or(w[FIRST_EMBEDDING], Mat::view);
        let h = shape.hidden;
        let (n, e) = (first.rows, 3 * h);
        let (m, heads) = (self.wdl.len(), WDL_HEADS * h);
        let mut second = zeroed(WDL_HEADS * h * h);
        let mut second_bias = zeroed(WDL_HEADS * h);
        let mut output = zeroed(WDL_HEADS * h * MDN_OUTPUTS);
        let mut output_bias = zeroed(WDL_HEADS * MDN_OUTPUTS);
        // The first layers' output gradient, active heads side by side `[n, mH]`.
        let mut d_first = Mat::zeros(n, m * h);
        for (slot, ((k, hidden, _), d_out)) in self.wdl.iter().zip(d_outputs).enumerate() {
            let k = *k;
            output[k * h * MDN_OUTPUTS..(k + 1) * h * MDN_OUTPUTS]
                .copy_from_slice(&matmul_tn(hidden.view(), d_out.view()).data);
            output_bias[k * MDN_OUTPUTS..(k + 1) * MDN_OUTPUTS]
                .copy_from_slice(&column_sums(&d_out));
            let mut d_hidden = matmul_nt(d_out.view(), head(w[OUTPUT], k));
            relu_backward(&mut d_hidden, &hidden.data);
            let first_k = first.view().columns(slot * h, h);
            second[k * h * h..(k + 1) * h * h]
                .copy_from_slice(&matmul_tn(first_k, d_hidden.view()).data);
            second_bias[k * h..(k + 1) * h].copy_from_slice(&column_sums(&d_hidden));
            let d_first_k = matmul_nt(d_hidden.view(), head(w[SECOND], k));
            for (row, src) in
                d_first.data.chunks_exact_mut(m * h).zip(d_first_k.data.chunks_exact(h))
            {
                row[slot * h..(slot + 1) * h].copy_from_slice(src);
            }
        }
        relu_backward(&mut d_first, &first.data);
        // One product each for the first layers' weights and the embedding's share.
        let d_weights = matmul_tn(self.embedding.view(), d_first.view());
        let d_bias = column_sums(&d_first);
        add_into(d_embedding, &matmul_nt(d_first.view(), first_weights));
        let mut first_embedding = zeroed(e * heads);
        let mut first_bias = zeroed(heads);
        for (slot, (k, _, _)) in self.wdl.iter().enumerate() {
            for (row, src) in
                first_embedding.chunks_exact_mut(heads).zip(d_weights.data.chunks_exact(m * h))
            {
                row[k * h..(k + 1) * h].copy_from_slice(&src[slot * h..(slot + 1) * h]);
            }
            first_bias[k * h..(k + 1) * h].copy_from_slice(&d_bias[slot * h..(slot + 1) * h]);
        }
        let mut grads: [Option<Vec<f32>>; 7] = Default::default();
        // The own head (the first active one, when active) also reads the action one-hot.
        if WdlHead::FUSED[self.wdl[0].0] == WdlHead::Own {
            grads[FIRST_ACTION] = Some(
                matmul_tn(
                    self.action_one_hot.as_ref().expect("set with the WDL heads").view(),
                    d_first.view().columns(0, h),
                )
                .data,
            );
        }
        grads[FIRST_EMBEDDING] = Some(first_embedding);
        grads[FIRST_BIAS] = Some(first_bias);
        grads[SECOND] = Some(second);
        grads[SECOND_BIAS] = Some(second_bias);
        grads[OUTPUT] = Some(output);
        grads[OUTPUT_BIAS] = Some(output_bias);
        grads
    }
}

/// A layer's gradients, both present.
fn some(layer: DenseGrads) -> Layer<Option<Vec<f32>>> {
    Layer { weight: Some(layer.weight), bias: Some(layer.bias) }
}

#[cfg(test)]
mod tests;
