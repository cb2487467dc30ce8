//! The activepose recording format (`activepose-recording/1`): the run's settings and every
//! step of every episode (cameras, detections, truth, the team's estimate, rewards), as
//! written by `activepose simulate --record` and `activepose eval --keep-recordings`, drawn
//! by the viewer and read by the Python package (through its binding of [`read`]). Records
//! are built step by step from the world's reports ([`StepRecord::new`]), serialised with
//! [`Recording::to_json`], and read back with every field checked ([`read`], [`parse`]).
//! The format is described field by field in the repository's `docs/recording.md`.

use std::path::Path;

use activepose_pose::skeleton::JOINT_COUNT;
use activepose_sim::scene::SceneConfig;
use activepose_sim::world::{AimedAt, StepReport, World};
use glam::Vec3;
use serde::{Deserialize, Serialize};

pub use crate::camera::{CameraRecord, camera_of, camera_record, centred_image_size};
use crate::{FormatError, json};

/// The format this version writes. Optional fields were added to it over time (the scene,
/// image sizes, the closest camera, the policy's prediction): readers ignore fields they do
/// not know and fall back where a field is missing, so the version changes only when a field
/// is removed or changes meaning (docs/recording.md).
pub const FORMAT: &str = "activepose-recording/1";

/// The formats this version reads.
pub const READABLE: [&str; 1] = [FORMAT];

/// A recording: the run's settings and every step of every episode.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Recording {
    /// [`FORMAT`] when written; one of [`READABLE`] when read.
    pub format: String,
    /// The scene's name.
    pub scene: String,
    /// The scene itself (area, camera box, terrain, obstacles), so that a recording of a
    /// scene file can be drawn without the file (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene_config: Option<SceneConfig>,
    /// The command line that made it.
    pub command: String,
    /// The policy or method that flew the cameras (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy: Option<String>,
    /// Each camera's image `[width, height]`, pixels (optional; fixed through a run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_sizes: Option<Vec<[u32; 2]>>,
    /// The resolved `WorldConfig`, as written (kept as JSON so that recordings of other
    /// versions still read).
    pub world: serde_json::Value,
    /// The episodes, in the order they ran.
    pub episodes: Vec<EpisodeRecord>,
}

/// One episode.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Its seed.
    pub seed: u64,
    /// Every step, from step 1.
    pub steps: Vec<StepRecord>,
}

/// One step, after the cameras moved.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StepRecord {
    /// Step index since the episode's reset (1 for the first).
    pub step: usize,
    /// Each camera's action, one index per component (`0, 1, 2` = `-, 0, +`).
    pub actions: Vec<Vec<usize>>,
    /// Each camera after the move.
    pub cameras: Vec<CameraRecord>,
    /// Per camera, everyone it detected.
    pub detections: Vec<Vec<DetectionRecord>>,
    /// Per person (the target first), the 14 true joints, metres, world frame.
    pub people: Vec<Vec<[f32; 3]>>,
    /// The team's estimate of the target's 14 joints, metres (`None`: lost).
    pub target_estimate: Vec<Option<[f32; 3]>>,
    /// Team reward `r(N)`.
    pub team_reward: f64,
    /// What each camera received.
    pub rewards: Vec<f64>,
    /// Each camera's Shapley value.
    pub shapley: Vec<f64>,
    /// Each camera's CTCR.
    pub ctcr: Vec<f64>,
    /// Smallest distance between a camera and a person's body centre line, metres (optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_camera_human_distance_m: Option<f32>,
    /// Per camera, the policy's prediction, made when it chose this step's actions, of the
    /// target's centre `(x, y)` after this step, metres, world frame (optional; absent for
    /// policies that do not predict).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub predicted_target: Option<Vec<[f32; 2]>>,
    /// Per camera, what its rule-based aiming turned it to at the start of this step:
    /// `estimate` (the team's estimate of the target), `own_box` (the target's box in its
    /// own image), `teammate_box` (a teammate's box of the target, ranged by people's
    /// stature: crowd_pose_v6), `last_estimate`, `held` (nothing to turn to), `ground_truth` (the authors'
    /// protocol) or `off` (no aiming). Optional: absent in recordings made before
    /// crowd_pose_v5.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aimed_at: Option<Vec<AimedAt>>,
}

/// One detected person in one camera.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DetectionRecord {
    /// The identity the camera's ReID assigned (0: the target, as the team believes).
    pub identity: usize,
    /// Who it really was.
    pub true_identity: usize,
    /// 14 keypoints `[u, v, confidence]`, pixels; confidence 0: nothing reported.
    pub keypoints: Vec<[f32; 3]>,
    /// Whether each joint was really visible.
    pub visible: Vec<bool>,
    /// `[x centre, y centre, width, height]`, pixels.
    pub bbox: [f32; 4],
}

impl Recording {
    /// An empty recording of runs in `world`, made by `command` with `policy`.
    ///
    /// # Errors
    /// The world's config does not serialise (never for a valid world).
    pub fn new(world: &World, command: String, policy: String) -> serde_json::Result<Self> {
        Ok(Self {
            format: FORMAT.into(),
            scene: world.scene().config.name.clone(),
            scene_config: Some(world.scene().config.clone()),
            command,
            policy: Some(policy),
            image_sizes: Some(
                world
                    .drones()
                    .iter()
                    .map(|d| {
                        let k = d.camera().intrinsics;
                        [k.width_px, k.height_px]
                    })
                    .collect(),
            ),
            world: serde_json::to_value(world.config())?,
            episodes: Vec::new(),
        })
    }

    /// The recording as the file holds it: compact JSON (one line, no indentation, about a
    /// quarter of the pretty size), ending in a newline.
    ///
    /// # Errors
    /// A field that does not serialise (never for a recording built here).
    pub fn to_json(&self) -> serde_json::Result<String> {
        let mut text = serde_json::to_string(self)?;
        text.push('\n');
        Ok(text)
    }

    /// The confidence above which triangulation used a keypoint in this run
    /// (`world.triangulation.min_confidence`; the default, the paper's 0.3, for worlds that do
    /// not say).
    pub fn triangulation_threshold(&self) -> f32 {
        self.world
            .get("triangulation")
            .and_then(|t| t.get("min_confidence"))
            .and_then(serde_json::Value::as_f64)
            .map_or(
                activepose_pose::triangulation::TriangulationConfig::default().min_confidence,
                |v| v as f32,
            )
    }

    /// Camera `i`'s image size `[width, height]`, pixels: the recorded one, or for
    /// recordings without `image_sizes` twice the principal point (the drones' intrinsics
    /// are centred).
    pub fn image_size(&self, camera: usize, raw: &CameraRecord) -> [u32; 2] {
        self.image_sizes
            .as_ref()
            .and_then(|sizes| sizes.get(camera).copied())
            .unwrap_or_else(|| centred_image_size(raw))
    }
}

impl StepRecord {
    /// The record of the step `report` describes, with `world` after it: the cameras,
    /// detections and truth from the world, the scores from the report. `estimate` is the
    /// target estimate to record (the report's, or a smoothed one), `rewards` what each camera
    /// received, `predicted_target` as [`StepRecord::predicted_target`].
    pub fn new(
        world: &World,
        report: &StepReport,
        actions: &[Vec<usize>],
        rewards: Vec<f64>,
        estimate: &[Option<Vec3>],
        predicted_target: Option<Vec<[f32; 2]>>,
    ) -> Self {
        Self {
            step: report.step,
            actions: actions.to_vec(),
            cameras: world.drones().iter().map(|d| camera_record(&d.camera())).collect(),
            detections: report
                .detections
                .iter()
                .map(|list| {
                    list.iter()
                        .map(|d| DetectionRecord {
                            identity: d.identity.0,
                            true_identity: d.true_identity.0,
                            keypoints: d
                                .keypoints
                                .iter()
                                .map(|k| [k.uv_px.x, k.uv_px.y, k.confidence])
                                .collect(),
                            visible: d.visible.to_vec(),
                            bbox: d.bbox,
                        })
                        .collect()
                })
                .collect(),
            people: world
                .crowd()
                .people()
                .iter()
                .map(|p| p.pose.joints.iter().map(|j| j.to_array()).collect())
                .collect(),
            target_estimate: estimate.iter().map(|p| p.map(|p| p.to_array())).collect(),
            team_reward: report.team_reward,
            rewards,
            shapley: report.shapley.clone(),
            ctcr: report.ctcr.clone(),
            min_camera_human_distance_m: Some(report.min_camera_human_distance_m),
            predicted_target,
            aimed_at: Some(report.aimed_at.clone()),
        }
    }
}

/// Reads and checks the recording at `path`.
///
/// # Errors
/// A [`FormatError`] naming the file, the field and what was expected.
pub fn read(path: &Path) -> Result<Recording, FormatError> {
    let name = path.display().to_string();
    parse(&name, &json::read_text(path)?)
}

/// Parses and checks recording text; `name` is used in messages.
///
/// # Errors
/// A [`FormatError`] naming the field and what was expected.
pub fn parse(name: &str, text: &str) -> Result<Recording, FormatError> {
    let recording: Recording = json::parse(name, text).map_err(|error| {
        // A recording of another version is named as such, not by the first field it lacks
        // (the text is read a second time only when it does not parse).
        #[derive(Deserialize)]
        struct Versioned {
            format: String,
        }
        match serde_json::from_str::<Versioned>(text) {
            Ok(Versioned { format }) if !READABLE.contains(&format.as_str()) => FormatError {
                location: format!("{name}: format"),
                message: unreadable_format(&format),
            },
            _ => error,
        }
    })?;
    check(&recording).map_err(|(field, message)| FormatError {
        location: format!("{name}: {field}"),
        message,
    })?;
    Ok(recording)
}

/// The message for a recording of `format`, which this version does not read.
fn unreadable_format(format: &str) -> String {
    format!("`{format}` is not a recording format this version reads ({})", READABLE.join(", "))
}

/// Checks what `serde` cannot: the format, the sizes of every per-camera, per-person and
/// per-joint list, and the cameras. Errors are `(field, message)`.
fn check(recording: &Recording) -> Result<(), (String, String)> {
    if !READABLE.contains(&recording.format.as_str()) {
        return Err(("format".into(), unreadable_format(&recording.format)));
    }
    if recording.episodes.is_empty() {
        return Err(("episodes".into(), "the recording has no episode".into()));
    }
    for (e, episode) in recording.episodes.iter().enumerate() {
        if episode.steps.is_empty() {
            return Err((format!("episodes[{e}].steps"), "the episode has no step".into()));
        }
        let cameras = episode.steps[0].cameras.len();
        for (s, step) in episode.steps.iter().enumerate() {
            check_step(recording, step, cameras).map_err(|(field, message)| {
                (format!("episodes[{e}].steps[{s}].{field}"), message)
            })?;
        }
    }
    Ok(())
}

fn check_step(
    recording: &Recording,
    step: &StepRecord,
    cameras: usize,
) -> Result<(), (String, String)> {
    let count = |field: &str, got: usize, want: usize, what: &str| {
        if got == want {
            Ok(())
        } else {
            Err((field.to_owned(), format!("has {got} entries, expected {want} ({what})")))
        }
    };
    if cameras == 0 {
        return Err(("cameras".into(), "need at least one camera".into()));
    }
    count("cameras", step.cameras.len(), cameras, "as many cameras as the first step")?;
    for (i, raw) in step.cameras.iter().enumerate() {
        camera_of(raw, recording.image_size(i, raw)).map_err(|m| (format!("cameras[{i}]"), m))?;
    }
    for (field, got) in [
        ("detections", step.detections.len()),
        ("ctcr", step.ctcr.len()),
        ("shapley", step.shapley.len()),
        ("rewards", step.rewards.len()),
    ] {
        count(field, got, cameras, "one per camera")?;
    }
    if let Some(aimed) = &step.aimed_at {
        count("aimed_at", aimed.len(), cameras, "one per camera")?;
    }
    if let Some(predicted) = &step.predicted_target {
        count("predicted_target", predicted.len(), cameras, "one per camera")?;
    }
    if step.people.is_empty() {
        return Err(("people".into(), "need at least the target".into()));
    }
    for (h, joints) in step.people.iter().enumerate() {
        count(&format!("people[{h}]"), joints.len(), JOINT_COUNT, "joints")?;
    }
    count("target_estimate", step.target_estimate.len(), JOINT_COUNT, "joints")?;
    for (i, list) in step.detections.iter().enumerate() {
        for (d, detection) in list.iter().enumerate() {
            let at = |field: &str| format!("detections[{i}][{d}].{field}");
            count(&at("keypoints"), detection.keypoints.len(), JOINT_COUNT, "joints")?;
            count(&at("visible"), detection.visible.len(), JOINT_COUNT, "joints")?;
            if detection.true_identity >= step.people.len() {
                return Err((
                    at("true_identity"),
                    format!(
                        "{} names no person (the step has {})",
                        detection.true_identity,
                        step.people.len()
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one-step recording without the optional fields (as early versions wrote them): one
    /// camera 4 m in front of a person.
    fn v1() -> String {
        let joints = vec![[0.0, 0.0, 1.0]; 14];
        serde_json::json!({
            "format": "activepose-recording/1",
            "scene": "blank",
            "command": "activepose simulate",
            "world": {},
            "episodes": [{"seed": 0, "steps": [{
                "step": 1,
                "actions": [[1, 1, 1]],
                "cameras": [{"K": [[160, 0, 160], [0, 160, 120], [0, 0, 1]],
                             "R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 4]}],
                "detections": [[{"identity": 0, "true_identity": 0,
                                 "keypoints": vec![[160.0, 120.0, 0.9]; 14],
                                 "visible": vec![true; 14], "bbox": [160, 120, 20, 40]}]],
                "people": [joints],
                "target_estimate": vec![serde_json::Value::Null; 14],
                "team_reward": 0.5, "rewards": [0.5], "shapley": [0.5], "ctcr": [0.5]
            }]}]
        })
        .to_string()
    }

    #[test]
    fn recordings_without_the_optional_fields_still_read() {
        let recording = parse("old.json", &v1()).unwrap();
        let step = &recording.episodes[0].steps[0];
        assert!(step.min_camera_human_distance_m.is_none() && step.predicted_target.is_none());
        assert!(recording.scene_config.is_none());
        assert_eq!(recording.image_size(0, &step.cameras[0]), [320, 240]);
        assert_eq!(recording.triangulation_threshold(), 0.3);
        let stricter =
            v1().replace(r#""world":{}"#, r#""world":{"triangulation":{"min_confidence":0.5}}"#);
        assert_eq!(parse("r.json", &stricter).unwrap().triangulation_threshold(), 0.5);
    }

    #[test]
    fn each_cameras_aim_source_is_recorded_and_checked() {
        let aimed = v1().replace(r#""ctcr":[0.5]"#, r#""ctcr":[0.5],"aimed_at":["own_box"]"#);
        let recording = parse("r.json", &aimed).unwrap();
        assert_eq!(recording.episodes[0].steps[0].aimed_at, Some(vec![AimedAt::OwnBox]));
        assert!(parse("old.json", &v1()).unwrap().episodes[0].steps[0].aimed_at.is_none());
        let two = aimed.replace(r#"["own_box"]"#, r#"["own_box","held"]"#);
        let e = parse("r.json", &two).unwrap_err().to_string();
        assert!(e.contains("steps[0].aimed_at") && e.contains("one per camera"), "{e}");
    }

    #[test]
    fn bad_recordings_name_the_field() {
        let error = |text: String| parse("r.json", &text).unwrap_err().to_string();
        let e = error(v1().replace("recording/1", "recording/9"));
        assert!(e.contains("r.json: format") && e.contains("recording/9"), "{e}");
        let e = error(v1().replace("\"visible\":[true,", "\"visible\":["));
        assert!(e.contains("episodes[0].steps[0].detections[0][0].visible"), "{e}");
        let e = error(v1().replace("\"true_identity\":0", "\"true_identity\":3"));
        assert!(e.contains("true_identity") && e.contains("names no person"), "{e}");
        let e = error(v1().replace("[0,0,1]]", "[0,0,2]]"));
        assert!(e.contains("cameras[0]") && e.contains("K must be"), "{e}");
        let e = error(v1().replace("\"ctcr\":[0.5]", "\"ctcr\":[]"));
        assert!(e.contains("steps[0].ctcr") && e.contains("one per camera"), "{e}");
        let e = error(r#"{"format": "activepose-recording/0", "episodes": []}"#.into());
        assert!(
            e.contains("r.json: format: `activepose-recording/0` is not a recording format"),
            "another version is named before any field it lacks: {e}"
        );
        let e = error("{\"format\": ".into());
        assert!(e.contains("not valid JSON"), "{e}");
        let e = error(v1().replace("\"team_reward\":0.5", "\"team_reward\":\"high\""));
        assert!(e.contains("team_reward"), "{e}");
    }

    #[test]
    fn a_recorded_run_reads_back_as_written() {
        use activepose_sim::scene::Scene;
        use activepose_sim::world::WorldConfig;
        let scene = std::sync::Arc::new(Scene::builtin("blank").unwrap());
        let config = WorldConfig { cameras: 2, humans: 3, ..WorldConfig::default() };
        let mut world = World::new(scene, config, 4).unwrap();
        let mut recording = Recording::new(&world, "test".into(), "fixed".into()).unwrap();
        let mut steps = Vec::new();
        for _ in 0..3 {
            let actions = vec![vec![1, 1, 1]; 2];
            let checked = world.config().action_space.check_per_camera(&actions, 2).unwrap();
            let report = world.step(&checked).unwrap();
            let rewards = report.ctcr.clone();
            let estimate = report.target_estimate;
            steps.push(StepRecord::new(&world, &report, &actions, rewards, &estimate, None));
        }
        recording.episodes.push(EpisodeRecord { seed: 4, steps });
        let text = recording.to_json().unwrap();
        assert!(text.ends_with('\n') && text.lines().count() == 1);
        let again = parse("run.json", &text).unwrap();
        assert_eq!(again.to_json().unwrap(), text, "reading and writing again changes nothing");
        let step = &again.episodes[0].steps[2];
        assert_eq!((step.step, step.cameras.len(), step.people.len()), (3, 2, 3));
        assert_eq!(
            again.image_size(1, &step.cameras[1]),
            [
                world.drones()[1].camera().intrinsics.width_px,
                world.drones()[1].camera().intrinsics.height_px
            ]
        );
        let missing = read(Path::new("/nonexistent/run.json")).unwrap_err();
        assert!(missing.to_string().contains("/nonexistent/run.json: cannot read the file"));
    }

    #[test]
    fn cameras_round_trip_through_the_record() {
        let raw: CameraRecord = serde_json::from_str(
            r#"{"K": [[160, 0, 150], [0, 170, 110], [0, 0, 1]], "R": [[0, 0, -1], [0, 1, 0], [1, 0, 0]], "t": [1, 2, 4]}"#,
        )
        .unwrap();
        let camera = camera_of(&raw, [300, 220]).unwrap();
        let again = camera_record(&camera);
        assert_eq!(again.k, raw.k);
        assert_eq!(again.r, raw.r);
        assert_eq!(again.t, raw.t);
        assert_eq!(camera.intrinsics.width_px, 300);
    }
}
