//! Turning episodes and observations into model inputs.

use super::format::RgbImage;
use super::image::{Augment, patchify};
use super::reader::EpisodeDataset;
use super::stats::NormStats;
use crate::dataset::tokenizer::Tokenizer;
use crate::error::{PolicyError, Result};
use crate::model::{ModelInput, PolicyConfig};
use crate::router::weak_targets::{WeakTargetConfig, weak_targets};
use crate::router::{history_features, offline_history};
use crate::util::rng::SeededRng;
use burn::tensor::{Device, Int, Tensor, TensorData};

/// A borrowed sample: images, normalised state, instruction.
pub type SampleRef<'a> = (&'a [(String, RgbImage)], &'a [f32], &'a str);

/// One observation for inference (or one training sample before batching).
#[derive(Clone, Debug)]
pub struct Observation {
    /// Named camera images (any size; resized to the model's).
    pub images: Vec<(String, RgbImage)>,
    /// Raw (unnormalised) proprioceptive state.
    pub state: Vec<f32>,
    /// Language instruction.
    pub instruction: String,
}

/// Builds a [`ModelInput`] from observations with *normalised* states and router histories
/// (`[history_len][7]` normalised actions each). Augmentation is drawn from `rng` when given.
pub fn build_input(
    cfg: &PolicyConfig,
    tok: &Tokenizer,
    obs: &[SampleRef<'_>],
    histories: &[Vec<[f32; 7]>],
    mut rng: Option<&mut SeededRng>,
    device: &Device,
) -> Result<ModelInput> {
    if tok.max_len != cfg.max_text_len || tok.vocab_size() > cfg.vocab_size {
        return Err(PolicyError::config(
            "max_text_len",
            format!(
                "tokenizer (max_len {}, vocab {}) does not fit the model (max_text_len {}, vocab_size {})",
                tok.max_len,
                tok.vocab_size(),
                cfg.max_text_len,
                cfg.vocab_size
            ),
        ));
    }
    let b = obs.len();
    let ppc = cfg.patches_per_camera();
    let pd = 3 * cfg.patch_size * cfg.patch_size;
    let n_img = cfg.cameras.len() * ppc;
    let mut patches = Vec::with_capacity(b * n_img * pd);
    let mut valid = Vec::with_capacity(b * cfg.prefix_len());
    let mut tokens = Vec::with_capacity(b * cfg.max_text_len);
    let mut state = Vec::with_capacity(b * cfg.state_dim);
    let mut hist = Vec::new();
    for (i, (images, st, text)) in obs.iter().enumerate() {
        for cam in &cfg.cameras {
            match images.iter().find(|(n, _)| n == cam) {
                Some((_, im)) => {
                    if im.width == 0
                        || im.height == 0
                        || im.data.len() != im.width as usize * im.height as usize * 3
                    {
                        return Err(PolicyError::Observation(format!(
                            "camera `{cam}`: {} bytes for {}x{}",
                            im.data.len(),
                            im.width,
                            im.height
                        )));
                    }
                    let aug = rng
                        .as_deref_mut()
                        .map(|r| Augment::draw(r, cam.contains("wrist")));
                    patches.extend(patchify(im, cfg.image_size, cfg.patch_size, aug.as_ref()));
                    valid.extend(std::iter::repeat_n(1.0f32, ppc));
                }
                None => {
                    patches.extend(std::iter::repeat_n(0.0f32, ppc * pd));
                    valid.extend(std::iter::repeat_n(0.0f32, ppc));
                }
            }
        }
        let (ids, mask) = tok.encode(text)?;
        tokens.extend(ids.iter().map(|&t| t as i64));
        valid.extend(mask.iter().map(|&m| m as u8 as f32));
        if st.len() != cfg.state_dim {
            return Err(PolicyError::Observation(format!(
                "state has {} values, config expects {}",
                st.len(),
                cfg.state_dim
            )));
        }
        state.extend_from_slice(st);
        if cfg.state_in_prefix {
            valid.push(1.0);
        }
        let h = &histories[i];
        if h.len() != cfg.history_len() {
            return Err(PolicyError::Observation(format!(
                "history has {} steps, expected {}",
                h.len(),
                cfg.history_len()
            )));
        }
        hist.extend(history_features(h));
    }
    let hl = cfg.history_len();
    Ok(ModelInput {
        patches: Tensor::from_data(TensorData::new(patches, [b, n_img, pd]), device),
        tokens: Tensor::<2, Int>::from_data(TensorData::new(tokens, [b, cfg.max_text_len]), device),
        prefix_valid: Tensor::from_data(TensorData::new(valid, [b, cfg.prefix_len()]), device),
        state: Tensor::from_data(TensorData::new(state, [b, cfg.state_dim]), device),
        history: Tensor::from_data(
            TensorData::new(hist, [b, hl, crate::router::HISTORY_FEATURES]),
            device,
        ),
    })
}

struct Prepared {
    actions_n: Vec<[f32; 7]>,
    states_n: Vec<Vec<f32>>,
    p: Vec<f32>,
    e: Vec<f32>,
}

/// A training batch.
#[derive(Clone, Debug)]
pub struct TrainBatch {
    /// Model inputs.
    pub input: ModelInput,
    /// Normalised target chunks `[b, H, 7]` (past the episode end the last action repeats).
    pub actions: Tensor<3>,
    /// Weak target P `[b]`.
    pub p_target: Tensor<1>,
    /// Weak target E `[b]`.
    pub e_target: Tensor<1>,
}

/// A dataset prepared for training: normalised signals and weak targets precomputed per episode.
pub struct TrainingSet {
    /// The episodes.
    pub dataset: EpisodeDataset,
    /// Normalisation statistics.
    pub norm: NormStats,
    /// Tokenizer.
    pub tokenizer: Tokenizer,
    prepared: Vec<Prepared>,
    /// Every `(episode, step)` pair.
    pub index: Vec<(usize, usize)>,
}

impl TrainingSet {
    /// Prepares `dataset` (weak targets from raw actions and gripper commands).
    pub fn new(
        dataset: EpisodeDataset,
        norm: NormStats,
        tokenizer: Tokenizer,
        weak: &WeakTargetConfig,
    ) -> Result<Self> {
        let mut prepared = Vec::new();
        let mut index = Vec::new();
        for ep in 0..dataset.episodes.len() {
            let info = &dataset.episodes[ep];
            tokenizer
                .check_fits(&info.header.meta.instruction)
                .map_err(|e| PolicyError::dataset(info.dir.join("episode.json"), e.to_string()))?;
            let sig = dataset.read_signals(ep)?;
            let wt = weak_targets(&sig.actions, &sig.gripper, weak);
            let actions_n = sig
                .actions
                .iter()
                .map(|a| {
                    let mut a = *a;
                    norm.action.normalise(&mut a);
                    a
                })
                .collect();
            let states_n = sig
                .states
                .iter()
                .map(|s| {
                    let mut s = s.clone();
                    norm.state.normalise(&mut s);
                    s
                })
                .collect();
            for t in 0..sig.actions.len() {
                index.push((ep, t));
            }
            prepared.push(Prepared {
                actions_n,
                states_n,
                p: wt.p,
                e: wt.e,
            });
        }
        if index.is_empty() {
            return Err(PolicyError::dataset(
                &dataset.root,
                "the dataset has no steps",
            ));
        }
        Ok(Self {
            dataset,
            norm,
            tokenizer,
            prepared,
            index,
        })
    }

    /// Computes normalisation statistics over every step of `dataset`.
    pub fn compute_stats(dataset: &EpisodeDataset) -> Result<NormStats> {
        let mut acts = Vec::new();
        let mut states = Vec::new();
        for ep in 0..dataset.episodes.len() {
            let s = dataset.read_signals(ep)?;
            acts.extend(s.actions.iter().map(|a| a.to_vec()));
            states.extend(s.states);
        }
        let sd = states.first().map(|s| s.len()).unwrap_or(0);
        Ok(NormStats {
            action: super::stats::QuantileStats::from_rows(acts.iter().map(|r| r.as_slice()), 7),
            state: super::stats::QuantileStats::from_rows(states.iter().map(|r| r.as_slice()), sd),
        })
    }

    /// The offline router history of step `t` of episode `ep` (normalised actions), as the online
    /// history would hold it when replanning every `cfg.execute_steps` steps.
    pub fn history(&self, cfg: &PolicyConfig, ep: usize, t: usize) -> Vec<[f32; 7]> {
        offline_history(
            &self.prepared[ep].actions_n,
            t,
            cfg.router_history_chunks,
            cfg.router_chunk_prefix,
            cfg.execute_steps,
        )
    }

    /// Builds the batch of samples `idx` (`(episode, step)` pairs).
    pub fn batch(
        &self,
        cfg: &PolicyConfig,
        idx: &[(usize, usize)],
        rng: Option<&mut SeededRng>,
        device: &Device,
    ) -> Result<TrainBatch> {
        let mut steps = Vec::with_capacity(idx.len());
        let mut hists = Vec::with_capacity(idx.len());
        let mut acts = Vec::with_capacity(idx.len() * cfg.horizon * 7);
        let (mut p, mut e) = (Vec::new(), Vec::new());
        for &(ep, t) in idx {
            let pr = &self.prepared[ep];
            steps.push((
                self.dataset.read_step(ep, t)?,
                pr.states_n[t].clone(),
                self.dataset.episodes[ep].header.meta.instruction.clone(),
            ));
            hists.push(self.history(cfg, ep, t));
            for k in 0..cfg.horizon {
                acts.extend_from_slice(&pr.actions_n[(t + k).min(pr.actions_n.len() - 1)]);
            }
            p.push(pr.p[t]);
            e.push(pr.e[t]);
        }
        let obs: Vec<SampleRef<'_>> = steps
            .iter()
            .map(|(s, st, ins)| (s.images.as_slice(), st.as_slice(), ins.as_str()))
            .collect();
        let input = build_input(cfg, &self.tokenizer, &obs, &hists, rng, device)?;
        let b = idx.len();
        Ok(TrainBatch {
            input,
            actions: Tensor::from_data(TensorData::new(acts, [b, cfg.horizon, 7]), device),
            p_target: Tensor::from_data(TensorData::new(p, [b]), device),
            e_target: Tensor::from_data(TensorData::new(e, [b]), device),
        })
    }
}
