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
//!   left to the GPU;
//! - **between pixel centres** (2026-12-18): all three vertices in front of the camera and no
//!   pixel centre (column or row) within the projected triangle's bounding box widened by
//!   `CENTRE_MARGIN` (1/64 pixel, four times lavapipe's 1/256-pixel vertex snapping). Without
//!   multisampling a fragment is made only where a triangle covers a pixel centre, so such a
//!   triangle gives none. At 128 x 128 many of a LIBERO scene's triangles are this small
//!   (the Panda's hull facets, the objects' meshes, distant box faces).
//!
//! On a software rasteriser (lavapipe) every triangle costs vertex shading, clipping and setup,
//! and a camera sees about half of every closed shape from behind and much of the scene outside
//! its view (crates/render/README.md).

use phaselora_sim::rapier3d::glamx::{Mat4, Vec4};

/// Relative margin of the back-face test.
const BACK_MARGIN: f32 = 1e-4;
/// Margin of the pixel-centre test, in pixels.
const CENTRE_MARGIN: f32 = 1.0 / 64.0;

/// Whether some pixel centre `k + 0.5` (k integer, window coordinates) lies in `[lo, hi]`
/// widened by `CENTRE_MARGIN`.
fn has_centre(lo: f32, hi: f32) -> bool {
    (hi - 0.5 + CENTRE_MARGIN).floor() >= (lo - 0.5 - CENTRE_MARGIN).ceil()
}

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

/// Whether the GPU can draw a fragment of the triangle with clip coordinates `a, b, c` on a
/// `size` (width, height) viewport.
fn may_be_visible(a: Vec4, b: Vec4, c: Vec4, size: (f32, f32)) -> bool {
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
    if p - q < -BACK_MARGIN * (p.abs() + q.abs()) {
        return false;
    }
    // Window coordinates: x to the right, y mirrored (the set of pixel-centre rows is the
    // same either way up).
    let (w, h) = (size.0 * 0.5, size.1 * 0.5);
    let (x0, x1, x2) = ((ax + 1.0) * w, (bx + 1.0) * w, (cx + 1.0) * w);
    let (y0, y1, y2) = ((ay + 1.0) * h, (by + 1.0) * h, (cy + 1.0) * h);
    has_centre(x0.min(x1).min(x2), x0.max(x1).max(x2))
        && has_centre(y0.min(y1).min(y2), y0.max(y1).max(y2))
}

/// Appends to `out` the triangles of `indices` (into `positions`, world space) that the camera
/// with `view_proj` and image `size` (width, height) may draw, in their order. `clip` is
/// scratch space.
pub(crate) fn visible_triangles(
    view_proj: Mat4,
    size: (u32, u32),
    positions: impl ExactSizeIterator<Item = [f32; 3]>,
    base: u32,
    indices: &[u32],
    clip: &mut Vec<Vec4>,
    out: &mut Vec<u32>,
) {
    clip.clear();
    clip.extend(positions.map(|p| view_proj * Vec4::new(p[0], p[1], p[2], 1.0)));
    for t in indices.chunks_exact(3) {
        let v = |i: u32| clip[(i - base) as usize];
        if may_be_visible(v(t[0]), v(t[1]), v(t[2]), (size.0 as f32, size.1 as f32)) {
            out.extend_from_slice(t);
        }
    }
}
