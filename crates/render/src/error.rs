//! Typed errors of the renderer.

use std::path::PathBuf;

/// The Debian package that provides a software Vulkan driver (Mesa's lavapipe).
pub const SOFTWARE_DRIVER_PACKAGE: &str = "mesa-vulkan-drivers";

/// Everything that can go wrong while opening the GPU or rendering a world.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter exists for the requested backends: typically no GPU driver and no Mesa.
    #[error(
        "no GPU adapter found for backends {backends}: camera images need a Vulkan driver. \
         On a machine without a GPU install Mesa's software Vulkan driver \
         (`apt-get install {package}`, Debian/Ubuntu); state-only envs work without it \
         (wgpu said: {reason})",
        package = SOFTWARE_DRIVER_PACKAGE
    )]
    NoAdapter {
        /// The backends that were asked for.
        backends: String,
        /// wgpu's own message.
        reason: String,
    },
    /// The adapter exists but refused to open a device.
    #[error("could not open a device on adapter {adapter}: {reason}")]
    Device {
        /// Adapter name and driver.
        adapter: String,
        /// wgpu's message.
        reason: String,
    },
    /// A camera rides on a robot frame that the world does not have.
    #[error("camera {camera:?}: robot frame {frame:?} does not exist in this world")]
    UnknownFrame {
        /// Camera name.
        camera: String,
        /// The missing frame.
        frame: String,
    },
    /// A camera spec that cannot be turned into a view.
    #[error("camera {camera:?}: {reason}")]
    InvalidCamera {
        /// Camera name.
        camera: String,
        /// What is wrong.
        reason: String,
    },
    /// The device reported an error while rendering or reading images back.
    #[error("GPU error while rendering: {0}")]
    Gpu(String),
    /// Writing an image file failed.
    #[error("writing {path}: {message}")]
    Io {
        /// File written.
        path: PathBuf,
        /// Reason.
        message: String,
    },
}
