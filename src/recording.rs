//! Glue between the simulator / policy and the Rerun recorder (`phaselora-viz`): collider
//! meshes and poses of a world, per-step data of an observation, and per-query update-direction
//! distances d_t of a policy.

use phaselora_policy::adapters::AdapterKind;
use phaselora_policy::analysis::update_direction::{
    LayerUpdate, direction_distance, expert_updates,
};
use phaselora_policy::inference::policy::Policy;
use phaselora_sim::World;
use phaselora_sim::rapier3d::parry::shape::{Shape, TypedShape};
use phaselora_sim::rapier3d::prelude::Pose as RPose;
use phaselora_viz::{DirectionInfo, MeshData, Pose};

/// Segments around round shapes in the 3D view.
const ROUND: u32 = 16;

fn pose(p: &RPose) -> Pose {
    Pose {
        translation: p.translation.into(),
        rotation: [p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w],
    }
}

/// The leaf shapes of a world's colliders (compounds walked part by part), with world poses.
fn leaves(world: &World) -> Vec<(&dyn Shape, RPose, [f32; 3])> {
    let mut out = Vec::new();
    for v in world.visual_shapes() {
        match v.shape.as_typed_shape() {
            TypedShape::Compound(c) => {
                for (local, part) in c.shapes() {
                    out.push((part.as_ref(), v.pose * *local, v.color));
                }
            }
            _ => out.push((v.shape, v.pose, v.color)),
        }
    }
    out
}

/// One triangle mesh (local frame) per leaf collider shape; boxes stand in for shapes without
/// a tessellation (height fields, ...).
pub fn scene_meshes(world: &World) -> Vec<MeshData> {
    leaves(world)
        .into_iter()
        .map(|(shape, _, color)| {
            let (pts, tris) = match shape.as_typed_shape() {
                TypedShape::Cuboid(c) => c.to_trimesh(),
                TypedShape::ConvexPolyhedron(p) => p.to_trimesh(),
                TypedShape::TriMesh(m) => (m.vertices().to_vec(), m.indices().to_vec()),
                TypedShape::Ball(b) => b.to_trimesh(ROUND, ROUND / 2),
                TypedShape::Capsule(c) => c.to_trimesh(ROUND, ROUND / 4),
                TypedShape::Cylinder(c) => c.to_trimesh(ROUND),
                _ => {
                    let aabb = shape.compute_local_aabb();
                    let half = 0.5 * (aabb.maxs - aabb.mins);
                    let centre = 0.5 * (aabb.maxs + aabb.mins);
                    let (p, t) =
                        phaselora_sim::rapier3d::parry::shape::Cuboid::new(half).to_trimesh();
                    (p.into_iter().map(|x| x + centre).collect(), t)
                }
            };
            MeshData {
                vertices: pts.into_iter().map(|p| p.into()).collect(),
                triangles: tris,
                color,
            }
        })
        .collect()
}

/// World pose of every mesh of [`scene_meshes`], same order.
pub fn scene_poses(world: &World) -> Vec<Pose> {
    leaves(world).iter().map(|(_, p, _)| pose(p)).collect()
}

/// The grasp site's pose.
pub fn ee_pose(obs: &phaselora_sim::Observation) -> Pose {
    Pose {
        translation: obs.grasp_site_position,
        rotation: obs.grasp_site_quaternion,
    }
}

/// Per-query d_t of a policy (paper eq. 13, via the r x r Gram form of
/// `phaselora_policy::analysis::update_direction`), against the previous query of the episode.
pub struct DirectionTracker {
    kind: Option<AdapterKind>,
    reference: bool,
    layers: Vec<(String, LayerUpdate)>,
    prev: Option<(f32, f32)>,
}

impl DirectionTracker {
    /// The descriptor-dependent layers of `policy` (none for static adapters).
    pub fn new(policy: &Policy) -> Self {
        let adapter = policy.cfg.adapter.as_ref();
        Self {
            kind: adapter.map(|a| a.kind),
            reference: adapter.map(|a| a.reference_route_modes).unwrap_or(false),
            layers: expert_updates(&policy.model),
            prev: None,
        }
    }

    /// Adapted layer names, in order.
    pub fn layer_names(&self) -> Vec<String> {
        self.layers.iter().map(|(n, _)| n.clone()).collect()
    }

    /// What the recorder should say about d_t.
    pub fn info(&self) -> DirectionInfo {
        let adapter = self
            .kind
            .map(|k| k.name().to_owned())
            .unwrap_or_else(|| "none".to_owned());
        if self.layers.is_empty() {
            DirectionInfo::Static { adapter }
        } else {
            DirectionInfo::Layers {
                adapter,
                layers: self.layer_names(),
            }
        }
    }

    /// Starts an episode.
    pub fn reset(&mut self) {
        self.prev = None;
    }

    /// d_t per layer for a query with descriptors `(p, e)`; `None` at the episode's first query
    /// or for a policy without descriptors. Static adapters give an empty vector (d_t = 0).
    pub fn query(&mut self, p: Option<f32>, e: Option<f32>) -> Option<Vec<f32>> {
        let cur = match (p, e) {
            (Some(p), Some(e)) => (p, e),
            _ => {
                let first = self.prev.is_none();
                self.prev = Some((0.0, 0.0));
                return if first { None } else { Some(Vec::new()) };
            }
        };
        let prev = self.prev.replace(cur)?;
        let kind = self.kind?;
        Some(
            self.layers
                .iter()
                .map(|(_, u)| {
                    let (a, bs) = u.factors(kind, prev.0, prev.1, self.reference);
                    let (_, bt) = u.factors(kind, cur.0, cur.1, self.reference);
                    direction_distance(&a, &bt, &bs)
                })
                .collect(),
        )
    }
}
