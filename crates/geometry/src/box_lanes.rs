//! Eight axis-aligned boxes side by side in SIMD lanes, to test one segment against all of
//! them at once (the broadphase of sight-line occlusion).

use glam::Vec3;
use wide::f32x8;

use crate::Aabb;

/// Number of boxes in one [`Aabb8`].
pub const LANES: usize = 8;

/// Centre coordinate of unused lanes, metres: so far away that no segment of finite,
/// reasonable coordinates reaches them.
const UNUSED_CENTRE_M: f32 = 1e30;

/// Up to [`LANES`] boxes, stored as doubled centres and extents per axis.
#[derive(Debug, Clone, Copy)]
pub struct Aabb8 {
    /// `min + max` per axis, metres.
    centre2: [f32x8; 3],
    /// `max - min` per axis, metres.
    extent2: [f32x8; 3],
    /// Bits of the lanes that hold a box.
    used: u32,
}

impl Aabb8 {
    /// The first [`LANES`] of `boxes` (more are ignored); lanes beyond them hold none.
    pub fn new(boxes: &[Aabb]) -> Self {
        let mut centre2 = [[UNUSED_CENTRE_M; LANES]; 3];
        let mut extent2 = [[0.0; LANES]; 3];
        for (k, b) in boxes.iter().take(LANES).enumerate() {
            for axis in 0..3 {
                centre2[axis][k] = b.min[axis] + b.max[axis];
                extent2[axis][k] = b.max[axis] - b.min[axis];
            }
        }
        Self {
            centre2: centre2.map(f32x8::new),
            extent2: extent2.map(f32x8::new),
            used: (1u32 << boxes.len().min(LANES)) - 1,
        }
    }

    /// Which boxes, each grown by `half` metres on both sides of every axis, the segment
    /// from `p` to `q` meets (bit `k` for box `k`): the same test as
    /// [`Aabb8::segment_hits`] on the grown boxes.
    ///
    /// A segment from `p` to any point of the box `c +- half` lies within `half` of the
    /// segment from `p` to `c`, so this finds every box that a sight line from `p` into that
    /// region could meet.
    #[inline]
    pub fn segment_hits_grown(&self, p: Vec3, q: Vec3, half: Vec3) -> u32 {
        let grow = |k: usize, h: f32| self.extent2[k] + f32x8::splat(2.0 * h);
        let grown = Self {
            centre2: self.centre2,
            extent2: [grow(0, half.x), grow(1, half.y), grow(2, half.z)],
            used: self.used,
        };
        grown.segment_hits(p, q)
    }

    /// Bit `k` set where the segment from `p` to `q` meets box `k`: lane by lane exactly
    /// [`Aabb::intersects_segment`] (the same operations in the same order).
    #[inline]
    pub fn segment_hits(&self, p: Vec3, q: Vec3) -> u32 {
        let [cx, cy, cz] = self.centre2;
        let [ex, ey, ez] = self.extent2;
        let s = p + q;
        let d = q - p;
        let ad = d.abs();
        let (dx, dy, dz) = (f32x8::splat(d.x), f32x8::splat(d.y), f32x8::splat(d.z));
        let (adx, ady, adz) = (f32x8::splat(ad.x), f32x8::splat(ad.y), f32x8::splat(ad.z));
        let mx = f32x8::splat(s.x) - cx;
        let my = f32x8::splat(s.y) - cy;
        let mz = f32x8::splat(s.z) - cz;
        let separated = mx.abs().simd_gt(ex + adx)
            | my.abs().simd_gt(ey + ady)
            | mz.abs().simd_gt(ez + adz)
            | (my * dz - dy * mz).abs().simd_gt(ey * adz + ez * ady)
            | (mz * dx - dz * mx).abs().simd_gt(ex * adz + ez * adx)
            | (mx * dy - dx * my).abs().simd_gt(ex * ady + ey * adx);
        !separated.to_bitmask() & self.used
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn vec3() -> impl Strategy<Value = Vec3> {
        prop::array::uniform3(-3.0f32..3.0).prop_map(Vec3::from)
    }

    fn aabb() -> impl Strategy<Value = Aabb> {
        (vec3(), prop::array::uniform3(0.0f32..1.5))
            .prop_map(|(c, h)| Aabb { min: c - Vec3::from(h), max: c + Vec3::from(h) })
    }

    proptest! {
        #[test]
        fn lanes_match_the_scalar_test(
            boxes in prop::collection::vec(aabb(), 0..=LANES),
            p in vec3(),
            q in vec3(),
        ) {
            let hits = Aabb8::new(&boxes).segment_hits(p, q);
            for k in 0..LANES {
                let expected = boxes.get(k).is_some_and(|b| b.intersects_segment(p, q));
                prop_assert_eq!(hits >> k & 1 == 1, expected, "box {}", k);
            }
        }
    }
}
