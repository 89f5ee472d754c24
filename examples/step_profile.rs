//! Per-control-step cost of a scene under seeded random actions (as `bench_sim`'s): wall time,
//! awake dynamic bodies, contact pairs, touching pairs and solver contacts after each step, and
//! the fastest-moving non-robot body: `cargo run --release --example step_profile -- SCENE.toml
//! [STEPS] [SEED]` (init state 0 where the scene has fixed states).

use phaselora_gym::{Env, Info, InfoValue};
use phaselora_sim::TabletopEnv;
use rand::{Rng, SeedableRng, rngs::StdRng};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_default();
    let steps: usize = args.next().map_or(Ok(40), |s| s.parse())?;
    let seed: u64 = args.next().map_or(Ok(0), |s| s.parse())?;
    let mut env = TabletopEnv::from_file(&path)?;
    let mut opts = Info::new();
    if env.init_states().is_ok() {
        opts.insert("init_state".into(), InfoValue::Int(0));
    }
    env.reset(Some(seed), Some(&opts))?;
    if let Some(w) = env.world() {
        // What the colliders are made of (the cameras draw every collider).
        let mut kinds = std::collections::BTreeMap::<String, (usize, usize)>::new();
        for (_, c) in w.colliders().iter() {
            let shape = c.shape();
            let parts: Vec<&dyn phaselora_sim::rapier3d::parry::shape::Shape> =
                match shape.as_compound() {
                    Some(comp) => comp.shapes().iter().map(|(_, s)| s.as_ref()).collect(),
                    None => vec![shape],
                };
            for s in parts {
                let (name, verts) = match s.as_convex_polyhedron() {
                    Some(p) => ("convex", p.points().len()),
                    None => match s.as_trimesh() {
                        Some(m) => ("trimesh", m.vertices().len()),
                        None => (
                            if s.as_cuboid().is_some() {
                                "cuboid"
                            } else {
                                "other"
                            },
                            0,
                        ),
                    },
                };
                let e = kinds.entry(name.to_string()).or_default();
                e.0 += 1;
                e.1 += verts;
            }
        }
        println!("shapes (count, vertices): {kinds:?}");
    }
    let mut rng = StdRng::seed_from_u64(seed);
    for step in 0..steps {
        let a: Vec<f32> = (0..7)
            .map(|i| {
                if i == 6 {
                    if rng.random_bool(0.5) { 1.0 } else { -1.0 }
                } else {
                    rng.random_range(-0.5..0.5)
                }
            })
            .collect();
        let t = Instant::now();
        env.step(&a)?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let w = env.world().expect("reset");
        let st = w.contact_stats();
        let (awake, pairs, touching, points) = (
            st.dynamic - st.asleep,
            st.pairs,
            st.touching,
            st.solver_contacts,
        );
        let fastest = w
            .objects()
            .iter()
            .map(|o| {
                let b = &w.bodies()[o.body];
                (b.linvel().length(), b.angvel().length(), o.name.as_str())
            })
            .max_by(|a, b| a.0.total_cmp(&b.0));
        println!(
            "step {step:3} {ms:7.2} ms  awake {awake:2}  pairs {pairs:5}  touching {touching:4}  solver contacts {points:4}  fastest {fastest:?}"
        );
    }
    Ok(())
}
