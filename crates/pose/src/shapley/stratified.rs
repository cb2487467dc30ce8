//! Shapley values of large teams: the small coalitions exactly, the rest by permutation
//! sampling, then made efficient.
//!
//! `phi(i) = (1/n) sum_k mu(i, k)`, with `mu(i, k)` the mean marginal contribution of `i` to
//! the `k`-subsets of the other players (the stratum `k`). In the team-reward game a
//! coalition of fewer than two cameras triangulates nothing and the reward saturates as
//! cameras join, so the marginal contributions vary most in the first strata and little in
//! the last. [`stratified_shapley`] computes the strata `k < exact_below` and `k = n - 1`
//! from every coalition they hold (`C(n, k + 1)` values for stratum `k`), samples the strata
//! between with random orders read as circles (one sample of every sampled stratum per player
//! and order, `n (n - 2)` values an order), optionally paired with their reverse (antithetic
//! orders), and finally adds an equal share of `v(N) - v(empty) - sum_i phi(i)` to every
//! player. Every step is unbiased (the correction is linear in estimates whose sum has the
//! right mean), so the result is: the mean of many estimates converges to the exact value.

use serde::{Deserialize, Serialize};

use super::{
    CircleSampler, CoalitionGame, EXACT_LIMIT, ShapleyEstimate, check_players, exact_shapley,
};
use crate::error::check;
use crate::{PoseError, ViewSet};

/// Budget of [`stratified_shapley`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StratifiedConfig {
    /// Games of at most this many players are computed exactly (every coalition); at most
    /// [`EXACT_LIMIT`]. With the per-joint team reward (the default) this applies to each
    /// joint's game among the views that see it: 12 gave the least error for the time at 16
    /// cameras, 0 (every joint sampled) the most (docs/benchmarks.md).
    pub max_exact_players: usize,
    /// Strata `k < exact_below` (coalitions of up to `exact_below` players) are computed from
    /// all their coalitions; 3 (the default) makes pairs and triples exact. At most 6.
    pub exact_below: usize,
    /// Random orders for the strata between (each costs about `n (n - 2)` coalition values;
    /// twice that when antithetic).
    pub orders: usize,
    /// Pair each order with its reverse.
    pub antithetic: bool,
    /// Seed of the orders.
    pub seed: u64,
}

impl Default for StratifiedConfig {
    fn default() -> Self {
        Self { max_exact_players: 10, exact_below: 3, orders: 4, antithetic: false, seed: 0 }
    }
}

impl StratifiedConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`PoseError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), PoseError> {
        let players = self.max_exact_players;
        check(players <= EXACT_LIMIT, "max_exact_players", players as f64, "0..=24")?;
        let below = self.exact_below;
        check((1..=6).contains(&below), "exact_below", below as f64, "1..=6")?;
        check(self.orders >= 1, "orders", 0.0, ">= 1")
    }
}

/// Unbiased and efficient Shapley values of `game` (see the module docs).
///
/// # Errors
/// An invalid `config`, or a game with more than 64 players.
pub fn stratified_shapley(
    game: &mut impl CoalitionGame,
    config: &StratifiedConfig,
) -> Result<ShapleyEstimate, PoseError> {
    config.validate()?;
    let n = game.players();
    check_players(n)?;
    if n == 0 || n <= config.max_exact_players {
        return Ok(ShapleyEstimate::exact(exact_shapley(game, EXACT_LIMIT)?));
    }
    // Strata 0..exact_end and n - 1 are exact; sampled_range the rest.
    let exact_end = config.exact_below.min(n);
    let mut exact = low_strata(game, exact_end);
    let grand = game.value(ViewSet::all(n));
    let empty = game.value(ViewSet::EMPTY);
    if n > exact_end {
        let all = ViewSet::all(n);
        for (i, stratum) in exact.iter_mut().enumerate() {
            *stratum += grand - game.value(all.without(i));
        }
    }
    let sampled = exact_end..n.saturating_sub(1);
    if sampled.is_empty() {
        return Ok(ShapleyEstimate::exact(efficient(
            exact.iter().map(|s| s / n as f64).collect(),
            grand - empty,
        )));
    }
    let mut sampler = CircleSampler::new(n, config.seed);
    let passes = if config.antithetic { 2 } else { 1 };
    for _ in 0..config.orders {
        sampler.shuffle();
        sampler.sample.fill(0.0);
        for pass in 0..passes {
            if pass == 1 {
                sampler.order.reverse();
            }
            sampler.add_samples(game, sampled.clone());
        }
        sampler.record(|i, sample| (exact[i] + sample / passes as f64) / n as f64);
    }
    Ok(ShapleyEstimate {
        values: efficient(sampler.means(), grand - empty),
        standard_error: sampler.standard_error(),
        orders: sampler.orders,
    })
}

/// Adds an equal share of what `values` miss of `total` to each.
fn efficient(mut values: Vec<f64>, total: f64) -> Vec<f64> {
    let share = (total - values.iter().sum::<f64>()) / values.len() as f64;
    for v in &mut values {
        *v += share;
    }
    values
}

/// Per player, `sum over k < end of mu(i, k)` from every coalition of at most `end` players.
fn low_strata(game: &mut impl CoalitionGame, end: usize) -> Vec<f64> {
    let n = game.players();
    let mut strata = vec![0.0; n];
    let ranks = ColexRanks::new(n, end);
    // The values of the previous level's coalitions, in colex order (Gosper's order).
    let mut below = vec![game.value(ViewSet::EMPTY)];
    let mut coalitions = Vec::new();
    let mut level = Vec::new();
    for k in 0..end {
        // Stratum k: every (k + 1)-coalition T gives each member x the marginal v(T) - v(T - x),
        // averaged over the C(n - 1, k) coalitions of k others.
        let others = binomial(n - 1, k);
        coalitions.clear();
        coalitions.extend(subsets_of_size(n, k + 1).map(ViewSet));
        level.resize(coalitions.len(), 0.0);
        game.values_of(&coalitions, &mut level);
        for (coalition, value) in coalitions.iter().zip(&level) {
            for x in coalition.iter() {
                strata[x] += (value - below[ranks.rank(coalition.without(x))]) / others;
            }
        }
        std::mem::swap(&mut below, &mut level);
    }
    strata
}

/// Colex ranks of the small subsets of `0..n`: the position of a `k`-subset among all
/// `k`-subsets in increasing order of their bits (the order of [`subsets_of_size`]).
struct ColexRanks {
    /// `binomials[c * width + m] = C(c, m)`.
    binomials: Vec<usize>,
    width: usize,
}

impl ColexRanks {
    /// Ranks of subsets of `0..n` with at most `max_size` members.
    fn new(n: usize, max_size: usize) -> Self {
        let width = max_size + 1;
        let mut binomials = vec![0usize; (n + 1) * width];
        for c in 0..=n {
            for m in 0..width {
                binomials[c * width + m] = if m == 0 {
                    1
                } else if c == 0 {
                    0
                } else {
                    binomials[(c - 1) * width + m - 1] + binomials[(c - 1) * width + m]
                };
            }
        }
        Self { binomials, width }
    }

    /// `sum over the members c_0 < c_1 < ... of C(c_m, m + 1)`.
    fn rank(&self, subset: ViewSet) -> usize {
        subset.iter().enumerate().map(|(m, c)| self.binomials[c * self.width + m + 1]).sum()
    }
}

/// `C(n, k)` as a float.
pub(super) fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |c, j| c * (n - j) as f64 / (j + 1) as f64)
}

/// Every subset of `0..n` with `k` members, as bits, in increasing order (Gosper's hack).
pub(super) fn subsets_of_size(n: usize, k: usize) -> impl Iterator<Item = u64> {
    let limit = if n >= 64 { u64::MAX } else { (1u64 << n) - 1 };
    let first = if k == 0 {
        Some(0)
    } else if k <= n {
        Some(u64::MAX >> (64 - k))
    } else {
        None
    };
    std::iter::successors(first, move |&bits| {
        if bits == 0 {
            return None;
        }
        let lowest = bits & bits.wrapping_neg();
        let ripple = bits.checked_add(lowest)?;
        let next = (((ripple ^ bits) >> 2) / lowest) | ripple;
        (next <= limit).then_some(next)
    })
    .take_while(move |&bits| bits <= limit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ctcr::TriangulationGame;
    use crate::shapley::{exact_shapley, standard_errors};
    use crate::synthetic::{SyntheticNoise, ring_scene};

    fn ring_game(cameras: usize, seed: u64) -> TriangulationGame {
        let noise =
            SyntheticNoise { pixel_sigma: 3.0, dropout: 0.3, outlier_rate: 0.1, outlier_px: 40.0 };
        ring_scene(cameras, 4.0, noise, seed).game().unwrap()
    }

    #[test]
    fn the_mean_of_many_estimates_converges_to_the_exact_value() {
        for (cameras, antithetic) in [(8, false), (10, true), (12, false)] {
            let mut game = ring_game(cameras, 3);
            let exact = exact_shapley(&mut game, 12).unwrap();
            let runs = 300;
            let mut sum = vec![0.0; cameras];
            let mut sum_squares = vec![0.0; cameras];
            for seed in 0..runs {
                let config = StratifiedConfig {
                    max_exact_players: 0,
                    exact_below: 3,
                    orders: 1,
                    antithetic,
                    seed,
                };
                let estimate = stratified_shapley(&mut game, &config).unwrap();
                for (i, v) in estimate.values.iter().enumerate() {
                    sum[i] += v;
                    sum_squares[i] += v * v;
                }
            }
            let se = standard_errors(&sum, &sum_squares, runs as usize);
            for i in 0..cameras {
                let mean = sum[i] / runs as f64;
                // Within 4.5 standard errors (every player of three teams: a false alarm is
                // rarer than 1 in 10^4), or exactly where the estimate has no spread.
                assert!(
                    (mean - exact[i]).abs() <= 4.5 * se[i] + 1e-12,
                    "{cameras} cameras, player {i}: mean {mean} against exact {} (se {})",
                    exact[i],
                    se[i]
                );
            }
        }
    }

    #[test]
    fn estimates_are_efficient_and_exact_when_every_stratum_is() {
        let mut game = ring_game(9, 5);
        let all = game.value(ViewSet::all(9)) - game.value(ViewSet::EMPTY);
        let sampled = StratifiedConfig { max_exact_players: 0, ..StratifiedConfig::default() };
        let estimate = stratified_shapley(&mut game, &sampled).unwrap();
        assert!(estimate.orders > 0);
        assert!((estimate.values.iter().sum::<f64>() - all).abs() < 1e-12);
        let mut small = ring_game(5, 5);
        let exact = exact_shapley(&mut small, 12).unwrap();
        let config = StratifiedConfig { exact_below: 4, ..sampled };
        let estimate = stratified_shapley(&mut small, &config).unwrap();
        assert_eq!(estimate.orders, 0, "strata 0..=3 and 4 are all of a 5-player game");
        for (e, x) in estimate.values.iter().zip(&exact) {
            assert!((e - x).abs() < 1e-12, "{e} against {x}");
        }
        let bad = StratifiedConfig { orders: 0, ..StratifiedConfig::default() };
        assert!(stratified_shapley(&mut small, &bad).is_err());
    }

    #[test]
    fn colex_ranks_are_positions_in_gospers_order() {
        let ranks = ColexRanks::new(9, 4);
        for k in 0..=4 {
            for (position, bits) in subsets_of_size(9, k).enumerate() {
                assert_eq!(ranks.rank(ViewSet(bits)), position, "k {k} bits {bits:b}");
            }
        }
    }

    #[test]
    fn subsets_of_each_size_are_all_there_once() {
        for n in 0..=7 {
            for k in 0..=n {
                let subsets: Vec<u64> = subsets_of_size(n, k).collect();
                assert_eq!(subsets.len() as f64, binomial(n, k), "n {n} k {k}");
                assert!(subsets.iter().all(|b| b.count_ones() as usize == k && *b < 1 << n));
                assert!(subsets.windows(2).all(|w| w[0] < w[1]));
            }
        }
    }
}
