//! Where the fixed cameras' worst reconstructions come from (issue 24, item 8).
//!
//! Replays passive cameras in Blank (3 cameras, 6 people, 20 seeds of 500 steps) twice: with
//! the team's estimate made as crowd_pose_v1..v3 made it (every DLT point kept) and as now
//! (joints behind a camera or outside the scene lost). Every joint the old estimate put more
//! than 1 m from the truth is sorted by its cause (a view holding another person after a ReID
//! swap, a guess at an occluded joint, or neither) and by whether the checks drop it; the
//! MPJPE (lost joints left out) of both estimates closes the report.
//!
//! Run: `cargo run --release -p activepose-eval --example implausible_joints [CAMERAS]`
use std::collections::BTreeMap;
use std::sync::Arc;

use activepose_pose::metrics::{FrameMetrics, LostJoints, MetricAccumulator};
use activepose_sim::crowd::HumanId;
use activepose_sim::scene::Scene;
use activepose_sim::world::{AimSource, StepReport, World, WorldConfig};

const SEEDS: u64 = 20;
const STEPS: usize = 500;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cameras: usize = std::env::args().nth(1).map_or(Ok(3), |s| s.parse())?;
    let scene = Arc::new(Scene::builtin("blank")?);
    let config = WorldConfig { cameras, humans: 6, aim: AimSource::Off, ..WorldConfig::default() };
    let min_confidence = config.triangulation.min_confidence;
    let stay = activepose_sim::actions::Actions::resting(Default::default(), cameras);
    let (mut old_metrics, mut new_metrics) =
        (MetricAccumulator::default(), MetricAccumulator::default());
    // (cause, dropped now) -> (joints, sum of their errors, largest error; metres)
    let mut far: BTreeMap<(&str, bool), (usize, f64, f64)> = BTreeMap::new();
    let mut two_view_angles = Vec::new();
    for seed in 0..SEEDS {
        let mut old = World::new(scene.clone(), config.clone().keeping_implausible_joints(), seed)?;
        let mut new = World::new(scene.clone(), config.clone(), seed)?;
        for _ in 0..STEPS {
            let (a, b) = (old.step(&stay)?, new.step(&stay)?);
            old_metrics.push(&frame(&a)?);
            new_metrics.push(&frame(&b)?);
            for (joint, error) in a.joint_errors_mm.iter().enumerate() {
                let Some(error) = error.filter(|e| *e > 1000.0) else {
                    continue;
                };
                let used: Vec<_> = a
                    .detections
                    .iter()
                    .enumerate()
                    .filter_map(|(camera, detections)| {
                        detections
                            .iter()
                            .find(|d| d.identity == HumanId(0))
                            .filter(|d| d.keypoints[joint].confidence > min_confidence)
                            .map(|d| (camera, d))
                    })
                    .collect();
                let cause = if used.iter().any(|(_, d)| d.true_identity != HumanId(0)) {
                    "another person's joint (ReID swap)"
                } else if used.iter().any(|(_, d)| !d.visible[joint]) {
                    "a guess at an occluded joint"
                } else {
                    "detector noise alone"
                };
                let entry = far.entry((cause, b.target_estimate[joint].is_none())).or_default();
                entry.0 += 1;
                entry.1 += f64::from(error) / 1000.0;
                entry.2 = entry.2.max(f64::from(error) / 1000.0);
                if let [(i, _), (k, _)] = used[..] {
                    let centres: Vec<_> =
                        old.drones().iter().map(|d| d.camera().center()).collect();
                    let truth = a.target_truth[joint];
                    two_view_angles
                        .push((truth - centres[i]).angle_between(truth - centres[k]).to_degrees());
                }
            }
        }
    }
    println!("Blank, {cameras} fixed cameras, 6 people, seeds 0..{SEEDS} x {STEPS} steps");
    println!("joints the v1..v3 estimate put more than 1 m from the truth:");
    println!(
        "  {:<36} {:>12} {:>8} {:>15} {:>15}",
        "cause", "dropped now", "joints", "mean error (m)", "max error (m)"
    );
    for ((cause, dropped), (count, sum, max)) in &far {
        let dropped = if *dropped { "yes" } else { "no" };
        let mean = sum / *count as f64;
        println!("  {cause:<36} {dropped:>12} {count:>8} {mean:>15.1} {max:>15.1}");
    }
    two_view_angles.sort_by(f32::total_cmp);
    if let Some(median) = two_view_angles.get(two_view_angles.len() / 2) {
        println!(
            "  {} of them from two views; the true rays of those two cameras meet at a median {median:.1} deg",
            two_view_angles.len()
        );
    }
    for (name, metrics) in [
        ("v1..v3 (every point kept)", &old_metrics),
        ("v4 (implausible joints lost)", &new_metrics),
    ] {
        let s = metrics.summary();
        println!(
            "MPJPE {name}: {:.1} mm, lost-joint ratio {:.3}",
            s.mpjpe_mm.unwrap_or(f64::NAN),
            s.lost_joint_ratio
        );
    }
    Ok(())
}

fn frame(report: &StepReport) -> Result<FrameMetrics, activepose_pose::PoseError> {
    FrameMetrics::new(&report.target_estimate, &report.target_truth, LostJoints::Exclude)
}
