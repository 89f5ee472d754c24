//! Timing and numerics probes of the training step and the router kernels (not behaviour tests,
//! all `#[ignore]`): forward / backward / optimizer split, the optimizer alone, a plain training
//! loop for `perf record`, the fused router's host pieces (CPU time, interleaved A/B of the
//! factored input side) and the factored-vs-dense training numerics. Run with
//! `cargo test --release --workspace --test step_probes -- --ignored --nocapture <name>`.

mod common;
use burn::tensor::{Device, Tensor};
use common::*;
use phaselora_policy::adapters::{AdapterKind, AdapterSettings};
use phaselora_policy::dataset::TrainBatch;
use phaselora_policy::model::{PolicyConfig, VlaModel};
use phaselora_policy::train::optim::collect_grads;
use phaselora_policy::util::model_io::host_vec;
use phaselora_policy::util::rng::SeededRng;

/// The probes' shared setup: the pinned thread pool, the autodiff CPU device, a synthetic
/// training set (4 episodes x 40 steps): the `small` preset for it and one batch of 32.
fn small_batch(name: &str) -> (Device, PolicyConfig, TrainBatch) {
    let _ = phaselora_policy::util::threads::pin_global_pool();
    let ad = Device::flex().autodiff();
    let (_d, set) = synth(name, 4, 40);
    let mut base = PolicyConfig::preset(
        "small",
        vec!["base".into(), "wrist".into()],
        3,
        set.tokenizer.vocab_size(),
    )
    .unwrap();
    base.max_text_len = set.tokenizer.max_len;
    let idx: Vec<(usize, usize)> = (0..32)
        .map(|i| set.index[(i * 7) % set.index.len()])
        .collect();
    let batch = set.batch(&base, &idx, None, &ad).unwrap();
    (ad, base, batch)
}

/// Timing probe: forward (loss), backward and optimizer of one training step at batch 32,
/// `small` preset, for LoRA, `random_descriptors` and PhaseLoRA (and PhaseLoRA without the
/// router's supervision or dropout), interleaved; medians over 21 rounds and their paired
/// differences to LoRA, in ms.
#[test]
#[ignore]
fn probe_step_phases() {
    use phaselora_policy::train::loss::{compute_loss, descriptor_penalty};
    use phaselora_policy::train::{TrainConfig, Trainer};
    let (ad, base, batch) = small_batch("probe_phases");
    let variants: Vec<(&str, AdapterKind, f32)> = vec![
        ("lora", AdapterKind::Lora, 0.1),
        ("random_descriptors", AdapterKind::RandomDescriptors, 0.1),
        ("phaselora", AdapterKind::Phaselora, 0.1),
        ("no_proxy", AdapterKind::NoProxy, 0.1),
        ("phaselora no dropout", AdapterKind::Phaselora, 0.0),
    ];
    let mut trainers: Vec<(String, Trainer, Vec<[f64; 3]>)> = variants
        .iter()
        .map(|(name, kind, drop)| {
            let mut cfg = base.clone();
            cfg.router_dropout = *drop;
            cfg.adapter = Some(AdapterSettings::new(*kind, 8, 16));
            let tc = TrainConfig {
                batch_size: 32,
                augment: false,
                warmup: 0,
                lr: 1e-4,
                ..TrainConfig::default()
            };
            let m = VlaModel::new(&base, 0, &ad).with_random_modulation(0.05, 0);
            (
                name.to_string(),
                Trainer::finetune(m, cfg, tc, &ad).unwrap(),
                Vec::new(),
            )
        })
        .collect();
    for round in 0..22 {
        for (_, t, times) in trainers.iter_mut() {
            let t0 = std::time::Instant::now();
            let parts = compute_loss(&t.model, &t.cfg, &t.train, &batch, &mut t.rng);
            let t1 = std::time::Instant::now();
            let grads = parts.total.backward();
            let t2 = std::time::Instant::now();
            let pen = descriptor_penalty(&t.train);
            let (m, _) = t.opt.step_with_l2(t.model.clone(), &grads, 1e-4, pen);
            t.model = m;
            let t3 = std::time::Instant::now();
            if round > 0 {
                let ms = |a: std::time::Instant, b: std::time::Instant| (b - a).as_secs_f64() * 1e3;
                times.push([ms(t0, t1), ms(t1, t2), ms(t2, t3)]);
            }
        }
    }
    let med = |mut v: Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    let lora = trainers[0].2.clone();
    for (name, _, times) in &trainers {
        let col = |k: usize| med(times.iter().map(|t| t[k]).collect());
        let diff = |k: usize| med(times.iter().zip(&lora).map(|(a, b)| a[k] - b[k]).collect());
        let tot = |t: &[f64; 3]| t[0] + t[1] + t[2];
        let dtot = med(times
            .iter()
            .zip(&lora)
            .map(|(a, b)| tot(a) - tot(b))
            .collect());
        println!(
            "{name:<22} fwd {:6.1} bwd {:6.1} opt {:5.1} | vs lora: fwd {:+5.1} bwd {:+5.1} opt {:+5.1} total {:+5.1}",
            col(0),
            col(1),
            col(2),
            diff(0),
            diff(1),
            diff(2),
            dtot
        );
    }
    // The optimizer alone, on one step's gradients (20 repeats, median).
    for (name, t, _) in trainers.iter_mut() {
        let parts = compute_loss(&t.model, &t.cfg, &t.train, &batch, &mut t.rng);
        let grads = parts.total.backward();
        let g = collect_grads(&t.model, &grads);
        let elems: usize = g.values().map(|v| v.dims()[0]).sum();
        let mut v = Vec::new();
        for _ in 0..20 {
            let t0 = std::time::Instant::now();
            let pen = descriptor_penalty(&t.train);
            let _ = t.opt.step_with_l2(t.model.clone(), &grads, 1e-4, pen);
            v.push(t0.elapsed().as_secs_f64() * 1e3);
        }
        println!(
            "{name:<22} optimizer alone {:.2} ms over {} tensors, {elems} elements",
            med(v),
            g.len()
        );
    }
}

/// Timing probe: 300 AdamW steps of PhaseLoRA (`small`, batch 32) on one step's gradients (for
/// `perf record`).
#[test]
#[ignore]
fn probe_optimizer_loop() {
    use phaselora_policy::train::loss::{compute_loss, descriptor_penalty};
    use phaselora_policy::train::{TrainConfig, Trainer};
    let (ad, base, batch) = small_batch("probe_opt");
    let mut cfg = base.clone();
    cfg.adapter = Some(AdapterSettings::new(AdapterKind::Phaselora, 8, 16));
    let tc = TrainConfig {
        batch_size: 32,
        augment: false,
        warmup: 0,
        ..TrainConfig::default()
    };
    let m = VlaModel::new(&base, 0, &ad).with_random_modulation(0.05, 0);
    let mut t = Trainer::finetune(m, cfg, tc, &ad).unwrap();
    let parts = compute_loss(&t.model, &t.cfg, &t.train, &batch, &mut t.rng);
    let grads = parts.total.backward();
    let t0 = std::time::Instant::now();
    for _ in 0..300 {
        let pen = descriptor_penalty(&t.train);
        let _ = t.opt.step_with_l2(t.model.clone(), &grads, 1e-4, pen);
    }
    println!(
        "optimizer {:.2} ms per step",
        t0.elapsed().as_secs_f64() * 1e3 / 300.0
    );
}

/// Timing probe: 40 training steps of the adapter named by `PROBE_ADAPTER` (default
/// `phaselora`; `small`, batch 32), for `perf record`.
#[test]
#[ignore]
fn probe_train_loop() {
    use phaselora_policy::train::{TrainConfig, Trainer};
    let (ad, base, batch) = small_batch("probe_loop");
    let name = std::env::var("PROBE_ADAPTER").unwrap_or_else(|_| "phaselora".into());
    let mut cfg = base.clone();
    cfg.adapter = Some(AdapterSettings::new(
        AdapterKind::parse(&name).unwrap(),
        8,
        16,
    ));
    let tc = TrainConfig {
        batch_size: 32,
        augment: false,
        warmup: 0,
        ..TrainConfig::default()
    };
    let m = VlaModel::new(&base, 0, &ad).with_random_modulation(0.05, 0);
    let mut t = Trainer::finetune(m, cfg, tc, &ad).unwrap();
    let t0 = std::time::Instant::now();
    for _ in 0..40 {
        t.step_on_batch(&batch).unwrap();
    }
    println!(
        "{name}: {:.1} ms per step",
        t0.elapsed().as_secs_f64() * 1e3 / 40.0
    );
}

/// Timing probe: the fused router's host pieces at the `small` training shapes (batch 32, 30
/// steps, 23 features, hidden 128, 10 % dropout), on the global pool and on one thread.
#[test]
#[ignore]
fn probe_router_pieces() {
    use phaselora_policy::kernels::gru_kernel::input::{self, InputDims, InputParams};
    use phaselora_policy::kernels::gru_kernel::{self, GruDims};
    let _ = phaselora_policy::util::threads::pin_global_pool();
    let (b, t, fd, h) = (32, 30, 23, 128);
    let mut rng = SeededRng::new(0);
    let mut v = |n: usize, s: f32| -> Vec<f32> { (0..n).map(|_| rng.normal() * s).collect() };
    let f = v(b * t * fd, 1.0);
    let p = v(fd * h, 0.2);
    let b_p = v(h, 0.1);
    let c = v(b * h, 0.5);
    let w_i = v(h * 3 * h, 0.09);
    let b_i = v(3 * h, 0.1);
    let w_h = v(h * 3 * h, 0.09);
    let b_h = v(3 * h, 0.1);
    let dh = v(b * h, 0.1);
    let mask: Vec<f32> = SeededRng::new(1).keep_mask(b * t * h, 0.9);
    let d = InputDims {
        batch: b,
        steps: t,
        features: fd,
        hidden: h,
    };
    let gd = GruDims {
        batch: b,
        steps: t,
        hidden: h,
    };
    let prm = InputParams {
        p: &p,
        b_p: &b_p,
        c: &c,
        w_i: &w_i,
        b_i: &b_i,
    };
    // Wall time on the global pool; CPU time of the calling thread on one thread (robust to
    // the other agents' load).
    let run = |label: &str, cpu: bool| {
        let now = || {
            if cpu {
                let mut ts = libc::timespec {
                    tv_sec: 0,
                    tv_nsec: 0,
                };
                // SAFETY: a valid out-pointer.
                unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
                ts.tv_sec as f64 * 1e3 + ts.tv_nsec as f64 * 1e-6
            } else {
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .unwrap()
                    .as_secs_f64()
                    * 1e3
            }
        };
        let mut tms = [
            [Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()],
            [Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()],
        ];
        for it in 0..82 {
            // Alternating: the factored input side (even) and the dense one (odd).
            input::set_dense_only(it % 2 == 1);
            let tm = &mut tms[it % 2];
            let t0 = now();
            let m = SeededRng::new(1).keep_mask(b * t * h, 0.9);
            let t1 = now();
            let (gx, itape) = input::forward(d, &f, &prm, Some(&m));
            let t2 = now();
            let (_, gtape) = gru_kernel::forward(gd, &gx, &w_h, &b_h, true);
            let t3 = now();
            let rec = gru_kernel::backward(gd, gtape.as_ref().unwrap(), &w_h, &dh);
            let t4 = now();
            let _ = input::backward(d, &f, &prm, Some(&mask), &itape, &rec.gx);
            let t5 = now();
            for (k, (a, z)) in [(t0, t1), (t1, t2), (t2, t3), (t3, t4), (t4, t5)]
                .into_iter()
                .enumerate()
            {
                tm[k].push(z - a);
            }
        }
        let med = |mut v: Vec<f64>| {
            v.sort_by(|a, b| a.total_cmp(b));
            v[v.len() / 2]
        };
        input::set_dense_only(false);
        for (tm, path) in tms.into_iter().zip(["factored", "dense"]) {
            let [a, b2, c2, d2, e] = tm.map(med);
            println!(
                "{label}, {path} input: mask {a:.2} input fwd {b2:.2} gru fwd {c2:.2} gru bwd {d2:.2} input bwd {e:.2} ms (total {:.2})",
                a + b2 + c2 + d2 + e
            );
        }
    };
    run("global pool, wall", false);
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run("one thread, CPU", true));
}

/// Numerics probe (ignored): 20 PhaseLoRA training steps (`small`, batch 32, seed 0) with the
/// router's GRU input side on its factored path (default) and on the dense path
/// (`kernels::gru_kernel::input::set_dense_only`), side by side: the loss of every step and the
/// largest relative difference of any trainable parameter at the end.
#[test]
#[ignore]
fn probe_factored_vs_dense_router_input_training() {
    use phaselora_policy::kernels::gru_kernel::input::set_dense_only;
    use phaselora_policy::train::{TrainConfig, Trainer};
    // (The pinned pool of `small_batch` changes no number: results are thread-count independent.)
    let (ad, base, batch) = small_batch("probe_numerics");
    let mut cfg = base.clone();
    cfg.adapter = Some(AdapterSettings::new(AdapterKind::Phaselora, 8, 16));
    let tc = TrainConfig {
        batch_size: 32,
        augment: false,
        warmup: 0,
        lr: 1e-3,
        ..TrainConfig::default()
    };
    let make = || {
        let m = VlaModel::new(&base, 0, &ad).with_random_modulation(0.05, 0);
        Trainer::finetune(m, cfg.clone(), tc.clone(), &ad).unwrap()
    };
    let (mut fa, mut de) = (make(), make());
    let mut worst_loss = 0.0f64;
    for step in 0..20 {
        set_dense_only(false);
        let a = fa.step_on_batch(&batch).unwrap().loss;
        set_dense_only(true);
        let b = de.step_on_batch(&batch).unwrap().loss;
        set_dense_only(false);
        let rel = ((a - b).abs() / b.abs().max(1e-12)) as f64;
        worst_loss = worst_loss.max(rel);
        println!("step {step}: loss factored {a:.7} dense {b:.7} (rel diff {rel:.2e})");
    }
    struct Values(Vec<Vec<f32>>);
    impl burn::module::ModuleVisitor for Values {
        fn visit_float<const D: usize>(&mut self, p: &burn::module::Param<Tensor<D>>) {
            self.0.push(host_vec(p.val()));
        }
    }
    let values = |m: &VlaModel| {
        let mut v = Values(Vec::new());
        burn::module::Module::visit(m, &mut v);
        v.0
    };
    let names = phaselora_policy::util::model_io::list_params(&fa.model);
    let (va, vb) = (values(&fa.model), values(&de.model));
    let mut worst = (0.0f32, String::new());
    for ((a, b), n) in va.iter().zip(&vb).zip(&names) {
        let scale = b.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-12);
        let d = a
            .iter()
            .zip(b)
            .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()))
            / scale;
        if d > worst.0 {
            worst = (d, n.path.clone());
        }
    }
    println!(
        "worst loss rel diff {worst_loss:.2e}; worst parameter rel diff {:.2e} ({})",
        worst.0, worst.1
    );
}
