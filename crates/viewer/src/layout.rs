//! The viewer's fixed layout, sent from code as a Rerun blueprint: the 3D view and the plots
//! side by side on top, one 2D view per camera in a strip below, the time panel at the
//! bottom.
//!
//! ```text
//! +---------------------------+---------------+
//! |                           | MPJPE | reward|
//! |         3D view           |-------+-------|
//! |                           | CTCR  | dist. |
//! +------+------+------+------+------+--------+
//! | cam 0| cam 1| cam 2| cam 3| cam 4|          (two rows past 6 cameras)
//! +------+------+------+------+------+
//! ```
//! The screenshot test (`crates/cli/tests/it/viewer.rs`) finds the views by these shares.

use rerun::blueprint::components::{PanelState, PlayState};
use rerun::blueprint::{
    Blueprint, BlueprintPanel, ContainerLike, Grid, Horizontal, SelectionPanel, Spatial2DView,
    Spatial3DView, TimePanel, TimeSeriesView, Vertical,
};

use super::paths;

/// Width shares of the 3D view and the plots.
pub const TOP_SHARES: [f32; 2] = [1.6, 1.0];

/// Rows of camera views for `cameras` cameras: one up to 6, then two.
pub fn camera_rows(cameras: usize) -> usize {
    if cameras <= 6 { 1 } else { 2 }
}

/// Camera views per row.
pub fn camera_columns(cameras: usize) -> usize {
    cameras.max(1).div_ceil(camera_rows(cameras))
}

/// Height shares of the top row and the camera strip: the strip tall enough for 4:3 images
/// across the window's width (for a window about 1.6 times as wide as it is high), at most
/// 45 % of the height (past 6 cameras the images shrink to leave room for the 3D view).
pub fn row_shares(cameras: usize) -> [f32; 2] {
    let strip = (camera_rows(cameras) as f32 * 0.75 * 1.6 / camera_columns(cameras) as f32 + 0.05)
        .clamp(0.15, 0.45);
    [1.0 - strip, strip]
}

/// The blueprint for a recording of `cameras` cameras; `play` sets where the time cursor
/// starts (`Paused`: at the first step, `Following`: at the last).
pub fn blueprint(cameras: usize, play: PlayState) -> Blueprint {
    let mut contents_3d = vec![format!("+ /{}/**", paths::WORLD)];
    contents_3d.extend((0..cameras).map(|i| format!("- /{}/**", paths::image(i))));
    let view_3d = Spatial3DView::new("3D: truth (amber target), estimate (magenta), cameras")
        .with_origin(format!("/{}", paths::WORLD))
        .with_contents(contents_3d);
    let plot = |name: &str, origin: &str| -> ContainerLike {
        TimeSeriesView::new(name).with_origin(format!("/{origin}")).into()
    };
    let plots = Grid::new([
        plot("target MPJPE (mm)", paths::MPJPE),
        plot("team reward", paths::TEAM_REWARD),
        plot("CTCR per camera", paths::CTCR),
        plot("closest camera (m)", paths::MIN_DISTANCE),
    ])
    .with_grid_columns(2);
    let views: Vec<ContainerLike> = (0..cameras)
        .map(|i| {
            Spatial2DView::new(format!("cam {i}"))
                .with_origin(format!("/{}", paths::camera(i)))
                .into()
        })
        .collect();
    let strip = Grid::new(views).with_grid_columns(camera_columns(cameras) as u32);
    let top = Horizontal::new([view_3d.into(), plots.into()]).with_column_shares(TOP_SHARES);
    let root = Vertical::new([top.into(), strip.into()]).with_row_shares(row_shares(cameras));
    Blueprint::new(root)
        .with_auto_views(false)
        .with_auto_layout(false)
        .with_blueprint_panel(BlueprintPanel::from_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::from_state(PanelState::Collapsed))
        .with_time_panel(
            TimePanel::new()
                .with_state(PanelState::Collapsed)
                .with_timeline("step")
                .with_play_state(play),
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_camera_strip_holds_every_camera() {
        for cameras in 1..=activepose_sim::world::MAX_CAMERAS {
            assert!(camera_rows(cameras) * camera_columns(cameras) >= cameras);
            let [top, strip] = row_shares(cameras);
            assert!((top + strip - 1.0).abs() < 1e-6 && (0.15..=0.45).contains(&strip));
        }
        assert_eq!((camera_rows(5), camera_columns(5)), (1, 5));
        assert_eq!((camera_rows(16), camera_columns(16)), (2, 8));
    }
}
