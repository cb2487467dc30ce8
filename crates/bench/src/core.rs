//! Speed of the core computations, measured here and now (`activepose bench core`):
//! triangulation and CTCR per step on synthetic camera rings, and the timer the other
//! benchmarks share ([`median_call_us`]).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use serde::Serialize;

use activepose_pose::PoseError;
use activepose_pose::ctcr::{TriangulationGame, ctcr};
use activepose_pose::planesweep::{SweepConfig, SweepNet, plane_sweep, plane_sweep_with};
use activepose_pose::reward::RewardConfig;
use activepose_pose::shapley::{SamplingConfig, ShapleyMethod};
use activepose_pose::synthetic::{SyntheticNoise, SyntheticScene, ring_scene};
use activepose_pose::triangulation::{DltSolver, TriangulationConfig, triangulate};

/// Median time of one call of `f`, microseconds: one warm-up call, then batches sized to
/// about a tenth of `min_time`, for at least `min_time` and at least five batches.
pub fn median_call_us(min_time: Duration, mut f: impl FnMut()) -> f64 {
    f();
    let start = Instant::now();
    f();
    let once = start.elapsed().max(Duration::from_nanos(20));
    let per_batch = ((min_time / 10).as_secs_f64() / once.as_secs_f64()).clamp(1.0, 1e7) as usize;
    let mut samples = Vec::new();
    let started = Instant::now();
    while samples.len() < 5 || started.elapsed() < min_time {
        let batch = Instant::now();
        for _ in 0..per_batch {
            f();
        }
        samples.push(batch.elapsed().as_secs_f64() * 1e6 / per_batch as f64);
    }
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// What [`core_report`] measures.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CoreSettings {
    /// Team sizes whose exact CTCR is timed.
    pub exact_cameras: Vec<usize>,
    /// Team sizes whose sampled CTCR is timed and compared with the exact value.
    pub sampled_cameras: Vec<usize>,
    /// Sampler budgets (random orders) measured for each sampled team size.
    pub orders: Vec<usize>,
    /// Shortest time each measurement runs for.
    pub min_time: Duration,
    /// Seed of the synthetic scenes (and of the sampler).
    pub seed: u64,
}

/// One sampler budget of one team size.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledPoint {
    /// Random orders.
    pub orders: usize,
    /// Microseconds per step (views loaded, every camera scored).
    pub us: f64,
    /// `max_i |ctcr_i - exact_i| / max_i |exact_i|`.
    pub max_rel_error: f64,
}

/// The sampler at one team size.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledReport {
    /// One exact CTCR of the same game, microseconds (timed once).
    pub exact_us: f64,
    /// Each budget measured.
    pub budgets: Vec<SampledPoint>,
    /// Fewest measured orders whose error is at most 1 %, if any.
    pub orders_for_1_percent: Option<usize>,
}

/// Everything [`core_report`] measured, microseconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoreReport {
    /// The synthetic scene, in words.
    pub scene: String,
    /// Plain DLT of 14 joints from 5 views.
    pub triangulate_14j_5views_us: f64,
    /// RANSAC DLT of 14 joints from 5 views.
    pub triangulate_14j_5views_ransac_us: f64,
    /// The plane sweep of 14 joints from 5 views ([`activepose_pose::planesweep`], default settings).
    pub plane_sweep_14j_5views_us: f64,
    /// The same sweep with PlaneSweepPose's depth networks ([`SweepNet::with_shape`]: 16
    /// channels, 3 layers, kernel 5, the trained model's shape; the time does not depend on
    /// the weights).
    pub plane_sweep_net_14j_5views_us: f64,
    /// Exact CTCR per step by team size (normal-equation DLT).
    pub ctcr_exact_us: BTreeMap<usize, f64>,
    /// Exact CTCR per step by team size (linear-least-squares DLT).
    pub ctcr_exact_linear_ls_us: BTreeMap<usize, f64>,
    /// The permutation sampler by team size.
    pub ctcr_sampled: BTreeMap<usize, SampledReport>,
}

impl CoreReport {
    /// The report as table rows: `[measurement, microseconds per step, max relative error]`
    /// (the error empty where there is none), in the order measured.
    pub fn rows(&self) -> Vec<[String; 3]> {
        let single = [
            ("triangulate, 14 joints, 5 views (DLT)", self.triangulate_14j_5views_us),
            ("triangulate, 14 joints, 5 views (RANSAC)", self.triangulate_14j_5views_ransac_us),
            ("plane sweep, 14 joints, 5 views", self.plane_sweep_14j_5views_us),
            (
                "PlaneSweepPose (sweep + depth networks), 14 joints, 5 views",
                self.plane_sweep_net_14j_5views_us,
            ),
        ];
        let mut rows: Vec<[String; 3]> = single
            .iter()
            .map(|(label, us)| [(*label).to_owned(), format!("{us:.2}"), String::new()])
            .collect();
        for (n, us) in &self.ctcr_exact_us {
            rows.push([format!("CTCR exact, {n} cameras"), format!("{us:.2}"), String::new()]);
            if let Some(fast) = self.ctcr_exact_linear_ls_us.get(n) {
                rows.push([
                    format!("CTCR exact, {n} cameras, linear-LS DLT"),
                    format!("{fast:.2}"),
                    String::new(),
                ]);
            }
        }
        for (n, sampled) in &self.ctcr_sampled {
            rows.push([
                format!("CTCR exact, {n} cameras (reference, one run)"),
                format!("{:.0}", sampled.exact_us),
                String::new(),
            ]);
            for point in &sampled.budgets {
                rows.push([
                    format!("CTCR sampled, {n} cameras, {} orders", point.orders),
                    format!("{:.2}", point.us),
                    format!("{:.2} %", 100.0 * point.max_rel_error),
                ]);
            }
        }
        rows
    }
}

/// The synthetic scene of `cameras` on a 4 m ring.
fn ring(cameras: usize, seed: u64) -> SyntheticScene {
    ring_scene(cameras, 4.0, SyntheticNoise::default(), seed)
}

/// Exact CTCR per step (load the step's views, then score every camera), microseconds, after
/// checking that the values add up to the team reward.
fn exact_ctcr_us(
    scene: &SyntheticScene,
    config: &TriangulationConfig,
    min_time: Duration,
) -> Result<f64, PoseError> {
    let views = scene.views();
    let mut game = TriangulationGame::new(&views, &scene.truth, config, &RewardConfig::default())?;
    let result = ctcr(&mut game, &ShapleyMethod::Exact)?;
    assert!(
        (result.shapley.iter().sum::<f64>() - result.team_reward).abs() < 1e-9,
        "exact CTCR lost efficiency"
    );
    Ok(median_call_us(min_time, || {
        game.load(&views, &scene.truth, config).expect("valid scene");
        std::hint::black_box(ctcr(&mut game, &ShapleyMethod::Exact).expect("valid game"));
    }))
}

/// The permutation sampler at `cameras` against the exact values, at each budget.
fn sampled_report(
    cameras: usize,
    settings: &CoreSettings,
    plain: &TriangulationConfig,
) -> Result<SampledReport, PoseError> {
    let scene = ring(cameras, settings.seed);
    let views = scene.views();
    let mut game = TriangulationGame::new(&views, &scene.truth, plain, &RewardConfig::default())?;
    let started = Instant::now();
    let exact = ctcr(&mut game, &ShapleyMethod::Exact)?;
    let exact_us = started.elapsed().as_secs_f64() * 1e6;
    let scale = exact.ctcr.iter().map(|c| c.abs()).fold(0.0, f64::max);
    let mut budgets = Vec::new();
    for &orders in &settings.orders {
        let method = ShapleyMethod::Sampled(SamplingConfig {
            min_orders: orders,
            max_orders: orders,
            tolerance: 0.0,
            seed: settings.seed,
        });
        let estimate = ctcr(&mut game, &method)?;
        let max_rel_error =
            estimate.ctcr.iter().zip(&exact.ctcr).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
                / scale;
        let us = median_call_us(settings.min_time, || {
            game.load(&views, &scene.truth, plain).expect("valid scene");
            std::hint::black_box(ctcr(&mut game, &method).expect("valid game"));
        });
        budgets.push(SampledPoint { orders, us, max_rel_error });
    }
    let orders_for_1_percent = budgets.iter().find(|b| b.max_rel_error <= 0.01).map(|b| b.orders);
    Ok(SampledReport { exact_us, budgets, orders_for_1_percent })
}

/// Times triangulation and CTCR as `settings` say, on one thread.
///
/// # Errors
/// A team size the synthetic ring cannot hold (fewer than two cameras).
pub fn core_report(settings: &CoreSettings) -> Result<CoreReport, PoseError> {
    let min_time = settings.min_time;
    let five = ring(5, settings.seed);
    let five_views = five.views();
    let plain = TriangulationConfig::default();
    let ransac = TriangulationConfig::with_ransac();
    let sweep = SweepConfig::default();
    let triangulate_us = |config: &TriangulationConfig| {
        median_call_us(min_time, || {
            std::hint::black_box(triangulate(std::hint::black_box(&five_views), config).ok());
        })
    };
    let linear_ls = TriangulationConfig { solver: DltSolver::LinearLeastSquares, ..plain };
    let mut ctcr_exact_us = BTreeMap::new();
    let mut ctcr_exact_linear_ls_us = BTreeMap::new();
    for &cameras in &settings.exact_cameras {
        let scene = ring(cameras, settings.seed);
        ctcr_exact_us.insert(cameras, exact_ctcr_us(&scene, &plain, min_time)?);
        ctcr_exact_linear_ls_us.insert(cameras, exact_ctcr_us(&scene, &linear_ls, min_time)?);
    }
    let mut ctcr_sampled = BTreeMap::new();
    for &cameras in &settings.sampled_cameras {
        ctcr_sampled.insert(cameras, sampled_report(cameras, settings, &plain)?);
    }
    Ok(CoreReport {
        scene: format!(
            "activepose_pose::synthetic::ring_scene(n, 4.0 m, SyntheticNoise::default(), seed {}): 14 joints, 2 px noise, 10% dropped, 5% outliers",
            settings.seed
        ),
        triangulate_14j_5views_us: triangulate_us(&plain),
        triangulate_14j_5views_ransac_us: triangulate_us(&ransac),
        plane_sweep_14j_5views_us: median_call_us(min_time, || {
            std::hint::black_box(plane_sweep(std::hint::black_box(&five_views), &sweep).ok());
        }),
        plane_sweep_net_14j_5views_us: {
            let net = SweepNet::with_shape(14, &sweep, 16, 3, 5);
            median_call_us(min_time, || {
                std::hint::black_box(
                    plane_sweep_with(std::hint::black_box(&five_views), &sweep, &net).ok(),
                );
            })
        },
        ctcr_exact_us,
        ctcr_exact_linear_ls_us,
        ctcr_sampled,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tiny_core_report_measures_every_entry() {
        let settings = CoreSettings {
            exact_cameras: vec![3],
            sampled_cameras: vec![6],
            orders: vec![1, 64],
            min_time: Duration::from_millis(1),
            seed: 2,
        };
        let report = core_report(&settings).unwrap();
        assert!(report.triangulate_14j_5views_us > 0.0 && report.ctcr_exact_us[&3] > 0.0);
        assert!(report.plane_sweep_14j_5views_us > 0.0);
        assert!(report.plane_sweep_net_14j_5views_us > 0.0);
        let rows = report.rows();
        assert_eq!(rows.len(), 4 + 2 + 1 + 2, "{rows:?}");
        let sampled = &report.ctcr_sampled[&6];
        assert_eq!(sampled.budgets.len(), 2);
        assert!(
            sampled.budgets[1].max_rel_error <= sampled.budgets[0].max_rel_error,
            "64 orders are no worse than one: {:?}",
            sampled.budgets
        );
    }

    #[test]
    fn the_median_call_time_counts_each_call_once() {
        let mut calls = 0u64;
        let us = median_call_us(Duration::from_millis(2), || {
            calls += 1;
            std::thread::sleep(Duration::from_micros(200));
        });
        assert!(us >= 200.0, "each call sleeps 200 us, measured {us}");
        assert!(calls >= 7, "warm-up, one timed call and five batches: {calls}");
    }
}
