//! `activepose calibrate`: how the detector model scores on clean views, COCO-style.

use activepose_geometry::{Camera, CameraPose, Intrinsics};
use activepose_sim::crowd::{Crowd, CrowdConfig};
use activepose_sim::perception::{DetectorConfig, detect, keypoint_ap, object_keypoint_similarity};
use glam::Vec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::flags;

/// Keypoint AP (COCO OKS, thresholds 0.50..0.95) of the detector model on clean views: one
/// person, nobody else, cameras at 2.5 m height all around at the given distances.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scene (its perception quality scales the noise).
    #[arg(long, default_value = "blank")]
    pub scene: String,
    /// Camera distances to the person, metres.
    #[arg(long, value_delimiter = ',', default_value = "3,5,8")]
    pub distances_m: Vec<f32>,
    /// Views per distance.
    #[arg(long, default_value_t = 500)]
    pub views: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

#[derive(Debug, Serialize)]
struct Row {
    distance_m: f32,
    mean_box_height_px: f32,
    keypoint_ap: f32,
    mean_oks: f32,
}

/// Runs the command.
///
/// # Errors
/// Bad flags.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let scene = flags::scene(&args.scene)?;
    if let Some(d) = args
        .distances_m
        .iter()
        .find(|d| !(**d > 0.5 && **d < 100.0))
    {
        return Err(flags::out_of_range("distances-m", d, "(0.5, 100) m").into());
    }
    flags::check_at_least("views", [args.views], 1)?;
    let crowd = Crowd::new(&scene, 1, &CrowdConfig::default(), args.seed)?;
    let person = crowd.target();
    let centre = person.pose.center();
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let mut rows = Vec::new();
    for &distance in &args.distances_m {
        let (mut similarities, mut heights) = (Vec::new(), Vec::new());
        for k in 0..args.views {
            let angle = std::f32::consts::TAU * k as f32 / args.views as f32;
            let position =
                centre.truncate().extend(2.5) + distance * Vec3::new(angle.cos(), angle.sin(), 0.0);
            let camera = Camera::from_pose(
                Intrinsics::default(),
                &CameraPose::looking_at(position, centre)?,
            );
            for d in detect(
                &camera,
                crowd.people(),
                &scene,
                &DetectorConfig::default(),
                &mut rng,
            ) {
                let truth = person.pose.joints.map(|p| camera.sees(p));
                similarities.push(object_keypoint_similarity(
                    &d.keypoints,
                    &truth,
                    d.bbox[2] * d.bbox[3],
                    0.3,
                ));
                heights.push(d.bbox[3]);
            }
        }
        let n = similarities.len().max(1) as f32;
        rows.push(Row {
            distance_m: distance,
            mean_box_height_px: heights.iter().sum::<f32>() / n,
            keypoint_ap: keypoint_ap(&similarities),
            mean_oks: similarities.iter().sum::<f32>() / n,
        });
    }
    println!("{}", serde_json::to_string_pretty(&rows)?);
    Ok(())
}
