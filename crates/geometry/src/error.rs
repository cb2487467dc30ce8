//! Errors of the geometry crate.

use thiserror::Error;

/// What went wrong when building a geometric object from user numbers.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeometryError {
    /// A value that must be a finite number was NaN or infinite.
    #[error("{field} must be finite, got {value}")]
    NonFinite {
        /// Name of the offending field.
        field: &'static str,
        /// The value that was given.
        value: f64,
    },
    /// A value was outside its allowed range.
    #[error("{field} = {value} is outside the allowed range {allowed}")]
    OutOfRange {
        /// Name of the offending field.
        field: &'static str,
        /// The value that was given.
        value: f64,
        /// The allowed range, in words (for example `"(0, 180) deg"`).
        allowed: &'static str,
    },
    /// A matrix that must be a rotation was not orthonormal with determinant +1.
    #[error(
        "{field} is not a rotation matrix: |R^T R - I| = {orthogonality_error:.3e}, det = {determinant:.6} (need an orthonormal matrix with det +1, tolerance 1e-3)"
    )]
    NotARotation {
        /// Name of the offending field.
        field: &'static str,
        /// Largest absolute entry of `R^T R - I`.
        orthogonality_error: f64,
        /// Determinant of the matrix.
        determinant: f64,
    },
}
