//! Evaluation sweeps: every combination of method x scene x team x people x seed runs one
//! episode, in parallel; the episodes are written as a table, summarised like the paper's
//! tables (methods as columns, teams as rows, one table per scene), and drawn as the paper's
//! figures (see [`plots`]).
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
//! let rows = run_sweep(&config, None, |_| {}).unwrap();
//! assert_eq!(rows.len(), 2);
//! assert_eq!(summarize(&rows).len(), 2);
//! ```

pub mod behaviour;
mod config;
mod episode;
pub mod output;
pub mod placement;
pub mod plots;
mod replay;
mod summary;

use std::sync::Arc;

use activepose_env::EnvError;
use activepose_sim::scene::Scene;
use rayon::prelude::*;
use thiserror::Error;

pub use config::{EvalConfig, Method, Team, TeamCheckpoint};
pub use episode::{
    EpisodeRow, EpisodeScore, ObservedStep, PooledMetrics, PooledScore, Scoring, run_policy,
};
pub use replay::{Rank, best_and_worst, record_episode, recording_name, replay_episode};
pub use summary::{
    SummaryRow, console_table, episodes_csv, histograms_csv, mean_std, pooled_behaviour, spearman,
    summarize, summary_csv, summary_markdown,
};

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
    /// An output file that cannot be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// A figure that cannot be drawn or written.
    #[error(transparent)]
    Plot(#[from] plots::PlotError),
    /// A scene that cannot be loaded.
    #[error(transparent)]
    Sim(#[from] activepose_sim::SimError),
    /// A learned policy that cannot be built.
    #[error("method `{method}`: {message}")]
    Policy {
        /// The method's name.
        method: String,
        /// What went wrong.
        message: String,
    },
    /// An episode that ran differently when run again (a defect: episodes are seeded).
    #[error(
        "{method} seed {seed} ran differently again ({replayed}, against {swept} in the sweep): the episode is not reproducible"
    )]
    NotReproducible {
        /// The method's name.
        method: String,
        /// The episode's seed.
        seed: u64,
        /// Steps and MPJPE of the run again.
        replayed: String,
        /// Steps and MPJPE in the sweep.
        swept: String,
    },
}

pub use activepose_baselines::PolicyLoader;

/// Runs every episode of the sweep in parallel; `progress` is called once per finished
/// episode. Rows come back in a fixed order (scene, method, team, humans, seed), whatever the
/// thread count. `loader` builds the [`Method::Learned`] policies.
///
/// # Errors
/// An invalid config, an unknown scene, a learned policy that cannot be loaded, or an
/// environment error.
pub fn run_sweep(
    config: &EvalConfig,
    loader: Option<&dyn PolicyLoader>,
    progress: impl Fn(&EpisodeRow) + Sync,
) -> Result<Vec<EpisodeRow>, EvalError> {
    config.validate("eval config")?;
    let scenes = config
        .scenes
        .iter()
        .map(|s| Scene::by_name_or_path(s).map(Arc::new))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some((i, scene)) = scenes
        .iter()
        .enumerate()
        .find(|(i, s)| scenes[..*i].iter().any(|o| o.config.name == s.config.name))
    {
        return Err(EvalError::InvalidConfig {
            source_name: "eval config".into(),
            field: format!("scenes[{i}]"),
            value: format!("{} (named `{}`)", config.scenes[i], scene.config.name),
            allowed: "scenes with distinct names (rows are keyed by the scene's name)".into(),
        });
    }
    let teams = config.teams();
    let mut jobs = Vec::new();
    for scene in &scenes {
        for method in &config.methods {
            for &team in teams.iter().filter(|&&t| method.runs_on(t)) {
                for &humans in &config.humans {
                    for k in 0..config.episodes {
                        jobs.push(episode::Setting {
                            scene,
                            method,
                            team,
                            humans,
                            seed: config.seed + k as u64,
                        });
                    }
                }
            }
        }
    }
    jobs.par_iter()
        .map(|setting| {
            let row = episode::run_episode(setting, config, loader, None)?;
            progress(&row);
            Ok(row)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use activepose_baselines::Policy;
    use activepose_baselines::RuleBasedFormation;
    use activepose_env::CrowdPoseEnv;
    use activepose_sim::drone::Topology;
    use activepose_sim::world::AimSource;
    use behaviour::Behaviour;
    use std::path::Path;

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
        let rows = run_sweep(&tiny(), None, |_| {}).unwrap();
        assert_eq!(rows.len(), 3 * 2 * 2);
        assert_eq!(rows.len(), tiny().episode_count());
        assert!(rows.iter().all(|r| r.score.steps == 12));
        assert_eq!(rows[0].method, Method::Fixed);
        assert_eq!((rows[0].cameras, rows[0].seed, rows[1].seed), (2, 0, 1));
        let again = run_sweep(&tiny(), None, |_| {}).unwrap();
        assert_eq!(episodes_csv(&rows), episodes_csv(&again), "same seeds, same table");
        let summary = summarize(&rows);
        assert_eq!(summary.len(), 6);
        assert!(summary.iter().all(|s| s.episodes == 2));
        let pooled = pooled_behaviour(&rows);
        assert_eq!(pooled.len(), 6, "3 methods x 2 teams");
        let md = summary_markdown(&summary, &pooled, &tiny());
        assert!(md.contains("| cameras | Fixed | Fixed+RANSAC+TS | Rule-based |"), "{md}");
        assert_eq!(summary_csv(&summary).lines().count(), 7);
        let bins: usize = Behaviour::ALL.iter().map(|b| b.histogram().counts.len()).sum();
        assert_eq!(histograms_csv(&pooled).lines().count(), 1 + 6 * bins);
    }

    #[test]
    fn behaviour_statistics_describe_what_the_cameras_did() {
        let rows = run_sweep(&tiny(), None, |_| {}).unwrap();
        for row in rows.iter().filter(|r| r.method == Method::Fixed) {
            // The fixed formations hang at pitch -35 deg and never move.
            let pitch = row.score.behaviour.get(Behaviour::Pitch);
            assert_eq!(pitch.total(), (row.score.steps * row.cameras) as u64);
            assert!((pitch.mean() + 35.0).abs() < 1e-3, "{}", pitch.mean());
            let safety = row.score.behaviour.get(Behaviour::MinCameraHumanDistance);
            assert_eq!(safety.total(), row.score.steps as u64);
            assert!(safety.mean() >= row.score.min_camera_human_distance_m - 1e-6);
        }
        let pair = rows.iter().find(|r| r.method == Method::Fixed && r.cameras == 2).unwrap();
        // The right-angle pair: optical axes 90 deg apart in the ground plane, both pitched
        // -35 deg, so cos(angle) = cos^2(35 deg) * cos(90 deg) + sin^2(35 deg).
        let expected = 35f64.to_radians().sin().powi(2).acos().to_degrees();
        let angle = pair.behaviour_mean(Behaviour::MinCameraAngle);
        assert!((angle - expected).abs() < 1e-3, "{angle} vs {expected}");
    }

    #[test]
    fn every_committed_sweep_is_valid_and_its_tuned_formation_is_the_tuned_one() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let choice: toml::Table = toml::from_str(
            &std::fs::read_to_string(root.join("results/baselines/tuned_rule_based/choice.toml"))
                .unwrap(),
        )
        .unwrap();
        let tuned = |key: &str| choice[key].as_float().unwrap() as f32;
        let (mut sweeps, mut with_tuned) = (0, 0);
        for entry in std::fs::read_dir(root.join("configs/eval")).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "toml") {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let config = EvalConfig::from_toml(&text, &path.display().to_string())
                .unwrap_or_else(|e| panic!("{e}"));
            sweeps += 1;
            for method in &config.methods {
                if let Method::RuleBasedAt { name, radius_m, height_m } = method
                    && name == "Rule-based (tuned)"
                {
                    assert_eq!(
                        (*radius_m, *height_m),
                        (tuned("radius_m"), tuned("height_m")),
                        "{}: the tuned formation differs from choice.toml",
                        path.display()
                    );
                    with_tuned += 1;
                }
            }
        }
        assert!(
            sweeps >= 6 && with_tuned >= 2,
            "{sweeps} sweeps, {with_tuned} with the tuned formation"
        );
    }

    #[test]
    fn the_rule_based_formation_flies_at_the_configured_radius() {
        let config = |radius: f32| EvalConfig {
            methods: vec![Method::RuleBased],
            cameras: vec![3],
            humans: vec![1],
            episodes: 1,
            steps: 60,
            rule_based_radius_m: radius,
            ..EvalConfig::default()
        };
        let distance = |radius: f32| {
            run_sweep(&config(radius), None, |_| {}).unwrap()[0]
                .behaviour_mean(Behaviour::CameraTargetDistance)
        };
        let (near, far) = (distance(2.0), distance(4.0));
        assert!(far > near + 1.0, "2 m: {near}, 4 m: {far}");

        // A formation of its own beside the sweep's flies the same episodes as the sweep's
        // formation set to its distance and height.
        let own =
            Method::RuleBasedAt { name: "Rule-based (4 m)".into(), radius_m: 4.0, height_m: 1.5 };
        let both = EvalConfig { methods: vec![Method::RuleBased, own.clone()], ..config(2.0) };
        let rows = run_sweep(&both, None, |_| {}).unwrap();
        let alone = EvalConfig { rule_based_height_m: 1.5, ..config(4.0) };
        let reference = &run_sweep(&alone, None, |_| {}).unwrap()[0];
        let mine = rows.iter().find(|r| r.method == own).unwrap();
        assert_eq!(mine.score.mpjpe_mm.to_bits(), reference.score.mpjpe_mm.to_bits());
        assert_eq!(mine.method.name(), "Rule-based (4 m)");
        let error = EvalConfig::from_toml(
            "methods = [{ rule_based_at = { name = \"close\", radius_m = 0.2, height_m = 1.5 } }]",
            "my.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            error.contains("methods.rule_based_at.radius_m") && error.contains("0.5..=10"),
            "{error}"
        );
    }

    #[test]
    fn collision_avoidance_keeps_every_method_farther_from_people() {
        let close = Method::RuleBasedAt { name: "close".into(), radius_m: 1.0, height_m: 1.0 };
        let closest = |motion: activepose_sim::motion::MotionConfig| {
            let config = EvalConfig {
                methods: vec![close.clone(), Method::Random],
                cameras: vec![3],
                humans: vec![6],
                episodes: 2,
                steps: 60,
                motion,
                ..EvalConfig::default()
            };
            let rows = run_sweep(&config, None, |_| {}).unwrap();
            let mean = |m: &Method| {
                let mine: Vec<f64> = rows
                    .iter()
                    .filter(|r| r.method == *m)
                    .map(|r| r.behaviour_mean(Behaviour::MinCameraHumanDistance))
                    .collect();
                mine.iter().sum::<f64>() / mine.len() as f64
            };
            (mean(&close), mean(&Method::Random))
        };
        let free = closest(Default::default());
        let avoided = closest(activepose_sim::motion::MotionConfig {
            oca: Some(Default::default()),
            ..Default::default()
        });
        assert!(avoided.0 > free.0 + 0.05, "formation: {free:?} -> {avoided:?}");
        assert!(avoided.1 > free.1, "random: {free:?} -> {avoided:?}");
        let error =
            EvalConfig::from_toml("[motion]\nema_eta = 2.0", "my.toml").unwrap_err().to_string();
        assert!(error.contains("motion") && error.contains("ema_eta"), "{error}");
    }

    #[test]
    fn temporal_fusion_fills_as_many_lost_frames_as_configured() {
        let lost = |fill: usize| {
            let config = EvalConfig {
                methods: vec![Method::FixedRansacTs],
                cameras: vec![2],
                humans: vec![6],
                episodes: 1,
                steps: 80,
                ts_fill_frames: Some(fill),
                ..EvalConfig::default()
            };
            run_sweep(&config, None, |_| {}).unwrap()[0].score.lost_joint_ratio
        };
        let (never, one, always) = (lost(0), lost(1), lost(80));
        assert!(never > one && one > always, "{never} {one} {always}");
    }

    #[test]
    fn fixed_planesweep_scores_the_sweep_of_the_fixed_cameras_views() {
        use activepose_pose::planesweep::{SweepConfig, SweepNet};
        let dir = std::env::temp_dir().join(format!("activepose-eval-ps-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let model = dir.join("model.json");
        let net = SweepNet::with_shape(14, &SweepConfig::default(), 4, 2, 3);
        std::fs::write(&model, activepose_formats::sweep_net::to_json(&net)).unwrap();
        let parsed = EvalConfig::from_toml(
            &format!("methods = [\"fixed\", {{ fixed_planesweep = {{ model = {:?} }} }}]", model),
            "ps.toml",
        )
        .unwrap();
        let config =
            EvalConfig { cameras: vec![4], humans: vec![1], episodes: 1, steps: 30, ..parsed };
        let rows = run_sweep(&config, None, |_| {}).unwrap();
        let (dlt, sweep) = (&rows[0], &rows[1]);
        assert_eq!(sweep.method.name(), "Fixed+PlaneSweep");
        // The same cameras saw the same people; only the triangulation differs.
        assert_eq!(dlt.score.min_camera_human_distance_m, sweep.score.min_camera_human_distance_m);
        assert!(sweep.score.mpjpe_mm.is_finite() && sweep.score.mpjpe_mm != dlt.score.mpjpe_mm);
        let missing = EvalConfig {
            methods: vec![Method::FixedPlanesweep { model: dir.join("none.json") }],
            ..config.clone()
        };
        let error = run_sweep(&missing, None, |_| {}).unwrap_err().to_string();
        assert!(error.contains("none.json"), "{error}");
        let other = SweepNet::with_shape(3, &SweepConfig::default(), 4, 2, 3);
        std::fs::write(&model, activepose_formats::sweep_net::to_json(&other)).unwrap();
        let error = run_sweep(&config, None, |_| {}).unwrap_err().to_string();
        assert!(error.contains("a model of 3 joints"), "{error}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_committed_planesweep_model_beats_the_dlt_on_held_out_crowds() {
        // Seeds far from the model's training (1,000,000..) and held-out (5,000,000..) blocks
        // and from the evaluation's; 6 people, where the detector model's confident outliers
        // (identity swaps, occluded joints guessed) are most common.
        let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../results/planesweep/model.json");
        let config = EvalConfig {
            methods: vec![Method::Fixed, Method::FixedPlanesweep { model }],
            cameras: vec![3, 5],
            humans: vec![6],
            episodes: 2,
            steps: 100,
            seed: 9_000_000,
            ..EvalConfig::default()
        };
        let rows = run_sweep(&config, None, |_| {}).unwrap();
        let mean = |name: &str| {
            let picked: Vec<f64> =
                rows.iter().filter(|r| r.method.name() == name).map(|r| r.score.mpjpe_mm).collect();
            picked.iter().sum::<f64>() / picked.len() as f64
        };
        let (dlt, sweep) = (mean("Fixed"), mean("Fixed+PlaneSweep"));
        assert!(sweep < 0.95 * dlt, "PlaneSweepPose {sweep} mm against the DLT's {dlt} mm");
    }

    #[test]
    fn larger_topologies_run_as_teams_of_their_size() {
        let config = EvalConfig {
            methods: vec![Method::Fixed],
            cameras: vec![],
            topologies: vec![Topology::TwoRings6, Topology::Octagon8],
            humans: vec![2],
            episodes: 1,
            steps: 3,
            ..EvalConfig::default()
        };
        let rows = run_sweep(&config, None, |_| {}).unwrap();
        let teams: Vec<(String, usize)> =
            rows.iter().map(|r| (r.team.label(), r.cameras)).collect();
        assert_eq!(teams, vec![("two_rings6".to_string(), 6), ("octagon8".to_string(), 8)]);
        let console = console_table(&summarize(&rows), &config);
        assert!(
            console.contains("blank, octagon8 (8 cameras), mean over [2] people:"),
            "{console}"
        );
        let parsed =
            EvalConfig::from_toml("cameras = []\ntopologies = [\"three_rings24\"]", "t.toml")
                .unwrap();
        assert_eq!(parsed.teams(), vec![Team::Topology(Topology::ThreeRings24)]);
    }

    /// A loader whose "checkpoints" name a scripted policy, standing in for the trainer's.
    struct ScriptedLoader;

    impl PolicyLoader for ScriptedLoader {
        fn load(&self, checkpoint: &Path, _env: &CrowdPoseEnv) -> Result<Box<dyn Policy>, String> {
            match checkpoint.to_str() {
                Some("rule_based.ckpt") => Ok(Box::new(RuleBasedFormation::default())),
                Some("fixed.ckpt") => Ok(Box::new(activepose_baselines::Fixed)),
                other => Err(format!("no policy stored in {other:?}")),
            }
        }
    }

    #[test]
    fn a_per_team_method_flies_each_size_with_its_own_policy_and_skips_the_others() {
        let per_team = Method::LearnedPerTeam {
            name: "Per team".into(),
            checkpoints: vec![
                TeamCheckpoint { cameras: 2, checkpoint: "fixed.ckpt".into() },
                TeamCheckpoint { cameras: 3, checkpoint: "rule_based.ckpt".into() },
            ],
        };
        let config = EvalConfig {
            methods: vec![Method::Fixed, Method::RuleBased, per_team.clone()],
            cameras: vec![2, 3, 4],
            humans: vec![3],
            episodes: 1,
            steps: 10,
            ..EvalConfig::default()
        };
        let rows = run_sweep(&config, Some(&ScriptedLoader), |_| {}).unwrap();
        assert_eq!(rows.len(), 3 + 3 + 2);
        assert_eq!(rows.len(), config.episode_count());
        let find = |method: &Method, cameras: usize| {
            rows.iter().find(|r| r.method == *method && r.cameras == cameras)
        };
        assert!(find(&per_team, 4).is_none(), "no policy for 4 cameras");
        // Size 3 flies the formation's policy, size 2 one that never moves.
        assert_eq!(
            find(&per_team, 3).unwrap().score.behaviour,
            find(&Method::RuleBased, 3).unwrap().score.behaviour
        );
        assert_ne!(
            find(&per_team, 2).unwrap().score.behaviour,
            find(&Method::RuleBased, 2).unwrap().score.behaviour
        );
        let summary = summarize(&rows);
        let md = summary_markdown(&summary, &pooled_behaviour(&rows), &config);
        assert!(md.contains("| Fixed | Rule-based | Per team |"), "{md}");
        // The console table leaves the per-team method out under the size it cannot fly.
        let console = console_table(&summary, &config);
        let four = console.split("4 cameras").nth(1).unwrap();
        assert!(
            !four.contains("Per team") && console.matches("Per team").count() == 2,
            "{console}"
        );
        let text = r#"methods = [{ learned_per_team = { name = "Ours", checkpoints = [{ cameras = 2, checkpoint = "a" }, { cameras = 3, checkpoint = "b" }] } }]"#;
        let parsed = EvalConfig::from_toml(text, "p.toml").unwrap();
        assert_eq!(parsed.methods[0].name(), "Ours");
        assert!(parsed.methods[0].runs_on(Team::Formation(3)));
        assert!(!parsed.methods[0].runs_on(Team::Formation(5)));
        let resolved = toml::to_string(&parsed).unwrap();
        assert_eq!(EvalConfig::from_toml(&resolved, "resolved").unwrap(), parsed);
        let twice = r#"methods = [{ learned_per_team = { name = "Ours", checkpoints = [{ cameras = 2, checkpoint = "a" }, { cameras = 2, checkpoint = "b" }] } }]"#;
        let error = EvalConfig::from_toml(twice, "p.toml").unwrap_err().to_string();
        assert!(error.contains("2 cameras twice"), "{error}");
    }

    /// The authors' protocol is a named setting: moving cameras aim at the target's true
    /// centre, passive ones never aim, and the sweep's tables say so; crowd_pose_v4's aiming
    /// comes only with that version.
    #[test]
    fn the_authors_ground_truth_aiming_is_a_named_setting_that_tables_name() {
        let config = EvalConfig::from_toml(
            "aim = \"ground_truth\"\nmethods = [\"fixed\", \"rule_based\"]",
            "gt.toml",
        )
        .unwrap();
        let scene = Arc::new(Scene::builtin("blank").unwrap());
        let setting = |method| episode::Setting {
            scene: &scene,
            method,
            team: Team::Formation(3),
            humans: 6,
            seed: 0,
        };
        let moving = episode::env_config(&setting(&Method::RuleBased), &config);
        assert_eq!(moving.world.aim, AimSource::GroundTruth);
        assert!(moving.action_masking, "crowd_pose_v5 and v6 masks every method");
        let passive = episode::env_config(&setting(&Method::Fixed), &config);
        assert_eq!(passive.world.aim, AimSource::Off);
        assert!(
            config.protocol_line().contains("the authors' protocol"),
            "{}",
            config.protocol_line()
        );
        assert!(EvalConfig::default().protocol_line().contains("crowd_pose_v6"));
        let v4_rule = EvalConfig::from_toml("aim = \"latest_estimate\"", "v4.toml");
        assert!(v4_rule.unwrap_err().to_string().contains("env_version"));
        let v4 = "env_version = \"crowd_pose_v4\"\naim = \"latest_estimate\"";
        assert!(!EvalConfig::from_toml(v4, "v4.toml").unwrap().masking());
    }

    #[test]
    fn action_masking_reaches_every_method_and_keeps_a_close_formation_further_away() {
        let close = Method::RuleBasedAt { name: "Close".into(), radius_m: 0.5, height_m: 1.0 };
        let config = EvalConfig {
            methods: vec![close.clone()],
            cameras: vec![3],
            humans: vec![6],
            episodes: 3,
            steps: 60,
            action_masking: Some(false),
            ..EvalConfig::default()
        };
        // Masking is crowd_pose_v5 and v6's default, and off by default in crowd_pose_v4.
        let masked = EvalConfig { action_masking: None, ..config.clone() };
        assert!(masked.masking());
        let v4 =
            EvalConfig { env_version: activepose_env::EnvVersion::CrowdPoseV4, ..masked.clone() };
        assert!(!v4.masking());
        let scene = Arc::new(Scene::builtin("blank").unwrap());
        let setting = episode::Setting {
            scene: &scene,
            method: &close,
            team: Team::Formation(3),
            humans: 6,
            seed: 0,
        };
        assert!(!episode::env_config(&setting, &config).action_masking);
        assert!(episode::env_config(&setting, &masked).action_masking);
        let closest = |config: &EvalConfig| -> f64 {
            let rows = run_sweep(config, None, |_| {}).unwrap();
            rows.iter().map(|r| r.score.min_camera_human_distance_m).sum::<f64>()
                / rows.len() as f64
        };
        let (free, safe) = (closest(&config), closest(&masked));
        assert!(safe > free, "closest approach {safe} m masked against {free} m");
    }

    #[test]
    fn learned_policies_plug_in_through_a_loader() {
        let learned = Method::Learned {
            name: "Learned".into(),
            checkpoint: "rule_based.ckpt".into(),
            ransac: false,
        };
        let config = EvalConfig {
            methods: vec![Method::RuleBased, learned.clone()],
            cameras: vec![3],
            humans: vec![3],
            episodes: 1,
            steps: 10,
            ..EvalConfig::default()
        };
        let rows = run_sweep(&config, Some(&ScriptedLoader), |_| {}).unwrap();
        assert_eq!(rows[1].method.name(), "Learned");
        assert_eq!(
            (rows[0].score.mpjpe_mm, &rows[0].score.behaviour),
            (rows[1].score.mpjpe_mm, &rows[1].score.behaviour),
            "the loaded policy drives the team like the built-in one"
        );
        let error = run_sweep(&config, None, |_| {}).unwrap_err().to_string();
        assert!(error.contains("Learned") && error.contains("loader"), "{error}");
        let missing = EvalConfig {
            methods: vec![Method::Learned {
                name: "Other".into(),
                checkpoint: "missing.ckpt".into(),
                ransac: false,
            }],
            ..config.clone()
        };
        let error = run_sweep(&missing, Some(&ScriptedLoader), |_| {}).unwrap_err().to_string();
        assert!(error.contains("missing.ckpt"), "{error}");
        let text = "methods = [\"fixed\", { learned = { name = \"CTCR\", checkpoint = \"runs/a.ckpt\" } }]";
        let parsed = EvalConfig::from_toml(text, "l.toml").unwrap();
        assert_eq!(parsed.methods[1].name(), "CTCR");
        assert!(!parsed.methods[1].uses_ransac());
        let text = "methods = [{ learned = { name = \"R\", checkpoint = \"a\", ransac = true } }]";
        let with_ransac = EvalConfig::from_toml(text, "r.toml").unwrap();
        assert!(with_ransac.methods[0].uses_ransac());
        let scene = Arc::new(Scene::builtin("blank").unwrap());
        let setting = episode::Setting {
            scene: &scene,
            method: &with_ransac.methods[0],
            team: Team::Formation(3),
            humans: 3,
            seed: 0,
        };
        let env = episode::env_config(&setting, &with_ransac);
        assert!(env.world.triangulation.ransac.is_some(), "the team triangulates with RANSAC");
        let resolved = toml::to_string(&parsed).unwrap();
        assert_eq!(
            EvalConfig::from_toml(&resolved, "resolved").unwrap(),
            parsed,
            "the resolved config reads back: {resolved}"
        );
    }

    #[test]
    fn bad_configs_name_the_field() {
        let error = EvalConfig::from_toml("cameras = [40]", "my.toml").unwrap_err().to_string();
        assert!(error.contains("my.toml") && error.contains("cameras"), "{error}");
        let error =
            EvalConfig::from_toml("methods = [\"telepathy\"]", "my.toml").unwrap_err().to_string();
        assert!(error.contains("telepathy"), "{error}");
        let error = EvalConfig::from_toml("methods = [\"fixed\", \"fixed\"]", "my.toml")
            .unwrap_err()
            .to_string();
        assert!(error.contains("twice"), "{error}");
        let error =
            EvalConfig::from_toml("topologies = [\"hexagon\"]", "my.toml").unwrap_err().to_string();
        assert!(error.contains("hexagon"), "{error}");
        let error = EvalConfig::from_toml("humans = [3, 3]", "my.toml").unwrap_err().to_string();
        assert!(error.contains("humans") && error.contains("twice"), "{error}");
        let error = EvalConfig::from_toml(
            "methods = [{ learned = { name = \"a,b\", checkpoint = \"x\" } }]",
            "my.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(error.contains("a,b"), "{error}");
        let same_scene = EvalConfig {
            scenes: vec![
                "blank".into(),
                concat!(env!("CARGO_MANIFEST_DIR"), "/../sim/scenes/blank.toml").into(),
            ],
            ..EvalConfig::default()
        };
        let error = match run_sweep(&same_scene, None, |_| {}) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("two scenes named blank"),
        };
        assert!(error.contains("distinct names"), "{error}");
        let error =
            EvalConfig::from_toml("rule_based_radius_m = 0.1", "my.toml").unwrap_err().to_string();
        assert!(error.contains("rule_based_radius_m") && error.contains("0.5..=10"), "{error}");
        assert_eq!(mean_std(&[1.0, 3.0]), (2.0, 2f64.sqrt()));
    }
}
