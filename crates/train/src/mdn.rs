//! Mixture density networks over 2D positions (docs/paper.md: 16 components of `(weight, mu_x,
//! log sigma_x, mu_y, log sigma_y)`, `sigma = exp(clamp(log sigma, -5, 2))`), their negative
//! log-likelihood and the weighted-mean prediction. The likelihood written with burn's tensor
//! operations is the tests' reference (feature `reference`); training computes it in
//! [`crate::mdn_kernel`].

#[cfg(feature = "reference")]
use burn::tensor::activation::log_softmax;
#[cfg(feature = "reference")]
use burn::tensor::{Tensor, TensorData};

pub use crate::shape::{COMPONENT_VALUES, LOG_SIGMA_RANGE, MDN_COMPONENTS, MDN_OUTPUTS};

#[cfg(feature = "reference")]
const LOG_2PI: f32 = 1.837_877_1;

/// `log(sum(exp(x)))` along the last dimension, stable (the max is taken detached).
#[cfg(feature = "reference")]
pub fn logsumexp_last<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let max = x.clone().max_dim(D - 1).detach();
    (x - max.clone()).exp().sum_dim(D - 1).log() + max
}

/// The weighted negative log-likelihood of `targets` under the MDNs `out`, as a `[1]` tensor.
///
/// - `out`: `[N, 80]`; `targets`: `N * slots * 2` values (`[N, P, 2]`, `P = slots` targets per
///   sample, e.g. teammates or pedestrians, sharing one mixture); `weights`: `N * slots`
///   values, the loss is `-sum(weights * log p(target))`, so weights carry the masks and the
///   normalisation.
/// - `two_d`: with `false` only the `x` part is scored (a 1D mixture, for the team reward).
///
/// On burn's Flex backend this is [`crate::mdn_kernel`]'s single operation with its
/// hand-written gradient; elsewhere [`weighted_nll_tensor_ops`].
#[cfg(feature = "reference")]
pub fn weighted_nll(
    out: Tensor<2>,
    targets: &[f32],
    weights: &[f32],
    slots: usize,
    two_d: bool,
) -> Tensor<1> {
    if let Some(loss) = crate::mdn_kernel::weighted_nll(&out, targets, weights, slots, two_d) {
        return loss;
    }
    crate::flex_kernel::note_fallback(crate::flex_kernel::Fallback::MdnNll);
    let n = out.dims()[0];
    let device = out.device();
    weighted_nll_tensor_ops(
        out,
        Tensor::from_data(TensorData::new(targets.to_vec(), [n, slots, 2]), &device),
        Tensor::from_data(TensorData::new(weights.to_vec(), [n, slots]), &device),
        two_d,
    )
}

/// [`weighted_nll`] written with burn's tensor operations (any backend): `targets` `[N, P, 2]`,
/// `weights` `[N, P]`.
#[cfg(feature = "reference")]
pub fn weighted_nll_tensor_ops(
    out: Tensor<2>,
    targets: Tensor<3>,
    weights: Tensor<2>,
    two_d: bool,
) -> Tensor<1> {
    let n = out.dims()[0];
    let o = out.reshape([n, 1, MDN_COMPONENTS, COMPONENT_VALUES]);
    let part = |k: usize| o.clone().narrow(3, k, 1).reshape([n, 1, MDN_COMPONENTS]);
    let log_w = log_softmax(part(0), 2);
    let (lo, hi) = LOG_SIGMA_RANGE;
    let term = |mu: Tensor<3>, log_sigma: Tensor<3>, x: Tensor<3>| {
        let log_sigma = log_sigma.clamp(lo, hi);
        let z = (x - mu) / log_sigma.clone().exp();
        z.square().mul_scalar(-0.5) - log_sigma - 0.5 * LOG_2PI
    };
    let p = targets.dims()[1];
    let tx = targets.clone().narrow(2, 0, 1); // [N, P, 1] broadcasts over components
    let mut log_p = log_w + term(part(1), part(2), tx);
    if two_d {
        let ty = targets.narrow(2, 1, 1);
        log_p = log_p + term(part(3), part(4), ty);
    }
    // log_p: [N, P, K]
    let log_mix = logsumexp_last(log_p).reshape([n, p]);
    (log_mix * weights).sum().neg()
}

/// The MDN's prediction: the component means weighted by their mixture weights, `(x, y)`.
pub fn predict(out: &[f32]) -> [f32; 2] {
    assert_eq!(out.len(), MDN_OUTPUTS, "MDN output length");
    let logits: Vec<f32> = out.chunks(COMPONENT_VALUES).map(|c| c[0]).collect();
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let w: Vec<f32> = logits.iter().map(|l| (l - max).exp()).collect();
    let total: f32 = w.iter().sum();
    let mut xy = [0.0; 2];
    for (c, wk) in out.chunks(COMPONENT_VALUES).zip(&w) {
        xy[0] += wk / total * c[1];
        xy[1] += wk / total * c[3];
    }
    xy
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Device;

    /// The log-density of a 2D diagonal Gaussian mixture, written out directly.
    fn direct_log_p(out: &[f32], x: f32, y: f32, two_d: bool) -> f64 {
        let comps: Vec<&[f32]> = out.chunks(5).collect();
        let logits: Vec<f64> = comps.iter().map(|c| c[0] as f64).collect();
        let z: f64 = logits.iter().map(|l| l.exp()).sum();
        let mut p = 0.0;
        for (c, l) in comps.iter().zip(&logits) {
            let sx = (c[2] as f64).clamp(-5.0, 2.0).exp();
            let sy = (c[4] as f64).clamp(-5.0, 2.0).exp();
            let gx = (-0.5 * ((x as f64 - c[1] as f64) / sx).powi(2)).exp()
                / (sx * (2.0 * std::f64::consts::PI).sqrt());
            let gy = (-0.5 * ((y as f64 - c[3] as f64) / sy).powi(2)).exp()
                / (sy * (2.0 * std::f64::consts::PI).sqrt());
            p += l.exp() / z * gx * if two_d { gy } else { 1.0 };
        }
        p.ln()
    }

    #[test]
    fn nll_matches_the_direct_formula() {
        let device = Device::flex();
        let n = 3;
        let out: Vec<f32> =
            (0..n * MDN_OUTPUTS).map(|i| ((i * 7919 % 101) as f32 / 101.0 - 0.5) * 3.0).collect();
        // Two targets per sample; the last one of sample 2 is masked.
        let targets: Vec<f32> = (0..n * 2 * 2).map(|i| (i as f32 * 0.37).sin()).collect();
        let weights = vec![0.5, 0.5, 1.0, 0.25, 0.3, 0.0];
        for (two_d, fused) in [(true, false), (false, false), (true, true), (false, true)] {
            let out_tensor =
                Tensor::from_data(TensorData::new(out.clone(), [n, MDN_OUTPUTS]), &device);
            let got = if fused {
                weighted_nll(out_tensor, &targets, &weights, 2, two_d)
            } else {
                weighted_nll_tensor_ops(
                    out_tensor,
                    Tensor::from_data(TensorData::new(targets.clone(), [n, 2, 2]), &device),
                    Tensor::from_data(TensorData::new(weights.clone(), [n, 2]), &device),
                    two_d,
                )
            }
            .into_scalar::<f32>();
            let mut expected = 0.0;
            for s in 0..n {
                for p in 0..2 {
                    let t = &targets[(s * 2 + p) * 2..];
                    let lp = direct_log_p(
                        &out[s * MDN_OUTPUTS..(s + 1) * MDN_OUTPUTS],
                        t[0],
                        t[1],
                        two_d,
                    );
                    expected -= weights[s * 2 + p] as f64 * lp;
                }
            }
            assert!(
                (got as f64 - expected).abs() < 1e-4 * expected.abs().max(1.0),
                "two_d {two_d}, fused {fused}: {got} vs {expected}"
            );
        }
    }

    #[test]
    fn prediction_is_the_weighted_mean() {
        let mut out = vec![0.0; MDN_OUTPUTS];
        // Component 0 has weight e^2 / (e^2 + 15), the others 1 / (e^2 + 15) each.
        out[0] = 2.0;
        out[1] = 1.0;
        out[3] = -1.0;
        let w0 = 2.0f32.exp() / (2.0f32.exp() + 15.0);
        let [x, y] = predict(&out);
        assert!((x - w0).abs() < 1e-6 && (y + w0).abs() < 1e-6);
    }
}
