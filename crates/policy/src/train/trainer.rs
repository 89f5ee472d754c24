//! The training loop shared by `pretrain` and `finetune` (losses in [`crate::train::loss`]).

use super::config::TrainConfig;
use super::loss::compute_loss;
use crate::checkpoint::{self, CheckpointExtras, CheckpointMeta};
use crate::dataset::{TrainBatch, TrainingSet};
use crate::error::{PolicyError, Result};
use crate::model::{PolicyConfig, VlaModel};
use crate::train::optim::{AdamW, learning_rate};
use crate::util::model_io::{is_adapter_path, set_trainable};
use crate::util::rng::{RngState, SeededRng};
use burn::tensor::{Device, Tensor};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Metrics of one optimizer step.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StepMetrics {
    /// Step number (1-based, after the update).
    pub step: usize,
    /// Total loss.
    pub loss: f32,
    /// Flow-matching loss.
    pub flow: f32,
    /// P loss.
    pub p_loss: Option<f32>,
    /// E loss.
    pub e_loss: Option<f32>,
    /// Pre-clip gradient norm.
    pub grad_norm: f32,
    /// Learning rate used.
    pub lr: f64,
}

/// Saved training position (`train_state.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainState {
    /// Steps done.
    pub step: usize,
    /// Optimizer steps done.
    pub optimizer_steps: usize,
    /// RNG position.
    pub rng: RngState,
    /// Training configuration.
    pub train: TrainConfig,
}

/// A training run: model, optimizer, RNG and position.
pub struct Trainer {
    /// Policy config.
    pub cfg: PolicyConfig,
    /// Training config.
    pub train: TrainConfig,
    /// The model (on an autodiff device).
    pub model: VlaModel,
    /// AdamW.
    pub opt: AdamW,
    /// Run RNG.
    pub rng: SeededRng,
    /// Steps done.
    pub step: usize,
    /// `pretrain` or `finetune`.
    pub stage: String,
    /// Seed of the model/adapter init.
    pub init_seed: u64,
}

fn scalar(t: Tensor<1>) -> f32 {
    crate::util::model_io::host_vec(t)
        .first()
        .copied()
        .unwrap_or(f32::NAN)
}

impl Trainer {
    /// Pretraining: a fresh dense model, every parameter trainable. `device` must be autodiff.
    pub fn pretrain(mut cfg: PolicyConfig, train: TrainConfig, device: &Device) -> Result<Self> {
        cfg.adapter = None;
        cfg.check()?;
        let model = VlaModel::new(&cfg, train.seed, device);
        Ok(Self {
            opt: AdamW::new(train.adamw.clone()),
            rng: SeededRng::derived(train.seed, "train"),
            cfg,
            model,
            step: 0,
            stage: "pretrain".into(),
            init_seed: train.seed,
            train,
        })
    }

    /// Fine-tuning: `base` (loaded from a pretrained checkpoint) gets adapters; only adapters and
    /// router train.
    pub fn finetune(
        base: VlaModel,
        cfg: PolicyConfig,
        train: TrainConfig,
        device: &Device,
    ) -> Result<Self> {
        cfg.check()?;
        if cfg.adapter.is_none() {
            return Err(PolicyError::config(
                "adapter",
                "fine-tuning needs an adapter",
            ));
        }
        let model = set_trainable(
            base.attach_adapters(&cfg, train.seed, device),
            is_adapter_path,
        );
        Ok(Self {
            opt: AdamW::new(train.adamw.clone()),
            rng: SeededRng::derived(train.seed, "train"),
            cfg,
            model,
            step: 0,
            stage: "finetune".into(),
            init_seed: train.seed,
            train,
        })
    }

    /// One optimizer step on a random batch of `set`.
    pub fn train_step(&mut self, set: &TrainingSet) -> Result<StepMetrics> {
        let idx: Vec<(usize, usize)> = (0..self.train.batch_size)
            .map(|_| set.index[self.rng.below(set.index.len())])
            .collect();
        let device = self.model.action_pos.val().device();
        let aug = self.train.augment;
        let batch = set.batch(
            &self.cfg,
            &idx,
            if aug { Some(&mut self.rng) } else { None },
            &device,
        )?;
        self.step_on_batch(&batch)
    }

    /// One optimizer step on a given batch.
    pub fn step_on_batch(&mut self, batch: &TrainBatch) -> Result<StepMetrics> {
        let parts = compute_loss(&self.model, &self.cfg, &self.train, batch, &mut self.rng);
        let grads = parts.total.backward();
        let lr = learning_rate(self.step, self.train.lr, self.train.warmup);
        let model = self.model.clone();
        let penalty = crate::train::loss::descriptor_penalty(&self.train);
        let (model, report) = self.opt.step_with_l2(model, &grads, lr, penalty);
        let grad_norm = report.grad_norm;
        self.model = model;
        self.step += 1;
        let loss = scalar(parts.total) + report.l2_value;
        if !loss.is_finite() {
            return Err(PolicyError::config(
                "lr",
                format!("loss became {loss} at step {}", self.step),
            ));
        }
        Ok(StepMetrics {
            step: self.step,
            loss,
            flow: scalar(parts.flow),
            p_loss: parts.p.map(scalar),
            e_loss: parts.e.map(scalar),
            grad_norm,
            lr,
        })
    }

    /// Writes a resumable checkpoint.
    pub fn save(
        &self,
        dir: &Path,
        set_norm: &crate::dataset::NormStats,
        tok: &crate::dataset::tokenizer::Tokenizer,
    ) -> Result<()> {
        let meta = CheckpointMeta {
            version: checkpoint::CHECKPOINT_VERSION,
            stage: self.stage.clone(),
            policy: self.cfg.clone(),
            train: serde_json::to_value(&self.train).unwrap_or_default(),
            init_seed: self.init_seed,
        };
        let state = TrainState {
            step: self.step,
            optimizer_steps: self.opt.steps,
            rng: self.rng.state(),
            train: self.train.clone(),
        };
        checkpoint::save_checkpoint(
            dir,
            &self.model,
            CheckpointExtras {
                meta: &meta,
                norm: set_norm,
                tokenizer: tok,
                train_state: Some((
                    self.opt.state_tensors(),
                    serde_json::to_value(&state).unwrap_or_default(),
                )),
            },
        )
    }

    /// Continues a run from a checkpoint written by [`save`](Self::save).
    pub fn resume(dir: &Path, device: &Device) -> Result<Self> {
        let (meta, _, _) = checkpoint::load_meta(dir)?;
        let state: TrainState = crate::util::fsutil::read_json(&dir.join("train_state.json"))?;
        let model = VlaModel::new(&meta.policy, meta.init_seed, device).attach_adapters(
            &meta.policy,
            meta.init_seed,
            device,
        );
        let model = checkpoint::load_params(model, dir)?;
        let model = if meta.stage == "finetune" {
            set_trainable(model, is_adapter_path)
        } else {
            model
        };
        let mut opt = AdamW::new(state.train.adamw.clone());
        opt.steps = state.optimizer_steps;
        opt.load_state_tensors(
            checkpoint::load_tensors(&dir.join("optimizer.safetensors"))?,
            device,
        );
        let rng = SeededRng::from_state(&state.rng).ok_or_else(|| PolicyError::Json {
            path: dir.join("train_state.json"),
            message: "field `rng` is malformed".into(),
        })?;
        Ok(Self {
            cfg: meta.policy,
            train: state.train,
            model,
            opt,
            rng,
            step: state.step,
            stage: meta.stage,
            init_seed: meta.init_seed,
        })
    }
}
