//! How accurate and how fast each Shapley estimator is on the world's own reward games:
//! `activepose bench ctcr`.
//!
//! The games are real steps of the simulator (a crowd, occlusions, the detector model's noise
//! and outliers), not a synthetic ring: [`reward_games`] flies a team with random actions and
//! keeps the reward game of every `stride`-th step. Each estimator is scored against a
//! reference computed once per game ([`reference_ctcr`]): the exact value where it can be
//! computed, otherwise (32 cameras) a long stratified run whose own error is reported beside
//! it.
//!
//! The error measure is the **relative RMSE** of the CTCR values over all games and cameras,
//! `sqrt(sum (c_hat - c)^2 / sum c^2)`, each game estimated with its own seed; it is in the
//! units of the reward the trainer pays (a camera's CTCR is `n` times its Shapley value).

use std::sync::Arc;
use std::time::Instant;

use activepose_output::plot::{Curve, CurvePanel};
use activepose_pose::ctcr::{TriangulationGame, ctcr};
use activepose_pose::shapley::kernel::KernelConfig;
use activepose_pose::shapley::stratified::StratifiedConfig;
use activepose_pose::shapley::{CoalitionGame, SamplingConfig, ShapleyMethod};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use activepose_sim::SimError;
use activepose_sim::scene::Scene;
use activepose_sim::streams;
use activepose_sim::world::{World, WorldConfig};

/// Largest team whose reference is the exact value (`2^24` coalitions per joint take seconds).
pub const EXACT_REFERENCE_MAX_CAMERAS: usize = 24;

/// Where the games come from.
#[derive(Debug, Clone)]
pub struct GameSource {
    /// Cameras of the team (on the world's ring for sizes beyond 5).
    pub cameras: usize,
    /// People, the target included.
    pub humans: usize,
    /// Games kept.
    pub games: usize,
    /// Steps between kept games (also the first kept step).
    pub stride: usize,
    /// Steps of an episode before the next one starts.
    pub episode_steps: usize,
    /// Seed of the first episode (episode `k` uses `seed + k`) and of the random actions.
    pub seed: u64,
}

impl Default for GameSource {
    fn default() -> Self {
        Self { cameras: 16, humans: 7, games: 50, stride: 20, episode_steps: 100, seed: 0 }
    }
}

/// The reward games of [`GameSource`]'s steps in `scene`.
///
/// # Errors
/// An invalid team or crowd size, a stride of 0 or beyond the episode, a crowd that cannot be
/// placed.
pub fn reward_games(
    scene: &Arc<Scene>,
    source: &GameSource,
) -> Result<Vec<TriangulationGame>, SimError> {
    if source.stride == 0 || source.stride > source.episode_steps {
        return Err(SimError::invalid_field(
            "reward bench",
            "stride",
            source.stride,
            format!("1..={} (the episode's steps)", source.episode_steps),
        ));
    }
    let config = WorldConfig {
        cameras: source.cameras,
        humans: source.humans,
        // The games are scored by the estimators under test; the world's own reward is not
        // needed, so it is the cheapest method.
        shapley: ShapleyMethod::Sampled(SamplingConfig::default()),
        ..WorldConfig::default()
    };
    let mut world = World::new(scene.clone(), config, source.seed)?;
    let mut actions_rng = ChaCha8Rng::seed_from_u64(source.seed);
    actions_rng.set_stream(streams::REWARD_BENCH_ACTIONS);
    let mut games = Vec::with_capacity(source.games);
    let mut episode = 0;
    while games.len() < source.games {
        if world.steps() >= source.episode_steps {
            episode += 1;
            world.reset(source.seed + episode)?;
        }
        let choices: Vec<usize> =
            (0..source.cameras * 3).map(|_| actions_rng.random_range(0..3)).collect();
        let actions = world
            .config()
            .action_space
            .check(&choices, source.cameras)
            .map_err(|e| SimError::invalid_field("reward games", "actions", e, "in range"))?;
        world.step(&actions)?;
        if world.steps() % source.stride == 0
            && let Some(game) = world.reward_game()
        {
            games.push(game.clone());
        }
    }
    Ok(games)
}

/// What the estimators are scored against.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    /// Per game, every camera's CTCR.
    pub ctcr: Vec<Vec<f64>>,
    /// `"exact"`, or the stratified run used where exact is out of reach.
    pub method: String,
    /// Mean time of one reference computation, microseconds.
    pub us_per_game: f64,
    /// Relative RMSE of the reference itself (0 when exact): from the stratified run's own
    /// standard errors.
    pub relative_rmse: f64,
}

/// Exact CTCR of every game up to [`EXACT_REFERENCE_MAX_CAMERAS`] cameras; beyond, the
/// stratified estimator with `orders_beyond_exact` antithetic orders.
///
/// # Errors
/// A game the estimators reject (none of the simulator's do).
pub fn reference_ctcr(
    games: &mut [TriangulationGame],
    orders_beyond_exact: usize,
) -> Result<Reference, SimError> {
    let cameras = games.first().map_or(0, |g| g.players());
    let (method, label) = if cameras <= EXACT_REFERENCE_MAX_CAMERAS {
        (ShapleyMethod::Exact, "exact".to_string())
    } else {
        let config = StratifiedConfig {
            max_exact_players: 0,
            orders: orders_beyond_exact.max(2),
            antithetic: true,
            seed: u64::MAX,
            ..StratifiedConfig::default()
        };
        (
            ShapleyMethod::Stratified(config),
            format!("stratified, {} antithetic orders", config.orders),
        )
    };
    let started = Instant::now();
    let mut ctcr_values = Vec::with_capacity(games.len());
    let (mut squared_error, mut squared_value) = (0.0, 0.0);
    for game in games.iter_mut() {
        let result = ctcr(game, &method).map_err(pose_error)?;
        if let Some(errors) = &result.standard_error {
            let n = result.ctcr.len() as f64;
            squared_error += errors.iter().map(|e| (n * e).powi(2)).sum::<f64>();
        }
        squared_value += result.ctcr.iter().map(|c| c * c).sum::<f64>();
        ctcr_values.push(result.ctcr);
    }
    let us_per_game = started.elapsed().as_secs_f64() * 1e6 / games.len().max(1) as f64;
    Ok(Reference {
        ctcr: ctcr_values,
        method: label,
        us_per_game,
        relative_rmse: relative(squared_error, squared_value),
    })
}

/// One estimator at one budget.
#[derive(Debug, Clone, Serialize)]
pub struct Estimator {
    /// Short name, e.g. `"stratified (pairs and triples exact) x4 antithetic"`.
    pub name: String,
    /// The estimator without its budget, e.g. `"stratified (pairs and triples exact) antithetic"`
    /// (one curve of the error-against-time figure).
    pub family: String,
    /// Random orders drawn.
    pub orders: usize,
    /// The method.
    pub method: ShapleyMethod,
}

/// The estimators `activepose bench ctcr` compares, each at several budgets: the permutation
/// sampler, the stratified estimator (pairs and triples exact) with and without antithetic
/// orders, the hybrid: every joint game of at most [`HYBRID_EXACT_VIEWS`] views exact, the
/// larger ones stratified with antithetic orders, and KernelSHAP with paired sampling.
pub fn standard_estimators() -> Vec<Estimator> {
    let mut estimators = Vec::new();
    for orders in [1, 4, 16, 64] {
        estimators.push(Estimator {
            name: format!("permutation x{orders}"),
            family: "permutation".into(),
            orders,
            method: ShapleyMethod::Sampled(SamplingConfig {
                min_orders: orders,
                max_orders: orders,
                tolerance: 0.0,
                seed: 0,
            }),
        });
    }
    for (antithetic, exact_below) in [(false, 3), (true, 2), (true, 3), (true, 4)] {
        for orders in [1, 4, 16, 64] {
            estimators.push(stratified(exact_below, orders, antithetic));
        }
    }
    for exact_below in [3, 4] {
        for orders in [1, 4, 16, 64] {
            estimators.push(hybrid(exact_below, orders, HYBRID_EXACT_VIEWS));
        }
    }
    for pairs in [64, 128, 256, 512] {
        estimators.push(kernel(pairs, 0));
    }
    estimators
}

/// KernelSHAP with paired sampling, pairs and triples and their complements enumerated, the
/// matrix summed from the samples (its lower-variance form), for the joint games of more than
/// `exact_views` views; named by its settings.
pub fn kernel(pairs: usize, exact_views: usize) -> Estimator {
    let base = "kernel (pairs and triples enumerated, sampled matrix)";
    let views = if exact_views > 0 {
        format!(", joints of <= {exact_views} views exact")
    } else {
        String::new()
    };
    Estimator {
        name: format!("{base} x{pairs} pairs{views}"),
        family: format!("{base}{views}"),
        orders: pairs,
        method: ShapleyMethod::Kernel(KernelConfig {
            max_exact_players: exact_views,
            exact_sizes: 3,
            pairs,
            sampled_matrix: true,
            seed: 0,
        }),
    }
}

/// Joint games of at most this many views are exact in [`standard_estimators`]' hybrid
/// (`StratifiedConfig::max_exact_players`): at 16 cameras it gave the least error for the
/// time among 0, 11, 12, 13 and 14 (docs/benchmarks.md).
pub const HYBRID_EXACT_VIEWS: usize = 12;

/// The stratified estimator with antithetic orders for the joint games of more than
/// `exact_views` views, every smaller one exact; named by its settings.
pub fn hybrid(exact_below: usize, orders: usize, exact_views: usize) -> Estimator {
    let mut estimator = stratified(exact_below, orders, true);
    estimator.name = format!("{}, joints of <= {exact_views} views exact", estimator.name);
    estimator.family = format!("{}, joints of <= {exact_views} views exact", estimator.family);
    if let ShapleyMethod::Stratified(config) = &mut estimator.method {
        config.max_exact_players = exact_views;
    }
    estimator
}

/// The stratified estimator (every joint game sampled), named by its settings.
pub fn stratified(exact_below: usize, orders: usize, antithetic: bool) -> Estimator {
    let exact = match exact_below {
        2 => "pairs",
        3 => "pairs and triples",
        4 => "up to quadruples",
        _ => "small coalitions",
    };
    let family =
        format!("stratified ({exact} exact){}", if antithetic { " antithetic" } else { "" });
    Estimator {
        name: format!(
            "stratified ({exact} exact) x{orders}{}",
            if antithetic { " antithetic" } else { "" }
        ),
        family,
        orders,
        method: ShapleyMethod::Stratified(StratifiedConfig {
            max_exact_players: 0,
            exact_below,
            orders,
            antithetic,
            seed: 0,
        }),
    }
}

/// An estimator's accuracy and cost over the games.
#[derive(Debug, Clone, Serialize)]
pub struct Measurement {
    /// The estimator's name.
    pub name: String,
    /// Its family ([`Estimator::family`]).
    pub family: String,
    /// Its random orders.
    pub orders: usize,
    /// Median time of one CTCR computation (one step's reward), microseconds, one thread.
    pub us_per_step: f64,
    /// Relative RMSE against the reference (see the module docs).
    pub relative_rmse: f64,
}

/// Scores `estimator` on every game (game `k` with its seed XOR-ed with `k + 1`, `repeats`
/// independent draws each) against `reference`.
///
/// # Errors
/// A game the estimator rejects.
///
/// # Panics
/// When `reference` does not hold one CTCR vector per game.
pub fn measure(
    games: &mut [TriangulationGame],
    reference: &Reference,
    estimator: &Estimator,
    repeats: usize,
) -> Result<Measurement, SimError> {
    assert_eq!(games.len(), reference.ctcr.len(), "one reference per game");
    let mut times_us = Vec::with_capacity(games.len() * repeats);
    let (mut squared_error, mut squared_value) = (0.0, 0.0);
    for (k, (game, exact)) in games.iter_mut().zip(&reference.ctcr).enumerate() {
        for repeat in 0..repeats.max(1) {
            let mix = (k as u64 + 1) | ((repeat as u64) << 32);
            let method = estimator.method.reseeded(mix);
            let started = Instant::now();
            let result = ctcr(game, &method).map_err(pose_error)?;
            times_us.push(started.elapsed().as_secs_f64() * 1e6);
            squared_error +=
                result.ctcr.iter().zip(exact).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
            squared_value += exact.iter().map(|c| c * c).sum::<f64>();
        }
    }
    times_us.sort_by(f64::total_cmp);
    Ok(Measurement {
        name: estimator.name.clone(),
        family: estimator.family.clone(),
        orders: estimator.orders,
        us_per_step: times_us[times_us.len() / 2],
        relative_rmse: relative(squared_error, squared_value),
    })
}

fn relative(squared_error: f64, squared_value: f64) -> f64 {
    if squared_value > 0.0 { (squared_error / squared_value).sqrt() } else { 0.0 }
}

fn pose_error(e: activepose_pose::PoseError) -> SimError {
    SimError::invalid_field("reward bench", "game", e, "a game the estimator accepts")
}

/// The reference of one team size, without its per-game values.
#[derive(Debug, Clone, Serialize)]
pub struct ReferenceSummary {
    /// `"exact"`, or the stratified run used where exact is out of reach.
    pub method: String,
    /// Mean time of one reference computation, microseconds.
    pub us_per_game: f64,
    /// Relative RMSE of the reference itself (0 when exact).
    pub relative_rmse: f64,
}

/// One team size measured: its reference and every [`standard_estimators`] entry.
#[derive(Debug, Clone, Serialize)]
pub struct TeamReport {
    /// Cameras of the team.
    pub cameras: usize,
    /// What the estimators were scored against.
    pub reference: ReferenceSummary,
    /// Each estimator's accuracy and cost.
    pub estimators: Vec<Measurement>,
}

/// The games of `source` in `scene`, their reference (`reference_orders` antithetic orders
/// beyond [`EXACT_REFERENCE_MAX_CAMERAS`]) and every standard estimator scored on them,
/// `repeats` draws each.
///
/// # Errors
/// A source the world rejects (team or crowd size out of range).
pub fn team_report(
    scene: &Arc<Scene>,
    source: &GameSource,
    reference_orders: usize,
    repeats: usize,
) -> Result<TeamReport, SimError> {
    let mut games = reward_games(scene, source)?;
    let reference = reference_ctcr(&mut games, reference_orders)?;
    let estimators = standard_estimators()
        .iter()
        .map(|estimator| measure(&mut games, &reference, estimator, repeats))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(TeamReport {
        cameras: source.cameras,
        reference: ReferenceSummary {
            method: reference.method,
            us_per_game: reference.us_per_game,
            relative_rmse: reference.relative_rmse,
        },
        estimators,
    })
}

/// `activepose bench ctcr --figure`: one team size's Shapley estimators
/// ([`team_report`]) as curves of log10 relative RMSE (%) against log10 time per
/// step (us), budgets in increasing order.
pub fn error_against_time(team: &TeamReport) -> CurvePanel {
    let mut curves: Vec<Curve> = Vec::new();
    for m in &team.estimators {
        let point = (m.us_per_step.log10(), (100.0 * m.relative_rmse).log10());
        match curves.iter_mut().find(|c| c.name == m.family) {
            Some(curve) => curve.points.push(point),
            None => {
                curves.push(Curve { name: m.family.clone(), points: vec![point], band: Vec::new() })
            }
        }
    }
    CurvePanel {
        title: format!("{} cameras ({})", team.cameras, team.reference.method),
        x_title: "time per step, log10 us".into(),
        y_title: "relative RMSE, log10 %".into(),
        curves,
        y_cap: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn games(cameras: usize, count: usize) -> Vec<TriangulationGame> {
        let scene = Arc::new(Scene::builtin("blank").unwrap());
        let source =
            GameSource { cameras, humans: 5, games: count, stride: 5, episode_steps: 20, seed: 3 };
        reward_games(&scene, &source).unwrap()
    }

    #[test]
    fn games_come_from_the_world_and_are_reproducible() {
        let first = games(6, 6);
        let again = games(6, 6);
        assert_eq!(first.len(), 6);
        let scores = |games: &[TriangulationGame]| -> Vec<Vec<f64>> {
            games
                .iter()
                .map(|g| ctcr(&mut g.clone(), &ShapleyMethod::Exact).unwrap().ctcr)
                .collect()
        };
        assert_eq!(scores(&first), scores(&again));
        // Different steps, different games.
        assert_ne!(scores(&first)[0], scores(&first)[1]);
        let scene = Arc::new(Scene::builtin("blank").unwrap());
        let bad = GameSource { stride: 0, ..GameSource::default() };
        let error = reward_games(&scene, &bad).unwrap_err().to_string();
        assert!(error.contains("stride"), "{error}");
    }

    #[test]
    fn exact_scores_zero_error_and_a_sampler_scores_some() {
        let mut games = games(8, 4);
        let reference = reference_ctcr(&mut games, 4).unwrap();
        assert_eq!(reference.method, "exact");
        assert_eq!(reference.relative_rmse, 0.0);
        let exact = Estimator {
            name: "exact".into(),
            family: "exact".into(),
            orders: 0,
            method: ShapleyMethod::Exact,
        };
        assert_eq!(measure(&mut games, &reference, &exact, 1).unwrap().relative_rmse, 0.0);
        let one_order = &standard_estimators()[0];
        let sampled = measure(&mut games, &reference, one_order, 2).unwrap();
        assert!(sampled.relative_rmse > 0.0 && sampled.relative_rmse < 1.0, "{sampled:?}");
        assert!(sampled.us_per_step > 0.0);
        // More orders, less error (64 against 1, on the same games).
        let many = &standard_estimators()[3];
        let better = measure(&mut games, &reference, many, 2).unwrap();
        assert!(better.relative_rmse < sampled.relative_rmse, "{better:?} against {sampled:?}");
    }
}
