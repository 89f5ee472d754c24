//! Batched inference over several episodes (`Policy::infer_batch`) against the serial loop, and
//! the inference noise scale.

use burn::module::Module;
use burn::tensor::Device;
use phaselora_policy::adapters::AdapterKind;
use phaselora_policy::dataset::Observation;
use phaselora_policy::inference::policy::{ActionChunk, Policy};
use phaselora_policy::model::VlaModel;
use phaselora_policy::util::model_io::PathMapper;
use phaselora_policy::util::rng::SeededRng;

mod common;
use common::*;

fn policy(set: &phaselora_policy::dataset::TrainingSet, kind: Option<AdapterKind>) -> Policy {
    let dev = Device::flex();
    let cfg = match kind {
        Some(k) => with_adapter(&tiny(set), k),
        None => tiny(set),
    };
    let model = VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev);
    let model = model.map(&mut PathMapper::new(Randomise(SeededRng::new(7))));
    Policy::from_parts(cfg, model, set.norm.clone(), set.tokenizer.clone(), &dev)
}

fn observations(set: &phaselora_policy::dataset::TrainingSet) -> Vec<Observation> {
    (0..3)
        .map(|k| {
            let s = set.dataset.read_step(k % 2, 2 * k).unwrap();
            Observation {
                images: s.images,
                state: s.state,
                // Different lengths: the batch pads the instructions.
                instruction: [
                    "move to the red square",
                    "go left",
                    "move to the blue square now",
                ][k]
                    .into(),
            }
        })
        .collect()
}

/// Three episodes, two chunks each: serially with `reset(seed)` + `infer`, and as one batch.
fn serial_and_batched(
    p: &mut Policy,
    obs: &[Observation],
) -> (Vec<Vec<ActionChunk>>, Vec<Vec<ActionChunk>>) {
    let seeds = [11u64, 12, 13];
    let serial: Vec<Vec<ActionChunk>> = seeds
        .iter()
        .zip(obs)
        .map(|(&s, o)| {
            p.reset(s);
            vec![p.infer(o).unwrap(), p.infer(o).unwrap()]
        })
        .collect();
    let mut streams: Vec<_> = seeds.iter().map(|&s| p.stream(s)).collect();
    let refs: Vec<&Observation> = obs.iter().collect();
    let first = p.infer_batch(&mut streams, &refs).unwrap();
    let second = p.infer_batch(&mut streams, &refs).unwrap();
    let batched = first
        .into_iter()
        .zip(second)
        .map(|(a, b)| vec![a, b])
        .collect();
    (serial, batched)
}

fn max_diff(a: &[Vec<ActionChunk>], b: &[Vec<ActionChunk>]) -> f32 {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .flat_map(|(x, y)| x.actions.iter().flatten().zip(y.actions.iter().flatten()))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0f32, f32::max)
}

#[test]
fn stacked_batches_match_the_serial_loop() {
    let (_d, set) = synth("batch_stacked", 2, 10);
    let obs = observations(&set);
    for kind in [None, Some(AdapterKind::Lora), Some(AdapterKind::LoraMoe)] {
        let mut p = policy(&set, kind);
        assert!(!p.chunks_need_descriptors(), "{kind:?}");
        let (serial, batched) = serial_and_batched(&mut p, &obs);
        let d = max_diff(&serial, &batched);
        assert!(d < 1e-4, "{kind:?}: batched chunks differ by {d}");
        // The second chunk depends on the stream's generator having advanced: it differs from
        // the first (fresh noise per chunk), in both paths.
        assert_ne!(batched[0][0].actions, batched[0][1].actions, "{kind:?}");
    }
}

#[test]
fn descriptor_methods_run_each_episode_exactly_as_the_serial_loop() {
    let (_d, set) = synth("batch_routed", 2, 10);
    let obs = observations(&set);
    for kind in [AdapterKind::Phaselora, AdapterKind::RandomDescriptors] {
        let mut p = policy(&set, Some(kind));
        assert!(p.chunks_need_descriptors(), "{kind}");
        let (serial, batched) = serial_and_batched(&mut p, &obs);
        assert_eq!(
            serial, batched,
            "{kind}: per-episode chunks must be bitwise equal"
        );
        assert!(
            batched.iter().flatten().all(|c| c.p_hat.is_some()),
            "{kind}"
        );
    }
}

#[test]
fn mismatched_batches_are_rejected() {
    let (_d, set) = synth("batch_bad", 2, 10);
    let obs = observations(&set);
    let mut p = policy(&set, Some(AdapterKind::Lora));
    let mut streams = vec![p.stream(0)];
    let refs: Vec<&Observation> = obs.iter().collect();
    assert!(p.infer_batch(&mut streams, &refs).is_err());
    assert!(p.infer_batch(&mut [], &[]).unwrap().is_empty());
}

#[test]
fn noise_scale_zero_makes_chunks_independent_of_the_seed() {
    let (_d, set) = synth("noise_scale", 2, 10);
    let obs = &observations(&set)[0];
    let mut p = policy(&set, Some(AdapterKind::Lora));
    let chunk = |p: &mut Policy, seed| {
        p.reset(seed);
        p.infer(obs).unwrap()
    };
    assert_ne!(
        chunk(&mut p, 1),
        chunk(&mut p, 2),
        "scale 1: fresh noise per seed"
    );
    p.noise_scale = 0.0;
    assert_eq!(
        chunk(&mut p, 1),
        chunk(&mut p, 2),
        "scale 0: the same start for every seed"
    );
    p.noise_scale = 0.5;
    let (a, b) = (chunk(&mut p, 1), chunk(&mut p, 2));
    assert_ne!(a, b);
}
