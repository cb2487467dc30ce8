//! One episode of a recording as a Rerun file (`.rrd`): the static scene first, then every
//! step on the `step` timeline, every entity logged at every step (empty when there is
//! nothing) so that nothing stale lingers. The entity tree is in [`super::paths`].

use std::path::Path;

use activepose_geometry::Camera;
use activepose_pose::metrics::{FrameMetrics, LostJoints};
use activepose_sim::scene::Scene;
use anyhow::Context;
use glam::{Vec2, Vec3};
use rerun::blueprint::components::PlayState;
use rerun::{
    Boxes2D, Boxes3D, Color, Cylinders3D, LineStrips2D, LineStrips3D, Pinhole, Points2D, Points3D,
    Radius, RecordingStream, Scalars, SeriesLines, Transform3D, ViewCoordinates,
    components::{FillMode, PinholeProjection},
};

use super::geometry::{
    bones, frustum_corners, known_bones, min_camera_person_distance, projected_bones,
    world_from_camera,
};
use super::marks::{cross, image_marks};
use super::palette::{self, Rgb};
use super::{layout, paths};
use activepose_formats::recording::{EpisodeRecord, Recording, StepRecord, camera_of};

/// Where the pinhole's frustum ends, metres in front of the camera.
const FRUSTUM_DEPTH_M: f32 = 0.6;

/// Writes episode `episode` of `recording` to `out` (atomically: to a `.partial` sibling,
/// renamed when complete), with the layout of [`layout::blueprint`] and the time cursor as
/// `play` says.
///
/// # Errors
/// An episode index out of range, a camera that does not convert (the recording was not
/// checked), or a failure writing the file.
pub fn write(
    recording: &Recording,
    episode: usize,
    out: &Path,
    play: PlayState,
) -> anyhow::Result<()> {
    let record = recording.episodes.get(episode).with_context(|| {
        format!(
            "episode {episode} is out of range: the recording has {} (0..={})",
            recording.episodes.len(),
            recording.episodes.len().saturating_sub(1)
        )
    })?;
    let cameras = record.steps.first().map_or(0, |s| s.cameras.len());
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let partial = out.with_file_name(format!(".{name}.partial"));
    let stream = rerun::RecordingStreamBuilder::new("activepose")
        .recording_name(format!(
            "{} on {}, episode {episode} (seed {})",
            recording.policy.as_deref().unwrap_or("cameras"),
            recording.scene,
            record.seed
        ))
        // Whatever RERUN says in the environment: the user asked for the file.
        .enabled(true)
        .with_blueprint(layout::blueprint(cameras, play))
        .save(&partial)
        .with_context(|| format!("creating {}", partial.display()))?;
    stream.set_log_time_enabled(false);
    log_episode(&stream, recording, record)
        .with_context(|| format!("writing {}", partial.display()))?;
    stream.flush_blocking().with_context(|| format!("writing {}", partial.display()))?;
    // The file sink writes the footer when the stream is dropped.
    drop(stream);
    std::fs::rename(&partial, out)
        .with_context(|| format!("moving the result to {}", out.display()))
}

/// The cameras of one step, checked.
fn cameras_of(recording: &Recording, step: &StepRecord) -> anyhow::Result<Vec<Camera>> {
    step.cameras
        .iter()
        .enumerate()
        .map(|(i, raw)| {
            camera_of(raw, recording.image_size(i, raw))
                .map_err(|m| anyhow::anyhow!("step {}: cameras[{i}]: {m}", step.step))
        })
        .collect()
}

fn log_episode(
    stream: &RecordingStream,
    recording: &Recording,
    record: &EpisodeRecord,
) -> anyhow::Result<()> {
    let first = record.steps.first().context("the episode has no step")?;
    let first_cameras = cameras_of(recording, first)?;
    log_static(stream, recording, &first_cameras)?;
    let threshold = recording.triangulation_threshold();
    for (k, step) in record.steps.iter().enumerate() {
        stream.set_time_sequence("step", step.step as i64);
        // The prediction made when the next step's actions were chosen, from what the cameras
        // saw at this step: where the target will be next.
        let next = record.steps.get(k + 1).and_then(|s| s.predicted_target.as_deref());
        let cameras = cameras_of(recording, step)?;
        log_step(stream, step, &cameras, next, threshold)?;
    }
    Ok(())
}

fn colour(rgb: Rgb) -> Color {
    Color::from_rgb(rgb[0], rgb[1], rgb[2])
}

fn faint(rgb: Rgb, alpha: u8) -> Color {
    Color::from_unmultiplied_rgba(rgb[0], rgb[1], rgb[2], alpha)
}

/// The scene, as recorded (`scene_config`) or rebuilt from its name (recordings without it);
/// `None` when neither works.
fn scene_of(recording: &Recording) -> Option<Scene> {
    let rebuilt = match &recording.scene_config {
        Some(config) => Scene::new(config.clone(), "the recording's scene_config"),
        None => Scene::by_name_or_path(&recording.scene),
    };
    match rebuilt {
        Ok(scene) => Some(scene),
        Err(e) => {
            eprintln!("warning: drawing no ground or obstacles: {e}");
            None
        }
    }
}

fn log_static(
    stream: &RecordingStream,
    recording: &Recording,
    cameras: &[Camera],
) -> anyhow::Result<()> {
    stream.log_static(paths::WORLD, &ViewCoordinates::RIGHT_HAND_Z_UP())?;
    if let Some(scene) = scene_of(recording) {
        let shapes = super::scene::scene_shapes(&scene);
        let strips = |lines: &[Vec<Vec3>]| -> Vec<Vec<[f32; 3]>> {
            lines.iter().map(|l| l.iter().map(|p| p.to_array()).collect()).collect()
        };
        stream.log_static(
            "world/ground/grid",
            &LineStrips3D::new(strips(&shapes.grid))
                .with_colors([colour(palette::GRID)])
                .with_radii([Radius::new_ui_points(0.5)]),
        )?;
        stream.log_static(
            "world/ground/area",
            &LineStrips3D::new(strips(std::slice::from_ref(&shapes.area)))
                .with_colors([colour(palette::AREA)])
                .with_radii([Radius::new_ui_points(1.0)]),
        )?;
        let (mins, sizes): (Vec<[f32; 3]>, Vec<[f32; 3]>) = shapes.boxes.iter().copied().unzip();
        stream.log_static(
            "world/obstacles/boxes",
            &Boxes3D::from_mins_and_sizes(mins, sizes)
                .with_colors([faint(palette::OBSTACLE, 160)])
                .with_fill_mode(FillMode::TransparentFillMajorWireframe),
        )?;
        stream.log_static(
            "world/obstacles/cylinders",
            &Cylinders3D::from_lengths_and_radii(
                shapes.cylinders.iter().map(|c| c.1),
                shapes.cylinders.iter().map(|c| c.2),
            )
            .with_centers(shapes.cylinders.iter().map(|c| c.0))
            .with_colors([faint(palette::OBSTACLE, 200)])
            .with_fill_mode(FillMode::Solid),
        )?;
    }
    for (i, camera) in cameras.iter().enumerate() {
        let k = camera.intrinsics;
        let (w, h) = (k.width_px as f32, k.height_px as f32);
        stream.log_static(
            paths::camera(i),
            &Pinhole::new(PinholeProjection::from_focal_length_and_principal_point(
                [k.fx, k.fy],
                [k.cx, k.cy],
            ))
            .with_resolution([w, h])
            .with_image_plane_distance(FRUSTUM_DEPTH_M)
            .with_color(colour(palette::camera(i)))
            .with_line_width(Radius::new_ui_points(1.5)),
        )?;
        stream.log_static(
            format!("{}/frame", paths::image(i)),
            &Boxes2D::from_mins_and_sizes([(0.0, 0.0)], [(w, h)])
                .with_colors([colour(palette::camera(i))])
                .with_radii([Radius::new_ui_points(1.0)])
                .with_draw_order(0.0),
        )?;
        stream.log_static(
            format!("{}/cam{i}", paths::CTCR),
            &SeriesLines::new()
                .with_colors([colour(palette::camera(i))])
                .with_names([format!("cam {i}")]),
        )?;
    }
    for (path, name, rgb) in [
        (paths::MPJPE, "target MPJPE (mm)", palette::ESTIMATE),
        (paths::TEAM_REWARD, "team reward", palette::TEAM_REWARD),
        (paths::MIN_DISTANCE, "closest camera (m)", palette::MIN_DISTANCE),
    ] {
        stream.log_static(
            path,
            &SeriesLines::new().with_colors([colour(rgb)]).with_names([name]).with_widths([2.0]),
        )?;
    }
    Ok(())
}

fn points(p: &[Vec3]) -> Vec<[f32; 3]> {
    p.iter().map(|p| p.to_array()).collect()
}

fn segments_3d(bones: &[[Vec3; 2]]) -> Vec<Vec<[f32; 3]>> {
    bones.iter().map(|[a, b]| vec![a.to_array(), b.to_array()]).collect()
}

fn segments_2d(segments: &[[Vec2; 2]]) -> Vec<Vec<[f32; 2]>> {
    segments.iter().map(|[a, b]| vec![a.to_array(), b.to_array()]).collect()
}

fn log_step(
    stream: &RecordingStream,
    step: &StepRecord,
    cameras: &[Camera],
    predicted_next: Option<&[[f32; 2]]>,
    threshold: f32,
) -> anyhow::Result<()> {
    let people: Vec<Vec<Vec3>> =
        step.people.iter().map(|p| p.iter().map(|&j| Vec3::from(j)).collect()).collect();
    let target = &people[0];
    let centres: Vec<Vec3> = cameras.iter().map(Camera::center).collect();
    for (i, camera) in cameras.iter().enumerate() {
        let (t, cols) = world_from_camera(camera);
        stream.log(paths::camera(i), &Transform3D::from_translation_mat3x3(t, cols))?;
    }
    // Camera ids beside the frustums, a little in front of each centre.
    let label_at: Vec<[f32; 3]> = cameras
        .iter()
        .map(|c| {
            let far = frustum_corners(c, FRUSTUM_DEPTH_M);
            (far[0] + 0.15 * Vec3::Z).to_array()
        })
        .collect();
    stream.log(
        "world/camera_labels",
        &Points3D::new(label_at)
            .with_labels(
                (0..cameras.len())
                    .map(|i| super::marks::camera_label(i, step.aimed_at.as_ref().map(|a| a[i]))),
            )
            .with_colors((0..cameras.len()).map(|i| colour(palette::camera(i))))
            .with_radii([Radius::new_ui_points(2.0)])
            .with_show_labels(true),
    )?;
    // The truth: the target thick and amber, everyone else thinner in their own colours.
    stream.log(
        "world/people/target/bones",
        &LineStrips3D::new(segments_3d(&bones(target)))
            .with_colors([colour(palette::TARGET)])
            .with_radii([0.03]),
    )?;
    stream.log(
        "world/people/target/joints",
        &Points3D::new(points(target)).with_colors([colour(palette::TARGET)]).with_radii([0.04]),
    )?;
    let centroid = target.iter().fold(Vec3::ZERO, |sum, &j| sum + j) / target.len() as f32;
    let top = target.iter().map(|j| j.z).fold(f32::MIN, f32::max);
    let head = centroid.truncate().extend(top + 0.3);
    stream.log(
        "world/people/target/label",
        &Points3D::new([head.to_array()])
            .with_labels(["target"])
            .with_colors([colour(palette::TARGET)])
            .with_radii([Radius::new_ui_points(1.0)])
            .with_show_labels(true),
    )?;
    let (mut other_bones, mut other_colours) = (Vec::new(), Vec::new());
    for (h, person) in people.iter().enumerate().skip(1) {
        for bone in bones(person) {
            other_bones.push(bone);
            other_colours.push(colour(palette::person(h)));
        }
    }
    stream.log(
        "world/people/others/bones",
        &LineStrips3D::new(segments_3d(&other_bones))
            .with_colors(other_colours)
            .with_radii([0.018]),
    )?;
    // The team's reconstruction: only the joints it found, bones between found joints.
    let estimate: Vec<Option<Vec3>> =
        step.target_estimate.iter().map(|p| p.map(Vec3::from)).collect();
    let found: Vec<Vec3> = estimate.iter().flatten().copied().collect();
    stream.log(
        "world/team/estimate/bones",
        &LineStrips3D::new(segments_3d(&known_bones(&estimate)))
            .with_colors([colour(palette::ESTIMATE)])
            .with_radii([0.015]),
    )?;
    stream.log(
        "world/team/estimate/joints",
        &Points3D::new(points(&found)).with_colors([colour(palette::ESTIMATE)]).with_radii([0.025]),
    )?;
    // Where the policy expects the target next: on the ground under it, one per camera.
    let feet = target.iter().map(|j| j.z).fold(f32::INFINITY, f32::min);
    let predicted: Vec<[f32; 3]> =
        predicted_next.unwrap_or_default().iter().map(|&[x, y]| [x, y, feet]).collect();
    stream.log(
        "world/team/predicted_next",
        &Points3D::new(predicted).with_colors([colour(palette::PREDICTED)]).with_radii([0.08]),
    )?;
    for (i, camera) in cameras.iter().enumerate() {
        log_image(stream, i, camera, step, &people, threshold)?;
    }
    let mpjpe = FrameMetrics::new(&estimate, target, LostJoints::Exclude)?.mpjpe_mm;
    stream.log(paths::MPJPE, &Scalars::single(mpjpe.map_or(f64::NAN, f64::from)))?;
    stream.log(paths::TEAM_REWARD, &Scalars::single(step.team_reward))?;
    for (i, ctcr) in step.ctcr.iter().enumerate() {
        stream.log(format!("{}/cam{i}", paths::CTCR), &Scalars::single(*ctcr))?;
    }
    let closest =
        step.min_camera_human_distance_m.or_else(|| min_camera_person_distance(&centres, &people));
    if let Some(d) = closest {
        stream.log(paths::MIN_DISTANCE, &Scalars::single(f64::from(d)))?;
    }
    Ok(())
}

/// Camera `i`'s image at one step: the truth faint underneath, then the detections (marked by
/// how triangulation, using keypoints above `threshold`, treats them).
fn log_image(
    stream: &RecordingStream,
    i: usize,
    camera: &Camera,
    step: &StepRecord,
    people: &[Vec<Vec3>],
    threshold: f32,
) -> anyhow::Result<()> {
    let image = paths::image(i);
    let (mut truth, mut truth_colours) = (Vec::new(), Vec::new());
    for (h, person) in people.iter().enumerate() {
        let (rgb, alpha) = if h == 0 { (palette::TARGET, 110) } else { (palette::OCCLUDED, 60) };
        for segment in projected_bones(camera, person) {
            truth.push(segment);
            truth_colours.push(faint(rgb, alpha));
        }
    }
    stream.log(
        format!("{image}/truth"),
        &LineStrips2D::new(segments_2d(&truth))
            .with_colors(truth_colours)
            .with_radii([Radius::new_ui_points(1.0)])
            .with_draw_order(1.0),
    )?;
    let marks = image_marks(camera, &step.detections[i], people, threshold);
    let (bones_px, bone_colours): (Vec<_>, Vec<_>) =
        marks.bones.iter().map(|(s, c)| (*s, colour(*c))).unzip();
    stream.log(
        format!("{image}/bones"),
        &LineStrips2D::new(segments_2d(&bones_px))
            .with_colors(bone_colours)
            .with_radii([Radius::new_ui_points(1.5)])
            .with_draw_order(3.0),
    )?;
    stream.log(
        format!("{image}/keypoints"),
        &Points2D::new(marks.seen.iter().map(|(p, _)| p.to_array()))
            .with_colors(marks.seen.iter().map(|(_, c)| colour(*c)))
            .with_radii([Radius::new_ui_points(2.5)])
            .with_draw_order(4.0),
    )?;
    stream.log(
        format!("{image}/occluded"),
        &Points2D::new(marks.occluded.iter().map(|p| p.to_array()))
            .with_colors([colour(palette::OCCLUDED)])
            .with_radii([Radius::new_ui_points(2.0)])
            .with_draw_order(4.0),
    )?;
    let crosses: Vec<[Vec2; 2]> = marks.dropped.iter().flat_map(|&p| cross(p, 4.0)).collect();
    stream.log(
        format!("{image}/dropped"),
        &LineStrips2D::new(segments_2d(&crosses))
            .with_colors([colour(palette::DROPPED)])
            .with_radii([Radius::new_ui_points(1.0)])
            .with_draw_order(5.0),
    )?;
    stream.log(
        format!("{image}/boxes"),
        &Boxes2D::from_centers_and_sizes(
            marks.boxes.iter().map(|b| b.0),
            marks.boxes.iter().map(|b| b.1),
        )
        .with_labels(marks.boxes.iter().map(|b| b.2.clone()))
        .with_colors(marks.boxes.iter().map(|b| faint(b.3, 170)))
        .with_radii([Radius::new_ui_points(0.75)])
        .with_draw_order(2.0),
    )?;
    Ok(())
}
