//! Geometry the goal-driven expert reads from a scene: an object's collision geometry as a
//! cloud of extreme points in its own frame, its world bounding box at a pose, whether it is
//! hollow (a bowl: grasp the rim) and the narrow horizontal side the fingers close across.

use crate::scene::{GeomKind, GeomSpec, ObjectSpec, ShapeSpec};

/// Rotates `v` by the unit quaternion `q = [x, y, z, w]`.
pub fn rotate(q: [f32; 4], v: [f32; 3]) -> [f32; 3] {
    let [x, y, z, w] = q;
    // t = 2 q_v × v; v' = v + w t + q_v × t
    let t = [
        2.0 * (y * v[2] - z * v[1]),
        2.0 * (z * v[0] - x * v[2]),
        2.0 * (x * v[1] - y * v[0]),
    ];
    [
        v[0] + w * t[0] + (y * t[2] - z * t[1]),
        v[1] + w * t[1] + (z * t[0] - x * t[2]),
        v[2] + w * t[2] + (x * t[1] - y * t[0]),
    ]
}

fn wxyz_to_xyzw(q: [f32; 4]) -> [f32; 4] {
    [q[1], q[2], q[3], q[0]]
}

/// Extreme points of one primitive in its owner's frame.
pub(super) fn geom_points(g: &GeomSpec) -> Vec<[f32; 3]> {
    let s = |i: usize| g.size.get(i).copied().unwrap_or(0.0);
    let local: Vec<[f32; 3]> = match g.kind {
        GeomKind::Box => {
            let (a, b, c) = (s(0), s(1), s(2));
            let mut v = Vec::with_capacity(8);
            for sx in [-a, a] {
                for sy in [-b, b] {
                    for sz in [-c, c] {
                        v.push([sx, sy, sz]);
                    }
                }
            }
            v
        }
        GeomKind::Sphere => {
            let r = s(0);
            vec![
                [r, 0.0, 0.0],
                [-r, 0.0, 0.0],
                [0.0, r, 0.0],
                [0.0, -r, 0.0],
                [0.0, 0.0, r],
                [0.0, 0.0, -r],
            ]
        }
        GeomKind::Cylinder | GeomKind::Capsule => {
            let r = s(0);
            let h = s(1) + if g.kind == GeomKind::Capsule { r } else { 0.0 };
            let mut v = Vec::with_capacity(16);
            for k in 0..8 {
                let a = k as f32 * std::f32::consts::FRAC_PI_4;
                for z in [-h, h] {
                    v.push([r * a.cos(), r * a.sin(), z]);
                }
            }
            v
        }
        GeomKind::Hull => g.points.clone(),
    };
    let q = wxyz_to_xyzw(g.quat);
    local
        .into_iter()
        .map(|p| {
            let r = rotate(q, p);
            [r[0] + g.pos[0], r[1] + g.pos[1], r[2] + g.pos[2]]
        })
        .collect()
}

/// Largest height of a roof over a boxed body, as a share of the body's height
/// ([`ObjectGeometry::roofed_top`]).
const ROOF_HEIGHT: f32 = 0.3;
/// Depth below an object's top of the points that make its rim (m).
pub const RIM_SLICE: f32 = 0.008;

/// An object's shape as the expert sees it.
#[derive(Debug, Clone)]
pub struct ObjectGeometry {
    /// Extreme points in the object frame.
    pub points: Vec<[f32; 3]>,
    /// Whether the object is open at the top around its centre (bowls, baskets): grasped by
    /// its rim, and things are dropped into it.
    pub hollow: bool,
    /// Wall thickness estimate for hollow objects (m).
    pub wall: f32,
    /// The rim of a hollow object in its frame: centre (x, y) and radius of the bounds of its
    /// points within [`RIM_SLICE`] of its top, which leaves out a mug's handle (lower than
    /// the rim) that moves the whole footprint's centre 2 cm off the cup's axis.
    pub rim: [f32; 3],
    /// A ball: grasped at its equator, where it is widest.
    pub ball: bool,
    /// A single box primitive: its faces are flat, so the fingers are squared to them even
    /// when its footprint is square.
    pub boxy: bool,
    /// The points of a boxed compound's largest box (its body: a carton under its gable
    /// roof), empty otherwise; see [`roofed_top`](Self::roofed_top).
    pub core: Vec<[f32; 3]>,
}

impl ObjectGeometry {
    /// Geometry of a scene object (compounds from their geoms, primitives from their shape).
    pub fn of(o: &ObjectSpec) -> Self {
        let geoms: Vec<GeomSpec> = match &o.shape {
            ShapeSpec::Compound {} => o.geoms.clone(),
            ShapeSpec::Box { size } => vec![GeomSpec {
                kind: GeomKind::Box,
                pos: [0.0, 0.0, 0.5 * size[2]],
                quat: [1.0, 0.0, 0.0, 0.0],
                size: vec![0.5 * size[0], 0.5 * size[1], 0.5 * size[2]],
                points: Vec::new(),
            }],
            ShapeSpec::Cylinder { radius, height } => vec![GeomSpec {
                kind: GeomKind::Cylinder,
                pos: [0.0, 0.0, 0.5 * height],
                quat: [1.0, 0.0, 0.0, 0.0],
                size: vec![*radius, 0.5 * height],
                points: Vec::new(),
            }],
            ShapeSpec::Sphere { radius } => vec![GeomSpec {
                kind: GeomKind::Sphere,
                pos: [0.0, 0.0, *radius],
                quat: [1.0, 0.0, 0.0, 0.0],
                size: vec![*radius],
                points: Vec::new(),
            }],
            ShapeSpec::Bowl {
                radius,
                height,
                wall,
                ..
            } => {
                return Self {
                    points: ring_points(*radius, *height),
                    hollow: true,
                    wall: *wall,
                    rim: [0.0, 0.0, *radius],
                    ball: false,
                    boxy: false,
                    core: Vec::new(),
                };
            }
        };
        let per_geom: Vec<Vec<[f32; 3]>> = geoms.iter().map(geom_points).collect();
        let points: Vec<[f32; 3]> = per_geom.iter().flatten().copied().collect();
        let (lo, hi) = bounds(points.iter().copied());
        let height = hi[2] - lo[2];
        let half_w = 0.5 * (hi[0] - lo[0]).min(hi[1] - lo[1]);
        let (tlo, thi) = bounds(points.iter().copied().filter(|p| p[2] >= hi[2] - RIM_SLICE));
        let (cx, cy) = (0.5 * (tlo[0] + thi[0]), 0.5 * (tlo[1] + thi[1]));
        let rim = [cx, cy, 0.25 * ((thi[0] - tlo[0]) + (thi[1] - tlo[1]))];
        // Hollow: nothing covers a small disc around the rim's centre in the upper half, and
        // there is more than one geom (a single primitive is solid); up to 1.5 times as tall as
        // wide (a mug: 11 cm tall, 8.5 cm across).
        let r_probe = 0.3 * half_w.min(0.5 * (thi[0] - tlo[0]).min(thi[1] - tlo[1]));
        let covers_centre = per_geom.iter().any(|pts| {
            let (glo, ghi) = bounds(pts.iter().copied());
            ghi[2] > lo[2] + 0.5 * height
                && glo[0] < cx + r_probe
                && ghi[0] > cx - r_probe
                && glo[1] < cy + r_probe
                && ghi[1] > cy - r_probe
        });
        let hollow = geoms.len() > 3 && !covers_centre && height < 3.0 * half_w;
        let ball = geoms.len() == 1 && geoms[0].kind == GeomKind::Sphere;
        let boxy = geoms.len() == 1 && geoms[0].kind == GeomKind::Box;
        let volume = |g: &GeomSpec| g.size.iter().take(3).product::<f32>();
        let core = if geoms.len() > 1 && !hollow && geoms.iter().all(|g| g.kind == GeomKind::Box) {
            geoms
                .iter()
                .zip(&per_geom)
                .max_by(|a, b| volume(a.0).total_cmp(&volume(b.0)))
                .map(|(_, p)| p.clone())
                .unwrap_or_default()
        } else {
            Vec::new()
        };
        Self {
            points,
            hollow,
            wall: 0.008,
            rim,
            ball,
            boxy,
            core,
        }
    }

    /// World bounding box `(min, max)` of the object at `position`, `quat` (`[x, y, z, w]`).
    pub fn world_bounds(&self, position: [f32; 3], quat: [f32; 4]) -> ([f32; 3], [f32; 3]) {
        bounds(self.points.iter().map(|&p| {
            let r = rotate(quat, p);
            [r[0] + position[0], r[1] + position[1], r[2] + position[2]]
        }))
    }

    /// World height of the top of a boxed compound's body ([`core`](Self::core)) at
    /// `position`, `quat` when the parts above it cover it like a roof (their horizontal
    /// extent, in one direction, at least 80 % of the body's narrow side, and at most 30 % of
    /// its height tall: a carton's gable), not a bottle's neck and cap; `None` otherwise. Fingers closing on a roof's slopes squeeze the
    /// object out of the grasp; they close on the body below it.
    pub fn roofed_top(&self, position: [f32; 3], quat: [f32; 4]) -> Option<f32> {
        if self.core.is_empty() {
            return None;
        }
        let world = |p: &[f32; 3]| {
            let r = rotate(quat, *p);
            [r[0] + position[0], r[1] + position[1], r[2] + position[2]]
        };
        let (clo, chi) = bounds(self.core.iter().map(world));
        let (ulo, uhi) = bounds(
            self.points
                .iter()
                .map(world)
                .filter(|p| p[2] > chi[2] + 0.002),
        );
        if uhi[2] < ulo[2] {
            return None;
        }
        let narrow = (chi[0] - clo[0]).min(chi[1] - clo[1]);
        let upper = (uhi[0] - ulo[0]).max(uhi[1] - ulo[1]);
        // A roof is low: at most 30 % of the body's height (a bottle's shoulders, neck and
        // cap rise as high as its body or higher).
        let low = uhi[2] - chi[2] <= ROOF_HEIGHT * (chi[2] - clo[2]);
        (upper >= 0.8 * narrow && low).then_some(chi[2])
    }

    /// World (x, y) of the rim's centre ([`rim`](Self::rim)) at `position`, `quat`, taken at
    /// the rim's height in the object's frame: a bowl tilted by 40 deg (leaning on a drawer's
    /// wall) has its rim's centre 3 cm to the side of its bottom's.
    pub fn rim_centre(&self, position: [f32; 3], quat: [f32; 4]) -> [f32; 2] {
        let r = rotate(quat, [self.rim[0], self.rim[1], self.top()]);
        [r[0] + position[0], r[1] + position[1]]
    }

    /// Top of the object's points in its own frame (m).
    fn top(&self) -> f32 {
        self.points
            .iter()
            .fold(f32::NEG_INFINITY, |m, p| m.max(p[2]))
    }

    /// World position of the point of the rim ([`rim`](Self::rim), at the top, `inset` inside
    /// its radius) whose horizontal direction from the rim's centre is `dir` (unit, world), at
    /// `position`, `quat`. Level: the rim's centre plus `(radius - inset) dir` at the top's
    /// height; tilted: the point of the tilted circle seen along `dir` from above, at its own
    /// height (the low side of a tilted bowl's rim is lower than its bounds' top).
    pub fn rim_point(
        &self,
        position: [f32; 3],
        quat: [f32; 4],
        dir: [f32; 2],
        inset: f32,
    ) -> [f32; 3] {
        let u = rotate(quat, [1.0, 0.0, 0.0]);
        let v = rotate(quat, [0.0, 1.0, 0.0]);
        // cos t u_h + sin t v_h parallel to dir: its cross product with dir vanishes.
        let a = u[0] * dir[1] - u[1] * dir[0];
        let b = v[0] * dir[1] - v[1] * dir[0];
        let mut t = a.atan2(-b);
        let along = |t: f32| {
            (t.cos() * u[0] + t.sin() * v[0]) * dir[0] + (t.cos() * u[1] + t.sin() * v[1]) * dir[1]
        };
        if along(t) < 0.0 {
            t += std::f32::consts::PI;
        }
        let r = self.rim[2] - inset;
        let local = [
            self.rim[0] + r * t.cos(),
            self.rim[1] + r * t.sin(),
            self.top(),
        ];
        let w = rotate(quat, local);
        [w[0] + position[0], w[1] + position[1], w[2] + position[2]]
    }

    /// World position of the bottom centre of the object's own bounding box at `position`,
    /// `quat` (`[x, y, z, w]`).
    pub fn base(&self, position: [f32; 3], quat: [f32; 4]) -> [f32; 3] {
        let (lo, hi) = bounds(self.points.iter().copied());
        let r = rotate(quat, [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), lo[2]]);
        [r[0] + position[0], r[1] + position[1], r[2] + position[2]]
    }

    /// The horizontal direction (unit, world) the fingers close along at orientation `quat`,
    /// the object's extent along it (m) and the symmetry period of that choice: across the
    /// narrowest horizontal extent (period 180 deg) when the footprint is elongated (the two
    /// extents more than 15 % apart); across a pair of side faces (period 90 deg: any pair is
    /// as good) for a square [`boxy`](Self::boxy) object; `None` for round footprints.
    pub fn closing_across(&self, quat: [f32; 4]) -> Option<Across> {
        let (lo, hi) = bounds(self.points.iter().copied());
        let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        // Local axes that lie (mostly) horizontal in the world.
        let mut cands: Vec<([f32; 2], f32)> = (0..3)
            .filter_map(|i| {
                let mut e = [0.0; 3];
                e[i] = 1.0;
                let d = rotate(quat, e);
                let h = d[0].hypot(d[1]);
                (h > 0.7).then(|| ([d[0] / h, d[1] / h], ext[i]))
            })
            .collect();
        if cands.len() < 2 {
            return None;
        }
        cands.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (narrow, wide) = (cands[0], cands[cands.len() - 1]);
        let period = if wide.1 > 1.15 * narrow.1 {
            std::f32::consts::PI
        } else if self.boxy {
            std::f32::consts::FRAC_PI_2
        } else {
            return None;
        };
        Some(Across {
            dir: narrow.0,
            width: narrow.1,
            period,
        })
    }
}

/// Where the fingers close across an object ([`ObjectGeometry::closing_across`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Across {
    /// Horizontal direction (unit, world).
    pub dir: [f32; 2],
    /// The object's extent along `dir` (m).
    pub width: f32,
    /// Directions `period` apart are equivalent (rad): 180 deg for an elongated footprint,
    /// 90 deg for a square box.
    pub period: f32,
}

fn ring_points(radius: f32, height: f32) -> Vec<[f32; 3]> {
    (0..8)
        .flat_map(|k| {
            let a = k as f32 * std::f32::consts::FRAC_PI_4;
            [0.0, height].map(|z| [radius * a.cos(), radius * a.sin(), z])
        })
        .collect()
}

/// Axis-aligned bounds of points.
pub fn bounds(points: impl Iterator<Item = [f32; 3]>) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for i in 0..3 {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests;
