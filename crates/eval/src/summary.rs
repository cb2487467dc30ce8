//! Episodes into tables: mean and standard deviation per setting, the CSV files, the
//! paper-style Markdown tables and the pooled behaviour histograms.

use serde::{Deserialize, Serialize};

use crate::behaviour::{Behaviour, BehaviourHistograms};
use crate::{EpisodeRow, EvalConfig, Method, Team};

/// One setting's mean and standard deviation over its episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// Method.
    pub method: Method,
    /// Scene.
    pub scene: String,
    /// Team.
    pub team: Team,
    /// People.
    pub humans: usize,
    /// Episodes.
    pub episodes: usize,
    /// MPJPE mean and standard deviation over episodes, mm (episodes that reconstructed
    /// nothing have no MPJPE and are left out; see `mpjpe_episodes`).
    pub mpjpe_mm: (f64, f64),
    /// Episodes with an MPJPE (a reconstructed joint in some frame).
    pub mpjpe_episodes: usize,
    /// Success rate mean and standard deviation.
    pub success_rate_200mm: (f64, f64),
    /// PCK3D(150 mm) mean and standard deviation.
    pub pck3d_150mm: (f64, f64),
    /// Lost-joint ratio mean and standard deviation.
    pub lost_joint_ratio: (f64, f64),
}

/// Spearman's rank correlation of two equally long lists (ranks averaged over ties): 1 for
/// the same order, -1 for the reverse; NaN when either list is constant or shorter than 2.
///
/// # Panics
/// When the lengths differ.
pub fn spearman(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "two lists of one length");
    let ranks = |v: &[f64]| -> Vec<f64> {
        let mut order: Vec<usize> = (0..v.len()).collect();
        order.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        let mut r = vec![0.0; v.len()];
        let mut i = 0;
        while i < order.len() {
            let mut j = i;
            while j + 1 < order.len() && v[order[j + 1]] == v[order[i]] {
                j += 1;
            }
            for &k in &order[i..=j] {
                r[k] = (i + j) as f64 / 2.0;
            }
            i = j + 1;
        }
        r
    };
    let (ra, rb) = (ranks(a), ranks(b));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (ma, mb) = (mean(&ra), mean(&rb));
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let var = |v: &[f64], m: f64| v.iter().map(|x| (x - m).powi(2)).sum::<f64>();
    cov / (var(&ra, ma) * var(&rb, mb)).sqrt()
}

/// Mean and sample standard deviation of the finite values (NaN, NaN when there are none;
/// a standard deviation of 0 for one value).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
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

/// Groups rows by a key, keeping the order in which keys first appear.
pub(crate) fn group_by<K: PartialEq>(
    rows: &[EpisodeRow],
    key: impl Fn(&EpisodeRow) -> K,
) -> Vec<(K, Vec<&EpisodeRow>)> {
    let mut groups: Vec<(K, Vec<&EpisodeRow>)> = Vec::new();
    for row in rows {
        let k = key(row);
        match groups.iter_mut().find(|(g, _)| *g == k) {
            Some((_, members)) => members.push(row),
            None => groups.push((k, vec![row])),
        }
    }
    groups
}

/// Mean and standard deviation of one metric over a group of episodes.
pub(crate) fn stat(group: &[&EpisodeRow], metric: impl Fn(&EpisodeRow) -> f64) -> (f64, f64) {
    mean_std(&group.iter().map(|r| metric(r)).collect::<Vec<_>>())
}

/// Mean and standard deviation per setting, in the order settings first appear.
pub fn summarize(rows: &[EpisodeRow]) -> Vec<SummaryRow> {
    group_by(rows, |r| (r.method.clone(), r.scene.clone(), r.team, r.humans))
        .into_iter()
        .map(|((method, scene, team, humans), group)| SummaryRow {
            method,
            scene,
            team,
            humans,
            episodes: group.len(),
            mpjpe_mm: stat(&group, |r| r.score.mpjpe_mm),
            mpjpe_episodes: group.iter().filter(|r| r.score.mpjpe_mm.is_finite()).count(),
            success_rate_200mm: stat(&group, |r| r.score.success_rate_200mm),
            pck3d_150mm: stat(&group, |r| r.score.pck3d_150mm),
            lost_joint_ratio: stat(&group, |r| r.score.lost_joint_ratio),
        })
        .collect()
}

/// A CSV column: its name in the header, and how one row's cell is written.
type Column<T> = (&'static str, fn(&T) -> String);

/// `episodes.csv`'s columns before the behaviour means, each defined here once.
const EPISODE_COLUMNS: [Column<EpisodeRow>; 13] = [
    ("method", |r| r.method.name().to_owned()),
    ("scene", |r| r.scene.clone()),
    ("team", |r| r.team.label()),
    ("cameras", |r| r.cameras.to_string()),
    ("humans", |r| r.humans.to_string()),
    ("seed", |r| r.seed.to_string()),
    ("steps", |r| r.score.steps.to_string()),
    ("mpjpe_mm", |r| format!("{:.3}", r.score.mpjpe_mm)),
    ("success_rate_200mm", |r| format!("{:.4}", r.score.success_rate_200mm)),
    ("pck3d_150mm", |r| format!("{:.4}", r.score.pck3d_150mm)),
    ("lost_joint_ratio", |r| format!("{:.4}", r.score.lost_joint_ratio)),
    ("min_camera_human_distance_m", |r| format!("{:.3}", r.score.min_camera_human_distance_m)),
    ("team_reward_mean", |r| format!("{:.5}", r.score.team_reward_mean)),
];

/// `summary.csv`'s columns, each defined here once.
const SUMMARY_COLUMNS: [Column<SummaryRow>; 15] = [
    ("method", |s| s.method.name().to_owned()),
    ("scene", |s| s.scene.clone()),
    ("team", |s| s.team.label()),
    ("cameras", |s| s.team.cameras().to_string()),
    ("humans", |s| s.humans.to_string()),
    ("episodes", |s| s.episodes.to_string()),
    ("mpjpe_episodes", |s| s.mpjpe_episodes.to_string()),
    ("mpjpe_mm_mean", |s| format!("{:.3}", s.mpjpe_mm.0)),
    ("mpjpe_mm_std", |s| format!("{:.3}", s.mpjpe_mm.1)),
    ("success_rate_mean", |s| format!("{:.4}", s.success_rate_200mm.0)),
    ("success_rate_std", |s| format!("{:.4}", s.success_rate_200mm.1)),
    ("pck3d_150mm_mean", |s| format!("{:.4}", s.pck3d_150mm.0)),
    ("pck3d_150mm_std", |s| format!("{:.4}", s.pck3d_150mm.1)),
    ("lost_joint_ratio_mean", |s| format!("{:.4}", s.lost_joint_ratio.0)),
    ("lost_joint_ratio_std", |s| format!("{:.4}", s.lost_joint_ratio.1)),
];

/// The header names of `columns`, comma-separated.
fn csv_header<T>(columns: &[Column<T>]) -> String {
    columns.iter().map(|(name, _)| *name).collect::<Vec<_>>().join(",")
}

/// One row's cells of `columns`, comma-separated.
fn csv_cells<T>(columns: &[Column<T>], row: &T) -> String {
    columns.iter().map(|(_, cell)| cell(row)).collect::<Vec<_>>().join(",")
}

/// `episodes.csv`: one row per episode, every setting and metric, and the episode means of
/// the behaviour statistics.
pub fn episodes_csv(rows: &[EpisodeRow]) -> String {
    let mut out = csv_header(&EPISODE_COLUMNS);
    for b in Behaviour::ALL {
        out.push_str(&format!(",mean_{}", b.key()));
    }
    out.push('\n');
    for r in rows {
        out.push_str(&csv_cells(&EPISODE_COLUMNS, r));
        for b in Behaviour::ALL {
            out.push_str(&format!(",{:.3}", r.behaviour_mean(b)));
        }
        out.push('\n');
    }
    out
}

/// `summary.csv`: mean and standard deviation per setting.
pub fn summary_csv(summary: &[SummaryRow]) -> String {
    let mut out = csv_header(&SUMMARY_COLUMNS) + "\n";
    for s in summary {
        out.push_str(&csv_cells(&SUMMARY_COLUMNS, s));
        out.push('\n');
    }
    out
}

/// The behaviour histograms of each method and team, pooled over scenes, crowd sizes and
/// seeds, in the order they first appear.
pub fn pooled_behaviour(rows: &[EpisodeRow]) -> Vec<((Method, Team), BehaviourHistograms)> {
    group_by(rows, |r| (r.method.clone(), r.team))
        .into_iter()
        .map(|(key, group)| {
            let mut pooled = BehaviourHistograms::default();
            for row in group {
                pooled.merge(&row.score.behaviour);
            }
            (key, pooled)
        })
        .collect()
}

/// `histograms.csv`: per method, team and statistic, the count of every bin.
pub fn histograms_csv(pooled: &[((Method, Team), BehaviourHistograms)]) -> String {
    let mut out = String::from("method,team,metric,bin_low,bin_high,count\n");
    for ((method, team), histograms) in pooled {
        for b in Behaviour::ALL {
            let h = histograms.get(b);
            for (i, count) in h.counts.iter().enumerate() {
                let low = h.low + i as f64 * h.width;
                out.push_str(&format!(
                    "{},{},{},{low},{},{count}\n",
                    method.name(),
                    team.label(),
                    b.key(),
                    low + h.width
                ));
            }
        }
    }
    out
}

/// "1 person", "6 people".
fn people(n: usize) -> String {
    if n == 1 { "1 person".into() } else { format!("{n} people") }
}

fn table_header(out: &mut String, title: &str, first: &str, columns: &[&str]) {
    out.push_str(&format!("### {title}\n\n| {first} |"));
    for c in columns {
        out.push_str(&format!(" {c} |"));
    }
    out.push_str("\n|---:|");
    out.push_str(&"---:|".repeat(columns.len()));
    out.push('\n');
}

/// `summary.md`: per scene and number of people, MPJPE (mean ± std over episodes) and
/// success rate tables with methods as columns and teams as rows, like the paper's; then the
/// behaviour statistics per team and method.
pub fn summary_markdown(
    summary: &[SummaryRow],
    pooled: &[((Method, Team), BehaviourHistograms)],
    config: &EvalConfig,
) -> String {
    let mut out = String::new();
    let method_names: Vec<&str> = config.methods.iter().map(Method::name).collect();
    let mut scenes: Vec<&str> = summary.iter().map(|s| s.scene.as_str()).collect();
    scenes.dedup();
    type Pick = fn(&SummaryRow) -> (f64, f64);
    let metrics: [(&str, Pick, usize); 3] = [
        ("MPJPE (mm, lower is better)", |s| s.mpjpe_mm, 1),
        ("Success rate (200 mm)", |s| s.success_rate_200mm, 3),
        (
            "Lost-joint ratio (MPJPE leaves lost joints out; smoothing fills them)",
            |s| s.lost_joint_ratio,
            3,
        ),
    ];
    for scene in scenes {
        for &humans in &config.humans {
            for (title, pick, decimals) in metrics {
                table_header(
                    &mut out,
                    &format!("{scene}, {}: {title}", people(humans)),
                    "cameras",
                    &method_names,
                );
                for team in config.teams() {
                    out.push_str(&format!("| {} |", team.label()));
                    for method in &config.methods {
                        let row = summary.iter().find(|s| {
                            s.scene == scene
                                && s.humans == humans
                                && s.team == team
                                && s.method == *method
                        });
                        match row {
                            Some(row) => {
                                let (mean, std) = pick(row);
                                out.push_str(&format!(" {mean:.decimals$} ± {std:.decimals$}"));
                                if title.starts_with("MPJPE") && row.mpjpe_episodes < row.episodes {
                                    out.push_str(&format!(
                                        " (n = {} of {})",
                                        row.mpjpe_episodes, row.episodes
                                    ));
                                }
                                out.push_str(" |");
                            }
                            None => out.push_str(" - |"),
                        }
                    }
                    out.push('\n');
                }
                out.push('\n');
            }
        }
    }
    let columns: Vec<String> =
        Behaviour::ALL.iter().map(|b| format!("mean {}", b.title())).collect();
    let mut header: Vec<&str> = vec!["method"];
    header.extend(columns.iter().map(String::as_str));
    table_header(
        &mut out,
        "Behaviour (all scenes and crowd sizes pooled; histograms in histograms.csv)",
        "cameras",
        &header,
    );
    for ((method, team), histograms) in pooled {
        out.push_str(&format!("| {} | {} |", team.label(), method.name()));
        for b in Behaviour::ALL {
            out.push_str(&format!(" {:.2} |", histograms.get(b).mean()));
        }
        out.push('\n');
    }
    out
}

/// Per scene and team, each method's MPJPE and success rate, each the mean over the sweep's
/// crowd sizes of the per-setting means (the full tables are in summary.md). A method that
/// does not run on a team (a learned one made for other sizes) has no line under it.
pub fn console_table(summary: &[SummaryRow], config: &EvalConfig) -> String {
    let mut out = String::new();
    let mut scenes: Vec<&str> = summary.iter().map(|s| s.scene.as_str()).collect();
    scenes.dedup();
    let width = config.methods.iter().map(|m| m.name().len()).max().unwrap_or(6).max(6);
    for scene in scenes {
        for team in config.teams() {
            out.push_str(&format!(
                "{scene}, {}, mean over {:?} people:\n  {:<width$}  MPJPE (mm)  success (200 mm)\n",
                team.title(),
                config.humans,
                "method"
            ));
            for method in &config.methods {
                let rows: Vec<_> = summary
                    .iter()
                    .filter(|s| s.scene == scene && s.team == team && s.method == *method)
                    .collect();
                if rows.is_empty() {
                    continue;
                }
                let mean = |f: fn(&SummaryRow) -> f64| {
                    let v: Vec<f64> = rows.iter().map(|r| f(r)).filter(|x| x.is_finite()).collect();
                    v.iter().sum::<f64>() / v.len().max(1) as f64
                };
                out.push_str(&format!(
                    "  {:<width$}  {:>10.1}  {:>16.3}\n",
                    method.name(),
                    mean(|r| r.mpjpe_mm.0),
                    mean(|r| r.success_rate_200mm.0)
                ));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::spearman;

    #[test]
    fn spearman_reads_orders_and_ties() {
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[10.0, 20.0, 30.0]), 1.0);
        assert_eq!(spearman(&[1.0, 2.0, 3.0], &[3.0, 2.0, 1.0]), -1.0);
        // Ties share their ranks: [0.5, 0.5, 2] against [0, 1, 2].
        let tied = spearman(&[5.0, 5.0, 9.0], &[1.0, 2.0, 3.0]);
        assert!((tied - 0.866_025_403_784_438_6).abs() < 1e-12, "{tied}");
        assert!(spearman(&[1.0, 1.0], &[1.0, 2.0]).is_nan(), "a constant list has no order");
    }
}
