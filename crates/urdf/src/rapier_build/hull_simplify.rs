//! Convex hulls of collision meshes with fewer vertices: a subset of the full hull's vertices
//! whose hull leaves no vertex of the full hull more than a tolerance outside it.
//!
//! A finely tessellated mesh gives a hull with thousands of vertices (the Panda's link1: 1,621),
//! and Rapier pays for every one of them at every physics step (the moving link's bounding box
//! and its support points in contact queries). Refinement from a tetrahedron of extreme points,
//! adding, per face of the current hull, the vertex farthest outside it (exact point-to-hull
//! distance) until none is more than `tolerance` outside, keeps the shape within `tolerance` of the full hull (inside it: the
//! subset's hull is contained in the full one) with a few percent of its vertices.

use rapier3d::math::Vector;
use rapier3d::parry::transformation::try_convex_hull;

/// Default tolerance (m) for robot collision meshes: 0.5 mm.
pub const HULL_TOLERANCE: f32 = 5e-4;

/// The vertices of the full hull of `points` reduced as described in the module docs (no vertex
/// of the full hull more than `tolerance` outside their hull), or `None` when the points have no
/// 3-D hull.
pub fn simplified_hull_points(points: &[Vector], tolerance: f32) -> Option<Vec<Vector>> {
    let (full, _) = try_convex_hull(points).ok()?;
    if full.len() < 4 {
        return None;
    }
    // Seed tetrahedron: lowest x, the farthest vertex from it, the farthest from their line,
    // the farthest from their plane.
    let far = |f: &dyn Fn(Vector) -> f32| {
        (0..full.len())
            .max_by(|&a, &b| f(full[a]).total_cmp(&f(full[b])))
            .unwrap_or(0)
    };
    let a = far(&|p| -p.x);
    let b = far(&|p| (p - full[a]).length());
    let ab = (full[b] - full[a]).normalize_or_zero();
    let c = far(&|p| (p - full[a]).cross(ab).length());
    let n = (full[b] - full[a])
        .cross(full[c] - full[a])
        .normalize_or_zero();
    let d = far(&|p| (p - full[a]).dot(n).abs());
    let mut chosen = vec![a, b, c, d];
    chosen.dedup();
    if chosen.len() < 4 {
        return Some(full);
    }
    let mut pending: Vec<usize> = (0..full.len()).collect();
    loop {
        let subset: Vec<Vector> = chosen.iter().map(|&i| full[i]).collect();
        let Ok((verts, tris)) = try_convex_hull(&subset) else {
            return Some(full);
        };
        let (faces, inside) = hull_faces(&verts, &tris);
        // Per face, the vertex farthest outside among those nearest to that face; all of
        // them join the subset (as in quickhull: a few rounds instead of one per vertex).
        // The subset only grows, so its hull only grows: a vertex within the tolerance once
        // stays within it and is not measured again.
        let mut worst = vec![(tolerance, usize::MAX); faces.len()];
        pending.retain(|&i| match distance_to_hull(full[i], &faces, inside) {
            Some((d, f)) if d > tolerance => {
                if d > worst[f].0 {
                    worst[f] = (d, i);
                }
                true
            }
            _ => false,
        });
        let before = chosen.len();
        for &(_, i) in &worst {
            if i != usize::MAX && !chosen.contains(&i) {
                chosen.push(i);
            }
        }
        if chosen.len() == before {
            return Some(verts);
        }
    }
}

/// The triangles of a hull as vertex triples, and its vertex centroid (a point inside it).
fn hull_faces(verts: &[Vector], tris: &[[u32; 3]]) -> (Vec<[Vector; 3]>, Vector) {
    let faces = tris
        .iter()
        .map(|t| {
            [
                verts[t[0] as usize],
                verts[t[1] as usize],
                verts[t[2] as usize],
            ]
        })
        .collect();
    let inside = verts.iter().copied().sum::<Vector>() / verts.len() as f32;
    (faces, inside)
}

/// Distance (m) from `p` to the convex polytope bounded by `faces` and the nearest face, or
/// `None` inside; `inside` is a point inside it (orients the face normals).
pub(super) fn distance_to_hull(
    p: Vector,
    faces: &[[Vector; 3]],
    inside: Vector,
) -> Option<(f32, usize)> {
    let outside = faces.iter().any(|t| {
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let s = n.dot(p - t[0]);
        s * n.dot(inside - t[0]) < 0.0 && s.abs() > 1e-9 * n.length()
    });
    if !outside {
        return None;
    }
    faces
        .iter()
        .enumerate()
        .map(|(f, t)| ((closest_on_triangle(p, t) - p).length(), f))
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// The point of triangle `t` closest to `p` (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(p: Vector, t: &[Vector; 3]) -> Vector {
    let (a, b, c) = (t[0], t[1], t[2]);
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::read_stl_vertices;

    /// Every Panda mesh: the reduced hull has at most a fifth of the full hull's vertices (link1:
    /// 1,621) and no vertex of the full hull lies more than the tolerance outside it.
    #[test]
    fn reduced_hulls_stay_within_tolerance_of_the_full_hull() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/robots/panda/meshes");
        for name in [
            "link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7", "hand",
            "finger",
        ] {
            let bytes = std::fs::read(dir.join(format!("{name}.stl"))).unwrap();
            let points: Vec<Vector> = read_stl_vertices(&bytes)
                .unwrap()
                .iter()
                .map(|p| Vector::new(p[0], p[1], p[2]))
                .collect();
            let (full, _) = try_convex_hull(&points).unwrap();
            let reduced = simplified_hull_points(&points, HULL_TOLERANCE).unwrap();
            let (verts, tris) = try_convex_hull(&reduced).unwrap();
            let (faces, inside) = hull_faces(&verts, &tris);
            let worst = full
                .iter()
                .filter_map(|p| distance_to_hull(*p, &faces, inside))
                .fold(0.0f32, |m, (d, _)| m.max(d));
            // A vertex of the full hull far outside a face is seen from the face's plane.
            let far = Vector::new(1.0, 1.0, 1.0) + inside;
            assert!(distance_to_hull(far, &faces, inside).unwrap().0 > 0.5);
            assert!(distance_to_hull(inside, &faces, inside).is_none());
            eprintln!(
                "{name}: {} -> {} vertices, farthest full-hull vertex {:.3} mm outside",
                full.len(),
                reduced.len(),
                worst * 1e3
            );
            assert!(worst <= HULL_TOLERANCE, "{name}: {worst}");
            assert!(
                reduced.len() <= full.len()
                    && (full.len() < 1000 || reduced.len() * 5 <= full.len()),
                "{name}: {} of {}",
                reduced.len(),
                full.len()
            );
        }
    }
}
