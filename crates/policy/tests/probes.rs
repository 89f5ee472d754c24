//! Timing probes (not behaviour tests, all `#[ignore]`): where the time of the router, the
//! flex backend's primitive ops and PhaseLoRA inference goes. Run with
//! `cargo test --release -p phaselora-policy --test probes -- --ignored --nocapture`.

mod common;
use burn::tensor::{Device, Tensor};
use common::*;
use phaselora_policy::adapters::{AdapterKind, AdapterSettings};
use phaselora_policy::model::{PolicyConfig, VlaModel};
use phaselora_policy::train::optim::collect_grads;
use phaselora_policy::util::model_io::host_vec;
use phaselora_policy::util::rng::SeededRng;

/// Timing probe (not a test of behaviour): router forward+backward at batch 32, `small` preset.
/// Run with `cargo test --release -p phaselora-policy --test policy -- --ignored --nocapture`.
#[test]
#[ignore]
fn probe_router_cost() {
    use phaselora_policy::router::Router;
    let dev = Device::flex().autodiff();
    let mut rng = SeededRng::new(0);
    let router = Router::new(128, None, 128, &mut rng, &dev);
    let pool = rng.normal_tensor([32, 128], 1.0, &dev);
    let feats = rng.normal_tensor([32, 30, 23], 1.0, &dev);
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let out = router.forward(pool.clone(), None, feats.clone(), None);
        let fwd = t.elapsed();
        let g = (out.p + out.e).sum().backward();
        let _ = collect_grads(&router, &g);
        println!("router fwd {:?}, fwd+bwd {:?}", fwd, t.elapsed());
    }
}

/// Timing probe: primitive op costs on the flex backend.
#[test]
#[ignore]
fn probe_op_costs() {
    for ad in [false, true] {
        let dev = if ad {
            Device::flex().autodiff()
        } else {
            Device::flex()
        };
        let mut rng = SeededRng::new(0);
        let h = rng.normal_tensor([32, 128], 1.0, &dev);
        let w = rng.normal_tensor([128, 384], 1.0, &dev);
        let x = rng.normal_tensor([32, 384], 1.0, &dev);
        let time = |name: &str, f: &dyn Fn() -> Tensor<2>| {
            let _ = host_vec(f());
            let t = std::time::Instant::now();
            let mut last = None;
            for _ in 0..100 {
                last = Some(f());
            }
            let _ = host_vec(last.unwrap());
            println!("autodiff={ad} {name}: {:?} per op", t.elapsed() / 100);
        };
        time("matmul 32x128x384", &|| h.clone().matmul(w.clone()));
        time("add 32x384", &|| x.clone() + x.clone());
        time("slice 32x128 of 32x384", &|| {
            x.clone().slice([0..32, 0..128])
        });
        time("sigmoid 32x384", &|| {
            burn::tensor::activation::sigmoid(x.clone())
        });
        time("tanh 32x384", &|| x.clone().tanh());
        time("exp 32x384", &|| x.clone().exp());
        time("recip(1+exp(-x)) 32x384", &|| {
            x.clone().neg().exp().add_scalar(1.0).recip()
        });
        time("0.5+0.5tanh(x/2) 32x384", &|| {
            x.clone()
                .mul_scalar(0.5)
                .tanh()
                .mul_scalar(0.5)
                .add_scalar(0.5)
        });
    }
}

/// Timing probe: one GRU step's pieces at batch 32, hidden 128 (no autodiff).
#[test]
#[ignore]
fn probe_gru_step() {
    use phaselora_policy::model::layers::{sigmoid_fast, tanh_fast};
    let dev = Device::flex();
    let mut rng = SeededRng::new(0);
    let gru = phaselora_policy::router::Gru::new(128, 128, &mut rng, &dev);
    let x = rng.normal_tensor([32, 30, 128], 1.0, &dev);
    let gx = gru.input.forward(x.clone());
    let h = rng.normal_tensor([32, 128], 1.0, &dev);
    let t = std::time::Instant::now();
    for _ in 0..30 {
        let _ = host_vec(gru.hidden.forward(h.clone()));
    }
    println!("hidden linear x30: {:?}", t.elapsed());
    let t = std::time::Instant::now();
    let parts = gx.clone().chunk(30, 1);
    let v: Vec<_> = parts.into_iter().map(|p| p.reshape([32, 384])).collect();
    let _ = host_vec(v[29].clone());
    println!("chunk+reshape: {:?}", t.elapsed());
    let g = v[3].clone();
    let t = std::time::Instant::now();
    for _ in 0..30 {
        let rz = sigmoid_fast(g.clone().slice([0..32, 0..256]) + g.clone().slice([0..32, 0..256]));
        let _ = host_vec(rz);
    }
    println!("rz x30: {:?}", t.elapsed());
    let t = std::time::Instant::now();
    for _ in 0..30 {
        let n = tanh_fast(g.clone().slice([0..32, 256..384]));
        let _ = host_vec(n);
    }
    println!("n x30: {:?}", t.elapsed());
    let t = std::time::Instant::now();
    let _ = host_vec(gru.last_state(x));
    println!("last_state: {:?}", t.elapsed());
}

/// Timing probe: where the PhaseLoRA inference overhead goes (`small`, batch 1).
#[test]
#[ignore]
fn probe_inference_overhead() {
    use phaselora_policy::adapters::{AdapterCtx, Route};
    let dev = Device::flex();
    let (_d, set) = synth("probe_inf", 2, 10);
    let small = PolicyConfig::preset(
        "small",
        vec!["base".into(), "wrist".into()],
        3,
        set.tokenizer.vocab_size(),
    )
    .unwrap();
    let mut cfg = small.clone();
    cfg.max_text_len = set.tokenizer.max_len;
    cfg.adapter = Some(AdapterSettings::new(AdapterKind::Phaselora, 8, 16));
    let model = phaselora_policy::inference::merge::merge_static(
        VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev),
    );
    let batch = set.batch(&cfg, &[(0, 3)], None, &dev).unwrap();
    let mut ctx = AdapterCtx::plain(true);
    let cache = model.encode_prefix(&batch.input, &mut ctx);
    let mut rng = SeededRng::new(0);
    for _ in 0..3 {
        let t = std::time::Instant::now();
        let (d, _) = phaselora_policy::model::descriptors::descriptors(
            &model,
            &cfg,
            &cache.embeddings,
            &batch.input,
            &mut rng,
            false,
        )
        .unwrap();
        let _ = host_vec(d.p.clone());
        let t_router = t.elapsed();
        let t = std::time::Instant::now();
        let route = Route::new(AdapterKind::Phaselora, d.p, d.e, false);
        let m = phaselora_policy::inference::merge::merge_route(&model, &route);
        let _ = host_vec(m.expert_layers[3].proj.down.weight.val());
        let t_merge = t.elapsed();
        let t = std::time::Instant::now();
        let mut ctx = AdapterCtx::plain(true);
        let _ = host_vec(m.sample(
            &cache,
            rng.normal_tensor([1, 10, 7], 1.0, &dev),
            10,
            &mut ctx,
        ));
        let t_sample = t.elapsed();
        let t = std::time::Instant::now();
        let mut ctx = AdapterCtx::plain(true);
        let _ = host_vec(model.encode_prefix(&batch.input, &mut ctx).kv[0].0.clone());
        println!(
            "router {t_router:?} merge {t_merge:?} sample {t_sample:?} prefix {:?}",
            t.elapsed()
        );
    }
}
