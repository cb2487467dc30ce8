//! A golden digest of CTCR's estimators on fixed reward games: it changes whenever anything
//! alters the bits of the DLT, the reward or a Shapley estimator (exact, permutation sampling,
//! stratified with and without antithetic orders, the per-joint hybrid), which must then be
//! a deliberate change. Regenerate with `GOLDEN_PRINT=1 cargo test -p activepose-pose --test
//! golden -- --nocapture` and paste the printed value. It holds on one machine kind.

use activepose_pose::ctcr::{TriangulationGame, ctcr};
use activepose_pose::reward::RewardConfig;
use activepose_pose::shapley::stratified::StratifiedConfig;
use activepose_pose::shapley::{SamplingConfig, ShapleyMethod};
use activepose_pose::synthetic::{SyntheticNoise, ring_scene};
use activepose_pose::triangulation::TriangulationConfig;

const GOLDEN: u64 = 0x8f7f_a323_c53d_0fc7;

/// FNV-1a over 64-bit words.
fn fnv(words: impl IntoIterator<Item = u64>) -> u64 {
    words
        .into_iter()
        .fold(0xcbf2_9ce4_8422_2325, |hash, word| (hash ^ word).wrapping_mul(0x0000_0100_0000_01b3))
}

#[test]
fn golden_estimates_digest() {
    let noise =
        SyntheticNoise { pixel_sigma: 3.0, dropout: 0.2, outlier_rate: 0.1, outlier_px: 40.0 };
    let sampled = |tolerance: f64| {
        ShapleyMethod::Sampled(SamplingConfig { min_orders: 2, max_orders: 12, tolerance, seed: 5 })
    };
    let stratified = |exact_below: usize, antithetic: bool, max_exact_players: usize| {
        ShapleyMethod::Stratified(StratifiedConfig {
            max_exact_players,
            exact_below,
            orders: 6,
            antithetic,
            seed: 9,
        })
    };
    let methods = [
        ShapleyMethod::Exact,
        sampled(0.0),
        sampled(0.01),
        stratified(2, false, 0),
        stratified(3, true, 0),
        stratified(4, true, 0),
        stratified(3, true, 7),
        ShapleyMethod::default(),
    ];
    let mut words = Vec::new();
    for (cameras, seed) in [(5, 1), (8, 2), (10, 3)] {
        let scene = ring_scene(cameras, 4.0, noise, seed);
        let mut game = TriangulationGame::new(
            &scene.views(),
            &scene.truth,
            &TriangulationConfig::default(),
            &RewardConfig::default(),
        )
        .unwrap();
        for method in &methods {
            let result = ctcr(&mut game, method).unwrap();
            words.push(result.team_reward.to_bits());
            words.push(result.orders as u64);
            words.extend(result.shapley.iter().map(|v| v.to_bits()));
            words.extend(result.ctcr.iter().map(|v| v.to_bits()));
            words.extend(result.standard_error.iter().flatten().map(|v| v.to_bits()));
        }
    }
    let digest = fnv(words);
    if std::env::var_os("GOLDEN_PRINT").is_some() {
        println!("golden digest: {digest:#018x}");
    }
    assert_eq!(
        digest, GOLDEN,
        "CTCR's bits changed; if on purpose, regenerate (see the module docs)"
    );
}
