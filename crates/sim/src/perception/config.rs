//! [`DetectorConfig`]: every number of the detector model, with its units and allowed range.

use activepose_geometry::named_fields;
use serde::{Deserialize, Serialize};

use crate::SimError;

/// Detector model settings. The defaults are the starting values of docs/paper.md
/// ("Perception"), with the size dependence (noise, confident outliers, confidence, misses)
/// fitted to the published figures gathered in `docs/detector-model.md`;
/// `activepose calibrate` prints the fit per band of person height beside those figures.
///
/// Size enters through the person's box height `h` in pixels and one ratio
/// `r(h) = (size_reference_px / h)^size_exponent`: the relative noise is
/// `noise_scale * (1 + r)` and the *smallness* `r / (1 + r)` (0 for a large person, 1/2 at
/// `size_reference_px`, towards 1 for a tiny one) scales the extra confident outliers and the
/// fall of confidence.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// Calibration constant `c` of the pixel noise of a large person: the noise's standard
    /// deviation per axis as a multiple of `2 k_j s` (`k_j` the joint's COCO sigma, `s` the
    /// square root of the box area). Unitless.
    pub noise_scale: f32,
    /// Pixel floor `sigma0` of the noise, pixels.
    pub pixel_floor_px: f32,
    /// Box height at which the relative noise doubles and the smallness is 1/2, pixels
    /// (`0` switches the size dependence of noise, outliers and confidence off).
    pub size_reference_px: f32,
    /// Exponent of the size ratio `r(h) = (size_reference_px / h)^size_exponent`. Unitless.
    pub size_exponent: f32,
    /// Confidence range of visible joints of a large, unoccluded person.
    pub visible_confidence: [f32; 2],
    /// Fall of a visible joint's confidence per unit of smallness (confidence units).
    pub small_confidence_drop: f32,
    /// Fall of a visible joint's confidence per unit share of the person's joints hidden
    /// (confidence units).
    pub hidden_confidence_drop: f32,
    /// Probability that a visible joint of a person of any size is a confident wrong guess
    /// (displaced by `outlier_displacement`): the heavy tail of a pose network's error that
    /// MPII's PCKh at two thresholds shows (`docs/detector-model.md`).
    pub visible_outlier_probability: f32,
    /// Extra probability, for a person of smallness 1, that a visible joint is a confident
    /// wrong guess; it scales with the smallness and adds to `visible_outlier_probability`.
    pub small_outlier_probability: f32,
    /// Share of occluded joints reported with a low confidence (dropped by the threshold).
    pub occluded_drop_share: f32,
    /// Confidence range of those dropped guesses.
    pub occluded_low_confidence: [f32; 2],
    /// Confidence range of the confident wrong guesses (for occluded and for small visible
    /// joints).
    pub outlier_confidence: [f32; 2],
    /// Displacement of a confident wrong guess, as a share of the box height (range).
    pub outlier_displacement: [f32; 2],
    /// Share of the confident wrong guesses of a joint hidden by another person that land on
    /// that person's same joint (where it is in the image) instead of a displaced point.
    pub occluder_outlier_share: f32,
    /// Probability that a left/right joint pair is swapped in a detection.
    pub swap_probability: f32,
    /// Whether a person's own torso hides their limbs and face.
    pub self_occlusion: bool,
    /// People whose box is shorter than this are always missed, pixels.
    pub min_box_height_px: f32,
    /// Box height at which the person detector misses half of the people, pixels: the miss
    /// probability is `1 / (1 + (h / miss_half_height_px)^miss_slope)` (`0`: no size misses).
    pub miss_half_height_px: f32,
    /// Steepness of the miss probability's fall with box height. Unitless.
    pub miss_slope: f32,
    /// People with a smaller share of visible joints are missed with `occluded_miss_probability`.
    pub min_visible_share: f32,
    /// Probability of missing a mostly hidden person.
    pub occluded_miss_probability: f32,
    /// ReID error probability, for a detection overlapping another, in a scene whose people
    /// look entirely different.
    pub reid_base_error: f32,
    /// Extra ReID error probability per unit of the scene's appearance similarity.
    pub reid_similarity_error: f32,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            noise_scale: 0.10,
            pixel_floor_px: 1.0,
            size_reference_px: 30.0,
            size_exponent: 2.0,
            visible_confidence: [0.6, 1.0],
            small_confidence_drop: 0.3,
            hidden_confidence_drop: 0.2,
            visible_outlier_probability: 0.07,
            small_outlier_probability: 0.05,
            occluded_drop_share: 0.85,
            occluded_low_confidence: [0.05, 0.3],
            outlier_confidence: [0.5, 0.9],
            outlier_displacement: [0.05, 0.3],
            occluder_outlier_share: 0.5,
            swap_probability: 0.03,
            self_occlusion: false,
            min_box_height_px: 12.0,
            miss_half_height_px: 20.0,
            miss_slope: 1.5,
            min_visible_share: 0.2,
            occluded_miss_probability: 0.7,
            reid_base_error: 0.01,
            reid_similarity_error: 0.1,
        }
    }
}

/// The detector models this version knows by name (`--detector-model` of `activepose simulate`
/// and `calibrate`), for before/after comparisons.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectorModel {
    /// [`DetectorConfig::default`]: noise, outliers, confidence and misses by person size,
    /// fitted to the evidence of the repository's docs/detector-model.md.
    Fitted,
    /// [`DetectorConfig::crowd_pose_v2`]: the detector of crowd_pose_v2 (issue 12's fit).
    CrowdPoseV2,
    /// [`DetectorConfig::size_independent`]: the detector of crowd_pose_v1, before issue 12.
    SizeIndependent,
}

impl DetectorModel {
    /// The detector config of this model.
    pub fn config(self) -> DetectorConfig {
        match self {
            DetectorModel::Fitted => DetectorConfig::default(),
            DetectorModel::CrowdPoseV2 => DetectorConfig::crowd_pose_v2(),
            DetectorModel::SizeIndependent => DetectorConfig::size_independent(),
        }
    }
}

impl DetectorConfig {
    /// The detector model before its size dependence (the detector of crowd_pose_v1 and
    /// before): relative noise, confidence and misses the same at every size above
    /// `min_box_height_px`. For before/after comparisons (`activepose calibrate
    /// --detector-model size-independent`); reproduces crowd_pose_v1's episodes bit for bit.
    pub fn size_independent() -> Self {
        Self {
            noise_scale: 0.22,
            pixel_floor_px: 1.5,
            size_reference_px: 0.0,
            small_confidence_drop: 0.0,
            hidden_confidence_drop: 0.0,
            visible_outlier_probability: 0.0,
            small_outlier_probability: 0.0,
            miss_half_height_px: 0.0,
            ..Self::default()
        }
    }

    /// The detector of crowd_pose_v2 (issue 12's fit, before issue 18 corrected its
    /// evidence): Gaussian noise without a heavy tail for visible joints, and the steeper miss
    /// curve. For before/after comparisons (`--detector-model crowd-pose-v2`); reproduces
    /// crowd_pose_v2's episodes bit for bit.
    pub fn crowd_pose_v2() -> Self {
        Self {
            noise_scale: 0.21,
            pixel_floor_px: 1.0,
            visible_outlier_probability: 0.0,
            miss_half_height_px: 26.0,
            miss_slope: 3.0,
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] naming the first bad field, its value and the allowed range.
    pub fn validate(&self) -> Result<(), SimError> {
        let fail = |field: &str, value: String, allowed: &str| {
            SimError::invalid_field("detector config", field, value, allowed)
        };
        for (field, value) in named_fields!(self; noise_scale, pixel_floor_px, size_reference_px,
            min_box_height_px, miss_half_height_px)
        {
            if !(value >= 0.0 && value.is_finite()) {
                return Err(fail(field, value.to_string(), "[0, inf)"));
            }
        }
        for (field, value, hi) in
            [("size_exponent", self.size_exponent, 8.0), ("miss_slope", self.miss_slope, 16.0)]
        {
            if !(value > 0.0 && value <= hi) {
                return Err(fail(field, value.to_string(), &format!("(0, {hi}]")));
            }
        }
        for (field, value) in named_fields!(self; small_confidence_drop, hidden_confidence_drop,
            visible_outlier_probability, small_outlier_probability, occluded_drop_share,
            occluder_outlier_share, swap_probability, min_visible_share, occluded_miss_probability,
            reid_base_error, reid_similarity_error)
        {
            if !(0.0..=1.0).contains(&value) {
                return Err(fail(field, value.to_string(), "[0, 1]"));
            }
        }
        for (field, [lo, hi]) in
            named_fields!(self; visible_confidence, occluded_low_confidence, outlier_confidence)
        {
            if !(0.0 <= lo && lo <= hi && hi <= 1.0) {
                return Err(fail(field, format!("[{lo}, {hi}]"), "0 <= lo <= hi <= 1"));
            }
        }
        let [lo, hi] = self.outlier_displacement;
        if !(0.0 <= lo && lo <= hi && hi <= 2.0) {
            return Err(fail(
                "outlier_displacement",
                format!("[{lo}, {hi}]"),
                "0 <= lo <= hi <= 2",
            ));
        }
        Ok(())
    }
}
