use super::*;
use proptest::prelude::*;

/// A game given by its table of `2^n` values.
#[derive(Debug, Clone)]
struct TableGame {
    n: usize,
    values: Vec<f64>,
}

impl CoalitionGame for TableGame {
    fn players(&self) -> usize {
        self.n
    }
    fn value(&mut self, coalition: ViewSet) -> f64 {
        self.values[coalition.0 as usize]
    }
}

fn table_game(n: usize) -> impl Strategy<Value = TableGame> {
    prop::collection::vec(-1.0f64..1.0, 1 << n).prop_map(move |mut values| {
        values[0] = 0.0;
        TableGame { n, values }
    })
}

/// The definition read literally: the mean marginal contribution over all `n!` orders.
fn brute_force_shapley(game: &mut TableGame) -> Vec<f64> {
    fn permutations(items: Vec<usize>) -> Vec<Vec<usize>> {
        if items.len() <= 1 {
            return vec![items];
        }
        (0..items.len())
            .flat_map(|k| {
                let mut rest = items.clone();
                let first = rest.remove(k);
                permutations(rest).into_iter().map(move |mut p| {
                    p.insert(0, first);
                    p
                })
            })
            .collect()
    }
    let n = game.n;
    let orders = permutations((0..n).collect());
    let mut phi = vec![0.0; n];
    for order in &orders {
        let mut coalition = ViewSet::EMPTY;
        for &player in order {
            let before = game.value(coalition);
            coalition = coalition.with(player);
            phi[player] += game.value(coalition) - before;
        }
    }
    phi.iter().map(|p| p / orders.len() as f64).collect()
}

proptest! {
    #[test]
    fn exact_matches_the_definition_and_is_efficient(mut game in (1usize..=5).prop_flat_map(table_game)) {
        let phi = exact_shapley(&mut game, 12).unwrap();
        let reference = brute_force_shapley(&mut game);
        for (a, b) in phi.iter().zip(&reference) {
            prop_assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        let grand = game.values[(1 << game.n) - 1];
        prop_assert!((phi.iter().sum::<f64>() - grand).abs() < 1e-12, "efficiency");
    }

    #[test]
    fn small_games_are_exact_even_when_sampled(mut game in (1usize..=3).prop_flat_map(table_game)) {
        let exact = exact_shapley(&mut game, 12).unwrap();
        let sampled = sampled_shapley(&mut game, &SamplingConfig::default()).unwrap();
        for (a, b) in exact.iter().zip(&sampled.values) {
            prop_assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn symmetric_players_get_equal_values(base in prop::collection::vec(0.0f64..1.0, 6)) {
        // v depends on the coalition only through (has 0 or 1 as a count, the rest): 0 and 1
        // are interchangeable.
        let n = 5;
        let values = (0..1u64 << n)
            .map(|s| {
                let pair = ((s & 1) + (s >> 1 & 1)) as usize;
                let others = (s >> 2).count_ones() as usize;
                base[pair] * base[others + 2] + base[pair + others]
            })
            .collect();
        let mut game = TableGame { n, values };
        let phi = exact_shapley(&mut game, 12).unwrap();
        prop_assert!((phi[0] - phi[1]).abs() < 1e-12);
    }

    #[test]
    fn null_players_get_zero(game in table_game(4)) {
        // Extend to 5 players where player 4 never changes the value.
        let n = 5;
        let values = (0..1usize << n).map(|s| game.values[s & 0b1111]).collect();
        let phi = exact_shapley(&mut TableGame { n, values }, 12).unwrap();
        prop_assert!(phi[4].abs() < 1e-12);
        let sampled = sampled_shapley(&mut TableGame { n, values: (0..1usize << n).map(|s| game.values[s & 0b1111]).collect() }, &SamplingConfig::default()).unwrap();
        prop_assert!(sampled.values[4].abs() < 1e-12, "a null player's marginals are all zero");
    }
}

#[test]
fn sampling_is_unbiased_and_converges() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = 7;
    let mut values: Vec<f64> =
        (0..1 << n).map(|_| rand::RngExt::random_range(&mut rng, -1.0..1.0)).collect();
    values[0] = 0.0;
    let mut game = TableGame { n, values };
    let exact = exact_shapley(&mut game, 12).unwrap();
    let error_with = |orders: usize, seed: u64, game: &mut TableGame| {
        let config =
            SamplingConfig { min_orders: orders, max_orders: orders, tolerance: 0.0, seed };
        let estimate = sampled_shapley(game, &config).unwrap();
        estimate.values.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
    };
    // Unbiased: the mean of many one-order estimates approaches the exact value.
    let runs = 400;
    let mut mean = vec![0.0; n];
    for seed in 0..runs {
        let config = SamplingConfig { seed, ..SamplingConfig::default() };
        let estimate = sampled_shapley(&mut game, &config).unwrap();
        for (m, v) in mean.iter_mut().zip(&estimate.values) {
            *m += v / runs as f64;
        }
    }
    let bias = mean.iter().zip(&exact).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    let single = error_with(1, 0, &mut game);
    assert!(bias < single / 5.0, "bias {bias} vs one-order error {single}");
    // More orders, smaller error; the standard error covers it.
    let many = error_with(256, 1, &mut game);
    assert!(many < error_with(4, 1, &mut game), "error must shrink with the budget");
    let config = SamplingConfig { min_orders: 256, max_orders: 256, tolerance: 0.0, seed: 1 };
    let estimate = sampled_shapley(&mut game, &config).unwrap();
    let se = estimate.standard_error.unwrap();
    for i in 0..n {
        assert!((estimate.values[i] - exact[i]).abs() < 5.0 * se[i] + 1e-12, "player {i}");
    }
}

#[test]
fn tolerance_stops_early() {
    let n = 6;
    let values =
        (0..1u64 << n).map(|s| (s.count_ones() as f64).sqrt() + (s % 3) as f64 * 0.01).collect();
    let mut game = TableGame { n, values };
    let config = SamplingConfig { min_orders: 2, max_orders: 10_000, tolerance: 1e-3, seed: 3 };
    let estimate = sampled_shapley(&mut game, &config).unwrap();
    assert!(estimate.orders >= 2 && estimate.orders < 10_000);
    assert!(estimate.standard_error.unwrap().iter().all(|&e| e <= 1e-3));
}

#[test]
fn exact_refuses_games_past_its_limit() {
    let mut game = TableGame { n: 13, values: vec![0.0; 1 << 13] };
    assert!(matches!(
        exact_shapley(&mut game, 12),
        Err(PoseError::TooMany { got: 13, max: 12, .. })
    ));
    let auto = shapley(&mut game, &ShapleyMethod::default()).unwrap();
    assert_eq!(auto.orders, 1, "13 players go to the sampler by default");
    assert!(SamplingConfig { min_orders: 0, ..SamplingConfig::default() }.validate().is_err());
}
