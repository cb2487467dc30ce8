//! Dense layers and ReLU MLPs on row-major `f32` matrices, forward and backward by hand.
//!
//! Every product is [`crate::products`]'s (one thread, the same bits on every CPU; transposes
//! and column cuts are read in place). The elementwise parts (bias, ReLU, the ReLU mask of the
//! backward pass) run in place on the products' fresh buffers, one pass each.

use super::Layer;
use crate::products::{self, MatRef, zeroed};

/// A row-major matrix the kernel owns: an activation or a gradient.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Mat {
    /// `rows * cols` values, row by row.
    pub data: Vec<f32>,
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
}

impl Mat {
    /// `data` as a `rows x cols` matrix.
    pub(crate) fn new(data: Vec<f32>, rows: usize, cols: usize) -> Self {
        assert_eq!(
            data.len(),
            rows * cols,
            "a {rows} x {cols} matrix needs {} values",
            rows * cols
        );
        Self { data, rows, cols }
    }

    /// A `rows x cols` matrix of zeros ([`zeroed`]).
    pub(crate) fn zeros(rows: usize, cols: usize) -> Self {
        Self { data: zeroed(rows * cols), rows, cols }
    }

    /// A read-only view.
    pub(crate) fn view(&self) -> MatRef<'_> {
        MatRef::new(&self.data, self.rows, self.cols)
    }
}

/// A dense layer's parameters as views: `weight` `[in, out]`, `bias` `[1, out]`.
pub(crate) type DenseParams<'a> = Layer<MatRef<'a>>;

/// A dense layer's gradients, flat in the parameters' row-major order.
pub(crate) type DenseGrads = Layer<Vec<f32>>;

/// `a b`.
pub(crate) fn matmul(a: MatRef<'_>, b: MatRef<'_>) -> Mat {
    let mut out = Mat::zeros(a.rows(), b.cols());
    products::matmul_into(&mut out.data, a, b);
    out
}

/// `a^T b` (`a` `[k, m]`, `b` `[k, n]`): a weight's gradient, every sample in one product.
pub(crate) fn matmul_tn(a: MatRef<'_>, b: MatRef<'_>) -> Mat {
    matmul(a.t(), b)
}

/// `a b^T` (`a` `[m, k]`, `b` `[n, k]`): a gradient carried back through a weight.
pub(crate) fn matmul_nt(a: MatRef<'_>, b: MatRef<'_>) -> Mat {
    matmul(a, b.t())
}

/// Adds `bias` (`[1, cols]`) to every row of `x` and, with `relu`, applies ReLU (`max(x, 0)`),
/// in place.
pub(crate) fn add_bias(x: &mut Mat, bias: &[f32], relu: bool) {
    assert_eq!(bias.len(), x.cols, "a bias of {} for {} columns", bias.len(), x.cols);
    for row in x.data.chunks_exact_mut(x.cols) {
        for (v, b) in row.iter_mut().zip(bias) {
            let s = *v + *b;
            *v = if relu { s.max(0.0) } else { s };
        }
    }
}

/// Zeroes `grad` where the ReLU's output `y` is not positive (ReLU's backward pass).
pub(crate) fn relu_backward(grad: &mut Mat, y: &[f32]) {
    for (g, y) in grad.data.iter_mut().zip(y) {
        if *y <= 0.0 {
            *g = 0.0;
        }
    }
}

/// Column sums of a matrix (a bias's gradient).
pub(crate) fn column_sums(grad: &Mat) -> Vec<f32> {
    let mut sums = vec![0.0f32; grad.cols];
    for row in grad.data.chunks_exact(grad.cols.max(1)) {
        for (s, g) in sums.iter_mut().zip(row) {
            *s += *g;
        }
    }
    sums
}

/// A layer's bias values (its `[1, out]` view, contiguous as every parameter is).
pub(crate) fn bias_of<'a>(layer: &DenseParams<'a>) -> &'a [f32] {
    layer.bias.as_contiguous().expect("a bias is one contiguous row")
}

/// `x W + b`, with ReLU after when `relu`.
pub(crate) fn dense_forward(layer: &DenseParams<'_>, x: MatRef<'_>, relu: bool) -> Mat {
    let mut y = matmul(x, layer.weight);
    add_bias(&mut y, bias_of(layer), relu);
    y
}

/// Runs an MLP (ReLU after every layer but the last, and after the last with `last_relu`);
/// returns every layer's output.
pub(crate) fn mlp_forward(layers: &[DenseParams<'_>], x: MatRef<'_>, last_relu: bool) -> Vec<Mat> {
    let mut outputs: Vec<Mat> = Vec::with_capacity(layers.len());
    for (i, layer) in layers.iter().enumerate() {
        let relu = i + 1 < layers.len() || last_relu;
        let input = outputs.last().map_or(x, Mat::view);
        outputs.push(dense_forward(layer, input, relu));
    }
    outputs
}

/// The backward pass of [`mlp_forward`]: `grad` is the gradient of the last output (before
/// the last ReLU is undone: that is done here when `last_relu`). Returns each layer's
/// gradients and, with `input_grad`, the gradient of the input `x`.
pub(crate) fn mlp_backward(
    layers: &[DenseParams<'_>],
    x: MatRef<'_>,
    outputs: &[Mat],
    mut grad: Mat,
    last_relu: bool,
    input_grad: bool,
) -> (Vec<DenseGrads>, Option<Mat>) {
    let mut grads: Vec<DenseGrads> =
        (0..layers.len()).map(|_| Layer { weight: Vec::new(), bias: Vec::new() }).collect();
    for i in (0..layers.len()).rev() {
        if i + 1 < layers.len() || last_relu {
            relu_backward(&mut grad, &outputs[i].data);
        }
        let input = if i == 0 { x } else { outputs[i - 1].view() };
        grads[i] =
            DenseGrads { weight: matmul_tn(input, grad.view()).data, bias: column_sums(&grad) };
        if i > 0 || input_grad {
            grad = matmul_nt(grad.view(), layers[i].weight);
        } else {
            return (grads, None);
        }
    }
    (grads, Some(grad))
}

/// Copies columns `start..start + width` into a `[rows, width]` matrix.
pub(crate) fn columns(t: &Mat, start: usize, width: usize) -> Mat {
    let mut out = Mat::zeros(t.rows, width);
    for (to, row) in out.data.chunks_exact_mut(width).zip(t.data.chunks_exact(t.cols)) {
        to.copy_from_slice(&row[start..start + width]);
    }
    out
}

/// Side by side: `[rows, c_1] ... [rows, c_k]` into `[rows, c_1 + ... + c_k]`.
pub(crate) fn concat_columns(parts: &[&Mat]) -> Mat {
    let rows = parts[0].rows;
    let total: usize = parts.iter().map(|p| p.cols).sum();
    let mut out = Mat::zeros(rows, total);
    for (r, to) in out.data.chunks_exact_mut(total).enumerate() {
        let mut at = 0;
        for p in parts {
            to[at..at + p.cols].copy_from_slice(&p.data[r * p.cols..(r + 1) * p.cols]);
            at += p.cols;
        }
    }
    out
}

/// `acc += x`, elementwise (same shapes).
pub(crate) fn add_into(acc: &mut Mat, x: &Mat) {
    assert_eq!((acc.rows, acc.cols), (x.rows, x.cols), "adding matrices of different shapes");
    for (a, b) in acc.data.iter_mut().zip(&x.data) {
        *a += *b;
    }
}
