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
use phaselora_sim::rapier3d::prelude::{ColliderHandle, Pose as RPose};
use phaselora_viz::{DirectionInfo, MeshData, Pose};
use std::collections::HashMap;

/// Segments around round shapes in the 3D view.
const ROUND: u32 = 16;

fn pose(p: &RPose) -> Pose {
    Pose {
        translation: p.translation.into(),
        rotation: [p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w],
    }
}

/// Keeps entity-path characters: ASCII alphanumerics, `_`, `-`; others become `_`.
fn clean(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// What each collider belongs to, by collider index: `robot/<link>`, `objects/<name>`,
/// `fixtures/<name>`, `table`, else `other`.
fn owners(world: &World) -> HashMap<u32, String> {
    let mut m = HashMap::new();
    let mut put = |h: &ColliderHandle, owner: String| {
        m.entry(h.into_raw_parts().0).or_insert(owner);
    };
    put(&world.table_collider(), "table".to_owned());
    for l in &world.robot().loaded.links {
        for h in &l.colliders {
            put(h, format!("robot/{}", clean(&l.name)));
        }
    }
    for o in world.objects() {
        for h in &o.colliders {
            put(h, format!("objects/{}", clean(&o.name)));
        }
    }
    for f in world.fixtures() {
        for h in &f.colliders {
            put(h, format!("fixtures/{}", clean(&f.name)));
        }
    }
    m
}

/// One leaf shape of a collider: shape, world pose, colour and entity name.
type Leaf<'a> = (&'a dyn Shape, RPose, [f32; 3], String);

/// The leaf shapes of a world's colliders (compounds walked part by part), with world poses
/// and names `<owner>/<k>` (k counts the owner's leaves: `robot/link3/0`, `table/0`).
fn leaves(world: &World) -> Vec<Leaf<'_>> {
    let owner = owners(world);
    let mut count: HashMap<String, usize> = HashMap::new();
    let mut name = |id: u32| {
        let o = owner
            .get(&id)
            .cloned()
            .unwrap_or_else(|| "other".to_owned());
        let k = count.entry(o.clone()).or_default();
        *k += 1;
        format!("{o}/{}", *k - 1)
    };
    let mut out = Vec::new();
    for v in world.visual_shapes() {
        match v.shape.as_typed_shape() {
            TypedShape::Compound(c) => {
                for (local, part) in c.shapes() {
                    out.push((part.as_ref(), v.pose * *local, v.color, name(v.id)));
                }
            }
            _ => out.push((v.shape, v.pose, v.color, name(v.id))),
        }
    }
    out
}

/// One triangle mesh (local frame) per leaf collider shape, named by the robot link, object or
/// fixture it belongs to; boxes stand in for shapes without a tessellation (height fields, ...).
pub fn scene_meshes(world: &World) -> Vec<MeshData> {
    leaves(world)
        .into_iter()
        .map(|(shape, _, color, name)| {
            let (pts, tris) = match phaselora_sim::phaselora_urdf::typed_shape(shape) {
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
                name,
                vertices: pts.into_iter().map(|p| p.into()).collect(),
                triangles: tris,
                color,
            }
        })
        .collect()
}

/// World pose of every mesh of [`scene_meshes`], same order.
pub fn scene_poses(world: &World) -> Vec<Pose> {
    leaves(world).iter().map(|(_, p, _, _)| pose(p)).collect()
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
