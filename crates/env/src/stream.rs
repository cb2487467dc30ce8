//! The position of a ChaCha8 random stream, as plain data for checkpoints.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::EnvError;

/// Where a [`ChaCha8Rng`] stands: its seed, stream number and word position, so a restored
/// generator continues with the same numbers.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamState {
    /// Seed bytes.
    pub seed: [u8; 32],
    /// Stream number.
    pub stream: u64,
    /// Word position, as a decimal string (a `u128`, which JSON numbers cannot hold).
    pub word_pos: String,
}

impl StreamState {
    /// The position of `rng`.
    pub fn of(rng: &ChaCha8Rng) -> Self {
        Self {
            seed: rng.get_seed(),
            stream: rng.get_stream(),
            word_pos: rng.get_word_pos().to_string(),
        }
    }

    /// A generator at this position.
    ///
    /// # Errors
    /// A word position that is not a decimal `u128` (`what` names the field in the message).
    pub fn generator(&self, what: &str) -> Result<ChaCha8Rng, EnvError> {
        let word_pos: u128 = self.word_pos.parse().map_err(|_| {
            EnvError::Sim(activepose_sim::SimError::InvalidField {
                source_name: "snapshot".into(),
                field: format!("{what}.word_pos"),
                value: self.word_pos.clone(),
                allowed: "a decimal u128".into(),
            })
        })?;
        let mut rng = <ChaCha8Rng as rand::SeedableRng>::from_seed(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(word_pos);
        Ok(rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn a_restored_stream_continues_with_the_same_numbers() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        rng.set_stream(5);
        let _: [u64; 7] = std::array::from_fn(|_| rng.random());
        let state = StreamState::of(&rng);
        let mut back = state.generator("x").unwrap();
        let a: Vec<u64> = (0..5).map(|_| rng.random()).collect();
        let b: Vec<u64> = (0..5).map(|_| back.random()).collect();
        assert_eq!(a, b);
        let bad = StreamState { word_pos: "x".into(), ..state };
        assert!(bad.generator("sampler").unwrap_err().to_string().contains("sampler.word_pos"));
    }
}
