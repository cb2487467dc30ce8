//! Benchmarks of the per-step core: triangulation and CTCR.
//!
//! Run with `cargo bench -p activepose-bench --bench core`. Each benchmark checks its result
//! before timing it. `activepose bench core --json` reports the same quantities as numbers.

use activepose_pose::ctcr::{TriangulationGame, ctcr};
use activepose_pose::reward::RewardConfig;
use activepose_pose::shapley::{SamplingConfig, ShapleyMethod};
use activepose_pose::synthetic::{SyntheticNoise, ring_scene};
use activepose_pose::triangulation::{NormalBlock, TriangulationConfig, triangulate};
use divan::{Bencher, black_box};

fn main() {
    divan::main();
}

#[divan::bench]
fn solve_block(bencher: Bencher) {
    let scene = ring_scene(5, 4.0, SyntheticNoise::default(), 0);
    let view = |i: usize| {
        let k = scene.keypoints[i][0];
        NormalBlock::from_view(&scene.projections[i], k.uv_px.x.into(), k.uv_px.y.into(), 1.0)
    };
    let block = view(0) + view(1) + view(2);
    assert!(block.solve().is_some());
    bencher.bench(|| black_box(block).solve());
}

#[divan::bench(args = [false, true])]
fn triangulate_14_joints_5_views(bencher: Bencher, ransac: bool) {
    let scene = ring_scene(5, 4.0, SyntheticNoise::default(), 0);
    let views = scene.views();
    let config =
        if ransac { TriangulationConfig::with_ransac() } else { TriangulationConfig::default() };
    assert!(triangulate(&views, &config).unwrap().joints.iter().all(Option::is_some));
    bencher.bench(|| triangulate(black_box(&views), &config).unwrap());
}

#[divan::bench(args = [5])]
fn ctcr_exact(bencher: Bencher, cameras: usize) {
    let scene = ring_scene(cameras, 4.0, SyntheticNoise::default(), 0);
    let views = scene.views();
    let config = TriangulationConfig::default();
    let reward = RewardConfig::default();
    let mut game = TriangulationGame::new(&views, &scene.truth, &config, &reward).unwrap();
    let result = ctcr(&mut game, &ShapleyMethod::Exact).unwrap();
    assert!((result.shapley.iter().sum::<f64>() - result.team_reward).abs() < 1e-9);
    bencher.bench_local(|| {
        game.load(black_box(&views), &scene.truth, &config).unwrap();
        ctcr(&mut game, &ShapleyMethod::Exact).unwrap()
    });
}

#[divan::bench(args = [16, 24])]
fn ctcr_sampled_one_order(bencher: Bencher, cameras: usize) {
    let scene = ring_scene(cameras, 5.0, SyntheticNoise::default(), 0);
    let views = scene.views();
    let config = TriangulationConfig::default();
    let mut game =
        TriangulationGame::new(&views, &scene.truth, &config, &RewardConfig::default()).unwrap();
    let method = ShapleyMethod::Sampled(SamplingConfig::default());
    assert!(ctcr(&mut game, &method).unwrap().ctcr.iter().all(|c| c.is_finite()));
    bencher.bench_local(|| {
        game.load(black_box(&views), &scene.truth, &config).unwrap();
        ctcr(&mut game, &method).unwrap()
    });
}
