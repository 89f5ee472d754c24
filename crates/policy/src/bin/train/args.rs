//! Command-line arguments of `train` (clap) and their mapping to the training configuration.

use clap::{Args, Parser, Subcommand};
use phaselora_policy::train::optim::LrSchedule;
use phaselora_policy::train::{AuxReduction, FlowNorm, TrainConfig};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "train",
    about = "PhaseLoRA policy: pretrain a mini-VLA, fine-tune it with an adapter, inspect datasets and parameter counts.\n\nA run folder holds `checkpoint/` (safetensors + config + norm stats + tokenizer + optimizer state) and `metrics.jsonl` (one JSON object per logged step)."
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) cmd: Cmd,
}

#[derive(Subcommand)]
pub(crate) enum Cmd {
    /// Write a synthetic demonstration dataset (no simulator needed).
    Synth {
        /// Output dataset folder.
        #[arg(long)]
        out: PathBuf,
        /// Episodes.
        #[arg(long, default_value_t = 32)]
        episodes: usize,
        /// Steps per episode.
        #[arg(long, default_value_t = 40)]
        steps: usize,
        /// Image side.
        #[arg(long, default_value_t = 32)]
        image_size: u32,
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Validate a dataset folder and print a JSON report (exit code 1 on problems).
    Validate {
        /// Dataset folder.
        dir: PathBuf,
    },
    /// Pretrain the full policy on a (multi-task) dataset.
    Pretrain {
        #[command(flatten)]
        run: RunArgs,
        /// Add a proprioceptive state token to the prefix (pi0.5-LIBERO gives the policy no
        /// state; off by default).
        #[arg(long)]
        state_in_prefix: bool,
        /// Action horizon H (paper: 10 on LIBERO, 50 in the real-world setting).
        #[arg(long, default_value_t = 10)]
        horizon: usize,
        /// Steps of each chunk executed before replanning (paper: 5 on LIBERO, 10 of 50 in the
        /// real-world setting); the router history keeps the first 5 of them per chunk.
        #[arg(long, default_value_t = 5)]
        execute_steps: usize,
        /// Image side after resizing (overrides the preset's; e.g. 64 with --patch-size 16
        /// keeps the `small` token count at 4x the pixels).
        #[arg(long)]
        image_size: Option<usize>,
        /// Patch side (overrides the preset's; must divide the image side).
        #[arg(long)]
        patch_size: Option<usize>,
        /// openpi's resize_with_pad (aspect kept, antialiased) instead of point-sampled
        /// bilinear stretching (the original path).
        #[arg(long)]
        resize_with_pad: bool,
        /// Width C of a convolutional hMLP stem before the patch projection (4x4 stride-4
        /// conv 3->C, GELU, 2x2 stride-2 conv C->2C, GELU; patch side a multiple of 8);
        /// 0 = none: the linear patch projection (the original setup, default).
        #[arg(long, default_value_t = 0)]
        stem_width: usize,
        /// openpi's normalisation of constant dimensions (they un-normalise to ~5e-7, not
        /// exactly their value; see dataset::stats).
        #[arg(long)]
        openpi_constant_dims: bool,
    },
    /// Fine-tune a frozen pretrained base with an adapter on one suite's dataset.
    Finetune {
        #[command(flatten)]
        run: RunArgs,
        /// Pretrained checkpoint folder.
        #[arg(long)]
        base: PathBuf,
        /// Adapter: lora, highrank_lora, dora, lora_moe, lora_sp, phaselora, random_descriptors, scalar_gate, no_proxy, p_only, e_only, no_pe.
        #[arg(long, default_value = "phaselora")]
        adapter: String,
        /// Prefix-side LoRA rank.
        #[arg(long, default_value_t = 8)]
        vlm_rank: usize,
        /// Action-expert rank.
        #[arg(long, default_value_t = 16)]
        expert_rank: usize,
        /// Use the public code's ablation route modes.
        #[arg(long)]
        reference_route_modes: bool,
        /// Feed the state to the router (public code).
        #[arg(long)]
        router_state_input: bool,
        /// Give the prefix (VLM) side plain LoRA for every method. By default DoRA, LoRA-MoE and
        /// LoRA-SP replace LoRA on both sides, as in the paper's baseline-fairness setting.
        #[arg(long)]
        lora_only_prefix: bool,
        /// LoRA-SP singular-value MLP hidden size (default: the paper's 256 scaled with the
        /// expert width, 256 · width / 1024, at least 8: tiny 8, small 16, base 64).
        #[arg(long)]
        lora_sp_hidden: Option<usize>,
        /// LoRA-MoE load-balancing loss weight (Switch-style `N Σ f_i P_i` per layer; 0 = off).
        #[arg(long, default_value_t = 0.0)]
        moe_balance_weight: f32,
        /// Normalisation statistics: `base` keeps the pretrained checkpoint's (the frozen base
        /// sees the scales it was trained on), `data` recomputes them on the fine-tuning set
        /// (openpi's), `merge` the base's except where the base is constant and the data move:
        /// a range centred on the base's constant covering the data's (`base` pins them).
        #[arg(long, default_value = "base", value_parser = ["base", "data", "merge"])]
        norm_stats: String,
        /// Base parameters trained beside the adapters, by path prefix, comma-separated (e.g.
        /// `patch_embed`; `""` = all: full fine-tuning; paper: none, the backbone is frozen).
        #[arg(long, value_delimiter = ',')]
        also_train: Vec<String>,
    },
    /// Print trainable parameter counts for every method, as % of the backbone (the paper's
    /// Table 1) and of the whole fine-tuned model (JSON on the last line).
    Params {
        /// Preset.
        #[arg(long, default_value = "small")]
        preset: String,
        /// Prefix-side LoRA rank.
        #[arg(long, default_value_t = 8)]
        vlm_rank: usize,
        /// Action-expert rank.
        #[arg(long, default_value_t = 16)]
        expert_rank: usize,
    },
}

#[derive(Args)]
pub(crate) struct RunArgs {
    /// Dataset folder.
    #[arg(long)]
    pub(crate) data: PathBuf,
    /// Run folder (checkpoint/ and metrics.jsonl).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Model preset (tiny, small, small64 = small with 64 px images, 16 px patches and
    /// resize-with-pad, the measured CPU image path; base); pretraining only (fine-tuning keeps the base's).
    #[arg(long, default_value = "small")]
    pub(crate) preset: String,
    /// Device: cpu (flex), cuda[:N] (feature cuda), wgpu (feature wgpu).
    #[arg(long, default_value = "cpu")]
    pub(crate) device: String,
    /// Optimizer steps.
    #[arg(long, default_value_t = 1000)]
    pub(crate) steps: usize,
    /// Batch size.
    #[arg(long, default_value_t = 32)]
    pub(crate) batch_size: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 5e-5)]
    pub(crate) lr: f64,
    /// Warmup steps.
    #[arg(long, default_value_t = 100)]
    pub(crate) warmup: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// Checkpoint every N steps (and at the end).
    #[arg(long, default_value_t = 500)]
    pub(crate) checkpoint_every: usize,
    /// Disable image augmentation.
    #[arg(long)]
    pub(crate) no_augment: bool,
    /// LR schedule after warmup: constant (PhaseLoRA public code) or cosine (openpi, down to
    /// --final-lr-ratio of the peak at the last step).
    #[arg(long, default_value = "constant", value_parser = ["constant", "cosine"])]
    pub(crate) schedule: String,
    /// Cosine end LR / peak (openpi 2.5e-6 / 2.5e-5 = 0.1).
    #[arg(long, default_value_t = 0.1)]
    pub(crate) final_lr_ratio: f64,
    /// EMA decay of the trainable weights, written into the checkpoint (openpi JAX default
    /// 0.99; the PhaseLoRA PyTorch trainer has none: off unless given).
    #[arg(long)]
    pub(crate) ema_decay: Option<f32>,
    /// Walk seeded per-epoch permutations (every step once per epoch, like the public code's
    /// shuffling loader) instead of sampling with replacement.
    #[arg(long)]
    pub(crate) epoch_shuffle: bool,
    /// Crop side of the non-wrist views' random crop (openpi 0.95; 1.0 = no crop).
    #[arg(long, default_value_t = 0.95)]
    pub(crate) crop_scale: f32,
    /// Continue from `<out>/checkpoint` (bitwise-identical continuation).
    #[arg(long)]
    pub(crate) resume: bool,
    /// Flow-loss normalisation: `padded32` = the public code's mean over 32 padded action dims
    /// (the paper's loss weights assume it), `action-dims` = mean over the 7 real dims (makes the
    /// P/E terms 32/7 times weaker relative to the flow term).
    #[arg(long, value_enum, default_value = "padded32")]
    pub(crate) flow_norm: FlowNormArg,
    /// P-only / E-only: supervise only the descriptor the ablation uses (default: both, as in the
    /// public code).
    #[arg(long)]
    pub(crate) drop_unused_supervision: bool,
    /// Sum the adapters' auxiliary losses (LoRA-SP, LoRA-MoE balance) over the layers instead of
    /// averaging them.
    #[arg(long)]
    pub(crate) aux_sum: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub(crate) enum FlowNormArg {
    Padded32,
    ActionDims,
}

impl RunArgs {
    pub(crate) fn train_config(&self) -> TrainConfig {
        TrainConfig {
            batch_size: self.batch_size,
            steps: self.steps,
            lr: self.lr,
            warmup: self.warmup,
            seed: self.seed,
            augment: !self.no_augment,
            flow_norm: match self.flow_norm {
                FlowNormArg::Padded32 => FlowNorm::Padded32,
                FlowNormArg::ActionDims => FlowNorm::ActionDims,
            },
            supervise_both_descriptors: !self.drop_unused_supervision,
            aux_reduction: if self.aux_sum {
                AuxReduction::Sum
            } else {
                AuxReduction::MeanOverLayers
            },
            schedule: if self.schedule == "cosine" {
                LrSchedule::Cosine
            } else {
                LrSchedule::Constant
            },
            final_lr_ratio: self.final_lr_ratio,
            ema_decay: self.ema_decay,
            epoch_shuffle: self.epoch_shuffle,
            crop_scale: self.crop_scale,
            ..TrainConfig::default()
        }
    }
}
