//! Normal equations of the DLT and their fast solution.
//!
//! Each view's two DLT rows of a joint, `u p3 - p1` and `v p3 - p2` (with `p_k` the rows of
//! the 3x4 projection matrix), add the symmetric 4x4 block `r1 r1^T + r2 r2^T` to `A^T A`.
//! The DLT solution is the eigenvector of the smallest eigenvalue of `A^T A` (equivalently
//! the right singular vector of the smallest singular value of `A`), so a set of views only
//! needs the sum of its blocks: this is what makes triangulating every camera subset cheap.

use std::ops::{Add, AddAssign, Sub};

use glam::DVec3;
use wide::f64x2;

use activepose_geometry::ProjectionMatrix;

use super::DltSolver;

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

/// Refinement stops once the distance left to the exact DLT point is bounded below this,
/// metres: a thousandth of a millimetre, far below any keypoint noise. (The bound is
/// pessimistic; the distance actually left is usually well under 1e-8 m.)
const REFINEMENT_TOLERANCE_M: f64 = 1e-6;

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
        [[m00, m01, m02, m03], [m01, m11, m12, m13], [m02, m12, m22, m23], [m03, m13, m23, m33]]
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
        self.solve_with(DltSolver::Svd)
    }

    /// The point by `solver`: [`DltSolver::Svd`] is [`NormalBlock::solve`];
    /// [`DltSolver::LinearLeastSquares`] stops at the inhomogeneous point `x0`.
    #[inline]
    pub fn solve_with(&self, solver: DltSolver) -> Option<DVec3> {
        let [m00, m01, m02, m03, m11, m12, m13, m22, m23, m33] = self.0;
        let (adjugate, det) = adjugate_and_det([m00, m01, m02, m11, m12, m22]);
        let [i00, _, _, i11, _, i22] = adjugate;
        let mean_diagonal = (m00 + m11 + m22) / 3.0;
        let regular = mean_diagonal > 0.0
            && det > DEGENERACY_RATIO * (mean_diagonal * mean_diagonal * mean_diagonal);
        if !regular {
            return None;
        }
        let b = DVec3::new(m03, m13, m23);
        // The inhomogeneous least-squares point is x0 = -A^-1 b = -y / det.
        let y = a_inv(&adjugate, b);
        if solver == DltSolver::LinearLeastSquares {
            let x0 = -y / det;
            return x0.is_finite().then_some(x0);
        }
        // det times the Schur complement of A in M (an upper bound of M's smallest
        // eigenvalue). Zero means the views agree exactly, and x0 is already the null vector.
        let schur_det = m33 * det - b.dot(y);
        if schur_det.is_nan() || schur_det <= 1e-14 * m33.abs() * det {
            let x0 = -y / det;
            return x0.is_finite().then_some(x0);
        }
        // One inverse-iteration step in closed form. Solving M [z; w] = [x0; 1] by block
        // elimination gives x1 = x0 + s / (1 + |x0|^2) A^-1 x0 with s the Schur complement;
        // in terms of y and the adjugate that is one division:
        // x1 = -(y q + schur_det adj y) / (det q), q = det^2 + |y|^2.
        let adj_y = a_inv(&adjugate, y);
        let q = det * det + y.length_squared();
        let inv = 1.0 / (det * q);
        let x1 = -(y * q + adj_y * schur_det) * inv;
        // The step x1 - x0 = -schur_det adj_y / (det q). Inverse iteration converges linearly
        // with ratio lambda_1(M) / lambda_2(M) <= s / lambda_min(A) (interlacing) and
        // lambda_min(A) >= det / e2(A), e2 the sum of the principal 2x2 minors (the
        // adjugate's diagonal): tight when lambda_min(A) is small.
        let scaled = scaled_step(schur_det, inv);
        let step_squared = scaled * scaled * adj_y.length_squared();
        let ratio = (schur_det * (i00 + i11 + i22) / (det * det)).min(0.999);
        let tolerance_squared = REFINEMENT_TOLERANCE_M * REFINEMENT_TOLERANCE_M;
        let converged =
            step_squared * ratio * ratio <= tolerance_squared * (1.0 - ratio) * (1.0 - ratio);
        if converged && x1.is_finite() {
            return Some(x1);
        }
        // The bound is pessimistic: take a second step and judge by the observed ratio.
        let x0 = x1 + adj_y * scaled_step(schur_det, inv);
        let (x2, converged) = second_step(&adjugate, b, det, schur_det, x0, x1);
        if converged && x2.is_finite() {
            return Some(x2);
        }
        // Slow convergence (nearly collinear rays) or extreme magnitudes: iterate.
        let inv_det = 1.0 / det;
        let inverse = adjugate.map(|i| i * inv_det);
        let a_inv_b = y * inv_det;
        let start = if x1.is_finite() { x1 } else { -a_inv_b };
        match (Refinement { inverse, b, a_inv_b, inv_schur: det / schur_det })
            .finish(-a_inv_b, start, ratio)
        {
            Some((point, true)) => Some(point),
            // Two nearly equal smallest eigenvalues (an inconsistent view pushing the point far
            // away): inverse iteration crawls, so take the eigenvector directly.
            _ => self.solve_by_eigen_decomposition(),
        }
    }

    /// The smallest eigenvector of the block by a full symmetric eigen-decomposition
    /// (nalgebra), de-homogenised: the slow but always exact fallback.
    fn solve_by_eigen_decomposition(&self) -> Option<DVec3> {
        let m = nalgebra::Matrix4::from_fn(|r, c| self.to_matrix()[r][c]);
        let eigen = nalgebra::SymmetricEigen::new(m);
        let smallest = eigen.eigenvalues.imin();
        let v = eigen.eigenvectors.column(smallest);
        if v[3].is_nan() || v[3].abs() <= 1e-12 * v.norm() {
            return None;
        }
        let point = DVec3::new(v[0] / v[3], v[1] / v[3], v[2] / v[3]);
        point.is_finite().then_some(point)
    }

    /// [`NormalBlock::solve_with`] of two blocks at once, bit for bit the same results.
    ///
    /// One solve is a long chain of dependent operations (divisions among them); two in the
    /// lanes of one SIMD register share that latency, which nearly halves the time per block
    /// in the all-subsets loops. Lanes that need more than the closed-form step fall back to
    /// the scalar solver.
    #[inline]
    pub fn solve_pair(blocks: [&Self; 2], solver: DltSolver) -> [Option<DVec3>; 2] {
        let (p, r) = (&blocks[0].0, &blocks[1].0);
        let lane = |k: usize| f64x2::new([p[k], r[k]]);
        let (m00, m01, m02, m03, m11) = (lane(0), lane(1), lane(2), lane(3), lane(4));
        let (m12, m13, m22, m23, m33) = (lane(5), lane(6), lane(7), lane(8), lane(9));
        let (adjugate, det) = adjugate_and_det([m00, m01, m02, m11, m12, m22]);
        let [i00, _, _, i11, _, i22] = adjugate;
        let mean_diagonal = (m00 + m11 + m22) / f64x2::splat(3.0);
        let cube = mean_diagonal * mean_diagonal * mean_diagonal;
        let regular =
            mean_diagonal.simd_gt(f64x2::ZERO) & det.simd_gt(f64x2::splat(DEGENERACY_RATIO) * cube);
        let b = [m03, m13, m23];
        let y = a_inv_wide(&adjugate, &b);
        // The inhomogeneous point, lane `l`, as `solve_with` computes it.
        let x0 = |l: usize| {
            let (y, det) = (y.map(|c| c.to_array()[l]), det.to_array()[l]);
            DVec3::new(-y[0] / det, -y[1] / det, -y[2] / det)
        };
        let regular = regular.to_bitmask();
        let mut solutions = [None; 2];
        if solver == DltSolver::LinearLeastSquares {
            for (l, solution) in solutions.iter_mut().enumerate() {
                *solution = (regular >> l & 1 == 1).then(|| x0(l)).filter(|p| p.is_finite());
            }
            return solutions;
        }
        let schur_det = m33 * det - dot_wide(&b, &y);
        let adj_y = a_inv_wide(&adjugate, &y);
        let q = det * det + dot_wide(&y, &y);
        let inv = f64x2::ONE / (det * q);
        let x1 = [
            -(y[0] * q + adj_y[0] * schur_det) * inv,
            -(y[1] * q + adj_y[1] * schur_det) * inv,
            -(y[2] * q + adj_y[2] * schur_det) * inv,
        ];
        let scaled = schur_det * inv;
        let step_squared = scaled * scaled * dot_wide(&adj_y, &adj_y);
        let ratio = (schur_det * (i00 + i11 + i22) / (det * det)).min(f64x2::splat(0.999));
        let tolerance_squared = f64x2::splat(REFINEMENT_TOLERANCE_M * REFINEMENT_TOLERANCE_M);
        let slack = f64x2::ONE - ratio;
        let converged_1 =
            (step_squared * ratio * ratio).simd_le(tolerance_squared * slack * slack).to_bitmask();
        let exact = (schur_det.is_nan() | schur_det.simd_le(f64x2::splat(1e-14) * m33.abs() * det))
            .to_bitmask();
        let x1_lanes = x1.map(f64x2::to_array);
        let x1 = |l: usize| DVec3::new(x1_lanes[0][l], x1_lanes[1][l], x1_lanes[2][l]);
        // Lanes the closed-form first step settles (most of them).
        let mut open = 0;
        for (l, solution) in solutions.iter_mut().enumerate() {
            let set = |mask: u32| mask >> l & 1 == 1;
            if !set(regular) {
                *solution = None;
            } else if set(exact) {
                *solution = Some(x0(l)).filter(|p| p.is_finite());
            } else if set(converged_1) && x1(l).is_finite() {
                *solution = Some(x1(l));
            } else {
                open |= 1 << l;
            }
        }
        if open == 0 {
            return solutions;
        }
        // The second step, as `second_step` does it.
        let x1 = x1_lanes.map(f64x2::new);
        let start =
            [x1[0] + adj_y[0] * scaled, x1[1] + adj_y[1] * scaled, x1[2] + adj_y[2] * scaled];
        let adj_x1 = a_inv_wide(&adjugate, &x1);
        let factor = schur_det / (det * (det - dot_wide(&b, &adj_x1)));
        let x2 = [
            start[0] + adj_x1[0] * factor,
            start[1] + adj_x1[1] * factor,
            start[2] + adj_x1[2] * factor,
        ];
        let first = distance_squared_wide(&x1, &start);
        let second = distance_squared_wide(&x2, &x1);
        let observed = (second / first).sqrt().min(f64x2::splat(0.999));
        let slack_2 = f64x2::ONE - observed;
        let converged_2 = (second * observed * observed)
            .simd_le(tolerance_squared * slack_2 * slack_2)
            .to_bitmask();
        let x2 = x2.map(f64x2::to_array);
        for (l, solution) in solutions.iter_mut().enumerate() {
            if open >> l & 1 == 0 {
                continue;
            }
            let point = DVec3::new(x2[0][l], x2[1][l], x2[2][l]);
            *solution = if converged_2 >> l & 1 == 1 && point.is_finite() {
                Some(point)
            } else {
                blocks[l].solve_with(solver)
            };
        }
        solutions
    }
}

/// `schur_det / (det q)`, the factor of `adj y` in the first step `x1 - x0`.
#[inline]
fn scaled_step(schur_det: f64, inv: f64) -> f64 {
    schur_det * inv
}

/// The second inverse-iteration step from `x1`, and whether it has converged by the observed
/// ratio. Solving `M [z; w] = [x1; 1]` gives `x2 = x0 + adj x1 * schur_det / (det (det - b .
/// adj x1))`.
#[inline]
fn second_step(
    adjugate: &[f64; 6],
    b: DVec3,
    det: f64,
    schur_det: f64,
    x0: DVec3,
    x1: DVec3,
) -> (DVec3, bool) {
    let adj_x1 = a_inv(adjugate, x1);
    let x2 = x0 + adj_x1 * (schur_det / (det * (det - b.dot(adj_x1))));
    let (first, second) = (x1.distance_squared(x0), x2.distance_squared(x1));
    // Observed ratio r = |x2 - x1| / |x1 - x0|; what is left is about |x2 - x1| r / (1 - r).
    let ratio = (second / first).sqrt().min(0.999);
    let tolerance_squared = REFINEMENT_TOLERANCE_M * REFINEMENT_TOLERANCE_M;
    let converged = second * ratio * ratio <= tolerance_squared * (1.0 - ratio) * (1.0 - ratio);
    (x2, converged)
}

/// [`a_inv`] on two lanes at once.
#[inline]
fn a_inv_wide(inverse: &[f64x2; 6], v: &[f64x2; 3]) -> [f64x2; 3] {
    let [j00, j01, j02, j11, j12, j22] = *inverse;
    [
        j00 * v[0] + j01 * v[1] + j02 * v[2],
        j01 * v[0] + j11 * v[1] + j12 * v[2],
        j02 * v[0] + j12 * v[1] + j22 * v[2],
    ]
}

/// Squared distance on two lanes, in glam's order of operations.
#[inline]
fn distance_squared_wide(a: &[f64x2; 3], b: &[f64x2; 3]) -> f64x2 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    dot_wide(&d, &d)
}

/// The dot product on two lanes, in glam's order of operations.
#[inline]
fn dot_wide(a: &[f64x2; 3], b: &[f64x2; 3]) -> f64x2 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The adjugate `[i00, i01, i02, i11, i12, i22]` of the symmetric 3x3 block
/// `[m00 m01 m02; m01 m11 m12; m02 m12 m22]` (`A^-1 = adj / det`) and its determinant: one
/// block in `f64`, or two in the lanes of an `f64x2`, by the same operations in the same
/// order (so the same bits).
#[inline(always)]
fn adjugate_and_det<T>([m00, m01, m02, m11, m12, m22]: [T; 6]) -> ([T; 6], T)
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Sub<Output = T> + std::ops::Mul<Output = T>,
{
    let i00 = m11 * m22 - m12 * m12;
    let i01 = m02 * m12 - m01 * m22;
    let i02 = m01 * m12 - m02 * m11;
    let i11 = m00 * m22 - m02 * m02;
    let i12 = m01 * m02 - m00 * m12;
    let i22 = m00 * m11 - m01 * m01;
    let det = m00 * i00 + m01 * i01 + m02 * i02;
    ([i00, i01, i02, i11, i12, i22], det)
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
    /// One over the Schur complement of `A` in `M`.
    inv_schur: f64,
}

impl Refinement {
    /// Inverse iteration from `x1` (one step past `x0`) until the distance left is bounded
    /// below [`REFINEMENT_TOLERANCE_M`]. Linear convergence: what is left is about the last
    /// step times `ratio / (1 - ratio)`; `ratio` starts at its bound and is then observed.
    fn finish(&self, x0: DVec3, x1: DVec3, mut ratio: f64) -> Option<(DVec3, bool)> {
        let tolerance_squared = REFINEMENT_TOLERANCE_M * REFINEMENT_TOLERANCE_M;
        let mut step = x1.distance_squared(x0);
        let mut point = x1;
        let mut converged = false;
        for _ in 1..MAX_REFINEMENT_STEPS {
            if step.is_nan()
                || step * ratio * ratio <= tolerance_squared * (1.0 - ratio) * (1.0 - ratio)
            {
                converged = true;
                break;
            }
            // Solve M [y; w] = [point; 1] by block elimination, then de-homogenise.
            let a_inv_point = a_inv(&self.inverse, point);
            let w = (1.0 - self.b.dot(a_inv_point)) * self.inv_schur;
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
        point.is_finite().then_some((point, converged))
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
