//! Normal equations of the DLT and their fast solution.
//!
//! Each view's two DLT rows of a joint, `u p3 - p1` and `v p3 - p2` (with `p_k` the rows of
//! the 3x4 projection matrix), add the symmetric 4x4 block `r1 r1^T + r2 r2^T` to `A^T A`.
//! The DLT solution is the eigenvector of the smallest eigenvalue of `A^T A` (equivalently
//! the right singular vector of the smallest singular value of `A`), so a set of views only
//! needs the sum of its blocks: this is what makes triangulating every camera subset cheap.

use std::ops::{Add, AddAssign, Sub};

use glam::DVec3;

use activepose_geometry::ProjectionMatrix;

/// Views whose 3x3 position block `M[..3, ..3]` has `det / (trace / 3)^3` below this are
/// degenerate (all rays nearly on one line: too few views, coincident cameras, or cameras
/// collinear with the point); their joint is lost. `1e-9` is a baseline angle of a few
/// `1e-5` rad between the rays.
const DEGENERACY_RATIO: f64 = 1e-9;

/// Most inverse-iteration steps that turn the inhomogeneous least-squares point into the
/// homogeneous (SVD) DLT solution. Each step shrinks the gap by `lambda_1 / lambda_2`, which
/// is tiny for well-spread views (one or two steps reach `f64` precision) and close to 1
/// only for nearly collinear rays.
const MAX_REFINEMENT_STEPS: usize = 32;

/// Refinement stops once the distance left to the exact DLT point is estimated below this,
/// metres (the `f32` resolution of the output near 1 m).
const REFINEMENT_TOLERANCE_M: f64 = 1e-7;

/// A symmetric 4x4 block of the DLT normal equations `A^T A`, upper triangle row by row:
/// `[m00, m01, m02, m03, m11, m12, m13, m22, m23, m33]`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NormalBlock(pub [f64; 10]);

impl NormalBlock {
    /// The block of one view: its two DLT rows for pixel `(u, v)`, each multiplied by
    /// `weight` (so the block is scaled by `weight^2`).
    #[inline]
    pub fn from_view(projection: &ProjectionMatrix, u: f64, v: f64, weight: f64) -> Self {
        let [p1, p2, p3] = projection;
        let r1: [f64; 4] = std::array::from_fn(|k| weight * (u * p3[k] - p1[k]));
        let r2: [f64; 4] = std::array::from_fn(|k| weight * (v * p3[k] - p2[k]));
        let m = |i: usize, j: usize| r1[i] * r1[j] + r2[i] * r2[j];
        Self([
            m(0, 0),
            m(0, 1),
            m(0, 2),
            m(0, 3),
            m(1, 1),
            m(1, 2),
            m(1, 3),
            m(2, 2),
            m(2, 3),
            m(3, 3),
        ])
    }

    /// The full symmetric matrix, row major.
    pub fn to_matrix(&self) -> [[f64; 4]; 4] {
        let [m00, m01, m02, m03, m11, m12, m13, m22, m23, m33] = self.0;
        [
            [m00, m01, m02, m03],
            [m01, m11, m12, m13],
            [m02, m12, m22, m23],
            [m03, m13, m23, m33],
        ]
    }

    /// The DLT point: the homogeneous null vector of the block, de-homogenised. `None` when
    /// the views are degenerate (see the module docs), the point is at infinity, or the
    /// numbers are not finite.
    ///
    /// Solved without a general eigen-decomposition: the inhomogeneous least-squares point
    /// `x0 = -M[..3, ..3]^-1 M[..3, 3]` starts inverse iteration on `M`, which converges to
    /// the smallest eigenvector (usually in one step, at most 32).
    /// Tests compare it with an SVD.
    #[inline]
    pub fn solve(&self) -> Option<DVec3> {
        let [m00, m01, m02, m03, m11, m12, m13, m22, m23, m33] = self.0;
        // Adjugate of the symmetric 3x3 block A.
        let i00 = m11 * m22 - m12 * m12;
        let i01 = m02 * m12 - m01 * m22;
        let i02 = m01 * m12 - m02 * m11;
        let i11 = m00 * m22 - m02 * m02;
        let i12 = m01 * m02 - m00 * m12;
        let i22 = m00 * m11 - m01 * m01;
        let det = m00 * i00 + m01 * i01 + m02 * i02;
        let mean_diagonal = (m00 + m11 + m22) / 3.0;
        let regular = mean_diagonal > 0.0 && det > DEGENERACY_RATIO * mean_diagonal.powi(3);
        if !regular {
            return None;
        }
        let inv_det = 1.0 / det;
        let inverse = [i00, i01, i02, i11, i12, i22].map(|i| i * inv_det);
        let b = DVec3::new(m03, m13, m23);
        let a_inv_b = a_inv(&inverse, b);
        // The inhomogeneous least-squares point.
        let x0 = -a_inv_b;
        // Schur complement of A in M, an upper bound of M's smallest eigenvalue. Zero means
        // the views agree exactly, and x0 is already the null vector.
        let schur = m33 - b.dot(a_inv_b);
        if schur.is_nan() || schur <= 1e-14 * m33.abs() {
            return x0.is_finite().then_some(x0);
        }
        // First inverse-iteration step in closed form: solving M [y; w] = [x0; 1] gives
        // x1 = x0 + schur / (1 + |x0|^2) * A^-1 x0.
        let x1 = x0 + (schur / (1.0 + x0.length_squared())) * a_inv(&inverse, x0);
        // Convergence ratio bound lambda_1(M) / lambda_2(M) <= schur / lambda_min(A)
        // (interlacing), with lambda_min(A) >= det / e2(A), e2 the sum of the principal 2x2
        // minors (the adjugate's diagonal), which is tight when lambda_min(A) is small.
        let ratio = (schur * (i00 + i11 + i22) * inv_det).min(0.999);
        Refinement {
            inverse,
            b,
            a_inv_b,
            schur,
        }
        .finish(x0, x1, ratio)
    }
}

/// `A^-1 v` from the six distinct entries of the symmetric inverse, row by row.
#[inline]
fn a_inv(inverse: &[f64; 6], v: DVec3) -> DVec3 {
    let [j00, j01, j02, j11, j12, j22] = *inverse;
    DVec3::new(
        j00 * v.x + j01 * v.y + j02 * v.z,
        j01 * v.x + j11 * v.y + j12 * v.z,
        j02 * v.x + j12 * v.y + j22 * v.z,
    )
}

/// What inverse iteration on `M` needs after the first step.
struct Refinement {
    inverse: [f64; 6],
    b: DVec3,
    a_inv_b: DVec3,
    schur: f64,
}

impl Refinement {
    /// Continues from `x1` (one step after `x0`) until the distance left is estimated below
    /// [`REFINEMENT_TOLERANCE_M`]. Linear convergence: what is left is about the last step
    /// times `ratio / (1 - ratio)`.
    #[inline]
    fn finish(&self, x0: DVec3, x1: DVec3, mut ratio: f64) -> Option<DVec3> {
        let tolerance_squared = REFINEMENT_TOLERANCE_M * REFINEMENT_TOLERANCE_M;
        let mut step = x1.distance_squared(x0);
        let mut point = x1;
        for _ in 1..MAX_REFINEMENT_STEPS {
            if step.is_nan()
                || step * ratio * ratio <= tolerance_squared * (1.0 - ratio) * (1.0 - ratio)
            {
                break;
            }
            // Solve M [y; w] = [point; 1] by block elimination, then de-homogenise.
            let a_inv_point = a_inv(&self.inverse, point);
            let w = (1.0 - self.b.dot(a_inv_point)) / self.schur;
            if w.is_nan() || w.abs() <= 1e-300 {
                return None;
            }
            let next = (a_inv_point - w * self.a_inv_b) * (1.0 / w);
            let next_step = next.distance_squared(point);
            // The observed ratio replaces the bound once there is one.
            ratio = (next_step / step).sqrt().min(0.999);
            step = next_step;
            point = next;
        }
        point.is_finite().then_some(point)
    }
}

impl Add for NormalBlock {
    type Output = Self;
    #[inline]
    fn add(mut self, rhs: Self) -> Self {
        self += rhs;
        self
    }
}

impl AddAssign for NormalBlock {
    #[inline]
    fn add_assign(&mut self, rhs: Self) {
        for (a, b) in self.0.iter_mut().zip(rhs.0) {
            *a += b;
        }
    }
}

impl Sub for NormalBlock {
    type Output = Self;
    #[inline]
    fn sub(mut self, rhs: Self) -> Self {
        for (a, b) in self.0.iter_mut().zip(rhs.0) {
            *a -= b;
        }
        self
    }
}
