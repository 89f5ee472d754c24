//! Seeded randomness whose state can be saved and restored bit for bit.
//!
//! Every random draw of this crate (parameter init, flow noise and time, dropout masks, image
//! augmentation, batch sampling, random descriptors) comes from a [`SeededRng`], never from a
//! backend's global generator, so that `--resume` continues bitwise-identically.

use burn::tensor::{Device, Tensor, TensorData};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};

/// A ChaCha8 generator with a serialisable position.
#[derive(Clone, Debug)]
pub struct SeededRng {
    inner: ChaCha8Rng,
}

/// The saved position of a [`SeededRng`].
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RngState {
    /// Seed bytes as hex.
    pub seed_hex: String,
    /// Stream number.
    pub stream: u64,
    /// Word position, as a decimal string (u128 does not fit JSON numbers).
    pub word_pos: String,
}

impl SeededRng {
    /// A generator from a 64-bit seed.
    pub fn new(seed: u64) -> Self {
        Self {
            inner: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// An independent generator derived from this seed and a label (e.g. per module).
    pub fn derived(seed: u64, label: &str) -> Self {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in label.bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100_0000_01b3);
        }
        Self::new(seed ^ h)
    }

    /// Saves the position.
    pub fn state(&self) -> RngState {
        RngState {
            seed_hex: self
                .inner
                .get_seed()
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect(),
            stream: self.inner.get_stream(),
            word_pos: self.inner.get_word_pos().to_string(),
        }
    }

    /// Restores a saved position; `None` if the state is malformed.
    pub fn from_state(state: &RngState) -> Option<Self> {
        if state.seed_hex.len() != 64 {
            return None;
        }
        let mut seed = [0u8; 32];
        for (i, b) in seed.iter_mut().enumerate() {
            *b = u8::from_str_radix(state.seed_hex.get(2 * i..2 * i + 2)?, 16).ok()?;
        }
        let mut inner = ChaCha8Rng::from_seed(seed);
        inner.set_stream(state.stream);
        inner.set_word_pos(state.word_pos.parse().ok()?);
        Some(Self { inner })
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f32 {
        self.inner.random::<f32>()
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform_range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform integer in `[0, n)`.
    pub fn below(&mut self, n: usize) -> usize {
        self.inner.random_range(0..n.max(1))
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f32 {
        rand_distr::StandardNormal.sample(&mut self.inner)
    }

    /// Beta(a, b) sample.
    pub fn beta(&mut self, a: f32, b: f32) -> f32 {
        rand_distr::Beta::new(a, b)
            .expect("beta parameters are positive constants")
            .sample(&mut self.inner)
    }

    /// `n` standard normals.
    pub fn normals(&mut self, n: usize) -> Vec<f32> {
        (0..n).map(|_| self.normal()).collect()
    }

    /// A tensor of N(0, std²) entries.
    pub fn normal_tensor<const D: usize>(
        &mut self,
        shape: [usize; D],
        std: f32,
        device: &Device,
    ) -> Tensor<D> {
        let n = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|_| self.normal() * std).collect();
        Tensor::from_data(TensorData::new(v, shape), device)
    }

    /// A dropout keep-mask of `n` entries, `1/keep` with probability `keep` and 0 otherwise: the
    /// same values (and generator position) as `n` calls of `uniform() < keep`, drawn in bulk.
    pub fn keep_mask(&mut self, n: usize, keep: f32) -> Vec<f32> {
        let mut words = vec![0u32; n];
        // Fills with consecutive 32-bit outputs of the generator (little-endian words).
        self.inner.fill(&mut words[..]);
        let scale = 1.0 / keep;
        words
            .iter()
            .map(|&w| {
                // `uniform()`: the top 24 bits of one 32-bit word, times 2^-24.
                let u = (w >> 8) as f32 * (1.0 / (1u32 << 24) as f32);
                if u < keep { scale } else { 0.0 }
            })
            .collect()
    }

    /// A tensor of U(-bound, bound) entries.
    pub fn uniform_tensor<const D: usize>(
        &mut self,
        shape: [usize; D],
        bound: f32,
        device: &Device,
    ) -> Tensor<D> {
        let n = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|_| self.uniform_range(-bound, bound)).collect();
        Tensor::from_data(TensorData::new(v, shape), device)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bulk_keep_mask_equals_per_draw_uniforms() {
        let (mut a, mut b) = (SeededRng::new(11), SeededRng::new(11));
        a.uniform();
        b.uniform();
        let bulk = a.keep_mask(5000, 0.9);
        let one: Vec<f32> = (0..5000)
            .map(|_| if b.uniform() < 0.9 { 1.0 / 0.9 } else { 0.0 })
            .collect();
        assert_eq!(bulk, one);
        assert_eq!(
            a.uniform(),
            b.uniform(),
            "same generator position afterwards"
        );
        let kept = bulk.iter().filter(|&&v| v > 0.0).count();
        assert!((4400..4600).contains(&kept), "{kept} kept of 5000");
    }

    #[test]
    fn state_roundtrip_continues_identically() {
        let mut a = SeededRng::new(7);
        for _ in 0..13 {
            a.normal();
        }
        let mut b = SeededRng::from_state(&a.state()).unwrap();
        let xa: Vec<f32> = (0..20).map(|_| a.normal()).collect();
        let xb: Vec<f32> = (0..20).map(|_| b.normal()).collect();
        assert_eq!(xa, xb);
    }
}
