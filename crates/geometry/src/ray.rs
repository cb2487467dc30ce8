//! Rays and the ray-cast trait shared by every shape.

use glam::Vec3;

/// A half-line `origin + t * direction`, `t >= 0`, with a unit `direction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start point, world frame, metres.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
}

impl Ray {
    /// A ray from `origin` along `direction` (normalised here). `None` when the direction is
    /// zero or either input is not finite.
    pub fn new(origin: Vec3, direction: Vec3) -> Option<Self> {
        let direction = direction.try_normalize()?;
        origin.is_finite().then_some(Self { origin, direction })
    }

    /// The ray from `from` towards `to`, with the distance between them (metres).
    /// Use the distance as `max_toi` to test whether anything blocks the segment, as the
    /// occlusion test does. `None` when the points coincide or are not finite.
    pub fn between(from: Vec3, to: Vec3) -> Option<(Self, f32)> {
        let delta = to - from;
        let distance = delta.length();
        Self::new(from, delta).map(|ray| (ray, distance))
    }

    /// The point at parameter `t` (metres along the ray).
    #[inline]
    pub fn point_at(&self, t: f32) -> Vec3 {
        self.origin + t * self.direction
    }
}

/// Ray casting against a convex shape.
///
/// Implementors provide [`RayCast::ray_interval`] (where the infinite line through the ray
/// is inside the shape) and [`RayCast::contains_point`]; the casts are provided.
///
/// Use cases: the simulator's occlusion test casts the segment from a camera to a joint
/// against other people's capsules and static obstacles with `max_toi` set to the segment's
/// length ([`RayCast::intersects_ray`]); picking in a viewer uses [`RayCast::cast_ray`] for
/// the hit distance.
pub trait RayCast {
    /// The parameter interval `[t_enter, t_exit]` (metres, may be negative or infinite) over
    /// which the infinite line `origin + t * direction` is inside the shape, or `None` when
    /// the line misses it.
    fn ray_interval(&self, ray: &Ray) -> Option<(f32, f32)>;

    /// Whether a point is inside the shape or on its boundary.
    fn contains_point(&self, p: Vec3) -> bool;

    /// Time of impact (metres along the ray) of the first hit within `max_toi`.
    ///
    /// With `solid`, a ray starting inside the shape hits at `0`; without, it hits where it
    /// leaves the shape.
    fn cast_ray(&self, ray: &Ray, max_toi: f32, solid: bool) -> Option<f32> {
        let (enter, exit) = self.ray_interval(ray)?;
        let toi = if enter >= 0.0 {
            enter
        } else if exit >= 0.0 {
            if solid { 0.0 } else { exit }
        } else {
            return None;
        };
        (toi <= max_toi).then_some(toi)
    }

    /// Whether the ray hits the shape within `max_toi` (a ray starting inside counts).
    fn intersects_ray(&self, ray: &Ray, max_toi: f32) -> bool {
        self.cast_ray(ray, max_toi, true).is_some()
    }
}
