//! Conversions from the f64 description to rapier: poses, joint axis alignment and colliders.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::geometry::{ColliderBuilder, SharedShape};
use rapier3d::math::{Pose, Real, Rotation, Vector};
use std::collections::HashMap;
use std::sync::Mutex;

use super::hull_simplify::{HULL_TOLERANCE, simplified_hull_points};
use super::robot_hull::RobotHull;
use crate::error::UrdfError;
use crate::mesh::read_stl_vertices;
use crate::model::Geometry;

pub(super) fn iso_to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        Vector::new(t.x as Real, t.y as Real, t.z as Real),
        Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real).normalize(),
    )
}

/// A rotation taking +x to `axis` (the free axis of rapier's revolute/prismatic joints is x).
pub(super) fn x_to_axis(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // axis = -x: any half turn about an axis orthogonal to x.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// A mesh file's content (FNV-1a hash and length) and scale: the key of the hull cache.
#[derive(Clone, PartialEq, Eq, Hash)]
struct HullKey {
    hash: u64,
    len: usize,
    scale: [u64; 3],
}

impl HullKey {
    fn new(bytes: &[u8], scale: &Vector3<f64>) -> Self {
        let mut hash = 0xcbf2_9ce4_8422_2325u64;
        for &b in bytes {
            hash = (hash ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
        Self {
            hash,
            len: bytes.len(),
            scale: [scale.x.to_bits(), scale.y.to_bits(), scale.z.to_bits()],
        }
    }
}

/// Convex hulls already computed in this process, by mesh content and scale. Every world build
/// (every env reset) builds the robot again; the hull of the same bytes is the same shape, so
/// it is computed once and shared (`SharedShape` is reference-counted). Keyed by content, not
/// path, so that a mesh file changed on disk is hulled again.
static HULLS: std::sync::LazyLock<Mutex<HashMap<HullKey, SharedShape>>> =
    std::sync::LazyLock::new(|| Mutex::new(HashMap::new()));

fn cached_hull(key: &HullKey) -> Option<SharedShape> {
    HULLS.lock().ok()?.get(key).cloned()
}

fn store_hull(key: HullKey, shape: SharedShape) {
    if let Ok(mut map) = HULLS.lock() {
        map.insert(key, shape);
    }
}

pub(super) fn collider_for(
    link: &str,
    geometry: &Geometry,
) -> Result<(ColliderBuilder, Isometry3<f64>), UrdfError> {
    // rapier's cylinders are along y; URDF's cylinders and capsules are along z.
    let y_to_z = Isometry3::from_parts(
        nalgebra::Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    Ok(match geometry {
        Geometry::Box { size } => (
            ColliderBuilder::cuboid(
                (size.x / 2.0) as Real,
                (size.y / 2.0) as Real,
                (size.z / 2.0) as Real,
            ),
            Isometry3::identity(),
        ),
        Geometry::Cylinder { radius, length } => (
            ColliderBuilder::cylinder((length / 2.0) as Real, *radius as Real),
            y_to_z,
        ),
        Geometry::Capsule { radius, length } => (
            ColliderBuilder::capsule_z((length / 2.0) as Real, *radius as Real),
            Isometry3::identity(),
        ),
        Geometry::Sphere { radius } => (
            ColliderBuilder::ball(*radius as Real),
            Isometry3::identity(),
        ),
        Geometry::Mesh { path, scale, .. } => {
            let bytes = std::fs::read(path).map_err(|_| UrdfError::MissingMesh {
                link: link.to_string(),
                path: path.clone(),
            })?;
            let bad = |reason: String| UrdfError::BadMesh {
                link: link.to_string(),
                path: path.clone(),
                reason,
            };
            let key = HullKey::new(&bytes, scale);
            if let Some(shape) = cached_hull(&key) {
                return Ok((ColliderBuilder::new(shape), Isometry3::identity()));
            }
            let vertices = read_stl_vertices(&bytes).map_err(|e| bad(e.0))?;
            let points: Vec<Vector> = vertices
                .iter()
                .filter(|p| p.iter().all(|c| c.is_finite()))
                .map(|p| {
                    Vector::new(
                        p[0] * scale.x as Real,
                        p[1] * scale.y as Real,
                        p[2] * scale.z as Real,
                    )
                })
                .collect();
            if points.len() < 4 {
                return Err(bad(format!("only {} usable vertices", points.len())));
            }
            // parry's hull computation is not guaranteed panic-free on degenerate point clouds;
            // a panic here becomes an error like any other bad mesh.
            let hull = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                simplified_hull_points(&points, HULL_TOLERANCE)
                    .and_then(|p| SharedShape::convex_hull(&p))
                    .and_then(|s| s.as_convex_polyhedron().cloned())
                    .map(|hull| ColliderBuilder::new(SharedShape::new(RobotHull::new(hull))))
            }))
            .map_err(|_| bad("convex hull computation failed".to_string()))?;
            let builder = hull.ok_or_else(|| bad("degenerate convex hull".to_string()))?;
            store_hull(key, builder.shape.clone());
            (builder, Isometry3::identity())
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesh_hulls_are_computed_once_and_equal_a_fresh_hull() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/robots/panda/meshes/link1.stl");
        let geometry = Geometry::Mesh {
            filename: "link1.stl".into(),
            path: path.clone(),
            scale: Vector3::new(1.0, 1.0, 1.0),
        };
        let (a, _) = collider_for("link1", &geometry).unwrap();
        let (b, _) = collider_for("link1", &geometry).unwrap();
        assert!(
            std::sync::Arc::ptr_eq(&a.shape.0, &b.shape.0),
            "second build hulls again"
        );
        let vertices = read_stl_vertices(&std::fs::read(&path).unwrap()).unwrap();
        let points: Vec<Vector> = vertices
            .iter()
            .map(|p| Vector::new(p[0], p[1], p[2]))
            .collect();
        let fresh =
            SharedShape::convex_hull(&simplified_hull_points(&points, HULL_TOLERANCE).unwrap())
                .unwrap();
        let (cached, fresh) = (
            super::super::robot_hull::convex_polyhedron(&*b.shape.0).unwrap(),
            fresh.as_convex_polyhedron().unwrap(),
        );
        assert_eq!(cached.points(), fresh.points());
        // Another scale is another hull.
        let scaled = Geometry::Mesh {
            filename: "link1.stl".into(),
            path,
            scale: Vector3::new(2.0, 1.0, 1.0),
        };
        let (c, _) = collider_for("link1", &scaled).unwrap();
        assert!(!std::sync::Arc::ptr_eq(&a.shape.0, &c.shape.0));
    }

    #[test]
    fn x_to_axis_maps_x_onto_any_axis() {
        for axis in [
            Vector3::x(),
            -Vector3::x(),
            Vector3::z(),
            Vector3::new(0.0, -1.0, 1.0),
        ] {
            let axis = axis.normalize();
            let r = x_to_axis(&axis);
            assert!((r * Vector3::x() - axis).norm() < 1e-12, "{axis:?}");
        }
    }
}
