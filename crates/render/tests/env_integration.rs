//! Observations carry named camera images: per env, through a vector env in one submission, and
//! a missing driver is a clear error that leaves state-only envs working.

mod common;

use common::{renderer, scene_path};
use phaselora_gym::{AutoresetMode, Env};
use phaselora_render::wgpu::Backends;
use phaselora_render::{
    GpuOptions, RenderError, RenderedVecEnv, Renderer, SOFTWARE_DRIVER_PACKAGE,
};
use phaselora_sim::{Scene, TabletopEnv};
use std::sync::Arc;

#[test]
fn env_observations_carry_named_uint8_images() {
    let Some(r) = renderer() else { return };
    let mut env = TabletopEnv::from_file(scene_path("libero_spatial_0.toml")).unwrap();
    env.set_renderer(Box::new(r.clone()));
    let (obs, _) = env.reset(Some(0), None).unwrap();
    let names: Vec<&str> = obs.images.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["agentview", "wrist"]);
    for (_, im) in &obs.images {
        assert_eq!(
            (im.width, im.height, im.data.len()),
            (128, 128, 128 * 128 * 3)
        );
    }
    let step = env.step(&[0.0; 7]).unwrap();
    assert_eq!(step.obs.images.len(), 2);
}

#[test]
fn vector_env_renders_every_camera_of_every_env() {
    let Some(r) = renderer() else { return };
    let scene = Arc::new(Scene::load(scene_path("piper_red_cube.toml")).unwrap());
    let envs: Vec<TabletopEnv> = (0..3)
        .map(|_| TabletopEnv::new(scene.clone()).unwrap())
        .collect();
    let mut vec = RenderedVecEnv::new(envs, 2, AutoresetMode::NextStep, r.clone()).unwrap();
    let (obs, _) = vec.reset(Some(10)).unwrap();
    let step = vec
        .step(&vec![vec![0.2, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]; 3])
        .unwrap();
    for (i, o) in obs.iter().chain(&step.obs).enumerate() {
        assert_eq!(o.images.len(), 2, "observation {i}");
    }
    // Each sub-env's images are those of its own world rendered alone.
    for (i, e) in vec.vec_env().envs().iter().enumerate() {
        let alone = r
            .render_cameras(e.world().unwrap(), &scene.spec.cameras)
            .unwrap();
        assert_eq!(step.obs[i].images, alone, "sub-env {i}");
    }
    assert_ne!(
        step.obs[0].images, step.obs[1].images,
        "seeds 10 and 11 differ"
    );
}

#[test]
fn missing_adapter_is_a_clear_error_and_state_only_envs_still_work() {
    // Only Vulkan is compiled in: asking for Metal finds no adapter on any machine.
    let err = Renderer::new(&GpuOptions {
        backends: Backends::METAL,
        ..GpuOptions::default()
    })
    .unwrap_err();
    assert!(matches!(err, RenderError::NoAdapter { .. }), "{err:?}");
    let message = err.to_string();
    assert!(message.contains(SOFTWARE_DRIVER_PACKAGE), "{message}");
    assert!(
        message.contains("apt-get install mesa-vulkan-drivers"),
        "{message}"
    );

    let mut env = TabletopEnv::from_file(scene_path("libero_spatial_0.toml")).unwrap();
    let (obs, _) = env.reset(Some(0), None).unwrap();
    assert!(obs.images.is_empty());
    let step = env.step(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]).unwrap();
    assert!(step.obs.images.is_empty());
}
