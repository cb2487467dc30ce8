//! Choosing a sweep's telling episodes (each method's best and worst) and running one of them
//! again step by step, for a recorder: episodes are seeded, so a replay repeats the sweep's
//! episode exactly (sampled learned actions included, as they are seeded per episode).

use std::sync::Arc;

use activepose_formats::recording::{EpisodeRecord, Recording, StepRecord};
use activepose_sim::scene::Scene;

use crate::episode::{self, ObservedStep};
use crate::{EpisodeRow, EvalConfig, EvalError, PolicyLoader, Team};

/// Where a chosen episode ranks within its method.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rank {
    /// Among the lowest MPJPE.
    Best,
    /// Among the highest MPJPE (an episode that never reconstructed a joint, MPJPE NaN,
    /// counts as the worst).
    Worst,
}

impl Rank {
    /// `best` or `worst`, for file names.
    pub fn key(self) -> &'static str {
        match self {
            Rank::Best => "best",
            Rank::Worst => "worst",
        }
    }
}

/// Per method (in the order methods first appear in `rows`), its `n` episodes of lowest
/// MPJPE, then its `n` of highest, best first and worst first; an episode is chosen once
/// (a method with fewer than `2 n` episodes gives each of them once). Ties keep the rows'
/// order.
pub fn best_and_worst(rows: &[EpisodeRow], n: usize) -> Vec<(Rank, &EpisodeRow)> {
    let mut methods: Vec<&crate::Method> = Vec::new();
    for row in rows {
        if !methods.contains(&&row.method) {
            methods.push(&row.method);
        }
    }
    let key = |row: &EpisodeRow| {
        if row.score.mpjpe_mm.is_nan() { f64::INFINITY } else { row.score.mpjpe_mm }
    };
    let mut chosen = Vec::new();
    for method in methods {
        let mut own: Vec<&EpisodeRow> = rows.iter().filter(|r| &r.method == method).collect();
        own.sort_by(|a, b| key(a).total_cmp(&key(b)));
        let best = n.min(own.len());
        let worst = n.min(own.len() - best);
        chosen.extend(own[..best].iter().map(|&r| (Rank::Best, r)));
        chosen.extend(own[own.len() - worst..].iter().rev().map(|&r| (Rank::Worst, r)));
    }
    chosen
}

/// Runs the episode of `row` (one of `config`'s sweep) again, showing every step to
/// `observe`, and returns its row, equal to `row` when the code is unchanged.
///
/// # Errors
/// A scene of `row` that `config` does not list, a learned policy that cannot be loaded, or
/// an environment error.
pub fn replay_episode(
    config: &EvalConfig,
    loader: Option<&dyn PolicyLoader>,
    row: &EpisodeRow,
    observe: &mut dyn FnMut(&ObservedStep<'_>),
) -> Result<EpisodeRow, EvalError> {
    let mut scene = None;
    for name in &config.scenes {
        let loaded = Scene::by_name_or_path(name)?;
        if loaded.config.name == row.scene {
            scene = Some(Arc::new(loaded));
            break;
        }
    }
    let scene = scene.ok_or_else(|| EvalError::InvalidConfig {
        source_name: "eval config".into(),
        field: "scenes".into(),
        value: format!("{:?}", config.scenes),
        allowed: format!("a list holding the episode's scene `{}`", row.scene),
    })?;
    let setting = episode::Setting {
        scene: &scene,
        method: &row.method,
        team: row.team,
        humans: row.humans,
        seed: row.seed,
    };
    episode::run_episode(&setting, config, loader, Some(observe))
}

/// Runs the episode of `row` again with a recorder (see [`replay_episode`]) and returns its
/// recording, made by `command`: every step, with what each camera received as its reward
/// and the estimate the episode was scored on.
///
/// # Errors
/// What [`replay_episode`] reports, or [`EvalError::NotReproducible`] when the episode ran
/// differently again.
pub fn record_episode(
    config: &EvalConfig,
    loader: Option<&dyn PolicyLoader>,
    row: &EpisodeRow,
    command: &str,
) -> Result<Recording, EvalError> {
    let mut recording: Option<Recording> = None;
    let replayed = replay_episode(config, loader, row, &mut |step| {
        let recording = recording.get_or_insert_with(|| {
            let mut fresh =
                Recording::new(step.world, command.to_owned(), row.method.name().to_owned())
                    .expect("a world's config serialises");
            fresh.episodes.push(EpisodeRecord { seed: row.seed, steps: Vec::new() });
            fresh
        });
        recording.episodes[0].steps.push(StepRecord::new(
            step.world,
            step.report,
            step.actions,
            step.rewards.iter().map(|&r| f64::from(r)).collect(),
            step.scored_estimate,
            step.predicted_target.clone(),
        ));
    })?;
    // Episodes are seeded, so the replay is the sweep's episode; a difference would file
    // another episode under this one's rank.
    let outcome =
        |r: &EpisodeRow| format!("{} steps, MPJPE {} mm", r.score.steps, r.score.mpjpe_mm);
    if replayed.score.steps != row.score.steps
        || replayed.score.mpjpe_mm.to_bits() != row.score.mpjpe_mm.to_bits()
    {
        return Err(EvalError::NotReproducible {
            method: row.method.name().to_owned(),
            seed: row.seed,
            replayed: outcome(&replayed),
            swept: outcome(row),
        });
    }
    Ok(recording.expect("an episode runs at least one step"))
}

/// The file name (without `.json`) of the recording of `row` at `rank`: method, rank, scene,
/// team, crowd and seed in lower-case letters, digits and `-`, e.g.
/// `fixed-ransac-ts-worst-school-gym-5cams-6h-seed3`.
pub fn recording_name(rank: Rank, row: &EpisodeRow) -> String {
    let slug = |text: &str| {
        let mut out = String::new();
        for c in text.chars() {
            if c.is_ascii_alphanumeric() {
                out.push(c.to_ascii_lowercase());
            } else if !out.ends_with('-') {
                out.push('-');
            }
        }
        out.trim_matches('-').to_owned()
    };
    let team = match row.team {
        Team::Formation(n) => format!("{n}cams"),
        Team::Topology(_) => row.team.label(),
    };
    format!(
        "{}-{}-{}-{team}-{}h-seed{}",
        slug(row.method.name()),
        rank.key(),
        slug(&row.scene),
        row.humans,
        row.seed
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Method, run_sweep};

    fn sweep() -> (EvalConfig, Vec<EpisodeRow>) {
        let config = EvalConfig {
            methods: vec![Method::Fixed, Method::FixedRansacTs],
            scenes: vec!["blank".into()],
            cameras: vec![2],
            humans: vec![4],
            episodes: 3,
            steps: 15,
            ..EvalConfig::default()
        };
        let rows = run_sweep(&config, None, |_| {}).unwrap();
        (config, rows)
    }

    #[test]
    fn each_method_gives_its_best_and_worst_episodes_once() {
        let (_, rows) = sweep();
        let chosen = best_and_worst(&rows, 1);
        assert_eq!(chosen.len(), 4, "2 methods x best and worst");
        for pair in chosen.chunks(2) {
            let ((best_rank, best), (worst_rank, worst)) = (pair[0], pair[1]);
            assert_eq!((best_rank, worst_rank), (Rank::Best, Rank::Worst));
            assert_eq!(best.method, worst.method);
            let own = rows.iter().filter(|r| r.method == best.method);
            for row in own {
                assert!(row.score.mpjpe_mm.is_nan() || best.score.mpjpe_mm <= row.score.mpjpe_mm);
                assert!(
                    worst.score.mpjpe_mm.is_nan() || worst.score.mpjpe_mm >= row.score.mpjpe_mm
                );
            }
        }
        // More than a method has: each of its 3 episodes once.
        let all = best_and_worst(&rows, 5);
        assert_eq!(all.len(), 6);
        assert_eq!(all.iter().filter(|(r, _)| *r == Rank::Worst).count(), 0);
        let two = best_and_worst(&rows, 2);
        assert_eq!(two.len(), 6, "2 best and the 1 left as worst, per method");
    }

    #[test]
    fn nan_counts_as_the_worst() {
        let (_, mut rows) = sweep();
        rows.truncate(3);
        rows[0].score.mpjpe_mm = f64::NAN;
        let chosen = best_and_worst(&rows, 1);
        assert_eq!(chosen[1].0, Rank::Worst);
        assert!(chosen[1].1.score.mpjpe_mm.is_nan());
        assert!(!chosen[0].1.score.mpjpe_mm.is_nan());
    }

    #[test]
    fn a_replay_repeats_the_sweeps_episode_and_shows_every_step() {
        let (config, rows) = sweep();
        for row in [&rows[1], &rows[4]] {
            let mut steps = Vec::new();
            let again = replay_episode(&config, None, row, &mut |s| {
                steps.push((s.report.step, s.actions.len(), s.scored_estimate.len()));
                assert!(s.predicted_target.is_none(), "scripted policies do not predict");
            })
            .unwrap();
            assert_eq!(&again, row);
            assert_eq!(steps.len(), row.score.steps);
            assert_eq!(steps[0], (1, 2, 14));
        }
        let elsewhere = EvalConfig { scenes: vec!["school_gym".into()], ..config };
        let error =
            replay_episode(&elsewhere, None, &rows[0], &mut |_| {}).unwrap_err().to_string();
        assert!(error.contains("blank"), "{error}");
    }

    #[test]
    fn a_recorded_episode_is_the_sweeps_and_reads_back() {
        let (config, rows) = sweep();
        let row = &rows[1];
        let recording = record_episode(&config, None, row, "activepose eval").unwrap();
        let steps = &recording.episodes[0].steps;
        assert_eq!((steps.len(), recording.episodes[0].seed), (row.score.steps, row.seed));
        assert_eq!(recording.policy.as_deref(), Some(row.method.name()));
        let text = recording.to_json().unwrap();
        let again = activepose_formats::recording::parse("r.json", &text).unwrap();
        assert_eq!(again.episodes[0].steps.len(), row.score.steps);
    }

    #[test]
    fn kept_recordings_have_plain_file_names() {
        let row = EpisodeRow {
            method: Method::FixedRansacTs,
            scene: "school_gym".into(),
            team: Team::Formation(5),
            cameras: 5,
            humans: 6,
            seed: 3,
            score: crate::EpisodeScore {
                steps: 10,
                mpjpe_mm: 50.0,
                success_rate_200mm: 1.0,
                pck3d_150mm: 1.0,
                lost_joint_ratio: 0.0,
                min_camera_human_distance_m: 2.0,
                team_reward_mean: 0.5,
                behaviour: crate::behaviour::BehaviourHistograms::default(),
            },
        };
        assert_eq!(
            recording_name(Rank::Worst, &row),
            "fixed-ransac-ts-worst-school-gym-5cams-6h-seed3"
        );
        let learned = EpisodeRow {
            method: Method::Learned {
                name: "MAPPO+CTCR (ours)".into(),
                checkpoint: "x".into(),
                ransac: false,
            },
            team: Team::Topology(activepose_sim::drone::Topology::Octagon8),
            ..row
        };
        assert_eq!(
            recording_name(Rank::Best, &learned),
            "mappo-ctcr-ours-best-school-gym-octagon8-6h-seed3"
        );
    }
}
