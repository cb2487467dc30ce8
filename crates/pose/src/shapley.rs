//! Shapley values of a coalition game, exact or by stratified permutation sampling.
//!
//! ```
//! use activepose_pose::shapley::{exact_shapley, CoalitionGame};
//! use activepose_pose::ViewSet;
//!
//! /// A coalition is worth 1 once it holds two players (the team reward's shape).
//! struct Pairs(usize);
//! impl CoalitionGame for Pairs {
//!     fn players(&self) -> usize { self.0 }
//!     fn value(&mut self, coalition: ViewSet) -> f64 { if coalition.len() >= 2 { 1.0 } else { 0.0 } }
//! }
//! let phi = exact_shapley(&mut Pairs(4), 12).unwrap();
//! assert!(phi.iter().all(|v| (v - 0.25).abs() < 1e-12));
//! ```
//!
//! The Shapley value of player `i` in an `n`-player game `v` is
//! `phi(i) = sum over S in N \ {i} of |S|! (n - |S| - 1)! / n! * (v(S + i) - v(S))`.
//! Equivalently `phi(i) = (1/n) sum_k mu(i, k)`, where `mu(i, k)` is the mean marginal
//! contribution of `i` to a uniformly random coalition of `k` other players (the *stratum*
//! `k`). The sampler uses that form.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::check;
use crate::{PoseError, ViewSet};

/// Largest game [`exact_shapley`] accepts: it stores `2^n` values (`2^24` is 128 MiB).
pub const EXACT_LIMIT: usize = 24;

/// A transferable-utility coalition game whose players are the cameras.
///
/// Required: [`CoalitionGame::players`] and [`CoalitionGame::value`]. The batch methods are
/// provided in terms of `value`; a game that can share work between related coalitions
/// (as triangulation can, by summing normal-equation blocks) overrides them.
pub trait CoalitionGame {
    /// Number of players `n` (at most 64).
    fn players(&self) -> usize;

    /// The worth `v(S)` of a coalition.
    fn value(&mut self, coalition: ViewSet) -> f64;

    /// Writes `v(base + order[0] + ... + order[k])` into `out[k]` for every `k` in
    /// `0..order.len()`, the values of a coalition growing one player at a time.
    ///
    /// # Panics
    /// When `out` is shorter than `order`.
    fn growing_values(&mut self, base: ViewSet, order: &[usize], out: &mut [f64]) {
        let mut coalition = base;
        for (k, &player) in order.iter().enumerate() {
            coalition = coalition.with(player);
            out[k] = self.value(coalition);
        }
    }

    /// Writes `v(coalitions[k])` into `out[k]` for every `k`; a game that solves several
    /// coalitions side by side overrides it.
    ///
    /// # Panics
    /// When `out` is shorter than `coalitions`.
    fn values_of(&mut self, coalitions: &[ViewSet], out: &mut [f64]) {
        for (value, &coalition) in out.iter_mut().zip(coalitions) {
            *value = self.value(coalition);
        }
    }

    /// Replaces `out` with `v(S)` for all `2^n` coalitions, indexed by their bits.
    ///
    /// # Panics
    /// When `n >= 64` (the table could not be indexed, let alone stored); exact methods stop
    /// at [`EXACT_LIMIT`].
    fn all_values(&mut self, out: &mut Vec<f64>) {
        let n = self.players();
        out.clear();
        out.extend((0..1u64 << n).map(|bits| self.value(ViewSet(bits))));
    }
}

/// `w[k] = k! (n - k - 1)! / n!`, the Shapley weight of a coalition of `k` others.
pub(crate) fn shapley_weights(n: usize) -> Vec<f64> {
    // w[k] = 1 / (n * C(n - 1, k)), with C built up multiplicatively.
    let mut binomial = 1.0f64;
    (0..n)
        .map(|k| {
            if k > 0 {
                binomial *= (n - k) as f64 / k as f64;
            }
            1.0 / (n as f64 * binomial)
        })
        .collect()
}

/// Exact Shapley values from a table of all `2^n` coalition values (indexed by bits).
///
/// # Panics
/// When `values.len() != 2^n`.
pub fn shapley_from_values(n: usize, values: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; n];
    shapley_from_values_into(values, &shapley_weights(n), &mut out);
    out
}

/// [`shapley_from_values`] into `out` (length `n`) with precomputed [`shapley_weights`].
pub(crate) fn shapley_from_values_into(values: &[f64], weights: &[f64], out: &mut [f64]) {
    let n = out.len();
    assert_eq!(values.len(), 1usize << n, "need 2^n coalition values");
    for (i, phi) in out.iter_mut().enumerate() {
        let low = (1usize << i) - 1;
        // Every coalition without i: spread the bits of `rest` around a zero at bit i.
        *phi = (0..1usize << (n - 1))
            .scan(0usize, |size, rest| {
                // `rest.count_ones()` from the previous one's (one bit more, less the carries),
                // cheaper than counting on CPUs without a popcount instruction.
                if rest > 0 {
                    *size = *size + 1 - rest.trailing_zeros() as usize;
                }
                Some((rest, *size))
            })
            .map(|(rest, size)| {
                let s = (rest & low) | ((rest & !low) << 1);
                weights[size] * (values[s | 1 << i] - values[s])
            })
            .sum();
    }
}

/// Exact Shapley values of every player.
///
/// # Errors
/// [`PoseError::TooMany`] when the game has more than `max_players` players or more than
/// [`EXACT_LIMIT`].
pub fn exact_shapley(
    game: &mut impl CoalitionGame,
    max_players: usize,
) -> Result<Vec<f64>, PoseError> {
    let n = game.players();
    let max = max_players.min(EXACT_LIMIT);
    if n > max {
        return Err(PoseError::TooMany {
            what: "players for the exact Shapley value",
            got: n,
            max,
        });
    }
    let mut values = Vec::new();
    game.all_values(&mut values);
    Ok(shapley_from_values(n, &values))
}

/// Budget and stopping rule of [`sampled_shapley`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplingConfig {
    /// Random orders drawn at least. Each order gives every player one sample in every
    /// sampled stratum and costs about `n^2` coalition values.
    pub min_orders: usize,
    /// Random orders drawn at most.
    pub max_orders: usize,
    /// Stop once every player's standard error is at most this (in units of `v`); needs two
    /// orders or more. `0` draws `max_orders` orders.
    pub tolerance: f64,
    /// Seed of the orders.
    pub seed: u64,
}

impl Default for SamplingConfig {
    fn default() -> Self {
        Self { min_orders: 1, max_orders: 1, tolerance: 0.0, seed: 0 }
    }
}

impl SamplingConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`PoseError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), PoseError> {
        let (min, max, tolerance) = (self.min_orders, self.max_orders, self.tolerance);
        check(min >= 1, "min_orders", 0.0, ">= 1")?;
        check(max >= min, "max_orders", max as f64, ">= min_orders")?;
        check(tolerance >= 0.0 && tolerance.is_finite(), "tolerance", tolerance, "[0, inf)")
    }
}

/// A sampled Shapley value with its uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShapleyEstimate {
    /// Estimated `phi(i)` per player.
    pub values: Vec<f64>,
    /// Standard error of each estimate (`None` from a single order).
    pub standard_error: Option<Vec<f64>>,
    /// Random orders used.
    pub orders: usize,
}

impl ShapleyEstimate {
    /// Values computed exactly: no standard error, no orders.
    pub fn exact(values: Vec<f64>) -> Self {
        Self { values, standard_error: None, orders: 0 }
    }
}

/// Unbiased Shapley estimate by stratified permutation sampling.
///
/// The strata whose coalitions are few are computed exactly: `k = 0` (alone), `k = 1`
/// (every pair, `n (n - 1) / 2` values) and `k = n - 1` (leave one out). The strata in between
/// are sampled with random orders read as circles: for each start on the circle the
/// coalition grows one player at a time, so the `k` players before `i` on the circle are a
/// uniformly random `k`-subset of the others, and every player gets exactly one sample of
/// every stratum per order. Each order's estimate is unbiased; the result is their mean.
///
/// For the team reward (which is 0 below two cameras and saturates as cameras are added) the
/// exact strata hold most of the value, so the sampled remainder has little variance.
///
/// # Errors
/// An invalid `config`, or a game with more than 64 players.
pub fn sampled_shapley(
    game: &mut impl CoalitionGame,
    config: &SamplingConfig,
) -> Result<ShapleyEstimate, PoseError> {
    config.validate()?;
    let n = game.players();
    check_players(n)?;
    if n == 0 {
        return Ok(ShapleyEstimate::exact(Vec::new()));
    }
    let exact = exact_strata(game);
    if n < 4 {
        // Every stratum is exact.
        return Ok(ShapleyEstimate::exact(exact.into_iter().map(|s| s / n as f64).collect()));
    }
    let mut sampler = CircleSampler::new(n, config.seed);
    loop {
        sampler.shuffle();
        sampler.sample.copy_from_slice(&exact);
        // Strata 2..=n-2 (the others are exact).
        sampler.add_samples(game, 2..n - 1);
        sampler.record(|_, sample| sample / n as f64);
        let orders = sampler.orders;
        let standard_error = sampler.standard_error();
        let converged = standard_error
            .as_ref()
            .is_some_and(|se| config.tolerance > 0.0 && se.iter().all(|&e| e <= config.tolerance));
        if orders >= config.max_orders || (orders >= config.min_orders && converged) {
            return Ok(ShapleyEstimate { values: sampler.means(), standard_error, orders });
        }
    }
}

/// What the circle samplers ([`sampled_shapley`], [`stratified::stratified_shapley`]) carry
/// from one random order to the next: the order and its seeded stream, the buffers of
/// [`add_circle_samples`], the current order's sample per player and the running sums of
/// the per-order estimates.
pub(crate) struct CircleSampler {
    rng: ChaCha8Rng,
    /// The current order of the players.
    pub(crate) order: Vec<usize>,
    circle: Vec<usize>,
    grown: Vec<f64>,
    /// The current order's sample per player (its caller fills it before the order's samples).
    pub(crate) sample: Vec<f64>,
    sum: Vec<f64>,
    sum_squares: Vec<f64>,
    /// Orders recorded.
    pub(crate) orders: usize,
}

impl CircleSampler {
    /// A sampler of `n` players whose orders are drawn from `seed`.
    pub(crate) fn new(n: usize, seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            order: (0..n).collect(),
            circle: vec![0; 2 * n],
            grown: vec![0.0; n],
            sample: vec![0.0; n],
            sum: vec![0.0; n],
            sum_squares: vec![0.0; n],
            orders: 0,
        }
    }

    /// Draws the next order (a shuffle of the current one).
    pub(crate) fn shuffle(&mut self) {
        self.order.shuffle(&mut self.rng);
    }

    /// Adds the current order's samples of `strata` to `sample` ([`add_circle_samples`]).
    pub(crate) fn add_samples(
        &mut self,
        game: &mut impl CoalitionGame,
        strata: std::ops::Range<usize>,
    ) {
        add_circle_samples(
            game,
            &self.order,
            strata,
            &mut self.circle,
            &mut self.grown,
            &mut self.sample,
        );
    }

    /// Records one order: player `i`'s estimate is `estimate(i, sample[i])`.
    pub(crate) fn record(&mut self, estimate: impl Fn(usize, f64) -> f64) {
        self.orders += 1;
        for (i, &sample) in self.sample.iter().enumerate() {
            let estimate = estimate(i, sample);
            self.sum[i] += estimate;
            self.sum_squares[i] += estimate * estimate;
        }
    }

    /// The standard error of each player's mean estimate (`None` before two orders).
    pub(crate) fn standard_error(&self) -> Option<Vec<f64>> {
        (self.orders >= 2).then(|| standard_errors(&self.sum, &self.sum_squares, self.orders))
    }

    /// Each player's mean estimate over the recorded orders.
    pub(crate) fn means(&self) -> Vec<f64> {
        self.sum.iter().map(|s| s / self.orders as f64).collect()
    }
}

/// [`PoseError::TooMany`] for a game of more players than a coalition holds.
pub(crate) fn check_players(n: usize) -> Result<(), PoseError> {
    if n > ViewSet::MAX_VIEWS {
        return Err(PoseError::TooMany { what: "players", got: n, max: ViewSet::MAX_VIEWS });
    }
    Ok(())
}

/// One sample of every stratum `k` in `strata` (`1..=n - 2`) for every player, from the order
/// read as a circle, added to `sample`: for each start on the circle the coalition grows one player at a time, and the player at
/// `start + k` joins the `k` players before it (a uniformly random `k`-subset of the others).
/// The coalitions grow only as far as the last stratum needs. `circle` (`2n`) and `grown`
/// (`n`) are buffers.
pub(crate) fn add_circle_samples(
    game: &mut impl CoalitionGame,
    order: &[usize],
    strata: std::ops::Range<usize>,
    circle: &mut [usize],
    grown: &mut [f64],
    sample: &mut [f64],
) {
    let n = order.len();
    if strata.is_empty() {
        return;
    }
    for (k, slot) in circle.iter_mut().enumerate() {
        *slot = order[k % n];
    }
    for start in 0..n {
        // grown[k - 1] = v(circle[start..=start + k]) for k = 1..strata.end (coalitions of
        // 2..=strata.end players).
        let arc = &circle[start + 1..start + strata.end];
        game.growing_values(ViewSet::single(circle[start]), arc, grown);
        for k in strata.clone() {
            let before =
                if k == 1 { game.value(ViewSet::single(circle[start])) } else { grown[k - 2] };
            sample[circle[start + k]] += grown[k - 1] - before;
        }
    }
}

/// `sum over the exact strata k in {0, 1, n - 1} of mu(i, k)` for each player (not yet
/// divided by `n`).
fn exact_strata(game: &mut impl CoalitionGame) -> Vec<f64> {
    let n = game.players();
    let empty = game.value(ViewSet::EMPTY);
    let single: Vec<f64> = (0..n).map(|i| game.value(ViewSet::single(i))).collect();
    let mut strata: Vec<f64> = single.iter().map(|v| v - empty).collect();
    if n >= 2 {
        // k = 1: mean over partners j of v({i, j}) - v({j}).
        let mut pair_sum = vec![0.0; n];
        for i in 0..n {
            for j in i + 1..n {
                let pair = game.value(ViewSet::single(i).with(j));
                pair_sum[i] += pair - single[j];
                pair_sum[j] += pair - single[i];
            }
        }
        for (stratum, pairs) in strata.iter_mut().zip(pair_sum) {
            *stratum += pairs / (n - 1) as f64;
        }
    }
    if n >= 3 {
        // k = n - 1: leave one out.
        let all = ViewSet::all(n);
        let grand = game.value(all);
        for (i, stratum) in strata.iter_mut().enumerate() {
            *stratum += grand - game.value(all.without(i));
        }
    }
    strata
}

fn standard_errors(sum: &[f64], sum_squares: &[f64], count: usize) -> Vec<f64> {
    let m = count as f64;
    sum.iter()
        .zip(sum_squares)
        .map(|(s, s2)| {
            let mean = s / m;
            let variance = ((s2 / m - mean * mean) * m / (m - 1.0)).max(0.0);
            (variance / m).sqrt()
        })
        .collect()
}

/// How [`shapley`] computes the values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapleyMethod {
    /// Every coalition (`2^n` values); at most [`EXACT_LIMIT`] players.
    Exact,
    /// [`sampled_shapley`].
    Sampled(SamplingConfig),
    /// [`stratified::stratified_shapley`]: the small coalitions exactly, the rest sampled,
    /// made efficient (for large teams).
    Stratified(stratified::StratifiedConfig),
    /// [`kernel::kernel_shapley`]: KernelSHAP with paired sampling, the small and large
    /// coalitions enumerated (compared in `activepose bench ctcr`).
    Kernel(kernel::KernelConfig),
    /// Exact up to `max_exact_players` players (at most [`EXACT_LIMIT`]), sampled beyond.
    /// **Default**: exact up to 12.
    Auto {
        /// Largest team computed exactly.
        max_exact_players: usize,
        /// Sampling for larger teams.
        sampling: SamplingConfig,
    },
}

impl Default for ShapleyMethod {
    fn default() -> Self {
        Self::Auto { max_exact_players: 12, sampling: SamplingConfig::default() }
    }
}

impl ShapleyMethod {
    /// Checks the method's settings.
    ///
    /// # Errors
    /// [`PoseError::InvalidConfig`] naming the first bad field of a stratified or KernelSHAP
    /// config.
    pub fn validate(&self) -> Result<(), PoseError> {
        match self {
            Self::Stratified(config) => config.validate(),
            Self::Kernel(config) => config.validate(),
            Self::Exact | Self::Sampled(_) | Self::Auto { .. } => Ok(()),
        }
    }

    /// The same method with every seed XOR-ed with `mix` (a fresh, independent stream of orders
    /// for each step or each joint game; [`ShapleyMethod::Exact`] is unchanged).
    pub fn reseeded(&self, mix: u64) -> Self {
        match *self {
            Self::Exact => Self::Exact,
            Self::Sampled(s) => Self::Sampled(SamplingConfig { seed: s.seed ^ mix, ..s }),
            Self::Stratified(s) => {
                Self::Stratified(stratified::StratifiedConfig { seed: s.seed ^ mix, ..s })
            }
            Self::Kernel(s) => Self::Kernel(kernel::KernelConfig { seed: s.seed ^ mix, ..s }),
            Self::Auto { max_exact_players, sampling } => Self::Auto {
                max_exact_players,
                sampling: SamplingConfig { seed: sampling.seed ^ mix, ..sampling },
            },
        }
    }
}

/// Shapley values by `method`.
///
/// # Errors
/// See [`exact_shapley`] and [`sampled_shapley`].
pub fn shapley(
    game: &mut impl CoalitionGame,
    method: &ShapleyMethod,
) -> Result<ShapleyEstimate, PoseError> {
    let exact = |game: &mut _| exact_shapley(game, EXACT_LIMIT).map(ShapleyEstimate::exact);
    match method {
        ShapleyMethod::Exact => exact(game),
        ShapleyMethod::Sampled(config) => sampled_shapley(game, config),
        ShapleyMethod::Stratified(config) => stratified::stratified_shapley(game, config),
        ShapleyMethod::Kernel(config) => kernel::kernel_shapley(game, config),
        ShapleyMethod::Auto { max_exact_players, sampling } => {
            if game.players() <= (*max_exact_players).min(EXACT_LIMIT) {
                exact(game)
            } else {
                sampled_shapley(game, sampling)
            }
        }
    }
}

pub mod kernel;
pub mod stratified;

#[cfg(test)]
mod tests;
