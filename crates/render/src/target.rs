//! Offscreen render targets: one colour texture array per image size (one layer per camera of
//! a batch), a depth buffer and the buffer the images are read back through.

use crate::gpu::{COLOR_FORMAT, DEPTH_FORMAT};

/// wgpu's alignment of a row in a texture-to-buffer copy.
const ROW_ALIGN: u32 = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;

/// The targets of one image size.
pub(crate) struct Target {
    pub width: u32,
    pub height: u32,
    /// Layers allocated.
    pub capacity: u32,
    pub color: wgpu::Texture,
    /// One view per layer.
    pub layer_views: Vec<wgpu::TextureView>,
    /// Shared by every pass of the batch (each pass clears it).
    pub depth_view: wgpu::TextureView,
    pub readback: wgpu::Buffer,
    /// Bytes per row in `readback` (RGBA, padded to wgpu's copy alignment).
    pub padded_row: u32,
}

impl Target {
    /// Allocates `capacity` layers of `width x height`.
    pub fn new(device: &wgpu::Device, width: u32, height: u32, capacity: u32) -> Self {
        let color = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("camera images"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: capacity,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let layer_views = (0..capacity)
            .map(|layer| {
                color.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("camera image"),
                    dimension: Some(wgpu::TextureViewDimension::D2),
                    base_array_layer: layer,
                    array_layer_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let depth_view = depth.create_view(&Default::default());
        let padded_row = (width * 4).next_multiple_of(ROW_ALIGN);
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera readback"),
            size: padded_row as u64 * height as u64 * capacity as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            width,
            height,
            capacity,
            color,
            layer_views,
            depth_view,
            readback,
            padded_row,
        }
    }

    /// Bytes of one layer in `readback`.
    pub fn layer_bytes(&self) -> u64 {
        self.padded_row as u64 * self.height as u64
    }

    /// Records the copy of the first `layers` layers into `readback`.
    pub fn copy_out(&self, encoder: &mut wgpu::CommandEncoder, layers: u32) {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.color,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: layers,
            },
        );
    }

    /// RGB bytes (rows top to bottom) of `layer` out of the mapped readback bytes.
    pub fn rgb_of_layer(&self, mapped: &[u8], layer: u32) -> Vec<u8> {
        let start = (layer as u64 * self.layer_bytes()) as usize;
        let (w, h) = (self.width as usize, self.height as usize);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for row in 0..h {
            let r = start + row * self.padded_row as usize;
            for px in mapped[r..r + 4 * w].chunks_exact(4) {
                rgb.extend_from_slice(&px[..3]);
            }
        }
        rgb
    }
}
