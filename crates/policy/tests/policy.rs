//! Dataset, parameter-count, merging and closed-loop inference tests on the `tiny` preset and
//! synthetic data (training tests are in `training.rs`).

use burn::module::Module;
use burn::tensor::{Device, Tensor};
use phaselora_policy::adapters::{Adapter, AdapterKind, AdapterSettings};
use phaselora_policy::checkpoint;
use phaselora_policy::dataset::{
    self, EpisodeDataset, EpisodeMeta, EpisodeWriter, Observation, RgbImage, StepRecord,
};
use phaselora_policy::inference::policy::Policy;
use phaselora_policy::model::{PolicyConfig, VlaModel};
use phaselora_policy::util::model_io::{
    MapAction, ParamFn, PathMapper, count_params, host_vec, is_adapter_path, list_params,
};
use phaselora_policy::util::rng::SeededRng;

mod common;
use common::*;

#[test]
fn dataset_roundtrip_crash_safety_and_validation() {
    let dir = tmpdir("dataset");
    let meta = EpisodeMeta {
        instruction: "pick it".into(),
        task_id: "t0".into(),
        suite: "s".into(),
    };
    let img = |v: u8| RgbImage {
        width: 4,
        height: 3,
        data: vec![v; 36],
    };
    let mut w = EpisodeWriter::create(&dir, meta.clone()).unwrap();
    for t in 0..5 {
        w.push_step(StepRecord {
            images: vec![("base".into(), img(t)), ("wrist".into(), img(100 + t))],
            state: vec![t as f32, 1.0],
            action: [t as f32; 7],
            gripper: -1.0,
        })
        .unwrap();
    }
    // A second writer that is dropped mid-episode leaves nothing behind.
    let mut w2 = EpisodeWriter::create(&dir, meta.clone()).unwrap();
    w2.push_step(StepRecord {
        images: vec![("base".into(), img(9))],
        state: vec![0.0, 0.0],
        action: [0.0; 7],
        gripper: 0.0,
    })
    .unwrap();
    drop(w2);
    // Inconsistent steps are rejected with a clear error.
    assert!(
        w.push_step(StepRecord {
            images: vec![],
            state: vec![0.0, 0.0],
            action: [0.0; 7],
            gripper: 0.0
        })
        .is_err()
    );
    let ep = w.finish(true).unwrap();
    assert!(ep.ends_with("ep_000000"));
    let ds = EpisodeDataset::open(&dir).unwrap();
    assert_eq!(ds.episodes.len(), 1);
    assert!(ds.ignored_temp.is_empty());
    let s = ds.read_step(0, 3).unwrap();
    assert_eq!(s.state, vec![3.0, 1.0]);
    assert_eq!(s.images[1].1.data, vec![103; 36]);
    assert_eq!(ds.episodes[0].header.meta, meta);
    let r = dataset::validate(&dir).unwrap();
    assert!(r.problems.is_empty() && r.steps == 5 && r.successes == 1);
    // Truncation is detected and names the file.
    let bin = ep.join("steps.bin");
    let bytes = std::fs::read(&bin).unwrap();
    std::fs::write(&bin, &bytes[..bytes.len() - 3]).unwrap();
    let err = EpisodeDataset::open(&dir).unwrap_err().to_string();
    assert!(
        err.contains("steps.bin") && err.contains("truncated"),
        "{err}"
    );
}

#[test]
fn parameter_counts_follow_the_formulas_and_highrank_matches() {
    let (_d, set) = synth("params", 2, 10);
    let base = tiny(&set);
    let dev = Device::flex();
    let total_trainable = |kind: AdapterKind| {
        let cfg = with_adapter(&base, kind);
        let m = VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev);
        (count_params(&m, is_adapter_path).1, m)
    };
    let (pl_total, pl) = total_trainable(AdapterKind::Phaselora);
    let (_, lo) = total_trainable(AdapterKind::Lora);
    let r = 4;
    for (l_pl, l_lo) in pl.expert_layers.iter().zip(&lo.expert_layers) {
        for (a, b) in l_pl.proj.all().into_iter().zip(l_lo.proj.all()) {
            let [d_in, d_out] = a.dims();
            let n = |m: &phaselora_policy::adapters::AdaptedLinear| {
                list_params(m)
                    .iter()
                    .filter(|p| is_adapter_path(&format!(".{}", p.path)))
                    .map(|p| p.shape.iter().product::<usize>())
                    .sum::<usize>()
            };
            assert!(matches!(a.adapter, Some(Adapter::PhaseLora(_))));
            assert_eq!(
                n(a),
                r * d_in + 4 * r * d_out,
                "PhaseLoRA layer {d_in}x{d_out}"
            );
            assert_eq!(n(b), r * (d_in + d_out), "LoRA layer {d_in}x{d_out}");
        }
    }
    // Matching within 1 % at the `small` preset (tiny's rank steps are too coarse for 1 %).
    let _ = pl_total;
    let small = PolicyConfig::preset(
        "small",
        vec!["base".into(), "wrist".into()],
        3,
        set.tokenizer.vocab_size(),
    )
    .unwrap();
    let count_small = |kind: AdapterKind| {
        let mut cfg = small.clone();
        cfg.adapter = Some(AdapterSettings::new(kind, 8, 16));
        count_params(
            &VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev),
            is_adapter_path,
        )
        .1 as f64
    };
    let target = count_small(AdapterKind::Phaselora);
    for kind in [
        AdapterKind::HighrankLora,
        AdapterKind::Dora,
        AdapterKind::LoraMoe,
        AdapterKind::LoraSp,
    ] {
        let rel = (count_small(kind) - target).abs() / target;
        assert!(
            rel <= 0.01,
            "{kind} trainable differs from phaselora by {:.2}%",
            rel * 100.0
        );
    }
    let rows = phaselora_policy::analysis::params::table(
        &base,
        &AdapterSettings::new(AdapterKind::Phaselora, 2, 4),
        &dev,
    );
    assert_eq!(rows.len(), AdapterKind::ALL.len());
    assert!(
        rows.iter()
            .all(|r| r.trainable > 0 && r.trainable < r.total)
    );
    // Table 1's % is over the backbone (the frozen pretrained model), which is the same for
    // every method.
    let backbone = count_params(&VlaModel::new(&base, 0, &dev), |_| false).0;
    for r in &rows {
        assert_eq!(r.backbone, backbone, "{}", r.method);
        let want = 100.0 * r.trainable as f64 / backbone as f64;
        assert!((r.percent_backbone - want).abs() < 1e-9 && r.percent_backbone > r.percent);
    }
}

#[test]
fn route_merge_equals_the_unmerged_forward() {
    use phaselora_policy::adapters::{AdapterCtx, Route};
    let (_d, set) = synth("merge", 2, 10);
    let dev = Device::flex();
    for kind in [
        AdapterKind::Phaselora,
        AdapterKind::ScalarGate,
        AdapterKind::POnly,
    ] {
        let cfg = with_adapter(&tiny(&set), kind);
        let model = VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev);
        let model = model.map(&mut PathMapper::new(Randomise(SeededRng::new(8))));
        let model = model.map(&mut PathMapper::new(RandomGate(SeededRng::new(9))));
        let p = Tensor::<1>::from_floats([0.3], &dev);
        let e = Tensor::<1>::from_floats([0.8], &dev);
        let route = Route::new(kind, p, e, false);
        let b = phaselora_policy::inference::merge::merge_route(&model, &route);
        // The host-side merger used by `Policy` gives the same weights up to rounding.
        if let Some(mg) = phaselora_policy::inference::merge::RouteMerger::new(&model) {
            let h = mg.merge(&model, kind.route_coefficients(0.3, 0.8, false));
            for (lb, lh) in b.expert_layers.iter().zip(&h.expert_layers) {
                for (pb, ph) in lb.proj.all().iter().zip(lh.proj.all()) {
                    let (wb, wh) = (host_vec(pb.weight.val()), host_vec(ph.weight.val()));
                    let d = wb
                        .iter()
                        .zip(&wh)
                        .map(|(x, y)| (x - y).abs())
                        .fold(0.0f32, f32::max);
                    assert!(d < 1e-5, "{kind}: host merge differs by {d}");
                }
            }
        } else {
            assert_eq!(kind, AdapterKind::ScalarGate, "no host merger for {kind}");
        }
        assert!(
            b.expert_layers
                .iter()
                .all(|l| l.proj.all().iter().all(|p| p.adapter.is_none()))
        );
        // The merged model's velocity equals the unmerged one's.
        let batch = set.batch(&cfg, &[(0, 2)], None, &dev).unwrap();
        let mut ctx = AdapterCtx::plain(true);
        let cache = model.encode_prefix(&batch.input, &mut ctx);
        let x = SeededRng::new(1).normal_tensor([1, cfg.horizon, 7], 1.0, &dev);
        let tau = Tensor::<1>::from_floats([0.4], &dev);
        ctx.route = Some(route.clone());
        let v0 = host_vec(model.velocity(&cache, x.clone(), tau.clone(), &mut ctx));
        let v1 = host_vec(b.velocity(&cache, x, tau, &mut AdapterCtx::plain(true)));
        let diff = v0
            .iter()
            .zip(&v1)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(diff < 1e-4, "{kind}: merged forward differs by {diff}");
        assert!(v0.iter().any(|v| v.abs() > 1e-3), "non-trivial output");
    }
}

#[test]
fn static_merge_equals_the_unmerged_forward() {
    use phaselora_policy::adapters::AdapterCtx;
    let (_d, set) = synth("smerge", 2, 10);
    let dev = Device::flex();
    for kind in [AdapterKind::Lora, AdapterKind::Dora] {
        let cfg = with_adapter(&tiny(&set), kind);
        let model = VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev);
        let model = model.map(&mut PathMapper::new(Randomise(SeededRng::new(8))));
        let merged = phaselora_policy::inference::merge::merge_static(model.clone());
        let batch = set.batch(&cfg, &[(1, 4)], None, &dev).unwrap();
        let x = SeededRng::new(1).normal_tensor([1, cfg.horizon, 7], 1.0, &dev);
        let tau = Tensor::<1>::from_floats([0.7], &dev);
        let run = |m: &VlaModel| {
            let mut ctx = AdapterCtx::plain(true);
            let cache = m.encode_prefix(&batch.input, &mut ctx);
            host_vec(m.velocity(&cache, x.clone(), tau.clone(), &mut ctx))
        };
        let (v0, v1) = (run(&model), run(&merged));
        let diff = v0
            .iter()
            .zip(&v1)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max);
        assert!(
            diff < 1e-4,
            "{kind}: statically merged forward differs by {diff}"
        );
    }
}

struct RandomGate(SeededRng);
impl ParamFn for RandomGate {
    fn call<const D: usize>(&mut self, path: &str, value: Tensor<D>, rg: bool) -> MapAction<D> {
        if path.contains("gate_coef") {
            let dims = value.dims();
            let n: usize = dims.iter().product();
            MapAction::Replace(
                self.0
                    .normal_tensor([n], 0.5, &value.device())
                    .reshape(dims),
                rg,
            )
        } else {
            MapAction::Keep
        }
    }
}

#[test]
fn closed_loop_inference_uses_and_resets_the_online_history() {
    let (_d, set) = synth("infer", 2, 10);
    let dev = Device::flex();
    let cfg = with_adapter(&tiny(&set), AdapterKind::Phaselora);
    let model = VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev);
    let mut policy = Policy::from_parts(
        cfg.clone(),
        model,
        set.norm.clone(),
        set.tokenizer.clone(),
        &dev,
    );
    let s = set.dataset.read_step(0, 0).unwrap();
    let obs = Observation {
        images: s.images,
        state: s.state,
        instruction: "move to the red square".into(),
    };
    policy.reset(1);
    let c1 = policy.infer(&obs).unwrap();
    assert_eq!(c1.actions.len(), cfg.horizon);
    assert!(c1.p_hat.is_some() && c1.e_hat.is_some());
    let w = policy.history.window();
    assert_eq!(w.len(), 30);
    assert!(w[..25].iter().all(|a| *a == [0.0; 7]) && w[25..].iter().any(|a| *a != [0.0; 7]));
    let c2 = policy.infer(&obs).unwrap();
    assert_ne!(c1.p_hat, c2.p_hat, "the router must see the pushed history");
    policy.reset(1);
    assert_eq!(
        policy.infer(&obs).unwrap(),
        c1,
        "reset + same seed reproduces the first chunk"
    );
    // Missing cameras are masked, wrong state lengths are rejected.
    let bad = Observation {
        images: vec![],
        state: vec![0.0],
        instruction: String::new(),
    };
    assert!(policy.infer(&bad).is_err());
    let _ = checkpoint::CHECKPOINT_VERSION;
}

#[test]
fn policy_host_fast_path_matches_the_tensor_path() {
    // `Policy` runs the router and the per-chunk merge on the host (on a second thread). The
    // descriptors and the chunk must equal the tensor path: router on tensors, `merge_route`,
    // the same noise.
    use phaselora_policy::adapters::{AdapterCtx, Route};
    let (_d, set) = synth("fastpath", 2, 10);
    let dev = Device::flex();
    for kind in [AdapterKind::Phaselora, AdapterKind::NoPe] {
        let cfg = with_adapter(&tiny(&set), kind);
        let model = VlaModel::new(&cfg, 0, &dev).attach_adapters(&cfg, 0, &dev);
        let model = model.map(&mut PathMapper::new(Randomise(SeededRng::new(4))));
        let mut policy = Policy::from_parts(
            cfg.clone(),
            model.clone(),
            set.norm.clone(),
            set.tokenizer.clone(),
            &dev,
        );
        let s = set.dataset.read_step(0, 3).unwrap();
        let obs = Observation {
            images: s.images.clone(),
            state: s.state.clone(),
            instruction: "move to the red square".into(),
        };
        let history: Vec<[f32; 7]> = (0..cfg.history_len())
            .map(|k| [0.05 * k as f32, -0.02 * k as f32, 0.1, 0.0, 0.0, 0.0, 1.0])
            .collect();
        policy.reset(3);
        let (chunk, normalised) = policy.infer_with_history(&obs, &history).unwrap();

        let model = phaselora_policy::inference::merge::merge_static(model);
        let mut state = s.state.clone();
        set.norm.state.normalise(&mut state);
        let input = dataset::build_input(
            &cfg,
            &set.tokenizer,
            &[(&s.images, &state, &obs.instruction)],
            std::slice::from_ref(&history),
            None,
            &dev,
        )
        .unwrap();
        let emb = model.embed_prefix(&input);
        let cache = model.encode_embedded(emb.clone(), &input, &mut AdapterCtx::plain(true));
        let mut rng = SeededRng::derived(3, "inference");
        let (d, _) = phaselora_policy::model::descriptors::descriptors(
            &model, &cfg, &emb, &input, &mut rng, false,
        )
        .unwrap();
        let (p, e) = (host_vec(d.p.clone())[0], host_vec(d.e.clone())[0]);
        assert!((chunk.p_hat.unwrap() - p).abs() < 1e-5, "{kind}: P̂");
        assert!((chunk.e_hat.unwrap() - e).abs() < 1e-5, "{kind}: Ê");
        let route = Route::new(kind, d.p, d.e, false);
        let merged = phaselora_policy::inference::merge::merge_route(&model, &route);
        let noise = phaselora_policy::model::flow::noise(&mut rng, [1, cfg.horizon, 7], &dev);
        let x =
            host_vec(merged.sample(&cache, noise, cfg.euler_steps, &mut AdapterCtx::plain(true)));
        let diff = normalised
            .iter()
            .flatten()
            .zip(&x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(diff < 1e-3, "{kind}: chunk differs by {diff}");
    }
}
