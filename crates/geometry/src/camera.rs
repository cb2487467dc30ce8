//! The pinhole camera: intrinsics, pose (position, pitch, yaw), projection and pixel rays.

use std::f32::consts::FRAC_PI_2;

use glam::{Mat3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::{GeometryError, ProjectionMatrix, Ray, RigidTransform};

/// Largest pitch magnitude a [`CameraPose`] accepts, radians (straight up or down). The
/// environment's tighter limit (85 deg in the paper's setting) is a config value there.
pub const MAX_PITCH_RAD: f32 = FRAC_PI_2;

/// Points closer than this to the camera plane (camera-frame `z`, metres) do not project.
const MIN_DEPTH_M: f32 = 1e-6;

fn finite(field: &'static str, value: f32) -> Result<f32, GeometryError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(GeometryError::NonFinite { field, value: value.into() })
    }
}

/// Pinhole intrinsics without distortion.
///
/// `u = fx * x / z + cx`, `v = fy * y / z + cy` for a camera-frame point `(x, y, z)`.
/// The image covers `u` in `[0, width_px)` and `v` in `[0, height_px)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawIntrinsics")]
pub struct Intrinsics {
    /// Focal length along `u`, pixels.
    pub fx: f32,
    /// Focal length along `v`, pixels.
    pub fy: f32,
    /// Principal point `u`, pixels.
    pub cx: f32,
    /// Principal point `v`, pixels.
    pub cy: f32,
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
}

impl Default for Intrinsics {
    /// The paper's camera: 320 x 240 px, 90 deg horizontal field of view, so `f = 160 px`,
    /// principal point at the centre.
    fn default() -> Self {
        Self::from_horizontal_fov(320, 240, 90f32.to_radians())
            .expect("the default field of view is valid")
    }
}

impl Intrinsics {
    /// Intrinsics with square pixels and the principal point at the image centre.
    ///
    /// # Errors
    /// [`GeometryError::OutOfRange`] when a size is zero or `horizontal_fov_rad` is not in
    /// `(0, pi)`.
    pub fn from_horizontal_fov(
        width_px: u32,
        height_px: u32,
        horizontal_fov_rad: f32,
    ) -> Result<Self, GeometryError> {
        let fov = finite("horizontal_fov", horizontal_fov_rad)?;
        if !(fov > 0.0 && fov < std::f32::consts::PI) {
            return Err(GeometryError::OutOfRange {
                field: "horizontal_fov",
                value: fov.to_degrees().into(),
                allowed: "(0, 180) deg",
            });
        }
        let focal = 0.5 * width_px as f32 / (0.5 * fov).tan();
        Self::try_new(
            focal,
            focal,
            0.5 * width_px as f32,
            0.5 * height_px as f32,
            width_px,
            height_px,
        )
    }

    /// General intrinsics.
    ///
    /// # Errors
    /// [`GeometryError::NonFinite`] for NaN or infinite numbers, [`GeometryError::OutOfRange`]
    /// for non-positive focal lengths or a zero image size.
    pub fn try_new(
        fx: f32,
        fy: f32,
        cx: f32,
        cy: f32,
        width_px: u32,
        height_px: u32,
    ) -> Result<Self, GeometryError> {
        for (field, value) in [("fx", fx), ("fy", fy)] {
            if finite(field, value)? <= 0.0 {
                return Err(GeometryError::OutOfRange {
                    field,
                    value: value.into(),
                    allowed: "> 0 px",
                });
            }
        }
        finite("cx", cx)?;
        finite("cy", cy)?;
        for (field, value) in [("width_px", width_px), ("height_px", height_px)] {
            if value == 0 {
                return Err(GeometryError::OutOfRange {
                    field,
                    value: value.into(),
                    allowed: ">= 1 px",
                });
            }
        }
        Ok(Self { fx, fy, cx, cy, width_px, height_px })
    }

    /// The calibration matrix `K = image_from_camera`.
    pub fn image_from_camera(&self) -> Mat3 {
        Mat3::from_cols(
            Vec3::new(self.fx, 0.0, 0.0),
            Vec3::new(0.0, self.fy, 0.0),
            Vec3::new(self.cx, self.cy, 1.0),
        )
    }

    /// Projects a camera-frame point to pixels; `None` when it is not in front of the camera
    /// (`z <= 1e-6 m`) or not finite. The pixel may lie outside the image: see
    /// [`Intrinsics::contains`].
    #[inline]
    pub fn project(&self, p_cam: Vec3) -> Option<Vec2> {
        if !p_cam.is_finite() || p_cam.z <= MIN_DEPTH_M {
            return None;
        }
        let inv_z = 1.0 / p_cam.z;
        Some(Vec2::new(self.fx * p_cam.x * inv_z + self.cx, self.fy * p_cam.y * inv_z + self.cy))
    }

    /// The camera-frame direction (with `z = 1`) through pixel `uv_px`.
    #[inline]
    pub fn unproject(&self, uv_px: Vec2) -> Vec3 {
        Vec3::new((uv_px.x - self.cx) / self.fx, (uv_px.y - self.cy) / self.fy, 1.0)
    }

    /// Whether a pixel position lies inside the image, `[0, width) x [0, height)`.
    #[inline]
    pub fn contains(&self, uv_px: Vec2) -> bool {
        uv_px.x >= 0.0
            && uv_px.y >= 0.0
            && uv_px.x < self.width_px as f32
            && uv_px.y < self.height_px as f32
    }
}

/// A camera pose with zero roll: position plus pitch and yaw.
///
/// `yaw` turns about world `z` (zero looks along `+x`, positive towards `+y`), `pitch` tilts
/// the optical axis up (positive) or down (negative). The camera's `x` (right) axis stays
/// horizontal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawCameraPose")]
pub struct CameraPose {
    /// Optical centre in the world frame, metres.
    pub position: Vec3,
    /// Pitch, radians in `[-pi/2, pi/2]`.
    pub pitch: f32,
    /// Yaw, radians (any finite value; not wrapped).
    pub yaw: f32,
}

impl CameraPose {
    /// A pose from position, pitch and yaw.
    ///
    /// # Errors
    /// [`GeometryError::NonFinite`] for NaN or infinite numbers, and
    /// [`GeometryError::OutOfRange`] for a pitch outside `[-pi/2, pi/2]`.
    pub fn new(position: Vec3, pitch: f32, yaw: f32) -> Result<Self, GeometryError> {
        finite("position.x", position.x)?;
        finite("position.y", position.y)?;
        finite("position.z", position.z)?;
        finite("yaw", yaw)?;
        if finite("pitch", pitch)?.abs() > MAX_PITCH_RAD {
            return Err(GeometryError::OutOfRange {
                field: "pitch",
                value: pitch.to_degrees().into(),
                allowed: "[-90, 90] deg",
            });
        }
        Ok(Self { position, pitch, yaw })
    }

    /// The pose at `position` whose optical axis points at `target`.
    ///
    /// # Errors
    /// [`GeometryError::OutOfRange`] when `target` coincides with `position`, and
    /// [`GeometryError::NonFinite`] for non-finite input.
    pub fn looking_at(position: Vec3, target: Vec3) -> Result<Self, GeometryError> {
        finite("target.x", target.x)?;
        finite("target.y", target.y)?;
        finite("target.z", target.z)?;
        finite("position.x", position.x)?;
        finite("position.y", position.y)?;
        finite("position.z", position.z)?;
        let d = target - position;
        let horizontal = d.truncate().length();
        if d.length().is_nan() || d.length() <= 0.0 {
            return Err(GeometryError::OutOfRange {
                field: "target distance",
                value: d.length().into(),
                allowed: "> 0 m",
            });
        }
        Self::new(position, d.z.atan2(horizontal), d.y.atan2(d.x))
    }

    /// Unit optical axis (camera `+z`) in the world frame.
    #[inline]
    pub fn forward(&self) -> Vec3 {
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        Vec3::new(cp * cy, cp * sy, sp)
    }

    /// Unit camera `+x` (image right) in the world frame; always horizontal.
    #[inline]
    pub fn right(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        Vec3::new(sy, -cy, 0.0)
    }

    /// Unit camera `+y` (image down) in the world frame.
    #[inline]
    pub fn down(&self) -> Vec3 {
        self.forward().cross(self.right())
    }

    /// `world_from_camera`: its rotation's columns are the camera axes in the world frame.
    pub fn world_from_camera(&self) -> RigidTransform {
        RigidTransform {
            rotation: Mat3::from_cols(self.right(), self.down(), self.forward()),
            translation: self.position,
        }
    }

    /// `camera_from_world`, the extrinsics `(R, t)` with `p_cam = R p_world + t`.
    pub fn camera_from_world(&self) -> RigidTransform {
        self.world_from_camera().inverse()
    }
}

/// [`Intrinsics`] as read from a file, checked by [`Intrinsics::try_new`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIntrinsics {
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
    width_px: u32,
    height_px: u32,
}

impl TryFrom<RawIntrinsics> for Intrinsics {
    type Error = GeometryError;
    fn try_from(raw: RawIntrinsics) -> Result<Self, GeometryError> {
        Self::try_new(raw.fx, raw.fy, raw.cx, raw.cy, raw.width_px, raw.height_px)
    }
}

/// [`CameraPose`] as read from a file, checked by [`CameraPose::new`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCameraPose {
    position: Vec3,
    pitch: f32,
    yaw: f32,
}

impl TryFrom<RawCameraPose> for CameraPose {
    type Error = GeometryError;
    fn try_from(raw: RawCameraPose) -> Result<Self, GeometryError> {
        Self::new(raw.position, raw.pitch, raw.yaw)
    }
}

/// A calibrated pinhole camera: intrinsics plus extrinsics `camera_from_world`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Intrinsics (`K`).
    pub intrinsics: Intrinsics,
    /// Extrinsics: `p_cam = R p_world + t`.
    pub camera_from_world: RigidTransform,
}

impl Camera {
    /// A camera from intrinsics and extrinsics.
    pub fn new(intrinsics: Intrinsics, camera_from_world: RigidTransform) -> Self {
        Self { intrinsics, camera_from_world }
    }

    /// The camera with default intrinsics at `pose`.
    pub fn from_pose(intrinsics: Intrinsics, pose: &CameraPose) -> Self {
        Self::new(intrinsics, pose.camera_from_world())
    }

    /// Optical centre in the world frame, metres.
    pub fn center(&self) -> Vec3 {
        self.camera_from_world.inverse().translation
    }

    /// A world point in the camera frame.
    #[inline]
    pub fn to_camera(&self, p_world: Vec3) -> Vec3 {
        self.camera_from_world.transform_point(p_world)
    }

    /// Projects a world point to pixels; `None` when it is behind the camera or not finite.
    /// The pixel may be outside the image: combine with [`Camera::sees`].
    #[inline]
    pub fn project(&self, p_world: Vec3) -> Option<Vec2> {
        self.intrinsics.project(self.to_camera(p_world))
    }

    /// The pixel of `p_world` when it is in front of the camera and inside the image.
    #[inline]
    pub fn sees(&self, p_world: Vec3) -> Option<Vec2> {
        self.project(p_world).filter(|uv| self.intrinsics.contains(*uv))
    }

    /// The world-frame ray from the optical centre through pixel `uv_px` (unit direction).
    /// `None` for a non-finite pixel.
    pub fn ray_through_pixel(&self, uv_px: Vec2) -> Option<Ray> {
        if !uv_px.is_finite() {
            return None;
        }
        let world_from_camera = self.camera_from_world.inverse();
        let direction = world_from_camera.transform_vector(self.intrinsics.unproject(uv_px));
        Ray::new(world_from_camera.translation, direction)
    }

    /// `P = K [R | t]`, the homogeneous `image_from_world` matrix, in `f64`.
    pub fn projection_matrix(&self) -> ProjectionMatrix {
        let k = self.intrinsics.image_from_camera().as_dmat3();
        let r = self.camera_from_world.rotation.as_dmat3();
        let t = self.camera_from_world.translation.as_dvec3();
        let kr = k * r;
        let kt = k * t;
        let mut p = [[0.0; 4]; 3];
        for (row, out) in p.iter_mut().enumerate() {
            *out = [kr.row(row).x, kr.row(row).y, kr.row(row).z, kt[row]];
        }
        p
    }
}

#[cfg(test)]
mod tests;
