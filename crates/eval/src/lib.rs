//! Evaluation sweeps: every combination of method x scene x team size x people x seed runs
//! one episode, in parallel; the episodes are written as a table and summarised like the
//! paper's tables (methods as columns, team sizes as rows, one table per scene).
//!
//! ```
//! use activepose_eval::{EvalConfig, Method, run_sweep, summarize};
//!
//! let config = EvalConfig {
//!     methods: vec![Method::Fixed, Method::RuleBased],
//!     scenes: vec!["blank".into()],
//!     cameras: vec![3],
//!     humans: vec![2],
//!     episodes: 1,
//!     steps: 5,
//!     ..EvalConfig::default()
//! };
//! let rows = run_sweep(&config, |_| {}).unwrap();
//! assert_eq!(rows.len(), 2);
//! assert_eq!(summarize(&rows).len(), 2);
//! ```

use std::sync::Arc;

use activepose_baselines::{Fixed, OneStepOracle, Policy, RandomMoves, RuleBasedFormation};
use activepose_env::{CrowdPoseEnv, EnvConfig, EnvError};
use activepose_pose::filter::{OneEuroConfig, PoseSmoother};
use activepose_pose::metrics::{FrameMetrics, LostJoints, MetricAccumulator};
use activepose_pose::skeleton::JOINT_COUNT;
use activepose_pose::triangulation::TriangulationConfig;
use activepose_sim::scene::Scene;
use activepose_sim::world::{AimSource, WorldConfig};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What can go wrong in a sweep.
#[derive(Debug, Error)]
pub enum EvalError {
    /// A config value out of range.
    #[error("{source_name}: `{field}` = {value} is outside the allowed range {allowed}")]
    InvalidConfig {
        /// The config file.
        source_name: String,
        /// The field.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The config file does not parse.
    #[error("{source_name}: {message}")]
    Parse {
        /// The config file.
        source_name: String,
        /// The parser's message.
        message: String,
    },
    /// An environment error while running.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A scene that cannot be loaded.
    #[error(transparent)]
    Sim(#[from] activepose_sim::SimError),
}

/// A method of the paper's comparisons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Fixed cameras, plain DLT.
    Fixed,
    /// Fixed cameras, RANSAC triangulation.
    FixedRansac,
    /// Fixed cameras, RANSAC, then temporal smoothing (One Euro filter, lost joints filled).
    FixedRansacTs,
    /// The rule-based formation following the team's estimate.
    RuleBased,
    /// Random moves, aiming at the team's estimate.
    Random,
    /// The one-step-lookahead oracle (ground-truth access; an upper reference).
    Oracle,
}

impl Method {
    /// Name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Method::Fixed => "Fixed",
            Method::FixedRansac => "Fixed+RANSAC",
            Method::FixedRansacTs => "Fixed+RANSAC+TS",
            Method::RuleBased => "Rule-based",
            Method::Random => "Random",
            Method::Oracle => "Oracle",
        }
    }

    fn is_fixed(self) -> bool {
        matches!(
            self,
            Method::Fixed | Method::FixedRansac | Method::FixedRansacTs
        )
    }
}

/// A sweep, as written in a TOML file (`configs/eval/`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalConfig {
    /// Methods compared.
    pub methods: Vec<Method>,
    /// Scenes (built-in names or TOML paths).
    pub scenes: Vec<String>,
    /// Team sizes.
    pub cameras: Vec<usize>,
    /// Numbers of people (target included).
    pub humans: Vec<usize>,
    /// Episodes per setting; episode `k` uses seed `seed + k`.
    pub episodes: usize,
    /// Steps per episode (the paper: 500). Episodes are not cut when the target is lost.
    pub steps: usize,
    /// First seed.
    pub seed: u64,
    /// Joint actions the oracle tries per step.
    pub oracle_samples: usize,
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            methods: vec![
                Method::Fixed,
                Method::FixedRansac,
                Method::FixedRansacTs,
                Method::RuleBased,
            ],
            scenes: vec!["blank".into()],
            cameras: vec![3, 4, 5],
            humans: vec![6],
            episodes: 20,
            steps: 500,
            seed: 0,
            oracle_samples: 16,
        }
    }
}

impl EvalConfig {
    /// A config from TOML text; `source_name` is used in messages.
    ///
    /// # Errors
    /// Parse errors and out-of-range fields.
    pub fn from_toml(text: &str, source_name: &str) -> Result<Self, EvalError> {
        let config: Self = toml::from_str(text).map_err(|e| EvalError::Parse {
            source_name: source_name.into(),
            message: e.to_string(),
        })?;
        config.validate(source_name)?;
        Ok(config)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`EvalError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self, source_name: &str) -> Result<(), EvalError> {
        let fail = |field: &str, value: String, allowed: &str| EvalError::InvalidConfig {
            source_name: source_name.into(),
            field: field.into(),
            value,
            allowed: allowed.into(),
        };
        if self.methods.is_empty()
            || self.scenes.is_empty()
            || self.cameras.is_empty()
            || self.humans.is_empty()
        {
            return Err(fail(
                "methods/scenes/cameras/humans",
                "an empty list".into(),
                "at least one entry each",
            ));
        }
        if let Some(c) = self.cameras.iter().find(|c| !(1..=24).contains(*c)) {
            return Err(fail("cameras", c.to_string(), "1..=24"));
        }
        if let Some(h) = self.humans.iter().find(|h| !(1..=7).contains(*h)) {
            return Err(fail("humans", h.to_string(), "1..=7"));
        }
        if self.episodes == 0 || self.steps == 0 {
            return Err(fail(
                "episodes/steps",
                format!("{}/{}", self.episodes, self.steps),
                ">= 1",
            ));
        }
        Ok(())
    }
}

/// One episode's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    /// Method.
    pub method: Method,
    /// Scene name.
    pub scene: String,
    /// Team size.
    pub cameras: usize,
    /// People in the scene.
    pub humans: usize,
    /// Episode seed.
    pub seed: u64,
    /// Steps run.
    pub steps: usize,
    /// Mean per-frame MPJPE over frames with a reconstructed joint, mm (NaN: none).
    pub mpjpe_mm: f64,
    /// Share of frames with every joint found and MPJPE <= 200 mm.
    pub success_rate_200mm: f64,
    /// PCK3D at 150 mm.
    pub pck3d_150mm: f64,
    /// Lost joints over all joints.
    pub lost_joint_ratio: f64,
    /// Smallest camera-to-person distance of the episode, metres.
    pub min_camera_human_distance_m: f64,
    /// Mean team reward.
    pub team_reward_mean: f64,
}

/// One setting's mean and standard deviation over its episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// Method.
    pub method: Method,
    /// Scene.
    pub scene: String,
    /// Team size.
    pub cameras: usize,
    /// People.
    pub humans: usize,
    /// Episodes.
    pub episodes: usize,
    /// MPJPE mean and standard deviation over episodes, mm.
    pub mpjpe_mm: (f64, f64),
    /// Success rate mean and standard deviation.
    pub success_rate_200mm: (f64, f64),
    /// PCK3D(150 mm) mean and standard deviation.
    pub pck3d_150mm: (f64, f64),
    /// Lost-joint ratio mean and standard deviation.
    pub lost_joint_ratio: (f64, f64),
}

/// One episode of `method`.
fn run_episode(
    scene: &Arc<Scene>,
    method: Method,
    cameras: usize,
    humans: usize,
    seed: u64,
    config: &EvalConfig,
) -> Result<EpisodeRow, EvalError> {
    let triangulation = if matches!(method, Method::FixedRansac | Method::FixedRansacTs) {
        TriangulationConfig::with_ransac()
    } else {
        TriangulationConfig::default()
    };
    let world = WorldConfig {
        cameras,
        humans,
        aim: if method.is_fixed() {
            AimSource::Off
        } else {
            AimSource::Estimate
        },
        triangulation,
        ..WorldConfig::default()
    };
    let env_config = EnvConfig {
        world,
        max_episode_steps: config.steps,
        lost_patience: config.steps + 1,
        max_cameras: cameras.max(8),
        ..EnvConfig::default()
    };
    let mut env = CrowdPoseEnv::new(scene.clone(), env_config, seed)?;
    let mut policy: Box<dyn Policy> = match method {
        Method::Fixed | Method::FixedRansac | Method::FixedRansacTs => Box::new(Fixed),
        Method::RuleBased => Box::new(RuleBasedFormation::default()),
        Method::Random => Box::new(RandomMoves::default()),
        Method::Oracle => Box::new(OneStepOracle::new(config.oracle_samples)),
    };
    policy.reset(seed);
    let mut smoother = (method == Method::FixedRansacTs).then(|| {
        PoseSmoother::new(JOINT_COUNT, OneEuroConfig::default()).expect("default filter is valid")
    });
    let dt = env.config().world.dt_s;
    let (mut observations, _) = env.reset(Some(seed))?;
    let mut metrics = MetricAccumulator::default();
    let (mut closest, mut reward, mut steps) = (f32::INFINITY, 0.0, 0);
    loop {
        let actions = policy.act(&env, &observations);
        let step = env.step(&actions)?;
        let estimate: Vec<_> = match &mut smoother {
            Some(smoother) => smoother
                .step(&step.target_estimate, dt)
                .expect("14 joints, positive dt"),
            None => step.target_estimate.to_vec(),
        };
        metrics.push(
            &FrameMetrics::new(&estimate, &step.target_truth, LostJoints::Exclude)
                .expect("14 joints"),
        );
        closest = closest.min(step.min_camera_human_distance_m);
        reward += step.infos[0].team_reward;
        steps += 1;
        if step.terminations[0] || step.truncations[0] {
            break;
        }
        observations = step.observations;
    }
    let summary = metrics.summary();
    Ok(EpisodeRow {
        method,
        scene: scene.config.name.clone(),
        cameras,
        humans,
        seed,
        steps,
        mpjpe_mm: summary.mpjpe_mm.unwrap_or(f64::NAN),
        success_rate_200mm: summary.success_rate,
        pck3d_150mm: summary
            .pck3d
            .iter()
            .find(|(t, _)| *t == 150.0)
            .map_or(0.0, |(_, v)| *v),
        lost_joint_ratio: summary.lost_joint_ratio,
        min_camera_human_distance_m: f64::from(closest),
        team_reward_mean: reward / steps as f64,
    })
}

/// Runs every episode of the sweep in parallel; `progress` is called once per finished
/// episode. Rows come back in a fixed order (scene, method, cameras, humans, seed), whatever
/// the thread count.
///
/// # Errors
/// An invalid config, an unknown scene, or an environment error.
pub fn run_sweep(
    config: &EvalConfig,
    progress: impl Fn(&EpisodeRow) + Sync,
) -> Result<Vec<EpisodeRow>, EvalError> {
    config.validate("eval config")?;
    let scenes = config
        .scenes
        .iter()
        .map(|s| Scene::by_name_or_path(s).map(Arc::new))
        .collect::<Result<Vec<_>, _>>()?;
    let mut jobs = Vec::new();
    for scene in &scenes {
        for &method in &config.methods {
            for &cameras in &config.cameras {
                for &humans in &config.humans {
                    for k in 0..config.episodes {
                        jobs.push((
                            scene.clone(),
                            method,
                            cameras,
                            humans,
                            config.seed + k as u64,
                        ));
                    }
                }
            }
        }
    }
    jobs.par_iter()
        .map(|(scene, method, cameras, humans, seed)| {
            let row = run_episode(scene, *method, *cameras, *humans, *seed, config)?;
            progress(&row);
            Ok(row)
        })
        .collect()
}

fn mean_std(values: &[f64]) -> (f64, f64) {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = finite.len() as f64;
    let mean = finite.iter().sum::<f64>() / n;
    let var = if finite.len() > 1 {
        finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// Mean and standard deviation per setting, in the order settings first appear.
pub fn summarize(rows: &[EpisodeRow]) -> Vec<SummaryRow> {
    let mut keys: Vec<(Method, String, usize, usize)> = Vec::new();
    for r in rows {
        let key = (r.method, r.scene.clone(), r.cameras, r.humans);
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    keys.into_iter()
        .map(|(method, scene, cameras, humans)| {
            let group: Vec<&EpisodeRow> = rows
                .iter()
                .filter(|r| {
                    r.method == method
                        && r.scene == scene
                        && r.cameras == cameras
                        && r.humans == humans
                })
                .collect();
            let stat = |f: fn(&EpisodeRow) -> f64| {
                mean_std(&group.iter().map(|r| f(r)).collect::<Vec<_>>())
            };
            SummaryRow {
                method,
                scene,
                cameras,
                humans,
                episodes: group.len(),
                mpjpe_mm: stat(|r| r.mpjpe_mm),
                success_rate_200mm: stat(|r| r.success_rate_200mm),
                pck3d_150mm: stat(|r| r.pck3d_150mm),
                lost_joint_ratio: stat(|r| r.lost_joint_ratio),
            }
        })
        .collect()
}

/// `episodes.csv`: one row per episode, every setting and metric.
pub fn episodes_csv(rows: &[EpisodeRow]) -> String {
    let mut out = String::from(
        "method,scene,cameras,humans,seed,steps,mpjpe_mm,success_rate_200mm,pck3d_150mm,lost_joint_ratio,min_camera_human_distance_m,team_reward_mean\n",
    );
    for r in rows {
        out.push_str(&format!(
            "{},{},{},{},{},{},{:.3},{:.4},{:.4},{:.4},{:.3},{:.5}\n",
            r.method.name(),
            r.scene,
            r.cameras,
            r.humans,
            r.seed,
            r.steps,
            r.mpjpe_mm,
            r.success_rate_200mm,
            r.pck3d_150mm,
            r.lost_joint_ratio,
            r.min_camera_human_distance_m,
            r.team_reward_mean
        ));
    }
    out
}

/// `summary.csv`: mean and standard deviation per setting.
pub fn summary_csv(summary: &[SummaryRow]) -> String {
    let mut out = String::from(
        "method,scene,cameras,humans,episodes,mpjpe_mm_mean,mpjpe_mm_std,success_rate_mean,success_rate_std,pck3d_150mm_mean,pck3d_150mm_std,lost_joint_ratio_mean,lost_joint_ratio_std\n",
    );
    for s in summary {
        out.push_str(&format!(
            "{},{},{},{},{},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}\n",
            s.method.name(),
            s.scene,
            s.cameras,
            s.humans,
            s.episodes,
            s.mpjpe_mm.0,
            s.mpjpe_mm.1,
            s.success_rate_200mm.0,
            s.success_rate_200mm.1,
            s.pck3d_150mm.0,
            s.pck3d_150mm.1,
            s.lost_joint_ratio.0,
            s.lost_joint_ratio.1
        ));
    }
    out
}

/// `summary.md`: per scene and number of people, MPJPE (mean +- std over episodes) and
/// success rate tables with methods as columns and team sizes as rows, like the paper's.
pub fn summary_markdown(summary: &[SummaryRow], config: &EvalConfig) -> String {
    let mut out = String::new();
    let mut scenes: Vec<&str> = summary.iter().map(|s| s.scene.as_str()).collect();
    scenes.dedup();
    for scene in scenes {
        for &humans in &config.humans {
            for (title, pick) in [
                (
                    "MPJPE (mm, lower is better)",
                    (|s: &SummaryRow| s.mpjpe_mm) as fn(&SummaryRow) -> (f64, f64),
                ),
                ("Success rate (200 mm)", |s: &SummaryRow| {
                    s.success_rate_200mm
                }),
            ] {
                out.push_str(&format!(
                    "### {scene}, {humans} people: {title}\n\n| cameras |"
                ));
                for m in &config.methods {
                    out.push_str(&format!(" {} |", m.name()));
                }
                out.push_str("\n|---:|");
                out.push_str(&"---:|".repeat(config.methods.len()));
                out.push('\n');
                for &cameras in &config.cameras {
                    out.push_str(&format!("| {cameras} |"));
                    for m in &config.methods {
                        let cell = summary
                            .iter()
                            .find(|s| {
                                s.scene == scene
                                    && s.humans == humans
                                    && s.cameras == cameras
                                    && s.method == *m
                            })
                            .map(pick);
                        match cell {
                            Some((mean, std)) if title.starts_with("MPJPE") => {
                                out.push_str(&format!(" {mean:.1} ± {std:.1} |"))
                            }
                            Some((mean, std)) => out.push_str(&format!(" {mean:.3} ± {std:.3} |")),
                            None => out.push_str(" |"),
                        }
                    }
                    out.push('\n');
                }
                out.push('\n');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> EvalConfig {
        EvalConfig {
            methods: vec![Method::Fixed, Method::FixedRansacTs, Method::RuleBased],
            scenes: vec!["blank".into()],
            cameras: vec![2, 3],
            humans: vec![3],
            episodes: 2,
            steps: 12,
            ..EvalConfig::default()
        }
    }

    #[test]
    fn a_sweep_covers_every_setting_in_a_fixed_order_and_repeats_exactly() {
        let rows = run_sweep(&tiny(), |_| {}).unwrap();
        assert_eq!(rows.len(), 3 * 2 * 2);
        assert!(rows.iter().all(|r| r.steps == 12));
        assert_eq!(rows[0].method, Method::Fixed);
        assert_eq!((rows[0].cameras, rows[0].seed, rows[1].seed), (2, 0, 1));
        let again = run_sweep(&tiny(), |_| {}).unwrap();
        assert_eq!(
            episodes_csv(&rows),
            episodes_csv(&again),
            "same seeds, same table"
        );
        let summary = summarize(&rows);
        assert_eq!(summary.len(), 6);
        assert!(summary.iter().all(|s| s.episodes == 2));
        let md = summary_markdown(&summary, &tiny());
        assert!(
            md.contains("| cameras | Fixed | Fixed+RANSAC+TS | Rule-based |"),
            "{md}"
        );
        assert_eq!(summary_csv(&summary).lines().count(), 7);
    }

    #[test]
    fn bad_configs_name_the_field() {
        let error = EvalConfig::from_toml("cameras = [30]", "my.toml")
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("my.toml") && error.contains("cameras"),
            "{error}"
        );
        let error = EvalConfig::from_toml("methods = [\"telepathy\"]", "my.toml")
            .unwrap_err()
            .to_string();
        assert!(error.contains("telepathy"), "{error}");
        assert_eq!(mean_std(&[1.0, 3.0]), (2.0, 2f64.sqrt()));
    }
}
