//! Seeded sampling of initial object poses from the scene's init regions (LIBERO's
//! `UniformRandomSampler` on table regions, `ObjectBasedSampler` for "on another object").

use super::shapes::{rotation_wxyz, top_height};
use crate::error::SimError;
use crate::scene::{SceneFile, validate_inscribed_radius};
use rand::Rng;
use rapier3d::prelude::*;

/// Gap (m) left under each object at spawn; objects then settle during reset.
const DROP_CLEARANCE: f32 = 0.002;
const MAX_TRIES: u32 = 200;

/// Initial pose of every object, in `scene.objects` order.
pub(crate) fn sample<R: Rng>(scene: &SceneFile, rng: &mut R) -> Result<Vec<Pose>, SimError> {
    let top = scene.table.top_height;
    let mut poses: Vec<Option<Pose>> = vec![None; scene.objects.len()];
    let index = |name: &str| {
        scene
            .objects
            .iter()
            .position(|o| o.name == name)
            .expect("validated")
    };
    // Table regions first, in file order, with rejection of overlapping footprints.
    for e in scene.init.iter().filter(|e| e.region.is_some()) {
        let i = index(&e.object);
        let region = scene
            .regions
            .iter()
            .find(|r| Some(&r.name) == e.region.as_ref())
            .expect("validated");
        let r_i = validate_inscribed_radius(&scene.objects[i].shape);
        let mut tries = 0;
        let pose = loop {
            tries += 1;
            let [x0, y0, x1, y1] = region.rect;
            let x = if x1 > x0 {
                rng.random_range(x0..=x1)
            } else {
                x0
            };
            let y = if y1 > y0 {
                rng.random_range(y0..=y1)
            } else {
                y0
            };
            let yaw = if region.yaw[1] > region.yaw[0] {
                rng.random_range(region.yaw[0]..=region.yaw[1])
            } else {
                region.yaw[0]
            };
            let spawn = spawn_pose(&scene.objects[i]);
            let free = poses.iter().enumerate().all(|(j, p)| match p {
                Some(p) => {
                    let r_j = validate_inscribed_radius(&scene.objects[j].shape);
                    let d = (p.translation.x - x).hypot(p.translation.y - y);
                    d >= r_i + r_j
                }
                None => true,
            });
            if free {
                // Imported objects keep LIBERO's spawn height and orientation; the region's yaw
                // range turns them about world z around its middle.
                if let Some(sp) = spawn {
                    let turn = yaw - 0.5 * (region.yaw[0] + region.yaw[1]);
                    break Pose::from_parts(
                        Vector::new(x, y, sp.translation.z),
                        Rotation::from_axis_angle(Vector::Z, turn) * sp.rotation,
                    );
                }
                break Pose::from_parts(
                    Vector::new(x, y, top + DROP_CLEARANCE),
                    Rotation::from_axis_angle(Vector::Z, yaw),
                );
            }
            if tries >= MAX_TRIES {
                return Err(SimError::Placement {
                    scene: scene.name.clone(),
                    object: e.object.clone(),
                    tries,
                });
            }
        };
        poses[i] = Some(pose);
    }
    // Objects with neither a region nor a support start at their spawn pose.
    for e in scene
        .init
        .iter()
        .filter(|e| e.region.is_none() && e.on.is_none())
    {
        let i = index(&e.object);
        poses[i] = spawn_pose(&scene.objects[i]);
    }
    // Stacked objects: repeatedly place those whose support is placed (validation rules out cycles).
    while poses.iter().any(Option::is_none) {
        for e in scene.init.iter().filter(|e| e.on.is_some()) {
            let i = index(&e.object);
            let s = index(e.on.as_deref().expect("filtered"));
            if poses[i].is_some() {
                continue;
            }
            if let Some(base) = poses[s]
                && let Some(sp) = spawn_pose(&scene.objects[i])
            {
                poses[i] = Some(Pose::from_parts(
                    Vector::new(base.translation.x, base.translation.y, sp.translation.z),
                    sp.rotation,
                ));
            } else if let Some(base) = poses[s] {
                let z = base.translation.z + top_height(&scene.objects[s].shape) + DROP_CLEARANCE;
                poses[i] = Some(Pose::from_parts(
                    Vector::new(base.translation.x, base.translation.y, z),
                    base.rotation,
                ));
            }
        }
    }
    Ok(poses.into_iter().map(|p| p.expect("all placed")).collect())
}

/// LIBERO's spawn pose of an imported object.
pub(crate) fn spawn_pose(o: &crate::scene::ObjectSpec) -> Option<Pose> {
    let p = o.spawn_position?;
    let q = o.spawn_quat.unwrap_or([1.0, 0.0, 0.0, 0.0]);
    Some(Pose::from_parts(Vector::from(p), rotation_wxyz(q)))
}
