//! What the cameras tell each other: each broadcasts its pose and detections every step; with
//! the options of the paper's limitations, messages can be lost or arrive late. Each agent
//! then triangulates from what it received (its own detections always arrive at once).
//! Default: lossless and immediate.

use std::collections::VecDeque;
use std::sync::Arc;

use activepose_geometry::ProjectionMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::perception::Detection;

/// Message settings.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommsConfig {
    /// Probability that one camera's message to one teammate is lost, per step.
    pub loss_probability: f32,
    /// Steps a teammate's message takes to arrive.
    pub delay_steps: usize,
}

impl CommsConfig {
    /// Whether every message arrives at once (the default).
    pub fn is_perfect(&self) -> bool {
        self.loss_probability == 0.0 && self.delay_steps == 0
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] naming the first bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        let fail = |field: &str, value: String, allowed: &str| {
            SimError::invalid_field("comms config", field, value, allowed)
        };
        if !(0.0..=1.0).contains(&self.loss_probability) {
            return Err(fail("loss_probability", self.loss_probability.to_string(), "[0, 1]"));
        }
        if self.delay_steps > 50 {
            return Err(fail("delay_steps", self.delay_steps.to_string(), "0..=50"));
        }
        Ok(())
    }
}

/// One camera's message: where it was and what it detected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Message {
    /// The sender's projection matrix when it detected.
    pub projection: ProjectionMatrix,
    /// What it detected.
    pub detections: Vec<Detection>,
}

/// What one agent holds, as parallel lists: each camera's projection matrix and detections
/// (a zero matrix and no detections where the message did not arrive).
pub fn received(messages: &[Option<Message>]) -> (Vec<ProjectionMatrix>, Vec<Vec<Detection>>) {
    messages
        .iter()
        .map(|m| {
            m.as_ref().map_or(([[0.0; 4]; 3], Vec::new()), |m| (m.projection, m.detections.clone()))
        })
        .unzip()
}

/// The message channel of a team.
#[derive(Debug, Clone)]
pub struct Comms {
    config: CommsConfig,
    /// Past broadcasts, oldest first; at most `delay_steps + 1`.
    history: VecDeque<Arc<Vec<Message>>>,
    rng: ChaCha8Rng,
}

impl Comms {
    /// A channel with its own random stream from `seed`.
    pub fn new(config: CommsConfig, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(crate::streams::COMMS);
        Self { config, history: VecDeque::new(), rng }
    }

    /// Sends this step's broadcast and returns, per agent and per camera, the message it holds
    /// now (`None`: lost, or not arrived yet).
    pub fn deliver(&mut self, broadcast: Vec<Message>) -> Vec<Vec<Option<Message>>> {
        let broadcast = Arc::new(broadcast);
        self.history.push_back(broadcast.clone());
        while self.history.len() > self.config.delay_steps + 1 {
            self.history.pop_front();
        }
        let delayed =
            (self.history.len() > self.config.delay_steps).then(|| self.history[0].clone());
        let n = broadcast.len();
        (0..n)
            .map(|agent| {
                (0..n)
                    .map(|camera| {
                        if camera == agent {
                            return Some(broadcast[camera].clone());
                        }
                        let lost = self.rng.random::<f32>() < self.config.loss_probability;
                        delayed.as_ref().filter(|_| !lost).map(|d| d[camera].clone())
                    })
                    .collect()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(tag: f64) -> Message {
        Message { projection: [[tag; 4]; 3], detections: Vec::new() }
    }

    #[test]
    fn own_messages_arrive_others_are_delayed_or_lost() {
        let mut comms = Comms::new(CommsConfig { loss_probability: 0.0, delay_steps: 1 }, 0);
        let first = comms.deliver(vec![message(1.0), message(2.0)]);
        assert_eq!(first[0][0], Some(message(1.0)), "own message at once");
        assert_eq!(first[0][1], None, "the teammate's is still on its way");
        let second = comms.deliver(vec![message(3.0), message(4.0)]);
        assert_eq!(second[0][1], Some(message(2.0)), "last step's message arrives");
        assert_eq!(second[1][1], Some(message(4.0)));
        let mut lossy = Comms::new(CommsConfig { loss_probability: 0.5, delay_steps: 0 }, 1);
        let received: usize = (0..400)
            .map(|_| lossy.deliver(vec![message(0.0), message(0.0)])[0][1].is_some() as usize)
            .sum();
        assert!((150..250).contains(&received), "about half arrive: {received}");
        assert!(CommsConfig { loss_probability: 1.5, delay_steps: 0 }.validate().is_err());
    }
}
