//! `bench_policy`: training-step time (batch 32) and inference latency per action chunk
//! (10 Euler steps, batch 1) for every adapter at a preset (default `small`), on the flex CPU
//! backend unless `--device` says otherwise. Training: medians over `--runs` (≥ 5) steps per
//! adapter after one warm-up, round-robin over the adapters. Inference: `--runs` bursts of 5
//! consecutive chunks per adapter (as in a closed-loop rollout, after one warm-up chunk),
//! round-robin; median over all timed chunks. With `lora` among the adapters it also reports
//! paired ratios: the median over runs (bursts) of each step (burst mean) divided by LoRA's of the
//! same round, which cancels slow drifts of a shared machine. Prints a table and ONE JSON object
//! on the last stdout line.

use anyhow::Result;
use clap::Parser;
use phaselora_policy::adapters::{AdapterKind, AdapterSettings};
use phaselora_policy::dataset::tokenizer::Tokenizer;
use phaselora_policy::dataset::{self, EpisodeDataset, Observation, TrainingSet};
use phaselora_policy::inference::policy::Policy;
use phaselora_policy::kernels::gru_kernel::input::set_dense_only;
use phaselora_policy::kernels::phaselora_kernel::{KernelMode, set_mode as set_kernel_mode};
use phaselora_policy::model::{PolicyConfig, VlaModel};
use phaselora_policy::router::weak_targets::WeakTargetConfig;
use phaselora_policy::train::loss::with_router_overlap;
use phaselora_policy::train::{TrainConfig, Trainer};
use phaselora_policy::util::device::parse_device;
use std::time::Instant;

#[derive(Parser)]
#[command(about = "Benchmark train step and inference latency per adapter")]
struct Args {
    /// Preset.
    #[arg(long, default_value = "small")]
    preset: String,
    /// Device.
    #[arg(long, default_value = "cpu")]
    device: String,
    /// Timed runs per measurement (≥ 5), interleaved across adapters.
    #[arg(long, default_value_t = 9)]
    runs: usize,
    /// Batch size of the training step.
    #[arg(long, default_value_t = 32)]
    batch_size: usize,
    /// Comma-separated adapters (default: all, plus the dense pretraining step `pretrain`);
    /// `<adapter>:no_overlap` adds that adapter with the router run after the prefix transformer
    /// instead of beside it (`PHASELORA_ROUTER_OVERLAP=0` for one variant, timed in the same rounds);
    /// `<adapter>:dense_router_input` (after any `:no_overlap`) runs the router's GRU input side
    /// on its dense path instead of the factored one; `<adapter>:stacked_kernel` (last) runs the
    /// fused PhaseLoRA op's earlier stacked formulation.
    #[arg(long)]
    adapters: Option<String>,
    /// Prefix / expert ranks.
    #[arg(long, default_value_t = 8)]
    vlm_rank: usize,
    /// Expert rank.
    #[arg(long, default_value_t = 16)]
    expert_rank: usize,
    /// Fine-tune a fresh base (zero adaRMS gates: the expert adapters get all-zero gradients)
    /// instead of the default base with adaRMS modulation weights ~ N(0, 0.05²) (as
    /// `torch_minivla.py --random-base`), which stands in for a pretrained one.
    #[arg(long)]
    fresh_base: bool,
}

/// Timed chunks per inference burst.
const INFER_BURST: usize = 5;

/// Mean chunk time of each inference burst.
fn burst_means(chunks: &[f64]) -> Vec<f64> {
    chunks
        .chunks(INFER_BURST)
        .map(|b| b.iter().sum::<f64>() / b.len() as f64)
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() -> Result<()> {
    let args = Args::parse();
    let pinned = phaselora_policy::util::threads::pin_global_pool();
    let runs = args.runs.max(5);
    let tmp = std::env::temp_dir().join(format!("bench_policy_{}", std::process::id()));
    let cfg_s = dataset::SynthConfig {
        episodes: 4,
        steps: 40,
        image_size: 32,
        ..Default::default()
    };
    dataset::generate(&tmp, &cfg_s)?;
    let ds = EpisodeDataset::open(&tmp)?;
    let tok = Tokenizer::for_dataset(&ds);
    let norm = TrainingSet::compute_stats(&ds)?;
    let set = TrainingSet::new(ds, norm.clone(), tok.clone(), &WeakTargetConfig::default())?;
    let mut base_cfg =
        PolicyConfig::preset(&args.preset, cfg_s.cameras.clone(), 3, tok.vocab_size())?;
    base_cfg.max_text_len = tok.max_len;
    let ad = parse_device(&args.device)?.autodiff();
    let plain = parse_device(&args.device)?;
    let names: Vec<String> = match &args.adapters {
        Some(s) => s.split(',').map(|x| x.trim().to_string()).collect(),
        None => std::iter::once("pretrain".to_string())
            .chain(AdapterKind::ALL.iter().map(|k| k.name().to_string()))
            .collect(),
    };
    let idx: Vec<(usize, usize)> = (0..args.batch_size)
        .map(|i| set.index[(i * 7) % set.index.len()])
        .collect();
    let batch_ad = set.batch(&base_cfg, &idx, None, &ad)?;
    let step0 = set.dataset.read_step(0, 5)?;
    let obs = Observation {
        images: step0.images.clone(),
        state: step0.state.clone(),
        instruction: set.dataset.episodes[0].header.meta.instruction.clone(),
    };
    // Build every variant first, then time them round-robin so that machine noise hits all alike.
    let mut variants = Vec::new();
    for name in &names {
        let tc = TrainConfig {
            batch_size: args.batch_size,
            augment: false,
            warmup: 0,
            lr: 1e-4,
            ..TrainConfig::default()
        };
        let base_model = |device: &burn::tensor::Device| {
            let m = VlaModel::new(&base_cfg, 0, device);
            if args.fresh_base {
                m
            } else {
                m.with_random_modulation(0.05, 0)
            }
        };
        // `<adapter>:no_overlap`: the same adapter with the router run after the prefix
        // transformer on the calling thread (`train::loss::with_router_overlap`), timed in the
        // same rounds as the default.
        // `<adapter>:dense_router_input`: the router's input side on its dense path
        // (`kernels::gru_kernel::input::set_dense_only`) instead of the factored one.
        // `<adapter>:stacked_kernel` (last suffix): the fused PhaseLoRA op's earlier stacked
        // formulation (`kernels::phaselora_kernel::set_mode`).
        let (kind_name, kernel_mode) = match name.strip_suffix(":stacked_kernel") {
            Some(k) => (k, KernelMode::Stacked),
            None => (name.as_str(), KernelMode::PerSample),
        };
        let (kind_name, dense_input) = match kind_name.strip_suffix(":dense_router_input") {
            Some(k) => (k, true),
            None => (kind_name, false),
        };
        let (kind_name, overlap) = match kind_name.strip_suffix(":no_overlap") {
            Some(k) => (k, Some(false)),
            None => (kind_name, None),
        };
        let (trainer, cfg) = if kind_name == "pretrain" {
            (
                Trainer::pretrain(base_cfg.clone(), tc, &ad)?,
                base_cfg.clone(),
            )
        } else {
            let kind = AdapterKind::parse(kind_name)
                .ok_or_else(|| anyhow::anyhow!("unknown adapter {name}"))?;
            let mut cfg = base_cfg.clone();
            cfg.adapter = Some(AdapterSettings::new(kind, args.vlm_rank, args.expert_rank));
            (
                Trainer::finetune(base_model(&ad), cfg.clone(), tc, &ad)?,
                cfg,
            )
        };
        let model = base_model(&plain).attach_adapters(&cfg, 0, &plain);
        let policy = Policy::from_parts(cfg.clone(), model, norm.clone(), tok.clone(), &plain);
        variants.push((
            name.clone(),
            trainer,
            (overlap, dense_input, kernel_mode),
            policy,
            Vec::new(),
            Vec::new(),
        ));
    }
    // Training steps, round-robin over the variants (run 0 is a warm-up).
    for run in 0..=runs {
        for (_, trainer, (overlap, dense_input, kernel_mode), _, train_ms, _) in variants.iter_mut()
        {
            set_dense_only(*dense_input);
            set_kernel_mode(*kernel_mode);
            let t = Instant::now();
            match overlap {
                Some(on) => with_router_overlap(*on, || trainer.step_on_batch(&batch_ad))?,
                None => trainer.step_on_batch(&batch_ad)?,
            };
            set_dense_only(false);
            set_kernel_mode(KernelMode::PerSample);
            if run > 0 {
                train_ms.push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
    }
    // Inference as in closed-loop control: bursts of consecutive chunks per variant (the first
    // of each burst is a warm-up), round-robin over the variants.
    for _ in 0..runs {
        for (_, _, _, policy, _, infer_ms) in variants.iter_mut() {
            policy.reset(0);
            for k in 0..=INFER_BURST {
                let t = Instant::now();
                let _ = policy.infer(&obs)?;
                if k > 0 {
                    infer_ms.push(t.elapsed().as_secs_f64() * 1e3);
                }
            }
        }
    }
    // Paired ratios against LoRA: each run (training) and each burst (inference) is compared
    // with LoRA's run or burst of the same round, so slow drifts of a shared machine cancel.
    let lora = variants
        .iter()
        .find(|v| v.0 == "lora")
        .map(|v| (v.4.clone(), burst_means(&v.5)));
    let paired =
        |mine: &[f64], base: &[f64]| median(mine.iter().zip(base).map(|(a, b)| a / b).collect());
    println!(
        "{:<20} {:>14} {:>18} {:>16} {:>16}",
        "adapter", "train step ms", "inference chunk ms", "step / lora", "chunk / lora"
    );
    let mut results = serde_json::Map::new();
    for (name, _, _, _, train_ms, infer_ms) in variants {
        let ratios = lora
            .as_ref()
            .map(|(lt, li)| (paired(&train_ms, lt), paired(&burst_means(&infer_ms), li)));
        let (tm, im) = (median(train_ms), median(infer_ms));
        let show = |r: Option<f64>| r.map(|r| format!("{r:.3}")).unwrap_or_else(|| "-".into());
        println!(
            "{name:<20} {tm:>14.1} {im:>18.2} {:>16} {:>16}",
            show(ratios.map(|r| r.0)),
            show(ratios.map(|r| r.1))
        );
        let mut entry = serde_json::json!({"train_step_ms": tm, "infer_chunk_ms": im});
        if let Some((rt, ri)) = ratios {
            entry["train_step_vs_lora_paired"] = serde_json::json!(rt);
            entry["infer_chunk_vs_lora_paired"] = serde_json::json!(ri);
        }
        results.insert(name.clone(), entry);
    }
    let _ = std::fs::remove_dir_all(&tmp);
    let out = serde_json::json!({"bench": "bench_policy", "preset": args.preset, "device": args.device, "batch_size": args.batch_size, "runs": runs, "euler_steps": base_cfg.euler_steps, "vlm_rank": args.vlm_rank, "expert_rank": args.expert_rank, "fresh_base": args.fresh_base, "trim_last_prefix_layer": phaselora_policy::model::vla::trim_last_prefix_layer(), "pinned_threads": pinned, "results": results});
    println!("{out}");
    Ok(())
}
