//! Recordings ([`activepose_formats::recording::Recording`]) as Rerun data, for `activepose view` and
//! `activepose simulate --view` (the repository's docs/viewer.md): the pure conversion (what
//! to draw: [`geometry`], [`marks`], [`scene`], [`palette`]) is built and tested in every
//! build; the Rerun side (`layout`, the `.rrd` writer `rrd`, running the external viewer:
//! `launch`, and `show` over them) only with the `rerun` feature, which the CLI's `viewer`
//! feature switches on.

#[cfg(feature = "rerun")]
pub mod launch;
#[cfg(feature = "rerun")]
pub mod layout;
#[cfg(feature = "rerun")]
pub mod rrd;
#[cfg(feature = "rerun")]
mod show;
#[cfg(feature = "rerun")]
pub use show::{ShowOptions, show};

pub mod geometry;
pub mod marks;
pub mod palette;
pub mod scene;

/// The entity tree (paths without the leading `/`).
///
/// | path | what |
/// |---|---|
/// | `world` | the 3D scene, z up |
/// | `world/ground/{grid,area}`, `world/obstacles/{boxes,cylinders}` | static scene |
/// | `world/cameras/cam{i}` | camera `i`: its pose (per step) and pinhole (static, drawn as a frustum) |
/// | `world/cameras/cam{i}/image/{frame,truth,bones,keypoints,occluded,dropped,boxes}` | its image (2D) |
/// | `world/camera_labels` | the cameras' ids |
/// | `world/people/target/{bones,joints,label}`, `world/people/others/bones` | the truth |
/// | `world/team/estimate/{bones,joints}`, `world/team/predicted_next` | the team's reconstruction, the policy's prediction |
/// | `plots/{mpjpe_mm,team_reward,ctcr/cam{i},min_distance_m}` | the time series |
#[cfg(feature = "rerun")]
pub mod paths {
    /// The 3D scene.
    pub const WORLD: &str = "world";
    /// Target MPJPE, mm.
    pub const MPJPE: &str = "plots/mpjpe_mm";
    /// Team reward.
    pub const TEAM_REWARD: &str = "plots/team_reward";
    /// Each camera's CTCR, under `cam{i}`.
    pub const CTCR: &str = "plots/ctcr";
    /// Smallest camera-to-person distance, metres.
    pub const MIN_DISTANCE: &str = "plots/min_distance_m";

    /// Camera `i` (pose and pinhole).
    pub fn camera(i: usize) -> String {
        format!("{WORLD}/cameras/cam{i}")
    }

    /// Camera `i`'s image (2D, under its pinhole).
    pub fn image(i: usize) -> String {
        format!("{}/image", camera(i))
    }
}
