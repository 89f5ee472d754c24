//! Image preprocessing: bilinear resize (optionally from a crop box), colour jitter, patchify.
//!
//! Two resize modes (`PolicyConfig::resize_with_pad`):
//! - point-sampled bilinear, stretching to a square (the original code path, default): at a 4x
//!   downscale (128 -> 32) it reads 4 of every 16 source pixels, so a 1-pixel finger or bowl
//!   rim can vanish or flicker between frames;
//! - openpi's `resize_with_pad`: keep the aspect ratio, pad with black, and resample with a
//!   triangle filter whose support grows with the downscale factor (what PIL's `BILINEAR`
//!   resize does), so every source pixel contributes.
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
        Self::draw_with_crop(rng, wrist, 0.95)
    }

    /// Draws augmentation parameters with a crop side of `scale` (1.0 = no crop; the RNG
    /// stream is the same for every scale).
    pub fn draw_with_crop(rng: &mut SeededRng, wrist: bool, scale: f32) -> Self {
        let crop = if wrist {
            [0.0, 0.0, 1.0, 1.0]
        } else {
            let s = scale.clamp(0.05, 1.0);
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

/// Separable triangle-filter weights mapping `n_out` output samples onto `[lo, lo + len)` of a
/// source axis of `n_in` pixels (PIL's antialiased bilinear: support scaled by the downscale).
fn filter_weights(n_in: usize, lo: f32, len: f32, n_out: usize) -> Vec<Vec<(usize, f32)>> {
    let scale = len / n_out as f32;
    let support = scale.max(1.0);
    (0..n_out)
        .map(|o| {
            let centre = lo + (o as f32 + 0.5) * scale;
            let a = ((centre - support).floor().max(0.0)) as usize;
            let b = ((centre + support).ceil() as usize).min(n_in);
            let mut w: Vec<(usize, f32)> = (a..b)
                .map(|i| {
                    let d = ((i as f32 + 0.5 - centre) / support).abs();
                    (i, (1.0 - d).max(0.0))
                })
                .filter(|(_, v)| *v > 0.0)
                .collect();
            let sum: f32 = w.iter().map(|(_, v)| v).sum();
            if sum > 0.0 {
                for (_, v) in &mut w {
                    *v /= sum;
                }
            } else {
                let i = (centre.floor().max(0.0) as usize).min(n_in - 1);
                w = vec![(i, 1.0)];
            }
            w
        })
        .collect()
}

/// openpi-style resize: the crop box of `img`, aspect kept, fitted into `size²`, black padding,
/// antialiased triangle filter. Returns `size²·3` values in `[0, 1]`, row-major RGB.
fn resize_with_pad(img: &RgbImage, size: usize, crop: [f32; 4]) -> Vec<f32> {
    let (w, h) = (img.width as usize, img.height as usize);
    let (cx, cy, cw, ch) = (
        crop[0] * w as f32,
        crop[1] * h as f32,
        crop[2] * w as f32,
        crop[3] * h as f32,
    );
    let ratio = (cw / size as f32).max(ch / size as f32);
    let (ow, oh) = (
        ((cw / ratio).round() as usize).clamp(1, size),
        ((ch / ratio).round() as usize).clamp(1, size),
    );
    let (px0, py0) = ((size - ow) / 2, (size - oh) / 2);
    let wx = filter_weights(w, cx, cw, ow);
    let wy = filter_weights(h, cy, ch, oh);
    // Horizontal pass into [h][ow][3], then vertical.
    let mut tmp = vec![0.0f32; h * ow * 3];
    for y in 0..h {
        for (o, ws) in wx.iter().enumerate() {
            for &(i, v) in ws {
                for c in 0..3 {
                    tmp[(y * ow + o) * 3 + c] += v * img.data[(y * w + i) * 3 + c] as f32;
                }
            }
        }
    }
    let mut px = vec![0.0f32; size * size * 3];
    for (oy, ws) in wy.iter().enumerate() {
        for ox in 0..ow {
            for c in 0..3 {
                let v: f32 = ws
                    .iter()
                    .map(|&(i, v)| v * tmp[(i * ow + ox) * 3 + c])
                    .sum();
                px[((oy + py0) * size + ox + px0) * 3 + c] = v / 255.0;
            }
        }
    }
    px
}

/// Resizes (bilinear) `img` to `size²` (from `crop` if given), applies jitter, maps to `[-1, 1]`
/// and returns `(size/patch)²` patches of `3·patch²` values (channel-major inside a patch).
pub fn patchify(img: &RgbImage, size: usize, patch: usize, aug: Option<&Augment>) -> Vec<f32> {
    patchify_with(img, size, patch, aug, false)
}

/// [`patchify`] with the resize mode chosen: `with_pad` = openpi's antialiased
/// aspect-preserving `resize_with_pad` (see the module docs).
pub fn patchify_with(
    img: &RgbImage,
    size: usize,
    patch: usize,
    aug: Option<&Augment>,
    with_pad: bool,
) -> Vec<f32> {
    let (w, h) = (img.width as usize, img.height as usize);
    let crop = aug.map(|a| a.crop).unwrap_or([0.0, 0.0, 1.0, 1.0]);
    let mut px = if with_pad {
        resize_with_pad(img, size, crop)
    } else {
        vec![0.0f32; size * size * 3]
    };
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
    for y in 0..if with_pad { 0 } else { size } {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn stripes(w: u32, h: u32) -> RgbImage {
        let mut data = Vec::new();
        for _ in 0..h {
            for x in 0..w {
                let v = if x % 4 == 1 || x % 4 == 2 { 255 } else { 0 };
                data.extend([v, v, v]);
            }
        }
        RgbImage {
            width: w,
            height: h,
            data,
        }
    }

    fn checker(w: u32, h: u32) -> RgbImage {
        let mut data = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let v = if (x + y) % 2 == 0 { 255 } else { 0 };
                data.extend([v, v, v]);
            }
        }
        RgbImage {
            width: w,
            height: h,
            data,
        }
    }

    #[test]
    fn antialiased_resize_averages_what_point_sampling_aliases() {
        // Vertical stripes, on at x % 4 in {1, 2}: 50 % grey over every 4 x 4 block. Bilinear
        // point sampling at an exact 4x step reads only the block's central 2 x 2 pixels (4 of
        // 16), which are all on: it sees pure white.
        let img = stripes(128, 128);
        let pad = patchify_with(&img, 32, 8, None, true);
        let mean = pad.iter().map(|v| (v + 1.0) / 2.0).sum::<f32>() / pad.len() as f32;
        let spread = pad
            .iter()
            .map(|v| ((v + 1.0) / 2.0 - 0.5).abs())
            .fold(0.0f32, f32::max);
        assert!(
            (mean - 0.5).abs() < 0.01 && spread < 0.05,
            "{mean} {spread}"
        );
        let point = patchify_with(&img, 32, 8, None, false);
        let pspread = point
            .iter()
            .map(|v| ((v + 1.0) / 2.0 - 0.5).abs())
            .fold(0.0f32, f32::max);
        assert!(pspread > 0.4, "{pspread}");
    }

    #[test]
    fn resize_with_pad_keeps_the_aspect_ratio_with_black_bars() {
        // A white 64x32 image fills the middle half of a 32x32 output; the rest is black (-1).
        let img = RgbImage {
            width: 64,
            height: 32,
            data: vec![255; 64 * 32 * 3],
        };
        let out = patchify_with(&img, 32, 32, None, true);
        // One patch, channel-major: channel 0 rows 0..8 black, 8..24 white, 24..32 black.
        for y in 0..32 {
            let v = out[y * 32 + 5];
            let want = if (8..24).contains(&y) { 1.0 } else { -1.0 };
            assert!((v - want).abs() < 1e-4, "row {y}: {v}");
        }
        // Same-size square input is the identity.
        let sq = checker(16, 16);
        let id = patchify_with(&sq, 16, 16, None, true);
        assert!((id[0] - 1.0).abs() < 1e-5 && (id[1] + 1.0).abs() < 1e-5);
    }
}
