//! Prints a per-step trace of the scripted expert (phase, site, object, fingers, action) for
//! one seeded episode: `cargo run --release --example trace_expert -- SCENE SEED [EVERY]`.
use phaselora_gym::Env;
use phaselora_sim::scripted::PickPlace;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let scene = a
        .get(1)
        .map(String::as_str)
        .unwrap_or("scenes/libero_spatial_0.toml");
    let seed: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    let every: usize = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let mut env = phaselora_sim::make(scene)?;
    let (mut obs, _) = env.reset(Some(seed), None)?;
    let mut x = PickPlace::for_scene(&env.inner().scene().spec).expect("on goal");
    let obj_name = env.inner().scene().spec.goal[0].args[0].clone();
    for t in 0.. {
        let act = x.act(&obs);
        if t % every == 0 {
            let o = obs.object(&obj_name).unwrap().position;
            let s = obs.grasp_site_position;
            println!(
                "{t:3} {:?} site [{:.3} {:.3} {:.3}] obj [{:.3} {:.3} {:.3}] fing {:.4} cmd {:.2} act [{:.2} {:.2} {:.2} {:.2} {:.2} {:.2} {:.0}]",
                x.phase(),
                s[0],
                s[1],
                s[2],
                o[0],
                o[1],
                o[2],
                obs.finger_positions[0],
                obs.gripper_command,
                act[0],
                act[1],
                act[2],
                act[3],
                act[4],
                act[5],
                act[6]
            );
        }
        let st = env.step(&act)?;
        obs = st.obs;
        if st.terminated || st.truncated {
            println!("end at {t}: success {}", st.terminated);
            break;
        }
    }
    Ok(())
}
