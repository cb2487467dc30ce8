//! The detector model against published figures, per band of person height: keypoint AP
//! (COCO OKS), the person detector's miss rate and the median pixel error on clean views (one
//! person, nobody else, cameras all around), and the ReID error rate of the same views with a
//! second person standing beside the first, beside the ranges `docs/detector-model.md`
//! derives from the literature. `activepose calibrate` prints this; the tests pin it.
//!
//! ```
//! use activepose_sim::perception::DetectorConfig;
//! use activepose_sim::perception::calibration::{CalibrationSetup, calibrate};
//! use activepose_sim::scene::Scene;
//!
//! let scene = Scene::builtin("blank").unwrap();
//! let setup = CalibrationSetup { views: 20, ..CalibrationSetup::default() };
//! let bands = calibrate(&scene, &DetectorConfig::default(), &setup).unwrap();
//! assert_eq!(bands.len(), 4);
//! ```

use activepose_geometry::{Camera, CameraPose, Intrinsics};
use glam::Vec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::{
    DetectorConfig, box_overlap, detect, keypoint_ap, object_keypoint_similarity, person_box,
};
use crate::SimError;
use crate::crowd::{Crowd, CrowdConfig, HumanId, Person};
use crate::scene::Scene;

/// COCO scores keypoints against the person's *segment* area, not the box area. Where no
/// segment exists, CrowdPose's evaluation code (`crowdposetools/cocoeval.py`, copied into
/// xtcocotools and Ultralytics' pose validation) takes this constant share of the box area,
/// with no derivation published; OKS here uses `SEGMENT_SHARE_OF_BOX * box area`. A larger
/// share makes OKS kinder: the error budget scales with its square root
/// (`docs/detector-model.md`).
pub const SEGMENT_SHARE_OF_BOX: f32 = 0.53;

/// How far beside the person the second person of the ReID views stands, metres (across the
/// line of sight, so that their boxes overlap).
const COMPANION_OFFSET_M: f32 = 0.5;

/// Keypoints at or below this confidence count as not detected (the paper's threshold).
const MIN_CONFIDENCE: f32 = 0.3;

/// A band of person box heights and the published ranges the model is fitted to there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HeightBand {
    /// Short name, e.g. `"32-64"`.
    pub label: &'static str,
    /// Smallest box height in the band, pixels (inclusive).
    pub min_px: f32,
    /// Largest box height in the band, pixels (exclusive).
    pub max_px: f32,
    /// Keypoint AP range the published figures give for people of this size.
    pub published_keypoint_ap: [f32; 2],
    /// Miss-rate range of the person detector the published figures give.
    pub published_miss_rate: [f32; 2],
    /// ReID error-rate range for people of this size, where a published figure exists (none
    /// does yet: `docs/detector-model.md`, "Identity errors against person size").
    pub published_reid_error_rate: Option<[f32; 2]>,
    /// Where the ranges come from (details and conversions in `docs/detector-model.md`).
    pub evidence: &'static str,
}

/// The four bands of `docs/detector-model.md` with their published ranges (keypoint AP from
/// its pose table, miss rates from its fitted miss curve and that fit's spread; both printed by
/// `scripts/detector-evidence.py`).
pub const HEIGHT_BANDS: [HeightBand; 4] = [
    HeightBand {
        label: "<32",
        min_px: 0.0,
        max_px: 32.0,
        published_keypoint_ap: [0.0, 0.30],
        published_miss_rate: MISS_LT32,
        published_reid_error_rate: None,
        evidence: "no keypoint AP exists: COCO annotates no keypoints on people this small \
                   (segment area < 32^2, under about 69 px tall), so the range lies below the \
                   32-64 band's; misses: the miss curve fitted to CityPersons (Reasonable and \
                   small subsets, three detectors), bounded by TinyPerson's MR50 0.73-0.88",
    },
    HeightBand {
        label: "32-64",
        min_px: 32.0,
        max_px: 64.0,
        published_keypoint_ap: [0.28, 0.60],
        published_miss_rate: MISS_32_64,
        published_reid_error_rate: None,
        evidence: "no COCO figure at this size either; people of 69 px and more downsampled to \
                   64x48 input (about 51 px): HRNet-W32 AP 0.297, UDP 0.474, CAL 0.584 \
                   (Low-resolution human pose estimation, Pattern Recognition 2022), a \
                   pessimistic stand-in (16x12 heatmaps); misses: the fitted miss curve",
    },
    HeightBand {
        label: "64-128",
        min_px: 64.0,
        max_px: 128.0,
        published_keypoint_ap: [0.64, 0.74],
        published_miss_rate: MISS_64_128,
        published_reid_error_rate: None,
        evidence: "HRNet-W32: AP_M 0.708 at 256x192 (people 69-208 px at their own \
                   resolution; HRNet, CVPR 2019), AP_L 0.723 and AP_M 0.646 at 128x96 (people \
                   seen at about 102 and 69-102 px; DARK, CVPR 2020); misses: the fitted miss \
                   curve (CityPersons' small subset is 50-75 px)",
    },
    HeightBand {
        label: ">128",
        min_px: 128.0,
        max_px: f32::INFINITY,
        published_keypoint_ap: [0.70, 0.83],
        published_miss_rate: MISS_GT128,
        published_reid_error_rate: None,
        evidence: "HRNet-W32 COCO val2017: AP_M 0.708 (69-208 px, 256x192) to AP_L 0.827 \
                   (over 208 px, 384x288) (HRNet, CVPR 2019); misses: the fitted miss curve",
    },
];

/// Miss-rate ranges of the bands: the spread of the miss curves fitted to CityPersons (three
/// detectors, three assumed height distributions, the slopes the data allow), averaged over
/// each band's heights as `scripts/detector-evidence.py` prints them.
const MISS_LT32: [f32; 2] = [0.36, 0.65];
/// See [`MISS_LT32`].
const MISS_32_64: [f32; 2] = [0.18, 0.33];
/// See [`MISS_LT32`].
const MISS_64_128: [f32; 2] = [0.06, 0.19];
/// See [`MISS_LT32`].
const MISS_GT128: [f32; 2] = [0.02, 0.10];

/// Where the calibration cameras stand.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationSetup {
    /// Horizontal camera distances to the person, metres (each in `(0.5, 100)`).
    pub distances_m: Vec<f32>,
    /// Views per distance, spread evenly around the person (at least 1).
    pub views: usize,
    /// Camera height above the ground, metres.
    pub camera_height_m: f32,
    /// Seed of the person and of the detector noise.
    pub seed: u64,
}

impl Default for CalibrationSetup {
    fn default() -> Self {
        Self {
            distances_m: vec![1.6, 1.8, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0, 14.0],
            views: 200,
            camera_height_m: 1.5,
            seed: 0,
        }
    }
}

/// The model's figures in one band, beside the published ranges.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BandReport {
    /// The band and its published ranges.
    pub band: HeightBand,
    /// Views whose true box height fell in the band.
    pub views: usize,
    /// Mean true box height of those views, pixels.
    pub mean_box_height_px: f32,
    /// Share of those views in which the person was not detected.
    pub miss_rate: f32,
    /// COCO keypoint AP of the detections (OKS with the segment area; one person per image,
    /// so precision is the share at or above each threshold).
    pub keypoint_ap: f32,
    /// Median pixel distance between reported and true visible joints (confidence > 0.3).
    pub median_error_px: f32,
    /// The same errors as a share of the box height, median.
    pub median_error_share_of_height: f32,
    /// Mean confidence of visible joints.
    pub mean_visible_confidence: f32,
    /// Views of the band, with a second person beside the first, in which both were detected
    /// with overlapping boxes (the case where the model's ReID can err).
    pub reid_views: usize,
    /// Share of those views in which the first person carried the wrong identity.
    pub reid_error_rate: f32,
}

/// Runs the calibration views and reports each band of [`HEIGHT_BANDS`].
///
/// # Errors
/// [`SimError::InvalidField`] for a distance outside `(0.5, 100)` m, no views, a camera height
/// outside `(0, 50)` m or an invalid detector config.
pub fn calibrate(
    scene: &Scene,
    config: &DetectorConfig,
    setup: &CalibrationSetup,
) -> Result<Vec<BandReport>, SimError> {
    let fail = |field: &str, value: String, allowed: &str| {
        SimError::invalid_field("calibration setup", field, value, allowed)
    };
    config.validate()?;
    if let Some(d) = setup.distances_m.iter().find(|d| !(**d > 0.5 && **d < 100.0)) {
        return Err(fail("distances_m", d.to_string(), "(0.5, 100) m"));
    }
    if setup.views == 0 {
        return Err(fail("views", "0".into(), "at least 1"));
    }
    if !(setup.camera_height_m > 0.0 && setup.camera_height_m < 50.0) {
        let value = setup.camera_height_m.to_string();
        return Err(fail("camera_height_m", value, "(0, 50) m"));
    }
    let crowd = Crowd::new(scene, 1, &CrowdConfig::default(), setup.seed)?;
    let person = crowd.target();
    let centre = person.pose.center();
    let mut rng = ChaCha8Rng::seed_from_u64(setup.seed);
    // The ReID views draw from a stream of their own, so that they leave the clean views'
    // figures as they were.
    let mut reid_rng = ChaCha8Rng::seed_from_u64(setup.seed ^ 0x5e_ed0f_5e1d);
    let mut tallies = vec![Tally::default(); HEIGHT_BANDS.len()];
    for &distance in &setup.distances_m {
        for k in 0..setup.views {
            let angle = std::f32::consts::TAU * k as f32 / setup.views as f32;
            let position = centre.truncate().extend(setup.camera_height_m)
                + distance * Vec3::new(angle.cos(), angle.sin(), 0.0);
            let pose = CameraPose::looking_at(position, centre)
                .map_err(|e| fail("distances_m", distance.to_string(), &e.to_string()))?;
            let camera = Camera::from_pose(Intrinsics::default(), &pose);
            let Some(bbox) = person_box(&camera, person) else {
                continue;
            };
            let Some(band) =
                HEIGHT_BANDS.iter().position(|b| b.min_px <= bbox[3] && bbox[3] < b.max_px)
            else {
                continue;
            };
            let tally = &mut tallies[band];
            tally.views += 1;
            tally.height_sum += bbox[3];
            let beside = Vec3::new(-angle.sin(), angle.cos(), 0.0) * COMPANION_OFFSET_M;
            let pair = [person.clone(), companion(person, beside)];
            let labelled = detect(&camera, &pair, scene, config, &mut reid_rng);
            if let [a, b] = labelled.as_slice()
                && box_overlap(a.bbox, b.bbox) > 0.0
            {
                let first = if a.true_identity == person.id { a } else { b };
                tally.reid_views += 1;
                tally.reid_errors += usize::from(first.identity != first.true_identity);
            }
            let detections = detect(&camera, crowd.people(), scene, config, &mut rng);
            let Some(d) = detections.first() else {
                continue;
            };
            let truth = person.pose.joints.map(|p| camera.sees(p));
            let segment_area = SEGMENT_SHARE_OF_BOX * bbox[2] * bbox[3];
            tally.similarities.push(object_keypoint_similarity(
                &d.keypoints,
                &truth,
                segment_area,
                MIN_CONFIDENCE,
            ));
            for ((t, visible), keypoint) in truth.iter().zip(d.visible).zip(&d.keypoints) {
                let (Some(t), true) = (t, visible) else {
                    continue;
                };
                tally.confidences.push(keypoint.confidence);
                if keypoint.confidence > MIN_CONFIDENCE {
                    let error = keypoint.uv_px.distance(*t);
                    tally.errors_px.push(error);
                    tally.error_shares.push(error / bbox[3]);
                }
            }
        }
    }
    Ok(HEIGHT_BANDS
        .iter()
        .zip(tallies)
        .map(|(band, mut t)| {
            let views = t.views.max(1) as f32;
            BandReport {
                band: *band,
                views: t.views,
                mean_box_height_px: t.height_sum / views,
                miss_rate: 1.0 - t.similarities.len() as f32 / views,
                keypoint_ap: keypoint_ap(&t.similarities),
                median_error_px: median(&mut t.errors_px),
                median_error_share_of_height: median(&mut t.error_shares),
                mean_visible_confidence: t.confidences.iter().sum::<f32>()
                    / t.confidences.len().max(1) as f32,
                reid_views: t.reid_views,
                reid_error_rate: t.reid_errors as f32 / t.reid_views.max(1) as f32,
            }
        })
        .collect())
}

/// What one band collects.
#[derive(Debug, Clone, Default)]
struct Tally {
    views: usize,
    height_sum: f32,
    similarities: Vec<f32>,
    errors_px: Vec<f32>,
    error_shares: Vec<f32>,
    confidences: Vec<f32>,
    reid_views: usize,
    reid_errors: usize,
}

/// A second person: `person` moved by `offset` (metres, world frame), with the next identity.
fn companion(person: &Person, offset: Vec3) -> Person {
    let mut other = person.clone();
    other.id = HumanId(person.id.0 + 1);
    other.position += offset.truncate();
    other.goal += offset.truncate();
    let pose = &mut other.pose;
    for joint in &mut pose.joints {
        *joint += offset;
    }
    pose.neck += offset;
    pose.head_top += offset;
    pose.pelvis += offset;
    other
}

/// The median of `values` (reordered); 0 when empty.
fn median(values: &mut [f32]) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f32::total_cmp);
    values[values.len() / 2]
}
