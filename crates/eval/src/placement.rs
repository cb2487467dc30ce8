//! Where one more camera would help a real rig most: for a rig and its recording, every
//! candidate place of a grid around the capture volume scored by the CTCR a camera there
//! would earn, simulated with the detector model (`activepose place`; docs/real-rigs.md).
//!
//! How a candidate is scored:
//! 1. **The subject.** The rig's own reconstruction of the recording (the caller triangulates
//!    it, with RANSAC, from the real keypoints) stands in for the truth: every frame in which
//!    all 14 joints of activepose's skeleton are reconstructed, evenly thinned to at most
//!    [`PlacementConfig::max_frames`].
//! 2. **A ground frame.** A rig's calibration has no "up" (anipose's world is the first
//!    camera's frame or the board's). Up is perpendicular to the cameras' image rows (rigs
//!    mount cameras without roll), else the subject's ankles-to-shoulders direction, or
//!    [`PlacementConfig::up`] ([`UpSource`]); the ground lies one ankle height below the
//!    foot on the ground (medians over the frames), metres follow from [`PlacementConfig::unit_mm`], the origin is under the
//!    subject's mean centre and `x` points at the rig's first camera ([`GroundFrame`]).
//! 3. **Simulated views.** In that frame each reconstructed pose becomes a body (capsules of
//!    the stature its eye height gives) and every camera, the rig's own at their calibrated
//!    places and the candidate with the intrinsics of the camera named by
//!    [`PlacementConfig::like`], sees it through the simulator's detector model (occlusion by
//!    the body itself, pixel noise by the person's size in the image, confident wrong guesses,
//!    misses, left/right swaps; distortion-free pinhole images), [`PlacementConfig::draws`]
//!    noise draws a frame. The rig's cameras draw the same noise for every candidate, so
//!    candidates are compared on common random numbers.
//! 4. **The game.** Every subset of the rig plus the candidate triangulates each joint (the
//!    DLT of the views above the detector's confidence threshold,
//!    [`activepose_pose::rig::triangulate`]) and is worth the team reward of its errors against
//!    the pose (`pose::rig::contributions::subset_worth`). The candidate's Shapley value of
//!    that game, times the team size, is its CTCR; the team reward, MPJPE and lost joints of
//!    the whole rig with it say what it adds in plain terms.
//!
//! What this cannot see: props or people in the real room that hide the subject, the lenses'
//! distortion at the candidate, and a detector that differs from the model (its calibration:
//! docs/detector-model.md). The subject's motion is the recording's, so a candidate is scored
//! for the poses this rig saw.

use std::fmt::Write as _;

use activepose_geometry::{Camera, CameraPose, GeometryError, Intrinsics, RigidTransform};
use activepose_output::plot::{MapFigure, MapPanel};
use activepose_pose::reward::RewardConfig;
use activepose_pose::rig::contributions::{MAX_CAMERAS, subset_worth};
use activepose_pose::rig::{Distortion, RigCamera, rodrigues_vector};
use activepose_pose::shapley::shapley_from_values;
use activepose_pose::skeleton::{JOINT_COUNT, Joint};
use activepose_pose::triangulation::TriangulationConfig;
use activepose_sim::body::{BodyPose, BodyShape};
use activepose_sim::crowd::{Activity, HumanId, Person};
use activepose_sim::perception::{DetectorConfig, Occluders, detect_people};
use activepose_sim::scene::Scene;
use glam::{DMat3, DVec3, DVec4, Mat3, Vec2, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;

/// Eye height over stature (the simulator's body, `sim::body`).
const EYE_HEIGHT_SHARE: f64 = 0.936;
/// Ankle-joint height over stature.
const ANKLE_HEIGHT_SHARE: f64 = 0.039;

/// What a placement search runs on.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacementConfig {
    /// Degrees between candidate azimuths around the subject (0 towards the first camera).
    pub azimuth_step_deg: f64,
    /// Horizontal distances of the candidates from the subject's mean centre, metres; empty:
    /// 0.7, 1 and 1.3 times the rig cameras' median distance.
    pub radii_m: Vec<f64>,
    /// Candidate heights above the ground, metres; empty: the rig cameras' median height and
    /// one metre either side (at least 0.3 m).
    pub heights_m: Vec<f64>,
    /// Noise draws of the detector model per frame.
    pub draws: usize,
    /// At most this many frames of the recording, evenly spread, are simulated.
    pub max_frames: usize,
    /// Seed of the detector model's noise.
    pub seed: u64,
    /// The rig camera whose intrinsics (image size, focal lengths, principal point) the
    /// candidate has, by index.
    pub like: usize,
    /// Up in the rig's frame; `None`: found from the cameras and the subject ([`UpSource`]).
    pub up: Option<[f64; 3]>,
    /// Millimetres per unit of the rig's calibration (1 for millimetres, 1000 for metres).
    pub unit_mm: f64,
    /// The team reward each subset is worth.
    pub reward: RewardConfig,
    /// The detector model.
    pub detector: DetectorConfig,
}

impl Default for PlacementConfig {
    fn default() -> Self {
        Self {
            azimuth_step_deg: 15.0,
            radii_m: Vec::new(),
            heights_m: Vec::new(),
            draws: 4,
            max_frames: 100,
            seed: 0,
            like: 0,
            up: None,
            unit_mm: 1.0,
            reward: RewardConfig::default(),
            detector: DetectorConfig::default(),
        }
    }
}

/// Why a placement search cannot run.
#[derive(Debug, Error)]
pub enum PlacementError {
    /// A setting out of its range.
    #[error("`{field}` = {value} is outside the allowed range {allowed}")]
    InvalidConfig {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// Too many cameras for every subset to be scored.
    #[error(
        "a rig of {cameras} cameras: with the candidate that is more than the {max} whose subsets are all scored"
    )]
    TooManyCameras {
        /// The rig's cameras.
        cameras: usize,
        /// Most cameras with the candidate.
        max: usize,
    },
    /// No frame has every joint the body needs.
    #[error(
        "none of the recording's {frames} frames has all 14 joints of activepose's skeleton reconstructed (never: {never:?}); map the detector's joint names onto them with --joints"
    )]
    NoWholeFrames {
        /// Frames in the recording.
        frames: usize,
        /// Joints reconstructed in no frame.
        never: Vec<&'static str>,
    },
    /// A camera that cannot be built (a candidate on the subject, say).
    #[error("{what}: {source}")]
    Camera {
        /// Which camera.
        what: String,
        /// Why.
        source: GeometryError,
    },
}

/// The rig's frame set upright: `p_rig = origin_rig + rig_from_ground * p_ground / metres_per_unit`,
/// `p_ground` in metres with `z` up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GroundFrame {
    /// The ground frame's `x`, `y` and `z` axes in the rig's frame (columns), unit length.
    pub axes_in_rig: [[f64; 3]; 3],
    /// The ground frame's origin in the rig's frame, rig units.
    pub origin_rig: [f64; 3],
    /// Metres per unit of the rig.
    pub metres_per_unit: f64,
}

impl GroundFrame {
    fn rig_from_ground(&self) -> DMat3 {
        DMat3::from_cols_array_2d(&self.axes_in_rig)
    }

    /// A rig point in the ground frame, metres.
    pub fn to_ground(&self, p_rig: [f64; 3]) -> DVec3 {
        self.rig_from_ground().transpose()
            * ((DVec3::from(p_rig) - DVec3::from(self.origin_rig)) * self.metres_per_unit)
    }

    /// A ground point (metres) in the rig's frame and units.
    pub fn to_rig(&self, p_ground: DVec3) -> [f64; 3] {
        (DVec3::from(self.origin_rig) + self.rig_from_ground() * p_ground / self.metres_per_unit)
            .to_array()
    }
}

/// What a team scores on the simulated recording, averaged over its frames and draws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TeamScore {
    /// The team reward.
    pub team_reward: f64,
    /// Mean error of the joints it triangulates, millimetres (`None`: none).
    pub mpjpe_mm: Option<f64>,
    /// Share of the joints it cannot triangulate.
    pub lost_share: f64,
}

/// One candidate place and what a camera there earns.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// Azimuth around the subject, degrees (0 towards the rig's first camera, counter-clockwise
    /// seen from above).
    pub azimuth_deg: f64,
    /// Horizontal distance from the subject's mean centre, metres.
    pub radius_m: f64,
    /// Height above the ground, metres.
    pub height_m: f64,
    /// The place in the ground frame, metres.
    pub position_m: [f64; 3],
    /// The place in the rig's frame and units.
    pub position_rig: [f64; 3],
    /// Its CTCR in the rig plus it, `(n + 1) * phi`.
    pub ctcr: f64,
    /// Its Shapley value of the team reward.
    pub shapley: f64,
    /// The whole rig with it.
    pub with_it: TeamScore,
}

/// A placement search's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlacementReport {
    /// The rig's frame set upright.
    pub frame: GroundFrame,
    /// Where the ground frame's up came from.
    pub up_source: UpSource,
    /// The subject's stature its eye height gives, metres.
    pub stature_m: f64,
    /// The recording's frames simulated.
    pub frames: Vec<usize>,
    /// The rig's cameras by name, with their places in the ground frame, metres.
    pub cameras: Vec<(String, [f64; 3])>,
    /// The camera whose intrinsics the candidates have.
    pub like: String,
    /// The subject's centre at each simulated frame, ground frame, metres.
    pub path_m: Vec<[f64; 3]>,
    /// The rig alone on the simulated recording.
    pub rig: TeamScore,
    /// Every candidate, in grid order (height, radius, azimuth).
    pub candidates: Vec<Candidate>,
}

/// A simulated camera as a rig camera: no distortion, the world's frame and metres.
pub fn rig_camera(camera: &Camera, name: String) -> RigCamera {
    let k = camera.intrinsics;
    let r = camera.camera_from_world.rotation;
    // glam's matrices are column-major: row i, column j is col(j)[i].
    let rotation =
        rodrigues_vector(std::array::from_fn(|i| std::array::from_fn(|j| f64::from(r.col(j)[i]))));
    let t = camera.camera_from_world.translation;
    RigCamera {
        name,
        size_px: [k.width_px, k.height_px],
        focal_px: [f64::from(k.fx), f64::from(k.fy)],
        principal_px: [f64::from(k.cx), f64::from(k.cy)],
        distortion: Distortion::default(),
        rotation,
        translation: [f64::from(t.x), f64::from(t.y), f64::from(t.z)],
    }
}

/// A rig camera's `R` and `t` (`x_cam = R x_rig + t`, the rig's units) in glam's types.
pub fn rig_extrinsics(camera: &RigCamera) -> (DMat3, DVec3) {
    let e = camera.extrinsics();
    let r = DMat3::from_cols_array_2d(&std::array::from_fn(|j| std::array::from_fn(|i| e[i][j])));
    (r, DVec3::new(e[0][3], e[1][3], e[2][3]))
}

/// A rig camera's centre in its rig's frame.
fn centre_rig(camera: &RigCamera) -> DVec3 {
    let (r, t) = rig_extrinsics(camera);
    -(r.transpose() * t)
}

/// A rig camera as the simulator's: its intrinsics (no distortion) at its place in `frame`.
fn sim_camera(camera: &RigCamera, frame: &GroundFrame) -> Result<Camera, PlacementError> {
    let fail =
        |source| PlacementError::Camera { what: format!("camera `{}`", camera.name), source };
    let (r, t) = rig_extrinsics(camera);
    let rotation = r * frame.rig_from_ground();
    let translation = (r * DVec3::from(frame.origin_rig) + t) * frame.metres_per_unit;
    let transform =
        RigidTransform::try_new(rotation.as_mat3(), translation.as_vec3()).map_err(fail)?;
    Ok(Camera::new(intrinsics_of(camera).map_err(fail)?, transform))
}

fn intrinsics_of(camera: &RigCamera) -> Result<Intrinsics, GeometryError> {
    Intrinsics::try_new(
        camera.focal_px[0] as f32,
        camera.focal_px[1] as f32,
        camera.principal_px[0] as f32,
        camera.principal_px[1] as f32,
        camera.size_px[0],
        camera.size_px[1],
    )
}

/// A simulated camera's `[R | t]` in double precision.
fn extrinsics_of(camera: &Camera) -> [[f64; 4]; 3] {
    let r: Mat3 = camera.camera_from_world.rotation;
    let t = camera.camera_from_world.translation;
    std::array::from_fn(|i| {
        [f64::from(r.col(0)[i]), f64::from(r.col(1)[i]), f64::from(r.col(2)[i]), f64::from(t[i])]
    })
}

fn midpoint(a: [f64; 3], b: [f64; 3]) -> DVec3 {
    0.5 * (DVec3::from(a) + DVec3::from(b))
}

/// Where up came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum UpSource {
    /// [`PlacementConfig::up`].
    Given,
    /// Perpendicular to the rig cameras' image rows (cameras mounted without roll, as rigs
    /// almost always are), signed by the subject.
    CameraRows,
    /// The subject's ankles-to-shoulders direction over the recording (used when the cameras'
    /// rows do not fix up: all parallel, or rolled more than [`CAMERA_UP_AGREEMENT_DEG`] off
    /// the subject's up). A walker leans, so this can be a few degrees off.
    Subject,
}

impl std::fmt::Display for UpSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            UpSource::Given => "--up",
            UpSource::CameraRows => "the cameras' image rows",
            UpSource::Subject => "the subject's ankles-to-shoulders direction",
        })
    }
}

/// Most degrees between the cameras' up and the subject's for the cameras' to be used.
pub const CAMERA_UP_AGREEMENT_DEG: f64 = 25.0;

/// Up from the rig cameras' image rows (`rows_in_rig`, each camera's `x` axis in the rig's
/// frame), signed to agree with `subject_up`: the sum over pairs of cameras of the cross
/// product of their rows, each turned to `subject_up`'s side. `None` when the rows are (nearly)
/// parallel or the result is more than [`CAMERA_UP_AGREEMENT_DEG`] from `subject_up`.
fn up_from_camera_rows(rows_in_rig: &[DVec3], subject_up: DVec3) -> Option<DVec3> {
    let mut sum = DVec3::ZERO;
    let mut pairs = 0usize;
    for (i, a) in rows_in_rig.iter().enumerate() {
        for b in &rows_in_rig[i + 1..] {
            let c = a.cross(*b);
            sum += if c.dot(subject_up) < 0.0 { -c } else { c };
            pairs += 1;
        }
    }
    // Rows about 6 degrees apart on average at the least.
    if pairs == 0 || sum.length() < 0.1 * pairs as f64 {
        return None;
    }
    let up = sum.normalize();
    (up.dot(subject_up.normalize()) >= CAMERA_UP_AGREEMENT_DEG.to_radians().cos()).then_some(up)
}

/// Up, the ground and metres for `skeletons` (whole frames, rig units) and the rig's
/// cameras; with the subject's stature, metres, and where up came from.
fn ground_frame(
    skeletons: &[[[f64; 3]; JOINT_COUNT]],
    cameras: &[RigCamera],
    config: &PlacementConfig,
) -> Result<(GroundFrame, f64, UpSource), PlacementError> {
    let j = |s: &[[f64; 3]; JOINT_COUNT], joint: Joint| s[joint.index()];
    let eyes = |s: &[[f64; 3]; JOINT_COUNT]| midpoint(j(s, Joint::LeftEye), j(s, Joint::RightEye));
    let ankles =
        |s: &[[f64; 3]; JOINT_COUNT]| midpoint(j(s, Joint::LeftAnkle), j(s, Joint::RightAnkle));
    let shoulders = |s: &[[f64; 3]; JOINT_COUNT]| {
        midpoint(j(s, Joint::LeftShoulder), j(s, Joint::RightShoulder))
    };
    let subject_up = skeletons.iter().map(|s| shoulders(s) - ankles(s)).sum::<DVec3>();
    let rows: Vec<DVec3> =
        cameras.iter().map(|c| DVec4::from(c.extrinsics()[0]).truncate()).collect();
    let (up, source) = match config.up {
        Some(up) => (DVec3::from(up), UpSource::Given),
        None => match up_from_camera_rows(&rows, subject_up) {
            Some(up) => (up, UpSource::CameraRows),
            None => (subject_up, UpSource::Subject),
        },
    };
    let up = up.try_normalize().ok_or(PlacementError::InvalidConfig {
        field: "up",
        value: format!("{up:?}"),
        allowed: "a non-zero direction",
    })?;
    let metres = config.unit_mm / 1000.0;
    // Levels along up, metres: the lowest ankle and the median eye height.
    let level = |p: DVec3| p.dot(up) * metres;
    // Medians over the frames, so that a reconstruction's outlier moves neither: the lower
    // ankle (the foot on the ground) and the eyes.
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let lowest_ankle = median(
        skeletons
            .iter()
            .map(|s| {
                let [l, r] = [j(s, Joint::LeftAnkle), j(s, Joint::RightAnkle)];
                level(DVec3::from(l)).min(level(DVec3::from(r)))
            })
            .collect(),
    );
    let eye_level = median(skeletons.iter().map(|s| level(eyes(s))).collect());
    let stature = (eye_level - lowest_ankle) / (EYE_HEIGHT_SHARE - ANKLE_HEIGHT_SHARE);
    if !(stature > 0.3 && stature < 3.0) {
        return Err(PlacementError::InvalidConfig {
            field: "unit_mm or up",
            value: format!("a subject {stature:.2} m tall"),
            allowed: "0.3 to 3 m: check the calibration's unit (--unit-mm) and up (--up)",
        });
    }
    let ground_level = lowest_ankle - ANKLE_HEIGHT_SHARE * stature;
    let centre: DVec3 = skeletons
        .iter()
        .map(|s| midpoint(j(s, Joint::LeftHip), j(s, Joint::RightHip)))
        .sum::<DVec3>()
        / skeletons.len() as f64;
    let horizontal = |v: DVec3| v - v.dot(up) * up;
    let x = horizontal(centre_rig(&cameras[0]) - centre)
        .try_normalize()
        .unwrap_or_else(|| up.any_orthonormal_vector());
    let y = up.cross(x);
    let origin = horizontal(centre) + up * (ground_level / metres);
    Ok((
        GroundFrame {
            axes_in_rig: [x.to_array(), y.to_array(), up.to_array()],
            origin_rig: origin.to_array(),
            metres_per_unit: metres,
        },
        stature,
        source,
    ))
}

/// The simulator's body in one reconstructed pose (ground frame, metres).
fn body(joints: &[DVec3; JOINT_COUNT], shape: BodyShape) -> Person {
    let joints = joints.map(|p| p.as_vec3());
    let at = |joint: Joint| joints[joint.index()];
    let neck = 0.5 * (at(Joint::LeftShoulder) + at(Joint::RightShoulder));
    let pelvis = 0.5 * (at(Joint::LeftHip) + at(Joint::RightHip));
    let eyes = 0.5 * (at(Joint::LeftEye) + at(Joint::RightEye));
    let head_top = eyes + Vec3::Z * ((1.0 - EYE_HEIGHT_SHARE as f32) * shape.height);
    let position = Vec2::new(pelvis.x, pelvis.y);
    Person {
        id: HumanId(0),
        shape,
        position,
        velocity: Vec2::ZERO,
        heading: 0.0,
        goal: position,
        preferred_speed: 0.0,
        phase: 0.0,
        activity: Activity::Walking,
        pose: BodyPose { joints, neck, head_top, pelvis },
    }
}

/// What every camera's detector reports of `person`: undistorted normalised coordinates per
/// joint above the confidence threshold.
fn views(
    camera: &Camera,
    person: &Person,
    scene: &Scene,
    detector: &DetectorConfig,
    min_confidence: f32,
    rng: &mut ChaCha8Rng,
) -> Vec<Option<[f64; 2]>> {
    let people = std::slice::from_ref(person);
    let detections = detect_people(camera, people, &Occluders::new(people), scene, detector, rng);
    let k = camera.intrinsics;
    match detections.first() {
        None => vec![None; JOINT_COUNT],
        Some(d) => d
            .keypoints
            .iter()
            .map(|kp| {
                (kp.confidence > min_confidence).then(|| {
                    [f64::from((kp.uv_px.x - k.cx) / k.fx), f64::from((kp.uv_px.y - k.cy) / k.fy)]
                })
            })
            .collect(),
    }
}

/// The noise stream of camera slot `slot` (the rig's cameras `0..n`, candidate `k` at
/// `n + k`) at simulated frame `frame`, draw `draw`.
fn stream(seed: u64, slot: usize, frame: usize, draws: usize, draw: usize) -> ChaCha8Rng {
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed ^ (slot as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    rng.set_stream((frame * draws + draw) as u64);
    rng
}

/// The rig's side of one simulated frame and draw, shared by every candidate.
struct RigSample {
    /// Each rig camera's views (normalised coordinates per joint), then an empty slot for the
    /// candidate.
    seen: Vec<Vec<Option<[f64; 2]>>>,
    /// The worth of every subset of the rig (`2^n`).
    values: Vec<f64>,
    /// The whole rig's per-joint errors, millimetres.
    errors: Vec<Option<f64>>,
}

/// Adds one simulated frame's full-team errors to `(triangulated, sum_mm, lost)`.
fn tally(errors: &[Option<f64>], tally: &mut (usize, f64, usize)) {
    for e in errors {
        match e {
            Some(e) => {
                tally.0 += 1;
                tally.1 += e;
            }
            None => tally.2 += 1,
        }
    }
}

fn score(reward_sum: f64, samples: usize, (seen, sum_mm, lost): (usize, f64, usize)) -> TeamScore {
    TeamScore {
        team_reward: reward_sum / samples as f64,
        mpjpe_mm: (seen > 0).then(|| sum_mm / seen as f64),
        lost_share: lost as f64 / (seen + lost).max(1) as f64,
    }
}

fn check(
    ok: bool,
    field: &'static str,
    value: String,
    allowed: &'static str,
) -> Result<(), PlacementError> {
    if ok { Ok(()) } else { Err(PlacementError::InvalidConfig { field, value, allowed }) }
}

/// Every candidate of the grid around the subject scored on the simulated recording:
/// `skeletons[frame][joint]` is the rig's reconstruction (rig units, activepose's 14 joints;
/// `None`: not reconstructed), `cameras` the rig (see the module docs).
///
/// # Errors
/// [`PlacementError`]: a setting out of range, too many cameras, no frame with every joint,
/// or a camera that cannot be built.
pub fn place(
    cameras: &[RigCamera],
    skeletons: &[[Option<[f64; 3]>; JOINT_COUNT]],
    config: &PlacementConfig,
) -> Result<PlacementReport, PlacementError> {
    let n = cameras.len();
    check(n >= 1, "cameras", n.to_string(), ">= 1")?;
    if n + 1 > MAX_CAMERAS {
        return Err(PlacementError::TooManyCameras { cameras: n, max: MAX_CAMERAS });
    }
    let step = config.azimuth_step_deg;
    check(step > 0.0 && step <= 360.0, "azimuth_step_deg", step.to_string(), "(0, 360]")?;
    check(config.draws >= 1, "draws", config.draws.to_string(), ">= 1")?;
    check(config.max_frames >= 1, "max_frames", config.max_frames.to_string(), ">= 1")?;
    check(config.like < n, "like", config.like.to_string(), "a camera of the rig")?;
    check(
        config.unit_mm > 0.0 && config.unit_mm.is_finite(),
        "unit_mm",
        config.unit_mm.to_string(),
        "> 0",
    )?;
    for (field, values) in [("radii_m", &config.radii_m), ("heights_m", &config.heights_m)] {
        check(
            values.iter().all(|v| v.is_finite() && *v > 0.0),
            field,
            format!("{values:?}"),
            "positive metres",
        )?;
    }
    config.detector.validate().map_err(|e| PlacementError::InvalidConfig {
        field: "detector",
        value: e.to_string(),
        allowed: "a valid detector model",
    })?;
    // Whole frames, evenly thinned.
    let whole: Vec<usize> =
        (0..skeletons.len()).filter(|&f| skeletons[f].iter().all(Option::is_some)).collect();
    if whole.is_empty() {
        let never = Joint::ALL
            .iter()
            .filter(|j| skeletons.iter().all(|s| s[j.index()].is_none()))
            .map(|j| j.name())
            .collect();
        return Err(PlacementError::NoWholeFrames { frames: skeletons.len(), never });
    }
    let frames: Vec<usize> = if whole.len() <= config.max_frames {
        whole
    } else {
        (0..config.max_frames).map(|k| whole[k * whole.len() / config.max_frames]).collect()
    };
    let poses: Vec<[[f64; 3]; JOINT_COUNT]> =
        frames.iter().map(|&f| skeletons[f].map(|p| p.expect("whole frames"))).collect();
    let (frame, stature, up_source) = ground_frame(&poses, cameras, config)?;
    let shape = BodyShape::new(stature as f32);
    let people: Vec<Person> =
        poses.iter().map(|pose| body(&pose.map(|p| frame.to_ground(p)), shape)).collect();
    let path_m: Vec<[f64; 3]> =
        people.iter().map(|p| p.pose.center().as_dvec3().to_array()).collect();
    let centre = path_m.iter().map(|p| DVec3::from(*p)).sum::<DVec3>() / path_m.len() as f64;
    let rig: Vec<Camera> =
        cameras.iter().map(|c| sim_camera(c, &frame)).collect::<Result<_, _>>()?;
    let placed: Vec<DVec3> = rig.iter().map(|c| c.center().as_dvec3()).collect();

    // The grid.
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let radii = if config.radii_m.is_empty() {
        let r =
            median(placed.iter().map(|p| (p.truncate() - centre.truncate()).length()).collect());
        vec![0.7 * r, r, 1.3 * r]
    } else {
        config.radii_m.clone()
    };
    let heights = if config.heights_m.is_empty() {
        let h = median(placed.iter().map(|p| p.z).collect());
        let mut hs = vec![(h - 1.0).max(0.3), h.max(0.3), h + 1.0];
        hs.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        hs
    } else {
        config.heights_m.clone()
    };
    let azimuths: Vec<f64> =
        (0..).map(|k| f64::from(k) * step).take_while(|a| *a < 360.0 - 1e-9).collect();
    let mut grid: Vec<(f64, f64, f64)> = Vec::new();
    for &h in &heights {
        for &r in &radii {
            grid.extend(azimuths.iter().map(|&a| (a, r, h)));
        }
    }
    let like = intrinsics_of(&cameras[config.like]).map_err(|source| PlacementError::Camera {
        what: format!("camera `{}`", cameras[config.like].name),
        source,
    })?;
    let look_at = centre.as_vec3();
    let candidates: Vec<(DVec3, Camera)> = grid
        .iter()
        .map(|&(a, r, h)| {
            let (s, c) = a.to_radians().sin_cos();
            let p = DVec3::new(centre.x + r * c, centre.y + r * s, h);
            let pose = CameraPose::looking_at(p.as_vec3(), look_at).map_err(|source| {
                PlacementError::Camera {
                    what: format!("the candidate at {a} deg, {r} m, {h} m"),
                    source,
                }
            })?;
            Ok((p, Camera::from_pose(like, &pose)))
        })
        .collect::<Result<_, PlacementError>>()?;

    // The rig's views and subset values, once per simulated frame and draw.
    let scene = Scene::builtin("blank").expect("the built-in blank scene");
    let min_confidence = TriangulationConfig::default().min_confidence;
    let draws = config.draws;
    let joints: Vec<usize> = (0..JOINT_COUNT).collect();
    let truths: Vec<Vec<Option<[f64; 3]>>> = people
        .iter()
        .map(|p| p.pose.joints.iter().map(|q| Some(q.as_dvec3().to_array())).collect())
        .collect();
    let samples: Vec<(usize, usize)> =
        (0..people.len()).flat_map(|f| (0..draws).map(move |d| (f, d))).collect();
    let mut extrinsics: Vec<[[f64; 4]; 3]> = rig.iter().map(extrinsics_of).collect();
    extrinsics.push(extrinsics[0]);
    let rig_runs: Vec<RigSample> = samples
        .par_iter()
        .map(|&(f, d)| {
            let mut seen: Vec<Vec<Option<[f64; 2]>>> = rig
                .iter()
                .enumerate()
                .map(|(i, c)| {
                    let mut rng = stream(config.seed, i, f, draws, d);
                    views(c, &people[f], &scene, &config.detector, min_confidence, &mut rng)
                })
                .collect();
            seen.push(vec![None; JOINT_COUNT]);
            let mut errors = vec![None; JOINT_COUNT];
            let values: Vec<f64> = (0..1usize << n)
                .map(|mask| {
                    let unit = 1000.0;
                    subset_worth(
                        mask,
                        &extrinsics,
                        &seen,
                        &truths[f],
                        &joints,
                        unit,
                        &config.reward,
                        &mut errors,
                    )
                })
                .collect();
            // The last mask is the whole rig: its errors are left in `errors`.
            RigSample { seen, values, errors }
        })
        .collect();
    let mut rig_tally = (0, 0.0, 0);
    for run in &rig_runs {
        tally(&run.errors, &mut rig_tally);
    }
    let rig_reward: f64 = rig_runs.iter().map(|r| r.values[(1 << n) - 1]).sum();
    let rig_score = score(rig_reward, samples.len(), rig_tally);

    let scored: Vec<Candidate> = candidates
        .par_iter()
        .enumerate()
        .map(|(k, (p, camera))| {
            let mut extrinsics = extrinsics.clone();
            extrinsics[n] = extrinsics_of(camera);
            let (mut phi_sum, mut reward_sum, mut full) = (0.0, 0.0, (0, 0.0, 0));
            let mut values = vec![0.0; 1 << (n + 1)];
            let mut errors = vec![None; JOINT_COUNT];
            for (&(f, d), run) in samples.iter().zip(&rig_runs) {
                let mut seen = run.seen.clone();
                let mut rng = stream(config.seed, n + k, f, draws, d);
                seen[n] =
                    views(camera, &people[f], &scene, &config.detector, min_confidence, &mut rng);
                values[..1 << n].copy_from_slice(&run.values);
                for mask in 0..1usize << n {
                    let with = mask | (1 << n);
                    values[with] = subset_worth(
                        with,
                        &extrinsics,
                        &seen,
                        &truths[f],
                        &joints,
                        1000.0,
                        &config.reward,
                        &mut errors,
                    );
                }
                // The last mask computed is the whole rig with the candidate.
                tally(&errors, &mut full);
                reward_sum += values[(1 << (n + 1)) - 1];
                phi_sum += shapley_from_values(n + 1, &values)[n];
            }
            let count = samples.len() as f64;
            let (a, r, h) = grid[k];
            Candidate {
                azimuth_deg: a,
                radius_m: r,
                height_m: h,
                position_m: p.to_array(),
                position_rig: frame.to_rig(*p),
                ctcr: (n + 1) as f64 * phi_sum / count,
                shapley: phi_sum / count,
                with_it: score(reward_sum, samples.len(), full),
            }
        })
        .collect();
    Ok(PlacementReport {
        frame,
        up_source,
        stature_m: stature,
        frames,
        cameras: cameras.iter().zip(&placed).map(|(c, p)| (c.name.clone(), p.to_array())).collect(),
        like: cameras[config.like].name.clone(),
        path_m,
        rig: rig_score,
        candidates: scored,
    })
}

impl PlacementReport {
    /// The candidates' indices, best first: highest CTCR, ties in grid order.
    pub fn ranking(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.candidates.len()).collect();
        order.sort_by(|&a, &b| self.candidates[b].ctcr.total_cmp(&self.candidates[a].ctcr));
        order
    }

    /// Every candidate as a CSV row, best first: rank, place (ground frame, metres; rig frame,
    /// rig units), CTCR, Shapley value, and the whole rig's team reward, MPJPE and lost share
    /// with it, beside the rig's own.
    pub fn csv(&self) -> String {
        let mut out = String::from(
            "rank,azimuth_deg,radius_m,height_m,x_m,y_m,z_m,rig_x,rig_y,rig_z,ctcr,shapley,team_reward,team_reward_gain,mpjpe_mm,mpjpe_change_mm,lost_share\n",
        );
        let opt = |v: Option<f64>| v.map_or_else(|| "NaN".to_owned(), |v| format!("{v:.3}"));
        for (rank, &k) in self.ranking().iter().enumerate() {
            let c = &self.candidates[k];
            let change = c.with_it.mpjpe_mm.zip(self.rig.mpjpe_mm).map(|(a, b)| a - b);
            let _ = writeln!(
                out,
                "{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.5},{:.5},{:.5},{:.5},{},{},{:.4}",
                rank + 1,
                c.azimuth_deg,
                c.radius_m,
                c.height_m,
                c.position_m[0],
                c.position_m[1],
                c.position_m[2],
                c.position_rig[0],
                c.position_rig[1],
                c.position_rig[2],
                c.ctcr,
                c.shapley,
                c.with_it.team_reward,
                c.with_it.team_reward - self.rig.team_reward,
                opt(c.with_it.mpjpe_mm),
                opt(change),
                c.with_it.lost_share,
            );
        }
        out
    }

    /// Draws [`PlacementReport::figure`] as `<name>.png` and `<name>.svg` in `dir`.
    ///
    /// # Errors
    /// A figure that cannot be drawn or written.
    pub fn write_figure(
        &self,
        dir: &std::path::Path,
        name: &str,
        best: usize,
    ) -> Result<Vec<std::path::PathBuf>, activepose_output::plot::PlotError> {
        activepose_output::plot::write_map(dir, &self.figure(name, best))
    }

    /// The candidates seen from above, one panel per height, coloured by CTCR, the `best`
    /// highest ringed, with the rig's cameras and the subject's path.
    pub fn figure(&self, name: &str, best: usize) -> MapFigure {
        let ranked: Vec<usize> = self.ranking().into_iter().take(best).collect();
        let mut heights: Vec<f64> = self.candidates.iter().map(|c| c.height_m).collect();
        heights.sort_by(f64::total_cmp);
        heights.dedup();
        let panels = heights
            .iter()
            .map(|&h| MapPanel {
                title: format!("candidates {h:.2} m high"),
                values: self
                    .candidates
                    .iter()
                    .filter(|c| c.height_m == h)
                    .map(|c| (c.position_m[0], c.position_m[1], c.ctcr))
                    .collect(),
                ringed: ranked
                    .iter()
                    .map(|&k| &self.candidates[k])
                    .filter(|c| c.height_m == h)
                    .map(|c| (c.position_m[0], c.position_m[1]))
                    .collect(),
                markers: self
                    .cameras
                    .iter()
                    .map(|(name, p)| (p[0], p[1], format!(" {name} ({:.1} m)", p[2])))
                    .collect(),
                path: self.path_m.iter().map(|p| (p[0], p[1])).collect(),
            })
            .collect();
        MapFigure {
            name: name.to_owned(),
            columns: heights.len().min(3),
            panels,
            x_title: "x (m, towards the first camera)".into(),
            y_title: "y (m)".into(),
            value_title: "CTCR of one more camera here".into(),
            marker_title: "rig camera (height)".into(),
            ring_title: format!("best {best}"),
            path_title: "subject".into(),
        }
    }
}

#[cfg(test)]
mod tests;
