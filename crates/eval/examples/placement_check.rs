//! How much the placement search (`activepose place`) loses by standing its simulated subject
//! in the rig's own reconstruction instead of the truth: on a simulated recording that has the
//! truth (`examples/walk-rig`, made by the `walk_rig` example), the same grid is scored twice,
//! once from the RANSAC reconstruction of the keypoints (as the command does) and once from
//! the true poses, and the two rankings of the candidates are compared (docs/real-rigs.md,
//! "Where to add a camera").
//!
//! Run: `cargo run --release -p activepose-eval --example placement_check [DIR] [MIN_SCORE]`
//! (defaults examples/walk-rig, 0.3).

use std::path::PathBuf;

use activepose_eval::placement::{PlacementConfig, PlacementReport, place};
use activepose_eval::spearman;
use activepose_formats::anipose::read_calibration;
use activepose_formats::keypoints2d::{Keypoints2d, camera_files};
use activepose_pose::rig::triangulate_frames;
use activepose_pose::skeleton::{JOINT_COUNT, Joint};

/// `truth.csv` (`frame,joint,x,y,z`) as whole skeletons by frame.
fn read_truth(path: &PathBuf) -> Vec<[Option<[f64; 3]>; JOINT_COUNT]> {
    let text = std::fs::read_to_string(path).expect("truth.csv");
    let mut frames: Vec<[Option<[f64; 3]>; JOINT_COUNT]> = Vec::new();
    for line in text.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let frame: usize = cells[0].parse().expect("a frame number");
        let joint = Joint::ALL.iter().position(|j| j.name() == cells[1]).expect("a joint");
        let p: Vec<f64> = cells[2..5].iter().map(|c| c.parse().expect("a number")).collect();
        if frames.len() <= frame {
            frames.resize(frame + 1, [None; JOINT_COUNT]);
        }
        frames[frame][joint] = Some([p[0], p[1], p[2]]);
    }
    frames
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = PathBuf::from(args.first().map_or("examples/walk-rig", String::as_str));
    let min_score: f64 = args.get(1).map_or(0.3, |s| s.parse().expect("MIN_SCORE: a number"));
    let cameras = read_calibration(&dir.join("calibration.toml")).expect("the calibration");
    let names: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
    let files = camera_files(&dir.join("pose-2d"), &names).expect("a keypoint file per camera");
    let tracks: Vec<Vec<Vec<Option<[f64; 2]>>>> = files
        .iter()
        .map(|f| {
            let k = Keypoints2d::read(f).expect("keypoints");
            let index: Vec<usize> = Joint::ALL
                .iter()
                .map(|j| k.joints.iter().position(|n| n == j.name()).expect("the 14 joints"))
                .collect();
            k.frames
                .iter()
                .map(|frame| {
                    index
                        .iter()
                        .map(|&i| frame[i].filter(|d| d[2] >= min_score).map(|d| [d[0], d[1]]))
                        .collect()
                })
                .collect()
        })
        .collect();
    let reconstruction: Vec<[Option<[f64; 3]>; JOINT_COUNT]> =
        triangulate_frames(&cameras, &tracks, true)
            .iter()
            .map(|f| std::array::from_fn(|j| f[j].as_ref().map(|p| p.point)))
            .collect();
    let truth = read_truth(&dir.join("truth.csv"));
    let config = PlacementConfig::default();
    let from_rig = place(&cameras, &reconstruction, &config).expect("a placement");
    let from_truth = place(&cameras, &truth, &config).expect("a placement");
    let ctcr = |r: &PlacementReport| r.candidates.iter().map(|c| c.ctcr).collect::<Vec<f64>>();
    let (a, b) = (ctcr(&from_rig), ctcr(&from_truth));
    let (rank_rig, rank_truth) = (from_rig.ranking(), from_truth.ranking());
    let top = |r: &[usize]| r.iter().take(5).copied().collect::<Vec<_>>();
    let shared = top(&rank_rig).iter().filter(|k| top(&rank_truth).contains(k)).count();
    let where_true_best =
        rank_rig.iter().position(|&k| k == rank_truth[0]).expect("a candidate") + 1;
    let place_of = |k: usize| {
        let c = &from_rig.candidates[k];
        format!("{:.0} deg, {:.2} m out, {:.2} m up", c.azimuth_deg, c.radius_m, c.height_m)
    };
    println!(
        "{} candidates ({} of {} frames from the reconstruction, {} from the truth; default grid and {} draws):",
        a.len(),
        from_rig.frames.len(),
        reconstruction.len(),
        from_truth.frames.len(),
        config.draws
    );
    println!("| | from the rig's reconstruction | from the truth |");
    println!("|---|---|---|");
    println!("| subject's stature (m) | {:.2} | {:.2} |", from_rig.stature_m, from_truth.stature_m);
    println!(
        "| the rig alone: MPJPE (mm) | {:.1} | {:.1} |",
        from_rig.rig.mpjpe_mm.unwrap_or(f64::NAN),
        from_truth.rig.mpjpe_mm.unwrap_or(f64::NAN)
    );
    println!("| best place | {} | {} |", place_of(rank_rig[0]), place_of(rank_truth[0]));
    println!(
        "| best CTCR | {:.3} | {:.3} |",
        from_rig.candidates[rank_rig[0]].ctcr, from_truth.candidates[rank_truth[0]].ctcr
    );
    println!();
    println!(
        "Spearman of the candidates' CTCRs: {:.3}; best five shared: {shared} of 5; the truth's best is the reconstruction's number {where_true_best}.",
        spearman(&a, &b)
    );
}
