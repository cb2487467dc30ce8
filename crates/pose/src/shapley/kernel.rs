//! KernelSHAP with paired sampling (Lundberg and Lee, NeurIPS 2017; Covert and Lee, AISTATS
//! 2021), with the small and the large coalitions enumerated as the `shap` library does: the
//! Shapley values as the constrained weighted least-squares fit of an additive model to the
//! coalition values.
//!
//! With the Shapley kernel, a coalition of `k` of the `n` players weighs
//! `W(k) / C(n, k)`, `W(k) = (n - 1) / (k (n - k))`, and the Shapley values are
//! `phi = argmin sum_S w(S) (v(S) - v(empty) - z(S) . phi)^2` subject to
//! `sum phi = v(N) - v(empty)`: `phi = A^-1 (b - lambda 1)`, with `A = sum w z z^T`,
//! `b = sum w z (v(S) - v(empty))` and `lambda` making the sum right. Coalitions of up to
//! `exact_sizes` players and their complements are enumerated; the rest are sampled in
//! complementary pairs (a coalition and its complement), sizes drawn in proportion to their
//! kernel mass. `A` is either known in closed form (its expectation, the same for every
//! game: `phi` is then linear in the sampled `b`, so the estimate is **unbiased**) or summed
//! from the same samples as `b` (`sampled_matrix`, KernelSHAP as usually run: consistent, not
//! unbiased, and often of lower variance because the errors of `A` and `b` cancel).

use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::stratified::{binomial, subsets_of_size};
use super::{CoalitionGame, ShapleyEstimate};
use crate::error::check;
use crate::{PoseError, ViewSet};

/// Settings of [`kernel_shapley`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KernelConfig {
    /// With the per-joint team reward (the default), every joint game of at most this many
    /// views is computed exactly, as [`super::stratified::StratifiedConfig::max_exact_players`]
    /// (0: every joint game estimated). Not used by [`kernel_shapley`] itself.
    pub max_exact_players: usize,
    /// Coalitions of `1..=exact_sizes` players and their complements are enumerated (3: every
    /// pair and triple and the coalitions that miss 1, 2 or 3 players). At most 6.
    pub exact_sizes: usize,
    /// Complementary pairs sampled from the other sizes (two coalition values each).
    pub pairs: usize,
    /// Sum `A` from the samples instead of using its expectation (not unbiased).
    pub sampled_matrix: bool,
    /// Seed of the sampled coalitions.
    pub seed: u64,
}

impl Default for KernelConfig {
    fn default() -> Self {
        Self { max_exact_players: 0, exact_sizes: 3, pairs: 64, sampled_matrix: false, seed: 0 }
    }
}

impl KernelConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`PoseError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), PoseError> {
        let players = self.max_exact_players;
        check(players <= super::EXACT_LIMIT, "kernel.max_exact_players", players as f64, "0..=24")?;
        let sizes = self.exact_sizes;
        check(sizes <= 6, "kernel.exact_sizes", sizes as f64, "0..=6")?;
        check(self.pairs >= 1, "kernel.pairs", 0.0, ">= 1")
    }
}

/// KernelSHAP estimate of the Shapley values of `game` (see the module docs); exact when
/// every size is enumerated (`n <= 2 exact_sizes + 1`).
///
/// # Errors
/// [`PoseError::InvalidConfig`] for an invalid `config` ([`KernelConfig::validate`]),
/// [`PoseError::TooMany`] beyond 63 players, [`PoseError::Unsupported`] when a
/// sampled `A` is singular (too few pairs).
pub fn kernel_shapley(
    game: &mut impl CoalitionGame,
    config: &KernelConfig,
) -> Result<ShapleyEstimate, PoseError> {
    let n = game.players();
    config.validate()?;
    if n > 63 {
        return Err(PoseError::TooMany { what: "players for KernelSHAP", got: n, max: 63 });
    }
    let full = ViewSet((1u64 << n) - 1);
    let empty = game.value(ViewSet(0));
    let grand = game.value(full) - empty;
    if n <= 1 {
        return Ok(ShapleyEstimate::exact(vec![grand; n]));
    }
    let mass = |k: usize| (n - 1) as f64 / (k * (n - k)) as f64;
    let enumerated = |k: usize| k <= config.exact_sizes || k + config.exact_sizes >= n;
    // A's expectation is d on the diagonal and o off it (the kernel treats players alike).
    let (mut d, mut o) = (0.0, 0.0);
    let mut b = vec![0.0; n];
    // The sampled matrix's parts: pairs (S, complement) add 2 z z^T + 1 1^T - z 1^T - 1 z^T,
    // so S's members alone are visited: `members` = sum 2 w z z^T, `ones` = sum w,
    // `rows` = sum w z; the enumerated sizes' part is in closed form.
    let mut members = vec![0.0; n * n];
    let (mut ones, mut rows) = (0.0, vec![0.0; n]);
    let (mut enumerated_d, mut enumerated_o) = (0.0, 0.0);
    let mut batch = Vec::new();
    let mut values = Vec::new();
    let add = |b: &mut [f64], coalition: ViewSet, weight: f64, value: f64| {
        let y = weight * (value - empty);
        for player in coalition.iter() {
            b[player] += y;
        }
    };
    for k in 1..n {
        let (kf, nf) = (k as f64, n as f64);
        let diagonal = mass(k) * kf / nf;
        let off = mass(k) * kf * (kf - 1.0) / (nf * (nf - 1.0));
        d += diagonal;
        o += off;
        if !enumerated(k) {
            continue;
        }
        enumerated_d += diagonal;
        enumerated_o += off;
        let weight = mass(k) / binomial(n, k);
        batch.clear();
        batch.extend(subsets_of_size(n, k).map(ViewSet));
        values.resize(batch.len(), 0.0);
        game.values_of(&batch, &mut values);
        for (coalition, &value) in batch.iter().zip(&values) {
            add(&mut b, *coalition, weight, value);
        }
    }
    // The sampled sizes, each pair (S, complement) drawn with its smaller size k <= n / 2.
    let sizes: Vec<(usize, f64)> = (1..=n / 2)
        .filter(|&k| !enumerated(k))
        .map(|k| (k, if 2 * k == n { mass(k) / 2.0 } else { mass(k) }))
        .collect();
    let total: f64 = sizes.iter().map(|(_, c)| c).sum();
    if !sizes.is_empty() {
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let weight = total / config.pairs as f64;
        let mut players: Vec<usize> = (0..n).collect();
        batch.clear();
        for _ in 0..config.pairs {
            let mut pick = rng.random::<f64>() * total;
            let mut k = sizes[sizes.len() - 1].0;
            for &(size, c) in &sizes {
                if pick < c {
                    k = size;
                    break;
                }
                pick -= c;
            }
            for i in 0..k {
                let j = rng.random_range(i..n);
                players.swap(i, j);
            }
            let coalition: ViewSet = players[..k].iter().copied().collect();
            batch.push(coalition);
            batch.push(ViewSet(full.0 & !coalition.0));
        }
        values.resize(batch.len(), 0.0);
        game.values_of(&batch, &mut values);
        for (coalition, &value) in batch.iter().zip(&values) {
            add(&mut b, *coalition, weight, value);
        }
        if config.sampled_matrix {
            for pair in batch.chunks(2) {
                ones += weight;
                for i in pair[0].iter() {
                    rows[i] += weight;
                    for j in pair[0].iter() {
                        members[i * n + j] += 2.0 * weight;
                    }
                }
            }
        }
    }
    // phi = A^-1 (b - lambda 1), lambda from sum phi = v(N) - v(empty).
    let ones_vector = vec![1.0; n];
    let (a_inv_b, a_inv_1): (Vec<f64>, Vec<f64>) = if config.sampled_matrix {
        let a_sampled = DMatrix::from_fn(n, n, |i, j| {
            let enumerated = if i == j { enumerated_d } else { enumerated_o };
            enumerated + members[i * n + j] + ones - rows[i] - rows[j]
        });
        let cholesky = a_sampled.cholesky().ok_or(PoseError::Unsupported {
            what: "KernelSHAP with a sampled matrix that is singular (too few pairs)",
        })?;
        let solve = |x: &[f64]| -> Vec<f64> {
            cholesky.solve(&DVector::from_column_slice(x)).iter().copied().collect()
        };
        (solve(&b), solve(&ones_vector))
    } else {
        // A = (d - o) I + o 1 1^T.
        let scale = o / (d - o + n as f64 * o);
        let solve = |x: &[f64]| -> Vec<f64> {
            let sum: f64 = x.iter().sum();
            x.iter().map(|v| (v - scale * sum) / (d - o)).collect()
        };
        (solve(&b), solve(&ones_vector))
    };
    let lambda = (a_inv_b.iter().sum::<f64>() - grand) / a_inv_1.iter().sum::<f64>();
    let values = a_inv_b.iter().zip(&a_inv_1).map(|(x, y)| x - lambda * y).collect();
    Ok(ShapleyEstimate { values, standard_error: None, orders: config.pairs })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapley::exact_shapley;

    /// A saturating game: the square root of the players' summed weights, plus a pair bonus.
    struct Saturating(Vec<f64>);

    impl CoalitionGame for Saturating {
        fn players(&self) -> usize {
            self.0.len()
        }
        fn value(&mut self, coalition: ViewSet) -> f64 {
            let sum: f64 = coalition.iter().map(|p| self.0[p]).sum();
            let bonus = if coalition.contains(0) && coalition.contains(1) { 0.3 } else { 0.0 };
            sum.sqrt() + bonus
        }
    }

    fn game(n: usize) -> Saturating {
        Saturating((0..n).map(|i| 0.5 + 0.37 * i as f64).collect())
    }

    #[test]
    fn enumerating_every_size_is_exact() {
        for n in [2, 3, 5, 7] {
            let exact = exact_shapley(&mut game(n), 12).unwrap();
            let config = KernelConfig { exact_sizes: 3, ..KernelConfig::default() };
            let estimate = kernel_shapley(&mut game(n), &config).unwrap();
            for (a, b) in estimate.values.iter().zip(&exact) {
                assert!((a - b).abs() < 1e-10, "{n} players: {a} vs {b}");
            }
        }
    }

    #[test]
    fn the_mean_of_unbiased_estimates_converges_and_each_is_efficient() {
        let n = 11;
        let exact = exact_shapley(&mut game(n), 12).unwrap();
        let grand: f64 = exact.iter().sum();
        let runs = 400;
        let mut mean = vec![0.0; n];
        let mut square = vec![0.0; n];
        for seed in 0..runs {
            let config = KernelConfig {
                max_exact_players: 0,
                exact_sizes: 2,
                pairs: 8,
                sampled_matrix: false,
                seed,
            };
            let estimate = kernel_shapley(&mut game(n), &config).unwrap();
            let sum: f64 = estimate.values.iter().sum();
            assert!((sum - grand).abs() < 1e-9, "not efficient: {sum} vs {grand}");
            for (i, v) in estimate.values.iter().enumerate() {
                mean[i] += v / runs as f64;
                square[i] += v * v / runs as f64;
            }
        }
        for i in 0..n {
            let se = ((square[i] - mean[i] * mean[i]) / runs as f64).sqrt();
            assert!(
                (mean[i] - exact[i]).abs() < 4.0 * se + 1e-12,
                "player {i}: mean {} vs exact {} (se {se})",
                mean[i],
                exact[i]
            );
        }
    }

    #[test]
    fn a_sampled_matrix_estimate_is_close_and_bad_settings_are_named() {
        let n = 12;
        let exact = exact_shapley(&mut game(n), 12).unwrap();
        // KernelSHAP's error falls as one over the root of the pairs: about 1 % here.
        let config = KernelConfig {
            max_exact_players: 0,
            exact_sizes: 2,
            pairs: 3000,
            sampled_matrix: true,
            seed: 3,
        };
        let estimate = kernel_shapley(&mut game(n), &config).unwrap();
        for (a, b) in estimate.values.iter().zip(&exact) {
            assert!((a - b).abs() < 0.05 * b.abs(), "{a} vs {b}");
        }
        let bad = KernelConfig { exact_sizes: 7, ..config };
        let error = kernel_shapley(&mut game(n), &bad).unwrap_err().to_string();
        assert!(error.contains("exact_sizes"), "{error}");
        let none = KernelConfig { pairs: 0, ..config };
        let error = kernel_shapley(&mut game(n), &none).unwrap_err().to_string();
        assert!(error.contains("pairs"), "{error}");
    }
}
