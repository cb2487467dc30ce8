//! The LSTM's time loop as one operation with a hand-written backward pass (backpropagation
//! through time): `forward` and `backward` on plain values, which training and acting call,
//! and (feature `reference`, for the tests) `lstm_sequence`, the same as a burn operation on
//! the Flex backend with and without autodiff.
//!
//! Written with burn's tensor operations, each of the 25 steps of a training sequence costs
//! about fifteen autodiff nodes on `[B, H]` tensors, a zero tensor of the gates' size for each
//! of the four gate cuts in the backward pass, and one `[H, B] x [B, 4H]` product per step for
//! the recurrent weights' gradient. Here the forward pass keeps the gate activations in plain
//! vectors, and the backward pass walks the steps once: one `[B, 4H] x [4H, H]` product per step
//! for the hidden state's gradient, then the recurrent weights' gradient as one
//! `[H, B T] x [B T, 4H]` product over all steps.
//!
//! The forward pass computes what `crate::model::Lstm`'s tensor formulation (the reference) computes, in the
//! same order, with burn-flex's sigmoid and a `tanh` of its own (within 3 units in the last
//! place of the exact value, four times faster than libm's), so its outputs equal the tensor
//! formulation's to float tolerance (tested: relative 1e-6). Training and acting both run this
//! kernel, so they agree to the bit.
//!
//! [`crate::net_kernel`]'s training step calls its `forward` and `backward` functions directly.
//!
//! Tensors on other backends (or an autodiff device with gradient checkpointing) are not
//! handled here: `lstm_sequence` returns `None` and the caller uses the tensor formulation.

// The burn operation (feature `reference`).
#[cfg(feature = "reference")]
use {
    crate::flex_kernel::{Tracked, TrackedTensor, flex, values},
    burn::backend::Flex,
    burn::backend::autodiff::checkpoint::base::Checkpointer,
    burn::backend::autodiff::checkpoint::strategy::NoCheckpointing,
    burn::backend::autodiff::grads::Gradients,
    burn::backend::autodiff::ops::{Backward, Ops, OpsKind},
    burn::backend::flex::FlexTensor,
    burn::tensor::Tensor,
    std::sync::Arc,
};

use crate::products::{self, MatRef};

/// Outputs of [`lstm_sequence`].
#[cfg(feature = "reference")]
#[derive(Debug)]
pub struct SequenceOutput {
    /// Hidden states of every step, `[b * t, H]`, sequence-major (carries the gradient).
    pub hidden: Tensor<2>,
    /// The hidden state after the last step, `[b, H]` (no gradient).
    pub final_h: Tensor<2>,
    /// The cell state after the last step, `[b, H]` (no gradient).
    pub final_c: Tensor<2>,
}

/// Runs `b` sequences of `t` LSTM steps (PyTorch's gate order i, f, g, o).
///
/// - `projected`: the input projection of every step with both biases, `[b * t, 4H]`,
///   sequence-major (row `s * t + step`);
/// - `recurrent`: the recurrent weights `[H, 4H]`;
/// - `keep`: `b * t` values, 0 where an episode starts (the state is zeroed before that step)
///   and 1 elsewhere, in the same row order;
/// - `h0`, `c0`: the initial state `[b, H]`.
///
/// Gradients flow to `projected`, `recurrent`, `h0` and `c0`, not through the final state.
/// Returns `None` when the tensors are not on Flex (with or without autodiff, no
/// checkpointing); nothing is consumed then except clones.
#[cfg(feature = "reference")]
pub fn lstm_sequence(
    projected: &Tensor<2>,
    recurrent: &Tensor<2>,
    keep: &[f32],
    h0: &Tensor<2>,
    c0: &Tensor<2>,
    b: usize,
    t: usize,
) -> Option<SequenceOutput> {
    // A failed conversion formats an error message: try the device's own backend only.
    if !projected.device().is_autodiff() {
        return plain(projected, recurrent, keep, h0, c0, b, t);
    }
    if let (Ok(p), Ok(w), Ok(h), Ok(c)) = (
        projected.clone().try_into_primitive::<Tracked>(),
        recurrent.clone().try_into_primitive::<Tracked>(),
        h0.clone().try_into_primitive::<Tracked>(),
        c0.clone().try_into_primitive::<Tracked>(),
    ) {
        return Some(tracked(p, w, h, c, keep, b, t));
    }
    None
}

/// The untracked path (inference): the forward pass alone, on Flex tensors.
#[cfg(feature = "reference")]
fn plain(
    projected: &Tensor<2>,
    recurrent: &Tensor<2>,
    keep: &[f32],
    h0: &Tensor<2>,
    c0: &Tensor<2>,
    b: usize,
    t: usize,
) -> Option<SequenceOutput> {
    if let (Ok(p), Ok(w), Ok(h), Ok(c)) = (
        projected.clone().try_into_primitive::<Flex>(),
        recurrent.clone().try_into_primitive::<Flex>(),
        h0.clone().try_into_primitive::<Flex>(),
        c0.clone().try_into_primitive::<Flex>(),
    ) {
        let hidden_width = w.layout().shape()[0];
        let (_, hidden, final_h, final_c) =
            forward(&values(&p), recurrent_view(&w), &values(&h), &values(&c), keep, b, t, false);
        return Some(SequenceOutput {
            hidden: Tensor::from_primitive::<Flex>(flex(hidden, &[b * t, hidden_width])),
            final_h: Tensor::from_primitive::<Flex>(flex(final_h, &[b, hidden_width])),
            final_c: Tensor::from_primitive::<Flex>(flex(final_c, &[b, hidden_width])),
        });
    }
    None
}

/// What the backward pass needs from the forward pass (shared, never copied).
#[derive(Debug)]
pub(crate) struct Saved {
    /// Sequences and steps.
    b: usize,
    t: usize,
    /// Hidden width `H`.
    hidden: usize,
    /// Gate activations `[b * t, 4H]`: sigmoid(i), sigmoid(f), tanh(g), sigmoid(o).
    gates: Vec<f32>,
    /// Each step's incoming hidden state after the episode-start cut, `[b * t, H]`.
    h_in: Vec<f32>,
    /// Each step's incoming cell state after the cut, `[b * t, H]`.
    c_in: Vec<f32>,
    /// `tanh(c)` of each step's new cell state, `[b * t, H]`.
    tanh_c: Vec<f32>,
    /// The episode-start mask, `[b * t]`.
    keep: Vec<f32>,
    /// The recurrent weights' transpose `[4H, H]`, row-major.
    recurrent_t: Vec<f32>,
}

/// A Flex tensor of the recurrent weights `[H, 4H]` as a matrix view.
#[cfg(feature = "reference")]
fn recurrent_view(w: &FlexTensor) -> MatRef<'_> {
    let shape = w.layout().shape();
    MatRef::new(w.as_slice::<f32>().expect("contiguous recurrent weights"), shape[0], shape[1])
}

/// burn-flex's sigmoid (`activation.rs`), the same branches, so the bits agree.
#[inline]
fn sigmoid(x: f32) -> f32 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

/// `tanh(x)` to within 3 units in the last place (relative error below 4e-7, checked against
/// f64 in a test), about four times faster here than libm's `tanhf`, which took a tenth of a
/// minibatch step (docs/training.md, "Where a minibatch step's time goes"): a Taylor series
/// below 0.1 in magnitude, `(e^2x - 1) / (e^2x + 1)` from there, 1 beyond 9.
#[inline]
pub(crate) fn tanh(x: f32) -> f32 {
    let a = x.abs();
    if a < 0.1 {
        // Odd series to x^9; the next term is below 1e-13 relative at 0.1.
        let x2 = x * x;
        x * (1.0
            + x2 * (-1.0 / 3.0 + x2 * (2.0 / 15.0 + x2 * (-17.0 / 315.0 + x2 * (62.0 / 2835.0)))))
    } else if a > 9.0 {
        1.0f32.copysign(x)
    } else {
        let e = (2.0 * a).exp();
        ((e - 1.0) / (e + 1.0)).copysign(x)
    }
}

/// The forward pass: returns what the backward pass needs (empty without `save`), the
/// hidden states `[b * t, H]` and the final `h` and `c` (`[b, H]`), all row-major;
/// `projected` is `[b * t, 4H]`, `recurrent` `[H, 4H]`, `h0` and `c0` `[b, H]`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn forward(
    projected: &[f32],
    recurrent: MatRef<'_>,
    h0: &[f32],
    c0: &[f32],
    keep: &[f32],
    b: usize,
    t: usize,
    save: bool,
) -> (Saved, Vec<f32>, Vec<f32>, Vec<f32>) {
    let hidden = recurrent.rows();
    let four = 4 * hidden;
    assert_eq!(recurrent.cols(), four, "the recurrent weights are [H, 4H]");
    assert_eq!(projected.len(), b * t * four, "projected is [b * t, 4H]");
    assert_eq!(keep.len(), b * t, "keep is [b, t]");
    let n = b * t;
    let saved_len = |len: usize| if save { len } else { 0 };
    let mut gates = crate::products::zeroed(saved_len(n * four));
    let mut h_in = crate::products::zeroed(saved_len(n * hidden));
    let mut c_in = crate::products::zeroed(saved_len(n * hidden));
    let mut tanh_c = crate::products::zeroed(saved_len(n * hidden));
    let mut outputs = crate::products::zeroed(n * hidden);
    let mut h = h0.to_vec();
    let mut c = c0.to_vec();
    let mut mixed = crate::products::zeroed(b * four);
    for step in 0..t {
        // The cut at episode starts, as the tensor formulation does it: skipped when no
        // sequence starts (x * 1 = x), else a multiplication by 0 or 1.
        if (0..b).any(|s| keep[s * t + step] != 1.0) {
            for s in 0..b {
                let k = keep[s * t + step];
                h[s * hidden..(s + 1) * hidden].iter_mut().for_each(|x| *x *= k);
                c[s * hidden..(s + 1) * hidden].iter_mut().for_each(|x| *x *= k);
            }
        }
        products::matmul_into(&mut mixed, MatRef::new(&h, b, hidden), recurrent);
        for s in 0..b {
            let row = s * t + step;
            let pre = &projected[row * four..(row + 1) * four];
            let rec = &mixed[s * four..(s + 1) * four];
            let (hs, hr) = (s * hidden..(s + 1) * hidden, row * hidden..(row + 1) * hidden);
            if save {
                h_in[hr.clone()].copy_from_slice(&h[hs.clone()]);
                c_in[hr.clone()].copy_from_slice(&c[hs.clone()]);
            }
            for j in 0..hidden {
                let i = sigmoid(pre[j] + rec[j]);
                let f = sigmoid(pre[hidden + j] + rec[hidden + j]);
                let g = tanh(pre[2 * hidden + j] + rec[2 * hidden + j]);
                let o = sigmoid(pre[3 * hidden + j] + rec[3 * hidden + j]);
                let cell = f * c[s * hidden + j] + i * g;
                let tc = tanh(cell);
                c[s * hidden + j] = cell;
                h[s * hidden + j] = o * tc;
                if save {
                    let act = &mut gates[row * four..(row + 1) * four];
                    act[j] = i;
                    act[hidden + j] = f;
                    act[2 * hidden + j] = g;
                    act[3 * hidden + j] = o;
                    tanh_c[row * hidden + j] = tc;
                }
            }
            outputs[hr].copy_from_slice(&h[hs]);
        }
    }
    // Transposed once into a buffer of its own, for the backward pass's 25 small
    // `[B, 4H] x [4H, H]` products (a transposed view would be copied on each of them).
    let recurrent_t = if save { transposed(recurrent) } else { Vec::new() };
    let saved = Saved { b, t, hidden, gates, h_in, c_in, tanh_c, keep: keep.to_vec(), recurrent_t };
    (saved, outputs, h, c)
}

/// `m^T`, row-major (`m` a whole row-major matrix).
fn transposed(m: MatRef<'_>) -> Vec<f32> {
    let (rows, cols) = (m.rows(), m.cols());
    let data = m.as_contiguous().expect("a whole row-major matrix");
    let mut out = crate::products::zeroed(rows * cols);
    for (r, row) in data.chunks_exact(cols).enumerate() {
        for (c, v) in row.iter().enumerate() {
            out[c * rows + r] = *v;
        }
    }
    out
}

/// Gradients of the four inputs given the hidden states' gradient `[b * t, H]`:
/// `(projected [b * t, 4H], recurrent [H, 4H], h0 [b, H], c0 [b, H])`, row-major.
pub(crate) fn backward(
    saved: &Saved,
    grad_hidden: &[f32],
) -> (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>) {
    let Saved { b, t, hidden, .. } = *saved;
    let four = 4 * hidden;
    let n = b * t;
    let recurrent_t = MatRef::new(&saved.recurrent_t, four, hidden);
    let mut grad_gates = crate::products::zeroed(n * four);
    let mut step_gates = crate::products::zeroed(b * four);
    let mut grad_c_in = crate::products::zeroed(b * hidden);
    let mut dh_next = crate::products::zeroed(b * hidden);
    let mut dc_next = crate::products::zeroed(b * hidden);
    let mut dh_in = crate::products::zeroed(b * hidden);
    for step in (0..t).rev() {
        for s in 0..b {
            let row = s * t + step;
            let act = &saved.gates[row * four..(row + 1) * four];
            let out = &mut step_gates[s * four..(s + 1) * four];
            for j in 0..hidden {
                let (i, f, g, o) =
                    (act[j], act[hidden + j], act[2 * hidden + j], act[3 * hidden + j]);
                let tc = saved.tanh_c[row * hidden + j];
                let dh = grad_hidden[row * hidden + j] + dh_next[s * hidden + j];
                let dc = dc_next[s * hidden + j] + dh * o * (1.0 - tc * tc);
                out[j] = dc * g * i * (1.0 - i);
                out[hidden + j] = dc * saved.c_in[row * hidden + j] * f * (1.0 - f);
                out[2 * hidden + j] = dc * i * (1.0 - g * g);
                out[3 * hidden + j] = dh * tc * o * (1.0 - o);
                grad_c_in[s * hidden + j] = dc * f;
            }
            grad_gates[row * four..(row + 1) * four].copy_from_slice(out);
        }
        products::matmul_into(&mut dh_in, MatRef::new(&step_gates, b, four), recurrent_t);
        for s in 0..b {
            let k = saved.keep[s * t + step];
            for j in 0..hidden {
                dh_next[s * hidden + j] = dh_in[s * hidden + j] * k;
                dc_next[s * hidden + j] = grad_c_in[s * hidden + j] * k;
            }
        }
    }
    let grad_recurrent = products::matmul(
        MatRef::new(&saved.h_in, n, hidden).t(),
        MatRef::new(&grad_gates, n, four),
    );
    (grad_gates, grad_recurrent, dh_next, dc_next)
}

/// The autodiff node of one LSTM sequence.
#[cfg(feature = "reference")]
#[derive(Debug)]
struct LstmBackward;

#[cfg(feature = "reference")]
impl Backward<Flex, 4> for LstmBackward {
    type State = Arc<Saved>;

    fn backward(self, ops: Ops<Self::State, 4>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad_hidden = grads.consume::<Flex>(&ops.node);
        let saved = &ops.state;
        let (projected, recurrent, h0, c0) = backward(saved, &values(&grad_hidden));
        let (n, hidden) = (saved.b * saved.t, saved.hidden);
        let [p, w, h, c] = ops.parents;
        for (parent, grad, shape) in [
            (p, projected, [n, 4 * hidden]),
            (w, recurrent, [hidden, 4 * hidden]),
            (h, h0, [saved.b, hidden]),
            (c, c0, [saved.b, hidden]),
        ] {
            if let Some(node) = parent {
                grads.register::<Flex>(node.id, flex(grad, &shape));
            }
        }
    }
}

/// The tracked path: forward on the inner tensors, then one autodiff node for the sequence.
#[cfg(feature = "reference")]
fn tracked(
    projected: TrackedTensor,
    recurrent: TrackedTensor,
    h0: TrackedTensor,
    c0: TrackedTensor,
    keep: &[f32],
    b: usize,
    t: usize,
) -> SequenceOutput {
    let nodes = [projected.node(), recurrent.node(), h0.node(), c0.node()];
    let hidden_width = recurrent.primitive().layout().shape()[0];
    let (saved, hidden, final_h, final_c) = forward(
        &values(projected.primitive()),
        recurrent_view(recurrent.primitive()),
        &values(h0.primitive()),
        &values(c0.primitive()),
        keep,
        b,
        t,
        true,
    );
    let hidden = flex(hidden, &[b * t, hidden_width]);
    let (final_h, final_c) = (flex(final_h, &[b, hidden_width]), flex(final_c, &[b, hidden_width]));
    let hidden = match LstmBackward.prepare::<NoCheckpointing>(nodes).compute_bound().stateful() {
        OpsKind::Tracked(prep) => prep.finish(Arc::new(saved), hidden),
        OpsKind::UnTracked(prep) => prep.finish(hidden),
    };
    SequenceOutput {
        hidden: Tensor::from_primitive::<Tracked>(hidden),
        final_h: Tensor::from_primitive::<Tracked>(TrackedTensor::new(final_h)),
        final_c: Tensor::from_primitive::<Tracked>(TrackedTensor::new(final_c)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flex_kernel::wave;
    use crate::model::{Lstm, LstmState};
    use burn::tensor::Device;
    use burn::tensor::TensorData;

    fn tensor(values: Vec<f32>, shape: [usize; 2], device: &Device) -> Tensor<2> {
        Tensor::from_data(TensorData::new(values, shape.to_vec()), device)
    }

    fn vec(tensor: Tensor<2>) -> Vec<f32> {
        tensor.into_data().try_into_vec::<f32>().unwrap()
    }

    /// Sequences, steps, width and a mask with episode starts at two places.
    const B: usize = 3;
    const T: usize = 5;
    const H: usize = 8;

    fn keep() -> Vec<f32> {
        let mut keep = vec![1.0; B * T];
        keep[2] = 0.0; // sequence 0, step 2
        keep[T] = 0.0; // sequence 1, step 0
        keep
    }

    struct Inputs {
        projected: Tensor<2>,
        recurrent: Tensor<2>,
        h0: Tensor<2>,
        c0: Tensor<2>,
    }

    fn inputs(device: &Device, track: bool) -> Inputs {
        let t = |v, s| {
            let x = tensor(v, s, device);
            if track { x.require_grad() } else { x }
        };
        Inputs {
            projected: t(wave(B * T * 4 * H, 1, 2.0), [B * T, 4 * H]),
            recurrent: t(wave(H * 4 * H, 2, 0.6), [H, 4 * H]),
            h0: t(wave(B * H, 3, 0.9), [B, H]),
            c0: t(wave(B * H, 4, 1.5), [B, H]),
        }
    }

    fn reference(x: &Inputs, device: &Device) -> (Tensor<2>, LstmState) {
        Lstm::forward_tensor_ops(
            x.projected.clone(),
            x.recurrent.clone(),
            B,
            T,
            tensor(keep(), [B, T], device),
            LstmState { h: x.h0.clone(), c: x.c0.clone() },
        )
    }

    fn kernel(x: &Inputs) -> SequenceOutput {
        lstm_sequence(&x.projected, &x.recurrent, &keep(), &x.h0, &x.c0, B, T)
            .expect("Flex tensors")
    }

    /// Equal to float tolerance (the kernel's `tanh` is not libm's).
    fn assert_close(a: Tensor<2>, b: Tensor<2>) {
        for (x, y) in vec(a).iter().zip(vec(b)) {
            assert!((x - y).abs() <= 1e-6 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }

    #[test]
    fn the_forward_pass_equals_the_tensor_formulation() {
        for device in [Device::flex(), Device::flex().autodiff()] {
            let x = inputs(&device, device.is_autodiff());
            let (hidden, state) = reference(&x, &device);
            let out = kernel(&x);
            assert_close(out.hidden, hidden);
            assert_close(out.final_h, state.h);
            assert_close(out.final_c, state.c);
        }
    }

    #[test]
    fn tanh_is_within_3_ulp_of_the_exact_value() {
        let mut worst = 0.0f64;
        for i in -2_000_000..=2_000_000 {
            let x = i as f32 * 6e-6;
            let exact = f64::from(x).tanh();
            let mine = f64::from(tanh(x));
            if exact != 0.0 {
                worst = worst.max(((mine - exact) / exact).abs());
            }
        }
        assert!(worst < 4e-7, "worst relative error {worst:e}");
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(20.0), 1.0);
        assert_eq!(tanh(-f32::INFINITY), -1.0);
        assert!(tanh(f32::NAN).is_nan());
        // Odd.
        for x in [0.05f32, 0.3, 2.5, 9.5] {
            assert_eq!(tanh(-x), -tanh(x));
        }
    }

    #[test]
    fn the_backward_pass_equals_burns_autodiff_of_the_tensor_formulation() {
        let device = Device::flex().autodiff();
        // A loss that weighs every hidden state differently.
        let weights = tensor(wave(B * T * H, 5, 1.0), [B * T, H], &Device::flex().autodiff());
        let x = inputs(&device, true);
        let (hidden, _) = reference(&x, &device);
        let expected = (hidden * weights.clone()).sum().backward();
        let y = inputs(&device, true);
        let out = kernel(&y);
        let got = (out.hidden * weights).sum().backward();
        for (name, a, b) in [
            ("projected", &x.projected, &y.projected),
            ("recurrent", &x.recurrent, &y.recurrent),
            ("h0", &x.h0, &y.h0),
            ("c0", &x.c0, &y.c0),
        ] {
            let want = vec(a.grad(&expected).unwrap());
            let have = vec(b.grad(&got).unwrap());
            assert_eq!(want.len(), have.len());
            for (k, (w, h)) in want.iter().zip(&have).enumerate() {
                assert!(
                    (w - h).abs() <= 1e-5 + 1e-5 * w.abs(),
                    "d/d {name}[{k}]: kernel {h} vs autodiff {w}"
                );
            }
            // The test would pass vacuously on all-zero gradients.
            assert!(want.iter().any(|v| v.abs() > 1e-3), "{name} has a gradient");
        }
        // The episode start cuts sequence 1's initial state off entirely.
        let dh0 = vec(y.h0.grad(&got).unwrap());
        assert!(dh0[H..2 * H].iter().all(|&v| v == 0.0));
    }

    #[test]
    fn untracked_inputs_give_no_autodiff_node_and_the_same_values() {
        let device = Device::flex().autodiff();
        let x = inputs(&device, false);
        let out = kernel(&x);
        let (hidden, _) = reference(&x, &device);
        assert_close(out.hidden, hidden);
    }
}
