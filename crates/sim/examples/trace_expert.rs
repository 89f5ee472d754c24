//! Traces the scripted expert: phase, action, grasp site, fingers and the first object every
//! N steps. Usage: trace_expert [SCENE] [EVERY] [SEED]
use phaselora_gym::Env;
use phaselora_sim::{TabletopEnv, scripted::PickPlace};
fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or("scenes/piper_red_cube.toml".into());
    let every: usize = std::env::args()
        .nth(2)
        .map(|s| s.parse().unwrap())
        .unwrap_or(5);
    let mut env = TabletopEnv::from_file(&path).unwrap();
    let seed: u64 = std::env::args()
        .nth(3)
        .map(|s| s.parse().unwrap())
        .unwrap_or(0);
    let (mut obs, _) = env.reset(Some(seed), None).unwrap();
    let mut ex = PickPlace::for_scene(&env.scene().spec).unwrap();
    for t in 0..220 {
        let a = ex.act(&obs);
        let s = env.step(&a).unwrap();
        if t % every == 0 {
            let o = &s.obs.objects[0];
            println!(
                "t{t:3} {:?} a {:?} site {:?} fing {:?} obj {:?} clip {:?}",
                ex.phase(),
                a.map(|v| (v * 100.0).round() / 100.0),
                s.obs
                    .grasp_site_position
                    .map(|v| (v * 1000.0).round() / 1000.0),
                s.obs
                    .finger_positions
                    .iter()
                    .map(|v| (v * 1000.0).round() / 1000.0)
                    .collect::<Vec<_>>(),
                o.position.map(|v| (v * 1000.0).round() / 1000.0),
                s.info.get("torque_clipped")
            );
        }
        if t % every == 0 {
            println!(
                "   q {:?}",
                s.obs
                    .joint_positions
                    .iter()
                    .map(|v| (v * 1000.0).round() / 1000.0)
                    .collect::<Vec<_>>()
            );
        }
        obs = s.obs;
        if s.terminated {
            println!("success at {t}");
            break;
        }
    }
}
