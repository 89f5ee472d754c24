//! What a renderer needs to draw the world: every collider's shape, world pose and colour.
//! The world never calls a renderer; renderers read this.

use rapier3d::prelude::*;

/// Packs a linear RGB colour into a collider's `user_data` (8 bits per channel).
pub(crate) fn pack_color(rgb: [f32; 3]) -> u128 {
    let q = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u128;
    (1 << 24) | (q(rgb[0]) << 16) | (q(rgb[1]) << 8) | q(rgb[2])
}

/// The colour stored by [`pack_color`], or mid grey for colliders without one.
pub fn collider_color(c: &Collider) -> [f32; 3] {
    let d = c.user_data;
    if d >> 24 & 1 == 0 {
        return [0.5, 0.5, 0.5];
    }
    let ch = |s: u32| ((d >> s) & 0xff) as f32 / 255.0;
    [ch(16), ch(8), ch(0)]
}

/// One drawable shape.
#[derive(Clone, Copy)]
pub struct VisualShape<'a> {
    /// Collision shape (cuboid, cylinder along local +y, ball, capsule, convex polyhedron...).
    pub shape: &'a dyn rapier3d::parry::shape::Shape,
    /// World pose of the shape's frame.
    pub pose: Pose,
    /// Linear RGB colour.
    pub color: [f32; 3],
    /// Stable index of the collider (order of creation), for caching meshes.
    pub id: u32,
    /// Index of the rigid body the collider is attached to, if any: the colliders of one body
    /// make up one object (a renderer may draw a small one as a single proxy).
    pub body: Option<u32>,
    /// Pose of the shape's frame in that body's frame (identity without a body).
    pub local: Pose,
}
