//! Observation and action spaces, as in Gymnasium.

use serde::{Deserialize, Serialize};

/// A space of values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Space {
    /// A vector of `f32` in `[low, high]` per element.
    Box {
        /// Lower bound per element.
        low: Vec<f32>,
        /// Upper bound per element.
        high: Vec<f32>,
    },
    /// One discrete choice per component, `0..nvec[k]`.
    MultiDiscrete {
        /// Number of choices per component.
        nvec: Vec<usize>,
    },
}

impl Space {
    /// Number of elements (Box) or components (MultiDiscrete).
    pub fn len(&self) -> usize {
        match self {
            Space::Box { low, .. } => low.len(),
            Space::MultiDiscrete { nvec } => nvec.len(),
        }
    }

    /// Whether the space has no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether `x` lies in a Box space (always false for other spaces).
    pub fn contains_f32(&self, x: &[f32]) -> bool {
        match self {
            Space::Box { low, high } => {
                x.len() == low.len()
                    && x.iter()
                        .zip(low)
                        .zip(high)
                        .all(|((v, lo), hi)| v.is_finite() && v >= lo && v <= hi)
            }
            Space::MultiDiscrete { .. } => false,
        }
    }
}
