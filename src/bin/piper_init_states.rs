//! Generates the fixed initial states of the Piper tasks (`scenes/piper_real/`), once: state k
//! is the seeded layout of `reset(seed = k)` after the reset's settling steps, written in the
//! init-state format of LIBERO's exported states (`assets/libero/init_states/README.md`), so
//! that `reset(options = {init_state: k})` reproduces it exactly whatever the sampler becomes.
//!
//! `cargo run --release --bin piper_init_states -- [--scenes scenes/piper_real] [--n 50]`
//! writes `<scene stem>.init.json` beside every scene; the scenes name them in `init_states`.

use anyhow::{Context, Result};
use clap::Parser;
use phaselora_gym::Env;
use phaselora_sim::TabletopEnv;
use serde_json::{Value, json};
use std::path::PathBuf;

/// Generate the Piper tasks' fixed initial states.
#[derive(Parser, Debug)]
struct Args {
    /// Folder of the Piper scenes.
    #[arg(long, default_value = "scenes/piper_real")]
    scenes: PathBuf,
    /// States per task.
    #[arg(long, default_value_t = 50)]
    n: u64,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&args.scenes)
        .with_context(|| args.scenes.display().to_string())?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    for path in paths {
        let mut env =
            TabletopEnv::from_file(&path).with_context(|| format!("loading {}", path.display()))?;
        let mut states = Vec::new();
        for k in 0..args.n {
            let (obs, _) = env.reset(Some(k), None)?;
            let world = env.world().context("reset")?;
            let objects: serde_json::Map<String, Value> = world
                .objects()
                .iter()
                .map(|o| {
                    let p = world.bodies()[o.body].position();
                    let (t, r) = (p.translation, p.rotation);
                    (
                        o.name.clone(),
                        json!({"pos": [t.x as f64, t.y as f64, t.z as f64],
                               "quat_wxyz": [r.w as f64, r.x as f64, r.y as f64, r.z as f64]}),
                    )
                })
                .collect();
            let n_arm = env.scene().spec.robot.initial_joints.len();
            states.push(json!({
                "robot_joints": obs.joint_positions.iter().take(n_arm).map(|&v| v as f64).collect::<Vec<_>>(),
                "gripper_joints": obs.finger_positions.iter().map(|&v| v as f64).collect::<Vec<_>>(),
                "objects": objects,
                "fixtures": {},
                "fixture_joints": {},
                "success": world.success(),
                "seed": k,
            }));
        }
        let spec = &env.scene().spec;
        let out = path.with_extension("init.json");
        let body = json!({
            "suite": spec.suite, "name": spec.name, "language": spec.instruction,
            "source": format!("cargo run --release --bin piper_init_states (reset(seed = k) of {}, k = 0..{})",
                path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(), args.n),
            "frames": "world frame of the scene; object poses are body origins (bottom centres); quaternions w,x,y,z",
            "init_states": states,
        });
        std::fs::write(&out, serde_json::to_string(&body)? + "\n")
            .with_context(|| out.display().to_string())?;
        eprintln!("{}: {} states", out.display(), args.n);
    }
    Ok(())
}
