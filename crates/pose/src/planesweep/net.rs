//! The learned depth regression of PlaneSweepPose: two small 1D convolutional networks over
//! the depth planes, run here in plain Rust (no deep-learning library) so that every crate
//! that triangulates can use a trained model; `activepose_train::planesweep` trains them with
//! burn and exports them as a [`SweepNet`].
//!
//! Each network reads a [`ScoreMatrix`] as `joints` input channels along the planes: a stack
//! of convolutions (zero "same" padding, odd kernels) with ReLU between them, whose last layer
//! gives one channel (person level) or one per joint (joint level) of logits over the planes;
//! a softmax over the planes and its expected index (soft-argmax) are the depth, as in the
//! paper.

use serde::{Deserialize, Serialize};

use super::{DepthRegressor, ScoreMatrix, SweepConfig};
use crate::PoseError;

/// The format tag of a saved [`SweepNet`].
pub const SWEEP_NET_FORMAT: &str = "activepose-planesweep/1";

/// One 1D convolution: `outputs` channels from `inputs`, over `kernel` planes (odd), zero
/// padded so the output has as many planes as the input.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvLayer {
    /// Input channels.
    pub inputs: usize,
    /// Output channels.
    pub outputs: usize,
    /// Kernel width in planes (odd).
    pub kernel: usize,
    /// `[outputs][inputs][kernel]`, row-major.
    pub weight: Vec<f32>,
    /// `[outputs]`.
    pub bias: Vec<f32>,
}

impl ConvLayer {
    /// The layer applied to `input` (`[inputs][planes]`, row-major): `[outputs][planes]`.
    pub fn forward(&self, input: &[f32], planes: usize) -> Vec<f32> {
        let half = self.kernel / 2;
        let mut out = vec![0.0f32; self.outputs * planes];
        for o in 0..self.outputs {
            let row = &mut out[o * planes..(o + 1) * planes];
            row.fill(self.bias[o]);
            for i in 0..self.inputs {
                let x = &input[i * planes..(i + 1) * planes];
                let w = &self.weight[(o * self.inputs + i) * self.kernel..][..self.kernel];
                for (t, &wt) in w.iter().enumerate() {
                    // Output plane p reads input plane p + t - half.
                    let (from, to) =
                        (half.saturating_sub(t), (planes + half).saturating_sub(t).min(planes));
                    for p in from..to {
                        row[p] += wt * x[p + t - half];
                    }
                }
            }
        }
        out
    }

    fn check(&self, what: &str) -> Result<(), String> {
        if self.kernel.is_multiple_of(2) {
            return Err(format!("{what}: kernel {} is not odd", self.kernel));
        }
        let expected = self.outputs * self.inputs * self.kernel;
        if self.weight.len() != expected || self.bias.len() != self.outputs {
            return Err(format!(
                "{what}: {} weights and {} biases, expected {expected} and {}",
                self.weight.len(),
                self.bias.len(),
                self.outputs
            ));
        }
        if self.weight.iter().chain(&self.bias).any(|v| !v.is_finite()) {
            return Err(format!("{what}: a weight is not finite"));
        }
        Ok(())
    }
}

/// Convolutions with ReLU between them (none after the last).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvStack {
    /// The layers, input first.
    pub layers: Vec<ConvLayer>,
}

impl ConvStack {
    /// The logits of `input` (`[channels][planes]`): `[outputs of the last layer][planes]`.
    pub fn forward(&self, input: &[f32], planes: usize) -> Vec<f32> {
        let mut x = input.to_vec();
        for (i, layer) in self.layers.iter().enumerate() {
            x = layer.forward(&x, planes);
            if i + 1 < self.layers.len() {
                x.iter_mut().for_each(|v| *v = v.max(0.0));
            }
        }
        x
    }

    fn check(&self, what: &str, inputs: usize, outputs: usize) -> Result<(), String> {
        let (Some(first), Some(last)) = (self.layers.first(), self.layers.last()) else {
            return Err(format!("{what}: no layer"));
        };
        if first.inputs != inputs || last.outputs != outputs {
            return Err(format!(
                "{what}: {} inputs and {} outputs, expected {inputs} and {outputs}",
                first.inputs, last.outputs
            ));
        }
        for (i, pair) in self.layers.windows(2).enumerate() {
            if pair[0].outputs != pair[1].inputs {
                return Err(format!(
                    "{what}: layer {i} gives {} channels, layer {} takes {}",
                    pair[0].outputs,
                    i + 1,
                    pair[1].inputs
                ));
            }
        }
        self.layers
            .iter()
            .enumerate()
            .try_for_each(|(i, l)| l.check(&format!("{what}.layers[{i}]")))
    }
}

/// The expected index of `softmax(logits)`: a fractional plane.
pub fn soft_argmax(logits: &[f32]) -> f64 {
    let top = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let (mut sum, mut weighted) = (0.0f64, 0.0f64);
    for (k, &l) in logits.iter().enumerate() {
        let e = f64::from(l - top).exp();
        sum += e;
        weighted += e * k as f64;
    }
    weighted / sum
}

/// A trained PlaneSweepPose depth regressor: the sweep it was trained on and its two
/// networks. Saved as JSON (`activepose_formats::sweep_net` reads it with every field
/// checked).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepNet {
    /// [`SWEEP_NET_FORMAT`].
    pub format: String,
    /// Joints per view (the score matrices' rows).
    pub joints: usize,
    /// The sweep whose score matrices the networks read (their plane counts and depths).
    pub sweep: SweepConfig,
    /// Person level: `joints` channels over the coarse planes to one channel of logits.
    pub person: ConvStack,
    /// Joint level: `joints` channels over the fine planes to one channel per joint.
    pub joint: ConvStack,
}

impl SweepNet {
    /// A network of the given shape for `joints` joints over `sweep`'s planes, with fixed
    /// deterministic weights (no training): for benchmarks, since the time a network takes
    /// does not depend on its weights.
    pub fn with_shape(
        joints: usize,
        sweep: &SweepConfig,
        channels: usize,
        layers: usize,
        kernel: usize,
    ) -> Self {
        let stack = |outputs: usize| ConvStack {
            layers: (0..layers)
                .map(|l| {
                    let inputs = if l == 0 { joints } else { channels };
                    let out = if l + 1 == layers { outputs } else { channels };
                    let scale = 1.0 / ((inputs * kernel) as f32).sqrt();
                    ConvLayer {
                        inputs,
                        outputs: out,
                        kernel,
                        weight: (0..out * inputs * kernel)
                            .map(|i| scale * ((i as f32) * 0.73).sin())
                            .collect(),
                        bias: vec![0.0; out],
                    }
                })
                .collect(),
        };
        Self {
            format: SWEEP_NET_FORMAT.into(),
            joints,
            sweep: *sweep,
            person: stack(1),
            joint: stack(joints),
        }
    }

    /// Checks the format, the sweep and that every layer fits the next.
    ///
    /// # Errors
    /// [`PoseError::InvalidModel`] naming the first thing wrong.
    pub fn validate(&self) -> Result<(), PoseError> {
        let invalid = |message: String| PoseError::InvalidModel { message };
        if self.format != SWEEP_NET_FORMAT {
            return Err(invalid(format!(
                "format is {:?}, this version reads {SWEEP_NET_FORMAT:?}",
                self.format
            )));
        }
        self.sweep.validate()?;
        self.person
            .check("person", self.joints, 1)
            .and_then(|()| self.joint.check("joint", self.joints, self.joints))
            .map_err(invalid)
    }
}

impl DepthRegressor for SweepNet {
    fn person_plane(&self, scores: &ScoreMatrix) -> f64 {
        soft_argmax(&self.person.forward(&scores.values, scores.planes))
    }

    fn joint_planes(&self, scores: &ScoreMatrix) -> Vec<f64> {
        let logits = self.joint.forward(&scores.values, scores.planes);
        logits.chunks(scores.planes).map(soft_argmax).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(inputs: usize, outputs: usize, kernel: usize, seed: f32) -> ConvLayer {
        let n = inputs * outputs * kernel;
        ConvLayer {
            inputs,
            outputs,
            kernel,
            weight: (0..n).map(|i| ((i as f32 + seed) * 0.37).sin()).collect(),
            bias: (0..outputs).map(|o| 0.1 * o as f32 - seed * 0.01).collect(),
        }
    }

    /// The convolution by its definition: out[o][p] = b[o] + sum_i sum_t w[o][i][t] x[i][p+t-h].
    fn reference(layer: &ConvLayer, x: &[f32], planes: usize) -> Vec<f32> {
        let h = layer.kernel as isize / 2;
        let mut out = Vec::new();
        for o in 0..layer.outputs {
            for p in 0..planes as isize {
                let mut sum = layer.bias[o];
                for i in 0..layer.inputs {
                    for t in 0..layer.kernel as isize {
                        let q = p + t - h;
                        if (0..planes as isize).contains(&q) {
                            sum += layer.weight[(o * layer.inputs + i) * layer.kernel + t as usize]
                                * x[i * planes + q as usize];
                        }
                    }
                }
                out.push(sum);
            }
        }
        out
    }

    #[test]
    fn a_convolution_is_its_definition_with_zero_padding() {
        for (kernel, planes) in [(1, 4), (3, 5), (5, 3), (7, 9)] {
            let l = layer(3, 2, kernel, kernel as f32);
            let x: Vec<f32> = (0..3 * planes).map(|i| (i as f32 * 0.21).cos()).collect();
            let (got, want) = (l.forward(&x, planes), reference(&l, &x, planes));
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 1e-5, "kernel {kernel}: {got:?} against {want:?}");
            }
        }
    }

    #[test]
    fn soft_argmax_finds_a_sharp_peak_and_the_middle_of_a_flat_one() {
        let mut logits = vec![0.0f32; 9];
        logits[6] = 40.0;
        assert!((soft_argmax(&logits) - 6.0).abs() < 1e-9);
        assert!((soft_argmax(&[1.0; 9]) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn a_model_whose_layers_do_not_fit_is_named() {
        let net = SweepNet {
            format: SWEEP_NET_FORMAT.into(),
            joints: 3,
            sweep: SweepConfig::default(),
            person: ConvStack { layers: vec![layer(3, 4, 3, 0.0), layer(5, 1, 3, 1.0)] },
            joint: ConvStack { layers: vec![layer(3, 3, 3, 0.0)] },
        };
        let error = net.validate().unwrap_err().to_string();
        assert!(error.contains("person: layer 0 gives 4 channels, layer 1 takes 5"), "{error}");
        let other = SweepNet { format: "activepose-planesweep/0".into(), ..net };
        assert!(other.validate().unwrap_err().to_string().contains("format"));
    }
}
