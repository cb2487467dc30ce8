//! Everyone's body as an occluder of sight lines: capsules and the boxes around them, built
//! once per instant and shared by every camera.

use activepose_geometry::{AABB8_LANES, Aabb, Aabb8, Capsule};
use glam::Vec3;

use crate::body::CAPSULE_COUNT;
use crate::crowd::{HumanId, Person};

/// Boxes are grown by this, metres, so that rounding in the box test never rejects a sight
/// line that the exact capsule test would call blocked (both round at about `1e-6` m).
const BOX_MARGIN_M: f32 = 1e-3;

/// Extra growth of the shadow test's region, metres: far above the rounding of either box
/// test (about `1e-6` m), so the shadow never drops a body the per-joint test would meet.
const SHADOW_MARGIN_M: f32 = 1e-2;

/// Lane groups holding one body's capsule boxes.
const CAPSULE_GROUPS: usize = CAPSULE_COUNT.div_ceil(AABB8_LANES);

/// The bodies of a crowd at one instant, for sight-line tests from any camera.
#[derive(Debug, Clone)]
pub struct Occluders {
    bodies: Vec<Body>,
    /// Each body's box (the union of its capsule boxes), [`AABB8_LANES`] bodies per group:
    /// body `i` is lane `i % AABB8_LANES` of group `i / AABB8_LANES`.
    bounds: Vec<Aabb8>,
}

/// One person's capsules and their boxes.
#[derive(Debug, Clone)]
struct Body {
    id: HumanId,
    /// Centre of the body's box, metres (which of several occluders is nearest a camera).
    centre: Vec3,
    capsules: [Capsule; CAPSULE_COUNT],
    /// The capsules' boxes grown by [`BOX_MARGIN_M`], capsule `k` in lane
    /// `k % AABB8_LANES` of group `k / AABB8_LANES`.
    boxes: [Aabb8; CAPSULE_GROUPS],
}

impl Occluders {
    /// The bodies of `people` as they stand now.
    pub fn new(people: &[Person]) -> Self {
        let mut bounds = Vec::with_capacity(people.len());
        let bodies = people
            .iter()
            .map(|person| {
                let capsules = person.pose.capsules(&person.shape);
                let boxes = capsules.map(|c| c.bounding_box().grown(BOX_MARGIN_M));
                let union = boxes[1..].iter().fold(boxes[0], |u, b| u.union(b));
                bounds.push(union);
                Body {
                    id: person.id,
                    centre: 0.5 * (union.min + union.max),
                    capsules,
                    boxes: std::array::from_fn(|g| Aabb8::new(&boxes[g * AABB8_LANES..])),
                }
            })
            .collect();
        Self { bodies, bounds: bounds.chunks(AABB8_LANES).map(Aabb8::new).collect() }
    }

    /// Whether the segment from `from` to `to` passes through the body of anyone but `except`:
    /// exactly [`Capsule::intersects_segment`] on each capsule, the boxes only skipping
    /// capsules that the segment cannot meet. (Detection asks [`Occluders::blocked_among`],
    /// which gives the same answer with fewer tests.)
    #[inline]
    pub fn blocked_except(&self, except: HumanId, from: Vec3, to: Vec3) -> bool {
        self.bounds.iter().enumerate().any(|(group, bounds)| {
            let bodies = &self.bodies[group * AABB8_LANES..];
            bits(bounds.segment_hits(from, to)).any(|lane| {
                let body = &bodies[lane];
                body.id != except && body.hides(from, to)
            })
        })
    }

    /// Per lane group, the bodies other than `except` that a sight line from `from` to any
    /// point of the box `region` could pass through, into `masks` (one bit per body, as in
    /// [`Occluders::blocked_among`]). A superset: every body that
    /// [`Occluders::blocked_except`] would test for such a sight line is in it.
    pub fn shadow_masks(&self, except: HumanId, from: Vec3, region: &Aabb, masks: &mut Vec<u32>) {
        let centre = 0.5 * (region.min + region.max);
        // The region's half size, with room for rounding in both tests.
        let half = 0.5 * (region.max - region.min) + Vec3::splat(SHADOW_MARGIN_M);
        masks.clear();
        masks.extend(self.bounds.iter().enumerate().map(|(group, bounds)| {
            let mut mask = bounds.segment_hits_grown(from, centre, half);
            let bodies = &self.bodies[group * AABB8_LANES..];
            for lane in bits(mask) {
                if bodies[lane].id == except {
                    mask &= !(1 << lane);
                }
            }
            mask
        }));
    }

    /// [`Occluders::blocked_except`] for a sight line into the region of `masks` (from
    /// [`Occluders::shadow_masks`] with the same `from`): the same answer, testing only the
    /// bodies in the masks.
    #[inline]
    pub fn blocked_among(&self, masks: &[u32], from: Vec3, to: Vec3) -> bool {
        self.bounds.iter().zip(masks).enumerate().any(|(group, (bounds, &mask))| {
            mask != 0 && {
                let bodies = &self.bodies[group * AABB8_LANES..];
                bits(bounds.segment_hits(from, to) & mask).any(|lane| bodies[lane].hides(from, to))
            }
        })
    }

    /// The body in the way of a sight line that [`Occluders::blocked_among`] calls blocked,
    /// as its index in the people the occluders were built from; when several are, the one
    /// whose centre is nearest `from` (the camera sees that one in front). `None` when the
    /// sight line is clear. (Slower than `blocked_among`, which stops at the first.)
    pub fn occluder_among(&self, masks: &[u32], from: Vec3, to: Vec3) -> Option<usize> {
        let mut nearest: Option<(f32, usize)> = None;
        for (group, (bounds, &mask)) in self.bounds.iter().zip(masks).enumerate() {
            if mask == 0 {
                continue;
            }
            for lane in bits(bounds.segment_hits(from, to) & mask) {
                let index = group * AABB8_LANES + lane;
                let body = &self.bodies[index];
                if body.hides(from, to) {
                    let distance = body.centre.distance_squared(from);
                    if nearest.is_none_or(|(best, _)| distance < best) {
                        nearest = Some((distance, index));
                    }
                }
            }
        }
        nearest.map(|(_, index)| index)
    }
}

impl Body {
    #[inline]
    fn hides(&self, from: Vec3, to: Vec3) -> bool {
        self.boxes.iter().enumerate().any(|(group, boxes)| {
            bits(boxes.segment_hits(from, to))
                .any(|lane| self.capsules[group * AABB8_LANES + lane].intersects_segment(from, to))
        })
    }
}

/// The indices of the set bits of `mask`, lowest first.
#[inline]
fn bits(mut mask: u32) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (mask != 0).then(|| {
            let k = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            k
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::{Crowd, CrowdConfig};
    use crate::scene::Scene;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The shadow masks drop no body: from viewpoints all around and inside a crowd, every
    /// sight line to every joint gets the same answer as testing everyone.
    #[test]
    fn shadow_masks_change_no_sight_line() {
        let scene = Scene::builtin("blank").unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut blocked, mut lines) = (0, 0);
        let mut masks = Vec::new();
        for seed in 0..10 {
            let mut crowd = Crowd::new(&scene, 7, &CrowdConfig::default(), seed).unwrap();
            for _ in 0..10 {
                crowd.step(&scene, 0.2);
            }
            let people = crowd.people();
            let occluders = Occluders::new(people);
            for _ in 0..20 {
                let from = Vec3::new(
                    rng.random_range(-6.0..6.0),
                    rng.random_range(-6.0..6.0),
                    rng.random_range(0.2..4.0),
                );
                for person in people {
                    let joints = person.pose.joints;
                    occluders.shadow_masks(person.id, from, &Aabb::around(joints), &mut masks);
                    for joint in joints {
                        let expected = occluders.blocked_except(person.id, from, joint);
                        assert_eq!(occluders.blocked_among(&masks, from, joint), expected);
                        let occluder = occluders.occluder_among(&masks, from, joint);
                        assert_eq!(occluder.is_some(), expected);
                        if let Some(k) = occluder {
                            // The body named is someone else's, and it is in the way.
                            assert_ne!(people[k].id, person.id);
                            let alone = Occluders::new(std::slice::from_ref(&people[k]));
                            assert!(alone.blocked_except(person.id, from, joint));
                            // No other body in the way is nearer the viewpoint.
                            let distance = |i: usize| occluders.bodies[i].centre.distance(from);
                            for (i, other) in people.iter().enumerate() {
                                let hides = other.id != person.id
                                    && Occluders::new(std::slice::from_ref(other))
                                        .blocked_except(person.id, from, joint);
                                assert!(!hides || distance(i) >= distance(k));
                            }
                        }
                        blocked += usize::from(expected);
                        lines += 1;
                    }
                }
            }
        }
        // The crowd hides a fair share of the sight lines, so both answers were exercised.
        assert!(blocked * 20 > lines && blocked * 2 < lines, "{blocked} of {lines}");
    }
}
