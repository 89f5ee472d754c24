//! Triangle meshes of parry shapes, in the shape's local frame, with per-vertex normals.
//!
//! Shapes are tessellated once and cached by a fingerprint of their geometry (two colliders with
//! the same shape share one mesh: the twelve wall boxes of a bowl are one mesh drawn twelve
//! times). Cylinders and capsules run along local +y (parry's convention).

use bytemuck::{Pod, Zeroable};
use phaselora_sim::rapier3d::glamx::Vec3;
use phaselora_sim::rapier3d::parry::shape::{ConvexPolyhedron, Shape, TypedShape};
use phaselora_sim::rapier3d::parry::transformation::try_convex_hull;

/// Segments around a cylinder's or a sphere's axis. Few: a software rasteriser pays per
/// triangle, and a 5 cm sphere covers about ten pixels of a 128 x 128 agentview.
const ROUND_SEGMENTS: u32 = 12;
/// Rings from pole to pole of a sphere (and of a capsule's two caps together).
const SPHERE_RINGS: u32 = 6;

/// One vertex as the shader reads it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub(crate) struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}

/// An indexed triangle mesh: counter-clockwise triangles seen from outside.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Mesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    /// Bounding sphere (shape frame): a camera skips the whole mesh when the sphere lies
    /// beyond one clip plane, and measures its level of detail at the sphere's nearest depth.
    pub centre: Vec3,
    pub radius: f32,
    /// The mesh's fine detail, which a camera may leave out where it is too small to see.
    pub detail: Option<Detail>,
}

/// Triangles of a mesh that are narrower than `width` (m) across: the last ones, from
/// `first_index` (into [`Mesh::indices`]) on. A thin box's four edge faces are such strips
/// around its two large faces (`batch.rs` leaves them out of a camera's triangles where
/// `width` projects to fewer pixels than the renderer's level-of-detail threshold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Detail {
    pub first_index: usize,
    pub width: f32,
}

impl Mesh {
    /// Indexes a triangle list, merging vertices with equal position and normal (a box face's
    /// corners, a sphere's rings), so that the rasteriser shades each once.
    pub(crate) fn from_triangles(tris: Vec<Vertex>) -> Self {
        let mut index_of = std::collections::HashMap::new();
        let mut mesh = Self::default();
        for v in tris {
            // Normals of a face's triangles differ in their last bits: compare them rounded.
            let n = v.normal.map(|x| (x * 1e4).round() as i32 as u32);
            let p = v.position.map(f32::to_bits);
            let key = [p[0], p[1], p[2], n[0], n[1], n[2]];
            let i = *index_of.entry(key).or_insert_with(|| {
                mesh.vertices.push(v);
                mesh.vertices.len() as u32 - 1
            });
            mesh.indices.push(i);
        }
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for v in &mesh.vertices {
            lo = lo.min(v.position.into());
            hi = hi.max(v.position.into());
        }
        if !mesh.vertices.is_empty() {
            mesh.centre = 0.5 * (lo + hi);
            mesh.radius = mesh
                .vertices
                .iter()
                .map(|v| (Vec3::from(v.position) - mesh.centre).length())
                .fold(0.0, f32::max);
        }
        mesh
    }
}

/// A 64-bit fingerprint of a leaf shape's geometry (FNV-1a over its type and parameters).
pub(crate) fn fingerprint(shape: &dyn Shape) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |v: u32| {
        for b in v.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    let eat_vec = |v: Vec3, eat: &mut dyn FnMut(u32)| {
        eat(v.x.to_bits());
        eat(v.y.to_bits());
        eat(v.z.to_bits());
    };
    match phaselora_sim::phaselora_urdf::typed_shape(shape) {
        TypedShape::Cuboid(c) => {
            eat(1);
            eat_vec(c.half_extents, &mut eat);
        }
        TypedShape::Cylinder(c) => {
            eat(2);
            eat(c.half_height.to_bits());
            eat(c.radius.to_bits());
        }
        TypedShape::Ball(b) => {
            eat(3);
            eat(b.radius.to_bits());
        }
        TypedShape::Capsule(c) => {
            eat(4);
            eat_vec(c.segment.a, &mut eat);
            eat_vec(c.segment.b, &mut eat);
            eat(c.radius.to_bits());
        }
        TypedShape::ConvexPolyhedron(p) => {
            eat(5);
            eat(p.points().len() as u32);
            for &v in p.points() {
                eat_vec(v, &mut eat);
            }
        }
        TypedShape::TriMesh(m) => {
            eat(6);
            eat(m.vertices().len() as u32);
            for &v in m.vertices() {
                eat_vec(v, &mut eat);
            }
            for t in m.indices() {
                t.iter().for_each(|&i| eat(i));
            }
        }
        _ => {
            // Other shapes are drawn as their local bounding box.
            let aabb = shape.compute_local_aabb();
            eat(7);
            eat_vec(aabb.mins, &mut eat);
            eat_vec(aabb.maxs, &mut eat);
        }
    }
    h
}

/// The fingerprint and drawn mesh of a leaf shape, tessellated on first use.
pub(crate) fn cached_mesh(
    meshes: &mut std::collections::HashMap<u64, std::sync::Arc<Mesh>>,
    shape: &dyn Shape,
) -> (u64, std::sync::Arc<Mesh>) {
    let key = fingerprint(shape);
    let mesh = meshes
        .entry(key)
        .or_insert_with(|| std::sync::Arc::new(tessellate(shape).unwrap_or_default()))
        .clone();
    (key, mesh)
}

/// The triangles of a leaf shape (three vertices each), or `None` for compounds, which the
/// caller walks part by part.
pub(crate) fn tessellate(shape: &dyn Shape) -> Option<Mesh> {
    let mesh = match phaselora_sim::phaselora_urdf::typed_shape(shape) {
        TypedShape::Compound(_) => return None,
        TypedShape::Cuboid(c) => return Some(cuboid(c.half_extents)),
        TypedShape::ConvexPolyhedron(p) => flat(drawn_hull(p)),
        TypedShape::TriMesh(m) => flat((m.vertices().to_vec(), m.indices().to_vec())),
        TypedShape::Ball(b) => {
            let r = b.radius;
            smooth(b.to_trimesh(ROUND_SEGMENTS, SPHERE_RINGS), |p| p / r)
        }
        TypedShape::Capsule(c) => {
            let seg = c.segment;
            let mesh = c.to_trimesh(ROUND_SEGMENTS, SPHERE_RINGS / 2);
            smooth(mesh, move |p| {
                let ab = seg.b - seg.a;
                let t = ((p - seg.a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
                (p - (seg.a + t * ab)).normalize_or_zero()
            })
        }
        TypedShape::Cylinder(c) => {
            let mut v = flat(c.to_trimesh(ROUND_SEGMENTS));
            // Smooth the side (radial normals); keep the caps flat.
            for tri in v.chunks_mut(3) {
                if Vec3::from(tri[0].normal).y.abs() < 0.99 {
                    for vert in tri {
                        let p = Vec3::from(vert.position);
                        vert.normal = Vec3::new(p.x, 0.0, p.z).normalize_or_zero().into();
                    }
                }
            }
            v
        }
        _ => {
            let aabb = shape.compute_local_aabb();
            let half = 0.5 * (aabb.maxs - aabb.mins);
            let centre = 0.5 * (aabb.maxs + aabb.mins);
            let cuboid = phaselora_sim::rapier3d::parry::shape::Cuboid::new(half);
            let (pts, idx) = cuboid.to_trimesh();
            flat((pts.into_iter().map(|p| p + centre).collect(), idx))
        }
    };
    Some(Mesh::from_triangles(mesh))
}

/// A box with its two largest faces (across its thinnest axis) first and its four edge faces
/// after them, as [`Detail`] as wide as the box is thick.
fn cuboid(half: Vec3) -> Mesh {
    let shape = phaselora_sim::rapier3d::parry::shape::Cuboid::new(half);
    let thin = half.min_position();
    let tris = flat(shape.to_trimesh());
    let (large, edges): (Vec<&[Vertex]>, Vec<&[Vertex]>) =
        tris.chunks(3).partition(|t| t[0].normal[thin].abs() > 0.5);
    let first_index = 3 * large.len();
    let mut mesh =
        Mesh::from_triangles(large.into_iter().chain(edges).flatten().copied().collect());
    mesh.detail = Some(Detail {
        first_index,
        width: 2.0 * half[thin],
    });
    mesh
}

/// Convex hulls with more than this many vertices are drawn simplified ([`drawn_hull`]).
const DRAWN_HULL_MAX_VERTICES: usize = 64;
/// How far (m) a drawn hull may lie inside the collision hull: 2 mm, a third of an agentview
/// pixel at 1 m (128 px over 45 deg: 6.5 mm) and not visible in the wrist view, where only the
/// fingers (17 vertices, drawn exactly) come close.
const DRAWN_HULL_TOLERANCE: f32 = 2e-3;

/// The triangles drawn for a convex hull: the hull itself when it is small, else a subset of its
/// vertices within [`DRAWN_HULL_TOLERANCE`] of it (the Panda's ~1,200 hull vertices were half of a
/// LIBERO scene's triangles, and a software rasteriser pays per triangle).
fn drawn_hull(p: &ConvexPolyhedron) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    if p.points().len() > DRAWN_HULL_MAX_VERTICES
        && let Some(points) =
            phaselora_sim::phaselora_urdf::simplified_hull_points(p.points(), DRAWN_HULL_TOLERANCE)
        && let Ok(hull) = try_convex_hull(&points)
    {
        return hull;
    }
    p.to_trimesh()
}

/// Unindexes a mesh with one normal per triangle, pointing away from the vertex centroid
/// (every leaf shape but a trimesh is convex), triangles wound counter-clockwise seen from
/// outside so that back faces can be culled.
pub(crate) fn flat((points, indices): (Vec<Vec3>, Vec<[u32; 3]>)) -> Vec<Vertex> {
    let centroid = points.iter().copied().sum::<Vec3>() / points.len().max(1) as f32;
    let mut out = Vec::with_capacity(indices.len() * 3);
    for t in indices {
        let [a, mut b, mut c] = t.map(|i| points[i as usize]);
        let mut n = (b - a).cross(c - a).normalize_or_zero();
        if n.dot((a + b + c) / 3.0 - centroid) < 0.0 {
            n = -n;
            std::mem::swap(&mut b, &mut c);
        }
        out.extend([a, b, c].map(|p| Vertex {
            position: p.into(),
            normal: n.into(),
        }));
    }
    out
}

/// Unindexes a mesh whose normal is a function of the position (spheres, capsules), wound
/// counter-clockwise seen from outside.
fn smooth(
    (points, indices): (Vec<Vec3>, Vec<[u32; 3]>),
    normal: impl Fn(Vec3) -> Vec3,
) -> Vec<Vertex> {
    let mut out = Vec::with_capacity(indices.len() * 3);
    for t in indices {
        let [a, mut b, mut c] = t.map(|i| points[i as usize]);
        if (b - a).cross(c - a).dot(normal(a) + normal(b) + normal(c)) < 0.0 {
            std::mem::swap(&mut b, &mut c);
        }
        out.extend([a, b, c].map(|p| Vertex {
            position: p.into(),
            normal: normal(p).into(),
        }));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use phaselora_sim::rapier3d::parry::shape::{Ball, Cuboid, Cylinder};

    fn assert_outward_and_ccw(m: &Mesh) {
        for tri in m.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|i| Vec3::from(m.vertices[tri[i] as usize].position));
            let n = Vec3::from(m.vertices[tri[0] as usize].normal);
            assert!(n.dot((a + b + c) / 3.0) > 0.0, "normal points outwards");
            assert!(
                (b - a).cross(c - a).dot(n) >= 0.0,
                "counter-clockwise from outside"
            );
        }
    }

    #[test]
    fn large_hulls_are_drawn_with_fewer_triangles_small_ones_exactly() {
        // A fine sphere-like hull (200 vertices within 5 cm) and a small box-like one.
        let fine: Vec<Vec3> = (0..200)
            .map(|i| {
                let (t, p) = (i as f32 * 2.399_963, (i as f32 + 0.5) / 200.0);
                let z = 1.0 - 2.0 * p;
                let r = (1.0 - z * z).sqrt();
                Vec3::new(r * t.cos(), r * t.sin(), z) * 0.05
            })
            .collect();
        let hull = ConvexPolyhedron::from_convex_hull(&fine).unwrap();
        let drawn = tessellate(&hull).unwrap();
        let exact = hull.to_trimesh().1.len();
        assert!(
            drawn.indices.len() / 3 < exact,
            "{} of {exact}",
            drawn.indices.len() / 3
        );
        assert_outward_and_ccw(&drawn);
        // Every drawn vertex is a vertex of the hull (the drawn shape lies inside it).
        for v in &drawn.vertices {
            let p = Vec3::from(v.position);
            assert!(hull.points().iter().any(|q| (*q - p).length() < 1e-6));
        }
        let small = ConvexPolyhedron::from_convex_hull(&fine[..20]).unwrap();
        assert_eq!(
            tessellate(&small).unwrap().indices.len() / 3,
            small.to_trimesh().1.len()
        );
    }

    #[test]
    fn cuboid_has_twelve_outward_triangles() {
        let m = tessellate(&Cuboid::new(Vec3::new(0.1, 0.2, 0.3))).unwrap();
        assert_eq!(m.indices.len(), 36);
        // The two faces across the thinnest axis (x) first, the four edge faces as detail.
        let detail = m.detail.unwrap();
        assert_eq!(detail.first_index, 12);
        assert!((detail.width - 0.2).abs() < 1e-6);
        for (i, tri) in m.indices.chunks(3).enumerate() {
            let n = m.vertices[tri[0] as usize].normal;
            assert_eq!(n[0].abs() > 0.5, i < 4, "triangle {i}: normal {n:?}");
        }
        assert!(m.centre.length() < 1e-6);
        assert!((m.radius - Vec3::new(0.1, 0.2, 0.3).length()).abs() < 1e-5);
        assert_eq!(
            m.vertices.len(),
            24,
            "four corners per face, shared by its two triangles"
        );
        assert_outward_and_ccw(&m);
    }

    #[test]
    fn round_shapes_have_unit_normals_and_stay_in_bounds() {
        for shape in [
            Box::new(Ball::new(0.05)) as Box<dyn Shape>,
            Box::new(Cylinder::new(0.1, 0.04)),
        ] {
            let m = tessellate(shape.as_ref()).unwrap();
            assert_outward_and_ccw(&m);
            let aabb = shape.compute_local_aabb();
            for vert in &m.vertices {
                let n = Vec3::from(vert.normal);
                assert!((n.length() - 1.0).abs() < 1e-4);
                let p = Vec3::from(vert.position);
                assert!(p.cmpge(aabb.mins - 1e-5).all() && p.cmple(aabb.maxs + 1e-5).all());
            }
        }
    }

    #[test]
    fn fingerprints_tell_shapes_apart() {
        let a = fingerprint(&Cuboid::new(Vec3::splat(0.1)));
        assert_eq!(a, fingerprint(&Cuboid::new(Vec3::splat(0.1))));
        assert_ne!(a, fingerprint(&Cuboid::new(Vec3::splat(0.2))));
        assert_ne!(a, fingerprint(&Ball::new(0.1)));
    }
}
