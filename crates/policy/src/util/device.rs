//! Run-time device selection (`--device`).

use crate::error::{PolicyError, Result};
use burn::tensor::Device;

/// Parses `cpu`/`flex` (always available), `cuda[:N]` (feature `cuda`), `wgpu` (feature `wgpu`).
pub fn parse_device(name: &str) -> Result<Device> {
    match name {
        "cpu" | "flex" => Ok(Device::flex()),
        #[cfg(feature = "cuda")]
        n if n == "cuda" || n.starts_with("cuda:") => {
            let idx: usize = n
                .strip_prefix("cuda:")
                .map(|i| {
                    i.parse().map_err(|_| {
                        PolicyError::config("device", format!("bad CUDA index in `{n}`"))
                    })
                })
                .transpose()?
                .unwrap_or(0);
            Ok(Device::cuda(idx))
        }
        #[cfg(feature = "wgpu")]
        "wgpu" => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice)),
        other => Err(PolicyError::config(
            "device",
            format!(
                "unknown or not compiled-in device `{other}` (this build supports: cpu{}{})",
                if cfg!(feature = "cuda") {
                    ", cuda[:N]"
                } else {
                    ""
                },
                if cfg!(feature = "wgpu") { ", wgpu" } else { "" }
            ),
        )),
    }
}

/// Whether `device` runs on the flex CPU backend (with or without autodiff): the backend the
/// fused host ops ([`crate::kernels::router_op`], [`crate::kernels::phaselora_op`]) are implemented for.
pub fn is_flex(device: &Device) -> bool {
    matches!(
        device.as_dispatch().clone().inner(),
        burn::backend::DispatchDevice::Flex(_)
    )
}
