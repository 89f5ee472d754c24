//! The training loop shared by `pretrain` and `finetune` (losses in [`crate::train::loss`]).

use super::config::TrainConfig;
use super::loss::compute_loss;
use crate::checkpoint::{self, CheckpointExtras, CheckpointMeta};
use crate::dataset::{TrainBatch, TrainingSet};
use crate::error::{PolicyError, Result};
use crate::model::{PolicyConfig, VlaModel};
use crate::train::optim::{AdamW, scheduled_lr};
use crate::util::model_io::set_trainable;
use crate::util::model_io::{MapAction, ParamFn, PathMapper};
use crate::util::rng::{RngState, SeededRng};
use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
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
    /// EMA of the trainable weights by path (with `ema_decay`).
    pub ema: Option<BTreeMap<String, Vec<f32>>>,
    /// Cached permutation `(epoch, order)` for `epoch_shuffle`.
    epoch_order: Option<(usize, Vec<usize>)>,
}

/// Replaces parameters by path from host values.
struct Overwrite<'a>(&'a BTreeMap<String, Vec<f32>>);

impl ParamFn for Overwrite<'_> {
    fn call<const D: usize>(&mut self, path: &str, value: Tensor<D>, rg: bool) -> MapAction<D> {
        match self.0.get(path) {
            Some(v) => {
                let shape = value.dims();
                MapAction::Replace(
                    Tensor::from_data(TensorData::new(v.clone(), shape), &value.device()),
                    rg,
                )
            }
            None => MapAction::Keep,
        }
    }
}

/// Host copies of the trainable parameters.
fn trainable_values(model: &VlaModel) -> BTreeMap<String, Vec<f32>> {
    let trainable: std::collections::HashSet<String> = crate::util::model_io::list_params(model)
        .into_iter()
        .filter(|p| p.trainable)
        .map(|p| p.path)
        .collect();
    crate::util::model_io::param_data(model)
        .into_iter()
        .filter(|(p, _)| trainable.contains(p))
        .filter_map(|(p, d)| {
            d.convert::<f32>()
                .try_into_vec::<f32>()
                .ok()
                .map(|v| (p, v))
        })
        .collect()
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
            ema: None,
            epoch_order: None,
        }
        .with_ema())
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
        let model = set_trainable(base.attach_adapters(&cfg, train.seed, device), |p| {
            train.finetunes(p)
        });
        Ok(Self {
            opt: AdamW::new(train.adamw.clone()),
            rng: SeededRng::derived(train.seed, "train"),
            cfg,
            model,
            step: 0,
            stage: "finetune".into(),
            init_seed: train.seed,
            train,
            ema: None,
            epoch_order: None,
        }
        .with_ema())
    }

    /// Starts the EMA at the current weights when `ema_decay` is set.
    fn with_ema(mut self) -> Self {
        if self.train.ema_decay.is_some() {
            self.ema = Some(trainable_values(&self.model));
        }
        self
    }

    /// The `(episode, step)` pairs of the next batch: drawn with replacement, or the next
    /// slots of seeded per-epoch permutations (`epoch_shuffle`; a pure function of the step
    /// count, so `--resume` needs no extra state).
    pub fn next_batch_indices(&mut self, set: &TrainingSet) -> Vec<(usize, usize)> {
        let n = set.index.len();
        if !self.train.epoch_shuffle {
            return (0..self.train.batch_size)
                .map(|_| set.index[self.rng.below(n)])
                .collect();
        }
        let start = self.step * self.train.batch_size;
        (start..start + self.train.batch_size)
            .map(|k| {
                let epoch = k / n;
                if self.epoch_order.as_ref().map(|(e, _)| *e) != Some(epoch) {
                    let mut order: Vec<usize> = (0..n).collect();
                    let mut rng = SeededRng::derived(self.train.seed, &format!("epoch-{epoch}"));
                    for i in (1..n).rev() {
                        order.swap(i, rng.below(i + 1));
                    }
                    self.epoch_order = Some((epoch, order));
                }
                let order = &self.epoch_order.as_ref().expect("set above").1;
                set.index[order[k % n]]
            })
            .collect()
    }

    /// The model with the EMA weights in place of the trainable ones (the model itself when
    /// EMA is off).
    pub fn ema_model(&self) -> VlaModel {
        match &self.ema {
            Some(e) => self.model.clone().map(&mut PathMapper::new(Overwrite(e))),
            None => self.model.clone(),
        }
    }

    /// One optimizer step on a random batch of `set`.
    pub fn train_step(&mut self, set: &TrainingSet) -> Result<StepMetrics> {
        let idx = self.next_batch_indices(set);
        let device = self.model.action_pos.val().device();
        let aug = self.train.augment;
        let batch = set.batch_with_crop(
            &self.cfg,
            &idx,
            if aug { Some(&mut self.rng) } else { None },
            self.train.crop_scale,
            &device,
        )?;
        self.step_on_batch(&batch)
    }

    /// One optimizer step on a given batch.
    pub fn step_on_batch(&mut self, batch: &TrainBatch) -> Result<StepMetrics> {
        let parts = compute_loss(&self.model, &self.cfg, &self.train, batch, &mut self.rng);
        let grads = parts.total.backward();
        let lr = scheduled_lr(
            self.train.schedule,
            self.step,
            self.train.steps,
            self.train.lr,
            self.train.warmup,
            self.train.final_lr_ratio,
        );
        let model = self.model.clone();
        let penalty = crate::train::loss::descriptor_penalty(&self.train);
        let (model, report) = self.opt.step_with_l2(model, &grads, lr, penalty);
        let grad_norm = report.grad_norm;
        self.model = model;
        self.step += 1;
        if let (Some(d), Some(ema)) = (self.train.ema_decay, self.ema.as_mut()) {
            for (p, w) in trainable_values(&self.model) {
                let e = ema.entry(p).or_insert_with(|| w.clone());
                for (a, b) in e.iter_mut().zip(&w) {
                    *a = d * *a + (1.0 - d) * b;
                }
            }
        }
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
        // With EMA the checkpoint's weights are the EMA (what inference uses); the raw
        // trainable weights go with the optimizer state (`raw/<path>`) for `--resume`.
        let mut opt_tensors = self.opt.state_tensors();
        let model = match &self.ema {
            Some(_) => {
                for (p, v) in trainable_values(&self.model) {
                    let n = v.len();
                    opt_tensors.insert(format!("raw/{p}"), TensorData::new(v, [n]));
                }
                self.ema_model()
            }
            None => self.model.clone(),
        };
        checkpoint::save_checkpoint(
            dir,
            &model,
            CheckpointExtras {
                meta: &meta,
                norm: set_norm,
                tokenizer: tok,
                train_state: Some((
                    opt_tensors,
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
            set_trainable(model, |p| state.train.finetunes(p))
        } else {
            model
        };
        let mut opt = AdamW::new(state.train.adamw.clone());
        opt.steps = state.optimizer_steps;
        let tensors = checkpoint::load_tensors(&dir.join("optimizer.safetensors"))?;
        let raw: BTreeMap<String, Vec<f32>> = tensors
            .iter()
            .filter_map(|(k, d)| {
                let p = k.strip_prefix("raw/")?;
                d.clone()
                    .convert::<f32>()
                    .try_into_vec::<f32>()
                    .ok()
                    .map(|v| (p.to_string(), v))
            })
            .collect();
        opt.load_state_tensors(tensors, device);
        // EMA runs: the checkpoint holds the EMA, `raw/` the weights being trained.
        let (model, ema) = if state.train.ema_decay.is_some() && !raw.is_empty() {
            let ema = trainable_values(&model);
            (model.map(&mut PathMapper::new(Overwrite(&raw))), Some(ema))
        } else {
            (model, None)
        };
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
            ema,
            epoch_order: None,
        })
    }
}
