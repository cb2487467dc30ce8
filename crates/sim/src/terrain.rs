//! Ground height: flat, or a smooth height field for uneven pavement and rolling country.

use std::f32::consts::TAU;

use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// How the ground is shaped, as written in a scene file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TerrainConfig {
    /// The plane `z = 0`.
    Flat,
    /// A smooth random surface: a sum of plane waves around `wavelength_m`, scaled so its
    /// height stays within `+-amplitude_m`.
    HeightField {
        /// Largest height above or below zero, metres.
        amplitude_m: f32,
        /// Typical distance between crests, metres.
        wavelength_m: f32,
        /// Seed of the wave directions and phases (the terrain is part of the scene, not of
        /// an episode).
        seed: u64,
    },
}

/// Number of plane waves in a height field.
const WAVES: usize = 4;

/// The ground, ready to query.
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    /// Per wave: wave vector (radians per metre), phase (radians), amplitude (metres).
    waves: Vec<(Vec2, f32, f32)>,
}

impl Terrain {
    /// The terrain a config describes.
    pub fn new(config: &TerrainConfig) -> Self {
        match *config {
            TerrainConfig::Flat => Self { waves: Vec::new() },
            TerrainConfig::HeightField { amplitude_m, wavelength_m, seed } => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let waves = (0..WAVES)
                    .map(|_| {
                        let direction = rng.random_range(0.0..TAU);
                        let wavelength = wavelength_m * rng.random_range(0.7..1.4f32);
                        let k = TAU / wavelength * Vec2::new(direction.cos(), direction.sin());
                        (k, rng.random_range(0.0..TAU), amplitude_m / WAVES as f32)
                    })
                    .collect();
                Self { waves }
            }
        }
    }

    /// Ground height at `(x, y)`, metres.
    #[inline]
    pub fn height(&self, xy: Vec2) -> f32 {
        self.waves.iter().map(|(k, phase, a)| a * (k.dot(xy) + phase).sin()).sum()
    }

    /// Unit upward surface normal at `(x, y)`.
    pub fn normal(&self, xy: Vec2) -> Vec3 {
        let gradient: Vec2 =
            self.waves.iter().map(|(k, phase, a)| *k * (a * (k.dot(xy) + phase).cos())).sum();
        Vec3::new(-gradient.x, -gradient.y, 1.0).normalize()
    }

    /// The point on the ground below or above `(x, y)`.
    #[inline]
    pub fn ground(&self, xy: Vec2) -> Vec3 {
        xy.extend(self.height(xy))
    }

    /// Whether the ground is the plane `z = 0`.
    pub fn is_flat(&self) -> bool {
        self.waves.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_is_zero_and_fields_stay_in_bounds_and_smooth() {
        let flat = Terrain::new(&TerrainConfig::Flat);
        assert_eq!(flat.height(Vec2::new(3.0, -2.0)), 0.0);
        assert_eq!(flat.normal(Vec2::ZERO), Vec3::Z);
        let field = Terrain::new(&TerrainConfig::HeightField {
            amplitude_m: 0.3,
            wavelength_m: 6.0,
            seed: 1,
        });
        let mut spread = (f32::INFINITY, f32::NEG_INFINITY);
        for i in 0..100 {
            for j in 0..100 {
                let p = Vec2::new(i as f32 * 0.1 - 5.0, j as f32 * 0.1 - 5.0);
                let h = field.height(p);
                assert!(h.abs() <= 0.3 + 1e-6);
                spread = (spread.0.min(h), spread.1.max(h));
                // Neighbouring samples 10 cm apart differ by at most the steepest slope.
                let slope_bound = 0.3 * TAU / (6.0 * 0.7) * 0.1;
                assert!((field.height(p + Vec2::X * 0.1) - h).abs() <= slope_bound + 1e-6);
            }
        }
        assert!(spread.1 - spread.0 > 0.1, "the field is not flat: {spread:?}");
        // The normal is perpendicular to the surface's tangent.
        let p = Vec2::new(0.7, -1.3);
        let eps = 1e-3;
        let tangent = Vec3::new(eps, 0.0, field.height(p + Vec2::X * eps) - field.height(p));
        assert!(field.normal(p).dot(tangent.normalize()).abs() < 1e-2);
        let again = Terrain::new(&TerrainConfig::HeightField {
            amplitude_m: 0.3,
            wavelength_m: 6.0,
            seed: 1,
        });
        assert_eq!(again, field, "the seed fixes the terrain");
    }
}
