//! Convex shapes for occlusion and collision: spheres, capsules, boxes, vertical cylinders.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::{Ray, RayCast};

/// Below this, a direction component counts as parallel to a face or axis.
const PARALLEL_EPS: f32 = 1e-12;

/// The interval where `origin + t * dir` has `lo <= s(t) <= hi` for `s(t) = s0 + t * ds`.
fn slab(s0: f32, ds: f32, lo: f32, hi: f32) -> Option<(f32, f32)> {
    if ds.abs() < PARALLEL_EPS {
        return (s0 >= lo && s0 <= hi).then_some((f32::NEG_INFINITY, f32::INFINITY));
    }
    let (a, b) = ((lo - s0) / ds, (hi - s0) / ds);
    Some((a.min(b), a.max(b)))
}

fn intersect(a: (f32, f32), b: (f32, f32)) -> Option<(f32, f32)> {
    let interval = (a.0.max(b.0), a.1.min(b.1));
    (interval.0 <= interval.1).then_some(interval)
}

/// Union of intervals known to be connected (pieces of one convex shape).
fn hull(a: Option<(f32, f32)>, b: Option<(f32, f32)>) -> Option<(f32, f32)> {
    match (a, b) {
        (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
        (a, None) => a,
        (None, b) => b,
    }
}

/// Roots of `a t^2 + 2 b t + c = 0` as an interval, for `a > 0`.
fn quadratic_interval(a: f32, b: f32, c: f32) -> Option<(f32, f32)> {
    let discriminant = b * b - a * c;
    if discriminant < 0.0 {
        return None;
    }
    let root = discriminant.sqrt();
    Some(((-b - root) / a, (-b + root) / a))
}

/// Squared distance between segments `p1 q1` and `p2 q2` (closest points by clamped
/// parameters, after Ericson, *Real-Time Collision Detection*, 5.1.9).
fn segment_distance_squared(p1: Vec3, q1: Vec3, p2: Vec3, q2: Vec3) -> f32 {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.length_squared();
    let e = d2.length_squared();
    let f = d2.dot(r);
    const EPS: f32 = 1e-12;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(d2);
            let denom = a * e - b * b;
            let mut s =
                if denom > EPS * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    (p1 + d1 * s).distance_squared(p2 + d2 * t)
}

/// A ball.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    /// Centre, metres.
    pub center: Vec3,
    /// Radius, metres.
    pub radius: f32,
}

impl RayCast for Sphere {
    fn ray_interval(&self, ray: &Ray) -> Option<(f32, f32)> {
        let oc = ray.origin - self.center;
        quadratic_interval(
            1.0,
            oc.dot(ray.direction),
            oc.length_squared() - self.radius * self.radius,
        )
    }

    fn contains_point(&self, p: Vec3) -> bool {
        p.distance_squared(self.center) <= self.radius * self.radius
    }
}

/// The points within `radius` of the segment `a`-`b` (a body segment: torso, arm, leg).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Capsule {
    /// First end of the axis, metres.
    pub a: Vec3,
    /// Second end of the axis, metres.
    pub b: Vec3,
    /// Radius, metres.
    pub radius: f32,
}

impl Capsule {
    /// Distance from `p` to the capsule's axis segment, metres.
    pub fn distance_to_axis(&self, p: Vec3) -> f32 {
        let ab = self.b - self.a;
        let length_squared = ab.length_squared();
        let t = if length_squared > 0.0 {
            ((p - self.a).dot(ab) / length_squared).clamp(0.0, 1.0)
        } else {
            0.0
        };
        p.distance(self.a + t * ab)
    }

    /// Whether the segment from `p` to `q` passes through the capsule: the distance between
    /// it and the capsule's axis is at most the radius. The fast boolean test for occlusion
    /// (no square root, no time of impact).
    pub fn intersects_segment(&self, p: Vec3, q: Vec3) -> bool {
        segment_distance_squared(p, q, self.a, self.b) <= self.radius * self.radius
    }

    /// The axis-aligned box around the capsule, metres (a cheap first test before the exact
    /// one).
    pub fn bounding_box(&self) -> Aabb {
        let r = Vec3::splat(self.radius);
        Aabb { min: self.a.min(self.b) - r, max: self.a.max(self.b) + r }
    }

    /// The smallest sphere around the capsule (a cheap first test before the exact one).
    pub fn bounding_sphere(&self) -> Sphere {
        Sphere {
            center: 0.5 * (self.a + self.b),
            radius: 0.5 * self.a.distance(self.b) + self.radius,
        }
    }

    fn body_interval(&self, ray: &Ray) -> Option<(f32, f32)> {
        let axis = self.b - self.a;
        let length = axis.length();
        if length <= 0.0 {
            return None;
        }
        let axis = axis / length;
        let oa = ray.origin - self.a;
        let along_origin = oa.dot(axis);
        let along_direction = ray.direction.dot(axis);
        let d_perp = ray.direction - along_direction * axis;
        let o_perp = oa - along_origin * axis;
        let c = o_perp.length_squared() - self.radius * self.radius;
        let a = d_perp.length_squared();
        let tube = if a < PARALLEL_EPS {
            (c <= 0.0).then_some((f32::NEG_INFINITY, f32::INFINITY))?
        } else {
            quadratic_interval(a, o_perp.dot(d_perp), c)?
        };
        intersect(tube, slab(along_origin, along_direction, 0.0, length)?)
    }
}

impl RayCast for Capsule {
    fn ray_interval(&self, ray: &Ray) -> Option<(f32, f32)> {
        let caps = hull(
            Sphere { center: self.a, radius: self.radius }.ray_interval(ray),
            Sphere { center: self.b, radius: self.radius }.ray_interval(ray),
        );
        hull(caps, self.body_interval(ray))
    }

    fn contains_point(&self, p: Vec3) -> bool {
        self.distance_to_axis(p) <= self.radius
    }
}

/// An axis-aligned box (walls, benches, parked cars, the camera box).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// Smallest corner, metres.
    pub min: Vec3,
    /// Largest corner, metres.
    pub max: Vec3,
}

impl Aabb {
    /// The smallest box holding every one of `points` (inverted, `min > max`, when there are
    /// none).
    pub fn around(points: impl IntoIterator<Item = Vec3>) -> Aabb {
        let empty = Aabb { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };
        points.into_iter().fold(empty, |b, p| Aabb { min: b.min.min(p), max: b.max.max(p) })
    }

    /// The smallest box holding both `self` and `other`.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    /// The box grown by `margin` metres on every side.
    pub fn grown(&self, margin: f32) -> Aabb {
        Aabb { min: self.min - Vec3::splat(margin), max: self.max + Vec3::splat(margin) }
    }

    /// Whether the segment from `p` to `q` meets the box (touching counts): the separating
    /// axis test of Ericson, *Real-Time Collision Detection*, 5.3.3, without divisions. Near
    /// the boundary rounding decides (to about `1e-6` of the coordinates), so a broadphase
    /// that must never miss tests a slightly [`Aabb::grown`] box.
    #[inline]
    pub fn intersects_segment(&self, p: Vec3, q: Vec3) -> bool {
        let extent = self.max - self.min;
        // Segment midpoint relative to the box centre, and the segment's half vector.
        let m = (p + q) - (self.min + self.max);
        let d = q - p;
        let ad = d.abs();
        // Doubled coordinates throughout: the box's and segment's axes.
        if m.abs().cmpgt(extent + ad).any() {
            return false;
        }
        // The axes of the segment crossed with the box's edges.
        let cross = m.cross(d).abs();
        let bound = Vec3::new(
            extent.y * ad.z + extent.z * ad.y,
            extent.x * ad.z + extent.z * ad.x,
            extent.x * ad.y + extent.y * ad.x,
        );
        !cross.cmpgt(bound).any()
    }
}

impl RayCast for Aabb {
    fn ray_interval(&self, ray: &Ray) -> Option<(f32, f32)> {
        let x = slab(ray.origin.x, ray.direction.x, self.min.x, self.max.x)?;
        let y = slab(ray.origin.y, ray.direction.y, self.min.y, self.max.y)?;
        let z = slab(ray.origin.z, ray.direction.z, self.min.z, self.max.z)?;
        intersect(intersect(x, y)?, z)
    }

    fn contains_point(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

/// A cylinder with a vertical axis (poles, tree trunks, rocks).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VerticalCylinder {
    /// Centre of the base disc, metres.
    pub base: Vec3,
    /// Height above the base, metres.
    pub height: f32,
    /// Radius, metres.
    pub radius: f32,
}

impl RayCast for VerticalCylinder {
    fn ray_interval(&self, ray: &Ray) -> Option<(f32, f32)> {
        let o = (ray.origin - self.base).truncate();
        let d = ray.direction.truncate();
        let c = o.length_squared() - self.radius * self.radius;
        let a = d.length_squared();
        let disc = if a < PARALLEL_EPS {
            (c <= 0.0).then_some((f32::NEG_INFINITY, f32::INFINITY))?
        } else {
            quadratic_interval(a, o.dot(d), c)?
        };
        let z = slab(ray.origin.z, ray.direction.z, self.base.z, self.base.z + self.height)?;
        intersect(disc, z)
    }

    fn contains_point(&self, p: Vec3) -> bool {
        (p - self.base).truncate().length_squared() <= self.radius * self.radius
            && p.z >= self.base.z
            && p.z <= self.base.z + self.height
    }
}

#[cfg(test)]
mod tests;
