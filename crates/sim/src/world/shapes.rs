//! Scene shapes -> Rapier colliders. Every object is a compound of primitives whose local frame
//! has its origin at the bottom centre of the object (so placing at a support height is exact).

use crate::scene::{GeomKind, GeomSpec, ShapeSpec};
use rapier3d::prelude::*;

/// One primitive of a compound: a collider builder and its volume (m^3), used to split the
/// object's mass over its parts.
pub(crate) struct Part {
    pub builder: ColliderBuilder,
    pub volume: f32,
}

fn upright_cylinder(radius: f32, height: f32, z_center: f32) -> Part {
    // Rapier cylinders run along local +y; turn them to +z.
    let builder = ColliderBuilder::cylinder(0.5 * height, radius).position(Pose::from_parts(
        Vector::new(0.0, 0.0, z_center),
        Rotation::from_axis_angle(Vector::X, std::f32::consts::FRAC_PI_2),
    ));
    Part {
        builder,
        volume: std::f32::consts::PI * radius * radius * height,
    }
}

/// A MuJoCo quaternion (w, x, y, z) as a rotation.
pub(crate) fn rotation_wxyz(q: [f32; 4]) -> Rotation {
    Rotation::from_xyzw(q[1], q[2], q[3], q[0]).normalize()
}

/// One MuJoCo primitive as a Rapier collider part, placed in its owner's frame. Cylinders and
/// capsules run along local z in MuJoCo, along y in Rapier (cylinders) hence the turn.
pub(crate) fn geom_part(g: &GeomSpec) -> Option<Part> {
    use std::f32::consts::{FRAC_PI_2, PI};
    let pose = Pose::from_parts(Vector::from(g.pos), rotation_wxyz(g.quat));
    let s = |i: usize| g.size.get(i).copied().unwrap_or(0.0);
    let (builder, volume) = match g.kind {
        GeomKind::Box => (
            ColliderBuilder::cuboid(s(0), s(1), s(2)).position(pose),
            8.0 * s(0) * s(1) * s(2),
        ),
        GeomKind::Sphere => (
            ColliderBuilder::ball(s(0)).position(pose),
            4.0 / 3.0 * PI * s(0).powi(3),
        ),
        GeomKind::Cylinder => (
            ColliderBuilder::cylinder(s(1), s(0)).position(
                pose * Pose::from_parts(
                    Vector::ZERO,
                    Rotation::from_axis_angle(Vector::X, FRAC_PI_2),
                ),
            ),
            PI * s(0) * s(0) * 2.0 * s(1),
        ),
        GeomKind::Capsule => (
            ColliderBuilder::capsule_z(s(1), s(0)).position(pose),
            PI * s(0) * s(0) * 2.0 * s(1) + 4.0 / 3.0 * PI * s(0).powi(3),
        ),
        GeomKind::Hull => {
            let pts: Vec<Vector> = g.points.iter().map(|p| Vector::from(*p)).collect();
            let (lo, hi) = pts.iter().fold(
                (
                    Vector::splat(f32::INFINITY),
                    Vector::splat(f32::NEG_INFINITY),
                ),
                |(lo, hi), p| (lo.min(*p), hi.max(*p)),
            );
            let d = hi - lo;
            (
                ColliderBuilder::convex_hull(&pts)?.position(pose),
                d.x * d.y * d.z,
            )
        }
    };
    Some(Part {
        builder,
        volume: volume.max(1e-12),
    })
}

/// The primitives of a shape, in the object's bottom-centred frame (compounds: in the frame
/// their geoms are written in).
pub(crate) fn parts(shape: &ShapeSpec, geoms: &[GeomSpec]) -> Vec<Part> {
    match *shape {
        ShapeSpec::Compound {} => geoms.iter().filter_map(geom_part).collect(),
        ShapeSpec::Box { size } => vec![Part {
            builder: ColliderBuilder::cuboid(0.5 * size[0], 0.5 * size[1], 0.5 * size[2])
                .translation(Vector::new(0.0, 0.0, 0.5 * size[2])),
            volume: size[0] * size[1] * size[2],
        }],
        ShapeSpec::Cylinder { radius, height } => {
            vec![upright_cylinder(radius, height, 0.5 * height)]
        }
        ShapeSpec::Sphere { radius } => vec![Part {
            builder: ColliderBuilder::ball(radius).translation(Vector::new(0.0, 0.0, radius)),
            volume: 4.0 / 3.0 * std::f32::consts::PI * radius.powi(3),
        }],
        ShapeSpec::Bowl {
            radius,
            height,
            wall,
            segments,
        } => {
            let mut out = vec![upright_cylinder(radius - wall, wall, 0.5 * wall)];
            let r_mid = radius - 0.5 * wall;
            let n = segments as f32;
            // Chord length plus a small overlap so that the ring has no gaps.
            let width = 2.0 * r_mid * (std::f32::consts::PI / n).tan() + 0.5 * wall;
            for k in 0..segments {
                let a = k as f32 * std::f32::consts::TAU / n;
                let builder = ColliderBuilder::cuboid(0.5 * wall, 0.5 * width, 0.5 * height)
                    .position(Pose::from_parts(
                        Vector::new(r_mid * a.cos(), r_mid * a.sin(), 0.5 * height),
                        Rotation::from_axis_angle(Vector::Z, a),
                    ));
                out.push(Part {
                    builder,
                    volume: wall * width * height,
                });
            }
            out
        }
    }
}

/// Height of the shape's top above its bottom (m): where an object stacked on it rests.
pub(crate) fn top_height(shape: &ShapeSpec) -> f32 {
    match *shape {
        ShapeSpec::Box { size } => size[2],
        ShapeSpec::Cylinder { height, .. } => height,
        ShapeSpec::Sphere { radius } => 2.0 * radius,
        ShapeSpec::Bowl { height, .. } => height,
        ShapeSpec::Compound {} => 0.0,
    }
}
