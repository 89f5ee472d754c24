//! `train`: synthetic data, dataset validation, pretraining, fine-tuning and parameter counts.
//!
//! Examples:
//! ```text
//! train synth --out data/synth --episodes 32
//! train validate data/synth
//! train pretrain --data data/synth --out runs/pre --steps 2000 --lr 3e-4
//! train finetune --base runs/pre/checkpoint --data data/synth --adapter phaselora --out runs/ft
//! train params --preset small
//! ```

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use phaselora_policy::adapters::{AdapterKind, AdapterSettings};
use phaselora_policy::checkpoint;
use phaselora_policy::dataset::tokenizer::Tokenizer;
use phaselora_policy::dataset::{self, EpisodeDataset, TrainingSet};
use phaselora_policy::model::{PolicyConfig, VlaModel};
use phaselora_policy::router::weak_targets::WeakTargetConfig;
use phaselora_policy::train::optim::LrSchedule;
use phaselora_policy::train::{AuxReduction, FlowNorm, TrainConfig, Trainer};
use phaselora_policy::util::device::parse_device;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "train",
    about = "PhaseLoRA policy: pretrain a mini-VLA, fine-tune it with an adapter, inspect datasets and parameter counts.\n\nA run folder holds `checkpoint/` (safetensors + config + norm stats + tokenizer + optimizer state) and `metrics.jsonl` (one JSON object per logged step)."
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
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
struct RunArgs {
    /// Dataset folder.
    #[arg(long)]
    data: PathBuf,
    /// Run folder (checkpoint/ and metrics.jsonl).
    #[arg(long)]
    out: PathBuf,
    /// Model preset (tiny, small, small64 = small with 64 px images, 16 px patches and
    /// resize-with-pad, the measured CPU image path; base); pretraining only (fine-tuning keeps the base's).
    #[arg(long, default_value = "small")]
    preset: String,
    /// Device: cpu (flex), cuda[:N] (feature cuda), wgpu (feature wgpu).
    #[arg(long, default_value = "cpu")]
    device: String,
    /// Optimizer steps.
    #[arg(long, default_value_t = 1000)]
    steps: usize,
    /// Batch size.
    #[arg(long, default_value_t = 32)]
    batch_size: usize,
    /// Peak learning rate.
    #[arg(long, default_value_t = 5e-5)]
    lr: f64,
    /// Warmup steps.
    #[arg(long, default_value_t = 100)]
    warmup: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Checkpoint every N steps (and at the end).
    #[arg(long, default_value_t = 500)]
    checkpoint_every: usize,
    /// Disable image augmentation.
    #[arg(long)]
    no_augment: bool,
    /// LR schedule after warmup: constant (PhaseLoRA public code) or cosine (openpi, down to
    /// --final-lr-ratio of the peak at the last step).
    #[arg(long, default_value = "constant", value_parser = ["constant", "cosine"])]
    schedule: String,
    /// Cosine end LR / peak (openpi 2.5e-6 / 2.5e-5 = 0.1).
    #[arg(long, default_value_t = 0.1)]
    final_lr_ratio: f64,
    /// EMA decay of the trainable weights, written into the checkpoint (openpi JAX default
    /// 0.99; the PhaseLoRA PyTorch trainer has none: off unless given).
    #[arg(long)]
    ema_decay: Option<f32>,
    /// Walk seeded per-epoch permutations (every step once per epoch, like the public code's
    /// shuffling loader) instead of sampling with replacement.
    #[arg(long)]
    epoch_shuffle: bool,
    /// Crop side of the non-wrist views' random crop (openpi 0.95; 1.0 = no crop).
    #[arg(long, default_value_t = 0.95)]
    crop_scale: f32,
    /// Continue from `<out>/checkpoint` (bitwise-identical continuation).
    #[arg(long)]
    resume: bool,
    /// Flow-loss normalisation: `padded32` = the public code's mean over 32 padded action dims
    /// (the paper's loss weights assume it), `action-dims` = mean over the 7 real dims (makes the
    /// P/E terms 32/7 times weaker relative to the flow term).
    #[arg(long, value_enum, default_value = "padded32")]
    flow_norm: FlowNormArg,
    /// P-only / E-only: supervise only the descriptor the ablation uses (default: both, as in the
    /// public code).
    #[arg(long)]
    drop_unused_supervision: bool,
    /// Sum the adapters' auxiliary losses (LoRA-SP, LoRA-MoE balance) over the layers instead of
    /// averaging them.
    #[arg(long)]
    aux_sum: bool,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum FlowNormArg {
    Padded32,
    ActionDims,
}

impl RunArgs {
    fn train_config(&self) -> TrainConfig {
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

/// With `--resume` and an existing `<out>/checkpoint`, continues that run to `--steps` and
/// returns true; otherwise returns false (a fresh run starts).
fn resume_if_asked(args: &RunArgs, device: &burn::tensor::Device) -> Result<bool> {
    let ckpt = args.out.join("checkpoint");
    if !(args.resume && ckpt.exists()) {
        return Ok(false);
    }
    let mut trainer = Trainer::resume(&ckpt, device)?;
    // Only the stopping point may change on resume; everything else is restored.
    trainer.train.steps = args.steps;
    let (_, norm, tok) = checkpoint::load_meta(&ckpt)?;
    let set = open_set(&args.data, Some(norm), |n| n, tok)?;
    run_loop(trainer, &set, args)?;
    Ok(true)
}

fn run_loop(mut trainer: Trainer, set: &TrainingSet, args: &RunArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let ckpt = args.out.join("checkpoint");
    let mut log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(args.out.join("metrics.jsonl"))?;
    let total = trainer.train.steps;
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}").expect("static template"),
    );
    bar.set_position(trainer.step as u64);
    let start = std::time::Instant::now();
    let first = trainer.step;
    while trainer.step < total {
        let m = trainer.train_step(set)?;
        let sps = (trainer.step - first) as f64 / start.elapsed().as_secs_f64();
        let f = |v: Option<f32>| v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "-".into());
        bar.set_message(format!(
            "loss {:.4} flow {:.4} P {} E {} | {sps:.2} steps/s",
            m.loss,
            m.flow,
            f(m.p_loss),
            f(m.e_loss)
        ));
        bar.inc(1);
        let mut j = serde_json::to_value(&m)?;
        j["steps_per_s"] = serde_json::json!(sps);
        writeln!(log, "{j}")?;
        if (args.checkpoint_every > 0 && trainer.step.is_multiple_of(args.checkpoint_every))
            || trainer.step == total
        {
            trainer.save(&ckpt, &set.norm, &set.tokenizer)?;
        }
    }
    bar.finish();
    println!(
        "{}",
        serde_json::json!({"checkpoint": ckpt, "steps": trainer.step})
    );
    Ok(())
}

/// Opens `data` normalised with `norm`, else with its own statistics passed through `adjust`.
fn open_set(
    data: &Path,
    norm: Option<dataset::NormStats>,
    adjust: impl FnOnce(dataset::NormStats) -> dataset::NormStats,
    tok: Tokenizer,
) -> Result<TrainingSet> {
    let ds = EpisodeDataset::open(data)?;
    let norm = match norm {
        Some(n) => n,
        None => adjust(TrainingSet::compute_stats(&ds)?),
    };
    Ok(TrainingSet::new(
        ds,
        norm,
        tok,
        &WeakTargetConfig::default(),
    )?)
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    // One rayon worker per CPU, pinned (see `phaselora_policy::util::threads`; PHASELORA_PIN_THREADS=0 turns it off).
    phaselora_policy::util::threads::pin_global_pool();
    match cli.cmd {
        Cmd::Synth {
            out,
            episodes,
            steps,
            image_size,
            seed,
        } => {
            let cfg = dataset::SynthConfig {
                episodes,
                steps,
                image_size,
                seed,
                ..Default::default()
            };
            let eps = dataset::generate(&out, &cfg)?;
            println!(
                "{}",
                serde_json::json!({"dataset": out, "episodes": eps.len()})
            );
        }
        Cmd::Validate { dir } => {
            let r = dataset::validate(&dir)?;
            println!("{}", serde_json::to_string(&r)?);
            if !r.problems.is_empty() {
                std::process::exit(1);
            }
        }
        Cmd::Pretrain {
            run: args,
            state_in_prefix,
            horizon,
            execute_steps,
            image_size,
            patch_size,
            resize_with_pad,
            stem_width,
            openpi_constant_dims,
        } => {
            let device = parse_device(&args.device)?.autodiff();
            if resume_if_asked(&args, &device)? {
                return Ok(());
            }
            let ds = EpisodeDataset::open(&args.data)?;
            let tok = Tokenizer::for_dataset(&ds);
            let h = &ds.episodes[0].header;
            let cams = h.cameras.iter().map(|c| c.name.clone()).collect();
            let mut cfg = PolicyConfig::preset(&args.preset, cams, h.state_dim, tok.vocab_size())?;
            cfg.max_text_len = tok.max_len;
            cfg.state_in_prefix = state_in_prefix;
            cfg.horizon = horizon;
            cfg.execute_steps = execute_steps;
            // (the flag turns resize-with-pad on; a preset that has it keeps it)
            cfg.resize_with_pad |= resize_with_pad;
            cfg.stem_width = stem_width;
            if let Some(v) = image_size {
                cfg.image_size = v;
            }
            if let Some(v) = patch_size {
                cfg.patch_size = v;
            }
            let exact = |n: dataset::NormStats| n.with_exact_constant(!openpi_constant_dims);
            let set = open_set(&args.data, None, exact, tok)?;
            run_loop(
                Trainer::pretrain(cfg, args.train_config(), &device)?,
                &set,
                &args,
            )?;
        }
        Cmd::Finetune {
            run: args,
            base,
            adapter,
            vlm_rank,
            expert_rank,
            reference_route_modes,
            router_state_input,
            lora_only_prefix,
            lora_sp_hidden,
            moe_balance_weight,
            norm_stats,
            also_train,
        } => {
            let device = parse_device(&args.device)?.autodiff();
            if resume_if_asked(&args, &device)? {
                return Ok(());
            }
            let Some(kind) = AdapterKind::parse(&adapter) else {
                bail!("unknown adapter `{adapter}`")
            };
            let (meta, base_norm, tok) = checkpoint::load_meta(&base)?;
            let base_model = checkpoint::load_params(
                VlaModel::new(&meta.policy, meta.init_seed, &device),
                &base,
            )?;
            let mut cfg = meta.policy.clone();
            let mut s = AdapterSettings::new(kind, vlm_rank, expert_rank);
            s.reference_route_modes = reference_route_modes;
            s.baseline_on_prefix = !lora_only_prefix;
            s.sp_hidden =
                lora_sp_hidden.unwrap_or(AdapterSettings::sp_hidden_for(cfg.expert_width));
            s.moe_balance_weight = moe_balance_weight;
            cfg.adapter = Some(s);
            cfg.router_state_input = router_state_input;
            let keep = norm_stats == "base";
            let merge = |data: dataset::NormStats| match norm_stats.as_str() {
                "merge" => base_norm.with_moving_dims_of(&data).0,
                _ => data,
            };
            let set = open_set(&args.data, keep.then(|| base_norm.clone()), merge, tok)?;
            let h = &set.dataset.episodes[0].header;
            if h.state_dim != cfg.state_dim {
                bail!(
                    "dataset state_dim {} differs from the base's {}",
                    h.state_dim,
                    cfg.state_dim
                );
            }
            let mut tc = args.train_config();
            tc.seed = args.seed;
            tc.also_train = also_train;
            let mut trainer = Trainer::finetune(base_model, cfg, tc, &device)?;
            trainer.init_seed = meta.init_seed;
            run_loop(trainer, &set, &args)?;
        }
        Cmd::Params {
            preset,
            vlm_rank,
            expert_rank,
        } => {
            let cfg = PolicyConfig::preset(&preset, vec!["base".into(), "wrist".into()], 3, 128)?;
            let mut s = AdapterSettings::new(AdapterKind::Phaselora, vlm_rank, expert_rank);
            s.sp_hidden = AdapterSettings::sp_hidden_for(cfg.expert_width);
            let rows =
                phaselora_policy::analysis::params::table(&cfg, &s, &burn::tensor::Device::flex());
            println!(
                "{:<20} {:>5} {:>5} {:>12} {:>12} {:>11} {:>8}",
                "method", "r_vlm", "r_ae", "trainable", "backbone", "% backbone", "% total"
            );
            for r in &rows {
                println!(
                    "{:<20} {:>5} {:>5} {:>12} {:>12} {:>10.2}% {:>7.2}%",
                    r.method,
                    r.vlm_rank,
                    r.expert_rank,
                    r.trainable,
                    r.backbone,
                    r.percent_backbone,
                    r.percent
                );
            }
            println!("{}", serde_json::to_string(&rows)?);
        }
    }
    Ok(())
}
