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
    record_episode_with_noise(env, seed, None)
}

/// DART-style noise injection for demonstrations (Laskey et al. 2017): seeded Gaussian noise is
/// added to the action *applied* to the env, while the recorded label stays the expert's clean
/// action for the state it saw. The Markovian expert ([`PickPlace`]) labels any state, so the
/// data then cover the drifted states a learned policy reaches and how to recover from them.
/// Off unless asked for (`collect --action-noise`); the paper's demonstrations have none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActionNoise {
    /// Standard deviation on the translation dims (x, y, z), in action units.
    pub translation: f32,
    /// Standard deviation on the rotation dims (rx, ry, rz), in action units.
    pub rotation: f32,
    /// Step-to-step correlation in `[0, 1)`: an AR(1) process `n' = c n + sqrt(1 - c^2) s e`
    /// with the same stationary std (0: independent per step). Correlated noise pushes the arm
    /// further from the expert's path than independent noise of the same size.
    pub correlation: f32,
}

impl ActionNoise {
    /// Rejects negative deviations and a correlation outside `[0, 1)`.
    pub fn new(translation: f32, rotation: f32, correlation: f32) -> Result<Self> {
        if !(translation >= 0.0 && rotation >= 0.0) {
            anyhow::bail!("action noise deviations must be >= 0 (got {translation}, {rotation})");
        }
        if !(0.0..1.0).contains(&correlation) {
            anyhow::bail!("noise correlation must be in [0, 1) (got {correlation})");
        }
        Ok(Self {
            translation,
            rotation,
            correlation,
        })
    }
}

/// Seeded AR(1) Gaussian noise on the six arm dims (the gripper dim is never perturbed).
struct NoiseProcess {
    spec: ActionNoise,
    rng: rand_chacha::ChaCha8Rng,
    state: [f32; 6],
}

impl NoiseProcess {
    fn new(spec: ActionNoise, seed: u64) -> Self {
        use rand::SeedableRng;
        // A stream of its own, so that the noise does not depend on the env's RNG use.
        let rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x4441_5254_6e6f_6973);
        let mut p = Self {
            spec,
            rng,
            state: [0.0; 6],
        };
        // Start from the stationary distribution.
        for i in 0..6 {
            p.state[i] = p.gaussian() * p.std(i);
        }
        p
    }

    fn std(&self, i: usize) -> f32 {
        if i < 3 {
            self.spec.translation
        } else {
            self.spec.rotation
        }
    }

    /// Standard normal sample (Box-Muller).
    fn gaussian(&mut self) -> f32 {
        use rand::Rng;
        let u1: f64 = self.rng.random::<f64>().max(f64::MIN_POSITIVE);
        let u2: f64 = self.rng.random::<f64>();
        ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
    }

    /// The clean action plus this step's noise, clamped to the action box `[-1, 1]`.
    fn perturb(&mut self, clean: &[f32; 7]) -> [f32; 7] {
        let c = self.spec.correlation;
        let k = (1.0 - c * c).sqrt();
        let mut out = *clean;
        for i in 0..6 {
            let e = self.gaussian();
            self.state[i] = c * self.state[i] + k * self.std(i) * e;
            out[i] = (clean[i] + self.state[i]).clamp(-1.0, 1.0);
        }
        out
    }
}

/// [`record_episode`] with optional [`ActionNoise`] (seeded by the episode seed): the env steps
/// with the perturbed action, the recorded `action` is the expert's clean one.
pub fn record_episode_with_noise(
    env: &mut TimeLimit<TabletopEnv>,
    seed: u64,
    noise: Option<ActionNoise>,
) -> Result<Demo> {
    let (mut obs, _) = env.reset(Some(seed), None)?;
    let mut expert = PickPlace::for_scene(&env.inner().scene().spec)
        .context("the scripted expert needs an `on` goal in the scene")?;
    let mut process = noise.map(|n| NoiseProcess::new(n, seed));
    let mut steps = Vec::new();
    let success = loop {
        let action = expert.act(&obs);
        let applied = match process.as_mut() {
            Some(p) => p.perturb(&action),
            None => action,
        };
        let step = env.step(&applied)?;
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

    /// Every scene camera of every world, rendered in one submission (the images an env with
    /// this renderer attached would observe in that state).
    pub fn render_batch(
        &self,
        worlds: &[&phaselora_sim::World],
    ) -> Result<Vec<phaselora_render::CameraImages>> {
        Ok(self.renderer.render_batch(worlds)?)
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
