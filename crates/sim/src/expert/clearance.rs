//! Distance from a point to the nearest fixture collider (cabinet walls, drawer sides, stove),
//! read from the world at this step: where a finger may go down beside a hollow object.

use crate::world::World;
use rapier3d::math::Vector;

/// Distance (m) from `p` to the nearest collider of any fixture, housing or moving part;
/// 0 inside one; `cap` when none is nearer than `cap`.
pub fn fixture_distance(world: &World, p: [f32; 3], cap: f32) -> f32 {
    let mut best = cap;
    let q = Vector::new(p[0], p[1], p[2]);
    for f in world.fixtures() {
        for &h in &f.colliders {
            let Some(c) = world.colliders().get(h) else {
                continue;
            };
            let a = c.compute_aabb();
            // Lower bound from the bounding box: skip colliders that cannot be nearer.
            let dx = (a.mins.x - p[0]).max(p[0] - a.maxs.x).max(0.0);
            let dy = (a.mins.y - p[1]).max(p[1] - a.maxs.y).max(0.0);
            let dz = (a.mins.z - p[2]).max(p[2] - a.maxs.z).max(0.0);
            if (dx * dx + dy * dy + dz * dz).sqrt() >= best {
                continue;
            }
            best = best.min(c.shape().distance_to_point(c.position(), q, true));
        }
    }
    best
}

/// Top (m) of the highest fixture collider whose bounding box overlaps the footprint `lo`,
/// `hi` (expanded by 1 cm) and whose top lies between 3 cm below the object's bottom and
/// 5 cm above its top: the walls of a drawer or compartment the object stands in, or the
/// surface it stands on. `None` when there is none.
pub fn rim_top(world: &World, lo: [f32; 3], hi: [f32; 3]) -> Option<f32> {
    let mut top: Option<f32> = None;
    for f in world.fixtures() {
        for &h in &f.colliders {
            let Some(c) = world.colliders().get(h) else {
                continue;
            };
            let a = c.compute_aabb();
            let overlaps = a.mins.x < hi[0] + 0.01
                && a.maxs.x > lo[0] - 0.01
                && a.mins.y < hi[1] + 0.01
                && a.maxs.y > lo[1] - 0.01;
            if overlaps && a.maxs.z > lo[2] - 0.03 && a.maxs.z < hi[2] + 0.05 {
                top = Some(top.map_or(a.maxs.z, |t: f32| t.max(a.maxs.z)));
            }
        }
    }
    top
}

/// Heights above the site of the hand's points checked against fixtures on a descending way
/// across (m): the palm, the top of the hand and the wrist (link 7).
const HAND_POINTS: [f32; 3] = [0.04, 0.09, 0.14];
/// Distance from a fixture below which a hand point on the way counts as sweeping into it (m).
const HAND_CLEAR: f32 = 0.03;

/// Whether the open hand, moving in a straight line from the site `from` to `to` (down and
/// across), passes within [`HAND_CLEAR`] of a fixture with its palm, its top or its wrist,
/// at 8 points of the way (not the start).
pub fn fixture_on_the_way(world: &World, from: [f32; 3], to: [f32; 3]) -> bool {
    (1..=8).any(|k| {
        let t = k as f32 / 8.0;
        HAND_POINTS.iter().any(|h| {
            let p = [
                from[0] + t * (to[0] - from[0]),
                from[1] + t * (to[1] - from[1]),
                from[2] + t * (to[2] - from[2]) + h,
            ];
            fixture_distance(world, p, 0.1) < HAND_CLEAR
        })
    })
}
