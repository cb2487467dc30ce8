//! What each camera's detector reports: for every person it detects, 14 keypoints with
//! confidences, which joints it really saw, a box, and the identity its ReID assigned.
//!
//! The paper ran YOLOv3, HRNet-w32 and a ReID network on rendered images; without a renderer
//! this module models their behaviour from the ground truth:
//! - a joint is *visible* when it is in front of the camera, inside the image, and the ray
//!   from the camera to it hits no other person's capsules and no obstacle (own torso
//!   optional);
//! - pixel noise per joint and axis is Gaussian with
//!   `sigma_px = q * sqrt((c * (1 + r) * 2 * k_j * s)^2 + sigma0^2)`, `s` the square root of the
//!   box area, `k_j` the COCO sigma of the joint, `q` the scene's perception quality and
//!   `r = (h_ref / h)^p` the size ratio of a box `h` pixels tall ([`DetectorConfig`]);
//! - a visible joint is, with a small probability, a confident wrong guess (the heavy tail of a
//!   pose network's error); small people (smallness `r / (1 + r)`) get more of them and lower
//!   confidences, as do people whose other joints are hidden;
//! - occluded joints still get a guess: mostly a low confidence (below the 0.3 threshold),
//!   sometimes a confident wrong point: for a joint another person hides, often that person's
//!   same joint (the detector locks onto the occluder's limb), otherwise a point displaced by
//!   part of the box height; left/right swaps happen with a small probability;
//! - the person detector misses small people with a probability falling with the box height,
//!   and mostly hidden people; ReID mislabels people who overlap in the image, more in scenes
//!   where they look alike.
//!
//! The size terms are fitted to published figures (`docs/detector-model.md`);
//! [`calibration`] reports the fit per band of person height.

use activepose_geometry::{Aabb, Camera};
use activepose_pose::skeleton::{JOINT_COUNT, Joint};
use activepose_pose::triangulation::Keypoint;
use glam::{Vec2, Vec3};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::crowd::{HumanId, Person};
use crate::scene::Scene;

pub mod calibration;
mod config;
mod occluders;
mod size;

pub use config::{DetectorConfig, DetectorModel};
pub use occluders::Occluders;
use size::SizeTerms;
pub use size::person_box;

/// One person as one camera's detector reports them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// The identity the ReID assigned (what the team believes).
    pub identity: HumanId,
    /// Who it really is (for evaluation only; agents never read it).
    pub true_identity: HumanId,
    /// One keypoint per joint, skeleton order.
    pub keypoints: [Keypoint; JOINT_COUNT],
    /// Which joints the camera really saw (ground truth of the occlusion test).
    pub visible: [bool; JOINT_COUNT],
    /// Box `(x centre, y centre, width, height)`, pixels.
    pub bbox: [f32; 4],
}

/// The geometry of one person in one camera before any noise.
struct Projection {
    pixels: [Option<Vec2>; JOINT_COUNT],
    visible: [bool; JOINT_COUNT],
    bbox: [f32; 4],
}

/// Detects every person in one camera's image: [`detect_people`], then [`reid_relabel`]. A
/// world builds its people's [`Occluders`] once per step for all its cameras and calls the two
/// itself.
///
/// # Panics
/// Never on valid worlds; a person entirely behind the camera is simply not detected.
pub fn detect(
    camera: &Camera,
    people: &[Person],
    scene: &Scene,
    config: &DetectorConfig,
    rng: &mut impl Rng,
) -> Vec<Detection> {
    let mut detections = detect_people(camera, people, &Occluders::new(people), scene, config, rng);
    reid_relabel(&mut detections, scene, config, rng);
    detections
}

/// The detector model before ReID: every person the camera sees, with its box, visibility
/// and noisy 2D keypoints, each labelled with its true identity (the human detector and the
/// 2D pose estimator of a real pipeline).
pub fn detect_people<R: Rng>(
    camera: &Camera,
    people: &[Person],
    occluders: &Occluders,
    scene: &Scene,
    config: &DetectorConfig,
    rng: &mut R,
) -> Vec<Detection> {
    let centre = camera.center();
    let quality = scene.config.perception.quality;
    let mut detections = Vec::with_capacity(people.len());
    let mut masks = Vec::new();
    for person in people {
        let Some(projection) =
            project(occluders, &mut masks, camera, centre, person, scene, config)
        else {
            continue;
        };
        let box_height = projection.bbox[3];
        let visible_share =
            projection.visible.iter().filter(|v| **v).count() as f32 / JOINT_COUNT as f32;
        if box_height < config.min_box_height_px {
            continue;
        }
        let size_terms = SizeTerms::new(config, box_height);
        if size_terms.miss_probability > 0.0 && rng.random::<f32>() < size_terms.miss_probability {
            continue;
        }
        if visible_share < config.min_visible_share
            && rng.random::<f32>() < config.occluded_miss_probability
        {
            continue;
        }
        let size = (projection.bbox[2] * projection.bbox[3]).sqrt();
        // The relative noise grows as the person shrinks (multiplied below in the order of the
        // size-independent model, which it then reproduces bit for bit); small people also get
        // confident wrong guesses for joints in plain view and lower confidences.
        let relative_scale = config.noise_scale * size_terms.noise_factor;
        let visible_outlier = config.visible_outlier_probability
            + config.small_outlier_probability * size_terms.smallness;
        let confidence_drop = config.small_confidence_drop * size_terms.smallness
            + config.hidden_confidence_drop * (1.0 - visible_share);
        let displaced = |rng: &mut R, uv: Vec2| {
            let angle = rng.random_range(0.0..std::f32::consts::TAU);
            let shift = uniform(rng, config.outlier_displacement) * box_height;
            uv + shift * Vec2::new(angle.cos(), angle.sin())
        };
        let mut keypoints = [Keypoint::MISSING; JOINT_COUNT];
        for joint in Joint::ALL {
            let j = joint.index();
            // A detector reports nothing outside its image (or behind the camera).
            let Some(uv) = projection.pixels[j].filter(|uv| camera.intrinsics.contains(*uv)) else {
                continue;
            };
            let sigma = quality
                * ((relative_scale * 2.0 * joint.coco_sigma() * size).powi(2)
                    + config.pixel_floor_px.powi(2))
                .sqrt();
            let noise = Vec2::new(
                rng.sample::<f32, _>(StandardNormal),
                rng.sample::<f32, _>(StandardNormal),
            ) * sigma;
            keypoints[j] = if projection.visible[j] {
                if visible_outlier > 0.0 && rng.random::<f32>() < visible_outlier {
                    let guess = displaced(rng, uv);
                    Keypoint::detected(guess, uniform(rng, config.outlier_confidence))
                } else {
                    let confidence = uniform(rng, config.visible_confidence) - confidence_drop;
                    Keypoint::detected(uv + noise, confidence.clamp(0.0, 1.0))
                }
            } else if rng.random::<f32>() < config.occluded_drop_share {
                Keypoint::detected(uv + noise, uniform(rng, config.occluded_low_confidence))
            } else {
                // A confident wrong guess: on the occluder's same joint, or displaced. (The
                // shadow masks are still this person's; the occluder is looked up only here,
                // as few hidden joints get a confident guess.)
                let on_occluder = occluders
                    .occluder_among(&masks, centre, person.pose.joints[j])
                    .filter(|_| rng.random::<f32>() < config.occluder_outlier_share)
                    .and_then(|k| camera.project(people.get(k)?.pose.joints[j]))
                    .filter(|uv| camera.intrinsics.contains(*uv));
                let guess = on_occluder
                    .map_or_else(|| displaced(rng, uv), |occluder_uv| occluder_uv + noise);
                Keypoint::detected(guess, uniform(rng, config.outlier_confidence))
            };
        }
        for left in (0..JOINT_COUNT).step_by(2) {
            if rng.random::<f32>() < config.swap_probability {
                keypoints.swap(left, left + 1);
            }
        }
        detections.push(Detection {
            identity: person.id,
            true_identity: person.id,
            keypoints,
            visible: projection.visible,
            bbox: projection.bbox,
        });
    }
    detections
}

/// The ReID model: relabels one camera's detections ([`detect_people`]'s, in its order).
pub fn reid_relabel<R: Rng>(
    detections: &mut [Detection],
    scene: &Scene,
    config: &DetectorConfig,
    rng: &mut R,
) {
    let reid_error = (config.reid_base_error
        + config.reid_similarity_error * scene.config.perception.appearance_similarity)
        .min(1.0);
    // ReID confuses people who overlap in the image: a detection whose box overlaps another's
    // is mislabelled with the scene's error rate, swapping labels with the one it overlaps
    // most (so identities stay unique). People apart in the image keep their labels.
    for i in 0..detections.len() {
        let partner = (0..detections.len())
            .filter(|&j| j != i)
            .map(|j| (j, box_overlap(detections[i].bbox, detections[j].bbox)))
            .filter(|(_, overlap)| *overlap > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(j, _)| j);
        if let Some(j) = partner
            && rng.random::<f32>() < reid_error
        {
            let (a, b) = (detections[i].identity, detections[j].identity);
            detections[i].identity = b;
            detections[j].identity = a;
        }
    }
}

/// Intersection area of two `(xc, yc, w, h)` boxes over the smaller box's area, in `[0, 1]`.
fn box_overlap(a: [f32; 4], b: [f32; 4]) -> f32 {
    let w = ((a[0] + a[2] / 2.0).min(b[0] + b[2] / 2.0)
        - (a[0] - a[2] / 2.0).max(b[0] - b[2] / 2.0))
    .max(0.0);
    let h = ((a[1] + a[3] / 2.0).min(b[1] + b[3] / 2.0)
        - (a[1] - a[3] / 2.0).max(b[1] - b[3] / 2.0))
    .max(0.0);
    let smaller = (a[2] * a[3]).min(b[2] * b[3]);
    if smaller > 0.0 { (w * h / smaller).min(1.0) } else { 0.0 }
}

fn uniform(rng: &mut impl Rng, [lo, hi]: [f32; 2]) -> f32 {
    if hi > lo { rng.random_range(lo..hi) } else { lo }
}

/// Pixels, visibility and box of `person` in `camera`; `None` when no part of them is in the
/// image.
fn project(
    occluders: &Occluders,
    masks: &mut Vec<u32>,
    camera: &Camera,
    centre: Vec3,
    person: &Person,
    scene: &Scene,
    config: &DetectorConfig,
) -> Option<Projection> {
    let intrinsics = &camera.intrinsics;
    // A plain loop: `[T; N]::map` over `Option`s costs several times the projection itself.
    let mut pixels: [Option<Vec2>; JOINT_COUNT] = [None; JOINT_COUNT];
    for (pixel, joint) in pixels.iter_mut().zip(&person.pose.joints) {
        *pixel = camera.project(*joint);
    }
    // The box covers the in-front parts of the body, clipped to the image.
    let bbox = size::box_of(camera, person, &pixels)?;
    let own_torso = config.self_occlusion.then(|| person.pose.capsules(&person.shape)[1]);
    // The bodies that could hide any of this person's joints from the camera.
    occluders.shadow_masks(
        person.id,
        centre,
        &Aabb::around(person.pose.joints.iter().copied()),
        masks,
    );
    let mut visible = [false; JOINT_COUNT];
    for joint in Joint::ALL {
        let j = joint.index();
        let Some(uv) = pixels[j] else { continue };
        if !intrinsics.contains(uv) {
            continue;
        }
        let target = person.pose.joints[j];
        let by_people = occluders.blocked_among(masks, centre, target);
        let torso_joint = matches!(
            joint,
            Joint::LeftShoulder | Joint::RightShoulder | Joint::LeftHip | Joint::RightHip
        );
        // Stop 2 cm short of the joint, so the limb's own surface does not count.
        let by_self = !torso_joint
            && own_torso.is_some_and(|torso| {
                torso.intersects_segment(
                    centre,
                    target - 0.02 * (target - centre).normalize_or_zero(),
                )
            });
        visible[j] = !by_people && !by_self && !scene.blocked(centre, target);
    }
    Some(Projection { pixels, visible, bbox })
}

#[cfg(test)]
mod tests;

/// COCO object keypoint similarity of `keypoints` against the true pixels `truth` of a person
/// whose box has area `area_px2`: the mean over joints of `exp(-d^2 / (2 s^2 k^2))`, `s^2` the
/// area, `k = 2 sigma_j` the COCO constant. Keypoints at or below `min_confidence` count as
/// misses (0); joints with no true pixel are skipped.
pub fn object_keypoint_similarity(
    keypoints: &[Keypoint; JOINT_COUNT],
    truth: &[Option<Vec2>; JOINT_COUNT],
    area_px2: f32,
    min_confidence: f32,
) -> f32 {
    let mut sum = 0.0;
    let mut count = 0;
    for joint in Joint::ALL {
        let j = joint.index();
        let Some(t) = truth[j] else { continue };
        count += 1;
        if keypoints[j].confidence > min_confidence {
            let k = 2.0 * joint.coco_sigma();
            let d2 = keypoints[j].uv_px.distance_squared(t);
            sum += (-d2 / (2.0 * area_px2 * k * k)).exp();
        }
    }
    if count == 0 { 0.0 } else { sum / count as f32 }
}

/// COCO-style keypoint AP of one detection per image: the mean over OKS thresholds 0.50,
/// 0.55, ..., 0.95 of the share of detections at or above the threshold (with one person per
/// image and no false detections, precision equals that share).
pub fn keypoint_ap(similarities: &[f32]) -> f32 {
    if similarities.is_empty() {
        return 0.0;
    }
    let thresholds = (0..10).map(|k| 0.5 + 0.05 * k as f32);
    let shares: Vec<f32> = thresholds
        .map(|t| {
            similarities.iter().filter(|s| **s >= t).count() as f32 / similarities.len() as f32
        })
        .collect();
    shares.iter().sum::<f32>() / shares.len() as f32
}

/// Each camera's keypoints of the person it labels `identity` (all missing where it has none):
/// the views the team triangulates that person from.
pub fn labelled_keypoints(
    detections: &[Vec<Detection>],
    identity: HumanId,
) -> Vec<[Keypoint; JOINT_COUNT]> {
    detections
        .iter()
        .map(|list| {
            list.iter()
                .find(|d| d.identity == identity)
                .map_or([Keypoint::MISSING; JOINT_COUNT], |d| d.keypoints)
        })
        .collect()
}
