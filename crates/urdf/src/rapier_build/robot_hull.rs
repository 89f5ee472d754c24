//! A robot link's convex hull whose world bounding box is cheap: computed from a coarse subset of
//! the hull's vertices and widened by that subset's tolerance, so that it always contains the
//! exact box (at most [`AABB_TOLERANCE`] larger on each side).
//!
//! Rapier recomputes the box of every collider of every awake body at every physics step, and a
//! convex polyhedron's box is a pass over all its vertices: the Panda's 11 hulls hold 1,277
//! vertices, and that pass was 8-15 % of a LIBERO control step (25 physics steps) with random
//! actions. Everything else (contacts, support points, ray casts, point queries, mass) is the
//! hull's own: contacts are computed from the exact shape, and a wider box only lets the broad
//! phase hand the narrow phase a few more candidate pairs, which find no contact within the
//! prediction distance and add nothing to the solver.

use rapier3d::math::{Pose, Real, Vector};
use rapier3d::parry::bounding_volume::{Aabb, BoundingSphere, BoundingVolume};
use rapier3d::parry::mass_properties::MassProperties;
use rapier3d::parry::query::{PointProjection, PointQuery, Ray, RayCast, RayIntersection};
use rapier3d::parry::shape::{
    ConvexPolyhedron, FeatureId, PolygonalFeatureMap, Shape, ShapeType, SubShapeId, SupportMap,
    TypedShape,
};

use super::hull_simplify::simplified_hull_points;

/// Tolerance (m) of the coarse vertex subset, and so how much larger than the exact box the
/// world box may be on each side: 5 mm (the Panda's 11 hulls: 1,277 -> 345 vertices).
pub const AABB_TOLERANCE: f32 = 5e-3;

/// A convex hull with a cheap, conservative world box (module docs).
#[derive(Debug, Clone)]
pub struct RobotHull {
    hull: ConvexPolyhedron,
    /// Vertices of the hull whose own hull lies within `slack` of the full one.
    coarse: Vec<Vector>,
    slack: Real,
}

impl RobotHull {
    /// Wraps `hull`, choosing its coarse vertex subset once.
    pub fn new(hull: ConvexPolyhedron) -> Self {
        let reduced = simplified_hull_points(hull.points(), AABB_TOLERANCE)
            .filter(|p| p.len() < hull.points().len());
        let (coarse, slack) = match reduced {
            Some(points) => (points, AABB_TOLERANCE),
            None => (hull.points().to_vec(), 0.0),
        };
        Self {
            hull,
            coarse,
            slack,
        }
    }

    /// The exact hull.
    pub fn hull(&self) -> &ConvexPolyhedron {
        &self.hull
    }

    /// Vertices the world box is computed from.
    pub fn coarse_points(&self) -> &[Vector] {
        &self.coarse
    }
}

/// The convex polyhedron of `shape`: itself, or the hull inside a [`RobotHull`].
pub fn convex_polyhedron(shape: &dyn Shape) -> Option<&ConvexPolyhedron> {
    shape
        .as_convex_polyhedron()
        .or_else(|| shape.as_shape::<RobotHull>().map(RobotHull::hull))
}

/// `shape.as_typed_shape()`, but a [`RobotHull`] as its convex polyhedron (for code that draws
/// or exports shapes by type).
pub fn typed_shape(shape: &dyn Shape) -> TypedShape<'_> {
    match shape.as_shape::<RobotHull>() {
        Some(h) => TypedShape::ConvexPolyhedron(&h.hull),
        None => shape.as_typed_shape(),
    }
}

impl RayCast for RobotHull {
    fn cast_local_ray(&self, ray: &Ray, max_time_of_impact: Real, solid: bool) -> Option<Real> {
        self.hull.cast_local_ray(ray, max_time_of_impact, solid)
    }

    fn cast_local_ray_and_get_normal(
        &self,
        ray: &Ray,
        max_time_of_impact: Real,
        solid: bool,
    ) -> Option<RayIntersection> {
        self.hull
            .cast_local_ray_and_get_normal(ray, max_time_of_impact, solid)
    }

    fn intersects_local_ray(&self, ray: &Ray, max_time_of_impact: Real) -> bool {
        self.hull.intersects_local_ray(ray, max_time_of_impact)
    }
}

impl PointQuery for RobotHull {
    fn project_local_point(&self, pt: Vector, solid: bool) -> PointProjection {
        self.hull.project_local_point(pt, solid)
    }

    fn project_local_point_and_get_feature(&self, pt: Vector) -> (PointProjection, FeatureId) {
        self.hull.project_local_point_and_get_feature(pt)
    }

    fn project_local_point_with_max_dist(
        &self,
        pt: Vector,
        solid: bool,
        max_dist: Real,
    ) -> Option<PointProjection> {
        self.hull
            .project_local_point_with_max_dist(pt, solid, max_dist)
    }

    fn distance_to_local_point(&self, pt: Vector, solid: bool) -> Real {
        self.hull.distance_to_local_point(pt, solid)
    }

    fn contains_local_point(&self, pt: Vector) -> bool {
        self.hull.contains_local_point(pt)
    }
}

impl SupportMap for RobotHull {
    fn local_support_point(&self, dir: Vector) -> Vector {
        self.hull.local_support_point(dir)
    }
}

impl Shape for RobotHull {
    fn compute_local_aabb(&self) -> Aabb {
        self.hull.compute_local_aabb()
    }

    fn compute_local_bounding_sphere(&self) -> BoundingSphere {
        self.hull.compute_local_bounding_sphere()
    }

    fn clone_dyn(&self) -> Box<dyn Shape> {
        Box::new(self.clone())
    }

    fn scale_dyn(&self, scale: Vector, num_subdivisions: u32) -> Option<Box<dyn Shape>> {
        self.hull.scale_dyn(scale, num_subdivisions)
    }

    /// The box of the coarse vertices at `position`, widened by their tolerance: it contains
    /// the exact box (every vertex of the hull lies within the tolerance of the coarse hull).
    fn compute_aabb(&self, position: &Pose) -> Aabb {
        let m = rapier3d::glamx::Mat3::from_quat(position.rotation);
        let t = position.translation;
        let mut lo = Vector::splat(Real::MAX);
        let mut hi = Vector::splat(Real::MIN);
        for &p in &self.coarse {
            let w = m * p + t;
            lo = lo.min(w);
            hi = hi.max(w);
        }
        // (The rotation matrix rounds differently from the quaternion: a micrometre more.)
        Aabb::new(lo, hi).loosened(self.slack + 1e-6)
    }

    fn mass_properties(&self, density: Real) -> MassProperties {
        self.hull.mass_properties(density)
    }

    fn shape_type(&self) -> ShapeType {
        ShapeType::Custom
    }

    fn as_typed_shape(&self) -> TypedShape<'_> {
        TypedShape::Custom(self)
    }

    fn ccd_thickness(&self) -> Real {
        self.hull.ccd_thickness()
    }

    fn ccd_angular_thickness(&self) -> Real {
        self.hull.ccd_angular_thickness()
    }

    fn is_convex(&self) -> bool {
        true
    }

    fn as_support_map(&self) -> Option<&dyn SupportMap> {
        Some(&self.hull as &dyn SupportMap)
    }

    fn as_polygonal_feature_map(&self) -> Option<(&dyn PolygonalFeatureMap, Real)> {
        self.hull.as_polygonal_feature_map()
    }

    fn feature_normal_at_point(
        &self,
        subshape: SubShapeId,
        feature: FeatureId,
        point: Vector,
    ) -> Option<Vector> {
        self.hull.feature_normal_at_point(subshape, feature, point)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::read_stl_vertices;
    use rapier3d::math::Rotation;

    fn link1() -> ConvexPolyhedron {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../assets/robots/panda/meshes/link1.stl");
        let v = read_stl_vertices(&std::fs::read(path).unwrap()).unwrap();
        let points: Vec<Vector> = v.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
        let reduced =
            simplified_hull_points(&points, super::super::hull_simplify::HULL_TOLERANCE).unwrap();
        ConvexPolyhedron::from_convex_hull(&reduced).unwrap()
    }

    #[test]
    fn the_cheap_box_contains_the_exact_box_and_is_at_most_the_tolerance_wider() {
        let hull = link1();
        let wrapped = RobotHull::new(hull.clone());
        assert!(
            wrapped.coarse_points().len() * 3 < hull.points().len(),
            "{} of {} vertices",
            wrapped.coarse_points().len(),
            hull.points().len()
        );
        // Poses on a deterministic spread of axes and angles.
        for k in 0..200 {
            let f = k as f32;
            let axis =
                Vector::new((f * 0.37).sin(), (f * 0.91).cos(), (f * 0.13).sin() + 0.2).normalize();
            let pose = Pose::from_parts(
                Vector::new(0.3 * (f * 0.7).sin(), -0.2, 0.9 + 0.01 * f),
                Rotation::from_axis_angle(axis, f * 0.173),
            );
            let exact = hull.compute_aabb(&pose);
            let cheap = wrapped.compute_aabb(&pose);
            assert!(cheap.contains(&exact), "pose {k}: {cheap:?} vs {exact:?}");
            let wider = (exact.mins - cheap.mins).max(cheap.maxs - exact.maxs);
            assert!(
                wider.max_element() <= AABB_TOLERANCE + 1e-5,
                "pose {k}: {wider:?} wider"
            );
        }
    }

    #[test]
    fn queries_are_the_hulls_own() {
        let hull = link1();
        let wrapped = RobotHull::new(hull.clone());
        let shape: &dyn Shape = &wrapped;
        assert!(std::ptr::eq(
            convex_polyhedron(shape).unwrap(),
            wrapped.hull()
        ));
        assert!(matches!(
            typed_shape(shape),
            TypedShape::ConvexPolyhedron(_)
        ));
        for p in [
            Vector::new(0.0, 0.0, 0.0),
            Vector::new(0.2, 0.1, -0.1),
            Vector::new(-0.05, 0.3, 0.1),
        ] {
            let (a, b) = (
                wrapped.project_local_point(p, true),
                hull.project_local_point(p, true),
            );
            assert_eq!((a.point, a.is_inside), (b.point, b.is_inside));
        }
        let ray = Ray::new(Vector::new(1.0, 0.02, 0.0), Vector::new(-1.0, 0.0, 0.0));
        assert_eq!(
            wrapped.cast_local_ray(&ray, 10.0, true),
            hull.cast_local_ray(&ray, 10.0, true)
        );
        let dir = Vector::new(0.3, -0.5, 0.8).normalize();
        assert_eq!(
            wrapped.local_support_point(dir),
            hull.local_support_point(dir)
        );
        assert_eq!(
            shape.mass_properties(1000.0).mass(),
            hull.mass_properties(1000.0).mass()
        );
    }
}
