//! Per-camera triangle culling on the CPU, before the rasteriser sees the triangles: a
//! triangle is dropped only when the GPU could not draw a fragment of it either, so the images
//! are bit for bit those of the full triangle list (tested in `tests/culling.rs`):
//!
//! - **outside the view volume**: all three vertices beyond the same clip plane (left, right,
//!   bottom, top, near, far); pixel centres lie half a pixel inside the image border, so such a
//!   triangle covers none;
//! - **back-facing**: all three vertices in front of the camera and the projected triangle
//!   wound clockwise by more than a relative margin of 1e-4 (the pipeline culls back faces,
//!   `cull_mode = Back`, counter-clockwise front); edge-on and nearly degenerate triangles are
//!   left to the GPU.
//!
//! On a software rasteriser (lavapipe) every triangle costs vertex shading, clipping and setup,
//! and a camera sees about half of every closed shape from behind and much of the scene outside
//! its view (crates/render/README.md).

use phaselora_sim::rapier3d::glamx::{Mat4, Vec4};

/// Relative margin of the back-face test.
const BACK_MARGIN: f32 = 1e-4;

/// Outcode bit per clip plane a clip-space point lies beyond.
fn outcode(c: Vec4) -> u8 {
    let mut o = 0;
    if c.x < -c.w {
        o |= 1;
    }
    if c.x > c.w {
        o |= 2;
    }
    if c.y < -c.w {
        o |= 4;
    }
    if c.y > c.w {
        o |= 8;
    }
    if c.z < 0.0 {
        o |= 16;
    }
    if c.z > c.w {
        o |= 32;
    }
    o
}

/// Whether the GPU can draw a fragment of the triangle with clip coordinates `a, b, c`.
fn may_be_visible(a: Vec4, b: Vec4, c: Vec4) -> bool {
    if outcode(a) & outcode(b) & outcode(c) != 0 {
        return false;
    }
    if a.w <= 0.0 || b.w <= 0.0 || c.w <= 0.0 {
        return true; // crosses the camera plane: the GPU clips it
    }
    let (ax, ay) = (a.x / a.w, a.y / a.w);
    let (bx, by) = (b.x / b.w, b.y / b.w);
    let (cx, cy) = (c.x / c.w, c.y / c.w);
    let p = (bx - ax) * (cy - ay);
    let q = (cx - ax) * (by - ay);
    // Counter-clockwise (front) when p - q > 0.
    p - q >= -BACK_MARGIN * (p.abs() + q.abs())
}

/// Clip coordinates of world-space `positions` under `view_proj`, into `clip` (as long).
pub(crate) fn clip_positions(
    view_proj: Mat4,
    positions: impl ExactSizeIterator<Item = [f32; 3]>,
    clip: &mut [Vec4],
) {
    for (c, p) in clip.iter_mut().zip(positions) {
        *c = view_proj * Vec4::new(p[0], p[1], p[2], 1.0);
    }
}

/// Appends to `out` the triangles of `indices` that the camera may draw, in their order;
/// `clip[i - base]` holds the clip coordinates of vertex `i` ([`clip_positions`]).
pub(crate) fn append_visible(clip: &[Vec4], base: u32, indices: &[u32], out: &mut Vec<u32>) {
    for t in indices.chunks_exact(3) {
        let v = |i: u32| clip[(i - base) as usize];
        if may_be_visible(v(t[0]), v(t[1]), v(t[2])) {
            out.extend_from_slice(t);
        }
    }
}
