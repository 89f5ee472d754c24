//! A small convolutional stem before the patch tokens: the hMLP stem of Touvron et al. (2022,
//! "Three things everyone should know about Vision Transformers"), two stacked convolutions
//! whose stride equals their kernel, each followed by GELU:
//!
//! - level 1: 4×4 convolution, stride 4, `3 → C` channels (on every 4×4 pixel block);
//! - level 2: 2×2 convolution, stride 2, `C → 2C` channels (on every 2×2 block of level 1);
//!
//! then the model's `patch_embed` projects the `(p/8)²·2C` features of a patch to the prefix
//! width. Because stride equals kernel, every level is patch-local: applying the stem to each
//! patch separately is exactly applying the convolutions to the whole image, so the stem works on
//! the same `[b, n, 3·p²]` patch tensors as the linear projection (channel-major inside a patch,
//! `dataset::image::patchify`). Off by default (`PolicyConfig::stem_width = 0`: the linear patch
//! projection, the "vision encoder" of the original setup); `train pretrain --stem-width C`.

use super::layers::{dense, gelu_tanh};
use crate::util::rng::SeededRng;
use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor};

/// Kernel (= stride) of the first level.
pub const LEVEL1_KERNEL: usize = 4;
/// Kernel (= stride) of the second level.
pub const LEVEL2_KERNEL: usize = 2;
/// The patch side must be a multiple of this (both levels tile it).
pub const PATCH_MULTIPLE: usize = LEVEL1_KERNEL * LEVEL2_KERNEL;

/// The two-level hMLP stem (see the module docs).
#[derive(Module, Debug)]
pub struct PatchStem {
    /// Level 1: `[3·4·4, C]`.
    pub level1: Linear,
    /// Level 2: `[4·C, 2C]`.
    pub level2: Linear,
    /// Patch side `p`.
    pub patch: usize,
    /// Level-1 width `C`.
    pub width: usize,
}

impl PatchStem {
    /// A new stem for `patch`-sided patches with level-1 width `width` (Kaiming-uniform init).
    pub fn new(patch: usize, width: usize, rng: &mut SeededRng, device: &Device) -> Self {
        let k1 = LEVEL1_KERNEL * LEVEL1_KERNEL;
        let k2 = LEVEL2_KERNEL * LEVEL2_KERNEL;
        Self {
            level1: dense(3 * k1, width, rng, device),
            level2: dense(k2 * width, 2 * width, rng, device),
            patch,
            width,
        }
    }

    /// Feature length per patch after the stem, `(p/8)²·2C` (the input of `patch_embed`).
    pub fn out_dim(patch: usize, width: usize) -> usize {
        (patch / PATCH_MULTIPLE).pow(2) * 2 * width
    }

    /// `[b, n, 3·p²]` patches → `[b, n, (p/8)²·2C]` features.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let [b, n, _] = x.dims();
        let (p, c) = (self.patch, self.width);
        let m = b * n;
        let (k1, k2) = (LEVEL1_KERNEL, LEVEL2_KERNEL);
        // Level 1: pixel (ch, y = Y·4 + yy, x = X·4 + xx) → block (Y, X), features (ch, yy, xx).
        let g = p / k1;
        let x = x
            .reshape([m, 3, g, k1, g, k1])
            .permute([0, 2, 4, 1, 3, 5])
            .reshape([m * g * g, 3 * k1 * k1]);
        let x = gelu_tanh(self.level1.forward(x));
        // Level 2: cell (Y = Y2·2 + y2, X = X2·2 + x2) → block (Y2, X2), features (y2, x2, ch).
        let h = g / k2;
        let x = x
            .reshape([m, h, k2, h, k2, c])
            .permute([0, 1, 3, 2, 4, 5])
            .reshape([m * h * h, k2 * k2 * c]);
        let x = gelu_tanh(self.level2.forward(x));
        x.reshape([b, n, h * h * 2 * c])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::model_io::host_vec;
    use burn::tensor::TensorData;

    fn device() -> Device {
        Device::flex()
    }

    fn gelu(v: f32) -> f32 {
        0.5 * v * (1.0 + ((2.0 / std::f32::consts::PI).sqrt() * (v + 0.044715 * v * v * v)).tanh())
    }

    /// `x · W + b` of a burn Linear, on the host.
    fn host_linear(l: &Linear, x: &[f32]) -> Vec<f32> {
        let [d_in, d_out] = l.weight.dims();
        let w = host_vec(l.weight.val());
        let bias = host_vec(l.bias.as_ref().unwrap().val());
        assert_eq!(x.len(), d_in);
        (0..d_out)
            .map(|o| bias[o] + (0..d_in).map(|i| x[i] * w[i * d_out + o]).sum::<f32>())
            .collect()
    }

    /// The stem written as two plain strided convolutions over one patch's pixels.
    fn reference(stem: &PatchStem, px: &[f32]) -> Vec<f32> {
        let (p, c) = (stem.patch, stem.width);
        let at = |ch: usize, y: usize, x: usize| px[ch * p * p + y * p + x];
        let g = p / 4;
        let mut l1 = vec![vec![0.0f32; c]; g * g];
        for by in 0..g {
            for bx in 0..g {
                let mut v = Vec::new();
                for ch in 0..3 {
                    for yy in 0..4 {
                        for xx in 0..4 {
                            v.push(at(ch, by * 4 + yy, bx * 4 + xx));
                        }
                    }
                }
                l1[by * g + bx] = host_linear(&stem.level1, &v)
                    .into_iter()
                    .map(gelu)
                    .collect();
            }
        }
        let h = g / 2;
        let mut out = Vec::new();
        for by in 0..h {
            for bx in 0..h {
                let mut v = Vec::new();
                for yy in 0..2 {
                    for xx in 0..2 {
                        v.extend_from_slice(&l1[(by * 2 + yy) * g + bx * 2 + xx]);
                    }
                }
                out.extend(host_linear(&stem.level2, &v).into_iter().map(gelu));
            }
        }
        out
    }

    #[test]
    fn the_stem_is_two_strided_convolutions_on_each_patch() {
        let d = device();
        let mut rng = SeededRng::derived(3, "stem");
        for (p, c) in [(8, 4), (16, 6)] {
            let stem = PatchStem::new(p, c, &mut rng, &d);
            let (b, n) = (2, 3);
            let len = b * n * 3 * p * p;
            let px: Vec<f32> = (0..len)
                .map(|i| ((i * 7919) % 1000) as f32 / 500.0 - 1.0)
                .collect();
            let x = Tensor::<3>::from_data(TensorData::new(px.clone(), [b, n, 3 * p * p]), &d);
            let y = stem.forward(x);
            assert_eq!(y.dims(), [b, n, PatchStem::out_dim(p, c)]);
            let y = host_vec(y);
            let per = PatchStem::out_dim(p, c);
            for k in 0..b * n {
                let want = reference(&stem, &px[k * 3 * p * p..(k + 1) * 3 * p * p]);
                for (i, (a, w)) in y[k * per..(k + 1) * per].iter().zip(&want).enumerate() {
                    assert!(
                        (a - w).abs() < 1e-4,
                        "p {p} patch {k} feature {i}: {a} vs {w}"
                    );
                }
            }
        }
    }

    #[test]
    fn gradients_reach_both_levels() {
        let d = Device::flex().autodiff();
        let mut rng = SeededRng::derived(4, "stem");
        let stem = PatchStem::new(16, 4, &mut rng, &d);
        let px: Vec<f32> = (0..2 * 3 * 256).map(|i| (i as f32 * 0.37).sin()).collect();
        let x = Tensor::<3>::from_data(TensorData::new(px, [1, 2, 768]), &d);
        let grads = stem.forward(x).square().sum().backward();
        for (name, w) in [
            ("level1", &stem.level1.weight),
            ("level2", &stem.level2.weight),
        ] {
            let g = w.grad(&grads).expect("gradient");
            let norm: f32 = g.square().sum().into_scalar();
            assert!(norm > 0.0, "{name} gets no gradient");
        }
    }
}
