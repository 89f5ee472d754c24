//! Splits the cost of a scene's cameras: renders each camera alone and both together, at the
//! scene's resolution and at a quarter of its pixels, and prints milliseconds per frame
//! (median of 5) and the triangles each camera hands to the rasteriser.
//!
//! `cargo run --release --example camera_cost -- SCENE.toml [FRAMES] [render-only]` (init state 0 where the
//! scene ships fixed initial states).

use phaselora_gym::{Env, Info, InfoValue};
use phaselora_render::{GpuOptions, Renderer};
use phaselora_sim::TabletopEnv;
use phaselora_sim::scene::CameraSpec;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: camera_cost SCENE.toml [FRAMES]")?;
    let frames: usize = args.next().map_or(Ok(300), |s| s.parse())?;
    let mut env = TabletopEnv::from_file(&path)?;
    let mut o = Info::new();
    o.insert("init_state".into(), InfoValue::Int(0));
    if env.reset(Some(0), Some(&o)).is_err() {
        env.reset(Some(0), None)?;
    }
    let world = env.world().ok_or("no world after reset")?;
    let r = Renderer::new(&GpuOptions::default())?;
    let cams = world.scene().spec.cameras.clone();
    let quarter = |c: &CameraSpec| CameraSpec {
        width: c.width / 2,
        height: c.height / 2,
        ..c.clone()
    };
    let mut sets: Vec<(String, Vec<CameraSpec>)> = cams
        .iter()
        .map(|c| (c.name.clone(), vec![c.clone()]))
        .collect();
    sets.push(("both".into(), cams.clone()));
    sets.extend(
        cams.iter()
            .map(|c| (format!("{} half-res", c.name), vec![quarter(c)])),
    );
    if args.next().as_deref() != Some("render-only") {
        steps_split(&path, &r)?;
    }
    for (name, set) in &sets {
        r.render_cameras(world, set)?;
        let tris: Vec<usize> = r.last_stats().iter().map(|s| s.triangles).collect();
        let mut ms = Vec::new();
        for _ in 0..5 {
            let t = Instant::now();
            for _ in 0..frames {
                r.render_cameras(world, set)?;
            }
            ms.push(t.elapsed().as_secs_f64() * 1e3 / frames as f64);
        }
        ms.sort_by(f64::total_cmp);
        println!("{name:24} {:7.3} ms/frame  triangles {tris:?}", ms[2]);
    }
    Ok(())
}

/// 300 random-action steps three ways, the same actions each time: without cameras; with the
/// renderer attached (images in every observation); without, and the cameras rendered by hand
/// after each step (physics and render timed apart). Milliseconds per step, median of 5.
fn steps_split(path: &str, r: &Renderer) -> Result<(), Box<dyn std::error::Error>> {
    let mut state = 7u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5
    };
    let actions: Vec<Vec<f32>> = (0..300)
        .map(|_| {
            (0..7)
                .map(|i| if i == 6 { next().signum() } else { next() })
                .collect()
        })
        .collect();
    let mut o = Info::new();
    o.insert("init_state".into(), InfoValue::Int(0));
    let mut results = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    for _ in 0..5 {
        for mode in 0..3 {
            let mut env = TabletopEnv::from_file(path)?;
            if mode == 1 {
                env.set_renderer(Box::new(r.clone()));
            }
            if env.reset(Some(0), Some(&o)).is_err() {
                env.reset(Some(0), None)?;
            }
            let cams = env.scene().spec.cameras.clone();
            let (mut physics, mut render) = (0.0, 0.0);
            for a in &actions {
                let t = Instant::now();
                env.step(a)?;
                physics += t.elapsed().as_secs_f64();
                if mode == 2 {
                    let t = Instant::now();
                    r.render_cameras(env.world().ok_or("world")?, &cams)?;
                    render += t.elapsed().as_secs_f64();
                }
            }
            results[mode].push(physics * 1e3 / 300.0);
            if mode == 2 {
                results[3].push(render * 1e3 / 300.0);
            }
        }
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "steps: no cameras {:.3} ms | renderer attached {:.3} ms | step {:.3} + render {:.3} ms by hand",
        med(&mut results[0]),
        med(&mut results[1]),
        med(&mut results[2]),
        med(&mut results[3])
    );
    Ok(())
}
