//! Level of detail for compound objects: a LIBERO bowl is 40 boxes, a ramekin 25, a plate 10,
//! and seen from a camera 1 m away a whole bowl spans about 16 pixels. Where an object (the
//! colliders of one rigid body in one colour, at least [`PROXY_MIN_PARTS`] of them) spans fewer
//! pixels than the renderer's proxy threshold, that camera draws its *proxy* instead of its
//! parts (`batch.rs`; `Renderer::set_proxy_pixels`).
//!
//! The proxy is the convex hull of the parts' drawn vertices (simplified to within
//! [`PROXY_HULL_TOLERANCE`]), *open* where the object is hollow: a hull facet is an opening
//! when rays cast inwards from points spread over it meet no part within [`OPEN_DEPTH`] (a
//! bowl's, a ramekin's or a plate's top). An object with an opening also gets the inside of
//! its hull: the closed facets again, wound the other way with inward normals, so that through
//! the opening a camera sees the far walls' inner side and the floor, lit as the real ones (a
//! bowl seen from above still looks like a bowl). The inner surface lies on the outer one
//! (walls of 1.4-5 mm are drawn as no thickness, floors a few millimetres low); back-face
//! culling keeps the two from fighting.

use crate::camera::focal_pixels;
use crate::mesh::{Mesh, Vertex, flat};
use phaselora_sim::rapier3d::glamx::{Mat4, Vec3, Vec4};
use phaselora_sim::rapier3d::parry::query::Ray;
use phaselora_sim::rapier3d::parry::shape::Shape;
use phaselora_sim::rapier3d::prelude::Pose;
use phaselora_sim::visual::VisualShape;
use std::collections::HashMap;
use std::sync::Arc;

/// Objects of fewer parts are always drawn part by part (robot links, single primitives).
pub(crate) const PROXY_MIN_PARTS: usize = 4;
/// How far the proxy's hull may lie inside the full hull of the parts, relative to the radius
/// of the parts' bounding sphere: 5 %, 2.5 mm on a LIBERO bowl (a ring of about ten facets):
/// a sixth of a pixel where the whole bowl spans 16.
const PROXY_HULL_TOLERANCE: f32 = 0.05;
/// A hull facet is an opening where rays cast inwards from it meet no part within this depth
/// (m): deeper than any gap between the hull and a wall it spans (the hull of a ring of wall
/// boxes passes at most about a millimetre outside them), shallower than a container's inside.
const OPEN_DEPTH: f32 = 4e-3;

/// An object gets no proxy where more than this fraction of its hull's area is [`Contact::Mixed`]
/// (a LIBERO bowl: 6.5 %, where the hull bridges its floor and lower walls; its ramekin 25 %, its
/// plate 16 %, the stove's knob 13 %).
const MAX_MIXED: f32 = 0.1;

/// One part of an object: its shape, its pose in the object's (body's) frame, its drawn mesh.
pub(crate) struct Part<'a> {
    pub shape: &'a dyn Shape,
    pub local: Pose,
    pub mesh: &'a Mesh,
}

/// A hull facet: its triangles (indices into the flat triangle list) and plane.
struct Facet {
    triangles: Vec<usize>,
    normal: Vec3,
    offset: f32,
}

/// The proxy of an object made of `parts` (object frame), or `None` when their points have no
/// 3-D hull or the hull does not fit them (a facet partly on the object, partly off it).
pub(crate) fn proxy_mesh(parts: &[Part]) -> Option<Mesh> {
    let points: Vec<Vec3> = parts
        .iter()
        .flat_map(|p| {
            let m = p.local.to_mat4();
            p.mesh
                .vertices
                .iter()
                .map(move |v| m.transform_point3(Vec3::from(v.position)))
        })
        .collect();
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let radius = 0.5 * (hi - lo).length();
    let kept = phaselora_sim::phaselora_urdf::simplified_hull_points(
        &points,
        PROXY_HULL_TOLERANCE * radius,
    )?;
    let hull = phaselora_sim::rapier3d::parry::transformation::try_convex_hull(&kept).ok()?;
    let tris = flat(hull);
    let facets = facets(&tris);
    let contacts: Vec<Contact> = facets.iter().map(|f| contact(f, &tris, parts)).collect();
    let area = |c: Contact| -> f32 {
        facets
            .iter()
            .zip(&contacts)
            .filter(|&(_, &x)| x == c)
            .flat_map(|(f, _)| f.triangles.iter())
            .map(|&t| {
                let [a, b, c] = [0, 1, 2].map(|i| Vec3::from(tris[3 * t + i].position));
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    };
    let mixed = area(Contact::Mixed);
    if mixed > MAX_MIXED * (area(Contact::Closed) + area(Contact::Open) + mixed) {
        return None;
    }
    let open: Vec<bool> = contacts.iter().map(|&c| c == Contact::Open).collect();
    let mut out: Vec<Vertex> = Vec::with_capacity(2 * tris.len());
    for (f, &o) in facets.iter().zip(&open) {
        if !o {
            for &t in &f.triangles {
                out.extend_from_slice(&tris[3 * t..3 * t + 3]);
            }
        }
    }
    if open.iter().any(|&o| o) {
        for (f, &o) in facets.iter().zip(&open) {
            if o {
                continue;
            }
            for &t in &f.triangles {
                let [a, b, c] = [0, 1, 2].map(|i| tris[3 * t + i]);
                out.extend([a, c, b].map(|v| Vertex {
                    position: v.position,
                    normal: (-Vec3::from(v.normal)).into(),
                }));
            }
        }
    }
    Some(Mesh::from_triangles(out))
}

/// Groups the flat hull triangles `tris` (three vertices each) into coplanar facets.
fn facets(tris: &[Vertex]) -> Vec<Facet> {
    let mut out: Vec<Facet> = Vec::new();
    for (t, tri) in tris.chunks_exact(3).enumerate() {
        let n = Vec3::from(tri[0].normal);
        let d = n.dot(Vec3::from(tri[0].position));
        match out
            .iter_mut()
            .find(|f| f.normal.dot(n) > 0.9999 && (f.offset - d).abs() < 1e-5)
        {
            Some(f) => f.triangles.push(t),
            None => out.push(Facet {
                triangles: vec![t],
                normal: n,
                offset: d,
            }),
        }
    }
    out
}

/// How a hull facet meets the object's parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Contact {
    /// Every inward ray from it meets a part within [`OPEN_DEPTH`]: the object's surface.
    Closed,
    /// None does: an opening (a container's top).
    Open,
    /// Some do, some do not: the hull bridges a concave part of the object (a knob's grooves, a
    /// mug's handle). Drawn as closed; an object with much of it gets no proxy ([`MAX_MIXED`]).
    Mixed,
}

/// How the facet meets the parts, by rays cast inwards from its centre and from points 60 %
/// of the way from it to each of its corners.
fn contact(facet: &Facet, tris: &[Vertex], parts: &[Part]) -> Contact {
    let corners: Vec<Vec3> = facet
        .triangles
        .iter()
        .flat_map(|&t| (0..3).map(move |i| Vec3::from(tris[3 * t + i].position)))
        .collect();
    let centre = corners.iter().copied().sum::<Vec3>() / corners.len() as f32;
    let samples =
        std::iter::once(centre).chain(corners.iter().map(|&c| centre + 0.6 * (c - centre)));
    let (mut hit, mut missed) = (false, false);
    for s in samples {
        let ray = Ray::new(s + 1e-4 * facet.normal, -facet.normal);
        let near = parts
            .iter()
            .filter_map(|p| p.shape.cast_ray(&p.local, &ray, OPEN_DEPTH + 1e-4, true))
            .fold(f32::INFINITY, f32::min);
        if near <= OPEN_DEPTH + 1e-4 {
            hit = true;
        } else {
            missed = true;
        }
    }
    match (hit, missed) {
        (true, false) => Contact::Closed,
        (false, _) => Contact::Open,
        (true, true) => Contact::Mixed,
    }
}

/// A 64-bit key of an object's proxy: its parts' geometry fingerprints and poses in its frame.
pub(crate) fn proxy_key(parts: impl Iterator<Item = (u64, Pose)>) -> u64 {
    let mut h = 0x6c62_272e_07bb_0142u64;
    let mut eat = |v: u64| {
        for b in v.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for (fp, pose) in parts {
        eat(fp);
        let m: Mat4 = pose.to_mat4();
        for v in m.to_cols_array() {
            eat(v.to_bits() as u64);
        }
    }
    h
}

/// A leaf shape's geometry fingerprint and drawn mesh, tessellated on first use.
pub(crate) type MeshOf<'a> = dyn FnMut(&dyn Shape) -> (u64, Arc<Mesh>) + 'a;

/// An object that some camera of the batch draws as its proxy.
pub(crate) struct Group {
    /// The proxy, in the object's frame.
    pub mesh: Arc<Mesh>,
    /// The object's (body's) pose.
    pub model: Mat4,
    pub color: [f32; 3],
    /// Bit `k` set: camera `k` of the world draws the proxy instead of the parts.
    pub proxy_cameras: u64,
}

/// Which objects of one world's `shapes` which of its `cameras` (world-to-clip matrix, image
/// size) draw as proxies: those that span fewer than `pixels` pixels across (the diameter of
/// the proxy's bounding sphere at its nearest depth). Returns, per shape, the group it belongs
/// to when some camera draws its object's proxy, and the groups. `mesh` gives a leaf shape's
/// fingerprint and drawn mesh; `cache` holds proxies by [`proxy_key`] (`None`: no hull).
pub(crate) fn plan(
    shapes: &[VisualShape],
    cameras: &[(Mat4, (u32, u32))],
    pixels: f32,
    mesh: &mut MeshOf,
    cache: &mut HashMap<u64, Option<Arc<Mesh>>>,
) -> (Vec<Option<usize>>, Vec<Group>) {
    let mut group_of = vec![None; shapes.len()];
    let mut groups = Vec::new();
    if pixels <= 0.0 || cameras.is_empty() || cameras.len() > 64 {
        return (group_of, groups);
    }
    // The leaf shapes of each body, by colour, in the world's order.
    let mut objects: Vec<Vec<usize>> = Vec::new();
    let mut index: HashMap<(u32, [u32; 3]), usize> = HashMap::new();
    for (i, s) in shapes.iter().enumerate() {
        let Some(body) = s.body else { continue };
        if s.shape.as_compound().is_some() {
            continue;
        }
        let k = *index
            .entry((body, s.color.map(f32::to_bits)))
            .or_insert_with(|| {
                objects.push(Vec::new());
                objects.len() - 1
            });
        objects[k].push(i);
    }
    let views: Vec<(Vec4, f32)> = cameras
        .iter()
        .map(|&(vp, size)| (vp.row(3), focal_pixels(vp, size)))
        .collect();
    for members in objects.into_iter().filter(|m| m.len() >= PROXY_MIN_PARTS) {
        let meshes: Vec<(u64, Arc<Mesh>)> =
            members.iter().map(|&i| mesh(shapes[i].shape)).collect();
        let key = proxy_key(
            members
                .iter()
                .zip(&meshes)
                .map(|(&i, (fp, _))| (*fp, shapes[i].local)),
        );
        let proxy = cache
            .entry(key)
            .or_insert_with(|| {
                let parts: Vec<Part> = members
                    .iter()
                    .zip(&meshes)
                    .map(|(&i, (_, m))| Part {
                        shape: shapes[i].shape,
                        local: shapes[i].local,
                        mesh: m,
                    })
                    .collect();
                proxy_mesh(&parts).map(Arc::new)
            })
            .clone();
        let Some(proxy) = proxy else { continue };
        let first = &shapes[members[0]];
        let model = (first.pose * first.local.inverse()).to_mat4();
        let centre = model.transform_point3(proxy.centre).extend(1.0);
        let mut proxy_cameras = 0u64;
        for (k, &(w_row, focal)) in views.iter().enumerate() {
            let depth = w_row.dot(centre) - proxy.radius;
            if depth > crate::camera::NEAR && 2.0 * proxy.radius * focal < pixels * depth {
                proxy_cameras |= 1 << k;
            }
        }
        if proxy_cameras == 0 {
            continue;
        }
        for &i in &members {
            group_of[i] = Some(groups.len());
        }
        groups.push(Group {
            mesh: proxy,
            model,
            color: first.color,
            proxy_cameras,
        });
    }
    (group_of, groups)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::tessellate;
    use phaselora_sim::rapier3d::parry::shape::Cuboid;

    /// An open box of five thin walls (floor and four sides), 10 cm wide, 5 cm high.
    fn open_box() -> Vec<(Cuboid, Pose)> {
        let (w, h, t) = (0.05, 0.025, 0.001);
        let at = |x: f32, y: f32, z: f32| Pose::from_translation(Vec3::new(x, y, z));
        vec![
            (Cuboid::new(Vec3::new(w, w, t)), at(0.0, 0.0, t)),
            (Cuboid::new(Vec3::new(t, w, h)), at(w - t, 0.0, h)),
            (Cuboid::new(Vec3::new(t, w, h)), at(-w + t, 0.0, h)),
            (Cuboid::new(Vec3::new(w, t, h)), at(0.0, w - t, h)),
            (Cuboid::new(Vec3::new(w, t, h)), at(0.0, -w + t, h)),
        ]
    }

    fn proxy_of(boxes: &[(Cuboid, Pose)]) -> Mesh {
        let meshes: Vec<Mesh> = boxes.iter().map(|(c, _)| tessellate(c).unwrap()).collect();
        let parts: Vec<Part> = boxes
            .iter()
            .zip(&meshes)
            .map(|((c, p), m)| Part {
                shape: c,
                local: *p,
                mesh: m,
            })
            .collect();
        proxy_mesh(&parts).unwrap()
    }

    #[test]
    fn an_open_box_gets_an_open_hull_with_its_inside() {
        let m = proxy_of(&open_box());
        let normals: Vec<Vec3> = m
            .indices
            .chunks(3)
            .map(|t| Vec3::from(m.vertices[t[0] as usize].normal))
            .collect();
        // Outside: bottom and four sides (2 triangles each); inside: the same, reversed.
        assert_eq!(normals.len(), 20, "{normals:?}");
        let up = normals.iter().filter(|n| n.z > 0.9).count();
        let down = normals.iter().filter(|n| n.z < -0.9).count();
        assert_eq!(
            (up, down),
            (2, 2),
            "the inner floor faces up, the bottom down"
        );
        // Every triangle is wound counter-clockwise about its own normal.
        for t in m.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|i| Vec3::from(m.vertices[t[i] as usize].position));
            let n = Vec3::from(m.vertices[t[0] as usize].normal);
            assert!((b - a).cross(c - a).dot(n) > 0.0);
        }
    }

    #[test]
    fn a_closed_compound_gets_its_hull_only() {
        // The open box with a lid: nothing is open, so no inside.
        let mut boxes = open_box();
        boxes.push((
            Cuboid::new(Vec3::new(0.05, 0.05, 0.001)),
            Pose::from_translation(Vec3::new(0.0, 0.0, 0.049)),
        ));
        let m = proxy_of(&boxes);
        assert_eq!(m.indices.len() / 3, 12, "a box: 12 triangles");
    }
}
