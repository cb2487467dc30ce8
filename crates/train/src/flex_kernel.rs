//! What the hand-written operations ([`crate::lstm_kernel`], [`crate::mdn_kernel`]) share: the
//! tracked backend they serve and the moves between burn-flex tensors and plain `f32` slices.

use std::borrow::Cow;

use burn::backend::autodiff::checkpoint::strategy::NoCheckpointing;
use burn::backend::flex::FlexTensor;
use burn::backend::{Autodiff, Flex};
use burn::tensor::TensorData;

/// The tracked backend the kernels serve: Flex under autodiff without checkpointing.
pub(crate) type Tracked = Autodiff<Flex, NoCheckpointing>;

/// A float tensor of [`Tracked`] (burn-autodiff's tensor type, not nameable directly).
pub(crate) type TrackedTensor = <Tracked as burn::backend::BackendTypes>::FloatTensorPrimitive;

/// A contiguous f32 view of a Flex tensor (copied only when the tensor is a strided view).
pub(crate) fn values(tensor: &FlexTensor) -> Cow<'_, [f32]> {
    match tensor.as_slice::<f32>() {
        Some(slice) => Cow::Borrowed(slice),
        None => Cow::Owned(
            tensor.to_contiguous().as_slice::<f32>().expect("a contiguous f32 tensor").to_vec(),
        ),
    }
}

/// A Flex tensor holding `values` in `shape`.
pub(crate) fn flex(values: Vec<f32>, shape: &[usize]) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape.to_vec()))
}

/// Deterministic test values in about `[-scale, scale]`.
#[cfg(test)]
pub(crate) fn wave(n: usize, seed: usize, scale: f32) -> Vec<f32> {
    (0..n).map(|i| ((((i + seed) * 7919) % 1000) as f32 / 500.0 - 1.0) * scale).collect()
}

/// The values of a tensor's gradient in `grads` (tests compare them with a hand-written
/// backward pass); panics when `tensor` has none.
#[cfg(test)]
pub(crate) fn gradient_values<const D: usize>(
    tensor: &burn::tensor::Tensor<D>,
    grads: &burn::tensor::Gradients,
) -> Vec<f32> {
    tensor_values(tensor.grad(grads).expect("the tensor has a gradient"))
}

/// A tensor's values, row-major (tests).
#[cfg(test)]
pub(crate) fn tensor_values<const D: usize>(tensor: burn::tensor::Tensor<D>) -> Vec<f32> {
    tensor.into_data().try_into_vec::<f32>().expect("a float tensor")
}

/// A hand-written kernel that cannot run on the tensors it was given (another backend than
/// burn's Flex, with or without autodiff), so its caller falls back to burn's tensor
/// operations: correct, and slower.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Fallback {
    /// The LSTM's time loop (`lstm_kernel`).
    Lstm,
    /// The MDN negative log-likelihood (`mdn_kernel`).
    MdnNll,
}

/// Says once per kernel, on stderr, that `kernel` fell back to the tensor path.
pub(crate) fn note_fallback(kernel: Fallback) {
    static LSTM: std::sync::Once = std::sync::Once::new();
    static MDN_NLL: std::sync::Once = std::sync::Once::new();
    let (once, name) = match kernel {
        Fallback::Lstm => (&LSTM, "the LSTM time loop"),
        Fallback::MdnNll => (&MDN_NLL, "the MDN negative log-likelihood"),
    };
    once.call_once(|| {
        eprintln!(
            "activepose-train: the hand-written kernel of {name} cannot run on this backend \
             (not burn's Flex); burn's tensor operations compute it instead, more slowly"
        );
    });
}
