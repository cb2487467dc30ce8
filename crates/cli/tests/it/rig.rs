//! `activepose triangulate --rig`: the committed anipose example (examples/rig, made by its
//! make_example.py with aniposelib 0.8) triangulates to aniposelib's own numbers, and bad rigs
//! are refused by name.

use std::path::{Path, PathBuf};

use super::{cli, scratch};

fn example(file: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/rig")).join(file)
}

/// An anipose pose-3d CSV: its header and rows of cells (`NaN` as NaN).
fn read_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_owned).collect();
    let rows = lines
        .map(|l| {
            l.split(',').map(|c| if c == "NaN" { f64::NAN } else { c.parse().unwrap() }).collect()
        })
        .collect();
    (header, rows)
}

/// Our CSV against aniposelib's: the same columns, NaN where it has NaN, each point within
/// 1e-6 of its distance from the origin, each error within 1e-6 relative or 1e-6 px, the same
/// camera counts.
fn assert_matches(ours: &str, reference: &str) {
    let ((h1, a), (h2, b)) = (read_csv(ours), read_csv(reference));
    assert_eq!(h1, h2);
    assert_eq!(a.len(), b.len());
    let mut compared = 0;
    for (row_a, row_b) in a.iter().zip(&b) {
        for (pa, pb) in row_a[..row_a.len() - 1].chunks(5).zip(row_b[..row_b.len() - 1].chunks(5)) {
            assert_eq!(pa[0].is_nan(), pb[0].is_nan(), "{pa:?} against {pb:?}");
            assert_eq!(pa[4], pb[4], "cameras used: {pa:?} against {pb:?}");
            if pb[0].is_nan() {
                continue;
            }
            let norm = pb[..3].iter().map(|v| v * v).sum::<f64>().sqrt();
            let gap = (0..3).map(|k| (pa[k] - pb[k]).powi(2)).sum::<f64>().sqrt();
            assert!(gap <= 1e-6 * norm, "{pa:?} against {pb:?}");
            let tolerance = 1e-6 * pb[3] + 1e-6;
            assert!((pa[3] - pb[3]).abs() <= tolerance, "error {} against {}", pa[3], pb[3]);
            compared += 1;
        }
    }
    assert!(compared > 150, "only {compared} points compared");
}

#[test]
fn an_anipose_rig_triangulates_to_aniposelibs_points() {
    let dir = scratch("rig-example");
    for (flags, reference) in
        [("", "reference_triangulate.csv"), ("--ransac", "reference_ransac.csv")]
    {
        let out = dir.join(format!("ours{}.csv", flags.replace('-', "")));
        cli(&format!("triangulate {flags}"))
            .path("--rig", &example("calibration.toml"))
            .path("--keypoints", &example("keypoints"))
            .path("--output", &out)
            .ok();
        let ours = std::fs::read_to_string(&out).unwrap();
        assert_matches(&ours, &std::fs::read_to_string(example(reference)).unwrap());
    }
}

#[test]
fn a_rig_with_a_missing_camera_or_other_joints_is_refused_by_name() {
    let dir = scratch("rig-bad");
    std::fs::create_dir_all(dir.join("keypoints")).unwrap();
    for camera in ["A", "B", "C"] {
        let file = format!("vid-cam{camera}.csv");
        std::fs::copy(example("keypoints").join(&file), dir.join("keypoints").join(&file)).unwrap();
    }
    let triangulate = || {
        cli("triangulate")
            .path("--rig", &example("calibration.toml"))
            .path("--keypoints", &dir.join("keypoints"))
    };
    let error = triangulate().refused();
    assert!(error.contains("no .csv file whose name ends with camera `D`"), "{error}");
    let other = std::fs::read_to_string(example("keypoints/vid-camD.csv"))
        .unwrap()
        .replace("nose", "snout");
    std::fs::write(dir.join("keypoints/vid-camD.csv"), other).unwrap();
    let error = triangulate().refused();
    assert!(error.contains("vid-camD.csv") && error.contains("snout"), "{error}");
    // Renamed onto one name in every camera, the joints agree again.
    std::fs::write(dir.join("joints.toml"), "neck = \"neck\"\n").unwrap();
    let out = triangulate().path("--joints", &dir.join("joints.toml")).ok();
    let csv = String::from_utf8(out.stdout).unwrap();
    assert!(csv.starts_with("neck_x,neck_y,neck_z,neck_error,neck_ncams,fnum\n"), "{csv}");
    let error = cli("triangulate").path("--keypoints", &dir).refused();
    assert!(error.contains("--rig"), "{error}");
}

#[test]
fn ctcr_scores_each_rig_camera_against_the_rigs_own_reconstruction() {
    let out = cli("ctcr")
        .path("--rig", &example("calibration.toml"))
        .path("--keypoints", &example("keypoints"))
        .json();
    assert_eq!(out["cameras"], serde_json::json!(["A", "B", "C", "D"]));
    let frames = out["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 40, "every frame has a reference joint");
    for frame in frames {
        let shapley: Vec<f64> =
            frame["shapley"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let team = frame["team_reward"].as_f64().unwrap();
        // Efficiency: the Shapley values add up to the whole rig's reward.
        assert!((shapley.iter().sum::<f64>() - team).abs() < 1e-9, "{frame}");
        assert!((frame["ctcr"][0].as_f64().unwrap() - 4.0 * shapley[0]).abs() < 1e-12);
    }
    for held in out["held_out_reprojection_px"].as_array().unwrap() {
        assert!(held.as_f64().is_some_and(|v| v > 0.0 && v < 100.0), "{out}");
    }
    // The unit only rescales the errors: the same rig read as metres scores differently.
    let metres = cli("ctcr --unit-mm 1000")
        .path("--rig", &example("calibration.toml"))
        .path("--keypoints", &example("keypoints"))
        .json();
    assert_ne!(metres["mean_team_reward"], out["mean_team_reward"]);
    let error = cli("ctcr --unit-mm 0")
        .path("--rig", &example("calibration.toml"))
        .path("--keypoints", &example("keypoints"))
        .refused();
    assert!(error.contains("--unit-mm"), "{error}");
}

fn walk_rig(file: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/walk-rig")).join(file)
}

/// `place` on the committed walk-rig (four cameras, three bunched within 100 degrees and one
/// across, so the side between 230 and 340 degrees is open), on a small grid.
fn place() -> super::Cli {
    cli("place --min-score 0.3 --azimuth-step 90 --radii 3 --heights 2 --draws 1 --frames 8")
        .path("--rig", &walk_rig("calibration.toml"))
        .path("--keypoints", &walk_rig("pose-2d"))
}

#[test]
fn place_ranks_a_grid_of_candidates_and_draws_them() {
    let dir = scratch("place");
    let out = place().path("--out", &dir).ok();
    let printed = String::from_utf8(out.stdout).unwrap();
    assert!(printed.contains("8 of 200 frames simulated"), "{printed}");
    assert!(printed.contains("up from the cameras' image rows"), "{printed}");
    let csv = std::fs::read_to_string(dir.join("placement.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert_eq!(rows[0][0], "1");
    // The open side wins; CTCRs are ranked.
    assert_eq!(rows[0][1], "270", "{csv}");
    let ctcr: Vec<f64> = rows.iter().map(|r| r[10].parse().unwrap()).collect();
    assert!(ctcr.windows(2).all(|w| w[0] >= w[1]), "{ctcr:?}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("placement.json")).unwrap())
            .unwrap();
    assert_eq!(json["report"]["candidates"].as_array().unwrap().len(), 4);
    assert_eq!(json["report"]["up_source"], "camera_rows");
    assert_eq!(json["settings"]["like"], "A");
    let stature = json["report"]["stature_m"].as_f64().unwrap();
    assert!((1.5..2.0).contains(&stature), "the walker's 1.55-1.95 m: {stature}");
    for figure in ["placement.png", "placement.svg"] {
        assert!(std::fs::metadata(dir.join(figure)).unwrap().len() > 1000, "{figure}");
    }
    // The same seed, the same files.
    let again = scratch("place-again");
    place().path("--out", &again).ok();
    assert_eq!(std::fs::read_to_string(again.join("placement.csv")).unwrap(), csv);
}

#[test]
fn place_refuses_a_rig_without_the_skeletons_joints_or_a_camera_it_lacks() {
    let dir = scratch("place-bad");
    // The aniposelib example names six joints, not activepose's fourteen.
    let error = cli("place")
        .path("--rig", &example("calibration.toml"))
        .path("--keypoints", &example("keypoints"))
        .path("--out", &dir)
        .refused();
    assert!(error.contains("left_shoulder") && error.contains("--joints"), "{error}");
    let error = place().path("--out", &dir).arg("--like").arg("E").refused();
    assert!(error.contains("no camera `E`") && error.contains("A, B, C, D"), "{error}");
    let error = place().path("--out", &dir).arg("--unit-mm").arg("1000").refused();
    assert!(error.contains("--unit-mm"), "a subject 1800 m tall: {error}");
    let error = cli("place").path("--out", &dir).refused();
    assert!(error.contains("--rig"), "{error}");
}
