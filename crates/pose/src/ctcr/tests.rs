use super::*;
use crate::shapley::{SamplingConfig, exact_shapley};
use crate::synthetic::{SyntheticNoise, ring_scene};
use crate::triangulation::{Keypoint, Weighting, triangulate};
use proptest::prelude::*;

fn game_of(scene: &crate::synthetic::SyntheticScene) -> TriangulationGame {
    scene.game().unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// The game's whole-team triangulation is `triangulate`'s, and the whole team's value
    /// (from the points solved once) is what growing the team one camera at a time gives,
    /// bit for bit.
    #[test]
    fn the_whole_team_is_solved_once_with_the_same_numbers(
        seed in 0u64..1000,
        cameras in 1usize..7,
        weighting in prop_oneof![Just(Weighting::Uniform), Just(Weighting::Confidence)],
    ) {
        let noise = SyntheticNoise { pixel_sigma: 3.0, dropout: 0.3, outlier_rate: 0.1, outlier_px: 40.0 };
        let scene = ring_scene(cameras, 4.0, noise, seed);
        let config = TriangulationConfig { weighting, ..TriangulationConfig::default() };
        let views = scene.views();
        let mut game = TriangulationGame::new(&views, &scene.truth, &config, &RewardConfig::default()).unwrap();
        let bits = |t: &Triangulation| -> Vec<Option<([u32; 3], u32)>> {
            t.joints
                .iter()
                .map(|j| j.map(|j| (j.position.to_array().map(f32::to_bits), j.reprojection_error_px.to_bits())))
                .collect()
        };
        let direct = triangulate(&views, &config).unwrap();
        prop_assert_eq!(bits(&game.team_triangulation(&views)), bits(&direct));
        let whole = game.value(ViewSet::all(cameras));
        let mut grown = vec![0.0; cameras];
        let order: Vec<usize> = (0..cameras).collect();
        game.growing_values(ViewSet::EMPTY, &order, &mut grown);
        prop_assert_eq!(whole.to_bits(), grown[cameras - 1].to_bits());
        // A new load forgets the old team.
        let other = ring_scene(cameras, 4.0, noise, seed + 1);
        game.load(&other.views(), &other.truth, &config).unwrap();
        prop_assert_eq!(bits(&game.team_triangulation(&other.views())), bits(&triangulate(&other.views(), &config).unwrap()));
    }

    #[test]
    fn every_subset_matches_a_direct_triangulation(seed in 0u64..1000, cameras in 2usize..7) {
        let scene = ring_scene(cameras, 4.0, SyntheticNoise::default(), seed);
        let mut game = game_of(&scene);
        let mut table = Vec::new();
        game.all_values(&mut table);
        let all_views = scene.views();
        for bits in 0..1u64 << cameras {
            let subset = ViewSet(bits);
            let views: Vec<_> = subset.iter().map(|i| all_views[i]).collect();
            // The reward's subset fits keep a point behind a camera (its error saturates the
            // Geman-McClure term, within 1e-3 of a lost joint's value): so does this DLT.
            let dlt = TriangulationConfig { reject_behind_cameras: false, ..TriangulationConfig::default() };
            let direct = triangulate(&views, &dlt).unwrap();
            let errors: Vec<Option<f64>> = direct
                .positions()
                .iter()
                .zip(&scene.truth)
                .map(|(p, t)| p.map(|p| 1000.0 * f64::from(p.distance(*t))))
                .collect();
            let expected = RewardConfig::default().team_reward(subset.len(), &errors);
            prop_assert!((table[bits as usize] - expected).abs() < 1e-4, "subset {bits:b}");
            prop_assert!((game.value(subset) - table[bits as usize]).abs() < 1e-12);
        }
        let mut grown = vec![0.0; cameras - 1];
        let order: Vec<usize> = (1..cameras).rev().collect();
        game.growing_values(ViewSet::single(0), &order, &mut grown);
        let mut coalition = ViewSet::single(0);
        for (k, player) in order.iter().enumerate() {
            coalition = coalition.with(*player);
            prop_assert!((grown[k] - table[coalition.0 as usize]).abs() < 1e-9);
        }
    }

    #[test]
    fn ctcr_is_efficient_and_follows_the_cameras(seed in 0u64..1000, cameras in 2usize..8) {
        let scene = ring_scene(cameras, 4.0, SyntheticNoise::default(), seed);
        let result = ctcr(&mut game_of(&scene), &ShapleyMethod::Exact).unwrap();
        let sum: f64 = result.shapley.iter().sum();
        prop_assert!((sum - result.team_reward).abs() < 1e-9, "phi sum {sum} vs r(N) {}", result.team_reward);
        for (c, phi) in result.ctcr.iter().zip(&result.shapley) {
            prop_assert!((c - cameras as f64 * phi).abs() < 1e-12);
        }
        // Relabelling the cameras relabels their CTCR.
        let mut reversed = scene.clone();
        reversed.projections.reverse();
        reversed.keypoints.reverse();
        let flipped = ctcr(&mut game_of(&reversed), &ShapleyMethod::Exact).unwrap();
        for i in 0..cameras {
            prop_assert!((flipped.ctcr[cameras - 1 - i] - result.ctcr[i]).abs() < 1e-6);
        }
    }
}

#[test]
fn two_cameras_both_get_the_team_reward() {
    let noise = SyntheticNoise { dropout: 0.0, ..SyntheticNoise::default() };
    let scene = ring_scene(2, 4.0, noise, 5);
    let result = ctcr(&mut game_of(&scene), &ShapleyMethod::Exact).unwrap();
    assert!(result.team_reward > 0.0);
    for c in &result.ctcr {
        assert!((c - result.team_reward).abs() < 1e-12);
    }
}

#[test]
fn symmetric_cameras_get_equal_ctcr() {
    // Two copies of the same camera and detections are interchangeable players.
    let mut scene = ring_scene(3, 4.0, SyntheticNoise::default(), 11);
    scene.projections[2] = scene.projections[1];
    scene.keypoints[2] = scene.keypoints[1].clone();
    let result = ctcr(&mut game_of(&scene), &ShapleyMethod::Exact).unwrap();
    assert!((result.ctcr[1] - result.ctcr[2]).abs() < 1e-12);
}

#[test]
fn a_blind_camera_earns_least() {
    let mut scene = ring_scene(4, 4.0, SyntheticNoise::default(), 2);
    scene.keypoints[3] = vec![Keypoint::MISSING; 14];
    let result = ctcr(&mut game_of(&scene), &ShapleyMethod::Exact).unwrap();
    let best_other = result.ctcr[..3].iter().copied().fold(f64::INFINITY, f64::min);
    assert!(result.ctcr[3] < 0.0, "pairing with a blind camera loses every joint");
    assert!(result.ctcr[3] < best_other);
}

#[test]
fn sampled_ctcr_approaches_exact_on_a_big_team() {
    let scene = ring_scene(12, 4.0, SyntheticNoise::default(), 4);
    let mut game = game_of(&scene);
    let exact = exact_shapley(&mut game, 12).unwrap();
    let scale = exact.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let error = |orders: usize, game: &mut TriangulationGame| {
        let config =
            SamplingConfig { min_orders: orders, max_orders: orders, tolerance: 0.0, seed: 17 };
        let sampled = ctcr(game, &ShapleyMethod::Sampled(config)).unwrap();
        let error =
            sampled.shapley.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
                / scale;
        (error, sampled)
    };
    let (one, _) = error(1, &mut game);
    let (many, estimate) = error(64, &mut game);
    assert!(many < one / 3.0 && many < 0.06, "64 orders: {many}, one: {one}");
    // The reported standard errors cover the actual errors.
    let se = estimate.standard_error.unwrap();
    for i in 0..12 {
        assert!((estimate.shapley[i] - exact[i]).abs() < 4.0 * se[i], "camera {i}");
    }
}

#[test]
fn per_joint_decomposition_is_exact() {
    // 13 cameras: joint games past 12 players (the fused exact path).
    for cameras in [2, 5, 9, 13] {
        let scene = ring_scene(cameras, 4.0, SyntheticNoise::default(), cameras as u64);
        let mut game = game_of(&scene);
        let whole_team = exact_shapley(&mut game, 13).unwrap();
        let per_joint = game.shapley(&ShapleyMethod::Exact).unwrap();
        for (a, b) in whole_team.iter().zip(&per_joint.values) {
            assert!((a - b).abs() < 1e-12, "{cameras} cameras: {a} vs {b}");
        }
    }
}

#[test]
fn bad_game_input_is_an_error() {
    let scene = ring_scene(3, 4.0, SyntheticNoise::default(), 0);
    let mut truth = scene.truth;
    truth[4].y = f32::NAN;
    assert!(matches!(
        TriangulationGame::new(
            &scene.views(),
            &truth,
            &TriangulationConfig::default(),
            &RewardConfig::default()
        ),
        Err(PoseError::NonFinite { .. })
    ));
    let ransac = TriangulationConfig::with_ransac();
    assert!(matches!(
        TriangulationGame::new(&scene.views(), &scene.truth, &ransac, &RewardConfig::default()),
        Err(PoseError::Unsupported { .. })
    ));
    assert!(matches!(
        TriangulationGame::new(
            &scene.views(),
            &scene.truth[..3],
            &TriangulationConfig::default(),
            &RewardConfig::default()
        ),
        Err(PoseError::JointCountMismatch { .. })
    ));
}

#[test]
fn sampled_ctcr_is_bit_identical_for_a_seed() {
    let scene = ring_scene(14, 4.0, SyntheticNoise::default(), 8);
    let run = |seed: u64| {
        let sampling = SamplingConfig { min_orders: 2, max_orders: 2, tolerance: 0.0, seed };
        let result = ctcr(&mut game_of(&scene), &ShapleyMethod::Sampled(sampling)).unwrap();
        result.ctcr.iter().map(|c| c.to_bits()).collect::<Vec<_>>()
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn stratified_ctcr_is_exact_on_small_joint_games_and_unbiased_and_efficient_on_large_ones() {
    use crate::shapley::stratified::StratifiedConfig;
    let scene = ring_scene(8, 4.0, SyntheticNoise::default(), 2);
    let exact = ctcr(&mut game_of(&scene), &ShapleyMethod::Exact).unwrap();
    let small = ctcr(&mut game_of(&scene), &ShapleyMethod::Stratified(StratifiedConfig::default()))
        .unwrap();
    assert_eq!(small.shapley, exact.shapley, "8 views: every joint game is exact");
    let scene = ring_scene(11, 4.0, SyntheticNoise::default(), 4);
    let mut game = game_of(&scene);
    let exact = ctcr(&mut game, &ShapleyMethod::Exact).unwrap();
    let runs = 200;
    let mut sum = [0.0; 11];
    let mut sum_squares = [0.0; 11];
    for seed in 0..runs {
        let config = StratifiedConfig {
            max_exact_players: 0,
            orders: 1,
            seed,
            ..StratifiedConfig::default()
        };
        let estimate = ctcr(&mut game, &ShapleyMethod::Stratified(config)).unwrap();
        let total: f64 = estimate.shapley.iter().sum();
        assert!((total - exact.team_reward).abs() < 1e-9, "efficient: {total}");
        for (i, v) in estimate.shapley.iter().enumerate() {
            sum[i] += v;
            sum_squares[i] += v * v;
        }
    }
    for i in 0..11 {
        let mean = sum[i] / runs as f64;
        let variance =
            (sum_squares[i] / runs as f64 - mean * mean) * runs as f64 / (runs - 1) as f64;
        let standard_error = (variance.max(0.0) / runs as f64).sqrt();
        let x = exact.shapley[i];
        assert!(
            (mean - x).abs() <= 4.5 * standard_error,
            "view {i}: mean {mean} against exact {x} (standard error {standard_error})"
        );
    }
}
