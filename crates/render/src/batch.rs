//! One batch: every camera of every world of a call, drawn and read back with one queue
//! submission and one wait.

use crate::camera::CameraView;
use crate::error::RenderError;
use crate::gpu::{CAMERA_UNIFORM_SIZE, Gpu, WORLD_VERTEX_SIZE, block_on};
use crate::gpu_vec::GpuVec;
use crate::mesh::{Mesh, cached_mesh};
use crate::target::Target;
use bytemuck::{Pod, Zeroable};
use phaselora_sim::rapier3d::glamx::{Mat4, Vec3};
use phaselora_sim::rapier3d::parry::shape::{Cuboid, Shape};
use phaselora_sim::scene::CameraSpec;
use phaselora_sim::{RgbImage, World};
use std::collections::HashMap;
use std::ops::Range;
use std::sync::Arc;

/// Clear colour: the far background (linear RGB, as written).
pub const BACKGROUND: [f32; 3] = [0.30, 0.33, 0.37];
/// Colour of the floor the renderer adds at z = 0 (the simulator has no floor collider).
pub const FLOOR_COLOR: [f32; 3] = [0.42, 0.40, 0.38];
const FLOOR_HALF_EXTENT: f32 = 6.0;

/// One vertex in world space, as the shader reads it (matches `WORLD_VERTEX_SIZE`).
///
/// Shapes are moved into the world on the CPU so that each camera is one draw call: with a
/// software rasteriser the cost of a draw call dominates at 128 x 128 (about 30 us each on
/// lavapipe, against a few microseconds to transform a shape's vertices).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct WorldVertex {
    position: [f32; 3],
    normal: [f32; 3],
    /// Linear RGBA, 8 bits per channel (the simulator stores colours with 8 bits).
    color: [u8; 4],
}

/// Per-camera uniform block (matches `CAMERA_UNIFORM_SIZE` and the shader's `Camera`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct CameraUniform {
    view_proj: [[f32; 4]; 4],
}

/// Everything that outlives a batch: the mesh cache and the GPU buffers and targets.
pub(crate) struct RenderState {
    /// Tessellated leaf shapes by geometry fingerprint, in the shape's own frame.
    meshes: HashMap<u64, Arc<Mesh>>,
    /// This batch's world-space vertices, all worlds one after another.
    vertices: Vec<WorldVertex>,
    /// This batch's triangles (indices into `vertices`).
    indices: Vec<u32>,
    vertex_buffer: GpuVec,
    index_buffer: GpuVec,
    uniform_buffer: GpuVec,
    bind_group: Option<wgpu::BindGroup>,
    targets: HashMap<(u32, u32), Target>,
    floor: Arc<Mesh>,
    /// Per-camera culling on the CPU (`cull.rs`); off only to check that it changes no pixel.
    pub(crate) cull: bool,
    /// Level of detail: a camera leaves out a mesh's [`Detail`](crate::mesh::Detail) (a thin
    /// box's edge faces) where its width projects to fewer pixels than this; 0 draws every
    /// triangle ([`Renderer::set_lod_pixels`](crate::Renderer::set_lod_pixels)).
    pub(crate) lod_pixels: f32,
    /// Level of detail for compound objects (`proxy.rs`): a camera draws an object of at least
    /// [`PROXY_MIN_PARTS`](crate::proxy::PROXY_MIN_PARTS) parts as its proxy where it spans
    /// fewer pixels than this; 0 draws every part
    /// ([`Renderer::set_proxy_pixels`](crate::Renderer::set_proxy_pixels)).
    pub(crate) proxy_pixels: f32,
    /// Proxies by [`proxy_key`](crate::proxy::proxy_key) (`None`: the parts have no hull).
    proxies: HashMap<u64, Option<Arc<Mesh>>>,
    /// This batch's leaf meshes, world after world.
    shapes: Vec<ShapeRange>,
    /// The triangles each camera draws, camera after camera (the index buffer).
    camera_indices: Vec<u32>,
    clip: Vec<phaselora_sim::rapier3d::glamx::Vec4>,
    /// What the last batch drew, camera by camera.
    pub(crate) stats: Vec<crate::CameraStats>,
}

/// Default level of detail ([`Renderer::set_lod_pixels`](crate::Renderer::set_lod_pixels)):
/// a thin box's edge faces are left out where they are narrower than one pixel (a LIBERO
/// bowl's 1.4-2.6 mm walls and a ramekin's 5 mm ones seen from the agentview, 0.2-0.7 px at
/// 1.1 m; the wrist camera keeps them within about 20 cm).
pub const DEFAULT_LOD_PIXELS: f32 = 1.0;

/// Default proxy threshold ([`Renderer::set_proxy_pixels`](crate::Renderer::set_proxy_pixels)):
/// 0, off. At 24 px (an object of many parts drawn as its proxy, `proxy.rs`, by a camera it
/// spans fewer pixels of) the agentview draws LIBERO's bowls as proxies, 9 % fewer of its
/// triangles on libero_spatial_00 and 47-228 of 16,384 pixels changed per suite, but a camera
/// step costs no fewer instructions (lavapipe's cost of the bowls' small triangles is about what
/// the per-frame grouping costs; runs/benchmarks/render_proxy_2026-12-22.md).
pub const DEFAULT_PROXY_PIXELS: f32 = 0.0;

/// One pushed leaf mesh in the batch's vertex and triangle lists.
struct ShapeRange {
    /// Range of `RenderState::vertices`.
    vertices: Range<usize>,
    /// Range of `RenderState::indices`.
    indices: Range<usize>,
    /// Where its detail starts in `indices`, and how wide the detail is (m).
    detail: Option<(usize, f32)>,
    /// Bounding sphere, world space.
    centre: Vec3,
    radius: f32,
    /// Bit `k` set: camera `k` of the world draws it (objects' parts and proxies are drawn by
    /// some cameras only, `proxy.rs`).
    cameras: u64,
}

struct CameraJob {
    world: usize,
    name: String,
    size: (u32, u32),
    layer: u32,
    /// The camera's range of `camera_indices`.
    triangles: Range<u32>,
}

impl RenderState {
    pub fn new() -> Self {
        let mut state = Self {
            meshes: HashMap::new(),
            vertices: Vec::new(),
            indices: Vec::new(),
            vertex_buffer: GpuVec::new("world vertices", wgpu::BufferUsages::VERTEX),
            index_buffer: GpuVec::new("world triangles", wgpu::BufferUsages::INDEX),
            uniform_buffer: GpuVec::new("camera uniforms", wgpu::BufferUsages::UNIFORM),
            bind_group: None,
            targets: HashMap::new(),
            floor: Arc::new(Mesh::default()),
            cull: true,
            lod_pixels: DEFAULT_LOD_PIXELS,
            proxy_pixels: DEFAULT_PROXY_PIXELS,
            proxies: HashMap::new(),
            shapes: Vec::new(),
            camera_indices: Vec::new(),
            clip: Vec::new(),
            stats: Vec::new(),
        };
        let floor = Cuboid::new(Vec3::new(FLOOR_HALF_EXTENT, FLOOR_HALF_EXTENT, 0.005));
        state.floor = state.mesh(&floor);
        state
    }

    fn mesh(&mut self, shape: &dyn Shape) -> Arc<Mesh> {
        cached_mesh(&mut self.meshes, shape).1
    }

    /// Appends the world-space triangles of `shape` (compounds walked part by part), drawn by
    /// the cameras of the mask `cameras`.
    fn push_shape(&mut self, shape: &dyn Shape, model: Mat4, color: [f32; 3], cameras: u64) {
        if let Some(compound) = shape.as_compound() {
            for (pose, part) in compound.shapes() {
                self.push_shape(part.as_ref(), model * pose.to_mat4(), color, cameras);
            }
            return;
        }
        let mesh = self.mesh(shape);
        self.push_mesh(&mesh, model, color, cameras);
    }

    /// Appends `mesh` moved by the rigid transform `model`, in `color`, and records it as drawn
    /// by the cameras of the mask `cameras`.
    fn push_mesh(&mut self, mesh: &Mesh, model: Mat4, color: [f32; 3], cameras: u64) {
        let (v0, i0) = (self.vertices.len(), self.indices.len());
        push_mesh(&mut self.vertices, &mut self.indices, mesh, model, color);
        self.shapes.push(ShapeRange {
            vertices: v0..self.vertices.len(),
            indices: i0..self.indices.len(),
            detail: mesh.detail.map(|d| (i0 + d.first_index, d.width)),
            centre: model.transform_point3(mesh.centre),
            radius: mesh.radius,
            cameras,
        });
    }

    /// Appends to `camera_indices` the triangles of `shapes` (one world's, whose vertices start
    /// at `base`) that the camera with `view_proj` and image `size` draws: per shape, all of
    /// its triangles but its detail where that is narrower than `lod_pixels` on screen; with
    /// culling, only those [`cull`](crate::cull) lets through, skipping whole shapes whose
    /// bounding sphere lies beyond one clip plane (then every triangle of theirs would be
    /// culled too) without transforming their vertices.
    fn camera_triangles(
        &mut self,
        (view_proj, size): (Mat4, (u32, u32)),
        camera: usize,
        shapes: Range<usize>,
        base: usize,
    ) {
        let rows = [0, 1, 2, 3].map(|i| view_proj.row(i));
        let focal = crate::camera::focal_pixels(view_proj, size);
        let bit = 1u64.checked_shl(camera as u32).unwrap_or(0);
        // Clip planes as world-space half-spaces `p . (x, 1) >= 0`, normalised: left, right,
        // bottom, top, near (wgpu's z >= 0), far.
        let planes = [
            rows[3] + rows[0],
            rows[3] - rows[0],
            rows[3] + rows[1],
            rows[3] - rows[1],
            rows[2],
            rows[3] - rows[2],
        ]
        .map(|p| p / p.truncate().length().max(1e-12));
        if self.cull {
            self.clip
                .resize(self.vertices.len() - base, Default::default());
        }
        for s in &self.shapes[shapes] {
            if s.cameras != u64::MAX && s.cameras & bit == 0 {
                continue;
            }
            let c = s.centre.extend(1.0);
            let mut end = s.indices.end;
            if let Some((from, width)) = s.detail {
                let depth = rows[3].dot(c) - s.radius;
                if depth > crate::camera::NEAR && width * focal < self.lod_pixels * depth {
                    end = from;
                }
            }
            let tris = &self.indices[s.indices.start..end];
            if !self.cull {
                self.camera_indices.extend_from_slice(tris);
                continue;
            }
            // A margin keeps the sphere test strictly on the safe side of rounding.
            if planes.iter().any(|p| p.dot(c) < -s.radius - 1e-4) {
                continue;
            }
            crate::cull::clip_positions(
                view_proj,
                self.vertices[s.vertices.clone()].iter().map(|v| v.position),
                &mut self.clip[s.vertices.start - base..s.vertices.end - base],
            );
            crate::cull::append_visible(&self.clip, base as u32, tris, &mut self.camera_indices);
        }
    }

    /// Renders every camera of `jobs` (a world and the cameras to render in it) in one queue
    /// submission. Returns, per world, its images in camera order.
    pub fn render(
        &mut self,
        gpu: &Gpu,
        jobs: &[(&World, &[CameraSpec])],
    ) -> Result<Vec<Vec<(String, RgbImage)>>, RenderError> {
        self.vertices.clear();
        self.indices.clear();
        self.camera_indices.clear();
        self.shapes.clear();
        self.stats.clear();
        let mut uniforms: Vec<u8> = Vec::new();
        let mut cameras: Vec<CameraJob> = Vec::new();
        let mut layers: HashMap<(u32, u32), u32> = HashMap::new();
        for (w, (world, specs)) in jobs.iter().enumerate() {
            let first_vertex = self.vertices.len();
            let first_shape = self.shapes.len();
            // Nearest things first (the robot and objects come last in the world's list, the
            // table first, the floor is last of all) so that the depth test rejects hidden
            // fragments before they are shaded.
            let shapes = world.visual_shapes();
            let views = specs
                .iter()
                .map(|spec| CameraView::from_spec(spec, world))
                .collect::<Result<Vec<_>, _>>()?;
            let projections: Vec<(Mat4, (u32, u32))> = views
                .iter()
                .map(|v| (v.view_projection(), (v.width, v.height)))
                .collect();
            let meshes = &mut self.meshes;
            let (group_of, groups) = crate::proxy::plan(
                &shapes,
                &projections,
                self.proxy_pixels,
                &mut |s| cached_mesh(meshes, s),
                &mut self.proxies,
            );
            let mut proxy_pushed = vec![false; groups.len()];
            let every_camera = 1u64
                .checked_shl(specs.len() as u32)
                .map_or(u64::MAX, |b| b - 1);
            for (s, group) in shapes.iter().zip(&group_of).rev() {
                let mut parts = u64::MAX;
                if let Some(g) = *group {
                    let grp = &groups[g];
                    if !std::mem::replace(&mut proxy_pushed[g], true) {
                        self.push_mesh(&grp.mesh.clone(), grp.model, grp.color, grp.proxy_cameras);
                    }
                    parts = every_camera & !grp.proxy_cameras;
                }
                if parts != 0 {
                    self.push_shape(s.shape, s.pose.to_mat4(), s.color, parts);
                }
            }
            let floor = Mat4::from_translation(Vec3::new(0.0, 0.0, -0.005));
            let floor_mesh = self.floor.clone();
            self.push_mesh(&floor_mesh, floor, FLOOR_COLOR, u64::MAX);
            let world_shapes = first_shape..self.shapes.len();
            for (k, (view, &projection)) in views.into_iter().zip(&projections).enumerate() {
                let start = self.camera_indices.len() as u32;
                self.camera_triangles(projection, k, world_shapes.clone(), first_vertex);
                let range = start..self.camera_indices.len() as u32;
                self.stats.push(crate::CameraStats {
                    world: w,
                    camera: view.name.clone(),
                    triangles: range.len() / 3,
                    proxies: groups
                        .iter()
                        .filter(|g| g.proxy_cameras >> k & 1 == 1)
                        .count(),
                });
                let size = (view.width, view.height);
                let layer = layers.entry(size).or_insert(0);
                let block = CameraUniform {
                    view_proj: projection.0.to_cols_array_2d(),
                };
                uniforms.resize(cameras.len() * gpu.uniform_stride as usize, 0);
                uniforms.extend_from_slice(bytemuck::bytes_of(&block));
                cameras.push(CameraJob {
                    world: w,
                    name: view.name,
                    size,
                    layer: *layer,
                    triangles: range.clone(),
                });
                *layer += 1;
            }
        }
        let mut out: Vec<Vec<(String, RgbImage)>> = jobs.iter().map(|_| Vec::new()).collect();
        if cameras.is_empty() {
            return Ok(out);
        }
        debug_assert_eq!(
            std::mem::size_of::<CameraUniform>() as u64,
            CAMERA_UNIFORM_SIZE
        );
        debug_assert_eq!(std::mem::size_of::<WorldVertex>() as u64, WORLD_VERTEX_SIZE);
        for (&(w, h), &n) in &layers {
            if n > gpu.max_layers {
                return Err(RenderError::Gpu(format!(
                    "{n} cameras of {w} x {h} in one batch exceed the device's {} layers; \
                     render fewer worlds per call",
                    gpu.max_layers
                )));
            }
            let fits = self.targets.get(&(w, h)).is_some_and(|t| t.capacity >= n);
            if !fits {
                let cap = n.next_power_of_two().min(gpu.max_layers);
                self.targets
                    .insert((w, h), Target::new(&gpu.device, w, h, cap));
            }
        }

        let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
        self.vertex_buffer
            .upload(gpu, bytemuck::cast_slice(&self.vertices));
        self.index_buffer
            .upload(gpu, bytemuck::cast_slice(&self.camera_indices));
        let regrown = self.uniform_buffer.upload(gpu, &uniforms);
        if regrown || self.bind_group.is_none() {
            self.bind_group = Some(self.bind_group(gpu));
        }
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("cameras"),
            });
        let vb = self.vertex_buffer.buffer.as_ref().expect("uploaded");
        let ib = self.index_buffer.buffer.as_ref().expect("uploaded");
        let bg = self.bind_group.as_ref().expect("created");
        for (slot, cam) in cameras.iter().enumerate() {
            let target = &self.targets[&cam.size];
            let [r, g, b] = BACKGROUND.map(f64::from);
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("camera"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target.layer_views[cam.layer as usize],
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &target.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&gpu.pipeline);
            let offset = (slot as u64 * gpu.uniform_stride) as u32;
            pass.set_bind_group(0, bg, &[offset]);
            pass.set_vertex_buffer(0, vb.slice(..));
            pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(cam.triangles.clone(), 0, 0..1);
        }
        for (size, &n) in &layers {
            self.targets[size].copy_out(&mut encoder, n);
        }
        gpu.queue.submit([encoder.finish()]);

        let (tx, rx) = std::sync::mpsc::channel();
        for (&size, &n) in &layers {
            let t = &self.targets[&size];
            let tx = tx.clone();
            t.readback.slice(..t.layer_bytes() * n as u64).map_async(
                wgpu::MapMode::Read,
                move |r| {
                    let _ = tx.send((size, r));
                },
            );
        }
        drop(tx);
        let polled = gpu.device.poll(wgpu::PollType::wait_indefinitely());
        let (mapped, failed): (Vec<_>, Vec<_>) = rx.iter().partition(|(_, r)| r.is_ok());
        let result = (|| {
            polled.map_err(|e| RenderError::Gpu(e.to_string()))?;
            if let Some((_, Err(e))) = failed.first() {
                return Err(RenderError::Gpu(format!("mapping the images: {e}")));
            }
            if let Some(e) = block_on(scope.pop()) {
                return Err(RenderError::Gpu(e.to_string()));
            }
            let views = mapped
                .iter()
                .map(|&(size, _)| {
                    let t = &self.targets[&size];
                    let view = t
                        .readback
                        .slice(..t.layer_bytes() * layers[&size] as u64)
                        .get_mapped_range()
                        .map_err(|e| RenderError::Gpu(format!("reading the images: {e}")))?;
                    Ok((size, view))
                })
                .collect::<Result<HashMap<(u32, u32), wgpu::BufferView>, RenderError>>()?;
            for cam in cameras {
                let t = &self.targets[&cam.size];
                let data = t.rgb_of_layer(&views[&cam.size], cam.layer);
                out[cam.world].push((
                    cam.name,
                    RgbImage {
                        width: t.width,
                        height: t.height,
                        data,
                    },
                ));
            }
            Ok(out)
        })();
        // Unmap whatever was mapped, also after an error, so that the next batch can map again.
        for (size, _) in &mapped {
            self.targets[size].readback.unmap();
        }
        result
    }

    fn bind_group(&self, gpu: &Gpu) -> wgpu::BindGroup {
        gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("camera"),
            layout: &gpu.camera_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: self.uniform_buffer.buffer.as_ref().expect("uploaded"),
                    offset: 0,
                    size: wgpu::BufferSize::new(CAMERA_UNIFORM_SIZE),
                }),
            }],
        })
    }
}

/// Appends `mesh` moved by the rigid transform `model`, in `color`.
fn push_mesh(
    vertices: &mut Vec<WorldVertex>,
    indices: &mut Vec<u32>,
    mesh: &Mesh,
    model: Mat4,
    color: [f32; 3],
) {
    let c = color.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
    let color = [c[0], c[1], c[2], 255];
    let base = vertices.len() as u32;
    vertices.extend(mesh.vertices.iter().map(|v| WorldVertex {
        position: model.transform_point3(Vec3::from(v.position)).into(),
        normal: model.transform_vector3(Vec3::from(v.normal)).into(),
        color,
    }));
    indices.extend(mesh.indices.iter().map(|i| base + i));
}
