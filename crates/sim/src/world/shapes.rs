//! Scene shapes -> Rapier colliders. Every object is a compound of primitives whose local frame
//! has its origin at the bottom centre of the object (so placing at a support height is exact).

use crate::scene::ShapeSpec;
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

/// The primitives of a shape, in the object's bottom-centred frame.
pub(crate) fn parts(shape: &ShapeSpec) -> Vec<Part> {
    match *shape {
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
    }
}
