//! Dense layers and ReLU MLPs on burn-flex tensors, forward and backward by hand.
//!
//! Every product is burn-flex's matmul (the `gemm` crate under it, strided operands read in
//! place), so a forward product here is the one [`crate::model::Dense::forward`] makes, on
//! the same shapes. The elementwise parts (bias, ReLU, the ReLU mask of the backward pass)
//! run in place on the products' fresh buffers, one pass each instead of a tensor each.

use burn::backend::Flex;
use burn::backend::flex::FlexTensor;
use burn::backend::ops::FloatTensorOps;

use super::Layer;
use crate::flex_kernel::{flex, values};

/// A dense layer's parameters as plain tensors: `weight` `[in, out]`, `bias` `[out]`.
pub(crate) type DenseParams = Layer<FlexTensor>;

/// A dense layer's gradients, flat in the parameters' row-major order.
pub(crate) type DenseGrads = Layer<Vec<f32>>;

/// Rows and columns of a 2D tensor.
pub(crate) fn dims(t: &FlexTensor) -> (usize, usize) {
    let shape = t.layout().shape();
    (shape[0], shape[1])
}

/// `a b` (`[m, k] x [k, n]`); strided operands are read in place.
pub(crate) fn matmul(a: &FlexTensor, b: &FlexTensor) -> FlexTensor {
    Flex::float_matmul(a.clone(), b.clone())
}

/// `a^T b` (`a` `[k, m]`, `b` `[k, n]`): a weight's gradient, every sample in one product.
pub(crate) fn matmul_tn(a: &FlexTensor, b: &FlexTensor) -> FlexTensor {
    Flex::float_matmul(a.transpose(0, 1), b.clone())
}

/// `a b^T` (`a` `[m, k]`, `b` `[n, k]`): a gradient carried back through a weight.
pub(crate) fn matmul_nt(a: &FlexTensor, b: &FlexTensor) -> FlexTensor {
    Flex::float_matmul(a.clone(), b.transpose(0, 1))
}

/// The values of a fresh product, to change in place.
pub(crate) fn owned(t: &mut FlexTensor) -> &mut [f32] {
    let len = t.layout().shape().num_elements();
    assert!(t.is_contiguous(), "an in-place pass needs a contiguous tensor");
    let storage = t.storage_mut::<f32>();
    assert_eq!(storage.len(), len, "an in-place pass needs a tensor that owns its buffer");
    storage
}

/// Adds `bias` to every row of `x` and, with `relu`, applies ReLU (`max(x, 0)`), in place.
pub(crate) fn add_bias(x: &mut FlexTensor, bias: &FlexTensor, relu: bool) {
    let bias = values(bias);
    let cols = bias.len();
    for row in owned(x).chunks_exact_mut(cols) {
        for (v, b) in row.iter_mut().zip(bias.iter()) {
            let s = *v + *b;
            *v = if relu { s.max(0.0) } else { s };
        }
    }
}

/// Zeroes `grad` where the ReLU's output `y` is not positive (ReLU's backward pass).
pub(crate) fn relu_backward(grad: &mut FlexTensor, y: &FlexTensor) {
    let y = values(y);
    for (g, y) in owned(grad).iter_mut().zip(y.iter()) {
        if *y <= 0.0 {
            *g = 0.0;
        }
    }
}

/// Column sums of `[rows, cols]` values (a bias's gradient).
pub(crate) fn column_sums(grad: &FlexTensor) -> Vec<f32> {
    let (_, cols) = dims(grad);
    let grad = values(grad);
    let mut sums = vec![0.0f32; cols];
    for row in grad.chunks_exact(cols) {
        for (s, g) in sums.iter_mut().zip(row) {
            *s += *g;
        }
    }
    sums
}

/// `x W + b`, with ReLU after when `relu`.
pub(crate) fn dense_forward(layer: &DenseParams, x: &FlexTensor, relu: bool) -> FlexTensor {
    let mut y = matmul(x, &layer.weight);
    add_bias(&mut y, &layer.bias, relu);
    y
}

/// Runs an MLP (ReLU after every layer but the last, and after the last with `last_relu`);
/// returns every layer's output.
pub(crate) fn mlp_forward(
    layers: &[DenseParams],
    x: &FlexTensor,
    last_relu: bool,
) -> Vec<FlexTensor> {
    let mut outputs: Vec<FlexTensor> = Vec::with_capacity(layers.len());
    for (i, layer) in layers.iter().enumerate() {
        let relu = i + 1 < layers.len() || last_relu;
        let input = outputs.last().unwrap_or(x);
        outputs.push(dense_forward(layer, input, relu));
    }
    outputs
}

/// The backward pass of [`mlp_forward`]: `grad` is the gradient of the last output (before
/// the last ReLU is undone: that is done here when `last_relu`). Returns each layer's
/// gradients and, with `input_grad`, the gradient of the input `x`.
pub(crate) fn mlp_backward(
    layers: &[DenseParams],
    x: &FlexTensor,
    outputs: &[FlexTensor],
    mut grad: FlexTensor,
    last_relu: bool,
    input_grad: bool,
) -> (Vec<DenseGrads>, Option<FlexTensor>) {
    let mut grads: Vec<DenseGrads> =
        (0..layers.len()).map(|_| Layer { weight: Vec::new(), bias: Vec::new() }).collect();
    for i in (0..layers.len()).rev() {
        if i + 1 < layers.len() || last_relu {
            relu_backward(&mut grad, &outputs[i]);
        }
        let input = if i == 0 { x } else { &outputs[i - 1] };
        grads[i] =
            DenseGrads { weight: into_vec(matmul_tn(input, &grad)), bias: column_sums(&grad) };
        if i > 0 || input_grad {
            grad = matmul_nt(&grad, &layers[i].weight);
        } else {
            return (grads, None);
        }
    }
    (grads, Some(grad))
}

/// A tensor's values as an owned vector (moved out when nothing else holds them).
pub(crate) fn into_vec(t: FlexTensor) -> Vec<f32> {
    let t = if t.is_contiguous() { t } else { t.to_contiguous() };
    t.into_data().try_into_vec::<f32>().expect("an f32 tensor")
}

/// Copies columns `start..start + width` of `[rows, cols]` values into a `[rows, width]`
/// tensor.
pub(crate) fn columns(t: &FlexTensor, start: usize, width: usize) -> FlexTensor {
    let (rows, cols) = dims(t);
    let v = values(t);
    let mut out = Vec::with_capacity(rows * width);
    for row in v.chunks_exact(cols) {
        out.extend_from_slice(&row[start..start + width]);
    }
    flex(out, &[rows, width])
}

/// Side by side: `[rows, c_1] ... [rows, c_k]` into `[rows, c_1 + ... + c_k]`.
pub(crate) fn concat_columns(parts: &[&FlexTensor]) -> FlexTensor {
    let rows = dims(parts[0]).0;
    let widths: Vec<usize> = parts.iter().map(|p| dims(p).1).collect();
    let total: usize = widths.iter().sum();
    let views: Vec<_> = parts.iter().map(|p| values(p)).collect();
    let mut out = Vec::with_capacity(rows * total);
    for r in 0..rows {
        for (v, &w) in views.iter().zip(&widths) {
            out.extend_from_slice(&v[r * w..(r + 1) * w]);
        }
    }
    flex(out, &[rows, total])
}

/// `acc += x`, elementwise (same shapes).
pub(crate) fn add_into(acc: &mut FlexTensor, x: &FlexTensor) {
    let x = values(x);
    for (a, b) in owned(acc).iter_mut().zip(x.iter()) {
        *a += *b;
    }
}
