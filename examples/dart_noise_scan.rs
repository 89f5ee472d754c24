//! Issue 11: how far DART-style injected action noise (`collect --action-noise`) pushes the
//! scripted expert off its path, and whether it still succeeds. `cargo run --release --example
//! dart_noise_scan -- SCENE EPISODES` prints one JSON line per noise setting (no images: physics
//! only). The orientation drift is the largest angle between the grasp site's orientation and its
//! first one, from the recorded 8-D state (axis-angle in dims 3..6).
use phaselora::demo::{ActionNoise, record_episode_with_noise};

fn quat(aa: &[f32]) -> [f64; 4] {
    let v = [aa[0] as f64, aa[1] as f64, aa[2] as f64];
    let a = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if a < 1e-12 {
        return [0.0, 0.0, 0.0, 1.0];
    }
    let s = (a / 2.0).sin() / a;
    [v[0] * s, v[1] * s, v[2] * s, (a / 2.0).cos()]
}

fn angle_between(p: [f64; 4], q: [f64; 4]) -> f64 {
    let d = (p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3] * q[3]).abs();
    2.0 * d.min(1.0).acos()
}

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let scene = a
        .get(1)
        .map(String::as_str)
        .unwrap_or("scenes/libero_spatial_0.toml");
    let n: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let mut env = phaselora_sim::make(scene)?;
    let settings: [(f32, f32, f32); 7] = [
        (0.0, 0.0, 0.0),
        (0.1, 0.1, 0.0),
        (0.3, 0.3, 0.0),
        (0.1, 0.1, 0.8),
        (0.2, 0.2, 0.8),
        (0.3, 0.3, 0.8),
        (0.2, 0.4, 0.9),
    ];
    for (t, r, c) in settings {
        let noise = (t > 0.0 || r > 0.0)
            .then(|| ActionNoise::new(t, r, c))
            .transpose()?;
        let (mut ok, mut drift, mut steps) = (0, 0.0f64, 0usize);
        for seed in 5000..5000 + n {
            let d = record_episode_with_noise(&mut env, seed, noise)?;
            ok += d.success as u32;
            steps += d.len;
            let q0 = quat(&d.steps[0].state[3..6]);
            drift += d
                .steps
                .iter()
                .map(|s| angle_between(q0, quat(&s.state[3..6])))
                .fold(0.0, f64::max);
        }
        println!(
            "{}",
            serde_json::json!({"scene": scene, "translation_std": t, "rotation_std": r,
                "correlation": c, "episodes": n, "successes": ok,
                "mean_max_orientation_drift": drift / n as f64,
                "mean_steps": steps as f64 / n as f64})
        );
    }
    Ok(())
}
