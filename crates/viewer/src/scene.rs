//! The static scene as shapes: a ground grid that follows the terrain, the walking area's
//! outline and the obstacles (metres, world frame). The camera box is left out: drawn, it
//! would make the 3D view's automatic framing zoom far out.

use activepose_sim::scene::{Obstacle, Scene};
use glam::{Vec2, Vec3};

/// Grid spacing, metres.
const GRID_STEP_M: f32 = 1.0;
/// The grid covers the walking area scaled by this about its centre.
const GRID_MARGIN: f32 = 1.2;
/// Samples per metre along a grid line (so that it follows hills).
const SAMPLES_PER_M: f32 = 4.0;

/// The scene's shapes.
#[derive(Debug, Default, PartialEq)]
pub struct SceneShapes {
    /// Ground grid lines over the area and a margin around it, each a polyline on the
    /// terrain.
    pub grid: Vec<Vec<Vec3>>,
    /// The walking area's closed outline on the terrain.
    pub area: Vec<Vec3>,
    /// Box obstacles: minimum corner and size.
    pub boxes: Vec<([f32; 3], [f32; 3])>,
    /// Cylinder obstacles: centre (middle of the axis), length and radius.
    pub cylinders: Vec<([f32; 3], f32, f32)>,
}

/// The shapes of `scene`.
pub fn scene_shapes(scene: &Scene) -> SceneShapes {
    let on_ground = |p: Vec2| p.extend(scene.terrain.height(p));
    let polyline = |a: Vec2, b: Vec2| {
        let samples = ((b - a).length() * SAMPLES_PER_M).ceil().max(1.0) as usize;
        (0..=samples).map(|k| on_ground(a.lerp(b, k as f32 / samples as f32))).collect::<Vec<_>>()
    };
    let extent = scene.config.area.scaled(GRID_MARGIN);
    let (min, max) = (Vec2::from(extent.min), Vec2::from(extent.max));
    let lines = |lo: f32, hi: f32| {
        let first = (lo / GRID_STEP_M).ceil() as i32;
        let last = (hi / GRID_STEP_M).floor() as i32;
        (first..=last).map(|k| k as f32 * GRID_STEP_M)
    };
    let mut grid: Vec<Vec<Vec3>> =
        lines(min.x, max.x).map(|x| polyline(Vec2::new(x, min.y), Vec2::new(x, max.y))).collect();
    grid.extend(lines(min.y, max.y).map(|y| polyline(Vec2::new(min.x, y), Vec2::new(max.x, y))));
    let area = &scene.config.area;
    let corners = [
        Vec2::new(area.min[0], area.min[1]),
        Vec2::new(area.max[0], area.min[1]),
        Vec2::new(area.max[0], area.max[1]),
        Vec2::new(area.min[0], area.max[1]),
    ];
    let mut outline = Vec::new();
    for k in 0..4 {
        let mut side = polyline(corners[k], corners[(k + 1) % 4]);
        if k > 0 {
            side.remove(0);
        }
        outline.extend(side);
    }
    let mut shapes = SceneShapes { grid, area: outline, ..SceneShapes::default() };
    for obstacle in scene.obstacles() {
        match obstacle {
            Obstacle::Box(b) => shapes.boxes.push((b.min.to_array(), (b.max - b.min).to_array())),
            Obstacle::Cylinder(c) => shapes.cylinders.push((
                (c.base + 0.5 * c.height * Vec3::Z).to_array(),
                c.height,
                c.radius,
            )),
        }
    }
    shapes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gym_has_its_obstacles_and_a_grid_over_its_area() {
        let scene = Scene::builtin("school_gym").unwrap();
        let shapes = scene_shapes(&scene);
        assert_eq!(shapes.boxes.len() + shapes.cylinders.len(), scene.obstacles().len());
        assert!(!shapes.grid.is_empty());
        let area = scene.config.area;
        let first = shapes.area[0];
        assert_eq!((first.x, first.y), (area.min[0], area.min[1]));
        assert_eq!(shapes.area.first(), shapes.area.last(), "closed");
        for p in shapes.grid.iter().flatten() {
            let margin = (GRID_MARGIN - 1.0) / 2.0 * (area.max[0] - area.min[0]) + 1e-3;
            assert!(p.x >= area.min[0] - margin && p.x <= area.max[0] + margin);
        }
    }

    #[test]
    fn the_grid_follows_the_terrain() {
        let scene = Scene::builtin("wilderness").unwrap();
        let shapes = scene_shapes(&scene);
        assert!(!scene.terrain.is_flat());
        for p in shapes.grid.iter().chain([&shapes.area]).flatten() {
            assert!((p.z - scene.terrain.height(p.truncate())).abs() < 1e-5);
        }
    }
}
