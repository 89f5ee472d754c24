//! The hand motions of the skills that move things by contact rather than by carrying them:
//! pushing a drawer in, turning a hinge part (knob, door) by pushing it along its arc, and
//! pushing an object across the table (pulling a drawer out is [`super::front_grasp`]). Each
//! is a pure function of the hand and the part / object at this step (phases derived, never
//! remembered).

use super::articulate::{Handle, PartView, push_point};
use super::pick_place::Phase;
use crate::{Observation, World};

/// The hand at this step.
#[derive(Debug, Clone, Copy)]
pub struct HandState {
    /// Grasp-site position (world).
    pub site: [f32; 3],
    /// Leader finger opening (m).
    pub opening: f32,
    /// Internal gripper command.
    pub command: f32,
    /// The arm has (nearly) stopped.
    pub settled: bool,
    /// The fingers are still moving.
    pub fingers_moving: bool,
    /// Yaw of the closing axis (rad).
    pub closing_yaw: f32,
    /// Finger opening (m, per finger) at command -1.
    pub open_opening: f32,
}

/// What the hand does this step.
#[derive(Debug, Clone, Copy)]
pub struct Command {
    /// Derived phase (reporting).
    pub phase: Phase,
    /// Site goal (world).
    pub goal: [f32; 3],
    /// Gripper action.
    pub gripper: f32,
    /// Yaw error of the closing axis to correct (rad).
    pub yaw_error: f32,
}

fn xy(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn along(a: [f32; 3], b: [f32; 3], d: [f32; 2]) -> f32 {
    (a[0] - b[0]) * d[0] + (a[1] - b[1]) * d[1]
}

/// Yaw error that turns the closing axis across `d` (the fingers side by side, a flat pusher
/// face towards `d`, the palm's narrow side along it).
fn across(hand: &HandState, d: [f32; 2]) -> f32 {
    crate::scripted::wrap((-d[0]).atan2(d[1]) - hand.closing_yaw, std::f32::consts::PI)
}

/// Goes to `low` from above: up to `clear_z` when off its vertical line, across at that height,
/// then down. Returns the goal and whether the hand is on the line (low enough to work).
fn approach(site: [f32; 3], low: [f32; 3], clear_z: f32, line: f32) -> [f32; 3] {
    let e = xy(site, low);
    let high = site[2] >= clear_z - 0.015;
    if e < line || (!high && e < 2.5 * line) {
        // On (or near) the line: correct horizontally, go down.
        let z = if e < line { low[2] } else { site[2] };
        [low[0], low[1], z]
    } else if high {
        [low[0], low[1], clear_z]
    } else {
        [site[0], site[1], clear_z]
    }
}

/// The gripper action that brings the command to the reachable value nearest `target`
/// (the command moves 0.25 per control step), and whether it is there.
pub(crate) fn preshape(command: f32, target: f32) -> (f32, bool) {
    if command < target - 0.13 {
        (1.0, false)
    } else if command > target + 0.13 {
        (-1.0, false)
    } else {
        (0.0, true)
    }
}

/// Pushes a drawer in by its handle with the closed hand.
pub fn push_in(hand: &HandState, h: &Handle) -> Command {
    let site = hand.site;
    let out = h.out;
    let lat = [-out[1], out[0]];
    let off = 0.5 * h.depth + 0.022;
    let pp = [
        h.centre[0] + off * out[0],
        h.centre[1] + off * out[1],
        h.centre[2],
    ];
    let a = along(site, h.centre, out);
    let l = along(site, pp, lat);
    let in_line = a > 0.0 && a < off + 0.04 && l.abs() < 0.015 && (site[2] - pp[2]).abs() < 0.015;
    if in_line {
        let goal = [
            site[0] - 0.05 * out[0] - l * lat[0],
            site[1] - 0.05 * out[1] - l * lat[1],
            pp[2],
        ];
        return Command {
            phase: Phase::Push,
            goal,
            gripper: 1.0,
            yaw_error: across(hand, out),
        };
    }
    let goal = approach(site, pp, h.top + 0.08, 0.01);
    Command {
        phase: Phase::Approach,
        goal,
        gripper: 1.0,
        yaw_error: across(hand, out),
    }
}

/// Turns a hinge part (`sign` = +1 / -1 in its joint coordinate) by pushing its outermost
/// point along the arc with the closed hand.
pub fn turn(hand: &HandState, view: &PartView, sign: f32) -> Option<Command> {
    let site = hand.site;
    let (p, t, _r, half) = push_point(view, sign)?;
    let n = [-t[1], t[0]];
    let off = half + 0.016;
    let pp = [p[0] - off * t[0], p[1] - off * t[1], p[2]];
    let a = along(site, p, t);
    let l = along(site, pp, n);
    let in_line = a < -(half - 0.004)
        && a > -(off + 0.03)
        && l.abs() < 0.012
        && (site[2] - p[2]).abs() < 0.015;
    if in_line {
        return Some(Command {
            phase: Phase::Turn,
            goal: [
                site[0] + 0.04 * t[0] - l * n[0],
                site[1] + 0.04 * t[1] - l * n[1],
                p[2],
            ],
            gripper: 1.0,
            yaw_error: across(hand, t),
        });
    }
    let top = view
        .boxes
        .iter()
        .map(|b| b.1[2])
        .fold(f32::NEG_INFINITY, f32::max);
    Some(Command {
        phase: Phase::Approach,
        goal: approach(site, pp, top + 0.06, 0.008),
        gripper: 1.0,
        yaw_error: across(hand, t),
    })
}

/// Whether an object of world bounds `lo`, `hi` is a dish (a plate: flat, wider than the
/// hand), pushed from inside against its far rim rather than from behind: a plate set against
/// a fixture leaves no room behind it, and its low rim gives the closed hand little to push.
pub fn is_dish(lo: [f32; 3], hi: [f32; 3]) -> bool {
    hi[2] - lo[2] < 0.03 && 0.5 * (hi[0] - lo[0]).min(hi[1] - lo[1]) > 0.05
}

/// Where the closed hand pushes an object with footprint centre `c` towards unit direction
/// `u` (footprint half extent `r` along it) at site height `z`: behind it (`-u`), or for a dish
/// inside it, short of its far rim (`+u`), the finger tips below the rim. Returns the pre-push
/// point and the range of the site's position along `u` (relative to `c`) that counts as in
/// contact.
pub fn object_push_point(
    c: [f32; 3],
    u: [f32; 2],
    r: f32,
    z: f32,
    dish: bool,
) -> ([f32; 3], f32, f32) {
    let (off, lo, hi) = if dish {
        let inner = (r - 0.05).max(0.3 * r);
        (-inner, -0.01, r - 0.01)
    } else {
        let off = r + 0.014;
        (off, -(off + 0.04), -(r - 0.01))
    };
    ([c[0] - off * u[0], c[1] - off * u[1], z], lo, hi)
}

/// Pushes an object (world bounds `lo`, `hi`) until its footprint centre is at `target`,
/// with the closed hand low behind it (inside a dish, against its far rim: [`is_dish`]);
/// `low_z` is the site height that keeps the finger tips off the table.
pub fn push_object(
    hand: &HandState,
    lo: [f32; 3],
    hi: [f32; 3],
    target: [f32; 2],
    low_z: f32,
) -> Command {
    let site = hand.site;
    let c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]];
    let d = [target[0] - c[0], target[1] - c[1]];
    let len = d[0].hypot(d[1]).max(1e-6);
    let u = [d[0] / len, d[1] / len];
    let n = [-u[1], u[0]];
    // Half extent of the footprint along u (exact for discs, between for boxes).
    let r = 0.5 * ((hi[0] - lo[0]) * u[0]).hypot((hi[1] - lo[1]) * u[1]);
    let dish = is_dish(lo, hi);
    // Inside a dish the tips go 3 mm higher (its floor).
    let z = if dish {
        low_z + 0.003
    } else {
        low_z.max(lo[2] + 0.005)
    };
    let (pp, a_lo, a_hi) = object_push_point(c, u, r, z, dish);
    let a = along(site, c, u);
    let l = along(site, c, n);
    let in_line = a > a_lo && a < a_hi && l.abs() < 0.015 && (site[2] - z).abs() < 0.015;
    if in_line {
        let step = (len + 0.01).min(0.04);
        return Command {
            phase: Phase::Push,
            goal: [
                site[0] + step * u[0] - l * n[0],
                site[1] + step * u[1] - l * n[1],
                z,
            ],
            gripper: 1.0,
            yaw_error: across(hand, u),
        };
    }
    Command {
        phase: Phase::Approach,
        goal: approach(site, pp, hi[2] + 0.06, 0.01),
        gripper: 1.0,
        yaw_error: across(hand, u),
    }
}

/// The push skill of the expert: the object towards the centre of a table region.
impl super::GoalExpert {
    pub(super) fn push(
        &mut self,
        world: &World,
        obs: &Observation,
        hand: &HandState,
        object: &str,
        region: &str,
    ) -> Option<Command> {
        let pose = obs.object(object)?;
        let (lo, hi) = self.geometry[object].world_bounds(pose.position, pose.quaternion);
        let r = world
            .scene()
            .spec
            .regions
            .iter()
            .find(|r| r.name == region)?;
        let target = [0.5 * (r.rect[0] + r.rect[2]), 0.5 * (r.rect[1] + r.rect[3])];
        self.last_target = Some([target[0], target[1], lo[2], lo[2]]);
        Some(push_object(
            hand,
            lo,
            hi,
            target,
            lo[2] + self.min_grasp_height,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plates_are_dishes_boxes_are_not() {
        // LIBERO's plate: 15 cm across, 1.7 cm high.
        assert!(is_dish([0.0, 0.0, 0.9], [0.15, 0.15, 0.917]));
        // A 6 cm can, a 4 cm high book lying flat 18 cm long but 4 cm wide.
        assert!(!is_dish([0.0, 0.0, 0.9], [0.06, 0.06, 1.0]));
        assert!(!is_dish([0.0, 0.0, 0.9], [0.18, 0.04, 0.92]));
    }

    #[test]
    fn a_dish_is_pushed_from_inside_against_its_far_rim() {
        let c = [0.0, 0.0, 0.9];
        let u = [0.0, 1.0];
        // Behind an object: 1.4 cm past its half extent, on the -u side.
        let (pp, lo, hi) = object_push_point(c, u, 0.04, 0.92, false);
        assert!((pp[1] + 0.054).abs() < 1e-6 && pp[0].abs() < 1e-6, "{pp:?}");
        assert!(lo < -0.054 && (hi + 0.03).abs() < 1e-6, "{lo} {hi}");
        // Inside a 7.5 cm dish: on the +u side, short of the rim.
        let (pp, lo, hi) = object_push_point(c, u, 0.075, 0.915, true);
        assert!(pp[1] > 0.02 && pp[1] < 0.075 - 0.03, "{pp:?}");
        assert!(lo < pp[1] && pp[1] < hi && hi < 0.075, "{lo} {hi}");
        assert_eq!(pp[2], 0.915);
    }
}
