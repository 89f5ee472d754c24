//! Shared helpers of the rendering tests: one renderer per test binary, skipping loudly when the
//! machine has no Vulkan adapter at all (unless `PHASELORA_REQUIRE_GPU` is set, as in CI).
#![allow(dead_code)]

use phaselora_gym::Env;
use phaselora_render::{CameraView, GpuOptions, RenderError, Renderer};
use phaselora_sim::rapier3d::glamx::Vec3;
use phaselora_sim::{RgbImage, TabletopEnv};
use std::io::Write;
use std::path::PathBuf;
use std::sync::OnceLock;

/// Path of a scene file of the workspace.
pub fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
}

/// The shared renderer, or `None` (after a loud message) when no adapter exists and the
/// environment does not require one.
pub fn renderer() -> Option<Renderer> {
    static RENDERER: OnceLock<Option<Renderer>> = OnceLock::new();
    RENDERER
        .get_or_init(|| match Renderer::new(&GpuOptions::default()) {
            Ok(r) => Some(r),
            Err(e @ RenderError::NoAdapter { .. }) => {
                if std::env::var_os("PHASELORA_REQUIRE_GPU").is_some() {
                    panic!("PHASELORA_REQUIRE_GPU is set but no adapter exists: {e}");
                }
                // Straight to the stderr handle: libtest captures `eprintln!` of passing tests.
                let _ = writeln!(
                    std::io::stderr(),
                    "\n!!!!!!!! SKIPPED render test: no Vulkan adapter on this machine !!!!!!!!\n\
                     {e}\nSet PHASELORA_REQUIRE_GPU=1 to make this a failure.\n"
                );
                None
            }
            Err(e) => panic!("opening the GPU failed: {e}"),
        })
        .clone()
}

/// A reset env of a workspace scene.
pub fn env(scene: &str, seed: u64) -> TabletopEnv {
    let mut env = TabletopEnv::from_file(scene_path(scene)).expect("scene loads");
    env.reset(Some(seed), None).expect("reset");
    env
}

/// The image of camera `name` out of named images.
pub fn image<'a>(images: &'a [(String, RgbImage)], name: &str) -> &'a RgbImage {
    &images
        .iter()
        .find(|(n, _)| n == name)
        .unwrap_or_else(|| panic!("no image {name:?}"))
        .1
}

/// RGB at pixel `(col, row)`.
pub fn pixel(image: &RgbImage, col: u32, row: u32) -> [u8; 3] {
    let i = 3 * (row * image.width + col) as usize;
    [image.data[i], image.data[i + 1], image.data[i + 2]]
}

/// The pixel where world point `p` appears in camera `name` of the env's scene.
pub fn project(env: &TabletopEnv, name: &str, p: [f32; 3]) -> (u32, u32) {
    let spec = env
        .scene()
        .spec
        .cameras
        .iter()
        .find(|c| c.name == name)
        .expect("camera");
    let view = CameraView::from_spec(spec, env.world().expect("reset")).expect("view");
    let [c, r] = view
        .project(Vec3::from(p))
        .unwrap_or_else(|| panic!("{p:?} is outside camera {name}"));
    (c as u32, r as u32)
}

/// World position of the centre of an object's top face (`height` above its bottom).
pub fn top_of(env: &TabletopEnv, object: &str, height: f32) -> [f32; 3] {
    let world = env.world().expect("reset");
    let o = world
        .objects()
        .iter()
        .find(|o| o.name == object)
        .expect("object");
    let p = world.bodies()[o.body].position().translation;
    [p.x, p.y, p.z + height]
}

/// Task 0 of an imported LIBERO suite (`scenes/libero/<suite>/00_*.toml`), reset to its fixed
/// initial state 0.
pub fn imported(suite: &str) -> TabletopEnv {
    let dir = scene_path("libero").join(suite);
    let path = phaselora_sim::scene::numbered_scene_file(&dir, 0)
        .unwrap()
        .unwrap();
    let mut env = TabletopEnv::from_file(path).unwrap();
    let mut o = phaselora_gym::Info::new();
    o.insert("init_state".into(), phaselora_gym::InfoValue::Int(0));
    env.reset(Some(0), Some(&o)).unwrap();
    env
}
