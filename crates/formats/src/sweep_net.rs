//! A trained PlaneSweepPose depth regressor as JSON (`activepose-planesweep/1`): what
//! `activepose train-planesweep` writes and `activepose eval`'s `fixed_planesweep` method
//! reads. The fields are those of [`SweepNet`]: `format`, `joints`, the `sweep` it was trained
//! on, and the `person` and `joint` networks, each a list of `layers` with `inputs`,
//! `outputs`, `kernel`, `weight` (`[outputs][inputs][kernel]`, flat) and `bias`.

use std::path::Path;

use activepose_pose::planesweep::SweepNet;

use crate::{FormatError, json};

/// Writes `net` as pretty-printed JSON (every float read back is the float written).
pub fn to_json(net: &SweepNet) -> String {
    serde_json::to_string_pretty(net).expect("a model is plain data")
}

/// Reads and checks the model at `path`.
///
/// # Errors
/// A [`FormatError`] naming the file and the field (a missing field, or layers that do not
/// fit each other or the sweep).
pub fn read(path: &Path) -> Result<SweepNet, FormatError> {
    let name = path.display().to_string();
    parse(&name, &json::read_text(path)?)
}

/// Parses and checks model text; `name` is used in messages.
///
/// # Errors
/// As [`read`].
pub fn parse(name: &str, text: &str) -> Result<SweepNet, FormatError> {
    let net: SweepNet = json::parse(name, text)?;
    net.validate()
        .map_err(|e| FormatError { location: name.to_owned(), message: e.to_string() })?;
    Ok(net)
}

#[cfg(test)]
mod tests {
    use activepose_pose::planesweep::{ConvLayer, ConvStack, SWEEP_NET_FORMAT, SweepConfig};

    use super::*;

    fn net() -> SweepNet {
        let layer = |inputs, outputs| ConvLayer {
            inputs,
            outputs,
            kernel: 3,
            weight: (0..inputs * outputs * 3).map(|i| 0.1 + i as f32 / 7.0).collect(),
            bias: vec![0.3; outputs],
        };
        SweepNet {
            format: SWEEP_NET_FORMAT.into(),
            joints: 2,
            sweep: SweepConfig::default(),
            person: ConvStack { layers: vec![layer(2, 1)] },
            joint: ConvStack { layers: vec![layer(2, 4), layer(4, 2)] },
        }
    }

    #[test]
    fn a_model_reads_back_as_written_and_a_broken_one_is_named() {
        let text = to_json(&net());
        assert_eq!(parse("m.json", &text).unwrap(), net());
        let broken = text.replacen("\"outputs\": 4", "\"outputs\": 3", 1);
        let error = parse("m.json", &broken).unwrap_err().to_string();
        assert!(error.starts_with("m.json: invalid model: joint"), "{error}");
        let missing = text.replacen("\"joints\": 2,", "", 1);
        let error = parse("m.json", &missing).unwrap_err().to_string();
        assert!(error.contains("joints"), "{error}");
    }
}
