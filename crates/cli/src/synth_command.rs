//! `activepose synth`: a synthetic multi-view input file, to try the other commands on.

use std::path::PathBuf;

use crate::input::InputError;
use crate::output;
use activepose_formats::camera::CameraRecord as RawCamera;
use activepose_formats::multiview::{RawInput, RawView};
use activepose_pose::synthetic::{SyntheticNoise, ring_scene};

/// Write a synthetic multi-view input file (to try the other commands on).
///
/// Write a synthetic input file for `triangulate` and `ctcr`: a 1.75 m person standing at
/// the origin, seen by cameras on a ring (alternately 2.5 m and 1.5 m high, aimed at the
/// person), with Gaussian pixel noise, dropped keypoints and confident outliers. The file
/// holds the ground truth too.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of cameras (2..=64).
    #[arg(long, default_value_t = 4)]
    pub cameras: usize,
    /// Ring radius, metres.
    #[arg(long, default_value_t = 4.0)]
    pub radius_m: f32,
    /// Pixel noise per axis, pixels.
    #[arg(long, default_value_t = 2.0)]
    pub pixel_sigma: f32,
    /// Probability that a keypoint is not detected.
    #[arg(long, default_value_t = 0.1)]
    pub dropout: f32,
    /// Probability that a detected keypoint is a confident outlier (up to 40 px off).
    #[arg(long, default_value_t = 0.05)]
    pub outlier_rate: f32,
    /// Seed of the noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the file here instead of standard output.
    #[arg(long)]
    pub output: Option<PathBuf>,
}

/// Runs the command.
///
/// # Errors
/// Bad flags and output failures.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let flag = |message: String| InputError { location: "flags".into(), message };
    if !(2..=64).contains(&args.cameras) {
        return Err(flag(format!("--cameras {} is outside 2..=64", args.cameras)).into());
    }
    if !(args.radius_m > 0.0 && args.radius_m.is_finite()) {
        return Err(flag(format!(
            "--radius-m {} must be a positive number of metres",
            args.radius_m
        ))
        .into());
    }
    for (name, p) in [("--dropout", args.dropout), ("--outlier-rate", args.outlier_rate)] {
        if !(0.0..=1.0).contains(&p) {
            return Err(flag(format!("{name} {p} is outside [0, 1]")).into());
        }
    }
    if !(args.pixel_sigma >= 0.0 && args.pixel_sigma.is_finite()) {
        return Err(flag(format!("--pixel-sigma {} must be >= 0 pixels", args.pixel_sigma)).into());
    }
    let noise = SyntheticNoise {
        pixel_sigma: args.pixel_sigma,
        dropout: args.dropout,
        outlier_rate: args.outlier_rate,
        ..SyntheticNoise::default()
    };
    let scene = ring_scene(args.cameras, args.radius_m, noise, args.seed);
    // f32 values written with their shortest decimal form (not the f64 widening's digits).
    let tidy = |x: f32| -> f64 { x.to_string().parse().expect("a float prints as a float") };
    let rows = |m: glam::Mat3| m.transpose().to_cols_array_2d().map(|row| row.map(tidy));
    let file = RawInput {
        cameras: scene
            .cameras
            .iter()
            .map(|c| RawCamera {
                k: rows(c.intrinsics.image_from_camera()),
                r: rows(c.camera_from_world.rotation),
                t: c.camera_from_world.translation.to_array().map(tidy),
            })
            .collect(),
        views: scene
            .keypoints
            .iter()
            .map(|view| RawView {
                keypoints: view
                    .iter()
                    .map(|k| [k.uv_px.x, k.uv_px.y, k.confidence].map(tidy))
                    .collect(),
            })
            .collect(),
        ground_truth: Some(scene.truth.iter().map(|p| p.to_array().map(tidy)).collect()),
    };
    output::write_json(&file, args.output.as_deref())
}
