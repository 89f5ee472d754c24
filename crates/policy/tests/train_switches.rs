//! The training switches of issue 11: cosine LR, EMA (bitwise resume), epoch-shuffled batches,
//! crop scale, resize-with-pad end to end.

mod common;
use burn::module::Module;
use burn::tensor::Device;
use common::*;
use phaselora_policy::adapters::AdapterKind;
use phaselora_policy::model::VlaModel;
use phaselora_policy::train::Trainer;
use phaselora_policy::train::optim::{LrSchedule, scheduled_lr};
use phaselora_policy::util::model_io::{PathMapper, param_data};
use phaselora_policy::util::rng::SeededRng;

#[test]
fn cosine_schedule_warms_up_then_decays_to_the_final_ratio() {
    let lr = |s| scheduled_lr(LrSchedule::Cosine, s, 110, 1e-3, 10, 0.1);
    assert!((lr(0) - 1e-3 / 11.0).abs() < 1e-12);
    assert!((lr(10) - 1e-3).abs() < 1e-12);
    assert!((lr(60) - 0.55e-3).abs() < 1e-9, "{}", lr(60));
    assert!((lr(110) - 1e-4).abs() < 1e-12);
    assert!((lr(500) - 1e-4).abs() < 1e-12);
    for s in 10..110 {
        assert!(lr(s + 1) <= lr(s));
    }
    let c = |s| scheduled_lr(LrSchedule::Constant, s, 110, 1e-3, 10, 0.1);
    assert_eq!(c(100), 1e-3);
}

#[test]
fn epoch_shuffle_visits_every_step_once_per_epoch() {
    let (_d, set) = synth("epochs", 3, 10); // 30 steps
    let dev = Device::flex().autodiff();
    let cfg = tiny(&set);
    let mut t = tc(0, 1e-3);
    t.epoch_shuffle = true;
    t.batch_size = 4;
    let mut tr = Trainer::pretrain(cfg.clone(), t.clone(), &dev).unwrap();
    // 15 batches of 4 = 2 epochs of 30.
    let mut seen = Vec::new();
    for _ in 0..15 {
        seen.extend(tr.next_batch_indices(&set));
        tr.step += 1;
    }
    for epoch in seen.chunks(30) {
        let mut e = epoch.to_vec();
        e.sort();
        assert_eq!(e, set.index, "an epoch must hold every step once");
    }
    assert_ne!(&seen[..30], &seen[30..], "epochs use different orders");
    // A pure function of the step: a second trainer gives the same sequence.
    let mut tr2 = Trainer::pretrain(cfg, t, &dev).unwrap();
    tr2.step = 7;
    assert_eq!(tr2.next_batch_indices(&set), seen[28..32].to_vec());
}

#[test]
fn ema_checkpoints_hold_the_average_and_resume_bitwise() {
    let (_d, set) = synth("ema", 4, 12);
    let dev = Device::flex().autodiff();
    let base_cfg = tiny(&set);
    let cfg = with_adapter(&base_cfg, AdapterKind::Lora);
    let mut t = tc(6, 1e-2);
    t.ema_decay = Some(0.5);
    t.epoch_shuffle = true;
    t.schedule = LrSchedule::Cosine;
    t.crop_scale = 1.0;
    // A zero-gated random base passes no gradient to the adapters: randomise the gates.
    let base =
        VlaModel::new(&base_cfg, 3, &dev).map(&mut PathMapper::new(Randomise(SeededRng::new(4))));
    let fresh = || Trainer::finetune(base.clone(), cfg.clone(), t.clone(), &dev).unwrap();
    let mut straight = fresh();
    for _ in 0..6 {
        straight.train_step(&set).unwrap();
    }
    let mut first = fresh();
    let before = param_data(&first.model);
    for _ in 0..3 {
        first.train_step(&set).unwrap();
    }
    let dir = tmpdir("ema_ckpt");
    first
        .save(&dir.join("ck"), &set.norm, &set.tokenizer)
        .unwrap();
    // The saved weights are the EMA: for a trained tensor, strictly between start and now.
    let ema = first.ema.as_ref().unwrap();
    let now_all = param_data(&first.model);
    let vals = |d: &burn::tensor::TensorData| d.clone().try_to_vec::<f32>().unwrap();
    // A trained tensor (some adapters get no gradient at a zero-gated random init).
    let (path, e) = ema
        .iter()
        .find(|(p, _)| vals(&now_all[*p]) != vals(&before[*p]))
        .expect("some trainable tensor changed");
    let (now, start) = (vals(&now_all[path]), vals(&before[path]));
    let i = now.iter().zip(&start).position(|(a, b)| a != b).unwrap();
    assert_ne!(e[i], now[i], "EMA equals the weights");
    let (lo, hi) = (start[i].min(now[i]), start[i].max(now[i]));
    assert!(e[i] >= lo && e[i] <= hi, "{} not in [{lo}, {hi}]", e[i]);
    // The checkpoint holds the EMA values.
    let saved =
        phaselora_policy::checkpoint::load_tensors(&dir.join("ck/adapter.safetensors")).unwrap();
    assert_eq!(&vals(&saved[path]), e);
    let policy =
        phaselora_policy::inference::policy::Policy::load(dir.join("ck"), &Device::flex()).unwrap();
    assert!(policy.cfg.adapter.is_some());
    let mut resumed = Trainer::resume(&dir.join("ck"), &dev).unwrap();
    for _ in 0..3 {
        resumed.train_step(&set).unwrap();
    }
    let a = param_data(&straight.model);
    let b = param_data(&resumed.model);
    for (p, d) in &a {
        assert_eq!(d.as_bytes(), b[p].as_bytes(), "tensor {p}: resume differs");
    }
    assert_eq!(straight.ema, resumed.ema);
}

#[test]
fn resize_with_pad_and_no_crop_train_and_infer() {
    let (_d, set) = synth("pad", 2, 8);
    let dev = Device::flex().autodiff();
    let mut cfg = tiny(&set);
    cfg.resize_with_pad = true;
    let mut t = tc(2, 1e-3);
    t.crop_scale = 1.0;
    let mut tr = Trainer::pretrain(cfg, t, &dev).unwrap();
    for _ in 0..2 {
        assert!(tr.train_step(&set).unwrap().loss.is_finite());
    }
    let dir = tmpdir("pad_ckpt");
    tr.save(&dir.join("ck"), &set.norm, &set.tokenizer).unwrap();
    let p =
        phaselora_policy::inference::policy::Policy::load(dir.join("ck"), &Device::flex()).unwrap();
    assert!(p.cfg.resize_with_pad);
}

#[test]
fn checkpoints_written_before_execute_steps_load_with_five() {
    // runs/learned's committed fine-tunes predate the field.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../runs/learned/ft_lora_spatial/checkpoint");
    let raw = std::fs::read_to_string(dir.join("checkpoint.json")).unwrap();
    assert!(
        !raw.contains("execute_steps"),
        "the fixture now has the field"
    );
    let (meta, _, _) = phaselora_policy::checkpoint::load_meta(&dir).unwrap();
    assert_eq!(meta.policy.execute_steps, 5);
}

#[test]
fn also_train_fine_tunes_the_named_base_parameters_and_resume_keeps_them() {
    let (_d, set) = synth("also", 2, 10);
    let dev = Device::flex().autodiff();
    let base_cfg = tiny(&set);
    let cfg = with_adapter(&base_cfg, AdapterKind::Lora);
    let mut t = tc(4, 1e-2);
    t.also_train = vec!["patch_embed".into()];
    let base =
        VlaModel::new(&base_cfg, 3, &dev).map(&mut PathMapper::new(Randomise(SeededRng::new(4))));
    let trainable = |m: &VlaModel| {
        phaselora_policy::util::model_io::list_params(m)
            .into_iter()
            .filter(|p| p.trainable && !p.path.contains(".adapter."))
            .map(|p| p.path)
            .collect::<Vec<_>>()
    };
    let mut tr = Trainer::finetune(base.clone(), cfg.clone(), t.clone(), &dev).unwrap();
    let names = trainable(&tr.model);
    assert!(
        !names.is_empty() && names.iter().all(|p| p.starts_with("patch_embed")),
        "{names:?}"
    );
    let before = param_data(&tr.model);
    for _ in 0..2 {
        tr.train_step(&set).unwrap();
    }
    let after = param_data(&tr.model);
    let vals = |d: &burn::tensor::TensorData| d.clone().try_to_vec::<f32>().unwrap();
    assert_ne!(
        vals(&before["patch_embed.weight"]),
        vals(&after["patch_embed.weight"])
    );
    // Everything else of the base stays frozen.
    assert_eq!(
        vals(&before["action_out.weight"]),
        vals(&after["action_out.weight"])
    );
    let dir = tmpdir("also_ckpt");
    tr.save(&dir.join("ck"), &set.norm, &set.tokenizer).unwrap();
    // The trained patch embedding goes with the checkpoint's base weights.
    let saved =
        phaselora_policy::checkpoint::load_tensors(&dir.join("ck/base.safetensors")).unwrap();
    assert_eq!(
        vals(&saved["patch_embed.weight"]),
        vals(&after["patch_embed.weight"])
    );
    let resumed = Trainer::resume(&dir.join("ck"), &dev).unwrap();
    assert_eq!(trainable(&resumed.model), names);
    // Without the switch: the paper's frozen backbone.
    let plain = Trainer::finetune(base, cfg, tc(4, 1e-2), &dev).unwrap();
    assert!(trainable(&plain.model).is_empty());
}

#[test]
fn a_stem_base_pretrains_saves_loads_and_stays_frozen_under_lora() {
    let (_d, set) = synth("stem", 2, 8);
    let dev = Device::flex().autodiff();
    let mut cfg = tiny(&set);
    cfg.stem_width = 4;
    let mut tr = Trainer::pretrain(cfg.clone(), tc(3, 1e-3), &dev).unwrap();
    let before = param_data(&tr.model);
    assert!(before.contains_key("image_stem.level1.weight"));
    for _ in 0..2 {
        assert!(tr.train_step(&set).unwrap().loss.is_finite());
    }
    let after = param_data(&tr.model);
    let vals = |d: &burn::tensor::TensorData| d.clone().try_to_vec::<f32>().unwrap();
    for k in ["image_stem.level1.weight", "image_stem.level2.weight"] {
        assert_ne!(vals(&before[k]), vals(&after[k]), "{k} does not train");
    }
    let dir = tmpdir("stem_ckpt");
    tr.save(&dir.join("ck"), &set.norm, &set.tokenizer).unwrap();
    let p =
        phaselora_policy::inference::policy::Policy::load(dir.join("ck"), &Device::flex()).unwrap();
    assert_eq!(p.cfg.stem_width, 4);
    // A LoRA fine-tune of that base keeps the stem frozen (it is part of the backbone).
    let base = tr.model.clone();
    let ft_cfg = with_adapter(&cfg, AdapterKind::Lora);
    let mut ft = Trainer::finetune(base, ft_cfg, tc(4, 1e-2), &dev).unwrap();
    let b = param_data(&ft.model);
    ft.train_step(&set).unwrap();
    let a = param_data(&ft.model);
    assert_eq!(
        vals(&b["image_stem.level1.weight"]),
        vals(&a["image_stem.level1.weight"])
    );
    // A patch side the stem cannot tile is a config error, not a panic.
    let mut bad = cfg;
    bad.patch_size = 4;
    bad.image_size = 16;
    let err = Trainer::pretrain(bad, tc(3, 1e-3), &dev)
        .err()
        .expect("error");
    assert!(err.to_string().contains("stem_width"), "{err}");
}
