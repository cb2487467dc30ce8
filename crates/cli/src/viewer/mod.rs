//! Recordings as Rerun data (`activepose view`, docs/viewer.md): the pure conversion (what
//! to draw: `geometry`, `marks`, `scene`, `palette`) is built with the `viewer` feature and
//! tested in every build; the Rerun side (`layout`, the `.rrd` writer `rrd`, running the
//! viewer: `launch`) only with the feature.

#[cfg(feature = "viewer")]
pub mod launch;
#[cfg(feature = "viewer")]
pub mod layout;
#[cfg(feature = "viewer")]
pub mod rrd;

#[cfg(any(feature = "viewer", test))]
pub mod geometry;
#[cfg(any(feature = "viewer", test))]
pub mod marks;
#[cfg(any(feature = "viewer", test))]
pub mod palette;
#[cfg(any(feature = "viewer", test))]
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
#[cfg(feature = "viewer")]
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
