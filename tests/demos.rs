//! Simulator -> dataset: scripted demonstrations recorded through the Gym-style API are written
//! in the policy crate's episode format and read back intact.

mod common;
use common::*;
use phaselora::demo::{record_episode, to_policy_images};
use phaselora_policy::dataset::{EpisodeDataset, EpisodeMeta, EpisodeWriter, StepRecord, validate};

#[test]
fn scripted_demos_roundtrip_through_the_dataset_format() {
    let dir = std::env::temp_dir().join(format!("phaselora-demos-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut env = phaselora_sim::make(repo("scenes/piper_red_cube.toml")).unwrap();
    let mut recorded = Vec::new();
    for seed in [0, 1] {
        let demo = record_episode(&mut env, seed).unwrap();
        assert!(demo.success, "seed {seed}");
        let mut w = EpisodeWriter::create(
            &dir,
            EpisodeMeta {
                instruction: "pick the red cube into the yellow plate".into(),
                task_id: "piper_red_cube".into(),
                suite: "piper_real".into(),
            },
        )
        .unwrap();
        for s in &demo.steps {
            w.push_step(StepRecord {
                images: to_policy_images(s.images.clone()),
                state: s.state.clone(),
                action: s.action,
                gripper: s.action[6],
            })
            .unwrap();
        }
        w.finish(demo.success).unwrap();
        recorded.push(demo);
    }
    let report = validate(&dir).unwrap();
    assert!(report.problems.is_empty(), "{:?}", report.problems);
    assert_eq!(report.episodes, 2);
    assert_eq!(report.successes, 2);
    assert_eq!(report.steps, recorded.iter().map(|d| d.len).sum::<usize>());
    let ds = EpisodeDataset::open(&dir).unwrap();
    let back = ds.read_step(1, 3).unwrap();
    assert_eq!(back.action, recorded[1].steps[3].action);
    assert_eq!(back.state, recorded[1].steps[3].state);
    assert_eq!(back.state.len(), 8);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn noise_injected_demos_perturb_the_env_but_record_the_clean_label() {
    use phaselora::demo::{ActionNoise, record_episode_with_noise};
    let mut env = phaselora_sim::make(repo("scenes/libero_spatial_0.toml")).unwrap();
    let clean = record_episode(&mut env, 3).unwrap();
    let noise = ActionNoise::new(0.3, 0.2, 0.5).unwrap();
    let a = record_episode_with_noise(&mut env, 3, Some(noise)).unwrap();
    let b = record_episode_with_noise(&mut env, 3, Some(noise)).unwrap();
    // Seeded: the same seed gives the same noisy episode.
    assert_eq!(a.len, b.len);
    for (x, y) in a.steps.iter().zip(&b.steps) {
        assert_eq!(x.state, y.state);
        assert_eq!(x.action, y.action);
    }
    // The first observation is the same, so is the expert's (clean) first label ...
    assert_eq!(a.steps[0].state, clean.steps[0].state);
    assert_eq!(a.steps[0].action, clean.steps[0].action);
    // ... but the env was stepped with a perturbed action: the next states differ.
    assert_ne!(a.steps[1].state, clean.steps[1].state);
    // Labels stay inside the action box and the gripper label is a clean command.
    for s in &a.steps {
        assert!(s.action.iter().all(|v| v.abs() <= 1.0), "{:?}", s.action);
    }
    assert!(ActionNoise::new(-0.1, 0.0, 0.0).is_err());
    assert!(ActionNoise::new(0.1, 0.1, 1.0).is_err());
}
