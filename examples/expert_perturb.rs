//! Issue 11 hypothesis 1: what a small constant added to the rotation actions does to the
//! scripted expert (success and orientation drift). `cargo run --release --example
//! expert_perturb -- SCENE EPISODES` prints one JSON line per offset.
use phaselora::diagnostics::EpisodeDiagnostics;
use phaselora_gym::Env;
use phaselora_sim::scripted::PickPlace;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let scene = a
        .get(1)
        .map(String::as_str)
        .unwrap_or("scenes/libero_spatial_0.toml");
    let n: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(20);
    let mut env = phaselora_sim::make(scene)?;
    let spec = env.inner().scene().spec.clone();
    for offset in [0.0f32, 5e-7, 1e-3] {
        let (mut ok, mut drift, mut steps) = (0, 0.0f64, 0u64);
        for seed in 100..100 + n {
            let (mut obs, _) = env.reset(Some(seed), None)?;
            let mut x = PickPlace::for_scene(&spec).expect("on goal");
            let mut d = EpisodeDiagnostics::for_scene(&spec, &obs);
            loop {
                let mut act = x.act(&obs);
                for v in &mut act[3..6] {
                    *v += offset;
                }
                let s = env.step(&act)?;
                d.record(&obs, &act, &s.obs);
                obs = s.obs;
                steps += 1;
                if s.terminated || s.truncated {
                    ok += s.terminated as u32;
                    break;
                }
            }
            drift += d.summary()["max_orientation_drift"].as_f64().unwrap_or(0.0);
        }
        println!(
            "{}",
            serde_json::json!({"scene": scene, "rotation_offset": offset, "episodes": n,
                "successes": ok, "mean_max_orientation_drift": drift / n as f64,
                "mean_steps": steps as f64 / n as f64})
        );
    }
    Ok(())
}
