//! `activepose calibrate`: how the detector model scores on clean views, per band of person
//! height, beside the published figures it was fitted to (`docs/detector-model.md`).

use activepose_sim::perception::calibration::{CalibrationSetup, calibrate};
use activepose_sim::perception::{DetectorConfig, DetectorModel};
use anyhow::Context;

use crate::flags;

/// Keypoint AP of the detector model on clean views (COCO-style).
///
/// Keypoint AP (COCO OKS with the segment area, thresholds 0.50..0.95), miss rate, median
/// pixel error and mean confidence of the detector model on clean views (one person, nobody
/// else, cameras all around at the given distances), and the ReID error rate of the same
/// views with a second person beside the first, per band of box height (< 32, 32-64, 64-128,
/// > 128 px), with the published ranges of each band (none is published for ReID).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scene (its perception quality scales the noise).
    #[arg(long, default_value = "blank")]
    pub scene: String,
    /// Horizontal camera distances to the person, metres (default: 1.6 to 14 m, every band).
    #[arg(long, value_delimiter = ',')]
    pub distances_m: Option<Vec<f32>>,
    /// Views per distance.
    #[arg(long, default_value_t = 200)]
    pub views: usize,
    /// Camera height, metres.
    #[arg(long, default_value_t = 1.5)]
    pub camera_height_m: f32,
    /// The detector model: `fitted` (the default), `crowd-pose-v2` (issue 12's fit) or
    /// `size-independent` (crowd_pose_v1's), for before/after comparisons.
    #[arg(long, value_parser = flags::serde_name::<DetectorModel>, default_value = "fitted")]
    pub detector_model: DetectorModel,
    /// A TOML file of `DetectorConfig` fields (unnamed fields keep their defaults), instead of
    /// `--detector-model`: to try other settings against the published ranges.
    #[arg(long)]
    pub detector: Option<std::path::PathBuf>,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Runs the command.
///
/// # Errors
/// Bad flags.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let scene = flags::scene(&args.scene)?;
    let defaults = CalibrationSetup::default();
    let distances_m = args.distances_m.clone().unwrap_or(defaults.distances_m);
    if let Some(d) = distances_m.iter().find(|d| !(**d > 0.5 && **d < 100.0)) {
        return Err(flags::out_of_range("distances-m", d, "(0.5, 100) m").into());
    }
    flags::check_at_least("views", [args.views], 1)?;
    if !(args.camera_height_m > 0.0 && args.camera_height_m < 50.0) {
        return Err(
            flags::out_of_range("camera-height-m", args.camera_height_m, "(0, 50) m").into()
        );
    }
    let config = match &args.detector {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            toml::from_str::<DetectorConfig>(&text)
                .with_context(|| format!("parsing {}", path.display()))?
        }
        None => args.detector_model.config(),
    };
    let setup = CalibrationSetup {
        distances_m,
        views: args.views,
        camera_height_m: args.camera_height_m,
        seed: args.seed,
    };
    let bands = calibrate(&scene, &config, &setup)?;
    println!("{}", serde_json::to_string_pretty(&bands)?);
    Ok(())
}
