//! The paper-fidelity switches of the policy (issue 13's gaps): router history at H = 50 with 10
//! executed, no silent truncation, baselines on both sides, eval-time random descriptors.

use burn::module::Module;
use burn::tensor::Device;
use phaselora_policy::adapters::{Adapter, AdapterKind, AdapterSettings};
use phaselora_policy::dataset::tokenizer::Tokenizer;
use phaselora_policy::dataset::{
    EpisodeDataset, EpisodeMeta, EpisodeWriter, Observation, StepRecord,
};
use phaselora_policy::inference::policy::Policy;
use phaselora_policy::model::VlaModel;
use phaselora_policy::router::ActionHistory;
use phaselora_policy::util::model_io::PathMapper;
use phaselora_policy::util::rng::SeededRng;

mod common;
use common::*;

/// The training set's offline history equals what a closed loop replanning every
/// `execute_steps` = 10 steps of an H = 50 chunk pushes into the policy's online history.
#[test]
fn dataset_history_matches_the_online_history_at_h50_with_10_executed() {
    let (_d, set) = synth("hist50", 2, 120);
    let cfg = tiny(&set).with_horizon(50).with_execute_steps(10);
    cfg.check().unwrap();
    let sig = set.dataset.read_signals(1).unwrap();
    let acts: Vec<[f32; 7]> = sig
        .actions
        .iter()
        .map(|a| {
            let mut a = *a;
            set.norm.action.normalise(&mut a);
            a
        })
        .collect();
    let mut online = ActionHistory::new(cfg.router_history_chunks, cfg.router_chunk_prefix);
    for t in (0..acts.len()).step_by(cfg.execute_steps) {
        assert_eq!(set.history(&cfg, 1, t), online.window(), "t = {t}");
        let end = (t + cfg.execute_steps).min(acts.len());
        online.push_executed(&acts[t..end]);
    }
    // The policy executes and records `execute_steps`, not `router_chunk_prefix`.
    let dev = Device::flex();
    let model = VlaModel::new(&cfg, 0, &dev);
    let policy = Policy::from_parts(
        cfg.clone(),
        model,
        set.norm.clone(),
        set.tokenizer.clone(),
        &dev,
    );
    assert_eq!(policy.execute_steps, 10);
    // Invalid combinations are refused.
    assert!(
        tiny(&set)
            .with_horizon(50)
            .with_execute_steps(60)
            .check()
            .is_err()
    );
    assert!(tiny(&set).with_execute_steps(3).check().is_err()); // keeps 5 of 3 executed
}

/// A fine-tuning set whose instruction is longer than the base tokenizer's `max_len` is refused
/// (naming the episode and the instruction) instead of being truncated; a dataset tokenizer is
/// sized from its longest instruction.
#[test]
fn long_instructions_are_never_truncated() {
    let dir = tmpdir("longtext");
    let long = "put the black bowl at the front of the table on the top of the wooden cabinet";
    let meta = EpisodeMeta {
        instruction: long.into(),
        task_id: "t/0".into(),
        suite: "t".into(),
    };
    let mut w = EpisodeWriter::create(&dir, meta).unwrap();
    for _ in 0..4 {
        w.push_step(StepRecord {
            images: vec![],
            state: vec![0.0; 3],
            action: [0.1; 7],
            gripper: 0.0,
        })
        .unwrap();
    }
    w.finish(true).unwrap();
    let ds = EpisodeDataset::open(&dir).unwrap();
    let tok = Tokenizer::for_dataset(&ds);
    assert_eq!(tok.max_len, 18);
    assert_eq!(
        tok.encode(long).unwrap().1.iter().filter(|&&m| m).count(),
        18
    );
    let norm = phaselora_policy::dataset::TrainingSet::compute_stats(&ds).unwrap();
    let short = Tokenizer::build([long].into_iter(), 100, 8, 12);
    let err =
        match phaselora_policy::dataset::TrainingSet::new(ds, norm, short, &Default::default()) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("a too-long instruction was accepted"),
        };
    assert!(
        err.contains("ep_000000") && err.contains("18 tokens") && err.contains(long),
        "{err}"
    );
}

/// DoRA, LoRA-MoE and LoRA-SP replace LoRA on the prefix side too (paper: every PEFT method on
/// the same modules); the PhaseLoRA family, the scalar gate and (high-rank) LoRA keep plain LoRA
/// there; `baseline_on_prefix = false` gives plain LoRA on the prefix for every method.
#[test]
fn baselines_replace_lora_on_both_sides() {
    let (_d, set) = synth("bothsides", 2, 10);
    let dev = Device::flex();
    let variant = |a: &Option<Adapter>| match a {
        Some(Adapter::Lora(_)) => "lora",
        Some(Adapter::Dora(_)) => "dora",
        Some(Adapter::Moe(_)) => "lora_moe",
        Some(Adapter::Sp(_)) => "lora_sp",
        Some(Adapter::PhaseLora(_)) => "phaselora",
        Some(Adapter::ScalarGate(_)) => "scalar_gate",
        None => "none",
    };
    for kind in AdapterKind::ALL {
        for on_prefix in [true, false] {
            let mut cfg = with_adapter(&tiny(&set), kind);
            cfg.adapter.as_mut().unwrap().baseline_on_prefix = on_prefix;
            let m = VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev);
            let want = match kind {
                AdapterKind::Dora | AdapterKind::LoraMoe | AdapterKind::LoraSp if on_prefix => {
                    kind.name()
                }
                _ => "lora",
            };
            for l in &m.prefix_layers {
                for p in l.proj.all() {
                    assert_eq!(
                        variant(&p.adapter),
                        want,
                        "{kind} prefix (on_prefix {on_prefix})"
                    );
                }
            }
        }
    }
    // The default is the paper's.
    assert!(AdapterSettings::new(AdapterKind::Dora, 8, 16).baseline_on_prefix);
}

/// The public code's eval-time random-descriptor variant: a trained PhaseLoRA served with
/// U(0, 1) descriptors (seeded per episode), labelled apart from the paper's train-and-eval control.
#[test]
fn eval_time_random_descriptors_replace_the_router() {
    use phaselora_policy::inference::policy::DescriptorSource;
    let (_d, set) = synth("randeval", 2, 10);
    let dev = Device::flex();
    let cfg = with_adapter(&tiny(&set), AdapterKind::Phaselora);
    let model = VlaModel::new(&cfg, 0, &dev)
        .attach_adapters(&cfg, 0, &dev)
        .map(&mut PathMapper::new(Randomise(SeededRng::new(4))));
    let mut policy = Policy::from_parts(
        cfg.clone(),
        model,
        set.norm.clone(),
        set.tokenizer.clone(),
        &dev,
    );
    assert_eq!(policy.descriptor_source(), DescriptorSource::Router);
    let step = set.dataset.read_step(0, 0).unwrap();
    let obs = Observation {
        images: step.images.clone(),
        state: step.state.clone(),
        instruction: set.dataset.episodes[0].header.meta.instruction.clone(),
    };
    policy.reset(1);
    let routed: Vec<_> = (0..3).map(|_| policy.infer(&obs).unwrap()).collect();
    policy.set_random_eval_descriptors(true).unwrap();
    assert_eq!(policy.descriptor_source(), DescriptorSource::RandomEvalOnly);
    assert_eq!(policy.descriptor_source().name(), "random_eval_only");
    let draw = |policy: &mut Policy| {
        policy.reset(1);
        (0..3)
            .map(|_| policy.infer(&obs).unwrap())
            .collect::<Vec<_>>()
    };
    let a = draw(&mut policy);
    let b = draw(&mut policy);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            (x.p_hat, x.e_hat, &x.actions),
            (y.p_hat, y.e_hat, &y.actions),
            "seeded per episode"
        );
    }
    assert!(a.iter().zip(&routed).all(|(x, r)| x.p_hat != r.p_hat));
    assert!(a[0].p_hat != a[1].p_hat, "one draw per chunk");
    assert!(
        a.iter()
            .all(|c| (0.0..1.0).contains(&c.p_hat.unwrap())
                && (0.0..1.0).contains(&c.e_hat.unwrap()))
    );
    policy.set_random_eval_descriptors(false).unwrap();
    assert_eq!(policy.descriptor_source(), DescriptorSource::Router);
    // Models without descriptor-dependent adapters refuse it.
    let lcfg = with_adapter(&tiny(&set), AdapterKind::Lora);
    let lm = VlaModel::new(&lcfg, 0, &dev).attach_adapters(&lcfg, 0, &dev);
    let mut lp = Policy::from_parts(lcfg, lm, set.norm.clone(), set.tokenizer.clone(), &dev);
    assert!(lp.set_random_eval_descriptors(true).is_err());
    assert_eq!(lp.descriptor_source(), DescriptorSource::None);
}
