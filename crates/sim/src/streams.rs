//! The ChaCha8 streams of the random generators that one seed drives, in one list. Generators
//! seeded alike draw independent numbers only on different streams, so each use takes its own
//! number here. Stream 0, ChaCha8's default, is each component's top-level generator of its
//! seed (an env's stream of episode seeds, a sweep's, a sampled policy's).

/// The crowd's spawn positions (`crowd::Crowd::new`).
pub const CROWD_SPAWN: u64 = 1;
/// The crowd's walking goals (`crowd::Crowd::new`).
pub const CROWD_GOALS: u64 = 2;
/// Where the cameras start an episode (`world::World::reset`).
pub const CAMERA_PLACEMENT: u64 = 3;
/// The detector model's noise, misses and ReID swaps (`world::World::reset`).
pub const DETECTOR: u64 = 4;
/// The executed moves' noise (`motion::Motion::new`).
pub const MOTION: u64 = 5;
/// Message loss and delay (`comms::Comms::new`).
pub const COMMS: u64 = 6;
/// The trainer's action sampling in its rollouts (`activepose_train::rollout`).
pub const ROLLOUT_ACTIONS: u64 = 7;
/// The trainer's minibatch shuffling (`activepose_train::trainer`).
pub const MINIBATCH_SHUFFLE: u64 = 9;
/// `activepose bench ctcr`'s random moves (`activepose_bench::estimators::reward_games`).
pub const REWARD_BENCH_ACTIONS: u64 = 10;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_streams_of_one_program_differ() {
        // What a world draws from one seed, then what a trainer and `bench ctcr` add.
        let world = [CROWD_SPAWN, CROWD_GOALS, CAMERA_PLACEMENT, DETECTOR, MOTION, COMMS];
        let programs = [
            [&world[..], &[ROLLOUT_ACTIONS, MINIBATCH_SHUFFLE]].concat(),
            [&world[..], &[REWARD_BENCH_ACTIONS]].concat(),
        ];
        for streams in &programs {
            for (i, a) in streams.iter().enumerate() {
                assert!(*a != 0, "stream 0 is the top-level generator's");
                assert!(!streams[i + 1..].contains(a), "stream {a} twice");
            }
        }
    }
}
