//! How much the marginal contributions of the team reward spread in each stratum (coalition
//! size) of the world's own 16-camera reward games: the evidence behind which strata the
//! stratified Shapley estimator computes exactly and which it samples (docs/benchmarks.md).
//!
//! For every game, player `i` and stratum `k`, the variance of `r(S + i) - r(S)` over all the
//! `k`-subsets `S` of the others (every one of the 2^16 coalitions is valued), averaged over
//! players and games.
//!
//! Run: `cargo run --release -p activepose-bench --example strata_spread [GAMES] [SEED]`
//! (defaults 10 and 100: seeds apart from `bench ctcr`'s 0).

use std::sync::Arc;

use activepose_bench::estimators::{GameSource, reward_games};
use activepose_pose::ViewSet;
use activepose_pose::shapley::CoalitionGame;
use activepose_sim::scene::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let games: usize = args.next().map_or(Ok(10), |a| a.parse())?;
    let seed: u64 = args.next().map_or(Ok(100), |a| a.parse())?;
    let cameras = 16;
    let scene = Arc::new(Scene::builtin("blank")?);
    let source = GameSource { cameras, games, seed, ..GameSource::default() };
    let mut variance_by_stratum = vec![0.0; cameras];
    let mut values = Vec::new();
    for game in &mut reward_games(&scene, &source)? {
        game.all_values(&mut values);
        for (k, total) in variance_by_stratum.iter_mut().enumerate() {
            for i in 0..cameras {
                let (mut sum, mut sum_squares, mut count) = (0.0, 0.0, 0.0);
                for bits in 0..1u64 << cameras {
                    let others = ViewSet(bits);
                    if others.contains(i) || others.len() != k {
                        continue;
                    }
                    let marginal = values[(bits | 1 << i) as usize] - values[bits as usize];
                    sum += marginal;
                    sum_squares += marginal * marginal;
                    count += 1.0;
                }
                let mean = sum / count;
                *total += (sum_squares / count - mean * mean) / (cameras * games) as f64;
            }
        }
    }
    println!(
        "{cameras} cameras, 7 people, blank, {games} reward games of random flight (seed {seed})"
    );
    println!("| stratum k (others in the coalition) | variance of the marginal contribution |");
    println!("|---:|---:|");
    for (k, variance) in variance_by_stratum.iter().enumerate() {
        println!("| {k} | {variance:.2e} |");
    }
    Ok(())
}
