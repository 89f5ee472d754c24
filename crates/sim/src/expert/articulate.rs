//! Opening, closing and turning the moving parts of imported (`articulated`) fixtures, as a
//! pure function of the scene state: the part's joint position and its collision boxes in the
//! world are read every step, and the hand's phase follows from where it is.
//!
//! - Slide parts (drawers), pulled out: the handle (the part's boxes that stick out furthest
//!   along the opening direction) is grasped from the front, the hand turned horizontal and
//!   the fingers closing vertically across the bar, and pulled ([`super::front_grasp`]).
//! - Slide parts pushed in: the closed hand goes down in front of the handle and pushes it.
//! - Hinge parts (stove knob, microwave door): the closed hand pushes the part's point that
//!   lies farthest from the hinge axis along the tangent of the wanted rotation; the contact
//!   point is re-read every step, so the push follows the arc.
//!
//! Pulling a door open (a hinge part far from its axis moved towards the robot) needs a handle
//! grasp and is not implemented ([`is_door`]).

use crate::scene::{FixtureKind, JointType, ThresholdOp, ThresholdSpec};
use crate::world::World;

/// Where a part has to move.
#[derive(Debug, Clone)]
pub struct PartGoal {
    /// Fixture name.
    pub fixture: String,
    /// Joint name of the part.
    pub joint: String,
    /// Joint position to reach (m or rad), a little past the threshold.
    pub q_goal: f32,
    /// +1 when q must increase, -1 when it must decrease.
    pub sign: f32,
    /// Slide (drawer) or hinge.
    pub slide: bool,
    /// Direction (+1 / -1 in q) that opens the part, when the fixture says.
    pub open_sign: Option<f32>,
}

/// Distance from its axis beyond which a hinge part is a door, not a knob (m).
pub const DOOR_RADIUS: f32 = 0.08;

/// Whether `target` (a site or fixture) names a fixture whose moving parts are hinges that
/// reach farther than [`DOOR_RADIUS`] from their axis (from the scene file: part geoms).
pub fn is_door(scene: &crate::scene::SceneFile, target: &str) -> bool {
    let owner = scene
        .sites
        .iter()
        .find(|s| s.name == target)
        .map_or(target, |s| s.owner.as_str());
    scene
        .fixtures
        .iter()
        .filter(|f| f.name == owner)
        .flat_map(|f| f.parts.iter())
        .any(|p| {
            p.kind == JointType::Hinge
                && p.geoms.iter().any(|g| {
                    let d = [g.pos[0] - p.anchor[0], g.pos[1] - p.anchor[1]];
                    d[0].hypot(d[1]) > DOOR_RADIUS
                })
        })
}

fn sign_of(t: &ThresholdSpec) -> f32 {
    match t.op {
        ThresholdOp::Lt => -1.0,
        ThresholdOp::Gt | ThresholdOp::Ge => 1.0,
    }
}

/// The part a unary goal (`open`, `close`, `turn_on`, `turn_off`) on `target` (a site riding on
/// a part, or a fixture) has to move, and how far; `None` when the goal holds for every part
/// or names no articulated part. For a fixture with several parts, the first part whose own
/// threshold fails.
pub fn part_goal(world: &World, predicate: &str, target: &str) -> Option<PartGoal> {
    let spec = &world.scene().spec;
    let (fixture, only) = match spec.sites.iter().find(|s| s.name == target) {
        Some(s) => (s.owner.clone(), s.part.clone()),
        None => (target.to_owned(), None),
    };
    let f = spec.fixtures.iter().find(|f| f.name == fixture)?;
    let FixtureKind::Articulated {
        open,
        close,
        turn_on,
        turn_off,
    } = &f.kind
    else {
        return None;
    };
    let t = match predicate {
        "open" => *open,
        "close" => *close,
        "turn_on" => *turn_on,
        "turn_off" => *turn_off,
        _ => None,
    }?;
    let open_sign = open.map(|t| sign_of(&t)).or(close.map(|t| -sign_of(&t)));
    let sign = sign_of(&t);
    f.parts
        .iter()
        .filter(|p| only.as_ref().is_none_or(|j| j == &p.joint))
        .find_map(|p| {
            let q = *world.part_positions(&fixture, Some(&p.joint)).first()?;
            if t.holds(q) {
                return None;
            }
            let slide = p.kind == JointType::Slide;
            let margin = if slide { 0.012 } else { 0.25 };
            let lo = p.range[0] + 0.002;
            let hi = p.range[1] - 0.002;
            Some(PartGoal {
                fixture: fixture.clone(),
                joint: p.joint.clone(),
                q_goal: (t.value + sign * margin).clamp(lo.min(hi), hi.max(lo)),
                sign,
                slide,
                open_sign,
            })
        })
}

/// A moving part as the hand sees it at this step.
#[derive(Debug, Clone)]
pub struct PartView {
    /// Joint position.
    pub q: f32,
    /// Joint axis (world, unit).
    pub axis: [f32; 3],
    /// A point of the joint axis (world; hinges).
    pub anchor: [f32; 3],
    /// World AABBs of the part's colliders.
    pub boxes: Vec<([f32; 3], [f32; 3])>,
}

/// The part's joint position, axis and collision boxes in the world.
pub fn part_view(world: &World, fixture: &str, joint: &str) -> Option<PartView> {
    let fb = world.fixtures().iter().find(|f| f.name == fixture)?;
    let part = fb.parts.iter().find(|p| p.joint == joint)?;
    let spec = world
        .scene()
        .spec
        .fixtures
        .iter()
        .find(|f| f.name == fixture)?
        .parts
        .iter()
        .find(|p| p.joint == joint)?;
    let q = part.position(world.multibody_joints())?;
    let body = world.bodies().get(part.body)?;
    let pose = body.position();
    let a = pose.rotation * part.axis;
    let an = pose.rotation * rapier3d::prelude::Vector::from(spec.anchor) + pose.translation;
    let boxes = body
        .colliders()
        .iter()
        .filter_map(|c| world.colliders().get(*c))
        .map(|c| {
            let b = c.compute_aabb();
            (
                [b.mins.x, b.mins.y, b.mins.z],
                [b.maxs.x, b.maxs.y, b.maxs.z],
            )
        })
        .collect();
    Some(PartView {
        q,
        axis: [a.x, a.y, a.z],
        anchor: [an.x, an.y, an.z],
        boxes,
    })
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn centre(b: &([f32; 3], [f32; 3])) -> [f32; 3] {
    [
        0.5 * (b.0[0] + b.1[0]),
        0.5 * (b.0[1] + b.1[1]),
        0.5 * (b.0[2] + b.1[2]),
    ]
}

fn horizontal(v: [f32; 3]) -> [f32; 2] {
    let n = v[0].hypot(v[1]).max(1e-6);
    [v[0] / n, v[1] / n]
}

/// Largest projection of a box's corners onto a horizontal direction.
fn max_proj(b: &([f32; 3], [f32; 3]), d: [f32; 2]) -> f32 {
    let x = if d[0] >= 0.0 { b.1[0] } else { b.0[0] };
    let y = if d[1] >= 0.0 { b.1[1] } else { b.0[1] };
    x * d[0] + y * d[1]
}

/// A drawer's handle: centre (world), outward unit direction (horizontal) and depth along it.
#[derive(Debug, Clone, Copy)]
pub struct Handle {
    /// Centre of the handle's boxes.
    pub centre: [f32; 3],
    /// Horizontal direction the drawer opens along.
    pub out: [f32; 2],
    /// Extent of the handle along `out` (m).
    pub depth: f32,
    /// Top of the handle (m).
    pub top: f32,
    /// Bottom of the handle (m).
    pub bottom: f32,
}

/// Pitch of the approach axis towards the cabinet while a drawer is pushed in (rad): the
/// wrist stays that much back from the drawer's front (LIBERO-10 3: pushing the bottom
/// drawer's low handle with the hand vertical, the forearm met the cabinet's top edge with the
/// drawer 5 cm short of closed).
pub const PUSH_PITCH: f32 = 0.5;

/// The downward unit axis `down` turned by `pitch` towards `-out` (into the cabinet whose
/// drawer opens along the horizontal unit `out`).
pub fn pitched(down: [f32; 3], out: [f32; 2], pitch: f32) -> [f32; 3] {
    let (c, s) = (pitch.cos(), pitch.sin());
    let v = [
        c * down[0] - s * out[0],
        c * down[1] - s * out[1],
        c * down[2],
    ];
    let n = dot(v, v).sqrt().max(1e-6);
    v.map(|x| x / n)
}

/// The handle of a slide part: the boxes within 6 mm of the part's outermost point along the
/// opening direction.
pub fn handle(view: &PartView, open_sign: f32) -> Option<Handle> {
    let out = horizontal(view.axis.map(|v| v * open_sign));
    let front = view
        .boxes
        .iter()
        .map(|b| max_proj(b, out))
        .fold(f32::NEG_INFINITY, f32::max);
    let hs: Vec<&([f32; 3], [f32; 3])> = view
        .boxes
        .iter()
        .filter(|b| max_proj(b, out) > front - 0.006)
        .collect();
    if hs.is_empty() {
        return None;
    }
    let (lo, hi) = super::geometry::bounds(hs.iter().flat_map(|b| [b.0, b.1]));
    let c = centre(&(lo, hi));
    let back = [-out[0], -out[1]];
    let depth = max_proj(&(lo, hi), out) + max_proj(&(lo, hi), back);
    Some(Handle {
        centre: c,
        out,
        depth,
        top: hi[2],
        bottom: lo[2],
    })
}

/// The point of a hinge part to push (the box centre farthest from the axis, at the height of
/// the part's upper boxes), the horizontal unit tangent it moves along for the wanted sign, its
/// distance from the axis and the half extent of its box along the tangent.
pub fn push_point(view: &PartView, sign: f32) -> Option<([f32; 3], [f32; 2], f32, f32)> {
    let top = view
        .boxes
        .iter()
        .map(|b| b.1[2])
        .fold(f32::NEG_INFINITY, f32::max);
    let radial = |p: [f32; 3]| {
        let d = [
            p[0] - view.anchor[0],
            p[1] - view.anchor[1],
            p[2] - view.anchor[2],
        ];
        let along = dot(d, view.axis);
        [
            d[0] - along * view.axis[0],
            d[1] - along * view.axis[1],
            d[2] - along * view.axis[2],
        ]
    };
    // Upper boxes only (the knob's fin, not its base disc); every box for tall parts (doors).
    let tall = view
        .boxes
        .iter()
        .map(|b| b.0[2])
        .fold(f32::INFINITY, f32::min)
        < top - 0.06;
    let (p, r, b) = view
        .boxes
        .iter()
        .filter(|b| tall || b.1[2] > top - 0.01)
        .map(|b| {
            let c = centre(b);
            let r = radial(c);
            (c, dot(r, r).sqrt(), b)
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    let rv = radial(p);
    // Tangent of a positive rotation about the axis: axis x radial.
    let a = view.axis;
    let t = [
        a[1] * rv[2] - a[2] * rv[1],
        a[2] * rv[0] - a[0] * rv[2],
        a[0] * rv[1] - a[1] * rv[0],
    ];
    let t = horizontal(t.map(|v| v * sign));
    let z = if tall { p[2] } else { 0.5 * (top + p[2]) };
    let half = 0.5 * (max_proj(b, t) + max_proj(b, [-t[0], -t[1]]));
    Some(([p[0], p[1], z], t, r, half))
}
