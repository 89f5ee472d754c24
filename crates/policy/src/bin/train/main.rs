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

mod args;

use anyhow::{Context, Result, bail};
use args::{Cli, Cmd, RunArgs};
use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use phaselora_policy::adapters::{AdapterKind, AdapterSettings};
use phaselora_policy::checkpoint;
use phaselora_policy::dataset::tokenizer::Tokenizer;
use phaselora_policy::dataset::{self, EpisodeDataset, TrainingSet};
use phaselora_policy::model::{PolicyConfig, VlaModel};
use phaselora_policy::router::weak_targets::WeakTargetConfig;
use phaselora_policy::train::Trainer;
use phaselora_policy::util::device::parse_device;
use std::io::Write;
use std::path::Path;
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
