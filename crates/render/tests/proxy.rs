//! The level of detail for objects of many parts (`Renderer::set_proxy_pixels`): an object is
//! drawn as its proxy by a camera where it is small on screen and part by part where it is
//! large; at the default threshold few pixels change; with proxies off, or a threshold no object
//! is below, the images are byte for byte those of every part drawn.

mod common;

use common::{imported, renderer};
use phaselora_render::{DEFAULT_PROXY_PIXELS, Renderer};

/// The threshold measured (2026-12-22): the agentview draws LIBERO's bowls as proxies.
const PIXELS: f32 = 24.0;
use phaselora_sim::scene::CameraSpec;
use phaselora_sim::{RgbImage, World};

/// One imported scene per LIBERO suite.
const SUITES: [&str; 5] = [
    "libero_spatial",
    "libero_object",
    "libero_goal",
    "libero_10",
    "libero_90",
];

/// The proxy threshold is state of the shared renderer: the tests of this file take turns.
static THRESHOLD: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn exclusive() -> std::sync::MutexGuard<'static, ()> {
    THRESHOLD.lock().unwrap_or_else(|e| e.into_inner())
}

/// Pixels that differ between two images of the same size.
fn differ(a: &RgbImage, b: &RgbImage) -> usize {
    a.data
        .chunks(3)
        .zip(b.data.chunks(3))
        .filter(|(p, q)| p != q)
        .count()
}

/// The world's scene cameras rendered with proxy threshold `px`.
fn render(r: &Renderer, world: &World, px: f32) -> Vec<(String, RgbImage)> {
    r.set_proxy_pixels(px);
    let images = r.render_batch(&[world]).unwrap().remove(0);
    r.set_proxy_pixels(DEFAULT_PROXY_PIXELS);
    images
}

/// A camera straight above the world point `at`, `height` above it.
fn camera_above(at: [f32; 3], height: f32) -> CameraSpec {
    CameraSpec {
        name: "above".into(),
        position: Some([at[0], at[1] + 1e-3, at[2] + height]),
        look_at: Some(at),
        frame: None,
        offset_position: [0.0; 3],
        offset_rpy: [0.0; 3],
        fovy_deg: 45.0,
        width: 128,
        height: 128,
    }
}

#[test]
fn a_bowl_is_a_proxy_when_small_and_its_parts_when_large() {
    let _turn = exclusive();
    let Some(r) = renderer() else { return };
    let env = imported("libero_spatial");
    let world = env.world().unwrap();
    let bowl = world
        .objects()
        .iter()
        .find(|o| o.name == "akita_black_bowl_1")
        .expect("bowl");
    let p = world.bodies()[bowl.body].position().translation;
    let at = [p.x, p.y, p.z];
    r.set_proxy_pixels(PIXELS);
    // 3 m above, the 10 cm bowl spans about 5 px: its proxy (and its neighbours').
    r.render_cameras(world, &[camera_above(at, 3.0)]).unwrap();
    let far = r.last_stats().remove(0);
    // 25 cm above, it fills most of the image: every part, and no other object is small.
    r.render_cameras(world, &[camera_above(at, 0.25)]).unwrap();
    let near = r.last_stats().remove(0);
    r.set_proxy_pixels(DEFAULT_PROXY_PIXELS);
    assert!(far.proxies >= 2, "far: {far:?}");
    assert_eq!(near.proxies, 0, "near: {near:?}");
}

#[test]
fn proxies_change_few_pixels_and_nothing_when_off() {
    let _turn = exclusive();
    let Some(r) = renderer() else { return };
    for suite in SUITES {
        let env = imported(suite);
        let world = env.world().unwrap();
        let exact = render(&r, world, 0.0);
        // No object spans less than half a pixel: the proxy path runs, draws nothing else.
        assert_eq!(render(&r, world, 0.5), exact, "{suite}: 0.5 px");
        let lod = render(&r, world, PIXELS);
        let stats = r.last_stats();
        for ((name, a), (_, b)) in exact.iter().zip(&lod) {
            let n = differ(a, b);
            // At most 1.5 % of the image (measured 2026-12-22, 24 px: 47-228 of 16,384
            // agentview pixels, none of the wrist's; runs/benchmarks/render_proxy_2026-12-22.md).
            assert!(
                n * 200 <= 3 * a.data.len() / 3,
                "{suite} {name}: {n} pixels differ"
            );
        }
        if suite == "libero_spatial" {
            let agentview = stats.iter().find(|s| s.camera == "agentview").unwrap();
            assert!(agentview.proxies >= 2, "the two bowls: {stats:?}");
        }
    }
}

/// Not a check: prints changed pixels and proxies per suite, camera and threshold
/// (`cargo test --release --workspace --test proxy -- --ignored --nocapture`).
#[test]
#[ignore]
fn sweep_proxy_thresholds() {
    let _turn = exclusive();
    let Some(r) = renderer() else { return };
    for suite in SUITES {
        let env = imported(suite);
        let world = env.world().unwrap();
        let exact = render(&r, world, 0.0);
        let full = r.last_stats();
        for px in [8.0, 12.0, 16.0, 20.0, 24.0, 32.0, 48.0] {
            let images = render(&r, world, px);
            let stats = r.last_stats();
            if let Some(dir) = std::env::var_os("PROXY_SWEEP_PNG") {
                for ((name, a), (_, b)) in exact.iter().zip(&images) {
                    let dir = std::path::Path::new(&dir);
                    let up = |im: &RgbImage, mark: bool| {
                        let k = 4;
                        let mut data = Vec::new();
                        for row in 0..im.height * k {
                            for col in 0..im.width * k {
                                let i = 3 * ((row / k) * im.width + col / k) as usize;
                                let p = &im.data[i..i + 3];
                                let q = &a.data[i..i + 3];
                                if mark && p != q {
                                    data.extend([255, 0, 255]);
                                } else {
                                    data.extend(
                                        p.iter()
                                            .map(|&v| if mark { v.saturating_mul(2) } else { v }),
                                    );
                                }
                            }
                        }
                        RgbImage {
                            width: im.width * k,
                            height: im.height * k,
                            data,
                        }
                    };
                    let stem = format!("{suite}_{name}_{px}");
                    phaselora_render::write_png(
                        &dir.join(format!("{stem}_full.png")),
                        &up(a, false),
                    )
                    .unwrap();
                    phaselora_render::write_png(
                        &dir.join(format!("{stem}_proxy.png")),
                        &up(b, false),
                    )
                    .unwrap();
                    phaselora_render::write_png(
                        &dir.join(format!("{stem}_diff.png")),
                        &up(b, true),
                    )
                    .unwrap();
                }
            }
            for (((name, a), (_, b)), (s, f)) in
                exact.iter().zip(&images).zip(stats.iter().zip(&full))
            {
                let far = a
                    .data
                    .chunks(3)
                    .zip(b.data.chunks(3))
                    .filter(|(p, q)| p.iter().zip(*q).any(|(x, y)| x.abs_diff(*y) > 24))
                    .count();
                println!(
                    "{suite:15} {name:10} {px:4} px: {:5} pixels differ ({far:4} by > 24), {:2} proxies, {:5} -> {:5} triangles",
                    differ(a, b),
                    s.proxies,
                    f.triangles,
                    s.triangles
                );
            }
        }
    }
}
