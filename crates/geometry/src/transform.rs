//! Rigid transforms (rotation plus translation) between frames.

use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

use crate::GeometryError;

/// Tolerance on `|R^T R - I|` (largest entry) and on `|det R - 1|` accepted for a rotation.
const ROTATION_TOLERANCE: f32 = 1e-3;

/// A rigid transform `b_from_a`: `p_b = rotation * p_a + translation`.
///
/// Name values after the frames they connect, e.g. `camera_from_world`, and compose right
/// to left: `c_from_a = c_from_b.compose(&b_from_a)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawRigidTransform")]
pub struct RigidTransform {
    /// Rotation part, orthonormal with determinant +1.
    pub rotation: Mat3,
    /// Translation part, metres.
    pub translation: Vec3,
}

/// [`RigidTransform`] as read from a file, checked by [`RigidTransform::try_new`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRigidTransform {
    rotation: Mat3,
    translation: Vec3,
}

impl TryFrom<RawRigidTransform> for RigidTransform {
    type Error = GeometryError;
    fn try_from(raw: RawRigidTransform) -> Result<Self, GeometryError> {
        Self::try_new(raw.rotation, raw.translation)
    }
}

impl RigidTransform {
    /// The identity transform.
    pub const IDENTITY: Self = Self { rotation: Mat3::IDENTITY, translation: Vec3::ZERO };

    /// Builds a transform from a rotation and translation given by a user.
    ///
    /// # Errors
    /// [`GeometryError::NonFinite`] when an entry is NaN or infinite, and
    /// [`GeometryError::NotARotation`] when `rotation` is not orthonormal with determinant +1
    /// within `1e-3`.
    pub fn try_new(rotation: Mat3, translation: Vec3) -> Result<Self, GeometryError> {
        for value in rotation.to_cols_array() {
            if !value.is_finite() {
                return Err(GeometryError::NonFinite { field: "rotation", value: value.into() });
            }
        }
        for value in translation.to_array() {
            if !value.is_finite() {
                return Err(GeometryError::NonFinite { field: "translation", value: value.into() });
            }
        }
        let gram = rotation.transpose() * rotation - Mat3::IDENTITY;
        let orthogonality_error =
            gram.to_cols_array().iter().fold(0.0f32, |worst, entry| worst.max(entry.abs()));
        let determinant = rotation.determinant();
        if orthogonality_error > ROTATION_TOLERANCE
            || (determinant - 1.0).abs() > ROTATION_TOLERANCE
        {
            return Err(GeometryError::NotARotation {
                field: "rotation",
                orthogonality_error: orthogonality_error.into(),
                determinant: determinant.into(),
            });
        }
        Ok(Self { rotation, translation })
    }

    /// Applies the transform to a point.
    #[inline]
    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }

    /// Applies only the rotation, for directions.
    #[inline]
    pub fn transform_vector(&self, v: Vec3) -> Vec3 {
        self.rotation * v
    }

    /// The inverse transform `a_from_b` of `b_from_a`.
    #[inline]
    pub fn inverse(&self) -> Self {
        let rotation = self.rotation.transpose();
        Self { rotation, translation: -(rotation * self.translation) }
    }

    /// `c_from_a = self * b_from_a` where `self` is `c_from_b`.
    #[inline]
    pub fn compose(&self, b_from_a: &Self) -> Self {
        Self {
            rotation: self.rotation * b_from_a.rotation,
            translation: self.rotation * b_from_a.translation + self.translation,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    #[test]
    fn inverse_undoes_transform() {
        let t = RigidTransform::try_new(
            Mat3::from_quat(Quat::from_euler(glam::EulerRot::ZYX, 0.3, -0.7, 1.1)),
            Vec3::new(1.0, -2.0, 0.5),
        )
        .unwrap();
        let p = Vec3::new(0.4, 5.0, -3.0);
        let back = t.inverse().transform_point(t.transform_point(p));
        assert!((back - p).length() < 1e-5);
        let identity = t.inverse().compose(&t);
        assert!((identity.rotation - Mat3::IDENTITY).abs_diff_eq(Mat3::ZERO, 1e-6));
        assert!(identity.translation.length() < 1e-5);
    }

    #[test]
    fn rejects_non_rotations_and_non_finite() {
        let scaled = Mat3::from_diagonal(Vec3::new(2.0, 1.0, 1.0));
        assert!(matches!(
            RigidTransform::try_new(scaled, Vec3::ZERO),
            Err(GeometryError::NotARotation { .. })
        ));
        let reflection = Mat3::from_diagonal(Vec3::new(-1.0, 1.0, 1.0));
        assert!(matches!(
            RigidTransform::try_new(reflection, Vec3::ZERO),
            Err(GeometryError::NotARotation { .. })
        ));
        assert!(matches!(
            RigidTransform::try_new(Mat3::IDENTITY, Vec3::new(f32::NAN, 0.0, 0.0)),
            Err(GeometryError::NonFinite { field: "translation", .. })
        ));
    }
}
