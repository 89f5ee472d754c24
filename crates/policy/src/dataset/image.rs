//! Image preprocessing: bilinear resize (optionally from a crop box), colour jitter, patchify.
//!
//! Augmentation (training only, seeded, per sample; public-code values): non-wrist views get a
//! random 95 % crop resized back; every view gets brightness ×[0.7, 1.3], contrast ×[0.6, 1.4]
//! and saturation ×[0.5, 1.5]. Rotation (±5° in the public code) is not applied.

use super::format::RgbImage;
use crate::util::rng::SeededRng;

/// Random augmentation parameters of one view.
#[derive(Clone, Copy, Debug)]
pub struct Augment {
    /// Crop box `[x0, y0, w, h]` in relative coordinates.
    pub crop: [f32; 4],
    /// Brightness, contrast, saturation factors.
    pub jitter: [f32; 3],
}

impl Augment {
    /// Draws augmentation parameters; `wrist` views are not cropped.
    pub fn draw(rng: &mut SeededRng, wrist: bool) -> Self {
        let crop = if wrist {
            [0.0, 0.0, 1.0, 1.0]
        } else {
            let s = 0.95;
            [
                rng.uniform_range(0.0, 1.0 - s),
                rng.uniform_range(0.0, 1.0 - s),
                s,
                s,
            ]
        };
        let jitter = [
            rng.uniform_range(0.7, 1.3),
            rng.uniform_range(0.6, 1.4),
            rng.uniform_range(0.5, 1.5),
        ];
        Self { crop, jitter }
    }
}

/// Resizes (bilinear) `img` to `size²` (from `crop` if given), applies jitter, maps to `[-1, 1]`
/// and returns `(size/patch)²` patches of `3·patch²` values (channel-major inside a patch).
pub fn patchify(img: &RgbImage, size: usize, patch: usize, aug: Option<&Augment>) -> Vec<f32> {
    let (w, h) = (img.width as usize, img.height as usize);
    let crop = aug.map(|a| a.crop).unwrap_or([0.0, 0.0, 1.0, 1.0]);
    let mut px = vec![0.0f32; size * size * 3];
    let sample = |x: f32, y: f32, c: usize| -> f32 {
        let x = x.clamp(0.0, (w - 1) as f32);
        let y = y.clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (x.floor() as usize, y.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let g = |xx: usize, yy: usize| img.data[(yy * w + xx) * 3 + c] as f32 / 255.0;
        (g(x0, y0) * (1.0 - fx) + g(x1, y0) * fx) * (1.0 - fy)
            + (g(x0, y1) * (1.0 - fx) + g(x1, y1) * fx) * fy
    };
    for y in 0..size {
        for x in 0..size {
            let sx = (crop[0] + crop[2] * (x as f32 + 0.5) / size as f32) * w as f32 - 0.5;
            let sy = (crop[1] + crop[3] * (y as f32 + 0.5) / size as f32) * h as f32 - 0.5;
            for c in 0..3 {
                px[(y * size + x) * 3 + c] = sample(sx, sy, c);
            }
        }
    }
    if let Some(a) = aug {
        let [b, ct, s] = a.jitter;
        let mean = px.iter().sum::<f32>() / px.len() as f32;
        for p in px.chunks_exact_mut(3) {
            let gray = 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
            for v in p.iter_mut() {
                let mut u = *v * b;
                u = (u - mean * b) * ct + mean * b;
                u = (u - gray * b) * s + gray * b;
                *v = u.clamp(0.0, 1.0);
            }
        }
    }
    let n = size / patch;
    let mut out = Vec::with_capacity(size * size * 3);
    for py in 0..n {
        for pxi in 0..n {
            for c in 0..3 {
                for yy in 0..patch {
                    for xx in 0..patch {
                        let (y, x) = (py * patch + yy, pxi * patch + xx);
                        out.push(px[(y * size + x) * 3 + c] * 2.0 - 1.0);
                    }
                }
            }
        }
    }
    out
}
