//! Making room under a drawer before it is opened: an object that is to go into a drawer and
//! stands under the drawer's open footprint (LIBERO-Goal 3: the open top drawer overhangs the
//! bowl's corner) is first moved out from under it, while the drawer is still closed.
//!
//! Once the drawer is open, every rim grasp of a bowl under its overhang puts the 20 cm palm
//! onto the drawer's walls on the way down, and a grasped bowl lifted there meets the drawer's
//! bottom. With the drawer closed the bowl is free: it is picked, set down at the nearest spot
//! whose footprint keeps [`CLEAR`] from the open drawer's (and [`OBJECT_GAP`] from the other
//! objects), the drawer is opened, and the bowl is picked again and put in.
//!
//! All of it is a function of the poses at this step: the open footprint is the drawer's
//! colliders now, moved along its joint axis to the opening goal's joint position; the spot is
//! the smallest move of the object's footprint (16 fixed directions, 5 mm steps) that clears
//! it; the step's goal ([`holds`]) is "not under the open footprint, and the hand away".

use super::articulate::{part_goal, part_view};
use super::geometry::ObjectGeometry;
use crate::obs::Observation;
use crate::scene::{JointType, PredicateSpec, SceneFile};
use crate::world::World;
use std::collections::BTreeMap;

/// The expert's own predicate of a make-room step: `clear_of(object, site)`.
pub const PREDICATE: &str = "clear_of";
/// Smallest horizontal separation (along x or y) of the object's footprint from the open
/// drawer's for the object to count as clear (m): a rim grasp's palm, closing along the
/// separating axis' normal, spans 3.2 cm across the rim point.
pub const CLEAR: f32 = 0.035;
/// How much farther than [`CLEAR`] the object is set down (m), so that it stays clear when it
/// settles a little back.
const AIM: f32 = 0.012;
/// Gap the moved object keeps from the other objects' footprints (m): room for a finger.
pub const OBJECT_GAP: f32 = 0.03;
/// Largest move (m).
const MAX_MOVE: f32 = 0.2;
/// How far towards its front an object put into a drawer is aimed from the compartment's
/// centre (m; at most to 2 cm inside the compartment's front edge).
pub const FRONT_SHIFT: f32 = 0.03;
/// The hand counts as away from the set-down object once the site is this far above its top
/// or outside its footprint grown by it (m).
const HAND_AWAY: f32 = 0.05;

/// Whether `site` is a drawer compartment: it rides on a slide part.
pub fn is_drawer_site(scene: &SceneFile, site: &str) -> bool {
    let Some(s) = scene.sites.iter().find(|s| s.name == site) else {
        return false;
    };
    let Some(joint) = &s.part else {
        return false;
    };
    scene
        .fixtures
        .iter()
        .filter(|f| f.name == s.owner)
        .flat_map(|f| f.parts.iter())
        .any(|p| &p.joint == joint && p.kind == JointType::Slide)
}

/// The world bounds of the drawer `site` rides on, moved to its opening goal; `None` when the
/// drawer is open already (or the site names no drawer).
pub fn open_footprint(world: &World, site: &str) -> Option<([f32; 3], [f32; 3])> {
    let pg = part_goal(world, "open", site)?;
    let view = part_view(world, &pg.fixture, &pg.joint)?;
    let d = pg.q_goal - view.q;
    let shift = view.axis.map(|a| a * d);
    let pts = view.boxes.iter().flat_map(|(lo, hi)| {
        [
            [lo[0] + shift[0], lo[1] + shift[1], lo[2] + shift[2]],
            [hi[0] + shift[0], hi[1] + shift[1], hi[2] + shift[2]],
        ]
    });
    let (lo, hi) = super::geometry::bounds(pts);
    (lo[0].is_finite()).then_some((lo, hi))
}

/// Separation of two footprints along the axis that separates them most (m, negative when
/// they overlap in both x and y).
fn separation(a: ([f32; 3], [f32; 3]), b: ([f32; 3], [f32; 3])) -> f32 {
    let dx = (b.0[0] - a.1[0]).max(a.0[0] - b.1[0]);
    let dy = (b.0[1] - a.1[1]).max(a.0[1] - b.1[1]);
    dx.max(dy)
}

/// Euclidean gap of two footprints (m, 0 when they overlap).
fn gap(a: ([f32; 3], [f32; 3]), b: ([f32; 3], [f32; 3])) -> f32 {
    let dx = (b.0[0] - a.1[0]).max(a.0[0] - b.1[0]).max(0.0);
    let dy = (b.0[1] - a.1[1]).max(a.0[1] - b.1[1]).max(0.0);
    dx.hypot(dy)
}

/// Whether an object with world bounds `obj` stands under the open drawer `open`: its top below
/// the drawer's bottom and its footprint within [`CLEAR`] of the drawer's.
pub fn under(obj: ([f32; 3], [f32; 3]), open: ([f32; 3], [f32; 3])) -> bool {
    obj.1[2] < open.0[2] && separation(obj, open) < CLEAR
}

/// Where the footprint centre of an object with bounds `obj` goes: the smallest move of its
/// footprint (16 directions, 5 mm steps, at most [`MAX_MOVE`]) that puts it [`CLEAR`] +
/// [`AIM`] from the open drawer's footprint, [`OBJECT_GAP`] from every footprint in `others`
/// and within `reach` of `base` (x, y), preferring the largest gap to the others when none
/// keeps [`OBJECT_GAP`]; the centre itself when it is clear already.
pub fn spot(
    obj: ([f32; 3], [f32; 3]),
    open: ([f32; 3], [f32; 3]),
    others: &[([f32; 3], [f32; 3])],
    base: [f32; 2],
    reach: f32,
) -> [f32; 2] {
    let c = [0.5 * (obj.0[0] + obj.1[0]), 0.5 * (obj.0[1] + obj.1[1])];
    let moved = |d: [f32; 2]| {
        (
            [obj.0[0] + d[0], obj.0[1] + d[1], obj.0[2]],
            [obj.1[0] + d[0], obj.1[1] + d[1], obj.1[2]],
        )
    };
    // (move length, gap to the others, centre)
    let mut best: Option<(f32, f32, [f32; 2])> = None;
    for k in 0..16 {
        let a = k as f32 * std::f32::consts::PI / 8.0;
        let u = [a.cos(), a.sin()];
        let Some(t) = (0..=(MAX_MOVE / 0.005) as usize)
            .map(|i| i as f32 * 0.005)
            .find(|t| separation(moved([t * u[0], t * u[1]]), open) >= CLEAR + AIM)
        else {
            continue;
        };
        let d = [t * u[0], t * u[1]];
        let p = [c[0] + d[0], c[1] + d[1]];
        if (p[0] - base[0]).hypot(p[1] - base[1]) > reach {
            continue;
        }
        let b = moved(d);
        let g = others
            .iter()
            .map(|o| gap(b, *o))
            .fold(f32::INFINITY, f32::min);
        let better = match best {
            None => true,
            Some((bt, bg, _)) => {
                let ok = g >= OBJECT_GAP;
                let bok = bg >= OBJECT_GAP;
                (ok && !bok) || (ok == bok && if ok { t < bt } else { g > bg })
            }
        };
        if better {
            best = Some((t, g, p));
        }
    }
    best.map_or(c, |b| b.2)
}

/// Whether the make-room goal `clear_of(object, site)` holds: the drawer is open already, the
/// object is too tall to stand under it or stands above its bottom, or it does not stand
/// under its open footprint and, if it is just clear of it (where this step sets it down),
/// the hand is away from it (above its top by [`HAND_AWAY`] or outside its footprint grown
/// by that much).
pub fn holds(
    world: &World,
    obs: &Observation,
    geometry: &BTreeMap<String, ObjectGeometry>,
    goal: &PredicateSpec,
) -> bool {
    let (Some(object), Some(site)) = (goal.args.first(), goal.args.get(1)) else {
        return true;
    };
    let Some(open) = open_footprint(world, site) else {
        return true;
    };
    let (Some(pose), Some(g)) = (obs.object(object), geometry.get(object)) else {
        return true;
    };
    let (lo, hi) = g.world_bounds(pose.position, pose.quaternion);
    // An object too tall to stand under the drawer, or above its bottom (in it, on the
    // cabinet), is none of this step's business.
    let table = world.scene().spec.table.top_height;
    if hi[2] - lo[2] >= open.0[2] - table || lo[2] >= open.0[2] {
        return true;
    }
    if under((lo, hi), open) {
        return false;
    }
    // Clear: only one standing just clear of the drawer (where this step sets it down, or
    // held on the way there) waits for the hand to leave it.
    if separation((lo, hi), open) > CLEAR + AIM + 0.03 {
        return true;
    }
    let s = obs.grasp_site_position;
    let near = s[0] > lo[0] - HAND_AWAY
        && s[0] < hi[0] + HAND_AWAY
        && s[1] > lo[1] - HAND_AWAY
        && s[1] < hi[1] + HAND_AWAY
        && s[2] < hi[2] + HAND_AWAY;
    !near
}

/// The horizontal unit direction the drawer `site` rides on opens along; `None` when the
/// site is no drawer.
pub fn drawer_out(world: &World, site: &str) -> Option<[f32; 2]> {
    if !is_drawer_site(&world.scene().spec, site) {
        return None;
    }
    let pg = part_goal(world, "open", site).or_else(|| part_goal(world, "close", site))?;
    let view = part_view(world, &pg.fixture, &pg.joint)?;
    let s = pg.open_sign?;
    let out = [view.axis[0] * s, view.axis[1] * s];
    let n = out[0].hypot(out[1]);
    (n > 1e-3).then(|| [out[0] / n, out[1] / n])
}

/// For a hollow object going into the drawer `site` (destination), a point whose direction
/// from the object `c` (x, y) is across the drawer's opening direction, on the side of the
/// robot `base`: the rim grasp nearest it closes parallel to the drawer's front, so that the
/// 20 cm palm lies along the front and not into the cabinet above a lower drawer (LIBERO-10
/// 3: closing along the opening direction, the palm's far end meets the closed middle
/// drawer's front while the bowl is carried over the open bottom one). `None` when the site
/// is no drawer.
pub fn across_drawer(world: &World, site: &str, c: [f32; 2], base: [f32; 2]) -> Option<[f32; 2]> {
    let out = drawer_out(world, site)?;
    let lat = [-out[1], out[0]];
    let toward = lat[0] * (base[0] - c[0]) + lat[1] * (base[1] - c[1]);
    let k = if toward >= 0.0 { 10.0 } else { -10.0 };
    Some([c[0] + k * lat[0], c[1] + k * lat[1]])
}

#[cfg(test)]
mod tests {
    use super::*;

    // LIBERO-Goal 3, state 0 (rounded): the bowl's footprint and the open top drawer's.
    const BOWL: ([f32; 3], [f32; 3]) = ([-0.15, -0.055, 0.9], [-0.01, 0.085, 0.955]);
    const DRAWER: ([f32; 3], [f32; 3]) = ([-0.07, -0.24, 1.056], [0.15, 0.0, 1.15]);

    #[test]
    fn a_bowl_under_the_open_drawer_moves_out_by_the_shortest_clear_way() {
        assert!(under(BOWL, DRAWER));
        let p = spot(BOWL, DRAWER, &[], [-0.66, 0.0], 0.62);
        let moved = (
            [p[0] - 0.07, p[1] - 0.07, 0.9],
            [p[0] + 0.07, p[1] + 0.07, 0.955],
        );
        assert!(!under(moved, DRAWER), "{p:?}");
        assert!(separation(moved, DRAWER) < CLEAR + AIM + 0.006, "{p:?}");
        // Out along +y (5.5 cm of overlap in y + 4.7 cm), not past the drawer's side (-x).
        assert!(p[1] > 0.09 && (p[0] + 0.08).abs() < 0.03, "{p:?}");
        // A neighbour there: another way.
        let cheese = ([-0.11, 0.12, 0.9], [-0.05, 0.2, 0.95]);
        let q = spot(BOWL, DRAWER, &[cheese], [-0.66, 0.0], 0.62);
        let moved = (
            [q[0] - 0.07, q[1] - 0.07, 0.9],
            [q[0] + 0.07, q[1] + 0.07, 0.955],
        );
        assert!(gap(moved, cheese) >= OBJECT_GAP, "{q:?}");
        assert!(!under(moved, DRAWER), "{q:?}");
        // Already clear, or standing higher than the drawer's bottom (in it): stays.
        let far = ([-0.3, 0.1, 0.9], [-0.16, 0.24, 0.955]);
        assert!(!under(far, DRAWER));
        let p = spot(far, DRAWER, &[], [-0.66, 0.0], 0.62);
        assert!(
            (p[0] + 0.23).abs() < 1e-5 && (p[1] - 0.17).abs() < 1e-5,
            "{p:?}"
        );
        let inside = ([0.0, -0.2, 1.06], [0.14, -0.06, 1.11]);
        assert!(!under(inside, DRAWER));
    }
}
