//! A camera as the files hold it: `K`, `R`, `t` of `camera_from_world`, row major.

use activepose_geometry::{Camera, Intrinsics, RigidTransform};
use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// One camera: `x_cam = R x_world + t`, pixel `= K x_cam / z` (the cameras of recordings and
/// of multi-view problems).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraRecord {
    /// Intrinsics, row major, pixels.
    #[serde(rename = "K")]
    pub k: [[f64; 3]; 3],
    /// Rotation of `camera_from_world`, row major.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// Translation of `camera_from_world`, metres.
    pub t: [f64; 3],
}

/// The image size `[width, height]` (pixels) of a camera whose principal point is the image
/// centre, as the drones' intrinsics are: twice the principal point.
pub fn centred_image_size(raw: &CameraRecord) -> [u32; 2] {
    [raw.k[0][2], raw.k[1][2]].map(|c| (2.0 * c).round().max(1.0) as u32)
}

/// `camera_from_world` as the recording's `K`, `R`, `t` (row major).
pub fn camera_record(camera: &Camera) -> CameraRecord {
    let rows = |m: Mat3| m.transpose().to_cols_array_2d().map(|row| row.map(f64::from));
    CameraRecord {
        k: rows(camera.intrinsics.image_from_camera()),
        r: rows(camera.camera_from_world.rotation),
        t: camera.camera_from_world.translation.to_array().map(f64::from),
    }
}

/// A recorded camera back as a [`Camera`] with an image of `size` pixels.
///
/// # Errors
/// A message naming the bad entry (`K` not `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]` with
/// positive focal lengths, `R` not a rotation, a non-finite `t`).
pub fn camera_of(raw: &CameraRecord, size: [u32; 2]) -> Result<Camera, String> {
    let k = raw.k.map(|row| row.map(|x| x as f32));
    if k[0][1] != 0.0 || k[1][0] != 0.0 || k[2] != [0.0, 0.0, 1.0] {
        return Err(format!("K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got {:?}", raw.k));
    }
    let intrinsics = Intrinsics::try_new(k[0][0], k[1][1], k[0][2], k[1][2], size[0], size[1])
        .map_err(|e| format!("K: {e}"))?;
    let rotation = Mat3::from_cols_array_2d(&raw.r.map(|row| row.map(|x| x as f32))).transpose();
    let translation = Vec3::from_array(raw.t.map(|x| x as f32));
    let camera_from_world =
        RigidTransform::try_new(rotation, translation).map_err(|e| format!("R, t: {e}"))?;
    Ok(Camera::new(intrinsics, camera_from_world))
}
