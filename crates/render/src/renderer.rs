//! The renderer handle: one GPU and one mesh cache shared by every clone, plugged into envs as
//! their [`CameraRenderer`].

use crate::batch::RenderState;
use crate::error::RenderError;
use crate::gpu::{Gpu, GpuOptions};
use phaselora_sim::scene::CameraSpec;
use phaselora_sim::{CameraRenderer, RgbImage, World};
use std::sync::{Arc, Mutex};

/// Named images of one world, in the order of its scene's cameras.
pub type CameraImages = Vec<(String, RgbImage)>;

struct Shared {
    gpu: Arc<Gpu>,
    state: Mutex<RenderState>,
}

/// A cheap, cloneable handle on one shared GPU device and its mesh cache. Give each env a
/// clone ([`TabletopEnv::set_renderer`](phaselora_sim::TabletopEnv::set_renderer)); calls from
/// several threads take turns on the device.
#[derive(Clone)]
pub struct Renderer {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("gpu", &self.shared.gpu)
            .finish()
    }
}

impl Renderer {
    /// Opens the GPU with `options`. Fails with [`RenderError::NoAdapter`], naming the
    /// driver to install, on a machine without any Vulkan driver.
    pub fn new(options: &GpuOptions) -> Result<Self, RenderError> {
        Ok(Self::with_gpu(Gpu::new(options)?))
    }

    /// A renderer on an already opened device.
    pub fn with_gpu(gpu: Arc<Gpu>) -> Self {
        Self {
            shared: Arc::new(Shared {
                gpu,
                state: Mutex::new(RenderState::new()),
            }),
        }
    }

    /// The device.
    pub fn gpu(&self) -> &Arc<Gpu> {
        &self.shared.gpu
    }

    /// Switches the per-camera CPU culling (`cull.rs`, on by default) for every clone of this
    /// handle; off only to check that culling changes no pixel.
    pub fn set_cpu_culling(&self, on: bool) {
        if let Ok(mut state) = self.shared.state.lock() {
            state.cull = on;
        }
    }

    /// Sets the level of detail for every clone of this handle: each camera leaves out the
    /// edge faces of a thin box (its four faces around the thinnest axis) where the box's
    /// thickness, at the nearest depth of its bounding sphere, spans fewer than `pixels` pixels
    /// of that camera's image ([`DEFAULT_LOD_PIXELS`](crate::DEFAULT_LOD_PIXELS) = 1 unless
    /// set: such a strip covers at most one pixel centre across); 0 draws every triangle.
    /// Culling stays exact on top of it (`cull.rs`).
    pub fn set_lod_pixels(&self, pixels: f32) {
        if let Ok(mut state) = self.shared.state.lock() {
            state.lod_pixels = pixels.max(0.0);
        }
    }

    /// Sets the level of detail for compound objects for every clone of this handle: each
    /// camera draws an object made of at least four colliders of one body in one colour (a
    /// LIBERO bowl's 40 boxes, a ramekin's 25) as one proxy, its convex hull, open where the
    /// object is hollow and with its inside drawn (`proxy.rs`), where the object's bounding
    /// sphere spans fewer than `pixels` pixels of that camera's image
    /// ([`DEFAULT_PROXY_PIXELS`](crate::DEFAULT_PROXY_PIXELS) = 0 unless set: every part drawn).
    pub fn set_proxy_pixels(&self, pixels: f32) {
        if let Ok(mut state) = self.shared.state.lock() {
            state.proxy_pixels = pixels.max(0.0);
        }
    }

    /// Per camera of the last render of any clone: triangles drawn and objects drawn as proxies.
    pub fn last_stats(&self) -> Vec<crate::CameraStats> {
        self.shared
            .state
            .lock()
            .map(|s| s.stats.clone())
            .unwrap_or_default()
    }

    /// Renders `cameras` of one world (one queue submission).
    pub fn render_cameras(
        &self,
        world: &World,
        cameras: &[CameraSpec],
    ) -> Result<CameraImages, RenderError> {
        Ok(self
            .render_jobs(&[(world, cameras)])?
            .pop()
            .unwrap_or_default())
    }

    /// Renders every camera that each world's scene declares, all worlds in one queue
    /// submission and one wait; element `i` belongs to `worlds[i]`.
    pub fn render_batch(&self, worlds: &[&World]) -> Result<Vec<CameraImages>, RenderError> {
        let jobs: Vec<(&World, &[CameraSpec])> = worlds
            .iter()
            .map(|w| (*w, w.scene().spec.cameras.as_slice()))
            .collect();
        self.render_jobs(&jobs)
    }

    /// Renders the given cameras of each world in one submission.
    pub fn render_jobs(
        &self,
        jobs: &[(&World, &[CameraSpec])],
    ) -> Result<Vec<CameraImages>, RenderError> {
        let mut state = self
            .shared
            .state
            .lock()
            .map_err(|_| RenderError::Gpu("an earlier render panicked".into()))?;
        state.render(&self.shared.gpu, jobs)
    }
}

impl CameraRenderer for Renderer {
    fn render(&mut self, world: &World, cameras: &[CameraSpec]) -> Result<CameraImages, String> {
        self.render_cameras(world, cameras)
            .map_err(|e| e.to_string())
    }
}
