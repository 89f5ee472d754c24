//! The per-camera CPU culling (`cull.rs`) changes no pixel: hand-written and imported scenes,
//! at reset and after seeded random actions (the arm and the wrist camera moved), rendered with
//! and without it, give byte-identical images, also in a batch of several worlds.

mod common;

use common::{env, imported, renderer};
use phaselora_gym::Env;

#[test]
fn culling_changes_no_pixel() {
    let Some(r) = renderer() else { return };
    let mut envs = [
        env("libero_spatial_0.toml", 3),
        env("piper_red_cube.toml", 1),
        env("piper_real/02_cuboid.toml", 0),
        imported("libero_spatial"),
        imported("libero_object"),
        imported("libero_goal"),
        imported("libero_10"),
        imported("libero_90"),
    ];
    // A fixed pseudo-random action sequence (64-bit LCG), uniform in [-1, 1).
    let mut state: u64 = 7;
    let mut uniform = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    };
    let mut compared = 0;
    for round in 0..4 {
        if round > 0 {
            for e in envs.iter_mut() {
                for _ in 0..5 {
                    let a: Vec<f32> = (0..7).map(|_| uniform()).collect();
                    e.step(&a).unwrap();
                }
            }
        }
        let worlds: Vec<_> = envs.iter().map(|e| e.world().unwrap()).collect();
        r.set_cpu_culling(false);
        let full = r.render_batch(&worlds).unwrap();
        let full_single: Vec<_> = worlds
            .iter()
            .map(|w| r.render_batch(&[*w]).unwrap().remove(0))
            .collect();
        r.set_cpu_culling(true);
        let culled = r.render_batch(&worlds).unwrap();
        let culled_single: Vec<_> = worlds
            .iter()
            .map(|w| r.render_batch(&[*w]).unwrap().remove(0))
            .collect();
        for (i, e) in envs.iter().enumerate() {
            let name = &e.scene().spec.name;
            assert_eq!(full[i], culled[i], "{name}, round {round}: batch");
            assert_eq!(full_single[i], culled_single[i], "{name}, round {round}");
            compared += full[i].len();
        }
    }
    assert!(compared >= 4 * 8 * 2, "{compared} images compared");
}
