//! Frames, rigid transforms, the pinhole camera, rays and ray casts.
//!
//! ```
//! use activepose_geometry::{Camera, CameraPose, Intrinsics};
//! use glam::Vec3;
//!
//! // A camera 3 m up at the origin, looking along +x and 35 degrees down.
//! let pose = CameraPose::new(Vec3::new(0.0, 0.0, 3.0), (-35f32).to_radians(), 0.0).unwrap();
//! let camera = Camera::new(Intrinsics::default(), pose.camera_from_world());
//! // A point straight ahead on the optical axis lands on the principal point.
//! let p_world = pose.position + 4.0 * pose.forward();
//! let uv_px = camera.project(p_world).unwrap();
//! assert!((uv_px - glam::Vec2::new(160.0, 120.0)).length() < 1e-3);
//! ```
//!
//! # Frames and units (written once, here)
//! - **Units**: SI. Metres, seconds, radians. Pixels (`_px`) for image coordinates.
//! - **World frame**: right-handed, `z` up, the ground plane of the Blank scene at `z = 0`.
//! - **Camera frame**: `x` right, `y` down, `z` along the optical axis (the computer-vision
//!   frame). A point is in front of the camera when its camera-frame `z` is positive.
//! - **Image frame**: `u` to the right, `v` down, in pixels, with the origin at the top-left
//!   corner of the top-left pixel. A pixel `(i, j)` covers `[i, i + 1) x [j, j + 1)`, so the
//!   image covers `u` in `[0, width)` and `v` in `[0, height)`.
//! - **Camera pose**: position plus `pitch` (positive looks up) and `yaw` (rotation about world
//!   `z`, zero looks along world `+x`, positive turns towards `+y`); roll is always zero.
//! - **Transforms** are named `a_from_b` and compose right to left:
//!   `image_from_world = image_from_camera * camera_from_world`.
//!
//! Non-finite input never yields a silent answer: [`Camera::project`] returns `None` for
//! points behind the camera or non-finite coordinates, and constructors that take user
//! numbers return a [`GeometryError`] naming the bad field.

mod box_lanes;
mod camera;
mod error;
mod named;
mod ray;
mod shapes;
mod transform;

pub use box_lanes::{Aabb8, LANES as AABB8_LANES};
pub use camera::{Camera, CameraPose, Intrinsics, MAX_PITCH_RAD};
pub use error::GeometryError;
pub use ray::{Ray, RayCast};
pub use shapes::{Aabb, Capsule, Sphere, VerticalCylinder};
pub use transform::RigidTransform;

/// A 3x4 projection matrix `image_from_world` in homogeneous coordinates, row major, `f64`.
///
/// A world point `X = (x, y, z, 1)` maps to `(a, b, c) = P X` and to the pixel
/// `(a / c, b / c)`. Triangulation works in `f64` for conditioning, so the matrix is exported
/// in `f64` even though the per-step geometry runs in `f32`.
pub type ProjectionMatrix = [[f64; 4]; 3];
