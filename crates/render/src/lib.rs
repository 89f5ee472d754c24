//! Headless offscreen RGB cameras for the tabletop simulator, drawn with wgpu (Vulkan; Mesa's
//! software driver `lavapipe` on machines without a GPU).
//!
//! The renderer reads a [`World`](phaselora_sim::World) through its drawable shapes
//! ([`World::visual_shapes`](phaselora_sim::World::visual_shapes)) and robot frames, and the
//! cameras that the scene file declares ([`CameraSpec`](phaselora_sim::scene::CameraSpec)):
//! LIBERO's `agentview` looking at the table from the front and a `wrist` camera on the Piper's
//! `camera_mount`. It plugs into envs as their
//! [`CameraRenderer`](phaselora_sim::CameraRenderer) ([`Renderer`]), and renders all cameras of
//! all sub-envs of a vector env in one queue submission ([`RenderedVecEnv`],
//! [`Renderer::render_batch`]).
//!
//! Conventions: images are RGB8 with rows top to bottom; camera frames follow OpenGL (look
//! along local -z, +y up); scene colours are written without gamma encoding under ambient plus
//! two directional lights, with a depth test. Same state and same driver give identical pixels.
//!
//! Dependencies: this crate depends on the simulator and the gym trait crate; it must not
//! depend on policy or learning code, and the simulator never depends on it.
#![warn(missing_docs)]

mod batch;
pub mod camera;
mod cull;
pub mod error;
mod gpu;
mod gpu_vec;
mod mesh;
mod png_file;
mod proxy;
mod renderer;
mod stats;
mod target;
mod vec_env;

pub use batch::{BACKGROUND, DEFAULT_LOD_PIXELS, DEFAULT_PROXY_PIXELS, FLOOR_COLOR};
pub use camera::CameraView;
pub use error::{RenderError, SOFTWARE_DRIVER_PACKAGE};
pub use gpu::{Gpu, GpuOptions};
pub use png_file::{encode_png, write_png};
pub use renderer::{CameraImages, Renderer};
pub use stats::CameraStats;
pub use vec_env::{HasWorld, RenderedVecEnv, RenderedVecEnvError};
/// Re-export of the graphics API (for [`GpuOptions`]' backends).
pub use wgpu;
