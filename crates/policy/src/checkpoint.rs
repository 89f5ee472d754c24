//! Checkpoints: safetensors files keyed by module path, with config, normalisation statistics and
//! tokenizer, written atomically.
//!
//! Layout of a checkpoint folder:
//!
//! | file | content |
//! |---|---|
//! | `checkpoint.json` | [`CheckpointMeta`]: format version, policy config, training config, stage |
//! | `base.safetensors` | every non-adapter parameter (the frozen base during fine-tuning) |
//! | `adapter.safetensors` | adapter and router parameters (fine-tuned checkpoints only) |
//! | `norm_stats.json` | [`NormStats`] (q01/q99) |
//! | `tokenizer.json` | [`Tokenizer`] |
//! | `optimizer.safetensors`, `train_state.json` | AdamW moments, step, RNG (for `--resume`) |
//!
//! The folder is assembled under a hidden temp name and renamed into place; an existing checkpoint
//! is moved aside first and deleted last. Files use the `safetensors` crate that burn-store uses,
//! with Burn module paths as keys, all tensors F32 little-endian, so the bytes round-trip exactly.

use crate::dataset::NormStats;
use crate::dataset::tokenizer::Tokenizer;
use crate::error::{PolicyError, Result};
use crate::model::PolicyConfig;
use crate::util::model_io::{
    MapAction, ParamFn, PathMapper, is_adapter_path, list_params, param_data,
};
use burn::module::Module;
use burn::tensor::{Tensor, TensorData};
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Version of the checkpoint layout.
pub const CHECKPOINT_VERSION: u32 = 1;

/// Contents of `checkpoint.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CheckpointMeta {
    /// Layout version ([`CHECKPOINT_VERSION`]).
    pub version: u32,
    /// `pretrain` or `finetune`.
    pub stage: String,
    /// Policy configuration (adapters included).
    pub policy: PolicyConfig,
    /// Training configuration (as JSON, informative for inference).
    pub train: serde_json::Value,
    /// Seed used to initialise the model and adapters.
    pub init_seed: u64,
}

fn ck_err(path: &Path, tensor: &str, message: impl Into<String>) -> PolicyError {
    PolicyError::Checkpoint {
        path: path.to_path_buf(),
        tensor: tensor.to_string(),
        message: message.into(),
    }
}

/// Serialises host tensors (F32) into safetensors bytes.
pub fn tensors_to_bytes(tensors: &BTreeMap<String, TensorData>, path: &Path) -> Result<Vec<u8>> {
    let mut bufs: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::with_capacity(tensors.len());
    for (name, d) in tensors {
        let v = d
            .clone()
            .convert::<f32>()
            .try_to_vec::<f32>()
            .map_err(|e| ck_err(path, name, format!("{e:?}")))?;
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        bufs.push((name.clone(), d.shape().to_vec(), bytes));
    }
    let views: Vec<(String, TensorView<'_>)> = bufs
        .iter()
        .map(|(n, s, b)| {
            TensorView::new(Dtype::F32, s.clone(), b)
                .map(|v| (n.clone(), v))
                .map_err(|e| ck_err(path, n, e.to_string()))
        })
        .collect::<Result<_>>()?;
    safetensors::serialize(views, None).map_err(|e| ck_err(path, "-", e.to_string()))
}

/// Writes host tensors to a safetensors file atomically.
pub fn save_tensors(path: &Path, tensors: &BTreeMap<String, TensorData>) -> Result<()> {
    crate::util::fsutil::write_atomic(path, &tensors_to_bytes(tensors, path)?)
}

/// Reads a safetensors file; corrupt or truncated files fail with the tensor concerned.
pub fn load_tensors(path: &Path) -> Result<BTreeMap<String, TensorData>> {
    let bytes = std::fs::read(path).map_err(|e| PolicyError::io(path, e))?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| {
        let msg = e.to_string();
        let tensor = match &e {
            safetensors::SafeTensorError::InvalidOffset(n) => n.clone(),
            safetensors::SafeTensorError::TensorInvalidInfo => "-".into(),
            _ => "-".into(),
        };
        ck_err(
            path,
            &tensor,
            format!("corrupt or truncated safetensors file: {msg}"),
        )
    })?;
    let mut out = BTreeMap::new();
    for (name, view) in st.tensors() {
        if view.dtype() != Dtype::F32 {
            return Err(ck_err(
                path,
                &name,
                format!("dtype {:?}, expected F32", view.dtype()),
            ));
        }
        let v: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        out.insert(name, TensorData::new(v, view.shape().to_vec()));
    }
    Ok(out)
}

struct Apply<'a> {
    tensors: &'a mut BTreeMap<String, TensorData>,
    select: &'a dyn Fn(&str) -> bool,
    file: &'a Path,
    error: Option<PolicyError>,
}

impl ParamFn for Apply<'_> {
    fn call<const D: usize>(&mut self, path: &str, value: Tensor<D>, rg: bool) -> MapAction<D> {
        if self.error.is_some() || !(self.select)(path) {
            return MapAction::Keep;
        }
        let Some(d) = self.tensors.remove(path) else {
            self.error = Some(ck_err(self.file, path, "missing from the file"));
            return MapAction::Keep;
        };
        let want = value.dims().to_vec();
        if d.shape().to_vec() != want {
            self.error = Some(ck_err(
                self.file,
                path,
                format!(
                    "shape {:?} in the file, model expects {want:?}",
                    d.shape().to_vec()
                ),
            ));
            return MapAction::Keep;
        }
        MapAction::Replace(Tensor::from_data(d, &value.device()), rg)
    }
}

/// Loads the parameters selected by `select` from `file` into `m`; every selected parameter must
/// be present with the right shape and the file must hold nothing else.
pub fn apply_file<M: Module>(m: M, file: &Path, select: &dyn Fn(&str) -> bool) -> Result<M> {
    let mut tensors = load_tensors(file)?;
    let mut mapper = PathMapper::new(Apply {
        tensors: &mut tensors,
        select,
        file,
        error: None,
    });
    let m = m.map(&mut mapper);
    if let Some(e) = mapper.into_inner().error {
        return Err(e);
    }
    if let Some(extra) = tensors.keys().next() {
        return Err(ck_err(
            file,
            extra,
            "in the file but not in the model (mismatched checkpoint)",
        ));
    }
    Ok(m)
}

/// Host tensors of a module split into (base, adapter) by path.
pub fn split_params<M: Module>(
    m: &M,
) -> (BTreeMap<String, TensorData>, BTreeMap<String, TensorData>) {
    param_data(m)
        .into_iter()
        .partition(|(p, _)| !is_adapter_path(p))
}

/// Everything written into a checkpoint folder besides the model.
pub struct CheckpointExtras<'a> {
    /// Meta (config etc.).
    pub meta: &'a CheckpointMeta,
    /// Normalisation statistics.
    pub norm: &'a NormStats,
    /// Tokenizer.
    pub tokenizer: &'a Tokenizer,
    /// Optional optimizer tensors and training-state JSON.
    pub train_state: Option<(BTreeMap<String, TensorData>, serde_json::Value)>,
}

/// Writes a complete checkpoint folder atomically.
pub fn save_checkpoint<M: Module>(
    dir: &Path,
    model: &M,
    extras: CheckpointExtras<'_>,
) -> Result<()> {
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| PolicyError::io(parent, e))?;
    let tmp = crate::util::fsutil::temp_sibling(dir);
    std::fs::create_dir(&tmp).map_err(|e| PolicyError::io(&tmp, e))?;
    let (base, adapter) = split_params(model);
    save_tensors(&tmp.join("base.safetensors"), &base)?;
    if !adapter.is_empty() {
        save_tensors(&tmp.join("adapter.safetensors"), &adapter)?;
    }
    crate::util::fsutil::write_json_atomic(&tmp.join("checkpoint.json"), extras.meta)?;
    crate::util::fsutil::write_json_atomic(&tmp.join("norm_stats.json"), extras.norm)?;
    crate::util::fsutil::write_json_atomic(&tmp.join("tokenizer.json"), extras.tokenizer)?;
    if let Some((opt, state)) = &extras.train_state {
        save_tensors(&tmp.join("optimizer.safetensors"), opt)?;
        crate::util::fsutil::write_json_atomic(&tmp.join("train_state.json"), state)?;
    }
    let old: PathBuf = crate::util::fsutil::temp_sibling(dir);
    if dir.exists() {
        std::fs::rename(dir, &old).map_err(|e| PolicyError::io(dir, e))?;
    }
    std::fs::rename(&tmp, dir).map_err(|e| PolicyError::io(dir, e))?;
    if old.exists() {
        let _ = std::fs::remove_dir_all(&old);
    }
    Ok(())
}

/// Reads `checkpoint.json`, `norm_stats.json` and `tokenizer.json` of a checkpoint folder.
pub fn load_meta(dir: &Path) -> Result<(CheckpointMeta, NormStats, Tokenizer)> {
    let meta_path = dir.join("checkpoint.json");
    let mut raw: serde_json::Value = crate::util::fsutil::read_json(&meta_path)?;
    // Switches added after layout version 1 was written get their old behaviour when absent.
    if let Some(p) = raw.get_mut("policy").and_then(|p| p.as_object_mut()) {
        p.entry("resize_with_pad")
            .or_insert(serde_json::Value::Bool(false));
        // Checkpoints from before `execute_steps` executed 5 steps per chunk (LIBERO's setting).
        p.entry("execute_steps")
            .or_insert(serde_json::Value::from(5));
        // Checkpoints from before the convolutional stem have none.
        p.entry("stem_width").or_insert(serde_json::Value::from(0));
    }
    let meta: CheckpointMeta = serde_json::from_value(raw).map_err(|e| PolicyError::Json {
        path: meta_path.clone(),
        message: e.to_string(),
    })?;
    if meta.version != CHECKPOINT_VERSION {
        return Err(ck_err(
            &dir.join("checkpoint.json"),
            "-",
            format!(
                "layout version {} unsupported (expected {CHECKPOINT_VERSION})",
                meta.version
            ),
        ));
    }
    meta.policy.check()?;
    let tok_path = dir.join("tokenizer.json");
    let mut raw_tok: serde_json::Value = crate::util::fsutil::read_json(&tok_path)?;
    // Tokenizers written before `truncate` existed cut long texts to `max_len` (the committed
    // checkpoints of runs/ were trained that way); they keep that behaviour.
    if let Some(t) = raw_tok.as_object_mut() {
        t.entry("truncate").or_insert(serde_json::Value::Bool(true));
    }
    let tokenizer: Tokenizer = serde_json::from_value(raw_tok).map_err(|e| PolicyError::Json {
        path: tok_path.clone(),
        message: e.to_string(),
    })?;
    if tokenizer.max_len != meta.policy.max_text_len
        || tokenizer.vocab_size() > meta.policy.vocab_size
    {
        return Err(PolicyError::Json {
            path: tok_path,
            message: format!(
                "tokenizer (max_len {}, vocab {}) does not match checkpoint.json (max_text_len {}, vocab_size {})",
                tokenizer.max_len,
                tokenizer.vocab_size(),
                meta.policy.max_text_len,
                meta.policy.vocab_size
            ),
        });
    }
    Ok((
        meta,
        crate::util::fsutil::read_json(&dir.join("norm_stats.json"))?,
        tokenizer,
    ))
}

/// Loads base (and, when present in the model, adapter) parameters of a checkpoint into `m`.
pub fn load_params<M: Module>(m: M, dir: &Path) -> Result<M> {
    let m = apply_file(m, &dir.join("base.safetensors"), &|p| !is_adapter_path(p))?;
    if list_params(&m).iter().any(|p| is_adapter_path(&p.path)) {
        apply_file(m, &dir.join("adapter.safetensors"), &is_adapter_path)
    } else {
        Ok(m)
    }
}
