//! LIBERO scenes as the importer generates them, shared by `import_libero`, `rollout` and the
//! regeneration test.

use anyhow::Result;
use phaselora_libero::{Generated, Source};
use std::path::{Path, PathBuf};

/// What generated files say generated them.
pub const GENERATOR: &str = "`cargo run --release --bin import_libero` (crates/libero)";

/// Every scene, from the vendored sources at `source` (`assets/libero`). Scene files refer to
/// the init-state files relative to `scenes/libero/<suite>/`.
pub fn generate(source: &Path) -> Result<Vec<Generated>> {
    let src = Source {
        root: source.to_owned(),
    };
    Ok(src.generate_all(GENERATOR, "../../../assets/libero/init_states")?)
}

/// The scene file of task `id` of `suite` under `scenes_root` (`scenes/libero`).
pub fn scene_path(scenes_root: &Path, suite: &str, id: usize) -> Result<PathBuf> {
    let dir = scenes_root.join(suite);
    let found = phaselora_sim::scene::numbered_scene_file(&dir, id).map_err(|e| {
        anyhow::anyhow!(
            "{}: {e} (known suites: {:?})",
            dir.display(),
            phaselora_libero::SUITES
        )
    })?;
    found.ok_or_else(|| {
        anyhow::anyhow!(
            "{}: no task {id} (files are named {id:02}_<task>.toml)",
            dir.display()
        )
    })
}

use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::rapier3d::parry;
use phaselora_sim::rapier3d::prelude::*;
use phaselora_sim::{TabletopEnv, World};

/// openpi's `num_steps_wait`: LIBERO's objects fall and settle during these no-op steps.
pub const WAIT_STEPS: usize = 10;
/// openpi's `LIBERO_DUMMY_ACTION`.
pub const DUMMY_ACTION: [f32; 7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];

/// How a fixed initial state settles in our world.
#[derive(Debug, Clone, Default)]
pub struct SettleReport {
    /// Deepest interpenetration between bodies at the init state (m, >= 0).
    pub max_penetration: f32,
    /// The colliding pair of `max_penetration` (owner names).
    pub penetration_pair: String,
    /// Goal at the init state.
    pub goal_at_init: bool,
    /// Goal after the wait steps.
    pub goal_after_wait: bool,
    /// Largest horizontal drift of an object after the wait steps (m) and its name.
    pub max_xy_drift: (f32, String),
    /// Largest tilt change of an object (rad) and its name.
    pub max_tilt_change: (f32, String),
    /// Largest drop of an object (m, exported z minus settled z) and its name.
    pub max_drop: (f32, String),
    /// Largest |vertical| velocity at the end (m/s): objects should be at rest.
    pub max_speed: f32,
    /// Largest articulated-joint change (slides m, hinges rad) and its joint.
    pub max_joint_change: (f32, String),
}

fn owner_of(world: &World, body: RigidBodyHandle) -> String {
    if let Some(o) = world.objects().iter().find(|o| o.body == body) {
        return o.name.clone();
    }
    if let Some(f) = world
        .fixtures()
        .iter()
        .find(|f| f.housing == body || f.parts.iter().any(|p| p.body == body))
    {
        return f.name.clone();
    }
    if world.colliders()[world.table_collider()].parent() == Some(body) {
        return "table".into();
    }
    "robot".into()
}

/// Deepest penetration between colliders of different owners (robot links count as one owner
/// only with themselves: robot-robot pairs are skipped).
pub fn max_penetration(world: &World) -> (f32, String) {
    let cols: Vec<(ColliderHandle, &Collider)> = world.colliders().iter().collect();
    let mut best = (0.0f32, String::new());
    for (i, (_, a)) in cols.iter().enumerate() {
        let (Some(pa), aabb_a) = (a.parent(), a.compute_aabb()) else {
            continue;
        };
        for (_, b) in &cols[i + 1..] {
            let Some(pb) = b.parent() else { continue };
            if pa == pb || !aabb_a.intersects(&b.compute_aabb()) {
                continue;
            }
            // Two fixed bodies (table, fixture housings) never interact, in MuJoCo as here.
            if !world.bodies()[pa].is_dynamic() && !world.bodies()[pb].is_dynamic() {
                continue;
            }
            let (oa, ob) = (owner_of(world, pa), owner_of(world, pb));
            if oa == ob {
                continue;
            }
            // World and robot groups: the robot does not collide with itself.
            if !a.collision_groups().test(b.collision_groups()) {
                continue;
            }
            if let Ok(Some(c)) =
                parry::query::contact(a.position(), a.shape(), b.position(), b.shape(), 0.0)
                && -c.dist > best.0
            {
                best = (-c.dist, format!("{oa} / {ob}"));
            }
        }
    }
    best
}

fn tilt(q: Rotation) -> f32 {
    // Angle between the body's z axis and world z.
    (q * Vector::Z).dot(Vector::Z).clamp(-1.0, 1.0).acos()
}

/// Resets `env` to fixed initial state `k`, measures penetration and the goal, runs LIBERO's
/// wait steps and measures how far objects and joints moved.
pub fn settle(env: &mut TabletopEnv, k: usize) -> Result<SettleReport> {
    let mut opts = Info::new();
    opts.insert("init_state".into(), InfoValue::Int(k as i64));
    env.reset(Some(7), Some(&opts))?;
    let states = env.init_states()?;
    let state = &states.init_states[k];
    let world = env.world().expect("reset");
    let mut r = SettleReport::default();
    (r.max_penetration, r.penetration_pair) = max_penetration(world);
    r.goal_at_init = world.success();
    for _ in 0..WAIT_STEPS {
        env.step(&DUMMY_ACTION)?;
    }
    let world = env.world().expect("reset");
    r.goal_after_wait = world.success();
    for o in world.objects() {
        let b = &world.bodies()[o.body];
        let p = state.objects[&o.name].to_pose();
        let now = b.position();
        let dxy = (now.translation - p.translation).truncate().length();
        if dxy >= r.max_xy_drift.0 {
            r.max_xy_drift = (dxy, o.name.clone());
        }
        let dt = (tilt(now.rotation) - tilt(p.rotation)).abs();
        if dt >= r.max_tilt_change.0 {
            r.max_tilt_change = (dt, o.name.clone());
        }
        let drop = p.translation.z - now.translation.z;
        if drop >= r.max_drop.0 {
            r.max_drop = (drop, o.name.clone());
        }
        r.max_speed = r.max_speed.max(b.linvel().length());
    }
    for f in world.fixtures() {
        for part in &f.parts {
            let key = format!("{}_{}", f.name, part.joint);
            let q0 = state.fixture_joints.get(&key).copied().unwrap_or(0.0) as f32;
            let q = part.position(world.multibody_joints()).unwrap_or(f32::NAN);
            let d = (q - q0).abs();
            // A NaN (unreadable joint) counts as the worst change.
            if d.is_nan() || d >= r.max_joint_change.0 {
                r.max_joint_change = (d, key);
            }
        }
    }
    Ok(r)
}
