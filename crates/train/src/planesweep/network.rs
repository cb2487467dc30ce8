//! PlaneSweepPose's two depth networks as a burn module: the same convolutions, ReLUs and
//! soft-argmax as `activepose_pose::planesweep::SweepNet` (which runs a trained model without
//! burn), trained here under autodiff and exported to it ([`SweepModule::to_net`]).

use activepose_pose::planesweep::{ConvLayer, ConvStack, SWEEP_NET_FORMAT, SweepConfig, SweepNet};
use burn::module::{Module, Param, ParamId};
use burn::tensor::activation::{relu, softmax};
use burn::tensor::module::conv1d;
use burn::tensor::ops::ConvOptions;
use burn::tensor::{Device, Tensor, TensorData};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::NetworkShape;

/// One convolution's parameters.
#[derive(Module, Debug)]
pub struct Conv {
    /// `[outputs, inputs, kernel]`.
    pub weight: Param<Tensor<3>>,
    /// `[outputs]`.
    pub bias: Param<Tensor<1>>,
}

/// Both networks: person level (to one channel) and joint level (to one per joint).
#[derive(Module, Debug)]
pub struct SweepModule {
    /// Person-level convolutions, input first.
    pub person: Vec<Conv>,
    /// Joint-level convolutions, input first.
    pub joint: Vec<Conv>,
}

/// The channel counts of a network's layers: `joints` in, `hidden` between, `outputs` out.
fn widths(joints: usize, outputs: usize, shape: &NetworkShape) -> Vec<(usize, usize)> {
    (0..shape.layers)
        .map(|l| {
            let inputs = if l == 0 { joints } else { shape.channels };
            let out = if l + 1 == shape.layers { outputs } else { shape.channels };
            (inputs, out)
        })
        .collect()
}

fn param<const D: usize>(
    values: Vec<f32>,
    shape: [usize; D],
    id: u64,
    device: &Device,
) -> Param<Tensor<D>> {
    let tensor = Tensor::<D>::from_data(TensorData::new(values, shape), device);
    let tensor = if device.is_autodiff() { tensor.require_grad() } else { tensor };
    Param::initialized(ParamId::from(id), tensor)
}

impl SweepModule {
    /// Fresh networks for `joints` joints, initialised from `seed` (PyTorch's default
    /// `U(-1/sqrt(fan_in), 1/sqrt(fan_in))`, fan-in `inputs * kernel`); parameter ids are
    /// sequential, so the optimizer's saved moments fit a module rebuilt by [`Self::from_net`].
    pub fn new(joints: usize, shape: &NetworkShape, seed: u64, device: &Device) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut id = 0;
        let mut stack = |outputs: usize| -> Vec<Conv> {
            widths(joints, outputs, shape)
                .into_iter()
                .map(|(inputs, out)| {
                    let bound = 1.0 / ((inputs * shape.kernel) as f32).sqrt();
                    let mut draw = |n: usize| -> Vec<f32> {
                        (0..n).map(|_| rng.random_range(-bound..bound)).collect()
                    };
                    let weight = draw(out * inputs * shape.kernel);
                    let bias = draw(out);
                    id += 2;
                    Conv {
                        weight: param(weight, [out, inputs, shape.kernel], id - 1, device),
                        bias: param(bias, [out], id, device),
                    }
                })
                .collect()
        };
        let person = stack(1);
        let joint = stack(joints);
        Self { person, joint }
    }

    /// The module holding `net`'s weights, with the ids [`Self::new`] gives.
    pub fn from_net(net: &SweepNet, device: &Device) -> Self {
        let mut id = 0;
        let mut stack = |stack: &ConvStack| -> Vec<Conv> {
            stack
                .layers
                .iter()
                .map(|l| {
                    id += 2;
                    Conv {
                        weight: param(
                            l.weight.clone(),
                            [l.outputs, l.inputs, l.kernel],
                            id - 1,
                            device,
                        ),
                        bias: param(l.bias.clone(), [l.outputs], id, device),
                    }
                })
                .collect()
        };
        let person = stack(&net.person);
        let joint = stack(&net.joint);
        Self { person, joint }
    }

    /// The networks as a [`SweepNet`] for `sweep`.
    pub fn to_net(&self, joints: usize, sweep: &SweepConfig) -> SweepNet {
        let export = |convs: &[Conv]| ConvStack {
            layers: convs
                .iter()
                .map(|c| {
                    let [outputs, inputs, kernel] = c.weight.val().dims();
                    ConvLayer {
                        inputs,
                        outputs,
                        kernel,
                        weight: values(c.weight.val()),
                        bias: values(c.bias.val()),
                    }
                })
                .collect(),
        };
        SweepNet {
            format: SWEEP_NET_FORMAT.into(),
            joints,
            sweep: *sweep,
            person: export(&self.person),
            joint: export(&self.joint),
        }
    }

    /// Person-level planes (fractional) of a batch `[B, joints, planes]`: `[B, 1]`.
    pub fn person_planes(&self, scores: Tensor<3>) -> Tensor<2> {
        soft_argmax(stack_forward(&self.person, scores))
    }

    /// Joint-level planes (fractional) of a batch `[B, joints, planes]`: `[B, joints]`.
    pub fn joint_planes(&self, scores: Tensor<3>) -> Tensor<2> {
        soft_argmax(stack_forward(&self.joint, scores))
    }
}

fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data().try_into_vec::<f32>().expect("f32 tensor")
}

/// Convolutions with ReLU between them: `[B, C_in, D]` to `[B, C_out, D]` logits.
fn stack_forward(convs: &[Conv], mut x: Tensor<3>) -> Tensor<3> {
    for (i, c) in convs.iter().enumerate() {
        let kernel = c.weight.val().dims()[2];
        let options = ConvOptions::new([1], [kernel / 2], [1], 1);
        x = conv1d(x, c.weight.val(), Some(c.bias.val()), options);
        if i + 1 < convs.len() {
            x = relu(x);
        }
    }
    x
}

/// The expected plane of `softmax(logits)` over the last axis: `[B, C, D]` to `[B, C]`.
fn soft_argmax(logits: Tensor<3>) -> Tensor<2> {
    let [b, c, d] = logits.dims();
    let device = logits.device();
    let index = Tensor::<1>::from_data(
        TensorData::new((0..d).map(|k| k as f32).collect::<Vec<_>>(), [d]),
        &device,
    )
    .reshape([1, 1, d]);
    (softmax(logits, 2) * index).sum_dim(2).reshape([b, c])
}

#[cfg(test)]
mod tests {
    use activepose_pose::planesweep::{DepthRegressor, ScoreMatrix};

    use super::*;

    #[test]
    fn the_exported_net_gives_the_modules_planes() {
        let device = Device::flex();
        let (joints, planes) = (4, 12);
        let shape = NetworkShape { channels: 6, layers: 3, kernel: 3 };
        let module = SweepModule::new(joints, &shape, 7, &device);
        let sweep =
            SweepConfig { coarse_planes: planes, fine_planes: planes, ..SweepConfig::default() };
        let net = module.to_net(joints, &sweep);
        net.validate().unwrap();
        let scores: Vec<f32> =
            (0..joints * planes).map(|i| ((i as f32) * 0.61).sin().abs()).collect();
        let matrix =
            ScoreMatrix { joints, planes, values: scores.clone(), swept: vec![true; joints] };
        let batch = || {
            Tensor::<3>::from_data(TensorData::new(scores.clone(), [1, joints, planes]), &device)
        };
        let person = values(module.person_planes(batch()));
        assert!((person[0] as f64 - net.person_plane(&matrix)).abs() < 1e-4);
        let joint = values(module.joint_planes(batch()));
        for (a, b) in joint.iter().zip(net.joint_planes(&matrix)) {
            assert!((*a as f64 - b).abs() < 1e-4, "{a} against {b}");
        }
        // And back: the module rebuilt from the net is the same module.
        let again = SweepModule::from_net(&net, &device).to_net(joints, &sweep);
        assert_eq!(again, net);
    }
}
