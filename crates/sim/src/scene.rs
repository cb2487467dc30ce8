//! Scenes: the walking area, the camera box, terrain, static obstacles and how hard the
//! place is to perceive. Each is a TOML file a user can copy and edit (`crates/sim/scenes/`).
//!
//! ```
//! use activepose_sim::scene::Scene;
//!
//! let gym = Scene::builtin("school_gym").unwrap();
//! assert!(gym.obstacles().len() > 0);
//! assert!(gym.config.perception.quality > Scene::builtin("blank").unwrap().config.perception.quality);
//! ```

use std::path::Path;

use activepose_geometry::{Aabb, Ray, RayCast, VerticalCylinder};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::terrain::{Terrain, TerrainConfig};

/// The built-in scenes: name and TOML text.
const BUILTIN: [(&str, &str); 4] = [
    ("blank", include_str!("../scenes/blank.toml")),
    ("school_gym", include_str!("../scenes/school_gym.toml")),
    ("urban_street", include_str!("../scenes/urban_street.toml")),
    ("wilderness", include_str!("../scenes/wilderness.toml")),
];

/// An axis-aligned rectangle in the ground plane, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rect {
    /// Smallest `(x, y)`.
    pub min: [f32; 2],
    /// Largest `(x, y)`.
    pub max: [f32; 2],
}

impl Rect {
    /// Whether `p` is inside (boundary included).
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min[0] && p.x <= self.max[0] && p.y >= self.min[1] && p.y <= self.max[1]
    }

    /// The rectangle scaled about its centre by `factor`.
    pub fn scaled(&self, factor: f32) -> Self {
        let (min, max) = (Vec2::from(self.min), Vec2::from(self.max));
        let (center, half) = (0.5 * (min + max), 0.5 * (max - min) * factor);
        Self { min: (center - half).to_array(), max: (center + half).to_array() }
    }

    /// Nearest point inside the rectangle.
    pub fn clamp(&self, p: Vec2) -> Vec2 {
        p.clamp(Vec2::from(self.min), Vec2::from(self.max))
    }
}

/// An axis-aligned box in space, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxBounds {
    /// Smallest `(x, y, z)`.
    pub min: [f32; 3],
    /// Largest `(x, y, z)`.
    pub max: [f32; 3],
}

/// How hard the place is to perceive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionConfig {
    /// The scene factor `q` multiplying the detector's pixel noise (light, clothing): 1 is the
    /// calibrated setting, larger is harder.
    pub quality: f32,
    /// How alike people look, `0` (all different) to `1` (identical); drives ReID errors.
    pub appearance_similarity: f32,
}

/// A static obstacle as written in a scene file. Obstacles stand on the terrain.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleConfig {
    /// An axis-aligned box (walls, benches, parked cars): `center = [x, y, z]` is the middle
    /// of its base, `z` above the ground there; `size` its extent along `x`, `y`, `z`.
    Box {
        /// Middle of the base: `x`, `y`, and height of the base above the ground, metres.
        center: [f32; 3],
        /// Extent along `x`, `y`, `z`, metres.
        size: [f32; 3],
    },
    /// A vertical cylinder (poles, trunks, rocks) standing on the ground at `center`.
    Cylinder {
        /// `x`, `y` of the axis, metres.
        center: [f32; 2],
        /// Radius, metres.
        radius: f32,
        /// Height above the ground, metres.
        height: f32,
    },
}

/// A scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneConfig {
    /// Short name (`blank`, `school_gym`, ...).
    pub name: String,
    /// One line for people.
    pub description: String,
    /// Where people walk.
    pub area: Rect,
    /// Where cameras may fly (the "air wall").
    pub camera_box: BoxBounds,
    /// The ground.
    pub terrain: TerrainConfig,
    /// Perception difficulty.
    pub perception: PerceptionConfig,
    /// Static obstacles (optional).
    #[serde(default)]
    pub obstacles: Vec<ObstacleConfig>,
}

/// A solid obstacle in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Obstacle {
    /// A box.
    Box(Aabb),
    /// A vertical cylinder.
    Cylinder(VerticalCylinder),
}

impl Obstacle {
    /// Whether the segment from `from` to `to` passes through the obstacle.
    pub fn blocks(&self, from: Vec3, to: Vec3) -> bool {
        let Some((ray, length)) = Ray::between(from, to) else {
            return false;
        };
        match self {
            Obstacle::Box(b) => b.intersects_ray(&ray, length),
            Obstacle::Cylinder(c) => c.intersects_ray(&ray, length),
        }
    }

    /// The obstacle's footprint as a counter-clockwise polygon (for crowd steering).
    pub fn footprint(&self) -> Vec<Vec2> {
        match self {
            Obstacle::Box(b) => vec![
                Vec2::new(b.min.x, b.min.y),
                Vec2::new(b.max.x, b.min.y),
                Vec2::new(b.max.x, b.max.y),
                Vec2::new(b.min.x, b.max.y),
            ],
            Obstacle::Cylinder(c) => {
                // A regular octagon around the circle.
                let r = c.radius / (std::f32::consts::PI / 8.0).cos();
                (0..8)
                    .map(|k| {
                        let a = std::f32::consts::TAU * k as f32 / 8.0;
                        c.base.truncate() + r * Vec2::new(a.cos(), a.sin())
                    })
                    .collect()
            }
        }
    }

    /// Distance from `p` to the footprint, metres (0 inside).
    pub fn ground_distance(&self, p: Vec2) -> f32 {
        match self {
            Obstacle::Box(b) => {
                let d = (Vec2::new(b.min.x, b.min.y) - p)
                    .max(p - Vec2::new(b.max.x, b.max.y))
                    .max(Vec2::ZERO);
                d.length()
            }
            Obstacle::Cylinder(c) => (p.distance(c.base.truncate()) - c.radius).max(0.0),
        }
    }
}

/// A loaded, checked scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// What the file said.
    pub config: SceneConfig,
    /// The ground.
    pub terrain: Terrain,
    obstacles: Vec<Obstacle>,
}

impl Scene {
    /// Names of the built-in scenes.
    pub fn builtin_names() -> impl Iterator<Item = &'static str> {
        BUILTIN.iter().map(|(name, _)| *name)
    }

    /// A built-in scene by name.
    ///
    /// # Errors
    /// [`SimError::UnknownScene`] for a name that is not built in.
    pub fn builtin(name: &str) -> Result<Self, SimError> {
        let (_, text) =
            BUILTIN.iter().find(|(n, _)| *n == name).ok_or_else(|| SimError::UnknownScene {
                name: name.into(),
                known: Self::builtin_names().collect::<Vec<_>>().join(", "),
            })?;
        Self::from_toml(text, &format!("built-in scene `{name}`"))
    }

    /// A scene from a TOML file.
    ///
    /// # Errors
    /// The file cannot be read, does not parse, or a field is out of range; the message names
    /// the file and the field.
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let source_name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SimError::SceneParse {
            source_name: source_name.clone(),
            message: e.to_string(),
        })?;
        Self::from_toml(&text, &source_name)
    }

    /// A built-in scene name or a path to a TOML file.
    ///
    /// # Errors
    /// As [`Scene::builtin`] and [`Scene::load`].
    pub fn by_name_or_path(name_or_path: &str) -> Result<Self, SimError> {
        if name_or_path.ends_with(".toml") || Path::new(name_or_path).exists() {
            Self::load(Path::new(name_or_path))
        } else {
            Self::builtin(name_or_path)
        }
    }

    /// A scene from TOML text; `source_name` is used in messages.
    ///
    /// # Errors
    /// Parse errors and out-of-range fields, naming `source_name` and the field.
    pub fn from_toml(text: &str, source_name: &str) -> Result<Self, SimError> {
        let config: SceneConfig = toml::from_str(text).map_err(|e| SimError::SceneParse {
            source_name: source_name.into(),
            message: e.to_string(),
        })?;
        Self::new(config, source_name)
    }

    /// A scene from a config.
    ///
    /// # Errors
    /// [`SimError::InvalidField`] for the first out-of-range field.
    pub fn new(config: SceneConfig, source_name: &str) -> Result<Self, SimError> {
        validate(&config, source_name)?;
        let terrain = Terrain::new(&config.terrain);
        let obstacles = config
            .obstacles
            .iter()
            .map(|o| match *o {
                ObstacleConfig::Box { center, size } => {
                    let base = terrain.height(Vec2::new(center[0], center[1])) + center[2];
                    let half = Vec2::new(size[0], size[1]) * 0.5;
                    let c = Vec2::new(center[0], center[1]);
                    Obstacle::Box(Aabb {
                        min: (c - half).extend(base),
                        max: (c + half).extend(base + size[2]),
                    })
                }
                ObstacleConfig::Cylinder { center, radius, height } => {
                    let c = Vec2::from(center);
                    Obstacle::Cylinder(VerticalCylinder { base: terrain.ground(c), height, radius })
                }
            })
            .collect();
        Ok(Self { config, terrain, obstacles })
    }

    /// Whether a person in this scene could have a joint at `p` (world frame, metres): at most
    /// [`Scene::JOINT_AREA_MARGIN_M`] outside the area people walk in, and between
    /// [`Scene::JOINT_BELOW_GROUND_M`] below and [`Scene::JOINT_ABOVE_GROUND_M`] above the
    /// ground there. A triangulated point outside (two views that disagree, their rays meeting
    /// metres away) is no one's joint.
    pub fn could_hold_joint(&self, p: Vec3) -> bool {
        let area = &self.config.area;
        let margin = Vec2::splat(Self::JOINT_AREA_MARGIN_M);
        let xy = p.truncate();
        let inside = xy.cmpge(Vec2::from(area.min) - margin).all()
            && xy.cmple(Vec2::from(area.max) + margin).all();
        let above_ground = p.z - self.terrain.height(xy);
        inside && (-Self::JOINT_BELOW_GROUND_M..=Self::JOINT_ABOVE_GROUND_M).contains(&above_ground)
    }

    /// How far outside the walking area a joint may lie, metres (a person at the edge
    /// stretches past it).
    pub const JOINT_AREA_MARGIN_M: f32 = 1.0;
    /// How far below the ground a reconstructed joint may lie, metres (the detector's noise
    /// on a foot).
    pub const JOINT_BELOW_GROUND_M: f32 = 0.5;
    /// How far above the ground a reconstructed joint may lie, metres (the tallest person a
    /// crowd config allows, 2.5 m, with room for noise).
    pub const JOINT_ABOVE_GROUND_M: f32 = 3.0;

    /// The static obstacles in the world frame.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Whether any obstacle blocks the segment from `from` to `to`.
    pub fn blocked(&self, from: Vec3, to: Vec3) -> bool {
        self.obstacles.iter().any(|o| o.blocks(from, to))
    }
}

fn validate(config: &SceneConfig, source_name: &str) -> Result<(), SimError> {
    let fail = |field: &str, value: String, allowed: &str| {
        SimError::invalid_field(source_name, field, value, allowed)
    };
    let finite = |values: &[f32]| values.iter().all(|v| v.is_finite());
    let area = &config.area;
    if !finite(&area.min)
        || !finite(&area.max)
        || area.min[0] >= area.max[0]
        || area.min[1] >= area.max[1]
    {
        return Err(fail(
            "area",
            format!("{:?}..{:?}", area.min, area.max),
            "finite, min < max on x and y",
        ));
    }
    let cameras = &config.camera_box;
    let ordered = (0..3).all(|k| cameras.min[k] < cameras.max[k]);
    if !finite(&cameras.min) || !finite(&cameras.max) || !ordered {
        return Err(fail(
            "camera_box",
            format!("{:?}..{:?}", cameras.min, cameras.max),
            "finite, min < max on x, y and z",
        ));
    }
    if let TerrainConfig::HeightField { amplitude_m, wavelength_m, .. } = config.terrain {
        if !(0.0..=2.0).contains(&amplitude_m) {
            return Err(fail("terrain.amplitude_m", amplitude_m.to_string(), "[0, 2] m"));
        }
        if !(0.5..=1000.0).contains(&wavelength_m) {
            return Err(fail("terrain.wavelength_m", wavelength_m.to_string(), "[0.5, 1000] m"));
        }
    }
    let perception = &config.perception;
    if !(perception.quality > 0.0 && perception.quality <= 10.0) {
        return Err(fail("perception.quality", perception.quality.to_string(), "(0, 10]"));
    }
    if !(0.0..=1.0).contains(&perception.appearance_similarity) {
        return Err(fail(
            "perception.appearance_similarity",
            perception.appearance_similarity.to_string(),
            "[0, 1]",
        ));
    }
    for (i, obstacle) in config.obstacles.iter().enumerate() {
        match obstacle {
            ObstacleConfig::Box { center, size } => {
                if !finite(center) {
                    return Err(fail(
                        &format!("obstacles[{i}].center"),
                        format!("{center:?}"),
                        "finite numbers",
                    ));
                }
                if !size.iter().all(|s| *s > 0.0 && s.is_finite()) {
                    return Err(fail(
                        &format!("obstacles[{i}].size"),
                        format!("{size:?}"),
                        "> 0 m on every axis",
                    ));
                }
            }
            ObstacleConfig::Cylinder { center, radius, height } => {
                if !finite(center) {
                    return Err(fail(
                        &format!("obstacles[{i}].center"),
                        format!("{center:?}"),
                        "finite numbers",
                    ));
                }
                if !(*radius > 0.0 && radius.is_finite()) {
                    return Err(fail(
                        &format!("obstacles[{i}].radius"),
                        radius.to_string(),
                        "> 0 m",
                    ));
                }
                if !(*height > 0.0 && height.is_finite()) {
                    return Err(fail(
                        &format!("obstacles[{i}].height"),
                        height.to_string(),
                        "> 0 m",
                    ));
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joints_are_plausible_near_the_area_and_above_its_ground() {
        let blank = Scene::builtin("blank").unwrap();
        for p in [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(5.9, -5.9, 0.0),
            Vec3::new(0.0, 0.0, -0.4),
            Vec3::new(0.0, 0.0, 2.9),
        ] {
            assert!(blank.could_hold_joint(p), "{p}");
        }
        for p in [
            Vec3::new(0.0, -9.4, 1.0),
            Vec3::new(6.1, 0.0, 1.0),
            Vec3::new(0.0, 0.0, -0.6),
            Vec3::new(0.0, 0.0, 3.1),
            Vec3::new(0.3, -28.3, -14.6),
        ] {
            assert!(!blank.could_hold_joint(p), "{p}");
        }
        // On hills, the height counts from the ground below the point.
        let wilderness = Scene::builtin("wilderness").unwrap();
        let hill = (-40..40)
            .map(|i| Vec2::new(0.1 * i as f32, 0.0))
            .max_by(|a, b| {
                let h = |p: &Vec2| wilderness.terrain.height(*p);
                h(a).total_cmp(&h(b))
            })
            .unwrap();
        let ground = wilderness.terrain.height(hill);
        assert!(ground > 0.1, "a hill in wilderness ({ground} m)");
        assert!(!wilderness.could_hold_joint(hill.extend(-0.55 + ground - 0.1)));
        assert!(wilderness.could_hold_joint(hill.extend(ground + 2.8)));
        assert!(!wilderness.could_hold_joint(hill.extend(ground - 0.6)));
    }

    #[test]
    fn every_builtin_scene_loads_and_the_unseen_ones_are_harder() {
        let blank = Scene::builtin("blank").unwrap();
        assert!(blank.obstacles().is_empty() && blank.terrain.is_flat());
        for name in ["school_gym", "urban_street", "wilderness"] {
            let scene = Scene::builtin(name).unwrap();
            assert_eq!(scene.config.name, name);
            assert!(!scene.obstacles().is_empty(), "{name} has obstacles");
            assert!(
                scene.config.perception.quality > blank.config.perception.quality,
                "{name} is harder to see"
            );
            assert!(
                scene.config.perception.appearance_similarity
                    > blank.config.perception.appearance_similarity,
                "{name} has more alike people"
            );
        }
        assert!(!Scene::builtin("wilderness").unwrap().terrain.is_flat());
        assert!(matches!(Scene::builtin("moon"), Err(SimError::UnknownScene { .. })));
    }

    #[test]
    fn bad_fields_are_named() {
        let text = include_str!("../scenes/school_gym.toml");
        let negative = text.replacen("radius = 0.15", "radius = -0.15", 1);
        let error = Scene::from_toml(&negative, "my_gym.toml").unwrap_err().to_string();
        assert!(error.starts_with("my_gym.toml: `obstacles[2].radius` = -0.15"), "{error}");
        let unknown = text.replacen("quality = 1.2", "quality = 1.2\nbrightness = 3", 1);
        let error = Scene::from_toml(&unknown, "my_gym.toml").unwrap_err().to_string();
        assert!(error.contains("my_gym.toml") && error.contains("brightness"), "{error}");
        let similarity =
            text.replacen("appearance_similarity = 0.45", "appearance_similarity = 1.5", 1);
        let error = Scene::from_toml(&similarity, "g.toml").unwrap_err().to_string();
        assert!(error.contains("perception.appearance_similarity"), "{error}");
    }

    #[test]
    fn obstacles_block_segments_and_have_footprints() {
        let gym = Scene::builtin("school_gym").unwrap();
        // The vaulting box at (2.5, -2.5), 1.1 m high.
        assert!(gym.blocked(Vec3::new(0.0, -2.5, 0.5), Vec3::new(5.0, -2.5, 0.5)));
        assert!(!gym.blocked(Vec3::new(0.0, -2.5, 1.5), Vec3::new(5.0, -2.5, 1.5)), "over the top");
        let vault = gym.obstacles()[4];
        assert!(vault.ground_distance(Vec2::new(2.5, -2.5)) == 0.0);
        assert!((vault.ground_distance(Vec2::new(4.1, -2.5)) - 1.0).abs() < 1e-5);
        let footprint = vault.footprint();
        let area: f32 =
            (0..4).map(|k| footprint[k].perp_dot(footprint[(k + 1) % 4])).sum::<f32>() / 2.0;
        assert!((area - 1.2 * 0.6).abs() < 1e-4, "counter-clockwise, right size: {area}");
    }

    /// The gym's walls close the hall all around, outside every box cameras fly in (the
    /// scene's and the larger topologies' wider one): every way out is blocked, and no
    /// segment from a corner of those boxes into the hall meets a wall.
    #[test]
    fn the_gym_is_walled_outside_the_camera_box() {
        let gym = Scene::builtin("school_gym").unwrap();
        let walls: Vec<Obstacle> = gym.obstacles()[5..].to_vec();
        assert_eq!(walls.len(), 4);
        let wide = crate::drone::Topology::ThreeRings24.camera_box(glam::Vec2::ZERO);
        for b in [gym.config.camera_box, wide] {
            let corners = [
                Vec3::new(b.min[0], b.min[1], b.min[2]),
                Vec3::new(b.max[0], b.max[1], b.max[2]),
                Vec3::new(b.min[0], b.max[1], b.max[2]),
                Vec3::new(b.max[0], b.min[1], b.min[2]),
            ];
            for k in 0..32 {
                let angle = std::f32::consts::TAU * k as f32 / 32.0;
                let out = Vec3::new(16.0 * angle.cos(), 16.0 * angle.sin(), 1.5);
                assert!(walls.iter().any(|w| w.blocks(Vec3::Z, out)), "way out {k}");
                for (i, from) in corners.iter().enumerate() {
                    let to = Vec3::new(5.0 * angle.cos(), 5.0 * angle.sin(), 1.0);
                    assert!(!walls.iter().any(|w| w.blocks(*from, to)), "corner {i} to {to}");
                }
            }
        }
    }
}
