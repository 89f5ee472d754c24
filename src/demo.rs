//! Scripted demonstrations and simulator <-> policy conversions.

use anyhow::{Context, Result};
use phaselora_gym::Env;
use phaselora_gym::wrappers::TimeLimit;
use phaselora_sim::scripted::PickPlace;
use phaselora_sim::{CameraRenderer, Observation, RgbImage, TabletopEnv};

/// One recorded step: what the policy sees and what the expert did.
#[derive(Debug, Clone)]
pub struct DemoStep {
    /// openpi's 8-D LIBERO state (see [`Observation::state_vector`]).
    pub state: Vec<f32>,
    /// The expert's action.
    pub action: [f32; 7],
    /// Camera images (empty without a renderer).
    pub images: Vec<(String, RgbImage)>,
}

/// One recorded episode.
#[derive(Debug, Clone)]
pub struct Demo {
    /// Steps, in order.
    pub steps: Vec<DemoStep>,
    /// Whether the goal was reached.
    pub success: bool,
    /// Number of control steps.
    pub len: usize,
}

/// Runs the scripted expert for one seeded episode, recording every observation and action.
pub fn record_episode(env: &mut TimeLimit<TabletopEnv>, seed: u64) -> Result<Demo> {
    let (mut obs, _) = env.reset(Some(seed), None)?;
    let mut expert = PickPlace::for_scene(&env.inner().scene().spec)
        .context("the scripted expert needs an `on` goal in the scene")?;
    let mut steps = Vec::new();
    let success = loop {
        let action = expert.act(&obs);
        let step = env.step(&action)?;
        steps.push(DemoStep {
            state: obs.state_vector(),
            action,
            images: std::mem::take(&mut obs.images),
        });
        obs = step.obs;
        if step.terminated {
            break true;
        }
        if step.truncated {
            break false;
        }
    };
    let len = steps.len();
    Ok(Demo {
        steps,
        success,
        len,
    })
}

/// Simulator images -> policy images (same bytes, the policy crate's type).
pub fn to_policy_images(
    images: Vec<(String, RgbImage)>,
) -> Vec<(String, phaselora_policy::dataset::RgbImage)> {
    images
        .into_iter()
        .map(|(name, im)| {
            (
                name,
                phaselora_policy::dataset::RgbImage {
                    width: im.width,
                    height: im.height,
                    data: im.data,
                },
            )
        })
        .collect()
}

/// The policy's view of a simulator observation: images, 8-D state, instruction.
pub fn policy_observation(
    obs: &Observation,
    instruction: &str,
) -> phaselora_policy::dataset::Observation {
    phaselora_policy::dataset::Observation {
        images: to_policy_images(obs.images.clone()),
        state: obs.state_vector(),
        instruction: instruction.to_owned(),
    }
}

/// A shared GPU device from which cheap per-env camera renderers are made.
#[derive(Clone)]
pub struct Renderers {
    renderer: phaselora_render::Renderer,
}

impl Renderers {
    /// A renderer for one env, sharing the device, mesh cache and render targets.
    pub fn boxed(&self) -> Box<dyn CameraRenderer> {
        Box::new(self.renderer.clone())
    }
}

/// Opens the GPU (or Mesa's software Vulkan driver); the error names the missing driver.
pub fn renderer() -> Result<Renderers> {
    let gpu = phaselora_render::Gpu::new(&phaselora_render::GpuOptions::default())
        .context("camera images need a Vulkan driver")?;
    Ok(Renderers {
        renderer: phaselora_render::Renderer::with_gpu(gpu),
    })
}
