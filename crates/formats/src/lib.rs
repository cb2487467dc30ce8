//! The files activepose reads and writes, each built from the crates' own types, read back
//! with every field checked, and described field by field in the repository's docs:
//!
//! - [`recording`]: `activepose-recording/1`, every step of simulated episodes (cameras,
//!   detections, truth, the team's estimate, rewards), written by `activepose simulate
//!   --record` and `activepose eval --keep-recordings`, drawn by the viewer and read by the
//!   Python package through its binding (docs/recording.md);
//! - [`multiview`]: one multi-view triangulation problem (cameras, each view's keypoints,
//!   optionally the truth), written by `activepose synth` and read by `triangulate` and
//!   `ctcr` (docs/cli-formats.md);
//! - [`camera`]: the camera object both share;
//! - [`anipose`]: a real rig's calibration as anipose (aniposelib) and FreeMoCap write it,
//!   `calibration.toml`, and [`keypoints2d`]: each of its cameras' 2D keypoints from
//!   DeepLabCut's CSV or a plain CSV (docs/real-rigs.md);
//! - [`sweep_net`]: a trained PlaneSweepPose depth regressor (`activepose-planesweep/1`),
//!   written by `activepose train-planesweep` and read by `activepose eval`.
//!
//! Errors are [`FormatError`]s: the file, the path of the field inside it, and what was
//! expected.

use std::fmt;

pub mod anipose;
pub mod camera;
mod json;
pub mod keypoints2d;
pub mod multiview;
pub mod recording;
pub mod sweep_net;

pub use json::read_text;

/// A file that cannot be read: where (the file, and a path into it like
/// `episodes[0].steps[3].ctcr` or `cameras[1].R`) and what was wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FormatError {
    /// Where: the file, and a path into it.
    pub location: String,
    /// What was wrong and what was expected.
    pub message: String,
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.location, self.message)
    }
}

impl std::error::Error for FormatError {}
