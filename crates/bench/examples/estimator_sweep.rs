//! Scores a chosen list of Shapley estimators against the exact CTCR on the world's reward
//! games (`bench::estimators`), one team size at a time: the quick loop behind
//! `activepose bench ctcr` for trying estimators.
//!
//! Run: `cargo run --release -p activepose-bench --example estimator_sweep CAMERAS [GAMES] [SEED]
//! [FILTER]` (defaults 50 games, seed 0: `bench ctcr`'s games; FILTER, or `!FILTER`, keeps the
//! estimators whose name holds it, or does not).

use std::sync::Arc;

use activepose_bench::estimators::{
    Estimator, GameSource, hybrid, kernel, measure, reference_ctcr, reward_games, stratified,
};
use activepose_pose::ctcr::ctcr;
use activepose_pose::shapley::ShapleyMethod;
use activepose_sim::scene::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let cameras: usize = args.next().map_or(Ok(16), |a| a.parse())?;
    let games: usize = args.next().map_or(Ok(50), |a| a.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |a| a.parse())?;
    let filter = args.next().unwrap_or_default();
    let scene = Arc::new(Scene::builtin("blank")?);
    let source = GameSource { cameras, games, seed, ..GameSource::default() };
    let mut games = reward_games(&scene, &source)?;
    let reference = reference_ctcr(&mut games, 256)?;
    println!(
        "{cameras} cameras: {} games (seed {seed}), reference {} ({:.0} us a game, own error {:.3} %)",
        games.len(),
        reference.method,
        reference.us_per_game,
        100.0 * reference.relative_rmse
    );
    // Stratified (antithetic) at several budgets, each joint's game computed exactly when at
    // most `max_exact` views see the joint (0: every joint sampled).
    let mut estimators = Vec::new();
    for max_exact in [0, 11, 12, 13, 14] {
        let smallest = if max_exact == 0 { 2 } else { 3 };
        for exact_below in smallest..=4 {
            for orders in [2, 4, 8, 16] {
                estimators.push(if max_exact == 0 {
                    stratified(exact_below, orders, true)
                } else {
                    hybrid(exact_below, orders, max_exact)
                });
            }
        }
    }
    // KernelSHAP with paired sampling (the matrix summed from the samples), every joint game
    // estimated or those of at most 12 views exact.
    for exact_views in [0, 12] {
        for pairs in [64, 128, 256, 512] {
            estimators.push(kernel(pairs, exact_views));
        }
    }
    let exact = Estimator {
        name: "exact".into(),
        family: "exact".into(),
        orders: 0,
        method: ShapleyMethod::Exact,
    };
    // Wall times are useless beside other work on the same cores, so the time per step here
    // is the thread's own CPU time (/proc/thread-self/schedstat) over all games, divided by
    // the games: a mean, not `bench ctcr`'s median of wall times.
    // The relative RMSE is `measure`'s (each game its own seed).
    let timed = |games: &mut [_], estimator: &Estimator| -> Result<_, Box<dyn std::error::Error>> {
        let mut m = measure(games, &reference, estimator, 1)?;
        // The clock ticks coarsely (4 ms here), so the games are run over and over for at
        // least 200 ms of CPU time, three times; the least of the three is kept.
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let started = cpu_ns()?;
            let mut steps = 0usize;
            while steps == 0 || cpu_ns()? - started < 200_000_000 {
                for (k, game) in games.iter_mut().enumerate() {
                    let method = estimator.method.reseeded(k as u64 + 1);
                    std::hint::black_box(ctcr(game, &method)?);
                }
                steps += games.len();
            }
            best = best.min((cpu_ns()? - started) as f64 / 1e3 / steps as f64);
        }
        m.us_per_step = best;
        Ok(m)
    };
    // Times are also given as a fraction of the stratified estimator's with pairs and triples
    // exact and 4 antithetic orders (bench ctcr's "about 1 ms at 16 cameras"), timed the same
    // way in the same run.
    let baseline = stratified(3, 4, true);
    let baseline_us = timed(&mut games, &baseline)?.us_per_step;
    println!("{}: {baseline_us:.1} us per step (CPU time, mean)", baseline.name);
    if cameras <= activepose_bench::estimators::EXACT_REFERENCE_MAX_CAMERAS {
        estimators.push(exact);
    }
    println!("| estimator | us per step | / baseline | relative RMSE |");
    println!("|---|---:|---:|---:|");
    // FILTER keeps the estimators whose name holds it; `!FILTER` those whose name does not.
    let keep = |name: &str| match filter.strip_prefix('!') {
        Some(excluded) => !name.contains(excluded),
        None => name.contains(&filter),
    };
    for estimator in estimators.iter().filter(|e| keep(&e.name)) {
        let m = timed(&mut games, estimator)?;
        println!(
            "| {} | {:.1} | {:.3} | {:.2} % |",
            m.name,
            m.us_per_step,
            m.us_per_step / baseline_us,
            100.0 * m.relative_rmse
        );
    }
    Ok(())
}

/// This thread's time on a CPU so far, nanoseconds.
fn cpu_ns() -> Result<u64, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat")?;
    let first = text.split_whitespace().next().ok_or("empty schedstat")?;
    Ok(first.parse()?)
}
