//! How close the ground-truth-free ranking of a rig's cameras (`activepose ctcr --rig`: CTCR
//! against the whole rig's RANSAC reconstruction, and the held-out reprojection error) comes
//! to the true one (CTCR against the ground truth), on simulated fixed rigs that have the
//! truth: docs/real-rigs.md, "How good is the ranking without a ground truth".
//!
//! Each rig is `CAMERAS` fixed cameras placed at random in Blank's camera box looking at the
//! area's centre (the world's random placement, one episode seed per rig), never moving or
//! turning, watching `HUMANS` people walk for `STEPS` steps. For every camera it averages over
//! the steps the world's CTCR (the ground truth's) and the rig's own (pose::rig), then compares
//! the two rankings by Spearman's rank correlation, and the true ranking with the held-out
//! reprojection errors' (lower is better).
//!
//! Run: `cargo run --release -p activepose-eval --example rig_ranking [RIGS] [STEPS] [CAMERAS]
//! [HUMANS]` (defaults 50, 200, 5, 4).

use std::sync::Arc;

use activepose_eval::placement::rig_camera;
use activepose_eval::spearman;
use activepose_pose::reward::RewardConfig;
use activepose_pose::rig::contributions::{frame_contributions, held_out_reprojection};
use activepose_pose::rig::{RigCamera, triangulate_ransac};
use activepose_sim::actions::Actions;
use activepose_sim::crowd::HumanId;
use activepose_sim::perception::labelled_keypoints;
use activepose_sim::scene::Scene;
use activepose_sim::world::{AimSource, Placement, World, WorldConfig};

fn main() {
    let args: Vec<usize> =
        std::env::args().skip(1).map(|a| a.parse().expect("whole numbers")).collect();
    let arg = |i: usize, default: usize| args.get(i).copied().unwrap_or(default);
    let (rigs, steps, cameras, humans) = (arg(0, 50), arg(1, 200), arg(2, 5), arg(3, 4));
    let scene = Arc::new(Scene::builtin("blank").expect("built in"));
    let config = WorldConfig {
        cameras,
        humans,
        placement: Placement::Random,
        aim: AimSource::Off,
        ..WorldConfig::default()
    };
    let reward = RewardConfig::default();
    let min_confidence = 0.3;
    let (mut by_ctcr, mut by_held_out, mut top_ctcr, mut top_held_out) =
        (Vec::new(), Vec::new(), 0, 0);
    for rig in 0..rigs {
        let mut world =
            World::new(scene.clone(), config.clone(), rig as u64).expect("a valid world");
        let rest = Actions::resting(config.action_space, cameras);
        let rig_cameras: Vec<RigCamera> = world
            .drones()
            .iter()
            .enumerate()
            .map(|(i, d)| rig_camera(&d.camera(), format!("{i}")))
            .collect();
        let extrinsics: Vec<_> = rig_cameras.iter().map(RigCamera::extrinsics).collect();
        let mut truth_sum = vec![0.0; cameras];
        let mut free_sum = vec![0.0; cameras];
        let (mut truth_steps, mut free_steps) = (0, 0);
        let mut tracks: Vec<Vec<Vec<Option<[f64; 2]>>>> = vec![Vec::new(); cameras];
        for _ in 0..steps {
            let report = world.step(&rest).expect("resting is valid");
            for (i, c) in report.ctcr.iter().enumerate() {
                truth_sum[i] += c;
            }
            truth_steps += 1;
            let keypoints = labelled_keypoints(&report.detections, HumanId(0));
            let pixels: Vec<Vec<Option<[f64; 2]>>> = keypoints
                .iter()
                .map(|joints| {
                    joints
                        .iter()
                        .map(|k| {
                            (k.confidence > min_confidence)
                                .then(|| [f64::from(k.uv_px.x), f64::from(k.uv_px.y)])
                        })
                        .collect()
                })
                .collect();
            let joints = pixels[0].len();
            let reference: Vec<Option<[f64; 3]>> = (0..joints)
                .map(|j| {
                    let views: Vec<_> = pixels.iter().map(|p| p[j]).collect();
                    triangulate_ransac(&rig_cameras, &views, 2).map(|r| r.point)
                })
                .collect();
            let undistorted: Vec<Vec<Option<[f64; 2]>>> = rig_cameras
                .iter()
                .zip(&pixels)
                .map(|(c, p)| p.iter().map(|p| p.map(|p| c.undistort(p))).collect())
                .collect();
            if let Some(c) =
                frame_contributions(&extrinsics, &undistorted, &reference, 1000.0, &reward)
                    .expect("few cameras")
            {
                for (i, v) in c.ctcr.iter().enumerate() {
                    free_sum[i] += v;
                }
                free_steps += 1;
            }
            for (track, p) in tracks.iter_mut().zip(pixels) {
                track.push(p);
            }
        }
        if free_steps == 0 {
            continue;
        }
        let truth: Vec<f64> = truth_sum.iter().map(|v| v / truth_steps as f64).collect();
        let free: Vec<f64> = free_sum.iter().map(|v| v / free_steps as f64).collect();
        let held: Vec<f64> = held_out_reprojection(&rig_cameras, &tracks)
            .iter()
            .map(|e| -e.unwrap_or(f64::INFINITY))
            .collect();
        let argmax =
            |v: &[f64]| (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).expect("cameras");
        by_ctcr.push(spearman(&truth, &free));
        by_held_out.push(spearman(&truth, &held));
        top_ctcr += usize::from(argmax(&truth) == argmax(&free));
        top_held_out += usize::from(argmax(&truth) == argmax(&held));
    }
    let summary = |v: &mut Vec<f64>| {
        v.retain(|x| x.is_finite());
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (mean, v[v.len() / 2], v.iter().filter(|x| **x >= 0.999).count(), v.len())
    };
    let (m1, med1, perfect1, n1) = summary(&mut by_ctcr);
    let (m2, med2, perfect2, n2) = summary(&mut by_held_out);
    println!(
        "{rigs} rigs of {cameras} fixed cameras at random in Blank, {humans} people, {steps} steps each (seeds 0..{}):",
        rigs - 1
    );
    println!();
    println!(
        "| ranking without the truth | Spearman with the true CTCR ranking: mean | median | rigs ranked exactly | rigs whose best camera it names |"
    );
    println!("|---|---:|---:|---:|---:|");
    println!(
        "| CTCR against the rig's RANSAC reconstruction | {m1:.3} | {med1:.3} | {perfect1} of {n1} | {top_ctcr} of {n1} |"
    );
    println!(
        "| held-out reprojection error (lower ranks higher) | {m2:.3} | {med2:.3} | {perfect2} of {n2} | {top_held_out} of {n2} |"
    );
}
