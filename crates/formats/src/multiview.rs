//! One multi-view triangulation problem as JSON: what `activepose synth` writes and
//! `triangulate` and `ctcr` read, parsed and checked field by field.
//!
//! ```json
//! {
//!   "cameras": [{"K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], "R": [[...], [...], [...]], "t": [x, y, z]}],
//!   "views": [{"keypoints": [[u, v, confidence], ...]}],
//!   "ground_truth": [[x, y, z], ...]
//! }
//! ```
//! `x_cam = R x_world + t`, metres; one view per camera, in the same order; the same number
//! of joints in every view; confidence in `[0, 1]`, `0` meaning not detected.
//! `ground_truth` is required by `ctcr` only. The full description is the repository's `docs/cli-formats.md`.

use std::path::Path;

use activepose_geometry::{ProjectionMatrix, RigidTransform};
use activepose_pose::triangulation::{Keypoint, View, views_of};
use glam::{Mat3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::FormatError;
use crate::camera::CameraRecord;

/// The file as written: what `synth` writes and `triangulate` and `ctcr` read.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInput {
    /// One entry per camera.
    pub cameras: Vec<CameraRecord>,
    /// One entry per camera, same order.
    pub views: Vec<RawView>,
    /// True joint positions, metres (`ctcr` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_truth: Option<Vec<[f64; 3]>>,
}

/// One camera's keypoints: `[u, v, confidence]` per joint.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawView {
    /// Pixel position and confidence per joint.
    pub keypoints: Vec<[f64; 3]>,
}

/// Checked input: projection matrices, keypoints and (optionally) the ground truth.
#[derive(Debug, Clone)]
pub struct MultiViewInput {
    /// `P = K [R | t]` per camera.
    pub projections: Vec<ProjectionMatrix>,
    /// Keypoints per view, one per joint.
    pub keypoints: Vec<Vec<Keypoint>>,
    /// True joint positions, metres, when given.
    pub ground_truth: Option<Vec<Vec3>>,
}

impl MultiViewInput {
    /// The views, borrowing from the input.
    pub fn views(&self) -> Vec<View<'_>> {
        views_of(&self.projections, &self.keypoints)
    }
}

/// Reads and checks the problem at `path` (`-`: standard input).
///
/// # Errors
/// A [`FormatError`] naming the file, the field and what was expected.
pub fn read(path: &Path) -> Result<MultiViewInput, FormatError> {
    let name = path.display().to_string();
    let text = if name == "-" {
        std::io::read_to_string(std::io::stdin()).map_err(|e| FormatError {
            location: name.clone(),
            message: format!("cannot read standard input: {e}"),
        })?
    } else {
        crate::json::read_text(path)?
    };
    parse(&name, &text)
}

/// Parses and checks input text; `name` is used in messages.
///
/// # Errors
/// A [`FormatError`] naming the field and what was expected.
pub fn parse(name: &str, text: &str) -> Result<MultiViewInput, FormatError> {
    let raw: RawInput = crate::json::parse(name, text)?;
    let fail = |field: String, message: String| FormatError {
        location: format!("{name}: {field}"),
        message,
    };
    if raw.cameras.is_empty() {
        return Err(fail("cameras".into(), "need at least one camera".into()));
    }
    if raw.views.len() != raw.cameras.len() {
        return Err(fail(
            "views".into(),
            format!(
                "has {} views but there are {} cameras (one view per camera, same order)",
                raw.views.len(),
                raw.cameras.len()
            ),
        ));
    }
    if raw.cameras.len() > activepose_pose::ViewSet::MAX_VIEWS {
        return Err(fail(
            "cameras".into(),
            format!(
                "at most {} cameras are supported, got {}",
                activepose_pose::ViewSet::MAX_VIEWS,
                raw.cameras.len()
            ),
        ));
    }
    let projections = raw
        .cameras
        .iter()
        .enumerate()
        .map(|(i, camera)| {
            projection(camera)
                .map_err(|(field, message)| fail(format!("cameras[{i}].{field}"), message))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let joints = raw.views[0].keypoints.len();
    let mut keypoints = Vec::with_capacity(raw.views.len());
    for (i, view) in raw.views.iter().enumerate() {
        if view.keypoints.len() != joints {
            return Err(fail(
                format!("views[{i}].keypoints"),
                format!(
                    "has {} joints but views[0] has {joints} (every view needs the same joints)",
                    view.keypoints.len()
                ),
            ));
        }
        let checked = view
            .keypoints
            .iter()
            .enumerate()
            .map(|(j, [u, v, confidence])| {
                let field = format!("views[{i}].keypoints[{j}]");
                if !(0.0..=1.0).contains(confidence) {
                    return Err(fail(field, format!("confidence {confidence} is outside [0, 1]")));
                }
                let uv = Vec2::new(*u as f32, *v as f32);
                if *confidence > 0.0 && !uv.is_finite() {
                    return Err(fail(
                        field,
                        "a detected keypoint needs finite pixel coordinates (within f32 range)"
                            .into(),
                    ));
                }
                Ok(Keypoint::detected(uv, *confidence as f32))
            })
            .collect::<Result<Vec<_>, _>>()?;
        keypoints.push(checked);
    }
    let ground_truth = match raw.ground_truth {
        None => None,
        Some(points) => {
            if points.len() != joints {
                return Err(fail(
                    "ground_truth".into(),
                    format!("has {} joints but the views have {joints}", points.len()),
                ));
            }
            let mut checked = Vec::with_capacity(joints);
            for (j, p) in points.iter().enumerate() {
                if !p.iter().all(|x| (*x as f32).is_finite()) {
                    return Err(fail(
                        format!("ground_truth[{j}]"),
                        "coordinates must be finite numbers (metres, within f32 range)".into(),
                    ));
                }
                checked.push(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32));
            }
            Some(checked)
        }
    };
    Ok(MultiViewInput { projections, keypoints, ground_truth })
}

/// `P = K [R | t]` in `f64`, after checking `K` and `R`. Errors are `(field, message)`.
fn projection(camera: &CameraRecord) -> Result<ProjectionMatrix, (&'static str, String)> {
    let k = camera.k;
    if !k.iter().flatten().all(|x| (*x as f32).is_finite()) {
        return Err(("K", "entries must be finite numbers".into()));
    }
    let upper_triangular = k[1][0] == 0.0 && k[2][0] == 0.0 && k[2][1] == 0.0 && k[2][2] == 1.0;
    if !upper_triangular || k[0][0] <= 0.0 || k[1][1] <= 0.0 {
        return Err((
            "K",
            format!(
                "must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0 (pixels), got {k:?}"
            ),
        ));
    }
    if !camera.t.iter().all(|x| (*x as f32).is_finite()) {
        return Err(("t", "entries must be finite numbers (metres, within f32 range)".into()));
    }
    let r = camera.r;
    let rotation = Mat3::from_cols_array_2d(&r.map(|row| row.map(|x| x as f32))).transpose();
    RigidTransform::try_new(rotation, Vec3::ZERO).map_err(|e| ("R", e.to_string()))?;
    let mut p = [[0.0; 4]; 3];
    for (row, out) in p.iter_mut().enumerate() {
        for col in 0..3 {
            out[col] = (0..3).map(|m| k[row][m] * r[m][col]).sum();
        }
        out[3] = (0..3).map(|m| k[row][m] * camera.t[m]).sum();
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"{
        "cameras": [
            {"K": [[160, 0, 160], [0, 160, 120], [0, 0, 1]], "R": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "t": [0, 0, 4]},
            {"K": [[160, 0, 160], [0, 160, 120], [0, 0, 1]], "R": [[0, 0, -1], [0, 1, 0], [1, 0, 0]], "t": [0, 0, 4]}
        ],
        "views": [{"keypoints": [[160, 120, 0.9]]}, {"keypoints": [[0, 0, 0]]}]
    }"#;

    #[test]
    fn good_input_parses() {
        let input = parse("in.json", GOOD).unwrap();
        assert_eq!(input.keypoints[0].len(), 1);
        assert_eq!(input.projections[0][2], [0.0, 0.0, 1.0, 4.0]);
        assert_eq!(input.keypoints[1][0].confidence, 0.0);
    }

    fn error_of(text: &str) -> String {
        parse("in.json", text).unwrap_err().to_string()
    }

    #[test]
    fn errors_name_the_field() {
        let bad_rotation = GOOD.replacen(
            "[[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
            "[[2, 0, 0], [0, 1, 0], [0, 0, 1]]",
            1,
        );
        assert!(
            error_of(&bad_rotation).starts_with("in.json: cameras[0].R: "),
            "{}",
            error_of(&bad_rotation)
        );
        let bad_k = GOOD.replacen("[0, 0, 1]], \"R\"", "[0, 0, 2]], \"R\"", 1);
        assert!(error_of(&bad_k).contains("cameras[0].K"));
        let short_row = GOOD.replacen("\"t\": [0, 0, 4]", "\"t\": [0, 4]", 1);
        assert!(error_of(&short_row).contains("cameras[0].t"), "{}", error_of(&short_row));
        let bad_conf = GOOD.replace("0.9]", "1.5]");
        assert!(error_of(&bad_conf).contains("views[0].keypoints[0]: confidence 1.5"));
        let mismatch = GOOD.replace("[[0, 0, 0]]", "[[0, 0, 0], [1, 1, 0.5]]");
        assert!(error_of(&mismatch).contains("views[1].keypoints: has 2 joints"));
        let unknown = GOOD.replacen("\"views\"", "\"viewz\": 1, \"views\"", 1);
        assert!(error_of(&unknown).contains("unknown field `viewz`"), "{}", error_of(&unknown));
        let one_view = GOOD.replace(", {\"keypoints\": [[0, 0, 0]]}", "");
        assert!(error_of(&one_view).contains("views: has 1 views but there are 2 cameras"));
        let truth =
            GOOD.replacen("\"views\"", "\"ground_truth\": [[0, 0, 0], [1, 1, 1]], \"views\"", 1);
        assert!(error_of(&truth).contains("ground_truth: has 2 joints but the views have 1"));
        assert!(error_of("{").starts_with("in.json: not valid JSON"), "{}", error_of("{"));
        let huge = GOOD.replace("[160, 120, 0.9]", "[1e39, 120, 0.9]");
        assert!(error_of(&huge).contains("views[0].keypoints[0]"), "{}", error_of(&huge));
        let huge_truth =
            GOOD.replacen("\"views\"", "\"ground_truth\": [[1e39, 0, 0]], \"views\"", 1);
        assert!(error_of(&huge_truth).contains("ground_truth[0]"), "{}", error_of(&huge_truth));
    }
}
