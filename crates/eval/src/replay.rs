//! Choosing a sweep's telling episodes (each method's best and worst) and running one of them
//! again step by step, for a recorder: episodes are seeded, so a replay repeats the sweep's
//! episode exactly (sampled learned actions included, as they are seeded per episode).

use std::sync::Arc;

use activepose_sim::scene::Scene;

use crate::episode::{self, ObservedStep};
use crate::{EpisodeRow, EvalConfig, EvalError, PolicyLoader};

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
        if row.mpjpe_mm.is_nan() {
            f64::INFINITY
        } else {
            row.mpjpe_mm
        }
    };
    let mut chosen = Vec::new();
    for method in methods {
        let mut own: Vec<&EpisodeRow> = rows.iter().filter(|r| &r.method == method).collect();
        own.sort_by(|a, b| key(a).total_cmp(&key(b)));
        let best = n.min(own.len());
        let worst = n.min(own.len() - best);
        chosen.extend(own[..best].iter().map(|&r| (Rank::Best, r)));
        chosen.extend(
            own[own.len() - worst..]
                .iter()
                .rev()
                .map(|&r| (Rank::Worst, r)),
        );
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
                assert!(row.mpjpe_mm.is_nan() || best.mpjpe_mm <= row.mpjpe_mm);
                assert!(worst.mpjpe_mm.is_nan() || worst.mpjpe_mm >= row.mpjpe_mm);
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
        rows[0].mpjpe_mm = f64::NAN;
        let chosen = best_and_worst(&rows, 1);
        assert_eq!(chosen[1].0, Rank::Worst);
        assert!(chosen[1].1.mpjpe_mm.is_nan());
        assert!(!chosen[0].1.mpjpe_mm.is_nan());
    }

    #[test]
    fn a_replay_repeats_the_sweeps_episode_and_shows_every_step() {
        let (config, rows) = sweep();
        for row in [&rows[1], &rows[4]] {
            let mut steps = Vec::new();
            let again = replay_episode(&config, None, row, &mut |s| {
                steps.push((s.report.step, s.actions.len(), s.scored_estimate.len()));
                assert!(
                    s.predicted_target.is_none(),
                    "scripted policies do not predict"
                );
            })
            .unwrap();
            assert_eq!(&again, row);
            assert_eq!(steps.len(), row.steps);
            assert_eq!(steps[0], (1, 2, 14));
        }
        let elsewhere = EvalConfig {
            scenes: vec!["school_gym".into()],
            ..config
        };
        let error = replay_episode(&elsewhere, None, &rows[0], &mut |_| {})
            .unwrap_err()
            .to_string();
        assert!(error.contains("blank"), "{error}");
    }
}
