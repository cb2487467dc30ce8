//! A real camera rig's geometry in double precision, computed the way aniposelib 0.8 (the
//! library of anipose) computes it, so that a rig calibrated there triangulates here to the
//! same points.
//!
//! - [`RigCamera`]: OpenCV's pinhole camera with its five-coefficient distortion
//!   (`k1, k2, p1, p2, k3`), a Rodrigues rotation and a translation: `x_cam = R x_world + t`.
//!   The rig's unit of length is the calibration's (anipose's is the size the user gave the
//!   board's squares, so millimetres with the usual `board_square_side_length` in mm).
//! - [`RigCamera::undistort`]: a pixel to normalised image coordinates as OpenCV's
//!   `undistortPoints` does it (five fixed-point iterations, the default), and
//!   [`RigCamera::project`] as `projectPoints` does.
//! - [`triangulate`]: the homogeneous DLT on undistorted, normalised points with each camera's
//!   `[R | t]` (aniposelib's `triangulate_simple`), the right singular vector of the smallest
//!   singular value (as the eigenvector of the smallest eigenvalue of `A^T A`); [`triangulate_ransac`]: aniposelib's `triangulate_ransac`, which tries
//!   subsets of the cameras in a fixed order and keeps the one of smallest mean reprojection
//!   error; [`reprojection_errors`] and [`mean_reprojection_error`] as its
//!   `reprojection_error`.
//!
//! [`contributions`] scores each camera of a recording without a ground truth.
//!
//! Everything is `f64` (aniposelib computes in double precision); the simulator's own cameras
//! (`activepose_geometry::Camera`) are `f32` and distortion-free.

use nalgebra::{Matrix3, Matrix4, SymmetricEigen, Vector3, Vector4};

pub mod contributions;

/// OpenCV's default number of iterations of `undistortPoints`.
pub const UNDISTORT_ITERATIONS: usize = 5;

/// aniposelib's `triangulate_possible`: a subset whose mean reprojection error is below this
/// (pixels) ends the search for a point.
pub const RANSAC_GOOD_ENOUGH_PX: f64 = 0.5;

/// aniposelib's `triangulate_possible`: only a subset with a mean reprojection error below this
/// (pixels) is kept at all.
pub const RANSAC_WORST_PX: f64 = 200.0;

/// OpenCV's five distortion coefficients, in its order: radial `k1, k2`, tangential `p1, p2`,
/// radial `k3`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Distortion {
    /// Radial, `r^2`.
    pub k1: f64,
    /// Radial, `r^4`.
    pub k2: f64,
    /// Tangential.
    pub p1: f64,
    /// Tangential.
    pub p2: f64,
    /// Radial, `r^6`.
    pub k3: f64,
}

impl Distortion {
    /// Normalised image coordinates `(x, y)` (`X / Z`, `Y / Z`) as the lens bends them.
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let Self { k1, k2, p1, p2, k3 } = *self;
        let r2 = x * x + y * y;
        let radial = 1.0 + ((k3 * r2 + k2) * r2 + k1) * r2;
        (
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        )
    }

    /// The inverse of [`Distortion::distort`] as OpenCV's `undistortPoints` approximates it:
    /// `iterations` fixed-point steps from the distorted point (OpenCV's default is
    /// [`UNDISTORT_ITERATIONS`], which leaves strong distortion near the image's corners a
    /// little short of the exact inverse, the same in both).
    pub fn undistort(&self, x: f64, y: f64, iterations: usize) -> (f64, f64) {
        let Self { k1, k2, p1, p2, k3 } = *self;
        let (x0, y0) = (x, y);
        let (mut x, mut y) = (x, y);
        for _ in 0..iterations {
            let r2 = x * x + y * y;
            let icdist = 1.0 / (1.0 + ((k3 * r2 + k2) * r2 + k1) * r2);
            if icdist < 0.0 {
                // OpenCV gives up on a point the model folds over, and keeps the start.
                return (x0, y0);
            }
            let dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
            let dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
            x = (x0 - dx) * icdist;
            y = (y0 - dy) * icdist;
        }
        (x, y)
    }
}

/// One calibrated camera of a real rig (OpenCV's model): `x_cam = R x_world + t`, pixels
/// `u = fx x'' + cx`, `v = fy y'' + cy` of the distorted normalised point `(x'', y'')`.
#[derive(Debug, Clone, PartialEq)]
pub struct RigCamera {
    /// The camera's name (anipose's `name`, e.g. `A`).
    pub name: String,
    /// Image size, pixels (width, height).
    pub size_px: [u32; 2],
    /// Focal lengths, pixels.
    pub focal_px: [f64; 2],
    /// Principal point, pixels.
    pub principal_px: [f64; 2],
    /// The lens distortion.
    pub distortion: Distortion,
    /// Rotation world to camera, as a Rodrigues vector (radians).
    pub rotation: [f64; 3],
    /// Translation world to camera, in the rig's unit of length.
    pub translation: [f64; 3],
}

impl RigCamera {
    /// The rotation matrix `R` of [`RigCamera::rotation`] (OpenCV's `Rodrigues`).
    pub fn rotation_matrix(&self) -> Matrix3<f64> {
        rodrigues(self.rotation)
    }

    /// The extrinsic matrix `[R | t]` (3 x 4, row major).
    pub fn extrinsics(&self) -> [[f64; 4]; 3] {
        let r = self.rotation_matrix();
        let t = self.translation;
        std::array::from_fn(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)], t[i]])
    }

    /// A pixel as undistorted normalised image coordinates (OpenCV's `undistortPoints`).
    pub fn undistort(&self, pixel: [f64; 2]) -> [f64; 2] {
        let x = (pixel[0] - self.principal_px[0]) / self.focal_px[0];
        let y = (pixel[1] - self.principal_px[1]) / self.focal_px[1];
        let (x, y) = self.distortion.undistort(x, y, UNDISTORT_ITERATIONS);
        [x, y]
    }

    /// Where a world point lands in the image, pixels (OpenCV's `projectPoints`, which
    /// projects points behind the camera too).
    pub fn project(&self, point: [f64; 3]) -> [f64; 2] {
        let p = self.rotation_matrix() * Vector3::from(point) + Vector3::from(self.translation);
        let (x, y) = self.distortion.distort(p.x / p.z, p.y / p.z);
        [self.focal_px[0] * x + self.principal_px[0], self.focal_px[1] * y + self.principal_px[1]]
    }
}

/// OpenCV's `Rodrigues`: the rotation by `|r|` radians about `r / |r|`.
pub fn rodrigues(r: [f64; 3]) -> Matrix3<f64> {
    let v = Vector3::from(r);
    let theta = v.norm();
    if theta < f64::EPSILON {
        return Matrix3::identity();
    }
    let k = v / theta;
    let (s, c) = theta.sin_cos();
    let cross = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
    Matrix3::identity() * c + k * k.transpose() * (1.0 - c) + cross * s
}

/// The Rodrigues vector of a rotation matrix (rows of `r`), OpenCV's `Rodrigues` the other
/// way: the axis times the angle, radians.
pub fn rodrigues_vector(r: [[f64; 3]; 3]) -> [f64; 3] {
    let m = Matrix3::from_fn(|i, j| r[i][j]);
    let v = nalgebra::Rotation3::from_matrix_unchecked(m).scaled_axis();
    [v.x, v.y, v.z]
}

/// The homogeneous DLT of one point from its undistorted normalised image coordinates in each
/// camera (`None`: not seen) and each camera's `[R | t]`: the right singular vector of the
/// smallest singular value of the stacked rows `x P_3 - P_1`, `y P_3 - P_2`, made inhomogeneous
/// (aniposelib's `triangulate_simple`). `None` with fewer than two views, or a solution at
/// infinity.
///
/// # Panics
/// When `points` and `extrinsics` differ in length.
pub fn triangulate(points: &[Option<[f64; 2]>], extrinsics: &[[[f64; 4]; 3]]) -> Option<[f64; 3]> {
    assert_eq!(points.len(), extrinsics.len(), "one point slot per camera");
    let seen: Vec<usize> = (0..points.len()).filter(|&i| points[i].is_some()).collect();
    if seen.len() < 2 {
        return None;
    }
    // A^T A of the stacked rows: its eigenvector of the smallest eigenvalue is A's right
    // singular vector of the smallest singular value. (nalgebra 0.35's SVD of A itself
    // stopped short on rig matrices, whose last column is metres or millimetres against
    // unit rotations: its recomposition was 0.04 off and its smallest vector millimetres off
    // aniposelib's; the symmetric eigen-decomposition agrees with it to 1e-9.)
    let mut ata = Matrix4::<f64>::zeros();
    for &i in &seen {
        let [x, y] = points[i].expect("seen");
        let p = &extrinsics[i];
        let rows: [[f64; 4]; 2] = [
            std::array::from_fn(|c| x * p[2][c] - p[0][c]),
            std::array::from_fn(|c| y * p[2][c] - p[1][c]),
        ];
        for row in rows {
            let v = Vector4::from(row);
            ata += v * v.transpose();
        }
    }
    let eigen = SymmetricEigen::new(ata);
    let smallest = (0..4).min_by(|&i, &j| eigen.eigenvalues[i].total_cmp(&eigen.eigenvalues[j]))?;
    let h = eigen.eigenvectors.column(smallest);
    if h[3] == 0.0 || !h.iter().all(|v| v.is_finite()) {
        return None;
    }
    Some([h[0] / h[3], h[1] / h[3], h[2] / h[3]])
}

/// Each camera's reprojection error of `point`, pixels: the detection minus the projection
/// (aniposelib's `reprojection_error`); `None` where the camera has no detection.
pub fn reprojection_errors(
    cameras: &[RigCamera],
    point: [f64; 3],
    pixels: &[Option<[f64; 2]>],
) -> Vec<Option<[f64; 2]>> {
    cameras
        .iter()
        .zip(pixels)
        .map(|(camera, pixel)| {
            pixel.map(|p| {
                let q = camera.project(point);
                [p[0] - q[0], p[1] - q[1]]
            })
        })
        .collect()
}

/// The mean over the cameras with a detection of the length of their reprojection errors,
/// pixels (aniposelib's `reprojection_error(..., mean=True)`); `None` with fewer than two.
pub fn mean_reprojection_error(errors: &[Option<[f64; 2]>]) -> Option<f64> {
    let lengths: Vec<f64> = errors.iter().flatten().map(|e| e[0].hypot(e[1])).collect();
    (lengths.len() >= 2).then(|| lengths.iter().sum::<f64>() / lengths.len() as f64)
}

/// What [`triangulate_ransac`] found for one point.
#[derive(Debug, Clone, PartialEq)]
pub struct RansacPoint {
    /// The point, in the rig's unit of length.
    pub point: [f64; 3],
    /// Which cameras it was triangulated from.
    pub cameras: Vec<usize>,
    /// Their mean reprojection error, pixels.
    pub error_px: f64,
}

/// aniposelib's `triangulate_ransac` (its `triangulate_possible` with one candidate per
/// camera) of one point: every subset of the cameras that see it, in `itertools.product`'s
/// order (all of them first, the last camera left out first), with at least `min_cameras`
/// cameras (or all of them when fewer see it), triangulated from their undistorted detections;
/// the subset of smallest mean reprojection error below [`RANSAC_WORST_PX`] is kept, and the
/// search stops at the first below [`RANSAC_GOOD_ENOUGH_PX`]. `None` when no subset qualifies.
///
/// # Panics
/// When `cameras` and `pixels` differ in length.
pub fn triangulate_ransac(
    cameras: &[RigCamera],
    pixels: &[Option<[f64; 2]>],
    min_cameras: usize,
) -> Option<RansacPoint> {
    assert_eq!(cameras.len(), pixels.len(), "one detection slot per camera");
    let seen: Vec<usize> = (0..pixels.len()).filter(|&i| pixels[i].is_some()).collect();
    let extrinsics: Vec<_> = cameras.iter().map(RigCamera::extrinsics).collect();
    let undistorted: Vec<Option<[f64; 2]>> =
        cameras.iter().zip(pixels).map(|(c, p)| p.map(|p| c.undistort(p))).collect();
    let mut best: Option<RansacPoint> = None;
    let mut best_error = RANSAC_WORST_PX;
    // Bit k of `left_out` (the highest bit the first camera) leaves seen[k] out: counting up
    // from zero walks itertools.product over [(camera, 0), None] per camera.
    let n = seen.len();
    for left_out in 0u64..(1u64 << n) {
        let subset: Vec<usize> =
            (0..n).filter(|&k| left_out & (1 << (n - 1 - k)) == 0).map(|k| seen[k]).collect();
        if subset.len() < min_cameras && subset.len() != n {
            continue;
        }
        let mask = |values: &[Option<[f64; 2]>]| -> Vec<Option<[f64; 2]>> {
            (0..values.len()).map(|i| if subset.contains(&i) { values[i] } else { None }).collect()
        };
        let Some(point) = triangulate(&mask(&undistorted), &extrinsics) else { continue };
        let Some(error) =
            mean_reprojection_error(&reprojection_errors(cameras, point, &mask(pixels)))
        else {
            continue;
        };
        if error < best_error {
            best_error = error;
            best = Some(RansacPoint { point, cameras: subset, error_px: error });
            if best_error < RANSAC_GOOD_ENOUGH_PX {
                break;
            }
        }
    }
    best
}

/// One triangulated joint of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RigPoint {
    /// The point, in the rig's unit of length.
    pub point: [f64; 3],
    /// The mean reprojection error over the cameras it was triangulated from, pixels.
    pub error_px: f64,
    /// Which cameras it was triangulated from.
    pub cameras: Vec<usize>,
}

/// Every joint of every frame of a rig's recording: `detections[camera][frame][joint]` (pixels;
/// `None`: not detected, or below the score threshold the caller applied). With `ransac`, each
/// point is [`triangulate_ransac`]'s (at least two cameras); otherwise the DLT of every camera
/// that saw it, as aniposelib's `triangulate` (then the error is over those cameras). `None`
/// where fewer than two cameras saw a joint, or no subset qualified.
///
/// # Panics
/// When the cameras' detections differ in their numbers of frames or joints, or from the
/// number of cameras.
pub fn triangulate_frames(
    cameras: &[RigCamera],
    detections: &[Vec<Vec<Option<[f64; 2]>>>],
    ransac: bool,
) -> Vec<Vec<Option<RigPoint>>> {
    assert_eq!(cameras.len(), detections.len(), "one detection track per camera");
    let frames = detections.first().map_or(0, Vec::len);
    let joints = detections.first().and_then(|d| d.first()).map_or(0, Vec::len);
    assert!(
        detections.iter().all(|d| d.len() == frames && d.iter().all(|f| f.len() == joints)),
        "every camera's track has the same frames and joints"
    );
    let extrinsics: Vec<_> = cameras.iter().map(RigCamera::extrinsics).collect();
    (0..frames)
        .map(|f| {
            (0..joints)
                .map(|j| {
                    let pixels: Vec<Option<[f64; 2]>> =
                        detections.iter().map(|d| d[f][j]).collect();
                    if ransac {
                        return triangulate_ransac(cameras, &pixels, 2).map(|r| RigPoint {
                            point: r.point,
                            error_px: r.error_px,
                            cameras: r.cameras,
                        });
                    }
                    let undistorted: Vec<_> = cameras
                        .iter()
                        .zip(&pixels)
                        .map(|(c, p)| p.map(|p| c.undistort(p)))
                        .collect();
                    let point = triangulate(&undistorted, &extrinsics)?;
                    let errors = reprojection_errors(cameras, point, &pixels);
                    Some(RigPoint {
                        point,
                        error_px: mean_reprojection_error(&errors)?,
                        cameras: (0..pixels.len()).filter(|&i| pixels[i].is_some()).collect(),
                    })
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera(rotation: [f64; 3], translation: [f64; 3]) -> RigCamera {
        RigCamera {
            name: "A".into(),
            size_px: [1280, 720],
            focal_px: [1000.0, 1010.0],
            principal_px: [640.0, 360.0],
            distortion: Distortion { k1: -0.3, k2: 0.12, p1: 0.001, p2: -0.002, k3: -0.02 },
            rotation,
            translation,
        }
    }

    /// OpenCV's `undistortPoints` of three pixels of this camera (cv2 5.1.0, aniposelib 0.8's
    /// `Camera.undistort_points`): five iterations, not the exact inverse.
    #[test]
    fn undistortion_is_opencvs_five_iterations() {
        let cam = camera([0.1, -0.2, 0.05], [10.0, -20.0, 3000.0]);
        let expected =
            [[-0.6126548950529844, -0.3494347402678366], [0.6514998751299491, 0.39016379445676236]];
        for (pixel, want) in [[100.0, 50.0], [1200.0, 700.0]].into_iter().zip(expected) {
            let got = cam.undistort(pixel);
            assert!(
                (got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12,
                "{got:?}"
            );
        }
        // The exact inverse differs at this distortion (10 or more iterations converge).
        let (x, _) = cam.distortion.undistort(-0.54, -0.3069, 100);
        assert!((x - (-0.54)).abs() > 1e-3);
    }

    #[test]
    fn noiseless_views_triangulate_to_the_point_and_reproject_to_zero() {
        let cams = [
            camera([0.0, 0.3, 0.0], [-200.0, 0.0, 2000.0]),
            camera([0.0, -0.3, 0.0], [200.0, 0.0, 2000.0]),
            camera([0.3, 0.0, 0.05], [0.0, -150.0, 2100.0]),
        ];
        let point = [35.0, -20.0, 110.0];
        let pixels: Vec<Option<[f64; 2]>> = cams.iter().map(|c| Some(c.project(point))).collect();
        // Undistortion by five iterations is close, not exact, near the centre.
        let undistorted: Vec<_> =
            cams.iter().zip(&pixels).map(|(c, p)| p.map(|p| c.undistort(p))).collect();
        let extrinsics: Vec<_> = cams.iter().map(RigCamera::extrinsics).collect();
        let got = triangulate(&undistorted, &extrinsics).unwrap();
        for k in 0..3 {
            assert!((got[k] - point[k]).abs() < 1e-3, "{got:?}");
        }
        let errors = reprojection_errors(&cams, got, &pixels);
        assert!(mean_reprojection_error(&errors).unwrap() < 1e-2);
        // One view is not enough; RANSAC keeps every camera when all agree.
        assert!(triangulate(&[undistorted[0], None, None], &extrinsics).is_none());
        let ransac = triangulate_ransac(&cams, &pixels, 2).unwrap();
        assert_eq!(ransac.cameras, vec![0, 1, 2]);
        // An outlier in the last camera: the subset without it wins.
        let mut bad = pixels.clone();
        bad[2] = Some([bad[2].unwrap()[0] + 80.0, bad[2].unwrap()[1]]);
        let ransac = triangulate_ransac(&cams, &bad, 2).unwrap();
        assert_eq!(ransac.cameras, vec![0, 1]);
        assert!(ransac.error_px < RANSAC_GOOD_ENOUGH_PX);
    }

    #[test]
    fn rodrigues_of_a_quarter_turn_about_z() {
        let r = rodrigues([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let x = r * Vector3::new(1.0, 0.0, 0.0);
        assert!((x - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-15);
        assert_eq!(rodrigues([0.0; 3]), Matrix3::identity());
        let v = [0.3, -1.2, 0.7];
        let m = rodrigues(v);
        let back = rodrigues_vector(std::array::from_fn(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]));
        assert!((0..3).all(|k| (back[k] - v[k]).abs() < 1e-12), "{back:?}");
    }
}
