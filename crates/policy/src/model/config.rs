//! Model sizes and switches, with the `tiny`, `small`, `small64` and `base` presets.

use crate::adapters::AdapterSettings;
use crate::error::{PolicyError, Result};
use burn::config::Config;

/// Configuration of the mini-VLA policy.
///
/// Both transformers share depth, heads and head dim (as π0's two Gemma experts must). Images are
/// resized to `image_size²` and cut into `patch_size²` patches (the "vision encoder" is a patch
/// projection plus per-camera learned positions, followed by the prefix transformer).
#[derive(Config, Debug, PartialEq)]
pub struct PolicyConfig {
    /// Camera names, in token order. A camera missing from an observation is a zero image whose
    /// tokens are masked out (π0.5's dummy-slot convention).
    pub cameras: Vec<String>,
    /// Proprioceptive state length.
    pub state_dim: usize,
    /// Token-embedding table size (from the tokenizer).
    pub vocab_size: usize,
    /// Image side after resizing.
    #[config(default = 32)]
    pub image_size: usize,
    /// Patch side.
    #[config(default = 8)]
    pub patch_size: usize,
    /// openpi's `resize_with_pad` (aspect kept, black padding, antialiased filter) instead of
    /// point-sampled bilinear stretching (the original path; see `dataset::image`).
    #[config(default = false)]
    pub resize_with_pad: bool,
    /// Level-1 width `C` of the convolutional hMLP stem before the patch projection
    /// (`model::stem`); 0 = none: the linear patch projection alone (the original setup).
    /// Needs `patch_size` divisible by 8.
    #[config(default = 0)]
    pub stem_width: usize,
    /// Text tokens (BOS included).
    #[config(default = 12)]
    pub max_text_len: usize,
    /// Prefix (VLM) width.
    #[config(default = 128)]
    pub prefix_width: usize,
    /// Prefix MLP hidden size.
    #[config(default = 256)]
    pub prefix_mlp: usize,
    /// Action-expert width.
    #[config(default = 64)]
    pub expert_width: usize,
    /// Action-expert MLP hidden size.
    #[config(default = 128)]
    pub expert_mlp: usize,
    /// Layers of each transformer.
    #[config(default = 4)]
    pub depth: usize,
    /// Attention heads (both transformers).
    #[config(default = 4)]
    pub heads: usize,
    /// Head dimension.
    #[config(default = 32)]
    pub head_dim: usize,
    /// Action horizon H.
    #[config(default = 10)]
    pub horizon: usize,
    /// Add a state token to the prefix (π0.5-LIBERO gives the policy no state: default off).
    #[config(default = false)]
    pub state_in_prefix: bool,
    /// Router hidden size (paper 128).
    #[config(default = 128)]
    pub router_hidden: usize,
    /// Past chunks in the router history (paper 6).
    #[config(default = 6)]
    pub router_history_chunks: usize,
    /// Executed steps kept per past chunk in the router history (paper 5).
    #[config(default = 5)]
    pub router_chunk_prefix: usize,
    /// Steps of each predicted chunk that the closed loop executes before replanning (paper:
    /// LIBERO 5 of H = 10; real-world 10 of H = 50). The router history keeps the first
    /// `router_chunk_prefix` of them per chunk, so chunk starts are `execute_steps` apart.
    #[config(default = 5)]
    pub execute_steps: usize,
    /// Router input dropout in training (0.1).
    #[config(default = 0.1)]
    pub router_dropout: f32,
    /// Also feed the normalised state to the router (public code; the paper's router has no state).
    #[config(default = false)]
    pub router_state_input: bool,
    /// Euler steps at inference (10).
    #[config(default = 10)]
    pub euler_steps: usize,
    /// Adapters (None = pretraining: dense, everything trainable).
    #[config(default = "None")]
    pub adapter: Option<AdapterSettings>,
}

impl PolicyConfig {
    /// A named preset: `tiny` (tests), `small` (2-core CPU training), `small64` (`small` with the
    /// image path chosen by measurement for CPU training in issue 11: 64 x 64 images,
    /// resize-with-pad, 16 px patches, so the token count stays `small`'s; 96 x 96 images and
    /// the convolutional stem gave no more success per CPU-minute, `runs/learned/RESULTS.md`
    /// rounds 8 and 10), `base` (GPU).
    pub fn preset(
        name: &str,
        cameras: Vec<String>,
        state_dim: usize,
        vocab_size: usize,
    ) -> Result<Self> {
        let c = PolicyConfig::new(cameras, state_dim, vocab_size);
        Ok(match name {
            "tiny" => c
                .with_image_size(16)
                .with_patch_size(8)
                .with_max_text_len(8)
                .with_prefix_width(32)
                .with_prefix_mlp(64)
                .with_expert_width(32)
                .with_expert_mlp(64)
                .with_depth(2)
                .with_heads(2)
                .with_head_dim(16)
                .with_router_hidden(16),
            "small" => c,
            "small64" => c
                .with_image_size(64)
                .with_patch_size(16)
                .with_resize_with_pad(true),
            "base" => c
                .with_image_size(96)
                .with_patch_size(12)
                .with_max_text_len(24)
                .with_prefix_width(512)
                .with_prefix_mlp(2048)
                .with_expert_width(256)
                .with_expert_mlp(1024)
                .with_depth(8)
                .with_heads(8)
                .with_head_dim(64),
            other => {
                return Err(PolicyError::config(
                    "preset",
                    format!("unknown preset `{other}` (tiny, small, small64, base)"),
                ));
            }
        })
    }

    /// Checks the invariants the model relies on.
    pub fn check(&self) -> Result<()> {
        if self.cameras.is_empty() {
            return Err(PolicyError::config(
                "cameras",
                "at least one camera is needed",
            ));
        }
        if self.patch_size == 0 || !self.image_size.is_multiple_of(self.patch_size) {
            return Err(PolicyError::config("patch_size", "must divide image_size"));
        }
        if self.stem_width > 0 && !self.patch_size.is_multiple_of(super::stem::PATCH_MULTIPLE) {
            return Err(PolicyError::config(
                "stem_width",
                format!(
                    "the stem tiles a patch with {}x{} blocks: patch_size must be a multiple of {}, got {}",
                    super::stem::PATCH_MULTIPLE,
                    super::stem::PATCH_MULTIPLE,
                    super::stem::PATCH_MULTIPLE,
                    self.patch_size
                ),
            ));
        }
        for (f, v) in [
            ("depth", self.depth),
            ("heads", self.heads),
            ("head_dim", self.head_dim),
            ("horizon", self.horizon),
            ("euler_steps", self.euler_steps),
            ("max_text_len", self.max_text_len),
        ] {
            if v == 0 {
                return Err(PolicyError::config(f, "must be positive"));
            }
        }
        if self.execute_steps == 0 || self.execute_steps > self.horizon {
            return Err(PolicyError::config(
                "execute_steps",
                format!(
                    "must be in 1..={} (the horizon), got {}",
                    self.horizon, self.execute_steps
                ),
            ));
        }
        if self.router_chunk_prefix == 0 || self.router_chunk_prefix > self.execute_steps {
            return Err(PolicyError::config(
                "router_chunk_prefix",
                format!(
                    "the history keeps executed steps only: must be in 1..={} (execute_steps), got {}",
                    self.execute_steps, self.router_chunk_prefix
                ),
            ));
        }
        if let Some(a) = &self.adapter
            && (a.vlm_rank == 0 || a.expert_rank == 0)
        {
            return Err(PolicyError::config(
                "adapter.rank",
                "ranks must be positive",
            ));
        }
        Ok(())
    }

    /// Image patches per camera.
    pub fn patches_per_camera(&self) -> usize {
        (self.image_size / self.patch_size).pow(2)
    }

    /// Prefix length: image tokens, text tokens, optional state token.
    pub fn prefix_len(&self) -> usize {
        self.cameras.len() * self.patches_per_camera()
            + self.max_text_len
            + self.state_in_prefix as usize
    }

    /// Router history length (30 = 6 × 5).
    pub fn history_len(&self) -> usize {
        self.router_history_chunks * self.router_chunk_prefix
    }

    /// Attention width `heads × head_dim`.
    pub fn attn_width(&self) -> usize {
        self.heads * self.head_dim
    }

    /// `(d_in, d_out)` of the seven adapted projections of one layer of a side.
    pub fn layer_projections(&self, width: usize, mlp: usize) -> [(usize, usize); 7] {
        let a = self.attn_width();
        [
            (width, a),
            (width, a),
            (width, a),
            (a, width),
            (width, mlp),
            (width, mlp),
            (mlp, width),
        ]
    }

    /// All adapted projections of the prefix side.
    pub fn prefix_projections(&self) -> Vec<(usize, usize)> {
        (0..self.depth)
            .flat_map(|_| self.layer_projections(self.prefix_width, self.prefix_mlp))
            .collect()
    }

    /// All adapted projections of the action expert.
    pub fn expert_projections(&self) -> Vec<(usize, usize)> {
        (0..self.depth)
            .flat_map(|_| self.layer_projections(self.expert_width, self.expert_mlp))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small64_is_small_with_the_measured_image_path() {
        let cams = || vec!["agentview".to_string(), "wrist".to_string()];
        let small = PolicyConfig::preset("small", cams(), 8, 95).unwrap();
        let s64 = PolicyConfig::preset("small64", cams(), 8, 95).unwrap();
        assert_eq!(
            (s64.image_size, s64.patch_size, s64.resize_with_pad),
            (64, 16, true)
        );
        // Same token count per camera as `small` (32 / 8 = 64 / 16), everything else equal.
        assert_eq!(
            s64.image_size / s64.patch_size,
            small.image_size / small.patch_size
        );
        let back = s64
            .clone()
            .with_image_size(small.image_size)
            .with_patch_size(small.patch_size)
            .with_resize_with_pad(small.resize_with_pad);
        assert_eq!(back, small);
        s64.check().unwrap();
        let err = PolicyConfig::preset("smal", cams(), 8, 95).unwrap_err();
        assert!(err.to_string().contains("small64"), "{err}");
    }
}
