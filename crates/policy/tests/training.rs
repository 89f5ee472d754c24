//! Training tests on the `tiny` preset and synthetic data: trainable set and router gradients,
//! flow matching learns, checkpoints round-trip bitwise and resume equals uninterrupted training.

mod common;
use burn::module::Module;
use burn::tensor::Device;
use common::*;
use phaselora_policy::adapters::AdapterKind;
use phaselora_policy::dataset::Observation;
use phaselora_policy::inference::policy::Policy;
use phaselora_policy::model::VlaModel;
use phaselora_policy::train::optim::collect_grads;
use phaselora_policy::train::{TrainConfig, Trainer, compute_loss};
use phaselora_policy::util::model_io::{PathMapper, host_vec, is_adapter_path, param_data};
use phaselora_policy::util::rng::SeededRng;

#[test]
fn only_trainable_parameters_change_and_router_gets_both_gradients() {
    let (_d, set) = synth("grads", 4, 12);
    let dev = Device::flex().autodiff();
    let cfg = with_adapter(&tiny(&set), AdapterKind::Phaselora);
    let base = VlaModel::new(&tiny(&set), 1, &dev);
    let mut trainer = Trainer::finetune(base, cfg.clone(), tc(3, 1e-3), &dev).unwrap();
    let before = param_data(&trainer.model);
    trainer.train_step(&set).unwrap();
    let after = param_data(&trainer.model);
    let mut changed_trainable = 0;
    for (p, d) in &before {
        let same = d.as_bytes() == after[p].as_bytes();
        if !is_adapter_path(p) {
            assert!(same, "frozen parameter {p} changed");
        } else if !same {
            changed_trainable += 1;
        }
    }
    assert!(changed_trainable > 0, "no trainable parameter changed");
    assert!(
        before.keys().any(|p| p.contains("lora_bp"))
            && before.keys().any(|p| p.starts_with("router."))
    );

    // Router gradients from the policy loss alone and from the supervision alone. B_* and the
    // adaRMS modulation are made non-zero first, as after pretraining/fine-tuning: at init B = 0
    // and the zero-init adaRMS gates close every expert residual branch, so the flow loss cannot
    // reach the router yet (as in the public code).
    let model = trainer
        .model
        .clone()
        .map(&mut PathMapper::new(Randomise(SeededRng::new(4))));
    let idx: Vec<(usize, usize)> = (0..6).map(|i| set.index[i * 5]).collect();
    let batch = set.batch(&cfg, &idx, None, &dev).unwrap();
    let router_grad_norm = |flow_only: bool| {
        let mut tcfg = tc(1, 1e-3);
        if flow_only {
            tcfg.p_loss_weight = 0.0;
            tcfg.e_loss_weight = 0.0;
            tcfg.reg_weight = 0.0;
        }
        let parts = compute_loss(&model, &cfg, &tcfg, &batch, &mut SeededRng::new(2));
        let loss = if flow_only {
            parts.total
        } else {
            parts.p.unwrap().mul_scalar(0.5) + parts.e.unwrap().mul_scalar(0.2)
        };
        let g = collect_grads(&model, &loss.backward());
        g.iter()
            .filter(|(p, _)| p.starts_with("router."))
            .map(|(_, t)| host_vec(t.clone().abs().sum())[0])
            .sum::<f32>()
    };
    let from_flow = router_grad_norm(true);
    let from_sup = router_grad_norm(false);
    assert!(from_flow > 0.0, "router got no gradient from the flow loss");
    assert!(
        from_sup > 0.0,
        "router got no gradient from its supervision"
    );
}

#[test]
fn flow_matching_learns_a_synthetic_task() {
    let (_d, set) = synth("flow", 12, 24);
    let dev = Device::flex().autodiff();
    let cfg = tiny(&set);
    let mut train = tc(400, 2e-3);
    train.augment = false;
    train.batch_size = 16;
    train.warmup = 20;
    let mut trainer = Trainer::pretrain(cfg.clone(), train, &dev).unwrap();
    let idx: Vec<(usize, usize)> = (0..64)
        .map(|i| set.index[(i * 37) % set.index.len()])
        .collect();
    let eval = set.batch(&cfg, &idx, None, &dev).unwrap();
    let tcfg = trainer.train.clone();
    let eval_loss = |m: &VlaModel| {
        host_vec(compute_loss(m, &cfg, &tcfg, &eval, &mut SeededRng::new(11)).flow)[0]
    };
    let l0 = eval_loss(&trainer.model);
    while trainer.step < trainer.train.steps {
        trainer.train_step(&set).unwrap();
    }
    let l1 = eval_loss(&trainer.model);
    let drop = 1.0 - l1 / l0;
    println!(
        "flow-matching eval loss {l0:.4} -> {l1:.4} (drop {:.1}%)",
        drop * 100.0
    );
    assert!(
        drop >= 0.9,
        "loss fell only {:.1}% ({l0} -> {l1})",
        drop * 100.0
    );

    // Sampled chunks (10 Euler steps from seeded noise) match the targets.
    let plain = Device::flex();
    let dir = tmpdir("flow_ckpt");
    trainer
        .save(&dir.join("ck"), &set.norm, &set.tokenizer)
        .unwrap();
    let mut policy = Policy::load(dir.join("ck"), &plain).unwrap();
    let mut err = 0.0;
    let mut n = 0;
    for &(ep, t) in idx.iter().take(16) {
        let s = set.dataset.read_step(ep, t).unwrap();
        let obs = Observation {
            images: s.images,
            state: s.state,
            instruction: set.dataset.episodes[ep].header.meta.instruction.clone(),
        };
        policy.reset(ep as u64);
        let chunk = policy.infer(&obs).unwrap();
        let sig = set.dataset.read_signals(ep).unwrap();
        for (k, a) in chunk.actions.iter().enumerate() {
            let target = sig.actions[(t + k).min(sig.actions.len() - 1)];
            for j in [0, 1, 6] {
                let mut p = *a;
                let mut q = target;
                set.norm.action.normalise(&mut p);
                set.norm.action.normalise(&mut q);
                err += (p[j] - q[j]).abs();
                n += 1;
            }
        }
    }
    let mae = err / n as f32;
    println!("sampled-chunk MAE (normalised units, dims x, y, gripper) = {mae:.4}");
    assert!(mae < 0.2, "sampled chunks deviate: MAE {mae}");
}

#[test]
fn checkpoint_roundtrip_is_bitwise_and_resume_equals_uninterrupted() {
    let (_d, set) = synth("resume", 4, 12);
    let dev = Device::flex().autodiff();
    let base_cfg = tiny(&set);
    let cfg = with_adapter(&base_cfg, AdapterKind::Phaselora);
    let fresh = || {
        Trainer::finetune(
            VlaModel::new(&base_cfg, 3, &dev),
            cfg.clone(),
            tc(6, 1e-3),
            &dev,
        )
        .unwrap()
    };
    let mut straight = fresh();
    for _ in 0..6 {
        straight.train_step(&set).unwrap();
    }
    let dir = tmpdir("resume_ckpt");
    let mut first = fresh();
    for _ in 0..3 {
        first.train_step(&set).unwrap();
    }
    first
        .save(&dir.join("ck"), &set.norm, &set.tokenizer)
        .unwrap();
    // Roundtrip: loaded parameters equal the saved ones bit for bit.
    let saved = param_data(&first.model);
    let mut resumed = Trainer::resume(&dir.join("ck"), &dev).unwrap();
    let loaded = param_data(&resumed.model);
    assert_eq!(saved.len(), loaded.len());
    for (p, d) in &saved {
        assert_eq!(
            d.as_bytes(),
            loaded[p].as_bytes(),
            "tensor {p} differs after load"
        );
    }
    for _ in 0..3 {
        resumed.train_step(&set).unwrap();
    }
    let a = param_data(&straight.model);
    let b = param_data(&resumed.model);
    for (p, d) in &a {
        assert_eq!(
            d.as_bytes(),
            b[p].as_bytes(),
            "tensor {p}: resumed run differs from the uninterrupted one"
        );
    }
    assert_eq!(straight.rng.state(), resumed.rng.state());

    // Corrupt, truncated and mismatched checkpoints give errors naming the tensor.
    let ck = dir.join("ck");
    let adapter = ck.join("adapter.safetensors");
    let bytes = std::fs::read(&adapter).unwrap();
    std::fs::write(&adapter, &bytes[..bytes.len() - 100]).unwrap();
    let err = Policy::load(&ck, &Device::flex())
        .err()
        .expect("truncated file must fail")
        .to_string();
    assert!(
        err.contains("adapter.safetensors") && err.contains("tensor `"),
        "{err}"
    );
    std::fs::write(&adapter, b"not a safetensors file").unwrap();
    let err = Policy::load(&ck, &Device::flex())
        .err()
        .expect("corrupt file must fail")
        .to_string();
    assert!(err.contains("corrupt"), "{err}");
    // Mismatch: the same files under a config with a different expert rank.
    std::fs::write(&adapter, &bytes).unwrap();
    let mut meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ck.join("checkpoint.json")).unwrap())
            .unwrap();
    meta["policy"]["adapter"]["expert_rank"] = serde_json::json!(5);
    std::fs::write(ck.join("checkpoint.json"), meta.to_string()).unwrap();
    let err = Policy::load(&ck, &Device::flex())
        .err()
        .expect("mismatch must fail")
        .to_string();
    assert!(err.contains("lora_a") && err.contains("shape"), "{err}");
    // A tokenizer that does not fit the config is rejected at load, naming the file.
    meta["policy"]["adapter"]["expert_rank"] = serde_json::json!(4);
    std::fs::write(ck.join("checkpoint.json"), meta.to_string()).unwrap();
    let mut tok: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ck.join("tokenizer.json")).unwrap()).unwrap();
    tok["max_len"] = serde_json::json!(3);
    std::fs::write(ck.join("tokenizer.json"), tok.to_string()).unwrap();
    let err = Policy::load(&ck, &Device::flex())
        .err()
        .expect("tokenizer mismatch must fail")
        .to_string();
    assert!(err.contains("tokenizer.json"), "{err}");
}

/// The L2 term of eq. 12 applied by the optimizer (its gradient `2λB`, before clipping) gives the
/// same update as the term built into the loss graph, and reports the same value.
#[test]
fn optimizer_l2_penalty_equals_the_regulariser_in_the_loss() {
    use phaselora_policy::train::loss::{descriptor_penalty, descriptor_regulariser};
    use phaselora_policy::train::optim::AdamW;
    let (_d, set) = synth("l2", 3, 10);
    let dev = Device::flex().autodiff();
    let cfg = with_adapter(&tiny(&set), AdapterKind::Phaselora);
    let base = VlaModel::new(&tiny(&set), 1, &dev);
    let trainer = Trainer::finetune(base, cfg.clone(), tc(1, 1e-3), &dev).unwrap();
    let model = trainer
        .model
        .clone()
        .map(&mut PathMapper::new(Randomise(SeededRng::new(9))));
    let idx: Vec<(usize, usize)> = (0..4).map(|i| set.index[i * 3]).collect();
    let batch = set.batch(&cfg, &idx, None, &dev).unwrap();
    // A large λ so that the term visibly moves the update.
    let mut tcfg = tc(1, 1e-2);
    tcfg.reg_weight = 0.5;
    let in_graph = {
        let parts = compute_loss(&model, &cfg, &tcfg, &batch, &mut SeededRng::new(2));
        let reg = descriptor_regulariser(&model)
            .unwrap()
            .mul_scalar(tcfg.reg_weight);
        let reg_value = host_vec(reg.clone())[0];
        let mut opt = AdamW::new(tcfg.adamw.clone());
        let (m, _) = opt.step(model.clone(), &(parts.total + reg).backward(), tcfg.lr);
        (param_data(&m), reg_value)
    };
    let run = |penalty| {
        let parts = compute_loss(&model, &cfg, &tcfg, &batch, &mut SeededRng::new(2));
        let mut opt = AdamW::new(tcfg.adamw.clone());
        let (m, report) =
            opt.step_with_l2(model.clone(), &parts.total.backward(), tcfg.lr, penalty);
        (param_data(&m), report.l2_value)
    };
    let (by_opt, l2_value) = run(descriptor_penalty(&tcfg));
    let (without, _) = run(None);
    assert!(
        (l2_value - in_graph.1).abs() <= 1e-5 * in_graph.1.abs(),
        "{l2_value} vs {}",
        in_graph.1
    );
    let floats = |d: &burn::tensor::TensorData| d.try_to_vec::<f32>().unwrap();
    let (mut max_diff, mut max_effect) = (0.0f32, 0.0f32);
    for (p, d) in &in_graph.0 {
        for ((a, b), c) in floats(d)
            .iter()
            .zip(floats(&by_opt[p]))
            .zip(floats(&without[p]))
        {
            max_diff = max_diff.max((a - b).abs());
            max_effect = max_effect.max((a - c).abs());
        }
    }
    assert!(
        max_effect > 1e-4,
        "the penalty did not change the update ({max_effect})"
    );
    assert!(
        max_diff < 1e-6,
        "optimizer L2 differs from the in-graph term by {max_diff} (effect {max_effect})"
    );
}

/// `flow_norm`: `padded32` weighs the flow term by 7/32 (the public code's mean over 32 padded
/// dims), `action_dims` by 1; the reported flow metric is the 7-dim mean either way.
/// `supervise_both_descriptors`: P-only keeps the E loss in the total by default, drops it when off.
#[test]
fn flow_normalisation_and_ablation_supervision_switches() {
    use phaselora_policy::train::FlowNorm;
    let (_d, set) = synth("flownorm", 3, 12);
    let dev = Device::flex().autodiff();
    let idx: Vec<(usize, usize)> = (0..6).map(|i| set.index[i * 5]).collect();
    let scalar = |t: burn::tensor::Tensor<1>| host_vec(t)[0];
    for kind in [
        AdapterKind::Phaselora,
        AdapterKind::POnly,
        AdapterKind::EOnly,
    ] {
        let cfg = with_adapter(&tiny(&set), kind);
        let model = VlaModel::new(&tiny(&set), 1, &dev).attach_adapters(&cfg, 3, &dev);
        let batch = set.batch(&cfg, &idx, None, &dev).unwrap();
        let parts = |norm: FlowNorm, both: bool| {
            let mut t = tc(1, 1e-3);
            t.flow_norm = norm;
            t.supervise_both_descriptors = both;
            let p = compute_loss(&model, &cfg, &t, &batch, &mut SeededRng::new(2));
            let (tot, flow) = (scalar(p.total), scalar(p.flow));
            (tot, flow, scalar(p.p.unwrap()), scalar(p.e.unwrap()))
        };
        assert_eq!(TrainConfig::default().flow_norm, FlowNorm::Padded32);
        assert!(TrainConfig::default().supervise_both_descriptors);
        let (t32, f32_, p, e) = parts(FlowNorm::Padded32, true);
        let (t7, f7, _, _) = parts(FlowNorm::ActionDims, true);
        assert_eq!(
            f32_, f7,
            "{kind}: the flow metric must not depend on the normalisation"
        );
        let sup = 0.5 * p + 0.2 * e;
        assert!(
            (t32 - (7.0 / 32.0 * f7 + sup)).abs() < 1e-5,
            "{kind}: {t32}"
        );
        assert!((t7 - (f7 + sup)).abs() < 1e-5, "{kind}: {t7}");
        let (t_used, ..) = parts(FlowNorm::ActionDims, false);
        let used = match kind {
            AdapterKind::POnly => 0.5 * p,
            AdapterKind::EOnly => 0.2 * e,
            _ => sup,
        };
        assert!((t_used - (f7 + used)).abs() < 1e-5, "{kind}: {t_used}");
    }
    // Runs saved before these switches existed load with the old behaviour.
    let mut old = serde_json::to_value(TrainConfig::default()).unwrap();
    old.as_object_mut().unwrap().remove("flow_norm");
    old.as_object_mut()
        .unwrap()
        .remove("supervise_both_descriptors");
    let old: TrainConfig = serde_json::from_value(old).unwrap();
    assert_eq!(old.flow_norm, FlowNorm::ActionDims);
    assert!(!old.supervise_both_descriptors);
}

/// The adapters' auxiliary losses are averaged over the layers that produce them by default
/// (LoRA-SP on both sides of the tiny model: 2 × 2 × 7 = 28 layers), summed with `Sum`; LoRA-MoE's
/// load-balancing loss is off unless weighted.
#[test]
fn auxiliary_losses_are_averaged_over_layers_and_moe_balance_is_a_switch() {
    use phaselora_policy::train::{AuxReduction, FlowNorm};
    let (_d, set) = synth("auxloss", 3, 12);
    let dev = Device::flex().autodiff();
    let idx: Vec<(usize, usize)> = (0..6).map(|i| set.index[i * 5]).collect();
    let scalar = |t: burn::tensor::Tensor<1>| host_vec(t)[0];
    let aux = |cfg: &phaselora_policy::model::PolicyConfig, red: AuxReduction| {
        let model = VlaModel::new(&tiny(&set), 1, &dev).attach_adapters(cfg, 3, &dev);
        let batch = set.batch(cfg, &idx, None, &dev).unwrap();
        let mut t = tc(1, 1e-3);
        t.flow_norm = FlowNorm::ActionDims;
        t.aux_reduction = red;
        let p = compute_loss(&model, cfg, &t, &batch, &mut SeededRng::new(2));
        p.aux.map(scalar).unwrap_or(0.0)
    };
    assert_eq!(
        TrainConfig::default().aux_reduction,
        AuxReduction::MeanOverLayers
    );
    let sp = with_adapter(&tiny(&set), AdapterKind::LoraSp);
    let (sum, mean) = (
        aux(&sp, AuxReduction::Sum),
        aux(&sp, AuxReduction::MeanOverLayers),
    );
    assert!(
        sum > 0.0 && (sum / mean - 28.0).abs() < 1e-3,
        "sum {sum} mean {mean}"
    );
    let mut moe = with_adapter(&tiny(&set), AdapterKind::LoraMoe);
    assert!(
        aux(&moe, AuxReduction::Sum).abs() < 1e-7,
        "balance loss must be off by default"
    );
    moe.adapter.as_mut().unwrap().moe_balance_weight = 0.01;
    let b = aux(&moe, AuxReduction::MeanOverLayers);
    // N Σ f_i P_i ≥ 1 per layer, so the weighted mean is at least 0.01.
    assert!((0.01 - 1e-6..0.04).contains(&b), "{b}");
}
