//! The policy network's parameters as the kernel reads them and the optimizer steps them:
//! plain row-major `f32` values, each with its name, shape and id, in the network's field
//! order ([`NetParts::into_list`]). They are initialised from the trainer's own seeded stream
//! and saved as a burnpack file ([`crate::burnpack`]): the same values, names, ids and bytes as
//! the burn module `crate::model::PolicyNet` (the tests' reference, feature `reference`) gives for one seed.
//!
//! Initialisation is PyTorch's default for linear layers, `U(-1/sqrt(fan_in), 1/sqrt(fan_in))`
//! for weights and biases alike, drawn from one `ChaCha8Rng` seeded with the run's seed,
//! parameter after parameter in field order, so two networks of one seed are identical
//! whatever else runs in the process.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::TrainError;
use crate::burnpack::{self, PackedTensor};
use crate::net_kernel::{Layer, NetParts};
use crate::products::MatRef;
use crate::shape::{MDN_OUTPUTS, NetShape, WDL_HEADS};

/// One parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Its name in the module, dotted (`encoder.0.weight`, `wdl.second`).
    pub name: String,
    /// Its id (1, 2, ... in field order), which keys the optimizer's moments.
    pub id: u64,
    /// Its shape: `[out]` for a bias, `[in, out]` for a weight, `[heads, a, b]` fused.
    pub shape: Vec<usize>,
    /// Its values, row-major.
    pub values: Vec<f32>,
}

impl Param {
    /// The parameter as the kernel's matrix: `[n]` as `[1, n]`, `[a, b]` as it is,
    /// `[h, a, b]` as `[h a, b]`.
    pub fn view(&self) -> MatRef<'_> {
        let cols = self.shape.last().copied().unwrap_or(1).max(1);
        MatRef::new(&self.values, self.values.len() / cols, cols)
    }
}

/// What a parameter is before it has values: name, shape and the fan-in its bound comes from.
#[derive(Debug, Clone)]
struct Spec {
    name: String,
    shape: Vec<usize>,
    fan_in: usize,
}

/// Every parameter of a network of `shape`, in field order.
fn specs(shape: &NetShape) -> NetParts<Spec> {
    let h = shape.hidden;
    let e = 3 * h;
    let spec = |name: String, shape: Vec<usize>, fan_in| Spec { name, shape, fan_in };
    let dense = |name: String, input: usize, output: usize| Layer {
        weight: spec(format!("{name}.weight"), vec![input, output], input),
        bias: spec(format!("{name}.bias"), vec![output], input),
    };
    let mlp = |name: &str, sizes: &[usize]| -> Vec<Layer<Spec>> {
        sizes
            .windows(2)
            .enumerate()
            .map(|(i, w)| dense(format!("{name}.{i}"), w[0], w[1]))
            .collect()
    };
    let own_fan_in = e + shape.logits();
    let fused = |name: &str, dims: Vec<usize>, fan_in| spec(format!("wdl.{name}"), dims, fan_in);
    NetParts {
        encoder: mlp("encoder", &[shape.observation, h, h, h]),
        lstm_input: dense("lstm.input".into(), h, 4 * h),
        lstm_recurrent: spec("lstm.recurrent".into(), vec![h, 4 * h], h),
        target_mdn: mlp("target_mdn", &[h, h, h, MDN_OUTPUTS]),
        mdn_embed: dense("mdn_embed".into(), MDN_OUTPUTS, h),
        actor: mlp("actor", &[e, h, shape.logits()]),
        critic: mlp("critic", &[e + shape.state, h, 1]),
        wdl: [
            fused("first_embedding", vec![e, WDL_HEADS * h], own_fan_in),
            fused("first_action", vec![shape.logits(), h], own_fan_in),
            fused("first_bias", vec![WDL_HEADS * h], e),
            fused("second", vec![WDL_HEADS, h, h], h),
            fused("second_bias", vec![WDL_HEADS, 1, h], h),
            fused("output", vec![WDL_HEADS, h, MDN_OUTPUTS], h),
            fused("output_bias", vec![WDL_HEADS, 1, MDN_OUTPUTS], h),
        ],
    }
}

/// A network's parameters and where each of its parts is among them.
#[derive(Debug, Clone, PartialEq)]
pub struct NetParams {
    /// In field order.
    params: Vec<Param>,
    /// Each part's index in `params`.
    layout: NetParts<usize>,
}

impl NetParams {
    /// A fresh network of `shape`, initialised from `seed` (see the module's doc).
    pub fn initial(shape: &NetShape, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let params = specs(shape)
            .into_list()
            .into_iter()
            .enumerate()
            .map(|(i, spec)| {
                let bound = 1.0 / (spec.fan_in as f32).sqrt();
                let count = spec.shape.iter().product();
                let values = (0..count).map(|_| rng.random_range(-bound..bound)).collect();
                Param { name: spec.name, id: i as u64 + 1, shape: spec.shape, values }
            })
            .collect();
        Self::with_params(shape, params)
    }

    /// `params` (in field order) with the layout of a network of `shape`.
    fn with_params(shape: &NetShape, params: Vec<Param>) -> Self {
        let specs = specs(shape);
        let layout = specs.map(|spec| {
            params.iter().position(|p| p.name == spec.name).expect("every parameter is listed")
        });
        Self { params, layout }
    }

    /// The parameters in field order.
    pub fn list(&self) -> &[Param] {
        &self.params
    }

    /// The parameters in field order, to update in place.
    pub fn list_mut(&mut self) -> &mut [Param] {
        &mut self.params
    }

    /// Values in the network.
    pub fn count(&self) -> usize {
        self.params.iter().map(|p| p.values.len()).sum()
    }

    /// The parameters as the kernel's views, part by part.
    pub fn views(&self) -> NetParts<MatRef<'_>> {
        self.layout.map(|&i| self.params[i].view())
    }

    /// The parameters as a burnpack file (`model.bpk`), in field order.
    ///
    /// # Errors
    /// Only on an inconsistent parameter (values that do not fill its shape).
    pub fn to_burnpack(&self) -> Result<Vec<u8>, TrainError> {
        let tensors: Vec<PackedTensor> = self
            .params
            .iter()
            .map(|p| PackedTensor {
                name: p.name.clone(),
                shape: p.shape.clone(),
                param_id: Some(p.id),
                values: p.values.clone(),
            })
            .collect();
        burnpack::write(&tensors)
    }

    /// The parameters of a network of `shape` saved by [`NetParams::to_burnpack`] (or by burn's
    /// recorder). Ids come from the file; a tensor without one keeps its field-order id.
    ///
    /// # Errors
    /// [`TrainError::Record`] for a file that is not burnpack, a parameter it lacks, has twice
    /// or in another shape, a tensor the network does not have, or two parameters of one id.
    pub fn from_burnpack(shape: &NetShape, bytes: &[u8]) -> Result<Self, TrainError> {
        let mut tensors = burnpack::read(bytes)?;
        let mut params = Vec::with_capacity(tensors.len());
        for (i, spec) in specs(shape).into_list().into_iter().enumerate() {
            let at = tensors.iter().position(|t| t.name == spec.name).ok_or_else(|| {
                TrainError::Record(format!("model: no parameter {} in the file", spec.name))
            })?;
            let tensor = tensors.swap_remove(at);
            if tensor.shape != spec.shape {
                return Err(TrainError::Record(format!(
                    "model: {} is {:?} in the file; this network's is {:?}",
                    spec.name, tensor.shape, spec.shape
                )));
            }
            let id = tensor.param_id.unwrap_or(i as u64 + 1);
            params.push(Param { name: spec.name, id, shape: spec.shape, values: tensor.values });
        }
        if let Some(extra) = tensors.first() {
            return Err(TrainError::Record(format!(
                "model: the file holds {}, which this network does not have",
                extra.name
            )));
        }
        let mut ids: Vec<u64> = params.iter().map(|p| p.id).collect();
        ids.sort_unstable();
        if let Some(pair) = ids.windows(2).find(|w| w[0] == w[1]) {
            // The optimizer keys its moments by id: two parameters of one id would share them.
            return Err(TrainError::Record(format!(
                "model: two parameters have the id {}",
                pair[0]
            )));
        }
        Ok(Self::with_params(shape, params))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHAPE: NetShape = NetShape { observation: 6, state: 4, components: 3, hidden: 8 };

    #[test]
    fn a_network_is_its_seeds_and_comes_back_from_its_file() {
        let net = NetParams::initial(&SHAPE, 3);
        assert_eq!(net, NetParams::initial(&SHAPE, 3));
        assert_ne!(net.list()[0].values, NetParams::initial(&SHAPE, 4).list()[0].values);
        assert_eq!(net.list().len(), 32);
        let ids: Vec<u64> = net.list().iter().map(|p| p.id).collect();
        assert_eq!(ids, (1..=32).collect::<Vec<_>>());
        // A weight's bound is 1/sqrt(fan_in): the encoder's first layer reads 6 values.
        let bound = 1.0 / 6f32.sqrt();
        assert!(net.list()[0].values.iter().all(|v| v.abs() <= bound));
        let bytes = net.to_burnpack().unwrap();
        assert_eq!(NetParams::from_burnpack(&SHAPE, &bytes).unwrap(), net);
    }

    #[test]
    fn a_file_of_another_network_is_refused_naming_the_parameter() {
        let bytes = NetParams::initial(&SHAPE, 3).to_burnpack().unwrap();
        let wider = NetShape { observation: 7, ..SHAPE };
        let error = NetParams::from_burnpack(&wider, &bytes).unwrap_err().to_string();
        assert!(error.contains("encoder.0.weight") && error.contains("[6, 8]"), "{error}");
        let mut tensors = burnpack::read(&bytes).unwrap();
        tensors.retain(|t| t.name != "critic.1.bias");
        let missing = burnpack::write(&tensors).unwrap();
        let error = NetParams::from_burnpack(&SHAPE, &missing).unwrap_err().to_string();
        assert!(error.contains("no parameter critic.1.bias"), "{error}");
        tensors.push(PackedTensor {
            name: "extra".into(),
            shape: vec![1],
            param_id: None,
            values: vec![0.0],
        });
        tensors.push(PackedTensor {
            name: "critic.1.bias".into(),
            shape: vec![1],
            param_id: Some(28),
            values: vec![0.0],
        });
        let extra = burnpack::write(&tensors).unwrap();
        let error = NetParams::from_burnpack(&SHAPE, &extra).unwrap_err().to_string();
        assert!(error.contains("extra"), "{error}");
        // Two parameters of one id would share the optimizer's moments.
        let mut tensors = burnpack::read(&bytes).unwrap();
        tensors[1].param_id = tensors[0].param_id;
        let twice = burnpack::write(&tensors).unwrap();
        let error = NetParams::from_burnpack(&SHAPE, &twice).unwrap_err().to_string();
        assert!(error.contains("two parameters have the id 1"), "{error}");
    }
}
