//! Pulling a drawer open by a front grasp of its handle bar: the hand turns so that its
//! approach axis points horizontally (pitched down a little) at the drawer front and its
//! fingers close vertically across the bar's narrow side (its top and bottom faces), then
//! pulls along the opening direction.
//!
//! A top-down grasp does not fit LIBERO's cabinets: the inner finger would have to go into the
//! 1.6 cm between the bar and the drawer front (the Panda finger is 1.4 cm thick at its tip,
//! 2.6 cm at its base), and above a lower drawer's bar sits the bar of the drawer above.
//! From the front, the fingers pinch the bar's top and bottom faces; nothing enters the gap.
//!
//! A pure function of the state at this step: the wanted orientation follows from the handle's
//! opening direction (and the current closing axis, for its sign), the phase from where the
//! site is relative to the bar, the orientation error and the gripper. Rotation is smooth
//! feedback toward the wanted frame ([`orientation_error`], the OSC's own error form).

use super::articulate::Handle;
use super::contact_skills::{Command, HandState};
use super::pick_place::Phase;

/// A site frame as its three world columns.
pub type Frame = [[f32; 3]; 3];

/// Downward pitch of the approach axis (rad): the palm's lower end stays higher above the
/// table (the palm is 20 cm long along the closing axis, now vertical).
pub const PITCH: f32 = 0.17;
/// Distance in front of the bar of the point the hand lines up at before going in (m).
pub const STANDOFF: f32 = 0.10;
/// Orientation error (|0.5 sum c_i x c*_i|, about the sine of the angle) below which the hand
/// goes in.
const ALIGNED: f32 = 0.08;
/// Line-up tolerance across and along the height of the bar (m).
const LINE: f32 = 0.006;
/// Clearance of each finger above / below the bar when pre-shaped (m).
const FINGER_CLEARANCE: f32 = 0.012;
/// How far the site goes past the bar's front face: its centre (m, along `-out`).
const INSET: f32 = 0.0;
/// Pull step ahead of the site (m).
const PULL_STEP: f32 = 0.06;

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// World rotation (axis times about the sine of the angle) that turns frame `current` onto
/// `desired`: `0.5 sum_i c_i x c*_i`, the orientation error of robosuite's OSC.
pub fn orientation_error(current: &Frame, desired: &Frame) -> [f32; 3] {
    let mut e = [0.0; 3];
    for i in 0..3 {
        let c = cross(current[i], desired[i]);
        for k in 0..3 {
            e[k] += 0.5 * c[k];
        }
    }
    e
}

/// The wanted site frame for a front grasp of a handle that opens along the horizontal unit
/// `out`: the approach column (`approach = (index, sign)`) points at the drawer front, pitched
/// down by [`PITCH`]; the closing column (`closing` index) lies in the vertical plane of `out`,
/// perpendicular to the approach, with the sign nearest the current closing column (ties go
/// to "up"); the third column completes a right-handed frame.
pub fn front_frame(
    out: [f32; 2],
    approach: (usize, f32),
    closing: usize,
    current: &Frame,
) -> Frame {
    let (c, s) = (PITCH.cos(), PITCH.sin());
    let a = [-out[0] * c, -out[1] * c, -s];
    let up = [-out[0] * s, -out[1] * s, c];
    let sign = if dot(current[closing], up) >= -0.05 {
        1.0
    } else {
        -1.0
    };
    let x = up.map(|v| v * sign);
    let mut f = [[0.0; 3]; 3];
    f[approach.0] = a.map(|v| v * approach.1);
    f[closing] = x;
    let k = 3 - approach.0 - closing;
    // Right-handed: c_k = c_i x c_j for (i, j, k) cyclic.
    f[k] = if (approach.0 + 1) % 3 == closing {
        cross(f[approach.0], f[closing])
    } else {
        cross(f[closing], f[approach.0])
    };
    f
}

fn along(a: [f32; 3], b: [f32; 3], d: [f32; 2]) -> f32 {
    (a[0] - b[0]) * d[0] + (a[1] - b[1]) * d[1]
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The site's grasp point on a handle: the bar's centre at mid height.
pub fn grasp_point(h: &Handle) -> [f32; 3] {
    [
        h.centre[0] - INSET * h.out[0],
        h.centre[1] - INSET * h.out[1],
        0.5 * (h.top + h.bottom),
    ]
}

/// Pulls a drawer out by a front grasp of its handle `h`; `turn` is the size of the
/// orientation error to the front frame (the rotation action is the caller's). Phases:
/// holding the bar -> pull; at the grasp point or closing there -> close; lined up in front
/// of the bar, turned and pre-shaped -> go in ([`Phase::Descend`]); otherwise approach the
/// stand-off point in front of the bar (at the current height, not lower than the bar's,
/// until above it).
pub fn pull(hand: &HandState, h: &Handle, turn: f32) -> Command {
    let site = hand.site;
    let out = h.out;
    let lat = [-out[1], out[0]];
    let g = grasp_point(h);
    let a = along(site, g, out);
    let l = along(site, g, lat);
    let dz = site[2] - g[2];
    let to_g = dist(site, g);
    // Smallest reachable opening (command -1 + 0.25 k) clearing the bar's half height.
    let need = 0.5 * (h.top - h.bottom) + FINGER_CLEARANCE;
    let k = ((1.0 - need / hand.open_opening) * 8.0)
        .floor()
        .clamp(0.0, 8.0);
    let c_target = -1.0 + 0.25 * k;
    let closed = hand.command >= 0.999;
    let holding = closed && !hand.fingers_moving && hand.opening > 0.002 && to_g < 0.03;
    if holding {
        let d = a + PULL_STEP;
        return Command {
            phase: Phase::Pull,
            goal: [g[0] + d * out[0], g[1] + d * out[1], g[2]],
            gripper: 1.0,
            yaw_error: 0.0,
        };
    }
    let closing = hand.command > c_target + 0.13;
    let at = to_g < 0.005 || (hand.settled && to_g < 0.012 && l.abs() < LINE && dz.abs() < LINE);
    if (closing && to_g < 0.02) || at {
        return Command {
            phase: Phase::Close,
            goal: g,
            gripper: 1.0,
            yaw_error: 0.0,
        };
    }
    let (gripper, shaped) = super::contact_skills::preshape(hand.command, c_target);
    let aligned = turn < ALIGNED || (hand.settled && turn < 2.0 * ALIGNED);
    let in_line = a > -0.01 && a < STANDOFF + 0.03 && l.abs() < LINE && dz.abs() < LINE;
    if in_line && aligned && shaped {
        return Command {
            phase: Phase::Descend,
            goal: g,
            gripper,
            yaw_error: 0.0,
        };
    }
    let pre = [g[0] + STANDOFF * out[0], g[1] + STANDOFF * out[1], g[2]];
    let off = (site[0] - pre[0]).hypot(site[1] - pre[1]);
    let goal = if off > 0.03 {
        [pre[0], pre[1], site[2].max(pre[2])]
    } else {
        pre
    };
    Command {
        phase: Phase::Approach,
        goal,
        gripper,
        yaw_error: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hand(site: [f32; 3], command: f32, opening: f32) -> HandState {
        HandState {
            site,
            opening,
            command,
            settled: false,
            fingers_moving: false,
            closing_yaw: 0.0,
            open_opening: 0.04,
        }
    }

    // LIBERO's wooden cabinet, middle drawer (goal scenes): the bar opens along +y.
    const BAR: Handle = Handle {
        centre: [0.042, -0.1324, 1.0154],
        out: [0.0, 1.0],
        depth: 0.0154,
        top: 1.0236,
        bottom: 1.0072,
    };

    #[test]
    fn the_front_frame_points_at_the_drawer_and_closes_vertically() {
        let down: Frame = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        let f = front_frame([0.0, 1.0], (2, 1.0), 0, &down);
        // Approach (z) towards -y, pitched down; closing (x) nearly vertical; right-handed.
        assert!(f[2][1] < -0.95 && f[2][2] < 0.0 && f[2][2] > -0.2, "{f:?}");
        assert!(f[0][2] > 0.95, "{f:?}");
        let y = cross(f[2], f[0]);
        for k in 0..3 {
            assert!((y[k] - f[1][k]).abs() < 1e-5, "{f:?}");
        }
        assert!(dot(f[0], f[2]).abs() < 1e-6);
        // The error vanishes at the frame and turns the hand towards it from above.
        let e = orientation_error(&f, &f);
        assert!(e.iter().all(|v| v.abs() < 1e-6));
        let e = orientation_error(&down, &f);
        // Turning the downward approach axis towards -y is a rotation about -x.
        assert!(e[0] < -0.3, "{e:?}");
    }

    #[test]
    fn the_pull_lines_up_goes_in_closes_and_pulls_along_out() {
        let g = grasp_point(&BAR);
        // Far above the table: to the stand-off point at the current height, pre-shaping.
        let c = pull(&hand([-0.2, 0.0, 1.2], -1.0, 0.04), &BAR, 1.0);
        assert_eq!(c.phase, Phase::Approach);
        assert!(
            (c.goal[1] - (g[1] + STANDOFF)).abs() < 1e-5 && c.goal[2] == 1.2,
            "{c:?}"
        );
        assert_eq!(c.gripper, 1.0, "pre-shapes towards a half-open hand");
        // Lined up in front, turned and pre-shaped (command -0.25: 2.5 cm a finger): goes in.
        let front = [g[0], g[1] + 0.08, g[2]];
        let c = pull(&hand(front, -0.25, 0.025), &BAR, 0.02);
        assert_eq!(c.phase, Phase::Descend);
        assert_eq!(c.goal, g);
        // Not turned yet: waits at the stand-off point.
        let c = pull(&hand(front, -0.25, 0.025), &BAR, 0.5);
        assert_eq!(c.phase, Phase::Approach);
        // At the bar: closes; holding it: pulls along +y at the bar's height.
        let c = pull(&hand(g, -0.25, 0.025), &BAR, 0.02);
        assert_eq!((c.phase, c.gripper), (Phase::Close, 1.0));
        let c = pull(&hand(g, 1.0, 0.008), &BAR, 0.02);
        assert_eq!(c.phase, Phase::Pull);
        assert!(
            c.goal[1] > g[1] + 0.05 && (c.goal[2] - g[2]).abs() < 1e-6,
            "{c:?}"
        );
    }
}
