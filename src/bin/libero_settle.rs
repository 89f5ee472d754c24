//! Checks LIBERO's fixed initial states in our world: interpenetration at the state, the goal,
//! and how far objects and articulated joints move during LIBERO's 10 wait steps.

use anyhow::Result;
use clap::Parser;
use phaselora::libero_scenes::{scene_path, settle};
use phaselora_sim::{Scene, TabletopEnv};
use std::path::PathBuf;
use std::sync::Arc;

/// Settle report of LIBERO init states: one JSON line per (task, state), then a summary line.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Args {
    /// Suites (comma separated).
    #[arg(
        long,
        default_value = "libero_spatial,libero_object,libero_goal,libero_10"
    )]
    suites: String,
    /// Only this task id (default: all of each suite).
    #[arg(long)]
    task: Option<usize>,
    /// Number of init states per task, from 0.
    #[arg(long, default_value_t = 1)]
    states: usize,
    /// Robot URDF to use instead of the scene's (for checks before the Panda is present).
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Scenes root.
    #[arg(long, default_value = "scenes/libero")]
    scenes: PathBuf,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let mut worst = (0.0f32, 0.0f32, 0.0f32, String::new());
    for suite in args.suites.split(',') {
        let ids: Vec<usize> = match args.task {
            Some(t) => vec![t],
            None => (0..)
                .take_while(|&i| scene_path(&args.scenes, suite, i).is_ok())
                .collect(),
        };
        for id in ids {
            let mut scene = Scene::load(scene_path(&args.scenes, suite, id)?)?;
            if let Some(u) = &args.urdf {
                scene.urdf_path = u.clone();
            }
            let mut env = TabletopEnv::new(Arc::new(scene))?;
            for k in 0..args.states {
                let r = settle(&mut env, k)?;
                println!(
                    "{{\"suite\":\"{suite}\",\"task\":{id},\"state\":{k},\"penetration_mm\":{:.2},\"pair\":\"{}\",\"goal_init\":{},\"goal_after\":{},\"xy_drift_mm\":{:.2},\"xy_obj\":\"{}\",\"tilt_deg\":{:.2},\"tilt_obj\":\"{}\",\"drop_mm\":{:.1},\"drop_obj\":\"{}\",\"speed\":{:.4},\"joint_change\":{:.4},\"joint\":\"{}\"}}",
                    r.max_penetration * 1e3,
                    r.penetration_pair,
                    r.goal_at_init,
                    r.goal_after_wait,
                    r.max_xy_drift.0 * 1e3,
                    r.max_xy_drift.1,
                    r.max_tilt_change.0.to_degrees(),
                    r.max_tilt_change.1,
                    r.max_drop.0 * 1e3,
                    r.max_drop.1,
                    r.max_speed,
                    r.max_joint_change.0,
                    r.max_joint_change.1
                );
                if r.max_xy_drift.0 > worst.0 {
                    worst.0 = r.max_xy_drift.0;
                    worst.3 = format!("{suite}[{id}] state {k} {}", r.max_xy_drift.1);
                }
                worst.1 = worst.1.max(r.max_penetration);
                worst.2 = worst.2.max(r.max_joint_change.0);
            }
        }
    }
    println!(
        "{{\"summary\":true,\"max_xy_drift_mm\":{:.2},\"where\":\"{}\",\"max_penetration_mm\":{:.2},\"max_joint_change\":{:.4}}}",
        worst.0 * 1e3,
        worst.3,
        worst.1 * 1e3,
        worst.2
    );
    Ok(())
}
