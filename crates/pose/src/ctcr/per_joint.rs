//! Shapley values of the per-joint team reward, one joint at a time.
//!
//! With per-joint aggregation the team reward is linear in per-joint terms:
//!
//! `r(S) = [|S| >= 2] - (1/J) sum_j ( 2 [|S| >= 2] [|S & U_j| < 2] + H_j(S & U_j) )`
//!
//! where `U_j` are the views in which joint `j` is usable and
//! `H_j(T) = [|T| >= 2] GM(e_j(T))` is the Geman-McClure error of the joint triangulated from
//! `T` (2 when degenerate). The Shapley value is linear, so
//!
//! - the first term gives `1/n` to every camera;
//! - the *lost-joint* term depends only on how many usable and other views a coalition
//!   holds, and has a closed form ([`lost_joint_shapley`]);
//! - `H_j` is a game among the `|U_j|` usable views only (the others are null players in it),
//!   computed exactly when small and sampled when large.
//!
//! This is exact where the whole-team computation is exact, and it takes the largest jumps of
//! the team reward (joints becoming lost or found) out of what is sampled, which cuts the
//! sampler's variance by an order of magnitude.

use super::{LOW_TABLE_BITS, SplitSums, TriangulationGame};
use crate::reward::LOST_JOINT_GM;
use crate::shapley::{
    CoalitionGame, ShapleyEstimate, ShapleyMethod, shapley, shapley_from_values_into,
    shapley_weights,
};
use crate::triangulation::NormalBlock;
use crate::{PoseError, ViewSet};

/// The Geman-McClure error of one joint as a game among the views that see it.
struct JointGame<'a> {
    game: &'a TriangulationGame,
    joint: usize,
    /// Global view index of each player.
    members: &'a [usize],
    /// Each player's normal-equation block for this joint.
    blocks: &'a [NormalBlock],
}

impl JointGame<'_> {
    fn block(&self, player: usize) -> NormalBlock {
        self.blocks[player]
    }

    /// `H(T)` from the joint's solved position (`None`: degenerate) for `players` views.
    #[inline]
    fn gm_of_solution(&self, solution: Option<glam::DVec3>, players: usize) -> f64 {
        if players < 2 {
            return 0.0;
        }
        match solution {
            Some(point) => {
                let error_squared_mm2 =
                    1e6 * point.distance_squared(self.game.ground_truth[self.joint]);
                self.game.reward.geman_mcclure_of_squared(error_squared_mm2)
            }
            None => LOST_JOINT_GM,
        }
    }

    /// `H(T)` for the summed block of `T`'s `players` views.
    fn gm_of(&self, block: &NormalBlock, players: usize) -> f64 {
        if players < 2 {
            return 0.0;
        }
        self.gm_of_solution(block.solve_with(self.game.solver), players)
    }

    /// `H` of two coalitions at once (their blocks and sizes), solved side by side.
    #[inline]
    fn gm_of_pair(&self, blocks: [&NormalBlock; 2], players: [usize; 2]) -> [f64; 2] {
        let [a, b] = NormalBlock::solve_pair(blocks, self.game.solver);
        [self.gm_of_solution(a, players[0]), self.gm_of_solution(b, players[1])]
    }
}

impl CoalitionGame for JointGame<'_> {
    fn players(&self) -> usize {
        self.members.len()
    }

    fn value(&mut self, coalition: ViewSet) -> f64 {
        let mut block = NormalBlock::default();
        for player in coalition.iter() {
            block += self.block(player);
        }
        self.gm_of(&block, coalition.len())
    }

    fn growing_values(&mut self, base: ViewSet, order: &[usize], out: &mut [f64]) {
        let mut block = NormalBlock::default();
        for player in base.iter() {
            block += self.block(player);
        }
        let mut players = base.len();
        // Two coalitions at a time, solved side by side.
        for (values, pair) in out.chunks_mut(2).zip(order.chunks(2)) {
            let first = block + self.block(pair[0]);
            if let [_, second_player] = *pair {
                let second = first + self.block(second_player);
                let [a, b] = self.gm_of_pair([&first, &second], [players + 1, players + 2]);
                values[0] = a;
                values[1] = b;
                block = second;
                players += 2;
            } else {
                values[0] = self.gm_of(&first, players + 1);
                block = first;
                players += 1;
            }
        }
    }

    fn values_of(&mut self, coalitions: &[ViewSet], out: &mut [f64]) {
        let sum = |coalition: ViewSet| {
            coalition
                .iter()
                .fold(NormalBlock::default(), |block, player| block + self.block(player))
        };
        // Two coalitions at a time, solved side by side.
        for (values, pair) in out.chunks_mut(2).zip(coalitions.chunks(2)) {
            if let [first, second] = *pair {
                let [a, b] =
                    self.gm_of_pair([&sum(first), &sum(second)], [first.len(), second.len()]);
                values[0] = a;
                values[1] = b;
            } else {
                values[0] = self.gm_of(&sum(pair[0]), pair[0].len());
            }
        }
    }

    fn all_values(&mut self, out: &mut Vec<f64>) {
        let sums = SplitSums::new(self.blocks);
        let blocks = self.blocks;
        out.clear();
        out.extend(
            (0..1u64 << blocks.len())
                .map(|bits| self.gm_of(&sums.sum(bits), bits.count_ones() as usize)),
        );
    }
}

/// Buffers reused from step to step by the exact per-joint path.
#[derive(Debug, Clone, Default)]
pub(super) struct Scratch {
    /// Every coalition's block sum and value ([`JointGame::exact_from_table`]).
    sums: Vec<NormalBlock>,
    values: Vec<f64>,
    /// Partial block sums over the low and the high players ([`JointGame::exact_fused`]).
    low: Vec<NormalBlock>,
    high: Vec<NormalBlock>,
    /// Weighted value sums over the high players (per low part) and the low players (per
    /// high part).
    by_low: Vec<f64>,
    by_high: Vec<f64>,
    phi: Vec<f64>,
    /// `weights[u]`: the Shapley weights of a `u`-player game.
    weights: Vec<Vec<f64>>,
    /// `lost[u]`: [`lost_joint_shapley`] of `lost_players` players with `u` usable.
    lost: Vec<(f64, f64)>,
    lost_players: usize,
}

/// Largest joint game [`JointGame::exact_into`] solves.
const EXACT_JOINT_MAX: usize = crate::shapley::EXACT_LIMIT;

impl JointGame<'_> {
    /// Exact Shapley values of the joint's game into `scratch.phi`, without allocating once
    /// the buffers have grown. Up to [`EXACT_JOINT_MAX`] players.
    ///
    /// Games of up to [`LOW_TABLE_BITS`] players store every coalition's value and transform
    /// the table ([`Self::exact_from_table`]); larger ones sum as they go
    /// ([`Self::exact_fused`]), which is faster there but adds in another order. Every team
    /// of at most 12 cameras (every committed training run) keeps the table path and its
    /// bits.
    fn exact_into(&self, scratch: &mut Scratch) {
        if self.members.len() <= LOW_TABLE_BITS {
            self.exact_from_table(scratch);
        } else {
            self.exact_fused(scratch);
        }
    }

    /// [`Self::exact_into`] for games of up to [`LOW_TABLE_BITS`] players: every coalition's
    /// value in a table, then the definition's transform.
    fn exact_from_table(&self, scratch: &mut Scratch) {
        let u = self.members.len();
        debug_assert!((1..=LOW_TABLE_BITS).contains(&u));
        let size = 1usize << u;
        scratch.sums.resize(size, NormalBlock::default());
        scratch.values.resize(size, 0.0);
        scratch.values[0] = 0.0;
        // Coalitions two at a time (s even, s + 1 = s plus player 0), solved side by side.
        scratch.sums[1] = self.block(0);
        scratch.values[1] = 0.0;
        // A two-player coalition {player k, player 0} waiting for a partner to be solved with.
        let mut pending: Option<usize> = None;
        for s in (2..size).step_by(2) {
            let even = scratch.sums[s & (s - 1)] + self.block(s.trailing_zeros() as usize);
            let odd = even + self.block(0);
            scratch.sums[s] = even;
            scratch.sums[s + 1] = odd;
            if s.is_power_of_two() {
                // One player is worth nothing: pair the two-player coalitions instead.
                scratch.values[s] = 0.0;
                match pending.take() {
                    Some(other) => {
                        let [a, b] = self.gm_of_pair([&scratch.sums[other], &odd], [2, 2]);
                        scratch.values[other] = a;
                        scratch.values[s + 1] = b;
                    }
                    None => pending = Some(s + 1),
                }
                continue;
            }
            let players = s.count_ones() as usize;
            let [a, b] = self.gm_of_pair([&even, &odd], [players, players + 1]);
            scratch.values[s] = a;
            scratch.values[s + 1] = b;
        }
        if let Some(other) = pending {
            scratch.values[other] = self.gm_of(&scratch.sums[other], 2);
        }
        if scratch.weights.len() <= u {
            scratch.weights.resize(u + 1, Vec::new());
        }
        if scratch.weights[u].is_empty() {
            scratch.weights[u] = shapley_weights(u);
        }
        scratch.phi.resize(u, 0.0);
        shapley_from_values_into(&scratch.values[..size], &scratch.weights[u], &mut scratch.phi);
    }

    /// [`Self::exact_into`] for games of more than [`LOW_TABLE_BITS`] players (correct from 2
    /// players up): without storing the `2^u` coalition values. Up to [`EXACT_JOINT_MAX`]
    /// players.
    ///
    /// With `w(t) = t! (u - t - 1)! / u!` (and `w(u) = 0`) the definition regroups by
    /// coalition: `phi(i) = sum_{T contains i} (w(|T| - 1) + w(|T|)) v(T) - sum_T w(|T|) v(T)`.
    /// A coalition is a low part (the first `u / 2` players) and a high part; each value,
    /// weighted, is added to one sum per low part and one per high part as it is solved, and
    /// `sum_{T contains i}` is then a sum over the parts holding `i`: `O(2^u)` additions in
    /// all instead of `u 2^(u - 1)` for the transform of a stored table. Coalitions are solved
    /// two at a time (low parts `2m` and `2m + 1`), side by side; each block sum is one
    /// addition of a low and a high partial sum.
    fn exact_fused(&self, scratch: &mut Scratch) {
        let u = self.members.len();
        debug_assert!((2..=EXACT_JOINT_MAX).contains(&u));
        let low_bits = u / 2;
        let high_bits = u - low_bits;
        let table = |sums: &mut Vec<NormalBlock>, blocks: &[NormalBlock]| {
            sums.clear();
            sums.resize(1 << blocks.len(), NormalBlock::default());
            for s in 1..sums.len() {
                sums[s] = sums[s & (s - 1)] + blocks[s.trailing_zeros() as usize];
            }
        };
        table(&mut scratch.low, &self.blocks[..low_bits]);
        table(&mut scratch.high, &self.blocks[low_bits..]);
        if scratch.weights.len() <= u {
            scratch.weights.resize(u + 1, Vec::new());
        }
        if scratch.weights[u].is_empty() {
            scratch.weights[u] = shapley_weights(u);
        }
        let w = &scratch.weights[u];
        // in_weight[t] = w(t - 1) + w(t), the weight of a t-coalition for each member.
        let mut in_weight = [0.0; EXACT_JOINT_MAX + 1];
        let mut out_weight = [0.0; EXACT_JOINT_MAX + 1];
        for t in 0..=u {
            out_weight[t] = if t < u { w[t] } else { 0.0 };
            in_weight[t] = out_weight[t] + if t > 0 { w[t - 1] } else { 0.0 };
        }
        scratch.by_low.clear();
        scratch.by_low.resize(1 << low_bits, 0.0);
        scratch.by_high.clear();
        scratch.by_high.resize(1 << high_bits, 0.0);
        let mut outside = 0.0;
        for (high, high_sum) in scratch.high.iter().enumerate() {
            let high_size = high.count_ones() as usize;
            let mut row = 0.0;
            for low in (0..1usize << low_bits).step_by(2) {
                let size = high_size + low.count_ones() as usize;
                let even = *high_sum + scratch.low[low];
                let odd = *high_sum + scratch.low[low | 1];
                let [a, b] = self.gm_of_pair([&even, &odd], [size, size + 1]);
                let (ya, yb) = (in_weight[size] * a, in_weight[size + 1] * b);
                scratch.by_low[low] += ya;
                scratch.by_low[low | 1] += yb;
                row += ya + yb;
                outside += out_weight[size] * a + out_weight[size + 1] * b;
            }
            scratch.by_high[high] = row;
        }
        scratch.phi.clear();
        scratch.phi.extend((0..u).map(|i| {
            let (sums, bit) =
                if i < low_bits { (&scratch.by_low, i) } else { (&scratch.by_high, i - low_bits) };
            let holding: f64 = sums
                .iter()
                .enumerate()
                .filter(|(part, _)| part >> bit & 1 == 1)
                .map(|(_, y)| y)
                .sum();
            holding - outside
        }));
    }
}
/// Shapley values, for a view that sees the joint and for one that does not, of the game
/// `h(S) = [|S| >= 2] [|S & U| <= 1]` with `n` players of which `usable` are in `U`.
fn lost_joint_shapley(n: usize, usable: usize) -> (f64, f64) {
    let others = n - usable;
    let binomial = |m: usize, k: usize| -> f64 {
        (0..k).fold(1.0, |c, i| c * (m - i) as f64 / (i + 1) as f64)
    };
    // Shapley weight of a coalition of k other players.
    let weight = |k: usize| 1.0 / (n as f64 * binomial(n - 1, k));
    let h = |a: usize, b: usize| f64::from(u8::from(a + b >= 2 && a <= 1));
    let mut usable_value = 0.0;
    if usable > 0 {
        for a in 0..usable {
            for b in 0..=others {
                let count = binomial(usable - 1, a) * binomial(others, b);
                usable_value += count * weight(a + b) * (h(a + 1, b) - h(a, b));
            }
        }
    }
    let mut other_value = 0.0;
    if others > 0 {
        for a in 0..=usable {
            for b in 0..others {
                let count = binomial(usable, a) * binomial(others - 1, b);
                other_value += count * weight(a + b) * (h(a, b + 1) - h(a, b));
            }
        }
    }
    (usable_value, other_value)
}

/// Shapley values of the team reward of `game` (per-joint aggregation), joint by joint.
/// `method` applies to each joint's game among its usable views.
pub(super) fn per_joint_shapley(
    game: &TriangulationGame,
    method: &ShapleyMethod,
    scratch: &mut Scratch,
) -> Result<ShapleyEstimate, PoseError> {
    let n = game.views;
    if n < 2 || game.joints == 0 {
        return Ok(ShapleyEstimate::exact(vec![0.0; n]));
    }
    let joints = game.joints as f64;
    if scratch.lost_players != n || scratch.lost.is_empty() {
        scratch.lost = (0..=n).map(|u| lost_joint_shapley(n, u)).collect();
        scratch.lost_players = n;
    }
    let mut values = vec![1.0 / n as f64; n];
    let mut members = Vec::with_capacity(n);
    let mut member_blocks = Vec::with_capacity(n);
    let mut variance: Option<Vec<f64>> = None;
    let mut orders = 0;
    for joint in 0..game.joints {
        let usable = game.usable[joint];
        let (lost_usable, lost_other) = scratch.lost[usable.len()];
        for (view, value) in values.iter_mut().enumerate() {
            let lost = if usable.contains(view) { lost_usable } else { lost_other };
            *value -= LOST_JOINT_GM * lost / joints;
        }
        members.clear();
        members.extend(usable.iter());
        if members.len() < 2 {
            continue;
        }
        member_blocks.clear();
        member_blocks.extend(members.iter().map(|&view| *game.block(joint, view)));
        let mut joint_game = JointGame { game, joint, members: &members, blocks: &member_blocks };
        let exact = match method {
            ShapleyMethod::Exact => true,
            ShapleyMethod::Sampled(_) => false,
            ShapleyMethod::Kernel(config) => joint_game.members.len() <= config.max_exact_players,
            ShapleyMethod::Stratified(config) => {
                joint_game.members.len() <= config.max_exact_players
            }
            ShapleyMethod::Auto { max_exact_players, .. } => {
                joint_game.members.len() <= (*max_exact_players).min(crate::shapley::EXACT_LIMIT)
            }
        };
        if exact && joint_game.members.len() <= EXACT_JOINT_MAX {
            joint_game.exact_into(scratch);
            for (player, &view) in joint_game.members.iter().enumerate() {
                values[view] -= scratch.phi[player] / joints;
            }
            continue;
        }
        // Independent streams per joint, so their errors add up as variances.
        let method = method.reseeded((joint as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let estimate = shapley(&mut joint_game, &method)?;
        orders = orders.max(estimate.orders);
        for (player, &view) in joint_game.members.iter().enumerate() {
            values[view] -= estimate.values[player] / joints;
        }
        if let Some(errors) = estimate.standard_error {
            let variance = variance.get_or_insert_with(|| vec![0.0; n]);
            for (player, &view) in joint_game.members.iter().enumerate() {
                variance[view] += (errors[player] / joints).powi(2);
            }
        }
    }
    let standard_error = variance.map(|v| v.into_iter().map(f64::sqrt).collect());
    Ok(ShapleyEstimate { values, standard_error, orders })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapley::exact_shapley;

    /// The fused exact path against the definition's table transform, on joints seen by 2 to
    /// 14 noisy views (odd and even splits into low and high players, outliers included).
    #[test]
    fn exact_joint_games_match_the_table_transform() {
        use crate::reward::RewardConfig;
        use crate::synthetic::{SyntheticNoise, ring_scene};
        use crate::triangulation::TriangulationConfig;
        let noise =
            SyntheticNoise { pixel_sigma: 3.0, dropout: 0.2, outlier_rate: 0.15, outlier_px: 40.0 };
        let mut scratch = Scratch::default();
        let mut checked = 0;
        for cameras in [2, 3, 6, 9, 14] {
            let scene = ring_scene(cameras, 4.0, noise, cameras as u64);
            let game = TriangulationGame::new(
                &scene.views(),
                &scene.truth,
                &TriangulationConfig::default(),
                &RewardConfig::default(),
            )
            .unwrap();
            for joint in 0..game.joints {
                let members: Vec<usize> = game.usable[joint].iter().collect();
                if members.len() < 2 {
                    continue;
                }
                let blocks: Vec<NormalBlock> =
                    members.iter().map(|&v| *game.block(joint, v)).collect();
                let mut joint_game =
                    JointGame { game: &game, joint, members: &members, blocks: &blocks };
                joint_game.exact_fused(&mut scratch);
                let mut values = Vec::new();
                (0..1u64 << members.len())
                    .for_each(|bits| values.push(joint_game.value(ViewSet(bits))));
                let reference = crate::shapley::shapley_from_values(members.len(), &values);
                for (a, b) in scratch.phi.iter().zip(&reference) {
                    assert!((a - b).abs() < 1e-12, "{cameras} cameras, joint {joint}: {a} vs {b}");
                }
                checked += 1;
            }
        }
        assert!(checked > 20, "{checked} joint games");
    }

    /// The closed form against the definition on the counting game itself.
    #[test]
    fn lost_joint_closed_form_matches_enumeration() {
        struct Lost {
            n: usize,
            usable: ViewSet,
        }
        impl CoalitionGame for Lost {
            fn players(&self) -> usize {
                self.n
            }
            fn value(&mut self, s: ViewSet) -> f64 {
                f64::from(u8::from(s.len() >= 2 && s.intersection(self.usable).len() <= 1))
            }
        }
        for n in 1..=7 {
            for u in 0..=n {
                let mut game = Lost { n, usable: ViewSet::all(u) };
                let exact = exact_shapley(&mut game, 12).unwrap();
                let (usable, other) = lost_joint_shapley(n, u);
                for (i, value) in exact.iter().enumerate() {
                    let closed = if i < u { usable } else { other };
                    assert!(
                        (value - closed).abs() < 1e-12,
                        "n {n} u {u} player {i}: {value} vs {closed}"
                    );
                }
            }
        }
    }
}
