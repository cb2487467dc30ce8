use std::collections::HashMap;

use burn::module::{Module, ModuleVisitor, Param, ParamId};
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};

use super::dense::DenseParams;
use super::*;
use crate::fixtures::{reference_coefficients, synthetic_minibatch};
use crate::flex_kernel::{gradient_values, wave};
use crate::loss::{minibatch_loss, ppo_loss};
use crate::model::{LstmState, PolicyNet, TargetOutput, WdlRequest};

fn shape() -> NetShape {
    NetShape { observation: 7, state: 5, components: 3, hidden: 8 }
}

/// Every parameter's gradient by burn's autodiff, by id.
struct ReadGrads<'a> {
    grads: &'a mut GradientsParams,
    out: HashMap<ParamId, Vec<f32>>,
}

impl ModuleVisitor for ReadGrads<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.remove::<D>(param.id) {
            let values = g.into_data().try_into_vec::<f32>().unwrap();
            self.out.insert(param.id, values);
        }
    }
}

/// The loss terms and gradients of the tensor formulation under burn's autodiff.
fn autodiff(
    net: &PolicyNet,
    batch: &Minibatch,
    c: &LossCoefficients,
) -> (LossStats, HashMap<ParamId, Vec<f32>>) {
    let device = Device::flex().autodiff();
    let (loss, stats) = minibatch_loss(net, &shape(), batch, c, &device);
    let mut grads = GradientsParams::from_grads(loss.backward(), net);
    let mut read = ReadGrads { grads: &mut grads, out: HashMap::new() };
    net.visit(&mut read);
    (stats, read.out)
}

/// The kernel's loss terms and gradients, by id.
fn kernel(
    net: &PolicyNet,
    batch: &Minibatch,
    c: &LossCoefficients,
) -> (LossStats, HashMap<ParamId, Vec<f32>>) {
    let (tensors, ids) = net.kernel_parts().expect("a Flex network");
    let (stats, grads) = loss_and_gradients(&tensors.map(view), &shape(), batch, c);
    let out = ids
        .into_list()
        .into_iter()
        .zip(grads.into_list())
        .filter_map(|(id, g)| Some((id, g?)))
        .collect();
    (stats, out)
}

/// Equal to float tolerance (the LSTM kernel's `tanh` is not libm's, which the tensor
/// formulation uses).
fn assert_close(want: &[f32], have: &[f32]) {
    assert_eq!(want.len(), have.len());
    assert!(want.iter().any(|v| *v != 0.0), "not all zeros");
    for (i, (a, b)) in want.iter().zip(have).enumerate() {
        assert!((a - b).abs() <= 1e-5 * (1.0 + a.abs()), "[{i}]: {a} vs {b}");
    }
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 + 1e-5 * a.abs().max(b.abs())
}

fn assert_same(
    name: &str,
    (want_stats, want): &(LossStats, HashMap<ParamId, Vec<f32>>),
    (have_stats, have): &(LossStats, HashMap<ParamId, Vec<f32>>),
) {
    let pairs = [
        ("total", want_stats.total, have_stats.total),
        ("policy", want_stats.policy, have_stats.policy),
        ("value", want_stats.value, have_stats.value),
        ("kl", want_stats.kl, have_stats.kl),
        ("entropy", want_stats.entropy, have_stats.entropy),
        ("clip", want_stats.clip_fraction, have_stats.clip_fraction),
    ];
    for (term, a, b) in pairs {
        assert!(close(a, b), "{name}: {term} {a} (autodiff) vs {b} (kernel)");
    }
    for ((head, a), (_, b)) in want_stats.wdl.iter().zip(have_stats.wdl.iter()) {
        assert!(close(*a, *b), "{name}: wdl {} {a} vs {b}", head.name());
    }
    let mut want_ids: Vec<u64> = want.keys().map(|id| id.val()).collect();
    let mut have_ids: Vec<u64> = have.keys().map(|id| id.val()).collect();
    want_ids.sort_unstable();
    have_ids.sort_unstable();
    assert_eq!(want_ids, have_ids, "{name}: the parameters that get a gradient");
    let mut nonzero = 0;
    for (id, w) in want {
        let h = &have[id];
        assert_eq!(w.len(), h.len(), "{name}: parameter {} size", id.val());
        for (i, (a, b)) in w.iter().zip(h).enumerate() {
            assert!(
                (a - b).abs() <= 1e-5 * (1.0 + a.abs()),
                "{name}: parameter {} [{i}]: autodiff {a} vs kernel {b}",
                id.val()
            );
        }
        nonzero += usize::from(w.iter().any(|v| v.abs() > 1e-4));
    }
    // Vacuous on all-zero gradients: most parameters must really have one.
    assert!(nonzero * 2 > want.len(), "{name}: {nonzero} of {} nonzero", want.len());
}

/// A minibatch with episode starts, masked choices and clipped ratios in it.
fn batch(seed: u64) -> Minibatch {
    let s = shape();
    let mut batch = synthetic_minibatch(&s, 3, 4, seed);
    batch.keep[5] = 0.0;
    batch.initial_h = wave(3 * s.hidden, 1, 0.5);
    batch.initial_c = wave(3 * s.hidden, 2, 0.5);
    // One masked choice (never the action taken) in sample 2's first component.
    let taken = (0..3).position(|j| batch.action_one_hot[2 * s.logits() + j] == 1.0).unwrap();
    let masked = (taken + 1) % 3;
    batch.logit_mask[2 * s.logits() + masked] = crate::rollout::MASKED_LOGIT;
    batch.old_logits[2 * s.logits() + masked] = crate::rollout::MASKED_LOGIT;
    // Ratios far from 1 on both sides, so both clip branches are taken.
    batch.old_log_prob[0] += 1.0;
    batch.old_log_prob[1] -= 1.0;
    batch.old_log_prob[3] += 1.0;
    batch.advantages[3] = -batch.advantages[3].abs() - 0.5;
    batch
}

#[test]
fn the_whole_networks_gradients_equal_burns_autodiff_for_every_head_setting() {
    let device = Device::flex().autodiff();
    let base = LossCoefficients { entropy: 0.05, value_clip: 0.02, ..reference_coefficients() };
    let settings: [(&str, [f32; 5]); 5] = [
        ("all heads", [1.0, 1.0, 1.0, 1.0, 0.1]),
        ("WDL off", [0.0; 5]),
        ("target head off", [1.0, 1.0, 1.0, 0.0, 0.1]),
        ("target head only", [0.0, 0.0, 0.0, 1.0, 0.0]),
        ("own head off, peers and pedestrians", [0.0, 0.5, 0.0, 1.0, 0.3]),
    ];
    for (seed, (name, wdl)) in settings.into_iter().enumerate() {
        let net = PolicyNet::new(&shape(), 10 + seed as u64, &device);
        let batch = batch(seed as u64);
        let c = LossCoefficients { wdl: crate::wdl_head::PerHead(wdl), ..base };
        assert_same(name, &autodiff(&net, &batch, &c), &kernel(&net, &batch, &c));
    }
}

#[test]
fn the_kernels_forward_outputs_equal_the_tensor_formulation() {
    let s = shape();
    let device = Device::flex();
    let net = PolicyNet::new(&s, 3, &device);
    let batch = batch(7);
    let c = reference_coefficients();
    let (b, t, n) = (batch.sequences, batch.steps, batch.len());
    let t2 = |v: &[f32], rows: usize| {
        Tensor::<2>::from_data(TensorData::new(v.to_vec(), [rows, v.len() / rows]), &device)
    };
    let want = net.forward(
        t2(&batch.observations, n),
        t2(&batch.states, n),
        t2(&batch.keep, b),
        Some(WdlRequest { action_one_hot: t2(&batch.action_one_hot, n), heads: [true; 4] }),
        TargetOutput::Differentiable,
        LstmState { h: t2(&batch.initial_h, b), c: t2(&batch.initial_c, b) },
        b,
        t,
    );
    let (tensors, _) = net.kernel_parts().unwrap();
    let have = Forward::run(&tensors.map(view), &s, &batch, &c);
    let read2 = |x: Tensor<2>| x.into_data().try_into_vec::<f32>().unwrap();
    assert_close(&read2(want.logits), &have.actor.last().unwrap().data);
    assert_close(
        &want.value.into_data().try_into_vec::<f32>().unwrap(),
        &have.critic.last().unwrap().data,
    );
    assert_close(&read2(want.target), &have.target_mdn.last().unwrap().data);
    for (k, out) in want.wdl.into_iter().enumerate() {
        let (slot, _, mine) = &have.wdl[k];
        assert_eq!(*slot, k);
        assert_close(&read2(out.unwrap()), &mine.data);
    }
}

#[test]
fn ppos_gradients_equal_burns_autodiff_of_the_tensor_formulation() {
    let s = shape();
    let device = Device::flex().autodiff();
    let batch = batch(3);
    let n = batch.len();
    let c = LossCoefficients { entropy: 0.05, value_clip: 0.02, ..reference_coefficients() };
    let logits_values = wave(n * s.logits(), 4, 1.5);
    let value_values: Vec<f32> = batch
        .old_values
        .iter()
        .enumerate()
        .map(|(i, v)| v + if i % 3 == 0 { -0.06 } else { 0.005 })
        .collect();
    let logits =
        Tensor::<2>::from_data(TensorData::new(logits_values.clone(), [n, s.logits()]), &device)
            .require_grad();
    let value =
        Tensor::<1>::from_data(TensorData::new(value_values.clone(), [n]), &device).require_grad();
    let (total, terms) = ppo_loss(logits.clone(), value.clone(), &batch, s.components, &c, &device);
    let grads = total.backward();
    let mine = ppo::ppo_terms(&logits_values, &value_values, &batch, s.components, &c);
    let scalar = |x: Tensor<1>| x.into_scalar::<f32>();
    assert!(close(scalar(terms.policy), mine.policy));
    assert!(close(scalar(terms.kl), mine.kl));
    assert!(close(scalar(terms.value), mine.value));
    assert!(close(scalar(terms.entropy), mine.entropy));
    assert!(close(terms.clip_fraction, mine.clip_fraction));
    assert!(mine.clip_fraction > 0.0, "some ratios are clipped");
    let want_logits = gradient_values(&logits, &grads);
    let want_values = gradient_values(&value, &grads);
    for (a, b) in want_logits.iter().zip(&mine.grad_logits) {
        assert!((a - b).abs() <= 1e-6, "logit gradient {a} vs {b}");
    }
    for (a, b) in want_values.iter().zip(&mine.grad_values) {
        assert!((a - b).abs() <= 1e-6, "value gradient {a} vs {b}");
    }
    // Returns lie 0.05 below the old values: moving 0.06 down overshoots them and the clipped
    // error (0.03) is the larger, so those samples' gradient is zero.
    assert!(mine.grad_values.contains(&0.0));
    assert!(mine.grad_values.iter().any(|g| *g != 0.0));
}

#[test]
fn an_mlps_gradients_equal_burns_autodiff() {
    let device = Device::flex().autodiff();
    let (n, sizes) = (5, [4, 6, 3]);
    let weights: Vec<Vec<f32>> =
        sizes.windows(2).enumerate().map(|(i, w)| wave(w[0] * w[1], 10 + i, 0.8)).collect();
    let biases: Vec<Vec<f32>> =
        sizes[1..].iter().enumerate().map(|(i, &o)| wave(o, 20 + i, 0.3)).collect();
    let x = wave(n * sizes[0], 1, 1.0);
    let upstream = wave(n * sizes[2], 2, 1.0);
    for last_relu in [false, true] {
        // burn's autodiff of the same MLP.
        let t = |v: &[f32], s: Vec<usize>| {
            Tensor::<2>::from_data(TensorData::new(v.to_vec(), s), &device).require_grad()
        };
        let ws: Vec<Tensor<2>> =
            (0..2).map(|i| t(&weights[i], vec![sizes[i], sizes[i + 1]])).collect();
        let bs: Vec<Tensor<1>> = (0..2)
            .map(|i| {
                Tensor::<1>::from_data(TensorData::new(biases[i].clone(), [sizes[i + 1]]), &device)
                    .require_grad()
            })
            .collect();
        let input = t(&x, vec![n, sizes[0]]);
        let mut y = input.clone();
        for i in 0..2 {
            y = y.matmul(ws[i].clone()) + bs[i].clone().unsqueeze();
            if i == 0 || last_relu {
                y = burn::tensor::activation::relu(y);
            }
        }
        let grads = (y * t(&upstream, vec![n, sizes[2]])).sum().backward();
        let layers: Vec<DenseParams> = (0..2)
            .map(|i| Layer {
                weight: MatRef::new(&weights[i], sizes[i], sizes[i + 1]),
                bias: MatRef::new(&biases[i], 1, sizes[i + 1]),
            })
            .collect();
        let xin = MatRef::new(&x, n, sizes[0]);
        let outputs = mlp_forward(&layers, xin, last_relu);
        let (mine, d_input) = mlp_backward(
            &layers,
            xin,
            &outputs,
            Mat::new(upstream.clone(), n, sizes[2]),
            last_relu,
            true,
        );
        let read2 = |g: Option<Tensor<2>>| g.unwrap().into_data().try_into_vec::<f32>().unwrap();
        let read1 = |g: Option<Tensor<1>>| g.unwrap().into_data().try_into_vec::<f32>().unwrap();
        let check = |want: Vec<f32>, have: &[f32], what: &str| {
            assert_eq!(want.len(), have.len());
            for (a, b) in want.iter().zip(have) {
                assert!((a - b).abs() <= 1e-6, "{what}: {a} vs {b}");
            }
        };
        for i in 0..2 {
            check(read2(ws[i].grad(&grads)), &mine[i].weight, "weight");
            check(read1(bs[i].grad(&grads)), &mine[i].bias, "bias");
        }
        check(read2(input.grad(&grads)), &d_input.unwrap().data, "input");
    }
}

#[test]
fn acting_equals_the_tensor_formulation() {
    let s = shape();
    let device = Device::flex();
    let net = PolicyNet::new(&s, 5, &device);
    let agents = 4;
    let observations = wave(agents * s.observation, 1, 1.0);
    let states = wave(agents * s.state, 2, 1.0);
    let keep = [1.0, 0.0, 1.0, 1.0];
    let h = wave(agents * s.hidden, 3, 0.7);
    let c = wave(agents * s.hidden, 4, 0.9);
    let t2 = |v: &[f32]| {
        Tensor::<2>::from_data(TensorData::new(v.to_vec(), [agents, v.len() / agents]), &device)
    };
    let want = net.forward(
        t2(&observations),
        t2(&states),
        t2(&keep),
        None,
        TargetOutput::Differentiable,
        LstmState { h: t2(&h), c: t2(&c) },
        agents,
        1,
    );
    let (tensors, _) = net.kernel_parts().unwrap();
    let have = act(&tensors.map(view), &s, &observations, &states, &keep, &h, &c);
    let read2 = |x: Tensor<2>| x.into_data().try_into_vec::<f32>().unwrap();
    assert_close(&read2(want.logits), &have.logits);
    assert_close(&want.value.into_data().try_into_vec::<f32>().unwrap(), &have.values);
    assert_close(&read2(want.target), &have.target_mdn);
    assert_close(&read2(want.state.h), &have.h);
    assert_close(&read2(want.state.c), &have.c);
}
