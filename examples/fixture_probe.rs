//! Prints what the goal-driven expert sees of a scene's moving parts (joint position, axis,
//! handle, push point) at fixed initial state 0: `cargo run --release --example fixture_probe
//! -- SCENE.toml`.

use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::TabletopEnv;
use phaselora_sim::expert::articulate::{handle, part_view, push_point};

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).unwrap_or_default();
    let mut env = TabletopEnv::from_file(&path)?;
    let mut opts = Info::new();
    opts.insert("init_state".into(), InfoValue::Int(0));
    let (obs, _) = env.reset(Some(0), Some(&opts))?;
    println!("site {:?}", obs.grasp_site_position);
    let world = env.world().expect("reset");
    for f in &world.scene().spec.fixtures {
        for p in &f.parts {
            let Some(v) = part_view(world, &f.name, &p.joint) else {
                continue;
            };
            println!(
                "{} {} q {:.3} axis {:?} anchor {:?}",
                f.name, p.joint, v.q, v.axis, v.anchor
            );
            for b in &v.boxes {
                println!(
                    "   box {:?} {:?}",
                    b.0.map(|x| (x * 1000.0).round() / 1000.0),
                    b.1.map(|x| (x * 1000.0).round() / 1000.0)
                );
            }
            for s in [1.0f32, -1.0] {
                println!("   handle({s}) {:?}", handle(&v, s));
                println!("   push_point({s}) {:?}", push_point(&v, s));
            }
        }
    }
    for o in &obs.objects {
        println!("object {} {:?}", o.name, o.position);
    }
    Ok(())
}
