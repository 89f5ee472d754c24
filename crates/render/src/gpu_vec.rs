//! A growable GPU buffer that keeps its allocation between batches and grows to the next
//! power of two when a batch needs more.

use crate::gpu::Gpu;

/// A growable GPU buffer.
pub(crate) struct GpuVec {
    pub(crate) buffer: Option<wgpu::Buffer>,
    usage: wgpu::BufferUsages,
    label: &'static str,
}

impl GpuVec {
    pub(crate) fn new(label: &'static str, usage: wgpu::BufferUsages) -> Self {
        Self {
            buffer: None,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            label,
        }
    }
    /// Uploads `bytes`; returns true when the buffer was reallocated.
    pub(crate) fn upload(&mut self, gpu: &Gpu, bytes: &[u8]) -> bool {
        let need = (bytes.len() as u64).max(256);
        let grown = self.buffer.as_ref().is_none_or(|b| b.size() < need);
        if grown {
            self.buffer = Some(gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size: need.next_power_of_two(),
                usage: self.usage,
                mapped_at_creation: false,
            }));
        }
        gpu.queue
            .write_buffer(self.buffer.as_ref().expect("allocated"), 0, bytes);
        grown
    }
}
