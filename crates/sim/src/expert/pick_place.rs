//! The pick / place-on / place-in skill, as a pure function of the scene state.
//!
//! Phases are re-derived every step (as in [`crate::scripted`]): holding the object -> lift,
//! carry above the destination, lower, release; closing at the grasp point -> keep closing;
//! released over the destination -> open and retreat up; otherwise approach above the grasp
//! point (fingers turned across the object's narrow side), descend, close.

use super::geometry::ObjectGeometry;
use super::reach::{inward, near_base_rim, pass_over};
use crate::obs::Observation;

/// Phases of the skill (derived, never remembered).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Move above the grasp point, gripper open.
    Approach,
    /// Descend onto the grasp point.
    Descend,
    /// Close the gripper.
    Close,
    /// Lift the held object straight up.
    Lift,
    /// Carry it above the destination.
    Carry,
    /// Lower it onto / into the destination.
    Lower,
    /// Open the gripper.
    Release,
    /// Move up and away with the gripper open.
    Retreat,
    /// Pull a grasped drawer handle.
    Pull,
    /// Push a drawer or an object with the closed hand.
    Push,
    /// Push a hinge part (knob, door) along its arc.
    Turn,
    /// The step needs a skill the expert lacks (pulling a door open): hold still.
    Unsupported,
}

/// What the skill needs to know about the destination, in the world at this step.
#[derive(Debug, Clone, Copy)]
pub struct PlaceTarget {
    /// Where the object's footprint centre goes (x, y).
    pub xy: [f32; 2],
    /// Height of the object's bottom at release (m).
    pub release_bottom: f32,
    /// Height of the object's bottom while carried (m).
    pub carry_bottom: f32,
    /// Horizontal tolerance of a release (m).
    pub tolerance: f32,
    /// Set the object down onto a surface (not dropped into a container, not a ball): lowered
    /// until its footprint centre's bottom (not its lowest point: a bowl held by its rim
    /// hangs tilted) touches, so that it is level and at rest when the fingers open.
    pub set_down: bool,
    /// Height of the surface it is set down on (m).
    pub surface: f32,
    /// The site is farther than `far_reach` from the robot base: a carry that got above its
    /// height there (the arm stretched into its singularity lifts the site) goes back down
    /// instead of keeping the height.
    pub stretched: bool,
    /// Robot base (x, y): far from it, carries move inwards as they go (see [`inward`](super::reach::inward)).
    pub base: [f32; 2],
    /// The profile's `expert.far_reach` (m).
    pub far_reach: f32,
}

/// The object as observed at this step.
#[derive(Debug, Clone, Copy)]
pub struct ObjectView {
    /// World bounds.
    pub lo: [f32; 3],
    /// World bounds.
    pub hi: [f32; 3],
    /// The grasp point (world).
    pub grasp: [f32; 3],
    /// Desired closing direction yaw error (rad), 0 for round or hollow objects.
    pub yaw_error: f32,
    /// Horizontal error the open fingers tolerate before one lands on the object (m): the
    /// open finger reach minus the object's half extent along the closing direction.
    pub clearance: f32,
    /// A ball (it rolls: released only once it touches down).
    pub ball: bool,
    /// Grasped by its rim (hollow).
    pub rim: bool,
    /// World position of the bottom of the object's footprint centre (its own frame's
    /// bounding-box bottom centre): below the middle of the object even when it hangs tilted.
    pub base: [f32; 3],
    /// Lowest site height at which the open hand passes over the other objects near its way
    /// from the site to the grasp point ([`pass_over`](super::reach::pass_over)).
    pub pass_z: f32,
}

const CLEARANCE: f32 = 0.08;
/// Height of a set-down object's base above the surface at which it is released (m), and the
/// height at which it is released once the arm has stopped (pressed on the surface).
const SET_DOWN: f32 = 0.004;
const SET_DOWN_SETTLED: f32 = 0.015;
/// Horizontal error to the destination within which an arm that has stopped lowers and sets
/// the object down anyway (m); LIBERO's `on` check allows 3 cm.
const STALLED_PLACE: f32 = 0.02;
/// Distance of the site beyond the profile's `far_reach` from the robot base (m) past which a
/// held object within [`STALLED_PLACE`] of its destination is set down whether or not the arm
/// has stopped: out there the arm is at its elbow-straight limit, no horizontal command moves
/// it, and the stretched OSC rocks the site up and down by about 1 cm, so the arm never counts
/// as settled (LIBERO-Spatial 6 state 25: 1.5 cm off the plate for 130 steps).
const REACH_EDGE: f32 = 0.12;
const TOLERANCE: f32 = 0.006;
const XY_DESCEND: f32 = 0.008;
const XY_REAPPROACH: f32 = 0.02;
const CLOSE_RADIUS: f32 = 0.02;
const SETTLED_REACH: f32 = 0.02;
const HOLD_RADIUS: f32 = 0.035;
const EMPTY_OPENING: f32 = 0.001;
const SETTLED: f32 = 0.05;
/// Horizontal error that counts as over the grasp point once the arm has settled (m).
const XY_SETTLED: f32 = 0.015;
/// Finger speed below which the fingers have stopped (m/s).
const FINGERS_STOPPED: f32 = 0.01;
/// Horizontal distance to the grasp point beyond which a low open hand first goes straight up
/// (m).
const TRAVERSE_XY: f32 = 0.04;
/// Yaw error below which the fingers count as square to the object (rad).
const YAW_ALIGNED: f32 = 0.05;

fn xy(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The hand at this step.
#[derive(Debug, Clone, Copy)]
pub struct Hand {
    /// Grasp-site position (world).
    pub site: [f32; 3],
    /// Horizontal unit direction the fingers close along.
    pub closing_dir: [f32; 2],
    /// Its yaw (rad).
    pub closing_yaw: f32,
    /// Lowest grasp-site height above an object's bottom (m).
    pub min_grasp_height: f32,
    /// How far an open finger is from the site along the closing axis (m).
    pub reach: f32,
    /// How far the finger tips reach past the site along the approach axis (m).
    pub fingertip_reach: f32,
    /// Robot base (x, y) when a hollow object is to be grasped by the rim point nearest the
    /// base (its destination is far out: grasped by its side rim, a bowl set down there puts
    /// the site a rim radius farther out, into the arm's stretched singularity), else `None`.
    pub near_base: Option<[f32; 2]>,
}

/// Depth of the grasp site below the top of a roofed body ([`ObjectGeometry::roofed_top`]):
/// the pads (16 mm, from 11.6 mm behind the site to 4.4 mm past it) stay 1 cm below the
/// roof (m).
const ROOF_DEPTH: f32 = 0.015;
/// Lowest depth of a rim grasp's site below the rim (m): the pads (up to 11.6 mm behind the
/// site) still hold the top 1.2 cm of the wall.
const RIM_PAD_TOP: f32 = 0.008;
/// Height of the finger tips above a ball's equator at its grasp (m).
const BALL_TIPS_ABOVE: f32 = 0.005;
/// How far an open finger reaches from the grasp site along the closing axis (m).
const FINGER_REACH: f32 = 0.04;
/// Clearance below which a finger's landing spot counts as crowded (m).
const CROWDED: f32 = 0.015;

/// The grasp point and yaw error of an object seen at `position`, `quat`; `obstacles` are the
/// world bounds of the other objects, `fixture_free` the distance from a point to the nearest
/// fixture collider.
pub fn view(
    geometry: &ObjectGeometry,
    position: [f32; 3],
    quat: [f32; 4],
    hand: &Hand,
    obstacles: &[([f32; 3], [f32; 3])],
    fixture_free: &dyn Fn([f32; 3]) -> f32,
) -> ObjectView {
    let Hand {
        site,
        closing_dir,
        closing_yaw,
        min_grasp_height,
        reach,
        fingertip_reach,
        near_base,
    } = *hand;
    let (lo, hi) = geometry.world_bounds(position, quat);
    let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let height = hi[2] - lo[2];
    let across = geometry.closing_across(quat);
    let (grasp, yaw_error) = if geometry.hollow {
        // Rim grasp: the point of the rim along the current closing direction, on the side of
        // the gripper; the fingers straddle the wall.
        let c = geometry.rim_centre(position, quat);
        let r = geometry.rim[2] - geometry.wall;
        let side = closing_dir[0] * (site[0] - c[0]) + closing_dir[1] * (site[1] - c[1]);
        let z = (hi[2] - 0.022).max(lo[2] + min_grasp_height);
        // The outer finger must not land on a neighbour or on a fixture (a drawer's side
        // wall): take the gripper's side unless its outer finger is crowded and the other
        // side is freer; if both are crowded, turn the hand to the freest of 8 fixed world
        // directions (fixed, so that the choice does not move while the hand turns).
        let clearance = |dir: [f32; 2], s: f32| {
            let p = [
                c[0] + s * (r + FINGER_REACH) * dir[0],
                c[1] + s * (r + FINGER_REACH) * dir[1],
            ];
            let objects = obstacles
                .iter()
                .filter(|(_, ohi)| ohi[2] > z - 0.03)
                .map(|(olo, ohi)| {
                    let dx = (olo[0] - p[0]).max(p[0] - ohi[0]).max(0.0);
                    let dy = (olo[1] - p[1]).max(p[1] - ohi[1]).max(0.0);
                    dx.hypot(dy)
                })
                .fold(f32::INFINITY, f32::min);
            let perp = [-dir[1], dir[0]];
            let mut fixtures = f32::INFINITY;
            for w in [-0.01, 0.0, 0.01] {
                for dz in [-0.005, 0.01, 0.025] {
                    let q = [p[0] + w * perp[0], p[1] + w * perp[1], z + dz];
                    fixtures = fixtures.min(fixture_free(q));
                }
            }
            objects.min(fixtures)
        };
        let s0 = if side >= 0.0 { 1.0 } else { -1.0 };
        let (c0, c1) = (clearance(closing_dir, s0), clearance(closing_dir, -s0));
        let s = if c0 < CROWDED && c1 > c0 { -s0 } else { s0 };
        let near = near_base
            .map(|b| near_base_rim(c, r, b).1)
            .filter(|d| clearance(*d, -1.0) >= CROWDED);
        let (dir, s, yaw) = if let Some(d) = near {
            let turn = crate::scripted::wrap(d[1].atan2(d[0]) - closing_yaw, std::f32::consts::PI);
            (d, -1.0, turn)
        } else if c0.max(c1) >= CROWDED {
            (closing_dir, s, 0.0)
        } else {
            let mut best = (closing_dir, s, 0.0, c0.max(c1));
            for k in 0..8 {
                let a = k as f32 * std::f32::consts::FRAC_PI_8;
                let d = [a.cos(), a.sin()];
                let turn = crate::scripted::wrap(a - closing_yaw, std::f32::consts::PI);
                for sk in [1.0, -1.0] {
                    let ck = clearance(d, sk);
                    if ck > best.3 + 0.005 {
                        best = (d, sk, turn, ck);
                    }
                }
            }
            (best.0, best.1, best.2)
        };
        // The rim point seen along the closing direction, at its own height (a tilted bowl's
        // low side is lower than its bounds' top; level: `c + s r dir` at `z`).
        let p = geometry.rim_point(position, quat, [s * dir[0], s * dir[1]], geometry.wall);
        let z = (p[2] - 0.022).max(lo[2] + min_grasp_height);
        // The palm, 20 cm along the closing axis, must not sit on a fixture's walls around
        // the object (a bowl in an open drawer): the grasp rises, the pads on the wall's top.
        let max_rise = (p[2] - RIM_PAD_TOP - z).max(0.0);
        let z = z + super::palm::fixture_rise([p[0], p[1], z], dir, max_rise, fixture_free);
        ([p[0], p[1], z], yaw)
    } else {
        let depth = if geometry.ball {
            // Tips just above the equator: descending fingers never pass the widest part,
            // where a ball nearly as wide as the open hand is touched and rolls away.
            0.5 * height - fingertip_reach - BALL_TIPS_ABOVE
        } else {
            (0.5 * height).min(0.02)
        };
        let low = lo[2] + min_grasp_height.min(0.6 * height);
        let z = geometry
            .roofed_top(position, quat)
            .map_or(hi[2] - depth, |t| (hi[2] - depth).min(t - ROOF_DEPTH))
            .max(low);
        // Across the narrow side, or across the pair of faces of a square box nearest the
        // current closing direction, never across its corners.
        let yaw = across.map_or(0.0, |a| {
            crate::scripted::wrap(a.dir[1].atan2(a.dir[0]) - closing_yaw, a.period)
        });
        // A box's grasp moves along its long side when the palm above it would sit on a
        // taller neighbour ([`palm`](super::palm)).
        let shift = across.filter(|_| !geometry.ball).map_or(0.0, |a| {
            let perp = [-a.dir[1], a.dir[0]];
            let (lo_p, hi_p) =
                geometry
                    .points
                    .iter()
                    .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
                        let r = super::geometry::rotate(quat, *p);
                        let v = r[0] * perp[0] + r[1] * perp[1];
                        (l.min(v), h.max(v))
                    });
            super::palm::long_side_shift([c[0], c[1], z], a.dir, 0.5 * (hi_p - lo_p), obstacles)
        });
        let perp = across.map_or([0.0, 0.0], |a| [-a.dir[1], a.dir[0]]);
        ([c[0] + shift * perp[0], c[1] + shift * perp[1], z], yaw)
    };
    // Half extent along the closing direction once aligned: across the narrow side for boxes,
    // the footprint for round objects, the wall for hollow ones.
    let half = if geometry.hollow {
        geometry.wall
    } else {
        match across {
            Some(a) => 0.5 * a.width,
            None => 0.25 * ((hi[0] - lo[0]) + (hi[1] - lo[1])),
        }
    };
    ObjectView {
        lo,
        hi,
        grasp,
        yaw_error,
        clearance: reach - 0.003 - half,
        ball: geometry.ball,
        rim: geometry.hollow,
        base: geometry.base(position, quat),
        pass_z: pass_over(
            [site[0], site[1]],
            [grasp[0], grasp[1]],
            obstacles,
            fingertip_reach,
        ),
    }
}

/// The phase, the site goal and the gripper command for this step.
/// `finger_speed` is the fingers' largest joint speed (m/s).
pub fn decide(
    obs: &Observation,
    finger_speed: f32,
    o: &ObjectView,
    t: &PlaceTarget,
) -> (Phase, [f32; 3], f32) {
    let site = obs.grasp_site_position;
    let opening = obs.finger_positions.first().copied().unwrap_or(0.0).abs();
    let settled = obs
        .joint_velocities
        .iter()
        .fold(0.0f32, |m, v| m.max(v.abs()))
        < SETTLED;
    let centre = [
        0.5 * (o.lo[0] + o.hi[0]),
        0.5 * (o.lo[1] + o.hi[1]),
        o.lo[2],
    ];
    let dest = [t.xy[0], t.xy[1], t.release_bottom];
    let off_xy = xy(centre, dest);
    let to_grasp = dist(o.grasp, site);
    let closed = obs.gripper_command >= 0.999;
    let moving = finger_speed > FINGERS_STOPPED;
    let held = closed && !moving && opening > EMPTY_OPENING && to_grasp < HOLD_RADIUS;
    // Where the site goes so that the object's footprint centre lands on the destination.
    let shift = |bottom: f32| {
        [
            site[0] + t.xy[0] - centre[0],
            site[1] + t.xy[1] - centre[1],
            site[2] + bottom - o.lo[2],
        ]
    };
    if held {
        let carry = shift(t.carry_bottom);
        let low = o.lo[2] < t.carry_bottom - 0.02;
        let above = o.lo[2] - t.release_bottom;
        let base_above = o.base[2] - t.surface;
        let down = if o.ball {
            above < 0.004
        } else if t.set_down {
            base_above < SET_DOWN || (settled && base_above < SET_DOWN_SETTLED)
        } else {
            above < 0.01 || (settled && above < 0.03)
        };
        // An arm stopped short of the destination (the edge of its workspace): set the object
        // down where it is if that is close enough.
        let edge = (site[0] - t.base[0]).hypot(site[1] - t.base[1]) > t.far_reach + REACH_EDGE;
        let stalled = (settled || edge) && off_xy < STALLED_PLACE;
        if down && (off_xy < t.tolerance || (t.set_down && stalled)) {
            (Phase::Release, site, -1.0)
        } else if off_xy < 0.01 || (off_xy < 0.03 && low) || stalled {
            let goal = if t.set_down {
                let mut g = shift(t.release_bottom);
                g[2] = site[2] + t.release_bottom - o.base[2];
                g
            } else {
                shift(t.release_bottom)
            };
            (Phase::Lower, goal, 1.0)
        } else if low {
            (Phase::Lift, [site[0], site[1], carry[2]], 1.0)
        } else {
            // Already above the carry height (picked from a cabinet top): keep the height
            // until over the destination.
            let z = if o.lo[2] > t.carry_bottom && !t.stretched {
                site[2]
            } else {
                carry[2]
            };
            let [x, y] = inward(
                [carry[0], carry[1]],
                [site[0], site[1]],
                t.base,
                t.far_reach,
            );
            (Phase::Carry, [x, y, z], 1.0)
        }
    } else {
        let placed = off_xy < t.tolerance.max(0.03) && o.lo[2] < t.release_bottom + 0.03;
        let closing = obs.gripper_command > -0.99 && !placed;
        let up = [site[0], site[1], site[2].max(o.hi[2] + CLEARANCE)];
        if closing && (!closed || moving) && to_grasp < CLOSE_RADIUS {
            (Phase::Close, o.grasp, 1.0)
        } else if placed && obs.gripper_command > -0.99 {
            (Phase::Release, site, -1.0)
        } else if placed {
            (Phase::Retreat, up, -1.0)
        } else if closing {
            (Phase::Release, site, -1.0)
        } else {
            let err_xy = xy(o.grasp, site);
            let above = [
                o.grasp[0],
                o.grasp[1],
                (o.grasp[2] + CLEARANCE).max(o.pass_z),
            ];
            // With no integral term the soft OSC settles a little short: once the arm has
            // stopped, "close enough" counts.
            let aligned = o.yaw_error.abs() < YAW_ALIGNED || (settled && o.yaw_error.abs() < 0.15);
            // Descend only while a finger cannot land on the object: tight objects (cans
            // nearly as wide as the open hand) need the site within their clearance.
            let descend_xy = (o.clearance - 0.002).clamp(0.002, XY_DESCEND);
            let settled_xy = (o.clearance - 0.001).clamp(0.003, XY_SETTLED);
            let over = err_xy < descend_xy || (settled && err_xy < settled_xy);
            // Low beside the object and off by more than the clearance: a finger would push it
            // (no xy correction works while it touches), so go back up first.
            let low = site[2] < o.hi[2] + 0.01;
            let pushing = low && err_xy > (o.clearance + 0.002).max(0.006);
            // A rim grasp at the reach edge, stopped short: the open fingers straddle the wall
            // within the rim's clearance (LIBERO-Spatial 6, bowls 0.80 m out: the site stalls
            // 1.3 cm short with the palm on the rim and no command moves it).
            let edge = (site[0] - t.base[0]).hypot(site[1] - t.base[1]) > t.far_reach + REACH_EDGE;
            let close_xy = if o.rim && edge {
                settled_xy
            } else {
                XY_DESCEND
            };
            if to_grasp < TOLERANCE || (settled && to_grasp < SETTLED_REACH && err_xy < close_xy) {
                (Phase::Close, o.grasp, 1.0)
            } else if over && aligned {
                (Phase::Descend, o.grasp, -1.0)
            } else if err_xy > XY_REAPPROACH || site[2] >= above[2] - 0.01 || pushing {
                // Low and far off (just released something, or the previous skill ended
                // low): straight up first, not across through what it just placed.
                let goal = if err_xy > TRAVERSE_XY && site[2] < above[2] - 0.03 {
                    [site[0], site[1], above[2]]
                } else {
                    above
                };
                (Phase::Approach, goal, -1.0)
            } else {
                // Lining up at this height, never below the grasp (a descent that overshot
                // drags the fingers over the table and the neighbours, and no xy correction
                // works while they touch).
                (
                    Phase::Approach,
                    [o.grasp[0], o.grasp[1], site[2].max(o.grasp[2])],
                    -1.0,
                )
            }
        }
    }
}

#[cfg(test)]
mod tests;
