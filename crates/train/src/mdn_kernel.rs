//! The MDN negative log-likelihood (`crate::mdn::weighted_nll`, the tensor reference) as one operation with a
//! hand-written gradient: `loss_and_gradient` on plain values, which training calls, and
//! (feature `reference`, for the tests) the same as a burn operation on the Flex backend with
//! and without autodiff.
//!
//! Written with tensor operations, one head's NLL is about 25 autodiff nodes over `[N, P, 16]`
//! tensors, and each of the five cuts of the `[N, 80]` output writes a zero tensor of the
//! output's size in the backward pass; five heads run per minibatch. Here the forward pass
//! computes the loss and its gradient with respect to the head's output in one sweep over the
//! samples, and the backward pass scales that gradient by the upstream one.
//!
//! With `pi` the mixture weights, `r` the responsibilities (the posterior of each component
//! given the target), `z = (x - mu) / sigma` and `w` the target's weight, the loss is
//! `-sum w log sum_k pi_k N(x; mu_k, sigma_k)` and its gradient
//! - `d/d logit_k = -sum_p w_p (r_pk - pi_k)`,
//! - `d/d mu_k = -sum_p w_p r_pk z_pk / sigma_k`,
//! - `d/d log sigma_k = -sum_p w_p r_pk (z_pk^2 - 1)` inside the clamp range (0 outside it).
//!
//! [`crate::net_kernel`]'s training step calls its `loss_and_gradient` directly.

// The burn operation (feature `reference`).
#[cfg(feature = "reference")]
use {
    crate::flex_kernel::{Tracked, flex, values},
    burn::backend::Flex,
    burn::backend::autodiff::checkpoint::base::Checkpointer,
    burn::backend::autodiff::checkpoint::strategy::NoCheckpointing,
    burn::backend::autodiff::grads::Gradients,
    burn::backend::autodiff::ops::{Backward, Ops, OpsKind},
    burn::backend::flex::FlexTensor,
    burn::tensor::Tensor,
    std::sync::Arc,
};

use crate::shape::{COMPONENT_VALUES, LOG_SIGMA_RANGE, MDN_COMPONENTS, MDN_OUTPUTS};

const HALF_LOG_2PI: f64 = 0.918_938_533_204_672_7;

/// The weighted NLL of `targets` (`[n, slots, 2]` values, `slots` per sample sharing one
/// mixture) under the MDN outputs `out` (`[n, 80]`), `-sum(weights * log p(target))` with
/// `weights` `[n, slots]`; with `two_d` false only `x` is scored. Returns a `[1]` tensor, or
/// `None` when `out` is not on Flex (with or without autodiff, no checkpointing).
#[cfg(feature = "reference")]
pub fn weighted_nll(
    out: &Tensor<2>,
    targets: &[f32],
    weights: &[f32],
    slots: usize,
    two_d: bool,
) -> Option<Tensor<1>> {
    // A failed conversion formats an error message: try the device's own backend only.
    if !out.device().is_autodiff() {
        let plain = out.clone().try_into_primitive::<Flex>().ok()?;
        let (loss, _) = loss_and_gradient(&values(&plain), targets, weights, slots, two_d);
        let loss = flex(vec![loss], &[1]);
        return Some(Tensor::from_primitive::<Flex>(loss));
    }
    if let Ok(tracked_out) = out.clone().try_into_primitive::<Tracked>() {
        let (loss, gradient) =
            loss_and_gradient(&values(tracked_out.primitive()), targets, weights, slots, two_d);
        let loss = flex(vec![loss], &[1]);
        let loss = match NllBackward
            .prepare::<NoCheckpointing>([tracked_out.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let n = gradient.len() / MDN_OUTPUTS;
                prep.finish(Arc::new(flex(gradient, &[n, MDN_OUTPUTS])), loss)
            }
            OpsKind::UnTracked(prep) => prep.finish(loss),
        };
        return Some(Tensor::from_primitive::<Tracked>(loss));
    }
    None
}

/// The loss and its gradient with respect to `out` (`[n, 80]`, row-major).
pub(crate) fn loss_and_gradient(
    out: &[f32],
    targets: &[f32],
    weights: &[f32],
    slots: usize,
    two_d: bool,
) -> (f32, Vec<f32>) {
    let n = out.len() / MDN_OUTPUTS;
    assert_eq!(out.len(), n * MDN_OUTPUTS, "MDN outputs are [n, 80]");
    assert_eq!(targets.len(), n * slots * 2, "targets are [n, slots, 2]");
    assert_eq!(weights.len(), n * slots, "weights are [n, slots]");
    let (lo, hi) = LOG_SIGMA_RANGE;
    let k_count = MDN_COMPONENTS;
    let mut gradient = crate::products::zeroed(out.len());
    let mut total = 0.0f64;
    let mut log_pi = [0.0f32; MDN_COMPONENTS];
    let mut log_p = [0.0f32; MDN_COMPONENTS];
    for sample in 0..n {
        let o = &out[sample * MDN_OUTPUTS..(sample + 1) * MDN_OUTPUTS];
        let g = &mut gradient[sample * MDN_OUTPUTS..(sample + 1) * MDN_OUTPUTS];
        let part = |k: usize, v: usize| o[k * COMPONENT_VALUES + v];
        // log softmax of the weight logits.
        let max = (0..k_count).map(|k| part(k, 0)).fold(f32::NEG_INFINITY, f32::max);
        let sum: f32 = (0..k_count).map(|k| (part(k, 0) - max).exp()).sum();
        let log_sum = max + sum.ln();
        for (k, lp) in log_pi.iter_mut().enumerate() {
            *lp = part(k, 0) - log_sum;
        }
        let ls_x = |k: usize| part(k, 2).clamp(lo, hi);
        let ls_y = |k: usize| part(k, 4).clamp(lo, hi);
        // Each component's sigmas, once per sample (not once per target and pass: the same
        // values, so the same bits).
        let sigma_x: [f32; MDN_COMPONENTS] = std::array::from_fn(|k| ls_x(k).exp());
        let sigma_y: [f32; MDN_COMPONENTS] = std::array::from_fn(|k| ls_y(k).exp());
        let mut weight_sum = 0.0f32;
        for slot in 0..slots {
            let w = weights[sample * slots + slot];
            if w == 0.0 {
                continue;
            }
            let x = targets[(sample * slots + slot) * 2];
            let y = targets[(sample * slots + slot) * 2 + 1];
            let mut z_x = [0.0f32; MDN_COMPONENTS];
            let mut z_y = [0.0f32; MDN_COMPONENTS];
            for k in 0..k_count {
                let zx = (x - part(k, 1)) / sigma_x[k];
                z_x[k] = zx;
                let mut l = log_pi[k] - 0.5 * zx * zx - ls_x(k) - HALF_LOG_2PI as f32;
                if two_d {
                    let zy = (y - part(k, 3)) / sigma_y[k];
                    z_y[k] = zy;
                    l += -0.5 * zy * zy - ls_y(k) - HALF_LOG_2PI as f32;
                }
                log_p[k] = l;
            }
            let max = log_p.iter().copied().fold(f32::NEG_INFINITY, f32::max);
            let sum: f32 = log_p.iter().map(|l| (l - max).exp()).sum();
            total -= f64::from(w) * f64::from(max + sum.ln());
            weight_sum += w;
            for (k, lp) in log_p.iter().enumerate() {
                let r = (lp - max).exp() / sum;
                let base = k * COMPONENT_VALUES;
                g[base] -= w * r;
                let (sx, zx) = (sigma_x[k], z_x[k]);
                g[base + 1] -= w * r * zx / sx;
                if (lo..=hi).contains(&part(k, 2)) {
                    g[base + 2] -= w * r * (zx * zx - 1.0);
                }
                if two_d {
                    let (sy, zy) = (sigma_y[k], z_y[k]);
                    g[base + 3] -= w * r * zy / sy;
                    if (lo..=hi).contains(&part(k, 4)) {
                        g[base + 4] -= w * r * (zy * zy - 1.0);
                    }
                }
            }
        }
        // The mixture weights' share: + sum_p w_p pi_k.
        for (k, lp) in log_pi.iter().enumerate() {
            g[k * COMPONENT_VALUES] += weight_sum * lp.exp();
        }
    }
    (total as f32, gradient)
}

/// The autodiff node of one head's NLL; its state is the gradient for an upstream 1.
#[cfg(feature = "reference")]
#[derive(Debug)]
struct NllBackward;

#[cfg(feature = "reference")]
impl Backward<Flex, 1> for NllBackward {
    type State = Arc<FlexTensor>;

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        use burn::backend::ops::FloatTensorOps;
        let upstream = grads.consume::<Flex>(&ops.node);
        let [parent] = ops.parents;
        if let Some(node) = parent {
            let scale = values(&upstream)[0];
            let gradient = Flex::float_mul_scalar((*ops.state).clone(), scale.into());
            grads.register::<Flex>(node.id, gradient);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flex_kernel::{gradient_values, wave};
    use burn::tensor::Device;
    use burn::tensor::TensorData;

    fn case(n: usize, slots: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let mut out = wave(n * MDN_OUTPUTS, 1, 3.0);
        // Some log sigmas outside the clamp range on both sides.
        out[2] = -7.0;
        out[MDN_OUTPUTS + 4] = 3.5;
        let targets = wave(n * slots * 2, 2, 1.5);
        let mut weights: Vec<f32> = wave(n * slots, 3, 1.0).iter().map(|w| w.abs()).collect();
        weights[1] = 0.0;
        (out, targets, weights)
    }

    #[test]
    fn value_and_gradient_equal_the_tensor_formulation() {
        let device = Device::flex().autodiff();
        let (n, slots) = (6, 3);
        let (out, targets, weights) = case(n, slots);
        for two_d in [true, false] {
            let a = Tensor::<2>::from_data(TensorData::new(out.clone(), [n, MDN_OUTPUTS]), &device)
                .require_grad();
            let expected = crate::mdn::weighted_nll_tensor_ops(
                a.clone(),
                Tensor::from_data(TensorData::new(targets.clone(), [n, slots, 2]), &device),
                Tensor::from_data(TensorData::new(weights.clone(), [n, slots]), &device),
                two_d,
            );
            let b = Tensor::<2>::from_data(TensorData::new(out.clone(), [n, MDN_OUTPUTS]), &device)
                .require_grad();
            let got = weighted_nll(&b, &targets, &weights, slots, two_d).expect("Flex");
            let (want, have) =
                (expected.clone().into_scalar::<f32>(), got.clone().into_scalar::<f32>());
            assert!((want - have).abs() < 1e-4 * want.abs().max(1.0), "{want} vs {have}");
            // Scaled upstream, as the loss's coefficients do.
            let ga = expected.mul_scalar(0.7).backward();
            let gb = got.mul_scalar(0.7).backward();
            let da = gradient_values(&a, &ga);
            let db = gradient_values(&b, &gb);
            for (i, (x, y)) in da.iter().zip(&db).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-5 + 1e-4 * x.abs(),
                    "two_d {two_d}, d/d out[{i}]: kernel {y} vs autodiff {x}"
                );
            }
            assert_eq!(db[2], 0.0, "a clamped log sigma gets no gradient");
            assert!(db.iter().filter(|v| v.abs() > 1e-3).count() > n * 10);
        }
    }

    #[test]
    fn the_plain_device_gives_the_same_value() {
        let (n, slots) = (4, 2);
        let (out, targets, weights) = case(n, slots);
        let plain =
            Tensor::<2>::from_data(TensorData::new(out.clone(), [n, MDN_OUTPUTS]), &Device::flex());
        let tracked = Tensor::<2>::from_data(
            TensorData::new(out, [n, MDN_OUTPUTS]),
            &Device::flex().autodiff(),
        );
        let a = weighted_nll(&plain, &targets, &weights, slots, true).unwrap();
        let b = weighted_nll(&tracked, &targets, &weights, slots, true).unwrap();
        assert_eq!(a.into_scalar::<f32>().to_bits(), b.into_scalar::<f32>().to_bits());
    }
}
