//! LIBERO-specific modes of `rollout`: the task list and the step-by-step replay of a recorded
//! action list for cross-checks against LIBERO itself.

use anyhow::{Context, Result, bail};
use phaselora::libero_scenes::{DUMMY_ACTION, WAIT_STEPS};
use phaselora_gym::{Env, Info, InfoValue};
use std::path::Path;

/// Where the generated LIBERO scenes live (`import_libero` writes them).
pub const LIBERO_SCENES: &str = "scenes/libero";

/// Prints every LIBERO task: suite, id, instruction (tab-separated).
pub fn list_tasks() -> Result<()> {
    for suite in phaselora_libero::SUITES {
        for id in 0.. {
            let Ok(path) =
                phaselora::libero_scenes::scene_path(Path::new(LIBERO_SCENES), suite, id)
            else {
                break;
            };
            let scene = phaselora_sim::Scene::load(&path)?;
            println!("{suite}\t{id}\t{}", scene.spec.instruction);
        }
    }
    Ok(())
}

/// LIBERO's wait steps, then the given actions; one JSON line per step in LIBERO's frames:
/// `robot0_eef_pos` is the grip site, `robot0_eef_quat` the `right_hand` body (x, y, z, w),
/// object poses are their root bodies (x, y, z; quaternion x, y, z, w).
pub fn replay(
    env: &mut phaselora_sim::TabletopEnv,
    actions: &Path,
    init_state: Option<usize>,
    seed: u64,
) -> Result<()> {
    let text = std::fs::read_to_string(actions)
        .with_context(|| format!("reading {}", actions.display()))?;
    let list: Vec<Vec<f32>> = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: expected a JSON list of 7-number lists",
            actions.display()
        )
    })?;
    if let Some((i, a)) = list.iter().enumerate().find(|(_, a)| a.len() != 7) {
        bail!(
            "{}: action {i} has {} entries, expected 7",
            actions.display(),
            a.len()
        );
    }
    let mut opts = Info::new();
    if let Some(k) = init_state {
        opts.insert("init_state".into(), InfoValue::Int(k as i64));
    }
    env.reset(Some(seed), Some(&opts))?;
    let all: Vec<Vec<f32>> = std::iter::repeat_n(DUMMY_ACTION.to_vec(), WAIT_STEPS)
        .chain(list)
        .collect();
    for (t, a) in all.iter().enumerate() {
        let step = env.step(a)?;
        let w = env.world().context("reset")?;
        let hand = w
            .robot_frame_pose("right_hand")
            .unwrap_or_else(|| w.robot().site_pose(w.bodies()));
        let objects: serde_json::Map<String, serde_json::Value> = step
            .obs
            .objects
            .iter()
            .map(|o| {
                (
                    o.name.clone(),
                    serde_json::json!({"pos": o.position, "quat_xyzw": o.quaternion}),
                )
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({
                "step": t, "wait": t < WAIT_STEPS, "action": a,
                "joint_pos": step.obs.joint_positions, "gripper_qpos": step.obs.finger_positions,
                "eef_pos": step.obs.grasp_site_position,
                "eef_quat_xyzw": [hand.rotation.x, hand.rotation.y, hand.rotation.z, hand.rotation.w],
                "objects": objects, "success": step.terminated,
            })
        );
    }
    Ok(())
}
