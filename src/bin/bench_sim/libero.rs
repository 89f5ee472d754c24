//! `bench_sim --libero`: task 0 of each LIBERO suite at init state 0 with the Panda, seeded random
//! actions, without cameras and with both 128 x 128 cameras, against the `--scene` (the Piper's
//! `libero_spatial_0.toml`) measured in the same run: steps/s, reset time, same-run ratios.

use super::{Args, median, random_action};
use anyhow::Result;
use phaselora_gym::{Env, Info, InfoValue};
use phaselora_render::{GpuOptions, Renderer};
use phaselora_sim::{Scene, TabletopEnv, World};
use rand::{SeedableRng, rngs::StdRng};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

/// CPU time (s) of this process, all threads (the renderer's lavapipe workers included):
/// robust to other processes sharing the cores, unlike wall time.
fn cpu_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec to write into.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    if rc != 0 {
        return f64::NAN;
    }
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

/// What one timed episode measured.
struct Episode {
    /// Steps per wall-clock second.
    rate: f64,
    /// Steps per CPU second of the process.
    cpu_rate: f64,
    /// Reset time (wall, s).
    reset_s: f64,
}

/// One timed sample: `repeat` episodes of `steps` random actions, each after a reset (init
/// state 0 where the scene has fixed states) with the same seed; rates over all of their steps,
/// reset time of the first.
fn episode(
    scene: &Arc<Scene>,
    renderer: Option<&Renderer>,
    (steps, repeat): (usize, usize),
    seed: u64,
    stats: bool,
) -> Result<Episode> {
    let mut rng = StdRng::seed_from_u64(seed);
    let actions: Vec<Vec<f32>> = (0..steps).map(|_| random_action(&mut rng)).collect();
    let (mut wall, mut cpu_s, mut reset_s) = (0.0, 0.0, f64::NAN);
    for k in 0..repeat.max(1) {
        let mut env = TabletopEnv::new(scene.clone())?;
        if let Some(r) = renderer {
            env.set_renderer(Box::new(r.clone()));
        }
        let mut opts = Info::new();
        if scene.spec.init_states.is_some() {
            opts.insert("init_state".into(), InfoValue::Int(0));
            env.init_states()?;
        }
        let t = Instant::now();
        env.reset(Some(seed), Some(&opts))?;
        if k == 0 {
            reset_s = t.elapsed().as_secs_f64();
        }
        let (t, cpu) = (Instant::now(), cpu_seconds());
        for a in &actions {
            env.step(a)?;
        }
        wall += t.elapsed().as_secs_f64();
        cpu_s += cpu_seconds() - cpu;
        if stats
            && k == 0
            && let Some(w) = env.world()
        {
            print_stats(&scene.spec.name, w);
        }
    }
    let total = (steps * repeat.max(1)) as f64;
    Ok(Episode {
        rate: total / wall,
        cpu_rate: total / cpu_s,
        reset_s,
    })
}

/// Who a collider belongs to (object, fixture housing or part, table, robot).
fn owner(w: &World, c: phaselora_sim::rapier3d::prelude::ColliderHandle) -> String {
    let Some(b) = w.colliders().get(c).and_then(|c| c.parent()) else {
        return "?".into();
    };
    if let Some(o) = w.objects().iter().find(|o| o.body == b) {
        return o.name.clone();
    }
    if let Some(f) = w.fixtures().iter().find(|f| f.housing == b) {
        return format!("{}:housing", f.name);
    }
    if let Some(f) = w
        .fixtures()
        .iter()
        .find(|f| f.parts.iter().any(|p| p.body == b))
    {
        return format!("{}:part", f.name);
    }
    if w.colliders()[w.table_collider()].parent() == Some(b) {
        return "table".into();
    }
    "robot".into()
}

fn print_stats(name: &str, w: &World) {
    let st = w.contact_stats();
    let np = w.narrow_phase();
    let mut by_owner = BTreeMap::<String, usize>::new();
    for p in np.contact_pairs() {
        let (mut a, mut b) = (owner(w, p.collider1), owner(w, p.collider2));
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        *by_owner.entry(format!("{a} / {b}")).or_default() += 1;
    }
    eprintln!(
        "  {name}: {} colliders, {} dynamic bodies ({} asleep), {} contact pairs ({} touching, {} solver contacts); pairs by owner: {by_owner:?}",
        w.colliders().len(),
        st.dynamic,
        st.asleep,
        st.pairs,
        st.touching,
        st.solver_contacts,
    );
}

struct Row {
    label: String,
    scene: String,
    rate: f64,
    cpu_rate: f64,
    reset_s: f64,
    camera_rate: Option<f64>,
    camera_cpu_rate: Option<f64>,
}

/// Runs the LIBERO comparison and prints the table and its JSON line.
pub(crate) fn bench(args: &Args) -> Result<()> {
    let mut scenes = vec![("baseline".to_string(), Arc::new(Scene::load(&args.scene)?))];
    for suite in phaselora_libero::SUITES {
        let path =
            phaselora::libero_scenes::scene_path(std::path::Path::new("scenes/libero"), suite, 0)?;
        scenes.push((suite.to_string(), Arc::new(Scene::load(&path)?)));
    }
    scenes.retain(|(l, _)| args.only.is_empty() || args.only.contains(l));
    anyhow::ensure!(
        !scenes.is_empty(),
        "--only names no row (baseline or a suite)"
    );
    let renderer = if args.no_cameras {
        None
    } else {
        let r = Renderer::new(&GpuOptions::default())?;
        if let Some(px) = args.lod_pixels {
            r.set_lod_pixels(px);
        }
        if let Some(px) = args.proxy_pixels {
            r.set_proxy_pixels(px);
        }
        eprintln!("adapter: {}", r.gpu().adapter_description());
        Some(r)
    };
    // Runs interleaved over the scenes (run 0 of every scene, then run 1, ...), so that a change
    // of the host's load hits every row alike.
    let mut runs: Vec<Vec<(Episode, Option<Episode>)>> =
        scenes.iter().map(|_| Vec::new()).collect();
    for run in 0..args.runs {
        for ((_, scene), out) in scenes.iter().zip(runs.iter_mut()) {
            let len = (args.steps, args.repeat);
            let plain = episode(scene, None, len, run as u64, args.stats && run == 0)?;
            let cams = match &renderer {
                Some(r) => Some(episode(scene, Some(r), len, run as u64, false)?),
                None => None,
            };
            out.push((plain, cams));
        }
    }
    let mut rows = Vec::new();
    for ((label, scene), eps) in scenes.iter().zip(runs) {
        let pick = |f: &dyn Fn(&Episode) -> f64| median(eps.iter().map(|(e, _)| f(e)).collect());
        let pick_cam = |f: &dyn Fn(&Episode) -> f64| {
            let v: Vec<f64> = eps.iter().filter_map(|(_, c)| c.as_ref().map(f)).collect();
            (!v.is_empty()).then(|| median(v))
        };
        let row = Row {
            label: label.clone(),
            scene: scene.spec.name.clone(),
            rate: pick(&|e| e.rate),
            cpu_rate: pick(&|e| e.cpu_rate),
            reset_s: pick(&|e| e.reset_s),
            camera_rate: pick_cam(&|e| e.rate),
            camera_cpu_rate: pick_cam(&|e| e.cpu_rate),
        };
        eprintln!(
            "{:16} {:20} {:8.1} steps/s ({:8.1} per CPU s)  reset {:6.1} ms  cameras {:8.1} steps/s ({:8.1} per CPU s)",
            row.label,
            row.scene,
            row.rate,
            row.cpu_rate,
            row.reset_s * 1e3,
            row.camera_rate.unwrap_or(f64::NAN),
            row.camera_cpu_rate.unwrap_or(f64::NAN),
        );
        rows.push(row);
    }
    let (base, base_cpu) = (rows[0].rate, rows[0].cpu_rate);
    let (base_cam, base_cam_cpu) = (rows[0].camera_rate, rows[0].camera_cpu_rate);
    println!(
        "random actions, init state 0 ({} runs x {} x {} steps, medians; ratios to {} in the same run)",
        args.runs, args.repeat, args.steps, rows[0].scene
    );
    for r in &rows {
        let cam = match (r.camera_rate, base_cam, r.camera_cpu_rate, base_cam_cpu) {
            (Some(c), Some(b), Some(cc), Some(bc)) => {
                format!(
                    "  cameras {c:7.1} steps/s {:5.2}x (CPU {:5.2}x)",
                    c / b,
                    cc / bc
                )
            }
            _ => String::new(),
        };
        println!(
            "  {:16} {:20} {:8.1} steps/s {:5.2}x (CPU {:5.2}x)  reset {:6.1} ms{cam}",
            r.label,
            r.scene,
            r.rate,
            r.rate / base,
            r.cpu_rate / base_cpu,
            r.reset_s * 1e3
        );
    }
    let json: Vec<serde_json::Value> = rows
        .iter()
        .map(|r| {
            serde_json::json!({
                "suite": r.label, "scene": r.scene, "steps_per_s": r.rate,
                "ratio_to_baseline": r.rate / base, "steps_per_cpu_s": r.cpu_rate,
                "cpu_ratio_to_baseline": r.cpu_rate / base_cpu, "reset_ms": r.reset_s * 1e3,
                "cameras_steps_per_s": r.camera_rate,
                "cameras_ratio_to_baseline": r.camera_rate.zip(base_cam).map(|(c, b)| c / b),
                "cameras_steps_per_cpu_s": r.camera_cpu_rate,
                "cameras_cpu_ratio_to_baseline": r.camera_cpu_rate.zip(base_cam_cpu).map(|(c, b)| c / b),
            })
        })
        .collect();
    println!(
        "{}",
        serde_json::json!({"bench": "sim_libero", "runs": args.runs, "repeat": args.repeat, "steps": args.steps, "baseline": rows[0].scene, "rows": json})
    );
    Ok(())
}
