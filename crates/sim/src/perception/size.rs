//! How a person's size in the image shapes what the detector reports: the box, and the
//! size terms of [`DetectorConfig`] (relative noise, smallness, miss probability).

use activepose_geometry::Camera;
use glam::Vec2;

use super::DetectorConfig;
use crate::crowd::Person;

/// The box `(x centre, y centre, width, height)` in pixels that a detector draws around
/// `person` in `camera`: the in-front joints and the top of the head, clipped to the image.
/// `None` when no part of them is in the image. `pixels` are the person's projected joints
/// (skeleton order), as [`Camera::project`] gives them.
pub(super) fn box_of(
    camera: &Camera,
    person: &Person,
    pixels: &[Option<Vec2>],
) -> Option<[f32; 4]> {
    let intrinsics = &camera.intrinsics;
    let outline = pixels.iter().flatten().copied().chain(camera.project(person.pose.head_top));
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for uv in outline {
        lo = lo.min(uv);
        hi = hi.max(uv);
    }
    let image = Vec2::new(intrinsics.width_px as f32, intrinsics.height_px as f32);
    let (lo, hi) = (lo.max(Vec2::ZERO), hi.min(image));
    if !(lo.x < hi.x && lo.y < hi.y) {
        return None;
    }
    let size = hi - lo;
    Some([0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y), size.x, size.y])
}

/// The box a detector draws around `person` in `camera` (see [`detect`](super::detect)):
/// `(x centre, y centre, width, height)` in pixels, clipped to the image; `None` when no part
/// of the person is in the image.
pub fn person_box(camera: &Camera, person: &Person) -> Option<[f32; 4]> {
    let pixels = person.pose.joints.map(|p| camera.project(p));
    box_of(camera, person, &pixels)
}

/// The size terms of one person in one camera, from the box height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct SizeTerms {
    /// Factor on the relative noise, `1 + r(h)`.
    pub noise_factor: f32,
    /// Smallness `r / (1 + r)`, in `[0, 1)`.
    pub smallness: f32,
    /// Probability that the person detector misses the person, in `[0, 1]`.
    pub miss_probability: f32,
}

impl SizeTerms {
    /// The terms for a box `height_px` tall (positive).
    pub fn new(config: &DetectorConfig, height_px: f32) -> Self {
        let ratio = if config.size_reference_px > 0.0 {
            (config.size_reference_px / height_px).powf(config.size_exponent)
        } else {
            0.0
        };
        let miss_probability = if config.miss_half_height_px > 0.0 {
            1.0 / (1.0 + (height_px / config.miss_half_height_px).powf(config.miss_slope))
        } else {
            0.0
        };
        Self { noise_factor: 1.0 + ratio, smallness: ratio / (1.0 + ratio), miss_probability }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_terms_follow_their_formulas() {
        let config = DetectorConfig {
            size_reference_px: 50.0,
            size_exponent: 2.0,
            miss_half_height_px: 25.0,
            miss_slope: 4.0,
            ..DetectorConfig::default()
        };
        let at_reference = SizeTerms::new(&config, 50.0);
        assert!((at_reference.noise_factor - 2.0).abs() < 1e-6);
        assert!((at_reference.smallness - 0.5).abs() < 1e-6);
        assert!((at_reference.miss_probability - 1.0 / 17.0).abs() < 1e-6);
        let half = SizeTerms::new(&config, 25.0);
        assert!((half.noise_factor - 5.0).abs() < 1e-5);
        assert!((half.miss_probability - 0.5).abs() < 1e-6);
        let large = SizeTerms::new(&config, 500.0);
        assert!(large.noise_factor < 1.011 && large.smallness < 0.011);
        assert!(large.miss_probability < 1e-4);
        let off = SizeTerms::new(&DetectorConfig::size_independent(), 20.0);
        assert_eq!(off, SizeTerms { noise_factor: 1.0, smallness: 0.0, miss_probability: 0.0 });
    }
}
