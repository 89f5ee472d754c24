//! Helpers shared by the integration tests.
#![allow(dead_code)]

use burn::tensor::Tensor;
use phaselora_policy::adapters::{AdapterKind, AdapterSettings};
use phaselora_policy::dataset::tokenizer::Tokenizer;
use phaselora_policy::dataset::{self, EpisodeDataset, TrainingSet};
use phaselora_policy::model::PolicyConfig;
use phaselora_policy::router::weak_targets::WeakTargetConfig;
use phaselora_policy::train::TrainConfig;
use phaselora_policy::util::model_io::{MapAction, ParamFn};
use phaselora_policy::util::rng::SeededRng;
use std::path::PathBuf;

pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "phaselora_policy_test_{}_{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub fn synth(name: &str, episodes: usize, steps: usize) -> (PathBuf, TrainingSet) {
    let dir = tmpdir(name);
    let cfg = dataset::SynthConfig {
        episodes,
        steps,
        image_size: 16,
        ..Default::default()
    };
    dataset::generate(&dir, &cfg).unwrap();
    let ds = EpisodeDataset::open(&dir).unwrap();
    let tok = Tokenizer::build(
        ds.episodes
            .iter()
            .map(|e| e.header.meta.instruction.as_str()),
        100,
        8,
        8,
    );
    let norm = TrainingSet::compute_stats(&ds).unwrap();
    (
        dir,
        TrainingSet::new(ds, norm, tok, &WeakTargetConfig::default()).unwrap(),
    )
}

pub fn tiny(set: &TrainingSet) -> PolicyConfig {
    PolicyConfig::preset(
        "tiny",
        vec!["base".into(), "wrist".into()],
        3,
        set.tokenizer.vocab_size(),
    )
    .unwrap()
}

pub fn tc(steps: usize, lr: f64) -> TrainConfig {
    TrainConfig {
        batch_size: 8,
        steps,
        lr,
        warmup: 5,
        augment: true,
        ..TrainConfig::default()
    }
}

pub fn with_adapter(cfg: &PolicyConfig, kind: AdapterKind) -> PolicyConfig {
    let mut c = cfg.clone();
    c.adapter = Some(AdapterSettings::new(kind, 2, 4));
    c
}

/// Replaces every `lora_b*` and adaRMS `modulation` tensor with N(0, 0.2²) values.
pub struct Randomise(pub SeededRng);
impl ParamFn for Randomise {
    fn call<const D: usize>(&mut self, path: &str, value: Tensor<D>, rg: bool) -> MapAction<D> {
        if path.contains("lora_b") || path.contains("modulation") {
            let dims = value.dims();
            let n: usize = dims.iter().product();
            let t = self
                .0
                .normal_tensor([n], 0.2, &value.device())
                .reshape(dims);
            MapAction::Replace(t, rg)
        } else {
            MapAction::Keep
        }
    }
}
