//! Box faces that lie inside another box of the same world, found once and left out.
//!
//! LIBERO's fixtures are built from many overlapping boxes (a cabinet, a table, a stove: 177
//! box colliders in `libero_spatial` task 0, against 48 in our hand-written Piper scene), and
//! where two boxes overlap, faces of one lie inside the other. A triangle of a box collider is
//! dropped when its three corners lie inside another box collider, at least `INSIDE_MARGIN`
//! (1 mm) from each of that box's faces. Such a triangle can never give a pixel:
//!
//! - the ray from the camera to a point of the triangle enters that hiding box (convex) at
//!   least 1 mm nearer, on a face that faces the camera and covers the same pixel centre; if
//!   that face was dropped too, it lies inside a third hiding box, entered again 1 mm nearer,
//!   and so on: the nearest such point lies on a face that is drawn. Its depth is smaller by
//!   far more than the precision of the 32-bit depth buffer (1 mm at 3 m is about 1e-6 in
//!   depth against a float spacing of 6e-8 near 1), so the depth test (`less`) rejects the
//!   dropped triangle's fragment there anyway;
//! - the near clip plane could cut a hole into those nearer faces only where the camera is
//!   within `NEAR * sqrt(1 + t^2 (1 + aspect^2))` (t = tan(fovy / 2)) of them, and the argument
//!   needs the camera outside the boxes: so a hiding box counts only while every camera of the
//!   world is farther than that reach plus 1 cm from its bounding sphere.
//!
//! What hides what is cached by the box's collider id, shape and pose bits; each frame checks
//! that every hiding box still has the pose and size it had (bit for bit), so moving boxes are
//! handled, only less often pruned. Kept triangles keep their order and are transformed exactly
//! as before, so the images are byte-identical (`tests/hidden_faces.rs`).

use phaselora_sim::rapier3d::glamx::{Mat4, Vec3};
use std::collections::HashMap;

/// How far inside another box (in each of its axes) a triangle must lie to be dropped (m).
pub(crate) const INSIDE_MARGIN: f32 = 1e-3;
/// The cache is emptied when it grows past this many boxes (moving boxes add entries).
const MAX_ENTRIES: usize = 1 << 14;

/// A box collider of the world being drawn.
#[derive(Clone, Copy)]
pub(crate) struct WorldBox {
    pub id: u32,
    pub model: Mat4,
    pub half: Vec3,
}

impl WorldBox {
    fn bits(&self) -> ([u32; 16], [u32; 3]) {
        (
            self.model.to_cols_array().map(f32::to_bits),
            self.half.to_array().map(f32::to_bits),
        )
    }
    fn radius(&self) -> f32 {
        self.half.length()
    }
}

/// Another box hiding some triangles of a box, as it was when that was found.
struct Hider {
    id: u32,
    bits: ([u32; 16], [u32; 3]),
    center: Vec3,
    radius: f32,
    /// Bit `k`: triangle `k` of the hidden box's mesh lies inside this box.
    mask: u64,
}

type Key = (u32, [u32; 16], [u32; 3]);

/// The cache of which box triangles are hidden inside which other box.
#[derive(Default)]
pub(crate) struct HiddenFaces {
    entries: HashMap<Key, Vec<Hider>>,
    /// This world's boxes by collider id (index into `boxes`).
    by_id: HashMap<u32, usize>,
    boxes: Vec<WorldBox>,
    /// Triangles dropped since the renderer was made (counted per drawn box, per frame).
    pub dropped: u64,
}

impl HiddenFaces {
    /// Starts a world: its box colliders.
    pub fn begin_world(&mut self, boxes: impl Iterator<Item = WorldBox>) {
        if self.entries.len() > MAX_ENTRIES {
            self.entries.clear();
        }
        self.boxes.clear();
        self.by_id.clear();
        for b in boxes {
            self.by_id.insert(b.id, self.boxes.len());
            self.boxes.push(b);
        }
    }

    /// The triangles (bit per triangle of `positions`/`indices`, the box's mesh in its own
    /// frame) of box `a` that may be left out for cameras at `eyes` (eye, near reach).
    pub fn hidden_mask(
        &mut self,
        a: &WorldBox,
        positions: &[[f32; 3]],
        indices: &[u32],
        eyes: &[(Vec3, f32)],
    ) -> u64 {
        if indices.len() / 3 > 64 {
            return 0;
        }
        let (m, h) = a.bits();
        let key = (a.id, m, h);
        if !self.entries.contains_key(&key) {
            let found = self.find(a, positions, indices);
            self.entries.insert(key, found);
        }
        let mut mask = 0;
        for hider in &self.entries[&key] {
            let Some(&i) = self.by_id.get(&hider.id) else {
                continue;
            };
            if self.boxes[i].bits() != hider.bits {
                continue;
            }
            let far = eyes
                .iter()
                .all(|&(eye, reach)| (eye - hider.center).length() > hider.radius + reach + 0.01);
            if far {
                mask |= hider.mask;
            }
        }
        self.dropped += u64::from(mask.count_ones());
        mask
    }

    fn find(&self, a: &WorldBox, positions: &[[f32; 3]], indices: &[u32]) -> Vec<Hider> {
        let world: Vec<Vec3> = positions
            .iter()
            .map(|&p| a.model.transform_point3(Vec3::from(p)))
            .collect();
        let center = a.model.transform_point3(Vec3::ZERO);
        let mut out = Vec::new();
        for b in &self.boxes {
            if b.id == a.id {
                continue;
            }
            let inner = b.half - Vec3::splat(INSIDE_MARGIN);
            let b_center = b.model.transform_point3(Vec3::ZERO);
            if inner.min_element() <= 0.0 || (center - b_center).length() > a.radius() + b.radius()
            {
                continue;
            }
            let to_b = b.model.inverse();
            let inside: Vec<bool> = world
                .iter()
                .map(|&p| to_b.transform_point3(p).abs().cmplt(inner).all())
                .collect();
            let mut mask = 0u64;
            for (k, t) in indices.chunks_exact(3).enumerate() {
                if t.iter().all(|&v| inside[v as usize]) {
                    mask |= 1 << k;
                }
            }
            if mask != 0 {
                out.push(Hider {
                    id: b.id,
                    bits: b.bits(),
                    center: b_center,
                    radius: b.radius(),
                    mask,
                });
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tessellate;
    use phaselora_sim::rapier3d::parry::shape::Cuboid;

    fn mask_of(a: WorldBox, others: &[WorldBox], eye: Vec3) -> u32 {
        let mesh = tessellate(&Cuboid::new(a.half)).unwrap();
        let pos: Vec<[f32; 3]> = mesh.vertices.iter().map(|v| v.position).collect();
        let mut h = HiddenFaces::default();
        h.begin_world(std::iter::once(a).chain(others.iter().copied()));
        h.hidden_mask(&a, &pos, &mesh.indices, &[(eye, 0.015)])
            .count_ones()
    }

    fn at(id: u32, x: f32, half: f32) -> WorldBox {
        WorldBox {
            id,
            model: Mat4::from_translation(Vec3::new(x, 0.0, 0.0)),
            half: Vec3::splat(half),
        }
    }

    #[test]
    fn only_triangles_well_inside_another_box_are_dropped() {
        let far = Vec3::new(0.0, 0.0, 2.0);
        let big = at(0, 0.0, 0.1);
        // Entirely inside: all 12 triangles go; the big box loses none.
        assert_eq!(mask_of(at(1, 0.0, 0.05), &[big], far), 12);
        assert_eq!(mask_of(big, &[at(1, 0.0, 0.05)], far), 0);
        // Half inside: the one face fully inside (two triangles) goes.
        assert_eq!(mask_of(at(1, 0.1, 0.05), &[big], far), 2);
        // Face to face (closer than the margin): nothing goes.
        assert_eq!(mask_of(at(1, 0.2, 0.1), &[big], far), 0);
        // A camera near the hiding box: nothing goes.
        assert_eq!(
            mask_of(at(1, 0.0, 0.05), &[big], Vec3::new(0.0, 0.0, 0.19)),
            0
        );
    }

    #[test]
    fn a_moved_hider_hides_nothing_until_looked_at_again() {
        let far = Vec3::new(0.0, 0.0, 2.0);
        let small = at(1, 0.0, 0.05);
        let mesh = tessellate(&Cuboid::new(small.half)).unwrap();
        let pos: Vec<[f32; 3]> = mesh.vertices.iter().map(|v| v.position).collect();
        let mut h = HiddenFaces::default();
        h.begin_world([small, at(0, 0.0, 0.1)].into_iter());
        assert_eq!(
            h.hidden_mask(&small, &pos, &mesh.indices, &[(far, 0.015)]),
            0xfff
        );
        // The big box moved away (the small one did not): the cached entry must not apply.
        h.begin_world([small, at(0, 1.0, 0.1)].into_iter());
        assert_eq!(
            h.hidden_mask(&small, &pos, &mesh.indices, &[(far, 0.015)]),
            0
        );
    }
}
