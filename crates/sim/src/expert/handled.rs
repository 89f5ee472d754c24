//! Wide objects with a side handle (LIBERO's frying pan): a round body far wider than the open
//! hand, with a long thin bar sticking out of it.
//!
//! Held by the handle, the pan's weight (20 cm out) turns it about the closing axis against
//! the pads' torsional friction only; held by its wall like a bowl's rim, the weight pulls
//! (nearly) along the closing axis and the pads hold it. So the grasp is the body's rim, at
//! one of three fixed points in the pan's frame (opposite the handle, or beside it either
//! way), the fingers across the wall: with the hand open, the point facing the robot base;
//! once closing, the wall point nearest the site in the pan's frame (the held grasp stays
//! the same while the pan tilts in the fingers). The place aims the
//! body's centre (the object's origin, which LIBERO's predicates test), not the centre of
//! the bounds, which the handle moves 8 cm out. All functions of the poses at this step.

use super::geometry::{RIM_SLICE, bounds, geom_points, rotate};
use super::pick_place::{Hand, ObjectView};
use crate::scene::{GeomKind, ObjectSpec, ShapeSpec};

/// A handle is a box at least this long (half length, m) ...
const HANDLE_HALF_LENGTH: f32 = 0.04;
/// ... and at most this wide and thick (half sizes, m) ...
const HANDLE_HALF_WIDTH: f32 = 0.02;
/// ... lying within this slope of horizontal (its axis' vertical component), along the
/// direction of its centre from the object's origin.
const HANDLE_SLOPE: f32 = 0.5;
/// The body is wider than this in every direction (m): the open hand cannot close across it.
const WIDE: f32 = 0.1;
/// Depth of the grasp site below the rim (m), as for a bowl.
const RIM_DEPTH: f32 = 0.022;
/// Depths of the site below the rim at which the pads hold the wall (m): a held pan's grasp
/// point is the wall point nearest the site within them.
const HELD_DEPTH: [f32; 2] = [RIM_DEPTH, 0.035];
/// Inset of the grasp point from the rim's outer radius (m): the middle of the wall.
const WALL: f32 = 0.008;

/// The pan's body and handle in its own frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Handled {
    /// The rim: centre (x, y), outer radius, height (object frame).
    pub rim: [f32; 4],
    /// Bottom of the body (object frame, m).
    pub bottom: f32,
    /// Horizontal unit direction from the body's centre towards the handle (object frame).
    pub handle: [f32; 2],
}

impl Handled {
    /// The body and handle of an object that has one, `None` for any other object.
    pub fn of(o: &ObjectSpec) -> Option<Self> {
        if !matches!(o.shape, ShapeSpec::Compound {}) {
            return None;
        }
        // The handle: the longest box lying (nearly) horizontal, long and thin.
        let (bar, _) = o
            .geoms
            .iter()
            .filter(|g| g.kind == GeomKind::Box && g.size.len() >= 3)
            .filter_map(|g| {
                let q = [g.quat[1], g.quat[2], g.quat[3], g.quat[0]];
                let (i, len) = (0..3)
                    .map(|i| (i, g.size[i]))
                    .max_by(|a, b| a.1.total_cmp(&b.1))?;
                let others = (0..3)
                    .filter(|&j| j != i)
                    .all(|j| g.size[j] <= HANDLE_HALF_WIDTH);
                let mut e = [0.0; 3];
                e[i] = 1.0;
                let a = rotate(q, e);
                // Pointing away from the body: along its own position's direction.
                let (d, ah) = (g.pos[0].hypot(g.pos[1]), a[0].hypot(a[1]));
                let radial = (a[0] * g.pos[0] + a[1] * g.pos[1]).abs() > 0.9 * d * ah;
                (len >= HANDLE_HALF_LENGTH && others && a[2].abs() < HANDLE_SLOPE && radial)
                    .then_some((g, len))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        let d = bar.pos[0].hypot(bar.pos[1]);
        if d < 1e-3 {
            return None;
        }
        let h = [bar.pos[0] / d, bar.pos[1] / d];
        // The body: round about the origin, its radius its extent opposite the handle; its
        // geoms are those centred within that radius (+1 cm).
        let all: Vec<[f32; 3]> = o.geoms.iter().flat_map(geom_points).collect();
        let r_body = all
            .iter()
            .map(|p| -(p[0] * h[0] + p[1] * h[1]))
            .fold(0.0f32, f32::max);
        let body: Vec<[f32; 3]> = o
            .geoms
            .iter()
            .filter(|g| g.pos[0].hypot(g.pos[1]) <= r_body + 0.01)
            .flat_map(geom_points)
            .collect();
        let (lo, hi) = bounds(body.iter().copied());
        if (hi[0] - lo[0]).min(hi[1] - lo[1]) < WIDE || d < r_body {
            return None;
        }
        let (tlo, thi) = bounds(body.iter().copied().filter(|p| p[2] >= hi[2] - RIM_SLICE));
        Some(Self {
            rim: [
                0.5 * (tlo[0] + thi[0]),
                0.5 * (tlo[1] + thi[1]),
                0.25 * ((thi[0] - tlo[0]) + (thi[1] - tlo[1])),
                hi[2],
            ],
            bottom: lo[2],
            handle: h,
        })
    }

    /// The three rim directions the pan may be held at (object frame): opposite the handle
    /// and beside it on either side.
    fn sides(&self) -> [[f32; 2]; 3] {
        let [x, y] = self.handle;
        [[-x, -y], [-y, x], [y, -x]]
    }

    /// World point of the wall (at its middle, `depth` below the rim) along `side` (object
    /// frame).
    fn rim_point(
        &self,
        position: [f32; 3],
        quat: [f32; 4],
        side: [f32; 2],
        depth: f32,
    ) -> [f32; 3] {
        let r = self.rim[2] - WALL;
        let local = [
            self.rim[0] + r * side[0],
            self.rim[1] + r * side[1],
            self.rim[3] - depth,
        ];
        let w = rotate(quat, local);
        [w[0] + position[0], w[1] + position[1], w[2] + position[2]]
    }

    /// Replaces a view's grasp (a rim point, the fingers across the wall), footprint (the
    /// body's bounds in x and y: the place aims the body's centre) and base (the body's
    /// bottom centre). `closing`: the gripper command is closing (keep the nearest rim
    /// point); `base`: the robot base (its x and y count).
    pub fn adjust(
        &self,
        view: &mut ObjectView,
        (position, quat): ([f32; 3], [f32; 4]),
        hand: &Hand,
        closing: bool,
        base: [f32; 3],
    ) {
        let world_dir = |s: [f32; 2]| {
            let w = rotate(quat, [s[0], s[1], 0.0]);
            let n = w[0].hypot(w[1]).max(1e-6);
            [w[0] / n, w[1] / n]
        };
        let c = {
            let w = rotate(quat, [self.rim[0], self.rim[1], self.rim[3]]);
            [w[0] + position[0], w[1] + position[1]]
        };
        let to_base = {
            let (dx, dy) = (base[0] - c[0], base[1] - c[1]);
            let n = dx.hypot(dy).max(1e-6);
            [dx / n, dy / n]
        };
        // Holding (or closing on) the wall: the wall point nearest the site, in the pan's
        // frame, at the site's own depth within the band the pads hold (a pan swinging
        // tilted in the fingers keeps its grasp point at the pads).
        let [x, y, z, w] = quat;
        let rel = [
            hand.site[0] - position[0],
            hand.site[1] - position[1],
            hand.site[2] - position[2],
        ];
        let l = rotate([-x, -y, -z, w], rel);
        let (side, depth) = if closing {
            let (dx, dy) = (l[0] - self.rim[0], l[1] - self.rim[1]);
            let n = dx.hypot(dy).max(1e-6);
            let depth = (self.rim[3] - l[2]).clamp(HELD_DEPTH[0], HELD_DEPTH[1]);
            ([dx / n, dy / n], depth)
        } else {
            let score = |s: [f32; 2]| {
                let d = world_dir(s);
                d[0] * to_base[0] + d[1] * to_base[1]
            };
            let side = self
                .sides()
                .into_iter()
                .max_by(|a, b| score(*a).total_cmp(&score(*b)))
                .unwrap_or([-self.handle[0], -self.handle[1]]);
            (side, RIM_DEPTH)
        };
        let p = self.rim_point(position, quat, side, depth);
        let d = world_dir(side);
        let z = p[2].max(view.lo[2] + hand.min_grasp_height);
        view.grasp = [p[0], p[1], z];
        view.yaw_error =
            crate::scripted::wrap(d[1].atan2(d[0]) - hand.closing_yaw, std::f32::consts::PI);
        view.clearance = hand.reach - 0.003 - WALL;
        let r = self.rim[2];
        let corners = [[-r, -r], [-r, r], [r, -r], [r, r]].map(|[dx, dy]| {
            let w = rotate(quat, [self.rim[0] + dx, self.rim[1] + dy, self.bottom]);
            [w[0] + position[0], w[1] + position[1], w[2] + position[2]]
        });
        let (blo, bhi) = bounds(corners.into_iter());
        let (cx, cy) = (0.5 * (blo[0] + bhi[0]), 0.5 * (blo[1] + bhi[1]));
        let half = [0.5 * (bhi[0] - blo[0]), 0.5 * (bhi[1] - blo[1])];
        view.lo[0] = cx - half[0];
        view.lo[1] = cy - half[1];
        view.hi[0] = cx + half[0];
        view.hi[1] = cy + half[1];
        let b = rotate(quat, [self.rim[0], self.rim[1], self.bottom]);
        view.base = [b[0] + position[0], b[1] + position[1], b[2] + position[2]];
    }
}
