//! Where the time of a training step and an inference chunk goes (development aid, not a
//! benchmark: use `bench_policy` for reported numbers).
//!
//! `cargo run --release -p phaselora-policy --example profile_step -- lora phaselora` prints the
//! forward / backward / optimizer split of a batch-32 step per adapter; without arguments it
//! times the fused GRU kernel, the router, and the pieces of a PhaseLoRA inference chunk.
//! Other modes: `kernels` (the host kernels, ten times), `mask` (the dropout keep-mask) and
//! `steps:<adapter>[:<count>]` (three or `count` plain steps, for `valgrind --tool=callgrind
//! --toggle-collect='*step_on_batch*'`).
use burn::tensor::{Device, Tensor};
use phaselora_policy::adapters::{AdapterCtx, AdapterKind, AdapterSettings};
use phaselora_policy::dataset::tokenizer::Tokenizer;
use phaselora_policy::dataset::{self, EpisodeDataset, TrainingSet};
use phaselora_policy::model::descriptors::descriptors;
use phaselora_policy::model::{PolicyConfig, VlaModel};
use phaselora_policy::router::weak_targets::WeakTargetConfig;
use phaselora_policy::train::{TrainConfig, Trainer, compute_loss};
use std::time::Instant;

fn med(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// A synthetic dataset in a temp folder, its training set and the `small` config fitted to it.
fn synth_setup(
    name: &str,
    episodes: usize,
    steps: usize,
) -> anyhow::Result<(std::path::PathBuf, TrainingSet, PolicyConfig)> {
    let tmp = std::env::temp_dir().join(format!("{name}_{}", std::process::id()));
    let cfg_s = dataset::SynthConfig {
        episodes,
        steps,
        image_size: 32,
        ..Default::default()
    };
    dataset::generate(&tmp, &cfg_s)?;
    let ds = EpisodeDataset::open(&tmp)?;
    let tok = Tokenizer::for_dataset(&ds);
    let norm = TrainingSet::compute_stats(&ds)?;
    let set = TrainingSet::new(ds, norm, tok.clone(), &WeakTargetConfig::default())?;
    let mut cfg = PolicyConfig::preset("small", cfg_s.cameras.clone(), 3, tok.vocab_size())?;
    cfg.max_text_len = tok.max_len;
    Ok((tmp, set, cfg))
}

fn main() -> anyhow::Result<()> {
    phaselora_policy::util::threads::pin_global_pool();
    let (tmp, set, base) = synth_setup("profile_step", 4, 40)?;
    let ad = Device::flex().autodiff();
    let idx: Vec<(usize, usize)> = (0..32)
        .map(|i| set.index[(i * 7) % set.index.len()])
        .collect();
    let batch = set.batch(&base, &idx, None, &ad)?;
    let names: Vec<String> = std::env::args().skip(1).collect();
    if names.first().map(String::as_str) == Some("mask") {
        let mut rng = phaselora_policy::util::rng::SeededRng::new(3);
        let mut v = vec![];
        for _ in 0..50 {
            let t = Instant::now();
            let m = rng.keep_mask(32 * 30 * 128, 0.9);
            let tm = burn::tensor::Tensor::<3>::from_data(
                burn::tensor::TensorData::new(m, [32, 30, 128]),
                &ad,
            );
            std::hint::black_box(tm);
            v.push(t.elapsed().as_secs_f64() * 1e3);
        }
        println!("dropout mask 32x30x128: {:.3} ms", med(v));
        return Ok(());
    }
    if names.first().map(String::as_str) == Some("kernels") {
        for _ in 0..10 {
            kernel_timing();
        }
        return Ok(());
    }
    if names.is_empty() {
        kernel_timing();
        router_timing();
        infer_timing()?;
    }
    if let Some(spec) = names.first().and_then(|n| n.strip_prefix("steps:")) {
        // `steps:<adapter>[:<count>]` (default 3 steps).
        let (kind, count) = match spec.split_once(':') {
            Some((k, n)) => (k, n.parse::<usize>().expect("step count")),
            None => (spec, 3),
        };
        // A few plain training steps (for `valgrind --tool=callgrind
        // --toggle-collect='*step_on_batch*'`: instruction counts per function, immune to the
        // timing noise of a shared machine).
        let kind = AdapterKind::parse(kind).expect("adapter name");
        let mut cfg = base.clone();
        cfg.adapter = Some(AdapterSettings::new(kind, 8, 16));
        let tc = TrainConfig {
            batch_size: 32,
            augment: false,
            warmup: 0,
            lr: 1e-4,
            ..TrainConfig::default()
        };
        // Non-zero adaRMS gates (as bench_policy): gradients reach every expert adapter.
        let model = VlaModel::new(&base, 0, &ad).with_random_modulation(0.05, 0);
        let mut tr = Trainer::finetune(model, cfg, tc, &ad)?;
        for _ in 0..count {
            tr.step_on_batch(&batch)?;
        }
        let _ = std::fs::remove_dir_all(&tmp);
        return Ok(());
    }
    for name in &names {
        let (name_k, noreg) = match name.strip_suffix("_noreg") {
            Some(n) => (n.to_string(), true),
            None => (name.clone(), false),
        };
        let kind = AdapterKind::parse(&name_k).unwrap();
        let mut cfg = base.clone();
        cfg.adapter = Some(AdapterSettings::new(kind, 8, 16));
        let mut tc = TrainConfig {
            batch_size: 32,
            augment: false,
            warmup: 0,
            lr: 1e-4,
            ..TrainConfig::default()
        };
        if noreg {
            tc.reg_weight = 0.0;
        }
        let mut tr = Trainer::finetune(VlaModel::new(&base, 0, &ad), cfg.clone(), tc.clone(), &ad)?;
        let (mut f, mut b, mut o, mut r, mut rb) = (vec![], vec![], vec![], vec![], vec![]);
        for run in 0..8 {
            let t = Instant::now();
            let parts = compute_loss(&tr.model, &tr.cfg, &tr.train, &batch, &mut tr.rng);
            let _ = phaselora_policy::util::model_io::host_vec(parts.total.clone());
            let t1 = t.elapsed().as_secs_f64() * 1e3;
            let t = Instant::now();
            let grads = parts.total.backward();
            let t2 = t.elapsed().as_secs_f64() * 1e3;
            let t = Instant::now();
            let m = tr.model.clone();
            let (m, _) = tr.opt.step(m, &grads, 1e-4);
            tr.model = m;
            let t3 = t.elapsed().as_secs_f64() * 1e3;
            // router alone
            let t = Instant::now();
            let mut ctx = AdapterCtx::plain(false);
            let cache = tr.model.encode_prefix(&batch.input, &mut ctx);
            let t_enc = t.elapsed().as_secs_f64() * 1e3;
            let t = Instant::now();
            let d = descriptors(
                &tr.model,
                &tr.cfg,
                &cache.embeddings,
                &batch.input,
                &mut tr.rng,
                true,
            );
            let (t4, t5) = if let Some((d, true)) = d {
                let s = d.p.clone().sum() + d.e.clone().sum();
                let _ = phaselora_policy::util::model_io::host_vec(s.clone());
                let t4 = t.elapsed().as_secs_f64() * 1e3;
                let t = Instant::now();
                let _g = s.backward();
                (t4, t.elapsed().as_secs_f64() * 1e3)
            } else {
                (0.0, 0.0)
            };
            let _ = t_enc;
            if run > 0 {
                f.push(t1);
                b.push(t2);
                o.push(t3);
                r.push(t4);
                rb.push(t5);
            }
        }
        println!(
            "{name:<20} fwd {:7.1}  bwd {:7.1}  opt {:7.1}  | router fwd {:6.1} router(+enc) bwd {:6.1}",
            med(f),
            med(b),
            med(o),
            med(r),
            med(rb)
        );
    }
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(())
}

#[allow(dead_code)]
pub fn kernel_timing() {
    use phaselora_policy::kernels::gru_kernel::{self, GruDims};
    let d = GruDims {
        batch: 32,
        steps: 30,
        hidden: 128,
    };
    let gx: Vec<f32> = (0..32 * 30 * 384)
        .map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5)
        .collect();
    let w: Vec<f32> = (0..128 * 384)
        .map(|i| ((i * 104729) % 1000) as f32 / 10000.0 - 0.05)
        .collect();
    let b = vec![0.01f32; 384];
    let dh = vec![0.1f32; 32 * 128];
    let (mut f, mut bw) = (vec![], vec![]);
    for _ in 0..20 {
        let t = Instant::now();
        let (_, tape) = gru_kernel::forward(d, &gx, &w, &b, true);
        f.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let _ = gru_kernel::backward(d, &tape.unwrap(), &w, &dh);
        bw.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!("kernel fwd {:.2} ms bwd {:.2} ms", med(f), med(bw));
    use phaselora_policy::kernels::gru_kernel::input::{self, InputDims, InputParams};
    let id = InputDims {
        batch: 32,
        steps: 30,
        features: 23,
        hidden: 128,
    };
    let f: Vec<f32> = (0..960 * 23)
        .map(|i| ((i * 31) % 100) as f32 / 100.0)
        .collect();
    let pm: Vec<f32> = (0..23 * 128)
        .map(|i| ((i * 17) % 100) as f32 / 1000.0)
        .collect();
    let bp = vec![0.01f32; 128];
    let c = vec![0.1f32; 32 * 128];
    let mask: Vec<f32> = (0..960 * 128)
        .map(|i| if (i * 7919) % 10 == 0 { 0.0 } else { 1.0 / 0.9 })
        .collect();
    let prm = InputParams {
        p: &pm,
        b_p: &bp,
        c: &c,
        w_i: &w,
        b_i: &b,
    };
    let (mut p, mut pb) = (vec![], vec![]);
    for _ in 0..20 {
        let t = Instant::now();
        let (g, tape) = input::forward(id, &f, &prm, Some(&mask));
        p.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let _ = input::backward(id, &f, &prm, Some(&mask), &tape, &g);
        pb.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "input side (projection, dropout, W_i) fwd {:.2} ms bwd {:.2} ms",
        med(p),
        med(pb)
    );
}

#[allow(dead_code)]
pub fn router_timing() {
    use phaselora_policy::router::Router;
    use phaselora_policy::util::model_io::host_vec;
    use phaselora_policy::util::rng::SeededRng;
    let dev = Device::flex().autodiff();
    let mut rng = SeededRng::new(0);
    let router = Router::new(128, None, 128, &mut rng, &dev);
    let pool = rng.normal_tensor([32, 128], 1.0, &dev);
    let feats = rng.normal_tensor([32, 30, 23], 1.0, &dev);
    let keep: Vec<f32> = (0..32 * 30 * 128)
        .map(|_| if rng.uniform() < 0.9 { 1.0 / 0.9 } else { 0.0 })
        .collect();
    let mask = Tensor::<3>::from_data(burn::tensor::TensorData::new(keep, [32, 30, 128]), &dev);
    let (mut a, mut b, mut c, mut d) = (vec![], vec![], vec![], vec![]);
    for _ in 0..15 {
        for (fused, fw, bw) in [(true, &mut a, &mut b), (false, &mut c, &mut d)] {
            let t = Instant::now();
            let args = (pool.clone(), None, feats.clone(), Some(mask.clone()));
            let out = if fused {
                router.forward(args.0, args.1, args.2, args.3)
            } else {
                router.forward_composed(args.0, args.1, args.2, args.3)
            };
            let _ = host_vec(out.p.clone());
            fw.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            let _g = (out.p + out.e).sum().backward();
            bw.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    println!(
        "router with dropout: fused fwd {:.2} bwd {:.2} ms | composed fwd {:.2} bwd {:.2} ms",
        med(a),
        med(b),
        med(c),
        med(d)
    );
}

#[allow(dead_code)]
pub fn infer_timing() -> anyhow::Result<()> {
    use phaselora_policy::adapters::Route;
    use phaselora_policy::util::model_io::host_vec;
    use phaselora_policy::util::rng::SeededRng;
    let (tmp, set, mut cfg) = synth_setup("profile_inf", 2, 20)?;
    cfg.adapter = Some(AdapterSettings::new(AdapterKind::Phaselora, 8, 16));
    let dev = Device::flex();
    let model = phaselora_policy::inference::merge::merge_static(
        VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev),
    );
    let batch = set.batch(&cfg, &[(0, 3)], None, &dev)?;
    let mut rng = SeededRng::new(0);
    let (mut a, mut b, mut c, mut d, mut e, mut f, mut g) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    let merger =
        phaselora_policy::inference::merge::RouteMerger::new(&model).expect("phaselora layers");
    let host_router = phaselora_policy::inference::host_router::HostRouter::new(
        model.router.as_ref().expect("router"),
    );
    let history = vec![[0.1f32; 7]; 30];
    let probe = |m: &VlaModel| {
        host_vec(
            m.expert_layers[3]
                .proj
                .down
                .weight
                .val()
                .slice([0..1, 0..1])
                .reshape([1]),
        )
    };
    for _ in 0..30 {
        let t = Instant::now();
        let emb = model.embed_prefix(&batch.input);
        let mut ctx = AdapterCtx::plain(true);
        let cache = model.encode_embedded(emb.clone(), &batch.input, &mut ctx);
        let _ = host_vec(
            cache.kv[3]
                .0
                .clone()
                .slice([0..1, 0..1, 0..1, 0..1])
                .reshape([1]),
        );
        a.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let (dd, _) = descriptors(&model, &cfg, &emb, &batch.input, &mut rng, false).unwrap();
        let _ = host_vec(dd.p.clone());
        b.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let pool = phaselora_policy::inference::host_router::prefix_summary(
            &host_vec(emb.clone()),
            &host_vec(batch.input.prefix_valid.clone()),
        );
        let _ = host_router.descriptors(
            &pool,
            &[],
            &phaselora_policy::router::history_features(&history),
        );
        e.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let route = Route::new(AdapterKind::Phaselora, dd.p, dd.e, false);
        let m = phaselora_policy::inference::merge::merge_route(&model, &route);
        let _ = probe(&m);
        c.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let hm = merger.merge(&model, [0.3, 0.6, 0.18]);
        let _ = probe(&hm);
        g.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let (hm, cache2) = std::thread::scope(|sc| {
            let job = sc.spawn(|| {
                let (p, e) = host_router.descriptors(
                    &pool,
                    &[],
                    &phaselora_policy::router::history_features(&history),
                );
                merger.merged_weights([p, e, p * e])
            });
            let mut ctx = AdapterCtx::plain(true);
            let c2 = model.encode_embedded(emb.clone(), &batch.input, &mut ctx);
            let _ = host_vec(
                c2.kv[3]
                    .0
                    .clone()
                    .slice([0..1, 0..1, 0..1, 0..1])
                    .reshape([1]),
            );
            (merger.install(&model, job.join().unwrap()), c2)
        });
        let _ = (probe(&hm), cache2);
        f.push(t.elapsed().as_secs_f64() * 1e3);
        let t = Instant::now();
        let mut ctx = AdapterCtx::plain(true);
        let _ = host_vec(m.sample(
            &cache,
            rng.normal_tensor([1, 10, 7], 1.0, &dev),
            10,
            &mut ctx,
        ));
        d.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let feats = phaselora_policy::router::history_features(&history);
    let pool = vec![0.1f32; 128];
    let mut warm = vec![];
    for _ in 0..100 {
        let t = Instant::now();
        let _ = host_router.descriptors(&pool, &[], &feats);
        warm.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let gx = vec![0.01f32; 30 * 384];
    let wh = vec![0.01f32; 128 * 384];
    let bh = vec![0.0f32; 384];
    let mut rec = vec![];
    for _ in 0..100 {
        let t = Instant::now();
        let _ = phaselora_policy::kernels::gru_kernel::forward(
            phaselora_policy::kernels::gru_kernel::GruDims {
                batch: 1,
                steps: 30,
                hidden: 128,
            },
            &gx,
            &wh,
            &bh,
            false,
        );
        rec.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "host router warm {:.3} ms, its recurrence {:.3} ms",
        med(warm),
        med(rec)
    );
    println!(
        "prefix {:.3} | router: tensor {:.3} host {:.3} | merge: tensor {:.3} host {:.3} | prefix || router+merge on a scoped thread {:.3} | sample {:.3} ms",
        med(a),
        med(b),
        med(e),
        med(c),
        med(g),
        med(f),
        med(d),
    );
    let _ = std::fs::remove_dir_all(&tmp);
    Ok(())
}
