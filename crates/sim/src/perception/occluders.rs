//! Everyone's body as an occluder of sight lines: capsules and the boxes around them, built
//! once per instant and shared by every camera.

use activepose_geometry::{AABB8_LANES, Aabb8, Capsule};
use glam::Vec3;

use crate::body::CAPSULE_COUNT;
use crate::crowd::{HumanId, Person};

/// Boxes are grown by this, metres, so that rounding in the box test never rejects a sight
/// line that the exact capsule test would call blocked (both round at about `1e-6` m).
const BOX_MARGIN_M: f32 = 1e-3;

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
                bounds.push(boxes[1..].iter().fold(boxes[0], |u, b| u.union(b)));
                Body {
                    id: person.id,
                    capsules,
                    boxes: std::array::from_fn(|g| Aabb8::new(&boxes[g * AABB8_LANES..])),
                }
            })
            .collect();
        Self {
            bodies,
            bounds: bounds.chunks(AABB8_LANES).map(Aabb8::new).collect(),
        }
    }

    /// Whether the segment from `from` to `to` passes through the body of anyone but `except`:
    /// exactly [`Capsule::intersects_segment`] on each capsule, the boxes only skipping
    /// capsules that the segment cannot meet.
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
