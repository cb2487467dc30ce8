//! The burnpack files that hold a network's parameters (`model.bpk`), read and written
//! without burn: every committed checkpoint is in this format, and a network saved here is
//! byte for byte what burn's recorder writes for the same parameters (tested against burn).
//!
//! Layout (all integers little-endian):
//!
//! | bytes | holds |
//! |---|---|
//! | 0..4 | magic `0x4255524E` ("BURN" as a little-endian `u32`) |
//! | 4..6 | format version, 1 |
//! | 6..10 | `m`, the metadata's length in bytes |
//! | 10..10+m | metadata, CBOR: `{ "tensors": { name: { "dtype": "F32", "shape": [..], "data_offsets": [start, end], "param_id": id } } }`, names in byte order |
//! | to the next multiple of 256 | zeros |
//! | the data section | each tensor's values as `f32`, row-major, at `start..end` from the section's start; every `start` a multiple of 256, the gaps zeros, the tensors in the order they were written |
//!
//! Only `F32` tensors are read; optional `metadata` and `scalars` maps are accepted and
//! ignored.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::TrainError;

/// The first four bytes of a burnpack file, as a little-endian `u32` ("BURN").
const MAGIC: u32 = 0x4255_524E;
/// The format version this module reads and writes.
const VERSION: u16 = 1;
/// Bytes before the metadata: magic, version, metadata length.
const HEADER: usize = 10;
/// Every tensor, and the data section, starts at a multiple of this many bytes.
const ALIGNMENT: usize = 256;
/// The deepest CBOR nesting the reader follows (a guard against a crafted file).
const MAX_NESTING: usize = 128;

/// One tensor of a burnpack file.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedTensor {
    /// Its name in the module, dotted (`encoder.0.weight`).
    pub name: String,
    /// Its shape.
    pub shape: Vec<usize>,
    /// The parameter's id, which keys the optimizer's moments.
    pub param_id: Option<u64>,
    /// Its values, row-major.
    pub values: Vec<f32>,
}

/// The CBOR metadata.
#[derive(Debug, Serialize, Deserialize)]
struct Metadata {
    tensors: BTreeMap<String, Descriptor>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    metadata: BTreeMap<String, String>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    scalars: BTreeMap<String, ciborium::Value>,
}

/// One tensor's entry in the metadata (field order as burn writes it).
#[derive(Debug, Serialize, Deserialize)]
struct Descriptor {
    dtype: String,
    shape: Vec<u64>,
    data_offsets: (u64, u64),
    #[serde(default, skip_serializing_if = "Option::is_none")]
    param_id: Option<u64>,
}

/// `offset` rounded up to the next multiple of [`ALIGNMENT`].
fn aligned(offset: usize) -> usize {
    offset.div_ceil(ALIGNMENT) * ALIGNMENT
}

/// A burnpack file of `tensors`, their values in the given order.
///
/// # Errors
/// [`TrainError::Record`] for two tensors of one name or values that do not fill a shape.
pub fn write(tensors: &[PackedTensor]) -> Result<Vec<u8>, TrainError> {
    let mut descriptors = BTreeMap::new();
    let mut end = 0;
    for t in tensors {
        if t.values.len() != t.shape.iter().product::<usize>() {
            return Err(TrainError::Record(format!(
                "model: tensor {} holds {} values for shape {:?}",
                t.name,
                t.values.len(),
                t.shape
            )));
        }
        let start = aligned(end);
        end = start + 4 * t.values.len();
        let descriptor = Descriptor {
            dtype: "F32".into(),
            shape: t.shape.iter().map(|&d| d as u64).collect(),
            data_offsets: (start as u64, end as u64),
            param_id: t.param_id,
        };
        if descriptors.insert(t.name.clone(), descriptor).is_some() {
            return Err(TrainError::Record(format!("model: two tensors are named {}", t.name)));
        }
    }
    let metadata =
        Metadata { tensors: descriptors, metadata: BTreeMap::new(), scalars: BTreeMap::new() };
    let mut cbor = Vec::new();
    ciborium::ser::into_writer(&metadata, &mut cbor)
        .map_err(|e| TrainError::Record(format!("model: metadata: {e}")))?;
    let metadata_len = u32::try_from(cbor.len())
        .map_err(|_| TrainError::Record("model: metadata over 4 GiB".into()))?;
    let data_start = aligned(HEADER + cbor.len());
    let mut out = Vec::with_capacity(data_start + end);
    out.extend(MAGIC.to_le_bytes());
    out.extend(VERSION.to_le_bytes());
    out.extend(metadata_len.to_le_bytes());
    out.extend(cbor);
    out.resize(data_start, 0);
    for t in tensors {
        out.resize(data_start + aligned(out.len() - data_start), 0);
        out.extend(t.values.iter().flat_map(|v| v.to_le_bytes()));
    }
    Ok(out)
}

/// The tensors of a burnpack file, in the order of their data.
///
/// # Errors
/// [`TrainError::Record`] naming what is wrong: not a burnpack file, another version,
/// metadata that is not CBOR of the layout above, a tensor that is not `F32`, or one whose
/// bytes are not in the file or do not fill its shape.
pub fn read(bytes: &[u8]) -> Result<Vec<PackedTensor>, TrainError> {
    let bad = |what: String| TrainError::Record(format!("model: {what}"));
    if bytes.len() < HEADER {
        return Err(bad(format!("{} bytes, shorter than a burnpack header", bytes.len())));
    }
    let word =
        |range: std::ops::Range<usize>| -> [u8; 4] { bytes[range].try_into().expect("four bytes") };
    if u32::from_le_bytes(word(0..4)) != MAGIC {
        return Err(bad("not a burnpack file (no BURN magic)".into()));
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != VERSION {
        return Err(bad(format!("burnpack version {version}; this reads version {VERSION}")));
    }
    let metadata_len = u32::from_le_bytes(word(6..10)) as usize;
    let cbor = bytes
        .get(HEADER..HEADER.saturating_add(metadata_len))
        .ok_or_else(|| bad(format!("metadata of {metadata_len} bytes past the file's end")))?;
    let metadata: Metadata = ciborium::de::from_reader_with_recursion_limit(cbor, MAX_NESTING)
        .map_err(|e| bad(format!("metadata: {e}")))?;
    let data = bytes.get(aligned(HEADER + metadata_len)..).unwrap_or_default();
    let mut tensors: Vec<(u64, PackedTensor)> = Vec::with_capacity(metadata.tensors.len());
    for (name, d) in metadata.tensors {
        if d.dtype != "F32" {
            return Err(bad(format!("tensor {name} is {}; only F32 is read", d.dtype)));
        }
        let (start, end) = d.data_offsets;
        let slice = usize::try_from(start)
            .ok()
            .zip(usize::try_from(end).ok())
            .and_then(|(start, end)| data.get(start..end))
            .ok_or_else(|| {
                bad(format!("tensor {name}'s bytes {start}..{end} are not in the file"))
            })?;
        let shape: Vec<usize> = d.shape.iter().map(|&x| x as usize).collect();
        let count = shape.iter().try_fold(1usize, |n, &x| n.checked_mul(x));
        if count.and_then(|n| n.checked_mul(4)) != Some(slice.len()) {
            return Err(bad(format!(
                "tensor {name}: {} bytes for shape {shape:?} of f32",
                slice.len()
            )));
        }
        let values =
            slice.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().expect("4"))).collect();
        tensors.push((start, PackedTensor { name, shape, param_id: d.param_id, values }));
    }
    tensors.sort_by_key(|(start, _)| *start);
    Ok(tensors.into_iter().map(|(_, t)| t).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tensor(name: &str, shape: &[usize], id: u64) -> PackedTensor {
        let n = shape.iter().product::<usize>();
        let values = (0..n).map(|i| i as f32 * 0.5 - id as f32).collect();
        PackedTensor { name: name.into(), shape: shape.to_vec(), param_id: Some(id), values }
    }

    #[test]
    fn tensors_come_back_in_their_order_with_names_shapes_ids_and_values() {
        let tensors = vec![
            tensor("z.weight", &[3, 70], 1),
            tensor("a.bias", &[5], 2),
            tensor("m", &[2, 1, 3], 3),
        ];
        let bytes = write(&tensors).unwrap();
        assert_eq!(read(&bytes).unwrap(), tensors);
        assert_eq!(&bytes[..4], b"NRUB", "BURN as a little-endian u32");
        // Every tensor starts on a 256-byte boundary of the data section.
        let metadata_len = u32::from_le_bytes(bytes[6..10].try_into().unwrap()) as usize;
        let data_start = aligned(HEADER + metadata_len);
        assert_eq!(bytes.len(), data_start + 1024 + 256 + 24);
        let first = f32::from_le_bytes(bytes[data_start + 4..data_start + 8].try_into().unwrap());
        assert_eq!(first, tensors[0].values[1]);
    }

    #[test]
    fn a_damaged_file_is_refused_with_what_is_wrong() {
        let bytes = write(&[tensor("w", &[4, 4], 1)]).unwrap();
        let message = |b: &[u8]| read(b).unwrap_err().to_string();
        assert!(message(&bytes[..6]).contains("shorter than a burnpack header"));
        assert!(message(b"PK\x03\x04 not a pack").contains("no BURN magic"));
        let mut other_version = bytes.clone();
        other_version[4] = 2;
        assert!(message(&other_version).contains("version 2"));
        assert!(message(&bytes[..bytes.len() - 4]).contains("are not in the file"));
        assert!(message(&bytes[..40]).contains("metadata"));
        let two = [tensor("w", &[2], 1), tensor("w", &[3], 2)];
        assert!(write(&two).unwrap_err().to_string().contains("two tensors are named w"));
        let short = PackedTensor { values: vec![1.0], ..tensor("w", &[2], 1) };
        assert!(write(&[short]).unwrap_err().to_string().contains("1 values for shape [2]"));
    }
}
